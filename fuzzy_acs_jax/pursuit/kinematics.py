"""Differential-drive kinematics of the thesis robot, in metres, seconds and radians.

Thesis Sec. 2.4-2.6 (``docs/thesis.md`` 1.8): v = (vr + vl) / 2, omega = (vr - vl) / L,
the pose rotated about the ICC by omega dt. Two integrators (``INTEGRATORS``): ``"exact"``, the
ICC arc in its singularity-free sinc form (docs/thesis.md 2), finite values and gradients at omega = 0;
``"euler"``, MATLAB's example robot. Wheel limits per wheel (``clamp_twist``) or scaled together.
Wheel speeds are angular [rad/s]; functions are written for one robot (vmap them). Formulas and
choices: ``docs/design/following.md``.
"""
from __future__ import annotations

import dataclasses
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np

from ..util import check_choice, check_range, pytree_dataclass

__all__ = ["CLAMP_MODES", "DiffDrive", "INTEGRATORS", "clamp_twist", "clamp_wheel_speeds", "step", "step_euler", "step_exact", "twist_from_wheel_speeds", "wheel_speeds_from_twist"]


Array = jax.Array

INTEGRATORS = ("exact", "euler")
CLAMP_MODES = ("per_wheel", "scale")


def check_range_or_inf(owner: str, name: str, value, lo: float, *, lo_open: bool) -> None:
    """``util.check_range(owner, name, value, lo)`` where +inf (a limit switched off) is
    allowed; tracers are not checked."""
    if isinstance(value, jax.core.Tracer):
        return
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        v = value  # check_range names the bad value
    else:
        v = np.where(np.isposinf(v), np.finfo(np.float32).max, v)  # inf: a finite stand-in that passes
    check_range(owner, name, v, lo, lo_open=lo_open)


@pytree_dataclass
@dataclasses.dataclass(frozen=True)
class DiffDrive:
    """A differential-drive robot. Every field is a pytree leaf, so robots vmap and differentiate.

    Checked on construction (``validation``): track width and wheel radius > 0, wheel speed
    limit > 0 (inf allowed), footprint radius >= 0; tracers are not checked.

    Attributes:
        track_width_m: distance between the wheel contact points, L [m] (docs/thesis.md 1.8). Default
            0.35 m: the thesis robot is 40 cm in diameter, and its wheels sit inside the body
            (a Kobuki/Qbot-like base of that size has a track of about 0.23-0.35 m; the thesis
            does not state it, so this is a choice).
        wheel_radius_m: wheel radius [m]. Default 0.05 m.
        max_wheel_speed: limit on each wheel's angular speed, |w| <= max_wheel_speed [rad/s].
            Default 20 rad/s, i.e. 1.0 m/s at the rim with the default wheel radius: 0.5 m/s
            straight is possible with margin, and the default pure pursuit command
            (0.3 m/s, 2 rad/s -> outer rim 0.65 m/s) is not clipped. ``jnp.inf`` disables the
            limit (MATLAB's ``differentialDriveKinematics`` default ``WheelSpeedRange = [-Inf Inf]``).
        footprint_radius_m: radius of the disk footprint used for clearance and collision
            [m]. Default 0.2 m (40 cm diameter, docs/thesis.md 1.8).
    """

    track_width_m: float | Array = 0.35  # f32[] [m]
    wheel_radius_m: float | Array = 0.05  # f32[] [m]
    max_wheel_speed: float | Array = 20.0  # f32[] [rad/s]
    footprint_radius_m: float | Array = 0.2  # f32[] [m]

    def __post_init__(self):
        check_range("DiffDrive", "track_width_m", self.track_width_m, 0.0, lo_open=True)
        check_range("DiffDrive", "wheel_radius_m", self.wheel_radius_m, 0.0, lo_open=True)
        check_range_or_inf("DiffDrive", "max_wheel_speed", self.max_wheel_speed, 0.0, lo_open=True)
        check_range("DiffDrive", "footprint_radius_m", self.footprint_radius_m, 0.0)


def wheel_speeds_from_twist(v: Array, omega: Array, robot: DiffDrive) -> tuple[Array, Array]:
    """Inverse kinematics: (v, omega) -> wheel angular speeds (docs/thesis.md 1.8).

    vl = v - omega L / 2, vr = v + omega L / 2 at the rim; divided by the wheel radius.

    Args:
        v: f32[] linear speed [m/s].
        omega: f32[] angular speed [rad/s], positive counter-clockwise (towards +y).
        robot: the robot.

    Returns:
        (wl, wr): f32[] left and right wheel angular speeds [rad/s].
    """
    half = 0.5 * robot.track_width_m * omega
    return (v - half) / robot.wheel_radius_m, (v + half) / robot.wheel_radius_m


