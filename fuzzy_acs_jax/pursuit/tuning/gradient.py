"""Gradient tuning of the pursuit parameters (optax) and the gradient check."""
from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ...util import check_choice, check_int, check_range, check_type
from ..kinematics import DiffDrive
from ..rollouts import rollout_batch
from ..types import PursuitConfig, PursuitParams
from .boxes import _check_boxes, _check_init, _check_inputs, _replace, constrain, unconstrain
from .objectives import _evaluate, _leaves_as, evaluate
from .types import LAYOUTS, SCHEDULES, SIGMOID_MARGIN, TUNED, U_MAX, U_MIN, ObjectiveWeights, Temperatures, TuneResult

__all__ = ["gradient_check", "tune", "tuning_horizon"]


# --------------------------------------------------------------------------------------------
# Gradient tuning
# --------------------------------------------------------------------------------------------


@functools.partial(jax.jit, static_argnames=("config", "steps", "layout", "n_starts", "schedule"))
def _tune_program(paths, n_valid, starts, dist, res, robot, init, lo, hi, u0, lr, weights, temps, final_temps, *,
                  config: PursuitConfig, steps: int, layout: str, n_starts: int, schedule: str):
    """Adam over u f[S * N, K] for ``steps`` steps; the best iterate per path by the true objective.

    Run r = s * N + i is path i from start s (``init`` and ``u0`` hold the S starts, start 0 the
    reference). One scan of steps + 2 evaluations (value and gradient of the summed surrogate, the
    true objective and the metrics from the same rollouts): k = -1 is each start exactly as given
    (no update), k = 0 .. steps - 1 the Adam iterates, k = steps the last iterate (no update). A
    single rollout program (compile time); the kept iterate's metrics and gradient are those of
    the evaluation that found it. Then, per path, the best of its S runs (ties: the lower start).
    """
    n = paths.shape[0]
    rows = n * n_starts
    dtype = paths.dtype
    tile = lambda x: jnp.tile(x, (n_starts,) + (1,) * (x.ndim - 1))  # noqa: E731
    paths, n_valid, starts, robot = tile(paths), tile(n_valid), tile(starts), jax.tree.map(tile, robot)

    def loss(u, k):
        params = jax.tree.map(lambda a, b: jnp.where(k < 0, a, b), init, constrain(u, lo, hi, init))
        frac = jnp.clip(k, 0, steps - 1).astype(dtype) / max(steps - 1, 1)  # geometric from temps to final_temps
        temps_k = jax.tree.map(lambda a, b: a * (b / a) ** frac, temps, final_temps)
        surr, true, met = _evaluate(params, paths, n_valid, starts, dist, res, robot, weights, temps_k, config,
                                    layout)
        return jnp.sum(surr), (surr, true, met)

    grad_fn = jax.value_and_grad(loss, has_aux=True)
    opt = optax.adam(lr if schedule == "constant" else optax.cosine_decay_schedule(lr, steps, alpha=0.1))

    def body(carry, k):
        u, state, best = carry
        (_, (surr, true, met)), g = grad_fn(u, k)
        g = jnp.where(jnp.isfinite(g), g, 0.0)
        better = (true < best["objective"]) | (k < 0)  # NaN never wins; k = -1 sets the start
        pick = lambda new, old: jnp.where(better.reshape((rows,) + (1,) * (new.ndim - 1)), new, old)  # noqa: E731
        found = dict(u=u, objective=true, step=jnp.full((rows,), k, jnp.int32), surrogate=surr,
                     gradient=jnp.where(k < 0, jnp.nan, g), metrics=met)
        best = jax.tree.map(pick, found, best)
        upd, new_state = opt.update(g, state, u)
        move = (k >= 0) & (k < steps)
        u = jnp.where(move, jnp.clip(optax.apply_updates(u, upd), U_MIN, U_MAX), u)  # projected onto the box
        state = jax.tree.map(lambda a, b: jnp.where(move, a, b), new_state, state)
        return (u, state, best), (surr, true)

    met_shape = jax.eval_shape(lambda p: rollout_batch(paths, n_valid, starts, p, robot, config, dist, res)[1], init)
    best0 = dict(u=u0, objective=jnp.full((rows,), jnp.inf, dtype), step=jnp.full((rows,), -1, jnp.int32),
                 surrogate=jnp.zeros((rows,), dtype), gradient=jnp.zeros_like(u0),
                 metrics=jax.tree.map(lambda sd: jnp.zeros(sd.shape, sd.dtype), met_shape))
    (_, _, best), (hist, true_hist) = jax.lax.scan(body, (u0, opt.init(u0), best0),
                                                   jnp.arange(-1, steps + 1, dtype=jnp.int32))
    params = jax.tree.map(lambda a, b: jnp.where(best["step"] < 0, a, b), init, constrain(best["u"], lo, hi, init))
    # per path, the best of its runs
    obj = best["objective"].reshape(n_starts, n)
    win = jnp.argmin(jnp.where(jnp.isnan(obj), jnp.inf, obj), axis=0).astype(jnp.int32)  # [N]
    row = win * n + jnp.arange(n, dtype=jnp.int32)
    at = lambda x: x[row]  # noqa: E731
    return TuneResult(params=jax.tree.map(at, params), objective=at(best["objective"]),
                      init_objective=true_hist[0, :n], final_objective=true_hist[-1][row],
                      history=hist[1:-1][:, row], objective_history=true_hist[1:-1][:, row],
                      best_step=at(best["step"]), metrics=jax.tree.map(at, best["metrics"]),
                      surrogate=at(best["surrogate"]), gradient=best["gradient"][row], start_index=win)


