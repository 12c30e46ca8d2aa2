"""The plain NumPy colony in float64: the benchmark's baseline and an independent test oracle.

Written the way the thesis's MATLAB program is (Appendix A): a loop over iterations, over steps,
over ants; each ant's choice vectorised over the current node's candidates only, with
``tau^alpha * eta`` in float64 (kept as a table ``w`` and updated where tau changes, so the
baseline pays no power per step). Nothing is shared with the code under test
but the move table: the attractiveness terms are written again here from their formulas
(docs/thesis.md 1.4, 1.5, attract.py's docstring), the local update is applied once per crossing ant
(not in the colony's closed form), and the MMAS limits are computed from the paper's formula.

Same algorithm as :mod:`fuzzy_acs_jax.colony` (lockstep ants, the same update order), with its
own random numbers (NumPy's generator), so the two agree where the colony is deterministic
(q0 = 1) and in distribution otherwise. Local search is not part of the reference.
``dead_end="backtrack"`` is the same depth-first rule as the colony's (a stuck ant pops its last
waypoint, the dead end stays visited, at depth max_steps - 1 only the goal is a candidate, the
walk ends after ``config.walk_budget`` steps), written again here as list pops.
"""
from __future__ import annotations

import math

import jax
import numpy as np

from ..colony import ColonyConfig, Params
from ..graph import Problem

__all__ = ["solve_numpy", "eta_numpy"]


def _membership(d, p, shape):
    if shape == "sigmoid":
        return 1.0 / (1.0 + np.exp(8.0 * (d - p["d_sc"] - 0.5 * p["d_sa"]) / p["d_sa"]))
    return np.clip((p["d_sc"] + p["d_sa"] - d) / p["d_sa"], 0.0, 1.0)


def eta_numpy(g, p: dict, config: ColonyConfig) -> np.ndarray:
    """float64 [n, K]: eta_fuzzy^beta1 eta_polar^beta2 eta_goal^beta3 (0 on padding)."""
    nbr = np.asarray(g.nbr)
    valid = nbr >= 0
    tgt = np.maximum(nbr, 0)
    rays = np.asarray(g.rays, np.float64)
    if config.membership == "polar_mean":
        mu = _membership(rays - float(g.robot_radius), p, "linear").mean(axis=1)[tgt]
    else:
        mu = _membership(np.asarray(g.clearance, np.float64), p, config.membership)
    fuzzy = np.maximum(1.0 - mu, p["eta_floor"])
    step = np.asarray(g.step_len, np.float64)
    r = float(g.radius)
    band = np.where(step <= p["band_frac1"] * r, p["w1"], np.where(step <= p["band_frac2"] * r, p["w2"], p["w3"]))
    f = 1.0 - np.minimum(p["d_th"], rays) / p["d_th"]
    pod = 0.1667 * np.roll(f, 1, axis=1) + 0.6667 * f + 0.1667 * np.roll(f, -1, axis=1)   # eq. (2.20)
    free = 1.0 - np.take_along_axis(pod, np.asarray(g.sector), axis=1)
    polar = {"band": band, "pod": free, "band_pod": band * free}[config.polar]
    h = np.asarray({"euclidean": g.goal_dist, "wavefront": g.goal_geo, "graph": g.goal_cost}[config.goal_metric],
                   np.float64)
    if config.goal_form == "excess":
        h_i = np.where(np.isfinite(h), h, 0.0)[:, None]
        with np.errstate(invalid="ignore"):
            goal = np.where(np.isfinite(h[tgt]), np.exp(-(step + h[tgt] - h_i) / max(float(g.radius), 1e-6)), 0.0)
    else:
        goal = max(h[int(g.start)], 1.0) / np.maximum(step + h[tgt], 1e-6)

    def pw(x, b):
        return np.ones_like(x) if b == 0 else x ** b

    eta = pw(fuzzy, p["beta1"]) * pw(polar, p["beta2"]) * pw(goal, p["beta3"])
    return np.where(valid, eta, 0.0)


