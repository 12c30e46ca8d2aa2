"""The turn-aware cost (issue 8) and its exact optimum, against an independent oracle: scipy's
Dijkstra on the explicitly built lifted graph (one state per feasible move, plus a source and a sink)."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.exact import optimum, turn_aware
from fuzzy_acs_jax.graph import build, geometry, paths

_path_cost = jax.jit(paths.path_cost_jnp)
WEIGHTS = [(0.0, 0.0), (3.0, 0.0), (15.0, 2.0), (60.0, 0.5)]


@pytest.fixture(scope="module")
def random_problem():
    """A 24 x 24 random map (25 % blocked), spacing 1, radius 3: many turns, a few hundred nodes."""
    rng = np.random.default_rng(3)
    occ = rng.random((24, 24)) < 0.25
    occ[1, 1] = occ[22, 22] = False
    return build.build_problem(maps.from_array(occ, source="random24"), (1, 1), (22, 22),
                                 spacing=1, radius=3, robot_radius=0)


def lifted_oracle(prob, w_turn, w_moves):
    """Float64 Dijkstra over edge states (i, s): source -> (start, s) costs the first move,
    (i, s) -> (j, s') the turn at j plus the move (j, s'), (i, s) -> sink 1 when nbr[i, s] is the
    goal (1, not 0: a sparse matrix drops nothing, but keep every edge weight positive)."""
    g = prob.graph
    nbr, ln, xy = np.asarray(g.nbr), np.asarray(g.step_len, np.float64), np.asarray(g.xy, np.float64)
    n, k = nbr.shape
    start, goal = int(g.start), int(g.goal)
    vec = xy[np.maximum(nbr, 0)] - xy[:, None, :]
    theta = np.arctan2(vec[..., 1], vec[..., 0])
    src, sink = n * k, n * k + 1
    i, s = np.nonzero(nbr >= 0)
    j = nbr[i, s]
    e = i * k + s
    rows, cols, vals = [], [], []
    first = i == start
    rows.append(np.full(first.sum(), src)), cols.append(e[first]), vals.append(ln[i, s][first] + w_moves)
    end = j == goal
    rows.append(e[end]), cols.append(np.full(end.sum(), sink)), vals.append(np.ones(end.sum()))
    i, s, j, e = i[~end], s[~end], j[~end], e[~end]  # every other state: each next move of its node
    ok = nbr[j] >= 0                                    # [E, K]
    d = np.abs(theta[j] - theta[i, s][:, None])
    cost = w_turn * np.minimum(d, 2 * math.pi - d) + ln[j] + w_moves
    ee, s2 = np.nonzero(ok)
    rows.append(e[ee]), cols.append(j[ee] * k + s2), vals.append(cost[ee, s2])
    rows, cols, vals = (np.concatenate(x) for x in (rows, cols, vals))
    mat = csr_matrix((vals, (rows, cols)), shape=(n * k + 2, n * k + 2))
    return dijkstra(mat, indices=src)[sink] - 1.0


def check_path(prob, res, w_turn, w_moves):
    g = prob.graph
    nbr = np.asarray(g.nbr)
    assert res.nodes[0] == int(g.start) and res.nodes[-1] == int(g.goal)
    assert len(set(res.nodes.tolist())) == len(res.nodes)  # a simple path
    assert res.n_moves == len(res.nodes) - 1
    for a, b in zip(res.nodes[:-1], res.nodes[1:]):
        assert b in nbr[a]
        assert geometry.segment_feasible(prob.inflated, np.asarray(g.xy)[a].astype(int), np.asarray(g.xy)[b].astype(int))
    host = paths.path_cost(res.xy, w_turn, w_moves)
    assert host.cost == pytest.approx(res.cost, rel=1e-5)
    assert host.length == pytest.approx(res.length, rel=1e-6)
    assert host.turn == pytest.approx(res.turn, rel=1e-5, abs=1e-5)
    assert host.n_moves == res.n_moves
    # the traceable definition on a padded path gives the reported cost bit for bit
    padded = jnp.asarray(np.r_[res.nodes, -np.ones(64 - len(res.nodes), int)], jnp.int32)  # one shape
    dev = _path_cost(g, padded, w_turn, w_moves)
    assert float(dev.cost) == res.cost and int(dev.n_moves) == res.n_moves


@pytest.mark.parametrize("which", ["small", "random"])
def test_turn_optimum_equals_lifted_dijkstra(which, small_problem, random_problem):
    prob = small_problem if which == "small" else random_problem
    length_opt = optimum.optimal_path(prob)
    for w_turn, w_moves in WEIGHTS:
        res = turn_aware.turn_optimum(prob, w_turn, w_moves)
        assert res.success
        want = lifted_oracle(prob, w_turn, w_moves)
        assert res.cost == pytest.approx(want, rel=2e-6)
        assert res.relaxed_cost == pytest.approx(want, rel=2e-6)
        check_path(prob, res, w_turn, w_moves)
        # (d) never worse than the length optimum scored by the same cost, never shorter than it
        assert res.cost <= paths.path_cost(length_opt.waypoints, w_turn, w_moves).cost * (1 + 1e-6)
        assert res.length >= length_opt.length * (1 - 1e-6)
        if w_turn == w_moves == 0.0:  # (c)
            assert res.cost == pytest.approx(length_opt.length, rel=1e-6)
            assert res.length == pytest.approx(length_opt.length, rel=1e-6)


def test_turn_weight_changes_the_path(random_problem):
    """On a cluttered map a large enough turn weight buys fewer turns with extra length."""
    base = turn_aware.turn_optimum(random_problem, 0.0, 0.0)
    heavy = turn_aware.turn_optimum(random_problem, 60.0, 0.0)
    assert heavy.turn < base.turn - 1e-3 and heavy.length > base.length + 1e-3


def test_host_path_cost():
    xy = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]], float)  # a square, clockwise on screen
    pc = paths.path_cost(xy, w_turn=2.0, w_moves=1.0)
    assert pc.length == pytest.approx(40) and pc.turn == pytest.approx(1.5 * math.pi) and pc.n_moves == 4
    assert pc.cost == pytest.approx(40 + 3 * math.pi + 4)
    # wrap: a heading change across +-pi counts its short way round
    pc = paths.path_cost([[0, 0], [-10, 1], [-20, -1]], w_turn=1.0)
    assert pc.turn == pytest.approx(math.atan2(1, 10) + math.atan2(2, 10))
    assert paths.path_cost([[3, 4]]) == (0.0, 0.0, 0.0, 0)
    with pytest.raises(ValueError, match=r"w_turn must be a number in \[0, inf\), got -1"):
        paths.path_cost(xy, w_turn=-1)
    with pytest.raises(ValueError, match="w_moves"):
        turn_aware.turn_optimum(None, 0.0, float("nan"))


def test_size_limit_is_checked_before_compiling(small_problem):
    n, k = small_problem.graph.nbr.shape
    with pytest.raises(ValueError, match=rf"n_nodes {n} x K {k} x K {k} = {n * k * k} .* exceeds max_work 1000"):
        turn_aware.turn_optimum(small_problem, 1.0, 0.0, max_work=1000)
    # the default admits the built-in map at the planner's defaults (spacing 10, radius 150:
    # n 384, K 122; test_optimum's thesis_problem) and random-64-64-20 at spacing 1, radius 8
    # (n 3270, K 114), refuses a 128 x 128 map at spacing 1, radius 8
    assert turn_aware.check_size(384, 122) == 384 * 122 * 122
    assert turn_aware.check_size(3270, 114) == 3270 * 114 * 114
    with pytest.raises(ValueError, match=f"exceeds max_work {turn_aware.DEFAULT_MAX_WORK}"):
        turn_aware.check_size(13000, 114)


def test_unreachable_goal_is_a_result():
    occ = np.zeros((24, 24), bool)  # random_problem's shape and settings: its compiled build steps are reused
    occ[:, 12] = True
    prob = build.build_problem(maps.from_array(occ), (1, 1), (22, 22), spacing=1, radius=3, robot_radius=0)
    res = turn_aware.turn_optimum(prob, 5.0, 1.0)
    assert not res.success and res.cost == math.inf and not math.isnan(res.cost)
    assert len(res.nodes) == 0 and res.xy.shape == (0, 2) and res.n_moves == 0


def test_traceable_cost_batches_and_flags_infeasible_moves(small_problem):
    """path_cost_jnp under jit and vmap with traced weights: the host cost for a real path, inf for
    a path with a move the graph does not have."""
    g = small_problem.graph
    opt = optimum.optimal_path(small_problem)
    good = np.r_[opt.nodes, -np.ones(64 - len(opt.nodes), int)]
    bad = good.copy()
    xy = np.asarray(g.xy)
    bad[1] = int(np.argmax(np.hypot(*(xy - xy[int(g.start)]).T)))  # the node farthest from the start
    assert bad[1] not in np.asarray(g.nbr)[int(g.start)]
    out = jax.jit(jax.vmap(paths.path_cost_jnp, in_axes=(None, 0, None, None)))(
        g, jnp.asarray(np.stack([good, bad]), jnp.int32), jnp.float32(7.0), jnp.float32(1.5))
    host = paths.path_cost(opt.waypoints, 7.0, 1.5)
    assert float(out.cost[0]) == pytest.approx(host.cost, rel=1e-6) and int(out.n_moves[0]) == host.n_moves
    assert float(out.turn[0]) == pytest.approx(host.turn, rel=1e-5)
    assert out.cost[1] == np.inf and out.length[1] == np.inf
