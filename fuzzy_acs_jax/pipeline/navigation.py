"""Plan and follow as one measured pipeline: ``navigate(map, start, goal)`` -> :class:`NavigateResult`.

>>> from fuzzy_acs_jax import navigate
>>> nav = navigate(seed=0, refine="shortcut")   # the built-in map, thesis start/goal, its defaults
>>> nav.reached, nav.collided, nav.time_to_goal_s, nav.min_clearance_m, nav.path_length_m
>>> nav.save_json("nav.json"); nav.plot("nav.png"); nav.gif("nav.gif")

One call runs :func:`pipeline.plan` (any preset, optional refinement; by default the ``safe``
preset) and then :func:`pipeline.follow` on the plan (by default with the fixed regulated
controller ``pursuit.NAVIGATE_PURSUIT``: the pair that ``docs/results/navigation.md`` measures
safest, chosen by ``experiments/navigate_controller.py`` on queries disjoint from that table's), with the robot that drives as the robot planned for: by
default the plan inflates the obstacles by ``robot.footprint_radius_m`` in the map's resolution on
every kind of map (``plan`` alone uses 0 px on MovingAI and matrix grid benchmarks). Everything is
checked before anything compiles; a goal the planner cannot reach is a result (``follow`` None,
``reached`` False, ``reason`` the plan's), never an exception or NaN.
"""
from __future__ import annotations

import inspect
import time
from typing import Callable

from .. import maps as maps_lib
from ..graph.checks import _check_clear_local, _check_point
from ..maps import check_resolution, load_plan_map
from ..pursuit import FOLLOW_DEFAULTS, NAVIGATE_PURSUIT, DiffDrive, PursuitConfig, PursuitParams, regulation_on
from ..pursuit.tuning import tune_for_path
from ..util import check_bool, check_type
from . import planning
from .closed_loop import ClosedLoop, LoopParams
from .following import check_segments, follow
from .results import NavigateResult
from .scenes import SceneRun, check_scene_options, drive_scene_loop, empty_like, resolve_scene, unknown_map_settings

__all__ = ["navigate", "planning_radius_px"]


