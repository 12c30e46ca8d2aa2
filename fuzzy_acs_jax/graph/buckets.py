"""Shape buckets: pad move graphs to a common shape and stack them, so one compiled colony runs
many problems (a study over queries of similar size is a few XLA programs, not one per query).

Padding is inert: padded nodes have no moves and are never reached, padded slots are infeasible
(``nbr = -1``), and the stencil tables grow around their centre, so a colony on a padded graph
returns the same paths, lengths and histories as on the original (tested bit for bit on CPU);
only ``ColonyResult.tau`` gains padded rows and columns (zeros).
"""
from __future__ import annotations

from typing import Sequence

import jax.numpy as jnp
import numpy as np

from .types import MoveGraph

__all__ = ["graph_shape", "round_shape", "bucket_shape", "pad_graph", "stack_graphs", "ROUNDINGS"]


def graph_shape(graph: MoveGraph) -> tuple[int, int, int, int]:
    """(n_nodes, K slots, stencil slots, stencil half-width R) of a graph."""
    return (graph.nbr.shape[0], graph.nbr.shape[1], graph.full_slot.shape[1] - 1,
            (graph.off_index.shape[0] - 1) // 2)


def _pow2(x: int) -> int:
    return 1 << max(int(x) - 1, 0).bit_length()


def _quarter(x: int) -> int:
    """The smallest m * 2**e >= x with m in {4, 5, 6, 7} (a quarter octave: at most 25 % padding)."""
    x = int(x)
    if x <= 8:
        return max(x, 1)
    e = (x - 1).bit_length() - 3
    return next(m << e for m in (4, 5, 6, 7, 8) if m << e >= x)


#: How a shape is rounded up into a bucket. ``pow2``: powers of two (few buckets, up to 2x
#: padding); ``quarter``: quarter octaves for nodes and multiples of 8 for slots (at most 25 %
#: padding in nodes; every step of every ant makes several passes over the K slots, so K padded
#: to a power of two could nearly double a colony's work). Studies use ``quarter``.
ROUNDINGS = ("pow2", "quarter")


def round_shape(n_nodes: int, n_slots: int, rounding: str = "pow2") -> tuple[int, int]:
    """(n_nodes, K) rounded up to their bucket."""
    if rounding == "pow2":
        return _pow2(n_nodes), _pow2(n_slots)
    if rounding == "quarter":
        return _quarter(n_nodes), -(-int(n_slots) // 8) * 8
    raise ValueError(f"rounding must be one of {ROUNDINGS}, got {rounding!r}")


def bucket_shape(shapes: Sequence[tuple[int, int, int, int]], rounding: str = "pow2") -> tuple[int, int, int, int]:
    """The smallest rounded (n_nodes, K) and the largest stencil that hold all ``shapes``."""
    shapes = np.asarray(shapes)
    n, k = round_shape(shapes[:, 0].max(), shapes[:, 1].max(), rounding)
    return (n, k, int(shapes[:, 2].max()), int(shapes[:, 3].max()))


def _pad(x, rows: int, cols: int | None, value):
    x = np.asarray(x)  # on the host: padding is data layout, not a program to compile
    widths = [(0, rows - x.shape[0])] + ([(0, cols - x.shape[1])] if cols is not None else [])
    widths += [(0, 0)] * (x.ndim - len(widths))
    return np.pad(x, widths, constant_values=value)


def _pad_host(graph: MoveGraph, shape) -> dict:
    """The padded fields as host arrays (see :func:`pad_graph`)."""
    have = graph_shape(graph)
    if any(h > s for h, s in zip(have, shape)):
        raise ValueError(f"graph of shape {have} does not fit the bucket {tuple(shape)} "
                         "(n_nodes, slots, stencil slots, stencil half-width)")
    n, k, n_off, half = shape
    g = graph
    # stencil slots: new ones go before the last column (the off-lattice goal slot)
    full = np.asarray(g.full_slot)
    full = np.concatenate([_pad(full[:, :-1], n, n_off, -1), _pad(full[:, -1:], n, None, -1)], axis=1)
    grow = half - have[3]
    off_index = np.pad(np.asarray(g.off_index), grow, constant_values=-1)  # centred: (0, 0) stays central
    return dict(
        xy=_pad(g.xy, n, None, 0.0), nbr=_pad(g.nbr, n, k, -1), step_len=_pad(g.step_len, n, k, 0.0),
        clearance=_pad(g.clearance, n, k, 0.0), seg_clear=_pad(g.seg_clear, n, k, 0.0), sector=_pad(g.sector, n, k, 0),
        rays=_pad(g.rays, n, None, 0.0), goal_dist=_pad(g.goal_dist, n, None, 0.0),
        goal_geo=_pad(g.goal_geo, n, None, 0.0), goal_cost=_pad(g.goal_cost, n, None, 0.0),
        goal_slot=_pad(g.goal_slot, n, None, -1), anchor=_pad(g.anchor, n, None, 0), full_slot=full,
        off_index=off_index, extra_col=_pad(g.extra_col, n, None, -1), start=np.asarray(g.start),
        goal=np.asarray(g.goal), radius=np.asarray(g.radius), robot_radius=np.asarray(g.robot_radius))


def pad_graph(graph: MoveGraph, shape: tuple[int, int, int, int]) -> MoveGraph:
    """The graph padded to ``shape`` = (n_nodes, K, stencil slots, stencil half-width).

    Raises:
      ValueError when the graph is larger than ``shape`` in any dimension.
    """
    return MoveGraph(**{k: jnp.asarray(v) for k, v in _pad_host(graph, shape).items()})


def stack_graphs(graphs: Sequence[MoveGraph], shape: tuple[int, int, int, int] | None = None) -> MoveGraph:
    """Pads every graph to one bucket (default :func:`bucket_shape` of them all) and stacks them:
    every field gains a leading query axis Q, ready for ``jax.vmap`` over problems (padding and
    stacking happen on the host, then one transfer per field)."""
    if not graphs:
        raise ValueError("stack_graphs needs at least one graph")
    shape = bucket_shape([graph_shape(g) for g in graphs]) if shape is None else shape
    rays = {g.rays.shape[1] for g in graphs}
    if len(rays) > 1:
        raise ValueError(f"graphs with different numbers of polar rays {sorted(rays)} cannot share a bucket")
    padded = [_pad_host(g, shape) for g in graphs]
    return MoveGraph(**{k: jnp.asarray(np.stack([p[k] for p in padded])) for k in padded[0]})
