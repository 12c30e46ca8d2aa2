"""Pure pursuit rollouts: MATLAB's path-following loop as one ``jax.lax.scan``.

Each step (MATLAB's example ``while distanceToGoal > goalRadius``, ``docs/thesis.md``
section 2): call :func:`fuzzy_acs_jax.controller.controller` on the pose, apply the wheel limits
(``kinematics.clamp_twist``), integrate ``dt`` (exact arc or Euler, docs/thesis.md 1.8), check the
distance to the last waypoint; once within the goal radius everything freezes. ``rollout`` is one
robot (``jax.vmap`` batches it); ``rollout_batch`` runs the same code with the robots on the minor
axis (faster on CPU, tested equal). Metrics follow MATLAB ``pathmetrics`` / OMPL. Layout and
profiling notes: ``docs/design/following.md``.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .. import maps
from . import kinematics
from .controller import as_float, controller, geometry, hypot, initial_state
from .kinematics import DiffDrive
from .types import PursuitConfig, PursuitParams

__all__ = ["Metrics", "Trajectory", "DriveResult", "rollout", "rollout_batch", "drive", "smoothness"]


Array = jax.Array


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Per-step record of a rollout (T = config.horizon). Step t maps pose[t-1] -> pose[t].

    After the goal is reached the pose is frozen and commands / wheel speeds are 0. For
    ``rollout_batch`` (and ``vmap(rollout)``) every field gains a leading robot axis N.

    Attributes:
        poses: f32[T, 3] pose after step t (x [m], y [m], theta [rad], theta unwrapped).
        commands: f32[T, 2] applied (v [m/s], omega [rad/s]) in step t, after the wheel limits.
        wheel_speeds: f32[T, 2] applied (left, right) wheel angular speeds [rad/s].
        lookahead: f32[T, 2] lookahead point used in step t [m] (held when frozen).
        cross_track: f32[T] distance from the pose the controller acted on in step t (the pose
            before the step) to the path polyline [m]; 0 for frozen steps.
        done: bool[T] within the goal radius after step t.
    """

    poses: Array  # f32[T, 3]
    commands: Array  # f32[T, 2]
    wheel_speeds: Array  # f32[T, 2]
    lookahead: Array  # f32[T, 2]
    cross_track: Array  # f32[T]
    done: Array  # bool[T]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Metrics:
    """Scalar results of one rollout (a leading robot axis N for batched rollouts).

    Attributes:
        reached: bool[] within the goal radius by the end of the horizon.
        steps: int32[] steps driven (controller calls): the MATLAB loop's iteration count.
        time_to_goal_s: f32[] steps * dt if reached, else NaN [s].
        executed_length_m: f32[] arc length driven, sum of |v| dt over driven steps [m].
        cross_track_max_m: f32[] max distance to the path over the poses acted on [m].
        cross_track_mean_m: f32[] mean of the same (0 when no step was driven) [m].
        min_clearance_m: f32[] min over the start pose and every driven pose of the footprint
            disk's clearance (``maps.clearance_m``) [m]; NaN without a map.
        collided: bool[] min_clearance_m < 0 (False without a map).
        smoothness: f32[] OMPL / MATLAB pathmetrics smoothness of the driven states (start
            included), see ``smoothness`` [1/m^2].
        final_distance_to_goal_m: f32[] [m].
    """

    reached: Array  # bool[]
    steps: Array  # int32[]
    time_to_goal_s: Array  # f32[]
    executed_length_m: Array  # f32[]
    cross_track_max_m: Array  # f32[]
    cross_track_mean_m: Array  # f32[]
    min_clearance_m: Array  # f32[]
    collided: Array  # bool[]
    smoothness: Array  # f32[]
    final_distance_to_goal_m: Array  # f32[]


