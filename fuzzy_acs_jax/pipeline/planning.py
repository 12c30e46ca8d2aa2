"""The notebook-level API: ``plan(...)`` -> :class:`PlanResult` (stage 4, the result).

>>> from fuzzy_acs_jax import plan
>>> res = plan(preset="default", seed=0, optimal=True)   # the built-in map, thesis start/goal
>>> res.length, res.gap_percent, res.waypoints
>>> res.plot("plan.png")

Everything is validated before anything compiles; an unreachable goal is a result with
``success=False`` and a ``reason``, never an exception or NaN.
"""
from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import time
from typing import Callable

import jax
import numpy as np

from .. import maps as maps_lib
from ..colony import COSTS, ColonyConfig, Params, check_problem_fits, check_seed, edge_cost, get_preset
from ..exact import optimal_path, refine_path, turn_optimum
from ..graph import (
    Problem,
    ProblemError,
    build_problem,
    check_contact,
    check_memory,
    check_nodes,
    derived_settings,
    fewest_moves,
    path_cost,
    round_shape,
)
from ..graph.base import MapBase, base_key
from ..graph.checks import _check_clear_local, _check_point, _check_settings
from ..maps import check_resolution, default_robot_radius, with_resolution
from ..util import check_type, source_digest
from . import closed_loop as closed_loop_lib
from .closed_loop import ClosedLoop, LoopParams
from .colony_runs import run_colony
from .planner import cached_base, graph_cache_dir
from .results import PlanResult

__all__ = ["Planner", "plan_closed_loop", "plan", "plan_problem", "REFINE_MODES", "PLAN_DEFAULTS", "MAP_COLONY"]


#: ``refine=`` values: off, the exact shortcut only, shortcut then the smooth pass (True = "continuous").
REFINE_MODES = (False, "shortcut", "continuous", True)


#: The colony's budget on any map but the built-in one, where ``n_ants`` / ``n_iters`` are not
#: given, under the presets of :data:`MAP_COLONY_PRESETS` (the built-in map keeps the preset's 10
#: ants x 100 iterations, tuned there). On a derived lattice the best path is within about 1.5 %
#: of its final length after a few iterations and ``refine`` takes every such path to about the
#: same any-angle length: 20 x 20 walks cost a third of the time of 10 x 100 for refined paths
#: within 1 % (``experiments/colony_budget.py``, chosen on map seed 3; bench_scale reports seed 7).
MAP_COLONY = {"n_ants": 20, "n_iters": 20}
#: The presets :data:`MAP_COLONY` applies to (the thesis's and the closed loop's keep their own).
MAP_COLONY_PRESETS = ("default",)

#: From this many pixels a planner tells its progress callback the build's estimate first.
BIG_MAP_PIXELS = 4_000_000

def check_refine(refine) -> str | None:
    """The refinement mode of ``refine=`` (None = off), or ValueError naming the allowed values."""
    if refine is False or refine is None:
        return None
    if refine is True:
        return "continuous"
    if isinstance(refine, str) and refine in ("shortcut", "continuous"):
        return refine
    raise ValueError(f"refine must be False, True, 'shortcut' or 'continuous', got {refine!r}")


