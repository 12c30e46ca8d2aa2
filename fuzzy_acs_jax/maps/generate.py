"""Generated maps, reproducible from a seed: random obstacles and mazes."""
from __future__ import annotations

import numpy as np

from .occupancy import MapError, OccupancyMap

__all__ = ["random_map", "maze_map"]


def random_map(height: int, width: int, density: float, seed: int, resolution_m: float = 1.0) -> OccupancyMap:
    """Single-pixel random obstacles: ``numpy.random.default_rng(seed).random((height, width)) <
    density`` (the MovingAI "random" maps' recipe, e.g. 512 x 512 at 20 %)."""
    _check_generated(height, width, seed)
    if not 0.0 <= float(density) < 1.0:
        raise MapError(f"random_map: density must be in [0, 1), got {density!r}")
    occ = np.random.default_rng(int(seed)).random((int(height), int(width))) < float(density)
    return OccupancyMap(occ, resolution_m=resolution_m, source=f"random-{height}x{width}-{density:g}-seed{seed}")


def maze_map(height: int, width: int, corridor: int, seed: int, wall: int = 1, resolution_m: float = 1.0) -> OccupancyMap:
    """A perfect maze (one path between any two cells; randomised depth-first carving, the
    "recursive backtracker") of ``corridor``-pixel corridors and ``wall``-pixel walls, from ``seed``.

    Cells are ``corridor`` x ``corridor`` squares on a pitch of ``corridor + wall`` pixels; the
    border is wall, and pixels beyond the last whole cell stay blocked.
    """
    _check_generated(height, width, seed)
    for name, v in (("corridor", corridor), ("wall", wall)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise MapError(f"maze_map: {name} must be an integer >= 1, got {v!r}")
    pitch = corridor + wall
    ny, nx = (height - wall) // pitch, (width - wall) // pitch
    if ny < 1 or nx < 1:
        raise MapError(f"maze_map: a {width} x {height} map holds no {corridor}-pixel cell with {wall}-pixel walls")
    rng = np.random.default_rng(int(seed))
    occ = np.ones((height, width), bool)

    def carve(cy, cx, dy=0, dx=0):  # the cell, and the wall towards the cell at (cy + dy, cx + dx)
        y0, x0 = wall + cy * pitch, wall + cx * pitch
        occ[y0:y0 + corridor, x0:x0 + corridor] = False
        if dy or dx:
            ys = slice(y0 + corridor, y0 + pitch) if dy > 0 else (slice(y0 - wall, y0) if dy < 0 else slice(y0, y0 + corridor))
            xs = slice(x0 + corridor, x0 + pitch) if dx > 0 else (slice(x0 - wall, x0) if dx < 0 else slice(x0, x0 + corridor))
            occ[ys, xs] = False

    seen = np.zeros((ny, nx), bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    carve(0, 0)
    while stack:
        cy, cx = stack[-1]
        nbrs = [(cy + dy, cx + dx, dy, dx) for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= cy + dy < ny and 0 <= cx + dx < nx and not seen[cy + dy, cx + dx]]
        if not nbrs:
            stack.pop()
            continue
        y, x, dy, dx = nbrs[rng.integers(len(nbrs))]
        carve(cy, cx, dy, dx)
        carve(y, x)
        seen[y, x] = True
        stack.append((y, x))
    return OccupancyMap(occ, resolution_m=resolution_m, source=f"maze-{height}x{width}-c{corridor}-w{wall}-seed{seed}")


def _check_generated(height, width, seed):
    for name, v in (("height", height), ("width", width)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 65536:
            raise MapError(f"generated map: {name} must be an integer in [1, 65536], got {v!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 63:
        raise MapError(f"generated map: seed must be an integer in [0, 2**63), got {seed!r}")