def smoothness(points: Array) -> Array:
    """OMPL / MATLAB pathmetrics smoothness of states f32[S, 2, *B] (docs/thesis.md section 2).

    sum over consecutive displacement pairs (a, b) of (2 * angle(a, b) / (|a| + |b|))^2. The turn
    angle is atan2(a x b, a . b), whose magnitude equals OMPL's pi - acos((a^2 + b^2 - c^2)/2ab)
    and which has finite gradients; pairs with a zero-length displacement (frozen, rotating in
    place) are skipped, as OMPL's acos guard skips them. Returns f32[*B].
    """
    d = points[1:] - points[:-1]  # [S-1, 2, *B]
    a, b = d[:-1], d[1:]
    la = hypot(a[:, 0], a[:, 1])
    lb = hypot(b[:, 0], b[:, 1])
    ok = (la > 0) & (lb > 0)
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    angle = jnp.arctan2(jnp.where(ok, cross, 0.0), jnp.where(ok, dot, 1.0))
    k = 2.0 * angle / jnp.where(ok, la + lb, 1.0)
    return jnp.sum(jnp.where(ok, k * k, 0.0), axis=0)


def _clearance_fn(robot, distance_px, resolution_m, dtype):
    """pose -> footprint clearance [m], or None without a map."""
    if distance_px is None:
        return None
    if resolution_m is None:
        raise ValueError("resolution_m is required with distance_px")
    field = jnp.asarray(distance_px, dtype)
    res = jnp.asarray(resolution_m, dtype)
    return lambda p: maps.clearance_m(p, field, res, robot.footprint_radius_m)


def _metrics(ys, start, final_pose, final_done, goal, dt, clearance) -> Metrics:
    """The scalar metrics from the per-step scan outputs (time first, batch last)."""
    steps = jnp.sum(ys["active"].astype(jnp.int32), axis=0)
    xte = ys["xte"]
    dtype = start.dtype
    if clearance is not None:
        min_clear = jnp.minimum(clearance(start), jnp.min(ys["clear"], axis=0))
        collided = min_clear < 0
    else:
        min_clear = jnp.full(start.shape[1:], jnp.nan, dtype)
        collided = jnp.zeros(start.shape[1:], bool)
    points = jnp.concatenate([start[None, :2], ys["pose"][:, :2]], axis=0)
    return Metrics(
        reached=final_done,
        steps=steps,
        time_to_goal_s=jnp.where(final_done, steps * dt, jnp.nan).astype(dtype),
        executed_length_m=jnp.sum(jnp.abs(ys["cmd"][:, 0]), axis=0) * dt,
        cross_track_max_m=jnp.max(xte, axis=0),
        cross_track_mean_m=jnp.sum(xte, axis=0) / jnp.maximum(steps, 1),
        min_clearance_m=min_clear,
        collided=collided,
        smoothness=smoothness(points),
        final_distance_to_goal_m=hypot(final_pose[0] - goal[0], final_pose[1] - goal[1]),
    )


def _rollout_core(wx, wy, n_valid, start, params, robot, config, distance_px, resolution_m):
    """The scan in the feature-first / batch-last layout (wx f32[M, *B], start f32[3, *B]).

    Returns trajectory arrays with time first (poses f32[T, 3, *B], ...) and Metrics f32[*B].
    """
    geo = geometry(wx, wy, n_valid)
    dt = config.dt
    clearance = _clearance_fn(robot, distance_px, resolution_m, wx.dtype)

    def within_goal(p):
        return hypot(p[0] - geo.goal[0], p[1] - geo.goal[1]) <= params.goal_radius_m

    def body(carry, _):
        pose, state, done = carry
        active = ~done
        v, omega, la, new_state, xte = controller(pose, state, geo, params, config)
        v, omega = kinematics.clamp_twist(v, omega, robot, config.wheel_clamp)
        wl, wr = kinematics.wheel_speeds_from_twist(v, omega, robot)
        moved = kinematics.step(pose, v, omega, dt, config.integrator)
        pose_out = jnp.where(active, moved, pose)
        new_state = jax.tree.map(lambda n, o: jnp.where(active, n, o), new_state, state)
        done_out = done | within_goal(pose_out)
        out = dict(pose=pose_out, cmd=jnp.where(active, jnp.stack([v, omega]), 0.0),
                   wheels=jnp.where(active, jnp.stack([wl, wr]), 0.0), la=la,
                   xte=jnp.where(active, xte, 0.0), done=done_out, active=active)
        if clearance is not None:
            out["clear"] = jnp.where(active, clearance(pose_out), jnp.inf)
        return (pose_out, new_state, done_out), out

    carry0 = (start, initial_state(wx, wy), within_goal(start))
    (final_pose, _, final_done), ys = jax.lax.scan(body, carry0, None, length=config.horizon)
    metrics = _metrics(ys, start, final_pose, final_done, geo.goal, dt, clearance)
    traj = (ys["pose"], ys["cmd"], ys["wheels"], ys["la"], ys["xte"], ys["done"])
    return traj, metrics


