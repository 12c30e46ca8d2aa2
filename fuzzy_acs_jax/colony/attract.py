"""Attractiveness of every move: fuzzy obstacle model, polar histogram, goal-directed term.

The terms live on the compact move layout ``[n_nodes, K]`` and are kept apart, so their exponents stay
swept parameters: ``log eta = beta1 log eta_fuzzy + beta2 log eta_polar + beta3 log eta_goal``. The fuzzy
model and the polar histogram are docs/thesis.md sections 1.4, 1.5 and 3 (thesis sections 2.8, 2.10,
eq. 2.20, Table 4-1; Zeng, Yang & Xu 2009); the goal term is not in the thesis.

Membership shapes, polar modes and goal metrics: docs/design/colony.md, "The attractiveness terms".
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ..graph import MoveGraph
from .params import ColonyConfig, Params

__all__ = ["membership", "eta_fuzzy", "polar_density", "eta_polar", "goal_h", "log_eta_goal", "eta_goal", "edge_cost", "log_eta", "eta_power"]


POD_KERNEL = (0.1667, 0.6667, 0.1667)  # thesis eq. (2.20)


def membership(d, params: Params, shape: str = "linear"):
    """Danger membership mu(d) in [0, 1] of a clearance d (pixels); same shape as d."""
    d_sc, d_sa = params.d_sc, params.d_sa
    if shape in ("linear", "polar_mean"):
        return jnp.clip((d_sc + d_sa - d) / d_sa, 0.0, 1.0)
    if shape == "sigmoid":
        return jax.nn.sigmoid(-8.0 * (d - d_sc - 0.5 * d_sa) / d_sa)
    raise ValueError(f"membership must be one of ('linear', 'sigmoid', 'polar_mean'), got {shape!r}")


def eta_fuzzy(graph: MoveGraph, params: Params, shape: str = "linear"):
    """f32[n, K]: ``max(1 - mu, eta_floor)`` of each move's target."""
    if shape == "polar_mean":
        node_mu = membership(graph.rays - graph.robot_radius, params, "linear").mean(axis=1)  # [n]
        mu = node_mu[jnp.maximum(graph.nbr, 0)]
    else:
        mu = membership(graph.clearance, params, shape)
    return jnp.maximum(1.0 - mu, params.eta_floor)


def polar_density(rays, d_th):
    """f32[n, n_rays]: POD of eq. (2.20) from ray distances f32[n, n_rays] (pixels)."""
    f = 1.0 - jnp.minimum(d_th, rays) / d_th
    k0, k1, k2 = POD_KERNEL
    return k0 * jnp.roll(f, 1, axis=1) + k1 * f + k2 * jnp.roll(f, -1, axis=1)


def band_weight(step_len, radius, params: Params):
    """f32[n, K]: Table 4-1 weight of each move by its length."""
    return jnp.where(step_len <= params.band_frac1 * radius, params.w1,
                     jnp.where(step_len <= params.band_frac2 * radius, params.w2, params.w3))


def eta_polar(graph: MoveGraph, params: Params, mode: str = "band_pod"):
    """f32[n, K]: the polar histogram attractiveness of each move."""
    band = band_weight(graph.step_len, graph.radius, params)
    if mode == "band":
        return band
    pod = polar_density(graph.rays, params.d_th)  # [n, n_rays]
    free = 1.0 - jnp.take_along_axis(pod, graph.sector, axis=1)  # [n, K]
    if mode == "pod":
        return free
    if mode == "band_pod":
        return band * free
    raise ValueError(f"polar must be one of ('band_pod', 'band', 'pod'), got {mode!r}")


def goal_h(graph: MoveGraph, metric: str):
    """f32[n]: the goal term's h: straight line, wavefront, or the move graph's exact cost-to-go."""
    fields = {"euclidean": "goal_dist", "wavefront": "goal_geo", "graph": "goal_cost"}
    if metric not in fields:
        raise ValueError(f"goal_metric must be one of {tuple(fields)}, got {metric!r}")
    return getattr(graph, fields[metric])


