"""Lattice geometry of the planning problem: the move stencil, the collision rule and the rays.

Host-side NumPy (and one jitted ray caster) used by :func:`problem.build_problem`. Thesis,
NOTES.md section 1.3: a candidate must be joined to the current point by a straight line that
crosses no obstacle; section 1.5: the polar histogram needs the obstacle distance per direction.

**Collision rule.** A move p -> q (integer pixels) is feasible iff every pixel whose *closed*
unit square the segment touches is inside the map and free in the inflated map (touching a
corner or an edge counts). The rule depends on q - p only, so the touched pixels are computed
once per offset (:func:`segment_cells`, exact integers) and tested for many sources with one
gather. Why this rule and what it guarantees: ``docs/DESIGN.md ("The planning problem")``.
"""
from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["stencil_offsets", "segment_cells", "segment_feasible"]


def stencil_offsets(spacing: int, radius: float, include_zero: bool = False) -> np.ndarray:
    """Lattice offsets (di, dj) with 0 < spacing * |(di, dj)| <= radius, sorted by length then angle.

    Args:
      include_zero: also the offset (0, 0) (first).
    Returns:
      int32 [n_off, 2].
    """
    r = int(math.floor(radius / spacing))
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="xy")
    di, dj = di.ravel(), dj.ravel()
    d2 = (di * di + dj * dj) * spacing * spacing
    keep = ((d2 > 0) | include_zero) & (d2 <= radius * radius + 1e-9)
    di, dj, d2 = di[keep], dj[keep], d2[keep]
    order = np.lexsort((np.arctan2(dj, di), d2))
    return np.stack([di[order], dj[order]], axis=1).astype(np.int32)


def segment_cells(dx: int, dy: int) -> np.ndarray:
    """Pixels whose closed unit square the segment (0, 0) -> (dx, dy) touches (exact integers).

    For each pixel column cx the segment's x-range inside ``[cx - 1/2, cx + 1/2]`` gives a y-range
    ``[ylo, yhi]``, and the touched rows are ``ceil(ylo - 1/2) .. floor(yhi + 1/2)``; all values are
    rationals with denominator 2|dx|, evaluated with integer floor division, so corners and edges
    count as touched exactly.

    Returns:
      int32 [n_cells, 2] of (cx, cy) offsets, both end pixels included.
    """
    dx, dy = int(dx), int(dy)
    if dx == 0:
        ys = np.arange(min(0, dy), max(0, dy) + 1)
        return np.stack([np.zeros_like(ys), ys], axis=1).astype(np.int32)
    sx = 1 if dx > 0 else -1
    adx = abs(dx)
    den = 2 * adx
    out = []
    for cx in range(adx + 1):
        x1 = max(0, 2 * cx - 1)          # half-units
        x2 = min(2 * adx, 2 * cx + 1)
        n1, n2 = dy * x1, dy * x2         # y = n / den
        nlo, nhi = min(n1, n2), max(n1, n2)
        cy_min = -((-(2 * nlo - den)) // (2 * den))   # ceil((2 nlo - den) / (2 den))
        cy_max = (2 * nhi + den) // (2 * den)          # floor((2 nhi + den) / (2 den))
        for cy in range(cy_min, cy_max + 1):
            out.append((sx * cx, cy))
    return np.asarray(out, dtype=np.int32)


def segment_feasible(inflated: np.ndarray, p, q) -> bool:
    """The collision rule for one segment p -> q (integer pixel coordinates); a reference helper.

    Args:
      inflated: bool [H, W], True = blocked.
      p, q: (x, y) pixels.
    """
    (px, py), (qx, qy) = p, q
    cells = segment_cells(qx - px, qy - py) + np.array([px, py])
    h, w = inflated.shape
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < w) & (cells[:, 1] >= 0) & (cells[:, 1] < h)
    if not inside.all():
        return False
    return bool(~inflated[cells[:, 1], cells[:, 0]].any())


