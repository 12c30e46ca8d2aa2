"""The exact optimum on the colony's own graph: same feasible moves, same move lengths.

The thesis (docs/thesis.md section 1.7) could only compare the colony with a hand-made plan; here
every result can say how far it is from the true lattice optimum.

Method: a min-plus (Bellman-Ford) relaxation on the compact move table, as one XLA program:
``d_j <- min(d_j, min_{(i, k): nbr[i, k] = j} d_i + l_ik)`` with a scatter-min, repeated until no
distance changes (a ``lax.while_loop``; at most ``n_nodes`` rounds, in practice the hop count of
the longest shortest path). Memory is O(n_nodes x K), never n x n. Distances accumulate from 0 at
the start in path order, exactly as an ant sums its path, so an ant's cost on the optimal path is
bit-for-bit the optimum and "never below the optimum" is an exact test.

The same relaxation with unit move costs gives the fewest moves to the goal (used to derive the
default waypoint cap, :func:`fewest_moves`).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..graph import MoveGraph, Problem

__all__ = ["OptimumResult", "shortest_distances", "optimal_path"]


class OptimumResult(NamedTuple):
    """The exact shortest path on the move graph.

    Attributes:
      success: the goal is reachable.
      length: optimal length in pixels (``inf`` when unreachable).
      nodes: int [m] node indices start..goal (empty when unreachable).
      waypoints: float [m, 2] pixel coordinates (x, y).
      n_moves: m - 1.
      rounds: relaxation rounds until convergence.
    """

    success: bool
    length: float
    nodes: np.ndarray
    waypoints: np.ndarray
    n_moves: int
    rounds: int


@jax.jit
def _relax(graph: MoveGraph, cost):
    """All shortest distances from the start (f32[n]) and the rounds it took (i32[])."""
    n = graph.n_nodes
    valid = graph.nbr >= 0
    tgt = jnp.where(valid, graph.nbr, n)  # out of range = dropped by the scatter

    def body(state):
        dist, _, rounds = state
        cand = jnp.where(valid, dist[:, None] + cost, jnp.inf)
        new = dist.at[tgt].min(cand, mode="drop")
        return new, jnp.any(new < dist), rounds + 1

    dist0 = jnp.full((n,), jnp.inf, jnp.float32).at[graph.start].set(0.0)
    dist, _, rounds = jax.lax.while_loop(lambda s: s[1] & (s[2] <= n), body, (dist0, jnp.bool_(True), 0))
    cand = jnp.where(valid, dist[:, None] + cost, jnp.inf)
    src = jnp.broadcast_to(jnp.arange(n)[:, None], graph.nbr.shape)
    hit = valid & (cand == dist[jnp.maximum(graph.nbr, 0)]) & jnp.isfinite(cand)
    pred = jnp.full((n,), -1, jnp.int32).at[jnp.where(hit, tgt, n)].max(jnp.where(hit, src, -1), mode="drop")
    return dist, pred, rounds


def shortest_distances(graph: MoveGraph):
    """Optimal distance from the start to every node (f32[n], ``inf`` = unreachable) and the
    predecessor of each node on one shortest path (i32[n], -1 = none)."""
    dist, pred, _ = _relax(graph, graph.step_len)
    return dist, pred


def optimal_path(problem: Problem | MoveGraph, cost=None) -> OptimumResult:
    """The exact lattice optimum from start to goal on the same moves the colony uses.

    ``cost``: f32[n, K] move costs (>= 0) to minimise instead of the lengths, e.g.
    ``attract.edge_cost(graph, params, config)`` under ``cost="clearance"``; ``length`` is then
    the optimal cost."""
    graph = problem.graph if isinstance(problem, Problem) else problem
    dist, pred, rounds = jax.device_get(_relax(graph, graph.step_len if cost is None else jnp.asarray(cost, jnp.float32)))
    goal, start = int(graph.goal), int(graph.start)
    if not math.isfinite(float(dist[goal])):
        return OptimumResult(False, math.inf, np.zeros(0, np.int64), np.zeros((0, 2)), 0, int(rounds))
    nodes = [goal]
    while nodes[-1] != start:
        p = int(pred[nodes[-1]])
        if p < 0 or len(nodes) > len(dist):  # cannot happen on a converged relaxation
            raise RuntimeError("shortest-path predecessors are inconsistent")
        nodes.append(p)
    nodes = np.asarray(nodes[::-1])
    xy = np.asarray(graph.xy)[nodes]
    return OptimumResult(True, float(dist[goal]), nodes, xy, len(nodes) - 1, int(rounds))
