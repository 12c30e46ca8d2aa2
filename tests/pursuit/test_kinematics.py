"""Differential-drive kinematics: closed forms, the ICC formula of the thesis, wheel limits."""

import math

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax.pursuit import DiffDrive
from fuzzy_acs_jax.pursuit import kinematics as K


def _integrate(integrator, pose, v, omega, dt, n):
    step = jax.jit(lambda p: K.step(p, v, omega, dt, integrator))
    p = jnp.asarray(pose, jnp.float32)
    for _ in range(n):
        p = step(p)
    return np.asarray(p, np.float64)


def test_wheel_twist_roundtrip_and_values():
    robot = DiffDrive()
    wl, wr = K.wheel_speeds_from_twist(0.3, 2.0, robot)
    # rim speeds 0.3 -+ 2.0 * 0.35 / 2 = -0.05, 0.65 m/s; / 0.05 m
    np.testing.assert_allclose([wl, wr], [-1.0, 13.0], rtol=1e-6)
    v, w = K.twist_from_wheel_speeds(wl, wr, robot)
    np.testing.assert_allclose([v, w], [0.3, 2.0], rtol=1e-6)
    # the thesis formula omega = (vr - vl) / L on rim speeds
    np.testing.assert_allclose(w, (wr - wl) * robot.wheel_radius_m / robot.track_width_m, rtol=1e-6)


def test_default_robot_can_drive_half_a_metre_per_second_straight():
    robot = DiffDrive()
    assert 0.5 / robot.wheel_radius_m <= robot.max_wheel_speed
    v, w = K.clamp_twist(0.5, 0.0, robot)
    np.testing.assert_allclose([v, w], [0.5, 0.0], atol=1e-7)


@pytest.mark.parametrize("integrator", K.INTEGRATORS)
def test_straight_line_closed_form(integrator):
    th = 0.7
    p = _integrate(integrator, [1.0, -2.0, th], 0.4, 0.0, 0.1, 50)
    np.testing.assert_allclose(p, [1.0 + 2.0 * math.cos(th), -2.0 + 2.0 * math.sin(th), th], atol=1e-5)


def _circle(pose0, v, omega, t):
    x, y, th = pose0
    r = v / omega
    return np.array(
        [
            x + r * (math.sin(th + omega * t) - math.sin(th)),
            y - r * (math.cos(th + omega * t) - math.cos(th)),
            th + omega * t,
        ]
    )


def test_circle_exact_integrator_matches_closed_form():
    pose0, v, omega = [0.5, 0.2, 0.3], 0.3, 1.2
    p = _integrate("exact", pose0, v, omega, 0.1, 100)
    np.testing.assert_allclose(p, _circle(pose0, v, omega, 10.0), atol=2e-5)


def test_circle_euler_error_is_first_order_in_dt():
    pose0, v, omega, t_end = [0.0, 0.0, 0.0], 0.3, 1.0, 4.0
    errors = []
    for dt in (0.1, 0.05, 0.025):
        n = round(t_end / dt)
        p = _integrate("euler", pose0, v, omega, dt, n)
        errors.append(np.linalg.norm(p[:2] - _circle(pose0, v, omega, t_end)[:2]))
    # Euler's global error is O(dt): bounded by C dt with C ~ v * omega * t / 2, and halves with dt
    assert errors[0] <= 0.5 * v * omega * t_end * 0.1 + 1e-4
    for a, b in zip(errors, errors[1:]):
        assert 1.7 < a / b < 2.3
    assert errors[0] > 1e-3  # and it is really there (MATLAB's example robot has it too)


def test_exact_arc_equals_icc_rotation():
    """Thesis 1.8: R = (L/2)(vl+vr)/(vr-vl), ICC = (x - R sin th, y + R cos th), rotate by w dt."""
    rng = np.random.default_rng(0)
    robot = DiffDrive()
    L = robot.track_width_m
    for _ in range(20):
        x, y, th = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)
        vl, vr = rng.uniform(-0.5, 0.5, size=2)
        if abs(vr - vl) < 1e-2:
            continue
        dt = rng.uniform(0.05, 0.5)
        omega = (vr - vl) / L
        v = 0.5 * (vl + vr)
        r = 0.5 * L * (vl + vr) / (vr - vl)
        icc = np.array([x - r * math.sin(th), y + r * math.cos(th)])
        a = omega * dt
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        expected_xy = rot @ (np.array([x, y]) - icc) + icc
        got = np.asarray(K.step_exact(jnp.array([x, y, th]), v, omega, dt))
        np.testing.assert_allclose(got[:2], expected_xy, atol=2e-5)
        np.testing.assert_allclose(got[2], th + a, atol=1e-5)


