"""Search boxes for the tuned fields and the checks on tuning inputs."""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from ...util import check_range, check_type
from ..kinematics import DiffDrive
from ..types import PursuitConfig, PursuitParams
from .types import SIGMOID_MARGIN, TUNED, U_MAX, U_MIN, Array

__all__ = ["clip_start", "constrain", "default_boxes", "unconstrain"]


# --------------------------------------------------------------------------------------------
# Boxes and the unconstrained parametrisation
# --------------------------------------------------------------------------------------------


def default_boxes(robot: DiffDrive = DiffDrive()) -> dict[str, tuple[float, float]]:
    """The boxes the tuned numbers live in: name -> (lo, hi).

    lookahead 0.1-1.5 m; speed 0.05 m/s to the robot's top speed (max wheel speed x wheel radius,
    1.0 m/s for ``DiffDrive()``; 2 m/s for an unlimited robot); lookahead gain 0-2 s, curvature
    slow-down radius 0-2 m, approach slow-down distance 0-2 m (0 = that regulation off).
    """
    top = float(np.min(np.asarray(robot.max_wheel_speed) * np.asarray(robot.wheel_radius_m)))
    top = 2.0 if not math.isfinite(top) else top
    if top <= 0.05:
        raise ValueError(f"the robot's top speed {top:g} m/s (max_wheel_speed x wheel_radius_m) is not above the "
                         "0.05 m/s lower end of the speed box")
    return {"lookahead_m": (0.1, 1.5), "v_m_s": (0.05, top), "lookahead_gain_s": (0.0, 2.0),
            "curvature_slowdown_radius_m": (0.0, 2.0), "approach_slowdown_dist_m": (0.0, 2.0)}


def _check_boxes(boxes, robot) -> tuple[np.ndarray, np.ndarray]:
    """(lo f64[K], hi f64[K]) of ``boxes`` (None = ``default_boxes(robot)``), checked."""
    boxes = default_boxes(robot) if boxes is None else dict(boxes)
    unknown = set(boxes) - set(TUNED)
    if unknown or set(boxes) != set(TUNED):
        raise ValueError(f"boxes must name exactly {TUNED}, got {tuple(boxes)}")
    lo, hi = [], []
    for name in TUNED:
        try:
            a, b = (float(v) for v in boxes[name])
        except (TypeError, ValueError):
            raise ValueError(f"boxes[{name!r}] must be (lo, hi), got {boxes[name]!r}") from None
        positive = name in ("lookahead_m", "v_m_s")
        if not (math.isfinite(a) and math.isfinite(b) and a < b and (a > 0 if positive else a >= 0)):
            raise ValueError(f"boxes[{name!r}] = ({a:g}, {b:g}) must be finite with "
                             f"{'0 < lo' if positive else '0 <= lo'} < hi")
        lo.append(a)
        hi.append(b)
    return np.asarray(lo), np.asarray(hi)


def constrain(u: Array, lo: Array, hi: Array, base: PursuitParams) -> PursuitParams:
    """u f32[..., K] in [U_MIN, U_MAX] -> ``base`` with the TUNED fields
    lo + (hi - lo) (sigmoid(u) - A) / (1 - 2 A), A = ``SIGMOID_MARGIN`` (smooth; exact box ends)."""
    a = SIGMOID_MARGIN
    x = lo + (hi - lo) * (jax.nn.sigmoid(u) - a) / (1.0 - 2.0 * a)
    return _replace(base, {name: x[..., k] for k, name in enumerate(TUNED)})


def _replace(params: PursuitParams, fields: dict) -> PursuitParams:
    """``dataclasses.replace`` without the construction checks (traced values)."""
    leaves = {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
    leaves.update(fields)
    return jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(params),
                                        [leaves[f.name] for f in dataclasses.fields(params)])


def unconstrain(params: PursuitParams, lo, hi) -> np.ndarray:
    """The u of ``params`` (leaves f[] or f[N], inside the boxes), host-side: f64[..., K] in
    [U_MIN, U_MAX] (the inverse of :func:`constrain`; a box end maps to U_MIN / U_MAX)."""
    x = np.stack(np.broadcast_arrays(*[np.asarray(getattr(params, n), np.float64) for n in TUNED]), axis=-1)
    sig = SIGMOID_MARGIN + (1.0 - 2.0 * SIGMOID_MARGIN) * np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return np.clip(np.log(sig) - np.log1p(-sig), U_MIN, U_MAX)


