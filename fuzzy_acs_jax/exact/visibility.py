"""The shortcut's candidates and their visibility: convex corners, windowed pairs, the shortest chain.

The machinery of :func:`refine.shortcut` (docs/design/exact.md, "Any-angle refinement"): the
candidate points near a path (its vertices, points along its segments, the convex obstacle corners
near it), the pairs a pass tests, an exact visibility test with a cheap pre-test, and the
shortest chain over the visible pairs. Time and memory follow the path's length, not the map's
size or the square of the candidates.
"""
from __future__ import annotations

import math

import numpy as np

from ..graph import EXACT_SCALE, check_contact, segments_feasible
from ..graph.corners import convex_corner_masks

__all__ = ["convex_corners", "any_angle_optimum", "AnyAngleOracle", "POINT_CLEARANCE", "WINDOW", "VERTEX_PAIRS", "ORACLE_MAX_PAIRS"]


#: With corner candidates, points along the segments are kept only this close (px, beyond the robot
#: radius) to an obstacle: the corners are where a taut string turns, the points are a fallback.
POINT_CLEARANCE = 1.5


def _snap(xy: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(xy, dtype=np.float64) * EXACT_SCALE) / EXACT_SCALE


# ----------------------------------------------------------------------------------------------
# Shortcut: the ordered visibility graph's shortest chain
# ----------------------------------------------------------------------------------------------
def convex_corners(inflated: np.ndarray, contact: str = "forbidden") -> np.ndarray:
    """f64 [n, 2]: where a taut string may turn: the convex corners of the blocked pixels.

    A corner (x + sx/2, y + sy/2) of blocked pixel (x, y) (sx, sy in {-1, 1}) is convex when the
    three other pixels at it are free (inside the map). ``"allowed"`` may touch it: the corner
    itself. ``"forbidden"`` may not touch a blocked square: the point 1/EXACT_SCALE px further out
    on the diagonal (inside the free diagonal pixel).
    """
    check_contact(contact, "convex_corners")
    return _corner_points(inflated, contact)[0]


def _corner_points(inflated: np.ndarray, contact: str):
    """(f64 [n, 2] :func:`convex_corners`, int [n] sx sy of each: the corner's diagonal sense)."""
    off = 0.5 if contact == "allowed" else 0.5 - 1.0 / EXACT_SCALE  # from the free pixel p that touches it
    pts, sign = [], []
    for (sx, sy), mask in convex_corner_masks(inflated).items():  # (graph.corners: the same corners)
        ys, xs = np.nonzero(mask)
        pts.append(np.stack([xs - sx * off, ys - sy * off], axis=1))
        sign.append(np.full(len(xs), sx * sy))
    return np.concatenate(pts).astype(np.float64), np.concatenate(sign)


def _corners_near(inflated: np.ndarray, contact: str, xy: np.ndarray, near: float) -> np.ndarray:
    """:func:`convex_corners` of the path's bounding box grown by ``near`` + 3 px: the same
    corners within ``near`` + 1 px of the path as on the whole map (a pixel there has all its
    neighbours in the cut; the cut's own edge, which reads the outside as free, is farther), in
    time proportional to the box, not the map."""
    h, w = inflated.shape
    x0, y0 = np.maximum(np.floor(xy.min(0) - near).astype(np.int64) - 3, 0)
    x1, y1 = np.minimum(np.ceil(xy.max(0) + near).astype(np.int64) + 4, [w, h])
    return convex_corners(inflated[y0:y1, x0:x1], contact) + np.array([x0, y0], dtype=np.float64)


