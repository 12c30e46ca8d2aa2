"""A study's layout: buckets of equal-shape problems, their memory and the chunks."""
from __future__ import annotations

import dataclasses
import math

import jax
import numpy as np

from ..colony import ColonyConfig
from ..graph import buckets
from .spec import ResolvedStudy

__all__ = ["Bucket", "plan_layout", "colony_bytes", "DEFAULT_MEMORY_GB"]


DEFAULT_MEMORY_GB = 2.0


# ----------------------------------------------------------------------------------------------
# Layout: buckets and chunks
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True, eq=False)
class Bucket:
    """Queries padded to one shape with one static config: one compiled program.

    Attributes:
      index: bucket number. shape: (n_nodes, K, stencil slots, stencil half-width), padded.
      config: the shared static config (max_steps: the largest member cap).
      static: the static grid axes' values of this bucket, by axis.
      queries: the query indices stacked in this bucket, in stack order.
      trials: i64[T] the bucket's trial ids, ascending. chunk: colonies per chunk.
      padding: padded / real slot-node work of the bucket's trials, minus 1.
    """

    index: int
    shape: tuple
    config: ColonyConfig
    static: dict
    queries: tuple
    trials: np.ndarray
    chunk: int
    padding: float

    @property
    def n_chunks(self) -> int:
        return -(-len(self.trials) // self.chunk)

    def to_json(self) -> dict:
        return {"index": self.index, "shape": list(self.shape), "static": self.static,
                "config": self.config.to_dict(), "queries": list(self.queries), "n_trials": int(len(self.trials)),
                "chunk": self.chunk, "n_chunks": self.n_chunks, "padding": round(self.padding, 6)}


def colony_bytes(shape, config: ColonyConfig, n_rays: int) -> int:
    """An upper estimate of one colony's device memory in a study program (bytes): what a chunk's
    arrays need; compiling a program needs its own (about 200 MB more peak RSS on CPU here).

    Per colony: its gathered graph (4 [n, K] tables, the stencil table, the rays), the pheromone,
    weight and attractiveness tables (f32[n, K] each), the walk (visited bool[A, n], paths,
    per-ant [A, K] temporaries, twice) and the outputs, with a 25 % margin. Checked against
    XLA's own memory analysis of the compiled program in the tests (it was 0.66-0.85 of XLA's
    temporaries on the built-in map and arena).
    """
    n, k, n_off, _ = shape
    a, s, it = config.n_ants, config.walk_budget, config.n_iters  # walk arrays: the step budget
    graph = n * k * 4 * 4 + n * (n_off + 1) * 4 + n * n_rays * 4 + n * 32
    tables = 3 * n * k * 4
    walk = 2 * (a * n + a * (s + 1) * 4 * 3 + a * k * 4 * 12)
    out = (s + 1) * 12 + it * 4 * 6
    return int(1.25 * (graph + tables + walk + out))


def _graph_bytes(graph) -> int:
    return int(sum(np.asarray(x).nbytes for x in jax.tree.leaves(graph)))


def _config_key(config: ColonyConfig) -> tuple:
    return tuple(sorted((k, v) for k, v in config.to_dict().items() if k != "max_steps"))


def plan_layout(study: ResolvedStudy, memory_gb: float = DEFAULT_MEMORY_GB,
                chunk: int | None = None) -> list[Bucket]:
    """Buckets (rounded shape x static config) and their chunk sizes for a resolved study.

    ``chunk`` fixes colonies per chunk (default: as many as ``memory_gb`` holds, at most the
    bucket's trials, at least 1).
    """
    if not (isinstance(memory_gb, (int, float)) and math.isfinite(memory_gb) and memory_gb > 0):
        raise ValueError(f"memory_gb must be a number > 0, got {memory_gb!r}")
    n_pts, n_seeds = len(study.points), len(study.seeds)
    static_idx = [study.axes.index(a) for a in study.static_axes]
    groups: dict = {}
    for q in study.queries:
        n, k, n_off, half = buckets.graph_shape(q.problem.graph)
        rounded = buckets.round_shape(n, k, "quarter")
        for g, point in enumerate(study.points):
            static = {a: point[i] for a, i in zip(study.static_axes, static_idx)}
            config = q.config.replace(**static)
            key = (rounded, q.problem.graph.rays.shape[1], _config_key(config))
            grp = groups.setdefault(key, {"shapes": [], "caps": [], "queries": [], "trials": [], "config": config,
                                          "static": static, "real": 0})
            if q.index not in grp["queries"]:
                grp["queries"].append(q.index)
                grp["shapes"].append((n, k, n_off, half))
                grp["caps"].append(config.max_steps)
            base = (q.index * n_pts + g) * n_seeds
            grp["trials"].extend(range(base, base + n_seeds))
            grp["real"] += n_seeds * n * k
    out = []
    for i, grp in enumerate(groups.values()):
        shape = buckets.bucket_shape(grp["shapes"], "quarter")
        config = grp["config"].replace(max_steps=max(grp["caps"]))
        trials = np.asarray(sorted(grp["trials"]), dtype=np.int64)
        per = colony_bytes(shape, config, study.queries[grp["queries"][0]].problem.graph.rays.shape[1])
        stack = sum(_graph_bytes(study.queries[q].problem.graph) for q in grp["queries"]) * shape[0] * shape[1] // max(
            sum(study.queries[q].problem.n_nodes * study.queries[q].problem.n_slots for q in grp["queries"]), 1)
        size = chunk if chunk is not None else max(1, int((memory_gb * 2 ** 30 - stack) // per))
        size = int(min(size, len(trials)))
        size = -(-len(trials) // -(-len(trials) // size))  # equal chunks: a last chunk is never mostly padding
        padding = len(trials) * shape[0] * shape[1] / grp["real"] - 1.0
        out.append(Bucket(i, tuple(shape), config, {a: _json(v) for a, v in grp["static"].items()},
                          tuple(grp["queries"]), trials, size, padding))
    return out


def _json(v):
    return v.item() if isinstance(v, np.generic) else v


def _chunks(layout: list[Bucket]):
    """[(global chunk id, bucket, trial ids)] in bucket order."""
    out, cid = [], 0
    for b in layout:
        for lo in range(0, len(b.trials), b.chunk):
            out.append((cid, b, b.trials[lo: lo + b.chunk]))
            cid += 1
    return out