def tuning_horizon(length_m: float, v_m_s: float, dt: float) -> int:
    """Steps for tuning: 1.5 x the path's driving time at ``v_m_s``, plus 10 s (100 steps at dt 0.1).

    Shorter than ``following.horizon_for`` (3x, at least 1000 steps): every step costs, and a
    slower controller that misses the goal still ranks behind (it pays horizon + rest / v).
    """
    check_range("tuning_horizon", "length_m", length_m, 0.0)
    check_range("tuning_horizon", "v_m_s", v_m_s, 0.0, lo_open=True)
    check_range("tuning_horizon", "dt", dt, 0.0, lo_open=True)
    return int(math.ceil(1.5 * length_m / (v_m_s * dt) + 10.0 / dt))


def _start_params(init: PursuitParams, start, lo, hi, n: int, s: int) -> PursuitParams:
    """``starts[s - 1]`` as PursuitParams (a dict overrides TUNED fields of ``init``), checked."""
    if isinstance(start, dict):
        unknown = set(start) - set(TUNED)
        if unknown:
            raise ValueError(f"starts[{s - 1}] may only set {TUNED}, got {sorted(unknown)}")
        start = dataclasses.replace(init, **{k: v for k, v in start.items()})
    check_type(start, PursuitParams, f"starts[{s - 1}] must be a dict of TUNED values or a PursuitParams")
    for k, name in enumerate(TUNED):
        x = np.asarray(getattr(start, name), np.float64)
        if x.shape not in ((), (n,)) or np.any((x < lo[k]) | (x > hi[k])):
            raise ValueError(f"starts[{s - 1}].{name} = {x.tolist()!r} must be a number or shape ({n},) inside "
                             f"its box [{lo[k]:g}, {hi[k]:g}]")
    return start