def plan_problem(problem: Problem, params: Params, config: ColonyConfig, *, seed: int = 0,
                 optimal: bool = False, preset: str = "custom",
                 progress: Callable[[str], None] | None = None, refine=False, closed_loop=None) -> PlanResult:
    """Runs one colony on a built problem; see :func:`plan`."""
    check_type(params, Params, "params must be a fuzzy_acs_jax.Params")
    check_type(config, ColonyConfig, "config must be a fuzzy_acs_jax.ColonyConfig")
    mode = check_refine(refine)
    seed = check_seed(seed)
    check_problem_fits(problem.n_nodes, config)
    report = progress or (lambda text: None)
    timing = {}
    opt, h = None, None
    t = time.perf_counter()
    t_opt = c_opt = None
    if optimal:
        report("computing the exact optimum")
        opt = optimal_path(problem)
        if config.cost == "turn" and opt.success:
            report("computing the exact turn-aware optimum (lifted graph)")
            t_opt = turn_optimum(problem, float(params.w_turn), float(params.w_moves))
        elif config.cost == "clearance" and opt.success:
            c_opt = optimal_path(problem, cost=edge_cost(problem.graph, params, config))
        timing["optimum_s"] = time.perf_counter() - t
        reachable = opt.success
    else:
        h = fewest_moves(problem)
        timing["reachability_s"] = time.perf_counter() - t
        reachable = h is not None
    empty = np.zeros((0, 2))
    if not reachable:
        reason = (f"the goal {problem.goal_xy} cannot be reached from {problem.start_xy}: no sequence of "
                  f"collision-free moves (spacing {problem.spacing} px, radius {problem.radius:g} px, "
                  f"robot radius {problem.robot_radius:g} px"
                  f"{'' if problem.contact == 'forbidden' else ', contact ' + problem.contact}"
                  f"{'' if problem.nodes == 'lattice' else ', nodes ' + problem.nodes}) joins them")
        if not problem.joined:
            reason += ("; the free space does join them: the lattice misses a narrow passage "
                       "(nodes='connected' / --nodes connected adds nodes there)")
        return PlanResult(False, reason, math.inf, empty, math.inf if optimal else None, opt, None, problem,
                          params, config, int(seed), preset, timing,
                          optimal_cost=math.inf if optimal else None)
    loop_info = None
    if closed_loop is not None:
        check_type(closed_loop, ClosedLoop, "closed_loop must be a pipeline.ClosedLoop")
        report("compiling and running the closed-loop colony (the robot drives every ant's path)")
        out, base_cost, loop_info = closed_loop_lib.run(problem, params, config, closed_loop, seed, timing)
    else:
        report("compiling and running the colony")
        out = jax.device_get(run_colony(problem, params, config, jax.random.key(int(seed)), progress, timing))
    success = bool(out.success)
    if success:
        m = int(out.n_moves)
        waypoints = np.asarray(out.best_xy[: m + 1], dtype=np.float64)
        reason = ""
    else:
        waypoints = empty
        h = fewest_moves(problem) if h is None else h
        reason = (f"no ant reached the goal within max_steps={config.max_steps} moves "
                  f"(the goal is reachable in {h} moves; raise --max-steps or --iters)")
        if loop_info is not None and np.any(np.asarray(out.arrived) > 0):
            reason = closed_loop_lib.no_drivable_path_reason(closed_loop, loop_info, out)
    length = float(out.best_length) if success else math.inf
    cost = length
    if loop_info is not None:  # best_length is the robot cost; cost stays the preset's own
        cost = base_cost if success else math.inf
        length = path_cost(waypoints).length if success else math.inf
    elif success and config.cost != "length":  # the colony's best_length is the cost it optimised
        length = path_cost(waypoints).length
    lattice = dict(lattice_length=length, lattice_waypoints=waypoints)
    refined = None
    if success and mode is not None:
        report("refining the path (any-angle shortcut" + (", smooth pass)" if mode == "continuous" else ")"))
        t = time.perf_counter()
        refined = refine_path(problem, waypoints, continuous=mode == "continuous")
        timing["refine_s"] = time.perf_counter() - t
        if refined.method != "none":  # "none": the colony's path and its own (float32) length stay
            waypoints, length = refined.xy, refined.length
    optimal_cost = None if opt is None else (t_opt.cost if t_opt is not None else
                                             c_opt.length if c_opt is not None else opt.length)
    return PlanResult(success, reason, length, waypoints, None if opt is None else opt.length, opt, out, problem,
                      params, config, int(seed), preset, timing, refined=refined, cost=cost,
                      optimal_cost=optimal_cost, turn_optimum=t_opt, closed_loop=loop_info, **lattice)


