"""Paths on the move graph: their length in path order, and the drop/move local search.

ACS is paired with a local search in its paper (2-opt / 3-opt for the TSP, Dorigo & Gambardella
1997); on a waypoint path the analogue is ``drop_move``: drop a waypoint when the kept path can
jump past it with one feasible move, then move each interior waypoint to the best of its 8
lattice neighbours when that is shorter. Not in the thesis (its preset has none).

Under the turn-aware cost (``ColonyConfig(cost="turn")``, :mod:`turn_cost`) the move pass compares
the window's length plus ``w_turn`` x its three heading changes (before, at and after the moved
waypoint); the drop pass needs no change: replacing a -> b -> c by a -> c shortens the path, saves a
move, and never adds turn (the heading of a -> c lies between those of a -> b and b -> c, so by the
triangle inequality the turns at a and c grow by at most the turn at b that disappears).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ..graph import MoveGraph, abs_turn
from .params import ColonyConfig

__all__ = ["local_search", "drop_pass", "move_pass"]


_NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


def _move_len(graph: MoveGraph, a, b):
    s = graph.edge_slot(a, b)
    return jnp.where(s >= 0, graph.step_len[a, jnp.maximum(s, 0)], jnp.inf)


def _positions(lo: int, stop, hi: int, body, carry):
    """``body(i, carry)`` for the path positions i = lo .. stop - 1, where the positions stop ..
    hi - 1 (past the path's end, up to the cap) would change nothing: a while loop of the ~m
    positions a path has instead of a fixed loop of the cap's S (under vmap, the longest path in
    the batch). The same paths (tested against the fixed loop); a default colony on the built-in
    map spent 80 % of its time here."""
    return jax.lax.while_loop(lambda c: c[0] < stop, lambda c: (c[0] + 1, body(c[0], c[1])),
                              (jnp.int32(lo), carry))[1]


def drop_pass(graph: MoveGraph, nodes, costly: bool = False):
    """Greedy shortcut: keep a waypoint only when the kept path cannot jump past it. i32[S + 1].

    ``costly``: ``graph.step_len`` holds move costs that may break the triangle inequality (the
    clearance cost: a shortcut can graze an obstacle), so a jump must also cost no more than the
    two moves it replaces."""
    s1 = nodes.shape[0]
    m = jnp.sum(nodes >= 0) - 1  # moves

    def body(i, carry):
        out, k = carry
        nxt = nodes[jnp.minimum(i + 1, s1 - 1)]
        can_skip = (i < m) & (graph.edge_slot(out[k], jnp.where(i < m, nxt, -1)) >= 0)
        if costly:
            can_skip = can_skip & (_move_len(graph, out[k], nxt)
                                   <= _move_len(graph, out[k], nodes[i]) + _move_len(graph, nodes[i], nxt))
        keep = (i <= m) & ~can_skip
        k = k + keep
        out = jnp.where(keep, out.at[k].set(nodes[i]), out)
        return out, k

    out0 = jnp.full_like(nodes, -1).at[0].set(nodes[0])
    out, _ = _positions(1, m + 1, s1, body, (out0, jnp.int32(0)))  # past the goal (i > m) nothing is kept
    return out


def _heading(graph: MoveGraph, a, b):
    d = graph.xy[jnp.maximum(b, 0)] - graph.xy[jnp.maximum(a, 0)]
    return jnp.arctan2(d[..., 1], d[..., 0])


def _turn(graph: MoveGraph, x, y, z):
    """|heading change| at y on x -> y -> z (radians; 0 when x or z is -1), as turn_cost counts it."""

    t = abs_turn(_heading(graph, y, z) - _heading(graph, x, y))
    return jnp.where((x >= 0) & (z >= 0), t, 0.0)


def move_pass(graph: MoveGraph, nodes, w_turn=None):
    """Moves each interior waypoint to the best of its 8 lattice neighbours when that is cheaper
    and the neighbour is not on the path already. i32[S + 1].

    ``w_turn`` (f32[], or None for the pure length): the window's cost adds ``w_turn`` x the
    heading changes at the waypoint before, the waypoint and the one after."""
    s1 = nodes.shape[0]
    m = jnp.sum(nodes >= 0) - 1
    half = (graph.off_index.shape[0] - 1) // 2
    nb_off = jnp.asarray(_NEIGHBOURS, jnp.int32)
    stencil = graph.off_index[nb_off[:, 1] + half, nb_off[:, 0] + half]  # [8]

    def body(i, out):
        a, c, b = out[i - 1], out[i], out[jnp.minimum(i + 1, s1 - 1)]
        interior = (i < m) & (c >= 0)
        cur = _move_len(graph, a, c) + _move_len(graph, c, b)
        slots = jnp.where(stencil >= 0, graph.full_slot[jnp.maximum(c, 0), jnp.maximum(stencil, 0)], -1)
        q = jnp.where(slots >= 0, graph.nbr[jnp.maximum(c, 0), jnp.maximum(slots, 0)], -1)  # [8]
        in_path = jnp.any(q[:, None] == out[None, :], axis=1)
        new = jax.vmap(lambda qq: _move_len(graph, a, qq) + _move_len(graph, qq, b))(jnp.maximum(q, 0))
        if w_turn is not None:
            p = jnp.where(i >= 2, out[jnp.maximum(i - 2, 0)], -1)
            r = jnp.where(i + 2 <= m, out[jnp.minimum(i + 2, s1 - 1)], -1)

            def turns(cc):
                return _turn(graph, p, a, cc) + _turn(graph, a, cc, b) + _turn(graph, cc, b, r)
            cur = cur + w_turn * turns(c)
            new = new + w_turn * jax.vmap(turns)(jnp.maximum(q, 0))
        new = jnp.where((q >= 0) & ~in_path & (q != graph.goal), new, jnp.inf)
        best = jnp.argmin(new)
        better = interior & (new[best] < cur)
        return jnp.where(better, out.at[i].set(q[best]), out)

    return _positions(1, jnp.minimum(m, s1 - 1), s1 - 1, body, nodes)  # only interior waypoints (i < m) move


def local_search(graph: MoveGraph, nodes, ok, config: ColonyConfig, w_turn=None):
    """Improves one successful ant's path (i32[S + 1]); failed paths are returned unchanged.
    ``w_turn``: f32[] under ``config.cost == "turn"`` (see :func:`move_pass`), else unused. Under
    ``"clearance"`` the colony passes a graph whose ``step_len`` holds the move costs."""
    if config.local_search == "none":
        return nodes
    w = w_turn if config.cost == "turn" else None
    costly = config.cost == "clearance"
    # one traced pass in a loop, not ls_passes copies: the pass is most of a colony's trace and
    # compile time (a test colony: 5.8 s unrolled twice)
    new = jax.lax.fori_loop(0, config.ls_passes, lambda _, x: move_pass(graph, drop_pass(graph, x, costly), w), nodes)
    return jnp.where(ok, new, nodes)
