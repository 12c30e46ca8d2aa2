"""The Ant Colony System as ``init`` / ``step`` (evosax / gymnax shape) and ``solve`` = init + scan.

NOTES.md section 1.6 (thesis sections 2.9, 3.3; Dorigo & Gambardella 1997). Each iteration
(:func:`step`): all ants walk in lockstep from the start; at each step an ant draws q ~ U[0, 1)
and, if q < q0, exploits (the feasible unvisited candidate with the largest ``tau^alpha eta``),
otherwise explores (roulette wheel, ``p_ij = tau_ij^alpha eta_ij / sum_k tau_ik^alpha eta_ik``);
it never revisits a node of its own path. The local update applies per step, then the local
search, then the variant's global update (:mod:`fuzzy_acs_jax.updates`). An ant stops at the
goal, at a dead end, or after ``max_steps`` moves; one that did not reach the goal costs +inf
(the thesis's "very large cost"). With ``goal_when_visible`` an ant takes the goal as soon as it
is a feasible candidate (NOTES.md section 3). With ``dead_end="backtrack"`` an ant at a dead end
steps back instead (a depth-first search with dead-end marking, :func:`_walk_backtrack`). With
``cost="turn"`` the colony optimises the turn-aware cost of the thesis's future work 5.2.1
(:mod:`turn_cost`): each ant knows its incoming heading (:func:`_turn_penalty`).

>>> state = colony.init(graph, params, config, jax.random.key(0))
>>> for _ in range(10):
...     state, metrics = colony.step(graph, params, state, config)
>>> colony.result(graph, state)            # look at the pheromone, then go on stepping

The fuzzy term enters through eta (``1 - mu``), so the thesis's "mu_j = 0" exploitation rule is
the eta_floor = 0 case: a point with mu = 1 has eta 0 and is never chosen, except the goal under
``goal_when_visible`` (the goal is where the robot must go, whatever its clearance). Design notes (the log
domain, the two-level roulette, the walk loop, the batch layout) are in docs/DESIGN.md.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import attract, compile_cache, local_search as ls, updates
from .turn_cost import abs_turn, path_cost_jnp
from .params import ColonyConfig, Params
from .problem import MoveGraph, Problem
from .updates import BestPath, Pheromone

__all__ = ["ColonyState", "IterationMetrics", "ColonyResult", "init", "step", "run", "result", "solve",
           "make_solver", "run_colony", "roulette", "check_seed", "check_problem_fits"]


class ColonyState(NamedTuple):
    """Everything a colony carries from one iteration to the next (S = max_steps)."""

    pheromone: Pheromone  # log tau, log weight [n, K], lazy scale []
    log_eta: jax.Array    # f32[n, K] attractiveness of the params given to init (row max 0)
    best: BestPath        # global best so far: nodes i32[S + 1], slots i32[S], length f32[]
    key: jax.Array        # key[] the colony's key; iteration t uses fold_in(key, t)
    iteration: jax.Array  # i32[] iterations done


class IterationMetrics(NamedTuple):
    """What one iteration reports (a scan stacks them: leading axis I)."""

    best_length: jax.Array       # f32[] best-so-far cost after the iteration (+inf: none yet)
    iter_best_length: jax.Array  # f32[] this iteration's best cost
    n_paths: jax.Array           # i32[] distinct ant paths (1 = converged onto one trail)
    arrived: jax.Array           # f32[] share of ants that reached the goal
    moves: jax.Array             # i32[] moves made by all ants (the walk's useful work; with
                                 #       dead_end="backtrack" the forward moves, popped ones included)
    aux: object = None           # what a ``path_cost`` hook reports besides its costs (None without one)


class ColonyResult(NamedTuple):
    """What one colony returns (S = max_steps, I = n_iters). A batch adds leading axes.

    Attributes:
      best_nodes: i32[S + 1] best path, start first, -1 padded.
      best_xy: f32[S + 1, 2] its pixel coordinates (x, y), -1 padded.
      best_length: f32[] the best path's cost: pixels, or under ``config.cost == "turn"`` the
        turn-aware cost (:func:`turn_cost.path_cost` gives its length and turn), under
        ``"clearance"`` the sum of :func:`attract.edge_cost`; +inf when no ant reached the goal.
      success: bool[].
      n_moves: i32[] moves of the best path.
      best_history: f32[I] best-so-far cost after each iteration (+inf before the first success).
      iter_best_history: f32[I] iteration-best cost.
      n_paths: i32[I] distinct ant paths in each iteration (the thesis's "how many pheromone
        trails remain").
      arrived: f32[I] share of ants that reached the goal.
      moves: i32[I] moves made by all ants in each iteration (with ``dead_end="backtrack"`` the
        forward moves, popped ones included).
      tau: f32[n, K] final pheromone (far-decayed edges may read 0 here; the colony keeps logs).
    """

    best_nodes: jax.Array
    best_xy: jax.Array
    best_length: jax.Array
    success: jax.Array
    n_moves: jax.Array
    best_history: jax.Array
    iter_best_history: jax.Array
    n_paths: jax.Array
    arrived: jax.Array
    moves: jax.Array
    tau: jax.Array


compile_cache.register_result_type(ColonyResult)  # plan()'s traced program is kept on disk


class _Walk(NamedTuple):
    """Carry of one iteration's walk (A = n_ants)."""

    t: jax.Array         # i32[] step
    cur: jax.Array       # i32[A] current node
    visited: jax.Array   # bool[A, n]
    nodes: jax.Array     # i32[A, S + 1] paths, -1 padded
    slots: jax.Array     # i32[A, S]
    length: jax.Array    # f32[A]
    done: jax.Array      # bool[A]
    ok: jax.Array        # bool[A] reached the goal
    pheromone: Pheromone
    u: jax.Array         # f32[T', A, 2] the steps' uniforms (T' = min(walk budget, RNG_CHUNK))
    # dead_end="backtrack" only (None under "stop", so that carry is unchanged):
    depth: jax.Array | None = None  # i32[A] moves in the current path (t counts steps back too)
    cum: jax.Array | None = None    # f32[A, S + 1] path length at each depth (a pop restores it)
    n_fwd: jax.Array | None = None  # i32[A] forward moves made, popped ones included


# ----------------------------------------------------------------------------------------------
# One ant's choice (unbatched; vmapped over the ants)
# ----------------------------------------------------------------------------------------------
def _first_max(x, top):
    """``jnp.argmax(x)`` given ``top = max(x)``: the first index where x equals it.

    A min over indices is a plain vectorised reduction; XLA:CPU's argmax is a variadic (value,
    index) reduction that does not vectorise and was about half of a batched colony's time.
    """
    iota = jnp.arange(x.shape[-1], dtype=jnp.int32)
    return jnp.min(jnp.where(x == top, iota, x.shape[-1]), axis=-1)


def _last_positive(x):
    """Index of the last entry > 0 (0 when none)."""
    iota = jnp.arange(x.shape[0], dtype=jnp.int32)
    return jnp.maximum(jnp.max(jnp.where(x > 0, iota, -1)), 0)


def _cumsum(x):
    """``jnp.cumsum`` of a short 1-D array as a chain of adds (the same sums in the same order:
    ``c_i = c_(i-1) + x_i``, so the same bits as XLA's sequential reduce-window for x >= 0), which
    fuses into one loop instead of XLA:CPU's reduce-window, quadratic in the length."""
    if x.shape[0] > 64:
        return jnp.cumsum(x)
    out = [x[0]]
    for i in range(1, x.shape[0]):
        out.append(out[-1] + x[i])
    return jnp.stack(out)


def roulette(weights, u, block: int):
    """Two-level roulette wheel: index i with probability ``weights[i] / sum(weights)``.

    Block sums of ``block`` slots, pick a block, then a slot in it (a prefix sum over all K
    candidates was half the step cost in a prototype).

    Args:
      weights: f32[Kp], >= 0, Kp a multiple of ``block``; at least one > 0.
      u: f32[] in [0, 1).
    Returns:
      i32[] an index with weights[index] > 0.
    """
    nb = weights.shape[0] // block
    blocks = weights.reshape(nb, block)
    bsum = blocks.sum(axis=1)
    cum = _cumsum(bsum)
    target = u * cum[-1]
    b = jnp.sum(cum <= target)
    b = jnp.where(b >= nb, _last_positive(bsum), b)
    before = jnp.where(b > 0, cum[jnp.maximum(b - 1, 0)], 0.0)
    r = jnp.maximum(target - before, 0.0)
    j = jnp.sum(_cumsum(blocks[b]) <= r)
    j = jnp.where(j >= block, _last_positive(blocks[b]), j)
    return (b * block + j).astype(jnp.int32)


def choose(key, log_w_row, allowed, goal_slot, q0, config: ColonyConfig):
    """One ant's next slot: the ACS state transition rule (NOTES.md 1.6) in the log domain.

    With ``config.goal_when_visible`` a goal in reach is taken whatever its weight (even eta = 0).

    Args:
      key: this ant's key for this step (its two uniforms are ``jax.random.uniform(key, (2,))``:
        q, then the roulette's). log_w_row: f32[K]. allowed: bool[K] feasible and unvisited.
        goal_slot: i32[] slot of the goal from here, -1 = none. q0: f32[].
    Returns:
      (slot i32[], alive bool[]: some candidate exists).
    """
    return choose_u(jax.random.uniform(key, (2,)), log_w_row, allowed, goal_slot, q0, config)


def choose_u(u, log_w_row, allowed, goal_slot, q0, config: ColonyConfig):
    """:func:`choose` given the ant's two uniforms ``u`` f32[2] for this step (q, roulette)."""
    lw = jnp.where(allowed, log_w_row, -jnp.inf)
    top = jnp.max(lw)
    alive = top > -jnp.inf                      # eta = 0 moves are -inf: never chosen
    exploit = _first_max(lw, top)
    k, blk = lw.shape[0], config.roulette_block
    wt = jnp.exp(lw - jnp.where(alive, top, 0.0))  # in (0, 1], 0 where not allowed
    wt = jnp.pad(wt, (0, -k % blk))
    explore = roulette(wt, u[1], blk)
    slot = jnp.where(u[0] < q0, exploit, explore)
    if config.goal_when_visible:
        has_goal = goal_slot >= 0
        slot = jnp.where(has_goal, goal_slot, slot)
        alive = alive | has_goal
    return slot, alive


#: steps of uniforms drawn at once by a walk (:func:`_step_uniforms`)
RNG_CHUNK = 256


def _step_uniforms(ant_keys, t0, n_steps: int):
    """f32[T, A, 2]: every ant's two uniforms of steps t0 .. t0 + T - 1, drawn at once.

    The same numbers as ``uniform(fold_in(ant_key, t), (2,))`` drawn inside the step loop (the
    stream of ant a at step t depends on neither A nor T), but one vectorised draw per chunk of
    steps: on CPU each threefry call is a rolled loop of 5 rounds, and two such loops per step
    were most of a small colony's step time.
    """
    ts = t0 + jnp.arange(n_steps)
    draw = lambda k: jax.vmap(lambda t: jax.random.uniform(jax.random.fold_in(k, t), (2,)))(ts)
    return jnp.swapaxes(jax.vmap(draw)(ant_keys), 0, 1)


def _uniforms_now(c, ant_keys, n_steps: int):
    """(f32[A, 2] the uniforms of step c.t, the buffer to carry): a walk of at most RNG_CHUNK steps
    draws them all before its loop (``c.u`` holds them); a longer one refills its RNG_CHUNK-step
    buffer every RNG_CHUNK steps (a real branch: the step counter is never batched)."""
    if n_steps <= RNG_CHUNK:
        return c.u[c.t], c.u
    buf = jax.lax.cond((c.t % RNG_CHUNK == 0) & (c.t > 0), lambda: _step_uniforms(ant_keys, c.t, RNG_CHUNK), lambda: c.u)
    return buf[c.t % RNG_CHUNK], buf


# ----------------------------------------------------------------------------------------------
# One iteration
# ----------------------------------------------------------------------------------------------
def _local_step(ph: Pheromone, cur, slot, moving, params: Params, log_eta, config: ColonyConfig) -> Pheromone:
    """The ACS local update of one lockstep step (not MMAS): every moving ant's edge, with the
    number of ants that took the same edge this step (so k ants apply it k times)."""
    if config.variant == "mmas":
        return ph
    same = (cur[:, None] == cur[None, :]) & (slot[:, None] == slot[None, :]) & moving[:, None] & moving[None, :]
    return updates.local_update(ph, jnp.where(moving, cur, -1), slot, jnp.sum(same, axis=1).astype(jnp.float32),
                                params, log_eta)


def _turn_penalty(graph: MoveGraph, params: Params, config: ColonyConfig, cur, prev, nbr_rows):
    """f32[A, K]: what the turn-aware cost adds to each candidate's log weight (``cost="turn"``),
    ``-beta3 w_turn |dtheta| / r``; 0 for the first move (no heading yet: ``prev`` = -1) and under
    ``cost="length"`` (then a Python 0, so that program is unchanged)."""
    if config.cost != "turn":
        return 0.0
    d_in = graph.xy[cur] - graph.xy[jnp.maximum(prev, 0)]                        # [A, 2]
    d_out = graph.xy[jnp.maximum(nbr_rows, 0)] - graph.xy[cur][:, None, :]      # [A, K, 2]
    dtheta = jnp.arctan2(d_out[..., 1], d_out[..., 0]) - jnp.arctan2(d_in[:, 1], d_in[:, 0])[:, None]
    scale = params.beta3 * params.w_turn / jnp.maximum(graph.radius, 1e-6)
    return jnp.where((prev >= 0)[:, None], -scale * abs_turn(dtheta), 0.0)


def _running(c: _Walk, budget: int, batch_axis):
    """The walk loop's predicate: steps left and an ant not done. Under ``jax.vmap(...,
    axis_name=batch_axis)`` it asks across the whole batch (one unbatched predicate: the batch runs
    until its slowest ant is done; a batched one would make the loop select, i.e. copy, the
    pheromone tables of every colony at every step)."""
    busy = ~jnp.all(c.done)
    if batch_axis is not None:
        busy = jax.lax.psum(busy.astype(jnp.int32), batch_axis) > 0
    return (c.t < budget) & busy


def _walk(graph: MoveGraph, params: Params, ph: Pheromone, log_eta, it_key, config: ColonyConfig,
          batch_axis=None):
    """All ants of one iteration in lockstep, with the local update per step. Returns a _Walk.
    ``batch_axis``: see :func:`step`."""
    n = graph.n_nodes
    a_n, s_n = config.n_ants, config.max_steps
    start, goal = graph.start, graph.goal
    ar = jnp.arange(a_n)
    ant_keys = jax.vmap(lambda a: jax.random.fold_in(it_key, a))(ar)  # ant a's stream: independent of A
    z = jnp.zeros((a_n,), bool)
    init = _Walk(t=jnp.int32(0), cur=jnp.full((a_n,), start, jnp.int32),
                 visited=jnp.zeros((a_n, n), bool).at[:, start].set(True),
                 nodes=jnp.full((a_n, s_n + 1), -1, jnp.int32).at[:, 0].set(start),
                 slots=jnp.full((a_n, s_n), -1, jnp.int32), length=jnp.zeros((a_n,), jnp.float32),
                 done=z, ok=z, pheromone=ph,
                 u=_step_uniforms(ant_keys, 0, min(config.walk_budget, RNG_CHUNK)))

    def body(c: _Walk) -> _Walk:
        u, u_buf = _uniforms_now(c, ant_keys, s_n)
        nbr_rows = graph.nbr[c.cur]                                           # [A, K]
        allowed = (nbr_rows >= 0) & ~jnp.take_along_axis(c.visited, jnp.maximum(nbr_rows, 0), axis=1)
        prev = jnp.where(c.t > 0, c.nodes[:, jnp.maximum(c.t - 1, 0)], -1)
        log_w = c.pheromone.log_w[c.cur] + _turn_penalty(graph, params, config, c.cur, prev, nbr_rows)
        slot, alive = jax.vmap(choose_u, in_axes=(0, 0, 0, 0, None, None))(
            u, log_w, allowed, graph.goal_slot[c.cur], params.q0, config)
        moving = ~c.done & alive
        nxt = jnp.take_along_axis(nbr_rows, slot[:, None], axis=1)[:, 0]
        reached = moving & (nxt == goal)
        ph = _local_step(c.pheromone, c.cur, slot, moving, params, log_eta, config)
        return _Walk(
            t=c.t + 1, cur=jnp.where(moving, nxt, c.cur),
            visited=c.visited.at[ar, jnp.where(moving, nxt, n)].set(True, mode="drop"),
            nodes=c.nodes.at[ar, c.t + 1].set(jnp.where(moving, nxt, -1)),
            slots=c.slots.at[ar, c.t].set(jnp.where(moving, slot, -1)),
            length=c.length + jnp.where(moving, graph.step_len[c.cur, slot], 0.0),
            done=c.done | ~alive | reached | (c.t + 1 >= s_n), ok=c.ok | reached, pheromone=ph, u=u_buf)

    if config.dead_end == "backtrack":
        return _walk_backtrack(graph, params, log_eta, config, init, ant_keys, batch_axis)
    if config.early_exit:
        return jax.lax.while_loop(lambda c: _running(c, s_n, batch_axis), body, init)
    out, _ = jax.lax.scan(lambda c, _: (body(c), None), init, None, length=s_n)
    return out


def _walk_backtrack(graph: MoveGraph, params: Params, log_eta, config: ColonyConfig, init: _Walk, ant_keys,
                    batch_axis=None):
    """The walk with ``dead_end="backtrack"``: a randomised depth-first search per ant.

    Each step every ant that is not done chooses as in the stop walk (same keys: fold_in of the
    step t). If it has a candidate it moves forward (depth + 1, the local update applies). If it
    has none it pops: back to the previous node of its path, the last waypoint, slot and length
    removed (the length is restored from ``cum``, so it stays the path-order sum from 0, bit for
    bit what :func:`local_search.path_length` gives); the dead end stays visited, so no ant ever
    enters a node twice. No local update on a pop: it is not a move of the move graph (the
    reverse edge may not even be one) and not a choice; the popped forward move keeps the
    update it got when it was made. The cap: at depth max_steps - 1 only the goal is a
    candidate (any other move would end at the cap without the goal and be popped anyway, and
    marking its target would only cost later branches), so the depth never exceeds max_steps.
    An ant is done when it reaches the goal, when it is stuck at the start (its depth-first
    search is exhausted), or after ``config.walk_budget`` steps; only arrivals have a finite cost.

    The stored path (nodes, slots) is the final, popped path, -1 padded. Docs/DESIGN.md "Dead
    ends" states when an ant can still fail.

    This is depth-first search with a visited set (Tarjan 1972, "Depth-first search and linear
    graph algorithms", SIAM J. Comput. 1(2)), the choice at each node made by the ACS rule.
    Grid ACO planners name the stuck ants "deadlock ants" and add a fallback for them (e.g. Int.
    J. Adv. Robot. Syst. 2024, doi:10.1177/17298806241278170, which counts them); which paper
    first used exactly this pop-and-mark rule was not checked.
    """
    n = graph.n_nodes
    a_n, s_n, budget = config.n_ants, config.max_steps, config.walk_budget
    goal = graph.goal
    ar = jnp.arange(a_n)
    init = init._replace(depth=jnp.zeros((a_n,), jnp.int32), cum=jnp.zeros((a_n, s_n + 1), jnp.float32),
                         n_fwd=jnp.zeros((a_n,), jnp.int32))

    def body(c: _Walk) -> _Walk:
        u, u_buf = _uniforms_now(c, ant_keys, budget)
        nbr_rows = graph.nbr[c.cur]                                           # [A, K]
        allowed = (nbr_rows >= 0) & ~jnp.take_along_axis(c.visited, jnp.maximum(nbr_rows, 0), axis=1)
        last = c.depth >= s_n - 1                                             # one move left: the goal only
        allowed = allowed & (~last[:, None] | (nbr_rows == goal))
        prev = jnp.where(c.depth > 0, c.nodes[ar, jnp.maximum(c.depth - 1, 0)], -1)
        log_w = c.pheromone.log_w[c.cur] + _turn_penalty(graph, params, config, c.cur, prev, nbr_rows)
        slot, alive = jax.vmap(choose_u, in_axes=(0, 0, 0, 0, None, None))(
            u, log_w, allowed, graph.goal_slot[c.cur], params.q0, config)
        active = ~c.done
        fwd = active & alive
        stuck = active & ~alive
        back = stuck & (c.depth > 0)
        d = c.depth
        nxt = jnp.take_along_axis(nbr_rows, slot[:, None], axis=1)[:, 0]
        prev = c.nodes[ar, jnp.maximum(d - 1, 0)]
        reached = fwd & (nxt == goal)
        ph = _local_step(c.pheromone, c.cur, slot, fwd, params, log_eta, config)
        length = jnp.where(fwd, c.length + graph.step_len[c.cur, slot],
                           jnp.where(back, c.cum[ar, jnp.maximum(d - 1, 0)], c.length))
        # forward: write depth d + 1 (node) and d (slot); back: clear depth d and d - 1; else drop
        node_at = jnp.where(fwd, d + 1, jnp.where(back, d, s_n + 1))
        slot_at = jnp.where(fwd, d, jnp.where(back, d - 1, s_n))
        return _Walk(
            t=c.t + 1, cur=jnp.where(fwd, nxt, jnp.where(back, prev, c.cur)),
            visited=c.visited.at[ar, jnp.where(fwd, nxt, n)].set(True, mode="drop"),
            nodes=c.nodes.at[ar, node_at].set(jnp.where(fwd, nxt, -1), mode="drop"),
            slots=c.slots.at[ar, slot_at].set(jnp.where(fwd, slot, -1), mode="drop"),
            length=length,
            done=c.done | reached | (stuck & (d == 0)) | (c.t + 1 >= budget), ok=c.ok | reached, pheromone=ph, u=u_buf,
            depth=d + fwd.astype(jnp.int32) - back.astype(jnp.int32),
            cum=c.cum.at[ar, jnp.where(fwd, d + 1, s_n + 1)].set(length, mode="drop"),
            n_fwd=c.n_fwd + fwd.astype(jnp.int32))

    if config.early_exit:
        return jax.lax.while_loop(lambda c: _running(c, budget, batch_axis), body, init)
    out, _ = jax.lax.scan(lambda c, _: (body(c), None), init, None, length=budget)
    return out


def _distinct(nodes):
    """i32[]: distinct rows of an [A, S + 1] path array."""
    same = jnp.all(nodes[:, None, :] == nodes[None, :, :], axis=-1)
    return jnp.sum(~jnp.any(jnp.tril(same, k=-1), axis=1)).astype(jnp.int32)


def init(graph: MoveGraph, params: Params, config: ColonyConfig, key) -> ColonyState:
    """A colony before its first iteration: every feasible edge at tau0, no best path.

    Args:
      graph: ``problem.graph``. params: :class:`Params` (traced). config: static.
      key: a typed key, ``jax.random.key(seed)``.
    """
    _check_config(graph, config)
    log_eta = attract.log_eta(graph, params, config)
    s_n = config.max_steps
    return ColonyState(
        pheromone=updates.init_pheromone(log_eta, graph.nbr >= 0, params.tau0, params.alpha),
        log_eta=log_eta,
        best=BestPath(jnp.full((s_n + 1,), -1, jnp.int32).at[0].set(graph.start),
                      jnp.full((s_n,), -1, jnp.int32), jnp.float32(jnp.inf)),
        key=key, iteration=jnp.int32(0))


def step(graph: MoveGraph, params: Params, state: ColonyState, config: ColonyConfig, path_cost=None,
         batch_axis=None):
    """One iteration: walk, local search, global update. Returns (ColonyState, IterationMetrics).

    ``batch_axis``: the ``axis_name`` of a ``jax.vmap`` over colonies that this step runs under
    (:func:`make_solver` with ``batched=True`` passes one), or None. With ``config.early_exit``
    the walk then ends when every ant of every colony of the batch is done, not after the full
    ``walk_budget`` steps; the results are the same (a done ant's step changes nothing).

    ``path_cost``: optional ``f(nodes i32[A, S + 1], slots i32[A, S], ok bool[A], cost f32[A])
    -> (cost f32[A], aux)`` that replaces the ants' costs after the local search, before the
    iteration-best and global-best choices and the global update (so its cost is what the
    pheromone is deposited for); ``aux`` (any pytree) is kept in ``IterationMetrics.aux``. The
    closed-loop colony (:mod:`closed_loop`) passes the robot's driven cost here.

    ``state`` holds the attractiveness and the weights ``alpha log tau + log eta`` of the params
    given to :func:`init`: a new alpha, beta or membership setting needs a new init; rho, xi, q0,
    tau0 (the local update's target), c1, c2 and Q act from the next step on.
    """
    it_key = jax.random.fold_in(state.key, state.iteration)
    # under cost="clearance" the walk and the local search add move costs, not lengths (the
    # attractiveness in state.log_eta keeps the true lengths: the band weights use them)
    cg = graph if config.cost != "clearance" else dataclasses.replace(
        graph, step_len=attract.edge_cost(graph, params, config))
    w = _walk(cg, params, state.pheromone, state.log_eta, it_key, config, batch_axis)
    nodes, slots, length = w.nodes, w.slots, w.length
    if config.local_search != "none":
        nodes = jax.vmap(lambda p, o: ls.local_search(cg, p, o, config, params.w_turn))(nodes, w.ok)
        slots = jax.vmap(lambda p: ls.slots_of(cg, p))(nodes)
        length = jax.vmap(lambda p, s: ls.path_length(cg.step_len, p, s))(nodes, slots)
    if config.cost == "turn":  # the same definition as turn_cost.path_cost and turn_optimum
        length = jax.vmap(lambda p, s: path_cost_jnp(graph, p, params.w_turn, params.w_moves, s).cost)(nodes, slots)
    cost = jnp.where(w.ok, length, jnp.inf)                       # [A]
    aux = None
    if path_cost is not None:
        cost, aux = path_cost(nodes, slots, w.ok, cost)
    i = jnp.argmin(cost)
    ib = BestPath(nodes[i], slots[i], cost[i])
    better = ib.length < state.best.length
    gb = jax.tree.map(lambda new, old: jnp.where(better, new, old), ib, state.best)
    ph = updates.global_update(config.variant)(w.pheromone, ib, gb, params, state.log_eta, graph, config)
    if config.variant == "thesis" and config.evaporation == "lazy":
        # an unbatched branch when the iteration counter is shared (make_solver(batched=True))
        ph = jax.lax.cond(state.iteration % updates.RENORM_EVERY == updates.RENORM_EVERY - 1,
                          lambda p: updates.renormalise(p, params.alpha), lambda p: p, ph)
    metrics = IterationMetrics(best_length=gb.length, iter_best_length=ib.length, n_paths=_distinct(nodes),
                               arrived=jnp.mean(w.ok.astype(jnp.float32)),
                               moves=(jnp.sum(w.slots >= 0) if w.n_fwd is None else jnp.sum(w.n_fwd)).astype(jnp.int32),
                               aux=aux)
    return ColonyState(ph, state.log_eta, gb, state.key, state.iteration + 1), metrics


def run(graph: MoveGraph, params: Params, state: ColonyState, config: ColonyConfig, n_iters: int,
        path_cost=None):
    """``n_iters`` steps as one ``lax.scan``: (state, IterationMetrics with leading axis n_iters)."""
    return jax.lax.scan(lambda s, _: step(graph, params, s, config, path_cost), state, None, length=n_iters)


def result(graph: MoveGraph, state: ColonyState, metrics: IterationMetrics | None = None) -> ColonyResult:
    """The :class:`ColonyResult` of a state (and the stacked metrics of the iterations run)."""
    best = state.best
    success = jnp.isfinite(best.length)
    nodes = jnp.where(success, best.nodes, jnp.full_like(best.nodes, -1).at[0].set(graph.start))
    xy = jnp.where(nodes[:, None] >= 0, graph.xy[jnp.maximum(nodes, 0)], -1.0)
    empty = jnp.zeros((0,), jnp.float32)
    m = metrics if metrics is not None else IterationMetrics(empty, empty, empty.astype(jnp.int32), empty,
                                                             empty.astype(jnp.int32))
    return ColonyResult(best_nodes=nodes, best_xy=xy, best_length=best.length, success=success,
                        n_moves=jnp.sum(best.slots >= 0).astype(jnp.int32), best_history=m.best_length,
                        iter_best_history=m.iter_best_length, n_paths=m.n_paths, arrived=m.arrived,
                        moves=m.moves, tau=updates.true_tau(state.pheromone))


def _solve(graph: MoveGraph, params: Params, key, config: ColonyConfig) -> ColonyResult:
    state, metrics = run(graph, params, init(graph, params, config, key), config, config.n_iters)
    return result(graph, state, metrics)


_BATCH_AXIS = "colonies"


def _batched(graph: MoveGraph, params: Params, keys, config: ColonyConfig) -> ColonyResult:
    """``vmap`` of the colony over params leaves f32[B] (or scalars) and keys key[B].

    ``graph`` is one MoveGraph shared by the batch, or one per colony: a stacked graph whose
    fields have a leading axis B (``buckets.stack_graphs`` and an index, as studies do; told
    apart by the rank of ``graph.start``).

    The iteration counter stays one shared scalar (in_axes None), so the lazy renormalisation
    stays a real branch. With ``config.early_exit`` each iteration's walk is one loop for the
    batch that ends when its slowest ant is done (the vmap is named, and the loop's predicate is
    a psum over it: see :func:`step`); without, it scans ``config.walk_budget`` steps.
    """
    g_axes = 0 if jnp.ndim(graph.start) == 1 else None
    p_axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) > 0 else None, params)
    # eta depends on the graph and the params only: one shared table when neither is batched (a
    # [B, n, K] copy of it was a fifth of a 512 x 512 batch's start, and memory), else per colony
    shared_eta = g_axes is None and all(a is None for a in jax.tree.leaves(p_axes, is_leaf=lambda x: x is None))
    s_axes = ColonyState(pheromone=0, log_eta=None if shared_eta else 0, best=0, key=0, iteration=None)
    state = jax.vmap(lambda g, p, k: init(g, p, config, k), in_axes=(g_axes, p_axes, 0),
                     out_axes=s_axes)(graph, params, keys)
    one = jax.vmap(functools.partial(step, config=config, batch_axis=_BATCH_AXIS), in_axes=(g_axes, p_axes, s_axes),
                   out_axes=(s_axes, 0), axis_name=_BATCH_AXIS)
    state, metrics = jax.lax.scan(lambda s, _: one(graph, params, s), state, None, length=config.n_iters)
    metrics = jax.tree.map(lambda x: jnp.moveaxis(x, 0, 1), metrics)  # [B, I]
    return jax.vmap(result, in_axes=(g_axes, s_axes, 0))(graph, state, metrics)


