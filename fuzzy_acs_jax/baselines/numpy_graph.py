"""The move graph's host kernels as first written, kept as oracles and benchmark baselines.

:func:`distance_field_envelope` is the O(H W^2) exact envelope that ``maps.distance_field``
(scipy's linear-time EDT) replaced; :func:`feasible_pairs_per_move` is the collision rule for
paired moves with each move's touched cells computed anew, which ``graph.geometry._feasible_pairs``
replaced by computing them once per distinct offset. Both give the same bits (tests/graph,
tests/maps; ``experiments/bench_build.py`` times them).
"""
from __future__ import annotations

import numpy as np

from ..graph.geometry import segment_cells, segment_contacts
from ..maps.fields import distance_field_envelope as _envelope

__all__ = ["distance_field_envelope", "feasible_pairs_per_move"]

# the envelope the EDT replaced for large maps: maps.distance_field still takes it for small ones
distance_field_envelope = _envelope


def feasible_pairs_per_move(free_pad: np.ndarray, pad: int, src: np.ndarray, deltas: np.ndarray,
                            contact: str = "forbidden") -> np.ndarray:
    """bool [n]: :func:`graph.geometry._feasible_pairs` as it was, the touched cells listed once
    per move (the oracle and baseline of experiments/bench_build.py).

    Args:
      free_pad, pad: as in :func:`_feasible_offsets`; src, deltas: int [n, 2] pixels, paired;
      contact: :data:`CONTACTS`.
    """
    if len(src) == 0:
        return np.zeros(0, dtype=bool)
    if contact == "forbidden":
        cells = [segment_cells(dx, dy) for dx, dy in deltas]
    else:
        contacts = [segment_contacts(dx, dy) for dx, dy in deltas]
        cells = [c for c, _ in contacts]
    counts = np.array([len(c) for c in cells])
    owner = np.repeat(np.arange(len(src)), counts)
    pts = np.concatenate(cells) + src[owner] + pad  # [sum(counts), 2] (x, y) on the padded grid
    free = free_pad[pts[:, 1], pts[:, 0]]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    ok = np.logical_and.reduceat(free, starts)  # every segment has >= 1 cell (its source pixel)
    if contact != "forbidden":
        n_pairs = np.array([len(p) for _, p in contacts])
        if n_pairs.sum():
            p_owner = np.repeat(np.arange(len(src)), n_pairs)
            side = np.concatenate([p for _, p in contacts]) + (src[p_owner] + pad)[:, None, :]  # [m, 2, 2]
            squeezed = ~free_pad[side[..., 1], side[..., 0]].any(axis=1)  # both corner-only pixels blocked
            ok &= np.bincount(p_owner[squeezed], minlength=len(src)) == 0
    return ok
