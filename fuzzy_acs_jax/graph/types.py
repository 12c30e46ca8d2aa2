"""The move graph's types: :class:`MoveGraph` (device arrays) and :class:`Problem` (host + device)."""
from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from .. import maps as maps_lib
from .geometry import stencil_offsets

__all__ = ["ProblemError", "MoveGraph", "Problem", "NODE_SETS"]


#: The node sets of :func:`build_problem`, the default first. ``"lattice"``: the free lattice points
#: (and an off-lattice start and goal). ``"connected"``: those plus extra off-lattice nodes on
#: geodesic bridges between the pieces of the lattice's move graph, so that within every connected
#: component of the free space the lattice nodes, the start and the goal are joined (see
#: :func:`build_problem`). ``"bridged"``: those plus, for shorter paths, extra nodes on the short
#: gaps the move graph only goes around (a geodesic spanner, :data:`BRIDGE_STRETCH`).
NODE_SETS = ("lattice", "connected", "bridged", "corners")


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

    n = number of nodes, K = compact slots per node, n_off = stencil slots, R = stencil half-width in lattice units, n_rays = polar histogram directions.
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
    full_slot: jax.Array  # i32[n, n_off + 1] compact slot of each stencil slot and (last) of the goal
                          #        slot, -1 = infeasible (moves into extra nodes: found in nbr)
    off_index: jax.Array  # i32[2R+1, 2R+1] stencil index of lattice offset (di+R, dj+R), -1 = none
    extra_col: jax.Array  # i32[n] index k of each extra node (nodes="connected"), -1 = not extra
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
        """Compact slot of the move a -> b, or -1 when it is not a feasible move; traceable.

        Lattice targets are found through the stencil (``anchor[b] - anchor[a]``, O(1)); an off-lattice
        goal through the last slot (O(1)); an extra node (``extra_col[b] >= 0``) by a search of
        ``a``'s row of ``nbr`` (O(K): the table keeps no n x n_extra columns). The answer is
        checked against ``nbr``.

        Args:
          a, b: i32[] node indices (b = -1 gives -1).
        """
        n_off = self.full_slot.shape[1] - 1
        half = (self.off_index.shape[0] - 1) // 2
        d = self.anchor[b] - self.anchor[a]
        inside = jnp.all(jnp.abs(d) <= half)
        o = self.off_index[jnp.clip(d[1] + half, 0, 2 * half), jnp.clip(d[0] + half, 0, 2 * half)]
        slot = jnp.where(inside & (o >= 0), self.full_slot[a, jnp.maximum(o, 0)], -1)
        hit = self.nbr[a] == b
        slot = jnp.where(self.extra_col[jnp.maximum(b, 0)] >= 0, jnp.where(hit.any(), jnp.argmax(hit), -1), slot)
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
      chosen: the lattice settings a :class:`pipeline.Planner` chose from the map (spacing,
        radius, nodes: those not given), or None.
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
    chosen: dict | None = None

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
            "n_moves": int((nbr >= 0).sum()), "chosen": dict(self.chosen or {}),
        }
