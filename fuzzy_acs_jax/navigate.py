"""Plan and follow as one measured pipeline: ``navigate(map, start, goal)`` -> :class:`NavigateResult`.

>>> from fuzzy_acs_jax import navigate
>>> nav = navigate(preset="default", seed=0, refine="shortcut")   # the built-in map, thesis start/goal
>>> nav.reached, nav.collided, nav.time_to_goal_s, nav.min_clearance_m, nav.path_length_m
>>> nav.save_json("nav.json"); nav.plot("nav.png"); nav.gif("nav.gif")

One call runs :func:`planner.plan` (any preset, optional refinement) and then
:func:`following.follow` on the plan, with the robot that drives as the robot planned for: by
default the plan inflates the obstacles by ``robot.footprint_radius_m`` in the map's resolution on
every kind of map (``plan`` alone uses 0 px on MovingAI and matrix grid benchmarks). Everything is
checked before anything compiles; a goal the planner cannot reach is a result (``follow`` None,
``reached`` False, ``reason`` the plan's), never an exception or NaN.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

from . import maps as maps_lib
from . import planner
from .controller import PursuitConfig, PursuitParams
from .following import FOLLOW_DEFAULTS, THESIS_PURSUIT, FollowResult, check_segments, follow
from .io import finite_or_none, provenance, versions, write_atomic, write_json_atomic
from .kinematics import DiffDrive
from .planner import PlanResult, check_resolution, load_plan_map, scale_text
from .validation import check_bool

__all__ = ["NavigateResult", "navigate"]


@dataclasses.dataclass(frozen=True, eq=False)
class NavigateResult:
    """One plan followed by one rollout, and the verdict.

    Attributes:
      plan: the :class:`planner.PlanResult` (its ``waypoints`` are the followed path, pixels).
      follow: the :class:`following.FollowResult`, or None when the plan found no path.
      robot: the :class:`kinematics.DiffDrive` that drove (or would have driven).
      timing: seconds: ``load_s`` (the map), ``plan_s`` (``plan.timing["total_s"]``),
        ``follow_s`` (distance field, compile and rollout) and ``total_s``.
    """

    plan: PlanResult
    follow: FollowResult | None
    robot: DiffDrive
    timing: dict

    def _metric(self, name):
        return None if self.follow is None else self.follow.metrics[name]

    @property
    def reached(self) -> bool:
        """The robot ended within the goal radius (False when there was no path)."""
        return self.follow is not None and self.follow.reached

    @property
    def collided(self) -> bool:
        """The footprint overlapped a blocked pixel or left the map at some pose (False without a path)."""
        return self.follow is not None and self.follow.collided

    @property
    def time_to_goal_s(self) -> float | None:
        """Seconds to the goal; None when not reached."""
        return self._metric("time_to_goal_s")

    @property
    def min_clearance_m(self) -> float | None:
        """The footprint's minimum clearance over the drive, metres (negative: collision); None without a path."""
        return self._metric("min_clearance_m")

    @property
    def path_length_m(self) -> float | None:
        """The length driven, metres (``follow.metrics["executed_length_m"]``); None without a path."""
        return self._metric("executed_length_m")

    @property
    def cross_track_max_m(self) -> float | None:
        """The largest distance from the robot to the path, metres; None without a path."""
        return self._metric("cross_track_max_m")

    @property
    def resolution_m(self) -> float:
        """Metres per pixel of the map planned and driven on."""
        return float(self.plan.problem.map.resolution_m)

    @property
    def robot_radius_px(self) -> float:
        """The robot radius the obstacles were inflated by for planning, pixels."""
        return float(self.plan.problem.robot_radius)

    @property
    def robot_radius_m(self) -> float:
        """``robot_radius_px`` in metres (``robot.footprint_radius_m`` unless ``robot_radius`` was given)."""
        return self.robot_radius_px * self.resolution_m

    @property
    def reason(self) -> str:
        """Why the goal was not reached safely: the plan's reason when it found no path, the
        rollout's failure otherwise; empty when the robot reached the goal without a collision."""
        if self.follow is None:
            return self.plan.reason
        why = []
        if not self.reached:
            why.append(f"the robot did not reach the goal within the horizon ({self.follow.config.horizon} steps "
                       f"of {self.follow.config.dt:g} s)")
        if self.collided:
            why.append(f"the footprint hit an obstacle (min clearance {100 * self.min_clearance_m:.1f} cm)")
        return "; ".join(why)

    def summary(self) -> str:
        """One line: the verdict, the key numbers, the resolution and the robot radius, the timing."""
        scale = scale_text(self.resolution_m, self.robot_radius_px)
        footprint = float(self.robot.footprint_radius_m)
        if not math.isclose(footprint, self.robot_radius_m, rel_tol=1e-6, abs_tol=1e-12):
            scale += f", driven footprint radius {footprint:.2f} m"
        t = self.timing
        timing = f"plan {t['plan_s']:.2f} s" + ("" if self.follow is None else f", follow {t['follow_s']:.2f} s")
        if self.follow is None:
            return f"no path, nothing driven: {self.plan.reason}, at {scale} ({timing})"
        state = "reached the goal" if self.reached else "did not reach the goal within the horizon"
        t_goal = "" if self.time_to_goal_s is None else f" in {self.time_to_goal_s:.1f} s"
        clear = self.min_clearance_m
        ctext = "" if clear is None else f", min clearance {100 * clear:.1f} cm{' (COLLISION)' if self.collided else ''}"
        return (f"{state}{t_goal}, driven {self.path_length_m:.2f} m (planned {self.plan.length:.2f} px = "
                f"{self.plan.length * self.resolution_m:.2f} m), max cross-track {100 * self.cross_track_max_m:.1f} cm"
                f"{ctext}, at {scale} ({timing})")

    def to_json(self) -> dict:
        """The verdict first, then the ``plan`` and ``follow`` sections as ``PlanResult.to_json`` and
        ``FollowResult.to_json`` write them (``follow`` None without a path), then timing and provenance."""
        return {
            "reached": bool(self.reached),
            "collided": bool(self.collided),
            "time_to_goal_s": self.time_to_goal_s,
            "min_clearance_m": self.min_clearance_m,
            "path_length_m": self.path_length_m,
            "cross_track_max_m": self.cross_track_max_m,
            "resolution_m": self.resolution_m,
            "robot_radius_m": finite_or_none(self.robot_radius_m),
            "reason": self.reason,
            "plan": self.plan.to_json(),
            "follow": None if self.follow is None else self.follow.to_json(),
            "timing": dict(self.timing),
            "versions": versions(),
            "provenance": provenance(),
        }

    def save_json(self, path: str) -> None:
        write_json_atomic(path, self.to_json())

    def plot(self, path: str | None = None, **kwargs):
        """The follow figure (map, path, trajectory, footprints, v and omega); the plan figure when
        there is no path. Returns the matplotlib Figure."""
        if self.follow is None:
            return self.plan.plot(path, **kwargs)
        return self.follow.plot(path, **kwargs)

    def gif(self, path: str, **kwargs) -> None:
        """The animation of the robot driving (``FollowResult.gif``); without a path, a one-frame
        GIF of the plan figure (nothing drove)."""
        if self.follow is not None:
            self.follow.gif(path, **kwargs)
            return
        from PIL import Image

        fig = self.plan.plot(None)
        fig.canvas.draw()
        image = Image.frombuffer("RGBA", fig.canvas.get_width_height(), bytes(fig.canvas.buffer_rgba()),
                                 "raw", "RGBA", 0, 1)
        import matplotlib.pyplot as plt

        plt.close(fig)
        write_atomic(path, lambda tmp: image.save(tmp, format="GIF"), suffix=".gif")


