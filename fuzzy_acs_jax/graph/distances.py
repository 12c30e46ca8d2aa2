"""Wavefront distances on the pixel grid, hop counts and cost-to-go on the move graph."""
from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from .types import MoveGraph, Problem

__all__ = ["fewest_moves", "wavefront"]


@functools.partial(jax.jit, static_argnames=("contact",))
def wavefront(blocked, goal_xy, contact: str = "forbidden"):
    """f32[H, W]: geodesic distance to the goal on the 8-connected pixel grid of free pixels.

    The navigation function of robot motion planning (Latombe's NF1 with octile costs): straight
    steps cost 1, diagonal steps sqrt(2) and need both side pixels free (no corner cutting, the
    MovingAI rule; exactly when the diagonal move is feasible under ``contact="forbidden"``), or,
    with ``contact="allowed"``, one side pixel free (the diagonal may graze a blocked corner, not
    squeeze between two). ``inf`` where the goal cannot be reached. Computed as a min-plus
    relaxation of the whole grid until nothing changes (rounds = the longest geodesic in pixels).

    Args:
      blocked: bool [H, W] (the inflated map); goal_xy: i32[2] (x, y); contact: static.
    """
    h, w = blocked.shape
    free = jnp.pad(~blocked, 1, constant_values=False)
    d0 = jnp.full((h + 2, w + 2), jnp.inf, jnp.float32).at[goal_xy[1] + 1, goal_xy[0] + 1].set(0.0)
    moves = _wave_moves(free, contact, jnp)

    def body(state):  # one min-plus round: every pixel takes its cheapest neighbour + the step
        d, _, it = state
        new = d
        for dy, dx, ok, cost in moves:
            new = jnp.minimum(new, jnp.where(ok, jnp.roll(d, (dy, dx), axis=(0, 1)) + cost, jnp.inf))
        return new, jnp.any(new < d), it + 1

    d, _, _ = jax.lax.while_loop(lambda s: s[1] & (s[2] < h * w), body, (d0, jnp.bool_(True), 0))
    return d[1:-1, 1:-1]


def _wave_moves(free, contact: str, xp):
    """The wavefront's 8 moves on the padded free mask: (dy, dx, allowed bool[H + 2, W + 2], f32
    cost); ``xp`` is jnp (the jitted relaxation) or np (the host one): the same rule and numbers."""
    moves = []
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if (dy, dx) == (0, 0):
                continue
            ok = free & xp.roll(free, (dy, dx), axis=(0, 1))
            if dy != 0 and dx != 0:
                side_a, side_b = xp.roll(free, (dy, 0), axis=(0, 1)), xp.roll(free, (0, dx), axis=(0, 1))
                ok = ok & ((side_a & side_b) if contact == "forbidden" else (side_a | side_b))
            moves.append((dy, dx, ok, np.float32(1.0 if dy == 0 or dx == 0 else math.sqrt(2.0))))
    return moves


