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
given in pixels, as :func:`pipeline.follow` takes it.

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
