"""The lattice node set: nodes, the move stencil, the feasible lattice moves and the compact table."""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .corners import _taut
from .geometry import _feasible_offsets, _feasible_pairs, _padded_free, stencil_offsets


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


def _lattice_nodes(inflated: np.ndarray, spacing: int) -> _Nodes:
    """The free lattice points of ``inflated`` (bool [H, W]) alone (start and goal: past the end)."""
    h, w = inflated.shape
    ly, lx = np.nonzero(~inflated[::spacing, ::spacing])
    lat = np.stack([lx * spacing, ly * spacing], axis=1).astype(np.int64)  # [n_lat, 2] pixels
    n_lat = len(lat)
    lat_index = -np.ones((math.ceil(h / spacing), math.ceil(w / spacing)), dtype=np.int64)
    lat_index[ly, lx] = np.arange(n_lat)
    return _Nodes(xy=lat, anchor=np.stack([lx, ly], axis=1).astype(np.int64),
                  lat_index=lat_index, n_lat=n_lat, start=n_lat, goal=n_lat + 1)


def _nodes(inflated: np.ndarray, spacing: int, start_xy, goal_xy) -> _Nodes:
    """The free lattice points of ``inflated`` (bool [H, W]), then the start and the goal when
    they are not lattice points themselves."""
    base = _lattice_nodes(inflated, spacing)
    lat, lat_index, n_lat = base.xy, base.lat_index, base.n_lat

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
    """int64 [n, n_off]: the lattice node at ``anchor + offset`` of every node, -1 = none / blocked.

    One flat gather from the lattice index padded with -1 (an anchor may sit one lattice step past
    the last row or column: ``rint`` of the map's last pixel), the same table as testing each
    target's bounds."""
    gj, gi = nodes.lat_index.shape
    p = int(np.abs(offsets).max(initial=0)) + 1
    padded = np.full((gj + 2 * p, gi + 2 * p), -1, dtype=np.int64)
    padded[p:p + gj, p:p + gi] = nodes.lat_index
    wp = gi + 2 * p
    at = (nodes.anchor[:, 1] + p) * wp + nodes.anchor[:, 0] + p                  # [n]
    step = offsets[:, 1].astype(np.int64) * wp + offsets[:, 0].astype(np.int64)  # [n_off]
    return padded.ravel()[at[:, None] + step[None, :]]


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


class _Full(NamedTuple):
    """Every node's feasible moves: the stencil slots and the goal slot as a dense table, the
    moves into extra nodes as a sparse list (an extra node is within reach of a few nodes only)."""

    nbr: np.ndarray      # int64 [n, n_off + 1] target per stencil slot, the goal slot last (-1 = none)
    ok: np.ndarray       # bool [n, n_off + 1] the slot is a feasible move
    ext_src: np.ndarray  # int64 [m] source of each feasible move into an extra node, sorted (source, extra)
    ext_k: np.ndarray    # int64 [m] which extra node (0 .. n_extra - 1; node n - n_extra + k)
    n_extra: int = 0

    def edges(self):
        """(source, target) int64 [e] of every feasible move."""
        rows, cols = np.nonzero(self.ok)
        e0 = len(self.nbr) - self.n_extra
        return np.concatenate([rows, self.ext_src]), np.concatenate([self.nbr[rows, cols], e0 + self.ext_k])


