"""Waypoint paths for the follower: checks, padding, the horizon, the thesis robot's defaults."""
from __future__ import annotations

import math

import numpy as np

from ..util import check_range
from .types import PursuitConfig, PursuitParams

__all__ = ["NAVIGATE_PURSUIT", "THESIS_PURSUIT", "regulation_on", "horizon_for", "validate_path", "pad_path", "FOLLOW_DEFAULTS"]


#: What ``follow`` uses for dt, mode and integrator when neither they nor a config are given.
FOLLOW_DEFAULTS = {"dt": 0.1, "mode": "matlab", "integrator": "exact"}

#: Controller defaults for the thesis robot (see the module docstring and the lookahead study).
THESIS_PURSUIT = PursuitParams(lookahead_m=0.2, v_m_s=0.3, max_omega=2.0, goal_radius_m=0.1)

#: The highest speed :func:`horizon_for` sizes a regulated rollout for [m/s].
REGULATED_HORIZON_V_M_S = 0.3

#: ``navigate``'s controller (a project choice; with ``regulated=True``): Regulated Pure Pursuit
#: (Macenski et al. 2023, Nav2) at a 0.15 m lookahead and the drive's top speed of 1 m/s, slowing
#: on turns tighter than 0.5 m (v *= R / 0.5 m), turning on the spot beyond 45 degrees (0.785
#: rad), at most 3 rad/s. Chosen by ``experiments/navigate_controller.py`` over a grid of 1280
#: settings on the safe preset's paths for query seed 1 of the five maps of
#: ``experiments/navigation.py`` (docs/results/navigate_controller.md): every run reached the goal
#: without a collision, then the largest 10th-percentile clearance, then the shortest median time.
#: ``navigation.py`` reports it on query seed 0 (disjoint).
NAVIGATE_PURSUIT = PursuitParams(lookahead_m=0.15, v_m_s=1.0, max_omega=3.0, goal_radius_m=0.1,
                                 curvature_slowdown_radius_m=0.5, rotate_threshold_rad=0.785)


def regulation_on(params: PursuitParams) -> bool:
    """True when ``params`` switch on a Regulated Pure Pursuit term (lookahead gain, curvature or
    approach slow-down, a finite rotate threshold), which only a ``regulated`` config applies.
    Concrete (host) values; leaves with several entries count when any entry does."""
    on = [params.lookahead_gain_s, params.curvature_slowdown_radius_m, params.approach_slowdown_dist_m]
    return bool(any(np.any(np.asarray(v) > 0) for v in on) or np.any(np.isfinite(params.rotate_threshold_rad)))


def horizon_for(waypoints_px, resolution_m: float, params: PursuitParams, dt: float, regulated: bool = False) -> int:
    """Steps enough to drive the path three times over at the commanded speed (>= 1000).

    ``regulated``: the controller slows on turns and near the goal, so the speed is taken as at
    most ``REGULATED_HORIZON_V_M_S`` (the thesis robot's 0.3 m/s)."""
    w = np.asarray(waypoints_px, dtype=np.float64)
    length_m = float(np.sum(np.hypot(*(w[1:] - w[:-1]).T))) * resolution_m if len(w) > 1 else 0.0
    v = min(float(params.v_m_s), REGULATED_HORIZON_V_M_S) if regulated else float(params.v_m_s)
    return max(1000, int(math.ceil(3.0 * length_m / (v * dt))) + 100)


def validate_path(waypoints, start_pose=None, *, config: PursuitConfig | None = None,
                  map_shape: tuple[int, int] | None = None, resolution_m: float | None = None) -> np.ndarray:
    """Checks a path [m]; raises ``ValueError`` naming the bad value.

    Rows with a NaN are dropped (as MATLAB's PurePursuit drops them). A single remaining waypoint
    means "drive to it" (MATLAB steers straight at it): the start position is prepended, giving
    [start, waypoint]. Controller and robot numbers check themselves on construction
    (``PursuitParams``, ``DiffDrive``). Not reaching the goal is a result, not checked here.

    Args:
        waypoints: array-like [N, 2] [m].
        start_pose: optional [3] (x [m], y [m], theta [rad]); needed for a single waypoint.
        config: optional; the waypoint count must not exceed ``config.max_waypoints``.
        map_shape: optional (H, W); with ``resolution_m`` every waypoint and the start must lie
            inside the map, [-0.5, W - 0.5] x [-0.5, H - 0.5] px.
        resolution_m: metres per pixel (> 0), with ``map_shape``.

    Returns:
        f64[N', 2] the cleaned path (N' >= 2).
    """
    wp = np.asarray(waypoints, dtype=np.float64)
    if wp.ndim == 1 and wp.shape[0] == 2:
        wp = wp[None, :]
    if wp.ndim != 2 or wp.shape[1] != 2:
        raise ValueError(f"waypoints must have shape (N, 2), got shape {wp.shape}")
    wp = wp[~np.isnan(wp).any(axis=1)]
    if not np.all(np.isfinite(wp)):
        raise ValueError(f"waypoints must be finite, got {wp[~np.isfinite(wp).all(axis=1)]}")
    start = None
    if start_pose is not None:
        start = np.asarray(start_pose, dtype=np.float64).reshape(-1)
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise ValueError(f"start_pose must be 3 finite numbers (x, y, theta), got {start_pose!r}")
    if wp.shape[0] == 1:
        if start is None:
            raise ValueError(f"a single waypoint {wp[0].tolist()} means 'drive to it': pass start_pose "
                             "so it can be prepended")
        wp = np.concatenate([start[None, :2], wp], axis=0)
    if wp.shape[0] < 2:
        raise ValueError(f"the path needs at least one waypoint after dropping NaN rows, got {wp.shape[0]} "
                         f"(from input of shape {np.shape(waypoints)})")
    if config is not None and wp.shape[0] > config.max_waypoints:
        raise ValueError(f"path has {wp.shape[0]} waypoints, more than max_waypoints={config.max_waypoints}")
    if map_shape is not None:
        if resolution_m is None:
            raise ValueError("resolution_m is required with map_shape")
        check_range("validate_path", "resolution_m", resolution_m, 0.0, lo_open=True)
        h, w = int(map_shape[0]), int(map_shape[1])
        pts = wp if start is None else np.concatenate([wp, start[None, :2]])
        px = pts / float(resolution_m)
        inside = (px[:, 0] >= -0.5) & (px[:, 0] <= w - 0.5) & (px[:, 1] >= -0.5) & (px[:, 1] <= h - 0.5)
        if not inside.all():
            i = int(np.nonzero(~inside)[0][0])
            what = "start_pose" if i == len(wp) else f"waypoint {i} ="
            raise ValueError(f"{what} {pts[i].tolist()} m ({px[i].tolist()} px) lies outside the "
                             f"{w} x {h} px map at resolution_m={resolution_m}")
    return wp


def pad_path(waypoints, max_waypoints: int) -> tuple[np.ndarray, np.ndarray]:
    """Pads a cleaned path [N, 2] (no NaN, N <= M) to M rows by repeating its last waypoint,
    so that no NaN ever enters a gradient. Returns (f32[M, 2] [m], int32[] N)."""
    wp = np.asarray(waypoints, dtype=np.float32)
    n = wp.shape[0]
    if n > max_waypoints:
        raise ValueError(f"path has {n} waypoints, more than max_waypoints={max_waypoints}")
    if n == 0:
        raise ValueError("cannot pad an empty path")
    out = np.empty((max_waypoints, 2), np.float32)
    out[:n] = wp
    out[n:] = wp[-1]
    return out, np.asarray(n, np.int32)
