import functools
import json
import math
import os

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from conftest import TESTS
from fuzzy_acs_jax import maps
from fuzzy_acs_jax.baselines import eta_numpy, solve_numpy
from fuzzy_acs_jax.colony import ColonyConfig, Params, acs, attract, local_search, presets, walk
from fuzzy_acs_jax.colony import pheromone as updates
from fuzzy_acs_jax.exact import optimum
from fuzzy_acs_jax.graph import build, geometry, paths
from fuzzy_acs_jax.study import batched_solve, sweep

GOLDEN = os.path.join(TESTS, "golden", "thesis_seed0.json")
# No local search: it doubles a colony's trace + compile time; test_colony_kernels, test_buckets
# and the turn and clearance colonies run it (batched, padded, against the exact optima).
SMALL = ColonyConfig(n_ants=6, n_iters=12, max_steps=14)


def assert_valid_path(prob, nodes, length):
    """A path start -> goal of feasible moves, within the radius, no revisits, summing to length."""
    nodes = [int(v) for v in np.asarray(nodes) if v >= 0]
    g = prob.graph
    assert nodes[0] == int(g.start) and nodes[-1] == int(g.goal)
    assert len(set(nodes)) == len(nodes)
    xy = np.asarray(g.xy).astype(int)
    total = 0.0
    for a, b in zip(nodes[:-1], nodes[1:]):
        d = math.dist(xy[a], xy[b])
        assert d <= prob.radius + 1e-6
        assert geometry.segment_feasible(prob.inflated, xy[a], xy[b])
        total += d
    assert total == pytest.approx(float(length), rel=1e-5)


def assert_same(a, b):
    for name in a._fields:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


