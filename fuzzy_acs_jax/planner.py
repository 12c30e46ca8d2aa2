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
import math
import os
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from . import maps as maps_lib
from .io import finite_or_none, provenance, versions, write_json_atomic
from . import colony
from .colony import ColonyResult, check_problem_fits, check_seed, make_solver
from . import compile_cache
from .compile_cache import CacheEvents
from .optimum import OptimumResult, fewest_moves, optimal_path
from .params import ColonyConfig, Params
from .presets import get_preset
from .params import COSTS
from .problem import Problem, ProblemError, build_problem, check_contact, check_nodes
from .refine import RefineResult, refine_path
from .attract import edge_cost
from .turn_cost import TurnOptimumResult, path_cost, turn_optimum

__all__ = ["PlanResult", "plan", "plan_problem", "REFINE_MODES", "load_plan_map", "with_resolution",
           "check_resolution", "default_robot_radius", "scale_text"]

#: ``refine=`` values: off, the exact shortcut only, shortcut then the smooth pass (True = "continuous").
REFINE_MODES = (False, "shortcut", "continuous", True)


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
        "length"``, the turn-aware cost (:func:`turn_cost.path_cost`) under ``"turn"``.
      optimal_cost: the exact optimum of that objective on the lattice (``optimal_length``, or
        :func:`turn_cost.turn_optimum`'s cost), None unless ``optimal``.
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
        from .plotting import plot_plan

        return plot_plan(self, path, **kwargs)


#: Above this many candidate evaluations (iterations x ants x cap x slots) a plan with a progress
#: callback runs its iterations in chunks and reports after each (about a second of work here).
CHUNKED_WORK = 5e7


def _run_colony(problem: Problem, params: Params, config: ColonyConfig, key, progress, timing: dict):
    """One colony; in chunks of iterations with a report after each when the run is long."""
    g = problem.graph
    work = config.n_iters * config.n_ants * config.max_steps * problem.n_slots
    if progress is None or work < CHUNKED_WORK or config.n_iters < 10:
        compiled = compile_cache.compiled(("colony", config), make_solver(config), (g, params, key), timing)
        t = time.perf_counter()
        out = jax.block_until_ready(compiled(g, params, key))
        timing["run_s"] = time.perf_counter() - t
        return out
    # the same iterations, a tenth at a time (at most two programs: the chunk and the rest);
    # the same bits as one call (tested)
    n = config.n_iters
    chunk = -(-n // 10)
    sizes = [chunk] * (n // chunk) + ([n % chunk] if n % chunk else [])
    t = time.perf_counter()
    before = CacheEvents.snapshot()
    init = jax.jit(lambda gg, pp, kk: colony.init(gg, pp, config, kk)).lower(g, params, key).compile()
    state = init(g, params, key)
    runs = {c: jax.jit(functools.partial(colony.run, config=config, n_iters=c)).lower(g, params, state).compile()
            for c in set(sizes)}
    timing["compile_s"] = time.perf_counter() - t
    timing["compile_cache"] = CacheEvents.verdict(before)
    t = time.perf_counter()
    metrics, done = [], 0
    for c in sizes:
        state, m = runs[c](g, params, state)
        metrics.append(m)
        done += c
        best = float(m.best_length[-1])
        progress(f"colony iteration {done}/{n}, best {best:.2f} px" if math.isfinite(best)
                 else f"colony iteration {done}/{n}, no path yet")
    metrics = jax.tree.map(lambda *xs: jnp.concatenate(xs), *metrics)
    out = jax.block_until_ready(jax.jit(colony.result)(g, state, metrics))
    timing["run_s"] = time.perf_counter() - t
    return out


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
    if not isinstance(params, Params) or not isinstance(config, ColonyConfig):
        raise ValueError("params and config must be a fuzzy_acs_jax.Params and ColonyConfig")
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
        from . import closed_loop as closed_loop_lib

        if not isinstance(closed_loop, closed_loop_lib.ClosedLoop):
            raise ValueError(f"closed_loop must be a closed_loop.ClosedLoop, got {type(closed_loop).__name__}")
        report("compiling and running the closed-loop colony (the robot drives every ant's path)")
        out, base_cost, loop_info = closed_loop_lib.run(problem, params, config, closed_loop, seed, timing)
    else:
        report("compiling and running the colony")
        out = jax.device_get(_run_colony(problem, params, config, jax.random.key(int(seed)), progress, timing))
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


def plan(
    map: maps_lib.OccupancyMap | str | None = None,
    start=None,
    goal=None,
    *,
    resolution_m: float | None = None,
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
    refine=False,
    closed_loop=None,
    **param_overrides,
) -> PlanResult:
    """Plans a path with a named preset.

    Args:
      map: an :class:`maps.OccupancyMap`, a file path, or None for the built-in thesis-like map.
      start, goal: (x, y) pixels; default the thesis's (50, 50) and (250, 250) on the built-in
        map (required for any other map).
      resolution_m: metres per pixel (finite, > 0) for a map that carries no resolution of its
        own (MovingAI ``.map``, 0/1 matrices, plain images, arrays): it replaces the loader's
        stand-in (1 m per cell for ``.map`` and matrices, 2 cm per pixel for images). A ROS YAML
        and the built-in map carry their own: a different value there is a ValueError, an equal
        one is accepted. See :func:`with_resolution`.
      spacing, radius: lattice spacing and reach radius, pixels.
      robot_radius: pixels; default 20 cm in the map's resolution for the built-in map, maps
        with a metric resolution (image, ROS) and any map given ``resolution_m``; 0 for grid
        benchmarks (MovingAI, 0/1 matrices) without ``resolution_m`` (:func:`default_robot_radius`).
      contact: the collision rule's contact convention: ``"forbidden"`` (default; a move may not
        touch a blocked pixel's square) or ``"allowed"`` (the any-angle benchmarks' rule: touching
        blocked squares' edges and corners is allowed, squeezing between two blocked squares is
        not); see :func:`problem.build_problem`.
      nodes: the node set: ``"lattice"`` (default), ``"connected"`` (extra nodes where the lattice
        misses a narrow passage the free space has, e.g. one-cell doors at coarse spacing) or
        ``"bridged"`` (also where the lattice's detours are long); see :func:`problem.build_problem`.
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
        n_nodes - 1 moves a walk without revisits can make).
      progress: ``f(text)`` told what is being done; a long colony run then reports every tenth
        of its iterations (same results).
      refine: refine the colony's best path after the run (:func:`refine.refine_path`): False
        (default), ``"shortcut"`` (exact any-angle string pulling), ``"continuous"`` or True (the
        shortcut, then the smooth optax pass, taken only when it passes the exact collision rule).
        ``length`` and ``waypoints`` are then the refined path's; ``lattice_length`` and
        ``lattice_waypoints`` keep the colony's; ``gap_percent`` stays the lattice path's.
      closed_loop: None (default), or a :class:`closed_loop.ClosedLoop`: every iteration's ants'
        paths are driven by that pure pursuit robot inside the colony, which ranks and deposits
        for the robot's time to goal plus a clearance-margin penalty (a collision is never the
        best); the walk is the preset's (``safe``: the clearance cost's). Not with ``cost="turn"``.
        ``closed_loop`` in the result says what the robot did.
      **param_overrides: any :class:`Params` field, e.g. ``alpha=2.0``.

    Returns:
      :class:`PlanResult`; ``timing`` holds ``load_s``, ``build_s``, ``preset_s``, ``optimum_s``
      or ``reachability_s``, ``compile_s``, ``run_s``, ``refine_s`` (with ``refine``) and
      ``total_s`` (seconds).
    """
    check_contact(contact, "plan", error=ProblemError)  # before the map is loaded
    check_nodes(nodes, "plan")
    check_refine(refine)
    if cost not in COSTS:
        raise ValueError(f"plan cost must be one of {', '.join(repr(c) for c in COSTS)}, got {cost!r}")
    check_resolution(resolution_m, "plan")
    if closed_loop is not None:
        from .closed_loop import ClosedLoop

        if not isinstance(closed_loop, ClosedLoop):
            raise ValueError(f"plan closed_loop must be None or a closed_loop.ClosedLoop, got {type(closed_loop).__name__}")
        if cost == "turn":
            raise ValueError("the closed-loop colony walks under cost 'length' or 'clearance', not 'turn'")
    report = progress or (lambda text: None)
    t0 = time.perf_counter()
    report("loading the map")
    m, start, goal = load_plan_map(map, start, goal, resolution_m)
    values = {}
    for k, v in param_overrides.items():
        try:
            values[k] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {k} must be a number, got {v!r}") from None
    Params().replace(**values)  # names and ranges, by Params' own checks, before the lattice is built
    weighted = [k for k in ("w_turn", "w_moves") if values.get(k, 0.0) != 0.0]
    if weighted and cost != "turn":
        raise ValueError(f"{' and '.join(weighted)} {'act' if len(weighted) > 1 else 'acts'} only under the turn-aware cost: pass cost='turn' (--cost turn)")
    if values.get("w_clear", 0.0) != 0.0 and not (cost == "clearance" or (preset == "safe" and cost == "length")):
        raise ValueError("w_clear acts only under the clearance cost: pass cost='clearance' (--cost clearance) "
                         "or preset='safe'")
    if robot_radius is None:
        robot_radius = default_robot_radius(m, metric=True if resolution_m is not None else None)
    t1 = time.perf_counter()
    report("building the lattice and the moves")
    prob = build_problem(m, start, goal, spacing=spacing, radius=radius, robot_radius=robot_radius, contact=contact,
                         nodes=nodes)
    t2 = time.perf_counter()
    pre = get_preset(preset, prob, cost=cost)
    params = pre.params.replace(**values)
    changes = {k: v for k, v in (("n_ants", n_ants), ("n_iters", n_iters), ("max_steps", max_steps)) if v is not None}
    config = pre.config.replace(**changes)
    t3 = time.perf_counter()
    res = plan_problem(prob, params, config, seed=seed, optimal=optimal, preset=preset, progress=progress,
                       refine=refine, closed_loop=closed_loop)
    res.timing.update(load_s=t1 - t0, build_s=t2 - t1, preset_s=t3 - t2, total_s=time.perf_counter() - t0)
    return res


def default_robot_radius(m: maps_lib.OccupancyMap, metric: bool | None = None) -> float:
    """The default robot radius in pixels: 20 cm (the thesis robot's 40 cm diameter) in the map's
    resolution for metric maps, 0 (a point robot) for grid benchmarks.

    Args:
      m: the map.
      metric: True when the map's resolution is known to be metric (``plan(resolution_m=...)``
        gave it one); None guesses from the map: MovingAI ``.map`` and 0/1 matrix files
        (``.txt`` / ``.csv`` / ``.dat``) and maps of 0.5 m per pixel or coarser are grid benchmarks.
    """
    src = (m.source or "").lower()
    if not metric and (src.endswith((".map", ".txt", ".csv", ".dat")) or m.resolution_m >= 0.5):
        return 0.0
    return 0.20 / m.resolution_m


def check_resolution(resolution_m, owner: str = "plan") -> float | None:
    """``resolution_m`` as a float (None stays None); ValueError unless it is a finite number > 0."""
    if resolution_m is None:
        return None
    try:
        v = float(resolution_m)
    except (TypeError, ValueError):
        raise ValueError(f"{owner} resolution_m must be a number of metres per pixel, got {resolution_m!r}") from None
    if isinstance(resolution_m, bool) or not (math.isfinite(v) and v > 0):
        raise ValueError(f"{owner} resolution_m must be a finite number > 0 (metres per pixel), got {resolution_m!r}")
    return v


def _own_resolution(m: maps_lib.OccupancyMap) -> bool:
    """True for maps that carry their resolution: a ROS YAML and the built-in map."""
    src = m.source or ""
    if src.lower().endswith((".yaml", ".yml")):
        return True
    return os.path.isfile(src) and os.path.realpath(src) == os.path.realpath(maps_lib.builtin_map_path())


def with_resolution(m: maps_lib.OccupancyMap, resolution_m: float | None) -> maps_lib.OccupancyMap:
    """The map at ``resolution_m`` metres per pixel (``m`` itself when None or already equal).

    Maps without a resolution of their own (MovingAI ``.map``, 0/1 matrices, plain images,
    arrays and generated maps) take the value; a ROS YAML and the built-in map carry theirs, and a
    different value is a ValueError naming the file and both values.
    """
    res = check_resolution(resolution_m, "plan")
    if res is None or math.isclose(res, m.resolution_m, rel_tol=1e-9, abs_tol=0.0):
        return m
    if _own_resolution(m):
        what = "the built-in map" if not m.source.lower().endswith((".yaml", ".yml")) else "the ROS map"
        raise ValueError(f"{what} {m.source!r} has its own resolution {m.resolution_m:g} m/px, but "
                         f"resolution_m={res:g} (--resolution {res:g}) was given: leave it out for this map")
    return dataclasses.replace(m, resolution_m=res)


def load_plan_map(map, start, goal, resolution_m: float | None = None):
    """The map ``plan`` plans on and its start and goal: (OccupancyMap, start, goal).

    Args:
      map: an OccupancyMap, a file path, or None for the built-in map.
      start, goal: (x, y) px; default the thesis's on the built-in map, required on any other.
      resolution_m: see :func:`with_resolution`.
    """
    m = maps_lib.builtin_map() if map is None else (map if isinstance(map, maps_lib.OccupancyMap)
                                                    else maps_lib.load_map(map))
    m = with_resolution(m, resolution_m)
    if map is None:
        start = maps_lib.THESIS_START if start is None else start
        goal = maps_lib.THESIS_GOAL if goal is None else goal
    if start is None or goal is None:
        raise ValueError("start and goal are required for a map other than the built-in one")
    return m, start, goal


def scale_text(resolution_m: float, robot_radius_px: float) -> str:
    """What a summary line says about the scale: ``"0.02 m/px, robot radius 10 px (0.20 m)"``."""
    return (f"{float(resolution_m):g} m/px, robot radius {float(robot_radius_px):g} px "
            f"({float(robot_radius_px) * float(resolution_m):.2f} m)")
