"""navigate(): plan -> refine -> follow as one measured run, its verdict, JSON and CLI.

One small problem (a 40 x 40 px map at 5 cm per pixel, spacing 3, 10 iterations) shared by every
test that plans, so the colony and the rollout compile once for the module.
"""
import dataclasses
import json
import math

import numpy as np
import pytest

from fuzzy_acs_jax import NavigateResult, follow, maps, navigate, plan
from fuzzy_acs_jax.cli import main
from fuzzy_acs_jax.pipeline import navigation
from fuzzy_acs_jax.pipeline import planning as planner
from fuzzy_acs_jax.pursuit import NAVIGATE_PURSUIT

RES = 0.05
START, GOAL = (6, 33), (34, 6)
KW = dict(spacing=3, radius=12, preset="default", n_iters=10, seed=1)
CLI_KW = ["--start", "6", "33", "--goal", "34", "6", "--spacing", "3", "--radius", "12", "--iters", "10",
          "--seed", "1"]
VOLATILE = ("timing", "versions", "provenance")


def _occupied():
    occ = np.zeros((40, 40), bool)
    occ[8:30, 14:18] = True
    return occ


@pytest.fixture(scope="module")
def tiny():
    return maps.from_array(_occupied(), resolution_m=RES, source="tiny")


@pytest.fixture(scope="module")
def nav(tiny):
    return navigate(tiny, START, GOAL, **KW)


def _stable(d):
    return {k: v for k, v in d.items() if k not in VOLATILE}


def test_verdict_is_the_follow_metrics_and_the_robot_planned_for_drives(nav):
    assert isinstance(nav, NavigateResult) and nav.plan.success and nav.follow is not None
    m = nav.follow.metrics
    assert nav.reached is m["reached"] is True and nav.collided is m["collided"]
    assert nav.time_to_goal_s == m["time_to_goal_s"] and nav.min_clearance_m == m["min_clearance_m"]
    assert nav.path_length_m == m["executed_length_m"] and nav.cross_track_max_m == m["cross_track_max_m"]
    # the default planning radius is the driving robot's 20 cm footprint plus half a pixel: 4.5 px at 5 cm
    # per pixel; the default controller is NAVIGATE_PURSUIT, driven regulated
    assert nav.plan.problem.robot_radius == pytest.approx(0.2 / RES + 0.5)
    assert nav.follow.params == NAVIGATE_PURSUIT and nav.follow.config.regulated is True
    assert not nav.collided and nav.min_clearance_m > 0 and nav.reason == ""
    line = nav.summary()
    assert line.startswith("reached the goal in") and \
        "at 0.05 m/px, robot radius 4.5 px (the 0.20 m footprint + half a pixel)" in line
    assert "at 0.05 m/px, robot radius 4.5 px (0.23 m)" in nav.plan.summary()
    assert "at 0.05 m/px, robot radius 4 px (0.20 m)" in nav.follow.summary()  # the footprint that drives
    assert set(nav.timing) == {"load_s", "plan_s", "follow_s", "total_s"}


def test_json_layout_and_sections_equal_plan_and_follow_run_separately(nav, tiny):
    d = nav.to_json()
    assert list(d)[:11] == ["reached", "collided", "time_to_goal_s", "min_clearance_m", "path_length_m",
                            "cross_track_max_m", "resolution_m", "robot_radius_m", "reason", "plan", "follow"]
    assert {"timing", "versions", "provenance"} <= set(d)
    json.dumps(d, allow_nan=False)
    assert d["resolution_m"] == RES and d["path_length_m"] == d["follow"]["metrics"]["executed_length_m"]
    p = plan(tiny, START, GOAL, robot_radius=0.2 / RES + 0.5, **KW)
    f = follow(p, params=NAVIGATE_PURSUIT)  # regulated: NAVIGATE_PURSUIT switches regulation terms on
    assert np.array_equal(p.waypoints, nav.plan.waypoints)
    assert _stable(d["plan"]) == _stable(json.loads(json.dumps(p.to_json())))
    assert _stable(d["follow"]) == _stable(json.loads(json.dumps(f.to_json())))


def test_refined_path_is_followed_with_the_exact_check(tiny):
    """Refined (1/64 px) waypoints pass follow's exact segment check: no allow_collisions needed."""
    nav = navigate(tiny, START, GOAL, refine="shortcut", **KW)
    assert nav.plan.refine == "shortcut" and nav.plan.length <= nav.plan.lattice_length
    assert np.array_equal(nav.follow.waypoints_px, nav.plan.waypoints) and nav.follow.metrics["steps"] > 0


