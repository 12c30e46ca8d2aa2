"""Controller tuning: pure pursuit gains by gradient (``optax.adam`` through the rollout) or by grid.

The controller is MATLAB's ``controllerPurePursuit`` with the Regulated-Pure-Pursuit terms of
Macenski et al., "Regulated Pure Pursuit for Robot Path Tracking", Autonomous Robots 47 (2023)
(:mod:`fuzzy_acs_jax.controller`, ``config.regulated=True``). Five of its numbers are tuned per
path (``TUNED``): the lookahead ``lookahead_m``, the speed ``v_m_s`` and the regulation gains
``lookahead_gain_s``, ``curvature_slowdown_radius_m`` and ``approach_slowdown_dist_m``; the other
fields of ``PursuitParams`` (max omega, goal radius, ...) stay as given.

What is minimised, per path (all in seconds):

* the true objective :func:`objective`, from the rollout's :class:`rollout.Metrics`:
  time to goal (``steps * dt``; not reached: the horizon's time + the remaining straight-line
  distance / v, so it stays finite and every robot that misses the goal ranks behind every one
  that reaches it), + ``w_clear`` x max(0, margin - min clearance) + ``w_collision`` x
  max(0, -min clearance) (so a collision costs at least ``w_clear * margin``, 10 s by default,
  plus 22 s per cm of overlap), + ``w_xte`` x max cross-track error;
* its smooth surrogate :func:`surrogate`, from the rollout's :class:`rollout.Trajectory`: the
  step count as ``dt * sum_t sigmoid((d_t - goal_radius) / tau_goal)``, the minimum clearance as a
  soft-min (``-tau log sum exp(-c_t / tau)``) under softplus hinges, the max cross-track as a
  soft-max (``tau log sum exp``). Every piece tends to its exact counterpart as the temperatures
  go to 0 (soft-min / soft-max are within ``tau log T`` of min / max, ``tau softplus(x / tau)``
  within ``tau log 2`` of ``max(0, x)``, the sigmoid tends to the step function for every
  distance other than exactly the goal radius), so ``surrogate -> objective`` (tested).

:func:`tune` runs Adam on the five numbers of every path at once, each path with its own
parameters, the whole loop one jitted ``lax.scan`` (no host syncs inside), and keeps the best
iterate of each path by the true objective, its start included, so it never returns a worse
controller than it was given; with ``extra_starts`` (e.g. ``DEFAULT_STARTS``) Adam also runs
from other starting points in the same batch, since a regulation gain in its dead zone (off, or
too small to act) has a zero gradient and Adam started there never switches it on.
:func:`grid_search` evaluates the true objective on a Cartesian grid for every path in one
batched call; :func:`grid_for_budget` sizes a grid to a wall-time budget; :func:`gradient_check`
compares the surrogate's gradient with central differences; :func:`tune_for_path` tunes one path
given in pixels, as :func:`following.follow` takes it.

The parameters live in sigmoid coordinates u: x = lo + (hi - lo) (sigmoid(u) - A) / (1 - 2 A) maps
u in [U_MIN, U_MAX] onto the boxes of :func:`default_boxes` (lookahead 0.1-1.5 m, speed 0.05 m/s
to the robot's top speed, the three gains 0-2), and every Adam step is projected back into that
interval, so every iterate is a valid controller and the box ends themselves are reachable (with
a plain sigmoid they are only approached, ever more slowly, while the grid's best points often
sit on them). Results: ``experiments/tune_controller.py``.

Shapes: N paths, M = ``config.max_waypoints`` padded waypoints, T = ``config.horizon`` steps,
G grid points, K = len(TUNED) = 5. Units: metres, seconds, radians.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
import optax

from . import maps as maps_lib
from .controller import PursuitConfig, PursuitParams, hypot
from .following import pad_path, validate_path
from .kinematics import DiffDrive
from .rollout import Metrics, Trajectory, rollout, rollout_batch
from .validation import check_choice, check_int, check_range, pytree_dataclass

Array = jax.Array

__all__ = [
    "DEFAULT_STARTS",
    "GridResult",
    "LAYOUTS",
    "SCHEDULES",
    "ObjectiveWeights",
    "TUNED",
    "Temperatures",
    "TuneResult",
    "clip_start",
    "constrain",
    "default_boxes",
    "evaluate",
    "gradient_check",
    "grid_for_budget",
    "grid_points",
    "grid_search",
    "objective",
    "surrogate",
    "tune",
    "tune_for_path",
    "tuning_horizon",
    "unconstrain",
]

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


# --------------------------------------------------------------------------------------------
# Boxes and the unconstrained parametrisation
# --------------------------------------------------------------------------------------------


def default_boxes(robot: DiffDrive = DiffDrive()) -> dict[str, tuple[float, float]]:
    """The boxes the tuned numbers live in: name -> (lo, hi).

    lookahead 0.1-1.5 m; speed 0.05 m/s to the robot's top speed (max wheel speed x wheel radius,
    1.0 m/s for ``DiffDrive()``; 2 m/s for an unlimited robot); lookahead gain 0-2 s, curvature
    slow-down radius 0-2 m, approach slow-down distance 0-2 m (0 = that regulation off).
    """
    top = float(np.min(np.asarray(robot.max_wheel_speed) * np.asarray(robot.wheel_radius_m)))
    top = 2.0 if not math.isfinite(top) else top
    if top <= 0.05:
        raise ValueError(f"the robot's top speed {top:g} m/s (max_wheel_speed x wheel_radius_m) is not above the "
                         "0.05 m/s lower end of the speed box")
    return {"lookahead_m": (0.1, 1.5), "v_m_s": (0.05, top), "lookahead_gain_s": (0.0, 2.0),
            "curvature_slowdown_radius_m": (0.0, 2.0), "approach_slowdown_dist_m": (0.0, 2.0)}


def _check_boxes(boxes, robot) -> tuple[np.ndarray, np.ndarray]:
    """(lo f64[K], hi f64[K]) of ``boxes`` (None = ``default_boxes(robot)``), checked."""
    boxes = default_boxes(robot) if boxes is None else dict(boxes)
    unknown = set(boxes) - set(TUNED)
    if unknown or set(boxes) != set(TUNED):
        raise ValueError(f"boxes must name exactly {TUNED}, got {tuple(boxes)}")
    lo, hi = [], []
    for name in TUNED:
        try:
            a, b = (float(v) for v in boxes[name])
        except (TypeError, ValueError):
            raise ValueError(f"boxes[{name!r}] must be (lo, hi), got {boxes[name]!r}") from None
        positive = name in ("lookahead_m", "v_m_s")
        if not (math.isfinite(a) and math.isfinite(b) and a < b and (a > 0 if positive else a >= 0)):
            raise ValueError(f"boxes[{name!r}] = ({a:g}, {b:g}) must be finite with "
                             f"{'0 < lo' if positive else '0 <= lo'} < hi")
        lo.append(a)
        hi.append(b)
    return np.asarray(lo), np.asarray(hi)


def constrain(u: Array, lo: Array, hi: Array, base: PursuitParams) -> PursuitParams:
    """u f32[..., K] in [U_MIN, U_MAX] -> ``base`` with the TUNED fields
    lo + (hi - lo) (sigmoid(u) - A) / (1 - 2 A), A = ``SIGMOID_MARGIN`` (smooth; exact box ends)."""
    a = SIGMOID_MARGIN
    x = lo + (hi - lo) * (jax.nn.sigmoid(u) - a) / (1.0 - 2.0 * a)
    return _replace(base, {name: x[..., k] for k, name in enumerate(TUNED)})


def _replace(params: PursuitParams, fields: dict) -> PursuitParams:
    """``dataclasses.replace`` without the construction checks (traced values)."""
    leaves = {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
    leaves.update(fields)
    return jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(params),
                                        [leaves[f.name] for f in dataclasses.fields(params)])


def unconstrain(params: PursuitParams, lo, hi) -> np.ndarray:
    """The u of ``params`` (leaves f[] or f[N], inside the boxes), host-side: f64[..., K] in
    [U_MIN, U_MAX] (the inverse of :func:`constrain`; a box end maps to U_MIN / U_MAX)."""
    x = np.stack(np.broadcast_arrays(*[np.asarray(getattr(params, n), np.float64) for n in TUNED]), axis=-1)
    sig = SIGMOID_MARGIN + (1.0 - 2.0 * SIGMOID_MARGIN) * np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return np.clip(np.log(sig) - np.log1p(-sig), U_MIN, U_MAX)


# --------------------------------------------------------------------------------------------
# The objective and its surrogate
# --------------------------------------------------------------------------------------------


def objective(metrics: Metrics, params: PursuitParams, config: PursuitConfig,
              weights: ObjectiveWeights = ObjectiveWeights()) -> Array:
    """The true (non-smooth) objective of rollouts [s], elementwise over any batch shape.

    time = steps * dt, + (not reached) final distance to goal / v_m_s (so a robot stopped by the
    horizon pays the horizon's time plus the rest at its speed); + w_clear max(0, margin - c) +
    w_collision max(0, -c) with c the min clearance (0 without a map: NaN clearance); +
    w_xte x max cross-track error.

    Args:
        metrics: rollout Metrics (leaves f32[*B]).
        params: the controller of those rollouts (``v_m_s`` f32[] or f32[*B]).
        config: the rollouts' config (``dt``).
        weights: :class:`ObjectiveWeights`.

    Returns:
        f32[*B] [s].
    """
    dt = config.dt
    rest = jnp.where(metrics.reached, 0.0, metrics.final_distance_to_goal_m / params.v_m_s)
    time_s = metrics.steps.astype(metrics.final_distance_to_goal_m.dtype) * dt + rest
    c = metrics.min_clearance_m
    clear = (weights.w_clear_s_per_m * jnp.maximum(0.0, weights.margin_m - c)
             + weights.w_collision_s_per_m * jnp.maximum(0.0, -c))
    clear = jnp.where(jnp.isnan(c), 0.0, clear)
    return time_s + clear + weights.w_xte_s_per_m * metrics.cross_track_max_m


def _soft_extreme(x, mask, tau, sign):
    """sign * tau logsumexp(sign * x / tau) over the entries where mask holds (axis 0)."""
    z = jnp.where(mask, sign * x / tau, jnp.finfo(x.dtype).min / 4)
    return sign * tau * jax.nn.logsumexp(z, axis=0)


def surrogate(traj: Trajectory, start_pose: Array, goal_m: Array, params: PursuitParams,
              config: PursuitConfig, distance_px: Array | None, resolution_m: Array | None,
              robot: DiffDrive, weights: ObjectiveWeights = ObjectiveWeights(),
              temps: Temperatures = Temperatures()) -> Array:
    """The smooth surrogate of :func:`objective` for one rollout (``jax.vmap`` it for a batch).

    Poses p_0 = start, p_s = ``traj.poses[s - 1]``, distances d_s to the goal, r the goal radius:

    * time: dt sum_{s<T} sigmoid((d~_s - r) / tau_goal) + sigmoid((d_T - r) / tau_goal) d_T / v.
      The rollout freezes the robot at its first pose within r; d~ continues the last step's
      approach through the frozen steps (d~ = d_f - j (d_{f-1} - d_f) j steps after the freeze),
      so that the sum does not jump by half a step whenever the freeze moves by one step (at the
      freeze the pose is just inside r and a frozen sigmoid would count ~1/2 per remaining step).
      As tau_goal -> 0 each term -> [d_s > r]: the step count of the rollout (plus the not-reached
      term of the objective).
    * clearance: c = soft-min over the start and the poses after driven steps of
      ``maps.clearance_m``; w_clear tau softplus((margin - c) / tau) + w_collision tau
      softplus(-c / tau), tau = tau_clearance; 0 without a map.
    * cross-track: w_xte x soft-max over the driven steps of ``traj.cross_track`` (and 0).

    Args:
        traj: one rollout's Trajectory (poses f32[T, 3], done bool[T], cross_track f32[T]).
        start_pose: f32[3] the start (x [m], y [m], theta [rad]).
        goal_m: f32[2] the last valid waypoint [m].
        params: its controller (scalar leaves); config: its config.
        distance_px: f32[H, W] the map's ``maps.distance_field_px`` or None; resolution_m: f32[].
        robot: its robot (the footprint radius).
        weights, temps: :class:`ObjectiveWeights`, :class:`Temperatures`.

    Returns:
        f32[] [s].
    """
    poses = traj.poses
    dtype = poses.dtype
    start = jnp.asarray(start_pose, dtype)
    p = jnp.concatenate([start[None], poses], axis=0)  # [T + 1, 3]
    d = hypot(p[:, 0] - goal_m[0], p[:, 1] - goal_m[1])
    r = params.goal_radius_m
    frozen = jnp.concatenate([d[:1] <= r, traj.done])  # pose s is at the goal: the robot stopped there
    j = jnp.cumsum(frozen.astype(dtype)) - 1.0
    entered = frozen[1:] & ~frozen[:-1]
    approach = jnp.maximum(jnp.sum(jnp.where(entered, d[:-1] - d[1:], 0.0)), 0.0)
    d_virtual = jnp.where(frozen, d - j * approach, d)
    tg = temps.goal_m
    time_s = (config.dt * jnp.sum(jax.nn.sigmoid((d_virtual[:-1] - r) / tg))
              + jax.nn.sigmoid((d[-1] - r) / tg) * d[-1] / params.v_m_s)
    driven = ~frozen[:-1]  # step t (pose t -> t + 1) was driven
    xte = _soft_extreme(jnp.concatenate([jnp.zeros((1,), dtype), traj.cross_track]),
                        jnp.concatenate([jnp.ones((1,), bool), driven]), temps.cross_track_m, 1.0)
    total = time_s + weights.w_xte_s_per_m * xte
    if distance_px is not None:
        c = maps_lib.clearance_m(p[:, :2].T, jnp.asarray(distance_px, dtype), jnp.asarray(resolution_m, dtype),
                                 robot.footprint_radius_m)
        counted = jnp.concatenate([jnp.ones((1,), bool), driven])  # the start, each pose after a driven step
        tc = temps.clearance_m
        c_min = _soft_extreme(c, counted, tc, -1.0)
        total = total + (weights.w_clear_s_per_m * tc * jax.nn.softplus((weights.margin_m - c_min) / tc)
                         + weights.w_collision_s_per_m * tc * jax.nn.softplus(-c_min / tc))
    return total


def _goals(paths, n_valid):
    """The last valid waypoint of each path, f32[N, 2]."""
    idx = jnp.clip(n_valid - 1, 0, paths.shape[1] - 1)
    return jnp.take_along_axis(paths, idx[:, None, None], axis=1)[:, 0]


def _evaluate(params, paths, n_valid, starts, distance_px, resolution_m, robot, weights, temps, config, layout,
              smooth=True):
    """(surrogate f32[N] or None, true objective f32[N], Metrics[N]) of N rollouts, params leaves [N]."""
    n = paths.shape[0]
    bc = functools.partial(jax.tree.map, lambda x: jnp.broadcast_to(jnp.asarray(x, paths.dtype), (n,)))
    params, robot = bc(params), bc(robot)
    if layout == "batch":
        traj, met = rollout_batch(paths, n_valid, starts, params, robot, config, distance_px, resolution_m)
    else:
        traj, met = jax.vmap(lambda w, k, s, p, rb: rollout(w, k, s, p, rb, config, distance_px, resolution_m))(
            paths, n_valid, starts, params, robot)
    true = objective(met, params, config, weights)
    if not smooth:
        return None, true, met
    surr = jax.vmap(lambda t, s, g, p, rb: surrogate(t, s, g, p, config, distance_px, resolution_m, rb, weights,
                                                     temps))(traj, starts, _goals(paths, n_valid), params, robot)
    return surr, true, met


@functools.partial(jax.jit, static_argnames=("config", "layout"))
def _evaluate_program(params, paths, n_valid, starts, dist, res, robot, weights, temps, *, config, layout):
    return _evaluate(params, paths, n_valid, starts, dist, res, robot, weights, temps, config, layout)


def _leaves_as(tree, dtype, shape=()):
    """Every leaf as a strongly typed ``dtype`` array broadcast to ``shape`` (one jit cache entry)."""
    return jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, dtype), shape), tree)


def evaluate(params: PursuitParams, paths_m, n_valid, starts, distance_px, resolution_m,
             robot: DiffDrive = DiffDrive(), config: PursuitConfig = PursuitConfig(horizon=1000, regulated=True),
             weights: ObjectiveWeights = ObjectiveWeights(), temps: Temperatures = Temperatures(),
             layout: str = "batch") -> tuple[Array, Array, Metrics]:
    """Surrogate and true objective of N rollouts, one jitted call (inputs checked as :func:`tune`'s).

    Args:
        params: leaves f32[] (shared) or f32[N].
        paths_m, ..., layout: as :func:`tune`. Every call with the same shapes and config runs the
            same compiled program (leaves are canonicalised to the paths' dtype first).

    Returns:
        (surrogate f32[N] [s], objective f32[N] [s], Metrics with leaves [N]).
    """
    check_choice("evaluate", "layout", layout, LAYOUTS)
    paths, k, s, f, res = _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config)
    n, dt = paths.shape[0], paths.dtype
    if not isinstance(params, PursuitParams):
        raise ValueError(f"params must be a PursuitParams, got {type(params).__name__}")
    return _evaluate_program(_leaves_as(params, dt, (n,)), paths, k, s, f, res, _leaves_as(robot, dt, (n,)),
                             _leaves_as(weights, dt), _leaves_as(temps, dt), config=config, layout=layout)


# --------------------------------------------------------------------------------------------
# Input checks (host side, before anything compiles)
# --------------------------------------------------------------------------------------------


def _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config):
    """Checked device arrays (paths f[N, M, 2], n_valid i32[N], starts f[N, 3], field f[H, W], res f[])."""
    if not isinstance(config, PursuitConfig):
        raise ValueError(f"config must be a PursuitConfig, got {type(config).__name__}")
    if not config.regulated:
        raise ValueError("config.regulated must be True: three of the tuned numbers are the regulation gains")
    if not isinstance(robot, DiffDrive):
        raise ValueError(f"robot must be a DiffDrive, got {type(robot).__name__}")
    p = np.asarray(paths_m)
    m = config.max_waypoints
    if p.ndim != 3 or p.shape[1:] != (m, 2) or p.shape[0] < 1:
        raise ValueError(f"paths_m must have shape (N, max_waypoints={m}, 2) with N >= 1, got {p.shape}")
    if not np.issubdtype(p.dtype, np.number):
        raise ValueError(f"paths_m must be numbers, got dtype {p.dtype}")
    if not np.all(np.isfinite(p)):
        bad = np.argwhere(~np.isfinite(p))[0]
        raise ValueError(f"paths_m must be finite (pad with following.pad_path, which repeats the last waypoint); "
                         f"got {p[tuple(bad)]} at path {bad[0]}, row {bad[1]}")
    n = p.shape[0]
    k = np.asarray(n_valid)
    if k.shape != (n,) or not np.issubdtype(k.dtype, np.integer):
        raise ValueError(f"n_valid must be integers of shape ({n},), got dtype {k.dtype}, shape {k.shape}")
    if np.any((k < 2) | (k > m)):
        i = int(np.nonzero((k < 2) | (k > m))[0][0])
        raise ValueError(f"n_valid[{i}] = {int(k[i])} is outside the allowed range [2, {m}]")
    s = np.asarray(starts)
    if s.shape != (n, 3) or not np.issubdtype(s.dtype, np.number) or not np.all(np.isfinite(s)):
        raise ValueError(f"starts must be finite with shape ({n}, 3), got shape {s.shape}"
                         + ("" if s.shape != (n, 3) else " with non-finite entries"))
    if distance_px is None:
        raise ValueError("distance_px is required (maps.distance_field_px of the map): the objective has a "
                         "clearance term")
    f = np.asarray(distance_px)
    if f.ndim != 2 or min(f.shape) < 1 or not np.all(np.isfinite(f)):
        raise ValueError(f"distance_px must be a finite [H, W] field (maps.distance_field_px), got shape {f.shape}")
    if resolution_m is None:
        raise ValueError("resolution_m is required with distance_px")
    check_range("tune", "resolution_m", resolution_m, 0.0, lo_open=True)
    dtype = jnp.float64 if (p.dtype == np.float64 and jax.config.jax_enable_x64) else jnp.float32
    return (jnp.asarray(p, dtype), jnp.asarray(k, jnp.int32), jnp.asarray(s, dtype), jnp.asarray(f, dtype),
            jnp.asarray(resolution_m, dtype))


def _check_init(init, lo, hi, n):
    if not isinstance(init, PursuitParams):
        raise ValueError(f"init must be a PursuitParams, got {type(init).__name__}")
    for k, name in enumerate(TUNED):
        x = np.asarray(getattr(init, name), np.float64)
        if x.shape not in ((), (n,)):
            raise ValueError(f"init.{name} must be a number or have shape ({n},), got shape {x.shape}")
        out = (x < lo[k]) | (x > hi[k])
        if np.any(out):
            raise ValueError(f"init.{name} = {float(x[out].ravel()[0]) if x.ndim else float(x)!r} "
                             f"is outside its box [{lo[k]:g}, {hi[k]:g}] (default_boxes / boxes=)")
    for f in dataclasses.fields(init):
        x = np.asarray(getattr(init, f.name))
        if x.shape not in ((), (n,)):
            raise ValueError(f"init.{f.name} must be a number or have shape ({n},), got shape {x.shape}")


# --------------------------------------------------------------------------------------------
# Gradient tuning
# --------------------------------------------------------------------------------------------


@functools.partial(jax.jit, static_argnames=("config", "steps", "layout", "n_starts", "schedule"))
def _tune_program(paths, n_valid, starts, dist, res, robot, init, lo, hi, u0, lr, weights, temps, final_temps, *,
                  config: PursuitConfig, steps: int, layout: str, n_starts: int, schedule: str):
    """Adam over u f[S * N, K] for ``steps`` steps; the best iterate per path by the true objective.

    Run r = s * N + i is path i from start s (``init`` and ``u0`` hold the S starts, start 0 the
    reference). One scan of steps + 2 evaluations (value and gradient of the summed surrogate, the
    true objective and the metrics from the same rollouts): k = -1 is each start exactly as given
    (no update), k = 0 .. steps - 1 the Adam iterates, k = steps the last iterate (no update). A
    single rollout program (compile time); the kept iterate's metrics and gradient are those of
    the evaluation that found it. Then, per path, the best of its S runs (ties: the lower start).
    """
    n = paths.shape[0]
    rows = n * n_starts
    dtype = paths.dtype
    tile = lambda x: jnp.tile(x, (n_starts,) + (1,) * (x.ndim - 1))  # noqa: E731
    paths, n_valid, starts, robot = tile(paths), tile(n_valid), tile(starts), jax.tree.map(tile, robot)

    def loss(u, k):
        params = jax.tree.map(lambda a, b: jnp.where(k < 0, a, b), init, constrain(u, lo, hi, init))
        frac = jnp.clip(k, 0, steps - 1).astype(dtype) / max(steps - 1, 1)  # geometric from temps to final_temps
        temps_k = jax.tree.map(lambda a, b: a * (b / a) ** frac, temps, final_temps)
        surr, true, met = _evaluate(params, paths, n_valid, starts, dist, res, robot, weights, temps_k, config,
                                    layout)
        return jnp.sum(surr), (surr, true, met)

    grad_fn = jax.value_and_grad(loss, has_aux=True)
    opt = optax.adam(lr if schedule == "constant" else optax.cosine_decay_schedule(lr, steps, alpha=0.1))

    def body(carry, k):
        u, state, best = carry
        (_, (surr, true, met)), g = grad_fn(u, k)
        g = jnp.where(jnp.isfinite(g), g, 0.0)
        better = (true < best["objective"]) | (k < 0)  # NaN never wins; k = -1 sets the start
        pick = lambda new, old: jnp.where(better.reshape((rows,) + (1,) * (new.ndim - 1)), new, old)  # noqa: E731
        found = dict(u=u, objective=true, step=jnp.full((rows,), k, jnp.int32), surrogate=surr,
                     gradient=jnp.where(k < 0, jnp.nan, g), metrics=met)
        best = jax.tree.map(pick, found, best)
        upd, new_state = opt.update(g, state, u)
        move = (k >= 0) & (k < steps)
        u = jnp.where(move, jnp.clip(optax.apply_updates(u, upd), U_MIN, U_MAX), u)  # projected onto the box
        state = jax.tree.map(lambda a, b: jnp.where(move, a, b), new_state, state)
        return (u, state, best), (surr, true)

    met_shape = jax.eval_shape(lambda p: rollout_batch(paths, n_valid, starts, p, robot, config, dist, res)[1], init)
    best0 = dict(u=u0, objective=jnp.full((rows,), jnp.inf, dtype), step=jnp.full((rows,), -1, jnp.int32),
                 surrogate=jnp.zeros((rows,), dtype), gradient=jnp.zeros_like(u0),
                 metrics=jax.tree.map(lambda sd: jnp.zeros(sd.shape, sd.dtype), met_shape))
    (_, _, best), (hist, true_hist) = jax.lax.scan(body, (u0, opt.init(u0), best0),
                                                   jnp.arange(-1, steps + 1, dtype=jnp.int32))
    params = jax.tree.map(lambda a, b: jnp.where(best["step"] < 0, a, b), init, constrain(best["u"], lo, hi, init))
    # per path, the best of its runs
    obj = best["objective"].reshape(n_starts, n)
    win = jnp.argmin(jnp.where(jnp.isnan(obj), jnp.inf, obj), axis=0).astype(jnp.int32)  # [N]
    row = win * n + jnp.arange(n, dtype=jnp.int32)
    at = lambda x: x[row]  # noqa: E731
    return TuneResult(params=jax.tree.map(at, params), objective=at(best["objective"]),
                      init_objective=true_hist[0, :n], final_objective=true_hist[-1][row],
                      history=hist[1:-1][:, row], objective_history=true_hist[1:-1][:, row],
                      best_step=at(best["step"]), metrics=jax.tree.map(at, best["metrics"]),
                      surrogate=at(best["surrogate"]), gradient=best["gradient"][row], start_index=win)


def clip_start(start: dict, lo, hi) -> dict:
    """A start's TUNED values clipped into the boxes (e.g. ``DEFAULT_STARTS``' 0.8 m/s for a robot
    slower than that)."""
    out = dict(start)
    for k, name in enumerate(TUNED):
        if name in out:
            out[name] = float(np.clip(out[name], lo[k], hi[k]))
    return out


def tuning_horizon(length_m: float, v_m_s: float, dt: float) -> int:
    """Steps for tuning: 1.5 x the path's driving time at ``v_m_s``, plus 10 s (100 steps at dt 0.1).

    Shorter than ``following.horizon_for`` (3x, at least 1000 steps): every step costs, and a
    slower controller that misses the goal still ranks behind (it pays horizon + rest / v).
    """
    check_range("tuning_horizon", "length_m", length_m, 0.0)
    check_range("tuning_horizon", "v_m_s", v_m_s, 0.0, lo_open=True)
    check_range("tuning_horizon", "dt", dt, 0.0, lo_open=True)
    return int(math.ceil(1.5 * length_m / (v_m_s * dt) + 10.0 / dt))


def _start_params(init: PursuitParams, start, lo, hi, n: int, s: int) -> PursuitParams:
    """``starts[s - 1]`` as PursuitParams (a dict overrides TUNED fields of ``init``), checked."""
    if isinstance(start, dict):
        unknown = set(start) - set(TUNED)
        if unknown:
            raise ValueError(f"starts[{s - 1}] may only set {TUNED}, got {sorted(unknown)}")
        start = dataclasses.replace(init, **{k: v for k, v in start.items()})
    if not isinstance(start, PursuitParams):
        raise ValueError(f"starts[{s - 1}] must be a dict of TUNED values or a PursuitParams, got "
                         f"{type(start).__name__}")
    for k, name in enumerate(TUNED):
        x = np.asarray(getattr(start, name), np.float64)
        if x.shape not in ((), (n,)) or np.any((x < lo[k]) | (x > hi[k])):
            raise ValueError(f"starts[{s - 1}].{name} = {x.tolist()!r} must be a number or shape ({n},) inside "
                             f"its box [{lo[k]:g}, {hi[k]:g}]")
    return start


def tune(
    paths_m,
    n_valid,
    starts,
    distance_px,
    resolution_m,
    robot: DiffDrive = DiffDrive(),
    config: PursuitConfig = PursuitConfig(horizon=1000, regulated=True),
    init: PursuitParams = PursuitParams(),
    *,
    steps: int = 100,
    learning_rate: float = 0.1,
    weights: ObjectiveWeights = ObjectiveWeights(),
    temps: Temperatures = Temperatures(),
    final_temps: Temperatures | None = None,
    schedule: str = "cosine",
    boxes: dict | None = None,
    extra_starts=(),
    layout: str = "batch",
) -> TuneResult:
    """Tunes the TUNED numbers of every path at once with ``optax.adam`` on the surrogate.

    Each path has its own parameters (the surrogates add up, so the gradient of the sum is every
    path's own gradient); the whole loop is one jitted ``lax.scan`` over the Adam steps. The true
    objective of every iterate comes from the same rollout; the best iterate of each path (its
    start, evaluated exactly as given, included) is returned, so ``objective <= init_objective``.

    With ``extra_starts``, Adam also runs from each of them (S = 1 + len(extra_starts) runs per
    path, all in the same batch: S x N rollouts per step) and the best iterate over all runs is
    kept. Gradients cannot leave a regulation gain's dead zone (a curvature slow-down radius below
    every turn radius, an approach distance inside the goal radius change nothing), so a start
    with the regulation on (``DEFAULT_STARTS``) reaches what MATLAB's start cannot.

    Args:
        paths_m: f32[N, M, 2] padded paths [m] (``following.pad_path``), M = config.max_waypoints.
        n_valid: int32[N] valid rows per path, in [2, M].
        starts: f32[N, 3] start poses (x [m], y [m], theta [rad]).
        distance_px: f32[H, W] ``maps.distance_field_px`` of the map the paths are on.
        resolution_m: metres per pixel.
        robot: the robot (shared).
        config: static; ``regulated`` must be True. The horizon should leave time for the slowest
            speed of interest (a robot stopped by the horizon pays horizon + rest / v).
        init: the reference and first start, leaves f32[] or f32[N]; the TUNED fields must lie in
            their boxes.
        steps: Adam steps (>= 1, static: one compile per value).
        learning_rate: Adam's step in u (the box coordinates before the sigmoid; the box spans
            u in [-2.94, 2.94]), > 0.
        weights, temps: :class:`ObjectiveWeights`, :class:`Temperatures`.
        final_temps: the temperatures of the last step, reached geometrically from ``temps``
            (default: ``temps`` throughout).
        schedule: ``"cosine"`` (default: ``optax.cosine_decay_schedule`` from ``learning_rate``
            down to 10 % of it at the last step) or ``"constant"``.
        boxes: name -> (lo, hi) for every TUNED name; default :func:`default_boxes` (robot).
        extra_starts: more starting points: dicts of TUNED values replacing ``init``'s (e.g.
            ``DEFAULT_STARTS``) or PursuitParams, leaves f32[] or f32[N], inside the boxes.
        layout: ``"batch"`` (default, faster on CPU) or ``"vmap"``; see ``LAYOUTS``.

    Returns:
        :class:`TuneResult`.
    """
    check_int("tune", "steps", steps, lo=1)
    check_range("tune", "learning_rate", learning_rate, 0.0, lo_open=True)
    check_choice("tune", "layout", layout, LAYOUTS)
    check_choice("tune", "schedule", schedule, SCHEDULES)
    final_temps = temps if final_temps is None else final_temps
    for name, obj, cls in (("weights", weights, ObjectiveWeights), ("temps", temps, Temperatures),
                           ("final_temps", final_temps, Temperatures)):
        if not isinstance(obj, cls):
            raise ValueError(f"{name} must be a {cls.__name__}, got {type(obj).__name__}")
    paths, k, s, f, res = _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config)
    lo, hi = _check_boxes(boxes, robot)
    n = paths.shape[0]
    _check_init(init, lo, hi, n)
    if isinstance(extra_starts, (dict, PursuitParams)):
        extra_starts = (extra_starts,)
    runs = [init] + [_start_params(init, st, lo, hi, n, i + 1) for i, st in enumerate(extra_starts)]
    dt = paths.dtype
    init_all = jax.tree.map(lambda *xs: jnp.concatenate([jnp.broadcast_to(jnp.asarray(x, dt), (n,)) for x in xs]),
                            *runs)
    u0 = jnp.asarray(np.concatenate([np.broadcast_to(unconstrain(r, lo, hi), (n, len(TUNED))) for r in runs]), dt)
    return _tune_program(paths, k, s, f, res, _leaves_as(robot, dt, (n,)), init_all,
                         jnp.asarray(lo, dt), jnp.asarray(hi, dt), u0, jnp.asarray(learning_rate, dt),
                         _leaves_as(weights, dt), _leaves_as(temps, dt), _leaves_as(final_temps, dt),
                         config=config, steps=int(steps), layout=layout, n_starts=len(runs), schedule=schedule)


@functools.partial(jax.jit, static_argnames=("config",))
def _surrogate_grad(u, lo, hi, base, paths, n_valid, starts, dist, res, robot, weights, temps, config):
    """d (sum of the surrogates) / d u, f[N, K]."""
    return jax.grad(lambda u: jnp.sum(_evaluate(constrain(u, lo, hi, base), paths, n_valid, starts, dist, res,
                                                robot, weights, temps, config, "batch")[0]))(u)


def gradient_check(params: PursuitParams, paths_m, n_valid, starts, distance_px, resolution_m,
                   robot: DiffDrive = DiffDrive(), config: PursuitConfig = PursuitConfig(horizon=1000, regulated=True),
                   *, grad=None, weights: ObjectiveWeights = ObjectiveWeights(),
                   temps: Temperatures = Temperatures(), boxes: dict | None = None, h: float = 1e-6,
                   atol: float = 1e-8) -> dict:
    """The surrogate's gradient in u (what Adam follows) against central differences, per path.

    Run it under ``jax.enable_x64(True)`` with float64 inputs: in float32 the rollout's rounding
    swamps a difference quotient of a 1000-step rollout.

    Args:
        params: the point, leaves f[] or f[N] (e.g. ``TuneResult.params``), inside the boxes.
        paths_m, ..., config: as :func:`tune`.
        grad: optional f[N, K] gradient to check (e.g. ``TuneResult.gradient`` of a float64
            ``tune``); default: ``jax.grad`` of the surrogate here.
        weights, temps, boxes: as :func:`tune`.
        h: the difference step in u; atol: the floor of the relative error's denominator.

    Returns:
        dict of NumPy arrays: ``grad`` and ``fd`` f[N, K] (d surrogate / d u, K in TUNED order),
        ``rel_err`` f[N, K] = |grad - fd| / max(|grad|, |fd|, atol), ``at_end`` bool[N, K] (the
        coordinate sits on a box end: the difference quotient reaches past it, where a clamp may
        kink, e.g. the wheel limit at the top speed), ``surrogate`` f[N].
    """
    paths, k, s, f, res = _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config)
    lo, hi = _check_boxes(boxes, robot)
    n = paths.shape[0]
    _check_init(params, lo, hi, n)
    check_range("gradient_check", "h", h, 0.0, lo_open=True)
    u_host = np.array(np.broadcast_to(unconstrain(params, lo, hi), (n, len(TUNED))))
    base = jax.tree.map(lambda x: np.broadcast_to(np.asarray(x, np.float64), (n,)), params)
    a = SIGMOID_MARGIN

    def surr(u):  # constrain() on the host (no eager device ops, no range checks past a box end)
        x = lo + (hi - lo) * (1.0 / (1.0 + np.exp(-u)) - a) / (1.0 - 2.0 * a)
        p = _replace(base, {name: x[:, j] for j, name in enumerate(TUNED)})
        return np.asarray(evaluate(p, paths, k, s, f, res, robot, config, weights, temps)[0], np.float64)

    if grad is None:
        dt = paths.dtype
        grad = _surrogate_grad(jnp.asarray(u_host, dt), jnp.asarray(lo, dt), jnp.asarray(hi, dt),
                               _leaves_as(base, dt, (n,)), paths, k, s, f, res, _leaves_as(robot, dt, (n,)),
                               _leaves_as(weights, dt), _leaves_as(temps, dt), config)
    g = np.asarray(grad, np.float64)
    if g.shape != (n, len(TUNED)):
        raise ValueError(f"grad must have shape ({n}, {len(TUNED)}), got {g.shape}")
    eye = np.eye(len(TUNED)) * h
    fd = np.stack([(surr(u_host + eye[j]) - surr(u_host - eye[j])) / (2 * h) for j in range(len(TUNED))], axis=1)
    rel = np.abs(g - fd) / np.maximum(np.maximum(np.abs(g), np.abs(fd)), atol)
    at_end = (u_host <= U_MIN + 1e-9) | (u_host >= U_MAX - 1e-9)
    return {"grad": g, "fd": fd, "rel_err": rel, "at_end": at_end, "surrogate": surr(u_host)}


# --------------------------------------------------------------------------------------------
# Grid search
# --------------------------------------------------------------------------------------------


@functools.partial(jax.jit, static_argnames=("config", "chunk", "n_points"))
def _grid_program(paths, n_valid, starts, dist, res, robot, base, points, weights, *, config, chunk, n_points):
    """points f[C * chunk, K] (padded) -> objectives f[n_points, N]; one rollout_batch per chunk."""
    n = paths.shape[0]
    dtype = paths.dtype
    base = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, dtype), (n,)), base)
    rep = lambda x: jnp.tile(x, (chunk,) + (1,) * (x.ndim - 1))  # noqa: E731  robot r = c * N + i
    paths_r, n_valid_r, starts_r = rep(paths), rep(n_valid), rep(starts)
    base_r = jax.tree.map(rep, base)
    robot_r = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, dtype), (n * chunk,)), robot)

    def one(vals):  # [chunk, K]
        params = _replace(base_r, {name: jnp.repeat(vals[:, k], n) for k, name in enumerate(TUNED)})
        _, met = rollout_batch(paths_r, n_valid_r, starts_r, params, robot_r, config, dist, res)
        return objective(met, params, config, weights), met

    objs, mets = jax.lax.map(one, points.reshape(-1, chunk, points.shape[-1]))
    objs = objs.reshape(-1, n)[:n_points]
    mets = jax.tree.map(lambda x: x.reshape(-1, n)[:n_points], mets)  # [G, N]
    idx = jnp.argmin(jnp.where(jnp.isnan(objs), jnp.inf, objs), axis=0).astype(jnp.int32)
    best = points[:n_points][idx]  # [N, K]
    params = _replace(base, {name: best[:, k] for k, name in enumerate(TUNED)})
    at = lambda x: jnp.take_along_axis(x, idx[None], axis=0)[0]  # noqa: E731
    return GridResult(params=params, objective=at(objs), index=idx, objectives=objs, points=points[:n_points],
                      metrics=jax.tree.map(at, mets))


def grid_points(grid: dict) -> np.ndarray:
    """The Cartesian product of ``grid`` (name -> values, every TUNED name) as f64[G, K], columns in
    TUNED order, the last name varying fastest."""
    if set(grid) != set(TUNED):
        raise ValueError(f"grid must name exactly {TUNED}, got {tuple(grid)}")
    axes = []
    for name in TUNED:
        v = np.asarray(grid[name], np.float64).reshape(-1)
        if v.size < 1 or not np.all(np.isfinite(v)):
            raise ValueError(f"grid[{name!r}] must be one or more finite numbers, got {grid[name]!r}")
        axes.append(v)
    return np.asarray(list(itertools.product(*axes)), np.float64).reshape(-1, len(TUNED))


def grid_search(
    paths_m,
    n_valid,
    starts,
    distance_px,
    resolution_m,
    robot: DiffDrive = DiffDrive(),
    config: PursuitConfig = PursuitConfig(horizon=1000, regulated=True),
    grid: dict | None = None,
    *,
    base: PursuitParams = PursuitParams(),
    weights: ObjectiveWeights = ObjectiveWeights(),
    chunk: int = 16,
) -> GridResult:
    """The true objective of every grid point on every path, one batched call; the best per path.

    Each chunk of ``chunk`` grid points is one ``rollout_batch`` of N x chunk robots with
    per-robot parameters (``lax.map`` over the chunks), so memory stays at N x chunk rollouts.

    Args:
        paths_m, n_valid, starts, distance_px, resolution_m, robot, config: as :func:`tune`.
        grid: name -> values for every TUNED name (e.g. from :func:`grid_for_budget`); each
            value must be valid for ``PursuitParams`` (lookahead and speed > 0, gains >= 0).
        base: the untuned fields (max omega, goal radius, ...).
        weights: :class:`ObjectiveWeights`.
        chunk: grid points per ``rollout_batch`` (>= 1, static).

    Returns:
        :class:`GridResult`; ties go to the first grid point.
    """
    if grid is None:
        raise ValueError("grid_search needs grid= (name -> values), e.g. grid_for_budget(...)")
    check_int("grid_search", "chunk", chunk, lo=1)
    if not isinstance(base, PursuitParams):
        raise ValueError(f"base must be a PursuitParams, got {type(base).__name__}")
    if not isinstance(weights, ObjectiveWeights):
        raise ValueError(f"weights must be an ObjectiveWeights, got {type(weights).__name__}")
    paths, k, s, f, res = _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config)
    pts = grid_points(grid)
    for j, name in enumerate(TUNED):  # PursuitParams' own ranges
        positive = name in ("lookahead_m", "v_m_s")
        check_range("grid", name, pts[:, j], 0.0, lo_open=positive)
    for fld in dataclasses.fields(base):
        if np.asarray(getattr(base, fld.name)).shape not in ((), (paths.shape[0],)):
            raise ValueError(f"base.{fld.name} must be a number or have shape ({paths.shape[0]},)")
    g = pts.shape[0]
    chunk = min(int(chunk), g)
    padded = np.concatenate([pts, np.repeat(pts[-1:], (-g) % chunk, axis=0)])
    dt, n = paths.dtype, paths.shape[0]
    return _grid_program(paths, k, s, f, res, _leaves_as(robot, dt), _leaves_as(base, dt, (n,)),
                         jnp.asarray(padded, dt), _leaves_as(weights, dt), config=config, chunk=chunk, n_points=g)


def grid_for_budget(budget_s: float, seconds_per_point: float, boxes: dict | None = None, *,
                    robot: DiffDrive = DiffDrive(), min_values: int = 2,
                    order: tuple[str, ...] = TUNED) -> dict[str, np.ndarray]:
    """The largest evenly spaced grid over the boxes that fits ``budget_s``.

    Starts from ``min_values`` values per name (box ends included) and adds one value at a time
    to the name with the fewest (ties: first in ``order``) whose extra value keeps G x
    ``seconds_per_point`` within the budget, until no name's does. If even the start does not
    fit, names at the end of ``order`` drop to one value (their box's middle) first.

    Args:
        budget_s: wall-time budget [s] (> 0).
        seconds_per_point: measured wall time of one grid point over all paths [s] (> 0), e.g.
            a probe ``grid_search`` after its compile, divided by its G.
        boxes: as :func:`tune`'s (default :func:`default_boxes` (robot)).
        min_values: values per name to start from (>= 1).
        order: TUNED names, most important first.

    Returns:
        name -> f64 values; G = product of their lengths.
    """
    check_range("grid_for_budget", "budget_s", budget_s, 0.0, lo_open=True)
    check_range("grid_for_budget", "seconds_per_point", seconds_per_point, 0.0, lo_open=True)
    check_int("grid_for_budget", "min_values", min_values, lo=1)
    if sorted(order) != sorted(TUNED):
        raise ValueError(f"order must be a permutation of {TUNED}, got {order!r}")
    lo, hi = _check_boxes(boxes, robot)
    max_points = max(int(budget_s / seconds_per_point), 1)
    counts = {name: min_values for name in order}
    for name in reversed(order):
        if math.prod(counts.values()) <= max_points:
            break
        counts[name] = 1
    while True:  # one more value for the name with the fewest that still fits; stop when none does
        for name in sorted(order, key=lambda nm: (counts[nm], order.index(nm))):
            trial = dict(counts, **{name: counts[name] + 1})
            if math.prod(trial.values()) <= max_points:
                counts = trial
                break
        else:
            break
    out = {}
    for j, name in enumerate(TUNED):
        c = counts[name]
        out[name] = np.array([0.5 * (lo[j] + hi[j])]) if c == 1 else np.linspace(lo[j], hi[j], c)
    return out


# --------------------------------------------------------------------------------------------
# One path in pixels
# --------------------------------------------------------------------------------------------


def tune_for_path(
    waypoints_px,
    occupancy_map: maps_lib.OccupancyMap,
    *,
    robot: DiffDrive = DiffDrive(),
    resolution_m: float | None = None,
    start_pose=None,
    init: PursuitParams = PursuitParams(),
    dt: float = 0.1,
    horizon: int | None = None,
    steps: int = 100,
    learning_rate: float = 0.1,
    weights: ObjectiveWeights = ObjectiveWeights(),
    temps: Temperatures = Temperatures(),
    boxes: dict | None = None,
    extra_starts=DEFAULT_STARTS,
) -> PursuitParams:
    """Tunes the controller for one path given in pixels, as :func:`following.follow` takes it.

    Follow the result with a regulated config, e.g. ``follow(path, m, params=tuned,
    config=PursuitConfig(horizon=..., regulated=True, ...))``: ``follow``'s default config is not
    regulated and would ignore the three gains.

    Args:
        waypoints_px: f[m, 2] (x = column, y = row) pixels; rows with a NaN are dropped, as
            ``follow`` drops them.
        occupancy_map: the :class:`maps.OccupancyMap` (clearance).
        robot: the robot.
        resolution_m: metres per pixel; default the map's.
        start_pose: (x px, y px, theta rad); default the first waypoint facing the second.
        init: the start (scalar leaves; default 0.5 m lookahead, 0.3 m/s, regulation off).
        dt: time step [s]; horizon: steps (default :func:`tuning_horizon` of the path at init's speed).
        steps, learning_rate, weights, temps, boxes: as :func:`tune`.
        extra_starts: as :func:`tune`'s, default ``DEFAULT_STARTS``; dict values are clipped
            into the boxes.

    Returns:
        ``init`` with the TUNED fields replaced by the tuned values (Python floats); ``init`` itself
        when no iterate beat it.
    """
    if not isinstance(occupancy_map, maps_lib.OccupancyMap):
        raise ValueError(f"occupancy_map must be an OccupancyMap, got {type(occupancy_map).__name__}")
    res = occupancy_map.resolution_m if resolution_m is None else resolution_m
    check_range("tune_for_path", "resolution_m", res, 0.0, lo_open=True)
    res = float(res)
    check_range("tune_for_path", "dt", dt, 0.0, lo_open=True)
    check_int("tune_for_path", "steps", steps, lo=1)
    check_range("tune_for_path", "learning_rate", learning_rate, 0.0, lo_open=True)
    if not isinstance(init, PursuitParams):
        raise ValueError(f"init must be a PursuitParams, got {type(init).__name__}")
    wp = np.asarray(waypoints_px, dtype=np.float64) if np.size(waypoints_px) else np.zeros((0, 2))
    if wp.ndim != 2 or wp.shape[1] != 2:
        raise ValueError(f"waypoints_px must be an [m, 2] array of (x, y) pixels, got shape {wp.shape}")
    clean = wp[~np.isnan(wp).any(axis=1)]
    if len(clean) < 2:
        raise ValueError(f"waypoints_px needs at least two waypoints without NaN, got {len(clean)} "
                         f"(from shape {wp.shape})")
    if start_pose is None:
        start_pose = (clean[0, 0], clean[0, 1], math.atan2(clean[1, 1] - clean[0, 1], clean[1, 0] - clean[0, 0]))
    sp = np.asarray(start_pose, dtype=np.float64).reshape(-1)
    if sp.shape != (3,) or not np.all(np.isfinite(sp)):
        raise ValueError(f"start_pose must be three finite numbers (x px, y px, theta rad), got {start_pose!r}")
    start_m = np.array([sp[0] * res, sp[1] * res, sp[2]])
    m = max(4, 1 << (len(clean) - 1).bit_length())
    if horizon is None:
        horizon = tuning_horizon(float(np.sum(np.hypot(*(clean[1:] - clean[:-1]).T))) * res,
                                 float(np.max(np.asarray(init.v_m_s))), float(dt))
    config = PursuitConfig(horizon=horizon, dt=float(dt), regulated=True, max_waypoints=m)
    wp_m = validate_path(clean * res, start_m, config=config, map_shape=occupancy_map.shape, resolution_m=res)
    padded, n = pad_path(wp_m, m)
    dist = maps_lib.distance_field_px(occupancy_map.occupied)
    lo, hi = _check_boxes(boxes, robot)
    if isinstance(extra_starts, dict):
        extra_starts = (extra_starts,)
    clipped = tuple(clip_start(st, lo, hi) if isinstance(st, dict) else st for st in extra_starts)
    out = tune(padded[None], n[None], start_m[None].astype(np.float32), dist, np.float32(res), robot, config, init,
               steps=steps, learning_rate=learning_rate, weights=weights, temps=temps, boxes=boxes,
               extra_starts=clipped)
    tuned = jax.device_get(out.params)
    return dataclasses.replace(init, **{name: float(np.asarray(getattr(tuned, name))[0]) for name in TUNED})
