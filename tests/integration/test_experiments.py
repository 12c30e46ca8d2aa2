"""The experiments/ scripts run, small, and print their tables (the README's tables come from them)."""
import os
import runpy
import sys

import pytest

from conftest import REPO, needs_shared

EXPERIMENTS = os.path.join(REPO, "experiments")


def run_script(name, args, capsys):
    argv = sys.argv
    sys.argv = [name] + list(args)
    try:
        runpy.run_path(os.path.join(EXPERIMENTS, name), run_name="__main__")
    finally:
        sys.argv = argv
    return capsys.readouterr().out


@pytest.mark.parametrize("name, args, last", [
    ("bench_planner.py", ["--batches", "2", "--numpy-colonies", "1", "--skip-big", "--iters", "2"],
     "speedup vs numpy at batch 1024:"),
    ("quality.py", ["--small"], "| random 48 x 48, 20 % (spacing 4, radius 32) | default |"),
    ("tune_default.py", ["--seeds", "1", "--small", "--iters", "2"], "| thesis |"),
    ("thesis_ch4.py", ["--small"], "| best of 8 runs (Table 4-2)"),
    ("bench_cli.py", ["--small"], "plan warm: median"),
])
def test_planner_scripts_run_small(name, args, last, capsys):
    out = run_script(name, args, capsys)
    assert "|---" in out and last in out


@needs_shared
def test_bench_studies_runs_small(capsys):
    out = run_script("bench_studies.py", ["--small"], capsys)
    assert "|---" in out and "study vs sweep:" in out and "resume equal: True" in out


def test_rollout_scripts_run_small(capsys):
    out = run_script("bench_rollout.py", ["--robots", "8", "--steps", "40", "--loop-robots", "1", "--repeats", "1",
                                          "--cpu-devices", "1"], capsys)
    assert "|---" in out and "rollout_batch" in out
    out = run_script("study_lookahead.py", [], capsys)
    assert "| 0.20 |" in out
