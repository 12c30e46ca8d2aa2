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

__all__ = ["distance_field_envelope", "feasible_pairs_per_move"]


def distance_field_envelope(occupied: np.ndarray, chunk: int = 32) -> np.ndarray:
    """Exact Euclidean distance from each pixel centre to the nearest obstacle pixel centre.

    Two passes (Danielsson / Felzenszwalb-Huttenlocher separable form): the vertical distance
    to the nearest obstacle in each column, then ``D[y, x] = min_k g[y, k]^2 + (x - k)^2``
    evaluated exactly (a brute-force minimum over k in row chunks: O(H W^2), < 1 s at 512 x 512).

    Args:
      occupied: bool [H, W].
    Returns:
      float32 [H, W] in pixels; 0 on obstacles; ``inf`` everywhere when there is no obstacle.
    """
    occ = np.asarray(occupied, dtype=bool)
    h, w = occ.shape
    if not occ.any():
        return np.full((h, w), np.inf, dtype=np.float32)
    big = float(h + w) ** 2
    # Pass 1: distance along the column to the nearest obstacle (forward then backward scan).
    g = np.full((h, w), big, dtype=np.float64)
    last = np.full(w, -np.inf)
    for y in range(h):
        last = np.where(occ[y], y, last)
        g[y] = y - last
    last = np.full(w, np.inf)
    for y in range(h - 1, -1, -1):
        last = np.where(occ[y], y, last)
        g[y] = np.minimum(g[y], last - y)
    g2 = np.where(np.isfinite(g), g, big) ** 2  # [H, W]
    # Pass 2: exact lower envelope by brute force over k, chunked over rows.
    xs = np.arange(w, dtype=np.float64)
    dx2 = (xs[:, None] - xs[None, :]) ** 2  # [W(x), W(k)]
    out = np.empty((h, w), dtype=np.float64)
    for y0 in range(0, h, chunk):
        blk = g2[y0 : y0 + chunk]  # [c, W(k)]
        out[y0 : y0 + chunk] = np.min(blk[:, None, :] + dx2[None, :, :], axis=2)
    return np.sqrt(out).astype(np.float32)


def feasible_pairs_per_move(free_pad: np.ndarray, pad: int, src: np.ndarray, deltas: np.ndarray,
                    contact: str = "forbidden") -> np.ndarray:
    """bool [n]: the collision rule for the segments src[i] -> src[i] + deltas[i], one gather.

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
