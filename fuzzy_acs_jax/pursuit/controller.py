"""The pure pursuit controller: parameters, state and one control law call, in JAX.

MATLAB's ``controllerPurePursuit`` (``robotics.algs.internal.PurePursuitBase``) transcribed:
forward-only projection onto the path, the lookahead point one lookahead further along it,
omega = 2 sin(alpha) / L_d clipped to +-max_omega (``mode="matlab"``), or the textbook
omega = v 2 sin(alpha) / L_d (``mode="geometric"``), with optional Regulated-Pure-Pursuit terms.
Thesis Sec. 2.11 / Appendix B, ``docs/thesis.md`` sections 1.8 and 2. The rollout
that calls it every step is :mod:`fuzzy_acs_jax.pursuit.rollouts`; design notes: ``docs/design/following.md``.

Arrays are laid out feature axes first, batch axes ``*B`` last (``B = ()`` for one robot).
Units: metres, seconds, radians; float32 unless given float64 under ``jax.enable_x64``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from .types import Array, Geometry, PursuitConfig, PursuitParams, PursuitState

__all__ = ["BEHIND_EPS", "init_state", "pursuit_command", "wrap_to_pi"]


#: MATLAB's "goal behind the robot" window: | |alpha| - pi | < sqrt(eps) with eps of a double.
BEHIND_EPS = math.sqrt(np.finfo(np.float64).eps)  # ~1.49e-8 rad


# --------------------------------------------------------------------------------------------
# Small geometry helpers
# --------------------------------------------------------------------------------------------


def safe_sqrt(sq: Array) -> Array:
    """sqrt with gradient 0 (not inf / NaN) at 0."""
    pos = sq > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def hypot(dx: Array, dy: Array) -> Array:
    """sqrt(dx^2 + dy^2) with gradient 0 (not NaN) at the origin."""
    return safe_sqrt(dx * dx + dy * dy)


def wrap_to_pi(angle: Array) -> Array:
    """MATLAB's ``robotics.internal.wrapToPi``: maps f32[...] [rad] to (-pi, pi], keeping +pi."""
    shifted = angle + jnp.pi
    wrapped = jnp.mod(shifted, 2 * jnp.pi)
    wrapped = jnp.where((wrapped == 0) & (shifted > 0), 2 * jnp.pi, wrapped)
    return wrapped - jnp.pi


def inv_len2(vx: Array, vy: Array) -> Array:
    """1 / (vx^2 + vy^2), 0 for a zero vector."""
    len2 = vx * vx + vy * vy
    return jnp.where(len2 > 0, 1.0 / jnp.where(len2 > 0, len2, 1.0), 0.0)


def segment_sq_dist(rx, ry, vx, vy, inv, d_start):
    """MATLAB ``closestPointOnLine``'s (squared) distance, one formula for every comparison.

    With r = pt2 - ref and v = pt2 - pt1, MATLAB's alpha is t = clip((v . r) / |v|^2, 0, 1) and
    the closest point pt2 - t v, so the distance is |r - t v|^2. Both ends are exact: at t = 0 it
    is rx^2 + ry^2 (r - 0 v = r exactly), and at t = 1 it is ``d_start`` = |pt1 - ref|^2, computed
    by the caller as (pt1 - ref)^2 the same way. Two segments whose closest point is the same
    waypoint therefore give bit-identical distances and MATLAB's strict ``<`` keeps the earlier
    one (a zero-length segment, inv = 0, is its one point).

    Args:
        rx, ry: pt2 - ref [m]. vx, vy: pt2 - pt1 [m]. inv: ``inv_len2(vx, vy)``.
        d_start: |pt1 - ref|^2 [m^2], as (pt1x - refx)^2 + (pt1y - refy)^2.

    Returns:
        (t, squared distance [m^2]); the closest point is pt1 where t >= 1, else pt2 - t v.
    """
    t = jnp.clip((vx * rx + vy * ry) * inv, 0.0, 1.0)
    dx, dy = rx - t * vx, ry - t * vy
    return t, jnp.where(t >= 1.0, d_start, dx * dx + dy * dy)


