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

from ..graph import EXACT_SCALE, segments_feasible
from .visibility import (
    WINDOW,
    _candidates,
    _corners_near,
    _resample,
    _shortest_chain,
    _snap,
    convex_corners,
)

__all__ = ["RefineResult", "refine_path", "shortcut", "smooth", "path_length", "path_feasible", "check_path", "convex_corners", "METHODS"]


#: What produced a refined path: the smooth pass, the exact shortcut, or nothing (the input path).
METHODS = ("continuous", "shortcut", "none")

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


# ----------------------------------------------------------------------------------------------
# Shortcut: the shortest chain of visible candidates (visibility.py), pass after pass
# ----------------------------------------------------------------------------------------------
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
        an obstacle, within :data:`visibility.POINT_CLEARANCE` when corners are used.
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