# ----------------------------------------------------------------------------------------------
# Paths
# ----------------------------------------------------------------------------------------------
@given(st.integers(0, 100_000))
@settings(max_examples=2, deadline=None)
def test_paths_valid_and_never_below_the_optimum(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((24, 24)) < 0.18
    free = np.argwhere(~maps.inflate(occ, 0.0))
    a, b = free[rng.choice(len(free), 2, replace=False)]
    prob = build.build_problem(maps.from_array(occ), (a[1], a[0]), (b[1], b[0]), spacing=2, radius=6, robot_radius=0)
    opt = optimum.optimal_path(prob)
    # with the wavefront goal term and the preset cap rule the colony must find a path when one
    # exists; the second colony (no goal metric help beyond beta3, MMAS) may fail, never lie
    guided = SMALL.replace(goal_metric="wavefront", max_steps=presets.default_max_steps(prob))
    for cfg, must in ((guided, True), (SMALL.replace(variant="mmas"), False)):
        res = acs.run_colony(prob, Params(beta3=2.0, q0=0.5), cfg, seed=seed)
        assert not np.any(np.isnan(res.best_history)) and not np.isnan(res.best_length)
        if not opt.success:
            assert not res.success and res.best_length == np.inf
            continue
        assert res.success or not must
        if res.success:
            assert_valid_path(prob, res.best_nodes, res.best_length)
            assert res.best_length >= opt.length  # exact: both sum in path order from 0
            assert np.all(np.diff(res.best_history[np.isfinite(res.best_history)]) <= 0)


def test_default_preset_finds_a_valid_path(small_problem):
    pre = presets.get_preset("default", small_problem)
    res = acs.run_colony(small_problem, pre.params, pre.config.replace(n_iters=10), seed=0)
    assert res.success  # the goal is reachable and the goal term leads there
    assert_valid_path(small_problem, res.best_nodes, res.best_length)
    assert res.best_length >= optimum.optimal_path(small_problem).length


def test_local_search_never_lengthens_a_path(thesis_problem):
    g = thesis_problem.graph
    # the thesis preset (10 ants, cap 10, no local search) at the golden run's 40 iterations: the
    # program test_golden_seeded_run compiles; q0 = 0 leaves a path the local search can shorten
    cfg = presets.get_preset("thesis").config.replace(n_iters=40)
    assert cfg.local_search == "none"
    res = acs.run_colony(thesis_problem, Params(q0=0.0), cfg, seed=4)
    assert res.success
    ls_cfg = cfg.replace(local_search="drop_move")
    nodes = jnp.asarray(res.best_nodes)
    new = jax.jit(lambda p: local_search.local_search(g, p, jnp.bool_(True), ls_cfg))(nodes)
    slots = jax.jit(lambda p: paths.slots_of(g, p))(new)
    new_len = float(paths.path_length(g.step_len, new, slots))
    assert_valid_path(thesis_problem, new, new_len)
    assert new_len <= float(res.best_length) + 1e-4
    assert new_len < float(res.best_length) - 1.0  # on this path it does shorten (372.7 -> 354.8 px)


def test_unreachable_goal_colony_reports_failure():
    occ = np.zeros((20, 20), bool)
    occ[:, 10] = True
    prob = build.build_problem(maps.from_array(occ), (2, 2), (17, 17), spacing=1, radius=4, robot_radius=0)
    res = acs.run_colony(prob, Params(), SMALL.replace(n_iters=4), seed=0)
    assert not res.success and res.best_length == np.inf and not np.any(np.isnan(res.best_history))
    assert np.all(res.best_xy[1:] == -1)


# ----------------------------------------------------------------------------------------------
# The JAX properties: vmap == loop, sweep == single runs, scan == step loop, one compile
# ----------------------------------------------------------------------------------------------
def test_vmapped_equals_looped(small_problem):
    keys = jax.vmap(jax.random.key)(jnp.arange(4))
    alphas = jnp.array([0.5, 1.0, 2.0, 3.0], jnp.float32)
    p = Params(beta3=1.0, q0=0.3).replace(alpha=alphas)
    batch = jax.device_get(batched_solve(small_problem.graph, p, keys, SMALL))
    chex.assert_shape(batch.best_nodes, (4, SMALL.max_steps + 1))
    chex.assert_shape([batch.best_history, batch.n_paths], (4, SMALL.n_iters))
    chex.assert_type([batch.best_nodes, batch.n_paths, batch.best_length], [jnp.int32, jnp.int32, jnp.float32])
    for i in range(4):
        one = jax.device_get(acs.solve(small_problem.graph, Params(beta3=1.0, q0=0.3, alpha=float(alphas[i])),
                                          jax.random.key(i), SMALL))
        assert_same(jax.tree.map(lambda x, i=i: x[i], batch), one)


def test_scan_equals_step_loop_and_chunked_runs(small_problem):
    """Lazy evaporation (thesis variant) renormalises at iterations 8 and 16: inside the chunks."""
    g, p, cfg = small_problem.graph, Params(beta3=1.0, q0=0.5, rho=0.3), SMALL.replace(n_iters=18)
    whole = jax.device_get(acs.solve(g, p, jax.random.key(5), cfg))
    state = acs.init(g, p, cfg, jax.random.key(5))
    step = jax.jit(functools.partial(acs.step, config=cfg))
    hist = []
    for _ in range(3):
        state, m = step(g, p, state)
        hist.append(float(m.best_length))
    run = jax.jit(functools.partial(acs.run, config=cfg, n_iters=5))
    rest = []
    for _ in range(3):
        state, m = run(g, p, state)
        rest.append(np.asarray(m.best_length))
    assert int(state.iteration) == 18
    res = jax.device_get(acs.result(g, state))
    np.testing.assert_array_equal(np.concatenate([hist, *rest]), whole.best_history)
    for name in ("best_nodes", "best_length", "tau"):
        np.testing.assert_array_equal(getattr(res, name), getattr(whole, name), err_msg=name)


def test_sweep_seed_k_is_the_single_run_for_any_chunk(small_problem):
    base = Params(beta3=1.0)
    runs = [sweep(small_problem, {"q0": [0.2, 0.9]}, [3, 7, 11], SMALL, base, chunk=c) for c in (1, 4)]
    res = runs[0]
    assert res.axes == ("q0", "seed") and res.result.best_length.shape == (2, 3)
    for other in runs[1:]:
        assert_same(other.result, res.result)
    for q0 in (0.2, 0.9):
        for seed in (3, 7, 11):
            assert_same(res.select(q0=q0, seed=seed), acs.run_colony(small_problem, base.replace(q0=q0), SMALL, seed))


def test_sweep_multi_axis_grid_order(small_problem):
    cfg = SMALL.replace(n_iters=3)
    grid = {"alpha": [1.0, 2.0], "q0": [0.1, 0.5, 0.9]}
    res = sweep(small_problem, grid, [0, 1], cfg, Params(beta3=1.0))
    assert res.axes == ("alpha", "q0", "seed") and res.result.best_length.shape == (2, 3, 2)
    assert np.all(res.params.alpha[1] == 2.0) and np.all(res.params.q0[:, 2] == np.float32(0.9))
    for i, a in enumerate(grid["alpha"]):
        for j, q in enumerate(grid["q0"]):
            single = acs.run_colony(small_problem, Params(beta3=1.0, alpha=a, q0=q), cfg, seed=1)
            np.testing.assert_array_equal(res.result.best_history[i, j, 1], single.best_history)


def test_compiles_once_across_parameter_values_and_types(small_problem):
    cfg = SMALL.replace(n_iters=3)

    def solve_small(graph, params, key):
        return acs._solve(graph, params, key, cfg)

    counted = jax.jit(chex.assert_max_traces(solve_small, n=1))
    for alpha, rho, q0 in ((1.0, 0.05, 0.9), (0.5, 0.1, 0.0), (2, 0.99, 1), (np.float64(4.0), np.float32(0.0), 0.5),
                           (jnp.float32(3.0), 1, np.int64(0))):
        jax.block_until_ready(counted(small_problem.graph, Params(alpha=alpha, rho=rho, q0=q0, beta3=alpha),
                                      jax.random.key(1)))
    assert acs.make_solver(cfg) is acs.make_solver(cfg.replace(), batched=False)  # one program per config


def test_ant_streams_do_not_depend_on_the_colony_size(small_problem):
    """fold_in(key, ant): ant k draws the same numbers in a colony of 4 or 9 ants. Without a
    local update (mmas) the first iteration's ants do not interact, so their paths match."""
    g, p = small_problem.graph, Params(beta3=1.0, q0=0.3)
    paths = []
    for a in (4, 9):
        cfg = SMALL.replace(n_ants=a, variant="mmas")
        state = acs.init(g, p, cfg, jax.random.key(2))
        w = jax.jit(lambda s: walk._walk(g, p, s.pheromone, s.log_eta, jax.random.fold_in(s.key, 0), cfg))(state)  # noqa: B023 (traced here)
        paths.append(np.asarray(w.nodes))
    np.testing.assert_array_equal(paths[1][:4], paths[0])
    assert len({tuple(r) for r in paths[1]}) > 1  # the ants do differ from each other


# ----------------------------------------------------------------------------------------------
# Against the independent float64 NumPy colony
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", ["thesis", "acs1997", "mmas"])
@pytest.mark.parametrize("goal_when_visible", [True, False])
def test_numpy_reference_agrees_at_q0_1(thesis_problem, variant, goal_when_visible):
    p = presets.get_preset("thesis").params.replace(q0=1.0, beta3=3.0)
    cfg = presets.get_preset("thesis").config.replace(variant=variant, goal_when_visible=goal_when_visible, n_iters=25)
    got = acs.run_colony(thesis_problem, p, cfg, seed=0)
    ref = solve_numpy(thesis_problem, p, cfg, seed=0)
    assert got.success and ref["success"]
    assert [int(v) for v in got.best_nodes if v >= 0] == ref["best_nodes"]
    np.testing.assert_allclose(got.best_history, ref["best_history"], rtol=1e-5)
    np.testing.assert_allclose(got.iter_best_history, ref["iter_best_history"], rtol=1e-5)
    np.testing.assert_allclose(got.tau, ref["tau"], rtol=1e-4, atol=1e-30)


def test_attractiveness_matches_the_independent_float64_terms(thesis_problem):
    for cfg in (ColonyConfig(), ColonyConfig(membership="sigmoid", polar="pod", goal_metric="wavefront"),
                ColonyConfig(membership="polar_mean", polar="band"),
                ColonyConfig(goal_metric="graph", goal_form="excess"), ColonyConfig(goal_metric="wavefront", goal_form="excess")):
        p = Params(beta1=2.0, beta2=1.5, beta3=3.0, eta_floor=0.05)
        got = np.asarray(attract.eta_power(thesis_problem.graph, p, cfg), np.float64)
        ref = eta_numpy(jax.device_get(thesis_problem.graph), {k: float(v) for k, v in p.to_dict().items()}, cfg)
        ref = ref / np.maximum(ref.max(axis=1, keepdims=True), 1e-300)
        np.testing.assert_allclose(got, ref, rtol=2e-4, atol=1e-6)


def test_numpy_reference_agrees_in_distribution(thesis_problem):
    """At q0 < 1 the random numbers differ; the distribution of results must not."""
    pre = presets.get_preset("thesis")
    cfg = pre.config.replace(n_iters=30)
    jax_len = sweep(thesis_problem, {"q0": [0.5]}, list(range(24)), cfg, pre.params).result.best_length[0]
    np_len = [solve_numpy(thesis_problem, pre.params.replace(q0=0.5), cfg, seed=s)["best_length"] for s in range(24)]
    assert abs(np.median(jax_len) - np.median(np_len)) / np.median(np_len) < 0.05


def test_vmap_at_high_rho_alpha_keeps_walking_and_agrees_with_numpy(small_problem):
    """rho = 0.99, alpha = 3 overflowed the old lazy scale inside a plain vmap(solve)."""
    cfg = ColonyConfig(n_ants=6, n_iters=24, max_steps=14)
    p = Params(rho=0.99, alpha=3.0, q0=1.0, beta3=2.0)
    batch = Params(rho=0.99, q0=1.0, beta3=2.0).replace(alpha=jnp.array([3.0, 3.0]))
    axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) else None, batch)
    got = jax.device_get(jax.vmap(lambda pp, k: acs.solve(small_problem.graph, pp, k, cfg), in_axes=(axes, 0))(
        batch, jax.vmap(jax.random.key)(jnp.arange(2))))
    ref = solve_numpy(small_problem, p, cfg, seed=0)
    assert np.all(got.moves[0] > 0) and int(got.moves[0].sum()) == ref["moves"]
    np.testing.assert_allclose(got.best_history[0], ref["best_history"], rtol=1e-5)
    assert np.all(np.isfinite(got.tau)) and not np.any(np.isnan(got.best_history))


