"""The closed-loop colony: every ant's path is driven by the pure pursuit robot inside the colony.

Beyond the thesis: the colony ranks, keeps and deposits for what the robot experienced
(:func:`robot_cost`: the time to goal in pixels plus a clearance hinge; +inf on a collision).

>>> res = closed_loop.plan_closed_loop(problem, seed=0)       # the safe preset's walk
>>> res.waypoints, res.closed_loop["time_to_goal_s"], res.closed_loop["min_clearance_m"]

The cost, its units, and plan() / navigate(closed_loop=True): docs/design/following.md, "The closed-loop colony".
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import colony
from .. import graph as ls
from .. import maps as maps_lib
from ..colony import ColonyConfig, Params, attract
from ..exact import optimal_path
from ..graph import MoveGraph, Problem
from ..pursuit import DiffDrive, PursuitConfig, PursuitParams, drive, regulation_on
from ..util import check_range, check_type, compile_cache, pytree_dataclass

__all__ = ["LoopParams", "LoopStats", "ClosedLoop", "robot_cost", "make_closed_loop_solver", "run", "default_horizon", "MATLAB_PURSUIT", "loop_config"]


#: The controller the closed loop drives by default: MATLAB's controllerPurePursuit lookahead
#: (0.5 m) at the thesis robot's 0.3 m/s (docs/thesis.md section 2).
MATLAB_PURSUIT = PursuitParams(lookahead_m=0.5, v_m_s=0.3, max_omega=2.0, goal_radius_m=0.1)


@pytree_dataclass
@dataclasses.dataclass(frozen=True)
class LoopParams:
    """The swept numbers of the closed loop (pytree leaves: vmap / sweep over them).

    Attributes:
      pursuit: the controller (:class:`pursuit.PursuitParams`).
      robot: the robot (:class:`pursuit.DiffDrive`; its footprint radius is the clearance's).
      margin_m: clearance below which a run pays [m], >= 0 (default 0.05 m).
      w_margin: what a metre of clearance below the margin costs, in metres of path (>= 0;
        default 10: 1 cm short of the margin costs as much as 10 cm more driving).
    """

    pursuit: PursuitParams = MATLAB_PURSUIT
    robot: DiffDrive = DiffDrive()
    margin_m: float | jax.Array = 0.05  # f32[] [m]
    w_margin: float | jax.Array = 10.0  # f32[] [m / m]

    def __post_init__(self):
        check_range("LoopParams", "margin_m", self.margin_m, 0.0)
        check_range("LoopParams", "w_margin", self.w_margin, 0.0)


class LoopStats(NamedTuple):
    """What the robot did in one iteration (``IterationMetrics.aux``; a scan stacks them)."""

    robot_steps: jax.Array  # i32[] steps driven by all ants' robots (sum over ants)
    loop_steps: jax.Array   # i32[] iterations of the batched drive loop (the slowest robot's)
    drivable: jax.Array     # f32[] share of ants whose path the robot drove to the goal without a collision


compile_cache.register_result_type(LoopStats)  # the closed loop's traced program is kept on disk


def loop_config(max_steps: int, horizon: int, dt: float = 0.1, mode: str = "matlab",
                integrator: str = "exact", regulated: bool = False) -> PursuitConfig:
    """The follower's static config for ant paths of at most ``max_steps`` moves."""
    return PursuitConfig(horizon=horizon, dt=dt, mode=mode, integrator=integrator, regulated=regulated,
                         max_waypoints=max_steps + 1)


def robot_cost(graph: MoveGraph, nodes, ok, loop: LoopParams, pconfig: PursuitConfig, distance_px, resolution_m):
    """The robot-experienced cost of each ant's path (module docstring), all ants at once.

    Args:
      graph: the move graph (``graph.xy`` in pixels).
      nodes: i32[A, S + 1] the ants' paths, -1 padded; ok: bool[A] the ant arrived.
      loop: :class:`LoopParams`; pconfig: static, ``max_waypoints == S + 1``.
      distance_px: f32[H, W] the map's distance field (``maps.distance_field_px``).
      resolution_m: f32[] metres per pixel.
    Returns:
      (cost f32[A] [px], :class:`LoopStats`, rollout :class:`rollout.DriveResult`).
    """
    valid = nodes >= 0
    n_valid = jnp.sum(valid, axis=1).astype(jnp.int32)                       # [A]
    xy = graph.xy[jnp.maximum(nodes, 0)]                                     # [A, S + 1, 2] px
    last = jnp.take_along_axis(xy, jnp.maximum(n_valid - 1, 0)[:, None, None], axis=1)
    xy = jnp.where(valid[..., None], xy, last) * resolution_m                # padded by the goal, m
    wx, wy = xy[..., 0].T, xy[..., 1].T                                      # [S + 1, A]: robots minor
    theta = jnp.arctan2(wy[1] - wy[0], wx[1] - wx[0])
    start = jnp.stack([wx[0], wy[0], theta])
    d = drive(wx, wy, n_valid, start, loop.pursuit, loop.robot, pconfig, distance_px, resolution_m, active=ok)
    good = ok & d.reached & ~d.collided
    t = d.steps.astype(jnp.float32) * pconfig.dt
    short = jnp.maximum(loop.margin_m - d.min_clearance_m, 0.0)
    cost = jnp.where(good, (t * loop.pursuit.v_m_s + loop.w_margin * short) / resolution_m, jnp.inf)
    stats = LoopStats(robot_steps=jnp.sum(d.steps), loop_steps=d.loop_steps,
                      drivable=jnp.mean(good.astype(jnp.float32)))
    return cost, stats, d


def _solve(graph, params, key, loop, distance_px, resolution_m, config: ColonyConfig, pconfig: PursuitConfig):
    """One closed-loop colony: (ColonyResult with robot costs, LoopStats [I], base cost f32[])."""
    def hook(nodes, slots, ok, cost):
        c, stats, _ = robot_cost(graph, nodes, ok, loop, pconfig, distance_px, resolution_m)
        return c, stats

    state, metrics = colony.run(graph, params, colony.init(graph, params, config, key), config, config.n_iters,
                                path_cost=hook)
    out = colony.result(graph, state, metrics._replace(aux=None))
    base = ls.path_length(attract.edge_cost(graph, params, config), state.best.nodes, state.best.slots)
    return out, metrics.aux, jnp.where(out.success, base, jnp.inf)


def make_closed_loop_solver(config: ColonyConfig, pconfig: PursuitConfig, *, batched: bool = False):
    """A jitted ``f(graph, params, key, loop, distance_px, resolution_m) -> (ColonyResult,
    LoopStats [I], base_cost f32[])``; with ``batched=True`` ``jax.vmap`` over keys key[B] and
    params / loop leaves f32[B] (or scalars), a leading axis B on every result. ``best_length``
    is the robot cost (module docstring), ``base_cost`` the best path's cost under
    ``config.cost`` (its length, or the clearance cost). One compile per (config, pconfig)."""
    check_type(config, ColonyConfig, "config must be a ColonyConfig")
    check_type(pconfig, PursuitConfig, "pconfig must be a PursuitConfig")
    if pconfig.max_waypoints != config.max_steps + 1:
        raise ValueError(f"pconfig.max_waypoints must be config.max_steps + 1 = {config.max_steps + 1}, "
                         f"got {pconfig.max_waypoints} (use closed_loop.loop_config)")
    if config.cost == "turn":
        raise ValueError("the closed-loop colony walks under cost 'length' or 'clearance', got 'turn'")
    return _jitted(config, pconfig, bool(batched))


@functools.lru_cache(maxsize=16)
def _jitted(config, pconfig, batched):
    if not batched:
        return jax.jit(functools.partial(_solve, config=config, pconfig=pconfig))
    f = functools.partial(_solve, config=config.replace(early_exit=False), pconfig=pconfig)

    def many(graph, params, keys, loop, distance_px, resolution_m):
        p_axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) > 0 else None, params)
        l_axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) > 0 else None, loop)
        return jax.vmap(f, in_axes=(None, p_axes, 0, l_axes, None, None))(graph, params, keys, loop, distance_px,
                                                                            resolution_m)
    return jax.jit(many)


