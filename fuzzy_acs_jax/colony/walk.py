"""One ant's walk: the roulette, the choice of a move, the walk with and without backtracking."""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..graph import MoveGraph, abs_turn
from . import pheromone as updates
from .params import ColonyConfig, Params
from .pheromone import Pheromone

__all__ = ["roulette"]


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
    """One ant's next slot: the ACS state transition rule (docs/thesis.md 1.6) in the log domain.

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
    bit what :func:`graph.path_length` gives); the dead end stays visited, so no ant ever
    enters a node twice. No local update on a pop: it is not a move of the move graph (the
    reverse edge may not even be one) and not a choice; the popped forward move keeps the
    update it got when it was made. The cap: at depth max_steps - 1 only the goal is a
    candidate (any other move would end at the cap without the goal and be popped anyway, and
    marking its target would only cost later branches), so the depth never exceeds max_steps.
    An ant is done when it reaches the goal, when it is stuck at the start (its depth-first
    search is exhausted), or after ``config.walk_budget`` steps; only arrivals have a finite cost.

    The stored path (nodes, slots) is the final, popped path, -1 padded. docs/design/colony.md "Dead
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