def test_no_phantom_dead_ends_after_long_decay(small_problem):
    """rho 0.5, alpha 2, 300 iterations: untouched edges decay to ~1e-90 (f32 underflow); an ant
    must still choose among them by eta, as the float64 original does."""
    cfg = ColonyConfig(n_ants=4, n_iters=300, max_steps=14, goal_when_visible=False)
    p = Params(rho=0.5, xi=0.5, alpha=2.0, q0=1.0, beta3=2.0)
    got = acs.run_colony(small_problem, p, cfg, seed=0)
    ref = solve_numpy(small_problem, p, cfg, seed=0)
    assert int(got.moves.sum()) == ref["moves"]
    np.testing.assert_allclose(got.best_history, ref["best_history"], rtol=1e-5)


def test_lazy_equals_eager_evaporation_at_q0_below_1(small_problem):
    cfg = ColonyConfig(n_ants=6, n_iters=30, max_steps=14)
    p = Params(rho=0.2, alpha=2.0, q0=0.5, beta3=1.0)
    for seed in range(3):
        lazy = acs.run_colony(small_problem, p, cfg, seed)
        eager = acs.run_colony(small_problem, p, cfg.replace(evaporation="eager"), seed)
        np.testing.assert_array_equal(lazy.best_nodes, eager.best_nodes)
        np.testing.assert_array_equal(lazy.moves, eager.moves)
        np.testing.assert_allclose(lazy.tau, eager.tau, rtol=1e-4, atol=1e-30)