def twist_from_wheel_speeds(wl: Array, wr: Array, robot: DiffDrive) -> tuple[Array, Array]:
    """Forward kinematics: wheel angular speeds -> (v, omega) (docs/thesis.md 1.8).

    v = r (wr + wl) / 2, omega = r (wr - wl) / L.

    Args:
        wl: f32[] left wheel angular speed [rad/s].
        wr: f32[] right wheel angular speed [rad/s].
        robot: the robot.

    Returns:
        (v, omega): f32[] linear [m/s] and angular [rad/s] speed.
    """
    r = robot.wheel_radius_m
    return 0.5 * r * (wr + wl), r * (wr - wl) / robot.track_width_m


def clamp_wheel_speeds(wl: Array, wr: Array, robot: DiffDrive) -> tuple[Array, Array]:
    """Clips each wheel independently to [-max_wheel_speed, max_wheel_speed] [rad/s].

    Args:
        wl: f32[] left wheel angular speed [rad/s].
        wr: f32[] right wheel angular speed [rad/s].
        robot: the robot.

    Returns:
        (wl, wr) clipped, f32[] [rad/s].
    """
    m = robot.max_wheel_speed
    return jnp.clip(wl, -m, m), jnp.clip(wr, -m, m)


def clamp_twist(
    v: Array,
    omega: Array,
    robot: DiffDrive,
    mode: Literal["per_wheel", "scale"] = "per_wheel",
) -> tuple[Array, Array]:
    """Applies the wheel limits to a (v, omega) command.

    Args:
        v: f32[] commanded linear speed [m/s].
        omega: f32[] commanded angular speed [rad/s].
        robot: the robot.
        mode: static. ``"per_wheel"`` (default, what the issue asks): each wheel clipped
            independently, which changes the curvature of a saturated command.
            ``"scale"``: both wheel speeds divided by max(1, max(|wl|, |wr|) / limit), which
            keeps the curvature omega / v.

    Returns:
        (v, omega) achievable by the wheels, f32[] [m/s], [rad/s].
    """
    wl, wr = wheel_speeds_from_twist(v, omega, robot)
    check_choice("clamp_twist", "mode", mode, CLAMP_MODES)
    if mode == "per_wheel":
        wl, wr = clamp_wheel_speeds(wl, wr, robot)
    else:
        peak = jnp.maximum(jnp.abs(wl), jnp.abs(wr))
        factor = jnp.maximum(1.0, peak / robot.max_wheel_speed)
        wl, wr = wl / factor, wr / factor
    return twist_from_wheel_speeds(wl, wr, robot)


def step_exact(pose: Array, v: Array, omega: Array, dt: float | Array) -> Array:
    """One exact-arc step about the ICC, singularity-free (docs/thesis.md section 2, thesis 1.8).

    x += v dt S(omega dt / 2) cos(theta + omega dt / 2), likewise y with sin,
    theta += omega dt, S(u) = sin(u)/u = jnp.sinc(u / pi). For omega != 0 this is exactly the
    rotation of the pose by omega dt about ICC = (x - R sin(theta), y + R cos(theta)),
    R = v / omega; for omega -> 0 it tends to the straight line, with finite gradients.

    Args:
        pose: f32[3] (x [m], y [m], theta [rad]).
        v: f32[] linear speed [m/s].
        omega: f32[] angular speed [rad/s].
        dt: time step [s].

    Returns:
        f32[3] the pose after dt. theta is not wrapped.
    """
    x, y, th = pose[0], pose[1], pose[2]
    half = 0.5 * omega * dt
    chord = v * dt * jnp.sinc(half / jnp.pi)
    mid = th + half
    return jnp.stack([x + chord * jnp.cos(mid), y + chord * jnp.sin(mid), th + omega * dt])


def step_euler(pose: Array, v: Array, omega: Array, dt: float | Array) -> Array:
    """One forward-Euler step, as MATLAB's example robot (docs/thesis.md section 2).

    pose += [v cos(theta), v sin(theta), omega] dt.

    Args:
        pose: f32[3] (x [m], y [m], theta [rad]).
        v: f32[] linear speed [m/s].
        omega: f32[] angular speed [rad/s].
        dt: time step [s].

    Returns:
        f32[3] the pose after dt. theta is not wrapped.
    """
    x, y, th = pose[0], pose[1], pose[2]
    return jnp.stack([x + v * dt * jnp.cos(th), y + v * dt * jnp.sin(th), th + omega * dt])


def step(
    pose: Array,
    v: Array,
    omega: Array,
    dt: float | Array,
    integrator: Literal["exact", "euler"] = "exact",
) -> Array:
    """Dispatches on the static integrator name (``INTEGRATORS``).

    Args:
        pose: f32[3] (x [m], y [m], theta [rad]).
        v: f32[] linear speed [m/s].
        omega: f32[] angular speed [rad/s].
        dt: time step [s].
        integrator: static, ``"exact"`` or ``"euler"``.

    Returns:
        f32[3] the pose after dt.
    """
    check_choice("step", "integrator", integrator, INTEGRATORS)
    if integrator == "exact":
        return step_exact(pose, v, omega, dt)
    return step_euler(pose, v, omega, dt)
