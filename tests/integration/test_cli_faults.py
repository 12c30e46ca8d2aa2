"""Issue 20: bad input refused with one line (exit 2) before any work; the expected faults
(Ctrl-C, SIGTERM, an OS error) end a command with one line and their exit status; --json -."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fuzzy_acs_jax import colony, maps
from fuzzy_acs_jax.cli import commands, main
from fuzzy_acs_jax.pipeline import Planner, follow
from fuzzy_acs_jax.study import folder as study_folder


def run(capsys, *args):
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def one_line(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def no_work(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("did work before rejecting a bad argument")
    for name in ("plan", "follow", "navigate"):
        monkeypatch.setattr(commands, name, boom)


@pytest.mark.parametrize("args, match", [
    (("plan", "--param", "n_ants=5"), "--param n_ants: not a colony parameter; set it with --ants"),
    (("plan", "--param", "seed=1"), "set it with --seed"),
    (("plan", "--param", "map=1"), "set it with the MAP argument"),
    (("plan", "--param", "optimal=1"), "set it with --optimal"),
    (("plan", "--param", "gamma=1"), r"--param gamma: not a colony parameter \(one of: alpha, "),
    (("follow", "--dt", "100"), r"--dt must be in \(0, 1\] s, got 100"),
    (("follow", "--dt", "0.9"), "moves the robot 0.27 m per step, past its --lookahead of 0.2 m"),
    (("follow", "--speed", "5", "--lookahead", "1", "--dt", "0.1"), "beyond the drive's 1 m/s"),
    (("follow", "--max-omega", "50"), "--max-omega 50 rad/s is beyond the drive's"),
    (("follow", "--horizon", "5000000"), "--horizon must be <= 1000000"),
    (("follow", "--waypoints", "plan.json", "--start", "1", "1", "--ants", "4", "--robot-radius", "3"),
     "--waypoints plan.json fixes the path; --start --robot-radius --ants would plan another"),
])
def test_bad_input_is_one_line_and_exit_2_before_any_work(capsys, no_work, tmp_path, args, match):
    import re

    rc, out, err = run(capsys, *args, "--json", str(tmp_path / "x.json"))
    assert rc == 2 and out == "" and re.search(match, one_line(err)), err
    assert os.listdir(tmp_path) == []


def test_python_api_names_the_argument():
    with pytest.raises(TypeError, match="solve params must be a fuzzy_acs_jax.colony.Params, got NoneType"):
        colony.solve(None, None, None, colony.ColonyConfig())
    with pytest.raises(TypeError, match=r"follow\(path='plan.json'\).*--waypoints FILE"):
        follow("plan.json")
    assert Planner("builtin").builtin  # the study TOML's name for the built-in map


def test_16_bit_images_are_read_at_their_bit_depth(tmp_path):
    from PIL import Image

    grey = np.full((8, 8), 0.3)  # 30 % grey: blocked at the default threshold 0.5, at either depth
    grey[2:5, 2:5] = 0.9
    Image.fromarray(np.round(grey * 255).astype(np.uint8)).save(tmp_path / "g8.png")
    Image.fromarray(np.round(grey * 65535).astype(np.uint16)).save(tmp_path / "g16.png")
    a, b = maps.load_map(str(tmp_path / "g8.png")), maps.load_map(str(tmp_path / "g16.png"))
    np.testing.assert_array_equal(a.occupied, b.occupied)
    assert a.occupied.sum() == 64 - 9


def test_json_dash_writes_the_json_to_stdout_and_the_summary_to_stderr(capsys, tmp_path):
    m = tmp_path / "room.txt"
    rows = np.zeros((12, 12), int)
    rows[2:9, 6] = 1
    m.write_text("\n".join(" ".join(map(str, r)) for r in rows))
    rc, out, err = run(capsys, "plan", str(m), "--start", "1", "1", "--goal", "10", "10", "--spacing", "1",
                       "--radius", "3", "--ants", "2", "--iters", "3", "--json", "-")
    assert rc == 0 and json.loads(out)["success"] and "length" in err
    assert not os.path.exists("-")


def test_a_collision_summary_starts_with_collision():
    m = maps.builtin_map()
    res = follow(np.array([[20.0, 30.0], [300.0, 30.0]]), m, allow_collisions=True)  # straight through a wall
    assert res.collided and res.summary().startswith("COLLISION: ")


def _spec(tmp_path):
    """A study of 60 one-colony chunks of 300 iterations (a signal lands mid-run)."""
    rows = np.zeros((30, 30), int)
    rows[5:25, 14:16] = 1
    np.savetxt(tmp_path / "a.txt", rows, fmt="%d")
    (tmp_path / "spec.toml").write_text(
        'name = "sig"\npreset = "acs1997"\nseeds = 60\n[config]\nn_iters = 300\nn_ants = 4\n'
        '[[query]]\nmap = "a.txt"\nstart = [2, 27]\ngoal = [27, 2]\nspacing = 2\nradius = 8\n')
    return str(tmp_path / "spec.toml")


def _interactive():
    """The child's SIGINT as in a terminal: a suite started in the background (``cmd &`` in a
    script) ignores SIGINT, every process under it inherits that, and Python then installs no
    KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sigint_and_sigterm_end_a_study_with_one_line_and_whole_chunks(tmp_path):
    spec = _spec(tmp_path)
    env = dict(os.environ)
    procs = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        out = tmp_path / f"s{int(sig)}"
        procs[sig] = (out, subprocess.Popen([sys.executable, "-m", "fuzzy_acs_jax.cli", "study", "run", spec,
                                             "--out", str(out), "--memory-gb", "0.00001", "--quiet"], env=env,
                                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                            preexec_fn=_interactive))
    pending, deadline = dict(procs), time.monotonic() + 240
    while pending and time.monotonic() < deadline:  # each signalled once its own first chunk is written
        for sig, (out, proc) in list(pending.items()):
            if list(out.glob("chunk-*.parquet")) or proc.poll() is not None:
                proc.send_signal(sig)
                del pending[sig]
        time.sleep(0.02)
    for sig, (_, proc) in pending.items():
        proc.send_signal(sig)
    for sig, (out, proc) in procs.items():
        stdout, stderr = proc.communicate(timeout=120)
        assert len(list(out.glob("chunk-*.parquet"))) < 60, "finished before the signal: make the study longer"
        assert proc.returncode == (130 if sig == signal.SIGINT else 143), stderr
        word = "interrupted" if sig == signal.SIGINT else "terminated"
        assert one_line(stderr) == f"fuzzy-acs study run: {word}; rerun the same command to resume"
        assert not [f for f in os.listdir(out) if f.startswith(".tmp-")]
        meta = json.load(open(out / "study.json"))  # what was written is whole: every chunk file checks out
        for f in sorted(out.glob("chunk-*.parquet")):
            cid = int(f.stem.split("-")[1])
            assert study_folder.check_chunk(str(f), meta["study_hash"], cid)[0] is None, f


