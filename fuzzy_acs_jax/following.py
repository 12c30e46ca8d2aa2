"""The notebook-level path following API: ``follow(plan_result)`` -> :class:`FollowResult`.

>>> from fuzzy_acs_jax import plan, follow
>>> p = plan(optimal=True)
>>> f = follow(p)            # pure pursuit on the 40 cm thesis robot, the built-in map
>>> f.plot("follow.png")

Pixels in, pixels out: waypoints and the trajectory are pixels (x = column, y = row) of the map;
the kinematics and the controller run in metres (pixels x the map's resolution; NOTES.md 1.8).
The default lookahead is 0.2 m, not MATLAB's 0.5 m: ``experiments/study_lookahead.py`` shows
that on the built-in map the 40 cm robot following the optimal path cuts the corners into the
obstacles with lookaheads of 0.3 m and more.
"""
from __future__ import annotations

import dataclasses
import math
import time

import jax
import numpy as np

from . import maps as maps_lib
from . import problem
from .controller import PursuitConfig, PursuitParams
from .io import finite_or_none, provenance, versions, write_json_atomic
from .kinematics import DiffDrive
from .planner import PlanResult, scale_text
from .rollout import rollout
from .validation import check_bool, check_range

__all__ = ["FollowResult", "follow", "THESIS_PURSUIT", "horizon_for", "validate_path", "pad_path",
           "check_segments", "FOLLOW_DEFAULTS"]

#: What ``follow`` uses for dt, mode and integrator when neither they nor a config are given.
FOLLOW_DEFAULTS = {"dt": 0.1, "mode": "matlab", "integrator": "exact"}

#: Controller defaults for the thesis robot (see the module docstring and the lookahead study).
THESIS_PURSUIT = PursuitParams(lookahead_m=0.2, v_m_s=0.3, max_omega=2.0, goal_radius_m=0.1)


def horizon_for(waypoints_px, resolution_m: float, params: PursuitParams, dt: float) -> int:
    """Steps enough to drive the path three times over at the commanded speed (>= 1000)."""
    w = np.asarray(waypoints_px, dtype=np.float64)
    length_m = float(np.sum(np.hypot(*(w[1:] - w[:-1]).T))) * resolution_m if len(w) > 1 else 0.0
    return max(1000, int(math.ceil(3.0 * length_m / (float(params.v_m_s) * dt))) + 100)


@dataclasses.dataclass(frozen=True, eq=False)
class FollowResult:
    """One rollout on the host.

    Attributes:
      waypoints_px: float [m, 2] the followed path, pixels.
      poses_px: float [steps, 3] (x px, y px, theta rad) after each driven step, until the goal.
      times_s: float [steps] time of each pose.
      commands: float [steps, 2] applied (v m/s, omega rad/s).
      wheel_speeds: float [steps, 2] (left, right) rad/s.
      metrics: dict of the rollout metrics (metres, seconds; None where undefined).
      start_pose_px: (x, y, theta).
    """

    waypoints_px: np.ndarray
    poses_px: np.ndarray
    times_s: np.ndarray
    commands: np.ndarray
    wheel_speeds: np.ndarray
    metrics: dict
    start_pose_px: tuple
    map: maps_lib.OccupancyMap
    params: PursuitParams
    robot: DiffDrive
    config: PursuitConfig
    plan: PlanResult | None
    timing: dict

    @property
    def reached(self) -> bool:
        return bool(self.metrics["reached"])

    @property
    def collided(self) -> bool:
        return bool(self.metrics["collided"])

    def summary(self) -> str:
        """The one human line the CLI prints: the verdict, the numbers, the map's resolution and
        the robot's footprint radius."""
        m = self.metrics
        state = "reached the goal" if m["reached"] else "did not reach the goal within the horizon"
        clear = m["min_clearance_m"]
        ctext = "" if clear is None else f", min clearance {100 * clear:.1f} cm{' (COLLISION)' if m['collided'] else ''}"
        t = "" if m["time_to_goal_s"] is None else f" in {m['time_to_goal_s']:.1f} s"
        res = self.map.resolution_m
        return (f"robot {state}{t}, driven {m['executed_length_m']:.2f} m, max cross-track "
                f"{100 * m['cross_track_max_m']:.1f} cm{ctext}, at "
                f"{scale_text(res, float(self.robot.footprint_radius_m) / res)}")

    def to_json(self) -> dict:
        def fields(obj):
            return {f.name: (v if isinstance(v := getattr(obj, f.name), (str, bool, int)) else finite_or_none(v))
                    for f in dataclasses.fields(obj)}

        return {
            "reached": self.reached,
            "collided": self.collided,
            "metrics": self.metrics,
            "trajectory": np.asarray(self.poses_px).round(4).tolist(),
            "waypoints": np.asarray(self.waypoints_px).tolist(),
            "start_pose": list(self.start_pose_px),
            "resolution_m": self.map.resolution_m,
            "params": fields(self.params),
            "robot": fields(self.robot),
            "config": dataclasses.asdict(self.config),
            "plan": None if self.plan is None else {"length": self.plan.length, "seed": self.plan.seed,
                                                     "preset": self.plan.preset},
            "timing": dict(self.timing),
            "versions": versions(),
            "provenance": provenance(),
        }

    def save_json(self, path: str) -> None:
        write_json_atomic(path, self.to_json())

    def plot(self, path: str | None = None, **kwargs):
        from .plotting import plot_follow

        return plot_follow(self, path, **kwargs)

    def gif(self, path: str, **kwargs) -> None:
        from .plotting import animate_follow

        animate_follow(self, path, **kwargs)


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