def _project(points: np.ndarray, xy: np.ndarray, s_vert: np.ndarray, near: float = math.inf):
    """(distance to the polyline, arc length of the nearest point) for points f [n, 2], exact for
    every point within ``near`` px of it (the others may read inf: a block of segments is measured
    only from the points inside its bounding box grown by ``near``, and a point outside it is
    farther than ``near`` from all of them, so it cannot be, or tie, the nearest one of a point
    within ``near``). Blocks of 64 segments: time follows the points near each piece of the path."""
    a, b = xy[:-1], xy[1:]
    ab = b - a
    l2 = np.maximum((ab ** 2).sum(1), 1e-12)
    best_d = np.full(len(points), np.inf)
    best_s = np.zeros(len(points))
    for k0 in range(0, len(a), 64):
        sl = slice(k0, k0 + 64)
        lo = np.minimum(a[sl], b[sl]).min(0) - near
        hi = np.maximum(a[sl], b[sl]).max(0) + near
        idx = np.nonzero(((points >= lo) & (points <= hi)).all(1))[0] if math.isfinite(near) else np.arange(len(points))
        if len(idx) == 0:
            continue
        p = points[idx]
        t = np.clip(((p[:, None, :] - a[None, sl]) * ab[None, sl]).sum(-1) / l2[None, sl], 0.0, 1.0)
        foot = a[None, sl] + t[..., None] * ab[None, sl]
        d = np.hypot(*(p[:, None, :] - foot).transpose(2, 0, 1))
        k = d.argmin(1)
        dk = d[np.arange(len(p)), k]
        better = dk < best_d[idx]
        seg_len = np.sqrt(l2[sl])
        best_s[idx] = np.where(better, s_vert[sl][k] + t[np.arange(len(p)), k] * seg_len[k], best_s[idx])
        best_d[idx] = np.where(better, dk, best_d[idx])
    return best_d, best_s


