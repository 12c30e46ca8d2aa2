"""The planning problem: lattice nodes, the feasible moves, and the per-node terms the colony needs.

Stage 2 of the pipeline (map -> problem -> colony -> result), built once per map, start and goal
on the host (NumPy), then handed to the colony as a :class:`MoveGraph` pytree of device arrays.
Thesis, NOTES.md sections 1.2-1.3 (lattice, reachability) and 1.5 (polar histogram rays).

Nodes are the free lattice points, then an off-lattice start and goal, then (``nodes=
"connected"``, :data:`NODE_SETS`) a few off-lattice *extra* nodes where the lattice misses a
narrow passage. Moves use one static stencil of lattice offsets (never an n x n matrix), plus one
column per extra node, tested with the collision rule of
:mod:`geometry` (a move is feasible iff every pixel whose closed square its segment touches is
inside the map and free in the inflated map; with ``contact="allowed"`` the any-angle benchmarks'
rule, which lets it touch blocked squares' edges and corners), then packed into the compact table
``[n_nodes, K]`` every colony array uses. Design and history: ``docs/DESIGN.md ("The planning problem")``.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import maps as maps_lib
from .geometry import (CONTACTS, _cast_rays, _feasible_offsets, _feasible_pairs, _padded_free, check_contact,
                       segment_cells, segment_contacts, segment_feasible, stencil_offsets)
from .validation import check_int, check_range

__all__ = ["ProblemError", "MoveGraph", "Problem", "build_problem", "CONTACTS", "NODE_SETS", "check_contact",
           "check_nodes", "free_components", "segment_cells", "segment_contacts", "segment_feasible", "stencil_offsets",
           "wavefront"]

#: The node sets of :func:`build_problem`, the default first. ``"lattice"``: the free lattice points
#: (and an off-lattice start and goal). ``"connected"``: those plus extra off-lattice nodes on
#: geodesic bridges between the pieces of the lattice's move graph, so that within every connected
#: component of the free space the lattice nodes, the start and the goal are joined (see
#: :func:`build_problem`). ``"bridged"``: those plus, for shorter paths, extra nodes on the short
#: gaps the move graph only goes around (a geodesic spanner, :data:`BRIDGE_STRETCH`).
NODE_SETS = ("lattice", "connected", "bridged")


class ProblemError(ValueError):
    """A planning request that cannot be built; the message names the value and its allowed range."""


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=["xy", "nbr", "step_len", "clearance", "seg_clear", "sector", "rays", "goal_dist", "goal_geo", "goal_cost", "goal_slot",
                 "anchor", "full_slot", "off_index", "extra_col", "start", "goal", "radius", "robot_radius"],
    meta_fields=[],
)
@dataclasses.dataclass(frozen=True)
class MoveGraph:
    """Device arrays of one planning problem (a pytree: vmap over problems of equal shapes works).

    n = number of nodes, K = compact slots per node, n_full = stencil slots + extra nodes + 1 (the
    goal slot), R = stencil half-width in lattice units, n_rays = polar histogram directions.
    """

    xy: jax.Array         # f32[n, 2] node coordinates, pixels (x = column, y = row)
    nbr: jax.Array        # i32[n, K] target node of each feasible move, -1 = padding
    step_len: jax.Array   # f32[n, K] move length, pixels (0 on padding)
    clearance: jax.Array  # f32[n, K] target's robot clearance: distance to the nearest obstacle
                          #           pixel centre minus the robot radius, pixels
    seg_clear: jax.Array  # f32[n, K] the move's own robot clearance: the smallest clearance of the
                          #           pixels its segment touches (supercover), pixels (0 on padding)
    sector: jax.Array     # i32[n, K] polar sector of the move direction at the source node
    rays: jax.Array       # f32[n, n_rays] ray-cast obstacle distance per direction, pixels
    goal_dist: jax.Array  # f32[n] straight-line distance to the goal, pixels
    goal_geo: jax.Array   # f32[n] wavefront (8-connected grid geodesic) distance to the goal, pixels;
                          #        diagonal steps as the contact convention allows (see wavefront)
    goal_cost: jax.Array  # f32[n] exact cost-to-go on this move graph (shortest move-path length to the
                          #        goal), pixels; unreachable: 10 x the largest finite value + 1
    goal_slot: jax.Array  # i32[n] compact slot whose target is the goal, -1 = none
    anchor: jax.Array     # i32[n, 2] lattice coordinates (i, j) of each node (off the lattice: nearest)
    full_slot: jax.Array  # i32[n, n_full] compact slot of each full-layout slot, -1 = infeasible: the
                          #        stencil slots, one column per extra node, the goal slot last
    off_index: jax.Array  # i32[2R+1, 2R+1] stencil index of lattice offset (di+R, dj+R), -1 = none
    extra_col: jax.Array  # i32[n] full-layout column of each extra node (nodes="connected"), -1 = none
    start: jax.Array      # i32[] start node
    goal: jax.Array       # i32[] goal node
    radius: jax.Array     # f32[] reach radius, pixels
    robot_radius: jax.Array  # f32[] robot radius, pixels

    @property
    def n_nodes(self) -> int:
        return self.nbr.shape[0]

    @property
    def n_slots(self) -> int:
        return self.nbr.shape[1]

    def edge_slot(self, a, b):
        """Compact slot of the move a -> b, or -1 when it is not a feasible move. O(1), traceable.

        Lattice targets are found through the stencil (``anchor[b] - anchor[a]``); an extra node
        through its own column (``extra_col[b]``); an off-lattice goal through the last slot. The
        answer is checked against ``nbr``.

        Args:
          a, b: i32[] node indices (b = -1 gives -1).
        """
        n_off = self.full_slot.shape[1] - 1
        half = (self.off_index.shape[0] - 1) // 2
        d = self.anchor[b] - self.anchor[a]
        inside = jnp.all(jnp.abs(d) <= half)
        o = self.off_index[jnp.clip(d[1] + half, 0, 2 * half), jnp.clip(d[0] + half, 0, 2 * half)]
        slot = jnp.where(inside & (o >= 0), self.full_slot[a, jnp.maximum(o, 0)], -1)
        col = self.extra_col[jnp.maximum(b, 0)]
        slot = jnp.where(col >= 0, self.full_slot[a, jnp.maximum(col, 0)], slot)
        goal_slot = self.full_slot[a, n_off]  # >= 0 only for an off-lattice goal in reach
        slot = jnp.where((b == self.goal) & (goal_slot >= 0), goal_slot, slot)
        ok = (slot >= 0) & (b >= 0) & (self.nbr[a, jnp.maximum(slot, 0)] == b)
        return jnp.where(ok, slot, -1)


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """A planning problem on the host: the map, the settings, and the :class:`MoveGraph`.

    Attributes:
      map: the :class:`maps.OccupancyMap` as loaded.
      inflated: bool [H, W], obstacles grown by the robot radius.
      distance: f32 [H, W], distance from each pixel centre to the nearest obstacle pixel centre.
      start_xy, goal_xy: (x, y) pixels.
      spacing, radius, robot_radius: pixels.
      graph: the device arrays.
      n_lattice: number of lattice nodes (the start and goal follow when off the lattice, then
        the extra nodes).
      offsets: int [n_off, 2] the full layout's stencil in lattice units (di, dj) = (dx, dy) / spacing:
        (0, 0) and every offset within radius + spacing (a lattice node's moves use those with
        0 < |o| spacing <= radius).
      contact: the collision rule's contact convention, ``"forbidden"`` or ``"allowed"``
        (:data:`geometry.CONTACTS`); a follower checks the path with the same one.
      nodes: the node set (:data:`NODE_SETS`).
      n_extra: number of extra nodes (``nodes="connected"`` / ``"bridged"``), the last ``n_extra``
        node indices.
      joined: the moves lead from the start to the goal, or the free space itself separates them
        (:func:`free_components`); False means the node set misses a passage the map has (try
        ``nodes="connected"``).
    """

    map: maps_lib.OccupancyMap
    inflated: np.ndarray
    distance: np.ndarray
    start_xy: tuple[int, int]
    goal_xy: tuple[int, int]
    spacing: int
    radius: float
    robot_radius: float
    graph: MoveGraph
    n_lattice: int
    offsets: np.ndarray
    n_rays: int
    contact: str = "forbidden"
    nodes: str = "lattice"
    n_extra: int = 0
    joined: bool = True

    @property
    def n_nodes(self) -> int:
        return self.graph.n_nodes

    @property
    def n_slots(self) -> int:
        return self.graph.n_slots

    @property
    def xy(self) -> np.ndarray:
        return np.asarray(self.graph.xy)

    def straight_line(self) -> float:
        return float(math.hypot(self.goal_xy[0] - self.start_xy[0], self.goal_xy[1] - self.start_xy[1]))

    def summary(self) -> dict:
        """Sizes and settings, JSON-ready; the map size reads width x height (``"379 x 275 px"``)."""
        nbr = np.asarray(self.graph.nbr)
        return {
            "map": self.map.source, "size": f"{self.map.width} x {self.map.height} px",
            "width": self.map.width, "height": self.map.height,
            "start": list(self.start_xy), "goal": list(self.goal_xy), "spacing": self.spacing,
            "radius": self.radius, "robot_radius": self.robot_radius, "contact": self.contact,
            "nodes": self.nodes, "n_nodes": self.n_nodes, "n_extra": self.n_extra, "joined": self.joined,
            "n_stencil": int(len(stencil_offsets(self.spacing, self.radius))), "n_slots": self.n_slots,
            "n_moves": int((nbr >= 0).sum()),
        }


@functools.partial(jax.jit, static_argnames=("contact",))
def wavefront(blocked, goal_xy, contact: str = "forbidden"):
    """f32[H, W]: geodesic distance to the goal on the 8-connected pixel grid of free pixels.

    The navigation function of robot motion planning (Latombe's NF1 with octile costs): straight
    steps cost 1, diagonal steps sqrt(2) and need both side pixels free (no corner cutting, the
    MovingAI rule; exactly when the diagonal move is feasible under ``contact="forbidden"``), or,
    with ``contact="allowed"``, one side pixel free (the diagonal may graze a blocked corner, not
    squeeze between two). ``inf`` where the goal cannot be reached. Computed as a min-plus
    relaxation of the whole grid until nothing changes (rounds = the longest geodesic in pixels).

    Args:
      blocked: bool [H, W] (the inflated map); goal_xy: i32[2] (x, y); contact: static.
    """
    h, w = blocked.shape
    free = jnp.pad(~blocked, 1, constant_values=False)
    d0 = jnp.full((h + 2, w + 2), jnp.inf, jnp.float32).at[goal_xy[1] + 1, goal_xy[0] + 1].set(0.0)
    moves = _wave_moves(free, contact, jnp)

    def body(state):  # one min-plus round: every pixel takes its cheapest neighbour + the step
        d, _, it = state
        new = d
        for dy, dx, ok, cost in moves:
            new = jnp.minimum(new, jnp.where(ok, jnp.roll(d, (dy, dx), axis=(0, 1)) + cost, jnp.inf))
        return new, jnp.any(new < d), it + 1

    d, _, _ = jax.lax.while_loop(lambda s: s[1] & (s[2] < h * w), body, (d0, jnp.bool_(True), 0))
    return d[1:-1, 1:-1]


def _wave_moves(free, contact: str, xp):
    """The wavefront's 8 moves on the padded free mask: (dy, dx, allowed bool[H + 2, W + 2], f32
    cost); ``xp`` is jnp (the jitted relaxation) or np (the host one): the same rule and numbers."""
    moves = []
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if (dy, dx) == (0, 0):
                continue
            ok = free & xp.roll(free, (dy, dx), axis=(0, 1))
            if dy != 0 and dx != 0:
                side_a, side_b = xp.roll(free, (dy, 0), axis=(0, 1)), xp.roll(free, (0, dx), axis=(0, 1))
                ok = ok & ((side_a & side_b) if contact == "forbidden" else (side_a | side_b))
            moves.append((dy, dx, ok, np.float32(1.0 if dy == 0 or dx == 0 else math.sqrt(2.0))))
    return moves


def _wavefront_host(blocked, goal_xy, contact: str = "forbidden") -> np.ndarray:
    """:func:`wavefront` in NumPy f32 with the same bits, by a frontier (label-correcting) search:
    each round only the pixels whose distance fell in the last one push ``d + step`` to their
    neighbours (the moves of :func:`_wave_moves`), until none falls.

    Why the same bits: both compute, for every pixel, the minimum over grid paths from the goal of
    the path's f32 sum taken step by step from the goal (the relaxation after k rounds holds that
    minimum over paths of at most k steps, because ``fl(x + c)`` is monotone in x; a
    label-correcting search ends with ``d(p) <= fl(d(q) + c)`` on every move, which by induction
    along any path gives ``d <=`` that minimum, and every label is some path's sum). The work is
    the moves out of changed pixels, not rounds x the whole grid: the built-in map's 104 K pixels
    take 0.02 s here against 0.25 s for the jitted relaxation (its trace, its load from the cache
    and 400 whole-grid rounds; issue 10's start-up); tested equal to :func:`wavefront` on random
    maps and a maze, both contacts (and by hand on the built-in map)."""
    h, w = blocked.shape
    free = np.pad(~np.asarray(blocked, bool), 1, constant_values=False)
    width = w + 2
    d = np.full(free.size, np.inf, np.float32)
    goal = (int(goal_xy[1]) + 1) * width + int(goal_xy[0]) + 1
    d[goal] = 0.0
    # a pixel p pulls from q = p - (dy, dx) where ``ok[p]`` (the np.roll of :func:`wavefront`); pushed
    # from q it reaches q + (dy, dx). The blocked border keeps every push on the grid.
    pushes = [(dy * width + dx, ok.ravel(), cost) for dy, dx, ok, cost in _wave_moves(free, contact, np)]
    active = np.array([goal], dtype=np.int64)
    while active.size:
        targets, values = [], []
        for off, ok, cost in pushes:
            t = active + off
            keep = ok[t]
            targets.append(t[keep])
            values.append(d[active[keep]] + cost)
        t, v = np.concatenate(targets), np.concatenate(values)
        before = d[t]
        np.minimum.at(d, t, v)
        active = np.unique(t[d[t] < before])
    return d.reshape(free.shape)[1:-1, 1:-1]


def hops_from(nbr: np.ndarray, source: int) -> np.ndarray:
    """int64 [n]: the fewest moves of the compact table ``nbr`` ([n, K], -1 = padding) from node
    ``source`` to every node (-1 = unreachable); a breadth-first search on the host, one frontier
    at a time."""
    nbr = np.asarray(nbr)
    hops = np.full(len(nbr), -1, dtype=np.int64)
    hops[source] = 0
    frontier, depth = np.array([source], dtype=np.int64), 0
    while frontier.size:
        depth += 1
        nxt = nbr[frontier].ravel()
        nxt = np.unique(nxt[nxt >= 0])
        frontier = nxt[hops[nxt] < 0]
        hops[frontier] = depth
    return hops


# ----------------------------------------------------------------------------------------------
# Validation (one way: fuzzy_acs_jax.validation, raising ProblemError)
# ----------------------------------------------------------------------------------------------
_OWNER = "build_problem"


def _real(name: str, value, lo=None, hi=None, lo_open=False) -> float:
    """``value`` as a float, finite and in the range (:func:`validation.check_range`)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ProblemError(f"{_OWNER} {name} must be a number, got {value!r}") from None
    check_range(_OWNER, name, v, lo, hi, lo_open=lo_open, error=ProblemError)
    return v


def check_nodes(value, owner: str = _OWNER, error=ProblemError) -> str:
    """``value`` if it names a node set (:data:`NODE_SETS`), else ``error`` naming them."""
    if not isinstance(value, str) or value not in NODE_SETS:
        raise error(f"{owner} nodes must be one of {', '.join(repr(c) for c in NODE_SETS)}, got {value!r}")
    return value


def _check_settings(occupancy, spacing, radius, robot_radius, n_rays, ray_range, contact="forbidden",
                    nodes="lattice"):
    """The settings of :func:`build_problem`, checked; returns the numeric ones as (int, float,
    float, int, float), the default ray range filled in."""
    check_contact(contact, _OWNER, error=ProblemError)
    check_nodes(nodes, _OWNER, error=ProblemError)
    if not isinstance(occupancy, maps_lib.OccupancyMap):
        raise ProblemError(f"occupancy must be an OccupancyMap (see fuzzy_acs_jax.maps), got {type(occupancy)}")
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


def _check_point(name, p, m: maps_lib.OccupancyMap, inflated, dist, robot_radius) -> tuple[int, int]:
    """(x, y) as Python ints: integers, on the map, free and clear of the robot radius."""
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
    if inflated[y, x]:
        raise ProblemError(f"{name} ({x}, {y}) is within the robot radius {robot_radius:g} px of an "
                           f"obstacle (its clearance is {float(dist[y, x]):.2f} px; need > {robot_radius:g})")
    return x, y


# ----------------------------------------------------------------------------------------------
# Building: nodes -> stencil -> moves -> compact table -> node terms
# ----------------------------------------------------------------------------------------------
class _Nodes(NamedTuple):
    """The nodes of one problem. n = n_lat + (start off the lattice) + (goal off the lattice) + n_extra."""

    xy: np.ndarray         # int64 [n, 2] pixels: lattice nodes row-major, then off-lattice start, goal, extras
    anchor: np.ndarray     # int64 [n, 2] nearest lattice coordinates (i, j) = rint(xy / spacing)
    lat_index: np.ndarray  # int64 [ceil(H / s), ceil(W / s)] node of lattice point (j, i), -1 = blocked
    n_lat: int
    start: int
    goal: int
    n_extra: int = 0       # extra nodes (nodes="connected"): the last n_extra rows


def _nodes(inflated: np.ndarray, spacing: int, start_xy, goal_xy) -> _Nodes:
    """The free lattice points of ``inflated`` (bool [H, W]), then the start and the goal when
    they are not lattice points themselves."""
    h, w = inflated.shape
    ly, lx = np.nonzero(~inflated[::spacing, ::spacing])
    lat = np.stack([lx * spacing, ly * spacing], axis=1).astype(np.int64)  # [n_lat, 2] pixels
    n_lat = len(lat)
    lat_index = -np.ones((math.ceil(h / spacing), math.ceil(w / spacing)), dtype=np.int64)
    lat_index[ly, lx] = np.arange(n_lat)

    def node_of(x, y):
        if x % spacing == 0 and y % spacing == 0:
            return int(lat_index[y // spacing, x // spacing])
        return -1

    xy = [lat]
    start = node_of(*start_xy)
    if start < 0:
        start = n_lat + len(xy) - 1
        xy.append(np.array([start_xy]))
    goal = node_of(*goal_xy)
    if goal < 0:
        goal = n_lat + len(xy) - 1
        xy.append(np.array([goal_xy]))
    xy = np.concatenate(xy, axis=0)
    anchor = np.rint(xy / spacing).astype(np.int64)
    return _Nodes(xy=xy, anchor=anchor, lat_index=lat_index, n_lat=n_lat, start=start, goal=goal)


class _Stencil(NamedTuple):
    """The full layout's stencil (see :func:`_stencil`). R = floor((radius + spacing) / spacing)."""

    offsets: np.ndarray    # int32 [n_off, 2] lattice offsets (di, dj), (0, 0) first
    in_reach: np.ndarray   # int64 [n_reach] indices of the offsets with 0 < |o| spacing <= radius
    off_index: np.ndarray  # int32 [2R + 1, 2R + 1] index of offset (di, dj) at (dj + R, di + R), -1 = none


def _with_extras(nodes: _Nodes, extra_xy, spacing: int) -> _Nodes:
    """``nodes`` (lattice, start, goal) with the extra nodes ``extra_xy`` (int [m, 2] pixels) appended."""
    extra_xy = np.asarray(extra_xy, dtype=np.int64).reshape(-1, 2)
    base = len(nodes.xy) - nodes.n_extra
    xy = np.concatenate([nodes.xy[:base], extra_xy], axis=0)
    anchor = np.rint(xy / spacing).astype(np.int64)
    return nodes._replace(xy=xy, anchor=anchor, n_extra=len(extra_xy))


def _stencil(spacing: int, radius: float) -> _Stencil:
    """The full layout's stencil: (0, 0) and every offset within ``radius + spacing``.

    It reaches one spacing further than a lattice node's moves so that an off-lattice start finds
    every lattice point within the radius of *itself* through its anchor (its nearest lattice
    point, which may be a candidate too); lattice nodes use only ``in_reach`` (the rest of their
    row is infeasible by construction).
    """
    offsets = stencil_offsets(spacing, radius + spacing, include_zero=True)  # [n_off, 2] lattice units
    d2 = (offsets ** 2).sum(1)
    in_reach = np.nonzero((d2 > 0) & (d2 * spacing ** 2 <= radius * radius + 1e-9))[0]
    half = int(math.floor((radius + spacing) / spacing))
    off_index = -np.ones((2 * half + 1, 2 * half + 1), dtype=np.int32)
    off_index[offsets[:, 1] + half, offsets[:, 0] + half] = np.arange(len(offsets))
    return _Stencil(offsets=offsets, in_reach=in_reach, off_index=off_index)


def _stencil_targets(nodes: _Nodes, offsets: np.ndarray) -> np.ndarray:
    """int64 [n, n_off]: the lattice node at ``anchor + offset`` of every node, -1 = none / blocked."""
    gj, gi = nodes.lat_index.shape
    tgt = nodes.anchor[:, None, :] + offsets[None, :, :]  # [n, n_off, 2] (i, j)
    in_grid = (tgt[..., 0] >= 0) & (tgt[..., 0] < gi) & (tgt[..., 1] >= 0) & (tgt[..., 1] < gj)
    return np.where(in_grid, nodes.lat_index[np.clip(tgt[..., 1], 0, gj - 1), np.clip(tgt[..., 0], 0, gi - 1)], -1)


def _lattice_moves(nodes: _Nodes, stencil: _Stencil, free_pad: np.ndarray, pad: int, spacing: int,
                   contact: str = "forbidden") -> np.ndarray:
    """bool [n_lat, n_reach]: the lattice sources' in-reach moves, one gather per offset
    (translation invariance of the collision rule), before any masking (moves into the start and
    out of the goal included: the collision rule is symmetric)."""
    n_lat, offsets, in_reach = nodes.n_lat, stencil.offsets, stencil.in_reach
    offs = offsets[in_reach]                                                  # [m, 2] lattice units
    tgt = _stencil_targets(nodes._replace(anchor=nodes.anchor[:n_lat]), offs)  # [n_lat, m]
    # Only moves to a free lattice point are tested, and of each pair of opposite offsets only the
    # first: the rule is symmetric (the segment a -> a + d touches the pixels a + d -> a does), so
    # the move a -> a - d is the move (a - d) -> a read off the other column (half the gathers of
    # the build's slowest part; the same table, tested against testing every pair).
    column = {tuple(o): k for k, o in enumerate(offs.tolist())}
    opposite = np.array([column[(-o[0], -o[1])] for o in offs.tolist()])
    first = np.arange(len(offs)) < opposite
    ok = np.zeros(tgt.shape, dtype=bool)
    ok[:, first] = _feasible_offsets(free_pad, pad, nodes.xy[:n_lat], offs[first] * spacing, contact,
                                     mask=tgt[:, first] >= 0)
    back = np.nonzero(~first)[0]
    t = tgt[:, back]
    ok[:, back] = np.where(t >= 0, ok[np.maximum(t, 0), opposite[back][None, :]], False)
    return ok


def _pad_for(radius: float, spacing: int) -> int:
    """The blocked border of the padded map (:func:`geometry._padded_free`): every tested segment
    (at most ``radius`` long, from a pixel at most ``spacing`` from its anchor) stays on it."""
    return int(math.ceil(radius)) + 2 * spacing + 2


def _moves(nodes: _Nodes, stencil: _Stencil, inflated: np.ndarray, spacing: int, radius: float,
           contact: str = "forbidden", lattice_ok: np.ndarray | None = None):
    """Full-layout feasibility of every node's moves: the stencil slots, one column per extra
    node, the goal slot last.

    Lattice sources test their in-reach offsets with one gather per offset; an off-lattice start
    and the extra nodes test their own segments to the lattice points within ``radius`` of
    themselves; every node within reach of an extra node, or of an off-lattice goal, gets it in
    that node's column. The goal has no moves and nothing moves back into the start; no move has
    length 0. ``contact`` is the collision rule's convention (:data:`geometry.CONTACTS`).
    ``lattice_ok``: :func:`_lattice_moves` when already computed.

    Returns:
      full_nbr: int64 [n, n_off + n_extra + 1] target node per slot (-1 = none); full_ok: bool
      [n, n_off + n_extra + 1] the slot is a feasible move.
    """
    xy, n_lat, start, goal = nodes.xy, nodes.n_lat, nodes.start, nodes.goal
    offsets, in_reach = stencil.offsets, stencil.in_reach
    n, n_off, n_ext = len(xy), len(offsets), nodes.n_extra
    e0 = n - n_ext  # the first extra node
    r2 = radius * radius + 1e-9
    pad = _pad_for(radius, spacing)
    free_pad = _padded_free(inflated, pad)

    full_nbr = _stencil_targets(nodes, offsets)
    full_ok = np.zeros((n, n_off + 1), dtype=bool)
    if lattice_ok is None:
        lattice_ok = _lattice_moves(nodes, stencil, free_pad, pad, spacing, contact)
    full_ok[:n_lat, in_reach] = lattice_ok
    if start >= n_lat:  # an off-lattice start: its own segments, within the radius of the start itself
        delta = nodes.anchor[start] * spacing + offsets * spacing - xy[start]  # [n_off, 2] pixels
        cand = ((delta ** 2).sum(1) <= r2) & (full_nbr[start] >= 0)
        full_ok[start, np.nonzero(cand)[0]] = _feasible_offsets(free_pad, pad, xy[start:start + 1], delta[cand],
                                                                contact)[0]
    if n_ext:  # extra sources: likewise, all (extra, offset) pairs in one gather
        delta = (nodes.anchor[e0:, None, :] + offsets[None]) * spacing - xy[e0:, None, :]  # [n_ext, n_off, 2]
        rows, cols = np.nonzero(((delta ** 2).sum(-1) <= r2) & (full_nbr[e0:] >= 0))
        full_ok[e0 + rows, cols] = _feasible_pairs(free_pad, pad, xy[e0 + rows], delta[rows, cols], contact)
    full_nbr = np.concatenate([full_nbr, -np.ones((n, 1), dtype=np.int64)], axis=1)
    if goal >= n_lat:  # the goal slot: every node within reach of an off-lattice goal
        d_goal = xy[goal] - xy  # [n, 2]
        d2 = (d_goal ** 2).sum(1)
        near = np.nonzero((d2 <= r2) & (d2 > 0) & (np.arange(n) != goal))[0]
        near = near[_feasible_pairs(free_pad, pad, xy[near], d_goal[near], contact)]
        full_ok[near, n_off] = True
        full_nbr[near, n_off] = goal
    if n_ext:  # the extra columns, before the goal slot: column n_off + k holds extra node e0 + k
        ext_nbr = np.broadcast_to(np.arange(e0, n, dtype=np.int64), (n, n_ext)).copy()
        ext_ok = np.zeros((n, n_ext), dtype=bool)
        # lattice sources: those in each extra node's own stencil window (the reach is symmetric)
        lat_src = full_nbr[e0:, :n_off]  # [n_ext, n_off]
        kk, cc = np.nonzero(lat_src >= 0)
        src = np.concatenate([lat_src[kk, cc], np.zeros(0, np.int64)])
        ext = kk
        # off-lattice sources (start, goal, extras): all pairs
        off_src = np.arange(n_lat, n)
        ss, kk2 = np.meshgrid(off_src, np.arange(n_ext), indexing="ij")
        src = np.concatenate([src, ss.ravel()])
        ext = np.concatenate([ext, kk2.ravel()])
        delta = xy[e0 + ext] - xy[src]
        d2 = (delta ** 2).sum(1)
        keep = (d2 <= r2) & (d2 > 0) & (src != goal) & (src != e0 + ext)
        src, ext, delta = src[keep], ext[keep], delta[keep]
        ext_ok[src, ext] = _feasible_pairs(free_pad, pad, xy[src], delta, contact)
        full_nbr = np.concatenate([full_nbr[:, :n_off], ext_nbr, full_nbr[:, n_off:]], axis=1)
        full_ok = np.concatenate([full_ok[:, :n_off], ext_ok, full_ok[:, n_off:]], axis=1)
    full_ok[goal] = False  # the goal is terminal
    full_ok &= full_nbr >= 0
    full_ok &= full_nbr != start  # no move back into the start (it is always visited)
    return full_nbr, full_ok


# ----------------------------------------------------------------------------------------------
# nodes="connected": extra nodes on geodesic bridges where the lattice misses a passage
# ----------------------------------------------------------------------------------------------
_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


def free_components(inflated: np.ndarray) -> np.ndarray:
    """int [H, W]: connected components of the free pixels (0 = blocked, 1.. = component).

    4-connected under both contact conventions: a feasible move only touches free pixels, and
    consecutive ones share an edge or (``"allowed"``: at a corner, with one of the two other
    pixels there free, as the corner squeeze is refused; ``"forbidden"``: all four free) a corner
    next to a free pixel that shares an edge with both; conversely two free pixels that share an
    edge are joined by a unit move. So these components are exactly the pieces of the map that
    moves of any length can join.
    """
    from scipy import ndimage

    labels, _ = ndimage.label(~inflated, structure=_CROSS)
    return labels


def _pixel_graph(inflated: np.ndarray, contact: str, diagonal: bool):
    """The free pixels as a graph for the bridges' geodesics: node y * W + x, unit steps of
    length 1 and (``diagonal``) diagonal steps of length sqrt(2) where the collision rule
    allows them (``"forbidden"``: both side pixels free; ``"allowed"``: one), so every step is a
    feasible move. Returns (csr [HW, HW] symmetric, a, b, w: the undirected edges)."""
    from scipy.sparse import csr_matrix

    h, w = inflated.shape
    free = ~inflated
    idx = np.arange(h * w).reshape(h, w)
    parts = []

    def add(mask, ia, ib, length):
        parts.append((ia[mask], ib[mask], np.full(int(mask.sum()), length)))

    add(free[:, :-1] & free[:, 1:], idx[:, :-1], idx[:, 1:], 1.0)
    add(free[:-1, :] & free[1:, :], idx[:-1, :], idx[1:, :], 1.0)
    if diagonal:
        both = contact == "forbidden"
        for ia, ib, sa, sb, ea, eb in (
                (idx[:-1, :-1], idx[1:, 1:], free[:-1, 1:], free[1:, :-1], free[:-1, :-1], free[1:, 1:]),
                (idx[:-1, 1:], idx[1:, :-1], free[:-1, :-1], free[1:, 1:], free[:-1, 1:], free[1:, :-1])):
            side = (sa & sb) if both else (sa | sb)
            add(ea & eb & side, ia, ib, math.sqrt(2.0))
    a = np.concatenate([p[0] for p in parts])
    b = np.concatenate([p[1] for p in parts])
    wt = np.concatenate([p[2] for p in parts])
    graph = csr_matrix((np.concatenate([wt, wt]), (np.concatenate([a, b]), np.concatenate([b, a]))),
                       shape=(h * w, h * w))
    return graph, a, b, wt


def _path_to_root(pred: np.ndarray, p: int) -> list[int]:
    """Pixel ids from ``p`` back to its Dijkstra root (scipy predecessors, -9999 at the root)."""
    out = [int(p)]
    while pred[out[-1]] >= 0:
        out.append(int(pred[out[-1]]))
    return out


def _chain(path: np.ndarray, avoid: set, free_pad: np.ndarray, pad: int, radius: float, contact: str) -> list[int]:
    """Greedy string pulling along a pixel path (int [m + 1, 2] (x, y), every step a feasible
    move): from each waypoint the farthest path pixel that one feasible move within ``radius``
    reaches, until the end. Returns the indices of the interior waypoints (the extra nodes).
    Pixels in ``avoid`` (the start and the goal) are passed over when another pixel is in reach."""
    r2 = radius * radius + 1e-9
    m = len(path) - 1
    window = int(math.ceil(2 * radius)) + 2
    out, i = [], 0
    while True:
        js = np.arange(i + 1, min(m, i + window) + 1)
        d = path[js] - path[i]
        js, d = js[(d ** 2).sum(1) <= r2], d[(d ** 2).sum(1) <= r2]
        ok = js[_feasible_pairs(free_pad, pad, np.repeat(path[i:i + 1], len(js), axis=0), d, contact)]
        # ok holds i + 1 at least (a path step is a feasible move in reach)
        if ok[-1] == m:
            return out
        pick = [j for j in ok[::-1] if tuple(path[j]) not in avoid]
        i = int(pick[0] if pick else ok[-1])
        out.append(i)


def _join_lattice(nodes: _Nodes, stencil: _Stencil, lattice_ok: np.ndarray, inflated: np.ndarray,
                  pixels, free_pad: np.ndarray, pad: int, radius: float, contact: str) -> list[tuple[int, int]]:
    """Extra node pixels that join the pieces of the lattice's move graph inside every free-space
    component.

    Mehlhorn's Steiner-tree construction on the free pixels: one multi-source Dijkstra from all
    lattice nodes gives each free pixel its nearest lattice node (a geodesic Voronoi partition);
    every pixel step between the regions of two different pieces is a candidate bridge (nearest
    node - step - nearest node, its geodesic length); a minimum spanning forest of the pieces over
    the shortest bridge of each pair (Kruskal) picks one bridge per join, and :func:`_chain` puts
    nodes along it. Each piece is joined once, so the count is bounded by (pieces - components)
    x (nodes per bridge)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, dijkstra

    n_lat = nodes.n_lat
    rows = np.repeat(np.arange(n_lat)[:, None], lattice_ok.shape[1], axis=1)[lattice_ok]
    tgt = _stencil_targets(nodes._replace(anchor=nodes.anchor[:n_lat]), stencil.offsets[stencil.in_reach])[lattice_ok]
    # a goal on the lattice is no way through (it has no moves): it is not part of the pieces, and
    # _attach_ends joins it like an off-lattice goal
    member = np.arange(n_lat) != nodes.goal
    through = member[rows] & member[tgt]
    _, piece = connected_components(coo_matrix((np.ones(int(through.sum())), (rows[through], tgt[through])),
                                               shape=(n_lat, n_lat)), directed=False)
    if len(np.unique(piece[member])) < 2:
        return []
    graph, ea, eb, ew = pixels
    w = inflated.shape[1]
    src = np.nonzero(member)[0]
    src_pix = nodes.xy[src, 1] * w + nodes.xy[src, 0]
    dist, pred, source = dijkstra(graph, indices=src_pix, return_predecessors=True, min_only=True)
    node_of_pix = np.full(inflated.size, -1, dtype=np.int64)
    node_of_pix[src_pix] = src
    ok = np.isfinite(dist[ea]) & np.isfinite(dist[eb])
    ea, eb, ew = ea[ok], eb[ok], ew[ok]
    pa, pb = piece[node_of_pix[source[ea]]], piece[node_of_pix[source[eb]]]
    cross = pa != pb
    ea, eb, ew, pa, pb = ea[cross], eb[cross], ew[cross], pa[cross], pb[cross]
    cost = dist[ea] + ew + dist[eb]
    lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
    order = np.lexsort((eb, ea, cost))  # the cheapest bridge first, ties by pixel: deterministic
    parent = np.arange(piece.max() + 1)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    avoid = {tuple(nodes.xy[nodes.start]), tuple(nodes.xy[nodes.goal])}
    extra: dict[tuple[int, int], None] = {}
    for e in order:
        ra, rb = find(lo[e]), find(hi[e])
        if ra == rb:
            continue
        parent[max(ra, rb)] = min(ra, rb)
        ids = _path_to_root(pred, ea[e])[::-1] + _path_to_root(pred, eb[e])
        path = np.stack([np.asarray(ids) % w, np.asarray(ids) // w], axis=1)
        for j in _chain(path, avoid, free_pad, pad, radius, contact):
            extra.setdefault((int(path[j, 0]), int(path[j, 1])), None)
    return list(extra)


def _attach_ends(nodes: _Nodes, full_nbr: np.ndarray, full_ok: np.ndarray, labels: np.ndarray, pixels,
                 free_pad: np.ndarray, pad: int, radius: float, contact: str) -> list[tuple[int, int]]:
    """Extra node pixels that join the start (the goal) to the other nodes of its free-space
    component when it has no move to (from) any of them: a chain along the geodesic to the nearest
    one (the goal (start) when there is no other)."""
    from scipy.sparse.csgraph import dijkstra

    graph = pixels[0]
    n, w = len(nodes.xy), labels.shape[1]
    start, goal = nodes.start, nodes.goal
    comp = labels[nodes.xy[:, 1], nodes.xy[:, 0]]
    others = np.ones(n, dtype=bool)
    others[[start, goal]] = False
    into_goal = np.zeros(n, dtype=bool)
    into_goal[np.nonzero(full_ok & (full_nbr == goal))[0]] = True
    extra: dict[tuple[int, int], None] = {}
    avoid = {tuple(nodes.xy[start]), tuple(nodes.xy[goal])}
    direct = bool(into_goal[start])  # a move start -> goal
    for end, other, has in ((start, goal, (full_ok[start] & (full_nbr[start] != goal)).any()),
                            (goal, start, (into_goal & others).any())):
        targets = np.nonzero(others & (comp == comp[end]))[0]
        if has:
            continue
        if len(targets) == 0:  # nothing else in its component: join the two ends, once
            if direct or comp[other] != comp[end]:
                continue
            targets, direct = np.array([other]), True
        dist, pred = dijkstra(graph, indices=int(nodes.xy[end, 1] * w + nodes.xy[end, 0]), return_predecessors=True)
        pix = nodes.xy[targets, 1] * w + nodes.xy[targets, 0]
        ids = _path_to_root(pred, int(pix[np.argmin(dist[pix])]))[::-1]
        path = np.stack([np.asarray(ids) % w, np.asarray(ids) // w], axis=1)
        for j in _chain(path, avoid, free_pad, pad, radius, contact):
            extra.setdefault((int(path[j, 0]), int(path[j, 1])), None)
    return list(extra)


def _connected_moves(nodes: _Nodes, stencil: _Stencil, inflated: np.ndarray, labels: np.ndarray, spacing: int,
                     radius: float, contact: str, node_set: str = "connected"):
    """``nodes="connected"`` / ``"bridged"``: the extra nodes (:func:`_join_lattice`, then :func:`_attach_ends`) and
    the full-layout moves of the augmented node set. Returns ((full_nbr, full_ok), nodes)."""
    pad = _pad_for(radius, spacing)
    free_pad = _padded_free(inflated, pad)
    lattice_ok = _lattice_moves(nodes, stencil, free_pad, pad, spacing, contact)
    if spacing == 1:  # every free pixel is a node and every unit step a move: nothing to add
        return _moves(nodes, stencil, inflated, spacing, radius, contact, lattice_ok), nodes
    pixels = _pixel_graph(inflated, contact, diagonal=radius * radius >= 2.0)
    extra = _join_lattice(nodes, stencil, lattice_ok, inflated, pixels, free_pad, pad, radius, contact)
    nodes = _with_extras(nodes, extra, spacing)
    full = _moves(nodes, stencil, inflated, spacing, radius, contact, lattice_ok)
    have = set(extra)
    more = [p for p in _attach_ends(nodes, *full, labels, pixels, free_pad, pad, radius, contact) if p not in have]
    if more:
        extra = extra + more
        nodes = _with_extras(nodes, extra, spacing)
        full = _moves(nodes, stencil, inflated, spacing, radius, contact, lattice_ok)
    if node_set == "bridged":
        have = set(map(tuple, nodes.xy.tolist()))
        more = [p for p in _spanner(nodes, *full, inflated, pixels, free_pad, pad, radius, contact) if p not in have]
        if more:
            nodes = _with_extras(nodes, extra + more, spacing)
            full = _moves(nodes, stencil, inflated, spacing, radius, contact, lattice_ok)
    return full, nodes


#: ``nodes="bridged"``: a gap between two nodes is bridged when the move graph's shortest way
#: between them is longer than this many times the geodesic through the gap.
BRIDGE_STRETCH = 1.25


def _spanner(nodes: _Nodes, full_nbr: np.ndarray, full_ok: np.ndarray, inflated: np.ndarray, pixels,
             free_pad: np.ndarray, pad: int, radius: float, contact: str,
             stretch: float = BRIDGE_STRETCH) -> list[tuple[int, int]]:
    """``nodes="bridged"``: extra node pixels on the short gaps the move graph goes around.

    A greedy geodesic spanner over the geodesic Voronoi partition of *all* nodes (one
    multi-source Dijkstra on the free pixels): every two nodes whose regions touch and that no
    move joins are a candidate gap, its length the geodesic nearest node - step - nearest node;
    shortest first, a gap is bridged (a :func:`_chain` along that geodesic) when the graph so far
    (moves, undirected, plus the bridges taken, at their geodesic length) has no way between the
    two nodes within ``stretch`` times the gap. At most one bridge per touching pair: bounded by
    the region adjacencies (planar: fewer than 3 per node)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    graph, ea, eb, ew = pixels
    n, w = len(nodes.xy), inflated.shape[1]
    pix = nodes.xy[:, 1] * w + nodes.xy[:, 0]
    uniq, first = np.unique(pix, return_index=True)  # an extra node may share the start's (goal's) pixel
    node_of_pix = np.full(inflated.size, -1, dtype=np.int64)
    node_of_pix[uniq] = first
    dist, pred, source = dijkstra(graph, indices=uniq, return_predecessors=True, min_only=True)
    ok = np.isfinite(dist[ea]) & np.isfinite(dist[eb])
    ea, eb, ew = ea[ok], eb[ok], ew[ok]
    u, v = node_of_pix[source[ea]], node_of_pix[source[eb]]
    cross = u != v
    ea, eb, ew, u, v = ea[cross], eb[cross], ew[cross], u[cross], v[cross]
    cost = dist[ea] + ew + dist[eb]
    lo, hi = np.minimum(u, v), np.maximum(u, v)
    order = np.lexsort((eb, ea, cost))
    _, keep = np.unique((lo * n + hi)[order], return_index=True)  # the shortest gap of each pair
    order = order[np.sort(keep)]
    rows, cols = np.nonzero(full_ok)
    tgt = full_nbr[rows, cols]
    moved = set(zip(np.minimum(rows, tgt).tolist(), np.maximum(rows, tgt).tolist()))
    order = np.array([e for e in order if (int(lo[e]), int(hi[e])) not in moved], dtype=np.int64)
    if len(order) == 0:
        return []
    length = np.hypot(*(nodes.xy[tgt] - nodes.xy[rows]).T)
    er, ec, el = [rows], [tgt], [length]
    avoid = {tuple(nodes.xy[nodes.start]), tuple(nodes.xy[nodes.goal])}
    extra: dict[tuple[int, int], None] = {}
    moves = None
    for e in order:
        if moves is None:
            r, c = np.concatenate(er), np.concatenate(ec)
            moves = coo_matrix((np.concatenate(el), (r, c)), shape=(n, n)).tocsr()
        limit = stretch * cost[e]
        if dijkstra(moves, directed=False, indices=int(lo[e]), limit=limit)[hi[e]] <= limit:
            continue
        ids = _path_to_root(pred, ea[e])[::-1] + _path_to_root(pred, eb[e])
        path = np.stack([np.asarray(ids) % w, np.asarray(ids) // w], axis=1)
        for j in _chain(path, avoid, free_pad, pad, radius, contact):
            extra.setdefault((int(path[j, 0]), int(path[j, 1])), None)
        er.append(np.array([lo[e]])), ec.append(np.array([hi[e]])), el.append(np.array([cost[e]]))
        moves = None
    return list(extra)


def _host_moves(inflated: np.ndarray, labels: np.ndarray, spacing: int, radius: float, contact: str, node_set: str,
                start_xy, goal_xy):
    """The host part of :func:`build_problem` (checked settings): nodes, stencil and the compact
    move table. Returns (nodes, stencil, nbr, valid, full_slot, extra_col int64 [n])."""
    nodes = _nodes(inflated, spacing, start_xy, goal_xy)
    stencil = _stencil(spacing, radius)
    if node_set == "lattice":
        full = _moves(nodes, stencil, inflated, spacing, radius, contact)
    else:
        full, nodes = _connected_moves(nodes, stencil, inflated, labels, spacing, radius, contact, node_set)
    nbr, valid, full_slot = _compact(*full)
    extra_col = -np.ones(len(nodes.xy), dtype=np.int64)
    extra_col[len(nodes.xy) - nodes.n_extra:] = len(stencil.offsets) + np.arange(nodes.n_extra)
    return nodes, stencil, nbr, valid, full_slot, extra_col


#: K is a multiple of this: the colony's two-level roulette (``ColonyConfig.roulette_block``,
#: default 16) reads each row in blocks of 16 slots, and a row that is already a whole number of
#: blocks needs no per-step pad (a copy of every ant's row). Padding slots are never chosen (nbr -1),
#: so no path, length or choice depends on it.
SLOT_ALIGN = 16


def _compact(full_nbr: np.ndarray, full_ok: np.ndarray):
    """The compact move table: each node's feasible slots packed to the front, in stencil order,
    padded to K = the largest row count rounded up to a multiple of :data:`SLOT_ALIGN`.

    Args:
      full_nbr, full_ok: [n, n_full] from :func:`_moves`.
    Returns:
      nbr: int64 [n, K] target node, -1 = padding; valid: bool [n, K] = nbr >= 0;
      full_slot: int32 [n, n_full] compact slot of each stencil slot, -1 = infeasible.
    """
    n, n_full = full_ok.shape
    k_real = max(int(full_ok.sum(1).max()), 1)
    k_max = -(-k_real // SLOT_ALIGN) * SLOT_ALIGN
    order = np.argsort(~full_ok, axis=1, kind="stable")[:, :k_real]  # stencil slot per compact slot
    valid = np.take_along_axis(full_ok, order, axis=1)
    nbr = np.where(valid, np.take_along_axis(full_nbr, order, axis=1), -1)
    full_slot = -np.ones((n, n_full), dtype=np.int32)
    rows = np.repeat(np.arange(n)[:, None], k_real, axis=1)
    full_slot[rows[valid], order[valid]] = np.nonzero(valid)[1]
    pad = ((0, 0), (0, k_max - k_real))
    return np.pad(nbr, pad, constant_values=-1), np.pad(valid, pad), full_slot


def _segment_clearance(xy, nbr, valid, dist, robot_radius: float):
    """f64 [n, K]: per move, the smallest ``dist - robot_radius`` over the pixels its segment touches
    (:func:`geometry.segment_cells`, both ends included; 0 on padding). Moves are grouped by their
    integer offset, so each offset's cells are listed once."""
    vec = (xy[np.maximum(nbr, 0)] - xy[:, None, :]).astype(np.int64)  # [n, K, 2]
    out = np.zeros(nbr.shape, np.float64)
    rows, cols = np.nonzero(valid)
    if rows.size == 0:
        return out
    d = vec[rows, cols]
    w = dist.shape[1]
    flat = np.ascontiguousarray(dist).ravel()
    base = xy[:, 1].astype(np.int64) * w + xy[:, 0]
    half = int(np.abs(d).max())
    code = (d[:, 0] + half) * (2 * half + 1) + (d[:, 1] + half)        # one integer per offset
    order = np.argsort(code, kind="stable")
    uniq, start = np.unique(code[order], return_index=True)
    for u, lo, hi in zip(uniq, start, np.append(start[1:], len(order))):
        sel = order[lo:hi]
        dx, dy = int(u // (2 * half + 1) - half), int(u % (2 * half + 1) - half)
        cells = segment_cells(dx, dy)                                       # [c, 2] (x, y)
        # the touched pixels lie in the box of the two end pixels, inside the map: no clipping
        out[rows[sel], cols[sel]] = flat[base[rows[sel]][:, None] + (cells[:, 1] * w + cells[:, 0])[None, :]].min(axis=1)
    return np.where(valid, np.minimum(out - robot_radius, 1e6), 0.0)


def _move_terms(xy, nbr, valid, dist, robot_radius: float, n_rays: int):
    """Per compact slot: step length, polar sector at the source, and the target's clearance.

    Args:
      xy: int [n, 2]; nbr, valid: [n, K] from :func:`_compact`; dist: f32 [H, W] distance field.
    Returns:
      step_len f64 [n, K] (0 on padding), sector int64 [n, K], clearance f64 [n, K] (0 on padding).
    """
    vec = xy[np.maximum(nbr, 0)] - xy[:, None, :]  # [n, K, 2]
    step_len = np.where(valid, np.hypot(vec[..., 0], vec[..., 1]), 0.0)
    ang = np.arctan2(vec[..., 1], vec[..., 0])
    sector = np.mod(np.rint(ang / (2 * np.pi / n_rays)).astype(np.int64), n_rays)
    node_clear = dist[xy[:, 1], xy[:, 0]].astype(np.float64) - robot_radius
    node_clear = np.minimum(node_clear, 1e6)  # an obstacle-free map has infinite distance
    clearance = np.where(valid, node_clear[np.maximum(nbr, 0)], 0.0)
    return step_len, sector, clearance


def _goal_terms(xy, wave, goal_xy, nbr, goal_node: int):
    """Per node: straight-line and wavefront distance to the goal, and the compact goal slot.

    Args:
      xy: int [n, 2]; wave: f32 [H, W] the goal's wavefront (:func:`wavefront`); goal_xy: (x, y);
        nbr: [n, K].
    Returns:
      goal_dist f64 [n]; goal_geo f32 [n] (unreachable: 10 x the largest finite value + 1);
      goal_slot int32 [n] (-1 = none).
    """
    gx, gy = goal_xy
    goal_dist = np.hypot(xy[:, 0] - gx, xy[:, 1] - gy)
    geo = wave[xy[:, 1], xy[:, 0]]
    finite = np.isfinite(geo)
    geo = np.where(finite, geo, 10.0 * (geo[finite].max() if finite.any() else 1.0) + 1.0)
    goal_slot = np.full(len(xy), -1, dtype=np.int32)
    rows, cols = np.nonzero(nbr == goal_node)
    goal_slot[rows] = cols
    return goal_dist, geo, goal_slot


@jax.jit
def _cost_to_go(nbr, step_len, goal):
    """f32[n]: the shortest move-path length from every node to ``goal`` (inf = none).

    One reverse min-plus (Bellman-Ford) relaxation on the compact table, as a gather:
    ``d_i <- min(d_i, min_k l_ik + d_nbr[i, k])`` until nothing changes (at most n rounds).
    """
    n = nbr.shape[0]
    valid = nbr >= 0

    def body(state):
        d, _, rounds = state
        through = jnp.where(valid, step_len + d[jnp.maximum(nbr, 0)], jnp.inf)
        new = jnp.minimum(d, through.min(axis=1))
        return new, jnp.any(new < d), rounds + 1

    d0 = jnp.full((n,), jnp.inf, jnp.float32).at[goal].set(0.0)
    d, _, _ = jax.lax.while_loop(lambda s: s[1] & (s[2] <= n), body, (d0, jnp.bool_(True), 0))
    return d


#: tables of at most this many slots (n x K) relax on the host: the same f32 adds and mins as
#: :func:`_cost_to_go`, so the same bits, without tracing and compiling a program for every new
#: table shape (0.2 s each, in every process; issue 10's start-up)
HOST_RELAX_SLOTS = 1 << 20


def _cost_to_go_host(nbr, step_len, goal: int) -> np.ndarray:
    """:func:`_cost_to_go` in NumPy f32 (rounds until nothing changes, at most n)."""
    valid = nbr >= 0
    idx = np.maximum(nbr, 0)
    step = np.asarray(step_len, np.float32)
    d = np.full(len(nbr), np.inf, np.float32)
    d[goal] = 0.0
    for _ in range(len(nbr) + 1):
        new = np.minimum(d, np.where(valid, step + d[idx], np.float32(np.inf)).min(axis=1))
        if not (new < d).any():
            break
        d = new
    return d


def _graph_cost_to_go(nbr, step_len, goal_node: int) -> np.ndarray:
    """The move graph's exact cost-to-go (``goal_metric="graph"``), unreachable as goal_geo."""
    if nbr.size <= HOST_RELAX_SLOTS:
        d = _cost_to_go_host(np.asarray(nbr), step_len, int(goal_node))
    else:
        d = np.asarray(_cost_to_go(jnp.asarray(nbr, jnp.int32), jnp.asarray(step_len, jnp.float32), goal_node))
    finite = np.isfinite(d)
    return np.where(finite, d, 10.0 * (d[finite].max() if finite.any() else 1.0) + 1.0)


def _reaches(nbr: np.ndarray, a: int, b: int) -> bool:
    """Whether moves of the compact table ``nbr`` lead from node ``a`` to node ``b`` (:func:`hops_from`)."""
    return bool(hops_from(nbr, a)[b] >= 0)


def _rays(occupied, xy, n_rays: int, ray_range: float) -> jax.Array:
    """f32 [n, n_rays]: obstacle distance per direction from every node, on the *uninflated* map."""
    rpad = int(math.ceil(ray_range)) + 2
    blocked_pad = ~_padded_free(occupied, rpad)
    return _cast_rays(_device(blocked_pad, bool), rpad, _device(xy, np.int32), n_rays=n_rays, ray_range=float(ray_range))


def _device(a, dtype) -> jax.Array:
    """``a`` as a device array of ``dtype``, converted on the host (``jnp.asarray`` would compile a
    staging or conversion program for every new shape: ~10 ms each in every process)."""
    return jax.device_put(np.asarray(a, dtype))


def build_problem(
    occupancy: maps_lib.OccupancyMap,
    start,
    goal,
    *,
    spacing: int = 10,
    radius: float = 150.0,
    robot_radius: float = 10.0,
    n_rays: int = 72,
    ray_range: float | None = None,
    contact: str = "forbidden",
    nodes: str = "lattice",
) -> Problem:
    """Builds the lattice, the stencil, the feasible moves and the polar rays for one request.

    Args:
      occupancy: the map (``maps.load_map`` / ``maps.from_array``).
      start, goal: (x, y) pixels, integers (x = column, y = row from the top).
      spacing: lattice spacing, integer px > 0 (thesis: 10).
      radius: reach radius, px, >= spacing (thesis: 150).
      robot_radius: px >= 0; obstacles are inflated by it (thesis robot: 20 cm = 10 px).
      n_rays: polar histogram directions over the full circle, an integer >= 8.
      ray_range: how far rays look, px (default: the radius, at least 75 px, the thesis's d_th).
      contact: the collision rule's contact convention. ``"forbidden"`` (default): a move may not
        touch a blocked pixel's closed square (a zero-clearance contact is a collision).
        ``"allowed"``: the GPPC any-angle benchmarks' rule (Anya, Theta*): a move may touch blocked
        squares' edges and corners, but not cross a blocked square's interior, pass between two
        diagonally touching blocked squares, or run along an edge they share
        (``docs/DESIGN.md``, "Contact conventions").
      nodes: the node set (:data:`NODE_SETS`). ``"lattice"`` (default): the free lattice points,
        and the start and goal when they are off the lattice. ``"connected"``: those plus extra
        off-lattice nodes where the lattice misses a narrow passage (a one-cell door at spacing
        2-4 has no lattice point in or near it): within every connected component of the free
        space (:func:`free_components`), the pieces of the lattice's move graph are joined by a
        minimum spanning forest of geodesic bridges (one multi-source Dijkstra on the free pixels,
        Mehlhorn's Steiner-tree construction), each bridge strung with the fewest nodes a greedy
        farthest-visible walk along it needs; then a start (goal) with no move to (from) another
        node of its component is joined to the nearest one the same way. Extra nodes follow the
        start and goal in the node order (``Problem.n_extra``, ``MoveGraph.extra_col``), their
        moves are tested with the same collision rule and reach as every other move, and the move
        table keeps its layout (one more full-layout column per extra node). At most
        (pieces - components) bridges plus two: bounded by how the lattice breaks, not by the map.
        Spacing 1 never adds a node (every free pixel is on the lattice). ``"bridged"``: as
        ``"connected"``, then for shorter paths a greedy geodesic spanner over the geodesic Voronoi
        regions of all nodes: the gap between two nodes whose regions touch gets a bridge when the
        moves so far need more than :data:`BRIDGE_STRETCH` times the geodesic through it (at most
        one per touching pair; several times the nodes of ``"connected"`` where the lattice breaks
        up, much shorter optima). ``Problem.joined`` says whether the moves lead from the start to
        the goal wherever the free space does (every node set).

    Returns:
      A :class:`Problem`. Raises :class:`ProblemError` naming any bad value, before compiling.
    """
    spacing, radius, robot_radius, n_rays, ray_range = _check_settings(
        occupancy, spacing, radius, robot_radius, n_rays, ray_range, contact, nodes)
    m = occupancy
    dist = maps_lib.distance_field(m.occupied)
    inflated = maps_lib.inflate(m.occupied, robot_radius, dist)
    if inflated.all():
        raise ProblemError(f"map {m.source!r}: no free cell is left after inflating by robot radius {robot_radius:g} px")
    start_xy = _check_point("start", start, m, inflated, dist, robot_radius)
    goal_xy = _check_point("goal", goal, m, inflated, dist, robot_radius)
    if start_xy == goal_xy:
        raise ProblemError(f"start and goal are the same point {start_xy}")

    node_set = nodes
    wave = _wavefront_host(inflated, goal_xy, contact=contact)
    # the free-space components only where the node set needs them (scipy.ndimage's import alone
    # is 0.2-0.3 s of a CLI command); the start and goal are apart exactly when the wavefront does
    # not reach the start: its steps join 4-connected pixels (a diagonal step needs a free side
    # pixel under both contacts), and every 4-connected step is one of them
    labels = free_components(inflated) if node_set != "lattice" else None
    nodes, stencil, nbr, valid, full_slot, extra_col = _host_moves(inflated, labels, spacing, radius, contact, node_set,
                                                                   start_xy, goal_xy)
    step_len, sector, clearance = _move_terms(nodes.xy, nbr, valid, dist, robot_radius, n_rays)
    goal_dist, goal_geo, goal_slot = _goal_terms(nodes.xy, wave, goal_xy, nbr, nodes.goal)
    goal_cost = _graph_cost_to_go(nbr, step_len, nodes.goal)
    rays = _rays(m.occupied, nodes.xy, n_rays, ray_range)
    separated = not np.isfinite(wave[start_xy[1], start_xy[0]])
    joined = bool(separated or _reaches(nbr, nodes.start, nodes.goal))

    f32, i32 = (lambda a: _device(a, np.float32)), (lambda a: _device(a, np.int32))
    graph = MoveGraph(
        xy=f32(nodes.xy), nbr=i32(nbr), step_len=f32(step_len), clearance=f32(clearance),
        seg_clear=f32(_segment_clearance(nodes.xy, nbr, valid, dist, robot_radius)), sector=i32(sector), rays=f32(rays), goal_dist=f32(goal_dist), goal_geo=f32(goal_geo),
        goal_cost=f32(goal_cost), goal_slot=i32(goal_slot), anchor=i32(nodes.anchor), full_slot=i32(full_slot),
        off_index=i32(stencil.off_index), extra_col=i32(extra_col), start=i32(nodes.start), goal=i32(nodes.goal),
        radius=f32(radius), robot_radius=f32(robot_radius),
    )
    return Problem(map=m, inflated=inflated, distance=dist, start_xy=start_xy, goal_xy=goal_xy,
                   spacing=spacing, radius=float(radius), robot_radius=float(robot_radius), graph=graph,
                   n_lattice=nodes.n_lat, offsets=stencil.offsets, n_rays=n_rays, contact=contact,
                   nodes=node_set, n_extra=nodes.n_extra, joined=joined)
