"""The turn-aware optimum on the move graph (thesis future work 5.2.1).

:func:`turn_optimum` minimises ``length + w_turn * turn + w_moves * moves`` (``graph.path_cost``) exactly:
a reverse min-plus relaxation on edge states (i, s) = "arrived at ``nbr[i, s]`` by move (i, s)", in
sweeps of ``n x K x K`` work; a problem above ``max_work`` (:data:`DEFAULT_MAX_WORK`, 100 M) is refused
before anything compiles.

Derivation and measurements: docs/design/exact.md, "The turn-aware optimum".
"""
from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..graph import MoveGraph, Problem, abs_turn, check_weights, move_theta, path_cost_jnp

__all__ = ["TurnOptimumResult", "DEFAULT_MAX_WORK", "turn_optimum", "check_size"]


DEFAULT_MAX_WORK = 100_000_000
"""Largest n_nodes x K x K (work per relaxation sweep) :func:`turn_optimum` accepts by default."""

_BLOCK_ELEMS = 1 << 20  # floats per [block, K, K] temporary of one sweep (4 MiB)


class TurnOptimumResult(NamedTuple):
    """The exact turn-aware optimum on the move graph.

    Attributes:
      success: the goal is reachable.
      cost: the optimal cost (``inf`` when unreachable, never NaN); the path's
        :func:`path_cost_jnp` value (float32, path order), so a colony scoring the same path with
        the same function gets the same bits.
      length, turn: the optimal path's length (px) and total turn (radians); ``inf`` / 0 when unreachable.
      n_moves: its number of moves (0 when unreachable).
      nodes: int [n_moves + 1] node indices start..goal (empty when unreachable).
      xy: float [n_moves + 1, 2] pixel coordinates (x, y).
      rounds: relaxation sweeps until nothing changed.
      relaxed_cost: the relaxation's own value at the start (float32, summed goal to start); equal
        to ``cost`` up to float32 rounding.
    """

    success: bool
    cost: float
    length: float
    turn: float
    n_moves: int
    nodes: np.ndarray
    xy: np.ndarray
    rounds: int = 0
    relaxed_cost: float = math.inf


def check_size(n: int, k: int, max_work: int | None = DEFAULT_MAX_WORK) -> int:
    """n * K * K (work per sweep), or a ValueError naming n, K, the product and the limit when it
    exceeds max_work."""
    work = int(n) * int(k) * int(k)
    if max_work is not None and work > max_work:
        raise ValueError(
            f"turn_optimum: the lifted graph is too large: n_nodes {n} x K {k} x K {k} = {work} work per sweep "
            f"exceeds max_work {int(max_work)} (raise max_work, or use a coarser spacing or a smaller radius)")
    return work


