"""Lattice settings derived from the map when not given, and what a build will need (before it runs).

The built-in map keeps the thesis's lattice (spacing 10 px, radius 150 px, the plain lattice).
Any other map gets (:func:`derived_settings`):

* spacing = the largest of 1, the robot radius (px, rounded: the thesis's spacing is its robot
  radius) and ceil(sqrt(free pixels / :data:`TARGET_NODES`)) (so the lattice has at most about
  that many nodes, whatever the map's size);
* radius = :data:`RADIUS_SPACINGS` x spacing (a stencil of about 200 moves a node);
* nodes = ``"corners"`` where the map's obstacles have few convex corners (at most
  :data:`CORNER_FRACTION` of its free pixels: office floors, warehouses),
  with a lattice :data:`CORNER_COARSEN` times coarser (the radius stays): the ants walk from
  corner to corner, about as many moves as the path has bends; else ``"connected"`` (scattered
  clutter, where every pixel is a corner): the lattice plus extra nodes wherever it misses a
  passage. Both add nodes wherever the graph misses a passage the free space has, so the default
  command finds a path whenever the free space joins start and goal.

:func:`estimate` gives the nodes, slots and memory a build with given settings needs, from the
map's size and free fraction alone (nothing is built), for the refusal past ``memory_gb``.
"""
from __future__ import annotations

import math
import os

import numpy as np

from .. import maps as maps_lib
from .corners import convex_corners
from .geometry import stencil_offsets
from .types import NODE_SETS, ProblemError

__all__ = ["NODE_CHOICES", "TARGET_NODES", "RADIUS_SPACINGS", "CORNER_FRACTION", "CORNER_COARSEN", "BUILTIN_SETTINGS",
           "derived_settings", "estimate",
           "default_memory_gb", "check_memory"]

#: The node sets a planner takes: :data:`types.NODE_SETS` and ``"auto"`` (chosen from the map).
NODE_CHOICES = NODE_SETS + ("auto",)
#: A derived spacing keeps the free lattice points below about this many.
TARGET_NODES = 60_000
#: A derived radius is this many spacings.
RADIUS_SPACINGS = 8
#: The built-in map's lattice (the thesis's).
BUILTIN_SETTINGS = {"spacing": 10, "radius": 150.0, "nodes": "lattice"}
#: ``nodes="auto"`` takes ``"corners"`` when the map's convex obstacle corners are at most this
#: fraction of its free pixels (measured: office and warehouse floors 0.0015-0.0025; a maze of 8 px
#: corridors 0.0095 and a city map 0.011 stay ``"connected"``: on bench_scale's maze the corner
#: graph's ants took 31 s against 13 s, backtracking out of its dead ends; 20 % random clutter 0.4).
CORNER_FRACTION = 0.005
#: ``"corners"`` (derived): the lattice is this many times coarser than ``"connected"``'s, with the same radius.
CORNER_COARSEN = 2
#: Bytes per (lattice node x stencil offset) of a build: the full layout's targets and flags, the
#: compact tables, the colony's arrays (measured on random and maze maps, rounded up).
BYTES_PER_SLOT = 40
#: Bytes per map pixel: distance field, inflated map, wavefront, EDT scratch; ``"connected"`` and
#: ``"bridged"`` add the free-space labels and the free pixels' graph.
BYTES_PER_PIXEL = {"lattice": 40, "connected": 240, "bridged": 240, "corners": 240}


def derived_settings(occupancy: maps_lib.OccupancyMap, robot_radius: float, spacing=None, radius=None,
                     nodes="auto", builtin: bool = False) -> tuple[int, float, str, dict]:
    """(spacing, radius, nodes, chosen): the given values, the missing ones derived (module
    docstring); ``chosen`` names the derived ones (for the summary line; empty on the built-in
    map, whose defaults are the thesis's)."""
    chosen = {}
    if builtin:
        defaults = dict(BUILTIN_SETTINGS)
    else:
        free = int(np.count_nonzero(~occupancy.occupied))
        s = max(1, int(round(float(robot_radius))), math.ceil(math.sqrt(max(free, 1) / TARGET_NODES)))
        node_set = nodes
        if nodes == "auto":  # the raw map's corners: a cheap proxy (inflating only rounds them)
            node_set = "corners" if len(convex_corners(occupancy.occupied)) <= CORNER_FRACTION * free else "connected"
        coarse = CORNER_COARSEN if node_set == "corners" else 1
        given = spacing if isinstance(spacing, (int, np.integer)) and not isinstance(spacing, bool) and spacing >= 1 \
            else s * coarse
        defaults = {"spacing": s * coarse, "radius": float(RADIUS_SPACINGS * given // coarse), "nodes": node_set}
    if spacing is None:
        spacing = chosen["spacing"] = defaults["spacing"]
    if radius is None:
        radius = chosen["radius"] = defaults["radius"]
    if nodes == "auto":
        nodes = chosen["nodes"] = defaults["nodes"]
    return spacing, radius, nodes, ({} if builtin else chosen)


def estimate(occupancy: maps_lib.OccupancyMap, spacing: int, radius: float, nodes: str) -> dict:
    """What a build needs, from the map's size and free fraction (nothing is built): ``n_nodes``
    (free lattice points), ``n_slots`` (the full layout's stencil), ``gb`` (peak memory)."""
    h, w = occupancy.occupied.shape
    free = float(np.count_nonzero(~occupancy.occupied[::spacing, ::spacing]))
    n_off = len(stencil_offsets(spacing, radius + spacing, include_zero=True))
    if nodes == "corners":  # inflating rounds a corner into a few: about 4 per raw corner
        free += 4.0 * len(convex_corners(occupancy.occupied))
    gb = (free * n_off * BYTES_PER_SLOT + h * w * BYTES_PER_PIXEL.get(nodes, 240)) / 2 ** 30
    return {"n_nodes": int(free), "n_slots": n_off, "gb": gb}


def default_memory_gb() -> float:
    """Half the machine's physical memory, GB (8 where it cannot be read)."""
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 30
    except (ValueError, OSError, AttributeError):
        return 8.0


def check_memory(occupancy: maps_lib.OccupancyMap, spacing: int, radius: float, nodes: str,
                 memory_gb: float | None) -> dict:
    """:func:`estimate`, or a one-line ProblemError naming the settings to change when it is over
    ``memory_gb`` (default :func:`default_memory_gb`)."""
    budget = default_memory_gb() if memory_gb is None else float(memory_gb)
    if not (math.isfinite(budget) and budget > 0):
        raise ProblemError(f"memory_gb must be a finite number > 0 (GB), got {memory_gb!r}")
    est = estimate(occupancy, spacing, radius, nodes)
    if est["gb"] > budget:
        raise ProblemError(
            f"planning on map {occupancy.source!r} ({occupancy.width} x {occupancy.height} px) at spacing {spacing} px, "
            f"radius {radius:g} px, nodes {nodes!r} needs about {est['gb']:.1f} GB ({est['n_nodes']} nodes x "
            f"{est['n_slots']} stencil slots), over the memory budget of {budget:.1f} GB: raise --spacing, lower "
            f"--radius, or raise --memory-gb")
    return est
