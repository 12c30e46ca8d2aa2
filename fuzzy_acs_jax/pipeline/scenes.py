"""Navigate through a scene, moving discs and blocks that come and go: ``navigate(..., scene=...)``
-> :class:`SceneRun`.

>>> from fuzzy_acs_jax import navigate
>>> run = navigate(scene="examples/scenes/crossing.toml", seed=0)   # the built-in map, thesis query
>>> run.reached, run.collided, run.collided_with, run.replans, run.min_separation_m
>>> run.save_json("dyn.json"); run.plot("dyn.png")

``navigate`` plans the static map first, as without a scene (``run.plan``: its move graph is the
one the loop masks, its path the one a robot that never replans would drive), then
:func:`dynamic.run_loop` drives the robot through the scene in one XLA program: it senses, updates
its belief, replans when the path ahead is blocked (or every ``period`` steps) with the colony,
warm-started by default, or the exact search, follows with pure pursuit and slows for a disc
predicted too close (docs/dynamic.md).
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import maps as maps_lib
from ..colony import get_preset
from ..dynamic import (
    COLLIDED_WITH,
    REPLANNERS,
    TRIGGERS,
    LoopConfig,
    Scene,
    beam_endpoints,
    load_scene,
    run_loop,
    scene_sensor,
    sense,
)
from ..dynamic import LoopParams as SceneLoopParams
from ..graph import MoveGraph
from ..plotting import animate_scene_run, plot_scene_run, scene_frames
from ..pursuit import DiffDrive, PursuitParams
from ..util import check_bool, check_choice, check_int, finite_or_none, provenance, versions, write_json_atomic
from .following import _resolve_config
from .results import PlanResult

__all__ = ["SceneRun", "drive_scene_loop", "resolve_scene", "empty_like", "unknown_map_settings", "move_samples",
           "LoopInputs", "loop_inputs", "REPLAN_ANTS", "REPLAN_ITERS"]

#: The colony's work per replan (ants x iterations) in the loop: small, a replan must be fast;
#: ``experiments/dynamic.py`` measures the loop with it.
REPLAN_ANTS, REPLAN_ITERS = 10, 10


def resolve_scene(scene, occupancy: maps_lib.OccupancyMap) -> Scene:
    """A :class:`dynamic.Scene` (checked against ``occupancy``) from a Scene or a scene file path."""
    if isinstance(scene, Scene):
        if tuple(scene.map_shape) != tuple(occupancy.shape):
            raise ValueError(f"navigate scene was made for a {scene.map_shape[1]} x {scene.map_shape[0]} map, "
                             f"not this {occupancy.width} x {occupancy.height} one")
        return scene
    if isinstance(scene, (str, os.PathLike)):
        return load_scene(scene, occupancy)
    raise ValueError(f"navigate scene must be a scene file path or a fuzzy_acs_jax.dynamic.Scene, got {type(scene).__name__}")


def check_scene_options(replanner: str, warm: bool, replan: str, period: int) -> None:
    """The loop's choices, checked before anything is planned (one message each)."""
    check_choice("navigate", "replanner", replanner, REPLANNERS)
    check_bool("navigate", "warm_start", warm)
    check_choice("navigate", "replan", replan, TRIGGERS)
    check_int("navigate", "period", period, lo=1, hi=100_000)


