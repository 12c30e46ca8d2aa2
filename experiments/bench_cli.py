"""CLI start-up benchmark: ``fuzzy-acs plan`` wall time, first run and warm, with its parts.

Each run is a fresh interpreter (``python -m fuzzy_acs_jax.cli plan``, what the ``fuzzy-acs``
console script runs), timed from outside around the whole process (interpreter start and exit
included). The cases, each in its own new cache folder (``FUZZY_ACS_COMPILE_CACHE=DIR``; JAX's
own cache variables are dropped from the environment):

1. **first run**: an empty folder, so everything is traced and compiled; then ``--runs`` more
   runs on that folder (**warm**: the traced colony and the XLA executables come from it);
2. **no cache** (``--no-compile-cache``): every run traces and compiles, as before issue 10.

The table gives the wall time and the JSON timing's parts (``import_s`` the package and jax,
``build_s`` the lattice and moves, ``trace_s`` / ``lower_s`` / ``xla_s`` the colony's program
(on a warm run: loading the traced program, lowering its call, loading the executable),
``run_s`` the colony, ``command_s`` the command from its first line), medians over the runs, and
the cache verdicts. Defaults: the built-in map with the CLI's defaults (default preset, seed 0).

``--small`` is the test suite's smoke run: a 12 x 12 matrix map, 2 ants x 3 iterations, the first
run and one warm run (no uncached run). Its numbers mean nothing.

Run: ``python experiments/bench_cli.py`` (about 40 s on 2 cores; idle, or the times say little).
The last line reads ``plan warm: median N.NN s wall (first run N.NN s, no cache N.NN s)``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from fuzzy_acs_jax.util import versions

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402  experiments/_results.py: the results page

PARTS = ("import_s", "build_s", "trace_s", "lower_s", "xla_s", "run_s", "command_s")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=5, help="warm runs after the first (default 5)")
    p.add_argument("--uncached-runs", type=int, default=2, help="runs with --no-compile-cache (default 2)")
    p.add_argument("--small", action="store_true", help="the test suite's smoke run (a tiny map)")
    _results.add_args(p)
    return p.parse_args(argv)


def _env(cache: str | None) -> dict:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("JAX_COMPILATION_CACHE", "JAX_PERSISTENT_CACHE", "FUZZY_ACS_COMPILE_CACHE"))}
    env["FUZZY_ACS_COMPILE_CACHE"] = cache if cache is not None else "off"
    return env


def run_plan(plan_args: list[str], out: str, cache: str | None) -> dict:
    """One ``plan`` in a new interpreter: its JSON result with ``wall_s`` (the whole process) added."""
    cmd = [sys.executable, "-m", "fuzzy_acs_jax.cli", "plan", *plan_args, "--json", out, "--quiet"]
    t = time.perf_counter()
    proc = subprocess.run(cmd, env=_env(cache), capture_output=True, text=True)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-800:]}")
    with open(out) as f:
        res = json.load(f)
    res["wall_s"] = wall
    return res


def row(name: str, runs: list[dict]) -> str:
    t = [r["timing"] for r in runs]
    med = {k: statistics.median(x.get(k, 0.0) for x in t) for k in PARTS}
    walls = [r["wall_s"] for r in runs]
    verdicts = "/".join(sorted({f"{x.get('traced', '-')}, {x.get('compile_cache', '-')}" for x in t}))
    spread = f"{min(walls):.2f}-{max(walls):.2f}" if len(walls) > 1 else f"{walls[0]:.2f}"
    lengths = sorted({round(r["length"], 3) for r in runs if r.get("length") is not None})
    return (f"| {name} | {len(runs)} | {statistics.median(walls):.2f} ({spread}) | "
            + " | ".join(f"{med[k]:.3f}" for k in PARTS) + f" | {verdicts} | {', '.join(map(str, lengths))} |")


def small_map(tmp: str) -> list[str]:
    """The smoke run's ``plan`` arguments: a 12 x 12 matrix map written to ``tmp``."""
    rows = np.zeros((12, 12), int)
    rows[2:9, 6] = 1
    path = os.path.join(tmp, "room.txt")
    with open(path, "w") as f:
        f.write("\n".join(" ".join(map(str, r)) for r in rows))
    return [path, "--start", "1", "1", "--goal", "10", "10", "--spacing", "1", "--radius", "3", "--ants", "2",
            "--iters", "3"]


def print_table(what, first, warm, off):
    v = versions()
    print(f"## CLI start-up ({v['device']}, {os.cpu_count()} cores, {platform.processor() or platform.machine()})")
    print()
    print(f"jax {v['jax']}, jaxlib {v['jaxlib']}, numpy {v['numpy']}, python {v['python']}; "
          f"`fuzzy-acs plan` on {what}; seconds, medians over the runs; PYTHONDONTWRITEBYTECODE="
          f"{os.environ.get('PYTHONDONTWRITEBYTECODE', 'unset')} (set: the package's source is compiled at every import)")
    print()
    print("| case | runs | wall (min-max) | " + " | ".join(PARTS) + " | traced, XLA cache | length (px) |")
    print("|---|---|---|" + "---|" * len(PARTS) + "---|---|")
    print(row("first run (empty cache folder)", [first]))
    print(row("warm (the same folder)", warm))
    if off:
        print(row("no cache (--no-compile-cache)", off))
    print()
    no_cache = f"{statistics.median(r['wall_s'] for r in off):.2f} s" if off else "not run"
    print(f"plan warm: median {statistics.median(r['wall_s'] for r in warm):.2f} s wall "
          f"(first run {first['wall_s']:.2f} s, no cache {no_cache})")


def headline(first, warm, off):
    """(header, rows): the wall time of each case, with its import and colony-program parts."""
    def cells(name, runs):
        med = lambda k: statistics.median(r["timing"].get(k, 0.0) for r in runs)  # noqa: E731
        return (name, len(runs), f"{statistics.median(r['wall_s'] for r in runs):.2f}", f"{med('import_s'):.2f}",
                f"{med('trace_s') + med('lower_s') + med('xla_s'):.2f}")
    rows = [cells("first run (empty cache folder)", [first]), cells("warm (the same folder)", warm)]
    rows += [cells("no cache (--no-compile-cache)", off)] if off else []
    return ("case", "runs", "wall (s, median)", "imports (s)", "trace + lower + XLA (s)"), rows


def main(argv=None) -> None:
    args = parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_cli_") as tmp:
        if args.small:
            plan_args = small_map(tmp)
            n_warm, n_off = 1, 0
            what = "a 12 x 12 matrix map, 2 ants x 3 iterations (smoke run)"
        else:
            plan_args = []
            n_warm, n_off = args.runs, args.uncached_runs
            what = "the built-in map, the CLI's defaults (default preset, seed 0)"
        cache = os.path.join(tmp, "cache")
        out = os.path.join(tmp, "plan.json")
        first = run_plan(plan_args, out, cache)
        warm = [run_plan(plan_args, out, cache) for _ in range(n_warm)]
        off = [run_plan(plan_args, out, None) for _ in range(n_off)]
    with _results.recorded() as rec:
        print_table(what, first, warm, off)
    _results.write_results("bench_cli", [(None, rec.getvalue())], headline(first, warm, off),
                           title="CLI start-up: `fuzzy-acs plan`, first run and warm",
                           folder=_results.results_folder(args, args.small), script=__file__, argv=argv)


if __name__ == "__main__":
    main()
