"""The result classes of plan, follow and navigate: JSON, figures, GIFs."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import maps as maps_lib
from ..colony import ColonyConfig, ColonyResult, Params
from ..exact import OptimumResult, RefineResult, TurnOptimumResult
from ..graph import Problem
from ..maps import footprint_radius_px, scale_text
from ..plotting import animate_follow, plot_follow, plot_plan
from ..pursuit import DiffDrive, PursuitConfig, PursuitParams
from ..util import finite_or_none, provenance, versions, write_json_atomic
from ..util.records import write_atomic

__all__ = ["FollowResult", "NavigateResult", "PlanResult"]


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
        lead = "COLLISION: " if m["collided"] else ""  # never a line that starts "reached" after a collision
        return (f"{lead}robot {state}{t}, driven {m['executed_length_m']:.2f} m, max cross-track "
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

        return plot_follow(self, path, **kwargs)

    def gif(self, path: str, **kwargs) -> None:

        animate_follow(self, path, **kwargs)


@dataclasses.dataclass(frozen=True, eq=False)
class PlanResult:
    """One planning run on the host.

    Attributes:
      success: a path start -> goal was found.
      reason: why not (empty on success).
      length: pixels (inf when no path); the refined path's with ``refine``.
      waypoints: float [m, 2] (x, y) pixels, start first, goal last (empty when no path); the
        refined path's with ``refine`` (any-angle: points on the 1/64 px grid, not lattice points).
      optimal_length: the exact lattice optimum (None unless asked for; inf if unreachable).
      optimum: the :class:`optimum.OptimumResult` when asked for.
      colony: the raw :class:`colony.ColonyResult` (None when the goal is unreachable).
      problem, params, config, seed: what was run.
      timing: seconds: ``load_s``, ``build_s``, ``preset_s``, ``optimum_s`` (or
        ``reachability_s``), ``compile_s``, ``run_s``, ``refine_s`` (with ``refine``), ``total_s``
        (see :func:`plan`).
      lattice_length, lattice_waypoints: the colony's own lattice path. Without ``refine`` they
        are ``length`` and ``waypoints`` themselves (one convention: always the colony's path).
      refined: the :class:`refine.RefineResult` with ``refine`` (its ``method`` says which step made
        the path: ``"continuous"``, ``"shortcut"`` or ``"none"``), else None.
      cost: the colony's objective for its lattice path: its length under ``config.cost ==
        "length"``, the turn-aware cost (:func:`graph.path_cost`) under ``"turn"``.
      optimal_cost: the exact optimum of that objective on the lattice (``optimal_length``, or
        :func:`exact.turn_optimum`'s cost), None unless ``optimal``.
      turn_optimum: the :class:`turn_cost.TurnOptimumResult` under ``"turn"`` with ``optimal``.
      closed_loop: with ``plan(closed_loop=...)`` what the robot did inside the colony
        (:func:`closed_loop.run`: robot cost, time to goal and clearance of the best path's drive,
        robot steps and their rate); ``colony.best_length`` is then the robot cost and ``cost``
        the path's cost under ``config.cost``. None otherwise.
    """

    success: bool
    reason: str
    length: float
    waypoints: np.ndarray
    optimal_length: float | None
    optimum: OptimumResult | None
    colony: ColonyResult | None
    problem: Problem
    params: Params
    config: ColonyConfig
    seed: int
    preset: str
    timing: dict
    lattice_length: float | None = None
    lattice_waypoints: np.ndarray | None = None
    refined: RefineResult | None = None
    cost: float | None = None
    optimal_cost: float | None = None
    turn_optimum: TurnOptimumResult | None = None
    closed_loop: dict | None = None

    def __post_init__(self):
        if self.lattice_length is None:
            object.__setattr__(self, "lattice_length", self.length)
        if self.lattice_waypoints is None:
            object.__setattr__(self, "lattice_waypoints", self.waypoints)
        if self.cost is None:
            object.__setattr__(self, "cost", self.lattice_length)
        if self.optimal_cost is None and self.config.cost == "length":
            object.__setattr__(self, "optimal_cost", self.optimal_length)

    @property
    def refine(self) -> str | None:
        """What made ``waypoints``: the refinement's method, or None without ``refine``."""
        return None if self.refined is None else self.refined.method

    @property
    def gap_percent(self) -> float | None:
        """The colony's *lattice* path above the lattice optimum, percent, under the cost the colony
        optimised (``cost`` / ``optimal_cost``; None when either is unknown). Both on the same graph; a refined path is any-angle and may be shorter than the
        lattice optimum, so the gap always uses ``lattice_length``."""
        if self.optimal_cost is None or not (self.success and math.isfinite(self.optimal_cost)):
            return None
        return (self.cost / self.optimal_cost - 1.0) * 100.0

    @property
    def cost_history(self) -> np.ndarray:
        return np.zeros(0) if self.colony is None else np.asarray(self.colony.best_history)

    def summary(self) -> str:
        """The one human line the CLI prints; it ends with the map's resolution and the robot radius."""
        t = self.timing
        cached = {"hit": " (cached)", "memory": " (reused)"}.get(t.get("compile_cache"), "")
        timing = f"compile {t.get('compile_s', 0):.2f} s{cached}, run {t.get('run_s', 0) * 1e3:.1f} ms"
        scale = ", at " + scale_text(self.problem.map.resolution_m, self.problem.robot_radius)
        chosen = self.problem.chosen or {}
        if chosen:  # the lattice settings a planner derived from the map (not given)
            names = {"n_ants": "ants", "n_iters": "iterations"}  # counts; the lattice's lengths are px
            scale += ", chosen for this map: " + ", ".join(
                f"{k} {v!r}" if isinstance(v, str) else f"{names[k]} {v}" if k in names else f"{k} {v:g} px"
                for k, v in chosen.items())
        if not self.success:
            return f"no path: {self.reason}{scale} ({timing})"
        if self.refined is None:
            line = f"length {self.length:.4f} px, {len(self.waypoints) - 1} moves"
        else:
            timing += f", refine {t.get('refine_s', 0) * 1e3:.1f} ms"
            line = (f"length {self.length:.4f} px ({self.refine}; {len(self.waypoints) - 1} segments), "
                    f"lattice path {self.lattice_length:.4f} px, {len(self.lattice_waypoints) - 1} moves")
        if self.config.cost == "turn":
            line += (f", turn-aware cost {self.cost:.4f} (w_turn {float(self.params.w_turn):g} px/rad, "
                     f"w_moves {float(self.params.w_moves):g} px/move)")
        elif self.config.cost == "clearance":
            line += f", clearance cost {self.cost:.4f} (w_clear {float(self.params.w_clear):g})"
        if self.closed_loop is not None:
            cl = self.closed_loop
            line += (f", closed loop: the robot inside the colony reached the goal in {cl['time_to_goal_s']:.1f} s, "
                     f"min clearance {100 * cl['min_clearance_m']:.1f} cm ({cl['robot_steps']} robot steps, "
                     f"{cl['robot_steps_per_s'] / 1e6:.2f} M/s)")
        if self.gap_percent is not None:
            which = "" if self.refined is None else "lattice path's "
            what = {"length": "lattice optimum", "turn": "turn-aware lattice optimum",
                    "clearance": "clearance-cost lattice optimum"}[self.config.cost]
            line += f", {what} {self.optimal_cost:.4f} ({which}gap {self.gap_percent:.3f} %)"
        return line + f"{scale} ({timing})"

    def to_json(self) -> dict:
        col = self.colony
        hist = [] if col is None else [finite_or_none(v) for v in np.asarray(col.best_history)]
        return {
            "success": bool(self.success),
            "reason": self.reason,
            "length": finite_or_none(self.length) if self.success else None,
            "waypoints": np.asarray(self.waypoints).round(6).tolist(),
            "lattice_length": finite_or_none(self.lattice_length) if self.success else None,
            "lattice_waypoints": np.asarray(self.lattice_waypoints).round(6).tolist(),
            "refine": self.refine,
            "refine_info": None if self.refined is None else {
                "method": self.refined.method, "shortcut_length": self.refined.shortcut_length,
                "continuous_length": self.refined.continuous_length, "rejected": self.refined.rejected,
                "valid": self.refined.valid, "n_candidates": self.refined.n_candidates,
                "passes": self.refined.passes},
            "cost_history": hist,
            "iter_best_history": [] if col is None else [finite_or_none(v) for v in np.asarray(col.iter_best_history)],
            "n_paths": [] if col is None else np.asarray(col.n_paths).tolist(),
            "optimal_length": None if self.optimal_length is None else finite_or_none(self.optimal_length),
            "optimal_waypoints": None if self.optimum is None else np.asarray(self.optimum.waypoints).tolist(),
            "cost_kind": self.config.cost,
            "cost": finite_or_none(self.cost) if self.success else None,
            "optimal_cost": None if self.optimal_cost is None else finite_or_none(self.optimal_cost),
            "gap_percent": self.gap_percent,
            "closed_loop": None if self.closed_loop is None else {
                k: (finite_or_none(v) if isinstance(v, float) else v) for k, v in self.closed_loop.items()},
            "seed": self.seed,
            "preset": self.preset,
            "params": self.params.to_dict(),
            "config": self.config.to_dict(),
            "problem": self.problem.summary(),
            "resolution_m": float(self.problem.map.resolution_m),
            "timing": dict(self.timing),
            "versions": versions(),
            "provenance": provenance(),
        }

    def save_json(self, path: str) -> None:
        write_json_atomic(path, self.to_json())

    def plot(self, path: str | None = None, **kwargs):
        """The map, inflated obstacles, pheromone, best path, optimum and convergence (one figure)."""

        return plot_plan(self, path, **kwargs)


@dataclasses.dataclass(frozen=True, eq=False)
class NavigateResult:
    """One plan followed by one rollout, and the verdict.

    Attributes:
      plan: the :class:`pipeline.PlanResult` (its ``waypoints`` are the followed path, pixels).
      follow: the :class:`following.FollowResult`, or None when the plan found no path.
      robot: the :class:`pursuit.DiffDrive` that drove (or would have driven).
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
        """``robot_radius_px`` in metres (by default ``robot.footprint_radius_m`` + half a pixel)."""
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
        if math.isclose(footprint_radius_px(footprint, self.resolution_m), self.robot_radius_px, abs_tol=1e-9):
            scale = (f"{self.resolution_m:g} m/px, robot radius {self.robot_radius_px:g} px (the {footprint:.2f} m "
                     "footprint + half a pixel)")  # navigate's default
        elif not math.isclose(footprint, self.robot_radius_m, rel_tol=1e-6, abs_tol=1e-12):
            scale += f", driven footprint radius {footprint:.2f} m"
        t = self.timing
        timing = f"plan {t['plan_s']:.2f} s" + ("" if self.follow is None else f", follow {t['follow_s']:.2f} s")
        if self.follow is None:
            return f"no path, nothing driven: {self.plan.reason}, at {scale} ({timing})"
        state = "reached the goal" if self.reached else "did not reach the goal within the horizon"
        t_goal = "" if self.time_to_goal_s is None else f" in {self.time_to_goal_s:.1f} s"
        clear = self.min_clearance_m
        ctext = "" if clear is None else f", min clearance {100 * clear:.1f} cm{' (COLLISION)' if self.collided else ''}"
        lead = "COLLISION: " if self.collided else ""
        return (f"{lead}{state}{t_goal}, driven {self.path_length_m:.2f} m (planned {self.plan.length:.2f} px = "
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