# --------------------------------------------------------------------------------------------
# Input checks (host side, before anything compiles)
# --------------------------------------------------------------------------------------------


def _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config):
    """Checked device arrays (paths f[N, M, 2], n_valid i32[N], starts f[N, 3], field f[H, W], res f[])."""
    check_type(config, PursuitConfig, "config must be a PursuitConfig")
    if not config.regulated:
        raise ValueError("config.regulated must be True: three of the tuned numbers are the regulation gains")
    check_type(robot, DiffDrive, "robot must be a DiffDrive")
    p = np.asarray(paths_m)
    m = config.max_waypoints
    if p.ndim != 3 or p.shape[1:] != (m, 2) or p.shape[0] < 1:
        raise ValueError(f"paths_m must have shape (N, max_waypoints={m}, 2) with N >= 1, got {p.shape}")
    if not np.issubdtype(p.dtype, np.number):
        raise ValueError(f"paths_m must be numbers, got dtype {p.dtype}")
    if not np.all(np.isfinite(p)):
        bad = np.argwhere(~np.isfinite(p))[0]
        raise ValueError(f"paths_m must be finite (pad with pursuit.pad_path, which repeats the last waypoint); "
                         f"got {p[tuple(bad)]} at path {bad[0]}, row {bad[1]}")
    n = p.shape[0]
    k = np.asarray(n_valid)
    if k.shape != (n,) or not np.issubdtype(k.dtype, np.integer):
        raise ValueError(f"n_valid must be integers of shape ({n},), got dtype {k.dtype}, shape {k.shape}")
    if np.any((k < 2) | (k > m)):
        i = int(np.nonzero((k < 2) | (k > m))[0][0])
        raise ValueError(f"n_valid[{i}] = {int(k[i])} is outside the allowed range [2, {m}]")
    s = np.asarray(starts)
    if s.shape != (n, 3) or not np.issubdtype(s.dtype, np.number) or not np.all(np.isfinite(s)):
        raise ValueError(f"starts must be finite with shape ({n}, 3), got shape {s.shape}"
                         + ("" if s.shape != (n, 3) else " with non-finite entries"))
    if distance_px is None:
        raise ValueError("distance_px is required (maps.distance_field_px of the map): the objective has a "
                         "clearance term")
    f = np.asarray(distance_px)
    if f.ndim != 2 or min(f.shape) < 1 or not np.all(np.isfinite(f)):
        raise ValueError(f"distance_px must be a finite [H, W] field (maps.distance_field_px), got shape {f.shape}")
    if resolution_m is None:
        raise ValueError("resolution_m is required with distance_px")
    check_range("tune", "resolution_m", resolution_m, 0.0, lo_open=True)
    dtype = jnp.float64 if (p.dtype == np.float64 and jax.config.jax_enable_x64) else jnp.float32
    return (jnp.asarray(p, dtype), jnp.asarray(k, jnp.int32), jnp.asarray(s, dtype), jnp.asarray(f, dtype),
            jnp.asarray(resolution_m, dtype))


def _check_init(init, lo, hi, n):
    check_type(init, PursuitParams, "init must be a PursuitParams")
    for k, name in enumerate(TUNED):
        x = np.asarray(getattr(init, name), np.float64)
        if x.shape not in ((), (n,)):
            raise ValueError(f"init.{name} must be a number or have shape ({n},), got shape {x.shape}")
        out = (x < lo[k]) | (x > hi[k])
        if np.any(out):
            raise ValueError(f"init.{name} = {float(x[out].ravel()[0]) if x.ndim else float(x)!r} "
                             f"is outside its box [{lo[k]:g}, {hi[k]:g}] (default_boxes / boxes=)")
    for f in dataclasses.fields(init):
        x = np.asarray(getattr(init, f.name))
        if x.shape not in ((), (n,)):
            raise ValueError(f"init.{f.name} must be a number or have shape ({n},), got shape {x.shape}")


def clip_start(start: dict, lo, hi) -> dict:
    """A start's TUNED values clipped into the boxes (e.g. ``DEFAULT_STARTS``' 0.8 m/s for a robot
    slower than that)."""
    out = dict(start)
    for k, name in enumerate(TUNED):
        if name in out:
            out[name] = float(np.clip(out[name], lo[k], hi[k]))
    return out