# ----------------------------------------------------------------------------------------------
# The updates
# ----------------------------------------------------------------------------------------------
def test_mmas_trails_stay_within_their_limits(small_problem):
    g, p = small_problem.graph, Params(beta3=2.0, q0=0.0, rho=0.2, mmas_p_best=0.05)
    cfg = SMALL.replace(variant="mmas", n_iters=15)
    state, _ = jax.jit(functools.partial(acs.run, config=cfg, n_iters=15))(
        g, p, acs.init(g, p, cfg, jax.random.key(0)))
    assert np.isfinite(float(state.best.length))
    valid = np.asarray(g.nbr) >= 0
    moves = valid.sum(1)
    avg = moves.sum() / (moves > 0).sum()
    lo, hi = updates.mmas_limits(p, state.best.length, jnp.sum(state.best.slots >= 0).astype(jnp.float32), avg)
    log_tau = np.asarray(state.pheromone.log_tau + state.pheromone.log_scale)[valid]
    assert np.all(log_tau >= float(lo) - 1e-5) and np.all(log_tau <= float(hi) + 1e-5)
    # the paper's formula, in float64
    n = int(np.sum(np.asarray(state.best.slots) >= 0))
    tau_max = 1.0 / (0.2 * float(state.best.length))
    p_dec = 0.05 ** (1.0 / n)
    assert math.exp(float(lo)) == pytest.approx(tau_max * (1 - p_dec) / ((avg - 1) * p_dec), rel=1e-4)


