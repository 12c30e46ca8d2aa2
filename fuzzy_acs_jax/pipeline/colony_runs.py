"""One colony run of a plan: on the graph padded to its size class, in chunks with progress reports
when it is long (:func:`run_colony`), every program through the compile cache."""
from __future__ import annotations

import functools
import math
import time

import jax
import jax.numpy as jnp
import numpy as np

from .. import colony
from ..colony import ColonyConfig, Params, make_solver
from ..graph import Problem, bucket_shape, graph_shape, pad_graph
from ..util import CacheEvents, compile_cache

__all__ = ["run_colony", "CHUNKED_WORK"]


#: Above this many candidate evaluations (iterations x ants x cap x slots) a plan with a progress
#: callback runs its iterations in chunks and reports after each (about a second of work here).
CHUNKED_WORK = 5e7


def run_colony(problem: Problem, params: Params, config: ColonyConfig, key, progress, timing: dict):
    """One colony, on the graph padded to its size class (:func:`graph.bucket_shape`, quarter
    octaves: a map of a similar size reuses the compiled program; padding is inert, tested); in
    chunks of iterations with a report after each when the run is long. The pheromone comes back
    at the graph's own shape."""
    n, k = problem.graph.nbr.shape
    shape = bucket_shape([graph_shape(problem.graph)], "quarter")
    out = _run_padded(pad_graph(problem.graph, shape) if shape[:2] != (n, k) else problem.graph,
                      params, config, key, progress, timing)
    return out._replace(tau=out.tau[:n, :k])


def _run_padded(g, params: Params, config: ColonyConfig, key, progress, timing: dict):
    work = config.n_iters * config.n_ants * config.max_steps * g.nbr.shape[1]
    if progress is None or work < CHUNKED_WORK or config.n_iters < 10:
        compiled = compile_cache.compiled(("colony", config), make_solver(config), (g, params, key), timing)
        t = time.perf_counter()
        out = jax.block_until_ready(compiled(g, params, key))
        timing["run_s"] = time.perf_counter() - t
        return out
    # the same iterations, a tenth at a time (at most two programs: the chunk and the rest);
    # the same bits as one call (tested)
    n = config.n_iters
    chunk = -(-n // 10)
    sizes = [chunk] * (n // chunk) + ([n % chunk] if n % chunk else [])
    t = time.perf_counter()
    before = CacheEvents.snapshot()
    # each program through the compile cache (its traced form on disk too): a warm command traces none
    init = compile_cache.compiled(("colony-init", config), jax.jit(lambda gg, pp, kk: colony.init(gg, pp, config, kk)),
                                  (g, params, key))
    state = init(g, params, key)
    runs = {c: compile_cache.compiled(("colony-run", config, c),
                                      jax.jit(functools.partial(colony.run, config=config, n_iters=c)), (g, params, state))
            for c in set(sizes)}
    compile_s = time.perf_counter() - t
    t = time.perf_counter()
    metrics, done = [], 0
    for c in sizes:
        state, m = runs[c](g, params, state)
        metrics.append(m)
        done += c
        best = float(m.best_length[-1])
        progress(f"colony iteration {done}/{n}, best {best:.2f} px" if math.isfinite(best)
                 else f"colony iteration {done}/{n}, no path yet")
    metrics = jax.tree.map(lambda *xs: jnp.asarray(np.concatenate([np.asarray(x) for x in xs])), *metrics)
    run_s = time.perf_counter() - t
    t = time.perf_counter()
    final = compile_cache.compiled(("colony-result", config), jax.jit(colony.result), (g, state, metrics))
    compile_s += time.perf_counter() - t
    timing["compile_s"] = compile_s
    timing["compile_cache"] = CacheEvents.verdict(before)
    t = time.perf_counter()
    out = jax.block_until_ready(final(g, state, metrics))
    timing["run_s"] = run_s + time.perf_counter() - t
    return out


_run_colony = run_colony  # its name in 0.1 (fuzzy_acs_jax.planner)