def tune(
    paths_m,
    n_valid,
    starts,
    distance_px,
    resolution_m,
    robot: DiffDrive = DiffDrive(),
    config: PursuitConfig = PursuitConfig(horizon=1000, regulated=True),
    init: PursuitParams = PursuitParams(),
    *,
    steps: int = 100,
    learning_rate: float = 0.1,
    weights: ObjectiveWeights = ObjectiveWeights(),
    temps: Temperatures = Temperatures(),
    final_temps: Temperatures | None = None,
    schedule: str = "cosine",
    boxes: dict | None = None,
    extra_starts=(),
    layout: str = "batch",
) -> TuneResult:
    """Tunes the TUNED numbers of every path at once with ``optax.adam`` on the surrogate.

    Each path has its own parameters (the surrogates add up, so the gradient of the sum is every
    path's own gradient); the whole loop is one jitted ``lax.scan`` over the Adam steps. The true
    objective of every iterate comes from the same rollout; the best iterate of each path (its
    start, evaluated exactly as given, included) is returned, so ``objective <= init_objective``.

    With ``extra_starts``, Adam also runs from each of them (S = 1 + len(extra_starts) runs per
    path, all in the same batch: S x N rollouts per step) and the best iterate over all runs is
    kept. Gradients cannot leave a regulation gain's dead zone (a curvature slow-down radius below
    every turn radius, an approach distance inside the goal radius change nothing), so a start
    with the regulation on (``DEFAULT_STARTS``) reaches what MATLAB's start cannot.

    Args:
        paths_m: f32[N, M, 2] padded paths [m] (``pursuit.pad_path``), M = config.max_waypoints.
        n_valid: int32[N] valid rows per path, in [2, M].
        starts: f32[N, 3] start poses (x [m], y [m], theta [rad]).
        distance_px: f32[H, W] ``maps.distance_field_px`` of the map the paths are on.
        resolution_m: metres per pixel.
        robot: the robot (shared).
        config: static; ``regulated`` must be True. The horizon should leave time for the slowest
            speed of interest (a robot stopped by the horizon pays horizon + rest / v).
        init: the reference and first start, leaves f32[] or f32[N]; the TUNED fields must lie in
            their boxes.
        steps: Adam steps (>= 1, static: one compile per value).
        learning_rate: Adam's step in u (the box coordinates before the sigmoid; the box spans
            u in [-2.94, 2.94]), > 0.
        weights, temps: :class:`ObjectiveWeights`, :class:`Temperatures`.
        final_temps: the temperatures of the last step, reached geometrically from ``temps``
            (default: ``temps`` throughout).
        schedule: ``"cosine"`` (default: ``optax.cosine_decay_schedule`` from ``learning_rate``
            down to 10 % of it at the last step) or ``"constant"``.
        boxes: name -> (lo, hi) for every TUNED name; default :func:`default_boxes` (robot).
        extra_starts: more starting points: dicts of TUNED values replacing ``init``'s (e.g.
            ``DEFAULT_STARTS``) or PursuitParams, leaves f32[] or f32[N], inside the boxes.
        layout: ``"batch"`` (default, faster on CPU) or ``"vmap"``; see ``LAYOUTS``.

    Returns:
        :class:`TuneResult`.
    """
    check_int("tune", "steps", steps, lo=1)
    check_range("tune", "learning_rate", learning_rate, 0.0, lo_open=True)
    check_choice("tune", "layout", layout, LAYOUTS)
    check_choice("tune", "schedule", schedule, SCHEDULES)
    final_temps = temps if final_temps is None else final_temps
    for name, obj, cls in (("weights", weights, ObjectiveWeights), ("temps", temps, Temperatures),
                           ("final_temps", final_temps, Temperatures)):
        check_type(obj, cls, f"{name} must be a {cls.__name__}")
    paths, k, s, f, res = _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config)
    lo, hi = _check_boxes(boxes, robot)
    n = paths.shape[0]
    _check_init(init, lo, hi, n)
    if isinstance(extra_starts, (dict, PursuitParams)):
        extra_starts = (extra_starts,)
    runs = [init] + [_start_params(init, st, lo, hi, n, i + 1) for i, st in enumerate(extra_starts)]
    dt = paths.dtype
    init_all = jax.tree.map(lambda *xs: jnp.concatenate([jnp.broadcast_to(jnp.asarray(x, dt), (n,)) for x in xs]),
                            *runs)
    u0 = jnp.asarray(np.concatenate([np.broadcast_to(unconstrain(r, lo, hi), (n, len(TUNED))) for r in runs]), dt)
    return _tune_program(paths, k, s, f, res, _leaves_as(robot, dt, (n,)), init_all,
                         jnp.asarray(lo, dt), jnp.asarray(hi, dt), u0, jnp.asarray(learning_rate, dt),
                         _leaves_as(weights, dt), _leaves_as(temps, dt), _leaves_as(final_temps, dt),
                         config=config, steps=int(steps), layout=layout, n_starts=len(runs), schedule=schedule)