class DriveResult(NamedTuple):
    """What :func:`drive` returns per robot (batch axes *B, as its inputs).

    Attributes:
        reached: bool[*B] within the goal radius before stopping.
        collided: bool[*B] the footprint's clearance went below 0 (the robot stopped there).
        steps: i32[*B] steps driven (controller calls) until it stopped.
        min_clearance_m: f32[*B] min footprint clearance over the start and the driven poses [m].
        loop_steps: i32[] iterations of the shared loop (the slowest robot's steps).
    """

    reached: Array
    collided: Array
    steps: Array
    min_clearance_m: Array
    loop_steps: Array


def drive(wx, wy, n_valid, start, params: PursuitParams, robot: DiffDrive, config: PursuitConfig,
          distance_px, resolution_m, active=None) -> DriveResult:
    """The rollout's metrics only, in a ``lax.while_loop`` that ends when every robot has stopped.

    The same step as :func:`rollout` (controller, wheel limits, integration, goal check), in the
    feature-first / batch-last layout of :func:`rollout_batch` (wx f32[M, *B], start f32[3, *B],
    params / robot leaves f32[] or f32[*B]). A robot stops at its goal, at its first collision
    (a collided run has no further use to a planner that rejects it) or after ``config.horizon``
    steps; the loop ends when all have stopped, so a batch costs its slowest robot's steps, not
    the horizon. Robots with ``active`` False (bool[*B]) never move and report nothing reached.
    Up to a robot's stop, ``reached``, ``steps`` and ``min_clearance_m`` equal
    :func:`rollout_batch`'s metrics (tested); a collided robot's clearance is its minimum up to
    the collision, negative as the scan's.
    """
    geo = geometry(wx, wy, n_valid)
    clearance = _clearance_fn(robot, distance_px, resolution_m, wx.dtype)
    batch = wx.shape[1:]
    active = jnp.ones(batch, bool) if active is None else jnp.broadcast_to(active, batch)

    def within_goal(p):
        return hypot(p[0] - geo.goal[0], p[1] - geo.goal[1]) <= params.goal_radius_m

    clear0 = clearance(start)
    reached0 = active & within_goal(start)
    stopped0 = ~active | reached0 | (clear0 < 0)

    def body(c):
        t, pose, state, reached, stopped, steps, min_clear = c
        moving = ~stopped
        v, omega, _, new_state, _ = controller(pose, state, geo, params, config)
        v, omega = kinematics.clamp_twist(v, omega, robot, config.wheel_clamp)
        pose = jnp.where(moving, kinematics.step(pose, v, omega, config.dt, config.integrator), pose)
        state = jax.tree.map(lambda n, o: jnp.where(moving, n, o), new_state, state)
        min_clear = jnp.where(moving, jnp.minimum(min_clear, clearance(pose)), min_clear)
        reached = reached | (moving & within_goal(pose))
        return (t + 1, pose, state, reached, stopped | reached | (min_clear < 0), steps + moving, min_clear)

    carry = (jnp.int32(0), start, initial_state(wx, wy), reached0, stopped0, jnp.zeros(batch, jnp.int32), clear0)
    t, _, _, reached, _, steps, min_clear = jax.lax.while_loop(
        lambda c: (c[0] < config.horizon) & ~jnp.all(c[4]), body, carry)
    return DriveResult(reached=reached, collided=active & (min_clear < 0), steps=steps,
                       min_clearance_m=min_clear, loop_steps=t)


def _check_shape(shape, expected, name):
    if tuple(shape) != tuple(expected):
        raise ValueError(f"{name} must have shape {tuple(expected)}, got {tuple(shape)}")