def _wavefront_host(blocked, goal_xy, contact: str = "forbidden") -> np.ndarray:
    """:func:`wavefront` in NumPy f32 with the same bits, by a frontier (label-correcting) search:
    each round only the pixels whose distance fell in the last one push ``d + step`` to their
    neighbours (the moves of :func:`_wave_moves`), until none falls.

    Why the same bits: both compute, for every pixel, the minimum over grid paths from the goal of
    the path's f32 sum taken step by step from the goal (the relaxation after k rounds holds that
    minimum over paths of at most k steps, because ``fl(x + c)`` is monotone in x; a
    label-correcting search ends with ``d(p) <= fl(d(q) + c)`` on every move, which by induction
    along any path gives ``d <=`` that minimum, and every label is some path's sum). The work is
    the moves out of changed pixels, not rounds x the whole grid: the built-in map's 104 K pixels
    take 0.02 s here against 0.25 s for the jitted relaxation (its trace, its load from the cache
    and 400 whole-grid rounds; the CLI's start-up); tested equal to :func:`wavefront` on random
    maps and a maze, both contacts (and by hand on the built-in map)."""
    h, w = blocked.shape
    free = np.pad(~np.asarray(blocked, bool), 1, constant_values=False)
    width = w + 2
    d = np.full(free.size, np.inf, np.float32)
    goal = (int(goal_xy[1]) + 1) * width + int(goal_xy[0]) + 1
    d[goal] = 0.0
    # a pixel p pulls from q = p - (dy, dx) where ``ok[p]`` (the np.roll of :func:`wavefront`); pushed
    # from q it reaches q + (dy, dx). The blocked border keeps every push on the grid.
    pushes = [(dy * width + dx, ok.ravel(), cost) for dy, dx, ok, cost in _wave_moves(free, contact, np)]
    active = np.array([goal], dtype=np.int64)
    last = np.zeros(free.size, dtype=np.int64)  # scratch: which entry of this round's list wrote a pixel last
    while active.size:
        targets, values = [], []
        for off, ok, cost in pushes:
            t = active + off
            keep = ok[t]
            targets.append(t[keep])
            values.append(d[active[keep]] + cost)
        t, v = np.concatenate(targets), np.concatenate(values)
        before = d[t]
        np.minimum.at(d, t, v)
        fell = t[d[t] < before]
        # the pixels whose distance fell, each once (its last entry; the order of a round's pushes
        # does not matter: ``minimum.at`` is a minimum), in time of the list, not of the map
        last[fell] = np.arange(len(fell))
        active = fell[last[fell] == np.arange(len(fell))]
    return d.reshape(free.shape)[1:-1, 1:-1]


def hops_from(nbr: np.ndarray, source: int) -> np.ndarray:
    """int64 [n]: the fewest moves of the compact table ``nbr`` ([n, K], -1 = padding) from node
    ``source`` to every node (-1 = unreachable); a breadth-first search on the host, one frontier
    at a time."""
    nbr = np.asarray(nbr)
    hops = np.full(len(nbr), -1, dtype=np.int64)
    hops[source] = 0
    frontier, depth = np.array([source], dtype=np.int64), 0
    while frontier.size:
        depth += 1
        nxt = nbr[frontier].ravel()
        nxt = np.unique(nxt[nxt >= 0])
        frontier = nxt[hops[nxt] < 0]
        hops[frontier] = depth
    return hops


@jax.jit
def _cost_to_go(nbr, step_len, goal):
    """f32[n]: the shortest move-path length from every node to ``goal`` (inf = none).

    One reverse min-plus (Bellman-Ford) relaxation on the compact table, as a gather:
    ``d_i <- min(d_i, min_k l_ik + d_nbr[i, k])`` until nothing changes (at most n rounds).
    """
    n = nbr.shape[0]
    valid = nbr >= 0

    def body(state):
        d, _, rounds = state
        through = jnp.where(valid, step_len + d[jnp.maximum(nbr, 0)], jnp.inf)
        new = jnp.minimum(d, through.min(axis=1))
        return new, jnp.any(new < d), rounds + 1

    d0 = jnp.full((n,), jnp.inf, jnp.float32).at[goal].set(0.0)
    d, _, _ = jax.lax.while_loop(lambda s: s[1] & (s[2] <= n), body, (d0, jnp.bool_(True), 0))
    return d


#: 0.1's bound on the tables relaxed on the host; every table is now (kept for code that reads it).
HOST_RELAX_SLOTS = 1 << 20


