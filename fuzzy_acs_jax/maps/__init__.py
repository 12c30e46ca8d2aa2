"""Occupancy maps: files in, arrays out (loaders, generators, distance fields, resolution)."""

from ..util import compat
from .fields import clearance_m, distance_field, distance_field_envelope, distance_field_px, inflate
from .generate import maze_map, office_map, random_map
from .loaders import (
    builtin_map,
    builtin_map_path,
    load_image,
    load_map,
    load_matrix,
    load_movingai,
    load_ros_yaml,
    load_scen,
    save_movingai,
    save_ros_yaml,
)
from .occupancy import THESIS_GOAL, THESIS_START, MapError, OccupancyMap, Scenario, from_array
from .resolution import (
    PIXEL_HALF_WIDTH_PX,
    check_resolution,
    default_robot_radius,
    footprint_radius_px,
    load_plan_map,
    scale_text,
    with_resolution,
)

__all__ = [
    "MapError", "OccupancyMap", "PIXEL_HALF_WIDTH_PX", "Scenario", "THESIS_GOAL", "THESIS_START", "builtin_map", "builtin_map_path",
    "check_resolution", "clearance_m", "default_robot_radius", "distance_field", "distance_field_envelope", "distance_field_px",
    "footprint_radius_px", "from_array", "inflate", "load_image", "load_map", "load_matrix", "load_movingai", "load_plan_map",
    "load_ros_yaml", "load_scen", "maze_map", "office_map", "random_map", "save_movingai", "save_ros_yaml", "scale_text", "with_resolution"
]

__getattr__ = compat.forward("maps")  # the private names of 0.1's flat module, for one release, with a warning
