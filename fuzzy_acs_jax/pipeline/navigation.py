"""Plan and follow as one measured pipeline: ``navigate(map, start, goal)`` -> :class:`NavigateResult`.

>>> from fuzzy_acs_jax import navigate
>>> nav = navigate(preset="default", seed=0, refine="shortcut")   # the built-in map, thesis start/goal
>>> nav.reached, nav.collided, nav.time_to_goal_s, nav.min_clearance_m, nav.path_length_m
>>> nav.save_json("nav.json"); nav.plot("nav.png"); nav.gif("nav.gif")

One call runs :func:`pipeline.plan` (any preset, optional refinement) and then
:func:`pipeline.follow` on the plan, with the robot that drives as the robot planned for: by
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
from ..maps import check_resolution, load_plan_map
from ..pursuit import FOLLOW_DEFAULTS, THESIS_PURSUIT, DiffDrive, PursuitConfig, PursuitParams
from ..util import check_bool, check_type
from . import planning
from .closed_loop import ClosedLoop, LoopParams
from .following import check_segments, follow
from .results import NavigateResult

__all__ = ["navigate"]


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
    robot_radius: float | None = None,
    progress: Callable[[str], None] | None = None,
    closed_loop: bool = False,
    **options,
) -> NavigateResult:
    """Plans a path and follows it with pure pursuit; returns both results and the verdict.

    Args:
      map: an :class:`maps.OccupancyMap`, a file path, or None for the built-in map.
      start, goal: (x, y) pixels; default the thesis's on the built-in map (required otherwise).
      resolution_m: metres per pixel for maps that carry none (MovingAI ``.map``, 0/1 matrices,
        plain images, arrays); a ROS YAML or the built-in map given a different value is a
        ValueError (:func:`maps.with_resolution`). Checked (finite, > 0) before anything is loaded.
      robot: the :class:`pursuit.DiffDrive` that drives; its ``footprint_radius_m`` is also the
        planning radius unless ``robot_radius`` is given.
      pursuit: the :class:`pursuit.PursuitParams` (metres, seconds; default ``THESIS_PURSUIT``).
      dt, horizon, mode, integrator: the rollout's settings, as :func:`pipeline.follow` takes them
        (default 0.1 s, three times the path's driving time, ``"matlab"``, ``"exact"``).
      allow_collisions: follow a path whose segments break the planner's collision rule on the
        map inflated by the driving robot's footprint; by default that is a ValueError naming the
        segment. A plan made for that robot (the default ``robot_radius``, or a larger one) always
        passes; a smaller ``robot_radius`` may not. Refined (any-angle, 1/64 px) waypoints are
        checked with the exact rule (:func:`pipeline.check_segments`, which ``follow`` uses too).
      robot_radius: the planning radius, pixels; default ``robot.footprint_radius_m /
        resolution`` on every map, grid benchmarks included (unlike ``plan``'s default of 0 px
        there): the robot planned for is the robot that drives.
      **options: :func:`plan`'s keywords (spacing, radius, contact, nodes, cost, preset, seed,
        optimal, n_ants, n_iters, max_steps, refine; the refined path is the one followed) and its
        colony parameter overrides, with plan's defaults (:data:`PLAN_DEFAULTS`): plan's signature
        is their one declaration, and this function's ``__signature__`` shows them.
      progress: ``f(text)`` told what is being done (planning stages, then the rollout).
      closed_loop: plan with the closed-loop colony (:mod:`closed_loop`): every ant's path is
        driven inside the colony by this ``robot`` with this ``pursuit`` controller (and ``dt``,
        ``mode``, ``integrator``), and the colony keeps the path the robot drives best; the same
        robot then follows it here. Not with ``cost="turn"``.

    Returns:
      :class:`NavigateResult`. Bad input is a ValueError naming the value, raised before
      anything compiles; no path, not reaching the goal and collisions are results.
    """
    check_type(robot, DiffDrive, "navigate robot must be a fuzzy_acs_jax.DiffDrive")
    check_type(pursuit, PursuitParams, "navigate pursuit must be a fuzzy_acs_jax.PursuitParams")
    check_bool("navigate", "allow_collisions", allow_collisions)
    check_bool("navigate", "closed_loop", closed_loop)
    loop = None
    if closed_loop:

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
    res = planning.plan(m, start, goal, resolution_m=resolution_m, robot_radius=robot_radius, progress=progress,
                        closed_loop=loop, **options)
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
