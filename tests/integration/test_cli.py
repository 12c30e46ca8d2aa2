import json
import types

import numpy as np
import pytest

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.cli import commands, main, progress


def run(capsys, *args):
    """main() in-process: (exit status, stdout, stderr)."""
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def one_error_line(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


@pytest.fixture
def no_planning(monkeypatch):
    """Fails the test if anything gets as far as planning (the checks must come first)."""
    def boom(*a, **k):
        raise AssertionError("planned before rejecting a bad argument")
    monkeypatch.setattr(commands, "plan", boom)


def test_help_explains_itself(capsys):
    rc, top, _ = run(capsys, "--help")
    assert rc == 0 and "plan" in top and "follow" in top and "379 x 275 px" in top
    rc, plan, _ = run(capsys, "plan", "--help")
    assert rc == 0
    for flag in ("--start", "--goal", "--spacing", "--radius", "--robot-radius", "--preset", "--ants", "--iters",
                 "--max-steps", "--seed", "--optimal", "--json", "--plot", "--threshold"):
        assert flag in plan
    flat = " ".join(plan.split())  # argparse wraps the help where it likes
    assert "x = column" in flat and "(default: 10 on the" in flat and "image maps only" in flat
    rc, follow, _ = run(capsys, "follow", "--help")
    assert rc == 0 and "--gif" in follow and "m/s" in follow and "rad/s" in follow
    for text in (top, plan, follow):
        flat = " ".join(text.split())
        assert "exit status" in flat and "success: false" in flat and "2 bad input" in flat


def test_version(capsys):
    import jax

    from fuzzy_acs_jax import __version__

    rc, out, _ = run(capsys, "--version")
    assert rc == 0 and out.startswith(f"fuzzy-acs {__version__} ") and f"jax {jax.__version__}" in out


def test_plan_end_to_end_json_and_plot(tmp_path, capsys):
    out, fig = tmp_path / "plan.json", tmp_path / "plan.png"
    rc, line, _ = run(capsys, "plan", "--preset", "thesis", "--iters", "12", "--seed", "2", "--optimal",
                      "--json", str(out), "--plot", str(fig))
    assert rc == 0
    assert "length" in line and "gap" in line and "compile" in line
    data = json.loads(out.read_text())
    assert data["success"] and data["waypoints"][0] == [50.0, 50.0] and data["waypoints"][-1] == [250.0, 250.0]
    assert data["optimal_length"] <= data["length"] and data["seed"] == 2
    assert data["config"]["max_steps"] == 10 and len(data["cost_history"]) == 12
    assert set(data["timing"]) >= {"compile_s", "run_s"} and "jax" in data["versions"]
    assert fig.stat().st_size > 10_000


def test_follow_end_to_end(tmp_path, capsys):
    plan_json, out, gif = tmp_path / "p.json", tmp_path / "f.json", tmp_path / "f.gif"
    assert main(["plan", "--iters", "6", "--json", str(plan_json), "--quiet"]) == 0
    assert main(["follow", "--waypoints", str(plan_json), "--json", str(out), "--gif", str(gif)]) == 0
    data = json.loads(out.read_text())
    assert data["reached"] is True and data["collided"] is False
    assert len(data["trajectory"]) == data["metrics"]["steps"] and gif.stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["plan", "/nonexistent/map.png", "--start", "1", "1", "--goal", "2", "2"], "does not exist"),
    (["plan", "--start", "-5", "10"], "outside the map"),
    (["plan", "--start", "0", "0"], "inside an obstacle"),
    (["plan", "--goal", "250", "263"], "within the robot radius"),
    (["plan", "--radius", "5"], "must be >= spacing"),
    (["plan", "--radius", "nan"], "NaN"),
    (["plan", "--param", "rho=1.5"], "rho = 1.5 is outside the allowed range [0, 1]"),
    (["plan", "--param", "q0=-1"], "q0"),
    (["plan", "--param", "alpha=-2"], "alpha"),
    (["plan", "--param", "beta1=nan"], "beta1"),
    (["plan", "--ants", "0"], "--ants must be >= 1"),
    (["plan", "--spacing", "0"], "--spacing must be >= 1"),
    (["plan", "--seed", "-1"], "--seed"),
    (["plan", "--seed", str(2 ** 64)], "--seed must be an integer in [0, 2**32)"),
    (["follow", "--speed", "0"], "--speed must be a finite number > 0"),
])
def test_bad_input_exits_2_with_a_named_error(args, message, capsys):
    rc, _, err = run(capsys, *args)
    assert rc == 2, err
    assert message in one_error_line(err)


