import dataclasses
import math
from fractions import Fraction

import jax
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.graph import ProblemError, build, geometry, lattice


def touches(p, q, cx, cy):
    """Brute force: does segment p-q meet the closed square of pixel (cx, cy)? (exact, Liang-Barsky)"""
    lo, hi = Fraction(0), Fraction(1)
    for a0, d, c in ((p[0], q[0] - p[0], cx), (p[1], q[1] - p[1], cy)):
        e0, e1 = Fraction(2 * c - 1, 2), Fraction(2 * c + 1, 2)
        if d == 0:
            if not (e0 <= a0 <= e1):
                return False
            continue
        t0, t1 = (e0 - a0) / d, (e1 - a0) / d
        if t0 > t1:
            t0, t1 = t1, t0
        lo, hi = max(lo, t0), min(hi, t1)
    return lo <= hi


def brute_cells(dx, dy):
    out = set()
    for cx in range(min(0, dx) - 1, max(0, dx) + 2):
        for cy in range(min(0, dy) - 1, max(0, dy) + 2):
            if touches((0, 0), (dx, dy), cx, cy):
                out.add((cx, cy))
    return out


@given(st.integers(-12, 12), st.integers(-12, 12))
@settings(max_examples=300, deadline=None)
def test_segment_cells_equal_brute_force(dx, dy):
    cells = {tuple(c) for c in geometry.segment_cells(dx, dy).tolist()}
    assert cells == brute_cells(dx, dy)


def test_diagonal_between_touching_obstacles_is_blocked():
    occ = np.zeros((5, 5), bool)
    occ[1, 2] = occ[2, 1] = True  # two obstacle pixels touching at the corner (1.5, 1.5)
    assert not geometry.segment_feasible(occ, (1, 1), (2, 2))
    occ2 = np.zeros((5, 5), bool)
    occ2[1, 2] = True             # one pixel at the corner still blocks (touching counts)
    assert not geometry.segment_feasible(occ2, (1, 1), (2, 2))
    assert geometry.segment_feasible(np.zeros((5, 5), bool), (1, 1), (3, 3))
    assert not geometry.segment_feasible(np.zeros((5, 5), bool), (1, 1), (5, 1))  # leaves the map


def test_stencil_shape_and_lengths(thesis_problem):
    # the full layout's stencil reaches one spacing further and holds (0, 0) (see build_problem)
    assert len(thesis_problem.offsets) == len(geometry.stencil_offsets(10, 160)) + 1
    off = geometry.stencil_offsets(10, 150)
    di, dj = np.meshgrid(np.arange(-15, 16), np.arange(-15, 16))
    expected = ((di ** 2 + dj ** 2) * 100 <= 150 ** 2).sum() - 1
    assert off.shape == (expected, 2)
    d = np.hypot(*off.T) * 10
    assert d.min() == 10 and d.max() <= 150 and np.all(np.diff(d) >= -1e-9)


def check_graph_against_brute_force(prob):
    g = jax.device_get(prob.graph)
    n, k = g.nbr.shape
    assert g.xy.shape == (n, 2) and g.step_len.shape == (n, k) and g.rays.shape == (n, prob.n_rays)
    xy = g.xy.astype(int)
    inflated = prob.inflated
    feasible_set = set()
    for i in range(n):
        for s in range(k):
            j = g.nbr[i, s]
            if j < 0:
                assert g.step_len[i, s] == 0
                continue
            feasible_set.add((i, int(j)))
            d = math.dist(xy[i], xy[j])
            assert d <= prob.radius + 1e-6
            assert g.step_len[i, s] == pytest.approx(d, rel=1e-6)
            assert geometry.segment_feasible(inflated, xy[i], xy[j])
    # every lattice move the rule allows is present (completeness), brute force over pairs
    goal = int(g.goal)
    for i in range(n):
        if i == goal:
            continue
        for j in range(n):
            if j == i or j == int(g.start):
                continue
            d = math.dist(xy[i], xy[j])
            lattice_target = j < prob.n_lattice  # from any node (the start included) to a lattice node
            if d <= prob.radius and (lattice_target or j == goal) and geometry.segment_feasible(inflated, xy[i], xy[j]):
                assert (i, j) in feasible_set, (xy[i], xy[j])
    return g


