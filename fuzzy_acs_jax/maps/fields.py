"""Distance fields, obstacle inflation and clearance on an occupancy map (host NumPy)."""
from __future__ import annotations

import math
import sys

import numpy as np

__all__ = ["distance_field", "distance_field_envelope", "inflate", "distance_field_px", "clearance_m"]


# ----------------------------------------------------------------------------------------------
# Distance field and inflation
# ----------------------------------------------------------------------------------------------
#: Below this many envelope steps (H x W^2) a field is computed by :func:`distance_field_envelope`
#: while scipy.ndimage is not imported yet: its import alone is 0.2-0.3 s of a CLI command, the
#: built-in map's envelope (4e7 steps) ~0.05 s. Above it, or once scipy.ndimage is loaded: the EDT.
ENVELOPE_MAX_WORK = 6e7


def distance_field(occupied: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance from each pixel centre to the nearest obstacle pixel centre.

    scipy's exact Euclidean distance transform (Maurer, Qi and Raghavan 2003), linear in the
    pixels: a 4000 x 4000 map in about a second; small maps in a process that has not imported
    scipy.ndimage take the exact envelope instead (:data:`ENVELOPE_MAX_WORK`). The squared
    distances are integers, so either gives the same float32 bits (tested against each other and
    against a brute-force minimum).

    Args:
      occupied: bool [H, W].
    Returns:
      float32 [H, W] in pixels; 0 on obstacles; ``inf`` everywhere when there is no obstacle.
    """
    occ = np.asarray(occupied, dtype=bool)
    if not occ.any():
        return np.full(occ.shape, np.inf, dtype=np.float32)
    h, w = occ.shape
    if "scipy.ndimage" not in sys.modules and h * w * w <= ENVELOPE_MAX_WORK:
        return distance_field_envelope(occ)
    from scipy.ndimage import distance_transform_edt  # 0.2-0.3 s to import: only when it pays

    return distance_transform_edt(~occ).astype(np.float32)


def distance_field_envelope(occupied: np.ndarray, chunk: int = 32) -> np.ndarray:
    """:func:`distance_field` by the exact lower envelope in NumPy, O(H W^2): for small maps.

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


def inflate(occupied: np.ndarray, robot_radius_px: float, dist: np.ndarray | None = None) -> np.ndarray:
    """Obstacles grown by a disk: a pixel is blocked when its centre lies within
    ``robot_radius_px`` of an obstacle pixel's centre (``distance <= r``); r = 0 is a point robot.

    Off the map counts as blocked (as the follower's clearance and the ``"allowed"`` contact rule
    count it): a pixel within r of the ring of pixels just outside the map is blocked too, so a
    robot with a radius keeps its body on the map (``min(x + 1, W - x, y + 1, H - y) <= r``; no
    pixel for r < 1).

    Args:
      occupied: bool [H, W].
      robot_radius_px: >= 0, pixels.
      dist: optional precomputed :func:`distance_field` of ``occupied``.
    Returns:
      bool [H, W]: the configuration-space obstacles of the robot's centre.
    """
    if not math.isfinite(robot_radius_px) or robot_radius_px < 0:
        raise ValueError(f"robot_radius must be a finite number >= 0 px, got {robot_radius_px}")
    occ = np.asarray(occupied, dtype=bool)
    if robot_radius_px == 0:
        return occ.copy()
    if dist is None:
        dist = distance_field(occ)
    h, w = occ.shape
    rows = np.minimum(np.arange(1, h + 1), np.arange(h, 0, -1)) <= robot_radius_px  # to the ring outside
    cols = np.minimum(np.arange(1, w + 1), np.arange(w, 0, -1)) <= robot_radius_px
    return occ | (dist <= robot_radius_px) | rows[:, None] | cols[None, :]


# ----------------------------------------------------------------------------------------------
# Clearance of a robot footprint (used by the pure pursuit rollout, fuzzy_acs_jax.pursuit.rollouts)
# ----------------------------------------------------------------------------------------------
def distance_field_px(occupancy: np.ndarray, dist: np.ndarray | None = None) -> np.ndarray:
    """:func:`distance_field` capped at H + W, for :func:`clearance_m`.

    The cap keeps the bilinear lookup from multiplying an infinity by a zero weight on a map with
    no obstacle.

    Args:
      occupancy: bool [H, W], True = blocked.
      dist: optional precomputed :func:`distance_field` of ``occupancy`` (``Problem.distance``).
    Returns:
      f32 [H, W] distance in pixels (0 on blocked pixels; H + W where nothing is blocked).
    """
    occ = np.asarray(occupancy, bool)
    if occ.ndim != 2:
        raise ValueError(f"occupancy must be a 2-D bool array, got shape {occ.shape}")
    h, w = occ.shape
    return np.minimum(distance_field(occ) if dist is None else dist, np.float32(h + w))


def clearance_m(position, distance_px, resolution_m, footprint_radius_m):
    """Clearance [m] of a disk footprint centred at ``position`` (JAX, traceable).

    clearance = resolution * min(D(p) - 1/2, distance to the map edge) - footprint radius, with D
    the bilinear interpolation of the distance field at p = position / resolution (pixels,
    x = column, y = row, pixel centres at integers). The half pixel turns the centre-to-centre
    distance into the distance to the blocked pixel's square (exact along the axes, at most
    0.21 px optimistic on diagonals). The map edge (half a pixel beyond the outer pixel centres)
    counts as an obstacle.

    Args:
      position: f32 [2, *B] (x, y) [m].
      distance_px: f32 [H, W] from :func:`distance_field_px`.
      resolution_m: f32 [] metres per pixel.
      footprint_radius_m: f32 [] or [*B] [m].
    Returns:
      f32 [*B]; negative means the footprint overlaps a blocked pixel or leaves the map.
    """
    import jax.numpy as jnp  # maps is host-side NumPy; only this helper runs under jit

    h, w = distance_px.shape
    p0 = position[0] / resolution_m
    p1 = position[1] / resolution_m
    x = jnp.clip(p0, 0.0, w - 1.0)
    y = jnp.clip(p1, 0.0, h - 1.0)
    x0 = jnp.clip(jnp.floor(x), 0, max(w - 2, 0)).astype(jnp.int32)
    y0 = jnp.clip(jnp.floor(y), 0, max(h - 2, 0)).astype(jnp.int32)
    x1 = jnp.minimum(x0 + 1, w - 1)
    y1 = jnp.minimum(y0 + 1, h - 1)
    fx = x - x0
    fy = y - y0
    top = (1 - fx) * distance_px[y0, x0] + fx * distance_px[y0, x1]
    bottom = (1 - fx) * distance_px[y1, x0] + fx * distance_px[y1, x1]
    d = (1 - fy) * top + fy * bottom - 0.5
    edge = jnp.minimum(jnp.minimum(p0 + 0.5, w - 0.5 - p0), jnp.minimum(p1 + 0.5, h - 0.5 - p1))
    return resolution_m * jnp.minimum(d, edge) - footprint_radius_m
