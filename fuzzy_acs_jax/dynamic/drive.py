"""A robot following a fixed path through a scene, in JAX: today's plan-then-follow, the
no-replanning baseline of issue 21 (item 3).

The step is the rollout's (``pursuit``: the controller, the wheel limits, the integration, the
goal check); the world is the scene's at each step's time (``world``): the footprint's clearance
from the static map (its distance field) and from the active blocks, and its separation from the
moving discs. The robot stops at its goal, at its first collision or after ``config.horizon``
steps, in a ``lax.while_loop``; ``jax.vmap`` runs many scenes (equal padding) in one call.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .. import maps
from ..pursuit import DiffDrive, PursuitConfig, PursuitParams, kinematics
from ..pursuit.controller import controller, geometry, hypot, initial_state
from .scene import SceneArrays
from .world import block_clearance_m, moving_separation_m

__all__ = ["SceneDrive", "drive_scene", "COLLIDED_WITH"]

#: ``SceneDrive.collided_with`` codes -> names (a block that appeared counts as static).
COLLIDED_WITH = ("none", "static", "moving")


class SceneDrive(NamedTuple):
    """What :func:`drive_scene` returns (leaves f32[] / i32[] / bool[] per robot).

    Attributes:
      reached: within the goal radius before stopping, without a collision.
      collided: the footprint overlapped the static map, an active block or a disc.
      collided_with: i32 index into :data:`COLLIDED_WITH` (0 when none).
      steps: steps driven; time_to_goal_s: steps x dt when reached, else NaN.
      min_clearance_m: the footprint's smallest clearance from the static map and the active blocks.
      min_separation_m: its smallest gap to a moving disc (+inf without discs).
      distance_m: length driven.
    """

    reached: jax.Array
    collided: jax.Array
    collided_with: jax.Array
    steps: jax.Array
    time_to_goal_s: jax.Array
    min_clearance_m: jax.Array
    min_separation_m: jax.Array
    distance_m: jax.Array


def drive_scene(waypoints_m, n_valid, start, params: PursuitParams, robot: DiffDrive, config: PursuitConfig,
                distance_px, resolution_m, scene: SceneArrays) -> SceneDrive:
    """One robot along a padded path f32[M, 2] [m] (``n_valid`` rows) from ``start`` f32[3]
    (x m, y m, heading rad) through ``scene``; ``distance_px`` the static map's
    :func:`maps.distance_field_px`. Traceable; vmap over scenes, paths and params."""
    wx, wy = waypoints_m[:, 0], waypoints_m[:, 1]
    geo = geometry(wx, wy, n_valid)
    res = resolution_m
    radius = robot.footprint_radius_m
    dt = config.dt

    def world(pose, t):
        p_px = pose[:2] / res
        static = jnp.minimum(maps.clearance_m(pose[:2], distance_px, res, radius),
                             block_clearance_m(scene, t, p_px, radius, res))
        return static, moving_separation_m(scene, t, p_px, radius, res)

    def within_goal(p):
        return hypot(p[0] - geo.goal[0], p[1] - geo.goal[1]) <= params.goal_radius_m

    def body(c):
        k, pose, state, reached, stopped, clear, sep, hit, dist = c
        v, omega, _, new_state, _ = controller(pose, state, geo, params, config)
        v, omega = kinematics.clamp_twist(v, omega, robot, config.wheel_clamp)
        new_pose = kinematics.step(pose, v, omega, dt, config.integrator)
        s, m = world(new_pose, (k + 1) * dt)
        hit = jnp.where(s < 0, 1, jnp.where(m < 0, 2, 0)).astype(jnp.int32)
        dist = dist + hypot(new_pose[0] - pose[0], new_pose[1] - pose[1])
        reached = within_goal(new_pose) & (hit == 0)
        return (k + 1, new_pose, new_state, reached, reached | (hit > 0), jnp.minimum(clear, s),
                jnp.minimum(sep, m), hit, dist)

    s0, m0 = world(start, 0.0)
    hit0 = jnp.where(s0 < 0, 1, jnp.where(m0 < 0, 2, 0)).astype(jnp.int32)
    reached0 = within_goal(start) & (hit0 == 0)
    carry = (jnp.int32(0), start, initial_state(wx, wy), reached0, reached0 | (hit0 > 0), s0, m0, hit0,
             jnp.zeros((), start.dtype))
    k, _, _, reached, _, clear, sep, hit, dist = jax.lax.while_loop(
        lambda c: (c[0] < config.horizon) & ~c[4], body, carry)
    return SceneDrive(reached=reached, collided=hit > 0, collided_with=hit, steps=k,
                      time_to_goal_s=jnp.where(reached, k * dt, jnp.nan), min_clearance_m=clear,
                      min_separation_m=sep, distance_m=dist)