def test_small_problem_moves_equal_brute_force(small_problem):
    g = check_graph_against_brute_force(small_problem)
    # start and goal are off the lattice and appended as nodes
    assert int(g.start) == small_problem.n_lattice and int(g.goal) == small_problem.n_lattice + 1
    assert (g.nbr[int(g.goal)] < 0).all()  # the goal is terminal


def test_off_lattice_start_next_to_its_anchor():
    """Regression: an off-lattice start one pixel from a lattice goal must reach it directly."""
    occ = np.zeros((12, 12), bool)
    prob = build.build_problem(maps.from_array(occ), (5, 4), (4, 4), spacing=2, radius=3, robot_radius=0)
    g = prob.graph
    assert int(g.goal) < prob.n_lattice and int(g.start) == prob.n_lattice
    assert int(g.edge_slot(int(g.start), int(g.goal))) >= 0
    check_graph_against_brute_force(prob)


@given(st.integers(0, 10_000))
@settings(max_examples=8, deadline=None)
def test_random_maps_moves_equal_brute_force(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((18, 22)) < 0.15
    free = np.argwhere(~maps.inflate(occ, 1))
    if len(free) < 2:
        return
    a, b = free[rng.choice(len(free), 2, replace=False)]
    prob = build.build_problem(maps.from_array(occ), (a[1], a[0]), (b[1], b[0]), spacing=2, radius=6, robot_radius=1)
    check_graph_against_brute_force(prob)


def test_edge_slot_roundtrip(thesis_problem):
    g = thesis_problem.graph
    nbr = np.asarray(g.nbr)
    rows, cols = np.nonzero(nbr >= 0)
    pick = np.random.default_rng(0).choice(len(rows), 300, replace=False)
    f = jax.jit(jax.vmap(g.edge_slot))
    got = np.asarray(f(rows[pick], nbr[rows[pick], cols[pick]]))
    np.testing.assert_array_equal(got, cols[pick])
    # a pair that is not a move gives -1
    assert int(g.edge_slot(int(g.goal), int(g.start))) == -1


def test_thesis_route_is_feasible_on_the_builtin_map(thesis_problem):
    route = [(50, 50), (80, 50), (90, 160), (110, 240), (250, 250)]
    for p, q in zip(route[:-1], route[1:]):
        assert geometry.segment_feasible(thesis_problem.inflated, p, q)
    assert not geometry.segment_feasible(thesis_problem.map.occupied, (50, 50), (250, 250))


def test_rays_see_the_right_distance():
    occ = np.zeros((41, 41), bool)
    occ[:, 30] = True  # a wall 10 px east of (20, 20)
    prob = build.build_problem(maps.from_array(occ), (20, 20), (10, 10), spacing=5, radius=10, robot_radius=0,
                                 n_rays=8, ray_range=40)
    xy = np.asarray(prob.graph.xy)
    i = int(np.nonzero((xy == [20, 20]).all(1))[0][0])
    rays = np.asarray(prob.graph.rays[i])
    assert rays[0] == pytest.approx(9.5, abs=0.51)  # east: the wall pixel's square starts at 29.5
    assert rays[4] == pytest.approx(20.5, abs=0.51)  # west: the map edge (outside is blocked)


@pytest.mark.parametrize("kwargs, match", [
    (dict(spacing=0), r"spacing = 0 is outside the allowed range \[1, inf\)"),
    (dict(spacing=-3), r"spacing = -3 is outside the allowed range \[1, inf\)"),
    (dict(spacing=2.5), "spacing must be an integer, got 2.5"),
    (dict(radius=0), r"radius = 0.0 is outside the allowed range \(0, inf\)"),
    (dict(radius="far"), "radius must be a number, got 'far'"),
    (dict(radius=5, spacing=10), r"radius \(5 px\) must be >= spacing"),
    (dict(robot_radius=-1), r"robot_radius = -1.0 is outside the allowed range \[0, inf\)"),
    (dict(radius=float("nan")), r"radius = nan is outside the allowed range \(0, inf\)"),
    (dict(n_rays=4), r"n_rays = 4 is outside the allowed range \[8, inf\)"),
    (dict(ray_range=0.5), r"ray_range = 0.5 is outside the allowed range \[1, "),
    (dict(start=(-1, 50)), r"outside the map .* \(379 x 275 px\): allowed x in \[0, 378\], y in \[0, 274\]"),
    (dict(start=(50, 400)), "outside the map"),
    (dict(goal=(0, 0)), "inside an obstacle"),
    (dict(goal=(250, 263)), "within the robot radius"),
    (dict(start=(float("nan"), 3)), "start x must be an integer, got nan"),
    (dict(goal=(50, 50)), "same point"),
    (dict(start=5), "start must be a pair"),
    (dict(radius=1000), r"must be <= the map's diagonal \(468.3 px, 379 x 275 px map\)"),
])
def test_bad_requests(kwargs, match):
    args = dict(start=(50, 50), goal=(250, 250), spacing=10, radius=150, robot_radius=10)
    args.update(kwargs)
    m = maps.builtin_map()
    with pytest.raises(ProblemError, match=match):
        build.build_problem(m, args.pop("start"), args.pop("goal"), **args)


def test_all_blocked_after_inflation():
    occ = np.zeros((9, 9), bool)
    occ[4, 4] = True
    with pytest.raises(ProblemError, match="no free cell"):
        build.build_problem(maps.from_array(occ), (0, 0), (8, 8), spacing=1, radius=3, robot_radius=20)


def check_full_stencil_against_brute_force(prob):
    """Every stencil slot (and the goal slot) of every node is a compact move iff the brute-force
    collision rule allows it, the target is within the radius, is not the start, and the source is
    not the goal; the compact table holds exactly those moves."""
    g = jax.device_get(prob.graph)
    xy, anchor = g.xy.astype(int), g.anchor.astype(int)
    n, n_full = g.full_slot.shape
    n_off, start, goal = n_full - 1, int(g.start), int(g.goal)
    lat_of = {tuple(p): i for i, p in enumerate(xy[:prob.n_lattice].tolist())}
    assert len(prob.offsets) == n_off
    for i in range(n):
        expected = {}
        for k, (di, dj) in enumerate(prob.offsets.tolist()):
            t = lat_of.get(((anchor[i, 0] + di) * prob.spacing, (anchor[i, 1] + dj) * prob.spacing))
            if t is not None and t not in (i, start) and i != goal and math.dist(xy[i], xy[t]) <= prob.radius:
                expected[k] = t if geometry.segment_feasible(prob.inflated, xy[i], xy[t]) else None
        if goal >= prob.n_lattice and i != goal and math.dist(xy[i], xy[goal]) <= prob.radius:
            expected[n_off] = goal if geometry.segment_feasible(prob.inflated, xy[i], xy[goal]) else None
        moves = {k: t for k, t in expected.items() if t is not None}
        got = {k: int(g.nbr[i, s]) for k, s in enumerate(g.full_slot[i].tolist()) if s >= 0}
        assert got == moves, (i, xy[i])
        assert sorted(g.nbr[i][g.nbr[i] >= 0].tolist()) == sorted(moves.values())
        assert g.goal_slot[i] == (g.full_slot[i, n_off] if goal >= prob.n_lattice else
                                  next((s for s in range(g.nbr.shape[1]) if g.nbr[i, s] == goal), -1))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_full_stencil_with_off_lattice_start_and_goal_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((21, 27)) < 0.2
    free = np.argwhere(~maps.inflate(occ, 1))
    off = free[(free[:, 0] % 2 == 1) | (free[:, 1] % 2 == 1)]  # (row, col) not both even: off the lattice
    a, b = off[rng.choice(len(off), 2, replace=False)]
    prob = build.build_problem(maps.from_array(occ), (a[1], a[0]), (b[1], b[0]), spacing=2, radius=6.5,
                                 robot_radius=1, n_rays=8)
    assert int(prob.graph.start) == prob.n_lattice and int(prob.graph.goal) == prob.n_lattice + 1
    check_full_stencil_against_brute_force(prob)


def test_full_stencil_small_problem_equals_brute_force(small_problem):
    check_full_stencil_against_brute_force(small_problem)


def _digest(a) -> str:
    import hashlib
    return hashlib.sha256(np.ascontiguousarray(np.asarray(a), dtype="<i4").tobytes()).hexdigest()[:16]


# sha256 (first 16 hex digits) of the integer MoveGraph arrays as little-endian int32, recorded
# before build_problem was split into helpers (issue 6); floats are left out (XLA may differ by
# platform), their construction is covered by the brute-force tests above.
GOLDEN = {
    "thesis": dict(start=96, goal=352, nbr="dd22501127afd3e6", full_slot="503f26381b75ab66",
                   goal_slot="ac9955a6e30572b2", anchor="4ecd9896ae9c1b4b", off_index="1199fca7d1781f95"),
    "thesis_off_lattice": dict(start=384, goal=385, nbr="1548b0a5106653b5", full_slot="a80baac701cc0f82",
                               goal_slot="11a2c5cfbb20971f", anchor="d86e7cc3dc1116ba",
                               off_index="1199fca7d1781f95"),
}


@pytest.mark.parametrize("case, start, goal", [("thesis", (50, 50), (250, 250)),
                                               ("thesis_off_lattice", (53, 47), (251, 248))])
def test_builtin_move_tables_unchanged(case, start, goal, thesis_problem):
    prob = (thesis_problem if case == "thesis" else
            build.build_problem(maps.builtin_map(), start, goal, spacing=10, radius=150, robot_radius=10))
    g = jax.device_get(prob.graph)
    # K is padded to a multiple of problem.SLOT_ALIGN (issue 10); the digest is of the table's
    # columns that hold a move (a prefix: rows are packed), as recorded before the padding
    k_real = int(np.any(g.nbr >= 0, axis=0).sum())
    assert g.n_slots % lattice.SLOT_ALIGN == 0 and 0 <= g.n_slots - k_real < lattice.SLOT_ALIGN
    g = dataclasses.replace(g, nbr=g.nbr[:, :k_real])
    got = {k: (int(getattr(g, k)) if k in ("start", "goal") else _digest(getattr(g, k))) for k in GOLDEN[case]}
    assert got == GOLDEN[case]


@pytest.mark.parametrize("contact", ["forbidden", "allowed"])
def test_feasible_pairs_once_per_offset_equal_the_per_move_rule(contact):
    """The collision rule for paired moves, cells computed once per distinct offset, gives the
    per-move rule's answers (random maps, offsets repeated and not, zero-length moves included)."""
    from fuzzy_acs_jax.baselines import feasible_pairs_per_move
    from fuzzy_acs_jax.graph.geometry import _feasible_pairs, _padded_free, stencil_offsets

    rng = np.random.default_rng(3)
    for density in (0.05, 0.3):
        m = maps.random_map(60, 45, density, seed=int(density * 100))
        free_pad, pad = _padded_free(m.occupied, 13), 13
        free = np.argwhere(~m.occupied)[:, ::-1]
        offs = np.concatenate([stencil_offsets(1, 12.0), [[0, 0]]])
        for n in (0, 1, 3000):
            src = free[rng.integers(len(free), size=n)]
            deltas = offs[rng.integers(len(offs), size=n)]
            got = _feasible_pairs(free_pad, pad, src, deltas, contact)
            np.testing.assert_array_equal(got, feasible_pairs_per_move(free_pad, pad, src, deltas, contact))
            assert got.dtype == bool and got.shape == (n,)


def test_start_off_the_map_or_in_an_obstacle_is_refused_before_the_distance_field(monkeypatch):
    occ = np.zeros((30, 40), bool)
    occ[10:20, 10:20] = True
    m = maps.from_array(occ)
    monkeypatch.setattr(build.maps_lib, "distance_field", lambda *a: pytest.fail("distance field before the check"))
    with pytest.raises(ProblemError, match=r"start \(15, 15\) lies inside an obstacle"):
        build.build_problem(m, (15, 15), (35, 25), spacing=2, radius=6, robot_radius=0)
    with pytest.raises(ProblemError, match=r"goal \(40, 5\) is outside the map"):
        build.build_problem(m, (1, 1), (40, 5), spacing=2, radius=6, robot_radius=0)
    monkeypatch.undo()
    with pytest.raises(ProblemError, match=r"start \(9, 15\) is within the robot radius 2 px"):
        build.build_problem(m, (9, 15), (35, 25), spacing=2, radius=6, robot_radius=2)
