"""Checks on :func:`build_problem`'s settings, start and goal, before anything heavy runs."""
from __future__ import annotations

import math

import numpy as np

from .. import maps as maps_lib
from ..util import check_int, check_range, check_type
from .geometry import check_contact
from .types import NODE_SETS, ProblemError

__all__ = ["check_nodes"]


# ----------------------------------------------------------------------------------------------
# Validation (one way: fuzzy_acs_jax.validation, raising ProblemError)
# ----------------------------------------------------------------------------------------------
_OWNER = "build_problem"


def _real(name: str, value, lo=None, hi=None, lo_open=False) -> float:
    """``value`` as a float, finite and in the range (:func:`util.check_range`)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ProblemError(f"{_OWNER} {name} must be a number, got {value!r}") from None
    check_range(_OWNER, name, v, lo, hi, lo_open=lo_open, error=ProblemError)
    return v


def check_nodes(value, owner: str = _OWNER, error=ProblemError, auto: bool = False) -> str:
    """``value`` if it names a node set (:data:`NODE_SETS`; with ``auto``, also ``"auto"``), else
    ``error`` naming them."""
    allowed = NODE_SETS + (("auto",) if auto else ())
    if not isinstance(value, str) or value not in allowed:
        raise error(f"{owner} nodes must be one of {', '.join(repr(c) for c in allowed)}, got {value!r}")
    return value


def _check_settings(occupancy, spacing, radius, robot_radius, n_rays, ray_range, contact="forbidden",
                    nodes="lattice"):
    """The settings of :func:`build_problem`, checked; returns the numeric ones as (int, float,
    float, int, float), the default ray range filled in."""
    check_contact(contact, _OWNER, error=ProblemError)
    check_nodes(nodes, _OWNER, error=ProblemError)
    check_type(occupancy, maps_lib.OccupancyMap, "occupancy must be an OccupancyMap (see fuzzy_acs_jax.maps)",
               error=ProblemError)
    spacing = check_int(_OWNER, "spacing", spacing, lo=1, error=ProblemError)
    radius = _real("radius", radius, lo=0, lo_open=True)
    if radius < spacing:
        raise ProblemError(f"radius ({radius:g} px) must be >= spacing ({spacing} px), or no lattice move is in reach")
    diagonal = math.hypot(occupancy.width, occupancy.height)
    if radius > diagonal:
        raise ProblemError(f"radius ({radius:g} px) must be <= the map's diagonal ({diagonal:.1f} px, "
                           f"{occupancy.width} x {occupancy.height} px map)")
    robot_radius = _real("robot_radius", robot_radius, lo=0)
    n_rays = check_int(_OWNER, "n_rays", n_rays, lo=8, error=ProblemError)
    ray_range = (max(radius, 75.0) if ray_range is None
                 else _real("ray_range", ray_range, lo=1, hi=max(diagonal, 75.0)))
    return spacing, radius, robot_radius, n_rays, ray_range


def _check_point(name, p, m: maps_lib.OccupancyMap) -> tuple[int, int]:
    """(x, y) as Python ints: integers, on the map and free (before anything heavy is computed)."""
    try:
        ok = p is not None and len(p) == 2
    except TypeError:
        ok = False
    if not ok:
        raise ProblemError(f"{name} must be a pair (x, y) of pixels, got {p!r}")
    # any integer here; the range (the map) is checked below, with its own message
    x = check_int(_OWNER, f"{name} x", p[0], lo=-math.inf, error=ProblemError)
    y = check_int(_OWNER, f"{name} y", p[1], lo=-math.inf, error=ProblemError)
    if not m.inside(x, y):
        raise ProblemError(f"{name} ({x}, {y}) is outside the map {m.source!r} ({m.width} x {m.height} px): "
                           f"allowed x in [0, {m.width - 1}], y in [0, {m.height - 1}]")
    if m.occupied[y, x]:
        raise ProblemError(f"{name} ({x}, {y}) lies inside an obstacle of map {m.source!r}")
    return x, y


def _check_off_edge(name, xy, shape, robot_radius: float) -> None:
    """The point is further than the robot radius from the ring of pixels just outside the map,
    which inflation counts as blocked (``maps.inflate``)."""
    x, y = xy
    h, w = shape
    e = min(x + 1, w - x, y + 1, h - y)
    if e <= robot_radius:
        raise ProblemError(f"{name} ({x}, {y}) is within the robot radius {robot_radius:g} px of the map's edge "
                           f"(off the map counts as blocked: {e} px to the pixels just outside it; need > "
                           f"{robot_radius:g})")


def _check_clear_local(name, xy, occupied, robot_radius: float) -> None:
    """:func:`_check_clear` from the obstacle pixels within the robot radius of the point alone
    (the same verdict and message; no distance field: a 4000 x 4000 map answers at once)."""
    x, y = xy
    r = int(math.floor(robot_radius))
    h, w = occupied.shape
    _check_off_edge(name, xy, (h, w), robot_radius)
    ys, xs = np.nonzero(occupied[max(y - r, 0):y + r + 1, max(x - r, 0):x + r + 1])
    if len(ys) == 0:
        return
    d = float(np.sqrt(((xs + max(x - r, 0) - x) ** 2 + (ys + max(y - r, 0) - y) ** 2).min()).astype(np.float32))
    if d <= robot_radius:
        raise ProblemError(f"{name} ({x}, {y}) is within the robot radius {robot_radius:g} px of an "
                           f"obstacle (its clearance is {d:.2f} px; need > {robot_radius:g})")


def _check_clear(name, xy, inflated, dist, robot_radius) -> None:
    """The point (checked by :func:`_check_point`) is clear of the robot radius."""
    x, y = xy
    if inflated[y, x]:
        _check_off_edge(name, xy, inflated.shape, robot_radius)
        raise ProblemError(f"{name} ({x}, {y}) is within the robot radius {robot_radius:g} px of an "
                           f"obstacle (its clearance is {float(dist[y, x]):.2f} px; need > {robot_radius:g})")