def index(n: int, nb: int) -> Array:
    """arange(n) shaped [n, 1, ..., 1] to broadcast against [n, *B] with len(B) = nb."""
    return jnp.arange(n, dtype=jnp.int32).reshape((n,) + (1,) * nb)


def pick(x: Array, sel: Array, axis: int = 0) -> Array:
    """x[..., i, ...] along ``axis`` for the one-hot mask ``sel`` (= index == i).

    x f32[n, *B] with sel bool[n, *B] -> f32[*B]; or a table f32[r, n, *B] with axis=1 ->
    f32[r, *B]. A masked max instead of a gather (XLA:CPU fuses it into a native reduction).
    ``sel`` must have exactly one True along the axis.
    """
    if axis == 1:
        sel = sel[None]
    return jnp.max(jnp.where(sel, x, -jnp.inf), axis=axis)


def take(x: Array, i: Array, axis: int = 0) -> Array:
    """x[..., i, ...] along ``axis`` for a per-robot index i int32[*B] (in range by construction).

    x f32[n, *B] -> f32[*B], or a table f32[r, n, *B] with axis=1 -> f32[r, *B].
    """
    kw = dict(mode="promise_in_bounds", wrap_negative_indices=False)
    if axis == 0:
        return jnp.take_along_axis(x, i[None], axis=0, **kw)[0]
    idx = jnp.broadcast_to(i[None, None], (x.shape[0], 1) + i.shape)
    return jnp.take_along_axis(x, idx, axis=1, **kw)[:, 0]


def first_true(mask: Array) -> Array:
    """Index of the first True along axis 0 of bool[n, *B] (n where none), int32[*B]."""
    n = mask.shape[0]
    return jnp.min(jnp.where(mask, index(n, mask.ndim - 1), n), axis=0)


def as_float(x) -> Array:
    """As a float array: float32, or float64 when given float64 with jax x64 enabled."""
    x = jnp.asarray(x)
    return x.astype(jnp.promote_types(x.dtype, jnp.float32)) if x.dtype != jnp.float64 else x


def geometry(wx: Array, wy: Array, n_valid: Array) -> Geometry:
    """The per-path tables of a padded path wx, wy f32[M, *B] with n_valid int32[*B] rows."""
    m = wx.shape[0]
    nb = wx.ndim - 1
    n_valid = jnp.asarray(n_valid, jnp.int32)
    valid_seg = index(m - 1, nb) < n_valid - 1
    seg_len = jnp.where(valid_seg, hypot(wx[1:] - wx[:-1], wy[1:] - wy[:-1]), 0.0)
    cum = jnp.concatenate([jnp.zeros_like(wx[:1]), jnp.cumsum(seg_len, axis=0)], axis=0)
    sel_last = index(m, nb) == jnp.clip(n_valid - 1, 0, m - 1)
    wp_table = jnp.stack([wx, wy, cum])
    last = pick(wp_table, sel_last, axis=1)
    vx, vy = wx[1:] - wx[:-1], wy[1:] - wy[:-1]
    return Geometry(
        wp_table=wp_table,
        seg_table=jnp.stack([wx[:-1], wy[:-1], wx[1:], wy[1:], seg_len, cum[1:]]),
        cum_start=cum[:-1],
        valid_seg=valid_seg,
        n_valid=n_valid,
        goal=last[:2],
        cum_goal=last[2],
        first_wp=jnp.stack([wx[0], wy[0]]),
        seg_v=jnp.stack([vx, vy]),
        seg_inv_len2=inv_len2(vx, vy),
    )


def initial_state(wx: Array, wy: Array) -> PursuitState:
    """The state before the first call, in the feature-first layout (wx f32[M, *B])."""
    return PursuitState(
        proj_point=jnp.stack([wx[0], wy[0]]),
        proj_index=jnp.zeros(wx.shape[1:], jnp.int32),
        first=jnp.ones(wx.shape[1:], bool),
        v_prev=jnp.zeros(wx.shape[1:], wx.dtype),
    )