class Planner:
    """One map, robot and node-set settings; :meth:`plan` answers queries on them.

    Args:
      map: an :class:`maps.OccupancyMap`, a file path, or None (or "builtin", as in a study spec) for the built-in map.
      resolution_m, spacing, radius, robot_radius, contact, nodes, memory_gb: as :func:`pipeline.plan`
        (spacing, radius and ``nodes="auto"`` are chosen from the map when not given:
        :func:`graph.derived_settings`; ``chosen`` names what was chosen).
      n_rays, ray_range: the polar rays (:func:`graph.build_problem`).
      graph_cache: where the built base is kept on disk (:func:`graph_cache_dir`): None (default:
        beside the compile cache when that is on), False (never), or a folder.
      progress: ``f(text)`` told what is being done.

    Bad settings raise before anything is built; the base is built at the first query, after
    that query's start and goal passed their checks (or with :meth:`build`).
    """

    def __init__(self, map: maps_lib.OccupancyMap | str | None = None, *, resolution_m: float | None = None,
                 spacing: int | None = None, radius: float | None = None, robot_radius: float | None = None,
                 contact: str = "forbidden", nodes: str = "auto", n_rays: int = 72,
                 ray_range: float | None = None, memory_gb: float | None = None, graph_cache=None,
                 progress: Callable[[str], None] | None = None):
        check_contact(contact, "Planner", error=ProblemError)
        check_nodes(nodes, "Planner", auto=True)
        check_resolution(resolution_m, "Planner")
        self.cache_dir = graph_cache_dir(graph_cache)
        if isinstance(map, str) and map == "builtin":  # the name a study spec uses for it
            map = None
        m = maps_lib.builtin_map() if map is None else (map if isinstance(map, maps_lib.OccupancyMap)
                                                         else maps_lib.load_map(map))
        self.map = with_resolution(m, resolution_m)
        self.builtin = map is None
        if robot_radius is None:
            robot_radius = default_robot_radius(self.map, metric=True if resolution_m is not None else None)
        spacing, radius, nodes, self.chosen = derived_settings(self.map, robot_radius, spacing, radius, nodes,
                                                               builtin=self.builtin)
        spacing, radius, robot_radius, n_rays, ray_range = _check_settings(
            self.map, spacing, radius, robot_radius, n_rays, ray_range, contact, nodes)
        self.estimate = check_memory(self.map, spacing, radius, nodes, memory_gb)  # before anything is built
        if progress is not None and self.map.occupied.size >= BIG_MAP_PIXELS:
            e = self.estimate
            progress(f"map {self.map.width} x {self.map.height} px: about {e['n_nodes']} lattice nodes x "
                     f"{e['n_slots']} stencil slots, {e['gb']:.1f} GB to build")
        self.settings = dict(spacing=spacing, radius=radius, robot_radius=robot_radius, n_rays=n_rays,
                             ray_range=ray_range, contact=contact, nodes=nodes)
        self.progress = progress
        self._base: MapBase | None = None
        self.timing: dict = {}

    @functools.cached_property
    def key(self) -> str:
        """The base's key: the map's cells, the settings, the package's source digest."""
        return base_key(self.map, self.settings, source_digest())

    def build(self) -> MapBase:
        """The base: from this process, else the disk cache, else built (and then cached)."""
        if self._base is None:
            self._base = cached_base(self.map, self.settings, self.key, self.cache_dir, self.progress, self.timing)
        return self._base

    def check_query(self, start, goal) -> tuple[tuple[int, int], tuple[int, int]]:
        """The start and goal as (x, y) ints, on the map and off its obstacles (cheap: nothing is
        built); the defaults are the thesis's on the built-in map. ProblemError otherwise."""
        if self.builtin:  # the thesis's start and goal by default (the map is loaded already)
            start = maps_lib.THESIS_START if start is None else start
            goal = maps_lib.THESIS_GOAL if goal is None else goal
        if start is None or goal is None:
            raise ValueError("start and goal are required for a map other than the built-in one")
        points = _check_point("start", start, self.map), _check_point("goal", goal, self.map)
        for name, xy in zip(("start", "goal"), points):
            _check_clear_local(name, xy, self.map.occupied, self.settings["robot_radius"])
        return points

    def problem(self, start=None, goal=None) -> Problem:
        """The planning problem of one query on the base (:func:`graph.build_problem`)."""
        start, goal = self.check_query(start, goal)
        base = self.build()
        s = self.settings
        prob = build_problem(self.map, start, goal, spacing=s["spacing"], radius=s["radius"],
                             robot_radius=s["robot_radius"], n_rays=s["n_rays"], ray_range=s["ray_range"],
                             contact=s["contact"], nodes=s["nodes"], base=base)
        return dataclasses.replace(prob, chosen=dict(self.chosen))

    def plan(self, start=None, goal=None, **options):
        """Plans one query: :func:`pipeline.plan`'s keywords other than the map's and the lattice's
        (cost, preset, seed, optimal, n_ants, n_iters, max_steps, progress, refine, closed_loop,
        and any :class:`Params` field). Returns a :class:`pipeline.PlanResult`."""
        return _plan_on(self, start, goal, **options)

    def __repr__(self) -> str:
        s = self.settings
        return (f"Planner({self.map.source!r}, {self.map.width} x {self.map.height} px, spacing {s['spacing']}, "
                f"radius {s['radius']:g}, robot radius {s['robot_radius']:g} px, nodes {s['nodes']!r}, "
                f"contact {s['contact']!r}, graph cache {self.cache_dir or 'off'})")


