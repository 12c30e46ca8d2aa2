"""The Numba colony (the benchmark's compiled-CPU baseline) against the move graph, the exact
optimum and the JAX colony."""
import sys

import pytest

pytest.importorskip("numba")

import jax
import jax.numpy as jnp
import numpy as np
from scipy import stats

from fuzzy_acs_jax import colony
from fuzzy_acs_jax.baselines import numba_colony as rn
from fuzzy_acs_jax.colony import presets
from fuzzy_acs_jax.exact import optimum

SEEDS = np.arange(32)


def thesis_workload(n_iters=30):
    pre = presets.get_preset("thesis")
    return pre.params, pre.config.replace(n_iters=n_iters)


def default_workload(prob, n_iters=20):
    pre = presets.get_preset("default", prob)
    return pre.params, pre.config.replace(n_iters=n_iters)


def check_path(prob, nodes, length, config):
    """A successful path: start first, goal last, no repeated node, every step a move of the
    graph, at most max_steps moves, and its length the sum of the moves' lengths."""
    g = jax.device_get(prob.graph)
    nodes = [int(v) for v in nodes if v >= 0]
    assert nodes[0] == int(g.start) and nodes[-1] == int(g.goal)
    assert len(set(nodes)) == len(nodes)
    assert 1 <= len(nodes) - 1 <= config.max_steps
    total = 0.0
    for a, b in zip(nodes[:-1], nodes[1:]):
        slots = np.flatnonzero(np.asarray(g.nbr[a]) == b)
        assert slots.size == 1, f"{a} -> {b} is not a move of the graph"
        total += float(g.step_len[a, slots[0]])
    assert length == pytest.approx(total, rel=1e-12)
    return nodes


def f32_length(prob, nodes):
    """The path's length summed in float32 in path order, as the optimum accumulates it."""
    g = jax.device_get(prob.graph)
    acc = np.float32(0.0)
    for a, b in zip(nodes[:-1], nodes[1:]):
        acc = np.float32(acc + g.step_len[a, np.flatnonzero(np.asarray(g.nbr[a]) == b)[0]])
    return float(acc)


@pytest.fixture(scope="module")
def thesis_batch(thesis_problem):
    params, config = thesis_workload()
    return rn.solve_numba_batch(thesis_problem, params, config, SEEDS, parallel=True)


@pytest.fixture(scope="module")
def default_batch(small_problem):
    params, config = default_workload(small_problem)
    return rn.solve_numba_batch(small_problem, params, config, SEEDS[:16], parallel=True)


def test_paths_are_valid(thesis_problem, small_problem, thesis_batch, default_batch):
    for prob, batch, config in ((thesis_problem, thesis_batch, thesis_workload()[1]),
                                (small_problem, default_batch, default_workload(small_problem)[1])):
        assert batch["success"].mean() > 0.9
        assert np.all(batch["moves"] > 0)
        for ok, nodes, length in zip(batch["success"], batch["nodes"], batch["length"]):
            if ok:
                check_path(prob, nodes, length, config)
            else:
                assert length == np.inf


def test_prange_equals_the_serial_loop_seed_by_seed(thesis_problem, small_problem, thesis_batch, default_batch):
    for prob, batch, (params, config) in ((thesis_problem, thesis_batch, thesis_workload()),
                                          (small_problem, default_batch, default_workload(small_problem))):
        seeds = SEEDS[:len(batch["length"])]
        serial = rn.solve_numba_batch(prob, params, config, seeds, parallel=False)
        for key in ("length", "moves", "nodes"):
            np.testing.assert_array_equal(batch[key], serial[key])
        for s in seeds[:3]:  # and the one-colony entry point
            one = rn.solve_numba(prob, params, config, int(s))
            assert one["length"] == batch["length"][s] and one["moves"] == batch["moves"][s]
            assert one["nodes"] == [int(v) for v in batch["nodes"][s] if v >= 0]
    assert len(set(thesis_batch["moves"].tolist())) > 1  # different seeds do differ


def test_default_workload_never_beats_the_exact_optimum(thesis_problem, small_problem, default_batch):
    params, config = default_workload(thesis_problem, n_iters=10)
    big = rn.solve_numba_batch(thesis_problem, params, config, SEEDS[:8])
    for prob, batch in ((small_problem, default_batch), (thesis_problem, big)):
        opt = optimum.optimal_path(prob)
        assert batch["success"].all()
        for nodes in batch["nodes"]:
            nodes = [int(v) for v in nodes if v >= 0]
            assert f32_length(prob, nodes) >= opt.length  # exact: the optimum's own accumulation
        # the local search and the goal term bring most colonies to the optimum
        assert np.mean(batch["length"] <= opt.length * (1 + 1e-6)) >= 0.5


@pytest.mark.parametrize("workload", ["thesis", "default"])
def test_deterministic_colony_is_the_jax_colony(thesis_problem, small_problem, workload):
    """At q0 = 1 no random number is used: the same rules in the same order give the same path
    and the same number of moves (a wrong update order changes which edge is the argmax)."""
    if workload == "thesis":
        prob = thesis_problem
        params, config = thesis_workload(n_iters=25)
        params = params.replace(q0=1.0, beta3=3.0)
    else:
        prob = small_problem
        params, config = default_workload(small_problem, n_iters=15)
        params = params.replace(q0=1.0)
    got = rn.solve_numba(prob, params, config, seed=0)
    ref = colony.run_colony(prob, params, config, seed=0)
    assert got["success"] and bool(ref.success)
    assert got["nodes"] == [int(v) for v in ref.best_nodes if v >= 0]
    assert got["length"] == pytest.approx(float(ref.best_length), rel=1e-5)
    assert got["moves"] == int(np.sum(ref.moves))


def test_length_distribution_is_the_jax_colonys(thesis_problem, thesis_batch):
    """At q0 < 1 the random streams differ; the distribution of the 32 best lengths must not.
    The check (two-sided Mann-Whitney p > 0.01 and medians within 2 %) is deterministic at these
    seeds; it does reject a colony whose exploitation rate differs (q0 0.9 -> 0.5)."""
    params, config = thesis_workload()
    keys = jax.vmap(jax.random.key)(jnp.arange(len(SEEDS)))
    jax_len = np.asarray(colony.make_solver(config, batched=True)(thesis_problem.graph, params, keys).best_length)
    nb_len = thesis_batch["length"]

    def same(a, b):
        # rounded: JAX keeps f32 lengths, Numba sums in f64, so one path reads two values 1e-5 apart
        a, b = np.round(np.asarray(a, np.float64), 3), np.round(np.asarray(b, np.float64), 3)
        p = stats.mannwhitneyu(a, b, alternative="two-sided").pvalue
        return p > 0.01 and abs(np.median(a) - np.median(b)) <= 0.02 * np.median(b)

    assert np.isfinite(jax_len).mean() == pytest.approx(np.isfinite(nb_len).mean(), abs=0.1)
    assert same(nb_len, jax_len)
    other = rn.solve_numba_batch(thesis_problem, params.replace(q0=0.5), config, SEEDS)["length"]
    assert not same(other, jax_len)


def test_unsupported_configs_raise(small_problem):
    params, config = default_workload(small_problem)
    for change, field in ((dict(variant="mmas"), "variant"), (dict(cost="turn"), "cost")):
        with pytest.raises(ValueError, match=f"ColonyConfig.{field}"):
            rn.solve_numba(small_problem, params, config.replace(**change))


def test_missing_numba_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba now raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'fuzzy-acs-jax\[bench\]'"):
        rn._numba()
