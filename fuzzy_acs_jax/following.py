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
from .kinematics import DiffDrive
from .io import finite_or_none, versions, write_json_atomic
from .planner import PlanResult
from .pursuit import PursuitConfig, PursuitParams, distance_field_px, pad_path, rollout, validate_path

__all__ = ["FollowResult", "follow", "THESIS_PURSUIT", "horizon_for"]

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
        m = self.metrics
        state = "reached the goal" if m["reached"] else "did not reach the goal within the horizon"
        clear = m["min_clearance_m"]
        ctext = "" if clear is None else f", min clearance {100 * clear:.1f} cm{' (COLLISION)' if m['collided'] else ''}"
        t = "" if m["time_to_goal_s"] is None else f" in {m['time_to_goal_s']:.1f} s"
        return (f"robot {state}{t}, driven {m['executed_length_m']:.2f} m, max cross-track "
                f"{100 * m['cross_track_max_m']:.1f} cm{ctext}")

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
        }

    def save_json(self, path: str) -> None:
        write_json_atomic(path, self.to_json())

    def plot(self, path: str | None = None, **kwargs):
        from .plotting import plot_follow

        return plot_follow(self, path, **kwargs)

    def gif(self, path: str, **kwargs) -> None:
        from .plotting import animate_follow

        animate_follow(self, path, **kwargs)


def follow(
    path,
    occupancy: maps_lib.OccupancyMap | None = None,
    *,
    start_pose=None,
    params: PursuitParams = THESIS_PURSUIT,
    robot: DiffDrive = DiffDrive(),
    config: PursuitConfig | None = None,
    dt: float = 0.1,
    horizon: int | None = None,
    mode: str = "matlab",
    integrator: str = "exact",
) -> FollowResult:
    """Follows a planned path with pure pursuit on the differential-drive robot.

    Args:
      path: a :class:`planner.PlanResult` (its waypoints and map), or waypoints float [m, 2] in
        pixels (then ``occupancy`` is needed for clearance and collision).
      occupancy: the map (default: the plan's).
      start_pose: (x px, y px, theta rad); default the first waypoint facing the second.
      params, robot: controller numbers and robot (metres, seconds).
      config: :class:`pursuit.PursuitConfig`; when None, one is made from ``dt`` (MATLAB's
        0.1 s), ``horizon`` (default three times the path's driving time, at least 1000 steps),
        ``mode`` and ``integrator``, padded to the path's length.
    Returns:
      :class:`FollowResult`. A path that cannot be followed is an error naming the value; a
      robot that does not reach the goal is a result (``reached = False``).
    """
    plan_res = path if isinstance(path, PlanResult) else None
    if plan_res is not None:
        if not plan_res.success:
            raise ValueError(f"the plan has no path to follow: {plan_res.reason}")
        waypoints = np.asarray(plan_res.waypoints, dtype=np.float64)
        occupancy = plan_res.problem.map if occupancy is None else occupancy
    else:
        waypoints = np.asarray(path, dtype=np.float64)
    if occupancy is None:
        occupancy = maps_lib.builtin_map()
    if not isinstance(occupancy, maps_lib.OccupancyMap):
        raise ValueError(f"occupancy must be an OccupancyMap, got {type(occupancy).__name__}")
    res = occupancy.resolution_m
    if waypoints.ndim != 2 or waypoints.shape[-1] != 2:
        raise ValueError(f"waypoints must be an [m, 2] array of (x, y) pixels, got shape {waypoints.shape}")
    clean = waypoints[~np.isnan(waypoints).any(axis=1)]
    if config is None:
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number > 0 s, got {dt!r}")
        config = PursuitConfig(horizon=horizon or horizon_for(clean, res, params, dt), dt=float(dt), mode=mode,
                               integrator=integrator,
                               max_waypoints=max(32, 1 << max(len(clean) - 1, 1).bit_length()))
    if start_pose is None:
        if len(clean) < 2:
            raise ValueError(f"start_pose is required with fewer than two waypoints (got {len(clean)} after dropping NaN rows)")
        start_pose = (clean[0, 0], clean[0, 1], math.atan2(clean[1, 1] - clean[0, 1], clean[1, 0] - clean[0, 0]))
    start_pose = tuple(float(v) for v in start_pose)
    if len(start_pose) != 3 or not all(math.isfinite(v) for v in start_pose):
        raise ValueError(f"start_pose must be three finite numbers (x px, y px, theta rad), got {start_pose}")
    start_m = np.array([start_pose[0] * res, start_pose[1] * res, start_pose[2]], dtype=np.float64)
    wp_m = validate_path(clean * res, start_m, params=params, robot=robot, config=config,
                         map_shape=occupancy.shape, resolution_m=res)
    padded, n = pad_path(wp_m, config.max_waypoints)
    t = time.perf_counter()
    dist = distance_field_px(occupancy.occupied)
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
        plan=plan_res, timing={"distance_field_s": prep, "compile_and_run_s": run})