def plan(
    map: maps_lib.OccupancyMap | str | None = None,
    start=None,
    goal=None,
    *,
    resolution_m: float | None = None,
    spacing: int | None = None,
    radius: float | None = None,
    robot_radius: float | None = None,
    contact: str = "forbidden",
    nodes: str = "auto",
    cost: str = "length",
    preset: str = "default",
    seed: int = 0,
    optimal: bool = False,
    n_ants: int | None = None,
    n_iters: int | None = None,
    max_steps: int | None = None,
    progress: Callable[[str], None] | None = None,
    refine=False,
    closed_loop=None,
    memory_gb: float | None = None,
    graph_cache=None,
    **param_overrides,
) -> PlanResult:
    """Plans a path with a named preset (one query of a :class:`Planner` on the map).

    Args:
      map: an :class:`maps.OccupancyMap`, a file path, or None (or "builtin", as in a study spec) for the built-in thesis-like map.
      start, goal: (x, y) pixels; default the thesis's (50, 50) and (250, 250) on the built-in
        map (required for any other map).
      resolution_m: metres per pixel (finite, > 0) for a map that carries no resolution of its
        own (MovingAI ``.map``, 0/1 matrices, plain images, arrays): it replaces the loader's
        stand-in (1 m per cell for ``.map`` and matrices, 2 cm per pixel for images). A ROS YAML
        and the built-in map carry their own: a different value there is a ValueError, an equal
        one is accepted. See :func:`with_resolution`.
      spacing, radius: lattice spacing and reach radius, pixels; default (None) the built-in map's
        10 and 150, on any other map derived from it (:func:`graph.derived_settings`: spacing the
        robot radius, or coarser so the lattice has at most about 60k nodes; radius 8 spacings).
      robot_radius: pixels; default 20 cm in the map's resolution for the built-in map, maps
        with a metric resolution (image, ROS) and any map given ``resolution_m``; 0 for grid
        benchmarks (MovingAI, 0/1 matrices) without ``resolution_m`` (:func:`default_robot_radius`).
      contact: the collision rule's contact convention: ``"forbidden"`` (default; a move may not
        touch a blocked pixel's square) or ``"allowed"`` (the any-angle benchmarks' rule: touching
        blocked squares' edges and corners is allowed, squeezing between two blocked squares is
        not); see :func:`graph.build_problem`.
      nodes: the node set: ``"auto"`` (default: ``"lattice"`` on the built-in map; on any other
        ``"corners"`` where the obstacles have few convex corners, else ``"connected"``, so that a
        path is found wherever the free space joins start and goal; :func:`graph.derived_settings`),
        ``"lattice"``, ``"connected"`` (extra nodes where the lattice misses a narrow passage the
        free space has, e.g. one-cell doors at coarse spacing), ``"bridged"`` (also where the
        lattice's detours are long) or ``"corners"`` (a coarse lattice plus the obstacles' convex
        corners); see :func:`graph.build_problem`.
      cost: the colony's objective: ``"length"`` (default), ``"clearance"`` (each move's length x
        (1 + w_clear x the danger membership of its clearance); the ``safe`` preset's cost) or ``"turn"`` (length + w_turn x turn +
        w_moves x moves, thesis future work 5.2.1; give ``w_turn=`` / ``w_moves=``; with
        ``optimal`` the exact turn-aware optimum is computed too, within
        :data:`turn_cost.DEFAULT_MAX_WORK`).
      preset: ``thesis``, ``default``, ``safe``, ``acs1997`` or ``mmas`` (each in its ``cost`` version:
        :func:`presets.get_preset`).
      seed: integer >= 0.
      optimal: also compute the exact lattice optimum (and the gap).
      n_ants, n_iters, max_steps: override the preset's static settings (max_steps at most the
        n_nodes - 1 moves a walk without revisits can make). Not given, the preset's cap is rounded
        up to its size class (quarter octaves: at most 25 % more; 10 stays 10), so that, with the
        graph padded to its class, a similar query on another map reuses the compiled colony.
        Not given, on any map but the built-in one the ``default`` preset runs
        :data:`MAP_COLONY` (20 ants x 20 iterations; ``problem.chosen`` says so).
      progress: ``f(text)`` told what is being done; a long colony run then reports every tenth
        of its iterations (same results).
      refine: refine the colony's best path after the run (:func:`refine.refine_path`): False
        (default), ``"shortcut"`` (exact any-angle string pulling), ``"continuous"`` or True (the
        shortcut, then the smooth optax pass, taken only when it passes the exact collision rule).
        ``length`` and ``waypoints`` are then the refined path's; ``lattice_length`` and
        ``lattice_waypoints`` keep the colony's; ``gap_percent`` stays the lattice path's.
      closed_loop: None (default), or a :class:`pipeline.ClosedLoop`: every iteration's ants'
        paths are driven by that pure pursuit robot inside the colony, which ranks and deposits
        for the robot's time to goal plus a clearance-margin penalty (a collision is never the
        best); the walk is the preset's (``safe``: the clearance cost's). Not with ``cost="turn"``.
        ``closed_loop`` in the result says what the robot did.
      memory_gb: the most the build may need, GB (default half the machine's memory): past it the
        plan is refused before anything is built, naming the settings to change
        (:func:`graph.check_memory`).
      graph_cache: where the map's built graph is kept for the next query or command
        (:func:`planner.graph_cache_dir`): None (default: beside the compile cache when that is
        on, as in the CLI), False (never), or a folder. This process keeps the last few anyway.
      **param_overrides: any :class:`Params` field, e.g. ``alpha=2.0``.

    Returns:
      :class:`PlanResult`; ``timing`` holds ``load_s``, ``build_s`` (of which ``graph_s`` the map's
      part; ``graph_cached`` 1.0 when that came from a cache), ``preset_s``, ``optimum_s``
      or ``reachability_s``, ``compile_s``, ``run_s``, ``refine_s`` (with ``refine``) and
      ``total_s`` (seconds).
    """
    check_contact(contact, "plan", error=ProblemError)  # before the map is loaded
    check_nodes(nodes, "plan", auto=True)
    _check_options(cost, refine, closed_loop, param_overrides)
    check_resolution(resolution_m, "plan")
    t0 = time.perf_counter()
    (progress or (lambda text: None))("loading the map")
    planner = Planner(map, resolution_m=resolution_m, spacing=spacing, radius=radius, robot_radius=robot_radius,
                      contact=contact, nodes=nodes, memory_gb=memory_gb, graph_cache=graph_cache, progress=progress)
    load_s = time.perf_counter() - t0
    res = _plan_on(planner, start, goal, cost=cost, preset=preset, seed=seed, optimal=optimal, n_ants=n_ants,
                   n_iters=n_iters, max_steps=max_steps, progress=progress, refine=refine, closed_loop=closed_loop,
                   **param_overrides)
    res.timing.update(load_s=load_s, total_s=time.perf_counter() - t0)
    return res


