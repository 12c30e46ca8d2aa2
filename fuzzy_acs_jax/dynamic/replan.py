"""Replanning on the move graph inside the robot's loop (traceable): the belief masks the moves, the
current pose is attached as the start, and a colony (warm or cold) or an exact search plans again.

The move graph is built once on the host (``graph.build_problem`` on the known static map); the
belief only removes moves from it: a move is blocked when its segment passes within the planning
radius of a known block (its pixel squares) or of a seen disc (its estimated position grown by its
radius and a margin). The exact cost-to-go on the masked graph is a Bellman-Ford relaxation (at
most n rounds, in a ``lax.while_loop`` that stops when nothing changes); it is the exact
replanner's answer and the colony's goal term.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ..colony import ColonyConfig, Params, init, result, run
from ..colony.pheromone import Pheromone
from ..graph import MoveGraph

__all__ = ["segment_box_distance", "segment_point_distance", "segments_ahead", "blocked_moves", "masked_graph", "cost_to_go",
           "exact_path", "attach_start", "colony_replan", "warm_pheromone"]

#: The cost-to-go of a node the goal cannot be reached from (a NumPy scalar: a jnp one at import
#: would start the XLA backend before a study's jax.distributed.initialize).
UNREACHABLE = np.float32(1e9)


def segment_point_distance(a, b, p):
    """Distance [px] from points p f32[..., 2] to segments a-b f32[..., 2] (broadcast)."""
    ab = b - a
    t = jnp.clip(jnp.sum((p - a) * ab, -1) / jnp.maximum(jnp.sum(ab * ab, -1), 1e-12), 0.0, 1.0)
    q = a + t[..., None] * ab
    return jnp.hypot(*jnp.moveaxis(p - q, -1, 0))


def segments_ahead(path, n_valid, pose_px, check_px):
    """(ahead bool[W - 1], here i32[]): the valid segments of ``path`` f32[W, 2] from the one nearest
    to the robot at ``pose_px`` on that lie within ``check_px`` of it, and that nearest one's index
    (what a replan trigger looks at)."""
    a, b = path[:-1], path[1:]
    k = jnp.arange(a.shape[0])
    to_robot = segment_point_distance(a, b, pose_px)
    valid = k < n_valid - 1
    here = jnp.argmin(jnp.where(valid, to_robot, jnp.inf))
    return valid & (to_robot < check_px) & (k >= here), here


def _point_box_distance(p, box):
    dx = jnp.maximum(jnp.maximum(box[..., 0] - p[..., 0], p[..., 0] - box[..., 2]), 0.0)
    dy = jnp.maximum(jnp.maximum(box[..., 1] - p[..., 1], p[..., 1] - box[..., 3]), 0.0)
    return jnp.hypot(dx, dy)


def _segment_hits_box(a, b, box):
    """Liang-Barsky: does segment a-b meet the closed box (x0, y0, x1, y1)?"""
    d = b - a
    lo, hi = jnp.zeros(d.shape[:-1]), jnp.ones(d.shape[:-1])
    for k, (mn, mx) in enumerate(((0, 2), (1, 3))):
        dk = d[..., k]
        safe = jnp.where(jnp.abs(dk) < 1e-12, 1.0, dk)
        t0 = (box[..., mn] - a[..., k]) / safe
        t1 = (box[..., mx] - a[..., k]) / safe
        inside = (a[..., k] >= box[..., mn]) & (a[..., k] <= box[..., mx])
        par = jnp.abs(dk) < 1e-12
        lo = jnp.where(par, jnp.where(inside, lo, 2.0), jnp.maximum(lo, jnp.minimum(t0, t1)))
        hi = jnp.where(par, jnp.where(inside, hi, -1.0), jnp.minimum(hi, jnp.maximum(t0, t1)))
    return lo <= hi


def segment_box_distance(a, b, box):
    """Exact distance [px] between segments a-b f32[..., 2] and boxes f32[..., 4] (0 when they meet):
    for a segment and a convex polygon apart, the nearest pair has an endpoint of one of them."""
    corners = jnp.stack([box[..., [0, 1]], box[..., [2, 1]], box[..., [0, 3]], box[..., [2, 3]]], axis=-2)
    d_corner = segment_point_distance(a[..., None, :], b[..., None, :], corners).min(-1)
    d = jnp.minimum(jnp.minimum(_point_box_distance(a, box), _point_box_distance(b, box)), d_corner)
    return jnp.where(_segment_hits_box(a, b, box), 0.0, d)


def blocked_moves(graph: MoveGraph, boxes, box_on, discs, radius_px):
    """bool[n, K]: moves whose segment passes within ``radius_px`` of a box that is on
    (f32[M, 4], bool[M]) or of a disc (f32[N, 3] x, y, r px; r <= 0: none)."""
    a = graph.xy[:, None, :]
    b = graph.xy[jnp.maximum(graph.nbr, 0)]  # [n, K, 2]
    hit = _moves_near_boxes(graph.xy, b - a, boxes, radius_px, box_on)
    hit |= _moves_near_points(graph.xy, b - a, discs[:, :2], discs[:, 2] + radius_px, discs[:, 2] > 0)
    return hit & (graph.nbr >= 0)


def _seg_point_d2(rx, ry, sx, sy, ss):
    """Squared distance from a point to segments a -> a + s, given r = a - point per coordinate."""
    proj = sx * rx + sy * ry
    t = jnp.clip(-proj / jnp.maximum(ss, 1e-12), 0.0, 1.0)
    return rx * rx + ry * ry + t * (2.0 * proj + t * ss)


def _moves_near_boxes(xy, step, boxes, reach, on):
    """bool[n, K]: moves closer than ``reach`` to a box (x0, y0, x1, y1) that is ``on``: they meet
    it (Liang-Barsky), or an endpoint or a box corner is that close (for a segment and a convex
    polygon apart the nearest pair has an endpoint of one of them; :func:`segment_box_distance`),
    per coordinate so that XLA fuses it into one pass over moves x boxes (as
    :func:`_moves_near_points`)."""
    ax, ay = xy[:, None, 0:1], xy[:, None, 1:2]  # [n, 1, 1]
    sx, sy = step[..., 0:1], step[..., 1:2]  # [n, K, 1]
    x0, y0, x1, y1 = (boxes[None, None, :, k] for k in range(4))  # [1, 1, M]
    bx, by = ax + sx, ay + sy

    def box_d2(px, py):
        dx = jnp.maximum(jnp.maximum(x0 - px, px - x1), 0.0)
        dy = jnp.maximum(jnp.maximum(y0 - py, py - y1), 0.0)
        return dx * dx + dy * dy

    ss = sx * sx + sy * sy
    d2 = jnp.minimum(box_d2(ax, ay), box_d2(bx, by))
    for cx, cy in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
        d2 = jnp.minimum(d2, _seg_point_d2(ax - cx, ay - cy, sx, sy, ss))
    lo, hi = jnp.zeros_like(d2), jnp.ones_like(d2)
    for a_k, s_k, mn, mx in ((ax, sx, x0, x1), (ay, sy, y0, y1)):
        par = jnp.abs(s_k) < 1e-12
        safe = jnp.where(par, 1.0, s_k)
        t0, t1 = (mn - a_k) / safe, (mx - a_k) / safe
        inside = (a_k >= mn) & (a_k <= mx)
        lo = jnp.where(par, jnp.where(inside, lo, 2.0), jnp.maximum(lo, jnp.minimum(t0, t1)))
        hi = jnp.where(par, jnp.where(inside, hi, -1.0), jnp.minimum(hi, jnp.maximum(t0, t1)))
    near = (lo <= hi) | (d2 < reach * reach)
    return jnp.any(near & on, axis=-1)


def _moves_near_points(xy, step, points, reach, on):
    """bool[n, K]: moves (from ``xy`` f32[n, 2] by ``step`` f32[n, K, 2]) that pass closer than
    ``reach`` f32[D] to one of ``points`` f32[D, 2] that is ``on``: the squared segment-point
    distance |r + t s|^2, r = a - p, t the projection of -r on s clipped to [0, 1], written per
    coordinate so that XLA fuses it into one pass over moves x points (the vector form, with its
    [n, K, D, 2] temporaries, took 59 ms for 4073 x 64 moves and 20 points on the 2-core CPU, this
    one 1.3 ms; the same verdicts, tested)."""
    sx, sy = step[..., 0:1], step[..., 1:2]  # [n, K, 1]
    rx = xy[:, None, 0:1] - points[None, None, :, 0]  # [n, 1, D]
    ry = xy[:, None, 1:2] - points[None, None, :, 1]
    d2 = _seg_point_d2(rx, ry, sx, sy, sx * sx + sy * sy)  # [n, K, D]
    return jnp.any((d2 < reach * reach) & on, axis=-1)


def cost_to_go(graph: MoveGraph, blocked) -> jnp.ndarray:
    """f32[n]: the shortest move-path length from each node to the goal avoiding ``blocked`` moves
    (UNREACHABLE where none), by Bellman-Ford rounds until nothing changes."""
    n = graph.nbr.shape[0]
    ok = (graph.nbr >= 0) & ~blocked
    d0 = jnp.full((n,), UNREACHABLE).at[graph.goal].set(0.0)

    def body(c):
        d, _, i = c
        via = jnp.where(ok, graph.step_len + d[jnp.maximum(graph.nbr, 0)], UNREACHABLE)
        new = jnp.minimum(d, via.min(axis=1)).at[graph.goal].set(0.0)
        return new, jnp.any(new < d), i + 1

    d, _, _ = jax.lax.while_loop(lambda c: c[1] & (c[2] < n), body, (d0, jnp.bool_(True), jnp.int32(0)))
    return d


def exact_path(graph: MoveGraph, blocked, ctg, start, max_steps: int):
    """i32[max_steps + 1]: the nodes of a shortest path from ``start`` (greedy on the cost-to-go),
    -1 padded after the goal; all -1 after the start when the goal is unreachable."""
    ok = (graph.nbr >= 0) & ~blocked

    def body(cur, _):
        via = jnp.where(ok[cur], graph.step_len[cur] + ctg[jnp.maximum(graph.nbr[cur], 0)], jnp.inf)
        nxt = graph.nbr[cur, jnp.argmin(via)]
        go = (cur >= 0) & (cur != graph.goal) & (ctg[jnp.maximum(cur, 0)] < UNREACHABLE)
        nxt = jnp.where(go, nxt, -1)
        return nxt, nxt

    _, rest = jax.lax.scan(body, start, None, length=max_steps)
    return jnp.concatenate([start[None], rest]).astype(jnp.int32)


def masked_graph(graph: MoveGraph, blocked, ctg, start) -> MoveGraph:
    """The graph the colony replans on: blocked moves removed (``nbr``, ``goal_slot``,
    ``full_slot``), the cost-to-go of the masked graph, ``start`` as the start node."""
    nbr = jnp.where(blocked, -1, graph.nbr)
    gs = graph.goal_slot
    goal_slot = jnp.where((gs >= 0) & jnp.take_along_axis(blocked, jnp.maximum(gs, 0)[:, None], 1)[:, 0], -1, gs)
    fs = graph.full_slot
    full_blocked = jnp.take_along_axis(blocked, jnp.maximum(fs, 0), 1) & (fs >= 0)
    finite = jnp.where(ctg < UNREACHABLE, ctg, -1.0)
    worst = jnp.max(finite)
    goal_cost = jnp.where(ctg < UNREACHABLE, ctg, 10.0 * worst + 1.0)
    return dataclasses.replace(graph, nbr=nbr, goal_slot=goal_slot, full_slot=jnp.where(full_blocked, -1, fs),
                               goal_cost=goal_cost, start=jnp.asarray(start, jnp.int32))


def attach_start(graph: MoveGraph, position_px, ctg, clear_fn, k: int = 16):
    """The node the robot at ``position_px`` heads for: among its ``k`` nearest nodes whose straight
    segment from the robot ``clear_fn(a, b) -> bool`` accepts, the one with the least distance +
    cost-to-go; -1 when none is."""
    d = jnp.hypot(*(graph.xy - position_px).T)
    neg, idx = jax.lax.top_k(-d, k)
    ok = jax.vmap(lambda j: clear_fn(position_px, graph.xy[j]))(idx) & (ctg[idx] < UNREACHABLE)
    score = jnp.where(ok, -neg + ctg[idx], jnp.inf)
    best = jnp.argmin(score)
    return jnp.where(jnp.isfinite(score[best]), idx[best], -1)


def warm_pheromone(fresh: Pheromone, log_eta, previous: Pheromone, rho, alpha) -> Pheromone:
    """The warm start (a project choice): each move the masked graph has keeps the previous
    replan's pheromone evaporated once, tau (1 - rho); a move it did not have (newly free, or
    padding then) starts at the fresh tau0; a blocked move has none. Scale 0."""
    valid = jnp.isfinite(fresh.log_tau)
    prev = previous.log_tau + previous.log_scale
    log_tau = jnp.where(valid, jnp.where(jnp.isfinite(prev), prev + jnp.log1p(-rho), fresh.log_tau), -jnp.inf)
    return Pheromone(log_tau, alpha * log_tau + log_eta, jnp.float32(0.0))


def colony_replan(graph: MoveGraph, params: Params, config: ColonyConfig, key, warm: Pheromone | None, rho):
    """One colony on the masked ``graph`` from its start: cold (pheromone at tau0) or warm (the
    previous replan's pheromone, evaporated once by ``rho``; moves it did not have start at tau0).
    Returns (ColonyResult, the final pheromone in true log tau, scale 0)."""
    state = init(graph, params, config, key)
    if warm is not None:
        state = state._replace(pheromone=warm_pheromone(state.pheromone, state.log_eta, warm, rho, params.alpha))
    state, _ = run(graph, params, state, config, config.n_iters)
    ph = state.pheromone
    return result(graph, state), Pheromone(ph.log_tau + ph.log_scale, ph.log_w, jnp.float32(0.0))