_COMPILED = compile_cache._COMPILED  # the process's compiled programs (shared with plan())


@dataclasses.dataclass(frozen=True)
class ClosedLoop:
    """How a planner runs the closed loop (``pipeline.plan(closed_loop=...)``).

    Attributes:
      loop: the swept numbers (:class:`LoopParams`: controller, robot, margin, its weight).
      dt, mode, integrator, regulated: the follower's static settings (as :func:`pipeline.follow`;
        ``regulated`` None: on when the controller switches a regulation term on).
      horizon: the follower's step cap; None: three times the shortest path's driving time + 100
        steps (:func:`default_horizon`). A robot not at its goal by then costs +inf.
    """

    loop: LoopParams = LoopParams()
    dt: float = 0.1
    mode: str = "matlab"
    integrator: str = "exact"
    horizon: int | None = None
    regulated: bool | None = None

    def __post_init__(self):
        check_type(self.loop, LoopParams, "ClosedLoop loop must be a closed_loop.LoopParams")
        if self.regulated is None:
            object.__setattr__(self, "regulated", regulation_on(self.loop.pursuit))
        PursuitConfig(horizon=1000 if self.horizon is None else self.horizon, dt=self.dt, mode=self.mode,
                      integrator=self.integrator, regulated=self.regulated)  # by PursuitConfig's own checks

    def describe(self) -> str:
        p, r = self.loop.pursuit, self.loop.robot
        return (f"lookahead {float(p.lookahead_m):g} m, {float(p.v_m_s):g} m/s, footprint radius "
                f"{float(r.footprint_radius_m):g} m")


