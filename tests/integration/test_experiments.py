"""The experiments/ scripts run, small, print their tables and write their results pages (into a
temporary folder: a smoke run never touches docs/results); README's result blocks equal the
pages' headlines; and experiments/ keeps to the size rules of issue 18."""
import argparse
import ast
import os
import runpy
import sys

import pytest

from conftest import REPO, needs_shared

EXPERIMENTS = os.path.join(REPO, "experiments")
R = runpy.run_path(os.path.join(EXPERIMENTS, "_results.py"))  # the results-page helpers, as a namespace


def run_script(name, args, capsys):
    """Runs ``experiments/<name>`` (a file, or the thesis_ch4 folder) as ``__main__``; its stdout."""
    argv = sys.argv
    sys.argv = [name] + list(args)
    try:
        runpy.run_path(os.path.join(EXPERIMENTS, name), run_name="__main__")
    except SystemExit as e:  # a script that ends with raise SystemExit(main())
        assert e.code in (0, None), e.code
    finally:
        sys.argv = argv
    return capsys.readouterr().out


def check_page(folder, name) -> str:
    """The page ``<folder>/<name>.md`` has a title, the provenance line and a short Headline table."""
    path = os.path.join(str(folder), f"{name}.md")
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    assert text.startswith("# "), text[:200]
    assert "Written by `python experiments/" in text and " jax " in text and "; git " in text
    head = R["headline_of"](text)
    assert head is not None and "|---" in head
    rows = [ln for ln in head.splitlines() if ln.startswith("|")][2:]
    assert 1 <= len(rows) <= 8, head
    assert not [f for f in os.listdir(str(folder)) if f.startswith(".tmp-")]  # written atomically
    return text


@pytest.mark.parametrize("name, args, last", [
    ("bench_planner.py", ["--batches", "2", "--numpy-colonies", "1", "--skip-big", "--iters", "2",
                          "--numba-batch", "2", "--numba-colonies", "1", "--default-batch", "0"],
     "speedup vs numpy at batch 1024:"),
    ("quality.py", ["--small"], "| random 48 x 48, 20 % (spacing 4, radius 32) | default |"),
    ("tune_default.py", ["--seeds", "1", "--small", "--iters", "2"], "| thesis |"),
    ("thesis_ch4", ["--small"], "| best of 8 runs (Table 4-2)"),
    ("bench_cli.py", ["--small"], "plan warm: median"),
    ("bench_build.py", ["--small"], "| feasible pairs (2000 moves) | 48^2 |"),
    ("bench_scale.py", ["--small"], "| ROS | 4 | plan --refine |"),
])
def test_planner_scripts_run_small(name, args, last, capsys, tmp_path):
    out = run_script(name, args + ["--results", str(tmp_path)], capsys)
    assert "|---" in out and last in out
    check_page(tmp_path, name.removesuffix(".py"))


@needs_shared
def test_bench_studies_runs_small(capsys, tmp_path):
    out = run_script("bench_studies.py", ["--small", "--results", str(tmp_path)], capsys)
    assert "|---" in out and "study vs sweep:" in out and "resume equal: True" in out
    check_page(tmp_path, "bench_studies")


@needs_shared
def test_refine_anyangle_runs_small(capsys, tmp_path):
    out = run_script("refine_anyangle.py", ["--small", "--queries", "1", "--source", "optimum", "--spacing-milan", "",
                                            "--results", str(tmp_path)], capsys)
    assert "| AR0500SR | 2 | 8 | optimum | 1 " in out
    check_page(tmp_path, "refine_anyangle")


def test_rollout_scripts_run_small(capsys, tmp_path):
    out = run_script("bench_rollout.py", ["--robots", "8", "--steps", "40", "--loop-robots", "1", "--repeats", "1",
                                          "--cpu-devices", "1", "--results", str(tmp_path)], capsys)
    assert "|---" in out and "rollout_batch" in out
    check_page(tmp_path, "bench_rollout")
    out = run_script("study_lookahead.py", ["--results", str(tmp_path)], capsys)
    assert "| 0.20 |" in out
    check_page(tmp_path, "study_lookahead")


