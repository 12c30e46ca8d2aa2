"""The notebook-level path following API: ``follow(plan_result)`` -> :class:`FollowResult`.

>>> from fuzzy_acs_jax import plan, follow
>>> p = plan(optimal=True)
>>> f = follow(p)            # pure pursuit on the 40 cm thesis robot, the built-in map
>>> f.plot("follow.png")

Pixels in, pixels out: waypoints and the trajectory are pixels (x = column, y = row) of the map;
the kinematics and the controller run in metres (pixels x the map's resolution; docs/thesis.md 1.8).
The default lookahead is 0.2 m, not MATLAB's 0.5 m: ``experiments/study_lookahead.py`` shows
that on the built-in map the 40 cm robot following the optimal path cuts the corners into the
obstacles with lookaheads of 0.3 m and more.
"""
from __future__ import annotations

import dataclasses
import math
import os
import time

import jax
import numpy as np

from .. import maps as maps_lib
from ..graph import EXACT_SCALE, geometry, segments_feasible
from ..pursuit import (
    FOLLOW_DEFAULTS,
    THESIS_PURSUIT,
    DiffDrive,
    PursuitConfig,
    PursuitParams,
    horizon_for,
    pad_path,
    regulation_on,
    rollout,
    validate_path,
)
from ..util import check_bool, check_range, check_type, finite_or_none
from .results import FollowResult, PlanResult

__all__ = ["follow", "check_segments"]


def check_segments(waypoints_px, inflated: np.ndarray, radius_px: float, contact: str = "forbidden") -> None:
    """Raises ``ValueError`` naming the first waypoint segment that breaks the planner's collision
    rule (with the contact convention ``contact``) on ``inflated``.

    Waypoints are snapped to the 1/64 px grid on which the rule is exact (lattice points are
    integers; refined any-angle points lie on that grid, :mod:`fuzzy_acs_jax.refine`), which also
    undoes a metres round trip's rounding; integer paths use ``problem.segment_feasible``, others
    ``graph.segments_feasible``."""

    geometry.check_contact(contact, "check_segments")
    snapped = np.rint(np.asarray(waypoints_px, dtype=np.float64) * EXACT_SCALE) / EXACT_SCALE
    pts = np.rint(snapped).astype(np.int64)
    exact = None if np.all(snapped == pts) else segments_feasible(inflated, snapped[:-1], snapped[1:], contact)
    for i in range(len(pts) - 1):
        p, q = (int(pts[i, 0]), int(pts[i, 1])), (int(pts[i + 1, 0]), int(pts[i + 1, 1]))
        if exact is not None:
            p, q = tuple(float(v) for v in snapped[i]), tuple(float(v) for v in snapped[i + 1])
        if not (geometry.segment_feasible(inflated, p, q, contact) if exact is None else bool(exact[i])):
            rule = "" if contact == "forbidden" else " (contact allowed: it crosses a blocked square or squeezes " \
                "between two)"
            raise ValueError(
                f"waypoint segment {i} from {p} to {q} px crosses an obstacle of the map inflated by "
                f"the robot radius ({radius_px:g} px){rule} or leaves the map; pass allow_collisions=True "
                "to follow it anyway")


def _resolve_config(config, clean, res, params, dt, horizon, mode, integrator, regulated) -> PursuitConfig:
    """The config ``follow`` runs: ``config`` itself (explicit values must agree with it), or
    one built from dt / horizon / mode / integrator / regulated and ``FOLLOW_DEFAULTS``."""
    given = {"dt": dt, "horizon": horizon, "mode": mode, "integrator": integrator, "regulated": regulated}
    if config is not None:
        for name, value in given.items():
            if value is not None and value != getattr(config, name):
                raise ValueError(f"follow got {name}={value!r} and a config with {name}="
                                 f"{getattr(config, name)!r}: pass one or the other")
        return config
    dt = FOLLOW_DEFAULTS["dt"] if dt is None else dt
    check_range("follow", "dt", dt, 0.0, lo_open=True)
    if regulated is None:
        regulated = regulation_on(params)
    check_bool("follow", "regulated", regulated)
    return PursuitConfig(horizon=horizon or horizon_for(clean, res, params, float(dt), regulated), dt=float(dt),
                         mode=FOLLOW_DEFAULTS["mode"] if mode is None else mode,
                         integrator=FOLLOW_DEFAULTS["integrator"] if integrator is None else integrator,
                         regulated=regulated, max_waypoints=max(32, 1 << max(len(clean) - 1, 1).bit_length()))


