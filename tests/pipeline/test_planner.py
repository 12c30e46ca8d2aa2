"""The Planner and its graph cache: a build on a map base is the same problem, bit for bit, as a
build from scratch (every node set, both contacts, starts and goals on and off the lattice);
the base survives a disk round trip and a broken, truncated or foreign file is rebuilt; plan()
through a Planner equals plan() on its own; bad queries are refused before anything is built.
"""
import dataclasses
import os

import numpy as np
import pytest

from fuzzy_acs_jax import Planner, plan
from fuzzy_acs_jax.graph import ProblemError, build_problem
from fuzzy_acs_jax.graph.base import base_file, load_base, map_base, save_base
from fuzzy_acs_jax.maps import builtin_map, from_array, maze_map, office_map, random_map
from fuzzy_acs_jax.pipeline import clear_memory_cache


def assert_same_problem(a, b):
    for f in dataclasses.fields(a.graph):
        x, y = np.asarray(getattr(a.graph, f.name)), np.asarray(getattr(b.graph, f.name))
        assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), f.name
    assert (a.n_extra, a.joined, a.n_lattice) == (b.n_extra, b.joined, b.n_lattice)
    np.testing.assert_array_equal(a.distance, b.distance)
    np.testing.assert_array_equal(a.inflated, b.inflated)


def _free(m, xy, robot_radius=0.0):
    """The pixel nearest to xy that is clear of the robot (a query point that passes the checks)."""
    from fuzzy_acs_jax.maps import inflate

    free = np.argwhere(~inflate(m.occupied, robot_radius))
    k = np.argmin(((free[:, ::-1] - np.asarray(xy)) ** 2).sum(1))
    return int(free[k, 1]), int(free[k, 0])


CASES = [
    ("builtin", builtin_map(), (50, 50), (250, 250), {}),
    ("builtin connected, off lattice", builtin_map(), (53, 47), (251, 249), dict(nodes="connected")),
    ("builtin bridged", builtin_map(), (50, 50), (250, 250), dict(nodes="bridged", spacing=6, radius=40)),
    ("maze connected", maze_map(96, 96, 3, seed=2), (1, 1), (90, 90),
     dict(spacing=2, radius=8, robot_radius=0, nodes="connected")),
    ("maze bridged allowed", maze_map(96, 96, 3, seed=2), (1, 1), (91, 91),
     dict(spacing=3, radius=9, robot_radius=0, nodes="bridged", contact="allowed")),
    ("random connected", random_map(120, 120, 0.2, seed=4), (8, 8), (112, 112),
     dict(spacing=4, radius=16, robot_radius=0, nodes="connected")),
    ("office corners", office_map(160, 200, seed=3, resolution_m=0.1), (6, 6), (190, 150),
     dict(spacing=6, radius=24, robot_radius=2, nodes="corners")),
    ("maze corners allowed, goal on a corner", maze_map(96, 96, 5, seed=1), (1, 1), (90, 90),
     dict(spacing=4, radius=16, robot_radius=0, nodes="corners", contact="allowed")),
]


@pytest.mark.parametrize("name, m, start, goal, kw", CASES, ids=[c[0] for c in CASES])
def test_a_build_on_a_base_is_the_same_problem(name, m, start, goal, kw):
    rr = kw.get("robot_radius", 10.0)
    start, goal = _free(m, start, rr), _free(m, goal, rr)
    base = map_base(m, **{**dict(spacing=10, radius=150.0, robot_radius=10.0), **kw})
    assert_same_problem(build_problem(m, start, goal, **kw), build_problem(m, start, goal, base=base, **kw))


