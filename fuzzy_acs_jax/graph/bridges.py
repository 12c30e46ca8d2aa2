"""Extra off-lattice nodes where the lattice misses a narrow passage (``nodes='connected'``, ``'bridged'``)."""
from __future__ import annotations

import math

import numpy as np

from .corners import _corner_pixels
from .geometry import _feasible_pairs, _padded_free
from .lattice import (
    _compact,
    _Full,
    _lattice_moves,
    _moves,
    _Nodes,
    _nodes,
    _pad_for,
    _Stencil,
    _stencil,
    _stencil_targets,
    _with_extras,
)

__all__ = ["free_components"]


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
                  pixels, free_pad: np.ndarray, pad: int, radius: float, contact: str,
                  avoid=None) -> list[tuple[int, int]]:
    """Extra node pixels that join the pieces of the lattice's move graph inside every free-space
    component (:func:`_join_pieces` over the lattice moves ``lattice_ok``; the goal, when it is a
    lattice point, is no way through and not part of the pieces)."""
    n_lat = nodes.n_lat
    rows = np.repeat(np.arange(n_lat)[:, None], lattice_ok.shape[1], axis=1)[lattice_ok]
    tgt = _stencil_targets(nodes._replace(anchor=nodes.anchor[:n_lat]), stencil.offsets[stencil.in_reach])[lattice_ok]
    member = np.arange(n_lat) != nodes.goal
    if avoid is None:
        avoid = {tuple(nodes.xy[nodes.start]), tuple(nodes.xy[nodes.goal])}
    return _join_pieces(nodes.xy[:n_lat], rows, tgt, member, inflated, pixels, free_pad, pad, radius, contact, avoid)