def solve_numpy(problem: Problem, params: Params, config: ColonyConfig, seed: int = 0) -> dict:
    """Runs one colony in NumPy (float64).

    Returns:
      dict with ``best_nodes`` (list), ``best_length`` (float, inf when none), ``success``,
      ``best_history`` and ``iter_best_history`` (float [n_iters]), ``arrived`` (the share of
      ants that reached the goal, float [n_iters]), ``tau`` (float64 [n, K]),
      ``moves`` (all ants' moves, the useful work).
    """
    if not isinstance(params, Params) or not isinstance(config, ColonyConfig):
        raise ValueError("params and config must be a fuzzy_acs_jax.Params and ColonyConfig")
    if config.cost != "length":
        raise NotImplementedError("reference_numpy covers cost='length' only; the turn-aware colony is checked "
                                  "against graph.path_cost and exact.turn_optimum (tests/test_goal_turn.py)")
    if config.local_search != "none":
        raise ValueError("the NumPy reference has no local search; use local_search='none'")
    g = jax.device_get(problem.graph)
    nbr, goal_slot = g.nbr, g.goal_slot
    step_len = np.asarray(g.step_len, np.float64)
    start, goal = int(g.start), int(g.goal)
    n, k = nbr.shape
    p = {name: float(v) for name, v in params.to_dict().items()}
    eta = eta_numpy(g, p, config)
    alpha, rho, xi, tau0, q0, qd = p["alpha"], p["rho"], p["xi"], p["tau0"], p["q0"], p["deposit_q"]
    valid = nbr >= 0
    tau = np.where(valid, tau0, 0.0)
    w = tau ** alpha * eta
    moves_per_node = valid.sum(1)
    avg_moves = moves_per_node.sum() / max((moves_per_node > 0).sum(), 1)
    rng = np.random.default_rng(seed)
    a_n, s_n = config.n_ants, config.max_steps
    n_steps = config.walk_budget  # == s_n for dead_end="stop"
    backtrack = config.dead_end == "backtrack"
    best_nodes, best_slots, best_len = [start], [], math.inf
    best_h, ib_h, arrived_h = np.empty(config.n_iters), np.empty(config.n_iters), np.empty(config.n_iters)
    n_moves = 0

    nbr0 = np.maximum(nbr, 0)
    goal_rule = config.goal_when_visible
    for it in range(config.n_iters):
        u = rng.random((n_steps, a_n, 2))  # this iteration's random numbers (q, roulette)
        cur = [start] * a_n
        visited = np.zeros((a_n, n), bool)
        visited[:, start] = True
        paths = [[start] for _ in range(a_n)]
        slots = [[] for _ in range(a_n)]
        length = np.zeros(a_n)
        cum = [[0.0] for _ in range(a_n)]  # path length at each depth (backtrack pops it)
        done = [False] * a_n
        ok = [False] * a_n
        for t in range(n_steps):
            crossed = []
            for a in range(a_n):
                if done[a]:
                    continue
                i = cur[a]
                gs = int(goal_slot[i])
                if goal_rule and gs >= 0:
                    s = gs
                else:
                    cand = valid[i] & ~visited[a, nbr0[i]]
                    if backtrack and len(slots[a]) >= s_n - 1:  # one move left under the cap
                        cand &= nbr[i] == goal
                    wt = w[i] * cand
                    s = -1  # dead end
                    if u[t, a, 0] < q0:
                        s = int(wt.argmax())
                        if wt[s] <= 0:
                            s = -1
                    else:
                        c = wt.cumsum()
                        if c[-1] > 0:
                            s = min(int(np.searchsorted(c, u[t, a, 1] * c[-1], side="right")), k - 1)
                            while wt[s] <= 0:  # rounding at the end of the wheel
                                s -= 1
                    if s < 0:
                        if backtrack and len(slots[a]) > 0:  # step back; the dead end stays visited
                            paths[a].pop()
                            slots[a].pop()
                            cum[a].pop()
                            length[a] = cum[a][-1]
                            cur[a] = paths[a][-1]
                        else:
                            done[a] = True
                        continue
                j = int(nbr[i, s])
                crossed.append((i, s))
                n_moves += 1
                paths[a].append(j)
                slots[a].append(s)
                length[a] += step_len[i, s]
                cum[a].append(length[a])
                visited[a, j] = True
                cur[a] = j
                if j == goal:
                    ok[a] = done[a] = True
                elif not backtrack and t + 1 >= s_n:
                    done[a] = True
            if config.variant != "mmas":  # local update after the step, once per crossing ant
                for (i, s) in crossed:
                    tau[i, s] = (1 - xi) * tau[i, s] + xi * tau0
                    w[i, s] = tau[i, s] ** alpha * eta[i, s]
            if all(done):
                break
        costs = [length[a] if ok[a] else math.inf for a in range(a_n)]
        ib = int(np.argmin(costs))
        ib_len = float(costs[ib])
        if ib_len < best_len:
            best_len, best_nodes, best_slots = ib_len, paths[ib], slots[ib]
        ib_edges = list(zip(paths[ib][:-1], slots[ib])) if math.isfinite(ib_len) else []
        gb_edges = list(zip(best_nodes[:-1], best_slots)) if math.isfinite(best_len) else []
        if config.variant == "thesis":
            tau *= 1 - rho                         # eq. (2.18) on every edge
            for (i, s) in ib_edges:
                tau[i, s] += rho * p["c1"] * qd / ib_len
            for (i, s) in gb_edges:
                tau[i, s] += rho * p["c2"] * qd / best_len
            w *= (1 - rho) ** alpha
            for (i, s) in ib_edges + gb_edges:
                w[i, s] = tau[i, s] ** alpha * eta[i, s]
        elif config.variant == "acs1997":
            for (i, s) in gb_edges:
                tau[i, s] = (1 - rho) * tau[i, s] + rho * qd / best_len
                w[i, s] = tau[i, s] ** alpha * eta[i, s]
        else:  # mmas, Stuetzle & Hoos 2000 eq. (11)
            tau *= 1 - rho
            for (i, s) in ib_edges:
                tau[i, s] += qd / ib_len
            if gb_edges:
                tau_max = qd / best_len / max(rho, 1e-6)
                p_dec = p["mmas_p_best"] ** (1.0 / max(len(gb_edges), 1))
                tau_min = min(tau_max * (1 - p_dec) / (max(avg_moves - 1, 1.0) * p_dec), tau_max)
                tau = np.where(valid, np.clip(tau, tau_min, tau_max), tau)
            w = tau ** alpha * eta
        best_h[it], ib_h[it], arrived_h[it] = best_len, ib_len, np.mean(ok)
    return {"best_nodes": best_nodes, "best_length": best_len, "success": math.isfinite(best_len),
            "best_history": best_h, "iter_best_history": ib_h, "arrived": arrived_h, "tau": tau, "moves": n_moves}
