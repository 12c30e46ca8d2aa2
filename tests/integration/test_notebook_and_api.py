import json
import os
import sys

import numpy as np
import pytest

import fuzzy_acs_jax as fa
from conftest import REPO, TEST_XLA_OPT

NOTEBOOKS = os.path.join(REPO, "notebooks")
NOTEBOOK_NAMES = ("01_plan_and_follow.ipynb", "02_thesis_chapter4.ipynb", "03_studies.ipynb", "04_dynamic.ipynb")

#: appended to a notebook before it runs: what it must leave behind
_CHECKS = {"01_plan_and_follow.ipynb": "assert p.success and f.reached and not f.collided"}


@pytest.mark.parametrize("name", NOTEBOOK_NAMES)
def test_notebook_executes_in_a_kernel(name, monkeypatch):
    """Each notebook, run top to bottom by a real Jupyter kernel (nbclient), at small settings
    (FUZZY_ACS_NB_SMALL=1); a cell that raises fails the test. The saved notebooks hold the
    outputs of a run at full settings."""
    import nbclient
    import nbformat

    path = os.path.join(NOTEBOOKS, name)
    nb = nbformat.read(path, as_version=4)
    assert any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), f"{name} is saved without outputs"
    if name in _CHECKS:
        nb.cells.append(nbformat.v4.new_code_cell(_CHECKS[name]))
    monkeypatch.setenv("FUZZY_ACS_NB_SMALL", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("XLA_FLAGS", TEST_XLA_OPT)  # one device, as a user's kernel; compile level as the suite
    # the kernel is this interpreter's (a kernelspec's "python" resolves on PATH)
    monkeypatch.setenv("PATH", os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": NOTEBOOKS}}).execute()


def test_plan_api_and_json(tmp_path):
    res = fa.plan(preset="default", seed=3, optimal=True, n_iters=10)
    assert res.success and res.length >= res.optimal_length and res.gap_percent >= 0
    w = res.waypoints
    assert tuple(w[0]) == (50, 50) and tuple(w[-1]) == (250, 250)
    out = tmp_path / "p.json"
    res.save_json(str(out))
    data = json.loads(out.read_text())
    for key in ("success", "length", "waypoints", "cost_history", "optimal_length", "seed", "params", "config",
                "timing", "versions", "provenance"):
        assert key in data
    assert set(data["provenance"]) >= {"versions", "devices", "platform", "git_commit", "host", "time"}
    assert len(data["cost_history"]) == 10 and data["seed"] == 3
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]


def test_follow_api_reaches_without_collision(tmp_path):
    p = fa.plan(preset="default", seed=0, optimal=True, n_iters=10)
    f = fa.follow(p.optimum.waypoints, p.problem.map)
    assert f.reached and not f.collided
    assert f.metrics["cross_track_max_m"] < 0.1
    d = f.to_json()
    assert d["trajectory"] and len(d["trajectory"][0]) == 3
    # the trajectory ends inside the goal radius, in pixels
    end = np.array(d["trajectory"][-1][:2])
    assert np.hypot(*(end - np.array([250, 250]))) * 0.02 <= 0.1 + 1e-6
    json.dumps(d, allow_nan=False)


def test_follow_bad_input():
    with pytest.raises(ValueError, match="start_pose is required"):
        fa.follow(np.array([[50.0, 50.0]]))
    with pytest.raises(ValueError, match="waypoints"):
        fa.follow(np.zeros((3, 3)))
    with pytest.raises(ValueError):
        fa.follow(np.array([[50.0, 50.0], [5000.0, 50.0]]))  # outside the map


def test_unreachable_goal_plan_is_a_result():
    occ = np.zeros((30, 30), bool)
    occ[:, 14:16] = True
    res = fa.plan(fa.maps.from_array(occ), (3, 3), (26, 26), spacing=1, radius=5, robot_radius=0, optimal=True)
    assert not res.success and "cannot be reached" in res.reason and res.optimal_length == float("inf")
    d = res.to_json()
    assert d["success"] is False and d["length"] is None and d["optimal_length"] is None
    json.dumps(d, allow_nan=False)


def test_plan_with_progress_reports_and_gives_the_same_result(monkeypatch):
    """A long run reports every tenth of its iterations in chunks; the chunks give the same bits."""
    from fuzzy_acs_jax.pipeline import colony_runs

    whole = fa.plan(preset="default", seed=2, n_iters=10)  # the program of the plans above (n_iters=10)
    monkeypatch.setattr(colony_runs, "CHUNKED_WORK", 0)
    said = []
    chunked = fa.plan(preset="default", seed=2, n_iters=10, progress=said.append)  # 10 chunks of 1
    assert [s for s in said if s.startswith("colony iteration")][-1].startswith("colony iteration 10/10")
    for name in ("best_nodes", "best_history", "tau", "n_paths"):
        np.testing.assert_array_equal(getattr(chunked.colony, name), getattr(whole.colony, name), err_msg=name)
    assert set(whole.timing) >= {"load_s", "build_s", "preset_s", "reachability_s", "compile_s", "run_s", "total_s"}
    assert whole.timing["total_s"] >= whole.timing["build_s"] + whole.timing["run_s"]


def test_max_steps_beyond_the_nodes_is_refused():
    with pytest.raises(ValueError, match="max_steps = 5000 exceeds"):
        fa.plan(preset="default", max_steps=5000)