def _join_pieces(xy: np.ndarray, rows: np.ndarray, tgt: np.ndarray, member: np.ndarray, inflated: np.ndarray,
                 pixels, free_pad: np.ndarray, pad: int, radius: float, contact: str,
                 avoid=()) -> list[tuple[int, int]]:
    """Extra node pixels that join the pieces of a move graph inside every free-space component.

    ``xy`` int [n, 2] the nodes, ``rows``, ``tgt`` int [e] its moves (undirected here),
    ``member`` bool [n] the nodes that make up the pieces (a goal is no way through: it has no
    moves; :func:`_attach_ends` joins it, and an off-lattice start, like any other end).

    Mehlhorn's Steiner-tree construction on the free pixels: one multi-source Dijkstra from all
    member nodes gives each free pixel its nearest one (a geodesic Voronoi partition);
    every pixel step between the regions of two different pieces is a candidate bridge (nearest
    node - step - nearest node, its geodesic length); a minimum spanning forest of the pieces over
    the shortest bridge of each pair (Kruskal) picks one bridge per join, and :func:`_chain` puts
    nodes along it. Each piece is joined once, so the count is bounded by (pieces - components)
    x (nodes per bridge). ``pixels()`` gives :func:`_pixel_graph` (called only when there is
    something to join). ``avoid``: pixels no bridge node may take if another will do (the start's
    and the goal's; :func:`_join_lattice`'s default)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, dijkstra

    n = len(xy)
    through = member[rows] & member[tgt]
    _, piece = connected_components(coo_matrix((np.ones(int(through.sum())), (rows[through], tgt[through])),
                                               shape=(n, n)), directed=False)
    if len(np.unique(piece[member])) < 2:
        return []
    graph, ea, eb, ew = pixels()  # only here: a lattice in one piece per component needs no pixel graph
    w = inflated.shape[1]
    src = np.nonzero(member)[0]
    src_pix = xy[src, 1] * w + xy[src, 0]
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

    avoid = set(avoid)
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


def _attach_ends(nodes: _Nodes, full: _Full, labels: np.ndarray, pixels,
                 free_pad: np.ndarray, pad: int, radius: float, contact: str) -> list[tuple[int, int]]:
    """Extra node pixels that join the start (the goal) to the other nodes of its free-space
    component when it has no move to (from) any of them: a chain along the geodesic to the nearest
    one (the goal (start) when there is no other). ``pixels()`` gives :func:`_pixel_graph`."""
    from scipy.sparse.csgraph import dijkstra

    n, w = len(nodes.xy), labels.shape[1]
    start, goal = nodes.start, nodes.goal
    comp = labels[nodes.xy[:, 1], nodes.xy[:, 0]]
    others = np.ones(n, dtype=bool)
    others[[start, goal]] = False
    src, tgt = full.edges()
    into_goal = np.zeros(n, dtype=bool)
    into_goal[src[tgt == goal]] = True  # (an extra node is never the goal)
    extra: dict[tuple[int, int], None] = {}
    avoid = {tuple(nodes.xy[start]), tuple(nodes.xy[goal])}
    direct = bool(into_goal[start])  # a move start -> goal
    for end, other, has in ((start, goal, bool(((src == start) & (tgt != goal)).any())),
                            (goal, start, (into_goal & others).any())):
        targets = np.nonzero(others & (comp == comp[end]))[0]
        if has:
            continue
        if len(targets) == 0:  # nothing else in its component: join the two ends, once
            if direct or comp[other] != comp[end]:
                continue
            targets, direct = np.array([other]), True
        dist, pred = dijkstra(pixels()[0], indices=int(nodes.xy[end, 1] * w + nodes.xy[end, 0]), return_predecessors=True)
        pix = nodes.xy[targets, 1] * w + nodes.xy[targets, 0]
        ids = _path_to_root(pred, int(pix[np.argmin(dist[pix])]))[::-1]
        path = np.stack([np.asarray(ids) % w, np.asarray(ids) // w], axis=1)
        for j in _chain(path, avoid, free_pad, pad, radius, contact):
            extra.setdefault((int(path[j, 0]), int(path[j, 1])), None)
    return list(extra)


def _connected_moves(nodes: _Nodes, stencil: _Stencil, inflated: np.ndarray, labels: np.ndarray, spacing: int,
                     radius: float, contact: str, node_set: str = "connected", base=None, margin: int = 0):
    """``nodes="connected"`` / ``"bridged"`` / ``"corners"``: the extra nodes (:func:`_join_lattice` or
    :func:`_corner_extras`, then :func:`_attach_ends`) and
    the full-layout moves of the augmented node set. Returns ((full_nbr, full_ok), nodes).
    ``base``: a :class:`base.MapBase` whose lattice moves and bridges are used where they are the
    ones this query would compute (module :mod:`base`). ``margin``: ``"corners"``' corner margin
    (:func:`corner_margin`)."""
    pad = _pad_for(radius, spacing)
    free_pad = _padded_free(inflated, pad)
    lattice_ok = base.lattice_ok if base is not None else _lattice_moves(nodes, stencil, free_pad, pad, spacing, contact)
    if spacing == 1:  # every free pixel is a node and every unit step a move: nothing to add
        return _moves(nodes, stencil, inflated, spacing, radius, contact, lattice_ok), nodes
    lazy = {}

    def pixels():  # the free pixels' graph, only where a query needs it (it is the size of the map)
        if "g" not in lazy:
            lazy["g"] = _pixel_graph(inflated, contact, diagonal=radius * radius >= 2.0)
        return lazy["g"]

    ends = {tuple(nodes.xy[nodes.start]), tuple(nodes.xy[nodes.goal])}
    cached, taut = None, None
    if base is not None and nodes.goal >= nodes.n_lat and not ends & set(map(tuple, base.bridges.tolist())):
        extra = [tuple(p) for p in base.bridges.tolist()]  # what this query's join gives (base.py)
        cached = (base.bridge_ok, base.into_src, base.into_k)
        taut = base.taut_sides if node_set == "corners" else None
    elif node_set == "corners":
        extra, taut = _corner_extras(nodes, stencil, inflated, spacing, radius, contact, lattice_ok, pixels, free_pad,
                                     pad, margin, avoid=ends)
    else:
        extra = _join_lattice(nodes, stencil, lattice_ok, inflated, pixels, free_pad, pad, radius, contact)
    nodes = _with_extras(nodes, extra, spacing)
    full = _moves(nodes, stencil, inflated, spacing, radius, contact, lattice_ok, cached if extra else None, taut)
    have = set(extra)
    more = [p for p in _attach_ends(nodes, full, labels, pixels, free_pad, pad, radius, contact) if p not in have]
    if more:
        extra = extra + more
        nodes = _with_extras(nodes, extra, spacing)
        full = _moves(nodes, stencil, inflated, spacing, radius, contact, lattice_ok, taut=taut)
    if node_set == "bridged":
        have = set(map(tuple, nodes.xy.tolist()))
        more = [p for p in _spanner(nodes, full, inflated, pixels(), free_pad, pad, radius, contact) if p not in have]
        if more:
            nodes = _with_extras(nodes, extra + more, spacing)
            full = _moves(nodes, stencil, inflated, spacing, radius, contact, lattice_ok)
    return full, nodes


def _corner_extras(nodes: _Nodes, stencil: _Stencil, inflated: np.ndarray, spacing: int, radius: float, contact: str,
                   lattice_ok: np.ndarray, pixels, free_pad: np.ndarray, pad: int, margin: int = 0, avoid=()):
    """``nodes="corners"``: (extra node pixels, the corners' sides): the corners
    (:func:`_corner_pixels`, their moves tangent there), then the bridges that join the pieces of
    the lattice-and-corners move graph (:func:`_join_pieces`; the goal and an off-lattice start are
    no part of the pieces)."""
    extra, sides = _corner_pixels(inflated, spacing, margin, avoid)
    with_corners = _with_extras(nodes, extra, spacing)
    rows, tgt = _moves(with_corners, stencil, inflated, spacing, radius, contact, lattice_ok, taut=sides).edges()
    member = np.ones(len(with_corners.xy), bool)
    member[nodes.n_lat:len(nodes.xy)] = False  # an off-lattice start and goal (``nodes`` has no extras yet)
    if nodes.goal >= 0:
        member[nodes.goal] = False
    bridges = _join_pieces(with_corners.xy, rows, tgt, member, inflated, pixels, free_pad, pad, radius, contact, avoid)
    have = set(extra)
    return extra + [p for p in bridges if p not in have], sides


#: ``nodes="bridged"``: a gap between two nodes is bridged when the move graph's shortest way
#: between them is longer than this many times the geodesic through the gap.
BRIDGE_STRETCH = 1.25


def _spanner(nodes: _Nodes, full: _Full, inflated: np.ndarray, pixels,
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
    rows, tgt = full.edges()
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
                start_xy, goal_xy, base=None, margin: int = 0):
    """The host part of :func:`build_problem` (checked settings): nodes, stencil and the compact
    move table. Returns (nodes, stencil, nbr, valid, full_slot, extra_col int64 [n])."""
    nodes = _nodes(inflated, spacing, start_xy, goal_xy)
    stencil = _stencil(spacing, radius)
    if node_set == "lattice":
        full = _moves(nodes, stencil, inflated, spacing, radius, contact, None if base is None else base.lattice_ok)
    else:
        full, nodes = _connected_moves(nodes, stencil, inflated, labels, spacing, radius, contact, node_set, base, margin)
    nbr, valid, full_slot = _compact(full)
    extra_col = -np.ones(len(nodes.xy), dtype=np.int64)
    extra_col[len(nodes.xy) - nodes.n_extra:] = np.arange(nodes.n_extra)
    return nodes, stencil, nbr, valid, full_slot, extra_col