def test_a_plan_for_a_smaller_robot_is_checked_against_the_footprint(tiny):
    """Planned for 4 px (20 cm), driven with a 30 cm footprint: the path passes 4.5 px from the wall."""
    from fuzzy_acs_jax import DiffDrive

    big = DiffDrive(footprint_radius_m=0.3)
    with pytest.raises(ValueError, match="crosses an obstacle of the map inflated by the robot radius \\(6 px\\)"):
        navigate(tiny, START, GOAL, robot=big, robot_radius=4, **KW)
    nav = navigate(tiny, START, GOAL, robot=big, robot_radius=4, allow_collisions=True, **KW)
    assert nav.collided and nav.min_clearance_m < 0 and "footprint hit an obstacle" in nav.reason
    assert "driven footprint radius 0.30 m" in nav.summary()


def test_unreachable_goal_is_a_result_without_nan(tmp_path):
    occ = np.zeros((20, 24), bool)
    occ[:, 10] = True
    m = maps.from_array(occ, resolution_m=RES, source="wall")
    nav = navigate(m, (5, 10), (16, 10), spacing=1, radius=3)
    assert nav.follow is None and not nav.plan.success
    assert nav.reached is False and nav.collided is False and nav.reason == nav.plan.reason
    assert "cannot be reached" in nav.reason
    assert (nav.time_to_goal_s, nav.min_clearance_m, nav.path_length_m, nav.cross_track_max_m) == (None,) * 4
    d = json.loads(json.dumps(nav.to_json(), allow_nan=False))
    assert d["follow"] is None and d["plan"]["success"] is False and d["reason"] == nav.reason
    assert nav.summary().startswith("no path, nothing driven:") and "0.05 m/px" in nav.summary()
    nav.gif(str(tmp_path / "still.gif"))
    assert (tmp_path / "still.gif").stat().st_size > 1000


def test_resolution_rules(tmp_path, tiny):
    grid = maps.save_movingai(tmp_path / "tiny.map", tiny)
    m, _, _ = maps.load_plan_map(grid, START, GOAL)
    assert m.resolution_m == 1.0 and maps.default_robot_radius(m) == 0.0  # a grid benchmark
    m, _, _ = maps.load_plan_map(grid, START, GOAL, RES)
    assert m.resolution_m == RES and maps.default_robot_radius(m, metric=True) == pytest.approx(4.0)
    assert maps.with_resolution(m, RES) is m
    # ROS YAML: its own resolution; the same value is fine, another one names the file and both
    from PIL import Image

    Image.fromarray(np.where(_occupied(), 0, 254).astype(np.uint8)).save(tmp_path / "ros.pgm")
    yml = tmp_path / "ros.yaml"
    yml.write_text("image: ros.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n")
    assert maps.load_plan_map(str(yml), START, GOAL, 0.05)[0].resolution_m == 0.05
    with pytest.raises(ValueError, match=r"ros\.yaml' has its own resolution 0\.05 m/px, but resolution_m=0\.1"):
        navigate(str(yml), START, GOAL, resolution_m=0.1)
    with pytest.raises(ValueError, match=r"built-in map .* own resolution 0\.02 m/px, but resolution_m=0\.05"):
        navigate(resolution_m=0.05)
    for bad in (0, -1.0, math.nan, math.inf, "x", True):  # checked before anything is loaded
        with pytest.raises(ValueError, match="resolution_m must be a"):
            navigate("/nonexistent.map", START, GOAL, resolution_m=bad)
        with pytest.raises(ValueError, match="resolution_m must be a"):
            plan("/nonexistent.map", START, GOAL, resolution_m=bad)


