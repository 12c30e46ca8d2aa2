"""Tuning's result types, objective weights, temperatures and the tuned fields."""
from __future__ import annotations

import dataclasses
import math

import jax

from ...util import check_range, pytree_dataclass
from ..rollouts import Metrics
from ..types import PursuitParams

__all__ = ["DEFAULT_STARTS", "GridResult", "LAYOUTS", "SCHEDULES", "ObjectiveWeights", "TUNED", "Temperatures", "TuneResult"]


Array = jax.Array

#: The tuned ``PursuitParams`` fields, in the order of the K axis of every [N, K] array here.
TUNED = ("lookahead_m", "v_m_s", "lookahead_gain_s", "curvature_slowdown_radius_m", "approach_slowdown_dist_m")

#: How :func:`tune` batches the paths: ``"batch"`` (``rollout_batch``, paths on the minor axis) or
#: ``"vmap"`` (``jax.vmap(rollout)``). Measured on this project's shared 2-core CPU (interleaved
#: rounds, 26 paths x 542 steps, ``experiments/tune_controller.py`` prints it too): one
#: value-and-gradient evaluation took 0.048 s ("batch") vs 0.047 s ("vmap") with 4 runs per path,
#: 0.023 s vs 0.021 s with one; "batch" compiles the Adam scan faster (7.4 s vs 8.5 s) and is the
#: faster layout for the forward rollouts of the grid search (``bench_rollout.py``). For the
#: gradient neither is reliably faster here; "batch" is the default. On a GPU vmap is as good.
LAYOUTS = ("batch", "vmap")

#: Learning-rate schedules of :func:`tune`.
SCHEDULES = ("constant", "cosine")

#: The part of the sigmoid mapped onto a box: x = lo + (hi - lo) (sigmoid(u) - A) / (1 - 2 A) for u in
#: [U_MIN, U_MAX] = [logit(A), logit(1 - A)], u projected back into that interval after every Adam
#: step. The box ends are reached at a finite u (the grid's best points often sit on them: the top
#: speed, the shortest lookahead, a gain of 0 = off), where the slope is still 1/5 of the centre's.
SIGMOID_MARGIN = 0.05
U_MAX = math.log((1.0 - SIGMOID_MARGIN) / SIGMOID_MARGIN)
U_MIN = -U_MAX

#: Extra Adam starts for ``tune(..., extra_starts=DEFAULT_STARTS)`` and :func:`tune_for_path`
#: (TUNED values replacing the reference's; with the reference itself, four runs per path): all
#: three regulation terms' neighbours on, a little faster (0.6 m/s, lookahead gain 0.3 s,
#: curvature radius 0.5 m); fast (0.8 m/s) with a 1 m curvature slow-down and a 0.3 m lookahead;
#: fast alone. Clipped into the boxes by :func:`tune_for_path` (:func:`clip_start`). Chosen on
#: ``experiments/tune_controller.py``'s batches of query seeds 0 and 1 (seed 2 held out): the
#: second start gives most paths' best, and a start with the regulation on is needed because a
#: gain of 0 has a zero gradient (its dead zone).
DEFAULT_STARTS = (
    {"lookahead_m": 0.5, "v_m_s": 0.6, "lookahead_gain_s": 0.3, "curvature_slowdown_radius_m": 0.5},
    {"lookahead_m": 0.3, "v_m_s": 0.8, "curvature_slowdown_radius_m": 1.0},
    {"v_m_s": 0.8},
)


