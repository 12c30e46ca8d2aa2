"""The collision rule's contact conventions (issue 8): ``contact="allowed"`` (GPPC any-angle rules)
against an exact brute force, never stricter than ``"forbidden"``, and through build_problem,
plan, follow and the command line.

Coordinates: pixel (x, y) is the closed square [x - 1/2, x + 1/2] x [y - 1/2, y + 1/2] around its
centre; segments join pixel centres (integers); outside the map is blocked.
"""
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import brute_allowed, crosses_interior, on_segment

from conftest import needs_shared, shared
from fuzzy_acs_jax import cli, maps
from fuzzy_acs_jax.cli import commands
from fuzzy_acs_jax.exact import optimal_path
from fuzzy_acs_jax.graph import ProblemError, build, geometry, segment_contacts
from fuzzy_acs_jax.graph.geometry import _feasible_offsets, _feasible_pairs, _padded_free
from fuzzy_acs_jax.pipeline import following


def test_brute_force_itself_on_hand_cases():
    """The brute force's three clauses, on segments with corner / half-integer endpoints too."""
    b = np.zeros((4, 4), bool)
    b[1, 1] = b[1, 2] = True  # two blocked pixels side by side, sharing the edge x = 1.5, y in [0.5, 1.5]
    assert not brute_allowed(b, (Fraction(3, 2), 0), (Fraction(3, 2), 2))  # along the shared edge
    assert brute_allowed(b, (0, Fraction(1, 2)), (3, Fraction(1, 2)))       # along their outer boundary
    assert not brute_allowed(b, (1, 0), (1, 2))                             # through an interior
    d = np.zeros((4, 4), bool)
    d[1, 1] = d[2, 2] = True  # diagonally touching at the corner (1.5, 1.5)
    assert not brute_allowed(d, (1, 2), (2, 1))                             # squeezes through the corner
    assert brute_allowed(d, (0, 2), (1, 3))                                 # elsewhere
    d[2, 2] = False
    assert brute_allowed(d, (1, 2), (2, 1))                                 # one square: grazing its corner


# ------------------------------------------------------------------------------------------------
# The rule against the brute force
# ------------------------------------------------------------------------------------------------
@given(st.integers(-11, 11), st.integers(-11, 11))
@settings(max_examples=200, deadline=None)
def test_segment_contacts_are_the_open_squares_and_corner_pixels(dx, dy):
    cells, pairs = segment_contacts(dx, dy)
    got = {tuple(c) for c in cells.tolist()}
    want = {(cx, cy) for cx in range(min(0, dx) - 1, max(0, dx) + 2) for cy in range(min(0, dy) - 1, max(0, dy) + 2)
            if crosses_interior((0, 0), (dx, dy), cx, cy)}
    assert got == want and len(got) == len(cells)
    # the corner-only pixels: touched (closed square) but not crossed (open square), two per corner
    touched = {tuple(c) for c in geometry.segment_cells(dx, dy).tolist()}
    assert {tuple(c) for c in pairs.reshape(-1, 2).tolist()} == touched - want
    for b, d in pairs.tolist():  # the two pixels of a pair are diagonal neighbours; their corner is on the segment
        assert abs(b[0] - d[0]) == 1 and abs(b[1] - d[1]) == 1
        assert on_segment((0, 0), (dx, dy), (Fraction(b[0] + d[0], 2), Fraction(b[1] + d[1], 2)))


def _segments(rng, h, w, n):
    """n integer segments on an h x w map: random, axis-aligned, 45-degree and corner-grazing
    (direction (u, v) with u, v odd, through pixel corners)."""
    out = []
    for k in range(n):
        p = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        kind = k % 4
        if kind == 0:
            q = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        elif kind == 1:
            q = (p[0], int(rng.integers(0, h))) if rng.random() < 0.5 else (int(rng.integers(0, w)), p[1])
        else:
            u, v = ((1, 1) if kind == 2 else tuple(int(c) for c in rng.choice([1, 3, 5], 2)))
            u, v = u * int(rng.choice([-1, 1])), v * int(rng.choice([-1, 1]))
            m = int(rng.integers(1, 4))
            q = (p[0] + m * u, p[1] + m * v)  # may leave the map: then infeasible
        out.append((p, q))
    return out