@pytest.mark.parametrize("args, message", [
    (["plan", "--plot", "{d}/out.txt"], "--plot '{d}/out.txt': cannot write a figure as '.txt'; use one of .png .pdf"),
    (["plan", "--plot", "{d}/out"], "cannot write a figure as no extension"),
    (["follow", "--gif", "{d}/x.mp4"], "--gif '{d}/x.mp4': the animation is written as GIF only"),
    (["follow", "--plot", "{d}/f.gif2"], "--plot '{d}/f.gif2'"),
    (["plan", "--json", "{d}/afile/p.json"], "'{d}/afile' is a file, not a folder"),
    (["plan", "--json", "{d}"], "is a folder"),
    (["plan", "--json", "{d}/same.png", "--plot", "{d}/same.png"], "--plot and --json name the same file"),
    (["plan", "--max-steps", "10000000"], "--max-steps must be <= 100000"),
    (["plan", "--threshold", "2"], "--threshold must be in (0, 1], got 2"),
    (["plan", "--threshold", "0"], "--threshold must be in (0, 1], got 0"),
    (["plan", "{d}/m.txt"], "--start X Y and --goal X Y are required with a MAP"),
])
def test_bad_arguments_are_rejected_before_planning_and_nothing_is_written(args, message, tmp_path, capsys,
                                                                           no_planning):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "m.txt").write_text("0 0\n0 0\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    d = str(tmp_path)
    rc, out, err = run(capsys, *[a.format(d=d) for a in args], "--json", f"{d}/written.json") \
        if "--json" not in args else run(capsys, *[a.format(d=d) for a in args])
    assert rc == 2, err
    assert message.format(d=d) in one_error_line(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == before and out == ""


def test_follow_a_failed_plan_file_says_so(tmp_path, capsys, no_planning):
    failed = tmp_path / "failed.json"
    failed.write_text(json.dumps({"success": False, "reason": "the goal (10, 10) cannot be reached",
                                  "waypoints": [], "problem": {"map": None}}))
    rc, _, err = run(capsys, "follow", "--waypoints", str(failed))
    assert rc == 2
    assert one_error_line(err) == (f"fuzzy-acs follow: error: the plan in {failed} has no path "
                                   "(reason: the goal (10, 10) cannot be reached)")
    moved = tmp_path / "moved.json"
    moved.write_text(json.dumps({"success": True, "waypoints": [[50, 50], [250, 250]],
                                 "problem": {"map": str(tmp_path / "gone.png")}}))
    rc, _, err = run(capsys, "follow", "--waypoints", str(moved))
    assert rc == 2 and "gone.png', does not exist; give it as MAP" in one_error_line(err)


def test_follow_refuses_waypoints_through_a_wall_unless_allowed(tmp_path, capsys, no_planning):
    """(50, 50) -> (250, 250) is blocked on the built-in map (the thesis's straight line)."""
    straight = tmp_path / "straight.json"
    straight.write_text(json.dumps({"success": True, "waypoints": [[50, 50], [250, 250]], "problem": {"map": None}}))
    rc, _, err = run(capsys, "follow", "--waypoints", str(straight), "--horizon", "20")
    assert rc == 2 and "crosses an obstacle" in one_error_line(err)
    rc, out, _ = run(capsys, "follow", "--waypoints", str(straight), "--horizon", "20", "--allow-collisions")
    assert rc == 0 and "did not reach the goal" in out


def test_empty_and_blocked_maps(tmp_path, capsys):
    empty = tmp_path / "e.txt"
    empty.write_text("")
    blocked = tmp_path / "b.txt"
    blocked.write_text("1 1 1\n1 1 1\n")
    for p, msg in ((empty, "non-empty"), (blocked, "every cell is blocked")):
        rc, _, err = run(capsys, "plan", str(p), "--start", "0", "0", "--goal", "1", "1", "--spacing", "1",
                         "--radius", "2")
        assert rc == 2 and msg in one_error_line(err)


def test_unreachable_goal_exits_0_with_reason(tmp_path, capsys):
    m = tmp_path / "wall.txt"
    rows = np.zeros((12, 12), int)
    rows[:, 6] = 1
    m.write_text("\n".join(" ".join(map(str, r)) for r in rows))
    out = tmp_path / "r.json"
    rc, stdout, _ = run(capsys, "plan", str(m), "--start", "1", "1", "--goal", "10", "10", "--spacing", "1",
                        "--radius", "3", "--optimal", "--json", str(out))
    assert rc == 0 and "cannot be reached" in stdout
    data = json.loads(out.read_text())
    assert data["success"] is False and data["reason"] and data["length"] is None


def test_unwritable_output(capsys):
    rc, _, err = run(capsys, "plan", "--iters", "2", "--ants", "2", "--json", "/proc/nope/out.json")
    assert rc == 2 and "cannot write" in one_error_line(err)


def test_json_is_an_ordinary_readable_file(tmp_path):
    import os
    out = tmp_path / "p.json"
    assert main(["plan", "--iters", "2", "--json", str(out), "--quiet"]) == 0
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(out).st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


def test_progress_line_on_slow_runs(capsys):
    import time

    with progress._Progress("plan", True, after=0.05, every=0.1) as p:
        p.stage("compiling the colony")
        time.sleep(0.3)
    assert "fuzzy-acs plan: compiling the colony (" in capsys.readouterr().err
    with progress._Progress("plan", False, after=0.05, every=0.1):  # --quiet
        time.sleep(0.2)
    with progress._Progress("plan", True, after=5.0):  # a quick run says nothing
        pass
    assert capsys.readouterr().err == ""


# ----------------------------------------------------------------------------------------------
# Figures (plotting.py), on small hand-made inputs
# ----------------------------------------------------------------------------------------------
def test_pheromone_above_the_untouched_level_is_drawn():
    """acs1997 keeps every explored edge at tau0 (tiny): only the few reinforced edges are drawn."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fuzzy_acs_jax.plotting import draw_pheromone

    nbr = np.array([[1, 2, -1], [0, 2, -1], [0, 1, -1]])
    xy = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    prob = types.SimpleNamespace(graph=types.SimpleNamespace(nbr=nbr, xy=xy))
    tau0 = 1.0 / (5 * 354.46)
    tau = np.full(nbr.shape, tau0, np.float32)
    tau[0, 0] = 2.06 * tau0  # the best trail, start -> node 1
    fig, ax = plt.subplots()
    assert draw_pheromone(ax, prob, tau) == 1
    assert "pheromone" in ax.get_legend_handles_labels()[1][0]
    assert draw_pheromone(ax, prob, np.full(nbr.shape, tau0)) == 0
    plt.close(fig)


def test_follow_figure_marks_the_first_collision(tmp_path):
    from fuzzy_acs_jax.plotting import _first_collision, plot_follow, pose_clearance_m

    occ = np.zeros((30, 40), bool)
    occ[10:20, 20:22] = True
    m = maps.from_array(occ, resolution_m=0.02)
    xs = np.linspace(5, 35, 31)
    poses = np.column_stack([xs, np.full_like(xs, 15.0), np.zeros_like(xs)])
    n = len(poses)
    res = types.SimpleNamespace(
        map=m, start_pose_px=(4.0, 15.0, 0.0), poses_px=poses, waypoints_px=np.array([[4.0, 15.0], [35.0, 15.0]]),
        times_s=0.1 * np.arange(1, n + 1), commands=np.tile([0.3, 0.0], (n, 1)),
        robot=types.SimpleNamespace(footprint_radius_m=0.05), params=types.SimpleNamespace(lookahead_m=0.2),
        metrics={"reached": True, "collided": True, "min_clearance_m": -0.1})
    clear = pose_clearance_m(res)
    first = int(np.nonzero(clear < 0)[0][0])
    # start first; the wall's face is at x = 19.5 px, the 2.5 px footprint first touches it from x = 18 px
    assert first == 14 and clear[first - 1] >= 0 and clear[0] > 0
    x, y, t = _first_collision(res)
    assert (x, y) == (18.0, 15.0) and t == pytest.approx(1.4)
    fig = plot_follow(res, str(tmp_path / "f.png"))
    assert any("first collision" in lab for lab in fig.axes[0].get_legend_handles_labels()[1])
    res.metrics = {**res.metrics, "collided": False}
    assert _first_collision(res) is None


def test_console_script_ends_with_the_commands_status(tmp_path):
    """``fuzzy-acs`` (cli.run) ends the process at once after the command: the status and what
    was printed survive (argparse's refusal here; the compile-cache tests run whole plans)."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "fuzzy_acs_jax.cli", "plan", "--no-such-flag"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "unrecognized arguments: --no-such-flag" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "fuzzy_acs_jax.cli", "--help"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and "plan" in proc.stdout and proc.stdout.endswith("\n")