def _resolve_contact(path, contact) -> str:
    """The contact convention ``follow`` checks segments with (see its ``contact`` argument)."""
    planned = path.problem.contact if isinstance(path, PlanResult) else None
    if contact is None:
        return planned or "forbidden"
    geometry.check_contact(contact, "follow")
    if planned is not None and contact != planned:
        raise ValueError(f"follow got contact={contact!r} but the plan was made with contact={planned!r}: "
                         "leave contact out to check the path with the plan's own convention")
    return contact


def _path_and_map(path, occupancy, robot):
    """(waypoints px, the map, the inflated map for the collision check, its radius px, plan)."""
    plan_res = path if isinstance(path, PlanResult) else None
    if plan_res is not None:
        if not plan_res.success:
            raise ValueError(f"the plan has no path to follow: {plan_res.reason}")
        waypoints = np.asarray(plan_res.waypoints, dtype=np.float64)
    elif isinstance(path, (str, os.PathLike)):
        raise TypeError(f"follow(path={os.fspath(path)!r}): path must be a PlanResult or an [m, 2] array of "
                        "(x, y) pixels; for a plan file use 'fuzzy-acs follow --waypoints FILE'")
    else:
        waypoints = np.asarray(path, dtype=np.float64)
        if waypoints.size == 0 or (waypoints.ndim == 2 and np.isnan(waypoints).any(axis=1).all()):
            raise ValueError("the plan has no path to follow: the waypoint list is empty "
                             f"(shape {waypoints.shape}, NaN rows dropped)")
    own_map = plan_res is not None and (occupancy is None or occupancy is plan_res.problem.map)
    if own_map:
        occupancy = plan_res.problem.map
    if occupancy is None:
        occupancy = maps_lib.builtin_map()
    check_type(occupancy, maps_lib.OccupancyMap, "occupancy must be an OccupancyMap")
    if waypoints.ndim != 2 or waypoints.shape[-1] != 2:
        raise ValueError(f"waypoints must be an [m, 2] array of (x, y) pixels, got shape {waypoints.shape}")
    if own_map:
        return waypoints, occupancy, plan_res.problem.inflated, float(plan_res.problem.robot_radius), plan_res
    radius_px = round(float(robot.footprint_radius_m) / occupancy.resolution_m, 9)
    return waypoints, occupancy, maps_lib.inflate(occupancy.occupied, radius_px), radius_px, plan_res


