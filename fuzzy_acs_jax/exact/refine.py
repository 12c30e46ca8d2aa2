"""Any-angle refinement of a planned path: exact string pulling, then an optional smooth pass.

The colony's lattice path is longer than the any-angle optimum (Anya, Harabor et al., JAIR 56, 2016).
:func:`shortcut` pulls the string through the visible candidates (never longer), :func:`smooth` trades a
little length for clearance under ``optax.adam`` and is kept only when it passes the exact collision rule
on the ``1 / EXACT_SCALE`` px grid and is not longer; :func:`refine_path` runs both.

The method, its objective and its citations: docs/design/exact.md, "Any-angle refinement".
"""
from __future__ import annotations

import functools
import math
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..graph import EXACT_SCALE, check_contact, segments_feasible

__all__ = ["RefineResult", "refine_path", "shortcut", "smooth", "path_length", "path_feasible", "check_path", "convex_corners", "METHODS"]


#: What produced a refined path: the smooth pass, the exact shortcut, or nothing (the input path).
METHODS = ("continuous", "shortcut", "none")

#: With corner candidates, points along the segments are kept only this close (px, beyond the robot
#: radius) to an obstacle: the corners are where a taut string turns, the points are a fallback.
POINT_CLEARANCE = 1.5


class RefineResult(NamedTuple):
    """One refined path (pixels: x = column, y = row).

    Attributes:
      xy: f64 [m, 2] the final path, start first, goal last.
      length: its length, px (never above ``lattice_length``).
      lattice_xy: f64 [k, 2] the input path (the colony's lattice path in :func:`pipeline.plan`).
      lattice_length: its length, px.
      method: ``"continuous"`` (the smooth pass was accepted), ``"shortcut"`` (the string-pulled
        path) or ``"none"`` (nothing shorter was found: ``xy`` is the input).
      valid: every segment of ``xy`` passes the exact collision rule (always True: an invalid
        candidate is never returned; kept for the record).
      shortcut_xy: f64 [s, 2] the string-pulled path; shortcut_length: its length, px.
      continuous_length: the smooth pass's length (None when it did not run).
      rejected: why the smooth pass was not taken (``""`` when taken or not run), e.g.
        ``"segment 12 breaks the collision rule"`` or ``"longer than the input path"``.
      n_candidates: candidates of the last shortcut pass; passes: shortcut passes run.
      timing: seconds: ``shortcut_s``, ``continuous_s`` (incl. compiling), ``validate_s``.
    """

    xy: np.ndarray
    length: float
    lattice_xy: np.ndarray
    lattice_length: float
    method: str
    valid: bool
    shortcut_xy: np.ndarray
    shortcut_length: float
    continuous_length: float | None
    rejected: str
    n_candidates: int
    passes: int
    timing: dict


# ----------------------------------------------------------------------------------------------
# Paths and the exact rule
# ----------------------------------------------------------------------------------------------
def path_length(xy) -> float:
    """Length of a polyline f [m, 2], px (float64, summed in path order)."""
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) < 2:
        return 0.0
    d = np.diff(xy, axis=0)
    return float(np.sum(np.hypot(d[:, 0], d[:, 1])))


def path_feasible(problem, xy) -> np.ndarray:
    """bool [m - 1]: each segment of ``xy`` f [m, 2] under the problem's exact collision rule
    (``problem.inflated``, ``problem.contact``); points must be on the 1/EXACT_SCALE px grid."""
    xy = np.asarray(xy, dtype=np.float64)
    return segments_feasible(problem.inflated, xy[:-1], xy[1:], problem.contact)