@dataclasses.dataclass(frozen=True, eq=False)
class SceneRun:
    """One robot driven through a scene by the replanning loop, and the verdict.

    Attributes:
      plan: the static map's :class:`PlanResult` (the graph the loop masks; on an unknown map,
        a scene with ``[sensor]``, the empty map's).
      scene: the :class:`dynamic.Scene`. map: the true static map driven on.
      metrics: ``reached`` (without a collision), ``collided``, ``collided_with`` (None,
        ``"static"`` or ``"moving"``), ``time_to_goal_s`` (None if not reached), ``distance_m``,
        ``replans`` (after the first plan), ``min_clearance_m`` (static map and blocks),
        ``min_separation_m`` (moving discs; a collision is a footprint overlap with either; None
        without discs), ``work_per_replan`` (ants x iterations; 0 for the exact search),
        ``sensed_share`` (the share of the map's cells a beam passed or returned from; None
        when the map is known), ``replans_found`` (replans that found a path), ``steps``.
      poses_px: f64[T + 1, 3] the start pose, then every pose driven (x px, y px, heading rad).
      path_px: f64[P, 2] the last plan, from where it was made.
      learnt: bool[H, W] the static map's cells the robot learnt occupied (None when known).
      settings: the loop's choices (replanner, warm_start, replan, period, n_ants, n_iters, seed,
        dt, horizon). robot, params: what drove. timing: seconds.
    """

    plan: PlanResult
    scene: Scene
    map: maps_lib.OccupancyMap
    metrics: dict
    poses_px: np.ndarray
    path_px: np.ndarray
    learnt: np.ndarray | None
    settings: dict
    robot: DiffDrive
    params: PursuitParams
    timing: dict

    def __getattr__(self, name):  # the metrics as attributes: run.reached, run.replans, ...
        metrics = self.__dict__.get("metrics", {})
        if name in metrics:
            return metrics[name]
        raise AttributeError(name)

    @property
    def times_s(self) -> np.ndarray:
        """f64[T + 1]: the time of each pose in ``poses_px``."""
        return self.settings["dt"] * np.arange(len(self.poses_px))

    @property
    def reason(self) -> str:
        """Why the goal was not reached safely; empty when it was."""
        m = self.metrics
        if not self.plan.success:
            return self.plan.reason
        if m["collided"]:
            return f"the footprint hit a {m['collided_with']} obstacle at t = {m['steps'] * self.settings['dt']:.1f} s"
        if not m["reached"]:
            return (f"the robot did not reach the goal within the horizon ({self.settings['horizon']} steps of "
                    f"{self.settings['dt']:g} s)")
        return ""

    def summary(self) -> str:
        m, s = self.metrics, self.settings
        how = "no replanning" if s["replanner"] == "none" else (
            f"{s['replanner']} replanning" + (f" ({'warm' if s['warm_start'] else 'cold'}, "
                                              f"{s['n_ants']} ants x {s['n_iters']} iterations)"
                                              if s["replanner"] == "colony" else "") + f" when {s['replan']}")
        sep = "no disc seen" if m["min_separation_m"] is None else f"min separation {100 * m['min_separation_m']:.1f} cm"
        clear = "-" if m["min_clearance_m"] is None else f"{100 * m['min_clearance_m']:.1f} cm"
        head = (f"reached the goal in {m['time_to_goal_s']:.1f} s" if m["reached"] else
                f"{'COLLISION: ' if m['collided'] else ''}not reached: {self.reason}")
        return (f"{head}; {m['replans']} replans, {m['distance_m']:.2f} m driven, min clearance {clear}, {sep}; "
                f"{len(self.scene.obstacles)} moving discs, {len(self.scene.blocked)} blocks, {how} "
                f"(plan {self.timing['plan_s']:.2f} s, loop {self.timing['loop_s']:.2f} s)")

    def to_json(self) -> dict:
        """The verdict's keys at the top level, then the settings, the scene, the trajectory, the
        last plan, the static ``plan`` section (``PlanResult.to_json``), timing and provenance."""
        return {**self.metrics, "reason": self.reason, "resolution_m": float(self.map.resolution_m),
                "settings": dict(self.settings),
                "scene": {"source": str(self.scene.source), "moving_discs": len(self.scene.obstacles),
                          "blocks": len(self.scene.blocked), "known_map": self.scene.known_map},
                "trajectory": {"dt_s": self.settings["dt"], "poses_px": np.round(self.poses_px, 4).tolist()},
                "last_path_px": np.round(self.path_px, 4).tolist(), "plan": self.plan.to_json(),
                "timing": dict(self.timing), "versions": versions(), "provenance": provenance()}

    def save_json(self, path: str) -> None:
        write_json_atomic(path, self.to_json())

    def plot(self, path: str | None = None, **kwargs):
        """The map, the moving discs' tracks, the blocks, the static plan, the robot's trajectory
        and its last plan (one figure). Returns the matplotlib Figure."""
        return plot_scene_run(self, path, **kwargs)

    def beams_px(self, frames) -> np.ndarray:
        """f32[F, B, 2]: where the sensor's beams ended (px) at the poses ``frames`` int[F], on the
        true world at those times (:func:`dynamic.sense`, noise-free, vmapped over the frames)."""
        cfg, arr = scene_sensor(self.scene), self.scene.arrays()
        occ = jnp.asarray(self.map.occupied)
        poses = jnp.asarray(self.poses_px[frames], jnp.float32)
        times = jnp.asarray(self.times_s[frames], jnp.float32)

        def one(pose, t):
            return beam_endpoints(pose, sense(pose, occ, arr, t, cfg)[0], cfg)

        return np.asarray(jax.vmap(one)(poses, times))

    def gif(self, path: str, *, max_frames: int = 120, **kwargs) -> None:
        """An animation of the robot, its sensor's beams, the discs and the blocks (Pillow GIF)."""
        beams = self.beams_px(scene_frames(self, max_frames))
        animate_scene_run(self, path, beams=beams, max_frames=max_frames, **kwargs)