def test_exact_arc_finite_values_and_gradients_at_zero_omega():
    pose = jnp.array([0.1, -0.2, 0.4])
    for integ in K.INTEGRATORS:
        jac = jax.jacobian(lambda p, v, w: K.step(p, v, w, 0.1, integ), argnums=(0, 1, 2))(  # noqa: B023 (called here)
            pose, 0.3, 0.0
        )
        for j in jac:
            assert np.all(np.isfinite(np.asarray(j)))
    # d/domega at 0 equals the limit of the ICC form: d x / d w = -v dt^2 / 2 sin th, etc.
    d_dw = jax.jacobian(K.step_exact, argnums=2)(pose, 0.3, 0.0, 0.1)
    th = 0.4
    np.testing.assert_allclose(
        d_dw, [-0.3 * 0.01 / 2 * math.sin(th), 0.3 * 0.01 / 2 * math.cos(th), 0.1], rtol=1e-4
    )
    # and the value is continuous there
    a = np.asarray(K.step_exact(pose, 0.3, 0.0, 0.1))
    b = np.asarray(K.step_exact(pose, 0.3, 1e-4, 0.1))
    np.testing.assert_allclose(a, b, atol=1e-5)


def test_wheel_limits_in_both_input_modes():
    robot = DiffDrive(max_wheel_speed=10.0)
    lim = robot.max_wheel_speed
    rng = np.random.default_rng(1)
    for _ in range(50):
        v, w = rng.uniform(-1.5, 1.5), rng.uniform(-6, 6)
        # (v, omega) input, per wheel
        vc, wc = K.clamp_twist(v, w, robot)
        wl, wr = K.wheel_speeds_from_twist(vc, wc, robot)
        assert abs(float(wl)) <= lim + 1e-4 and abs(float(wr)) <= lim + 1e-4
        raw_l, raw_r = K.wheel_speeds_from_twist(v, w, robot)
        np.testing.assert_allclose(wl, np.clip(raw_l, -lim, lim), atol=1e-4)
        np.testing.assert_allclose(wr, np.clip(raw_r, -lim, lim), atol=1e-4)
        # wheel-speed input
        cl, cr = K.clamp_wheel_speeds(raw_l, raw_r, robot)
        assert abs(float(cl)) <= lim and abs(float(cr)) <= lim
        # curvature-preserving alternative
        vs, ws = K.clamp_twist(v, w, robot, mode="scale")
        sl, sr = K.wheel_speeds_from_twist(vs, ws, robot)
        assert max(abs(float(sl)), abs(float(sr))) <= lim + 1e-4
        np.testing.assert_allclose(float(vs) * w, float(ws) * v, atol=1e-4)
    # a feasible command is unchanged
    np.testing.assert_allclose(K.clamp_twist(0.2, 0.5, robot), (0.2, 0.5), atol=1e-6)


def test_robot_is_a_pytree_of_leaves_and_vmaps():
    robots = DiffDrive(track_width_m=jnp.array([0.3, 0.4]), wheel_radius_m=jnp.array([0.05, 0.1]))
    assert len(jax.tree.leaves(DiffDrive())) == 4
    out = jax.vmap(lambda r: K.twist_from_wheel_speeds(1.0, 2.0, r))(
        jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, jnp.float32), (2,)), robots)
    )
    np.testing.assert_allclose(out[1], [0.05 / 0.3, 0.1 / 0.4], rtol=1e-6)


def test_bad_names_raise():
    with pytest.raises(ValueError, match=r"step integrator must be one of \('exact', 'euler'\), got 'rk4'"):
        K.step(jnp.zeros(3), 0.1, 0.0, 0.1, "rk4")
    with pytest.raises(ValueError, match=r"clamp_twist mode must be one of \('per_wheel', 'scale'\)"):
        K.clamp_twist(0.1, 0.0, DiffDrive(), mode="nope")


def test_robot_checks_itself_but_not_under_tree_operations():
    with pytest.raises(ValueError, match=r"DiffDrive track_width_m = 0.0 is outside the allowed range \(0, inf\)"):
        DiffDrive(track_width_m=0.0)
    with pytest.raises(ValueError, match=r"DiffDrive footprint_radius_m = -0.1 is outside the allowed range \[0, inf\)"):
        DiffDrive(footprint_radius_m=-0.1)
    with pytest.raises(ValueError, match="DiffDrive wheel_radius_m = nan"):
        DiffDrive(wheel_radius_m=math.nan)
    with pytest.raises(ValueError, match="DiffDrive max_wheel_speed = -1.0"):
        DiffDrive(max_wheel_speed=-1.0)
    assert DiffDrive(max_wheel_speed=math.inf).max_wheel_speed == math.inf  # no limit
    spec = jax.tree.map(lambda _: None, DiffDrive())  # an in_axes spec: not checked
    assert spec.track_width_m is None
    out = jax.jit(lambda w: K.twist_from_wheel_speeds(1.0, 2.0, DiffDrive(track_width_m=w)))(0.5)
    np.testing.assert_allclose(out[1], 0.05 / 0.5, rtol=1e-6)


@pytest.mark.parametrize("integrator", K.INTEGRATORS)
def test_step_shapes_and_dtypes(integrator):
    out = K.step(jnp.zeros(3, jnp.float32), jnp.float32(0.3), jnp.float32(1.0), 0.1, integrator)
    chex.assert_shape(out, (3,))
    chex.assert_type(out, jnp.float32)
    v, w = K.clamp_twist(jnp.float32(0.3), jnp.float32(9.0), DiffDrive())
    chex.assert_shape((v, w), ())
    chex.assert_type((v, w), jnp.float32)
