import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.exact import optimum
from fuzzy_acs_jax.graph import build, distances, geometry


def scipy_optimum(prob):
    g = prob.graph
    nbr, ln = np.asarray(g.nbr), np.asarray(g.step_len, dtype=np.float64)
    rows, cols = np.nonzero(nbr >= 0)
    n = nbr.shape[0]
    mat = csr_matrix((ln[rows, cols], (rows, nbr[rows, cols])), shape=(n, n))
    return dijkstra(mat, indices=int(g.start))[int(g.goal)]


def test_optimum_equals_dijkstra(thesis_problem, small_problem):
    for prob in (thesis_problem, small_problem):
        opt = optimum.optimal_path(prob)
        assert opt.success
        assert opt.length == pytest.approx(scipy_optimum(prob), rel=1e-6)
        # the path is made of feasible moves and sums to the length
        w = opt.waypoints.astype(int)
        assert tuple(w[0]) == prob.start_xy and tuple(w[-1]) == prob.goal_xy
        assert sum(np.hypot(*(w[1:] - w[:-1]).T)) == pytest.approx(opt.length, rel=1e-6)
        for p, q in zip(w[:-1], w[1:]):
            assert geometry.segment_feasible(prob.inflated, p, q)


def test_builtin_optimum_beats_the_thesis(thesis_problem):
    opt = optimum.optimal_path(thesis_problem)
    assert opt.length <= 363.27
    assert distances.fewest_moves(thesis_problem) <= opt.n_moves


def test_unreachable_goal_is_a_result():
    occ = np.zeros((20, 20), bool)
    occ[:, 10] = True
    prob = build.build_problem(maps.from_array(occ), (2, 2), (17, 17), spacing=1, radius=4, robot_radius=0)
    opt = optimum.optimal_path(prob)
    assert not opt.success and opt.length == float("inf") and len(opt.nodes) == 0
    assert distances.fewest_moves(prob) is None


def test_graph_cost_to_go_is_dijkstra_to_the_goal_and_a_greedy_ant_is_optimal(small_problem):
    """goal_metric="graph": MoveGraph.goal_cost is the exact move-graph distance to the goal
    (scipy's Dijkstra on the reversed graph), and with it an ant that always takes the best
    1 / (l + h) walks an optimal path."""

    from fuzzy_acs_jax import colony
    from fuzzy_acs_jax.colony import ColonyConfig, Params

    g = small_problem.graph
    nbr, ln = np.asarray(g.nbr), np.asarray(g.step_len, dtype=np.float64)
    rows, cols = np.nonzero(nbr >= 0)
    n = nbr.shape[0]
    mat = csr_matrix((ln[rows, cols], (nbr[rows, cols], rows)), shape=(n, n))  # reversed
    want = dijkstra(mat, indices=int(g.goal))
    got = np.asarray(g.goal_cost, np.float64)
    reach = np.isfinite(want)
    np.testing.assert_allclose(got[reach], want[reach], rtol=1e-5)
    assert np.all(got[~reach] > got[reach].max())  # unreachable: larger than every finite value
    opt = optimum.optimal_path(small_problem)
    cfg = ColonyConfig(n_ants=1, n_iters=1, max_steps=opt.n_moves + 2, goal_metric="graph", local_search="none")
    greedy = Params(alpha=0.0, beta1=0.0, beta2=0.0, beta3=4.0, q0=1.0)
    res = colony.run_colony(small_problem, greedy, cfg, seed=0)
    assert res.success and float(res.best_length) == pytest.approx(opt.length, rel=1e-6)
