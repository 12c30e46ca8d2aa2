"""The Ant Colony System as ``init`` / ``step`` (evosax / gymnax shape) and ``solve`` = init + scan.

docs/thesis.md section 1.6 (thesis sections 2.9, 3.3; Dorigo & Gambardella 1997). An iteration's rules
and the design (the log domain, the walk, the batch layout): docs/design/colony.md, "An iteration".

>>> state = colony.init(graph, params, config, jax.random.key(0))
>>> for _ in range(10):
...     state, metrics = colony.step(graph, params, state, config)
>>> colony.result(graph, state)            # look at the pheromone, then go on stepping
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..graph import MoveGraph, Problem, path_cost_jnp, paths
from ..util import check_type
from . import attract, local_search
from . import pheromone as updates
from .params import ColonyConfig, Params
from .pheromone import BestPath
from .types import ColonyResult, ColonyState, IterationMetrics
from .walk import _distinct, _walk

__all__ = ["init", "step", "run", "result", "solve", "make_solver", "run_colony", "check_seed", "check_problem_fits"]


def init(graph: MoveGraph, params: Params, config: ColonyConfig, key) -> ColonyState:
    """A colony before its first iteration: every feasible edge at tau0, no best path.

    Args:
      graph: ``problem.graph``. params: :class:`Params` (traced). config: static.
      key: a typed key, ``jax.random.key(seed)``.
    """
    _check_config(graph, config)
    log_eta = attract.log_eta(graph, params, config)
    s_n = config.max_steps
    return ColonyState(
        pheromone=updates.init_pheromone(log_eta, graph.nbr >= 0, params.tau0, params.alpha),
        log_eta=log_eta,
        best=BestPath(jnp.full((s_n + 1,), -1, jnp.int32).at[0].set(graph.start),
                      jnp.full((s_n,), -1, jnp.int32), jnp.float32(jnp.inf)),
        key=key, iteration=jnp.int32(0))


def step(graph: MoveGraph, params: Params, state: ColonyState, config: ColonyConfig, path_cost=None,
         batch_axis=None):
    """One iteration: walk, local search, global update. Returns (ColonyState, IterationMetrics).

    ``batch_axis``: the ``axis_name`` of a ``jax.vmap`` over colonies that this step runs under
    (:func:`make_solver` with ``batched=True`` passes one), or None. With ``config.early_exit``
    the walk then ends when every ant of every colony of the batch is done, not after the full
    ``walk_budget`` steps; the results are the same (a done ant's step changes nothing).

    ``path_cost``: optional ``f(nodes i32[A, S + 1], slots i32[A, S], ok bool[A], cost f32[A])
    -> (cost f32[A], aux)`` that replaces the ants' costs after the local search, before the
    iteration-best and global-best choices and the global update (so its cost is what the
    pheromone is deposited for); ``aux`` (any pytree) is kept in ``IterationMetrics.aux``. The
    closed-loop colony (:mod:`closed_loop`) passes the robot's driven cost here.

    ``state`` holds the attractiveness and the weights ``alpha log tau + log eta`` of the params
    given to :func:`init`: a new alpha, beta or membership setting needs a new init; rho, xi, q0,
    tau0 (the local update's target), c1, c2 and Q act from the next step on.
    """
    it_key = jax.random.fold_in(state.key, state.iteration)
    # under cost="clearance" the walk and the local search add move costs, not lengths (the
    # attractiveness in state.log_eta keeps the true lengths: the band weights use them)
    cg = graph if config.cost != "clearance" else dataclasses.replace(
        graph, step_len=attract.edge_cost(graph, params, config))
    w = _walk(cg, params, state.pheromone, state.log_eta, it_key, config, batch_axis)
    nodes, slots, length = w.nodes, w.slots, w.length
    if config.local_search != "none":
        nodes = jax.vmap(lambda p, o: local_search.local_search(cg, p, o, config, params.w_turn))(nodes, w.ok)
        slots = jax.vmap(lambda p: paths.slots_of(cg, p))(nodes)
        length = jax.vmap(lambda p, s: paths.path_length(cg.step_len, p, s))(nodes, slots)
    if config.cost == "turn":  # the same definition as graph.path_cost and turn_optimum
        length = jax.vmap(lambda p, s: path_cost_jnp(graph, p, params.w_turn, params.w_moves, s).cost)(nodes, slots)
    cost = jnp.where(w.ok, length, jnp.inf)                       # [A]
    aux = None
    if path_cost is not None:
        cost, aux = path_cost(nodes, slots, w.ok, cost)
    i = jnp.argmin(cost)
    ib = BestPath(nodes[i], slots[i], cost[i])
    better = ib.length < state.best.length
    gb = jax.tree.map(lambda new, old: jnp.where(better, new, old), ib, state.best)
    ph = updates.global_update(config.variant)(w.pheromone, ib, gb, params, state.log_eta, graph, config)
    if config.variant == "thesis" and config.evaporation == "lazy":
        # an unbatched branch when the iteration counter is shared (make_solver(batched=True))
        ph = jax.lax.cond(state.iteration % updates.RENORM_EVERY == updates.RENORM_EVERY - 1,
                          lambda p: updates.renormalise(p, params.alpha), lambda p: p, ph)
    metrics = IterationMetrics(best_length=gb.length, iter_best_length=ib.length, n_paths=_distinct(nodes),
                               arrived=jnp.mean(w.ok.astype(jnp.float32)),
                               moves=(jnp.sum(w.slots >= 0) if w.n_fwd is None else jnp.sum(w.n_fwd)).astype(jnp.int32),
                               aux=aux)
    return ColonyState(ph, state.log_eta, gb, state.key, state.iteration + 1), metrics


def run(graph: MoveGraph, params: Params, state: ColonyState, config: ColonyConfig, n_iters: int,
        path_cost=None):
    """``n_iters`` steps as one ``lax.scan``: (state, IterationMetrics with leading axis n_iters)."""
    return jax.lax.scan(lambda s, _: step(graph, params, s, config, path_cost), state, None, length=n_iters)


def result(graph: MoveGraph, state: ColonyState, metrics: IterationMetrics | None = None) -> ColonyResult:
    """The :class:`ColonyResult` of a state (and the stacked metrics of the iterations run)."""
    best = state.best
    success = jnp.isfinite(best.length)
    nodes = jnp.where(success, best.nodes, jnp.full_like(best.nodes, -1).at[0].set(graph.start))
    xy = jnp.where(nodes[:, None] >= 0, graph.xy[jnp.maximum(nodes, 0)], -1.0)
    empty = jnp.zeros((0,), jnp.float32)
    m = metrics if metrics is not None else IterationMetrics(empty, empty, empty.astype(jnp.int32), empty,
                                                             empty.astype(jnp.int32))
    return ColonyResult(best_nodes=nodes, best_xy=xy, best_length=best.length, success=success,
                        n_moves=jnp.sum(best.slots >= 0).astype(jnp.int32), best_history=m.best_length,
                        iter_best_history=m.iter_best_length, n_paths=m.n_paths, arrived=m.arrived,
                        moves=m.moves, tau=updates.true_tau(state.pheromone))


def _solve(graph: MoveGraph, params: Params, key, config: ColonyConfig) -> ColonyResult:
    state, metrics = run(graph, params, init(graph, params, config, key), config, config.n_iters)
    return result(graph, state, metrics)


_BATCH_AXIS = "colonies"


def _batched(graph: MoveGraph, params: Params, keys, config: ColonyConfig) -> ColonyResult:
    """``vmap`` of the colony over params leaves f32[B] (or scalars) and keys key[B].

    ``graph`` is one MoveGraph shared by the batch, or one per colony: a stacked graph whose
    fields have a leading axis B (``buckets.stack_graphs`` and an index, as studies do; told
    apart by the rank of ``graph.start``).

    The iteration counter stays one shared scalar (in_axes None), so the lazy renormalisation
    stays a real branch. With ``config.early_exit`` each iteration's walk is one loop for the
    batch that ends when its slowest ant is done (the vmap is named, and the loop's predicate is
    a psum over it: see :func:`step`); without, it scans ``config.walk_budget`` steps.
    """
    g_axes = 0 if jnp.ndim(graph.start) == 1 else None
    p_axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) > 0 else None, params)
    # eta depends on the graph and the params only: one shared table when neither is batched (a
    # [B, n, K] copy of it was a fifth of a 512 x 512 batch's start, and memory), else per colony
    shared_eta = g_axes is None and all(a is None for a in jax.tree.leaves(p_axes, is_leaf=lambda x: x is None))
    s_axes = ColonyState(pheromone=0, log_eta=None if shared_eta else 0, best=0, key=0, iteration=None)
    state = jax.vmap(lambda g, p, k: init(g, p, config, k), in_axes=(g_axes, p_axes, 0),
                     out_axes=s_axes)(graph, params, keys)
    one = jax.vmap(functools.partial(step, config=config, batch_axis=_BATCH_AXIS), in_axes=(g_axes, p_axes, s_axes),
                   out_axes=(s_axes, 0), axis_name=_BATCH_AXIS)
    state, metrics = jax.lax.scan(lambda s, _: one(graph, params, s), state, None, length=config.n_iters)
    metrics = jax.tree.map(lambda x: jnp.moveaxis(x, 0, 1), metrics)  # [B, I]
    return jax.vmap(result, in_axes=(g_axes, s_axes, 0))(graph, state, metrics)


def make_solver(config: ColonyConfig, *, batched: bool = False) -> Callable:
    """A jitted solver for one static config: ``f(graph, params, key) -> ColonyResult``, or with
    ``batched=True`` ``f(graph, params, keys)`` over params leaves f32[B] (or scalars) and keys
    key[B], results with a leading axis B (seed k of a batch == the single run with seed k on
    CPU; docs/design/colony.md, "Reproducibility", gives the claim's scope); the graph may be one per colony (leading axis
    B on every field). The same config returns the same function.
    """
    check_type(config, ColonyConfig, "config must be a fuzzy_acs_jax.ColonyConfig")
    return _jitted(config, bool(batched))


@functools.lru_cache(maxsize=64)  # a config sweep does not keep every executable alive
def _jitted(config: ColonyConfig, batched: bool) -> Callable:
    return jax.jit(functools.partial(_batched if batched else _solve, config=config))


def solve(graph: MoveGraph, params: Params, key, config: ColonyConfig) -> ColonyResult:
    """Runs one colony (``config.n_iters`` iterations of ``config.n_ants`` ants) as one program.

    Args:
      graph: ``problem.graph`` (a :class:`MoveGraph`).
      params: :class:`Params` (traced, so new values never recompile).
      key: a typed key, ``jax.random.key(seed)``.
      config: :class:`ColonyConfig` (static).
    Returns:
      :class:`ColonyResult`. ``jax.vmap(solve)`` works; :func:`make_solver` with ``batched=True``
      is the faster layout for a batch.
    """
    check_type(params, Params, "solve params must be a fuzzy_acs_jax.colony.Params", error=TypeError)
    check_type(config, ColonyConfig, "solve config must be a fuzzy_acs_jax.colony.ColonyConfig", error=TypeError)
    return make_solver(config)(graph, params, key)


def _check_config(graph: MoveGraph, config: ColonyConfig):
    """Static checks against the graph's shapes (at trace time, before anything compiles)."""
    check_type(config, ColonyConfig, "config must be a fuzzy_acs_jax.ColonyConfig")
    check_problem_fits(graph.n_nodes, config)


def check_problem_fits(n_nodes: int, config: ColonyConfig) -> None:
    """A walk never revisits a node, so it needs at most n_nodes - 1 moves."""
    if config.max_steps > max(n_nodes - 1, 1):
        raise ValueError(f"max_steps = {config.max_steps} exceeds the {n_nodes - 1} moves a walk without "
                         f"revisits can make on this problem ({n_nodes} nodes); use at most {max(n_nodes - 1, 1)}")


def check_seed(seed) -> int:
    """A seed is an integer in [0, 2**32) (jax.random.key keeps 32 bits without x64)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2 ** 32:
        raise ValueError(f"seed must be an integer in [0, 2**32), got {seed!r}")
    return int(seed)


def run_colony(problem: Problem, params: Params, config: ColonyConfig, seed: int = 0) -> ColonyResult:
    """Checks its inputs, then runs one colony with ``jax.random.key(seed)``; results on the host."""
    check_type(problem, Problem, "problem must be a fuzzy_acs_jax.Problem (see build_problem)")
    check_type(params, Params, "params must be a fuzzy_acs_jax.Params")
    seed = check_seed(seed)
    return jax.device_get(solve(problem.graph, params, jax.random.key(seed), config))