def test_a_bridge_on_the_start_or_a_goal_on_the_lattice_is_built_for_the_query():
    """The base's bridges are chosen with nothing to avoid: a query whose start is one of them,
    or whose goal is a lattice point, builds its own, and still equals a build from scratch."""
    occ = np.ones((11, 41), bool)
    occ[5, :] = False  # a one-pixel corridor on no lattice row (spacing 4): bridges join the two rooms
    occ[2:9, 0:3] = False
    occ[2:9, 38:41] = False
    m = from_array(occ, resolution_m=1.0)
    kw = dict(spacing=4, radius=6, robot_radius=0, nodes="connected")
    base = map_base(m, **kw)
    assert len(base.bridges) > 0
    bridge = tuple(base.bridges.tolist()[len(base.bridges) // 2])
    for start, goal in [((1, 3), (39, 7)), ((1, 3), (40, 4)), (bridge, (39, 7)), ((1, 3), bridge)]:
        assert_same_problem(build_problem(m, start, goal, **kw), build_problem(m, start, goal, base=base, **kw))


def test_a_base_of_other_settings_is_refused():
    m = builtin_map()
    base = map_base(m, spacing=10, radius=150, robot_radius=10)
    with pytest.raises(ProblemError, match="base was built for"):
        build_problem(m, (50, 50), (250, 250), spacing=8, radius=150, robot_radius=10, base=base)


def test_disk_round_trip_and_broken_files_are_rebuilt(tmp_path):
    m = maze_map(64, 64, 3, seed=1)
    base = map_base(m, spacing=2, radius=6, robot_radius=0, nodes="connected", digest="x")
    path = base_file(str(tmp_path), base.key)
    save_base(path, base)
    back = load_base(path, base.key)
    for a, b in zip(base, back):
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b)
        else:
            assert a == b
    assert load_base(path, "another key") is None
    raw = open(path, "rb").read()
    for bad in (raw[: len(raw) // 2], b"not a zip", raw[:100] + bytes(200) + raw[300:]):
        with open(path, "wb") as fh:
            fh.write(bad)
        assert load_base(path, base.key) is None
    assert load_base(str(tmp_path / "absent.npz"), base.key) is None
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".tmp-")]


def test_planner_queries_equal_plan_and_reuse_the_disk_cache(tmp_path):
    clear_memory_cache()
    cache = str(tmp_path / "graphs")
    p = Planner(graph_cache=cache)
    a = p.plan(seed=3, n_iters=5)
    assert a.timing["graph_cached"] == 0.0 and len(os.listdir(cache)) == 1
    b = plan(seed=3, n_iters=5, graph_cache=False)
    assert a.length == b.length and np.array_equal(a.waypoints, b.waypoints)
    clear_memory_cache()
    c = Planner(graph_cache=cache).plan(seed=3, n_iters=5)  # a new process would read the file
    assert c.timing["graph_cached"] == 1.0 and c.length == a.length
    d = p.plan((60, 60), (240, 240), seed=1, n_iters=5)
    assert d.success and d.problem.start_xy == (60, 60)


def test_planner_refuses_bad_queries_before_building(monkeypatch):
    p = Planner(builtin_map(), graph_cache=False)
    import fuzzy_acs_jax.pipeline.planner as store

    def boom(*a, **k):
        raise AssertionError("built")

    monkeypatch.setattr(store, "map_base", boom)
    clear_memory_cache()
    with pytest.raises(ProblemError, match="outside the map"):
        p.plan((5000, 5), (250, 250))
    with pytest.raises(ProblemError, match="inside an obstacle"):
        p.plan(tuple(int(v) for v in np.argwhere(p.map.occupied)[0][::-1]), (250, 250))
    with pytest.raises(ValueError, match="cost"):
        p.plan(cost="nope")
    with pytest.raises(ValueError, match="graph_cache"):
        Planner(graph_cache=3)


def test_derived_settings_and_the_memory_budget():
    """Off the built-in map the lattice is chosen from the map (and said); the built-in map keeps
    the thesis's; an estimate over the budget is refused before anything is built, naming the
    settings; the estimate grows with the lattice."""
    m = random_map(200, 200, 0.2, seed=1)
    p = Planner(m, graph_cache=False)
    s = p.settings
    assert (s["spacing"], s["radius"], s["nodes"]) == (1, 8.0, "connected")  # 32k free px: spacing 1 fits
    assert p.chosen == {"spacing": 1, "radius": 8.0, "nodes": "connected"}
    big = Planner(random_map(600, 600, 0.2, seed=1), graph_cache=False, robot_radius=0)
    assert big.settings["spacing"] == 3 and big.settings["radius"] == 24.0  # sqrt(288k / 60k) -> 3
    assert Planner(m, spacing=5, graph_cache=False).settings["radius"] == 40.0  # 8 x the given spacing
    b = Planner(graph_cache=False)
    assert (b.settings["spacing"], b.settings["radius"], b.settings["nodes"], b.chosen) == (10, 150.0, "lattice", {})
    with pytest.raises(ProblemError, match=r"needs about .* GB .* over the memory budget of 0\.0 GB: raise --spacing"):
        Planner(m, memory_gb=1e-4, graph_cache=False)
    with pytest.raises(ProblemError, match="memory_gb must be"):
        Planner(m, memory_gb=-1, graph_cache=False)
    from fuzzy_acs_jax.graph import estimate
    assert estimate(m, 1, 8, "connected")["gb"] > estimate(m, 2, 8, "connected")["gb"] > 0


def test_map_colony_budget_off_the_built_in_map():
    """Off the built-in map the default preset runs MAP_COLONY's ants and iterations where they are
    not given (and says so); a given one is kept, the other still chosen; the built-in map, the
    other presets and the closed loop keep their own; the run is the colony of those settings on
    the same problem, bit for bit."""
    from fuzzy_acs_jax import get_preset, plan_problem
    from fuzzy_acs_jax.pipeline import ClosedLoop
    from fuzzy_acs_jax.pipeline.planning import MAP_COLONY, map_colony

    m = random_map(48, 48, 0.15, seed=2)
    p = Planner(m, robot_radius=0, graph_cache=False)
    assert map_colony(p, "default", None, {}) == MAP_COLONY and MAP_COLONY != {"n_ants": 10, "n_iters": 100}
    assert map_colony(p, "default", None, {"n_iters": 7}) == {"n_ants": MAP_COLONY["n_ants"]}
    assert map_colony(p, "thesis", None, {}) == map_colony(p, "safe", None, {}) == {}
    assert map_colony(p, "default", ClosedLoop(), {}) == {}
    assert map_colony(Planner(graph_cache=False), "default", None, {}) == {}
    s, g = _free(m, (2, 2)), _free(m, (45, 45))
    r = p.plan(s, g, seed=3)
    assert (r.config.n_ants, r.config.n_iters) == (MAP_COLONY["n_ants"], MAP_COLONY["n_iters"])
    assert {k: r.problem.chosen[k] for k in MAP_COLONY} == MAP_COLONY
    assert f"ants {MAP_COLONY['n_ants']}, iterations {MAP_COLONY['n_iters']}" in r.summary()
    again = plan_problem(r.problem, get_preset("default", r.problem).params, r.config, seed=3)
    assert again.length == r.length and np.array_equal(again.waypoints, r.waypoints)


def test_local_clearance_check_equals_the_distance_field_one():
    """The start's clearance checked from the pixels around it gives the same verdict and message
    as the check on the distance field, at every free pixel of a random map."""
    from fuzzy_acs_jax import maps
    from fuzzy_acs_jax.graph.checks import _check_clear, _check_clear_local

    occ = np.random.default_rng(5).random((30, 30)) < 0.15
    dist = maps.distance_field(occ)

    def verdict(check, *args):
        try:
            check("start", *args)
        except ProblemError as e:
            return str(e)
        return None

    for rr in (0.5, 1.0, 1.5, 2.0, 2.9):
        inflated = maps.inflate(occ, rr, dist)
        for y, x in np.argwhere(~occ):
            assert (verdict(_check_clear, (x, y), inflated, dist, rr)
                    == verdict(_check_clear_local, (x, y), occ, rr)), (x, y, rr)


def test_a_second_map_of_a_similar_size_compiles_no_colony():
    """plan() pads the graph to its size class: a new map whose graph lands in the same bucket
    reuses the compiled colony (counted from the compile cache's own verdict), and the padded
    run is the unpadded one (the pheromone comes back at the graph's shape)."""
    from fuzzy_acs_jax.graph import bucket_shape, graph_shape

    kw = dict(spacing=2, radius=6, robot_radius=0, nodes="lattice", n_iters=3, n_ants=4, max_steps=40,
              graph_cache=False)
    maps_ = [random_map(40, 40, 0.1, seed=s) for s in (11, 12)]
    ends = [(_free(m, (1, 1)), _free(m, (38, 38))) for m in maps_]
    shapes = [bucket_shape([graph_shape(Planner(m, **{k: v for k, v in kw.items() if k in ("spacing", "radius", "robot_radius", "nodes")}, graph_cache=False).problem(*e).graph)], "quarter")
              for m, e in zip(maps_, ends)]
    assert shapes[0] == shapes[1]
    a = plan(maps_[0], *ends[0], **kw)
    b = plan(maps_[1], *ends[1], **kw)
    assert b.timing["compile_cache"] == "memory" and b.timing["compile_s"] < a.timing["compile_s"]
    assert b.colony.tau.shape == b.problem.graph.nbr.shape
    from fuzzy_acs_jax.colony import run_colony
    own = run_colony(b.problem, b.params, b.config, seed=b.seed)  # on the unpadded graph
    assert float(own.best_length) == float(b.colony.best_length)
    np.testing.assert_array_equal(np.asarray(own.best_nodes), np.asarray(b.colony.best_nodes))
