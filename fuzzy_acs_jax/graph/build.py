"""The planning problem: lattice nodes, the feasible moves, and the per-node terms the colony needs.

Stage 2 of the pipeline (map -> problem -> colony -> result), built once per map, start and goal
on the host (NumPy), then handed to the colony as a :class:`MoveGraph` pytree of device arrays.
Thesis, docs/thesis.md sections 1.2-1.3 (lattice, reachability) and 1.5 (polar histogram rays).

Nodes are the free lattice points, then an off-lattice start and goal, then (``nodes=
"connected"``, :data:`NODE_SETS`) a few off-lattice *extra* nodes where the lattice misses a
narrow passage. Moves use one static stencil of lattice offsets (never an n x n matrix), plus a
sparse list of the moves into extra nodes, tested with the collision rule of
:mod:`geometry` (a move is feasible iff every pixel whose closed square its segment touches is
inside the map and free in the inflated map; with ``contact="allowed"`` the any-angle benchmarks'
rule, which lets it touch blocked squares' edges and corners), then packed into the compact table
``[n_nodes, K]`` every colony array uses. Design and history: ``docs/design/graph.md``.
"""
from __future__ import annotations

import jax
import numpy as np

from .. import maps as maps_lib
from .bridges import _host_moves, free_components
from .checks import _check_clear, _check_point, _check_settings
from .corners import corner_margin
from .distances import _graph_cost_to_go, _reaches, _wavefront_host
from .terms import _device, _goal_terms, _move_terms, _rays, _segment_clearance
from .types import MoveGraph, Problem, ProblemError