def navigate(
    map=None,
    start=None,
    goal=None,
    *,
    resolution_m: float | None = None,
    robot: DiffDrive = DiffDrive(),
    pursuit: PursuitParams = NAVIGATE_PURSUIT,
    dt: float | None = None,
    horizon: int | None = None,
    mode: str | None = None,
    integrator: str | None = None,
    regulated: bool | None = None,
    tune: bool = False,
    preset: str = "safe",
    allow_collisions: bool = False,
    robot_radius: float | None = None,
    progress: Callable[[str], None] | None = None,
    closed_loop: bool = False,
    scene=None,
    replanner: str = "colony",
    warm_start: bool = True,
    replan: str = "blocked",
    period: int = 20,
    **options,
) -> NavigateResult | SceneRun:
    """Plans a path and follows it with pure pursuit; returns both results and the verdict.

    Args:
      map: an :class:`maps.OccupancyMap`, a file path, or None for the built-in map.
      start, goal: (x, y) pixels; default the thesis's on the built-in map (required otherwise).
      resolution_m: metres per pixel for maps that carry none (MovingAI ``.map``, 0/1 matrices,
        plain images, arrays); a ROS YAML or the built-in map given a different value is a
        ValueError (:func:`maps.with_resolution`). Checked (finite, > 0) before anything is loaded.
      robot: the :class:`pursuit.DiffDrive` that drives; its ``footprint_radius_m`` is also the
        planning radius unless ``robot_radius`` is given.
      pursuit: the :class:`pursuit.PursuitParams` (metres, seconds; default ``NAVIGATE_PURSUIT``,
        regulated; ``THESIS_PURSUIT`` is the thesis's plain 0.2 m pure pursuit).
      dt, horizon, mode, integrator, regulated: the rollout's settings, as :func:`pipeline.follow`
        takes them (default 0.1 s, three times the path's driving time, ``"matlab"``, ``"exact"``,
        regulated when ``pursuit`` switches a regulation term on).
      tune: tune the controller for the planned path by gradient before following it
        (:func:`pursuit.tuning.tune_for_path`, its default 100 Adam steps from ``pursuit`` and its
        extra starts; regulated, mode ``"matlab"``, exact integrator; seconds per call, compile
        included). ``timing`` gains ``tune_s``. Not with ``closed_loop`` (the colony drives the
        untuned controller).
      preset: the colony's named settings, as :func:`plan` takes them; default ``"safe"`` (plan's
        own default is ``"default"``, whose paths run along the inflated obstacles and are
        clipped by a follower that cuts corners).
      allow_collisions: follow a path whose segments break the planner's collision rule on the
        map inflated by the driving robot's footprint; by default that is a ValueError naming the
        segment. A plan made for that robot (the default ``robot_radius``, or a larger one) always
        passes; a smaller ``robot_radius`` may not. Refined (any-angle, 1/64 px) waypoints are
        checked with the exact rule (:func:`pipeline.check_segments`, which ``follow`` uses too).
      robot_radius: the planning radius, pixels; default :func:`planning_radius_px`,
        ``robot.footprint_radius_m / resolution + 0.5`` on every map, grid benchmarks included
        (unlike ``plan``'s default of 0 px there): the robot planned for is the robot that
        drives, kept off the blocked pixels' squares that the follower's clearance measures (:data:`maps.PIXEL_HALF_WIDTH_PX`).
      **options: :func:`plan`'s keywords (spacing, radius, contact, nodes, cost, preset, seed,
        optimal, n_ants, n_iters, max_steps, refine; the refined path is the one followed) and its
        colony parameter overrides, with plan's defaults (:data:`PLAN_DEFAULTS`): plan's signature
        is their one declaration, and this function's ``__signature__`` shows them.
      progress: ``f(text)`` told what is being done (planning stages, then the rollout).
      closed_loop: plan with the closed-loop colony (:mod:`closed_loop`): every ant's path is
        driven inside the colony by this ``robot`` with this ``pursuit`` controller (and ``dt``,
        ``mode``, ``integrator``), and the colony keeps the path the robot drives best; the same
        robot then follows it here. Not with ``cost="turn"``.
      scene: a scene file path or a :class:`dynamic.Scene` (moving discs, blocks that appear and
        disappear; docs/dynamic.md): after planning the static map, the robot drives through it
        with the replanning loop (:func:`dynamic.run_loop`, one XLA program) instead of following
        the plan blind, and the result is a :class:`SceneRun`. Checked against the map and the
        start (a disc or block on the robot at t = 0 is an error) before anything is planned.
        Not with ``tune`` or ``closed_loop``. A scene with ``[sensor]`` is an unknown map: the
        robot plans on the empty map (:func:`scenes.unknown_map_settings` unless spacing, radius
        or nodes are given) and learns the static map from its sensor.
      replanner, warm_start, replan, period: the loop's choices with a scene: ``"colony"``
        (:data:`scenes.REPLAN_ANTS` x :data:`scenes.REPLAN_ITERS` per replan, its pheromone kept
        from one replan to the next, evaporated once, unless ``warm_start=False``), ``"exact"``
        (the shortest path on the belief's masked graph) or ``"none"`` (plan once, drive blind);
        replan when the path ahead is blocked (``"blocked"``) or every ``period`` steps.

    Returns:
      :class:`NavigateResult` (a :class:`SceneRun` with ``scene``). Bad input is a ValueError naming the value, raised before
      anything compiles; no path, not reaching the goal and collisions are results.
    """
    check_type(robot, DiffDrive, "navigate robot must be a fuzzy_acs_jax.DiffDrive")
    check_type(pursuit, PursuitParams, "navigate pursuit must be a fuzzy_acs_jax.PursuitParams")
    check_bool("navigate", "allow_collisions", allow_collisions)
    check_bool("navigate", "closed_loop", closed_loop)
    check_bool("navigate", "tune", tune)
    check_scene_options(replanner, warm_start, replan, period)
    if scene is None and (replanner, warm_start, replan, period) != ("colony", True, "blocked", 20):
        raise ValueError("navigate replanner, warm_start, replan and period set the loop through a scene: pass scene=")
    if scene is not None and (tune or closed_loop):
        raise ValueError(f"navigate scene= drives the replanning loop with the given controller; not with "
                         f"{'tune=True' if tune else 'closed_loop=True'}")
    if tune and closed_loop:
        raise ValueError("navigate tune=True with closed_loop=True: the colony would drive the untuned controller; "
                         "choose one")
    if regulated is None:
        regulated = tune or regulation_on(pursuit)
    settings = dict(dt=FOLLOW_DEFAULTS["dt"] if dt is None else dt, mode=FOLLOW_DEFAULTS["mode"] if mode is None else mode,
                    integrator=FOLLOW_DEFAULTS["integrator"] if integrator is None else integrator, regulated=regulated)
    if tune and (settings["mode"], settings["integrator"], regulated) != ("matlab", "exact", True):
        raise ValueError("navigate tune=True tunes the regulated controller with mode 'matlab' and the exact "
                         f"integrator, got mode={settings['mode']!r}, integrator={settings['integrator']!r}, "
                         f"regulated={regulated!r}")
    # the rollout's settings, by PursuitConfig's own checks, before anything is planned
    PursuitConfig(horizon=1000 if horizon is None else horizon, **settings)
    loop = ClosedLoop(LoopParams(pursuit=pursuit, robot=robot), **settings) if closed_loop else None
    check_resolution(resolution_m, "navigate")
    report = progress or (lambda text: None)
    t0 = time.perf_counter()
    report("loading the map")
    m, start, goal = load_plan_map(map, start, goal, resolution_m)
    if robot_radius is None:
        robot_radius = planning_radius_px(robot, m.resolution_m)
    plan_map = m
    if scene is not None:
        scene = resolve_scene(scene, m)
        scene.check_start(start, float(robot.footprint_radius_m))
        if not scene.known_map:  # the robot plans on the empty map; start and goal must be free in truth
            for name, xy in (("start", start), ("goal", goal)):
                _check_clear_local(name, _check_point(name, xy, m), m.occupied, robot_radius)
            plan_map, options = empty_like(m), {**unknown_map_settings(robot_radius), **options}
    t1 = time.perf_counter()
    res = planning.plan(plan_map, start, goal, resolution_m=resolution_m, robot_radius=robot_radius, progress=progress,
                        closed_loop=loop, preset=preset, **options)
    t2 = time.perf_counter()
    if scene is not None:
        report("driving through the scene (compiling and running the replanning loop)")
        run = drive_scene_loop(res, scene, m, robot=robot, pursuit=pursuit, dt=dt, horizon=horizon, mode=mode,
                               integrator=integrator, regulated=regulated, replanner=replanner,
                               warm_start=warm_start, replan=replan, period=period,
                               seed=int(res.seed))
        run.timing.update(load_s=t1 - t0, total_s=time.perf_counter() - t0)
        return run
    fol, tune_s = None, 0.0
    if res.success:
        footprint_px = round(float(robot.footprint_radius_m) / m.resolution_m, 9)
        if not allow_collisions and footprint_px > res.problem.robot_radius:  # planned for a smaller robot
            check_segments(res.waypoints, maps_lib.inflate(m.occupied, footprint_px), footprint_px,
                           res.problem.contact)
        if tune:
            report("tuning the controller for the path (compiling and running Adam)")
            t = time.perf_counter()
            pursuit = tune_for_path(res.waypoints, res.problem.map, robot=robot, init=pursuit, dt=settings["dt"])
            tune_s = time.perf_counter() - t
        report("following the path (compiling and running the rollout)")
        fol = follow(res, params=pursuit, robot=robot, dt=dt, horizon=horizon, mode=mode, integrator=integrator,
                     regulated=regulated, allow_collisions=allow_collisions)
    t3 = time.perf_counter()
    timing = {"load_s": t1 - t0, "plan_s": res.timing.get("total_s", t2 - t1), "follow_s": t3 - t2 - tune_s,
              **({"tune_s": tune_s} if tune else {}), "total_s": t3 - t0}
    return NavigateResult(res, fol, robot, timing)


def planning_radius_px(robot: DiffDrive, resolution_m: float) -> float:
    """The radius ``navigate`` plans for by default [px]: the footprint's plus half a pixel
    (:func:`maps.footprint_radius_px`)."""
    return maps_lib.footprint_radius_px(robot.footprint_radius_m, resolution_m)


def _with_plan_keywords(fn):
    """``fn``'s signature shown with :func:`plan`'s keywords in place of ``**options``."""
    own = inspect.signature(fn)
    params = [q for q in own.parameters.values() if q.kind is not inspect.Parameter.VAR_KEYWORD]
    names = {q.name for q in params}
    extra = [q for q in inspect.signature(planning.plan).parameters.values()
             if q.kind is inspect.Parameter.KEYWORD_ONLY and q.name not in names]
    var = [q for q in inspect.signature(planning.plan).parameters.values() if q.kind is inspect.Parameter.VAR_KEYWORD]
    fn.__signature__ = own.replace(parameters=params + extra + var)
    return fn


navigate = _with_plan_keywords(navigate)