@given(st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_allowed_equals_brute_force_on_random_maps(seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(4, 9)), int(rng.integers(4, 9))
    blocked = rng.random((h, w)) < rng.choice([0.15, 0.3, 0.5])
    for p, q in _segments(rng, h, w, 48):
        got = geometry.segment_feasible(blocked, p, q, "allowed")
        assert got == brute_allowed(blocked, p, q), (p, q, blocked.astype(int))
        if geometry.segment_feasible(blocked, p, q):  # never stricter than "forbidden"
            assert got, (p, q)


@pytest.mark.parametrize("seed", [0, 1])
def test_vectorised_rule_equals_the_reference(seed):
    """_feasible_offsets (one gather per offset) and _feasible_pairs (one gather) with contact="allowed"
    give segment_feasible(..., "allowed") for every source; "forbidden" moves are a subset."""
    rng = np.random.default_rng(seed)
    blocked = rng.random((14, 17)) < 0.3
    offsets = geometry.stencil_offsets(1, 5.0)
    pad = 8
    free_pad = _padded_free(blocked, pad)
    src = np.argwhere(np.ones_like(blocked))[:, ::-1]  # every pixel (x, y), blocked ones too
    allowed = _feasible_offsets(free_pad, pad, src, offsets, "allowed")
    forbidden = _feasible_offsets(free_pad, pad, src, offsets, "forbidden")
    assert not (forbidden & ~allowed).any()  # never stricter
    assert (allowed & ~forbidden).any()     # and really looser here
    for i in rng.choice(len(src), 40, replace=False):
        for k, (dx, dy) in enumerate(offsets):
            p = tuple(int(v) for v in src[i])
            assert allowed[i, k] == geometry.segment_feasible(blocked, p, (p[0] + dx, p[1] + dy), "allowed")
    pick = rng.choice(len(src) * len(offsets), 400, replace=False)
    si, ki = pick // len(offsets), pick % len(offsets)
    np.testing.assert_array_equal(_feasible_pairs(free_pad, pad, src[si], offsets[ki], "allowed"), allowed[si, ki])
    np.testing.assert_array_equal(_feasible_pairs(free_pad, pad, src[si], offsets[ki]), forbidden[si, ki])


def _moves(prob):
    nbr = np.asarray(prob.graph.nbr)
    rows, cols = np.nonzero(nbr >= 0)
    return set(zip(rows.tolist(), nbr[rows, cols].tolist()))


def test_build_problem_allowed_moves_equal_brute_force_and_contain_forbidden():
    rng = np.random.default_rng(3)
    occ = rng.random((15, 19)) < 0.25
    free = np.argwhere(~occ)
    off = free[(free[:, 0] % 2 == 1) | (free[:, 1] % 2 == 1)]  # off the lattice: start/goal slots are tested too
    a, b = off[rng.choice(len(off), 2, replace=False)]
    kw = dict(spacing=2, radius=6.5, robot_radius=0, n_rays=8)
    pa = build.build_problem(maps.from_array(occ), (a[1], a[0]), (b[1], b[0]), contact="allowed", **kw)
    pf = build.build_problem(maps.from_array(occ), (a[1], a[0]), (b[1], b[0]), **kw)
    assert pa.contact == "allowed" and pa.summary()["contact"] == "allowed" and pf.contact == "forbidden"
    assert np.array_equal(pa.xy, pf.xy)
    ma, mf = _moves(pa), _moves(pf)
    assert mf <= ma and len(ma) > len(mf)
    xy, start, goal = pa.xy.astype(int), int(pa.graph.start), int(pa.graph.goal)
    want = set()
    for i in range(len(xy)):
        for j in range(len(xy)):
            if i == j or i == goal or j == start or math.dist(xy[i], xy[j]) > pa.radius:
                continue
            if (j < pa.n_lattice or j == goal) and brute_allowed(occ, xy[i], xy[j]):
                want.add((i, j))
    assert ma == want


# ------------------------------------------------------------------------------------------------
# Hand cases, the optimum, validation, follow and the command line
# ------------------------------------------------------------------------------------------------
def corner_map():
    """2 x 2 px: pixel (1, 0) blocked. The diagonal (0, 0) -> (1, 1) grazes its corner (0.5, 0.5)."""
    occ = np.zeros((2, 2), bool)
    occ[0, 1] = True
    return occ


def test_corner_graze_is_feasible_only_when_allowed():
    occ = corner_map()
    assert geometry.segment_feasible(occ, (0, 0), (1, 1), "allowed")
    assert not geometry.segment_feasible(occ, (0, 0), (1, 1), "forbidden")
    assert not geometry.segment_feasible(occ, (0, 0), (1, 1))  # the default is "forbidden"
    occ2 = occ.copy()
    occ2[1, 0] = True  # and (0, 1): now the diagonal squeezes between two blocked pixels
    assert not geometry.segment_feasible(occ2, (0, 0), (1, 1), "allowed")
    m = maps.from_array(occ)
    kw = dict(spacing=1, radius=1.5, robot_radius=0, n_rays=8)
    la = optimal_path(build.build_problem(m, (0, 0), (1, 1), contact="allowed", **kw)).length
    lf = optimal_path(build.build_problem(m, (0, 0), (1, 1), **kw)).length
    assert la == pytest.approx(math.sqrt(2)) and lf == pytest.approx(2.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_wavefront_follows_the_convention(seed):
    """At spacing 1 and radius 1.5 the move graph is the 8-connected grid with the convention's
    diagonal rule, so the wavefront distance from the start is the exact optimum, for both."""
    rng = np.random.default_rng(seed)
    occ = rng.random((9, 11)) < 0.3
    free = np.argwhere(~occ)
    a, b = free[rng.choice(len(free), 2, replace=False)]
    for contact in geometry.CONTACTS:
        prob = build.build_problem(maps.from_array(occ), (a[1], a[0]), (b[1], b[0]), spacing=1, radius=1.5,
                                     robot_radius=0, n_rays=8, contact=contact)
        opt = optimal_path(prob)
        geo = float(prob.graph.goal_geo[int(prob.graph.start)])
        assert opt.success and geo == pytest.approx(opt.length, rel=1e-6), contact
    m = maps.from_array(corner_map())
    geo = {c: float(build.build_problem(m, (0, 0), (1, 1), spacing=1, radius=1.5, robot_radius=0, n_rays=8,
                                          contact=c).graph.goal_geo[0]) for c in geometry.CONTACTS}
    assert geo == pytest.approx({"forbidden": 2.0, "allowed": math.sqrt(2)})


@needs_shared
def test_allowed_optimum_is_never_longer_on_a_movingai_map():
    """random-32-32-20 (20 % single blocked cells: many corners to graze), queries as given
    (cell centres); the MovingAI octile optimum (no corner cutting) bounds both from above."""
    m = maps.load_map(shared("movingai", "random-32-32-20.map"))
    scen = maps.load_scen(shared("movingai", "random-32-32-20-random-1.scen"))
    n_shorter = 0
    for row in (scen[60], scen[120], scen[300]):
        start, goal = row.start, row.goal
        kw = dict(spacing=1, radius=3.0, robot_radius=0, n_rays=8)
        lf = optimal_path(build.build_problem(m, start, goal, **kw)).length
        la = optimal_path(build.build_problem(m, start, goal, contact="allowed", **kw)).length
        assert math.isfinite(lf) and lf <= row.optimal_length * (1 + 1e-6), (start, goal, lf)
        assert la <= lf * (1 + 1e-6), (start, goal, la, lf)
        n_shorter += la < lf * (1 - 1e-6)
    assert n_shorter >= 1


@pytest.mark.parametrize("bad", ["Allowed", "none", "", None, 1])
def test_bad_contact_is_refused_before_anything_runs(bad, monkeypatch):
    m = maps.from_array(corner_map())
    with pytest.raises(ProblemError, match=r"contact must be one of 'forbidden', 'allowed', got"):
        build.build_problem(m, (0, 0), (1, 1), spacing=1, radius=1.5, robot_radius=0, contact=bad)
    from fuzzy_acs_jax.pipeline import planning as planner

    monkeypatch.setattr(planner, "build_problem", lambda *a, **k: pytest.fail("built before checking contact"))
    with pytest.raises(ProblemError, match=r"plan contact must be one of 'forbidden', 'allowed'"):
        planner.plan("no/such/map.map", (0, 0), (1, 1), contact=bad)  # before the map is even loaded
    with pytest.raises(ValueError, match=r"contact must be one of 'forbidden', 'allowed'"):
        following.check_segments([(0, 0), (1, 1)], corner_map(), 0.0, contact=bad)


class _Reached(Exception):
    """Raised by a stub rollout: the segment check passed."""


def _fake_plan(contact):
    from fuzzy_acs_jax.colony import ColonyConfig, Params
    from fuzzy_acs_jax.pipeline import PlanResult

    occ = np.zeros((6, 6), bool)
    occ[2, 3] = True  # pixel (3, 2); the move (2, 2) -> (3, 3) grazes its corner (2.5, 2.5)
    prob = build.build_problem(maps.from_array(occ, resolution_m=1.0), (1, 1), (4, 4), spacing=1, radius=2,
                                 robot_radius=0, n_rays=8, contact=contact)
    wp = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [4.0, 4.0]])
    return PlanResult(True, "", 3 * math.sqrt(2), wp, None, None, None, prob, Params(), ColonyConfig(), 0, "x", {})


