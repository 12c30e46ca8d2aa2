"""Node sets (issue 8, "Nodes where the lattice misses"): ``build_problem(nodes="connected" |
"bridged")`` adds off-lattice nodes where the lattice misses a narrow passage (room maps' one-cell
doors at spacing 2-4), with the same collision rule, the same move table layout and every
consumer unchanged; ``nodes="lattice"`` (the default) is the old graph, bit for bit."""
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components, dijkstra

from conftest import needs_shared, shared
from fuzzy_acs_jax import colony, maps
from fuzzy_acs_jax.colony import ColonyConfig, Params
from fuzzy_acs_jax.exact import optimum
from fuzzy_acs_jax.graph import ProblemError, bridges, buckets, distances, geometry
from fuzzy_acs_jax.graph import build as problem
from fuzzy_acs_jax.graph import types as graph_types

AUGMENTED = [s for s in graph_types.NODE_SETS if s != "lattice"]


def room():
    return maps.load_map(shared("movingai", "room-32-32-4.map"))


def queries(m, n, seed=0):
    """n seeded random (start, goal) pairs of free cells (the MAPF room map ships no .scen)."""
    rng = np.random.default_rng(seed)
    free = np.argwhere(~m.occupied)
    out = []
    while len(out) < n:
        a, b = free[rng.integers(len(free), size=2)]
        if (a != b).any():
            out.append(((int(a[1]), int(a[0])), (int(b[1]), int(b[0]))))
    return out


@functools.lru_cache(maxsize=None)
def room_components(contact):
    return pixel_components(room().occupied, contact)


def pixel_components(blocked, contact):
    """Components of the free pixels joined by unit and diagonal moves the collision rule allows
    (straight from segment_feasible, independent of bridges.free_components)."""
    h, w = blocked.shape
    rows, cols = [], []
    for y, x in np.argwhere(~blocked):
        for dx, dy in ((1, 0), (0, 1), (1, 1), (-1, 1)):
            q = (x + dx, y + dy)
            if 0 <= q[0] < w and 0 <= q[1] < h and geometry.segment_feasible(blocked, (x, y), q, contact):
                rows.append(y * w + x), cols.append(q[1] * w + q[0])
    g = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(h * w, h * w))
    return connected_components(g, directed=False)[1].reshape(h, w)


def host_graph(m, s, g, spacing, radius, contact, node_set):
    """build_problem's host part (the same function), without the device terms: fast for many queries."""
    labels = bridges.free_components(m.occupied)
    nodes, _, nbr, _, _, _ = bridges._host_moves(m.occupied, labels, spacing, radius, contact, node_set, s, g)
    return nodes, nbr


def reach(nbr, a):
    n = len(nbr)
    rows, cols = np.nonzero(nbr >= 0)
    mat = csr_matrix((np.ones(len(rows)), (rows, nbr[rows, cols])), shape=(n, n))
    return set(breadth_first_order(mat, a, directed=True, return_predecessors=False).tolist())


@needs_shared
@pytest.mark.parametrize("spacing", [2, 4])
def test_every_query_the_room_map_joins_is_joined(spacing):
    m = room()
    labels = bridges.free_components(m.occupied)
    qs = queries(m, 6, seed=spacing)
    for contact in geometry.CONTACTS:
        comps = room_components(contact)
        # free_components is that partition (4-connected under both conventions)
        assert len(np.unique(comps[~m.occupied])) == labels.max()
        assert all(len(np.unique(labels[comps == c])) == 1 for c in np.unique(comps[~m.occupied]))
        lattice_ok = []
        for s, g in qs:
            joined_by_map = comps[s[1], s[0]] == comps[g[1], g[0]]
            nodes, nbr = host_graph(m, s, g, spacing, 6 * spacing, contact, "lattice")
            lattice_ok.append(nodes.goal in reach(nbr, nodes.start))
            for node_set in AUGMENTED if contact == "forbidden" else ["connected"]:  # time: bridged adds a spanner only
                nodes, nbr = host_graph(m, s, g, spacing, 6 * spacing, contact, node_set)
                got = reach(nbr, nodes.start)
                assert (nodes.goal in got) == joined_by_map, (s, g, contact, node_set)
                # the start reaches every lattice node of its free-space component
                lat = nodes.xy[:nodes.n_lat]
                mine = np.nonzero(labels[lat[:, 1], lat[:, 0]] == labels[s[1], s[0]])[0]
                assert set(mine.tolist()) <= got
        assert np.mean(lattice_ok) < 0.5  # the issue: the plain lattice misses the doors


def brute_moves(prob):
    """Every (i, j) pair the move table must hold, by segment_feasible: within the radius, not into
    the start, not out of the goal, not of length 0, and for a lattice source to a lattice target
    an in-reach lattice offset."""
    xy = np.asarray(prob.graph.xy).astype(int)
    start, goal = int(prob.graph.start), int(prob.graph.goal)
    want = set()
    for i in range(len(xy)):
        for j in range(len(xy)):
            d2 = float(((xy[i] - xy[j]) ** 2).sum())
            if i == goal or j == start or d2 == 0 or d2 > prob.radius ** 2 + 1e-9:
                continue
            if geometry.segment_feasible(prob.inflated, xy[i], xy[j], prob.contact):
                want.add((i, j))
    return want


