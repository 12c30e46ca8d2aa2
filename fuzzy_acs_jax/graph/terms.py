"""Per-move and per-node terms the colony reads: clearance, polar rays, goal distances."""
from __future__ import annotations

import math

import jax
import numpy as np

from .geometry import _padded_free, _pieces, _ragged_table, _ragged_take, _touched, _unique_offsets
from .rays import _cast_rays


def _segment_clearance(xy, nbr, valid, dist, robot_radius: float):
    """f64 [n, K]: per move, the smallest ``dist - robot_radius`` over the pixels its segment touches
    (:func:`geometry.segment_cells`, both ends included; 0 on padding): :func:`_pair_clearance`."""
    out = np.zeros(nbr.shape, np.float64)
    rows, cols = np.nonzero(valid)
    if rows.size:
        xy = np.asarray(xy, np.int64)
        out[rows, cols] = _pair_clearance(xy[rows], xy[nbr[rows, cols]] - xy[rows], dist)
    return np.where(valid, np.minimum(out - robot_radius, 1e6), 0.0)


def _pair_clearance(src, deltas, dist) -> np.ndarray:
    """f64 [m]: the smallest ``dist`` over the pixels each segment src[i] -> src[i] + deltas[i]
    (int [m, 2] (x, y)) touches (:func:`geometry.segment_cells`, both ends included; they lie in
    the box of the two end pixels, inside the map). Each distinct offset's cells are listed
    once, then gathered in pieces (:func:`geometry._pieces`)."""
    deltas = np.asarray(deltas, np.int64).reshape(-1, 2)
    if len(deltas) == 0:
        return np.zeros(0, np.float64)
    uniq, inv = _unique_offsets(deltas)
    w = dist.shape[1]
    flat_dist = np.ascontiguousarray(dist).ravel()
    cells = [_touched(int(dx), int(dy), "forbidden")[0] for dx, dy in uniq]
    table = _ragged_table([c[:, 1] * w + c[:, 0] for c in cells], ())
    base = src[:, 1] * w + src[:, 0]
    out = np.empty(len(src), np.float64)
    for a, b in _pieces(table[1][inv]):
        owner, pix = _ragged_take(table, inv[a:b])
        vals = flat_dist[base[a:b][owner] + pix]
        out[a:b] = np.minimum.reduceat(vals, np.searchsorted(owner, np.arange(b - a)))
    return out


def _move_terms(xy, nbr, valid, dist, robot_radius: float, n_rays: int):
    """Per compact slot: step length, polar sector at the source, and the target's clearance.

    Args:
      xy: int [n, 2]; nbr, valid: [n, K] from :func:`_compact`; dist: f32 [H, W] distance field.
    Returns:
      step_len f64 [n, K] (0 on padding), sector int64 [n, K], clearance f64 [n, K] (0 on padding).
    """
    vec = xy[np.maximum(nbr, 0)] - xy[:, None, :]  # [n, K, 2]
    step_len = np.where(valid, np.hypot(vec[..., 0], vec[..., 1]), 0.0)
    ang = np.arctan2(vec[..., 1], vec[..., 0])
    sector = np.mod(np.rint(ang / (2 * np.pi / n_rays)).astype(np.int64), n_rays)
    node_clear = dist[xy[:, 1], xy[:, 0]].astype(np.float64) - robot_radius
    node_clear = np.minimum(node_clear, 1e6)  # an obstacle-free map has infinite distance
    clearance = np.where(valid, node_clear[np.maximum(nbr, 0)], 0.0)
    return step_len, sector, clearance


def _goal_terms(xy, wave, goal_xy, nbr, goal_node: int):
    """Per node: straight-line and wavefront distance to the goal, and the compact goal slot.

    Args:
      xy: int [n, 2]; wave: f32 [H, W] the goal's wavefront (:func:`wavefront`); goal_xy: (x, y);
        nbr: [n, K].
    Returns:
      goal_dist f64 [n]; goal_geo f32 [n] (unreachable: 10 x the largest finite value + 1);
      goal_slot int32 [n] (-1 = none).
    """
    gx, gy = goal_xy
    goal_dist = np.hypot(xy[:, 0] - gx, xy[:, 1] - gy)
    geo = wave[xy[:, 1], xy[:, 0]]
    finite = np.isfinite(geo)
    geo = np.where(finite, geo, 10.0 * (geo[finite].max() if finite.any() else 1.0) + 1.0)
    goal_slot = np.full(len(xy), -1, dtype=np.int32)
    rows, cols = np.nonzero(nbr == goal_node)
    goal_slot[rows] = cols
    return goal_dist, geo, goal_slot


def _rays(occupied, xy, n_rays: int, ray_range: float) -> jax.Array:
    """f32 [n, n_rays]: obstacle distance per direction from every node, on the *uninflated* map.

    The nodes are padded to a multiple of 64 (the cast's batch): every node then goes through the
    same compiled batch, so a node's rays do not depend on how many nodes are cast with it (a
    remainder batch is another program, whose rounding at a sample's half-pixel tie can differ)."""
    rpad = int(math.ceil(ray_range)) + 2
    blocked_pad = ~_padded_free(occupied, rpad)
    xy = np.asarray(xy)
    n = len(xy)
    m = max(-(-n // 64) * 64, 64)
    src = np.concatenate([xy, np.zeros((m - n, 2), xy.dtype)]) if m > n else xy
    out = _cast_rays(_device(blocked_pad, bool), rpad, _device(src, np.int32), n_rays=n_rays, ray_range=float(ray_range))
    return out if m == n else out[:n]


def _device(a, dtype) -> jax.Array:
    """``a`` as a device array of ``dtype``, converted on the host (``jnp.asarray`` would compile a
    staging or conversion program for every new shape: ~10 ms each in every process)."""
    return jax.device_put(np.asarray(a, dtype))