def _check_options(cost, refine, closed_loop, param_overrides) -> dict:
    """The query options of :func:`plan` checked (before anything is built); returns the
    parameter overrides as floats, their names and ranges checked by :class:`Params`."""
    check_refine(refine)
    if cost not in COSTS:
        raise ValueError(f"plan cost must be one of {', '.join(repr(c) for c in COSTS)}, got {cost!r}")
    if closed_loop is not None:
        check_type(closed_loop, ClosedLoop, "plan closed_loop must be None or a pipeline.ClosedLoop")
        if cost == "turn":
            raise ValueError("the closed-loop colony walks under cost 'length' or 'clearance', not 'turn'")
    values = {}
    for k, v in param_overrides.items():
        try:
            values[k] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {k} must be a number, got {v!r}") from None
    Params().replace(**values)  # names and ranges, by Params' own checks, before the lattice is built
    return values


def _plan_on(planner: Planner, start, goal, *, cost: str = "length", preset: str = "default", seed: int = 0,
             optimal: bool = False, n_ants: int | None = None, n_iters: int | None = None,
             max_steps: int | None = None, progress: Callable[[str], None] | None = None, refine=False,
             closed_loop=None, **param_overrides) -> PlanResult:
    """One query of :func:`plan` on a :class:`Planner`: the options checked, then the start and
    goal, then the problem on the planner's base, the preset and the colony."""
    values = _check_options(cost, refine, closed_loop, param_overrides)
    weighted = [k for k in ("w_turn", "w_moves") if values.get(k, 0.0) != 0.0]
    if weighted and cost != "turn":
        raise ValueError(f"{' and '.join(weighted)} {'act' if len(weighted) > 1 else 'acts'} only under the turn-aware cost: pass cost='turn' (--cost turn)")
    if values.get("w_clear", 0.0) != 0.0 and not (cost == "clearance" or (preset == "safe" and cost == "length")):
        raise ValueError("w_clear acts only under the clearance cost: pass cost='clearance' (--cost clearance) "
                         "or preset='safe'")
    t1 = time.perf_counter()
    start, goal = planner.check_query(start, goal)  # before the base is built
    if progress is not None:
        planner.progress = progress
    prob = planner.problem(start, goal)
    t2 = time.perf_counter()
    pre = get_preset(preset, prob, cost=cost)
    params = pre.params.replace(**values)
    changes = {k: v for k, v in (("n_ants", n_ants), ("n_iters", n_iters), ("max_steps", max_steps)) if v is not None}
    budget = map_colony(planner, preset, closed_loop, changes)
    if budget:
        changes.update(budget)
        prob = dataclasses.replace(prob, chosen={**(prob.chosen or {}), **budget})
    if max_steps is None:  # the preset's cap, up to its size class: a similar query reuses the program
        changes["max_steps"] = min(round_shape(pre.config.max_steps, 8, "quarter")[0],
                                   max(prob.n_nodes - 1, pre.config.max_steps))
    config = pre.config.replace(**changes)
    t3 = time.perf_counter()
    res = plan_problem(prob, params, config, seed=seed, optimal=optimal, preset=preset, progress=progress,
                       refine=refine, closed_loop=closed_loop)
    res.timing.update(build_s=t2 - t1, preset_s=t3 - t2, graph_s=planner.timing.get("base_s", 0.0),
                      graph_cached=float(planner.timing.get("base_source") in ("memory", "disk")),
                      total_s=time.perf_counter() - t1)
    return res


