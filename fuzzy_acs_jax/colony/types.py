"""The colony's state, per-iteration metrics and result (NamedTuple pytrees, shapes per field)."""
from __future__ import annotations

from typing import NamedTuple

import jax

from ..util import compile_cache
from .pheromone import BestPath, Pheromone

__all__ = ["ColonyState", "IterationMetrics", "ColonyResult"]


class ColonyState(NamedTuple):
    """Everything a colony carries from one iteration to the next (S = max_steps)."""

    pheromone: Pheromone  # log tau, log weight [n, K], lazy scale []
    log_eta: jax.Array    # f32[n, K] attractiveness of the params given to init (row max 0)
    best: BestPath        # global best so far: nodes i32[S + 1], slots i32[S], length f32[]
    key: jax.Array        # key[] the colony's key; iteration t uses fold_in(key, t)
    iteration: jax.Array  # i32[] iterations done


class IterationMetrics(NamedTuple):
    """What one iteration reports (a scan stacks them: leading axis I)."""

    best_length: jax.Array       # f32[] best-so-far cost after the iteration (+inf: none yet)
    iter_best_length: jax.Array  # f32[] this iteration's best cost
    n_paths: jax.Array           # i32[] distinct ant paths (1 = converged onto one trail)
    arrived: jax.Array           # f32[] share of ants that reached the goal
    moves: jax.Array             # i32[] moves made by all ants (the walk's useful work; with
                                 #       dead_end="backtrack" the forward moves, popped ones included)
    aux: object = None           # what a ``path_cost`` hook reports besides its costs (None without one)


class ColonyResult(NamedTuple):
    """What one colony returns (S = max_steps, I = n_iters). A batch adds leading axes.

    Attributes:
      best_nodes: i32[S + 1] best path, start first, -1 padded.
      best_xy: f32[S + 1, 2] its pixel coordinates (x, y), -1 padded.
      best_length: f32[] the best path's cost: pixels, or under ``config.cost == "turn"`` the
        turn-aware cost (:func:`graph.path_cost` gives its length and turn), under
        ``"clearance"`` the sum of :func:`attract.edge_cost`; +inf when no ant reached the goal.
      success: bool[].
      n_moves: i32[] moves of the best path.
      best_history: f32[I] best-so-far cost after each iteration (+inf before the first success).
      iter_best_history: f32[I] iteration-best cost.
      n_paths: i32[I] distinct ant paths in each iteration (the thesis's "how many pheromone
        trails remain").
      arrived: f32[I] share of ants that reached the goal.
      moves: i32[I] moves made by all ants in each iteration (with ``dead_end="backtrack"`` the
        forward moves, popped ones included).
      tau: f32[n, K] final pheromone (far-decayed edges may read 0 here; the colony keeps logs).
    """

    best_nodes: jax.Array
    best_xy: jax.Array
    best_length: jax.Array
    success: jax.Array
    n_moves: jax.Array
    best_history: jax.Array
    iter_best_history: jax.Array
    n_paths: jax.Array
    arrived: jax.Array
    moves: jax.Array
    tau: jax.Array


# plan()'s traced programs are kept on disk: the one-call colony's result, and the chunked run's
# state and metrics (a run that reports its progress)
for _cls in (ColonyResult, ColonyState, IterationMetrics, Pheromone, BestPath):
    compile_cache.register_result_type(_cls)
