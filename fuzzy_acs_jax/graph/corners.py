"""``nodes="corners"``: the convex corners of the obstacles, where a shortest any-angle path bends.

A shortest any-angle path bends only at convex obstacle corners, and only tautly: its line at a
corner leaves the corner's blocked square on one side (the visibility-graph argument,
Lozano-Perez and Wesley 1979, "An algorithm for planning collision-free paths among polyhedral
obstacles", CACM 22(10)). :func:`convex_corner_masks` finds them on a pixel map (also the
any-angle refinement's candidates, ``exact.visibility``), :func:`_taut` is the tangency test the
corner nodes' moves pass, :func:`corner_map` keeps the corner nodes a margin off the obstacles.
"""
from __future__ import annotations

import functools

import numpy as np

__all__ = ["DIAGONALS", "convex_corner_masks", "convex_corners", "corner_map", "corner_margin", "CORNER_MARGIN"]


#: The four diagonal directions (sx, sy) of :func:`convex_corner_masks`, in their order.
DIAGONALS = ((-1, -1), (-1, 1), (1, -1), (1, 1))


def convex_corner_masks(blocked: np.ndarray) -> dict:
    """{(sx, sy): bool [H, W]} for each diagonal direction: the free pixels p whose diagonal
    neighbour p - (sx, sy) is blocked while the two pixels beside both (p - (sx, 0), p - (0, sy))
    are free: that blocked pixel has a convex corner towards (sx, sy), and p touches it. Pixels
    off the map are neither free nor corners. A shortest any-angle path bends only at convex
    obstacle corners (the visibility-graph argument, Lozano-Perez and Wesley 1979)."""
    free = ~np.asarray(blocked, bool)
    h, w = free.shape
    p = np.pad(free, 1, constant_values=False)
    out = {}
    for sx, sy in DIAGONALS:
        diag, side_x, side_y = (p[1 - sy:1 - sy + h, 1 - sx:1 - sx + w], p[1:1 + h, 1 - sx:1 - sx + w],
                                p[1 - sy:1 - sy + h, 1:1 + w])
        # the diagonal pixel must be on the map and blocked: with both sides free it is (a side
        # off the map is not free)
        out[(sx, sy)] = free & ~diag & side_x & side_y
    return out


def _corner_sides(inflated: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """int8 [m]: which convex obstacle corners the pixels ``xy`` (int [m, 2] (x, y)) touch
    (:func:`convex_corner_masks`): bit 0 a corner towards (sx, sy) with sx sy > 0, bit 1 one with
    sx sy < 0 (0 = no convex corner)."""
    x, y = np.asarray(xy, np.int64).reshape(-1, 2).T
    bits = np.zeros(len(x), np.int8)
    for (sx, sy), mask in convex_corner_masks(inflated).items():
        bits |= np.where(mask[y, x], np.int8(1 if sx * sy > 0 else 2), np.int8(0))
    return bits


def _taut(sides: np.ndarray, deltas: np.ndarray) -> np.ndarray:
    """bool [m]: the moves ``deltas`` (int [m, 2]) are tangent at their end whose corner sides are
    ``sides`` (:func:`_corner_sides`, [m]): the line along a move leaves both edges of the
    corner's blocked square on one side (dx dy sx sy <= 0 for a corner towards (sx, sy)), the only
    way a shortest path passes a corner (it bends around it, Lozano-Perez and Wesley 1979). Not a
    corner (0), or an axis-parallel move: tangent."""
    dd = np.sign(deltas[:, 0] * deltas[:, 1])
    return (sides == 0) | (dd == 0) | ((dd > 0) & ((sides & 2) > 0)) | ((dd < 0) & ((sides & 1) > 0))


def convex_corners(inflated: np.ndarray) -> np.ndarray:
    """int64 [m, 2] (x, y), row-major: the free pixels that touch a convex corner of the blocked
    pixels (``nodes="corners"``; :func:`convex_corner_masks`)."""
    masks = convex_corner_masks(inflated).values()
    ys, xs = np.nonzero(functools.reduce(np.logical_or, masks))
    return np.stack([xs, ys], axis=1).astype(np.int64)


#: ``nodes="corners"``: the corner nodes keep this fraction of the robot radius (rounded, px) off
#: the inflated obstacles (the corners of the map inflated that much further), so that a robot
#: following the path does not graze them; 0 for a point robot (the exact any-angle corners).
CORNER_MARGIN = 0.5


def corner_margin(robot_radius: float) -> int:
    """The corner nodes' margin beyond the robot radius, px (:data:`CORNER_MARGIN`)."""
    return int(round(CORNER_MARGIN * float(robot_radius)))


def corner_map(inflated: np.ndarray, margin: int) -> np.ndarray:
    """bool [H, W]: the map whose convex corners are the corner nodes: ``inflated`` grown by a disc
    of ``margin`` px (itself for 0)."""
    if margin <= 0:
        return inflated
    from scipy import ndimage

    r = np.arange(-margin, margin + 1)
    disc = r[:, None] ** 2 + r[None, :] ** 2 <= margin * margin
    return ndimage.binary_dilation(inflated, structure=disc) | inflated


def _corner_pixels(inflated: np.ndarray, spacing: int, margin: int = 0, avoid=()):
    """``nodes="corners"``: (pixels, int8 sides): the convex corners of :func:`corner_map` that are
    not lattice points nor in ``avoid`` (the start's and goal's pixels), row-major, and their corner
    sides (:func:`_corner_sides` on that map)."""
    grown = corner_map(inflated, margin)
    corners = convex_corners(grown)
    avoid = set(avoid)
    keep = ((corners[:, 0] % spacing != 0) | (corners[:, 1] % spacing != 0)) & np.array(
        [p not in avoid for p in map(tuple, corners.tolist())], dtype=bool).reshape(-1)
    corners = corners[keep]
    return [tuple(p) for p in corners.tolist()], _corner_sides(grown, corners)