def test_acs1997_changes_only_the_best_so_far_edges(small_problem):
    g = small_problem.graph
    p = Params(rho=0.3, deposit_q=2.0)
    rng = np.random.default_rng(0)
    log_eta = attract.log_eta(g, p, ColonyConfig())
    valid = np.asarray(g.nbr) >= 0
    log_tau = jnp.asarray(np.where(valid, rng.normal(-3, 1, valid.shape), -np.inf), jnp.float32)
    ph = updates.Pheromone(log_tau, p.alpha * log_tau + log_eta, jnp.float32(0.0))
    best = optimum.optimal_path(small_problem)
    nodes = np.full(SMALL.max_steps + 1, -1, np.int32)
    nodes[: len(best.nodes)] = best.nodes
    slots = np.asarray(paths.slots_of(g, jnp.asarray(nodes)))
    gb = updates.BestPath(jnp.asarray(nodes), jnp.asarray(slots), jnp.float32(best.length))
    new = updates.acs1997_update(ph, gb, gb, p, log_eta, g, ColonyConfig(variant="acs1997"))
    old_tau, new_tau = np.exp(np.asarray(log_tau, np.float64)), np.exp(np.asarray(new.log_tau, np.float64))
    on = np.zeros_like(valid)
    on[nodes[:-1][slots >= 0], slots[slots >= 0]] = True
    np.testing.assert_array_equal(new_tau[~on], old_tau[~on])
    np.testing.assert_allclose(new_tau[on], 0.7 * old_tau[on] + 0.3 * 2.0 / best.length, rtol=1e-5)
    with pytest.raises(ValueError, match=r"variant must be one of \('thesis', 'acs1997', 'mmas'\)"):
        updates.global_update("ACS")


