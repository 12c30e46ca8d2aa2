"""The goal term's ``excess`` form and the colony under the turn-aware cost (issue 8)."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax import colony
from fuzzy_acs_jax.colony import ColonyConfig, Params, attract, local_search
from fuzzy_acs_jax.exact import optimum, turn_aware
from fuzzy_acs_jax.graph import paths

GREEDY = Params(alpha=0.0, beta1=0.0, beta2=0.0, beta3=4.0, q0=1.0)


def test_excess_form_is_zero_exactly_on_shortest_path_moves(small_problem):
    """With the exact cost-to-go, min_j (l_ij + h(j)) = h(i): every reachable row's best move
    scores exp(0) = 1 and no move scores more (a consistent heuristic), so a greedy ant is optimal."""
    g = small_problem.graph
    lg = np.asarray(attract.log_eta_goal(g, "graph", "excess"), np.float64)
    h = np.asarray(g.goal_cost)
    reach = (h <= h[int(g.start)] * 10) & (np.arange(g.n_nodes) != int(g.goal)) & (np.asarray(g.nbr) >= 0).any(1)
    row_max = np.where(np.asarray(g.nbr) >= 0, lg, -np.inf).max(axis=1)
    np.testing.assert_allclose(row_max[reach], 0.0, atol=1e-4 * float(g.radius))
    assert np.all(lg[np.asarray(g.nbr) >= 0] <= 1e-4)
    opt = optimum.optimal_path(small_problem)
    cfg = ColonyConfig(n_ants=1, n_iters=1, max_steps=opt.n_moves + 2, goal_metric="graph", goal_form="excess",
                       local_search="none")
    res = colony.run_colony(small_problem, GREEDY, cfg, seed=0)
    assert res.success and float(res.best_length) == pytest.approx(opt.length, rel=1e-6)


def test_excess_form_contrast_does_not_fade_with_distance(small_problem):
    """The ratio form's contrast between a node's best and worst move shrinks as h grows; the
    excess form's depends only on the detour: same detour, same score, near or far."""
    g = small_problem.graph
    ex = np.asarray(attract.log_eta_goal(g, "graph", "excess"))
    h = np.asarray(g.goal_cost)
    nbr = np.asarray(g.nbr)
    through = np.asarray(g.step_len) + h[np.maximum(nbr, 0)]
    detour = through - h[:, None]
    ok = (nbr >= 0) & (h[:, None] < h.max())
    np.testing.assert_allclose(ex[ok], -detour[ok] / float(g.radius), rtol=1e-4, atol=1e-4)


def _turn_setup(prob, w_turn, **cfg):
    opt = optimum.optimal_path(prob)
    config = ColonyConfig(n_ants=8, n_iters=10, max_steps=2 * opt.n_moves + 4, variant="acs1997", goal_metric="graph",
                          goal_form="excess", local_search="drop_move", cost="turn", **cfg)
    params = Params(alpha=1.0, beta1=0.0, beta2=0.0, beta3=4.0, q0=0.5, rho=0.1, xi=0.1, tau0=1e-4, w_turn=w_turn,
                    w_moves=1.0)
    return config, params


def test_turn_cost_colony_reports_its_path_cost_and_never_beats_the_exact_optimum(small_problem):
    config, params = _turn_setup(small_problem, 8.0, dead_end="backtrack")  # the stop walk: the next test
    exact = turn_aware.turn_optimum(small_problem, 8.0, 1.0)
    keys = jax.vmap(jax.random.key)(jnp.arange(4))
    res = jax.device_get(colony.make_solver(config, batched=True)(small_problem.graph, params, keys))
    assert np.all(res.success)
    for b in range(4):
        xy = res.best_xy[b][: int(res.n_moves[b]) + 1]
        host = paths.path_cost(xy, 8.0, 1.0)
        assert float(res.best_length[b]) == pytest.approx(host.cost, rel=1e-5)
        assert host.cost >= exact.cost * (1 - 1e-5)
    assert np.all(np.diff(res.best_history, axis=1) <= 0)


def test_turn_cost_with_zero_weights_is_the_length_colony_bit_for_bit(small_problem):
    config, params = _turn_setup(small_problem, 0.0)
    params = params.replace(w_moves=0.0)
    a = colony.run_colony(small_problem, params, config, seed=3)
    b = colony.run_colony(small_problem, params, config.replace(cost="length"), seed=3)
    np.testing.assert_array_equal(a.best_nodes, b.best_nodes)
    np.testing.assert_array_equal(a.best_history, b.best_history)
    np.testing.assert_array_equal(a.tau, b.tau)


def test_turn_aware_move_pass_never_raises_the_turn_cost(small_problem):
    """The move pass under cost="turn" keeps or lowers the turn-aware cost of random ant paths
    (the length-only pass may raise it: it ignores the turns it creates)."""
    g = small_problem.graph
    config, params = _turn_setup(small_problem, 30.0, dead_end="backtrack")
    walk = colony.make_solver(config.replace(local_search="none", n_iters=3, n_ants=16), batched=True)
    res = walk(g, params.replace(q0=0.0, beta3=1.0), jax.vmap(jax.random.key)(jnp.arange(6)))
    cost = jax.jit(lambda p: paths.path_cost_jnp(g, p, 30.0, 1.0).cost)
    move = jax.jit(lambda p: local_search.move_pass(g, local_search.drop_pass(g, p), jnp.float32(30.0)))
    for nodes in np.asarray(res.best_nodes):
        before, after = float(cost(nodes)), float(cost(move(nodes)))
        assert after <= before * (1 + 1e-6)


