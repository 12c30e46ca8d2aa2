"""The pheromone table and its updates: the ACS local update and the global updates by variant.

docs/thesis.md section 1.6 (thesis sections 2.9, 3.3, eq. 2.18; Dorigo & Gambardella 1997; Stuetzle &
Hoos 2000): variants ``thesis``, ``acs1997`` and ``mmas``. The table is kept in the log domain
(``log tau`` and the selection weight's log ``alpha log tau + log eta``), with a lazy evaporation scale.

The update formulas: docs/design/colony.md, "Variants"; the log domain, its lazy scale and its floor:
"The pheromone in the log domain".
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from .params import ColonyConfig, Params

__all__ = ["Pheromone", "BestPath", "RENORM_EVERY", "LOG_EVAP_FLOOR", "init_pheromone", "true_tau", "local_update", "renormalise", "mmas_limits", "GLOBAL_UPDATES", "global_update"]


RENORM_EVERY = 8          # iterations between absorbing the lazy evaporation scale
LOG_EVAP_FLOOR = -50.0    # log(1 - rho) is clamped here (rho = 1: e^-50 of an edge is left)


class Pheromone(NamedTuple):
    """The colony's pheromone table on the compact move layout [n, K]."""

    log_tau: jax.Array    # f32[n, K] log pheromone minus log_scale; -inf on padding slots
    log_w: jax.Array      # f32[n, K] alpha * log_tau + log_eta (selection weight, up to a row
                          #           constant); -inf on padding and on moves with eta = 0
    log_scale: jax.Array  # f32[] lazy evaporation: true log tau = log_tau + log_scale


class BestPath(NamedTuple):
    """A path and its cost (S = max_steps); +inf and -1 padding when there is none."""

    nodes: jax.Array      # i32[S + 1] start first, -1 padded
    slots: jax.Array      # i32[S] compact slot of each move, -1 padded
    length: jax.Array     # f32[] cost (pixels), +inf = no path


def _log1m(x):
    """log(1 - x), clamped at LOG_EVAP_FLOOR."""
    return jnp.maximum(jnp.log1p(-x), LOG_EVAP_FLOOR)


def init_pheromone(log_eta, valid, tau0, alpha) -> Pheromone:
    """Every feasible edge at tau0. log_eta, valid: [n, K]."""
    log_tau = jnp.where(valid, jnp.log(tau0), -jnp.inf).astype(jnp.float32)
    return Pheromone(log_tau, alpha * log_tau + log_eta, jnp.float32(0.0))


def true_tau(ph: Pheromone):
    """f32[n, K] the pheromone itself (an untouched edge may underflow to 0 here, not in ph)."""
    return jnp.exp(ph.log_tau + ph.log_scale)


def _read(ph: Pheromone, rows, cols):
    """True log tau at (rows, cols); rows may be -1 (a value is returned, to be dropped)."""
    return ph.log_tau[jnp.maximum(rows, 0), jnp.maximum(cols, 0)] + ph.log_scale


def _write(ph: Pheromone, rows, cols, log_tau_true, log_eta, alpha) -> Pheromone:
    """Sets the true log tau at (rows, cols) and its weight; entries with rows < 0 are dropped."""
    r = jnp.where(rows >= 0, rows, ph.log_tau.shape[0])
    c = jnp.maximum(cols, 0)
    stored = log_tau_true - ph.log_scale
    eta = log_eta[jnp.maximum(rows, 0), c]
    return ph._replace(log_tau=ph.log_tau.at[r, c].set(stored, mode="drop"),
                       log_w=ph.log_w.at[r, c].set(alpha * stored + eta, mode="drop"))


def local_update(ph: Pheromone, rows, cols, crossings, params: Params, log_eta) -> Pheromone:
    """ACS local update on the edges crossed in one lockstep step.

    Every ant makes its k-th move, then the local updates of that step apply; an edge crossed by
    m ants gets the update m times, in closed form ``(1 - xi)^m tau + (1 - (1 - xi)^m) tau0``.

    Args:
      rows, cols: i32[A] the edge each ant crossed (rows -1: the ant did not move).
      crossings: f32[A] how many ants crossed that edge in this step (>= 1 where rows >= 0).
    """
    decay = jnp.power(1.0 - params.xi, crossings)
    new = jnp.logaddexp(crossings * jnp.log1p(-params.xi) + _read(ph, rows, cols),
                        jnp.log1p(-decay) + jnp.log(params.tau0))
    return _write(ph, rows, cols, new, log_eta, params.alpha)


def _edges(path: BestPath):
    """Rows (source nodes, -1 where no move) and columns of a path's moves."""
    return jnp.where(path.slots >= 0, path.nodes[:-1], -1), path.slots


def _deposit(ph: Pheromone, path: BestPath, log_amount, log_eta, alpha) -> Pheromone:
    """tau += amount on a path's edges (a path never repeats an edge)."""
    rows, cols = _edges(path)
    return _write(ph, rows, cols, jnp.logaddexp(_read(ph, rows, cols), log_amount), log_eta, alpha)