def test_results_folder_rules():
    """A smoke run without --results writes no page, --no-results none at all, else docs/results."""
    ns = argparse.Namespace(no_results=False, results=None)
    assert R["results_folder"](ns, small=True) is None
    assert R["results_folder"](ns, small=False) == os.path.join(REPO, "docs", "results")
    assert R["results_folder"](argparse.Namespace(no_results=False, results="x"), small=True) == "x"
    assert R["results_folder"](argparse.Namespace(no_results=True, results="x"), small=False) is None


def test_navigation_page_from_rows(tmp_path):
    """navigation.py's Headline and page from a few synthetic runs (the script itself takes minutes
    even with --small: four colony programs, the rollouts and the closed-loop benchmark compile)."""
    nav = runpy.run_path(os.path.join(EXPERIMENTS, "navigation.py"))
    rows = [dict(map="m", query=0, seed=s, pipeline=p, controller="MATLAB 0.5 m", planned=True, reached=s == 0,
                 collided=False, time_s=10.0, clearance_m=0.05, length_px=110.0, optimum_px=100.0, resolution_m=0.05)
            for p in nav["PIPELINES"] for s in range(2)]
    header, head_rows = nav["headline"](nav["summarise"](rows, ["pipeline", "controller"]))
    assert [r[0] for r in head_rows] == list(nav["PIPELINES"]) and head_rows[0][1:] == ["50.0", "10.00"]
    R["write_results"]("navigation", [(None, "## body\n")], (header, head_rows), title="t", folder=str(tmp_path),
                       script=os.path.join(EXPERIMENTS, "navigation.py"), argv=["--small"])
    assert "`python experiments/navigation.py --small`" in check_page(tmp_path, "navigation")


def test_sync_readme(tmp_path):
    """sync_readme replaces a block's inside with its page's Headline and a link, leaves a block
    without a page alone, and a second run changes nothing."""
    pages = tmp_path / "docs" / "results"
    R["write_results"]("demo", [("Table", "| a |\n|---|\n| 1 |")], (("what", "value"), [("x", "1"), ("y", "2")]),
                       title="Demo", folder=str(pages), script=os.path.join(EXPERIMENTS, "demo.py"), argv=[])
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- results:demo -->\nold\n<!-- /results:demo -->\n"
                      "<!-- results:missing -->\nkept\n<!-- /results:missing -->\nend\n")
    assert R["sync_readme"](str(readme), str(pages)) == ["demo"]
    text = readme.read_text()
    blocks = R["readme_blocks"](text)
    assert "| x | 1 |" in blocks["demo"] and "(docs/results/demo.md)" in blocks["demo"]
    assert blocks["missing"] == "kept\n" and text.startswith("intro\n") and text.endswith("end\n")
    assert R["sync_readme"](str(readme), str(pages)) == []


def test_readme_blocks_equal_the_pages():
    """Every README block whose page exists holds that page's Headline (run
    ``python experiments/_results.py --sync-readme`` after a script rewrote its page)."""
    with open(R["README"], encoding="utf-8") as fh:
        blocks = R["readme_blocks"](fh.read())
    stale = [name for name, body in blocks.items() if R["block_body"](name) not in (None, body)]
    assert not stale, f"README blocks out of date: {stale}; run python experiments/_results.py --sync-readme"


def _body_lines(fn) -> int:
    body = fn.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    return body[-1].end_lineno - body[0].lineno + 1 if body else 0


def test_experiments_fit_in_a_head():
    """Issue 18: no file in experiments/ over 500 lines, no function over 80 (body, docstring aside)."""
    too_long = []
    for root, _, files in os.walk(EXPERIMENTS):
        for f in files:
            if not f.endswith(".py"):
                continue
            path = os.path.join(root, f)
            with open(path, encoding="utf-8") as fh:
                src = fh.read()
            rel = os.path.relpath(path, EXPERIMENTS)
            if len(src.splitlines()) > 500:
                too_long.append(f"{rel}: {len(src.splitlines())} lines")
            too_long += [f"{rel}: {fn.name} {_body_lines(fn)} lines" for fn in ast.walk(ast.parse(src))
                         if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)) and _body_lines(fn) > 80]
    assert not too_long, too_long