# ----------------------------------------------------------------------------------------------
# The roulette and the weights
# ----------------------------------------------------------------------------------------------
def test_roulette_samples_in_proportion_to_the_weights():
    rng = np.random.default_rng(0)
    w = (rng.random(48) * (rng.random(48) < 0.5)).astype(np.float32)
    w[5] = 1e-3
    n = 200_000
    u = jax.random.uniform(jax.random.key(1), (n,))
    idx = np.asarray(jax.jit(jax.vmap(lambda uu: walk.roulette(jnp.asarray(w), uu, 16)))(u))
    assert np.all(w[idx] > 0)
    # the exact inverse CDF, in float64, of the same numbers
    cum = np.cumsum(w.astype(np.float64))
    exact = np.searchsorted(cum, np.asarray(u, np.float64) * cum[-1], side="right")
    assert np.mean(idx == exact) > 0.9999
    counts = np.bincount(idx, minlength=48)[w > 0]
    _, pvalue = stats.chisquare(counts, n * w[w > 0] / w.sum())
    assert pvalue > 1e-4


def test_choose_excludes_zero_eta_and_visited_moves():
    cfg = ColonyConfig()
    lw = jnp.array([0.0, -jnp.inf, -1.0, -2.0], jnp.float32)
    allowed = jnp.array([False, True, True, True])
    picks = jax.vmap(lambda k: walk.choose(k, lw, allowed, jnp.int32(-1), 0.0, cfg)[0])(
        jax.random.split(jax.random.key(0), 2000))
    assert set(np.asarray(picks).tolist()) == {2, 3}
    slot, alive = walk.choose(jax.random.key(0), lw, jnp.array([False, True, False, False]), jnp.int32(-1), 0.0, cfg)
    assert not bool(alive)
    slot, alive = walk.choose(jax.random.key(0), lw, allowed, jnp.int32(-1), 1.0, cfg)   # exploit
    assert bool(alive) and int(slot) == 2
    slot, alive = walk.choose(jax.random.key(0), lw, allowed, jnp.int32(1), 1.0, cfg)    # the goal, even eta 0
    assert bool(alive) and int(slot) == 1


def test_huge_exponents_give_finite_log_weights(small_problem):
    log_eta = np.asarray(attract.log_eta(small_problem.graph, Params(beta3=60.0, beta2=40.0), ColonyConfig()))
    valid = np.asarray(small_problem.graph.nbr) >= 0
    assert np.all(np.isfinite(log_eta[valid])) and np.all(log_eta[~valid] == -np.inf)
    assert np.allclose(log_eta.max(1)[valid.any(1)], 0.0)


@functools.lru_cache(maxsize=None)
def _init_and_run(cfg, n_iters):
    """One jitted init + run per config: the parameter cases below are traced values (3 compiles, not 21)."""
    return jax.jit(lambda g, p, k: acs.run(g, p, acs.init(g, p, cfg, k), cfg, n_iters))


@pytest.mark.parametrize("changes", [dict(rho=1.0), dict(rho=0.0), dict(alpha=0.0, q0=0.0), dict(xi=1.0, q0=1.0),
                                     dict(xi=0.0, c1=0.0), dict(tau0=1e-30), dict(eta_floor=0.0, d_sc=50.0)])
def test_extreme_parameters_never_nan_and_ants_keep_moving(small_problem, changes):
    g = small_problem.graph
    valid = np.asarray(g.nbr) >= 0
    p = Params(**changes)
    for variant in ("thesis", "acs1997", "mmas"):
        cfg = SMALL.replace(variant=variant, n_iters=10)
        state, metrics = _init_and_run(cfg, 10)(g, p, jax.random.key(1))
        for name in ("log_tau", "log_w"):
            table = np.asarray(getattr(state.pheromone, name))[valid]
            assert not np.any(np.isnan(table)) and not np.any(table == np.inf), (variant, name)
        assert not np.any(np.isnan(np.asarray(metrics.best_length)))
        if "eta_floor" not in changes:  # every move keeps some weight: the ants must walk
            assert np.all(np.asarray(metrics.moves) > 0), variant
        res = jax.device_get(acs.result(g, state, metrics))
        if res.success:
            assert_valid_path(small_problem, res.best_nodes, res.best_length)


