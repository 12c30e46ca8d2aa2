"""ColonyConfig.dead_end (issue 8): "stop" is the thesis (tests/test_colony.py, golden run
included, proves it unchanged); "backtrack" makes a stuck ant step back (a depth-first search
with dead-end marking) and must reach the goal whenever the cap and the step budget allow."""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_colony import assert_same, assert_valid_path

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.baselines import solve_numpy
from fuzzy_acs_jax.colony import BACKTRACK_BUDGET, ColonyConfig, Params, acs, presets, walk
from fuzzy_acs_jax.exact import optimum
from fuzzy_acs_jax.graph import buckets, build, paths

P = Params(beta3=4.0, q0=0.5)


def pocket_map():
    """One-node-wide corridors (free 3 px bands around even rows / columns, spacing 2): from the
    start (4, 14) a corridor runs straight at the goal and ends at x = 40 (the pocket); the way
    round branches down at x = 10, runs along y = 30 and comes up at x = 54 to the goal (54, 14)."""
    occ = np.ones((40, 60), bool)
    occ[13:16, 3:42] = False   # y = 14, x 4..40: the dead end
    occ[13:32, 9:12] = False   # x = 10 down
    occ[29:32, 9:56] = False   # y = 30
    occ[13:32, 53:56] = False  # x = 54 up to the goal
    return occ


@pytest.fixture(scope="module")
def pocket():
    prob = build.build_problem(maps.from_array(pocket_map()), (4, 14), (54, 14), spacing=2, radius=3, robot_radius=0)
    xy = np.asarray(prob.graph.xy).astype(int)
    # x = 12 is not in the pocket: (12, 14) -> (10, 16) is a feasible diagonal round the corner
    pocket_nodes = set(np.where((xy[:, 1] == 14) & (xy[:, 0] >= 14) & (xy[:, 0] <= 40))[0].tolist())
    assert len(pocket_nodes) == 14
    return prob, pocket_nodes


def config(prob, dead_end, **changes):
    base = dict(n_ants=8, n_iters=4, max_steps=presets.default_max_steps(prob), variant="acs1997", dead_end=dead_end)
    return ColonyConfig(**{**base, **changes})


def path_of(nodes):
    return [int(v) for v in np.asarray(nodes) if v >= 0]


@functools.lru_cache(maxsize=None)
def _walker(cfg):
    return jax.jit(lambda g, p, s: walk._walk(g, p, s.pheromone, s.log_eta, jax.random.fold_in(s.key, 0), cfg))


def one_walk(prob, cfg, seed=0, params=P):
    state = acs.init(prob.graph, params, cfg, jax.random.key(seed))
    return jax.device_get(_walker(cfg)(prob.graph, params, state))


# ----------------------------------------------------------------------------------------------
def test_settings():
    cfg = ColonyConfig(max_steps=12)
    assert cfg.dead_end == "stop" and cfg.walk_budget == 12
    assert cfg.replace(walk_steps=500).walk_budget == 12  # not used by "stop"
    assert cfg.replace(dead_end="backtrack").walk_budget == BACKTRACK_BUDGET * 12
    assert cfg.replace(dead_end="backtrack", walk_steps=30).walk_budget == 30
    with pytest.raises(ValueError, match=r"dead_end must be one of \('stop', 'backtrack'\)"):
        ColonyConfig(dead_end="retreat")
    with pytest.raises(ValueError, match="walk_steps"):
        ColonyConfig(walk_steps=-1)


def test_pocket_stop_ants_fail_backtrack_ants_arrive(pocket):
    prob, pocket_nodes = pocket
    opt = optimum.optimal_path(prob)
    assert opt.success and not pocket_nodes & set(opt.nodes.tolist())
    # the stop walk through the NumPy reference (test_colony checks it against the colony): one compile less
    stop = solve_numpy(prob, P, config(prob, "stop"), seed=0)
    assert np.mean(stop["arrived"]) < 0.6, stop["arrived"]  # most stop ants walk into the pocket and die there
    back = acs.run_colony(prob, P, config(prob, "backtrack"), seed=0)
    np.testing.assert_array_equal(back.arrived, 1.0)  # every backtracking ant arrives
    assert back.success
    assert_valid_path(prob, back.best_nodes, back.best_length)
    assert back.best_length >= opt.length
    assert not pocket_nodes & set(path_of(back.best_nodes))


def test_walk_pops_dead_ends_and_never_reenters_them(pocket):
    """One walk: ants went into the pocket, came back, and no final path holds a popped node;
    every forward move entered a fresh node; the stored path is the popped one, -1 padded, and its
    length is the path-order sum (what local search and the global update read)."""
    prob, pocket_nodes = pocket
    g = prob.graph
    cfg = config(prob, "backtrack", n_ants=16)
    w = one_walk(prob, cfg)
    assert np.all(w.ok) and np.all(w.done) and int(w.t) < cfg.walk_budget  # early exit: all arrived
    np.testing.assert_array_equal(w.visited.sum(axis=1), 1 + w.n_fwd)  # no node entered twice
    went_in = 0
    for a in range(cfg.n_ants):
        nodes = path_of(w.nodes[a])
        assert len(nodes) == w.depth[a] + 1 and np.all(w.nodes[a, w.depth[a] + 1:] == -1)
        assert np.all(w.slots[a, w.depth[a]:] == -1)
        assert len(set(nodes)) == len(nodes) and not pocket_nodes & set(nodes)
        popped = set(np.where(w.visited[a])[0].tolist()) - set(nodes)
        went_in += bool(popped & pocket_nodes)
        assert_valid_path(prob, w.nodes[a], w.length[a])
    slots, length = jax.device_get(_slots_and_length(g, jnp.asarray(w.nodes)))
    np.testing.assert_array_equal(slots, w.slots)
    np.testing.assert_array_equal(length, w.length)  # bit for bit
    assert went_in >= cfg.n_ants // 2  # the pocket did catch ants


