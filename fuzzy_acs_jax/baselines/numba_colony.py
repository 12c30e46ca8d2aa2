"""The colony in Numba: the benchmark's compiled-CPU baseline, written as a speed-minded Python user would.

Plain ``@numba.njit`` loops over ants, steps and candidates on the project's own move table and the JAX
colony's own attractiveness (:func:`attract.log_eta`): the same rules in the same order as
:mod:`fuzzy_acs_jax.colony`, in float64, with its own xorshift64* streams (the two agree in distribution,
not path for path). Numba is optional (``pip install 'fuzzy-acs-jax[bench]'``), imported at the first call.

Its rules, numerics and random numbers: docs/design/performance.md, "The Numba baseline".
"""
from __future__ import annotations

import math
import types

import numpy as np

from ..colony import ColonyConfig, Params, attract, check_problem_fits
from ..graph import Problem

__all__ = ["solve_numba", "solve_numba_batch", "check_config", "prepare", "kernels"]


#: the config fields and values this baseline implements (anything else raises ValueError)
SUPPORTED = {"variant": ("thesis", "acs1997"), "cost": ("length",), "dead_end": ("stop", "backtrack"),
             "local_search": ("none", "drop_move")}
_RENORM_BELOW = 1e-150  # the lazy evaporation scale is folded into the table below this

_KERNELS = None


def _numba():
    try:
        import numba
    except ImportError as e:  # pragma: no cover - exercised only without numba
        raise ImportError("fuzzy_acs_jax.reference_numba needs numba: pip install 'fuzzy-acs-jax[bench]'") from e
    return numba


def check_config(config: ColonyConfig) -> None:
    """Raises ValueError for a config this baseline does not implement (naming the field)."""
    if not isinstance(config, ColonyConfig):
        raise ValueError(f"config must be a fuzzy_acs_jax.ColonyConfig, got {type(config).__name__}")
    for name, allowed in SUPPORTED.items():
        value = getattr(config, name)
        if value not in allowed:
            raise ValueError(f"reference_numba implements ColonyConfig.{name} in {allowed}, got {value!r}")


def kernels():
    """The compiled kernels ``(colony, batch_parallel, batch_serial)``, built at the first call."""
    global _KERNELS
    if _KERNELS is None:
        _KERNELS = _build(_numba())
    return _KERNELS


_JITTED = ("_splitmix", "_uniform", "_edge_slot", "_move_len", "_local_search", "_choose", "_colony")
prange = range  # numba.prange once built


def _build(numba):
    """Compiles the module's kernels in place (plain functions below until then): each becomes a
    ``numba.njit(cache=True)`` dispatcher under its own name, so they call one another through
    module globals and the on-disk cache works."""
    g = globals()
    g["prange"] = numba.prange
    for name in _JITTED:
        g[name] = numba.njit(cache=True)(g[name])
    # _batch twice, under two names (numba's on-disk cache files are named after the function, so
    # the parallel and the serial build of one function would share them)
    for name, parallel in (("_batch_parallel", True), ("_batch_serial", False)):
        code = _batch.__code__.replace(co_name=name, co_qualname=name)
        g[name] = numba.njit(cache=True, parallel=parallel)(types.FunctionType(code, g, name))
    return g["_colony"], g["_batch_parallel"], g["_batch_serial"]


# ----------------------------------------------------------------------------------------------
# The kernels (compiled by _build at the first call)
# ----------------------------------------------------------------------------------------------
def _splitmix(x):
    x = (x + np.uint64(0x9E3779B97F4A7C15))
    z = x
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x, z ^ (z >> np.uint64(31))