def move_samples(longest_px: float, radius_px: float) -> int:
    """Samples per move against the learnt map: at most half the stamp's radius apart (a stamp
    is a disc of that radius, so no sample skips one)."""
    return max(2, int(math.ceil(2.0 * longest_px / max(radius_px, 1.0))) + 1)


def unknown_map_settings(robot_radius_px: float) -> dict:
    """The lattice the unknown map's graph is built with on the empty map, unless given: spacing
    the robot radius (the thesis's rule), radius 4 spacings (about 50 moves a node: each move is
    checked against the learnt map at every replan), the plain lattice (the empty map has no
    passages to add nodes in)."""
    spacing = max(1, int(round(robot_radius_px)))
    return {"spacing": spacing, "radius": 4.0 * spacing, "nodes": "lattice"}


def empty_like(m: maps_lib.OccupancyMap) -> maps_lib.OccupancyMap:
    """The map the robot plans on when it does not know ``m``: as large, nothing blocked."""
    return maps_lib.OccupancyMap(np.zeros(m.shape, bool), m.resolution_m, m.origin, source=f"{m.source} (unknown)")


class LoopInputs(NamedTuple):
    """What :func:`dynamic.run_loop` takes for one plan and scene, but the scene's arrays and the key."""

    graph: MoveGraph
    inflated: jax.Array
    distance_px: jax.Array
    start_pose: jax.Array
    params: SceneLoopParams
    config: LoopConfig


def loop_inputs(plan: PlanResult, scene: Scene, truth: maps_lib.OccupancyMap, *, robot: DiffDrive,
                pursuit: PursuitParams, dt=None, horizon=None, mode=None, integrator=None, regulated=None,
                replanner: str = "colony", warm_start: bool = True, replan: str = "blocked", period: int = 20,
                n_ants: int = REPLAN_ANTS, n_iters: int = REPLAN_ITERS, max_steps: int | None = None,
                record: bool = False) -> LoopInputs:
    """The loop's inputs for a plan that found a path: the colony of the plan's preset at ``n_ants``
    x ``n_iters``, the follower's config as ``follow`` makes it (its ``max_waypoints`` the colony's
    ``max_steps + 2``), the start pose heading along the plan's first segment, the distance field of
    ``truth``; an unknown map (a scene with ``[sensor]``) learns it with the plan's radius.
    ``max_steps`` (default the preset's for the plan) and ``horizon``: given, plans of several
    queries share one config and batch into one program."""
    prob = plan.problem
    res = float(prob.map.resolution_m)
    wp = np.asarray(plan.waypoints, np.float64)
    pre = get_preset(plan.preset, prob)
    ccfg = pre.config.replace(n_ants=n_ants, n_iters=n_iters, max_steps=max_steps or pre.config.max_steps)
    pcfg = _resolve_config(None, wp, res, pursuit, dt, horizon, mode, integrator, regulated)
    pcfg = dataclasses.replace(pcfg, max_waypoints=ccfg.max_steps + 2)
    unknown = not scene.known_map
    r = float(prob.robot_radius)
    longest = float(np.max(np.asarray(prob.graph.step_len), initial=1.0))
    cfg = LoopConfig(colony=ccfg, pursuit=pcfg, sensor=scene_sensor(scene), replanner=replanner, warm=warm_start,
                     replan=replan, period=period, horizon=pcfg.horizon, record=record, unknown_map=unknown,
                     belief_radius_px=r if unknown else 0.0, move_samples=move_samples(longest, r))
    params = SceneLoopParams(pursuit=pursuit, robot=robot, colony=pre.params, radius_px=r)
    heading = math.atan2(wp[1, 1] - wp[0, 1], wp[1, 0] - wp[0, 0]) if len(wp) > 1 else 0.0
    s = prob.start_xy
    pose = jnp.asarray([s[0] * res, s[1] * res, heading], jnp.float32)
    dist = jnp.asarray(maps_lib.distance_field_px(truth.occupied), jnp.float32)
    return LoopInputs(prob.graph, jnp.asarray(prob.inflated), dist, pose, params, cfg)