def navigate(
    map=None,
    start=None,
    goal=None,
    *,
    resolution_m: float | None = None,
    robot: DiffDrive = DiffDrive(),
    pursuit: PursuitParams = THESIS_PURSUIT,
    dt: float | None = None,
    horizon: int | None = None,
    mode: str | None = None,
    integrator: str | None = None,
    allow_collisions: bool = False,
    refine=False,
    spacing: int = 10,
    radius: float = 150.0,
    robot_radius: float | None = None,
    contact: str = "forbidden",
    nodes: str = "lattice",
    cost: str = "length",
    preset: str = "default",
    seed: int = 0,
    optimal: bool = False,
    n_ants: int | None = None,
    n_iters: int | None = None,
    max_steps: int | None = None,
    progress: Callable[[str], None] | None = None,
    closed_loop: bool = False,
    **param_overrides,
) -> NavigateResult:
    """Plans a path and follows it with pure pursuit; returns both results and the verdict.

    Args:
      map: an :class:`maps.OccupancyMap`, a file path, or None for the built-in map.
      start, goal: (x, y) pixels; default the thesis's on the built-in map (required otherwise).
      resolution_m: metres per pixel for maps that carry none (MovingAI ``.map``, 0/1 matrices,
        plain images, arrays); a ROS YAML or the built-in map given a different value is a
        ValueError (:func:`planner.with_resolution`). Checked (finite, > 0) before anything is loaded.
      robot: the :class:`kinematics.DiffDrive` that drives; its ``footprint_radius_m`` is also the
        planning radius unless ``robot_radius`` is given.
      pursuit: the :class:`controller.PursuitParams` (metres, seconds; default ``THESIS_PURSUIT``).
      dt, horizon, mode, integrator: the rollout's settings, as :func:`following.follow` takes them
        (default 0.1 s, three times the path's driving time, ``"matlab"``, ``"exact"``).
      allow_collisions: follow a path whose segments break the planner's collision rule on the
        map inflated by the driving robot's footprint; by default that is a ValueError naming the
        segment. A plan made for that robot (the default ``robot_radius``, or a larger one) always
        passes; a smaller ``robot_radius`` may not. Refined (any-angle, 1/64 px) waypoints are
        checked with the exact rule (:func:`following.check_segments`, which ``follow`` uses too).
      refine: as :func:`planner.plan` (False, ``"shortcut"``, ``"continuous"`` or True); the
        refined path is the one followed.
      robot_radius: the planning radius, pixels; default ``robot.footprint_radius_m /
        resolution`` on every map, grid benchmarks included (unlike ``plan``'s default of 0 px
        there): the robot planned for is the robot that drives.
      spacing, radius, contact, nodes, cost, preset, seed, optimal, n_ants, n_iters, max_steps,
      **param_overrides: as :func:`planner.plan`.
      progress: ``f(text)`` told what is being done (planning stages, then the rollout).
      closed_loop: plan with the closed-loop colony (:mod:`closed_loop`): every ant's path is
        driven inside the colony by this ``robot`` with this ``pursuit`` controller (and ``dt``,
        ``mode``, ``integrator``), and the colony keeps the path the robot drives best; the same
        robot then follows it here. Not with ``cost="turn"``.

    Returns:
      :class:`NavigateResult`. Bad input is a ValueError naming the value, raised before
      anything compiles; no path, not reaching the goal and collisions are results.
    """
    if not isinstance(robot, DiffDrive):
        raise ValueError(f"navigate robot must be a fuzzy_acs_jax.DiffDrive, got {type(robot).__name__}")
    if not isinstance(pursuit, PursuitParams):
        raise ValueError(f"navigate pursuit must be a fuzzy_acs_jax.PursuitParams, got {type(pursuit).__name__}")
    check_bool("navigate", "allow_collisions", allow_collisions)
    check_bool("navigate", "closed_loop", closed_loop)
    loop = None
    if closed_loop:
        from .closed_loop import ClosedLoop, LoopParams

        loop = ClosedLoop(LoopParams(pursuit=pursuit, robot=robot), dt=FOLLOW_DEFAULTS["dt"] if dt is None else dt,
                          mode=FOLLOW_DEFAULTS["mode"] if mode is None else mode,
                          integrator=FOLLOW_DEFAULTS["integrator"] if integrator is None else integrator)
    check_resolution(resolution_m, "navigate")
    # the rollout's settings, by PursuitConfig's own checks, before anything is planned
    PursuitConfig(horizon=1000 if horizon is None else horizon, dt=FOLLOW_DEFAULTS["dt"] if dt is None else dt,
                  mode=FOLLOW_DEFAULTS["mode"] if mode is None else mode,
                  integrator=FOLLOW_DEFAULTS["integrator"] if integrator is None else integrator)
    report = progress or (lambda text: None)
    t0 = time.perf_counter()
    report("loading the map")
    m, start, goal = load_plan_map(map, start, goal, resolution_m)
    if robot_radius is None:
        robot_radius = round(float(robot.footprint_radius_m) / m.resolution_m, 9)  # as follow inflates
    t1 = time.perf_counter()
    res = planner.plan(m, start, goal, resolution_m=resolution_m, spacing=spacing, radius=radius,
                       robot_radius=robot_radius, contact=contact, nodes=nodes, cost=cost, preset=preset, seed=seed,
                       optimal=optimal, n_ants=n_ants, n_iters=n_iters, max_steps=max_steps, progress=progress,
                       refine=refine, closed_loop=loop, **param_overrides)
    t2 = time.perf_counter()
    fol = None
    if res.success:
        footprint_px = round(float(robot.footprint_radius_m) / m.resolution_m, 9)
        if not allow_collisions and footprint_px > res.problem.robot_radius:  # planned for a smaller robot
            check_segments(res.waypoints, maps_lib.inflate(m.occupied, footprint_px), footprint_px,
                           res.problem.contact)
        report("following the path (compiling and running the rollout)")
        fol = follow(res, params=pursuit, robot=robot, dt=dt, horizon=horizon, mode=mode, integrator=integrator,
                     allow_collisions=allow_collisions)
    t3 = time.perf_counter()
    timing = {"load_s": t1 - t0, "plan_s": res.timing.get("total_s", t2 - t1), "follow_s": t3 - t2,
              "total_s": t3 - t0}
    return NavigateResult(res, fol, robot, timing)
