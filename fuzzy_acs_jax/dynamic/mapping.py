"""The unknown static map (a scene with ``[sensor]``): what the robot has learnt of it from its
range sensor, as occupancy grids in JAX, and the moves and paths that belief blocks.

The belief is optimistic (a project choice, the usual one for navigation in unknown terrain, as
in Koenig and Likhachev's D* Lite, IEEE T-RO 21(3), 2005): a cell no beam has shown occupied is
taken as free. A beam whose first return is the static map (not a disc, not a block: those are
tracked as objects, ``loop``) marks its end cell occupied and stamps the planning radius around it
into ``inflated``; the cells a beam passes before its return are ``observed`` (the share of the
map sensed). With sensor noise the return lies at the noisy range along the beam. The map's
outside is known from the start (its band of the planning radius along the edge is blocked, as
``maps.inflate`` treats the outside).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..graph import MoveGraph
from .replan import segments_ahead
from .scene import SceneArrays
from .sensor import SensorConfig, _disc_range, _hits_static
from .world import disc_positions, in_blocks

__all__ = ["MapBelief", "empty_belief", "disc_offsets", "update_map", "grid_blocked_moves", "path_hits_grid",
           "segment_hits_grid"]


class MapBelief(NamedTuple):
    """What the robot knows of the static map: ``occupied`` bool[H, W] (cells a beam returned
    from), ``inflated`` bool[H, W] (those grown by the planning radius, and the edge band),
    ``observed`` bool[H, W] (cells a beam passed through or returned from). [0, 0] arrays when
    the static map is known."""

    occupied: jax.Array
    inflated: jax.Array
    observed: jax.Array


def empty_belief(edge_band) -> MapBelief:
    """Nothing sensed yet: ``edge_band`` bool[H, W] the pixels within the planning radius of the
    map's outside (``maps.inflate`` of an all-free map)."""
    edge = jnp.asarray(edge_band, bool)
    return MapBelief(jnp.zeros_like(edge), edge, jnp.zeros_like(edge))


def disc_offsets(radius_px: float) -> np.ndarray:
    """int32[K, 2] (dx, dy): the pixel offsets within ``radius_px`` of a pixel centre (the stamp a
    return leaves in the inflated belief; ``maps.inflate``'s disc)."""
    r = int(np.ceil(radius_px))
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    keep = dx * dx + dy * dy <= radius_px * radius_px
    return np.stack([dx[keep], dy[keep]], axis=1).astype(np.int32)


def update_map(b: MapBelief, pose_px, occupied, arr: SceneArrays, t, config: SensorConfig, offsets, key=None):
    """The belief after one scan from ``pose_px`` f32[3] at time ``t`` on the true world
    (``occupied`` bool[H, W] the static map, ``arr`` the scene at t); ``offsets`` int32[K, 2] the
    stamp (:func:`disc_offsets` of the planning radius); ``key`` for the sensor noise."""
    h, w = occupied.shape
    ang = pose_px[2] + jnp.asarray(config.angles, jnp.float32)
    dirs = jnp.stack([jnp.cos(ang), jnp.sin(ang)], axis=-1)  # [B, 2]
    ts = jnp.arange(1, config.n_samples + 1, dtype=jnp.float32) * config.step_px  # [S]
    pts = pose_px[None, None, :2] + ts[None, :, None] * dirs[:, None, :]  # [B, S, 2]

    def first(hit):
        return jnp.where(jnp.any(hit, axis=1), ts[jnp.argmax(hit, axis=1)], jnp.inf)

    r_static = first(_hits_static(occupied, pts))
    r_other = jnp.minimum(first(in_blocks(arr, t, pts)),
                          _disc_range(pose_px[:2], dirs, disc_positions(arr, t), arr.disc_r_px, config.range_px))
    returned = (r_static <= config.range_px) & (r_static < r_other)
    r = jnp.minimum(jnp.minimum(r_static, r_other), config.range_px)
    if config.noise_px > 0:
        r = jnp.clip(r + config.noise_px * jax.random.normal(key, r.shape), 0.0, config.range_px)
    end = pose_px[None, :2] + r[:, None] * dirs  # [B, 2]
    ex, ey = jnp.round(end[:, 0]).astype(jnp.int32), jnp.round(end[:, 1]).astype(jnp.int32)
    sx, sy = ex[:, None] + offsets[None, :, 0], ey[:, None] + offsets[None, :, 1]
    before = ts[None, :] <= r[:, None]  # [B, S] the samples up to the return (or the range)
    ox, oy = jnp.round(pts[..., 0]).astype(jnp.int32), jnp.round(pts[..., 1]).astype(jnp.int32)
    return MapBelief(_mark(b.occupied, ex, ey, returned), _mark(b.inflated, sx, sy, returned[:, None]),
                     _mark(b.observed, ox, oy, before))


