"""The robot's loop among moving obstacles, in one XLA program (issue 21 item 2): sense, update the
belief, replan when the path is blocked (or every k steps), follow with pure pursuit; ``jax.vmap``
over scenes and seeds.

The loop is two nested ``lax.while_loop``s: the outer one replans (the belief masks the move graph
built once on the host, the current pose is attached as the start, then the colony, warm or cold,
or the exact search plans), the inner one drives until the goal, a collision, the horizon or a
replan trigger. Under ``jax.vmap`` a batch runs until its last scene is done; the finished ones
keep their state.

Perception is object-level (a project choice, documented in docs/dynamic.md): the sensor tells
which disc or block a beam hit (``sensor.sense_objects``); a seen disc's position is its centre,
its velocity the difference of two looks over their time apart; a block is known from the scan
that sees it until a scan sees its area empty. The static map is known, or, with
``LoopConfig.unknown_map`` (a scene with ``[sensor]``), learnt from the sensor's returns
(:mod:`mapping`).

The speed law: the robot scales its speed and turn rate by min(1, s / margin), s the smallest
predicted separation from a seen disc over the next ``predict_s`` seconds (both moving at their
current velocities, sampled every 0.5 s), so it slows and stops for a disc coming at it; the
thesis's robot stops and turns where the obstacle density ahead is high (its polar obstacle
density, section 2.4).
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .. import maps
from ..colony import ColonyConfig, Params
from ..colony.pheromone import Pheromone
from ..graph import MoveGraph
from ..pursuit import DiffDrive, PursuitConfig, PursuitParams, kinematics
from ..pursuit.controller import controller, geometry, hypot, initial_state
from ..util import check_choice, check_int, check_range, pytree_dataclass
from .mapping import (
    MapBelief,
    disc_offsets,
    empty_belief,
    grid_blocked_moves,
    path_hits_grid,
    segment_hits_grid,
    update_map,
)
from .replan import (
    UNREACHABLE,
    attach_start,
    blocked_moves,
    colony_replan,
    cost_to_go,
    exact_path,
    masked_graph,
    segment_box_distance,
    segment_point_distance,
    segments_ahead,
)
from .scene import SceneArrays
from .sensor import SensorConfig, sense_objects
from .world import block_clearance_m, disc_positions, moving_separation_m

__all__ = ["REPLANNERS", "TRIGGERS", "LoopConfig", "LoopParams", "LoopResult", "run_loop", "replan_once"]

REPLANNERS = ("colony", "exact", "none")
TRIGGERS = ("blocked", "period")


@dataclasses.dataclass(frozen=True)
class LoopConfig:
    """Static settings of the loop (one compile per value).

    Attributes:
      replanner: ``"colony"``, ``"exact"`` (the shortest path on the masked graph: what a D* Lite /
        A* replanner gives) or ``"none"`` (plan once on the static map, then follow without
        slowing for anything: today's pipeline, the colony's path driven as
        :func:`drive.drive_scene` drives it).
      warm: the colony keeps its pheromone from one replan to the next (evaporated once), else starts
        at tau0 each time.
      replan: ``"blocked"`` (when the path ahead is blocked, at most every ``min_gap`` steps) or
        ``"period"`` (every ``period`` steps).
      period, min_gap: steps. horizon: control steps in all. max_replans: outer rounds at most.
      check_px: how far from the robot [px] a blockage of its path triggers a replan, and a seen
        disc masks moves (a disc further away will have moved on when the robot gets there).
      pursuit: the follower's PursuitConfig (its ``horizon`` unused; ``max_waypoints`` = colony
        max_steps + 2: the pose, then the path's nodes). sensor: the SensorConfig. colony: its
        ColonyConfig (n_ants x n_iters = the work per replan).
      predict_s: the speed law's look-ahead [s].
      unknown_map: the robot does not know the static map (a scene with ``[sensor]``): the graph
        is built on the empty map, ``inflated`` is only the map's edge band, and the static map
        is learnt from the sensor's returns (:mod:`mapping`), each stamped ``belief_radius_px``
        wide (static: the planning radius), and masks the moves (``move_samples`` samples each;
        the path ahead is checked with the same samples, so a new plan never triggers a replan
        itself). A wall just learnt on the path ahead triggers a replan at once.
      record: keep every pose driven (``LoopResult.trace`` f32[horizon + 1, 3]; else f32[0, 3]):
        for one robot's figure, not for batches (under ``jax.vmap`` each step then selects the
        whole buffer).
    """

    colony: ColonyConfig
    pursuit: PursuitConfig
    sensor: SensorConfig
    replanner: str = "colony"
    warm: bool = True
    replan: str = "blocked"
    period: int = 20
    min_gap: int = 5
    horizon: int = 3000
    max_replans: int = 64
    check_px: float = 100.0
    predict_s: float = 2.0
    record: bool = False
    unknown_map: bool = False
    belief_radius_px: float = 0.0
    move_samples: int = 32

    def __post_init__(self):
        check_choice("LoopConfig", "replanner", self.replanner, REPLANNERS)
        check_choice("LoopConfig", "replan", self.replan, TRIGGERS)
        for name in ("period", "min_gap", "horizon", "max_replans", "move_samples"):
            check_int("LoopConfig", name, getattr(self, name), lo=1)
        check_range("LoopConfig", "check_px", self.check_px, 0.0, lo_open=True)
        check_range("LoopConfig", "predict_s", self.predict_s, 0.0)
        check_range("LoopConfig", "belief_radius_px", self.belief_radius_px, 0.0, lo_open=self.unknown_map)
        if self.pursuit.max_waypoints != self.colony.max_steps + 2:
            raise ValueError(f"LoopConfig pursuit.max_waypoints must be colony.max_steps + 2 = "
                             f"{self.colony.max_steps + 2}, got {self.pursuit.max_waypoints}")


@pytree_dataclass
@dataclasses.dataclass(frozen=True)
class LoopParams:
    """Swept numbers (pytree leaves): the controller, the robot, the colony, the speed law's margin
    [m], the planning radius [px] (the footprint's plus half a pixel, as ``navigate``'s), the extra
    clearance kept from a seen disc when masking moves [m]."""

    pursuit: PursuitParams
    robot: DiffDrive
    colony: Params
    margin_m: float = 0.1
    radius_px: float = 10.5
    disc_margin_m: float = 0.1


class LoopResult(NamedTuple):
    """Per robot: ``reached`` (without a collision), ``collided``, ``collided_with`` (0 none, 1
    static, 2 moving), ``time_to_goal_s`` (NaN if not reached), ``steps``, ``distance_m``,
    ``replans`` (after the first plan), ``planned`` (the first plan found a path),
    ``min_clearance_m`` (static map and blocks), ``min_separation_m`` (discs), ``replan_cost_px``
    (the sum of the replans' path lengths) and ``replan_found`` (replans that found a path),
    ``path`` f32[W, 2] px and ``n_path`` (its valid rows): the last plan, from where it was made;
    ``trace`` f32[T, 3] the start pose then every pose driven (m, rad; valid rows ``steps + 1``;
    T = horizon + 1 with ``LoopConfig.record``, else 0); ``sensed`` the share of the map's cells
    a beam passed or returned from (unknown map; NaN when the map is known), ``learnt`` the
    :class:`mapping.MapBelief` at the end ([0, 0] arrays when the map is known)."""

    reached: jax.Array
    collided: jax.Array
    collided_with: jax.Array
    time_to_goal_s: jax.Array
    steps: jax.Array
    distance_m: jax.Array
    replans: jax.Array
    planned: jax.Array
    min_clearance_m: jax.Array
    min_separation_m: jax.Array
    replan_cost_px: jax.Array
    replan_found: jax.Array
    path: jax.Array
    n_path: jax.Array
    trace: jax.Array
    sensed: jax.Array
    learnt: MapBelief


class _Belief(NamedTuple):
    seen: jax.Array      # bool[N] discs seen at least once
    pos: jax.Array       # f32[N, 2] last seen centre px
    vel: jax.Array       # f32[N, 2] px / s
    t_seen: jax.Array    # f32[N]
    blocks: jax.Array    # bool[M] known to be there


class _Carry(NamedTuple):
    k: jax.Array
    pose: jax.Array
    path: jax.Array      # f32[W, 2] px
    n_valid: jax.Array
    has_path: jax.Array
    stale: jax.Array     # the last replan found no path (the robot keeps its old one, if any)
    belief: _Belief
    pheromone: Pheromone
    since: jax.Array     # steps since the last replan
    done: jax.Array
    reached: jax.Array
    hit: jax.Array
    clear: jax.Array
    sep: jax.Array
    dist: jax.Array
    replans: jax.Array
    rounds: jax.Array
    planned: jax.Array
    cost: jax.Array
    found: jax.Array
    key: jax.Array
    trace: jax.Array     # f32[T, 3] poses (T = 0 unless LoopConfig.record)
    grid: MapBelief      # the learnt static map ([0, 0] arrays when it is known)


def _update_belief(b: _Belief, pose_px, occupied, scene, t, cfg: SensorConfig) -> _Belief:
    seen, b_seen, b_clear = sense_objects(pose_px, occupied, scene, t, cfg)
    pos = disc_positions(scene, t)
    dt = jnp.maximum(t - b.t_seen, 1e-6)
    vel = jnp.where((seen & b.seen)[:, None], (pos - b.pos) / dt[:, None], jnp.where(seen[:, None], 0.0, b.vel))
    return _Belief(seen=b.seen | seen, pos=jnp.where(seen[:, None], pos, b.pos), vel=vel,
                   t_seen=jnp.where(seen, t, b.t_seen), blocks=(b.blocks | b_seen) & ~b_clear)


#: the times ahead [s] at which a seen disc's predicted positions mask moves (a swept capsule)
PREDICT_MASK_S = (0.0, 0.5, 1.0, 1.5)


def _obstacles(b: _Belief, scene: SceneArrays, t, res, params: LoopParams, position_px, near_px):
    """The belief as what masks moves: boxes f32[M, 4] with on bool[M], discs f32[N x P, 3] (x, y,
    r px): each seen disc within ``near_px`` of the robot at its estimated position now and at
    PREDICT_MASK_S seconds ahead (constant velocity), grown by the disc margin."""
    taus = jnp.asarray(PREDICT_MASK_S, jnp.float32)
    ahead = (t - b.t_seen)[:, None] + taus[None, :]  # [N, P]
    where = b.pos[:, None, :] + ahead[..., None] * b.vel[:, None, :]  # [N, P, 2]
    near = jnp.hypot(*(b.pos - position_px).T) < near_px  # far discs will have moved on by then
    r = jnp.where(b.seen & near, scene.disc_r_px + params.disc_margin_m / res, 0.0)
    r = jnp.broadcast_to(r[:, None], ahead.shape)
    return scene.block_box, b.blocks, jnp.concatenate([where, r[..., None]], axis=-1).reshape(-1, 3)


def _path_blocked(path, n_valid, pose_px, boxes, on, discs, radius_px, check_px):
    """Whether a segment of the path ahead of the robot (from the one nearest to it on) and within
    ``check_px`` of it passes within the planning radius of a known block or a seen disc."""
    a, b = path[:-1], path[1:]
    near, _ = segments_ahead(path, n_valid, pose_px, check_px)
    d_box = segment_box_distance(a[:, None], b[:, None], boxes)  # [W-1, M]
    d_disc = segment_point_distance(a[:, None], b[:, None], discs[:, :2]) - discs[:, 2]
    hit = jnp.any((d_box < radius_px) & on, axis=1) | jnp.any((d_disc < radius_px) & (discs[:, 2] > 0), axis=1)
    return jnp.any(hit & near)


def _speed_scale(pose, v, b: _Belief, scene, t, res, robot_r, params: LoopParams, predict_s):
    taus = jnp.arange(0.0, predict_s + 1e-6, 0.5)
    head = jnp.stack([jnp.cos(pose[2]), jnp.sin(pose[2])])
    me = pose[None, :2] / res + taus[:, None] * v * head[None] / res  # [T, 2] px
    them = b.pos[None] + (t - b.t_seen + taus[:, None])[..., None] * b.vel[None]  # [T, N, 2]
    sep = jnp.hypot(*jnp.moveaxis(them - me[:, None], -1, 0)) * res - scene.disc_r_px * res - robot_r
    sep = jnp.min(jnp.where(b.seen[None], sep, jnp.inf))
    return jnp.clip(sep / jnp.maximum(params.margin_m, 1e-6), 0.0, 1.0)


def _world(pose, t, dist, scene, res, r_robot):
    """(the footprint's clearance from the static map and the active blocks, its separation from
    the discs) at time t [m]."""
    p_px = pose[:2] / res
    static = jnp.minimum(maps.clearance_m(pose[:2], dist, res, r_robot), block_clearance_m(scene, t, p_px, r_robot, res))
    return static, moving_separation_m(scene, t, p_px, r_robot, res)


def _segment_clear(inflated, a, b, n: int = 48):
    """bool: the samples of segment a-b (px) all lie on free pixels of ``inflated`` (the start
    sample, the robot's own position, excepted)."""
    h, w = inflated.shape
    ts = jnp.linspace(0.0, 1.0, n)[1:]
    p = a[None] + ts[:, None] * (b - a)[None]
    ix = jnp.clip(jnp.round(p[:, 0]).astype(jnp.int32), 0, w - 1)
    iy = jnp.clip(jnp.round(p[:, 1]).astype(jnp.int32), 0, h - 1)
    return ~jnp.any(inflated[iy, ix])


def _replan(c: _Carry, graph: MoveGraph, inflated, scene, res, params: LoopParams, config: LoopConfig):
    """A new path from the robot's position (the round's first plan, or a replan)."""
    pos = c.pose[:2] / res
    t = c.k * config.pursuit.dt
    boxes, on, discs = _obstacles(c.belief, scene, t, res, params, pos, config.check_px)
    if config.replanner == "none":  # today's pipeline: one plan on the static map, nothing sensed
        on, discs = jnp.zeros_like(on), discs.at[:, 2].set(0.0)
    blocked = blocked_moves(graph, boxes, on, discs, params.radius_px)
    if config.unknown_map:
        blocked |= grid_blocked_moves(graph, c.grid.inflated, config.move_samples)
    ctg = cost_to_go(graph, blocked)

    def clear(a, b):
        free = ~segment_hits_grid(c.grid.inflated, a, b, config.move_samples, a, params.radius_px) \
            if config.unknown_map \
            else _segment_clear(inflated, a, b)
        d_box = segment_box_distance(a[None], b[None], boxes)
        d_disc = segment_point_distance(a[None], b[None], discs[:, :2]) - discs[:, 2]
        return free & ~jnp.any((d_box < params.radius_px) & on) & \
            ~jnp.any((d_disc < params.radius_px) & (discs[:, 2] > 0))

    start = attach_start(graph, pos, ctg, clear)
    s = config.colony.max_steps
    key, sub = jax.random.split(c.key)
    ph = c.pheromone
    if config.replanner in ("colony", "none"):  # "none": today's pipeline plans with the colony
        g = masked_graph(graph, blocked, ctg, jnp.maximum(start, 0))
        res_c, ph_new = colony_replan(g, params.colony, config.colony, sub, ph if config.warm else None,
                                      params.colony.rho)
        at_goal = jnp.full((s + 1,), -1, jnp.int32).at[0].set(graph.goal)  # a walk needs a move: none to make
        nodes = jnp.where(start == graph.goal, at_goal, jnp.where(res_c.success & (start >= 0), res_c.best_nodes, -1))
        ph = jax.tree.map(lambda n, o: jnp.where(start >= 0, n, o), ph_new, ph)
    else:
        nodes = exact_path(graph, blocked, ctg, jnp.maximum(start, 0), s)
        nodes = jnp.where((start >= 0) & (ctg[jnp.maximum(start, 0)] < UNREACHABLE), nodes, -1)
    ok = nodes[0] >= 0
    xy = graph.xy[jnp.maximum(nodes, 0)]
    n_nodes = jnp.sum(nodes >= 0)
    path = jnp.concatenate([pos[None], xy])  # [s + 2, 2]
    last = path[jnp.maximum(n_nodes, 0)]
    path = jnp.where((jnp.arange(s + 2) <= n_nodes)[:, None], path, last[None])
    length = jnp.sum(jnp.where(jnp.arange(s + 1) < n_nodes, hypot(*(path[1:] - path[:-1]).T), 0.0))
    first = c.rounds == 0
    keep = ~ok & c.has_path  # no new path: keep following the old one (the speed law still holds)
    idle = jnp.stack([pos] * (s + 2))
    return c._replace(path=jnp.where(ok, path, jnp.where(keep, c.path, idle)),
                      n_valid=jnp.where(ok, n_nodes + 1, jnp.where(keep, c.n_valid, 2)), has_path=ok | keep,
                      stale=~ok, pheromone=ph, since=jnp.int32(0), key=key, rounds=c.rounds + 1,
                      replans=c.replans + jnp.where(first, 0, 1), planned=jnp.where(first, ok, c.planned),
                      cost=c.cost + jnp.where(first | ~ok, 0.0, length), found=c.found + jnp.where(first | ~ok, 0, 1))


def _drive(c: _Carry, dist, occupied, scene, res, params: LoopParams, config: LoopConfig):
    """Drives from a (re)plan until the goal, a collision, the horizon or a replan trigger."""
    pc = config.pursuit
    wx, wy = c.path[:, 0] * res, c.path[:, 1] * res
    geo = geometry(wx, wy, c.n_valid)
    robot, pp = params.robot, params.pursuit
    goal_m = jnp.stack([c.path[-1, 0], c.path[-1, 1]]) * res
    r_robot = robot.footprint_radius_m

    def trigger(d: _Carry):
        t = d.k * pc.dt
        if config.replanner == "none":
            return jnp.bool_(False)
        if config.replan == "period":
            return d.since >= config.period
        boxes, on, discs = _obstacles(d.belief, scene, t, res, params, d.pose[:2] / res, config.check_px)
        blocked = _path_blocked(d.path, d.n_valid, d.pose[:2] / res, boxes, on, discs, params.radius_px,
                                config.check_px)
        # a wall just learnt on the path: replan at once (min_gap spaces out replans for discs)
        wall = path_hits_grid(d.grid.inflated, d.path, d.n_valid, d.pose[:2] / res, config.check_px,
                              params.radius_px, config.move_samples) if config.unknown_map else jnp.bool_(False)
        return jnp.where(d.stale, d.since >= config.period, ((d.since >= config.min_gap) & blocked) | wall)

    def body(x):
        d, state = x
        t = d.k * pc.dt
        pose_px = jnp.concatenate([d.pose[:2] / res, d.pose[2:]])
        belief = _update_belief(d.belief, pose_px, occupied, scene, t, config.sensor)
        grid, key = _learn(d.grid, d.key, pose_px, occupied, scene, t, config)
        v, omega, _, new_state, _ = controller(d.pose, state, geo, pp, pc)
        scale = 1.0 if config.replanner == "none" else \
            _speed_scale(d.pose, v, belief, scene, t, res, r_robot, params, config.predict_s)
        scale = jnp.where(d.has_path, scale, 0.0)
        v, omega = kinematics.clamp_twist(v * scale, omega * scale, robot, pc.wheel_clamp)
        pose = kinematics.step(d.pose, v, omega, pc.dt, pc.integrator)
        s, m = _world(pose, t + pc.dt, dist, scene, res, r_robot)
        hit = jnp.where(s < 0, 1, jnp.where(m < 0, 2, 0)).astype(jnp.int32)
        reached = (hypot(pose[0] - goal_m[0], pose[1] - goal_m[1]) <= pp.goal_radius_m) & d.has_path & (hit == 0)
        trace = d.trace.at[d.k + 1].set(pose) if config.record else d.trace
        d = d._replace(k=d.k + 1, pose=pose, belief=belief, trace=trace, grid=grid, key=key, since=d.since + 1, reached=reached, hit=hit,
                       done=reached | (hit > 0), clear=jnp.minimum(d.clear, s), sep=jnp.minimum(d.sep, m),
                       dist=d.dist + hypot(pose[0] - d.pose[0], pose[1] - d.pose[1]))
        return d, new_state

    def cond(x):
        d, _ = x
        return ~d.done & (d.k < config.horizon) & ~trigger(d)

    d, _ = jax.lax.while_loop(cond, body, (c, initial_state(wx, wy)))
    return d


def _learn(grid: MapBelief, key, pose_px, occupied, scene, t, config: LoopConfig):
    """(the learnt map after a scan, the key): unchanged when the static map is known."""
    if not config.unknown_map:
        return grid, key
    sub = None
    if config.sensor.noise_px > 0:
        key, sub = jax.random.split(key)
    return update_map(grid, pose_px, occupied, scene, t, config.sensor, disc_offsets(config.belief_radius_px), sub), key


def _initial(graph: MoveGraph, inflated, distance_px, res, scene: SceneArrays, pose, key, params: LoopParams,
             config: LoopConfig, pheromone: Pheromone | None = None) -> _Carry:
    """The loop's state before its first plan: the first scan's belief, nothing driven."""
    n, m_blocks = scene.disc_r_px.shape[0], scene.block_from.shape[0]
    s = config.colony.max_steps
    belief = _Belief(seen=jnp.zeros(n, bool), pos=jnp.zeros((n, 2)), vel=jnp.zeros((n, 2)), t_seen=jnp.zeros(n),
                     blocks=jnp.zeros(m_blocks, bool))
    if pheromone is None:
        none = jnp.full(graph.nbr.shape, -jnp.inf, jnp.float32)
        pheromone = Pheromone(none, none, jnp.float32(0.0))
    pose_px = jnp.concatenate([pose[:2] / res, pose[2:]])
    belief = _update_belief(belief, pose_px, distance_px <= 0, scene, 0.0, config.sensor)
    none = jnp.zeros((0, 0), bool)
    grid = empty_belief(inflated) if config.unknown_map else MapBelief(none, none, none)
    grid, key = _learn(grid, key, pose_px, distance_px <= 0, scene, 0.0, config)
    clear0, sep0 = _world(pose, 0.0, distance_px, scene, res, params.robot.footprint_radius_m)
    hit0 = jnp.where(clear0 < 0, 1, jnp.where(sep0 < 0, 2, 0)).astype(jnp.int32)
    return _Carry(k=jnp.int32(0), pose=pose, path=jnp.zeros((s + 2, 2)), n_valid=jnp.int32(2),
                  has_path=jnp.bool_(False), stale=jnp.bool_(False), belief=belief, pheromone=pheromone,
                  since=jnp.int32(0), done=hit0 > 0, reached=jnp.bool_(False), hit=hit0, clear=clear0, sep=sep0,
                  dist=jnp.float32(0.0), replans=jnp.int32(0), rounds=jnp.int32(0), planned=jnp.bool_(False),
                  cost=jnp.float32(0.0), found=jnp.int32(0), key=key,
                  trace=jnp.zeros((config.horizon + 1, 3), jnp.float32).at[0].set(pose) if config.record
                  else jnp.zeros((0, 3), jnp.float32), grid=grid)


def replan_once(graph: MoveGraph, inflated, distance_px, resolution_m, scene: SceneArrays, pose, key,
                params: LoopParams, config: LoopConfig, pheromone: Pheromone | None = None):
    """One plan from ``pose`` f32[3] (m, rad) with the belief of one scan there at t = 0, as the loop
    plans (for benchmarks and tests; traceable): (path f32[W, 2] px, its valid rows i32[], found
    bool[], the colony's pheromone afterwards: pass it back for a warm replan)."""
    c = _initial(graph, inflated, distance_px, resolution_m, scene, pose, key, params, config, pheromone)
    c = _replan(c, graph, inflated, scene, resolution_m, params, config)
    return c.path, c.n_valid, ~c.stale, c.pheromone


def run_loop(graph: MoveGraph, inflated, distance_px, resolution_m, scene: SceneArrays, start_pose, key,
             params: LoopParams, config: LoopConfig) -> LoopResult:
    """One robot from ``start_pose`` f32[3] (x m, y m, heading rad) to the graph's goal through
    ``scene``: the whole loop as one traceable program (jit it; vmap over scenes, keys, params).

    ``graph``: the move graph on the known static map (its start the robot's start); ``inflated``
    bool[H, W] that map inflated by the planning radius; ``distance_px`` its
    ``maps.distance_field_px`` (the truth collisions are measured on). With
    ``config.unknown_map``, the graph and ``inflated`` are the empty map's (its edge band), and
    ``distance_px`` still the true map's. The goal is the graph's goal node."""
    res = resolution_m
    occupied = distance_px <= 0
    c = _initial(graph, inflated, distance_px, res, scene, start_pose, key, params, config)

    def outer(c):
        c = _replan(c, graph, inflated, scene, res, params, config)
        return _drive(c, distance_px, occupied, scene, res, params, config)

    def more(c):
        return ~c.done & (c.k < config.horizon) & (c.rounds < config.max_replans) & \
            ((c.rounds == 0) | (config.replanner != "none"))

    c = jax.lax.while_loop(more, outer, c)
    dt = config.pursuit.dt
    return LoopResult(reached=c.reached, collided=c.hit > 0, collided_with=c.hit,
                      time_to_goal_s=jnp.where(c.reached, c.k * dt, jnp.nan), steps=c.k, distance_m=c.dist,
                      replans=c.replans, planned=c.planned, min_clearance_m=c.clear, min_separation_m=c.sep,
                      replan_cost_px=c.cost, replan_found=c.found, path=c.path, n_path=c.n_valid, trace=c.trace,
                      sensed=jnp.mean(c.grid.observed) if config.unknown_map else jnp.float32(jnp.nan),
                      learnt=c.grid)