def _log_amount(q, length):
    """log(q / length), -inf when there is no path (length +inf)."""
    ok = jnp.isfinite(length)
    return jnp.where(ok, jnp.log(q) - jnp.log(jnp.where(ok, length, 1.0)), -jnp.inf)


def _evaporate_all(ph: Pheromone, log_keep, alpha, lazy: bool) -> Pheromone:
    """tau <- (1 - rho) tau on every edge: the scalar (lazy) or every entry (eager)."""
    if lazy:
        return ph._replace(log_scale=ph.log_scale + log_keep)
    return ph._replace(log_tau=ph.log_tau + log_keep, log_w=ph.log_w + alpha * log_keep)


def renormalise(ph: Pheromone, alpha) -> Pheromone:
    """Absorbs the lazy scale into the table (no value or choice changes)."""
    return Pheromone(ph.log_tau + ph.log_scale, ph.log_w + alpha * ph.log_scale, jnp.zeros_like(ph.log_scale))


def thesis_update(ph, ib: BestPath, gb: BestPath, params: Params, log_eta, graph, config: ColonyConfig):
    """Evaporation of every edge (eq. 2.18), then the c1 / c2 deposits (docs/thesis.md section 3 order)."""
    a = params.alpha
    ph = _evaporate_all(ph, _log1m(params.rho), a, config.evaporation == "lazy")
    base = jnp.log(params.rho) + jnp.log(params.deposit_q)  # no underflow of the product
    ph = _deposit(ph, ib, base + jnp.log(params.c1) + _log_amount(1.0, ib.length), log_eta, a)
    return _deposit(ph, gb, base + jnp.log(params.c2) + _log_amount(1.0, gb.length), log_eta, a)


def acs1997_update(ph, ib: BestPath, gb: BestPath, params: Params, log_eta, graph, config: ColonyConfig):
    """Dorigo & Gambardella 1997: ``tau <- (1 - rho) tau + rho Q / L_gb`` on the best-so-far edges
    only; every other edge is left as it is."""
    rows, cols = _edges(gb)
    old = _read(ph, rows, cols)
    new = jnp.logaddexp(_log1m(params.rho) + old, jnp.log(params.rho) + _log_amount(params.deposit_q, gb.length))
    new = jnp.where(jnp.isfinite(gb.length), new, old)
    return _write(ph, rows, cols, new, log_eta, params.alpha)


def mmas_limits(params: Params, gb_length, n_moves, avg_choices):
    """MAX-MIN AS trail limits, Stuetzle & Hoos 2000 (FGCS 16(8)), eq. (11) and section 4.1.

    ``tau_max = Q / (rho L_gb)``; ``tau_min = tau_max (1 - p_dec) / ((avg - 1) p_dec)`` with
    ``p_dec = p_best^(1 / n)``, n the number of decisions (moves of the best path) and avg the
    mean number of choices per decision (the paper's n / 2 for the TSP; here the mean number of
    feasible moves per node). This is the paper's formula; docs/thesis.md section 2 writes the
    denominator ``p_dec (avg + 1) / 2``, which is not the paper's, so it is not used. With
    avg <= 2 the denominator is taken as p_dec (at most one other choice per decision).
    tau_min is capped at tau_max. Returns (log tau_min, log tau_max).
    """
    log_max = _log_amount(params.deposit_q, gb_length) - jnp.log(jnp.maximum(params.rho, 1e-6))
    p_dec = jnp.power(params.mmas_p_best, 1.0 / jnp.maximum(n_moves, 1.0))
    log_min = log_max + jnp.log1p(-p_dec) - jnp.log(jnp.maximum(avg_choices - 1.0, 1.0) * p_dec)
    return jnp.minimum(log_min, log_max), log_max


def mmas_update(ph, ib: BestPath, gb: BestPath, params: Params, log_eta, graph, config: ColonyConfig):
    """Evaporate all, deposit ``Q / L_ib`` on the iteration best, clamp to [tau_min, tau_max]."""
    a = params.alpha
    ph = _evaporate_all(ph, _log1m(params.rho), a, lazy=False)  # eager: the clamp touches every edge anyway
    ph = _deposit(ph, ib, _log_amount(params.deposit_q, ib.length), log_eta, a)
    valid = graph.nbr >= 0
    moves = jnp.sum(valid, axis=1)
    avg = jnp.sum(moves) / jnp.maximum(jnp.sum(moves > 0), 1)
    lo, hi = mmas_limits(params, gb.length, jnp.sum(gb.slots >= 0).astype(jnp.float32), avg)
    log_tau = jnp.where(valid & jnp.isfinite(gb.length), jnp.clip(ph.log_tau, lo, hi), ph.log_tau)
    return Pheromone(log_tau, a * log_tau + log_eta, ph.log_scale)


#: The global update of each variant (ColonyConfig.variant).
GLOBAL_UPDATES: dict[str, Callable] = {"thesis": thesis_update, "acs1997": acs1997_update, "mmas": mmas_update}


def global_update(variant: str) -> Callable:
    """The global update function of a variant; an unknown name raises, naming the known ones."""
    try:
        return GLOBAL_UPDATES[variant]
    except KeyError:
        raise ValueError(f"variant must be one of {tuple(GLOBAL_UPDATES)}, got {variant!r}") from None
