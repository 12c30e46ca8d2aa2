"""The true world of a scene at time t, in JAX: where the discs are, which blocks are active, and
how far the robot's footprint is from each (traceable; ``jax.vmap`` over scenes and robots).

Positions are map pixels (x = column, y = row; pixel centres at integers), times seconds,
clearances metres. A disc's trajectory is piecewise linear in time along its waypoints: with
``loop`` it goes back and forth (period twice its duration), else it stops at the last waypoint.
"""
from __future__ import annotations

import jax.numpy as jnp

from .scene import SceneArrays

__all__ = ["disc_positions", "blocks_active", "moving_separation_m", "block_clearance_m", "in_blocks", "in_each_block"]


def disc_positions(arr: SceneArrays, t) -> jnp.ndarray:
    """f32[N, 2] (x, y) px of every disc at time ``t`` [s] (padding discs sit at their waypoint)."""
    total = arr.disc_total
    tau = t + arr.disc_offset
    period = jnp.maximum(2.0 * total, 1e-9)
    tau = jnp.where(arr.disc_loop, total - jnp.abs(total - jnp.mod(tau, period)), jnp.clip(tau, 0.0, total))
    tau = jnp.where(total > 0, tau, 0.0)
    k_max = arr.disc_wp.shape[1] - 2
    k = jnp.clip(jnp.sum(arr.disc_cum <= tau[:, None], axis=1) - 1, 0, k_max)
    c0 = jnp.take_along_axis(arr.disc_cum, k[:, None], axis=1)[:, 0]
    c1 = jnp.take_along_axis(arr.disc_cum, k[:, None] + 1, axis=1)[:, 0]
    f = jnp.clip((tau - c0) / jnp.maximum(c1 - c0, 1e-9), 0.0, 1.0)
    p0 = jnp.take_along_axis(arr.disc_wp, k[:, None, None], axis=1)[:, 0]
    p1 = jnp.take_along_axis(arr.disc_wp, k[:, None, None] + 1, axis=1)[:, 0]
    return p0 + f[:, None] * (p1 - p0)


def blocks_active(arr: SceneArrays, t) -> jnp.ndarray:
    """bool[M]: the blocks active at time ``t`` (from_s <= t < to_s)."""
    return (arr.block_from <= t) & (t < arr.block_to)


def moving_separation_m(arr: SceneArrays, t, position_px, robot_radius_m, resolution_m) -> jnp.ndarray:
    """f32[]: the smallest gap between the robot's disc footprint at ``position_px`` f32[2] and any
    disc at time ``t`` [m] (negative: they overlap; +inf without discs)."""
    c = disc_positions(arr, t)
    gap = (jnp.hypot(*(c - position_px).T) - arr.disc_r_px) * resolution_m - robot_radius_m
    return jnp.min(jnp.where(arr.disc_r_px > 0, gap, jnp.inf))


def _box_distance(box, p):
    """Distance [px] from point p f32[2] to each box f32[M, 4] (0 inside)."""
    dx = jnp.maximum(jnp.maximum(box[:, 0] - p[0], p[0] - box[:, 2]), 0.0)
    dy = jnp.maximum(jnp.maximum(box[:, 1] - p[1], p[1] - box[:, 3]), 0.0)
    return jnp.hypot(dx, dy)


def _block_distance(arr: SceneArrays, p):
    """Distance [px] from p to each block's blocked area: a rectangle's pixel squares, or a disc
    block's disc grown by half a pixel (its pixel centres lie within r)."""
    disc = arr.block_disc
    d_disc = jnp.maximum(jnp.hypot(disc[:, 0] - p[0], disc[:, 1] - p[1]) - disc[:, 2] - 0.5, 0.0)
    return jnp.where(disc[:, 2] >= 0, d_disc, _box_distance(arr.block_box, p))


def block_clearance_m(arr: SceneArrays, t, position_px, robot_radius_m, resolution_m) -> jnp.ndarray:
    """f32[]: the footprint's clearance from the blocks active at ``t`` [m] (+inf when none is)."""
    d = _block_distance(arr, position_px) * resolution_m - robot_radius_m
    return jnp.min(jnp.where(blocks_active(arr, t), d, jnp.inf))


def in_each_block(arr: SceneArrays, t, points_px) -> jnp.ndarray:
    """bool[*P, M]: whether each point f32[*P, 2] lies in each block's area (a rectangle's pixel
    squares, a disc block's centres within r + 1/2) and, unless ``t`` is None, the block is active."""
    p = points_px[..., None, :]  # [*P, 1, 2]
    box = arr.block_box
    in_box = (p[..., 0] >= box[:, 0]) & (p[..., 0] <= box[:, 2]) & (p[..., 1] >= box[:, 1]) & (p[..., 1] <= box[:, 3])
    disc = arr.block_disc
    in_disc = jnp.hypot(p[..., 0] - disc[:, 0], p[..., 1] - disc[:, 1]) <= disc[:, 2] + 0.5
    inside = jnp.where(disc[:, 2] >= 0, in_disc, in_box)
    return inside if t is None else inside & blocks_active(arr, t)


def in_blocks(arr: SceneArrays, t, points_px) -> jnp.ndarray:
    """bool[*P]: whether each point f32[*P, 2] lies in a block active at ``t`` (for the sensor)."""
    return jnp.any(in_each_block(arr, t, points_px), axis=-1)
