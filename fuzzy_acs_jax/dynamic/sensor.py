"""A range sensor in JAX: beams cast on the true world of a scene at time t (the static map, the
active blocks and the moving discs); ``jax.vmap`` over robots and scenes.

The static map and the blocks are sampled along each beam every ``step_px`` (nearest pixel, the
map's outside counting as blocked; the polar histogram's ray caster, ``graph.rays``, samples the
same way); the discs are intersected exactly. A reading is the distance to the first hit, or the
range when nothing is hit; with noise, plus N(0, noise) and clipped to [0, range].
"""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from ..util import check_int, check_range
from .scene import Scene, SceneArrays, Sensor
from .world import disc_positions, in_blocks, in_each_block

__all__ = ["SensorConfig", "sensor_config", "scene_sensor", "sense", "sense_objects", "beam_endpoints"]


@dataclasses.dataclass(frozen=True)
class SensorConfig:
    """Static sensor settings (one compile per value): beam angles from the heading [rad], the
    range and the sampling step [px], the noise [px]."""

    angles: tuple[float, ...]
    range_px: float
    step_px: float = 0.5
    noise_px: float = 0.0

    def __post_init__(self):
        check_int("SensorConfig", "beams", len(self.angles), lo=1)
        check_range("SensorConfig", "range_px", self.range_px, 0.0, lo_open=True)
        check_range("SensorConfig", "step_px", self.step_px, 0.0, lo_open=True)
        check_range("SensorConfig", "noise_px", self.noise_px, 0.0)

    @property
    def n_samples(self) -> int:
        return int(math.ceil(self.range_px / self.step_px))


def sensor_config(sensor: Sensor, resolution_m: float, step_px: float = 0.5) -> SensorConfig:
    """The :class:`SensorConfig` of a scene's sensor on a map of this resolution."""
    return SensorConfig(angles=tuple(float(a) for a in sensor.angles_rad()), range_px=sensor.range_m / resolution_m,
                        step_px=step_px, noise_px=sensor.noise_m / resolution_m)


def _hits_static(occupied, pts):
    """bool[*P]: the nearest pixel of each point is blocked or off the map."""
    h, w = occupied.shape
    ix = jnp.round(pts[..., 0]).astype(jnp.int32)
    iy = jnp.round(pts[..., 1]).astype(jnp.int32)
    off = (ix < 0) | (iy < 0) | (ix >= w) | (iy >= h)
    return off | occupied[jnp.clip(iy, 0, h - 1), jnp.clip(ix, 0, w - 1)]


def _disc_range(origin, dirs, centres, radii, range_px):
    """f32[B]: the exact distance along each beam to the nearest disc (range_px if none)."""
    rel = centres[None, :, :] - origin[None, None, :]  # [1, N, 2]
    b = jnp.sum(rel * dirs[:, None, :], axis=-1)  # [B, N]
    c = jnp.sum(rel * rel, axis=-1) - radii[None, :] ** 2
    disc = b * b - c
    t = jnp.where(c <= 0, 0.0, b - jnp.sqrt(jnp.maximum(disc, 0.0)))
    hit = (radii[None, :] > 0) & (disc >= 0) & ((c <= 0) | (t >= 0))
    return jnp.min(jnp.where(hit, jnp.minimum(t, range_px), range_px), axis=1)