def init_state(waypoints: Array) -> PursuitState:
    """The controller state before its first call (MATLAB: ProjectionLineIndex = 0).

    Args:
        waypoints: f32[M, 2] padded path [m].

    Returns:
        PursuitState with the projection on waypoint 0, segment 0, ``first=True``.
    """
    wp = as_float(waypoints)
    return initial_state(wp[:, 0], wp[:, 1])


# --------------------------------------------------------------------------------------------
# The control law, in four steps
# --------------------------------------------------------------------------------------------


class _Projection(NamedTuple):
    k: Array  # int32[*B] new projection segment
    x: Array  # f32[*B] projection point [m]
    y: Array
    cross_track: Array  # f32[*B] distance to the path polyline [m]


def _project(px, py, state: PursuitState, geo: Geometry, lookahead) -> _Projection:
    """MATLAB ``computeProjectionPoint``: the projection only moves forward.

    Re-project onto the rest of the current segment (old projection point -> its end), then
    search the following segments while the arc length to their start is at most one lookahead
    (every segment on the first call); a later segment wins only if strictly closer, the
    earliest among equals. Every distance goes through ``segment_sq_dist``.
    """
    m = geo.wp_table.shape[1]
    j = index(m - 1, px.ndim)  # segment j joins waypoints j and j + 1
    k = state.proj_index
    rsx, rsy = geo.seg_table[0] - px, geo.seg_table[1] - py  # segment start - position
    rx, ry = geo.seg_table[2] - px, geo.seg_table[3] - py  # segment end - position
    _, d_j = segment_sq_dist(rx, ry, geo.seg_v[0], geo.seg_v[1], geo.seg_inv_len2, rsx * rsx + rsy * rsy)
    # re-projection onto the rest of segment k, from the old projection point o to its end e
    ex, ey, cum_k1 = take(geo.wp_table, k + 1, axis=1)
    ox, oy = state.proj_point[0], state.proj_point[1]
    vx0, vy0 = ex - ox, ey - oy
    rx0, ry0 = ex - px, ey - py
    rox, roy = ox - px, oy - py
    t0, d0 = segment_sq_dist(rx0, ry0, vx0, vy0, inv_len2(vx0, vy0), rox * rox + roy * roy)
    p0x = jnp.where(t0 >= 1.0, ox, ex - t0 * vx0)
    p0y = jnp.where(t0 >= 1.0, oy, ey - t0 * vy0)
    dist0 = hypot(p0x - ex, p0y - ey)
    # arc length from the re-projected point to the start of segment j; MATLAB's loop breaks at
    # the first one beyond the lookahead, and it only grows with j.
    before_j = dist0 + geo.cum_start - cum_k1
    searched = (j > k) & geo.valid_seg & (state.first | (before_j <= lookahead))
    d_search = jnp.where(searched, d_j, jnp.inf)
    d_best = jnp.min(d_search, axis=0)
    later = d_best < d0
    best_j = jnp.minimum(first_true(d_search == d_best), m - 2)
    bsx, bsy, bex, bey, _, _ = take(geo.seg_table, best_j, axis=1)
    bvx, bvy = bex - bsx, bey - bsy  # bit-equal to seg_v[:, best_j]: t_j[best_j] recomputed
    bt = jnp.clip((bvx * (bex - px) + bvy * (bey - py)) * inv_len2(bvx, bvy), 0.0, 1.0)
    bqx = jnp.where(bt >= 1.0, bsx, bex - bt * bvx)
    bqy = jnp.where(bt >= 1.0, bsy, bey - bt * bvy)
    new_k = jnp.where(later, best_j, k).astype(jnp.int32)
    cross_track = safe_sqrt(jnp.min(jnp.where(geo.valid_seg, d_j, jnp.inf), axis=0))
    return _Projection(new_k, jnp.where(later, bqx, p0x), jnp.where(later, bqy, p0y), cross_track)