@needs_shared
@pytest.mark.parametrize("contact", geometry.CONTACTS)
def test_moves_equal_brute_force_on_an_augmented_room_problem(contact):
    m = room()
    prob = problem.build_problem(m, (1, 1), (30, 30), spacing=4, radius=12, robot_radius=0, n_rays=8,
                                 contact=contact, nodes="connected")
    assert prob.n_extra > 0 and prob.joined and prob.summary()["n_extra"] == prob.n_extra
    assert prob.summary()["nodes"] == "connected"
    g = jax.device_get(prob.graph)
    rows, cols = np.nonzero(g.nbr >= 0)
    have = set(zip(rows.tolist(), g.nbr[rows, cols].tolist()))
    assert len(have) == len(rows)  # no duplicate move
    assert have == brute_moves(prob)  # every pair, extra nodes' moves from and to them included
    xy = g.xy.astype(int)
    np.testing.assert_allclose(g.step_len[rows, cols], np.hypot(*(xy[g.nbr[rows, cols]] - xy[rows]).T), rtol=1e-6)
    e0 = prob.n_nodes - prob.n_extra
    assert np.all(g.extra_col[:e0] == -1) and np.all(g.extra_col[e0:] >= 0)


def all_edges_round_trip(graph):
    nbr = np.asarray(graph.nbr)
    rows, cols = np.nonzero(nbr >= 0)
    got = np.asarray(jax.jit(jax.vmap(graph.edge_slot))(jnp.asarray(rows), jnp.asarray(nbr[rows, cols])))
    np.testing.assert_array_equal(got, cols)
    # non-moves give -1: every (a, b) that is not in the table, for a sample of sources
    n = nbr.shape[0]
    a = np.repeat(np.arange(0, n, max(1, n // 40)), n)
    b = np.tile(np.arange(n), len(a) // n)
    got = np.asarray(jax.jit(jax.vmap(graph.edge_slot))(jnp.asarray(a), jnp.asarray(b)))
    is_move = (nbr[a] == b[:, None]).any(axis=1)
    assert np.all(got[~is_move] == -1) and np.all(got[is_move] >= 0)
    assert np.all(nbr[a[is_move], got[is_move]] == b[is_move])


@needs_shared
def test_edge_slot_round_trips_on_augmented_and_padded_graphs():
    m = room()
    prob = problem.build_problem(m, (3, 5), (29, 26), spacing=2, radius=8, robot_radius=0, n_rays=8,
                                 nodes="bridged")
    assert prob.n_extra > 0 and int(prob.graph.goal) < prob.n_nodes - prob.n_extra  # goal off the lattice
    all_edges_round_trip(prob.graph)
    n, k, n_off, half = buckets.graph_shape(prob.graph)
    all_edges_round_trip(buckets.pad_graph(prob.graph, (n + 5, k + 3, n_off + 7, half + 1)))


@needs_shared
def test_optimum_on_augmented_graphs():
    """The optimum relaxes the augmented table like any other: it equals scipy's Dijkstra on the same
    graph, and adding nodes never makes it longer."""
    m = room()
    for s, g, spacing in (((2, 5), (6, 2), 2),):  # the lattice joins them too, with a detour
        kw = dict(spacing=spacing, radius=4 * spacing, robot_radius=0, n_rays=8)
        base = optimum.optimal_path(problem.build_problem(m, s, g, **kw))
        for node_set in AUGMENTED:
            prob = problem.build_problem(m, s, g, nodes=node_set, **kw)
            opt = optimum.optimal_path(prob)
            nbr, ln = np.asarray(prob.graph.nbr), np.asarray(prob.graph.step_len, np.float64)
            rows, cols = np.nonzero(nbr >= 0)
            mat = csr_matrix((ln[rows, cols], (rows, nbr[rows, cols])), shape=(len(nbr),) * 2)
            want = dijkstra(mat, indices=int(prob.graph.start))[int(prob.graph.goal)]
            assert opt.success and opt.length == pytest.approx(want, rel=1e-6)
            assert base.success and opt.length <= base.length * (1 + 1e-6)
            w = opt.waypoints.astype(int)
            assert all(geometry.segment_feasible(prob.inflated, p, q) for p, q in zip(w[:-1], w[1:]))
            # goal_cost is the graph's cost-to-go: at the start, the optimum
            assert float(prob.graph.goal_cost[int(prob.graph.start)]) == pytest.approx(opt.length, rel=1e-5)


@needs_shared
def test_colony_on_an_augmented_room_problem():
    m = room()
    prob = problem.build_problem(m, (1, 1), (30, 30), spacing=2, radius=8, robot_radius=0, n_rays=8,
                                 nodes="bridged")
    assert prob.n_extra > 0
    cfg = ColonyConfig(n_ants=2, n_iters=2, max_steps=min(30, prob.n_nodes - 1), local_search="drop_move",
                       goal_metric="graph")
    # greedy on the graph's cost-to-go (as in test_optimum): the ant must find an optimal path
    greedy = Params(alpha=0.0, beta1=0.0, beta2=0.0, beta3=4.0, q0=1.0)
    res = colony.run_colony(prob, greedy, cfg, seed=0)
    assert res.success
    nodes = [int(v) for v in np.asarray(res.best_nodes) if v >= 0]
    assert nodes[0] == int(prob.graph.start) and nodes[-1] == int(prob.graph.goal) and len(set(nodes)) == len(nodes)
    xy = np.asarray(prob.graph.xy).astype(int)
    total = 0.0
    for a, b in zip(nodes[:-1], nodes[1:]):
        assert math.dist(xy[a], xy[b]) <= prob.radius + 1e-6 and geometry.segment_feasible(prob.inflated, xy[a], xy[b])
        total += math.dist(xy[a], xy[b])
    assert total == pytest.approx(float(res.best_length), rel=1e-5)
    assert float(res.best_length) == pytest.approx(optimum.optimal_path(prob).length, rel=1e-5)


def test_lattice_is_the_default_bit_for_bit():
    occ = np.zeros((24, 24), bool)
    occ[4:20, 11] = True
    occ[11, 2:9] = True
    m = maps.from_array(occ, source="wall")
    for contact in geometry.CONTACTS:
        kw = dict(spacing=3, radius=9, robot_radius=0, n_rays=8, contact=contact)
        a = problem.build_problem(m, (1, 2), (22, 21), **kw)
        b = problem.build_problem(m, (1, 2), (22, 21), nodes="lattice", **kw)
        assert a.nodes == b.nodes == "lattice" and a.n_extra == b.n_extra == 0
        for (path, x), y in zip(jax.tree_util.tree_flatten_with_path(a.graph)[0], jax.tree_util.tree_leaves(b.graph)):
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(np.asarray(x), np.asarray(y)), path
        assert np.all(np.asarray(a.graph.extra_col) == -1)
        assert a.graph.full_slot.shape[1] == len(a.offsets) + 1  # the layout is unchanged


def test_spacing_one_and_connected_lattices_add_nothing():
    occ = np.zeros((16, 16), bool)
    occ[3:13, 7] = True
    m = maps.from_array(occ, source="wall")
    for node_set in AUGMENTED:
        assert host_graph(m, (1, 1), (14, 14), 1, 3, "forbidden", node_set)[0].n_extra == 0
        assert host_graph(m, (0, 0), (15, 15), 3, 9, "allowed", "connected")[0].n_extra == 0


def test_a_door_off_the_lattice_gets_a_node():
    """Two rooms joined by a one-pixel door at odd coordinates: the spacing-2 lattice has no node in
    it, nodes="connected" adds the few that join them."""
    occ = np.zeros((15, 15), bool)
    occ[:, 7] = True
    occ[7, 7] = False  # the door at (7, 7): odd, off the lattice
    m = maps.from_array(occ, source="door")
    nodes, nbr = host_graph(m, (0, 0), (14, 14), 2, 3, "forbidden", "lattice")
    assert not distances._reaches(nbr, nodes.start, nodes.goal)
    for node_set in AUGMENTED:
        nodes, nbr = host_graph(m, (0, 0), (14, 14), 2, 3, "forbidden", node_set)
        assert distances._reaches(nbr, nodes.start, nodes.goal) and 1 <= nodes.n_extra <= 3
    # a map that separates start and goal: nothing to join, Problem.joined is True (nothing missed)
    occ[7, 7] = True
    sep = problem.build_problem(maps.from_array(occ), (0, 0), (14, 14), spacing=2, radius=3, robot_radius=0,
                                n_rays=8, nodes="connected")
    assert sep.joined and sep.n_extra == 0 and not optimum.optimal_path(sep).success


@pytest.mark.parametrize("bad", ["Lattice", "doors", "", None, 3])
def test_bad_nodes_is_refused_before_anything_runs(bad, monkeypatch):
    m = maps.from_array(np.zeros((4, 4), bool))
    monkeypatch.setattr(bridges, "_nodes", lambda *a, **k: pytest.fail("built before checking nodes"))
    monkeypatch.setattr(problem, "_wavefront_host", lambda *a, **k: pytest.fail("compiled before checking nodes"))
    allowed = ", ".join(repr(s) for s in graph_types.NODE_SETS)
    with pytest.raises(ProblemError, match=rf"build_problem nodes must be one of {allowed}, got {bad!r}"):
        problem.build_problem(m, (0, 0), (1, 1), spacing=1, radius=1.5, robot_radius=0, nodes=bad)