def _block_size(n: int, k: int) -> int:
    return max(1, min(n, _BLOCK_ELEMS // max(1, k * k)))


@functools.partial(jax.jit, static_argnames="block")
def _relax_dense(graph: MoveGraph, w_turn, w_moves, *, block: int):
    """Converged D (f32[n, K]) by dense sweeps (n x K x K each, over node blocks) and the sweeps."""
    n, k = graph.nbr.shape
    n_blocks = -(-n // block)
    pad = n_blocks * block - n
    nbr, step = graph.nbr, graph.step_len
    valid = nbr >= 0
    at_goal = nbr == graph.goal
    theta = move_theta(graph)
    nbr_blocks = jnp.pad(nbr, ((0, pad), (0, 0)), constant_values=-1).reshape(n_blocks, block, k)
    th_blocks = jnp.pad(theta, ((0, pad), (0, 0))).reshape(n_blocks, block, k)
    inf = jnp.float32(jnp.inf)

    def sweep(d):
        c = jnp.where(valid, step + w_moves + d, inf)  # value of taking move (j, s') next
        best = jax.lax.map(lambda xs: _sweep_block(xs[0], xs[1], theta, c, w_turn), (nbr_blocks, th_blocks))
        return jnp.where(at_goal, 0.0, jnp.where(valid, best.reshape(-1, k)[:n], inf))

    return _iterate(graph, sweep, w_moves)


def _sweep_block(nbr_b, th_b, theta, c, w_turn):
    """One block of edge states: the best next move's value. [B, K]."""
    j = jnp.maximum(nbr_b, 0)
    turn = abs_turn(theta[j] - th_b[..., None])  # [B, K, K]
    return (w_turn * turn + c[j]).min(axis=-1)   # inf on j's padding


def _iterate(graph: MoveGraph, sweep, w_moves):
    """Sweeps D <- min(D, sweep(D)) from D = 0 on moves into the goal until nothing changes."""
    n, k = graph.nbr.shape
    valid = graph.nbr >= 0
    inf = jnp.float32(jnp.inf)

    def body(state):
        d, _, rounds = state
        new = jnp.minimum(d, sweep(d))
        return new, jnp.any(new < d), rounds + 1

    d0 = jnp.where(graph.nbr == graph.goal, 0.0, inf).astype(jnp.float32)
    d, _, rounds = jax.lax.while_loop(lambda s: s[1] & (s[2] <= n * k + 1), body, (d0, jnp.bool_(True), 0))
    first = jnp.where(valid[graph.start], graph.step_len[graph.start] + w_moves + d[graph.start], inf)
    return d, first, rounds


def turn_optimum(problem: Problem | MoveGraph, w_turn: float = 0.0, w_moves: float = 0.0, *,
                 max_work: int | None = DEFAULT_MAX_WORK) -> TurnOptimumResult:
    """The exact optimum of the turn-aware cost on the move graph the colony uses.

    Args:
      problem: a :class:`Problem` or its :class:`MoveGraph`.
      w_turn: pixels per radian of heading change, >= 0.
      w_moves: pixels per move, >= 0.
      max_work: refuse graphs whose work per sweep n_nodes x K x K exceeds this (None = no limit);
        checked before anything compiles. Weights are traced: new weights on the same graph do
        not recompile.
    Returns:
      :class:`TurnOptimumResult`. An unreachable goal is ``success=False``, cost ``inf``.
    Raises:
      ValueError: a weight negative or not finite, or the size limit.
    """
    graph = problem.graph if isinstance(problem, Problem) else problem
    w_turn, w_moves = check_weights(w_turn, w_moves)
    n, k = graph.nbr.shape
    check_size(n, k, max_work)
    d, first, rounds = jax.device_get(
        _relax_dense(graph, jnp.float32(w_turn), jnp.float32(w_moves), block=_block_size(n, k)))
    start, goal = int(graph.start), int(graph.goal)
    s = int(np.argmin(first))
    relaxed = float(first[s])
    if not math.isfinite(relaxed):
        return TurnOptimumResult(False, math.inf, math.inf, 0.0, 0, np.zeros(0, np.int64), np.zeros((0, 2)),
                                 int(rounds), math.inf)
    nbr, theta = np.asarray(graph.nbr), np.asarray(move_theta(graph))
    c = np.where(nbr >= 0, np.asarray(graph.step_len) + np.float32(w_moves) + d, np.float32(np.inf))
    nodes, seen, i = [start], set(), start
    while True:  # follow the argmins of the converged D
        if (i, s) in seen or len(nodes) > n * k or nbr[i, s] < 0:  # cannot happen on a converged relaxation
            raise RuntimeError("turn_optimum: the argmin successors are inconsistent (a cycle or a padding slot)")
        seen.add((i, s))
        j = int(nbr[i, s])
        nodes.append(j)
        if j == goal:
            break
        cand = np.float32(w_turn) * abs_turn(theta[j] - theta[i, s]) + c[j]
        i, s = j, int(np.argmin(cand))
    nodes = np.asarray(nodes, np.int64)
    padded = np.full(max(64, 1 << (len(nodes) - 1).bit_length()), -1, np.int32)  # few shapes, few compiles
    padded[:len(nodes)] = nodes
    pc = jax.device_get(_path_cost_jit(graph, jnp.asarray(padded), jnp.float32(w_turn), jnp.float32(w_moves)))
    xy = np.asarray(graph.xy)[nodes]
    return TurnOptimumResult(True, float(pc.cost), float(pc.length), float(pc.turn), int(pc.n_moves), nodes, xy,
                             int(rounds), relaxed)


_path_cost_jit = jax.jit(path_cost_jnp)
