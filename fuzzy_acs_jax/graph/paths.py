"""Path primitives on the move graph shared by the colony and the exact optima: lengths, slots, turns, costs."""
from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .types import MoveGraph

__all__ = ["path_length", "slots_of", "PathCost", "abs_turn", "path_cost", "path_cost_jnp", "move_theta", "check_weights"]


def path_length(step_len, nodes, slots):
    """Length of a path summed in path order from 0 (bit-for-bit the optimum's accumulation).

    Args:
      step_len: f32[n, K]; nodes: i32[S + 1]; slots: i32[S] (-1 = no move).
    Returns:
      f32[] pixels.
    """
    rows = jnp.maximum(nodes[:-1], 0)
    cols = jnp.maximum(slots, 0)
    steps = jnp.where(slots >= 0, step_len[rows, cols], 0.0)
    total, _ = jax.lax.scan(lambda acc, x: (acc + x, None), jnp.float32(0.0), steps)
    return total


def slots_of(graph: MoveGraph, nodes):
    """i32[S]: compact slot of each consecutive pair of a -1 padded path (-1 past the end)."""
    a, b = nodes[:-1], nodes[1:]
    slots = jax.vmap(graph.edge_slot)(jnp.maximum(a, 0), b)
    return jnp.where((a >= 0) & (b >= 0), slots, -1)
_TWO_PI = 2.0 * math.pi


class PathCost(NamedTuple):
    """The turn-aware cost of one path and its parts.

    Attributes:
      cost: length + w_turn * turn + w_moves * n_moves (``inf`` for a path with an infeasible move).
      length: pixels.
      turn: total absolute heading change, radians (first move: none).
      n_moves: number of moves m.
    """

    cost: float
    length: float
    turn: float
    n_moves: int


def abs_turn(d):
    """|wrap(d)| for a heading difference d in [-2 pi, 2 pi] (two atan2 angles): min(|d|, 2 pi - |d|).

    Works on NumPy and JAX arrays alike (the one formula every turn in this module uses).
    """
    a = abs(d)
    xp = jnp if isinstance(a, jax.Array) else np
    return xp.minimum(a, _TWO_PI - a)


def check_weights(w_turn, w_moves) -> tuple[float, float]:
    """Both weights as floats; ValueError unless finite and >= 0 (negative weights admit negative cycles)."""
    out = []
    for name, w in (("w_turn", w_turn), ("w_moves", w_moves)):
        try:
            v = float(w)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number in [0, inf), got {w!r}") from None
        if not (math.isfinite(v) and v >= 0.0) or isinstance(w, (bool, np.bool_)):
            raise ValueError(f"{name} must be a number in [0, inf), got {w!r}")
        out.append(v)
    return out[0], out[1]


def path_cost(xy, w_turn: float = 0.0, w_moves: float = 0.0) -> PathCost:
    """The turn-aware cost of a polyline on the host (NumPy float64).

    Args:
      xy: float [m + 1, 2] waypoints (x, y) pixels, start first, goal last (no padding).
      w_turn: pixels per radian of heading change, >= 0.
      w_moves: pixels per move, >= 0.
    Returns:
      :class:`PathCost` (Python floats; a single point costs 0).
    """
    w_turn, w_moves = check_weights(w_turn, w_moves)
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if len(xy) < 2:
        return PathCost(0.0, 0.0, 0.0, 0)
    vec = np.diff(xy, axis=0)
    length = float(np.hypot(vec[:, 0], vec[:, 1]).sum())
    theta = np.arctan2(vec[:, 1], vec[:, 0])
    turn = float(abs_turn(np.diff(theta)).sum())
    m = len(vec)
    return PathCost(length + w_turn * turn + w_moves * m, length, turn, m)


def move_theta(graph: MoveGraph):
    """f32[n, K]: heading atan2(dy, dx) of every move (i, s), radians (padding: a finite dummy)."""
    vec = graph.xy[jnp.maximum(graph.nbr, 0)] - graph.xy[:, None, :]
    return jnp.arctan2(vec[..., 1], vec[..., 0])


def path_cost_jnp(graph: MoveGraph, nodes, w_turn, w_moves, slots=None) -> PathCost:
    """The turn-aware cost of a -1 padded node path on the move graph; traceable (jit / vmap).

    Length is the step lengths summed in path order from 0 (bit for bit
    :func:`graph.path_length`); headings come from the node coordinates exactly as
    :func:`move_theta` computes them; turn is summed in path order from 0; then
    ``cost = (length + w_turn * turn) + w_moves * m``.

    Args:
      graph: the move graph.
      nodes: i32[S + 1] node path start..goal, then -1 padding.
      w_turn, w_moves: f32[] or floats (>= 0; not checked under tracing).
      slots: optional i32[S] compact slot of each move (:func:`local_search.slots_of`), computed when None.
    Returns:
      :class:`PathCost` of f32[] / i32[] arrays; ``cost`` and ``length`` are ``inf`` when a move
      between two valid nodes is not a feasible move of the graph.
    """
    nodes = jnp.asarray(nodes, jnp.int32)
    if slots is None:
        slots = slots_of(graph, nodes)
    a, b = nodes[:-1], nodes[1:]
    is_move = (a >= 0) & (b >= 0)
    bad = jnp.any(is_move & (slots < 0))
    length = path_length(graph.step_len, nodes, jnp.where(is_move, slots, -1))
    vec = graph.xy[jnp.maximum(b, 0)] - graph.xy[jnp.maximum(a, 0)]
    theta = jnp.arctan2(vec[:, 1], vec[:, 0])
    both = is_move[1:] & is_move[:-1]
    turns = jnp.where(both, abs_turn(theta[1:] - theta[:-1]), 0.0)
    turn, _ = jax.lax.scan(lambda acc, x: (acc + x, None), jnp.float32(0.0), turns)
    m = jnp.sum(is_move).astype(jnp.int32)
    w_turn = jnp.asarray(w_turn, jnp.float32)
    w_moves = jnp.asarray(w_moves, jnp.float32)
    cost = (length + w_turn * turn) + w_moves * m.astype(jnp.float32)
    inf = jnp.float32(jnp.inf)
    return PathCost(jnp.where(bad, inf, cost), jnp.where(bad, inf, length), turn, m)
