"""The occupancy map type, the thesis map's start and goal, and the map error."""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

__all__ = ["MapError", "OccupancyMap", "Scenario", "from_array", "THESIS_START", "THESIS_GOAL"]


#: The thesis's start and goal in pixels (docs/thesis.md section 1.1).
THESIS_START = (50, 50)
THESIS_GOAL = (250, 250)


class MapError(ValueError):
    """A map file or array that cannot be used; the message names the file and the problem."""


@dataclasses.dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A 2-D occupancy grid.

    Attributes:
      occupied: bool [H, W]; True = obstacle. Row 0 is the first row of the file.
      resolution_m: metres per pixel (thesis: 1 px = 2 cm).
      origin: (x, y, yaw) of the lower-left pixel in metres (ROS convention); (0, 0, 0) otherwise.
      source: where the map came from (a path or ``"<array>"``), used in error messages.
    """

    occupied: np.ndarray  # bool [H, W]
    resolution_m: float = 0.02
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = "<array>"

    def __post_init__(self):
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.shape[0] == 0 or occ.shape[1] == 0:
            raise MapError(f"map {self.source!r}: expected a non-empty 2-D grid, got shape {occ.shape}")
        if not math.isfinite(self.resolution_m) or self.resolution_m <= 0:
            raise MapError(f"map {self.source!r}: resolution must be > 0 m/px, got {self.resolution_m}")
        occ = occ.astype(bool)
        if occ.all():
            raise MapError(f"map {self.source!r}: every cell is blocked (no free space to plan in)")
        occ.setflags(write=False)
        object.__setattr__(self, "occupied", occ)

    @property
    def height(self) -> int:
        return int(self.occupied.shape[0])

    @property
    def width(self) -> int:
        return int(self.occupied.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    def inside(self, x: float, y: float) -> bool:
        """True when pixel (x, y) lies on the map (x = column, y = row)."""
        return 0 <= x <= self.width - 1 and 0 <= y <= self.height - 1


class Scenario(NamedTuple):
    """One MovingAI ``.scen`` query: pixels, x = column, y = row, 0-based from the top-left."""

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float  # octile length, no corner cutting


def from_array(occupied, resolution_m: float = 1.0, source: str = "<array>") -> OccupancyMap:
    """Wraps a boolean array (True = obstacle; [H, W], row 0 = top)."""
    arr = np.asarray(occupied)
    if arr.dtype != bool:
        if not np.issubdtype(arr.dtype, np.number) or not np.all(np.isfinite(arr)):
            raise MapError(f"map {source!r}: array must be boolean or finite numbers, got dtype {arr.dtype}")
        arr = arr != 0
    return OccupancyMap(arr, resolution_m=resolution_m, source=source)