def follow(
    path,
    occupancy: maps_lib.OccupancyMap | None = None,
    *,
    start_pose=None,
    params: PursuitParams = THESIS_PURSUIT,
    robot: DiffDrive = DiffDrive(),
    config: PursuitConfig | None = None,
    dt: float | None = None,
    horizon: int | None = None,
    mode: str | None = None,
    integrator: str | None = None,
    regulated: bool | None = None,
    allow_collisions: bool = False,
    contact: str | None = None,
) -> FollowResult:
    """Follows a planned path with pure pursuit on the differential-drive robot.

    Args:
      path: a :class:`pipeline.PlanResult` (its waypoints and map), or waypoints float [m, 2] in
        pixels (then ``occupancy`` is needed for clearance and collision; default the built-in map).
      occupancy: the map (default: the plan's).
      start_pose: (x px, y px, theta rad); default the first waypoint facing the second.
      params, robot: controller numbers and robot (metres, seconds).
      config: :class:`controller.PursuitConfig`. When given, ``dt``, ``horizon``, ``mode``,
        ``integrator`` and ``regulated`` must be left out (None) or equal its values. When None,
        one is made from ``dt`` (default 0.1 s, MATLAB's), ``horizon`` (default three times the
        path's driving time, at most 0.3 m/s when regulated, at least 1000 steps), ``mode`` (default ``"matlab"``),
        ``integrator`` (default ``"exact"``) and ``regulated`` (default: on exactly when
        ``params`` switch a regulation term on, :func:`pursuit.regulation_on`, so a tuned or
        ``NAVIGATE_PURSUIT`` controller is driven as tuned), padded to the path's length.
      allow_collisions: follow waypoints whose segments break the planner's collision rule on
        the map inflated by the robot radius (the plan's own inflated map for a PlanResult on its
        map, else ``robot.footprint_radius_m``); by default that is an error naming the segment.
      contact: the contact convention of that check (``"forbidden"`` or ``"allowed"``, see
        :func:`graph.build_problem`). Default (None): the one the plan was made with
        (``plan.problem.contact``) for a PlanResult; ``"forbidden"`` for bare waypoints, which do
        not say how they were planned. A PlanResult checked with another convention than its own
        is an error (a stricter check would reject the plan's own corner contacts, a looser one
        would pass moves the planner never allowed).
    Returns:
      :class:`FollowResult`. A path that cannot be followed is an error naming the value; a
      robot that does not reach the goal is a result (``reached = False``).
    """
    check_bool("follow", "allow_collisions", allow_collisions)
    contact = _resolve_contact(path, contact)
    waypoints, occupancy, inflated, radius_px, plan_res = _path_and_map(path, occupancy, robot)
    res = occupancy.resolution_m
    clean = waypoints[~np.isnan(waypoints).any(axis=1)]
    config = _resolve_config(config, clean, res, params, dt, horizon, mode, integrator, regulated)
    if start_pose is None:
        if len(clean) < 2:
            raise ValueError(f"start_pose is required with fewer than two waypoints (got {len(clean)} after dropping NaN rows)")
        start_pose = (clean[0, 0], clean[0, 1], math.atan2(clean[1, 1] - clean[0, 1], clean[1, 0] - clean[0, 0]))
    start_pose = tuple(float(v) for v in start_pose)
    if len(start_pose) != 3 or not all(math.isfinite(v) for v in start_pose):
        raise ValueError(f"start_pose must be three finite numbers (x px, y px, theta rad), got {start_pose}")
    start_m = np.array([start_pose[0] * res, start_pose[1] * res, start_pose[2]], dtype=np.float64)
    wp_m = validate_path(clean * res, start_m, config=config, map_shape=occupancy.shape, resolution_m=res)
    if not allow_collisions:
        check_segments(wp_m / res, inflated, radius_px, contact)
    padded, n = pad_path(wp_m, config.max_waypoints)
    t = time.perf_counter()
    dist = maps_lib.distance_field_px(occupancy.occupied)
    prep = time.perf_counter() - t
    t = time.perf_counter()
    traj, met = rollout(padded, n, start_m.astype(np.float32), params, robot, config, dist, np.float32(res))
    traj, met = jax.device_get(jax.block_until_ready((traj, met)))
    run = time.perf_counter() - t
    steps = int(met.steps)
    poses = np.asarray(traj.poses[:steps], dtype=np.float64)
    poses_px = np.column_stack([poses[:, 0] / res, poses[:, 1] / res, poses[:, 2]])
    metrics = {f.name: (bool(getattr(met, f.name)) if np.asarray(getattr(met, f.name)).dtype == bool
                        else int(getattr(met, f.name)) if f.name == "steps" else finite_or_none(getattr(met, f.name)))
               for f in dataclasses.fields(met)}
    return FollowResult(
        waypoints_px=clean, poses_px=poses_px, times_s=config.dt * np.arange(1, steps + 1),
        commands=np.asarray(traj.commands[:steps]), wheel_speeds=np.asarray(traj.wheel_speeds[:steps]),
        metrics=metrics, start_pose_px=start_pose, map=occupancy, params=params, robot=robot, config=config,
        plan=plan_res, timing={**({} if plan_res is None else {f"plan_{k}": v for k, v in plan_res.timing.items()}),
                               "distance_field_s": prep, "compile_and_run_s": run})
