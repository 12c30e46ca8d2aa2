"""Parameter grids x seeds in one call: ``sweep(problem, grid, seeds, config)``.

A sweep is the batched colony (``colony.make_solver(config, batched=True)``) over a flat batch of
(params, key) pairs, run in chunks of ``chunk`` colonies (one compile for all chunks; host syncs
only between chunks, where progress is reported). Seed k enters as ``jax.random.key(k)``, exactly
as :func:`colony.run_colony` makes it, so seed k inside a sweep is the single run with seed k
(tested bit for bit on CPU, for several chunk sizes; XLA does not promise equal rounding across
batch shapes on every backend).
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import sys
from typing import Callable, Mapping, NamedTuple, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ..colony import ColonyConfig, ColonyResult, Params, check_seed, make_solver
from ..graph import MoveGraph, Problem
from ..util import check_type

__all__ = ["SweepResult", "sweep", "batched_solve", "gap_summary"]


class SweepResult(NamedTuple):
    """A grid x seeds study.

    Attributes:
      axes: names of the grid axes, in order, then ``"seed"``.
      values: ``{name: np.ndarray of that axis's values}`` (``"seed"`` included).
      result: :class:`colony.ColonyResult` whose every field has leading shape
        ``[len(values[axes[0]]), ..., n_seeds]``.
      params: the :class:`Params` with the swept fields as arrays of that leading shape.
    """

    axes: tuple[str, ...]
    values: dict
    result: ColonyResult
    params: Params

    def select(self, **index) -> ColonyResult:
        """The results at one position of some axes, by value: ``select(alpha=2.0, seed=3)``."""
        sl = []
        for name in self.axes:
            if name in index:
                where = np.nonzero(np.isclose(self.values[name], index[name]))[0]
                if len(where) == 0:
                    raise KeyError(f"{name}={index[name]!r} is not on the grid {self.values[name].tolist()}")
                sl.append(int(where[0]))
            else:
                sl.append(slice(None))
        return jax.tree_util.tree_map(lambda x: x[tuple(sl)], self.result)


def batched_solve(graph: MoveGraph, params: Params, keys, config: ColonyConfig) -> ColonyResult:
    """The colony over a batch: params leaves f32[B] (or scalars), keys key[B]; results [B, ...]."""
    return make_solver(config, batched=True)(graph, params, keys)


def _progress_printer(stream=sys.stderr):
    def report(done: int, total: int):
        print(f"\r  colonies {done}/{total}", end="\n" if done == total else "", file=stream, flush=True)
    return report


def sweep(
    problem: Problem,
    grid: Mapping[str, Sequence[float]],
    seeds: Sequence[int],
    config: ColonyConfig,
    base: Params | None = None,
    *,
    chunk: int = 256,
    progress: bool | Callable[[int, int], None] = False,
) -> SweepResult:
    """Runs every combination of ``grid`` values with every seed.

    Args:
      problem: from :func:`graph.build_problem`.
      grid: ``{param name: values}``; the grid is the outer product, in the dict's order.
      seeds: integer seeds (>= 0).
      config: static colony settings.
      base: the values of the parameters not on the grid (default ``Params()``).
      chunk: colonies per compiled call (the last chunk is padded, so one compile serves all).
      progress: True to print a progress line per chunk, or a callback ``f(done, total)``.

    Returns:
      :class:`SweepResult` with results shaped ``[*grid sizes, n_seeds, ...]``.
    """
    base = Params() if base is None else base
    check_type(config, ColonyConfig, "config must be a fuzzy_acs_jax.ColonyConfig")
    check_type(base, Params, "base must be a fuzzy_acs_jax.Params")
    names = tuple(grid)
    fields = {f.name for f in dataclasses.fields(Params)}
    for name in names:
        if name not in fields:
            raise ValueError(f"grid axis {name!r} is not a parameter; choose from {sorted(fields)}")
    values = {name: np.asarray(grid[name], dtype=np.float32).reshape(-1) for name in names}
    for name in names:
        if values[name].size == 0:
            raise ValueError(f"grid axis {name!r} has no values")
    seeds = np.asarray(seeds)
    if seeds.ndim != 1 or seeds.size == 0 or not np.issubdtype(seeds.dtype, np.integer):
        raise ValueError(f"seeds must be a non-empty list of integers in [0, 2**32), got {seeds.tolist()!r}")
    for s in seeds.tolist():
        check_seed(s)
    if not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"chunk must be an integer >= 1, got {chunk!r}")
    shape = tuple(len(values[n]) for n in names) + (len(seeds),)
    total = math.prod(shape)
    combos = np.array(list(itertools.product(*[values[n] for n in names])), dtype=np.float32).reshape(-1, len(names))
    flat = {name: np.repeat(combos[:, i], len(seeds)) for i, name in enumerate(names)}  # [total]
    flat_seeds = np.tile(seeds, len(combos))
    base.replace(**flat)  # validates every grid value before anything compiles

    report = _progress_printer() if progress is True else (progress or None)
    size = min(chunk, total)
    solver = make_solver(config, batched=True)
    outs = []
    for lo in range(0, total, size):
        idx = np.arange(lo, lo + size) % total  # pad the last chunk by wrapping around
        p = base.replace(**{name: jnp.asarray(flat[name][idx]) for name in names})
        keys = jax.vmap(jax.random.key)(jnp.asarray(flat_seeds[idx]))
        out = jax.device_get(solver(problem.graph, p, keys))
        n_real = min(size, total - lo)
        outs.append(jax.tree_util.tree_map(lambda x, n=n_real: x[:n], out))
        if report:
            report(lo + n_real, total)
    result = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, axis=0).reshape(shape + xs[0].shape[1:]), *outs)
    params = base.replace(**{name: flat[name].reshape(shape) for name in names})
    values["seed"] = seeds
    return SweepResult(axes=names + ("seed",), values=values, result=result, params=params)


def gap_summary(lengths, optimum: float, rtol: float = 1e-6) -> dict:
    """Gap to the optimum of a set of colony lengths (pixels; +inf = no path), in percent.

    Returns ``{"median": %, "p90": %, "optimal": share of runs within rtol of the optimum,
    "success": share of runs that reached the goal, "n": runs}``; a failed run counts as an
    infinite gap, so the median is inf when most runs fail.
    """
    lengths = np.asarray(lengths, dtype=np.float64).ravel()
    gap = (lengths / optimum - 1.0) * 100.0
    ok = np.isfinite(lengths)
    return {
        "median": float(np.median(gap)),
        "p90": float(np.percentile(gap, 90, method="higher")),
        "optimal": float(np.mean(ok & (lengths <= optimum * (1 + rtol)))),
        "success": float(np.mean(ok)),
        "n": int(lengths.size),
    }
