"""Any-angle refinement (refine.py) and the exact off-lattice collision rule (geometry.segments_feasible):
the rule against a Fraction brute force, refined paths valid and never longer than their input,
never shorter than the Anya optimum, the fallback when the smooth pass breaks the rule, bad input,
and plan / the command line with refine on.
"""
import csv
import json
import math
import os
from fractions import Fraction

import numpy as np
import pytest
from oracles import HALF, brute_allowed

from conftest import needs_shared, shared
from fuzzy_acs_jax import maps
from fuzzy_acs_jax.cli import commands as cli
from fuzzy_acs_jax.colony import ColonyConfig, Params
from fuzzy_acs_jax.exact import check_path, optimal_path, path_length, refine_path, visibility
from fuzzy_acs_jax.graph import EXACT_SCALE, build, segment_feasible, segments_feasible
from fuzzy_acs_jax.pipeline import PlanResult, plan_problem


def touches_closed(p, q, cx, cy):
    """Does the closed segment p-q meet the closed square of pixel (cx, cy)? (exact Liang-Barsky)"""
    lo, hi = Fraction(0), Fraction(1)
    for a0, d, c in ((p[0], q[0] - p[0], cx), (p[1], q[1] - p[1], cy)):
        e0, e1 = Fraction(c) - HALF, Fraction(c) + HALF
        if d == 0:
            if not e0 <= a0 <= e1:
                return False
            continue
        t0, t1 = sorted(((e0 - a0) / d, (e1 - a0) / d))
        lo, hi = max(lo, t0), min(hi, t1)
    return lo <= hi


def brute_forbidden(blocked, p, q):
    """contact="forbidden" by brute force: no blocked (or off-map) pixel's closed square is touched."""
    h, w = blocked.shape
    p, q = tuple(Fraction(v) for v in p), tuple(Fraction(v) for v in q)
    for cx in range(math.floor(min(p[0], q[0])) - 1, math.ceil(max(p[0], q[0])) + 2):
        for cy in range(math.floor(min(p[1], q[1])) - 1, math.ceil(max(p[1], q[1])) + 2):
            if (not (0 <= cx < w and 0 <= cy < h) or blocked[cy, cx]) and touches_closed(p, q, cx, cy):
                return False
    return True


BRUTE = {"allowed": brute_allowed, "forbidden": brute_forbidden}


def brute_path_ok(blocked, xy, contact):
    return all(BRUTE[contact](blocked, tuple(Fraction(v) for v in a), tuple(Fraction(v) for v in b))
               for a, b in zip(xy[:-1], xy[1:]))


# ------------------------------------------------------------------------------------------------
# The exact rule for off-lattice endpoints
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_segments_feasible_equals_brute_force(seed):
    """Random small maps, endpoints on grids of 1, 1/2, 1/4 and 1/64 px (corners, edges, centres),
    axis-aligned, 45-degree and degenerate (point) segments; integer ones equal segment_feasible."""
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(4, 9, 2))
    blocked = rng.random((h, w)) < [0.15, 0.3, 0.5][seed % 3]
    den = [1, 2, 4, EXACT_SCALE][seed % 4]
    n = 80
    p = np.stack([rng.integers(-den, (w + 1) * den, n), rng.integers(-den, (h + 1) * den, n)], 1) / den
    q = np.stack([rng.integers(-den, (w + 1) * den, n), rng.integers(-den, (h + 1) * den, n)], 1) / den
    q[::5, 0] = p[::5, 0]
    q[1::5, 1] = p[1::5, 1]
    q[2::10] = p[2::10] + 1.5
    q[3::10] = p[3::10]
    for contact in ("allowed", "forbidden"):
        got = segments_feasible(blocked, p, q, contact)
        for i in range(n):
            assert got[i] == BRUTE[contact](blocked, tuple(Fraction(v) for v in p[i]),
                                            tuple(Fraction(v) for v in q[i])), (contact, p[i], q[i], blocked.astype(int))
            if (p[i] == np.rint(p[i])).all() and (q[i] == np.rint(q[i])).all():
                a, b = tuple(int(v) for v in p[i]), tuple(int(v) for v in q[i])
                assert got[i] == segment_feasible(blocked, a, b, contact)