def _lookahead_point(proj: _Projection, geo: Geometry, lookahead):
    """MATLAB ``getLookaheadPoint``: one lookahead of arc length past the projection.

    Returns:
        (x, y) f32[*B] [m] and the remaining path length from the projection f32[*B] [m].
    """
    m = geo.wp_table.shape[1]
    j = index(m - 1, proj.x.ndim)
    end_nx, end_ny, cum_nk1 = take(geo.wp_table, proj.k + 1, axis=1)
    dist_nk = hypot(proj.x - end_nx, proj.y - end_ny)
    # walk segments while `overshootDist < 0`, stop at the last: the first segment whose end is
    # at least one lookahead away, else the last.
    reach_j = dist_nk + geo.seg_table[5] - cum_nk1
    hit = (j >= proj.k) & geo.valid_seg & (reach_j >= lookahead)
    f_hit = first_true(hit)
    last_seg = jnp.maximum(geo.n_valid - 2, 0)
    la_j = jnp.where(f_hit < m - 1, f_hit, jnp.maximum(last_seg, proj.k))
    lsx, lsy, endx, endy, lseg, lcum = take(geo.seg_table, la_j, axis=1)
    overshoot = dist_nk + lcum - cum_nk1 - lookahead
    on_current = la_j == proj.k
    startx = jnp.where(on_current, proj.x, lsx)
    starty = jnp.where(on_current, proj.y, lsy)
    seg_len = jnp.where(on_current, dist_nk, lseg)
    frac = overshoot / jnp.where(seg_len > 0, seg_len, 1.0)
    use_interp = (seg_len > 0) & (frac > 0)
    frac = jnp.where(use_interp, frac, 0.0)
    lx = jnp.where(use_interp, frac * startx + (1.0 - frac) * endx, endx)
    ly = jnp.where(use_interp, frac * starty + (1.0 - frac) * endy, endy)
    one_wp = geo.n_valid < 2  # one waypoint: MATLAB drives straight at it
    lx = jnp.where(one_wp, geo.first_wp[0], lx)
    ly = jnp.where(one_wp, geo.first_wp[1], ly)
    return lx, ly, dist_nk + geo.cum_goal - cum_nk1


def _alpha(pose, lx, ly):
    """sin(alpha), cos(alpha) of alpha = angdiff(theta, atan2(lookahead - position)).

    From the cross and dot products of d = lookahead - position with the heading (no atan2:
    equal up to rounding, faster on CPU); at the point itself alpha = 0 (MATLAB: atan2(0, 0)).
    """
    px, py, theta = pose[0], pose[1], pose[2]
    dx, dy = lx - px, ly - py
    at_point = (dx == 0) & (dy == 0)
    dx = jnp.where(at_point, 1.0, dx)
    dy = jnp.where(at_point, 0.0, dy)
    inv_d = 1.0 / hypot(dx, dy)
    cos_t, sin_t = jnp.cos(theta), jnp.sin(theta)
    return (dy * cos_t - dx * sin_t) * inv_d, (dx * cos_t + dy * sin_t) * inv_d


def _regulated_speed(v, kappa, remaining, params: PursuitParams):
    """Regulated Pure Pursuit (Nav2) speed: curvature and approach slow-downs."""
    curv_factor = 1.0 / jnp.maximum(1.0, params.curvature_slowdown_radius_m * jnp.abs(kappa))
    d_app = params.approach_slowdown_dist_m
    app_on = d_app > 0
    app_factor = jnp.minimum(1.0, remaining / jnp.where(app_on, d_app, 1.0))
    v_app = jnp.where(app_on, jnp.minimum(v, jnp.maximum(v * app_factor, params.min_approach_speed_m_s)), v)
    return jnp.minimum(v * curv_factor, v_app)