def check_path(problem, xy, name: str = "path") -> np.ndarray:
    """The path as f64 [m, 2] if it can be refined, else ``ValueError`` naming what is wrong:
    fewer than two points, a wrong shape, NaN or infinity, a point off the 1/EXACT_SCALE px grid,
    or a segment that breaks the collision rule (by index and endpoints)."""
    xy = np.asarray(xy, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[-1] != 2:
        raise ValueError(f"refine_path {name} must be an [m, 2] array of (x, y) pixels, got shape {xy.shape}")
    if len(xy) < 2:
        raise ValueError(f"refine_path {name} needs at least 2 points (start and goal), got {len(xy)}")
    if not np.isfinite(xy).all():
        i = int(np.nonzero(~np.isfinite(xy).all(axis=1))[0][0])
        raise ValueError(f"refine_path {name} point {i} is not finite: {xy[i].tolist()}")
    off = (np.rint(xy * EXACT_SCALE) != xy * EXACT_SCALE).any(axis=1)
    if off.any():
        i = int(np.nonzero(off)[0][0])
        raise ValueError(f"refine_path {name} point {i} {xy[i].tolist()} is not a multiple of 1/{EXACT_SCALE} px "
                         "(the exact collision rule's grid; round it first)")
    ok = path_feasible(problem, xy)
    if not ok.all():
        i = int(np.nonzero(~ok)[0][0])
        raise ValueError(f"refine_path {name} segment {i} from {xy[i].tolist()} to {xy[i + 1].tolist()} px breaks "
                         f"the collision rule (contact {problem.contact!r}, robot radius {problem.robot_radius:g} px): "
                         "only a collision-free path can be refined")
    return xy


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
    blocked = np.asarray(inflated, dtype=bool)
    h, w = blocked.shape
    pad = np.zeros((h + 2, w + 2), dtype=bool)  # here off the map is free: only real corners count
    pad[1:-1, 1:-1] = blocked
    free_in = np.zeros((h + 2, w + 2), dtype=bool)
    free_in[1:-1, 1:-1] = ~blocked
    out = []
    ys, xs = np.nonzero(blocked)
    for sx in (-1, 1):
        for sy in (-1, 1):
            ok = (free_in[ys + 1, xs + 1 + sx] & free_in[ys + 1 + sy, xs + 1] & free_in[ys + 1 + sy, xs + 1 + sx])
            off = 0.5 if contact == "allowed" else 0.5 + 1.0 / EXACT_SCALE
            out.append(np.stack([xs[ok] + sx * off, ys[ok] + sy * off], axis=1))
    return np.concatenate(out).astype(np.float64) if out else np.zeros((0, 2))


def _corners_near(inflated: np.ndarray, contact: str, xy: np.ndarray, near: float) -> np.ndarray:
    """:func:`convex_corners` of the path's bounding box grown by ``near`` + 3 px: the same
    corners within ``near`` + 1 px of the path as on the whole map (a pixel there has all its
    neighbours in the cut; the cut's own edge, which reads the outside as free, is farther), in
    time proportional to the box, not the map."""
    h, w = inflated.shape
    x0, y0 = np.maximum(np.floor(xy.min(0) - near).astype(np.int64) - 3, 0)
    x1, y1 = np.minimum(np.ceil(xy.max(0) + near).astype(np.int64) + 4, [w, h])
    return convex_corners(inflated[y0:y1, x0:x1], contact) + np.array([x0, y0], dtype=np.float64)


def _project(points: np.ndarray, xy: np.ndarray, s_vert: np.ndarray):
    """(distance to the polyline, arc length of the nearest point) for points f [n, 2]."""
    a, b = xy[:-1], xy[1:]
    ab = b - a
    l2 = np.maximum((ab ** 2).sum(1), 1e-12)
    best_d = np.full(len(points), np.inf)
    best_s = np.zeros(len(points))
    for k0 in range(0, len(a), 256):  # [n, <=256] blocks
        sl = slice(k0, k0 + 256)
        t = np.clip(((points[:, None, :] - a[None, sl]) * ab[None, sl]).sum(-1) / l2[None, sl], 0.0, 1.0)
        near = a[None, sl] + t[..., None] * ab[None, sl]
        d = np.hypot(*(points[:, None, :] - near).transpose(2, 0, 1))
        k = d.argmin(1)
        dk = d[np.arange(len(points)), k]
        better = dk < best_d
        seg_len = np.sqrt(l2[sl])
        best_s = np.where(better, s_vert[sl][k] + t[np.arange(len(points)), k] * seg_len[k], best_s)
        best_d = np.where(better, dk, best_d)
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
            d, sc = _project(c, xy, s_vert)
            keep = d <= near
            eps = min(1e-6, total * 1e-9)
            pts.append(c[keep]), s.append(np.clip(sc[keep], eps, total - eps))
            kind.append(np.full(int(keep.sum()), 2, dtype=np.int8))
    pts, s, kind = np.concatenate(pts), np.concatenate(s), np.concatenate(kind)
    order = np.lexsort((kind, s))  # by arc length; a vertex first on a tie
    pts, kind, s = pts[order], kind[order], s[order]
    return pts, np.nonzero(kind == 0)[0], s


def _near_path(points: np.ndarray, xy: np.ndarray, near: float) -> np.ndarray:
    """The points f [n, 2] that may lie within ``near`` px of the polyline ``xy``: those within
    ``near`` + 0.3 px of one of its points every <= 0.5 px (a k-d tree), a superset of the
    exact test :func:`_project` makes on them (time: the points near the path, not the map)."""
    if len(points) == 0:
        return points
    from scipy.spatial import cKDTree

    dense = _resample(xy, 0.5) if len(xy) > 1 else xy
    d, _ = cKDTree(dense).query(points, distance_upper_bound=near + 0.3)
    return points[np.isfinite(d)]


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


def shortcut(problem, xy, *, step: float = 1.0, near: float | None = None, corners: bool = True,
             max_passes: int = 4, checked: bool = False, window: float | None = None):
    """String pulling with the exact rule: the shortest chain of mutually visible candidates.

    Args:
      problem: a :class:`graph.Problem` (its ``inflated`` map, ``distance``, ``robot_radius``
        and ``contact``).
      xy: f [m, 2] a collision-free path (pixels on the 1/EXACT_SCALE grid), start first.
      step: candidates every <= ``step`` px along each segment (px > 0; None: none), in the first
        pass; later passes use the vertices and corners only (the path then bends at corners).
      near: corners within this distance (px) of the path; default ``max(3, problem.spacing)``.
        Points along the segments are kept within this clearance (px beyond the robot radius) of
        an obstacle, within :data:`POINT_CLEARANCE` when corners are used.
      corners: also the convex obstacle corners near the path (:func:`convex_corners`).
      max_passes: passes at most (each on the previous output, while it gets shorter).
      checked: ``xy`` went through :func:`check_path` already.
      window: px of arc length (> 0, ``math.inf`` allowed; default the larger of
        :data:`WINDOW` and 2 x ``problem.radius``): a pass tests the visibility of every
        two candidates at most this far apart along the path, and of every two of the path's
        vertices (:func:`_candidate_pairs`); the shortest chain is exact over those pairs, and
        the work grows with the path's length, not its square. ``math.inf``: every pair.
    Returns:
      (f64 [k, 2] the path, n_candidates of the last pass, passes run). Never longer than ``xy``;
      start and goal unchanged.
    """
    xy = np.asarray(xy, dtype=np.float64) if checked else check_path(problem, xy)
    if step is not None and not (step > 0 and math.isfinite(step)):
        raise ValueError(f"shortcut step must be None or a finite number > 0 px, got {step!r}")
    near = max(3.0, float(problem.spacing)) if near is None else float(near)
    if not (near >= 0 and math.isfinite(near)):
        raise ValueError(f"shortcut near must be a finite number >= 0 px, got {near!r}")
    window = max(WINDOW, 2.0 * float(problem.radius)) if window is None else window
    if not (isinstance(window, (int, float, np.integer, np.floating)) and window > 0):
        raise ValueError(f"shortcut window must be a number > 0 px (math.inf: every pair), got {window!r}")
    cs = _corners_near(problem.inflated, problem.contact, xy, near) if corners else None
    best, best_len = xy, path_length(xy)
    n_cand, passes = len(xy), 0
    for _ in range(int(max_passes)):
        pts, vert, s = _candidates(problem, best, step if passes == 0 or cs is None else None, near, cs)
        chain = _shortest_chain(problem, pts, vert, s, window)
        passes += 1
        n_cand = len(pts)
        new = pts[chain]
        new_len = path_length(new)
        if not new_len < best_len - 1e-9:
            break
        best, best_len = new, new_len
    return best, n_cand, passes


# ----------------------------------------------------------------------------------------------
# Continuous: optax on the resampled path
# ----------------------------------------------------------------------------------------------
def _resample(xy: np.ndarray, ds: float) -> np.ndarray:
    """Points every <= ds px along the polyline (its vertices included), f64 [k, 2]."""
    out = [xy[:1]]
    for a, b in zip(xy[:-1], xy[1:]):
        n = max(int(math.ceil(math.hypot(*(b - a)) / ds)), 1)
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


def _bilinear(field, p):
    """field [H, W] at points p [..., 2] (x, y), pixel centres at integers, clamped at the edge."""
    h, w = field.shape
    x = jnp.clip(p[..., 0], 0.0, w - 1.0)
    y = jnp.clip(p[..., 1], 0.0, h - 1.0)
    x0 = jnp.clip(jnp.floor(x), 0, w - 2).astype(jnp.int32)
    y0 = jnp.clip(jnp.floor(y), 0, h - 2).astype(jnp.int32)
    fx, fy = x - x0, y - y0
    f00, f01 = field[y0, x0], field[y0, x0 + 1]
    f10, f11 = field[y0 + 1, x0], field[y0 + 1, x0 + 1]
    return (1 - fy) * ((1 - fx) * f00 + fx * f01) + fy * ((1 - fx) * f10 + fx * f11)


@functools.partial(jax.jit, static_argnames=("steps",))
def _optimise(pts, n_real, clearance, weights, lr, steps: int):
    """Adam on the interior points of pts f32 [N, 2] (the first ``n_real`` are the path, the rest
    repeat the goal). weights = (w_smooth, w_clear, margin, tau, ds). Returns (points, loss history)."""
    w_smooth, w_clear, margin, tau, ds = weights[0], weights[1], weights[2], weights[3], weights[4]
    idx = jnp.arange(pts.shape[0])
    free = ((idx > 0) & (idx < n_real - 1))[:, None]
    seg_real = idx[:-1] < n_real - 1
    turn_real = idx[:-2] < n_real - 2

    def loss(p):
        d = p[1:] - p[:-1]
        seg = jnp.sqrt((d ** 2).sum(-1) + 1e-9)
        length = jnp.sum(jnp.where(seg_real, seg, 0.0))
        u = d / seg[:, None]
        cos = (u[:-1] * u[1:]).sum(-1)
        smooth = jnp.sum(jnp.where(turn_real, 2.0 * (1.0 - cos), 0.0))
        mids = 0.5 * (p[1:] + p[:-1])
        c_pts = _bilinear(clearance, p)
        c_mid = _bilinear(clearance, mids)
        pen = (jnp.sum(jnp.where(idx < n_real, tau * jax.nn.softplus((margin - c_pts) / tau), 0.0))
               + jnp.sum(jnp.where(seg_real, tau * jax.nn.softplus((margin - c_mid) / tau), 0.0)))
        return length + w_smooth * smooth + w_clear * 0.5 * ds * pen

    import optax  # here, not at import: ~60 ms that only the continuous pass needs

    opt = optax.adam(lr)

    def body(state, _):
        p, s = state
        val, g = jax.value_and_grad(loss)(p)
        upd, s = opt.update(jnp.where(free, g, 0.0), s, p)
        return (p + jnp.where(free, upd, 0.0), s), val

    (p, _), hist = jax.lax.scan(body, (pts, opt.init(pts)), None, length=steps)
    return p, hist


def smooth(problem, xy, *, steps: int = 300, lr: float = 0.05, w_smooth: float = 2.0, w_clear: float = 4.0,
           margin: float = 1.5, tau: float = 0.25, resample: float = 2.0) -> np.ndarray:
    """The continuous pass (not validated; :func:`refine_path` validates it).

    Args:
      problem: its ``distance`` (pixel centre to the nearest obstacle pixel centre) and
        ``robot_radius`` give the clearance c = distance - robot_radius (bilinear).
      xy: f [m, 2] the path to start from (start and goal stay fixed).
      steps: Adam steps (static: one compile per step count and point bucket); lr: its learning
        rate, px per step.
      w_smooth: weight of sum 2 (1 - cos turn) over the resampled points.
      w_clear, margin, tau: ``w_clear * integral softplus((margin - c) / tau) tau ds``: clearance
        below ``margin`` px costs about ``w_clear`` per px of path and px of intrusion.
      resample: points every <= ``resample`` px.
    Returns:
      f64 [k, 2] on the 1/EXACT_SCALE grid, start and goal exactly as given.
    """
    xy = np.asarray(xy, dtype=np.float64)
    dense = _resample(xy, float(resample))
    n = len(dense)
    bucket = max(16, 1 << (n - 1).bit_length())
    pts = np.concatenate([dense, np.repeat(dense[-1:], bucket - n, axis=0)])
    h, w = problem.distance.shape
    clearance = np.minimum(np.asarray(problem.distance, np.float64), h + w) - problem.robot_radius
    weights = jnp.asarray([w_smooth, w_clear, margin, tau, resample], jnp.float32)
    p, _ = _optimise(jnp.asarray(pts, jnp.float32), jnp.int32(n), jnp.asarray(clearance, jnp.float32), weights,
                     jnp.float32(lr), steps=int(steps))
    out = _snap(np.asarray(p, dtype=np.float64)[:n])
    out[0], out[-1] = xy[0], xy[-1]
    return out


# ----------------------------------------------------------------------------------------------
# The public entry point
# ----------------------------------------------------------------------------------------------
def refine_path(problem, xy, *, continuous: bool = True, step: float = 1.0, near: float | None = None,
                corners: bool = True, max_passes: int = 4, window: float | None = None, steps: int = 300, lr: float = 0.05,
                w_smooth: float = 2.0, w_clear: float = 4.0, margin: float = 1.5, tau: float = 0.25,
                resample: float = 2.0) -> RefineResult:
    """Shortens a collision-free path with the exact rule, then (optionally) smooths it.

    Args:
      problem: the :class:`graph.Problem` the path was planned on (map, inflation, contact).
      xy: f [m, 2] (x, y) pixels, start first, goal last, every segment collision-free, every
        point a multiple of 1/EXACT_SCALE px (lattice points and this function's outputs are).
      continuous: run the smooth pass after the shortcut (:func:`smooth`).
      step, near, corners, max_passes, window: the shortcut's candidates and pairs (:func:`shortcut`).
      steps, lr, w_smooth, w_clear, margin, tau, resample: the smooth pass (:func:`smooth`).
    Returns:
      :class:`RefineResult`: never longer than the input, start and goal unchanged, every
      segment checked with the exact rule. The smooth pass is taken only when it passes that
      check and is not longer than the input; else the shortcut path (``rejected`` says why).
    Raises:
      ValueError: fewer than 2 points, NaN, a point off the grid, a colliding input segment
        (:func:`check_path`), or a bad setting.
    """
    for name, v, lo in (("steps", steps, 1), ("max_passes", max_passes, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"refine_path {name} must be an integer >= {lo}, got {v!r}")
    for name, v in (("lr", lr), ("resample", resample), ("tau", tau)):
        if not (isinstance(v, (int, float, np.floating, np.integer)) and v > 0 and math.isfinite(v)):
            raise ValueError(f"refine_path {name} must be a finite number > 0, got {v!r}")
    for name, v in (("w_smooth", w_smooth), ("w_clear", w_clear), ("margin", margin)):
        if not (isinstance(v, (int, float, np.floating, np.integer)) and v >= 0 and math.isfinite(v)):
            raise ValueError(f"refine_path {name} must be a finite number >= 0, got {v!r}")
    timing = {}
    t = time.perf_counter()
    xy = check_path(problem, xy)
    in_len = path_length(xy)
    sc, n_cand, passes = shortcut(problem, xy, step=step, near=near, corners=corners, max_passes=max_passes,
                                  checked=True, window=window)
    sc_len = path_length(sc)
    if not sc_len <= in_len:  # cannot happen (the input chain is in the graph); belt and braces
        sc, sc_len = xy, in_len
    timing["shortcut_s"] = time.perf_counter() - t
    final, final_len = sc, sc_len
    method = "shortcut" if sc_len < in_len else "none"
    cont_len, rejected = None, ""
    if continuous:
        t = time.perf_counter()
        cand = smooth(problem, sc, steps=steps, lr=lr, w_smooth=w_smooth, w_clear=w_clear, margin=margin, tau=tau,
                      resample=resample)
        timing["continuous_s"] = time.perf_counter() - t
        t = time.perf_counter()
        cont_len = path_length(cand)
        ok = path_feasible(problem, cand) if np.isfinite(cand).all() else np.zeros(len(cand) - 1, bool)
        timing["validate_s"] = time.perf_counter() - t
        if not ok.all():
            k = int(np.nonzero(~ok)[0][0])
            rejected = f"segment {k} of the smooth path breaks the collision rule"
        elif not cont_len <= in_len:
            rejected = f"the smooth path ({cont_len:.4f} px) is longer than the input path ({in_len:.4f} px)"
        else:
            final, final_len, method = cand, cont_len, "continuous"
    t = time.perf_counter()
    valid = bool(path_feasible(problem, final).all())
    timing["validate_s"] = timing.get("validate_s", 0.0) + time.perf_counter() - t
    return RefineResult(xy=final, length=final_len, lattice_xy=xy, lattice_length=in_len, method=method,
                        valid=valid, shortcut_xy=sc, shortcut_length=sc_len, continuous_length=cont_len,
                        rejected=rejected, n_candidates=n_cand, passes=passes, timing=timing)