@functools.partial(jax.jit, static_argnames=("config",))
def _surrogate_grad(u, lo, hi, base, paths, n_valid, starts, dist, res, robot, weights, temps, config):
    """d (sum of the surrogates) / d u, f[N, K]."""
    return jax.grad(lambda u: jnp.sum(_evaluate(constrain(u, lo, hi, base), paths, n_valid, starts, dist, res,
                                                robot, weights, temps, config, "batch")[0]))(u)


def gradient_check(params: PursuitParams, paths_m, n_valid, starts, distance_px, resolution_m,
                   robot: DiffDrive = DiffDrive(), config: PursuitConfig = PursuitConfig(horizon=1000, regulated=True),
                   *, grad=None, weights: ObjectiveWeights = ObjectiveWeights(),
                   temps: Temperatures = Temperatures(), boxes: dict | None = None, h: float = 1e-6,
                   atol: float = 1e-8) -> dict:
    """The surrogate's gradient in u (what Adam follows) against central differences, per path.

    Run it under ``jax.enable_x64(True)`` with float64 inputs: in float32 the rollout's rounding
    swamps a difference quotient of a 1000-step rollout.

    Args:
        params: the point, leaves f[] or f[N] (e.g. ``TuneResult.params``), inside the boxes.
        paths_m, ..., config: as :func:`tune`.
        grad: optional f[N, K] gradient to check (e.g. ``TuneResult.gradient`` of a float64
            ``tune``); default: ``jax.grad`` of the surrogate here.
        weights, temps, boxes: as :func:`tune`.
        h: the difference step in u; atol: the floor of the relative error's denominator.

    Returns:
        dict of NumPy arrays: ``grad`` and ``fd`` f[N, K] (d surrogate / d u, K in TUNED order),
        ``rel_err`` f[N, K] = |grad - fd| / max(|grad|, |fd|, atol), ``at_end`` bool[N, K] (the
        coordinate sits on a box end: the difference quotient reaches past it, where a clamp may
        kink, e.g. the wheel limit at the top speed), ``surrogate`` f[N].
    """
    paths, k, s, f, res = _check_inputs(paths_m, n_valid, starts, distance_px, resolution_m, robot, config)
    lo, hi = _check_boxes(boxes, robot)
    n = paths.shape[0]
    _check_init(params, lo, hi, n)
    check_range("gradient_check", "h", h, 0.0, lo_open=True)
    u_host = np.array(np.broadcast_to(unconstrain(params, lo, hi), (n, len(TUNED))))
    base = jax.tree.map(lambda x: np.broadcast_to(np.asarray(x, np.float64), (n,)), params)
    a = SIGMOID_MARGIN

    def surr(u):  # constrain() on the host (no eager device ops, no range checks past a box end)
        x = lo + (hi - lo) * (1.0 / (1.0 + np.exp(-u)) - a) / (1.0 - 2.0 * a)
        p = _replace(base, {name: x[:, j] for j, name in enumerate(TUNED)})
        return np.asarray(evaluate(p, paths, k, s, f, res, robot, config, weights, temps)[0], np.float64)

    if grad is None:
        dt = paths.dtype
        grad = _surrogate_grad(jnp.asarray(u_host, dt), jnp.asarray(lo, dt), jnp.asarray(hi, dt),
                               _leaves_as(base, dt, (n,)), paths, k, s, f, res, _leaves_as(robot, dt, (n,)),
                               _leaves_as(weights, dt), _leaves_as(temps, dt), config)
    g = np.asarray(grad, np.float64)
    if g.shape != (n, len(TUNED)):
        raise ValueError(f"grad must have shape ({n}, {len(TUNED)}), got {g.shape}")
    eye = np.eye(len(TUNED)) * h
    fd = np.stack([(surr(u_host + eye[j]) - surr(u_host - eye[j])) / (2 * h) for j in range(len(TUNED))], axis=1)
    rel = np.abs(g - fd) / np.maximum(np.maximum(np.abs(g), np.abs(fd)), atol)
    at_end = (u_host <= U_MIN + 1e-9) | (u_host >= U_MAX - 1e-9)
    return {"grad": g, "fd": fd, "rel_err": rel, "at_end": at_end, "surrogate": surr(u_host)}