def map_colony(planner: Planner, preset: str, closed_loop, given: dict) -> dict:
    """The part of :data:`MAP_COLONY` a query on ``planner`` takes: off the built-in map, under a
    preset of :data:`MAP_COLONY_PRESETS` and without the closed loop, the budget settings not in
    ``given`` (the query's own n_ants / n_iters / max_steps); else none."""
    if planner.builtin or preset not in MAP_COLONY_PRESETS or closed_loop is not None:
        return {}
    return {k: v for k, v in MAP_COLONY.items() if k not in given}


#: plan()'s keyword defaults, the one declaration of the planning options (navigate() and the CLI
#: take theirs from here): spacing, radius, robot_radius, contact, nodes, cost, preset, seed, ...
PLAN_DEFAULTS = {name: q.default for name, q in inspect.signature(plan).parameters.items()
                 if q.kind is inspect.Parameter.KEYWORD_ONLY}


def plan_closed_loop(problem: Problem, params: Params | None = None, config: ColonyConfig | None = None, *,
                     preset: str = "safe", loop: LoopParams = LoopParams(), seed: int = 0,
                     horizon: int | None = None, dt: float = 0.1, mode: str = "matlab",
                     integrator: str = "exact", optimal: bool = False, refine=False):
    """Runs one closed-loop colony on a built problem (module docstring) -> :class:`pipeline.PlanResult`.

    Args:
      problem: :func:`graph.build_problem` (its map's resolution and robot radius; plan for
        the robot that drives: ``robot_radius = loop.robot.footprint_radius_m / resolution``).
      params, config: the base colony; default the ``preset``'s (``"safe"``: the clearance
        cost's walk; ``"default"``: the length cost's).
      loop, horizon, dt, mode, integrator: the robot inside the colony (:class:`ClosedLoop`).
      seed, optimal, refine: as :func:`pipeline.plan_problem`.
    Returns:
      a :class:`pipeline.PlanResult` whose ``closed_loop`` dict has what the robot did
      (:func:`run`); ``cost`` is the path's cost under ``config.cost``, ``colony.best_length``
      the robot cost. No drivable path is a result (``success`` False, the reason).
    """
    check_type(problem, Problem, "problem must be a fuzzy_acs_jax.Problem")
    spec = ClosedLoop(loop, dt, mode, integrator, horizon)
    if params is None or config is None:
        pre = get_preset(preset, problem)
        params = pre.params if params is None else params
        config = pre.config if config is None else config
    return plan_problem(problem, params, config, seed=seed, optimal=optimal, preset=f"{preset}+closed-loop",
                        refine=refine, closed_loop=spec)