# ----------------------------------------------------------------------------------------------
# Settings that cannot be wrong
# ----------------------------------------------------------------------------------------------
def test_bad_settings_raise_where_they_are_written():
    for changes, match in ((dict(rho=1.5), r"rho = 1.5 .*\[0, 1\]"), (dict(q0=-0.1), "q0"),
                           (dict(alpha=-1.0), "alpha"), (dict(beta1=float("nan")), "beta1 = nan"),
                           (dict(tau0=0.0), "tau0"), (dict(xi=2.0), "xi")):
        with pytest.raises(ValueError, match=match):
            Params(**changes)
    with pytest.raises(ValueError, match="rho = 2.0"):
        Params().replace(rho=np.array([0.5, 2.0]))
    with pytest.raises(ValueError, match="unknown parameter"):
        Params().replace(alpah=1.0)
    for changes, match in ((dict(rho=True), "rho must be a number"), (dict(rho="0.5"), "rho must be a number"),
                           (dict(tau0=1e-40), "tau0 = 1e-40 is outside what float32 holds"),
                           (dict(deposit_q=1e39), "deposit_q"), (dict(mmas_p_best=1.0), r"\(0, 1\)"),
                           (dict(band_frac1=jnp.float32(0.9), band_frac2=jnp.float32(0.1)), "band_frac1")):
        with pytest.raises(ValueError, match=match):
            Params(**changes)
    p = Params(alpha=2, rho=np.float64(0.1), q0=[0.1, 0.5])  # one type per kind of value
    assert type(p.alpha) is float and type(p.rho) is float and p.q0.dtype == np.float32
    c = ColonyConfig(n_ants=np.int64(4), early_exit=np.bool_(False))
    assert type(c.n_ants) is int and type(c.early_exit) is bool and json.dumps(c.to_dict())
    for changes, match in ((dict(n_ants=0), "n_ants"), (dict(variant="MMAS"), r"variant must be one of \('thesis'"),
                           (dict(max_steps=-1), "max_steps"), (dict(membership="gauss"), "membership"),
                           (dict(polar="vfh"), "polar"), (dict(goal_metric="manhattan"), "goal_metric"),
                           (dict(local_search="2opt"), "local_search"), (dict(goal_when_visible=1), "goal_when_visible"),
                           (dict(n_iters=2.0), "n_iters")):
        with pytest.raises(ValueError, match=match):
            ColonyConfig(**changes)


def test_cap_beyond_the_nodes_is_refused_before_compiling(small_problem):
    with pytest.raises(ValueError, match="max_steps = 100000 exceeds"):
        acs.run_colony(small_problem, Params(), SMALL.replace(max_steps=100_000))


def test_seed_range():
    with pytest.raises(ValueError, match=r"seed must be an integer in \[0, 2\*\*32\)"):
        acs.check_seed(2 ** 32)
    with pytest.raises(ValueError, match="seed"):
        acs.check_seed(-1)


def golden_run(thesis_problem):
    pre = presets.get_preset("thesis")
    return acs.run_colony(thesis_problem, pre.params, pre.config.replace(n_iters=40), seed=0)


def test_golden_seeded_run(thesis_problem):
    res = golden_run(thesis_problem)
    record = {"jax": jax.__version__, "best_length": float(res.best_length),
              "best_nodes": [int(v) for v in res.best_nodes], "best_history": [float(v) for v in res.best_history]}
    if os.environ.get("FUZZY_ACS_REGEN_GOLDEN"):
        with open(GOLDEN, "w") as fh:
            json.dump(record, fh, indent=1)
    with open(GOLDEN) as fh:
        gold = json.load(fh)
    assert_valid_path(thesis_problem, res.best_nodes, res.best_length)
    if gold["jax"] == jax.__version__:
        assert record == gold
    else:  # another XLA may round differently; the run must still be a good, valid one
        assert res.best_length <= 1.25 * gold["best_length"]