@jax.jit
def _slots_and_length(g, nodes):
    slots = jax.vmap(lambda p: paths.slots_of(g, p))(nodes)
    return slots, jax.vmap(lambda p, s: paths.path_length(g.step_len, p, s))(nodes, slots)


def test_numpy_reference_backtracks_the_same_way_at_q0_1(pocket):
    prob, _ = pocket
    p = P.replace(q0=1.0)
    cfg = config(prob, "backtrack", variant="thesis", n_iters=5)
    got = acs.run_colony(prob, p, cfg, seed=0)
    ref = solve_numpy(prob, p, cfg, seed=0)
    assert got.success and ref["success"]
    assert path_of(got.best_nodes) == ref["best_nodes"]
    assert int(got.moves.sum()) == ref["moves"]
    np.testing.assert_allclose(got.best_history, ref["best_history"], rtol=1e-5)
    np.testing.assert_allclose(got.tau, ref["tau"], rtol=1e-4, atol=1e-30)
    stop = solve_numpy(prob, p, cfg.replace(dead_end="stop"), seed=0)
    assert not stop["success"]  # the greedy ant walks into the pocket


def test_batched_equals_single_runs(pocket):
    prob, _ = pocket
    cfg = config(prob, "backtrack")  # the single-run program of the pocket test (compiled once per session)
    batch = jax.device_get(acs.make_solver(cfg, batched=True)(prob.graph, P, jax.vmap(jax.random.key)(jnp.arange(3))))
    for k in range(3):
        assert_same(jax.tree.map(lambda x, k=k: x[k], batch), jax.device_get(acs.solve(prob.graph, P, jax.random.key(k), cfg)))


RANDOM_SEEDS = (2, 3, 7, 10)  # maps whose goal is reachable in >= 4 moves (6 of the first 12 seeds reach it)


def _random_problem(seed):
    """24 x 24 px, 30 % obstacles, spacing 2: exactly 40 of the 144 lattice points blocked and the
    start and goal on lattice points, so every seed has 104 nodes (one compile serves them all)."""
    rng = np.random.default_rng(seed)
    occ = rng.random((24, 24)) < 0.3
    lattice = np.zeros((12, 12), bool)
    lattice.flat[rng.choice(144, 40, replace=False)] = True
    occ[::2, ::2] = lattice
    free = np.argwhere(~lattice) * 2
    a, b = free[rng.choice(len(free), 2, replace=False)]
    return build.build_problem(maps.from_array(occ), (a[1], a[0]), (b[1], b[0]), spacing=2, radius=3, robot_radius=0)


def test_random_maps_every_backtracking_ant_arrives():
    """Cap >= n - 1 and budget >= 2 (n - 1): the depth-first search is complete, so every ant of
    every iteration arrives; stop ants (the NumPy reference) often do not."""
    probs = [_random_problem(s) for s in RANDOM_SEEDS]
    shape = tuple(max(v) for v in zip(*[buckets.graph_shape(p.graph) for p in probs]))  # pads K only
    n = shape[0]
    p = Params(beta3=1.0, q0=0.3)
    cfg = ColonyConfig(n_ants=8, n_iters=3, max_steps=n - 1, walk_steps=2 * (n - 1), dead_end="backtrack",
                       variant="acs1997")
    stop_arrived = []
    for i, prob in enumerate(probs):
        graph = buckets.pad_graph(prob.graph, shape)
        opt = optimum.optimal_path(graph)
        assert opt.success and opt.n_moves >= 4
        res = jax.device_get(acs.solve(graph, p, jax.random.key(i), cfg))
        np.testing.assert_array_equal(res.arrived, 1.0)
        assert_valid_path(prob, res.best_nodes, res.best_length)
        assert res.best_length >= opt.length
        stop_arrived.append(np.mean(solve_numpy(prob, p, cfg.replace(dead_end="stop"), seed=i)["arrived"]))
    assert np.mean(stop_arrived) < 0.9, stop_arrived


def test_unreachable_goal_search_is_exhausted_early():
    occ = np.zeros((20, 20), bool)
    occ[:, 10] = True
    prob = build.build_problem(maps.from_array(occ), (2, 2), (17, 17), spacing=2, radius=3, robot_radius=0)
    cfg = ColonyConfig(n_ants=4, n_iters=2, max_steps=prob.n_nodes - 1, dead_end="backtrack")
    w = one_walk(prob, cfg, params=Params())
    reach = int(w.visited[0].sum())
    assert not np.any(w.ok) and np.all(w.depth == 0) and np.all(w.visited.sum(axis=1) == reach)
    assert int(w.t) <= 2 * reach < cfg.walk_budget  # each node in and out once, then stuck at the start
    np.testing.assert_array_equal(w.nodes[:, 1:], -1)  # nothing left of the paths: step() costs them +inf