def _candidates(problem, xy: np.ndarray, step: float | None, near: float, corners: np.ndarray | None):
    """Candidate points of one pass, in path order: (points f64 [n, 2] on the exact grid,
    index of each path vertex among them int [m], arc length of each along ``xy`` f64 [n])."""
    seg = np.diff(xy, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    s_vert = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = s_vert[-1]
    pts, s, kind = [xy], [s_vert], [np.zeros(len(xy), dtype=np.int8)]  # kind 0 = vertex
    dist = np.minimum(np.asarray(problem.distance, dtype=np.float64), 1e6)
    h, w = dist.shape
    n_in = np.maximum(np.ceil(seg_len / (step or np.inf)).astype(np.int64) - 1, 0)  # interior points per segment
    if n_in.sum():
        owner = np.repeat(np.arange(len(seg)), n_in)
        i = np.arange(int(n_in.sum())) - np.repeat(np.cumsum(n_in) - n_in, n_in) + 1
        t = i / (n_in[owner] + 1)
        p = _snap(xy[owner] + t[:, None] * seg[owner])
        ix, iy = np.clip(np.rint(p[:, 0]).astype(np.int64), 0, w - 1), np.clip(np.rint(p[:, 1]).astype(np.int64), 0, h - 1)
        keep = dist[iy, ix] - problem.robot_radius <= (min(near, POINT_CLEARANCE) if corners is not None else near)
        pts.append(p[keep]), s.append((s_vert[owner] + t * seg_len[owner])[keep])
        kind.append(np.ones(int(keep.sum()), dtype=np.int8))
    if corners is not None and len(corners):
        lo, hi = xy.min(0) - near - 1, xy.max(0) + near + 1
        c = _near_path(corners[((corners >= lo) & (corners <= hi)).all(1)], xy, near)
        if len(c):
            d, sc = _project(c, xy, s_vert, near)
            keep = d <= near
            eps = min(1e-6, total * 1e-9)
            pts.append(c[keep]), s.append(np.clip(sc[keep], eps, total - eps))
            kind.append(np.full(int(keep.sum()), 2, dtype=np.int8))
    pts, s, kind = np.concatenate(pts), np.concatenate(s), np.concatenate(kind)
    order = np.lexsort((kind, s))  # by arc length; a vertex first on a tie
    pts, kind, s = pts[order], kind[order], s[order]
    return pts, np.nonzero(kind == 0)[0], s


def _near_path(points: np.ndarray, xy: np.ndarray, near: float) -> np.ndarray:
    """The points f [n, 2] that may lie within ``near`` px of the polyline ``xy``: those in or
    next to a grid cell (side ``near`` + 0.3 px, or coarser on a long path) that holds one of the
    polyline's points every <= 0.5 px: a superset of those within ``near`` + 0.3 px of one, and so
    of the exact test :func:`_project` makes on them (time: the points near the path, not the map;
    no k-d tree: scipy.spatial's import alone is 0.4-0.6 s of a command)."""
    if len(points) == 0:
        return points
    dense = _resample(xy, 0.5) if len(xy) > 1 else xy
    lo = dense.min(0)
    cell = max(near + 0.3, float((dense.max(0) - lo).max()) / NEAR_CELLS, 1e-3)
    dc = np.floor((dense - lo) / cell).astype(np.int64) + 1      # a border cell on each side
    cw, ch = int(dc[:, 0].max()) + 2, int(dc[:, 1].max()) + 2
    hit = np.zeros((ch, cw), dtype=bool)
    hit[dc[:, 1], dc[:, 0]] = True
    grown = hit.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            grown[max(dy, 0):ch + min(dy, 0), max(dx, 0):cw + min(dx, 0)] |= \
                hit[max(-dy, 0):ch + min(-dy, 0), max(-dx, 0):cw + min(-dx, 0)]
    pc = np.floor((points - lo) / cell).astype(np.int64) + 1
    inside = (pc[:, 0] >= 0) & (pc[:, 0] < cw) & (pc[:, 1] >= 0) & (pc[:, 1] < ch)
    keep = np.zeros(len(points), dtype=bool)
    keep[inside] = grown[pc[inside, 1], pc[inside, 0]]
    return points[keep]


#: :func:`_near_path`'s grid has at most this many cells a side.
NEAR_CELLS = 2048


#: The shortcut's smallest default arc-length window, px (:func:`shortcut` ``window``: by default
#: the larger of this and two move radii, so a shortcut may span two of the colony's moves).
WINDOW = 96.0

#: Path vertices of one pass whose pairs are all tested (more: pairs up to this many vertices apart).
VERTEX_PAIRS = 1024

#: The pre-test's sample points along a candidate segment, in the order they are tried.
_SAMPLES = (0.5, 0.25, 0.75) + tuple(k / 8 for k in (1, 3, 5, 7)) + tuple(k / 16 for k in range(1, 16, 2))


def _ragged_pairs(lo: np.ndarray, hi: np.ndarray):
    """(i, j) int64 of every i and lo[i] <= j < hi[i]."""
    counts = np.maximum(hi - lo, 0)
    i = np.repeat(np.arange(len(lo)), counts)
    j = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(lo, counts)
    return i, j


def _candidate_pairs(s: np.ndarray, vert: np.ndarray, window: float):
    """The ordered pairs (i < j) a pass tests: every two candidates at most ``window`` px apart in
    arc length along the path (sorted ``s``), and every two of the path's vertices ``vert``
    (at most :data:`VERTEX_PAIRS` apart in vertex order), so a long straight shortcut between
    vertices is found however far apart they are. Linear in the path's length for a fixed window."""
    n = len(s)
    hi = np.searchsorted(s, s + window, side="right")
    i, j = _ragged_pairs(np.arange(1, n + 1), np.maximum(hi, np.arange(1, n + 1)))
    m = len(vert)
    vi, vj = _ragged_pairs(np.arange(1, m + 1), np.minimum(np.arange(m) + VERTEX_PAIRS + 1, m))
    vi, vj = vert[vi], vert[vj]
    far = s[vj] - s[vi] > window  # the others are window pairs already
    return np.concatenate([i, vi[far]]), np.concatenate([j, vj[far]])


def _visible_pairs(inflated: np.ndarray, pts: np.ndarray, i: np.ndarray, j: np.ndarray, contact: str):
    """The pairs (i, j) of candidates whose segment passes the exact collision rule.

    Each pair is first tested at the points :data:`_SAMPLES` along its segment, a few at a
    time, in float32: a point inside a blocked pixel's open square by more than 0.003 px (above
    float32 rounding) breaks the rule under both contact conventions, so those pairs are dropped
    without the exact test (on a cluttered map nearly every long pair fails at its first
    points); the rest go through one :func:`graph.segments_feasible` call. The same answer as
    the exact test of every pair
    (tested). Returns (i, j) int64 [v] in the input order.
    """
    h, w = inflated.shape
    flat = inflated.ravel()
    ax, ay = pts[i, 0].astype(np.float32), pts[i, 1].astype(np.float32)
    dx, dy = pts[j, 0].astype(np.float32) - ax, pts[j, 1].astype(np.float32) - ay
    keep = np.arange(len(i))
    for t in _SAMPLES:  # float32: coordinates below 2^13 px are within 1e-3 px, under the margin
        px, py = ax + np.float32(t) * dx, ay + np.float32(t) * dy
        x, y = np.rint(px), np.rint(py)
        inside = ((x >= 0) & (x < w) & (y >= 0) & (y < h)
                  & (np.abs(px - x) < 0.497) & (np.abs(py - y) < 0.497))
        hit = inside & flat[(np.clip(y, 0, h - 1).astype(np.int64) * w + np.clip(x, 0, w - 1).astype(np.int64))]
        if hit.any():
            live = ~hit
            keep, ax, ay, dx, dy = keep[live], ax[live], ay[live], dx[live], dy[live]
    i, j = i[keep], j[keep]
    a, b = pts[i], pts[j]
    ok = segments_feasible(inflated, a, b, contact) if len(i) else np.zeros(0, dtype=bool)
    return i[ok], j[ok]


def _shortest_chain(problem, pts: np.ndarray, vert: np.ndarray, s: np.ndarray | None = None,
                    window: float = math.inf):
    """The shortest chain pts[0] -> pts[-1] of mutually visible candidates in order.

    The pairs tested are those of :func:`_candidate_pairs` (all pairs when ``window`` is
    infinite or ``s`` is None), their visibility from :func:`_visible_pairs`; the consecutive
    path vertices ``pts[vert]`` are joined whatever it says (their segments passed the rule
    already), so the input path is one of the chains. Dynamic programming in candidate order (a
    DAG); memory and time follow the pairs tested, not n x n. Returns the chain's point indices
    (int [k]).
    """
    n = len(pts)
    if s is None or not math.isfinite(window):
        s, window = np.zeros(n), 1.0
    vi, vj = _visible_pairs(problem.inflated, pts, *_candidate_pairs(s, vert, window), problem.contact)
    vi = np.concatenate([vi, vert[:-1]])
    vj = np.concatenate([vj, vert[1:]])
    order = np.lexsort((vi, vj))
    vi, vj = vi[order], vj[order]
    lens = np.hypot(*(pts[vj] - pts[vi]).T)
    bounds = np.searchsorted(vj, np.arange(n + 1))
    dist = np.full(n, np.inf)
    pred = np.full(n, -1, dtype=np.int64)
    dist[0] = 0.0
    for k in range(1, n):
        lo, hi = bounds[k], bounds[k + 1]
        if lo == hi:
            continue
        cand = dist[vi[lo:hi]] + lens[lo:hi]
        b = int(np.argmin(cand))  # the first minimum: the smallest i, as a dense row scan gives
        if np.isfinite(cand[b]):
            dist[k], pred[k] = cand[b], vi[lo + b]
    chain = [n - 1]
    while chain[-1] != 0:
        chain.append(int(pred[chain[-1]]))
    return np.asarray(chain[::-1])


def _resample(xy: np.ndarray, ds: float) -> np.ndarray:
    """Points every <= ds px along the polyline (its vertices included), f64 [k, 2]."""
    out = [xy[:1]]
    for a, b in zip(xy[:-1], xy[1:]):
        n = max(int(math.ceil(math.hypot(*(b - a)) / ds)), 1)
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


# ----------------------------------------------------------------------------------------------
# The exact any-angle optimum (an oracle for tests and benchmarks)
# ----------------------------------------------------------------------------------------------
#: :func:`any_angle_optimum` refuses maps with more candidate pairs than this (the oracle's work
#: is quadratic in the convex corners).
ORACLE_MAX_PAIRS = 40_000_000


def any_angle_optimum(inflated: np.ndarray, start, goal, contact: str = "forbidden",
                      max_pairs: int = ORACLE_MAX_PAIRS) -> float:
    """The exact any-angle shortest path length from ``start`` to ``goal`` ((x, y), pixel centres
    or any multiple of 1/EXACT_SCALE px) under the collision rule (:func:`graph.segments_feasible`,
    ``contact``); inf when the goal cannot be reached. :class:`AnyAngleOracle` of the map, once."""
    return AnyAngleOracle(inflated, contact, max_pairs).length(start, goal)


class AnyAngleOracle:
    """Exact any-angle shortest paths on one map: Dijkstra (scipy) on the visibility graph of the
    convex corners (:func:`convex_corners`) and the query's two ends, whose edges are the feasible
    segments (:func:`graph.segments_feasible`) tangent at their corners (dx dy sx sy <= 0 for a
    corner towards (sx, sy)). A shortest path bends only at convex corners, tautly (Lozano-Perez
    and Wesley 1979), so this is the optimum over all polylines (under ``"forbidden"``, up to the
    corners' 1/EXACT_SCALE px offset off the blocked squares). Checked equal to Anya's lengths on
    the GPPC AR0500SR queries (``"allowed"``, ends at pixel corners: (x - 1/2, y - 1/2)).

    The corner-to-corner edges are built once (work: the pairs of corners, at most ``max_pairs``,
    ValueError past it: an oracle for maps of up to a few thousand corners); a query adds its ends'.
    """

    def __init__(self, inflated: np.ndarray, contact: str = "forbidden", max_pairs: int = ORACLE_MAX_PAIRS):
        check_contact(contact, "AnyAngleOracle")
        self.inflated, self.contact = np.asarray(inflated, bool), contact
        self.pts, self.sign = _corner_points(self.inflated, contact)
        n = len(self.pts)
        if n * (n - 1) // 2 > max_pairs:
            raise ValueError(f"AnyAngleOracle: {n} convex corners give {n * (n - 1) // 2} pairs, over max_pairs={max_pairs}")
        rows, cols = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
        for lo in range(0, n, 256):  # blocks of sources: memory bounded
            i, j = _block_pairs(n, lo, min(n, lo + 256))
            i, j = self._visible(i, j, self.pts[i], self.pts[j], self.sign[i], self.sign[j])
            rows.append(i), cols.append(j)
        self.rows, self.cols = np.concatenate(rows), np.concatenate(cols)

    def _visible(self, i, j, p, q, si, sj):
        d = q - p
        dd = np.sign(d[:, 0] * d[:, 1])
        keep = (dd * si <= 0) & (dd * sj <= 0)
        keep[keep] = segments_feasible(self.inflated, p[keep], q[keep], self.contact) if keep.any() else []
        return i[keep], j[keep]

    def length(self, start, goal) -> float:
        """The optimum from ``start`` to ``goal`` ((x, y) px), inf when none."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        n = len(self.pts)
        ends = _snap(np.array([start, goal], dtype=np.float64).reshape(2, 2))
        pts = np.concatenate([self.pts, ends])
        rows, cols = [self.rows], [self.cols]
        for k in (n, n + 1):  # an end to every corner, and the two ends
            j = np.arange(k)
            i, j = self._visible(np.full(k, k), j, np.repeat(pts[k:k + 1], k, axis=0), pts[:k], np.zeros(k),
                                 np.concatenate([self.sign, [0]])[:k])
            rows.append(i), cols.append(j)
        r, c = np.concatenate(rows), np.concatenate(cols)
        g = coo_matrix((np.hypot(*(pts[c] - pts[r]).T), (r, c)), shape=(n + 2, n + 2)).tocsr()
        return float(dijkstra(g, directed=False, indices=n)[n + 1])


def _block_pairs(n: int, lo: int, hi: int):
    """(i, j) int64: every pair i < j with lo <= i < hi."""
    i = np.repeat(np.arange(lo, hi), n - 1 - np.arange(lo, hi))
    j = np.concatenate([np.arange(k + 1, n) for k in range(lo, hi)])
    return i, j