def _omega(sin_a, cos_a, kappa, v, mode: str):
    """omega of the law (Snider 2009 eq. (2)) with MATLAB's goal-behind case, before the clip.

    "Behind" is MATLAB's | |alpha| - pi | < sqrt(eps(double)) (``BEHIND_EPS``, 1.49e-8 rad):
    cos(alpha) < 0 and |sin(alpha)| < BEHIND_EPS. In float32 sin(alpha) carries the rounding of
    the cross product (~1e-7 relative to |d|), so the branch is taken only by robots facing away
    to within that rounding (exactly, in practice), not within sqrt(eps(float32)) = 3.5e-4 rad.
    There omega = sign(alpha) * 1 rad/s (matlab) or sign(alpha) * v / (1 m) (geometric); exactly
    behind, sin(alpha) >= 0 turns left as MATLAB's wrapToPi (alpha = +pi) does.

    Returns:
        (omega f32[*B], turn = sign(alpha) f32[*B]).
    """
    behind = (cos_a < 0) & (jnp.abs(sin_a) < BEHIND_EPS)
    turn = jnp.where(sin_a < 0, -1.0, 1.0)
    if mode == "matlab":
        return jnp.where(behind, turn, kappa), turn
    return jnp.where(behind, turn * v, v * kappa), turn


def controller(pose: Array, state: PursuitState, geo: Geometry, params: PursuitParams,
               config: PursuitConfig) -> tuple[Array, Array, Array, PursuitState, Array]:
    """One controller call, pose f32[3, *B] (feature-first layout): projection, lookahead
    point, regulated speed, command, rotate-in-place, clip.

    Returns:
        (v f32[*B], omega f32[*B], lookahead point f32[2, *B], new state, cross-track f32[*B]).
    """
    if config.regulated:
        lookahead = params.lookahead_m + params.lookahead_gain_s * jnp.abs(state.v_prev)
    else:
        lookahead = params.lookahead_m
    lookahead = jnp.asarray(lookahead, pose.dtype)
    proj = _project(pose[0], pose[1], state, geo, lookahead)
    lx, ly, remaining = _lookahead_point(proj, geo, lookahead)
    sin_a, cos_a = _alpha(pose, lx, ly)
    kappa = 2.0 * sin_a / lookahead  # [1/m]
    v = jnp.broadcast_to(jnp.asarray(params.v_m_s, pose.dtype), pose.shape[1:])
    if config.regulated:
        v = _regulated_speed(v, kappa, remaining, params)
    omega, turn = _omega(sin_a, cos_a, kappa, v, config.mode)
    if config.regulated:  # rotate in place beyond the threshold
        rotate = jnp.arctan2(jnp.abs(sin_a), cos_a) > params.rotate_threshold_rad
        v = jnp.where(rotate, 0.0, v)
        omega = jnp.where(rotate, turn * params.max_omega, omega)
    omega = jnp.clip(omega, -params.max_omega, params.max_omega)
    new_state = PursuitState(proj_point=jnp.stack([proj.x, proj.y]), proj_index=proj.k,
                             first=jnp.zeros_like(state.first), v_prev=v)
    return v, omega, jnp.stack([lx, ly]), new_state, proj.cross_track


def pursuit_command(
    pose: Array,
    state: PursuitState,
    waypoints: Array,
    n_valid: Array,
    params: PursuitParams,
    config: PursuitConfig,
) -> tuple[Array, Array, Array, PursuitState]:
    """One call of the controller (MATLAB ``[v, omega] = controller(pose)``), one robot.

    Args:
        pose: f32[3] (x [m], y [m], theta [rad]).
        state: controller state (``init_state`` before the first call).
        waypoints: f32[M, 2] padded path [m].
        n_valid: int32[] number of valid rows of ``waypoints``.
        params: controller numbers.
        config: static configuration (mode, regulated).

    Returns:
        (v [m/s] f32[], omega [rad/s] f32[], lookahead point f32[2] [m], new state); the wheel
        limits are not applied here.
    """
    wp = as_float(waypoints)
    geo = geometry(wp[:, 0], wp[:, 1], n_valid)
    v, omega, la, new_state, _ = controller(jnp.asarray(pose, wp.dtype), state, geo, params, config)
    return v, omega, la, new_state
