"""``navigate(scene=...)`` and ``fuzzy-acs navigate --scene`` (issue 21 item 5): the loop's verdict
agrees with its own trajectory and with the host's scene geometry; the JSON's top-level keys; bad
scenes are one line and exit 2 before any planning."""
import json
import os

import numpy as np
import pytest

from fuzzy_acs_jax import navigate, plotting
from fuzzy_acs_jax.cli import commands
from fuzzy_acs_jax.pipeline import planning

CROSSING = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "scenes", "crossing.toml")
#: the keys issue 21 asks at the JSON's top level
TOP_KEYS = ("reached", "collided", "collided_with", "time_to_goal_s", "distance_m", "replans", "min_clearance_m",
            "min_separation_m", "work_per_replan")


def test_navigate_through_a_scene(tmp_path):
    run = navigate(scene=CROSSING, seed=0, n_iters=20)
    res = run.map.resolution_m
    p = run.poses_px
    assert len(p) == run.steps + 1
    # the loop's distance is its trajectory's length
    assert np.sum(np.hypot(*np.diff(p[:, :2], axis=0).T)) * res == pytest.approx(run.distance_m, rel=1e-4)
    assert run.reached and not run.collided and run.collided_with is None, run.summary()
    assert run.time_to_goal_s == pytest.approx(run.steps * run.settings["dt"], abs=1e-4)
    goal = np.asarray(run.plan.problem.goal_xy, float)
    assert np.hypot(*(p[-1, :2] - goal)) * res <= float(run.params.goal_radius_m) + 1e-6
    # the separation from the discs, from the host's Scene.position, matches the JAX world's
    sep = plotting._separation_m(run, plotting._disc_tracks(run, run.times_s))
    assert sep.min() == pytest.approx(run.min_separation_m, abs=2e-3)
    assert run.min_separation_m > 0 and run.min_clearance_m > 0
    assert run.work_per_replan == 10 * 10 and run.replans >= 1  # the door and the discs are on the static plan
    run.save_json(str(tmp_path / "run.json"))
    d = json.load(open(tmp_path / "run.json"))
    assert list(d)[: len(TOP_KEYS)] == list(TOP_KEYS)
    assert {k: d[k] for k in TOP_KEYS} == {k: run.metrics[k] for k in TOP_KEYS}
    assert len(d["trajectory"]["poses_px"]) == run.steps + 1 and d["plan"]["success"]
    run.plot(str(tmp_path / "run.png"))
    assert os.path.getsize(tmp_path / "run.png") > 10_000
    # the GIF's beams: every beam ends within the sensor's range of its pose, 5 frames
    frames = plotting.scene_frames(run, 5)
    ends = run.beams_px(frames)
    reach = np.hypot(*(ends - run.poses_px[frames][:, None, :2]).transpose(2, 0, 1)) * res
    assert ends.shape[:2] == (5, 360) and reach.max() <= 4.0 + 1e-3 and reach.min() > 0
    run.gif(str(tmp_path / "run.gif"), max_frames=5)
    from PIL import Image
    assert Image.open(tmp_path / "run.gif").n_frames == 5


BAD = [
    ("[[obstacle]]\nradius_m = 0.2\nspeed_mps = 0.25\nwaypoints = [[300, 60], [900, 260]]\n", "off the 379 x 275 px map"),
    ("[[obstacle]]\nradius_m = 0.2\nspeed_mps = -1\nwaypoints = [[300, 60], [60, 260]]\n", "speed_mps: must be > 0"),
    ("[[obstacle]]\nradius_m = -0.2\nspeed_mps = 1\nwaypoints = [[300, 60], [60, 260]]\n", "radius_m: must be > 0"),
    ("[sensor]\nkind = 'lidar'\nrange_m = 0\n", "sensor.range_m: must be > 0"),
    ("[[obstacle]]\nradius_m = 0.2\nspeed_mps = 0.3\nwaypoints = [[52, 50], [60, 260]]\n",
     "obstacle[0] at t = 0 s overlaps the robot at the start"),
    ("[[blocked]]\nrect = [40, 40, 60, 60]\n", "blocked[0] is active at t = 0 s within the robot radius"),
]


@pytest.mark.parametrize("text, match", BAD)
def test_bad_scene_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch, text, match):
    monkeypatch.setattr(planning, "plan", lambda *a, **k: pytest.fail("planned before rejecting the scene"))
    f = tmp_path / "bad.toml"
    f.write_text(text)
    assert commands.main(["navigate", "--scene", str(f), "--quiet"]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and match in lines[0] and "bad.toml" in lines[0], lines


@pytest.mark.parametrize("args, match", [
    (("--cold-start",), "--warm-start/--cold-start set the replanning loop through a scene: give --scene"),
    (("--replanner", "exact", "--period", "5"), "--replanner --period set the replanning loop"),
    (("--scene", CROSSING, "--closed-loop"), "not with --closed-loop"),
    (("--scene", "absent.toml"), "--scene 'absent.toml': no such file"),
])
def test_scene_options_are_checked_first(capsys, monkeypatch, args, match):
    monkeypatch.setattr(commands, "navigate", lambda *a, **k: pytest.fail("navigated before rejecting the flags"))
    assert commands.main(["navigate", *args, "--quiet"]) == 2
    assert match in capsys.readouterr().err


def test_navigate_scene_keywords_need_a_scene():
    with pytest.raises(ValueError, match="pass scene="):
        navigate(replanner="exact")
    with pytest.raises(ValueError, match="replanner must be one of"):
        navigate(scene=CROSSING, replanner="dstar")
