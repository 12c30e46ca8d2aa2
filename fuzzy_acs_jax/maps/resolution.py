"""A map's scale: its resolution in metres per pixel, the default robot radius, the scale text of a summary."""
from __future__ import annotations

import dataclasses
import math
import os

from . import loaders, occupancy

__all__ = ["load_plan_map", "with_resolution", "check_resolution", "default_robot_radius", "footprint_radius_px",
           "scale_text", "PIXEL_HALF_WIDTH_PX"]

#: What a disk footprint's planning radius adds to its own radius [px]: inflation measures from an
#: obstacle pixel's centre (``fields.inflate``), the follower's clearance from its square, half a
#: pixel nearer (``fields.clearance_m``); without it a path along the inflated obstacles is driven
#: up to half a pixel into them (-2.5 cm on a 5 cm map).
PIXEL_HALF_WIDTH_PX = 0.5


def footprint_radius_px(footprint_radius_m: float, resolution_m: float) -> float:
    """The planning radius [px] that keeps a disk footprint of this radius [m] off the blocked
    pixels' squares: its radius in pixels plus half a pixel (rounded to 1e-9 px)."""
    return round(float(footprint_radius_m) / float(resolution_m) + PIXEL_HALF_WIDTH_PX, 9)


def default_robot_radius(m: occupancy.OccupancyMap, metric: bool | None = None) -> float:
    """The default robot radius in pixels: 20 cm (the thesis robot's 40 cm diameter) in the map's
    resolution for metric maps, 0 (a point robot) for grid benchmarks.

    Args:
      m: the map.
      metric: True when the map's resolution is known to be metric (``plan(resolution_m=...)``
        gave it one); None guesses from the map: MovingAI ``.map`` and 0/1 matrix files
        (``.txt`` / ``.csv`` / ``.dat``) and maps of 0.5 m per pixel or coarser are grid benchmarks.
    """
    src = (m.source or "").lower()
    if not metric and (src.endswith((".map", ".txt", ".csv", ".dat")) or m.resolution_m >= 0.5):
        return 0.0
    return 0.20 / m.resolution_m


def check_resolution(resolution_m, owner: str = "plan") -> float | None:
    """``resolution_m`` as a float (None stays None); ValueError unless it is a finite number > 0."""
    if resolution_m is None:
        return None
    try:
        v = float(resolution_m)
    except (TypeError, ValueError):
        raise ValueError(f"{owner} resolution_m must be a number of metres per pixel, got {resolution_m!r}") from None
    if isinstance(resolution_m, bool) or not (math.isfinite(v) and v > 0):
        raise ValueError(f"{owner} resolution_m must be a finite number > 0 (metres per pixel), got {resolution_m!r}")
    return v


def _own_resolution(m: occupancy.OccupancyMap) -> bool:
    """True for maps that carry their resolution: a ROS YAML and the built-in map."""
    src = m.source or ""
    if src.lower().endswith((".yaml", ".yml")):
        return True
    return os.path.isfile(src) and os.path.realpath(src) == os.path.realpath(loaders.builtin_map_path())


def with_resolution(m: occupancy.OccupancyMap, resolution_m: float | None) -> occupancy.OccupancyMap:
    """The map at ``resolution_m`` metres per pixel (``m`` itself when None or already equal).

    Maps without a resolution of their own (MovingAI ``.map``, 0/1 matrices, plain images,
    arrays and generated maps) take the value; a ROS YAML and the built-in map carry theirs, and a
    different value is a ValueError naming the file and both values.
    """
    res = check_resolution(resolution_m, "plan")
    if res is None or math.isclose(res, m.resolution_m, rel_tol=1e-9, abs_tol=0.0):
        return m
    if _own_resolution(m):
        what = "the built-in map" if not m.source.lower().endswith((".yaml", ".yml")) else "the ROS map"
        raise ValueError(f"{what} {m.source!r} has its own resolution {m.resolution_m:g} m/px, but "
                         f"resolution_m={res:g} (--resolution {res:g}) was given: leave it out for this map")
    return dataclasses.replace(m, resolution_m=res)


def load_plan_map(map, start, goal, resolution_m: float | None = None):
    """The map ``plan`` plans on and its start and goal: (OccupancyMap, start, goal).

    Args:
      map: an OccupancyMap, a file path, or None for the built-in map.
      start, goal: (x, y) px; default the thesis's on the built-in map, required on any other.
      resolution_m: see :func:`with_resolution`.
    """
    m = loaders.builtin_map() if map is None else (map if isinstance(map, occupancy.OccupancyMap)
                                                    else loaders.load_map(map))
    m = with_resolution(m, resolution_m)
    if map is None:
        start = occupancy.THESIS_START if start is None else start
        goal = occupancy.THESIS_GOAL if goal is None else goal
    if start is None or goal is None:
        raise ValueError("start and goal are required for a map other than the built-in one")
    return m, start, goal


def scale_text(resolution_m: float, robot_radius_px: float) -> str:
    """What a summary line says about the scale: ``"0.02 m/px, robot radius 10 px (0.20 m)"``."""
    return (f"{float(resolution_m):g} m/px, robot radius {float(robot_radius_px):g} px "
            f"({float(robot_radius_px) * float(resolution_m):.2f} m)")
