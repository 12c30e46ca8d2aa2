"""Plain NumPy transcriptions of MATLAB's pure pursuit, used as test oracles and bench baselines.

* ``MatlabPurePursuit``: a line-by-line transcription of ``robotics.algs.internal.PurePursuitBase``
  (``stepInternal``, ``computeProjectionPoint``, ``getLookaheadPoint``, ``saturate``) and of
  ``closestPointOnLine`` and ``robotics.internal.wrapToPi``, in MATLAB's 1-based indexing, one
  robot, one call per step (the shape of ``controllerPurePursuit``). docs/thesis.md section 2.
* ``simulate_loop``: MATLAB's example loop (``while distanceToGoal > goalRadius``) around it,
  with ``differentialDriveKinematics`` ("VehicleSpeedHeadingRate") and forward Euler by default
  (``robotCurrentPose + vel * sampleTime``), optionally the exact arc and wheel limits so that it
  is the same robot as ``fuzzy_acs_jax.pursuit.rollout``.
* ``simulate_vectorized``: the same controller and loop vectorised across N robots with NumPy
  (padded paths, masks), until every robot is done or the horizon is reached.

Everything is float64; units metres, seconds, radians.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["MatlabPurePursuit", "closest_point_on_line", "simulate_loop", "simulate_vectorized", "wrap_to_pi"]


def wrap_to_pi(theta: float) -> float:
    """``robotics.internal.wrapToPi``: wrapTo2Pi(theta + pi) - pi, keeping +pi."""
    shifted = theta + math.pi
    wrapped = np.mod(shifted, 2 * math.pi)
    if wrapped == 0 and shifted > 0:
        wrapped = 2 * math.pi
    return float(wrapped - math.pi)


def closest_point_on_line(pt1: np.ndarray, pt2: np.ndarray, ref: np.ndarray):
    """MATLAB ``closestPointOnLine(pt1, pt2, refPt)`` -> (closestPoint f64[2], distance)."""
    if np.array_equal(pt1, pt2):
        return pt1.copy(), float(np.linalg.norm(ref - pt1))
    v12 = pt2 - pt1
    vr2 = pt2 - ref
    alpha = float(v12 @ vr2) / float(v12 @ v12)
    if alpha > 1:
        closest = pt1.copy()
    elif alpha < 0:
        closest = pt2.copy()
    else:
        closest = alpha * pt1 + (1 - alpha) * pt2
    return closest, float(np.linalg.norm(ref - closest))


class MatlabPurePursuit:
    """``controllerPurePursuit`` in NumPy, one robot (MATLAB 1-based indices kept inside).

    Args:
        waypoints: [N, 2] [m]; NaN rows are dropped on every call, as in MATLAB.
        lookahead: LookaheadDistance [m].
        v: DesiredLinearVelocity [m/s].
        max_omega: MaxAngularVelocity [rad/s].
        mode: "matlab" (omega = 2 sin(alpha) / L) or "geometric" (times v).
    """

    def __init__(self, waypoints, lookahead=1.0, v=0.1, max_omega=1.0, mode="matlab"):
        self.waypoints = np.asarray(waypoints, dtype=np.float64)
        self.lookahead = float(lookahead)
        self.v = float(v)
        self.max_omega = float(max_omega)
        self.mode = mode
        self.projection_point = np.zeros(2)
        self.projection_line_index = 0  # 0 = not initialised (MATLAB)
        self.lookahead_point = np.zeros(2)

    def _wp(self, waypoints, i):  # MATLAB waypoints(i, 1:2)
        return waypoints[i - 1, :2]

    def __call__(self, pose):
        """``[v, w, lookaheadPoint, targetDir] = stepInternal(obj, pose, waypoints)``."""
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        waypoints = self.waypoints[~np.isnan(self.waypoints).any(axis=1)]
        if waypoints.shape[0] == 0:
            return 0.0, 0.0, pose[:2].copy(), 0.0
        self._compute_projection_point(pose, waypoints)
        self.lookahead_point = self._get_lookahead_point(waypoints)
        slope = math.atan2(self.lookahead_point[1] - pose[1], self.lookahead_point[0] - pose[0])
        alpha = wrap_to_pi(slope - pose[2])  # angdiff(pose(3), slope)
        w = 2 * math.sin(alpha) / self.lookahead
        if self.mode == "geometric":
            w = self.v * w
        if abs(abs(alpha) - math.pi) < math.sqrt(np.finfo(np.float64).eps):
            w = float(np.sign(w)) * (1.0 if self.mode == "matlab" else self.v)
        if abs(w) > self.max_omega:  # saturate
            w = float(np.sign(w)) * self.max_omega
        return self.v, w, self.lookahead_point.copy(), alpha

    def _compute_projection_point(self, pose, waypoints):
        search_flag = False
        if self.projection_line_index == 0:
            search_flag = True
            self.projection_point = self._wp(waypoints, 1).copy()
            self.projection_line_index = 1
        n = waypoints.shape[0]
        if n == 1:
            self.projection_point = self._wp(waypoints, 1).copy()
            return
        k = self.projection_line_index
        self.projection_point, min_distance = closest_point_on_line(
            self.projection_point, self._wp(waypoints, k + 1), pose[:2]
        )
        dist = float(np.linalg.norm(self.projection_point - self._wp(waypoints, k + 1)))
        for i in range(k + 1, n):  # MATLAB: for i = k+1 : size(waypoints,1)-1
            if not search_flag and dist > self.lookahead:
                break
            dist = dist + float(np.linalg.norm(self._wp(waypoints, i) - self._wp(waypoints, i + 1)))
            temp_point, temp_distance = closest_point_on_line(
                self._wp(waypoints, i), self._wp(waypoints, i + 1), pose[:2]
            )
            if temp_distance < min_distance:
                min_distance = temp_distance
                self.projection_point = temp_point
                self.projection_line_index = i

    def _get_lookahead_point(self, waypoints):
        n = waypoints.shape[0]
        if n == 1:
            return self._wp(waypoints, 1).copy()
        k = self.projection_line_index
        dist = float(np.linalg.norm(self.projection_point - self._wp(waypoints, k + 1)))
        start = self.projection_point
        end = self._wp(waypoints, k + 1)
        overshoot = dist - self.lookahead
        idx = k
        while overshoot < 0 and idx < n - 1:
            idx += 1
            start = self._wp(waypoints, idx)
            end = self._wp(waypoints, idx + 1)
            dist = dist + float(np.linalg.norm(start - end))
            overshoot = dist - self.lookahead
        seg = float(np.linalg.norm(start - end))
        with np.errstate(divide="ignore", invalid="ignore"):
            alpha = np.float64(overshoot) / np.float64(seg)
        if alpha > 0:
            return alpha * start + (1 - alpha) * end
        return end.copy()


def _clamp_and_step(pose, v, w, dt, integrator, track_width, wheel_radius, max_wheel_speed):
    if math.isfinite(max_wheel_speed):
        wl = (v - 0.5 * track_width * w) / wheel_radius
        wr = (v + 0.5 * track_width * w) / wheel_radius
        wl = min(max(wl, -max_wheel_speed), max_wheel_speed)
        wr = min(max(wr, -max_wheel_speed), max_wheel_speed)
        v = 0.5 * wheel_radius * (wr + wl)
        w = wheel_radius * (wr - wl) / track_width
    x, y, th = pose
    if integrator == "euler":
        return np.array([x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, th + w * dt]), v, w
    half = 0.5 * w * dt
    chord = v * dt * (math.sin(half) / half if half != 0 else 1.0)
    return (
        np.array([x + chord * math.cos(th + half), y + chord * math.sin(th + half), th + w * dt]),
        v,
        w,
    )


def simulate_loop(
    waypoints,
    start_pose,
    lookahead=0.3,
    v=0.6,
    max_omega=2.0,
    goal_radius=0.1,
    dt=0.1,
    max_steps=10_000,
    mode="matlab",
    integrator="euler",
    track_width=1.0,
    wheel_radius=0.05,
    max_wheel_speed=math.inf,
):
    """MATLAB's example loop, one robot. Defaults are the example's values.

    ``while distanceToGoal > goalRadius: [v, omega] = controller(pose); pose += vel * dt``,
    stopped after ``max_steps`` iterations.

    Returns:
        dict with ``poses`` f64[S + 1, 3] (start included), ``commands`` f64[S, 2] (applied),
        ``lookahead`` f64[S, 2], ``steps`` S and ``reached``.
    """
    ctrl = MatlabPurePursuit(waypoints, lookahead, v, max_omega, mode)
    wp = ctrl.waypoints[~np.isnan(ctrl.waypoints).any(axis=1)]
    goal = wp[-1]
    pose = np.asarray(start_pose, dtype=np.float64).reshape(3).copy()
    poses, cmds, las = [pose.copy()], [], []
    dist = float(np.linalg.norm(pose[:2] - goal))
    steps = 0
    while dist > goal_radius and steps < max_steps:
        vc, wc, la, _ = ctrl(pose)
        pose, va, wa = _clamp_and_step(
            pose, vc, wc, dt, integrator, track_width, wheel_radius, max_wheel_speed
        )
        dist = float(np.linalg.norm(pose[:2] - goal))
        poses.append(pose.copy())
        cmds.append((va, wa))
        las.append(la)
        steps += 1
    return dict(
        poses=np.array(poses),
        commands=np.array(cmds).reshape(-1, 2),
        lookahead=np.array(las).reshape(-1, 2),
        steps=steps,
        reached=dist <= goal_radius,
    )


def _closest_batch(pt1, pt2, ref):
    """Vectorised closestPointOnLine: pt1, pt2 [..., 2], ref broadcastable -> (point, dist^2)."""
    v12 = pt2 - pt1
    vr2 = pt2 - ref
    denom = np.sum(v12 * v12, axis=-1)
    degenerate = denom == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = np.sum(v12 * vr2, axis=-1) / np.where(degenerate, 1.0, denom)
    alpha = np.where(degenerate, 1.0, np.clip(alpha, 0.0, 1.0))[..., None]
    point = alpha * pt1 + (1 - alpha) * pt2
    diff = ref - point
    return point, np.sum(diff * diff, axis=-1)


def _vec_project(wp, rows, j, valid_seg, cum, proj, k, first, pos, lookahead):
    """computeProjectionPoint for N robots -> (new_k int[N], new projection f64[N, 2])."""
    seg_start, seg_end = wp[:, :-1], wp[:, 1:]
    end_k = wp[rows, k + 1]
    p0, d0 = _closest_batch(proj, end_k, pos)
    dist0 = np.linalg.norm(p0 - end_k, axis=1)
    pj, dj = _closest_batch(seg_start, seg_end, pos[:, None, :])
    before = dist0[:, None] + cum[:, :-1] - cum[rows, k + 1][:, None]
    searched = (j > k[:, None]) & valid_seg & (first[:, None] | (before <= lookahead))
    cand = np.concatenate([d0[:, None], np.where(searched, dj, np.inf)], axis=1)
    best = np.argmin(cand, axis=1)  # the first minimum: MATLAB's strict `<` in loop order
    new_k = np.where(best == 0, k, best - 1)
    new_proj = np.where((best == 0)[:, None], p0, pj[rows, np.maximum(best - 1, 0)])
    return new_k, new_proj


def _vec_lookahead(wp, rows, j, valid_seg, cum, seg_len, last_seg, new_k, new_proj, lookahead):
    """getLookaheadPoint for N robots -> f64[N, 2]."""
    end_nk = wp[rows, new_k + 1]
    dist_nk = np.linalg.norm(new_proj - end_nk, axis=1)
    reach = dist_nk[:, None] + cum[:, 1:] - cum[rows, new_k + 1][:, None]
    hit = (j >= new_k[:, None]) & valid_seg & (reach - lookahead >= 0)
    la_j = np.where(hit.any(axis=1), np.argmax(hit, axis=1), np.maximum(last_seg, new_k))
    over = reach[rows, la_j] - lookahead
    on_cur = la_j == new_k
    start = np.where(on_cur[:, None], new_proj, wp[rows, la_j])
    end = wp[rows, la_j + 1]
    slen = np.where(on_cur, dist_nk, seg_len[rows, la_j])
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = over / np.where(slen > 0, slen, 1.0)
    interp = (slen > 0) & (frac > 0)
    frac = np.where(interp, frac, 0.0)[:, None]
    return np.where(interp[:, None], frac * start + (1 - frac) * end, end)


def _vec_command_and_step(pose, la, lookahead, v, max_omega, dt, mode, integrator, track_width,
                          wheel_radius, max_wheel_speed):
    """The command for the lookahead points, the wheel limits and one step -> f64[N, 3]."""
    pos = pose[:, :2]
    slope = np.arctan2(la[:, 1] - pos[:, 1], la[:, 0] - pos[:, 0])
    shifted = slope - pose[:, 2] + np.pi
    wrapped = np.mod(shifted, 2 * np.pi)
    wrapped = np.where((wrapped == 0) & (shifted > 0), 2 * np.pi, wrapped)
    alpha = wrapped - np.pi
    w = 2 * np.sin(alpha) / lookahead
    if mode == "geometric":
        w = v * w
    behind = np.abs(np.abs(alpha) - np.pi) < np.sqrt(np.finfo(np.float64).eps)
    w = np.where(behind, np.sign(w) * (1.0 if mode == "matlab" else v), w)
    w = np.clip(w, -max_omega, max_omega)
    vv = np.full(pose.shape[0], float(v))
    if math.isfinite(max_wheel_speed):
        wl = np.clip((vv - 0.5 * track_width * w) / wheel_radius, -max_wheel_speed, max_wheel_speed)
        wr = np.clip((vv + 0.5 * track_width * w) / wheel_radius, -max_wheel_speed, max_wheel_speed)
        vv = 0.5 * wheel_radius * (wr + wl)
        w = wheel_radius * (wr - wl) / track_width
    th = pose[:, 2]
    if integrator == "euler":
        return np.stack([pos[:, 0] + vv * np.cos(th) * dt, pos[:, 1] + vv * np.sin(th) * dt, th + w * dt], axis=1)
    half = 0.5 * w * dt
    chord = vv * dt * np.sinc(half / np.pi)
    return np.stack([pos[:, 0] + chord * np.cos(th + half), pos[:, 1] + chord * np.sin(th + half), th + w * dt],
                    axis=1)


def simulate_vectorized(
    waypoints,
    n_valid,
    start_poses,
    lookahead=0.3,
    v=0.6,
    max_omega=2.0,
    goal_radius=0.1,
    dt=0.1,
    horizon=3000,
    mode="matlab",
    integrator="euler",
    track_width=1.0,
    wheel_radius=0.05,
    max_wheel_speed=math.inf,
):
    """The same controller and loop, vectorised across N robots in NumPy.

    Args:
        waypoints: f64[N, M, 2] padded paths [m]; rows >= n_valid are ignored.
        n_valid: int[N] valid rows per path (>= 2).
        start_poses: f64[N, 3].
        other arguments: scalars, as ``simulate_loop``; ``horizon`` caps the steps.

    Returns:
        dict with ``final_poses`` f64[N, 3], ``steps`` int[N], ``reached`` bool[N].
    """
    wp = np.asarray(waypoints, dtype=np.float64)
    n_rob, m, _ = wp.shape
    n_valid = np.asarray(n_valid, dtype=np.int64)
    pose = np.array(start_poses, dtype=np.float64).reshape(n_rob, 3)
    rows = np.arange(n_rob)
    j = np.arange(m - 1)[None, :]
    valid_seg = j < (n_valid[:, None] - 1)
    seg_len = np.where(valid_seg, np.linalg.norm(wp[:, 1:] - wp[:, :-1], axis=-1), 0.0)
    cum = np.concatenate([np.zeros((n_rob, 1)), np.cumsum(seg_len, axis=1)], axis=1)
    goal = wp[rows, n_valid - 1]
    proj = wp[:, 0].copy()
    k = np.zeros(n_rob, dtype=np.int64)
    first = np.ones(n_rob, dtype=bool)
    done = np.linalg.norm(pose[:, :2] - goal, axis=1) <= goal_radius
    steps = np.zeros(n_rob, dtype=np.int64)
    for _ in range(horizon):
        if done.all():
            break
        active = ~done
        new_k, new_proj = _vec_project(wp, rows, j, valid_seg, cum, proj, k, first, pose[:, :2], lookahead)
        la = _vec_lookahead(wp, rows, j, valid_seg, cum, seg_len, n_valid - 2, new_k, new_proj, lookahead)
        new_pose = _vec_command_and_step(pose, la, lookahead, v, max_omega, dt, mode, integrator,
                                         track_width, wheel_radius, max_wheel_speed)
        pose = np.where(active[:, None], new_pose, pose)
        proj = np.where(active[:, None], new_proj, proj)
        k = np.where(active, new_k, k)
        first = first & ~active
        steps += active
        done = done | (np.linalg.norm(pose[:, :2] - goal, axis=1) <= goal_radius)
    return dict(final_poses=pose, steps=steps, reached=done)