# ----------------------------------------------------------------------------------------------
# plan(): the objective, the node set, and follow's check of refined plans
# ----------------------------------------------------------------------------------------------
def _door_map():
    """A 25 x 25 room split by a wall at x = 12 with a one-pixel door at y = 5: at spacing 4 no
    lattice move within radius 12 passes the door (a lattice segment crosses x = 12 at y = 4k or far off)."""
    from fuzzy_acs_jax import maps

    occ = np.zeros((25, 25), bool)
    occ[:, 12] = True
    occ[5, 12] = False
    return maps.from_array(occ, source="door")


def test_plan_reports_the_turn_aware_cost_and_its_gap(small_problem):
    from fuzzy_acs_jax.pipeline import planning

    m = small_problem.map
    kw = dict(spacing=3, radius=10, robot_radius=1, n_iters=15, optimal=True)
    res = planning.plan(m, small_problem.start_xy, small_problem.goal_xy, cost="turn", w_turn=8.0, w_moves=1.0, **kw)
    host = paths.path_cost(res.lattice_waypoints, 8.0, 1.0)
    assert res.success and res.config.cost == "turn"
    assert res.cost == pytest.approx(host.cost, rel=1e-5) and res.length == pytest.approx(host.length, rel=1e-6)
    assert res.optimal_cost == pytest.approx(res.turn_optimum.cost) and res.cost >= res.optimal_cost * (1 - 1e-6)
    assert res.optimal_length <= res.length * (1 + 1e-6)
    d = res.to_json()
    assert d["cost_kind"] == "turn" and d["optimal_cost"] == pytest.approx(res.optimal_cost)
    assert d["gap_percent"] == pytest.approx((res.cost / res.optimal_cost - 1) * 100)
    with pytest.raises(ValueError, match="w_turn acts only under the turn-aware cost"):
        planning.plan(m, small_problem.start_xy, small_problem.goal_xy, w_turn=8.0, **kw)
    with pytest.raises(ValueError, match="cost must be one of"):
        planning.plan(m, small_problem.start_xy, small_problem.goal_xy, cost="time", **kw)


def test_plan_through_a_one_pixel_door_needs_the_connected_node_set():
    from fuzzy_acs_jax.pipeline import planning

    kw = dict(spacing=4, radius=12, robot_radius=0, n_iters=10, optimal=True)
    plain = planning.plan(_door_map(), (4, 20), (20, 20), nodes="lattice", **kw)
    assert not plain.success and "nodes='connected'" in plain.reason
    joined = planning.plan(_door_map(), (4, 20), (20, 20), nodes="connected", **kw)
    assert joined.success and joined.problem.joined and joined.gap_percent >= -1e-6
    auto = planning.plan(_door_map(), (4, 20), (20, 20), **kw)  # the default on a map of one's own
    # two rooms and a door: few corners, so the corner node set, its corners at the door's jambs
    assert auto.problem.nodes == "corners" and auto.problem.chosen == {"nodes": "corners", "n_ants": 20}
    assert auto.success and auto.problem.joined and auto.gap_percent >= -1e-6
    assert auto.optimal_length <= joined.optimal_length * (1 + 1e-6)
    wp = np.asarray(joined.waypoints)
    (a, b), = [(p, q) for p, q in zip(wp[:-1], wp[1:]) if (p[0] - 12) * (q[0] - 12) <= 0]  # one wall crossing
    y = a[1] + (b[1] - a[1]) * (12 - a[0]) / (b[0] - a[0]) if b[0] != a[0] else a[1]
    assert 4.5 <= y <= 5.5  # through the door
    with pytest.raises(ValueError, match="nodes must be one of"):
        planning.plan(_door_map(), (4, 20), (20, 20), nodes="dense", **kw)


def test_follow_check_accepts_refined_points_and_rejects_a_cut_corner(small_problem):
    """following.check_segments checks off-lattice (1/64 px) points with the exact rule instead of
    rounding them to pixels (which rejected valid refined plans and could pass invalid ones)."""
    from fuzzy_acs_jax.exact import refine
    from fuzzy_acs_jax.pipeline import following

    opt = optimum.optimal_path(small_problem)
    ref = refine.refine_path(small_problem, opt.waypoints, continuous=False)
    assert ref.method == "shortcut" and ref.length <= opt.length
    following.check_segments(ref.xy, small_problem.inflated, 1.0, small_problem.contact)
    following.check_segments(ref.xy * (1 + 1e-13), small_problem.inflated, 1.0, small_problem.contact)  # round trip
    cut = np.array([small_problem.start_xy, small_problem.goal_xy], np.float64) + 0.25
    with pytest.raises(ValueError, match="segment 0"):
        following.check_segments(cut, small_problem.inflated, 1.0, small_problem.contact)
