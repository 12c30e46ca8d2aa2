"""Path following: the differential drive, the pure pursuit law and the ``lax.scan`` rollout."""

from .controller import BEHIND_EPS, init_state, pursuit_command, wrap_to_pi
from .kinematics import (
    CLAMP_MODES,
    INTEGRATORS,
    DiffDrive,
    clamp_twist,
    clamp_wheel_speeds,
    step,
    step_euler,
    step_exact,
    twist_from_wheel_speeds,
    wheel_speeds_from_twist,
)
from .paths import (
    FOLLOW_DEFAULTS,
    NAVIGATE_PURSUIT,
    THESIS_PURSUIT,
    horizon_for,
    pad_path,
    regulation_on,
    validate_path,
)
from .rollouts import DriveResult, Metrics, Trajectory, drive, rollout, rollout_batch, smoothness
from .types import MODES, PursuitConfig, PursuitParams, PursuitState

__all__ = [
    "BEHIND_EPS", "CLAMP_MODES", "DiffDrive", "DriveResult", "FOLLOW_DEFAULTS", "INTEGRATORS", "MODES", "Metrics",
    "NAVIGATE_PURSUIT", "PursuitConfig", "PursuitParams", "PursuitState", "THESIS_PURSUIT", "Trajectory", "clamp_twist",
    "clamp_wheel_speeds", "drive", "horizon_for", "init_state", "pad_path", "pursuit_command", "regulation_on", "rollout",
    "rollout_batch", "smoothness", "step", "step_euler", "step_exact", "twist_from_wheel_speeds", "validate_path",
    "wheel_speeds_from_twist", "wrap_to_pi"
]