@pytree_dataclass
@dataclasses.dataclass(frozen=True)
class ObjectiveWeights:
    """Weights of the objective (pytree leaves: changing them does not recompile).

    Attributes:
        margin_m: clearance below which the clearance hinge starts [m]. Default 0.05 m.
        w_clear_s_per_m: cost of each metre of clearance below the margin [s/m]. Default 200:
            1 cm below the margin costs 2 s, touching an obstacle 10 s.
        w_collision_s_per_m: added cost of each metre of overlap (negative clearance) [s/m].
            Default 2000: with the first hinge, 22 s per cm of overlap on top of the 10 s.
        w_xte_s_per_m: cost of each metre of max cross-track error [s/m]. Default 10: 10 cm cost 1 s.
    """

    margin_m: float | Array = 0.05
    w_clear_s_per_m: float | Array = 200.0
    w_collision_s_per_m: float | Array = 2000.0
    w_xte_s_per_m: float | Array = 10.0

    def __post_init__(self):
        for f in dataclasses.fields(self):
            check_range("ObjectiveWeights", f.name, getattr(self, f.name), 0.0)


@pytree_dataclass
@dataclasses.dataclass(frozen=True)
class Temperatures:
    """Temperatures of the surrogate (pytree leaves); the surrogate -> the objective as they -> 0.

    Attributes:
        goal_m: the sigmoid of (distance to goal - goal radius) that counts driven steps [m].
            Default 0.01 m (a step at 0.1 m/s, dt 0.1 s).
        clearance_m: soft-min of the clearance and its softplus hinges [m]. Default 0.002 m.
        cross_track_m: soft-max of the cross-track error [m]. Default 0.002 m.

    The defaults were chosen on ``experiments/tune_controller.py``'s batch (query seed 0): with
    0.02 / 0.005 / 0.005 m the soft-max of cross-track errors of a few mm was nearly a mean, and
    Adam settled on lookaheads 5-9 cm longer than the true objective's best (96 % vs 85 % of the
    paths at least as good as the equal-time grid, at 4 starts x 100 steps). A goal temperature
    growing with the step length (so that the soft step count is smooth in the arrival time at
    any speed) was tried and did not help.
    """

    goal_m: float | Array = 0.01
    clearance_m: float | Array = 0.002
    cross_track_m: float | Array = 0.002

    def __post_init__(self):
        for f in dataclasses.fields(self):
            check_range("Temperatures", f.name, getattr(self, f.name), 0.0, lo_open=True)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TuneResult:
    """What :func:`tune` returns (device arrays; ``jax.device_get`` it).

    Attributes:
        params: the best controller of each path, leaves f32[N] (the start itself where no
            iterate beat it).
        objective: f32[N] true objective of ``params`` [s] (<= ``init_objective``).
        init_objective: f32[N] true objective of ``init`` [s].
        final_objective: f32[N] true objective of the last Adam iterate [s].
        history: f32[steps, N] surrogate of the iterate before each Adam update [s].
        objective_history: f32[steps, N] true objective of the same iterates [s].
        best_step: int32[N] the Adam step whose iterate was kept: -1 the start, ``steps`` the
            last iterate.
        metrics: rollout Metrics of ``params``, leaves [N].
        surrogate: f32[N] surrogate of ``params`` [s].
        gradient: f32[N, K] its gradient in u (the box coordinates Adam moves, K in TUNED order)
            at ``params``; NaN where a start was kept (a gain of 0 has no finite u).
        start_index: int32[N] the Adam run the kept iterate comes from: 0 from ``init``, s from
            ``starts[s - 1]``.

    ``history``, ``objective_history``, ``final_objective`` and ``best_step`` are those of that run.
    """

    params: PursuitParams
    objective: Array
    init_objective: Array
    final_objective: Array
    history: Array
    objective_history: Array
    best_step: Array
    metrics: Metrics
    surrogate: Array
    gradient: Array
    start_index: Array


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GridResult:
    """What :func:`grid_search` returns (device arrays).

    Attributes:
        params: the best grid point of each path, leaves f32[N].
        objective: f32[N] its true objective [s].
        index: int32[N] its row in ``points``.
        objectives: f32[G, N] the true objective of every grid point on every path [s].
        points: f32[G, K] the grid, columns in ``TUNED`` order (the last name varies fastest).
        metrics: rollout Metrics of ``params``, leaves [N].
    """

    params: PursuitParams
    objective: Array
    index: Array
    objectives: Array
    points: Array
    metrics: Metrics