def _cost_to_go_host(nbr, step_len, goal: int) -> np.ndarray:
    """:func:`_cost_to_go` in NumPy f32 with the same bits: a label-correcting search on the
    reversed moves (each round only the sources of moves into nodes whose cost fell take
    ``fl(l + d[target])``), started from the f32 sums along scipy's shortest-path tree.

    The same fixed point as the relaxation, for the reason :func:`_wavefront_host` gives: every
    label is always some move path's f32 sum taken from the goal, and the search ends with
    ``d(i) <= fl(l + d(j))`` on every move i -> j, so by induction (``fl(x + c)`` is monotone in x)
    each label is the minimum over paths. The tree (float64 Dijkstra) only makes the start close:
    a maze's long move paths then need a few rounds instead of thousands."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    nbr = np.asarray(nbr)
    n = len(nbr)
    rows, cols = np.nonzero(nbr >= 0)
    tgt = nbr[rows, cols]
    step32 = np.asarray(step_len, np.float32)
    step = step32[rows, cols]
    order = np.argsort(tgt, kind="stable")  # the moves grouped by their target: who pulls from whom
    src, tgt, step = rows[order], tgt[order], step[order]
    bounds = np.searchsorted(tgt, np.arange(n + 1))
    d = np.full(n, np.inf, np.float32)
    d[goal] = 0.0
    if len(src):
        rev = csr_matrix((step.astype(np.float64) + 1e-300, (tgt, src)), shape=(n, n))
        dist, pred = dijkstra(rev, indices=int(goal), return_predecessors=True)
        reached = np.nonzero(np.isfinite(dist))[0]
        reached = reached[np.argsort(dist[reached], kind="stable")][1:]  # the goal first, skipped
        p = pred[reached]
        slot = np.argmax(nbr[reached] == p[:, None], axis=1)
        tree = step32[reached, slot]
        # d[v] = fl(tree[v] + d[parent]) from the goal down, a tree level at a time (the same f32
        # sums as node by node in Dijkstra's order: each needs only its parent's)
        depth = _tree_depth(pred, reached, n)[reached]
        by_level = np.argsort(depth, kind="stable")
        bounds_l = np.searchsorted(depth[by_level], np.arange(1, int(depth.max(initial=0)) + 2))
        for lo_, hi_ in zip(bounds_l[:-1].tolist(), bounds_l[1:].tolist()):
            e = by_level[lo_:hi_]
            d[reached[e]] = tree[e] + d[p[e]]
    active = np.nonzero(np.isfinite(d))[0]
    changed = np.zeros(n, dtype=bool)
    while active.size:
        lo, hi = bounds[active], bounds[active + 1]
        counts = hi - lo
        e = np.repeat(lo - np.cumsum(counts) + counts, counts) + np.arange(int(counts.sum()))
        s_, v = src[e], step[e] + d[tgt[e]]
        better = v < d[s_]
        s_, v = s_[better], v[better]
        np.minimum.at(d, s_, v)
        changed[s_] = True  # a mask, not np.unique: cheap rounds
        active = np.nonzero(changed)[0]
        changed[active] = False
    return d


def _tree_depth(pred: np.ndarray, reached: np.ndarray, n: int) -> np.ndarray:
    """int64 [n]: each reached node's depth in the shortest-path tree ``pred`` (scipy's
    predecessors, < 0 at the root), by pointer jumping (log2 of the depth rounds); 0 elsewhere."""
    up = np.arange(n)
    up[reached] = pred[reached]
    hop = np.zeros(n, dtype=np.int64)
    hop[reached] = 1
    while True:
        nxt = up[up]
        if np.array_equal(nxt, up):
            return hop
        hop = hop + hop[up]
        up = nxt


def _graph_cost_to_go(nbr, step_len, goal_node: int) -> np.ndarray:
    """The move graph's exact cost-to-go (``goal_metric="graph"``), unreachable as goal_geo."""
    d = _cost_to_go_host(np.asarray(nbr), step_len, int(goal_node))
    finite = np.isfinite(d)
    return np.where(finite, d, 10.0 * (d[finite].max() if finite.any() else 1.0) + 1.0)


def _reaches(nbr: np.ndarray, a: int, b: int) -> bool:
    """Whether moves of the compact table ``nbr`` lead from node ``a`` to node ``b`` (:func:`hops_from`)."""
    return bool(hops_from(nbr, a)[b] >= 0)


def fewest_moves(problem: Problem | MoveGraph) -> int | None:
    """The smallest number of moves from start to goal (unit costs), or None when unreachable
    (:func:`problem.hops_from`, a breadth-first search on the host: no program to compile)."""
    graph = problem.graph if isinstance(problem, Problem) else problem
    h = int(hops_from(np.asarray(graph.nbr), int(graph.start))[int(graph.goal)])
    return h if h >= 0 else None