def make_solver(config: ColonyConfig, *, batched: bool = False) -> Callable:
    """A jitted solver for one static config: ``f(graph, params, key) -> ColonyResult``, or with
    ``batched=True`` ``f(graph, params, keys)`` over params leaves f32[B] (or scalars) and keys
    key[B], results with a leading axis B (seed k of a batch == the single run with seed k on
    CPU; see the README for the claim's scope); the graph may be one per colony (leading axis
    B on every field). The same config returns the same function.
    """
    if not isinstance(config, ColonyConfig):
        raise ValueError(f"config must be a fuzzy_acs_jax.ColonyConfig, got {type(config).__name__}")
    return _jitted(config, bool(batched))


@functools.lru_cache(maxsize=64)  # a config sweep does not keep every executable alive
def _jitted(config: ColonyConfig, batched: bool) -> Callable:
    return jax.jit(functools.partial(_batched if batched else _solve, config=config))


def solve(graph: MoveGraph, params: Params, key, config: ColonyConfig) -> ColonyResult:
    """Runs one colony (``config.n_iters`` iterations of ``config.n_ants`` ants) as one program.

    Args:
      graph: ``problem.graph`` (a :class:`MoveGraph`).
      params: :class:`Params` (traced, so new values never recompile).
      key: a typed key, ``jax.random.key(seed)``.
      config: :class:`ColonyConfig` (static).
    Returns:
      :class:`ColonyResult`. ``jax.vmap(solve)`` works; :func:`make_solver` with ``batched=True``
      is the faster layout for a batch.
    """
    return make_solver(config)(graph, params, key)


