"""Grid search over the pursuit parameters, chunked, in one program."""
from __future__ import annotations

import dataclasses
import functools
import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np

from ...util import check_int, check_range, check_type
from ..kinematics import DiffDrive
from ..rollouts import rollout_batch
from ..types import PursuitConfig, PursuitParams
from .boxes import _check_boxes, _check_inputs, _replace
from .objectives import _leaves_as, objective
from .types import TUNED, GridResult, ObjectiveWeights

__all__ = ["grid_for_budget", "grid_points", "grid_search"]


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
    check_type(base, PursuitParams, "base must be a PursuitParams")
    check_type(weights, ObjectiveWeights, "weights must be an ObjectiveWeights")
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