def default_horizon(problem: Problem, pursuit: PursuitParams, dt: float) -> int:
    """Steps enough to drive three times the shortest path at the commanded speed (+100)."""

    length = optimal_path(problem).length
    length = 0.0 if not math.isfinite(length) else length
    return int(math.ceil(3.0 * length * problem.map.resolution_m / (float(pursuit.v_m_s) * dt))) + 100


def run(problem: Problem, params: Params, config: ColonyConfig, spec: ClosedLoop, seed: int, timing: dict):
    """One closed-loop colony on the host: (ColonyResult, base cost float, info dict).

    ``info`` (``PlanResult.closed_loop``): ``robot_cost`` [px], ``time_to_goal_s`` and
    ``min_clearance_m`` of the best path's drive inside the colony (None without one),
    ``drivable`` (per iteration), ``robot_steps``, ``loop_steps``, ``robot_steps_per_s``,
    ``horizon``, ``controller``. ``timing`` gains ``compile_s`` (and its parts, as
    :func:`compile_cache.compiled` gives them) and ``run_s``. The compiled program is kept per
    process (a study of many queries on one graph shape, or many seeds, compiles once)."""
    loop = spec.loop
    horizon = default_horizon(problem, loop.pursuit, spec.dt) if spec.horizon is None else spec.horizon
    pconfig = loop_config(config.max_steps, horizon, spec.dt, spec.mode, spec.integrator, spec.regulated)
    dist = jnp.asarray(maps_lib.distance_field_px(problem.map.occupied, problem.distance), jnp.float32)
    res = jnp.float32(problem.map.resolution_m)
    args = (problem.graph, params, jax.random.key(int(seed)), loop, dist, res)
    compiled = compile_cache.compiled(("closed_loop", config, pconfig), make_closed_loop_solver(config, pconfig),
                                      args, timing)
    t = time.perf_counter()
    out, stats, base = jax.block_until_ready(compiled(*args))
    timing["run_s"] = time.perf_counter() - t
    out, stats, base = jax.device_get((out, stats, base))
    robot_steps = int(np.sum(stats.robot_steps))
    info = {"robot_cost": float(out.best_length), "time_to_goal_s": None, "min_clearance_m": None,
            "drivable": np.asarray(stats.drivable).tolist(), "robot_steps": robot_steps,
            "loop_steps": int(np.sum(stats.loop_steps)), "robot_steps_per_s": robot_steps / max(timing["run_s"], 1e-9),
            "horizon": horizon, "dt": spec.dt, "controller": spec.describe()}
    if bool(out.success):  # the best path's own drive, for the report (the colony kept only its cost)
        _, _, d = jax.device_get(robot_cost(problem.graph, jnp.asarray(out.best_nodes[None, :]),
                                            jnp.ones((1,), bool), loop, pconfig, dist, res))
        info.update(time_to_goal_s=float(d.steps[0]) * spec.dt, min_clearance_m=float(d.min_clearance_m[0]))
    return out, float(base), info


def no_drivable_path_reason(spec: ClosedLoop, info: dict, out) -> str:
    return (f"the robot ({spec.describe()}) drove none of the ants' paths to the goal without a collision "
            f"within {info['horizon']} steps (share of arrived ants per iteration: max {float(np.max(out.arrived)):.2f})")