def _pairs_within(a: np.ndarray, b: np.ndarray, radius: float):
    """(i, j) int64: every pair of points a[i], b[j] at most ``radius`` (+ 1e-6) apart: by brute
    force for few pairs (a query's start and goal against a base's extra nodes: scipy.spatial's
    import alone is 0.4 s of a command), else by a k-d tree; the same pairs (integer points: the
    distances are exact), row-major by (i, j)."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if len(a) * len(b) <= BRUTE_PAIRS:
        d = np.sqrt((((a[:, None, :] - b[None, :, :]).astype(np.float64)) ** 2).sum(-1))
        i, j = np.nonzero(d <= radius + 1e-6)
        return i.astype(np.int64), j.astype(np.int64)
    from scipy.spatial import cKDTree

    near = cKDTree(a).sparse_distance_matrix(cKDTree(b), radius + 1e-6, output_type="coo_matrix")
    order = np.lexsort((near.col, near.row))
    return near.row[order].astype(np.int64), near.col[order].astype(np.int64)


#: :func:`_pairs_within` tests every pair up to this many.
BRUTE_PAIRS = 1 << 20


#: ``nodes="corners"``: a corner and a lattice point are joined only within this many spacings (the
#: lattice is for open space; long moves between corners, start and goal carry the path).
CORNER_LATTICE_REACH = 2


def _moves(nodes: _Nodes, stencil: _Stencil, inflated: np.ndarray, spacing: int, radius: float,
           contact: str = "forbidden", lattice_ok: np.ndarray | None = None, cached=None, taut=None) -> _Full:
    """Feasibility of every node's moves: the stencil slots, the moves into extra nodes, the goal
    slot.

    Lattice sources test their in-reach offsets with one gather per offset; an off-lattice start
    and the extra nodes test their own segments to the lattice points within ``radius`` of
    themselves; every node within reach of an extra node, or of an off-lattice goal, gets a move
    to it when the segment is feasible. The goal has no moves and nothing moves back into the
    start; no move has length 0. ``contact`` is the collision rule's convention
    (:data:`geometry.CONTACTS`). ``lattice_ok``: :func:`_lattice_moves` when already computed.
    ``cached``: (extras' stencil rows bool [n_extra, n_off], moves into extras (source, k)) of
    the same lattice and extras without a start or goal (:func:`base.map_base`): then only the
    start's and goal's moves into extras are tested here. A start or goal index < 0: none.
    ``taut``: None, or int8 [m] the corner sides (:func:`corners._corner_sides`) of the first m
    extra nodes, convex corners (``nodes="corners"``): their moves and the moves into them are
    kept only where tangent at the corner
    (:func:`corners._taut`; the goal slot is not pruned), and those between a corner and a
    lattice point only within :data:`CORNER_LATTICE_REACH` spacings (corners reach each other, the
    start and the goal within the radius).
    Memory: n x (stencil slots + 1), and the moves into extra nodes as a list (never n x n_extra).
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
    near2 = (CORNER_LATTICE_REACH * spacing) ** 2 + 1e-9
    sides = np.zeros(n_ext, np.int8)  # of the extras: their corners where they are taut corners
    n_taut = 0 if taut is None else len(taut)
    sides[:n_taut] = np.zeros(0, np.int8) if taut is None else taut
    if lattice_ok is None:
        lattice_ok = _lattice_moves(nodes, stencil, free_pad, pad, spacing, contact)
    full_ok[:n_lat, in_reach] = lattice_ok
    if start >= n_lat:  # an off-lattice start: its own segments, within the radius of the start itself
        delta = nodes.anchor[start] * spacing + offsets * spacing - xy[start]  # [n_off, 2] pixels
        cand = ((delta ** 2).sum(1) <= r2) & (full_nbr[start] >= 0)
        full_ok[start, np.nonzero(cand)[0]] = _feasible_offsets(free_pad, pad, xy[start:start + 1], delta[cand],
                                                                contact)[0]
    if n_ext and cached is not None:  # the extras' own moves, from the base
        full_ok[e0:, :n_off] = cached[0]
    elif n_ext:  # extra sources: likewise, all (extra, offset) pairs in one gather
        delta = (nodes.anchor[e0:, None, :] + offsets[None]) * spacing - xy[e0:, None, :]  # [n_ext, n_off, 2]
        rows, cols = np.nonzero(((delta ** 2).sum(-1) <= r2) & (full_nbr[e0:] >= 0))
        if n_taut:  # a corner's moves to the lattice: tangent, and to the lattice points near it only
            dd = delta[rows, cols]
            keep = _taut(sides[rows], dd) & ((rows >= n_taut) | ((dd ** 2).sum(1) <= near2))
            rows, cols = rows[keep], cols[keep]
        full_ok[e0 + rows, cols] = _feasible_pairs(free_pad, pad, xy[e0 + rows], delta[rows, cols], contact)
    full_nbr = np.concatenate([full_nbr, -np.ones((n, 1), dtype=np.int64)], axis=1)
    if goal >= n_lat:  # the goal slot: every node within reach of an off-lattice goal
        d_goal = xy[goal] - xy  # [n, 2]
        d2 = (d_goal ** 2).sum(1)
        near = np.nonzero((d2 <= r2) & (d2 > 0) & (np.arange(n) != goal))[0]
        near = near[_feasible_pairs(free_pad, pad, xy[near], d_goal[near], contact)]
        full_ok[near, n_off] = True
        full_nbr[near, n_off] = goal
    src = ext = np.zeros(0, np.int64)
    if n_ext:  # moves into the extra nodes
        if cached is None:
            # lattice sources: those in each extra node's own stencil window (the reach is symmetric)
            lat_src = full_nbr[e0:, :n_off]  # [n_ext, n_off]
            kk, cc = np.nonzero(lat_src >= 0)
            # off-lattice sources (start, goal, extras): the pairs within reach (a k-d tree; the
            # exact test below decides, so the set is that of testing every pair)
            ss, kk2 = _pairs_within(xy[n_lat:], xy[e0:], radius)
            src = np.concatenate([lat_src[kk, cc], n_lat + ss])
            ext = np.concatenate([kk, kk2])
        else:  # only the start's and goal's moves into extras are new (the base has the rest)
            ss, ext = _pairs_within(xy[n_lat:e0], xy[e0:], radius)
            src = n_lat + ss
        delta = xy[e0 + ext] - xy[src]
        d2 = (delta ** 2).sum(1)
        keep = (d2 <= r2) & (d2 > 0) & (src != goal) & (src != e0 + ext) & (e0 + ext != start)
        if n_taut:  # tangent at the target corner and, for an extra source, at the source's
            keep &= _taut(sides[ext], delta) & _taut(np.where(src >= e0, sides[np.maximum(src - e0, 0)], 0), delta)
            keep &= (src >= n_lat) | (ext >= n_taut) | (d2 <= near2)  # from the lattice points near it only
        src, ext, delta = src[keep], ext[keep], delta[keep]
        ok = _feasible_pairs(free_pad, pad, xy[src], delta, contact)
        src, ext = src[ok], ext[ok]
        if cached is not None:  # the base's moves into extras, in this node order (extras after start, goal)
            c_src, c_k = cached[1], cached[2]
            c_src = np.where(c_src < n_lat, c_src, c_src - n_lat + e0)
            keep = (c_src != goal) & (e0 + c_k != start)
            src, ext = np.concatenate([src, c_src[keep]]), np.concatenate([ext, c_k[keep]])
        order = np.lexsort((ext, src))
        src, ext = src[order], ext[order]
    if goal >= 0:
        full_ok[goal] = False  # the goal is terminal
    full_ok &= full_nbr >= 0
    if start >= 0:
        full_ok &= full_nbr != start  # no move back into the start (it is always visited)
    return _Full(full_nbr, full_ok, src, ext, n_ext)


#: K is a multiple of this: the colony's two-level roulette (``ColonyConfig.roulette_block``,
#: default 16) reads each row in blocks of 16 slots, and a row that is already a whole number of
#: blocks needs no per-step pad (a copy of every ant's row). Padding slots are never chosen (nbr -1),
#: so no path, length or choice depends on it.
SLOT_ALIGN = 16


def _compact(full: _Full):
    """The compact move table: each node's feasible moves packed to the front in the full
    layout's order (stencil slots, then the extra nodes in order, then the goal slot), padded to K
    = the largest row count rounded up to a multiple of :data:`SLOT_ALIGN`.

    Args:
      full: :func:`_moves`.
    Returns:
      nbr: int64 [n, K] target node, -1 = padding; valid: bool [n, K] = nbr >= 0;
      full_slot: int32 [n, n_off + 1] compact slot of each stencil slot and of the goal slot
      (last), -1 = infeasible. Moves into extra nodes have no column: :meth:`MoveGraph.edge_slot`
      finds them in ``nbr``.
    """
    n, n_full = full.ok.shape
    n_off = n_full - 1
    rows, cols = np.nonzero(full.ok)  # row-major: by row, then column
    tgt = full.nbr[rows, cols]
    goal = cols == n_off  # the goal slot, after every extra node
    # each row's stencil slots (by column), then its moves into extra nodes (``ext_src`` is sorted by
    # (source, extra)), then its goal slot: three runs sorted by row, merged by a stable sort on the
    # row alone (timsort merges the runs; the order of a lexsort on (row, slot key))
    rows = np.concatenate([rows[~goal], full.ext_src, rows[goal]])
    tgt = np.concatenate([tgt[~goal], n - full.n_extra + full.ext_k, tgt[goal]])
    stencil_col = np.concatenate([cols[~goal], -np.ones(len(full.ext_src), np.int64), cols[goal]])
    order = np.argsort(rows, kind="stable")
    rows, tgt, stencil_col = rows[order], tgt[order], stencil_col[order]
    counts = np.bincount(rows, minlength=n)
    k_real = max(int(counts.max()) if n else 1, 1)
    k_max = -(-k_real // SLOT_ALIGN) * SLOT_ALIGN
    slot = np.arange(len(rows)) - np.repeat(np.cumsum(counts) - counts, counts)
    nbr = -np.ones((n, k_max), dtype=np.int64)
    nbr[rows, slot] = tgt
    full_slot = -np.ones((n, n_full), dtype=np.int32)
    own = stencil_col >= 0
    full_slot[rows[own], stencil_col[own]] = slot[own]
    return nbr, nbr >= 0, full_slot