def _padded_free(inflated: np.ndarray, pad: int) -> np.ndarray:
    """bool [H + 2 pad, W + 2 pad]: free pixels, with a blocked border (nothing leaves the map)."""
    h, w = inflated.shape
    free = np.zeros((h + 2 * pad, w + 2 * pad), dtype=bool)
    free[pad : pad + h, pad : pad + w] = ~inflated
    return free


def _feasible_offsets(free_pad: np.ndarray, pad: int, src: np.ndarray, deltas: np.ndarray) -> np.ndarray:
    """bool [n_src, n_delta]: for each source pixel and pixel offset, the collision rule.

    Args:
      free_pad: :func:`_padded_free` of the inflated map; src: int [n_src, 2] (x, y) pixels;
      deltas: int [n_delta, 2] pixel offsets with |delta| <= pad - 1, so the gather stays on the
        padded grid.
    """
    out = np.zeros((len(src), len(deltas)), dtype=bool)
    sx = src[:, 0] + pad
    sy = src[:, 1] + pad
    for k, (dx, dy) in enumerate(deltas):
        cells = segment_cells(dx, dy)
        ok = free_pad[sy[:, None] + cells[None, :, 1], sx[:, None] + cells[None, :, 0]].all(axis=1)
        out[:, k] = ok
    return out


def _feasible_pairs(free_pad: np.ndarray, pad: int, src: np.ndarray, deltas: np.ndarray) -> np.ndarray:
    """bool [n]: the collision rule for the segments src[i] -> src[i] + deltas[i], one gather.

    Args:
      free_pad, pad: as in :func:`_feasible_offsets`; src, deltas: int [n, 2] pixels, paired.
    """
    if len(src) == 0:
        return np.zeros(0, dtype=bool)
    cells = [segment_cells(dx, dy) for dx, dy in deltas]
    counts = np.array([len(c) for c in cells])
    owner = np.repeat(np.arange(len(src)), counts)
    pts = np.concatenate(cells) + src[owner] + pad  # [sum(counts), 2] (x, y) on the padded grid
    free = free_pad[pts[:, 1], pts[:, 0]]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return np.logical_and.reduceat(free, starts)  # every segment has >= 1 cell (its source pixel)


@functools.partial(jax.jit, static_argnames=("n_rays", "ray_range", "step"))
def _cast_rays(blocked_pad, pad, src, n_rays: int, ray_range: float, step: float = 0.5):
    """f32[n, n_rays]: distance from each source pixel to the first blocked pixel along each ray.

    Rays start at the pixel centre and are sampled every ``step`` px (nearest pixel); the result is
    capped at ``ray_range``. Direction k has angle 2 pi k / n_rays in image coordinates
    (x right, y down), the same convention as the move sectors.

    Args:
      blocked_pad: bool [H + 2 pad, W + 2 pad], blocked (the border too); src: [n, 2] (x, y) pixels.
    """
    n_samples = int(math.ceil(ray_range / step))
    t = (jnp.arange(1, n_samples + 1, dtype=jnp.float32) * step)  # [S]
    ang = 2 * jnp.pi * jnp.arange(n_rays, dtype=jnp.float32) / n_rays
    dirs = jnp.stack([jnp.cos(ang), jnp.sin(ang)], axis=-1)  # [n_rays, 2]

    def one(p):
        pts = p[None, None, :] + t[None, :, None] * dirs[:, None, :]  # [n_rays, S, 2]
        ix = jnp.round(pts[..., 0]).astype(jnp.int32) + pad
        iy = jnp.round(pts[..., 1]).astype(jnp.int32) + pad
        hit = blocked_pad[iy, ix]  # [n_rays, S]
        first = jnp.argmax(hit, axis=1)
        any_hit = hit.any(axis=1)
        return jnp.where(any_hit, t[first], ray_range)

    return jax.lax.map(one, src.astype(jnp.float32), batch_size=64)