@functools.partial(jax.jit, static_argnames=("config",))
def rollout(
    waypoints_m: Array,
    n_valid: Array,
    start_pose: Array,
    params: PursuitParams,
    robot: DiffDrive,
    config: PursuitConfig,
    distance_px: Array | None = None,
    resolution_m: Array | None = None,
) -> tuple[Trajectory, Metrics]:
    """Follows a padded path with pure pursuit for ``config.horizon`` steps, one robot.

    ``jax.vmap`` over any argument but ``config`` (start poses, params, robots, paths, maps);
    ``jax.grad`` through the float metrics. Inputs are validated by
    ``following.validate_path`` / ``pipeline.follow``, not here (traced values cannot raise).

    Args:
        waypoints_m: f32[M, 2] padded path [m], M = config.max_waypoints (``pursuit.pad_path``).
        n_valid: int32[] number of valid rows (>= 2).
        start_pose: f32[3] (x [m], y [m], theta [rad]).
        params: controller numbers (pytree leaves).
        robot: the robot (pytree leaves).
        config: static configuration.
        distance_px: optional f32[H, W] distance field of the map (``maps.distance_field_px``).
        resolution_m: f32[] metres per pixel; required with ``distance_px``.

    Returns:
        (Trajectory, Metrics) with the shapes documented on those classes.
    """
    wp = as_float(waypoints_m)
    _check_shape(wp.shape, (config.max_waypoints, 2), "waypoints_m")
    start = jnp.asarray(start_pose, wp.dtype)
    _check_shape(start.shape, (3,), "start_pose")
    traj, metrics = _rollout_core(wp[:, 0], wp[:, 1], n_valid, start, params, robot, config,
                                  distance_px, resolution_m)
    return Trajectory(*traj), metrics


@functools.partial(jax.jit, static_argnames=("config",))
def rollout_batch(
    waypoints_m: Array,
    n_valid: Array,
    start_poses: Array,
    params: PursuitParams,
    robot: DiffDrive,
    config: PursuitConfig,
    distance_px: Array | None = None,
    resolution_m: Array | None = None,
) -> tuple[Trajectory, Metrics]:
    """N rollouts at once, equal to ``jax.vmap(rollout)`` but laid out for CPU speed.

    The same code as ``rollout`` with the robots on the trailing (minor) axis of every array,
    which XLA:CPU vectorises across robots. One map is shared by all robots. On a GPU
    ``jax.vmap(rollout)`` is as good.

    Args:
        waypoints_m: f32[N, M, 2] padded paths [m].
        n_valid: int32[N] valid rows per path (>= 2).
        start_poses: f32[N, 3].
        params: leaves f32[] (shared) or f32[N] (one per robot).
        robot: leaves f32[] or f32[N].
        config: static configuration.
        distance_px: optional f32[H, W] shared distance field.
        resolution_m: f32[] metres per pixel; required with ``distance_px``.

    Returns:
        (Trajectory, Metrics) with a leading robot axis N on every field, as ``vmap(rollout)``.
    """
    wp = as_float(waypoints_m)
    n = wp.shape[0]
    _check_shape(wp.shape, (n, config.max_waypoints, 2), "waypoints_m")
    start = jnp.asarray(start_poses, wp.dtype)
    _check_shape(start.shape, (n, 3), "start_poses")
    n_valid = jnp.broadcast_to(jnp.asarray(n_valid, jnp.int32), (n,))
    params = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, wp.dtype), (n,)), params)
    robot = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, wp.dtype), (n,)), robot)
    traj, metrics = _rollout_core(wp[:, :, 0].T, wp[:, :, 1].T, n_valid, start.T, params, robot,
                                  config, distance_px, resolution_m)
    poses, cmd, wheels, la, xte, done = traj
    traj = Trajectory(
        poses=jnp.transpose(poses, (2, 0, 1)),
        commands=jnp.transpose(cmd, (2, 0, 1)),
        wheel_speeds=jnp.transpose(wheels, (2, 0, 1)),
        lookahead=jnp.transpose(la, (2, 0, 1)),
        cross_track=xte.T,
        done=done.T,
    )
    return traj, metrics