def test_plan_figure_says_what_it_shows():
    import fuzzy_acs_jax as fa

    p = fa.plan(preset="default", seed=3, optimal=True, n_iters=10, refine="shortcut")
    fig = p.plot()
    ax, ax2 = fig.axes[0], fig.axes[1]
    labels = ax.get_legend_handles_labels()[1]
    assert "thesis_map.png, 379 x 275 px at 0.02 m/px" in ax.get_title()
    assert any(s.startswith("inflated by the robot radius (10 px)") for s in labels)
    assert any(s.startswith("refined (shortcut") for s in labels) and any("lattice path" in s for s in labels)
    assert any(s.startswith("lattice optimum (length)") for s in labels)
    assert ax2.get_ylabel() == "colony's lattice path length (px)"


def test_follow_warns_where_the_navigation_table_says_the_default_path_collides(capsys, tmp_path):
    plan_json = tmp_path / "plan.json"
    plan_json.write_text(json.dumps({"success": True, "preset": "default", "waypoints": [[50, 50], [80, 60]],
                                     "problem": {"map": None, "contact": "forbidden"}, "resolution_m": 0.02}))
    for lookahead, warned in (("0.5", True), ("0.2", False)):
        rc, out, err = run(capsys, "follow", "--waypoints", str(plan_json), "--lookahead", lookahead, "--quiet")
        assert rc == 0 and ("warning: the default preset's paths" in err) == warned, err


def test_a_process_without_its_coordinator_gives_up_with_one_line(tmp_path):
    spec = _spec(tmp_path)
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "fuzzy_acs_jax.cli", "study", "run", spec, "--out", str(tmp_path / "o"),
                           "--coordinator", "localhost:1", "--num-processes", "2", "--process-id", "1",
                           "--coordinator-timeout", "1"], capture_output=True, text=True, timeout=120)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("fuzzy-acs study run: waiting up to 1 s for the coordinator at localhost:1")
    assert "no coordinator answered at localhost:1 within 1 s" in lines[1] and time.monotonic() - t0 < 60


@pytest.mark.parametrize("error", [MemoryError("Unable to allocate 110. MiB for an array with shape (56971, 253)"),
                                   RuntimeError("RESOURCE_EXHAUSTED: Out of memory while trying to allocate 9 GiB.")])
def test_out_of_memory_is_one_line_naming_the_memory_setting(capsys, monkeypatch, error):
    """NumPy's MemoryError (seen under `ulimit -v 2000000` on a 1024^2 map) and XLA's RESOURCE_EXHAUSTED
    end the command with one line naming --memory-gb and exit 1; another internal error keeps its traceback."""
    def oom(*a, **k):
        raise error
    monkeypatch.setattr(commands, "plan", oom)
    rc, out, err = run(capsys, "plan", "--quiet")
    line = one_line(err)
    assert rc == 1 and "error: out of memory (" in line and "--memory-gb" in line and str(error)[:20] in line
    monkeypatch.setattr(commands, "plan", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("a genuine bug")))
    with pytest.raises(RuntimeError, match="a genuine bug"):
        main(["plan", "--quiet"])


def test_process_0_without_its_peers_gives_up_with_one_line(tmp_path):
    """XLA would abort it (SIGABRT, a C++ stack trace): the processes meet first (cli.rendezvous)."""
    import socket

    with socket.socket() as s:  # a free port
        s.bind(("", 0))
        port = s.getsockname()[1]
    proc = subprocess.run([sys.executable, "-m", "fuzzy_acs_jax.cli", "study", "run", _spec(tmp_path), "--out",
                           str(tmp_path / "o"), "--coordinator", f"localhost:{port}", "--num-processes", "3",
                           "--process-id", "0", "--coordinator-timeout", "1"], capture_output=True, text=True, timeout=120)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith(f"fuzzy-acs study run: waiting up to 1 s for processes 1-2 at localhost:{port}")
    assert f"process(es) 1, 2 of 3 did not come to localhost:{port} within 1 s" in lines[1]
    assert not (tmp_path / "o").exists()  # refused before anything was written
