"""Generated maps, reproducible from a seed: random obstacles, mazes and office floors."""
from __future__ import annotations

import numpy as np

from .occupancy import MapError, OccupancyMap

__all__ = ["random_map", "maze_map", "office_map"]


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


def office_map(height: int, width: int, seed: int, *, resolution_m: float = 0.05, room_m: float = 6.0,
               door_m: float = 0.8, wall_m: float = 0.15, clutter: float = 0.04, loops: float = 0.25) -> OccupancyMap:
    """An office floor: rooms split off by walls with a door in each, some extra doors, and furniture.

    The floor (inside a one-wall border) is cut recursively (a binary space partition: the longer
    side of a region is split at a random point in its middle half) until no region is longer than
    ``room_m`` metres a side; every cut is a ``wall_m`` wall with one ``door_m`` door, so every room
    reaches every other (a tree of doors), and each wall gets a second door with probability
    ``loops`` (cycles, as corridors give). Then rectangular furniture of 0.4-1.6 m covers about
    ``clutter`` of each room's area, kept ``door_m`` away from every door and from the walls' door
    sides. ``resolution_m`` metres per pixel (default 5 cm, a ROS map's usual resolution).
    """
    _check_generated(height, width, seed)
    for name, v, lo in (("resolution_m", resolution_m, 1e-4), ("room_m", room_m, 0.5), ("door_m", door_m, 0.0),
                        ("wall_m", wall_m, 0.0)):
        if not np.isfinite(v) or v < lo:
            raise MapError(f"office_map: {name} must be a number >= {lo:g}, got {v!r}")
    for name, v in (("clutter", clutter), ("loops", loops)):
        if not 0.0 <= float(v) <= 1.0:
            raise MapError(f"office_map: {name} must be in [0, 1], got {v!r}")
    px = lambda metres: max(1, int(round(metres / resolution_m)))  # noqa: E731
    room, door, wall = px(room_m), px(door_m), px(wall_m)
    if min(height, width) < 2 * wall + 2 * door:
        raise MapError(f"office_map: a {width} x {height} px map is too small for {door_m:g} m doors "
                       f"at {resolution_m:g} m per pixel")
    rng = np.random.default_rng(int(seed))
    occ = np.zeros((height, width), bool)
    occ[:wall], occ[-wall:], occ[:, :wall], occ[:, -wall:] = True, True, True, True
    keep_free = np.zeros((height, width), bool)  # the doors and their approaches: no furniture
    rooms = []
    todo = [(wall, wall, height - wall, width - wall)]  # y0, x0, y1, x1 (exclusive) of free regions
    while todo:
        y0, x0, y1, x1 = todo.pop()
        h, w = y1 - y0, x1 - x0
        vertical = w >= h  # cut across the longer side
        span = w if vertical else h
        if span <= room or span < 2 * door + wall + 2:
            rooms.append((y0, x0, y1, x1))
            continue
        for _ in range(32):  # the wall's first pixel, from the region's start; not across an earlier door's approach
            at = int(rng.integers(span // 4, 3 * span // 4 - wall + 1))
            band = keep_free[y0:y1, x0 + at:x0 + at + wall] if vertical else keep_free[y0 + at:y0 + at + wall, x0:x1]
            if not band.any():
                break
        else:
            rooms.append((y0, x0, y1, x1))
            continue
        other = h if vertical else w  # the wall's length
        n_doors = 1 + int(rng.random() < loops and other >= 3 * door)
        doors = rng.choice(max(1, other - door), size=n_doors, replace=False) if other > door else [0]
        if vertical:
            occ[y0:y1, x0 + at:x0 + at + wall] = True
            for d in doors:
                occ[y0 + d:y0 + d + door, x0 + at:x0 + at + wall] = False
                keep_free[max(0, y0 + d - door):y0 + d + 2 * door, max(0, x0 + at - door):x0 + at + wall + door] = True
            todo += [(y0, x0, y1, x0 + at), (y0, x0 + at + wall, y1, x1)]
        else:
            occ[y0 + at:y0 + at + wall, x0:x1] = True
            for d in doors:
                occ[y0 + at:y0 + at + wall, x0 + d:x0 + d + door] = False
                keep_free[max(0, y0 + at - door):y0 + at + wall + door, max(0, x0 + d - door):x0 + d + 2 * door] = True
            todo += [(y0, x0, y0 + at, x1), (y0 + at + wall, x0, y1, x1)]
    lo, hi = px(0.4), px(1.6)
    for y0, x0, y1, x1 in rooms:  # furniture: rectangles until about `clutter` of the room is covered
        area, covered = (y1 - y0) * (x1 - x0), 0
        for _ in range(64):
            if covered >= clutter * area:
                break
            fh, fw = (int(v) for v in rng.integers(lo, hi + 1, size=2))
            if fh >= y1 - y0 or fw >= x1 - x0:
                continue
            fy, fx = int(rng.integers(y0, y1 - fh + 1)), int(rng.integers(x0, x1 - fw + 1))
            if keep_free[fy:fy + fh, fx:fx + fw].any():
                continue
            occ[fy:fy + fh, fx:fx + fw] = True
            covered += fh * fw
    return OccupancyMap(occ, resolution_m=float(resolution_m),
                        source=f"office-{height}x{width}-r{resolution_m:g}-seed{seed}")


def _check_generated(height, width, seed):
    for name, v in (("height", height), ("width", width)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 65536:
            raise MapError(f"generated map: {name} must be an integer in [1, 65536], got {v!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 63:
        raise MapError(f"generated map: seed must be an integer in [0, 2**63), got {seed!r}")