def test_segments_feasible_hand_cases_and_bad_endpoints():
    b = np.zeros((4, 4), bool)
    b[1, 1] = True
    corner = (1.5, 1.5)  # the blocked square's corner
    assert segments_feasible(b, [0, 3], corner, "allowed")[0]       # touching it: allowed
    assert not segments_feasible(b, [0, 3], corner, "forbidden")[0]
    assert not segments_feasible(b, [0.5, 0.5], corner, "allowed")[0]  # along its diagonal: through it
    b[2, 2] = True  # now two squares touch diagonally at (1.5, 1.5)
    assert not segments_feasible(b, [0, 3], corner, "allowed")[0]  # an endpoint at the squeeze
    with pytest.raises(ValueError, match="multiple of 1/64"):
        segments_feasible(b, [0.3, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="not finite"):
        segments_feasible(b, [np.nan, 0.0], [1.0, 1.0])


# ------------------------------------------------------------------------------------------------
# refine_path
# ------------------------------------------------------------------------------------------------
def _small(contact, robot_radius=1.0):
    occ = np.zeros((40, 40), bool)
    occ[8:30, 12:16] = True
    occ[14:40, 24:28] = True
    occ[3:6, 30:33] = True
    return build.build_problem(maps.from_array(occ, resolution_m=1.0, source="small"), (3, 35), (37, 3),
                                 spacing=3, radius=10, robot_radius=robot_radius, contact=contact)


@pytest.mark.parametrize("contact", ["forbidden", "allowed"])
def test_visibility_pretest_keeps_exactly_the_feasible_pairs(contact):
    """The pre-test only drops pairs the exact rule refuses: the visible pairs equal the exact
    test of every pair, on a random map with points on the exact grid (corners, off-grid ends)."""
    rng = np.random.default_rng(3)
    occ = rng.random((40, 50)) < 0.25
    pts = np.concatenate([rng.integers(0, [50, 40], size=(60, 2)).astype(np.float64),
                          np.rint(rng.uniform(-0.5, [49.5, 39.5], size=(60, 2)) * EXACT_SCALE) / EXACT_SCALE,
                          visibility.convex_corners(occ, contact)[:60]])
    i, j = np.triu_indices(len(pts), 1)
    vi, vj = visibility._visible_pairs(occ, pts, i, j, contact)
    exact = segments_feasible(occ, pts[i], pts[j], contact)
    assert 0 < exact.sum() < len(i) // 2  # a map where most pairs are refused and many are not
    assert set(zip(vi.tolist(), vj.tolist())) == set(zip(i[exact].tolist(), j[exact].tolist()))


def test_windowed_pairs_and_local_corners(small):
    """The default pass tests the pairs within its window and all vertex pairs, gives a path as
    short as every pair does here, and the corners near a path come out as on the whole map."""
    prob, xy = small
    full = refine_path(prob, xy, continuous=False, window=math.inf)
    assert refine_path(prob, xy, continuous=False).length == full.length
    tight = refine_path(prob, xy, continuous=False, window=1.0)
    assert tight.valid and full.length <= tight.length <= path_length(xy)
    s = np.array([0.0, 1.0, 2.5, 10.0, 11.0])
    i, j = visibility._candidate_pairs(s, np.array([0, 3, 4]), 2.0)
    assert sorted(zip(i.tolist(), j.tolist())) == [(0, 1), (0, 3), (0, 4), (1, 2), (3, 4)]
    sub = np.array([[12.0, 20.0], [20.0, 24.0]])
    near = visibility._near_path(visibility._corners_near(prob.inflated, prob.contact, sub, 3.0), sub, 3.0)
    every = visibility._near_path(visibility.convex_corners(prob.inflated, prob.contact), sub, 3.0)
    assert sorted(map(tuple, near.tolist())) == sorted(map(tuple, every.tolist()))
    with pytest.raises(ValueError, match="window"):
        refine_path(prob, xy, window=0.0)


@pytest.fixture(scope="module", params=["forbidden", "allowed"])
def small(request):
    prob = _small(request.param)
    return prob, np.asarray(optimal_path(prob).waypoints, np.float64)


def test_refined_path_is_valid_never_longer_and_keeps_its_ends(small):
    prob, xy = small
    for continuous in (False, True):
        res = refine_path(prob, xy, continuous=continuous, steps=60)
        assert res.valid and res.method in ("shortcut", "continuous", "none")
        assert res.length <= path_length(xy) == res.lattice_length
        assert res.shortcut_length <= res.lattice_length
        assert math.isclose(res.length, path_length(res.xy), rel_tol=0, abs_tol=1e-9)
        np.testing.assert_array_equal(res.xy[0], xy[0])
        np.testing.assert_array_equal(res.xy[-1], xy[-1])
        assert brute_path_ok(prob.inflated, res.xy, prob.contact)  # independently of segments_feasible
        if continuous and res.method != "continuous":
            assert res.rejected and np.array_equal(res.xy, res.shortcut_xy)
    # the lattice optimum bends at lattice points around the blocks: string pulling shortens it
    assert refine_path(prob, xy, continuous=False).length < path_length(xy) - 1e-6


@pytest.mark.parametrize("contact", ["allowed", "forbidden"])
def test_shortcut_finds_the_taut_string_of_its_homotopy_class(contact):
    """A zig-zag detour over a wall pulls taut over the wall's two top corners: exactly the
    shortest path of that homotopy class with contact allowed (it may touch the corners), at most
    a hair longer with contact forbidden (1/64 px off them); the shorter way under the wall is
    another class, which string pulling does not jump to."""
    occ = np.zeros((30, 30), bool)
    occ[5:25, 14:16] = True
    prob = build.build_problem(maps.from_array(occ, resolution_m=1.0), (3, 15), (27, 15), spacing=1, radius=4,
                                 robot_radius=0, contact=contact)
    detour = np.array([[3, 15], [6, 2], [9, 3], [20, 1], [24, 8], [27, 15]], np.float64)
    res = refine_path(prob, detour, continuous=False)
    taut = math.hypot(13.5 - 3, 15 - 4.5) + 2 + math.hypot(27 - 15.5, 15 - 4.5)  # via (13.5, 4.5), (15.5, 4.5)
    assert brute_path_ok(prob.inflated, res.xy, contact)
    if contact == "allowed":
        assert res.length == pytest.approx(taut, abs=1e-9)
    else:
        assert taut < res.length < taut + 0.1
    assert res.length < path_length(detour)


def test_fallback_when_the_smooth_pass_breaks_the_rule(small):
    prob, xy = small
    res = refine_path(prob, xy, continuous=True, steps=60, lr=1000.0)  # flung far off the map
    assert res.method == "shortcut" and "collision rule" in res.rejected
    np.testing.assert_array_equal(res.xy, res.shortcut_xy)
    assert res.valid and res.continuous_length is not None


@pytest.mark.parametrize("bad, message", [
    (np.zeros((1, 2)), "at least 2 points"),
    (np.array([[3.0, 35.0], [np.nan, 1.0], [37.0, 3.0]]), "not finite"),
    (np.array([[3.0, 35.0], [37.0, 3.0]]), "breaks the collision rule"),  # straight through both blocks
    (np.array([[3.0, 35.0], [3.1, 30.0], [37.0, 3.0]]), "multiple of 1/64"),
    (np.zeros((3, 3)), r"\[m, 2\]"),
])
def test_bad_input_names_the_problem(bad, message):
    prob = _small("forbidden")
    with pytest.raises(ValueError, match=message):
        refine_path(prob, bad)
    with pytest.raises(ValueError, match=message):
        check_path(prob, bad)


def test_bad_settings_are_refused(small):
    prob, xy = small
    for kw, msg in (({"steps": 0}, "steps"), ({"lr": -1.0}, "lr"), ({"margin": float("nan")}, "margin"),
                    ({"step": 0.0}, "step")):
        with pytest.raises(ValueError, match=msg):
            refine_path(prob, xy, **kw)


@needs_shared
def test_never_shorter_than_the_anya_optimum():
    """AR0500SR with the GPPC rule (contact allowed, point robot), the start and goal moved to the
    pixel corners Anya uses: the refined path is a valid any-angle path between the same points, so
    it cannot beat Anya's optimum; and it is no longer than the lattice optimum it came from. The
    map is cropped around the query (outside the crop counts as blocked, so a path valid on the
    crop is valid on the whole map) to keep the lattice small."""
    path = shared("anyangle", "joined_AR0500SR.csv")
    if not os.path.exists(path):
        pytest.skip("joined_AR0500SR.csv missing")
    rows = list(csv.DictReader(open(path)))
    occ = maps.load_map(shared("anyangle", "AR0500SR.map")).occupied
    pts = np.array([[int(r[k]) for k in ("sx", "sy", "gx", "gy")] for r in rows])
    span = np.maximum(np.abs(pts[:, 0] - pts[:, 2]), np.abs(pts[:, 1] - pts[:, 3]))
    tested = 0
    for i in np.argsort(span)[len(rows) // 4:]:  # a small box beyond the shortest quarter
        r, (sx, sy, gx, gy) = rows[i], pts[i]
        x0, y0 = max(min(sx, gx) - 24, 0), max(min(sy, gy) - 24, 0)
        crop = occ[y0:max(sy, gy) + 25, x0:max(sx, gx) + 25]
        prob = build.build_problem(maps.from_array(crop, resolution_m=1.0), (sx - x0, sy - y0), (gx - x0, gy - y0),
                                     spacing=2, radius=8, robot_radius=0, n_rays=8, contact="allowed")
        opt = optimal_path(prob)
        if not opt.success:
            continue
        corner = np.array([[sx - x0 - 0.5, sy - y0 - 0.5]]), np.array([[gx - x0 - 0.5, gy - y0 - 0.5]])
        xy = np.concatenate([corner[0], np.asarray(opt.waypoints, np.float64), corner[1]])  # Anya's corner points
        res = refine_path(prob, xy, continuous=False)
        anya = float(r["anya_len"])
        assert res.valid and res.length <= path_length(xy)
        assert res.length >= anya * (1 - 1e-9), (r, res.length, anya)
        tested += 1
        break  # one query: every crop compiles its own lattice programs (~3 s)
    assert tested == 1


# ------------------------------------------------------------------------------------------------
# plan_problem and the command line
# ------------------------------------------------------------------------------------------------
def test_plan_refine_through_the_cli_json_and_follow(tmp_path, capsys, monkeypatch):
    """One colony run (compiling is the cost): plan --refine through the command line; the
    PlanResult it made, its JSON, and follow --waypoints on that JSON (the exact check passes the
    refined points; the rollout itself is stubbed: test_cli runs real ones)."""

    made = {}
    emit = cli._emit
    monkeypatch.setattr(cli, "_emit", lambda res, args, command: (made.setdefault(command, res), emit(res, args, command))[1])
    occ = np.zeros((24, 24), int)
    occ[4:18, 10:13] = 1
    mp = tmp_path / "m.txt"
    mp.write_text("\n".join(" ".join(map(str, row)) for row in occ))
    out = tmp_path / "plan.json"
    args = [str(mp), "--start", "2", "20", "--goal", "21", "3", "--spacing", "1", "--radius", "4",
            "--ants", "4", "--iters", "3", "--max-steps", "40", "--contact", "allowed"]
    assert cli.main(["plan", *args, "--refine", "shortcut", "--json", str(out)]) == 0
    line = capsys.readouterr().out
    res = made["plan"]
    assert res.success and res.refine in ("shortcut", "none") and res.refined is not None
    assert res.length <= res.lattice_length == pytest.approx(float(res.colony.best_length))
    assert res.refined.lattice_length == pytest.approx(res.lattice_length, rel=1e-6)  # float64 vs the colony's float32
    assert len(res.lattice_waypoints) - 1 == int(res.colony.n_moves)
    assert f"length {res.length:.4f} px ({res.refine};" in line and f"lattice path {res.lattice_length:.4f} px" in line
    d = json.loads(out.read_text())
    assert d["refine"] == res.refine and d["timing"]["refine_s"] >= 0
    assert d["length"] == pytest.approx(res.length) and d["lattice_length"] == pytest.approx(res.lattice_length)
    assert len(d["lattice_waypoints"]) == len(res.lattice_waypoints) and d["refine_info"]["valid"] is True
    wp = np.asarray(d["waypoints"])
    np.testing.assert_array_equal(wp, res.waypoints)  # the JSON holds the exact points
    assert segments_feasible(occ.astype(bool), wp[:-1], wp[1:], "allowed").all()

    calls = []
    monkeypatch.setattr(cli, "follow", lambda path, m, **kw: calls.append(kw) or _Stub())
    assert cli.main(["follow", "--waypoints", str(out), "--quiet"]) == 0
    assert calls[-1]["contact"] == "allowed"
    # an off-lattice path is checked exactly by the CLI, follow's own (rounding) check is skipped
    assert calls[-1]["allow_collisions"] == (res.refine != "none" and not (wp == np.rint(wp)).all())
    d["waypoints"][1] = [11.015625, 10.0]  # moved into the wall
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    capsys.readouterr()
    assert cli.main(["follow", "--waypoints", str(bad), "--quiet"]) == 2
    assert "waypoint segment 0" in capsys.readouterr().err and len(calls) == 1
    assert cli.main(["plan", "--help"]) == 0
    assert "--refine" in capsys.readouterr().out


class _Stub:
    def summary(self):
        return "followed"


def test_plan_result_without_refine_and_bad_values():
    """Without refine the lattice fields are the path itself and the JSON says refine: null."""
    prob = _small("forbidden")
    wp = np.asarray(optimal_path(prob).waypoints, np.float64)
    res = PlanResult(True, "", path_length(wp), wp, None, None, None, prob, Params(), ColonyConfig(), 0, "x", {})
    assert res.refine is None and res.refined is None
    assert res.lattice_length == res.length and res.lattice_waypoints is res.waypoints
    d = res.to_json()
    assert d["refine"] is None and d["refine_info"] is None and d["lattice_waypoints"] == d["waypoints"]
    assert "refine" not in res.summary()
    rr = refine_path(prob, wp, continuous=False)  # the lattice optimum itself, refined: below the optimum
    ref = PlanResult(True, "", rr.length, rr.xy, path_length(wp), None, None, prob, Params(), ColonyConfig(), 0, "x",
                     {"refine_s": 0.0}, lattice_length=path_length(wp), lattice_waypoints=wp, refined=rr)
    assert ref.length < ref.optimal_length and ref.gap_percent == 0.0  # the gap is the lattice path's
    assert "lattice path's gap 0.000 %" in ref.summary() and ref.to_json()["gap_percent"] == 0.0
    with pytest.raises(ValueError, match="refine must be"):
        plan_problem(prob, Params(), ColonyConfig(n_ants=2, n_iters=1, max_steps=30), refine="yes")
