"""Pure pursuit's parameters (swept pytree), configuration (static) and state."""
from __future__ import annotations

import dataclasses
import math
from typing import Literal, NamedTuple

import jax
import numpy as np

from ..util import check_bool, check_choice, check_int, check_range, pytree_dataclass
from . import kinematics
from .kinematics import check_range_or_inf

__all__ = ["MODES", "PursuitConfig", "PursuitParams", "PursuitState"]


Array = jax.Array

MODES = ("matlab", "geometric")


# --------------------------------------------------------------------------------------------
# Parameters, configuration, state
# --------------------------------------------------------------------------------------------


@pytree_dataclass
@dataclasses.dataclass(frozen=True)
class PursuitParams:
    """Swept controller numbers; every field is a pytree leaf (vmap / grad over them).

    Checked on construction (``validation``; tracers are not checked). Defaults: lookahead
    0.5 m, v 0.3 m/s, max omega 2 rad/s, goal radius 0.1 m. MATLAB's example script uses
    DesiredLinearVelocity 0.6, LookaheadDistance 0.3, MaxAngularVelocity 2, goalRadius 0.1.
    The regulation gains default to values that switch regulation off.

    Attributes:
        lookahead_m: lookahead distance L_d [m] (MATLAB LookaheadDistance). > 0.
        v_m_s: desired linear speed [m/s] (MATLAB DesiredLinearVelocity). > 0.
        max_omega: angular speed limit [rad/s] (MATLAB MaxAngularVelocity). > 0.
        goal_radius_m: the rollout stops once within this distance of the last waypoint [m]. >= 0.
        lookahead_gain_s: regulated only; L_d = lookahead_m + lookahead_gain_s * |v_prev| [s]. >= 0.
        curvature_slowdown_radius_m: regulated only; r_min [m]: v *= min(1, R / r_min) with
            R = 1 / |kappa| the commanded turn radius. 0 = off. >= 0.
        approach_slowdown_dist_m: regulated only; d [m]: v *= min(1, remaining path / d),
            not below ``min_approach_speed_m_s``. 0 = off. >= 0.
        min_approach_speed_m_s: regulated only; floor of the approach slow-down [m/s]. >= 0.
        rotate_threshold_rad: regulated only; rotate in place when |alpha| > this [rad].
            inf = off. > 0.
    """

    lookahead_m: float | Array = 0.5  # f32[] [m]
    v_m_s: float | Array = 0.3  # f32[] [m/s]
    max_omega: float | Array = 2.0  # f32[] [rad/s]
    goal_radius_m: float | Array = 0.1  # f32[] [m]
    lookahead_gain_s: float | Array = 0.0  # f32[] [s]
    curvature_slowdown_radius_m: float | Array = 0.0  # f32[] [m]
    approach_slowdown_dist_m: float | Array = 0.0  # f32[] [m]
    min_approach_speed_m_s: float | Array = 0.05  # f32[] [m/s]
    rotate_threshold_rad: float | Array = math.inf  # f32[] [rad]

    def __post_init__(self):
        own = "PursuitParams"
        for name in ("lookahead_m", "v_m_s", "max_omega"):
            check_range(own, name, getattr(self, name), 0.0, lo_open=True)
        for name in ("goal_radius_m", "lookahead_gain_s", "curvature_slowdown_radius_m",
                     "approach_slowdown_dist_m", "min_approach_speed_m_s"):
            check_range(own, name, getattr(self, name), 0.0)
        check_range_or_inf(own, "rotate_threshold_rad", self.rotate_threshold_rad, 0.0, lo_open=True)


@dataclasses.dataclass(frozen=True)
class PursuitConfig:
    """Static configuration: sets shapes and code paths (one compile per distinct value).

    Attributes:
        horizon: number of scan steps T (>= 1).
        dt: time step [s] (> 0). Static, with the horizon; 0.1 s as in every MATLAB example.
        mode: ``"matlab"`` (omega = 2 sin(alpha) / L_d) or ``"geometric"`` (times v).
        integrator: ``"exact"`` (ICC arc, thesis) or ``"euler"`` (MATLAB's example robot).
        regulated: add the Regulated-Pure-Pursuit terms of ``PursuitParams``.
        max_waypoints: padded path length M (>= 2).
        wheel_clamp: ``"per_wheel"`` (default) or ``"scale"``; see ``kinematics.clamp_twist``.
    """

    horizon: int = 1000
    dt: float = 0.1
    mode: Literal["matlab", "geometric"] = "matlab"
    integrator: Literal["exact", "euler"] = "exact"
    regulated: bool = False
    max_waypoints: int = 32
    wheel_clamp: Literal["per_wheel", "scale"] = "per_wheel"

    def __post_init__(self):
        own = "PursuitConfig"
        check_int(own, "horizon", self.horizon, lo=1)
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float, np.integer, np.floating)):
            raise ValueError(f"{own} dt must be a number of seconds, got {self.dt!r}")
        check_range(own, "dt", self.dt, 0.0, lo_open=True)
        check_choice(own, "mode", self.mode, MODES)
        check_choice(own, "integrator", self.integrator, kinematics.INTEGRATORS)
        check_bool(own, "regulated", self.regulated)
        check_int(own, "max_waypoints", self.max_waypoints, lo=2)
        check_choice(own, "wheel_clamp", self.wheel_clamp, kinematics.CLAMP_MODES)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PursuitState:
    """MATLAB's controller state plus what the regulation needs.

    Attributes:
        proj_point: f32[2, *B] ProjectionPoint (x, y) [m].
        proj_index: int32[*B] 0-based segment of the projection (MATLAB ProjectionLineIndex - 1).
        first: bool[*B] True before the first call (MATLAB ProjectionLineIndex == 0): search all.
        v_prev: f32[*B] last commanded linear speed [m/s] (for the speed-scaled lookahead).
    """

    proj_point: Array  # f32[2, *B]
    proj_index: Array  # int32[*B]
    first: Array  # bool[*B]
    v_prev: Array  # f32[*B]


class Geometry(NamedTuple):
    """Per-path quantities computed once per rollout (M = max_waypoints).

    Values looked up at a per-robot index are stacked into small tables so that one gather
    fetches all of them (see ``take``).
    """

    wp_table: Array  # f32[3, M, *B] waypoint (x [m], y [m], arc length at the waypoint [m])
    seg_table: Array  # f32[6, M-1, *B] segment (x0, y0, x1, y1, length, arc length at its end)
    cum_start: Array  # f32[M-1, *B] arc length at the start of each segment [m]
    valid_seg: Array  # bool[M-1, *B] segment j < n_valid - 1
    n_valid: Array  # int32[*B]
    goal: Array  # f32[2, *B] last valid waypoint [m]
    cum_goal: Array  # f32[*B] path length [m]
    first_wp: Array  # f32[2, *B] waypoint 0 [m]
    seg_v: Array  # f32[2, M-1, *B] segment direction vectors x1 - x0, y1 - y0 [m]
    seg_inv_len2: Array  # f32[M-1, *B] 1 / |segment|^2 (0 for zero-length segments) [1/m^2]
