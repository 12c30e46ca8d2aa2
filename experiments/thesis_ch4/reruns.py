"""What a study row does not keep, rerun with ``colony.init`` + ``colony.run`` in pieces of a few
iterations: the pheromone of a representative seed at chosen iterations, and per seed the share of
ants reaching the goal and the final table's exploitation walk."""
from __future__ import annotations

import functools
import math

import jax
import numpy as np

from fuzzy_acs_jax import colony
from fuzzy_acs_jax.colony import get_preset
from fuzzy_acs_jax.colony import pheromone as updates

from .specs import BASE, CHECKPOINTS, sel


@functools.lru_cache(maxsize=None)
def jitted(cfg, piece: int):
    """(init, run ``piece`` iterations), jitted once per static config (Params are traced)."""
    return (jax.jit(functools.partial(colony.init, config=cfg)),
            jax.jit(functools.partial(colony.run, config=cfg, n_iters=piece)))


def pheromone_snapshots(prob, readings, iters: int):
    """[(reading, {iteration: (tau, best xy, best length)}, trails per iteration, final length)];
    each reading names its values and its seed."""
    base = get_preset("thesis", prob)
    checks = sorted({c for c in CHECKPOINTS if c <= iters} | {iters})
    piece = functools.reduce(math.gcd, checks)
    out = []
    for rd in readings:
        init, run = jitted(base.config.replace(n_iters=iters, variant=rd["variant"]), piece)
        params = base.params.replace(**{k: float(rd[k]) for k in ("deposit_q", "tau0", "alpha", "beta1", "beta2")})
        state = init(prob.graph, params, key=jax.random.key(int(rd["seed"])))
        snaps, n_paths = {}, []
        for done in range(piece, iters + 1, piece):
            state, met = run(prob.graph, params, state)
            n_paths.append(np.asarray(met.n_paths))
            if done in checks:
                best = jax.device_get(state.best)
                nodes = best.nodes[best.nodes >= 0]
                xy = np.asarray(prob.graph.xy)[nodes] if np.isfinite(best.length) else np.zeros((0, 2))
                snaps[done] = (np.asarray(updates.true_tau(state.pheromone)), xy, float(best.length))
        out.append((rd, snaps, np.concatenate(n_paths), float(state.best.length)))
    return out


def greedy_path(prob, log_w, max_steps: int) -> list[int]:
    """The exploitation walk on a final table: from the start, the unvisited feasible move of
    largest ``alpha log tau + log eta`` (what an ant does with probability q0), the goal as soon as
    it is in reach (goal_when_visible); stops at the goal, a dead end or the cap."""
    nbr, goal_slot = np.asarray(prob.graph.nbr), np.asarray(prob.graph.goal_slot)
    cur, goal = int(prob.graph.start), int(prob.graph.goal)
    path, seen = [cur], {cur}
    for _ in range(max_steps):
        if goal_slot[cur] >= 0:
            path.append(goal)
            break
        row = np.where((nbr[cur] >= 0) & ~np.isin(nbr[cur], list(seen)), log_w[cur], -np.inf)
        if not np.isfinite(row).any():
            break
        cur = int(nbr[cur, int(np.argmax(row))])
        path.append(cur)
        seen.add(cur)
    return path


def rerun_point(prob, df, iters: int, **point) -> dict:
    """Every seed of one grid point rerun with colony.init + colony.run (pieces of a few
    iterations, the pheromone figure's program), for what a study row does not keep: the share of
    ants reaching the goal per iteration (``IterationMetrics.arrived``) and the final table's
    exploitation walk (argmax tau^alpha eta from the start, what an ant does with probability q0).

    Returns dict(arrived f64[S, I], walk_is_best, walk_reaches_goal, reproduced (final length equal
    to the study row's), seeds) with counts over seeds.
    """
    g = sel(df, **point)
    vals = {**BASE, **point}
    base = get_preset("thesis", prob)
    cfg = base.config.replace(n_iters=iters, variant=vals["variant"])
    piece = functools.reduce(math.gcd, sorted({c for c in CHECKPOINTS if c <= iters} | {iters}))
    init, run = jitted(cfg, piece)
    params = base.params.replace(**{k: float(vals[k]) for k in ("deposit_q", "tau0", "alpha", "beta1", "beta2")})
    goal = int(prob.graph.goal)
    out = dict(arrived=[], walk_is_best=0, walk_reaches_goal=0, reproduced=0, seeds=len(g))
    for seed, length in zip(g["seed"], g["length"]):
        state = init(prob.graph, params, key=jax.random.key(int(seed)))
        arrived = []
        for _ in range(iters // piece):
            state, met = run(prob.graph, params, state)
            arrived.append(np.asarray(met.arrived, np.float64))
        out["arrived"].append(np.concatenate(arrived))
        best = jax.device_get(state.best)
        out["reproduced"] += int(abs(float(best.length) - float(length)) < 1e-3)
        walk = greedy_path(prob, np.asarray(state.pheromone.log_w), cfg.max_steps)
        out["walk_is_best"] += int(walk == [int(v) for v in best.nodes if v >= 0])
        out["walk_reaches_goal"] += int(walk[-1] == goal)
    out["arrived"] = np.stack(out["arrived"])
    return out