def _mark(grid, ix, iy, keep):
    """``grid`` with the pixels (ix, iy) set where ``keep``; pixels off the map are dropped (not
    wrapped round, as a negative index would be)."""
    h, w = grid.shape
    inside = keep & (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    return grid.at[jnp.where(inside, iy, h), jnp.where(inside, ix, 0)].set(True, mode="drop")


def segment_hits_grid(grid, a, b, n: int, skip_at=None, skip_px=0.0, from_t=None):
    """bool[...]: whether any of ``n`` samples of each segment a-b (f32[..., 2] px, both ends
    included) lies on a True pixel of ``grid`` bool[H, W] (off the map: not a hit; the edge band
    of the inflated belief covers it); samples within ``skip_px`` of ``skip_at`` f32[2] (the
    robot, which may stand in the band it has just learnt) and, with ``from_t`` f32[...], those
    at or before that fraction of their segment do not count."""
    h, w = grid.shape
    ts = jnp.linspace(0.0, 1.0, n)
    p = a[..., None, :] + ts[:, None] * (b - a)[..., None, :]  # [..., n, 2]
    ix, iy = jnp.round(p[..., 0]).astype(jnp.int32), jnp.round(p[..., 1]).astype(jnp.int32)
    inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    if skip_at is not None:
        inside &= jnp.hypot(p[..., 0] - skip_at[0], p[..., 1] - skip_at[1]) > skip_px
    if from_t is not None:
        inside &= ts > from_t[..., None]
    return jnp.any(inside & grid[jnp.clip(iy, 0, h - 1), jnp.clip(ix, 0, w - 1)], axis=-1)


def grid_blocked_moves(graph: MoveGraph, inflated, n_samples: int):
    """bool[n, K]: the graph's moves that cross the inflated belief (sampled ``n_samples`` times)."""
    a = jnp.broadcast_to(graph.xy[:, None, :], graph.nbr.shape + (2,))
    return segment_hits_grid(inflated, a, graph.xy[jnp.maximum(graph.nbr, 0)], n_samples) & (graph.nbr >= 0)


def path_hits_grid(inflated, path, n_valid, pose_px, check_px, skip_px, n_samples: int = 48):
    """Whether the path ahead of the robot (``path`` f32[W, 2]: on the segment nearest to it, past
    its projection; the later segments within ``check_px`` of it) crosses the inflated belief,
    not counting within ``skip_px`` of the robot. What lies behind the robot is not checked: it
    may have planned from inside the band of a wall it had just learnt, and that stretch, checked
    again as it drives off it, would trigger a replan every step."""
    a, b = path[:-1], path[1:]
    near, here = segments_ahead(path, n_valid, pose_px, check_px)
    d = b[here] - a[here]
    t_here = jnp.clip(jnp.dot(pose_px[:2] - a[here], d) / jnp.maximum(jnp.dot(d, d), 1e-9), 0.0, 1.0)
    from_t = jnp.where(jnp.arange(a.shape[0]) == here, t_here, -1.0)
    return jnp.any(near & segment_hits_grid(inflated, a, b, n_samples, pose_px, skip_px, from_t))