def test_follow_checks_with_the_plans_convention(monkeypatch):
    def stub(*a, **k):
        raise _Reached

    monkeypatch.setattr(following, "rollout", stub)
    allowed = _fake_plan("allowed")
    with pytest.raises(_Reached):  # the corner graze passes the plan's own ("allowed") check
        following.follow(allowed)
    with pytest.raises(ValueError, match="plan was made with contact='allowed'"):
        following.follow(allowed, contact="forbidden")
    with pytest.raises(ValueError, match="waypoint segment 1 from .2, 2. to .3, 3. px crosses an obstacle"):
        following.follow(_fake_plan("forbidden").waypoints, allowed.problem.map)  # bare waypoints: forbidden
    with pytest.raises(_Reached):
        following.follow(allowed.waypoints, allowed.problem.map, contact="allowed")


def test_cli_contact_option(tmp_path, capsys, monkeypatch):
    assert cli.CONTACTS == geometry.CONTACTS
    for command in ("plan", "follow"):
        assert cli.main([command, "--help"]) == 0
        flat = " ".join(capsys.readouterr().out.split())
        assert "--contact {forbidden,allowed}" in flat and "a zero-clearance contact is a collision" in flat
        assert "any-angle" in flat

    monkeypatch.setattr(commands, "plan", lambda *a, **k: pytest.fail("planned before rejecting --contact"))
    assert cli.main(["plan", "--contact", "touching"]) == 2
    err = capsys.readouterr().err
    assert "--contact" in err and "'forbidden', 'allowed'" in err and len(err.strip().splitlines()) == 1
    # follow --waypoints: the plan file's convention, a different --contact is an error
    occ = np.zeros((6, 6), int)
    occ[2, 3] = 1
    mp = tmp_path / "m.txt"
    np.savetxt(mp, occ, fmt="%d")
    plan_json = tmp_path / "plan.json"
    import json

    wp = [[1, 1], [2, 2], [3, 3], [4, 4]]
    plan_json.write_text(json.dumps({"success": True, "waypoints": wp,
                                     "problem": {"map": str(mp), "contact": "allowed"}}))
    assert cli.main(["follow", "--waypoints", str(plan_json), "--contact", "forbidden"]) == 2
    assert "was made with contact allowed" in capsys.readouterr().err
    seen = {}

    def fake_follow(path, m, **kw):
        seen.update(kw)
        following.check_segments(path, m.occupied, 0.0, kw["contact"])
        raise _Reached

    monkeypatch.setattr(commands, "follow", fake_follow)
    with pytest.raises(_Reached):
        cli.main(["follow", "--waypoints", str(plan_json)])
    assert seen["contact"] == "allowed"
    plan_json.write_text(json.dumps({"success": True, "waypoints": wp, "problem": {"map": str(mp)}}))  # older file
    assert cli.main(["follow", "--waypoints", str(plan_json)]) == 2  # checked as "forbidden": the graze is refused
    assert "crosses an obstacle" in capsys.readouterr().err
