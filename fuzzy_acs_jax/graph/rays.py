"""The obstacle distance per direction from a node (thesis, docs/thesis.md section 1.5: the polar
histogram needs it): one jitted ray caster over many source pixels."""
from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np


def _cast_rays(blocked_pad, pad, src, n_rays: int, ray_range: float, step: float = 0.5):
    """f32[n, n_rays]: distance from each source pixel to the first blocked pixel along each ray.

    Rays start at the pixel centre and are sampled every ``step`` px (nearest pixel, ties to
    even); the result is capped at ``ray_range``. Direction k has angle 2 pi k / n_rays in image
    coordinates (x right, y down), the same convention as the move sectors. The sample offsets
    ``t dir`` are one float32 table made on the host, so a sample is one addition on the device:
    a node's rays are the same bits whatever program, batch or device casts them.

    Args:
      blocked_pad: bool [H + 2 pad, W + 2 pad], blocked (the border too); src: [n, 2] (x, y) pixels.
    """
    n_samples = int(math.ceil(ray_range / step))
    t = np.arange(1, n_samples + 1, dtype=np.float32) * np.float32(step)  # [S]
    ang = (2 * np.pi * np.arange(n_rays, dtype=np.float64) / n_rays)
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=-1).astype(np.float32)  # [n_rays, 2]
    offs = (t[None, :, None] * dirs[:, None, :]).astype(np.float32)  # [n_rays, S, 2]
    return _cast_rays_kernel(blocked_pad, pad, src, jax.device_put(offs), jax.device_put(t), float(ray_range))


@functools.partial(jax.jit, static_argnames=("ray_range",))
def _cast_rays_kernel(blocked_pad, pad, src, offs, t, ray_range: float):
    """:func:`_cast_rays` on the device: offs f32 [n_rays, S, 2], t f32 [S]."""

    def one(p):
        pts = p[None, None, :] + offs  # [n_rays, S, 2]
        ix = jnp.round(pts[..., 0]).astype(jnp.int32) + pad
        iy = jnp.round(pts[..., 1]).astype(jnp.int32) + pad
        hit = blocked_pad[iy, ix]  # [n_rays, S]
        first = jnp.argmax(hit, axis=1)
        any_hit = hit.any(axis=1)
        return jnp.where(any_hit, t[first], ray_range)

    return jax.lax.map(one, src.astype(jnp.float32), batch_size=64)
