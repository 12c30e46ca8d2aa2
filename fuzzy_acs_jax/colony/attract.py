"""Attractiveness of every move: fuzzy obstacle model, polar histogram, goal-directed term.

All terms live on the compact move layout ``[n_nodes, K]`` of :class:`problem.MoveGraph` and are
kept apart, so their exponents beta1, beta2, beta3 stay swept parameters. The colony takes
``log eta = beta1 log eta_fuzzy + beta2 log eta_polar + beta3 log eta_goal`` once per colony.

* Fuzzy environment model (thesis section 2.x after Zeng, Yang & Xu 2009; docs/thesis.md sections 1.4
  and 3). ``d`` is the target node's robot clearance (distance to the nearest obstacle pixel
  centre minus the robot radius). Danger membership:

  - ``linear`` (the reconstruction): mu = 1 for d <= d_sc, (d_sc + d_sa - d) / d_sa in the band,
    0 beyond d_sc + d_sa;
  - ``sigmoid``: mu = 1 / (1 + exp(8 (d - d_sc - d_sa / 2) / d_sa)), the smooth version with the
    same centre and a 0.98 -> 0.02 fall across the band;
  - ``polar_mean``: the linear membership averaged over the target node's polar rays (the
    thesis's "average over every degree of the membership of the distance", section 3.3).

  ``eta_fuzzy = max(1 - mu, eta_floor)``.
* Polar histogram (thesis section 2.10, eq. 2.20): per node and direction the ray-cast obstacle
  distance d_k; ``f(d) = 1 - min(d_th, d) / d_th``;
  ``POD_k = 0.1667 f(d_{k-1}) + 0.6667 f(d_k) + 0.1667 f(d_{k+1})`` (circular, the full 360 deg
  of the ideal simulated sensor). Band weight of the move length (Table 4-1): w1 up to
  band_frac1 x radius, w2 up to band_frac2 x radius, w3 beyond. Modes: ``band_pod`` =
  band x (1 - POD of the move's direction), ``band``, ``pod``.
* Goal-directed (not in the thesis; off in its preset): ``eta_goal = 1 / (l_ij + h(j))``, the
  A*-like estimate of the path length through j, scaled by the start's h so it is of order 1.
  ``h`` is the straight-line distance (``goal_metric="euclidean"``) or the wavefront distance on
  the 8-connected pixel grid (``"wavefront"``, a navigation function that knows the obstacles;
  it is an octile estimate, so it still differs from the lattice's any-angle optimum, by up to
  8 %, and it joins places the move graph may not), or the exact cost-to-go on the move graph
  itself (``"graph"``: one reverse relaxation at build time, ``MoveGraph.goal_cost``). With
  ``"graph"``, the pure length cost and a greedy ant (q0 = 1, beta3 > 0, the other terms off)
  walks an optimal path (tested): the colony earns its keep on costs that are not sums of move
  lengths. Two forms (``ColonyConfig.goal_form``): ``"ratio"``, ``1 / (l_ij + h(j))`` above,
  whose contrast between two moves shrinks with the distance left (on a 512 px map a 10 px
  detour scores 0.98 of the best move far from the goal), and ``"excess"``,
  ``exp(-(l_ij + h(j) - h(i)) / r)`` with r the reach radius: the move's detour over the
  estimate (0 for every move on a shortest path when h is the exact cost-to-go), the reduced
  cost of Johnson's reweighting / A*'s consistency slack, scored the same anywhere on the map.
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
    ``l x (1 + w_clear x mu(seg_clear))`` (issue 9): the thesis's danger membership (section 2.x,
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
