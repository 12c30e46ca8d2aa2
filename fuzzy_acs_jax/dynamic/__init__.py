"""A changing, partly unknown world (issue 21): scenes with moving discs and blocks that appear and
disappear, the true world at time t, and a range sensor, in JAX (``jax.vmap`` over robots and
scenes). Scene files: docs/dynamic.md."""

from .drive import COLLIDED_WITH, SceneDrive, drive_scene
from .loop import REPLANNERS, TRIGGERS, LoopConfig, LoopParams, LoopResult, replan_once, run_loop
from .scene import (
    DEFAULT_SENSOR,
    IR5_ANGLES_DEG,
    SENSOR_KINDS,
    Blocked,
    MovingDisc,
    Scene,
    SceneArrays,
    SceneError,
    Sensor,
    load_scene,
    random_scene,
    scene_from_dict,
)
from .sensor import SensorConfig, beam_endpoints, scene_sensor, sense, sense_objects, sensor_config
from .world import block_clearance_m, blocks_active, disc_positions, in_blocks, in_each_block, moving_separation_m

__all__ = [
    "REPLANNERS", "TRIGGERS", "LoopConfig", "LoopParams", "LoopResult", "replan_once", "run_loop", "sense_objects", "in_each_block",
    "COLLIDED_WITH", "DEFAULT_SENSOR", "IR5_ANGLES_DEG", "SENSOR_KINDS", "Blocked", "MovingDisc", "Scene", "SceneArrays", "SceneDrive", "SceneError",
    "Sensor", "SensorConfig", "beam_endpoints", "block_clearance_m", "blocks_active", "disc_positions", "drive_scene", "in_blocks",
    "load_scene", "moving_separation_m", "random_scene", "scene_from_dict", "scene_sensor", "sense", "sensor_config",
]
