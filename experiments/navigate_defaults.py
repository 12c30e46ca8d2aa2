"""``fuzzy-acs navigate`` with its defaults on the four named queries of issue 20 (item 6).

Usage:
    python experiments/navigate_defaults.py [--seeds 5] [--small] [--results docs/results | --no-results]

Each run is ``fuzzy-acs navigate MAP --start X Y --goal X Y [--resolution 0.05] --seed K --json F``
(the CLI's ``main`` in this process, so programs compile once per shape), for colony seeds
0 .. ``--seeds`` - 1 (seed 0 is the default), and the same with the defaults before this change:
``--preset default --controller pure --robot-radius R`` with R the footprint's 20 cm in pixels
(no half pixel). The queries: the built-in map (its thesis start and goal),
``turtlebot3_world`` 216 144 -> 204 223 and ``lse_arena`` 10 8 -> 70 45 (the shared ROS maps, 5
cm/px), ``arena`` 41 8 -> 9 40 (the repo's MovingAI map at ``--resolution 0.05``). None of these
queries was used to choose the defaults (``navigate_controller.py`` draws its own on query seed 1).

Reported per query and setting: runs reaching the goal without a collision, the worst minimum
footprint clearance, the median time to goal, the median planned length. Run: about 3 minutes
on 2 cores.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402
import numpy as np  # noqa: E402

from fuzzy_acs_jax.cli import main as cli  # noqa: E402
from fuzzy_acs_jax.util import versions  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, ".."))
ROS = os.path.normpath(os.path.join(ROOT, "..", "shared", "maps", "ros"))
FOOTPRINT_M = 0.2

#: (name, argv after 'navigate', metres per pixel)
QUERIES = (
    ("built-in (thesis query)", [], 0.02),
    ("turtlebot3_world 216 144 -> 204 223", [os.path.join(ROS, "turtlebot3_world.yaml"), "--start", "216", "144",
                                              "--goal", "204", "223"], 0.05),
    ("lse_arena 10 8 -> 70 45", [os.path.join(ROS, "lse_arena.yaml"), "--start", "10", "8", "--goal", "70", "45"],
     0.05),
    ("arena 41 8 -> 9 40", [os.path.join(ROOT, "examples", "maps", "arena.map"), "--start", "41", "8", "--goal", "9",
                            "40", "--resolution", "0.05"], 0.05),
)


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=5, help="colony seeds per query and setting (0 is the default)")
    p.add_argument("--small", action="store_true", help="smoke run: the built-in map, 1 seed, 10 iterations")
    _results.add_args(p)
    return p.parse_args(argv)


def settings(res_m: float) -> dict[str, list[str]]:
    return {"defaults": [],
            "before (default preset, pure 0.2 m, no half pixel)": [
                "--preset", "default", "--controller", "pure", "--robot-radius", f"{FOOTPRINT_M / res_m:g}"]}


def run_one(argv: list[str]) -> dict:
    """One ``fuzzy-acs navigate`` run -> its JSON (the exit status under "rc")."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "nav.json")
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()) as err:
            rc = cli(["navigate", *argv, "--json", out, "--quiet"])
        if rc not in (0, 1) or not os.path.exists(out):
            raise RuntimeError(f"fuzzy-acs navigate {' '.join(argv)} exited {rc}: {err.getvalue().strip()}")
        with open(out) as f:
            return {**json.load(f), "rc": rc}


def main(argv=None):
    args = _parse(argv)
    queries = QUERIES[:1] if args.small else QUERIES
    seeds = range(1 if args.small else args.seeds)
    extra = ["--iters", "10"] if args.small else []
    t0 = time.perf_counter()
    rows, names = [], None
    for name, q_argv, res_m in queries:
        for label, flags in settings(res_m).items():
            runs = [run_one([*q_argv, *flags, *extra, "--seed", str(s)]) for s in seeds]
            clean = [r["reached"] and not r["collided"] for r in runs]
            clear = [r["min_clearance_m"] for r in runs if r["min_clearance_m"] is not None]
            times = [r["time_to_goal_s"] for r in runs if r["time_to_goal_s"] is not None]
            lengths = [r["plan"]["length"] * res_m for r in runs if r["plan"]["length"] is not None]
            seed0 = "clean" if clean[0] else ("COLLISION" if runs[0]["collided"] else "not reached")
            rows.append([name, label, f"{sum(clean)} / {len(runs)}", seed0,
                         f"{100 * min(clear):.1f}" if clear else "-",
                         f"{np.median(times):.1f}" if times else "-", f"{np.median(lengths):.2f}" if lengths else "-"])
            print(" | ".join(rows[-1]), flush=True)
    wall = time.perf_counter() - t0
    v = versions()
    head = ["query", "setting", "reached, no collision", "seed 0 (the default)", "worst min clearance (cm)",
            "median time to goal (s)", "median planned length (m)"]
    text = (f"`python experiments/navigate_defaults.py --seeds {len(seeds)}{' --small' if args.small else ''}`: "
            f"{len(queries)} queries x 2 settings x {len(seeds)} seeds, {wall:.0f} s on {v['device']} "
            f"(jax {v['jax']}).\n\n" + _results.md_table(head, rows) + "\n")
    print(text)
    names = [r for r in rows if r[1] == "defaults"]
    headline = (["query", "defaults: reached, no collision", "before"],
                [[r[0], r[2], b[2]] for r, b in zip(names, [r for r in rows if r[1] != "defaults"])])
    _results.write_results("navigate_defaults", [(None, text)], headline, title="navigate with its defaults",
                           folder=_results.results_folder(args, args.small), script=__file__, argv=argv)


if __name__ == "__main__":
    main()