def _check_config(graph: MoveGraph, config: ColonyConfig):
    """Static checks against the graph's shapes (at trace time, before anything compiles)."""
    if not isinstance(config, ColonyConfig):
        raise ValueError(f"config must be a fuzzy_acs_jax.ColonyConfig, got {type(config).__name__}")
    check_problem_fits(graph.n_nodes, config)


def check_problem_fits(n_nodes: int, config: ColonyConfig) -> None:
    """A walk never revisits a node, so it needs at most n_nodes - 1 moves."""
    if config.max_steps > max(n_nodes - 1, 1):
        raise ValueError(f"max_steps = {config.max_steps} exceeds the {n_nodes - 1} moves a walk without "
                         f"revisits can make on this problem ({n_nodes} nodes); use at most {max(n_nodes - 1, 1)}")


def check_seed(seed) -> int:
    """A seed is an integer in [0, 2**32) (jax.random.key keeps 32 bits without x64)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2 ** 32:
        raise ValueError(f"seed must be an integer in [0, 2**32), got {seed!r}")
    return int(seed)


def run_colony(problem: Problem, params: Params, config: ColonyConfig, seed: int = 0) -> ColonyResult:
    """Checks its inputs, then runs one colony with ``jax.random.key(seed)``; results on the host."""
    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a fuzzy_acs_jax.Problem (see build_problem), got {type(problem).__name__}")
    if not isinstance(params, Params):
        raise ValueError(f"params must be a fuzzy_acs_jax.Params, got {type(params).__name__}")
    seed = check_seed(seed)
    return jax.device_get(solve(problem.graph, params, jax.random.key(seed), config))
