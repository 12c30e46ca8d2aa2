"""The tuning objective on rollout metrics and its smooth surrogate."""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from ... import maps as maps_lib
from ...util import check_choice, check_type
from ..controller import hypot
from ..kinematics import DiffDrive
from ..rollouts import Metrics, Trajectory, rollout, rollout_batch
from ..types import PursuitConfig, PursuitParams
from .boxes import _check_inputs
from .types import LAYOUTS, Array, ObjectiveWeights, Temperatures

__all__ = ["evaluate", "objective", "surrogate"]


# --------------------------------------------------------------------------------------------
# The objective and its surrogate
# --------------------------------------------------------------------------------------------


def objective(metrics: Metrics, params: PursuitParams, config: PursuitConfig,
              weights: ObjectiveWeights = ObjectiveWeights()) -> Array:
    """The true (non-smooth) objective of rollouts [s], elementwise over any batch shape.

    time = steps * dt, + (not reached) final distance to goal / v_m_s (so a robot stopped by the
    horizon pays the horizon's time plus the rest at its speed); + w_clear max(0, margin - c) +
    w_collision max(0, -c) with c the min clearance (0 without a map: NaN clearance); +
    w_xte x max cross-track error.

    Args:
        metrics: rollout Metrics (leaves f32[*B]).
        params: the controller of those rollouts (``v_m_s`` f32[] or f32[*B]).
        config: the rollouts' config (``dt``).
        weights: :class:`ObjectiveWeights`.

    Returns:
        f32[*B] [s].
    """
    dt = config.dt
    rest = jnp.where(metrics.reached, 0.0, metrics.final_distance_to_goal_m / params.v_m_s)
    time_s = metrics.steps.astype(metrics.final_distance_to_goal_m.dtype) * dt + rest
    c = metrics.min_clearance_m
    clear = (weights.w_clear_s_per_m * jnp.maximum(0.0, weights.margin_m - c)
             + weights.w_collision_s_per_m * jnp.maximum(0.0, -c))
    clear = jnp.where(jnp.isnan(c), 0.0, clear)
    return time_s + clear + weights.w_xte_s_per_m * metrics.cross_track_max_m


def _soft_extreme(x, mask, tau, sign):
    """sign * tau logsumexp(sign * x / tau) over the entries where mask holds (axis 0)."""
    z = jnp.where(mask, sign * x / tau, jnp.finfo(x.dtype).min / 4)
    return sign * tau * jax.nn.logsumexp(z, axis=0)


def surrogate(traj: Trajectory, start_pose: Array, goal_m: Array, params: PursuitParams,
              config: PursuitConfig, distance_px: Array | None, resolution_m: Array | None,
              robot: DiffDrive, weights: ObjectiveWeights = ObjectiveWeights(),
              temps: Temperatures = Temperatures()) -> Array:
    """The smooth surrogate of :func:`objective` for one rollout (``jax.vmap`` it for a batch).

    Poses p_0 = start, p_s = ``traj.poses[s - 1]``, distances d_s to the goal, r the goal radius:

    * time: dt sum_{s<T} sigmoid((d~_s - r) / tau_goal) + sigmoid((d_T - r) / tau_goal) d_T / v.
      The rollout freezes the robot at its first pose within r; d~ continues the last step's
      approach through the frozen steps (d~ = d_f - j (d_{f-1} - d_f) j steps after the freeze),
      so that the sum does not jump by half a step whenever the freeze moves by one step (at the
      freeze the pose is just inside r and a frozen sigmoid would count ~1/2 per remaining step).
      As tau_goal -> 0 each term -> [d_s > r]: the step count of the rollout (plus the not-reached
      term of the objective).
    * clearance: c = soft-min over the start and the poses after driven steps of
      ``maps.clearance_m``; w_clear tau softplus((margin - c) / tau) + w_collision tau
      softplus(-c / tau), tau = tau_clearance; 0 without a map.
    * cross-track: w_xte x soft-max over the driven steps of ``traj.cross_track`` (and 0).

    Args:
        traj: one rollout's Trajectory (poses f32[T, 3], done bool[T], cross_track f32[T]).
        start_pose: f32[3] the start (x [m], y [m], theta [rad]).
        goal_m: f32[2] the last valid waypoint [m].
        params: its controller (scalar leaves); config: its config.
        distance_px: f32[H, W] the map's ``maps.distance_field_px`` or None; resolution_m: f32[].
        robot: its robot (the footprint radius).
        weights, temps: :class:`ObjectiveWeights`, :class:`Temperatures`.

    Returns:
        f32[] [s].
    """
    poses = traj.poses
    dtype = poses.dtype
    start = jnp.asarray(start_pose, dtype)
    p = jnp.concatenate([start[None], poses], axis=0)  # [T + 1, 3]
    d = hypot(p[:, 0] - goal_m[0], p[:, 1] - goal_m[1])
    r = params.goal_radius_m
    frozen = jnp.concatenate([d[:1] <= r, traj.done])  # pose s is at the goal: the robot stopped there
    j = jnp.cumsum(frozen.astype(dtype)) - 1.0
    entered = frozen[1:] & ~frozen[:-1]
    approach = jnp.maximum(jnp.sum(jnp.where(entered, d[:-1] - d[1:], 0.0)), 0.0)
    d_virtual = jnp.where(frozen, d - j * approach, d)
    tg = temps.goal_m
    time_s = (config.dt * jnp.sum(jax.nn.sigmoid((d_virtual[:-1] - r) / tg))
              + jax.nn.sigmoid((d[-1] - r) / tg) * d[-1] / params.v_m_s)
    driven = ~frozen[:-1]  # step t (pose t -> t + 1) was driven
    xte = _soft_extreme(jnp.concatenate([jnp.zeros((1,), dtype), traj.cross_track]),
                        jnp.concatenate([jnp.ones((1,), bool), driven]), temps.cross_track_m, 1.0)
    total = time_s + weights.w_xte_s_per_m * xte
    if distance_px is not None:
        c = maps_lib.clearance_m(p[:, :2].T, jnp.asarray(distance_px, dtype), jnp.asarray(resolution_m, dtype),
                                 robot.footprint_radius_m)
        counted = jnp.concatenate([jnp.ones((1,), bool), driven])  # the start, each pose after a driven step
        tc = temps.clearance_m
        c_min = _soft_extreme(c, counted, tc, -1.0)
        total = total + (weights.w_clear_s_per_m * tc * jax.nn.softplus((weights.margin_m - c_min) / tc)
                         + weights.w_collision_s_per_m * tc * jax.nn.softplus(-c_min / tc))
    return total