def log_eta_goal(graph: MoveGraph, metric: str = "euclidean", form: str = "ratio"):
    """f32[n, K]: log of the goal term: ``log(h(start) / (l_ij + h(j)))`` (``form="ratio"``) or
    ``-(l_ij + h(j) - h(i)) / radius`` (``"excess"``); -inf where h(j) is infinite (a wavefront
    that cannot reach the goal from j)."""
    h = goal_h(graph, metric)
    h_j = h[jnp.maximum(graph.nbr, 0)]
    through = graph.step_len + h_j
    if form == "ratio":
        scale = jnp.maximum(h[graph.start], 1.0)
        return jnp.log(jnp.maximum(scale / jnp.maximum(through, 1e-6), 0.0))  # as eta, then log: same bits as before
    if form == "excess":
        h_i = jnp.where(jnp.isfinite(h), h, 0.0)[:, None]
        return jnp.where(jnp.isfinite(h_j), -(through - h_i) / jnp.maximum(graph.radius, 1e-6), -jnp.inf)
    raise ValueError(f"goal_form must be one of ('ratio', 'excess'), got {form!r}")


def eta_goal(graph: MoveGraph, metric: str = "euclidean", form: str = "ratio"):
    """f32[n, K]: the goal term, ``h(start) / (l_ij + h(j))`` or ``exp(-(l_ij + h(j) - h(i)) / r)``
    (see :func:`log_eta_goal`; the colony uses the log, so a large exponent cannot underflow)."""
    return jnp.exp(log_eta_goal(graph, metric, form))


def edge_cost(graph: MoveGraph, params: Params, config: ColonyConfig):
    """f32[n, K]: what each move costs under ``config.cost``: its length, or under ``"clearance"``
    ``l x (1 + w_clear x mu(seg_clear))``: the thesis's danger membership (section 2.x,
    docs/thesis.md 1.4; ``polar_mean`` uses the linear shape here) of the move's own clearance, the
    smallest over the pixels its segment touches, so a move that grazes an obstacle pays even when
    both its ends are clear. 0 on padding. (``"turn"`` is not a sum over moves: see turn_cost.)"""
    if config.cost != "clearance":
        return graph.step_len
    shape = "linear" if config.membership == "polar_mean" else config.membership
    mu = membership(graph.seg_clear, params, shape)
    return jnp.where(graph.nbr >= 0, graph.step_len * (1.0 + params.w_clear * mu), 0.0)


def log_eta(graph: MoveGraph, params: Params, config: ColonyConfig):
    """f32[n, K]: ``log(eta_fuzzy^beta1 eta_polar^beta2 eta_goal^beta3)`` minus its row maximum.

    The choice at a node only depends on the ratios within its row, so subtracting the row
    maximum changes no probability, and no exponent (beta up to any size) can overflow. ``x^0``
    is 1 even for x = 0 (a zero exponent switches a term off); a zero term gives -inf (the move
    is never chosen). Padding slots are -inf.
    """
    def log_pw(log_x, b):
        return jnp.where(b == 0, 0.0, b * log_x)

    out = (log_pw(jnp.log(jnp.maximum(eta_fuzzy(graph, params, config.membership), 0.0)), params.beta1)
           + log_pw(jnp.log(jnp.maximum(eta_polar(graph, params, config.polar), 0.0)), params.beta2)
           + log_pw(log_eta_goal(graph, config.goal_metric, config.goal_form), params.beta3))
    valid = graph.nbr >= 0
    out = jnp.where(valid, out, -jnp.inf)
    row_max = jnp.max(out, axis=1, keepdims=True)
    return out - jnp.where(jnp.isfinite(row_max), row_max, 0.0)


def eta_power(graph: MoveGraph, params: Params, config: ColonyConfig):
    """f32[n, K]: ``exp(log_eta)``, the attractiveness scaled so each row's largest value is 1."""
    return jnp.exp(log_eta(graph, params, config))
