"""The clearance cost (issue 9): each move pays for passing near obstacles, by the thesis's
fuzzy membership of the move's own clearance; the exact optimum covers it."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from fuzzy_acs_jax import colony
from fuzzy_acs_jax.colony import ColonyConfig, Params, attract, local_search, presets
from fuzzy_acs_jax.exact import optimum
from fuzzy_acs_jax.graph import paths, segment_cells
from fuzzy_acs_jax.pipeline import planning


def test_segment_clearance_is_the_smallest_over_the_touched_pixels(small_problem):
    g = jax.device_get(small_problem.graph)
    dist, rr = small_problem.distance, small_problem.robot_radius
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(g.nbr >= 0)
    for k in rng.choice(len(rows), 200, replace=False):
        i, s = rows[k], cols[k]
        a, b = g.xy[i].astype(int), g.xy[g.nbr[i, s]].astype(int)
        cells = segment_cells(*(b - a)) + a
        want = dist[cells[:, 1], cells[:, 0]].min() - rr
        assert g.seg_clear[i, s] == pytest.approx(want, abs=1e-4)
        assert g.seg_clear[i, s] <= g.clearance[i, s] + 1e-4  # the target pixel is one of them


def _clear_setup(prob, w_clear):
    config = ColonyConfig(n_ants=8, n_iters=6, max_steps=30, variant="acs1997", goal_metric="graph",
                          goal_form="excess", local_search="drop_move", dead_end="backtrack", cost="clearance")
    params = Params(alpha=1.0, beta1=0.0, beta2=0.0, beta3=8.0, q0=0.5, rho=0.1, xi=0.1, tau0=1e-3,
                    w_clear=w_clear, d_sc=0.0, d_sa=6.0)
    return config, params


def test_clearance_colony_cost_is_its_path_cost_and_never_below_the_exact_optimum(small_problem):
    config, params = _clear_setup(small_problem, 3.0)
    g = small_problem.graph
    cost = np.asarray(attract.edge_cost(g, params, config), np.float64)
    nbr = np.asarray(g.nbr)
    rows, cols = np.nonzero(nbr >= 0)
    mat = csr_matrix((cost[rows, cols], (rows, nbr[rows, cols])), shape=(g.n_nodes,) * 2)
    exact = optimum.optimal_path(small_problem, cost=cost)
    assert exact.length == pytest.approx(dijkstra(mat, indices=int(g.start))[int(g.goal)], rel=1e-5)
    assert exact.length >= optimum.optimal_path(small_problem).length  # the factor is >= 1
    res = jax.device_get(colony.make_solver(config, batched=True)(g, params, jax.vmap(jax.random.key)(jnp.arange(4))))
    assert np.all(res.success)
    for b in range(4):
        nodes = [int(v) for v in res.best_nodes[b] if v >= 0]
        host = sum(cost[a, list(nbr[a]).index(c)] for a, c in zip(nodes[:-1], nodes[1:]))
        assert float(res.best_length[b]) == pytest.approx(host, rel=1e-5)
        assert host >= exact.length * (1 - 1e-5)


def test_clearance_cost_with_zero_weight_is_the_length_colony_bit_for_bit(small_problem):
    config, params = _clear_setup(small_problem, 0.0)
    a = colony.run_colony(small_problem, params, config, seed=2)
    b = colony.run_colony(small_problem, params, config.replace(cost="length"), seed=2)
    np.testing.assert_array_equal(a.best_nodes, b.best_nodes)
    np.testing.assert_array_equal(a.best_history, b.best_history)


def test_costly_drop_pass_never_raises_the_cost(small_problem):
    """Under the clearance cost a shortcut may graze an obstacle and cost more than the two moves it
    replaces; the drop pass then keeps the waypoint (the length-only pass would drop it)."""
    import dataclasses

    config, params = _clear_setup(small_problem, 20.0)
    g = small_problem.graph
    cg = dataclasses.replace(g, step_len=attract.edge_cost(g, params, config))
    walk = colony.make_solver(config.replace(local_search="none", n_iters=3), batched=True)
    res = walk(g, params.replace(q0=0.0, beta3=1.0), jax.vmap(jax.random.key)(jnp.arange(6)))
    cost = jax.jit(lambda p: paths.path_length(cg.step_len, p, paths.slots_of(cg, p)))
    drop = jax.jit(lambda p: local_search.drop_pass(cg, p, True))
    for nodes in np.asarray(res.best_nodes):
        assert float(cost(drop(nodes))) <= float(cost(nodes)) * (1 + 1e-6)


def test_safe_preset_plans_under_the_clearance_cost_and_reports_both_optima(small_problem):
    res = planning.plan(small_problem.map, small_problem.start_xy, small_problem.goal_xy, spacing=3, radius=10,
                       robot_radius=1, preset="safe", n_iters=10, optimal=True)
    assert res.success and res.config.cost == "clearance" and res.params.w_clear > 0
    assert res.cost >= res.optimal_cost * (1 - 1e-6) and res.length >= res.optimal_length * (1 - 1e-6)
    assert res.optimal_cost >= res.optimal_length
    d = res.to_json()
    assert d["cost_kind"] == "clearance" and d["optimal_length"] < d["optimal_cost"] + 1e-6
    with pytest.raises(ValueError, match="w_clear acts only under the clearance cost"):
        planning.plan(small_problem.map, small_problem.start_xy, small_problem.goal_xy, spacing=3, radius=10,
                     w_clear=1.0)
    assert presets.get_preset("default", small_problem, cost="clearance").config.cost == "clearance"