def drive_scene_loop(plan: PlanResult, scene: Scene, occupancy: maps_lib.OccupancyMap | None = None, *, robot: DiffDrive, pursuit: PursuitParams, dt=None,
                     horizon=None, mode=None, integrator=None, regulated=None, replanner: str = "colony",
                     warm_start: bool = True, replan: str = "blocked", period: int = 20,
                     n_ants: int = REPLAN_ANTS, n_iters: int = REPLAN_ITERS, seed: int = 0) -> SceneRun:
    """Drives ``robot`` from the plan's start to its goal through ``scene`` (:func:`dynamic.run_loop`,
    jitted, one call) on ``occupancy``, the true static map (default the plan's; for a scene with
    ``[sensor]`` the plan is the empty map's, :func:`empty_like`); a plan that found no path is a
    result with nothing driven."""
    check_scene_options(replanner, warm_start, replan, period)
    prob = plan.problem
    truth = prob.map if occupancy is None else occupancy
    res = float(prob.map.resolution_m)
    settings = dict(replanner=replanner, warm_start=warm_start, replan=replan, period=period,
                    n_ants=n_ants, n_iters=n_iters, seed=seed)
    start = np.asarray(prob.start_xy, np.float64)
    if not plan.success:
        none = dict(reached=False, collided=False, collided_with=None, time_to_goal_s=None, distance_m=0.0,
                    replans=0, min_clearance_m=None, min_separation_m=None, work_per_replan=0, sensed_share=None,
                    replans_found=0, steps=0)
        return SceneRun(plan, scene, truth, none, np.array([[start[0], start[1], 0.0]]), np.zeros((0, 2)), None,
                        {**settings, "dt": 0.1 if dt is None else dt, "horizon": 0}, robot, pursuit,
                        {"plan_s": plan.timing.get("total_s", 0.0), "loop_s": 0.0})
    t = time.perf_counter()
    li = loop_inputs(plan, scene, truth, robot=robot, pursuit=pursuit, dt=dt, horizon=horizon, mode=mode,
                     integrator=integrator, regulated=regulated, replanner=replanner, warm_start=warm_start,
                     replan=replan, period=period, n_ants=n_ants, n_iters=n_iters, record=True)
    pcfg, unknown = li.config.pursuit, li.config.unknown_map
    run = jax.jit(lambda a, k: run_loop(li.graph, li.inflated, li.distance_px, jnp.float32(res), a, li.start_pose, k,
                                        li.params, li.config))
    out = jax.device_get(jax.block_until_ready(run(scene.arrays(), jax.random.key(seed))))
    loop_s = time.perf_counter() - t
    steps = int(out.steps)
    poses = np.asarray(out.trace[: steps + 1], np.float64)
    poses_px = np.column_stack([poses[:, 0] / res, poses[:, 1] / res, poses[:, 2]])
    hit = int(out.collided_with)
    metrics = dict(reached=bool(out.reached), collided=bool(out.collided),
                   collided_with=None if hit == 0 else COLLIDED_WITH[hit],
                   time_to_goal_s=round(steps * pcfg.dt, 9) if bool(out.reached) else None,
                   distance_m=float(out.distance_m), replans=int(out.replans),
                   min_clearance_m=finite_or_none(out.min_clearance_m),
                   min_separation_m=finite_or_none(out.min_separation_m),
                   work_per_replan=n_ants * n_iters if replanner == "colony" else 0,
                   sensed_share=finite_or_none(out.sensed), replans_found=int(out.replan_found), steps=steps)
    path = np.asarray(out.path[: int(out.n_path)], np.float64)
    learnt = np.asarray(out.learnt.occupied) if unknown else None
    return SceneRun(plan, scene, truth, metrics, poses_px, path, learnt,
                    {**settings, "dt": pcfg.dt, "horizon": pcfg.horizon},
                    robot, pursuit, {"plan_s": plan.timing.get("total_s", 0.0), "loop_s": loop_s})