def sense(pose_px, occupied, arr: SceneArrays, t, config: SensorConfig, key=None):
    """One scan from ``pose_px`` f32[3] (x px, y px, heading rad) at time ``t`` [s].

    Args:
      occupied: bool [H, W] the static map (the truth, not the robot's belief).
      arr: the scene's :class:`SceneArrays`; config: :class:`SensorConfig` (static).
      key: a typed PRNG key for the noise (required when ``config.noise_px > 0``).

    Returns:
      (ranges f32[B] px, hit bool[B]: the beam ended on something before its range).
    """
    ang = pose_px[2] + jnp.asarray(config.angles, jnp.float32)
    dirs = jnp.stack([jnp.cos(ang), jnp.sin(ang)], axis=-1)  # [B, 2]
    ts = jnp.arange(1, config.n_samples + 1, dtype=jnp.float32) * config.step_px  # [S]
    pts = pose_px[None, None, :2] + ts[None, :, None] * dirs[:, None, :]  # [B, S, 2]
    hit = _hits_static(occupied, pts) | in_blocks(arr, t, pts)
    first = jnp.argmax(hit, axis=1)
    static = jnp.where(jnp.any(hit, axis=1), jnp.minimum(ts[first], config.range_px), config.range_px)
    moving = _disc_range(pose_px[:2], dirs, disc_positions(arr, t), arr.disc_r_px, config.range_px)
    ranges = jnp.minimum(static, moving)
    hit_any = ranges < config.range_px
    if config.noise_px > 0:
        if key is None:
            raise ValueError("sense: a noisy sensor (noise_px > 0) needs key=")
        ranges = jnp.clip(ranges + config.noise_px * jax.random.normal(key, ranges.shape), 0.0, config.range_px)
    return ranges, hit_any


def beam_endpoints(pose_px, ranges, config: SensorConfig):
    """f32[B, 2]: where each beam ended (px), for figures and the belief update."""
    ang = pose_px[2] + jnp.asarray(config.angles, jnp.float32)
    return pose_px[None, :2] + ranges[:, None] * jnp.stack([jnp.cos(ang), jnp.sin(ang)], axis=-1)


def scene_sensor(scene: Scene) -> SensorConfig:
    """The sensor config the robot perceives a scene with (its [sensor], else the default lidar)."""
    return sensor_config(scene.perception, scene.resolution_m)




def sense_objects(pose_px, occupied, arr: SceneArrays, t, config: SensorConfig):
    """What one scan tells the robot about the scene's objects (no noise), for its belief.

    Returns (discs_seen bool[N]: a beam's first hit is on the disc; blocks_seen bool[M]: a beam's
    first hit lies in the active block; blocks_clear bool[M]: a beam passed through the block's
    area before its first hit, so it is not there now). The simulation tells which object a beam
    hit (data association is given; a real robot would have to cluster its returns)."""
    ang = pose_px[2] + jnp.asarray(config.angles, jnp.float32)
    dirs = jnp.stack([jnp.cos(ang), jnp.sin(ang)], axis=-1)
    ts = jnp.arange(1, config.n_samples + 1, dtype=jnp.float32) * config.step_px
    pts = pose_px[None, None, :2] + ts[None, :, None] * dirs[:, None, :]  # [B, S, 2]
    in_b = in_each_block(arr, t, pts)  # [B, S, M] inside an active block
    hit = _hits_static(occupied, pts) | jnp.any(in_b, axis=-1)
    first = jnp.argmax(hit, axis=1)
    static = jnp.where(jnp.any(hit, axis=1), jnp.minimum(ts[first], config.range_px), config.range_px)  # [B]
    centres, radii = disc_positions(arr, t), arr.disc_r_px
    per_disc = jax.vmap(lambda c, r: _disc_range(pose_px[:2], dirs, c[None], r[None], config.range_px))(centres, radii)
    nearest = jnp.minimum(static, per_disc.min(axis=0))  # [B]
    discs_seen = jnp.any((per_disc <= nearest[None]) & (per_disc < config.range_px), axis=1) & (radii > 0)
    at_hit = jnp.take_along_axis(in_b, first[:, None, None], axis=1)[:, 0]  # [B, M]
    blocks_seen = jnp.any(at_hit & (static <= nearest)[:, None] & (static < config.range_px)[:, None], axis=0)
    before = ts[None, :] < nearest[:, None]  # [B, S]
    area = in_each_block(arr, None, pts)  # [B, S, M] inside the block's area, active or not
    blocks_clear = jnp.any(area & before[..., None], axis=(0, 1)) & ~blocks_seen
    return discs_seen, blocks_seen, blocks_clear