def _goals(paths, n_valid):
    """The last valid waypoint of each path, f32[N, 2]."""
    idx = jnp.clip(n_valid - 1, 0, paths.shape[1] - 1)
    return jnp.take_along_axis(paths, idx[:, None, None], axis=1)[:, 0]


def _evaluate(params, paths, n_valid, starts, distance_px, resolution_m, robot, weights, temps, config, layout,
              smooth=True):
    """(surrogate f32[N] or None, true objective f32[N], Metrics[N]) of N rollouts, params leaves [N]."""
    n = paths.shape[0]
    bc = functools.partial(jax.tree.map, lambda x: jnp.broadcast_to(jnp.asarray(x, paths.dtype), (n,)))
    params, robot = bc(params), bc(robot)
    if layout == "batch":
        traj, met = rollout_batch(paths, n_valid, starts, params, robot, config, distance_px, resolution_m)
    else:
        traj, met = jax.vmap(lambda w, k, s, p, rb: rollout(w, k, s, p, rb, config, distance_px, resolution_m))(
            paths, n_valid, starts, params, robot)
    true = objective(met, params, config, weights)
    if not smooth:
        return None, true, met
    surr = jax.vmap(lambda t, s, g, p, rb: surrogate(t, s, g, p, config, distance_px, resolution_m, rb, weights,
                                                     temps))(traj, starts, _goals(paths, n_valid), params, robot)
    return surr, true, met


@functools.partial(jax.jit, static_argnames=("config", "layout"))
def _evaluate_program(params, paths, n_valid, starts, dist, res, robot, weights, temps, *, config, layout):
    return _evaluate(params, paths, n_valid, starts, dist, res, robot, weights, temps, config, layout)


def _leaves_as(tree, dtype, shape=()):
    """Every leaf as a strongly typed ``dtype`` array broadcast to ``shape`` (one jit cache entry)."""
    return jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, dtype), shape), tree)


def evaluate(params: PursuitParams, paths_m, n_valid, starts, distance_px, resolution_m,
             robot: DiffDrive = DiffDrive(), config: PursuitConfig = PursuitConfig(horizon=1000, regulated=True),
             weights: ObjectiveWeights = ObjectiveWeights(), temps: Temperatures = Temperatures(),
             layout: str = "batch") -> tuple[Array, Array, Metrics]:
    """Surrogate and true objective of N rollouts, one jitted call (inputs checked as :func:`tune`'s).

    Args:
        params: leaves f32[] (shared) or f32[N].
        paths_m, ..., layout: as :func:`tune`. Every call with the same shapes and config runs the
            same compiled program (leaves are canonicalised to the paths' dtype first).

    Returns:
        (surrogate f32[N] [s], objective f32[N] [s], Metrics with leaves [N]).
    """
    check_choice("evaluate", "layout", layout, LAYOUTS)
    paths, k, s, f, res = _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config)
    n, dt = paths.shape[0], paths.dtype
    check_type(params, PursuitParams, "params must be a PursuitParams")
    return _evaluate_program(_leaves_as(params, dt, (n,)), paths, k, s, f, res, _leaves_as(robot, dt, (n,)),
                             _leaves_as(weights, dt), _leaves_as(temps, dt), config=config, layout=layout)
