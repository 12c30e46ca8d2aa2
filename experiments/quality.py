"""Solution quality: the gap to the exact lattice optimum over many seeds.

* The built-in map (thesis start and goal, spacing 10, radius 150, robot radius 10): the
  ``default`` and ``thesis`` presets, ``--seeds-builtin`` seeds (64).
* ``../shared/maps``: arena, random-32-32-20, Berlin_0_256 and AR0500SR with the ``default``
  preset, ``--queries`` scenario queries per map (spread over the scenario file's later buckets,
  the long ones) x ``--seeds`` seeds (32), point robot (robot radius 0). On AR0500SR the gap to the
  Anya any-angle optimum is reported too. Caveat: Anya's points are cell *corners* and it may touch
  obstacle corners; our nodes are cell *centres* (a half-cell shift of both ends against the
  obstacles) and our collision rule never touches a blocked cell, and the lattice restricts the
  angles, so that gap mixes the lattice's cost with the conventions' difference.

The gap of a run is ``length / optimum - 1`` on the same graph (same moves, same lengths); a run
is optimal when it is within 1e-6 of the optimum. Prints a markdown table; the last line reads
``median gap, default preset, built-in map: N.NN %``.

Run: ``python experiments/quality.py`` (about 3 minutes on 2 cores).
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
import time

import jax
import numpy as np

from fuzzy_acs_jax import maps, optimum, presets, problem
from fuzzy_acs_jax.io import versions
from fuzzy_acs_jax.sweep import gap_summary, sweep

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps"))

# map file, scenario file, spacing, radius
CASES = [
    ("arena", "movingai/arena.map", "movingai/arena.map.scen", 1, 10.0),
    ("random-32-32-20", "movingai/random-32-32-20.map", "movingai/random-32-32-20-random-1.scen", 1, 8.0),
    ("Berlin_0_256", "movingai/Berlin_0_256.map", "movingai/Berlin_0_256.map.scen", 2, 20.0),
    ("AR0500SR", "anyangle/AR0500SR.map", "anyangle/AR0500SR.map.scen", 2, 20.0),
]


def pick_queries(scen, n):
    """n queries at evenly spaced positions of the later (longer) half of the file."""
    idx = np.linspace(len(scen) // 2, len(scen) - 1, n).round().astype(int)
    return [scen[i] for i in idx]


def anya_lengths(path):
    """{(sx, sy, gx, gy): Anya optimal any-angle length} from joined_AR0500SR.csv."""
    out = {}
    with open(path) as fh:
        for row in csv.DictReader(fh):
            out[(int(row["sx"]), int(row["sy"]), int(row["gx"]), int(row["gy"]))] = float(row["anya_len"])
    return out


def run_case(prob, preset_name, seeds, iters=None):
    pre = presets.get_preset(preset_name, prob)
    config = pre.config.replace(n_iters=iters) if iters else pre.config
    opt = optimum.optimal_path(prob)
    res = sweep(prob, {"q0": [pre.params.q0]}, seeds, config, pre.params, chunk=max(len(seeds), 1))
    return opt, np.asarray(res.result.best_length[0], dtype=np.float64)


def fmt(s):
    return f"{s['median']:.3f} | {s['p90']:.3f} | {s['optimal']:.0%} | {s['success']:.0%}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=32, help="seeds per query on the shared maps (default 32)")
    ap.add_argument("--seeds-builtin", type=int, default=64, help="seeds on the built-in map (default 64)")
    ap.add_argument("--queries", type=int, default=4, help="scenario queries per shared map (default 4)")
    ap.add_argument("--maps", default=SHARED, help="folder of the shared benchmark maps")
    ap.add_argument("--iters", type=int, default=None, help="iterations per colony (default: the preset's)")
    args = ap.parse_args()

    rows = []
    t0 = time.perf_counter()
    prob = problem.build_problem(maps.builtin_map(), maps.THESIS_START, maps.THESIS_GOAL,
                                 spacing=10, radius=150, robot_radius=10)
    builtin = {}
    for name in ("default", "thesis"):
        print(f"  built-in map: {name} preset, {args.seeds_builtin} seeds", file=sys.stderr, flush=True)
        opt, lengths = run_case(prob, name, list(range(args.seeds_builtin)), args.iters)
        s = gap_summary(lengths, opt.length)
        builtin[name] = s
        rows.append(f"| built-in (thesis-like) | {name} | 1 | {args.seeds_builtin} | {opt.length:.2f} | {fmt(s)} | - |")

    if os.path.isdir(args.maps):
        anya = anya_lengths(os.path.join(args.maps, "anyangle", "joined_AR0500SR.csv"))
        for label, mp, sc, spacing, radius in CASES:
            m = maps.load_map(os.path.join(args.maps, mp))
            queries = pick_queries(maps.load_scen(os.path.join(args.maps, sc)), args.queries)
            all_gaps, anya_gaps, opts = [], [], []
            for qi, q in enumerate(queries):
                print(f"  {label}: query {qi + 1}/{len(queries)} {q.start} -> {q.goal}", file=sys.stderr, flush=True)
                qp = problem.build_problem(m, q.start, q.goal, spacing=spacing, radius=radius, robot_radius=0)
                opt, lengths = run_case(qp, "default", list(range(args.seeds)), args.iters)
                opts.append(opt.length)
                all_gaps.append(lengths / opt.length)
                key = (*q.start, *q.goal)
                if label == "AR0500SR" and key in anya:
                    anya_gaps.append(np.median(lengths) / anya[key] - 1.0)
            ratios = np.concatenate(all_gaps)
            s = gap_summary(ratios, 1.0)
            anya_txt = f"{100 * np.median(anya_gaps):.2f} % (median over queries)" if anya_gaps else "-"
            rows.append(f"| {label} (spacing {spacing}, radius {radius:g}) | default | {len(queries)} | {args.seeds} | "
                        f"{np.mean(opts):.2f} (mean) | {fmt(s)} | {anya_txt} |")
    else:
        rows.append(f"| shared maps not found at {args.maps} | | | | | | | | | |")

    v = versions()
    print(f"## Quality: gap to the exact lattice optimum ({v['device']}, jax {v['jax']}, numpy {v['numpy']}, "
          f"{time.perf_counter() - t0:.0f} s)")
    print()
    print("| map | preset | queries | seeds | optimum (px) | median gap % | p90 gap % | optimal | success | gap to Anya |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(r)
    print()
    print("The thesis preset falls short for the reasons NOTES.md gives: no goal term (the walk is "
          "undirected within the 10-waypoint cap, so few ants arrive), q0 = 0.9 with alpha = 2 converges early "
          "onto the first trail found, the literal 1 / L deposit is smaller than tau0 so the best trail is not "
          "reinforced, and there is no local search.")
    print()
    print(f"median gap, default preset, built-in map: {builtin['default']['median']:.2f} %")


if __name__ == "__main__":
    main()