__all__ = ["build_problem"]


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
    base=None,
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
        (``docs/design/graph.md``, "Contact conventions").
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
        table keeps its layout (the moves into extra nodes follow the stencil slots). At most
        (pieces - components) bridges plus two: bounded by how the lattice breaks, not by the map.
        Spacing 1 never adds a node (every free pixel is on the lattice). ``"bridged"``: as
        ``"connected"``, then for shorter paths a greedy geodesic spanner over the geodesic Voronoi
        regions of all nodes: the gap between two nodes whose regions touch gets a bridge when the
        moves so far need more than :data:`BRIDGE_STRETCH` times the geodesic through it (at most
        one per touching pair; several times the nodes of ``"connected"`` where the lattice breaks
        up, much shorter optima). ``"corners"``: a coarse lattice plus every pixel at a convex
        corner of the obstacles (:mod:`corners`, kept :data:`corners.CORNER_MARGIN` x the robot
        radius off them), each corner's moves only where tangent at it and to the lattice only
        within :data:`lattice.CORNER_LATTICE_REACH` spacings, then bridges as ``"connected"``'s
        where that graph misses a passage (an ant walks about as many moves as the path has
        bends). ``Problem.joined`` says whether the moves lead from the start to the goal wherever
        the free space does (every node set).
      base: None, or a :class:`base.MapBase` of this map and these settings
        (:func:`base.map_base`): its query-independent parts are used instead of being computed
        again (the same problem, bit for bit); a base of other settings or another map is a
        ProblemError.

    Returns:
      A :class:`Problem`. Raises :class:`ProblemError` naming any bad value, before compiling.
    """
    spacing, radius, robot_radius, n_rays, ray_range = _check_settings(
        occupancy, spacing, radius, robot_radius, n_rays, ray_range, contact, nodes)
    m = occupancy
    start_xy = _check_point("start", start, m)  # off the map or in an obstacle: before the distance field
    goal_xy = _check_point("goal", goal, m)
    if start_xy == goal_xy:
        raise ProblemError(f"start and goal are the same point {start_xy}")
    settings = dict(spacing=spacing, radius=radius, robot_radius=robot_radius, n_rays=n_rays, ray_range=ray_range,
                    contact=contact, nodes=nodes)
    if base is not None and (base.settings != settings or base.inflated.shape != m.occupied.shape):
        raise ProblemError(f"build_problem base was built for {base.settings} on a "
                           f"{base.inflated.shape[1]} x {base.inflated.shape[0]} px map, not {settings} on this one")
    if base is None:
        dist = maps_lib.distance_field(m.occupied)
        inflated = maps_lib.inflate(m.occupied, robot_radius, dist)
    else:
        dist, inflated = base.distance, base.inflated
    if inflated.all():
        raise ProblemError(f"map {m.source!r}: no free cell is left after inflating by robot radius {robot_radius:g} px")
    _check_clear("start", start_xy, inflated, dist, robot_radius)
    _check_clear("goal", goal_xy, inflated, dist, robot_radius)

    node_set = nodes
    wave = _wavefront_host(inflated, goal_xy, contact=contact)
    # the free-space components only where the node set needs them (scipy.ndimage's import alone
    # is 0.2-0.3 s of a CLI command); the start and goal are apart exactly when the wavefront does
    # not reach the start: its steps join 4-connected pixels (a diagonal step needs a free side
    # pixel under both contacts), and every 4-connected step is one of them
    labels = None if node_set == "lattice" else free_components(inflated) if base is None else base.labels
    nodes, stencil, nbr, valid, full_slot, extra_col = _host_moves(inflated, labels, spacing, radius, contact, node_set,
                                                                   start_xy, goal_xy, base, corner_margin(robot_radius))
    step_len, sector, clearance = _move_terms(nodes.xy, nbr, valid, dist, robot_radius, n_rays)
    goal_dist, goal_geo, goal_slot = _goal_terms(nodes.xy, wave, goal_xy, nbr, nodes.goal)
    goal_cost = _graph_cost_to_go(nbr, step_len, nodes.goal)
    if base is None:
        seg_clear = _segment_clearance(nodes.xy, nbr, valid, dist, robot_radius)
        rays = _rays(m.occupied, nodes.xy, n_rays, ray_range)
    else:
        seg_clear, rays = _from_base(base, nodes, stencil, nbr, valid, full_slot, dist, robot_radius, m.occupied,
                                     n_rays, ray_range)
    separated = not np.isfinite(wave[start_xy[1], start_xy[0]])
    joined = bool(separated or _reaches(nbr, nodes.start, nodes.goal))

    f32, i32 = (lambda a: _device(a, np.float32)), (lambda a: _device(a, np.int32))
    graph = MoveGraph(
        xy=f32(nodes.xy), nbr=i32(nbr), step_len=f32(step_len), clearance=f32(clearance),
        seg_clear=f32(seg_clear), sector=i32(sector), rays=f32(rays), goal_dist=f32(goal_dist), goal_geo=f32(goal_geo),
        goal_cost=f32(goal_cost), goal_slot=i32(goal_slot), anchor=i32(nodes.anchor), full_slot=i32(full_slot),
        off_index=i32(stencil.off_index), extra_col=i32(extra_col), start=i32(nodes.start), goal=i32(nodes.goal),
        radius=f32(radius), robot_radius=f32(robot_radius),
    )
    return Problem(map=m, inflated=inflated, distance=dist, start_xy=start_xy, goal_xy=goal_xy,
                   spacing=spacing, radius=float(radius), robot_radius=float(robot_radius), graph=graph,
                   n_lattice=nodes.n_lat, offsets=stencil.offsets, n_rays=n_rays, contact=contact,
                   nodes=node_set, n_extra=nodes.n_extra, joined=joined)


def _from_base(base, nodes, stencil, nbr, valid, full_slot, dist, robot_radius: float, occupied, n_rays: int,
               ray_range: float):
    """The segment clearances and rays of a build on a base: the lattice moves' and lattice
    nodes' from the base, and the base's extra nodes' (their moves, the moves into them, their
    rays) where this query uses them; the rest (moves of the start, goal and the query's own
    extra nodes, moves into them, their rays) computed here. Returns (seg_clear f64 [n, K], rays
    f32 [n, n_rays])."""
    n_lat, n = nodes.n_lat, len(nodes.xy)
    e0, m = n - nodes.n_extra, len(base.bridges)
    seg = np.zeros(nbr.shape, np.float64)
    fresh = valid.copy()
    rows, cols = np.nonzero(full_slot[:n_lat, stencil.in_reach] >= 0)  # lattice rows, in-reach stencil slots
    slots = full_slot[rows, stencil.in_reach[cols]]
    seg[rows, slots] = base.seg_clear[rows, cols]
    fresh[rows, slots] = False
    rays = np.empty((n, n_rays), np.float32)
    rays[:n_lat] = base.rays
    todo = np.arange(n) >= n_lat  # the nodes whose rays are cast here
    if m and nodes.n_extra >= m and np.array_equal(nodes.xy[e0:e0 + m], base.bridges):  # the base's extras
        rows, cols = np.nonzero(full_slot[e0:e0 + m, :-1] >= 0)
        slots = full_slot[e0 + rows, cols]
        seg[e0 + rows, slots] = base.bridge_seg[rows, cols]
        fresh[e0 + rows, slots] = False
        src = np.where(base.into_src < n_lat, base.into_src, base.into_src - n_lat + e0)
        tgt = e0 + base.into_k
        hit = nbr[src] == tgt[:, None]  # the move's compact slot (absent: into the start, out of the goal)
        found = hit.any(axis=1)
        slot = hit.argmax(axis=1)
        seg[src[found], slot[found]] = base.into_seg[found]
        fresh[src[found], slot[found]] = False
        rays[e0:e0 + m] = base.bridge_rays
        todo[e0:e0 + m] = False
    if fresh.any():
        seg = np.where(fresh, _segment_clearance(nodes.xy, nbr, fresh, dist, robot_radius), seg)
    if todo.any():  # the few off-lattice nodes (the same rays as cast with all: _rays)
        rays[todo] = np.asarray(_rays(occupied, nodes.xy[todo], n_rays, ray_range))
    return seg, jax.device_put(rays)