def _uniform(state):
    """xorshift64*: a float64 in [0, 1) from the 53 top bits; state: uint64[1]."""
    x = state[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    state[0] = x
    return float((x * np.uint64(0x2545F4914F6CDD1D)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def _edge_slot(nbr, anchor, off_index, full_slot, extra_col, goal, a, b):
    """MoveGraph.edge_slot: compact slot of a -> b, -1 when it is not a feasible move."""
    if b < 0:
        return -1
    half = (off_index.shape[0] - 1) // 2
    d0 = anchor[b, 0] - anchor[a, 0]
    d1 = anchor[b, 1] - anchor[a, 1]
    slot = -1
    if abs(d0) <= half and abs(d1) <= half:
        o = off_index[d1 + half, d0 + half]
        if o >= 0:
            slot = full_slot[a, o]
    if extra_col[b] >= 0:  # an extra node: found in a's row (no full-layout column)
        slot = -1
        for k in range(nbr.shape[1]):
            if nbr[a, k] == b:
                slot = k
                break
    gs = full_slot[a, full_slot.shape[1] - 1]
    if b == goal and gs >= 0:
        slot = gs
    if slot >= 0 and nbr[a, slot] == b:
        return slot
    return -1


def _move_len(nbr, step_len, anchor, off_index, full_slot, extra_col, goal, a, b):
    s = _edge_slot(nbr, anchor, off_index, full_slot, extra_col, goal, a, b)
    if s < 0:
        return np.inf
    return step_len[a, s]


def _local_search(nodes, m, passes, nbr, step_len, anchor, off_index, full_slot, extra_col, stencil, goal):
    """ls_passes x (drop pass, move pass) on nodes[: m + 1] (in place); returns the new m."""
    s1 = nodes.shape[0]
    out = np.empty(s1, np.int64)
    for _ in range(passes):
        # drop pass: keep a waypoint only when the kept path cannot jump past it
        for r in range(s1):
            out[r] = -1
        out[0] = nodes[0]
        k = 0
        for i in range(1, s1):
            if i > m:
                break
            skip = False
            if i < m:
                skip = _edge_slot(nbr, anchor, off_index, full_slot, extra_col, goal, out[k], nodes[i + 1]) >= 0
            if not skip:
                k += 1
                out[k] = nodes[i]
        for r in range(s1):
            nodes[r] = out[r]
        m = k
        # move pass: each interior waypoint to the best of its 8 lattice neighbours when shorter
        for i in range(1, m):
            a, c, b = nodes[i - 1], nodes[i], nodes[i + 1]
            cur = (_move_len(nbr, step_len, anchor, off_index, full_slot, extra_col, goal, a, c)
                   + _move_len(nbr, step_len, anchor, off_index, full_slot, extra_col, goal, c, b))
            best_q = -1
            best = np.inf
            for e in range(stencil.shape[0]):
                st = stencil[e]
                if st < 0:
                    continue
                sl = full_slot[c, st]
                if sl < 0:
                    continue
                q = nbr[c, sl]
                if q < 0 or q == goal:
                    continue
                on_path = False
                for r in range(m + 1):
                    if nodes[r] == q:
                        on_path = True
                        break
                if on_path:
                    continue
                new = (_move_len(nbr, step_len, anchor, off_index, full_slot, extra_col, goal, a, q)
                       + _move_len(nbr, step_len, anchor, off_index, full_slot, extra_col, goal, q, b))
                if new < best:
                    best, best_q = new, q
            if best_q >= 0 and best < cur:
                nodes[i] = best_q
    return m


def _choose(i, nbr, w, goal_slot, visited_row, it_stamp, cap_goal_only, goal, q0, goal_rule, rng):
    """The ACS state transition at node i; -1 = no candidate."""
    if goal_rule and goal_slot[i] >= 0:
        return goal_slot[i]
    k_n = nbr.shape[1]
    q = _uniform(rng)
    u = _uniform(rng)
    if q < q0:
        best, s = 0.0, -1
        for k in range(k_n):
            j = nbr[i, k]
            if j < 0 or visited_row[j] == it_stamp or (cap_goal_only and j != goal):
                continue
            if w[i, k] > best:
                best, s = w[i, k], k
        return s
    total = 0.0
    for k in range(k_n):
        j = nbr[i, k]
        if j < 0 or visited_row[j] == it_stamp or (cap_goal_only and j != goal):
            continue
        total += w[i, k]
    if not total > 0.0:
        return -1
    target = u * total
    acc = 0.0
    last = -1
    for k in range(k_n):
        j = nbr[i, k]
        if j < 0 or visited_row[j] == it_stamp or (cap_goal_only and j != goal):
            continue
        wk = w[i, k]
        if wk > 0.0:
            last = k
            acc += wk
            if acc > target:
                return k
    return last  # rounding at the end of the wheel


def _colony(nbr, step_len, goal_slot, eta, anchor, off_index, full_slot, extra_col, stencil, start, goal,
           alpha, rho, xi, tau0, q0, c1, c2, qd, n_ants, n_iters, max_steps, budget,
           thesis, backtrack, goal_rule, ls_passes, seed, best_nodes):
    """One colony; writes its best path into best_nodes (i64[max_steps + 1], -1 padded).
    Returns (best length, inf = none; forward moves made by all ants)."""
    n, k_n = nbr.shape
    s1 = max_steps + 1
    rng = np.empty(1, np.uint64)
    _, z = _splitmix(np.uint64(seed))
    rng[0] = z if z != np.uint64(0) else np.uint64(0x9E3779B97F4A7C15)  # xorshift needs a nonzero state
    tau = np.empty((n, k_n))
    w = np.empty((n, k_n))
    for i in range(n):
        for k in range(k_n):
            if nbr[i, k] >= 0:
                tau[i, k] = tau0
                w[i, k] = tau0 ** alpha * eta[i, k]
            else:
                tau[i, k] = 0.0
                w[i, k] = 0.0
    scale = 1.0  # true tau = tau x scale
    keep = max(1.0 - rho, math.exp(-50.0))
    visited = np.full((n_ants, n), -1, np.int64)  # == iteration: visited in this iteration
    paths = np.full((n_ants, s1), -1, np.int64)
    slots = np.full((n_ants, max_steps), -1, np.int64)
    cum = np.zeros((n_ants, s1))
    depth = np.zeros(n_ants, np.int64)
    cur = np.zeros(n_ants, np.int64)
    done = np.zeros(n_ants, np.bool_)
    ok = np.zeros(n_ants, np.bool_)
    cross_i = np.empty(n_ants, np.int64)
    cross_s = np.empty(n_ants, np.int64)
    cost = np.empty(n_ants)
    gb_len = np.inf
    gb_m = 0
    gb_nodes = np.full(s1, -1, np.int64)
    gb_nodes[0] = start
    gb_slots = np.full(max_steps, -1, np.int64)
    moves = 0
    n_steps = budget if backtrack else max_steps
    for it in range(n_iters):
        for a in range(n_ants):
            for r in range(s1):
                paths[a, r] = -1
            paths[a, 0] = start
            for r in range(max_steps):
                slots[a, r] = -1
            cum[a, 0] = 0.0
            depth[a] = 0
            cur[a] = start
            done[a] = False
            ok[a] = False
            visited[a, start] = it
        for _ in range(n_steps):
            n_cross = 0
            any_active = False
            for a in range(n_ants):
                if done[a]:
                    continue
                any_active = True
                i = cur[a]
                d = depth[a]
                s = _choose(i, nbr, w, goal_slot, visited[a], it, backtrack and d >= max_steps - 1, goal,
                           q0, goal_rule, rng)
                if s < 0:
                    if backtrack and d > 0:  # step back; the dead end stays visited
                        paths[a, d] = -1
                        slots[a, d - 1] = -1
                        depth[a] = d - 1
                        cur[a] = paths[a, d - 1]
                    else:
                        done[a] = True
                    continue
                j = nbr[i, s]
                cross_i[n_cross] = i
                cross_s[n_cross] = s
                n_cross += 1
                moves += 1
                paths[a, d + 1] = j
                slots[a, d] = s
                cum[a, d + 1] = cum[a, d] + step_len[i, s]
                depth[a] = d + 1
                visited[a, j] = it
                cur[a] = j
                if j == goal:
                    ok[a] = True
                    done[a] = True
                elif not backtrack and d + 1 >= max_steps:
                    done[a] = True
            if not any_active:
                break
            for c in range(n_cross):  # the local update of this step, once per crossing ant
                i, s = cross_i[c], cross_s[c]
                tau[i, s] = ((1.0 - xi) * tau[i, s] * scale + xi * tau0) / scale
                w[i, s] = tau[i, s] ** alpha * eta[i, s]
        # local search, costs, iteration best
        ib, ib_len = -1, np.inf
        for a in range(n_ants):
            if not ok[a]:
                cost[a] = np.inf
                continue
            m = depth[a]
            if ls_passes > 0:
                m = _local_search(paths[a], m, ls_passes, nbr, step_len, anchor, off_index, full_slot,
                                 extra_col, stencil, goal)
                depth[a] = m
                length = 0.0
                for r in range(m):
                    s = _edge_slot(nbr, anchor, off_index, full_slot, extra_col, goal, paths[a, r], paths[a, r + 1])
                    slots[a, r] = s
                    length += step_len[paths[a, r], s]
                for r in range(m, max_steps):
                    slots[a, r] = -1
                cost[a] = length
            else:
                cost[a] = cum[a, m]
            if cost[a] < ib_len:
                ib, ib_len = a, cost[a]
        if ib >= 0 and ib_len < gb_len:
            gb_len = ib_len
            gb_m = depth[ib]
            for r in range(s1):
                gb_nodes[r] = paths[ib, r]
            for r in range(max_steps):
                gb_slots[r] = slots[ib, r]
        # global update
        if thesis:
            scale *= keep  # evaporation of every edge (eq. 2.18)
            if ib >= 0:
                amount = rho * c1 * qd / ib_len
                for r in range(depth[ib]):
                    i, s = paths[ib, r], slots[ib, r]
                    tau[i, s] += amount / scale
                    w[i, s] = tau[i, s] ** alpha * eta[i, s]
            if gb_len < np.inf:
                amount = rho * c2 * qd / gb_len
                for r in range(gb_m):
                    i, s = gb_nodes[r], gb_slots[r]
                    tau[i, s] += amount / scale
                    w[i, s] = tau[i, s] ** alpha * eta[i, s]
            if scale < _RENORM_BELOW:  # fold the scale in (no ratio within a row changes)
                for i in range(n):
                    for k in range(k_n):
                        tau[i, k] *= scale
                        w[i, k] = tau[i, k] ** alpha * eta[i, k] if nbr[i, k] >= 0 else 0.0
                scale = 1.0
        elif gb_len < np.inf:  # acs1997: the best-so-far edges only
            for r in range(gb_m):
                i, s = gb_nodes[r], gb_slots[r]
                tau[i, s] = (1.0 - rho) * tau[i, s] + rho * qd / gb_len
                w[i, s] = tau[i, s] ** alpha * eta[i, s]
    for r in range(s1):
        best_nodes[r] = gb_nodes[r]
    return gb_len, moves


def _batch(nbr, step_len, goal_slot, eta, anchor, off_index, full_slot, extra_col, stencil, start, goal,
           alpha, rho, xi, tau0, q0, c1, c2, qd, n_ants, n_iters, max_steps, budget,
           thesis, backtrack, goal_rule, ls_passes, seeds, lengths, moves, nodes):
    """Colonies seeds[b] into lengths[b], moves[b], nodes[b]; compiled twice by :func:`_build`
    (``prange`` over the colonies with ``parallel=True``, a plain loop without)."""
    for b in prange(seeds.shape[0]):
        lengths[b], moves[b] = _colony(nbr, step_len, goal_slot, eta, anchor, off_index, full_slot, extra_col,
                                       stencil, start, goal, alpha, rho, xi, tau0, q0, c1, c2, qd, n_ants,
                                       n_iters, max_steps, budget, thesis, backtrack, goal_rule, ls_passes,
                                       seeds[b], nodes[b])


_NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))  # local_search's order


def prepare(problem: Problem, params: Params, config: ColonyConfig) -> tuple:
    """The kernel's arguments before the seed: host arrays of the move table, eta = exp(log_eta)
    of the JAX colony (:func:`attract.log_eta`), and the scalars."""
    import jax


    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a fuzzy_acs_jax.Problem, got {type(problem).__name__}")
    if not isinstance(params, Params):
        raise ValueError(f"params must be a fuzzy_acs_jax.Params, got {type(params).__name__}")
    check_config(config)

    check_problem_fits(problem.n_nodes, config)
    g = jax.device_get(problem.graph)
    eta = np.exp(np.asarray(jax.device_get(attract.log_eta(problem.graph, params, config)), np.float64))
    nbr = np.ascontiguousarray(g.nbr, np.int64)
    eta = np.where(nbr >= 0, eta, 0.0)
    off_index = np.asarray(g.off_index, np.int64)
    half = (off_index.shape[0] - 1) // 2
    stencil = np.array([off_index[dy + half, dx + half] for dx, dy in _NEIGHBOURS], np.int64)
    p = {name: float(v) for name, v in params.to_dict().items()}
    return (nbr, np.asarray(g.step_len, np.float64), np.asarray(g.goal_slot, np.int64), eta,
            np.asarray(g.anchor, np.int64), off_index, np.asarray(g.full_slot, np.int64),
            np.asarray(g.extra_col, np.int64), stencil, int(g.start), int(g.goal),
            p["alpha"], p["rho"], p["xi"], p["tau0"], p["q0"], p["c1"], p["c2"], p["deposit_q"],
            config.n_ants, config.n_iters, config.max_steps, config.walk_budget,
            config.variant == "thesis", config.dead_end == "backtrack", bool(config.goal_when_visible),
            config.ls_passes if config.local_search == "drop_move" else 0)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2 ** 63:
        raise ValueError(f"seed must be an integer in [0, 2**63), got {seed!r}")
    return int(seed)


def _result(length, moves, nodes) -> dict:
    path = [int(v) for v in nodes if v >= 0]
    ok = bool(np.isfinite(length))
    return {"length": float(length), "success": ok, "moves": int(moves), "nodes": path if ok else path[:1]}


def solve_numba(problem: Problem, params: Params, config: ColonyConfig, seed: int = 0) -> dict:
    """One colony. Returns dict(length: float, inf = none; success; moves: forward moves made by
    all ants of all iterations; nodes: the best path, start first, goal last)."""
    args = prepare(problem, params, config)
    colony, _, _ = kernels()
    nodes = np.full(config.max_steps + 1, -1, np.int64)
    length, moves = colony(*args, np.uint64(_check_seed(seed)), nodes)
    return _result(length, moves, nodes)


def solve_numba_batch(problem: Problem, params: Params, config: ColonyConfig, seeds, parallel: bool = True) -> dict:
    """Many colonies, ``numba.prange`` over colonies when ``parallel`` (each colony single-threaded).

    Returns dict of arrays with a leading axis B = len(seeds): length f64[B], success bool[B],
    moves i64[B], nodes i64[B, max_steps + 1] (-1 padded). Colony b == ``solve_numba(seed=seeds[b])``.
    """
    seeds = np.asarray([_check_seed(s) for s in np.asarray(seeds).ravel().tolist()], np.uint64)
    args = prepare(problem, params, config)
    _, par, ser = kernels()
    b = seeds.shape[0]
    lengths, moves = np.empty(b), np.zeros(b, np.int64)
    nodes = np.full((b, config.max_steps + 1), -1, np.int64)
    (par if parallel else ser)(*args, seeds, lengths, moves, nodes)
    return {"length": lengths, "success": np.isfinite(lengths), "moves": moves, "nodes": nodes}
