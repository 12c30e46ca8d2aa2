"""Controller tuning: pure pursuit gains by gradient (``optax.adam`` through the rollout) or by grid.

:func:`tune` fits the five numbers of ``TUNED`` (lookahead, speed, three regulation gains of Macenski
et al., Autonomous Robots 47, 2023) per path on a smooth :func:`surrogate` of the true :func:`objective`
(seconds) and keeps each path's best iterate by the objective; :func:`grid_search` is the baseline.
Shapes: N paths, M = ``config.max_waypoints``, T = ``config.horizon``, G grid points, K = len(TUNED) = 5.

Objective, surrogate, starts and boxes: docs/design/following.md, "Controller tuning".
"""
from __future__ import annotations

import dataclasses
import math

import jax
import numpy as np

from ... import maps as maps_lib
from ...util import check_int, check_range, check_type
from ..kinematics import DiffDrive
from ..paths import pad_path, validate_path
from ..types import PursuitConfig, PursuitParams
from .boxes import _check_boxes, clip_start
from .gradient import tune, tuning_horizon
from .types import DEFAULT_STARTS, TUNED, ObjectiveWeights, Temperatures

__all__ = ["tune_for_path"]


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
    """Tunes the controller for one path given in pixels, as :func:`pipeline.follow` takes it.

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
    check_type(occupancy_map, maps_lib.OccupancyMap, "occupancy_map must be an OccupancyMap")
    res = occupancy_map.resolution_m if resolution_m is None else resolution_m
    check_range("tune_for_path", "resolution_m", res, 0.0, lo_open=True)
    res = float(res)
    check_range("tune_for_path", "dt", dt, 0.0, lo_open=True)
    check_int("tune_for_path", "steps", steps, lo=1)
    check_range("tune_for_path", "learning_rate", learning_rate, 0.0, lo_open=True)
    check_type(init, PursuitParams, "init must be a PursuitParams")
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