def test_cli_navigate_and_follow_take_the_resolution(tmp_path, tiny, capsys):
    grid = maps.save_movingai(tmp_path / "tiny.map", tiny)
    out = tmp_path / "nav.json"
    rc = main(["navigate", grid, *CLI_KW, "--resolution", "0.05", "--json", str(out)])
    line = capsys.readouterr().out
    assert rc == 0 and "reached the goal" in line and "at 0.05 m/px, robot radius 4.5 px" in line
    d = json.loads(out.read_text())
    assert list(d)[:3] == ["reached", "collided", "time_to_goal_s"] and d["reached"] is True
    assert d["resolution_m"] == 0.05 and d["plan"]["problem"]["robot_radius"] == pytest.approx(4.5)
    # navigate's defaults are plan --preset safe and follow --controller regulated; a plan file made with
    # --resolution carries it to follow --waypoints
    p, f = tmp_path / "p.json", tmp_path / "f.json"
    assert main(["plan", grid, *CLI_KW, "--resolution", "0.05", "--robot-radius", "4.5", "--preset", "safe",
                 "--json", str(p), "--quiet"]) == 0
    assert json.loads(p.read_text())["resolution_m"] == 0.05
    assert main(["follow", "--waypoints", str(p), "--controller", "regulated", "--json", str(f), "--quiet"]) == 0
    fd = json.loads(f.read_text())
    assert fd["resolution_m"] == 0.05 and fd["metrics"] == d["follow"]["metrics"]


@pytest.fixture
def no_planning(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("planned before rejecting a bad argument")
    monkeypatch.setattr(planner, "plan", boom)


@pytest.mark.parametrize("args, message", [
    (["--resolution", "0"], "--resolution must be a finite number > 0 (metres per pixel), got 0"),
    (["--resolution", "inf"], "--resolution must be a finite number > 0"),
    (["--lookahead", "-1"], "--lookahead must be a finite number > 0, got -1.0"),
    (["--dt", "0"], "--dt must be a finite number > 0"),
    (["--gif", "{d}/x.mp4"], "the animation is written as GIF only"),
    (["{d}/m.txt"], "--start X Y and --goal X Y are required with a MAP"),
    (["{d}/r.yaml", "--start", "1", "1", "--goal", "2", "2", "--resolution", "0.1"], "has its own resolution 0.05"),
    (["--controller", "tuned", "--mode", "geometric"], "--controller tuned tunes for --mode matlab"),
    (["--controller", "tuned", "--closed-loop"], "--controller tuned with --closed-loop"),
    (["--controller", "fast"], "argument --controller: invalid choice: 'fast'"),
])
def test_cli_bad_values_exit_2_with_one_line_and_write_nothing(args, message, tmp_path, capsys, no_planning):
    (tmp_path / "m.txt").write_text("0 0\n0 0\n")
    from PIL import Image

    Image.fromarray(np.full((4, 4), 254, np.uint8)).save(tmp_path / "r.pgm")
    (tmp_path / "r.yaml").write_text("image: r.pgm\nresolution: 0.05\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    d = str(tmp_path)
    rc = main(["navigate", *[a.format(d=d) for a in args], "--json", f"{d}/out.json"])
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and message in lines[0], err
    assert out == "" and sorted(p.name for p in tmp_path.iterdir()) == before


def test_tune_tunes_the_planned_path_then_follows_it_regulated(tiny, monkeypatch, no_planning):
    """navigate(tune=True): tune_for_path gets the plan's waypoints and the start controller, and its
    result is what the robot drives, regulated; bad combinations fail before planning."""
    for kw, message in [(dict(mode="geometric"), "tunes the regulated controller with mode 'matlab'"),
                        (dict(regulated=False), "regulated=False"), (dict(closed_loop=True), "choose one")]:
        with pytest.raises(ValueError, match=message):
            navigate(tiny, START, GOAL, tune=True, **kw, **KW)
    monkeypatch.undo()  # planning allowed from here
    calls = []

    def fake_tune(waypoints, m, *, robot, init, dt):
        calls.append((np.asarray(waypoints), m, init, dt))
        return dataclasses.replace(init, v_m_s=0.5)

    monkeypatch.setattr(navigation, "tune_for_path", fake_tune)
    nav = navigate(tiny, START, GOAL, tune=True, **KW)
    (wp, m, init, dt), = calls
    assert np.array_equal(wp, nav.plan.waypoints) and m is nav.plan.problem.map and init == NAVIGATE_PURSUIT
    assert dt == 0.1 and nav.follow.params == dataclasses.replace(NAVIGATE_PURSUIT, v_m_s=0.5)
    assert nav.follow.config.regulated is True and nav.timing["tune_s"] >= 0


def test_cli_navigate_help(capsys):
    assert main(["navigate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for flag in ("--resolution", "--refine", "--lookahead", "--allow-collisions", "--gif", "--optimal", "--json",
                 "time_to_goal_s", "exit status", "2 bad input"):
        assert flag in text
    assert main(["--help"]) == 0 and "fuzzy-acs navigate" in capsys.readouterr().out
    assert main(["plan", "--help"]) == 0 and "--resolution" in capsys.readouterr().out