def check_segments(waypoints_px, inflated: np.ndarray, radius_px: float, contact: str = "forbidden") -> None:
    """Raises ``ValueError`` naming the first waypoint segment that breaks the planner's collision
    rule (with the contact convention ``contact``) on ``inflated``.

    Waypoints are snapped to the 1/64 px grid on which the rule is exact (lattice points are
    integers; refined any-angle points lie on that grid, :mod:`fuzzy_acs_jax.refine`), which also
    undoes a metres round trip's rounding; integer paths use ``problem.segment_feasible``, others
    ``geometry.segments_feasible``."""
    from .geometry import EXACT_SCALE, segments_feasible

    problem.check_contact(contact, "check_segments")
    snapped = np.rint(np.asarray(waypoints_px, dtype=np.float64) * EXACT_SCALE) / EXACT_SCALE
    pts = np.rint(snapped).astype(np.int64)
    exact = None if np.all(snapped == pts) else segments_feasible(inflated, snapped[:-1], snapped[1:], contact)
    for i in range(len(pts) - 1):
        p, q = (int(pts[i, 0]), int(pts[i, 1])), (int(pts[i + 1, 0]), int(pts[i + 1, 1]))
        if exact is not None:
            p, q = tuple(float(v) for v in snapped[i]), tuple(float(v) for v in snapped[i + 1])
        if not (problem.segment_feasible(inflated, p, q, contact) if exact is None else bool(exact[i])):
            rule = "" if contact == "forbidden" else " (contact allowed: it crosses a blocked square or squeezes " \
                "between two)"
            raise ValueError(
                f"waypoint segment {i} from {p} to {q} px crosses an obstacle of the map inflated by "
                f"the robot radius ({radius_px:g} px){rule} or leaves the map; pass allow_collisions=True "
                "to follow it anyway")


def _resolve_config(config, clean, res, params, dt, horizon, mode, integrator) -> PursuitConfig:
    """The config ``follow`` runs: ``config`` itself (explicit values must agree with it), or
    one built from dt / horizon / mode / integrator and ``FOLLOW_DEFAULTS``."""
    given = {"dt": dt, "horizon": horizon, "mode": mode, "integrator": integrator}
    if config is not None:
        for name, value in given.items():
            if value is not None and value != getattr(config, name):
                raise ValueError(f"follow got {name}={value!r} and a config with {name}="
                                 f"{getattr(config, name)!r}: pass one or the other")
        return config
    dt = FOLLOW_DEFAULTS["dt"] if dt is None else dt
    check_range("follow", "dt", dt, 0.0, lo_open=True)
    return PursuitConfig(horizon=horizon or horizon_for(clean, res, params, float(dt)), dt=float(dt),
                         mode=FOLLOW_DEFAULTS["mode"] if mode is None else mode,
                         integrator=FOLLOW_DEFAULTS["integrator"] if integrator is None else integrator,
                         max_waypoints=max(32, 1 << max(len(clean) - 1, 1).bit_length()))


def _resolve_contact(path, contact) -> str:
    """The contact convention ``follow`` checks segments with (see its ``contact`` argument)."""
    planned = path.problem.contact if isinstance(path, PlanResult) else None
    if contact is None:
        return planned or "forbidden"
    problem.check_contact(contact, "follow")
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
    if not isinstance(occupancy, maps_lib.OccupancyMap):
        raise ValueError(f"occupancy must be an OccupancyMap, got {type(occupancy).__name__}")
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
    allow_collisions: bool = False,
    contact: str | None = None,
) -> FollowResult:
    """Follows a planned path with pure pursuit on the differential-drive robot.

    Args:
      path: a :class:`planner.PlanResult` (its waypoints and map), or waypoints float [m, 2] in
        pixels (then ``occupancy`` is needed for clearance and collision; default the built-in map).
      occupancy: the map (default: the plan's).
      start_pose: (x px, y px, theta rad); default the first waypoint facing the second.
      params, robot: controller numbers and robot (metres, seconds).
      config: :class:`controller.PursuitConfig`. When given, ``dt``, ``horizon``, ``mode`` and
        ``integrator`` must be left out (None) or equal its values. When None, one is made from
        ``dt`` (default 0.1 s, MATLAB's), ``horizon`` (default three times the path's driving
        time, at least 1000 steps), ``mode`` (default ``"matlab"``) and ``integrator`` (default
        ``"exact"``), padded to the path's length.
      allow_collisions: follow waypoints whose segments break the planner's collision rule on
        the map inflated by the robot radius (the plan's own inflated map for a PlanResult on its
        map, else ``robot.footprint_radius_m``); by default that is an error naming the segment.
      contact: the contact convention of that check (``"forbidden"`` or ``"allowed"``, see
        :func:`problem.build_problem`). Default (None): the one the plan was made with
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
    config = _resolve_config(config, clean, res, params, dt, horizon, mode, integrator)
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
