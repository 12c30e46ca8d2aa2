"""Tunes the ``safe`` preset's clearance band and weight on queries apart from navigation.py's.

Usage:
    python experiments/tune_safe.py [--query-seed 1] [--seeds 100 101] [--queries 4]

The grid (``d_sc`` and ``d_sa``, the membership's safe distance and band in metres of clearance
beyond the robot's radius, converted to pixels with the map's resolution; ``w_clear``) runs as traced params of one batched colony call per query (one
compile per map), on navigation.py's maps with ``navigation_queries(seed=--query-seed)`` (the
report uses seed 0) and colony seeds ``--seeds`` (the report uses 0, 1, 2). Each path is followed
by the 40 cm robot at MATLAB's 0.5 m lookahead. Ranked by the share of runs that reach the goal
without a collision, among grid points whose median length is at most 5 % above the length
optimum (then by that price). Prints a markdown table.
"""
from __future__ import annotations

import argparse
import itertools
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _results  # noqa: E402  experiments/_results.py: the results page
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import navigation as NAV  # noqa: E402
import numpy as np  # noqa: E402

from fuzzy_acs_jax import build_problem  # noqa: E402
from fuzzy_acs_jax import pipeline as CL
from fuzzy_acs_jax.colony import get_preset, make_solver
from fuzzy_acs_jax.exact import optimal_path
from fuzzy_acs_jax.graph import bucket_shape, graph_shape, pad_graph
from fuzzy_acs_jax.util import versions

D_SC_M = (0.0, 0.05, 0.1, 0.15)
D_SA_M = (0.1, 0.2, 0.4)
W_CLEAR = (2.0, 4.0, 8.0)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--query-seed", type=int, default=1)
    p.add_argument("--seeds", type=int, nargs="+", default=[100, 101])
    p.add_argument("--queries", type=int, default=4)
    p.add_argument("--d-sc", type=float, nargs="+", default=list(D_SC_M), help="safe distances, m")
    p.add_argument("--d-sa", type=float, nargs="+", default=list(D_SA_M), help="band widths, m")
    p.add_argument("--w-clear", type=float, nargs="+", default=list(W_CLEAR))
    p.add_argument("--maps", type=int, default=None, help="only the first N of navigation.py's maps (default all)")
    _results.add_args(p)
    return p.parse_args(argv)


def case_runs(case, args, grid) -> list[dict]:
    """Every grid point x seed on every query of one map (one batched colony call per query; one
    compile per map), followed at MATLAB's 0.5 m lookahead: [dict(grid, planned, ratio, clean)]."""
    m = NAV.load(case)
    qs = NAV.navigation_queries(m, args.queries, args.query_seed, case.spacing, case.radius)
    r_px = float(NAV.ROBOT.footprint_radius_m) / m.resolution_m
    probs = [build_problem(m, s, g, spacing=case.spacing, radius=case.radius, robot_radius=r_px) for s, g in qs]
    shape = bucket_shape([graph_shape(pb.graph) for pb in probs])
    pres = [get_preset("safe", pb) for pb in probs]
    config = pres[0].config.replace(max_steps=max(pr.config.max_steps for pr in pres))
    solver = make_solver(config, batched=True)
    pts = [(g, s) for g in grid for s in args.seeds]
    keys = jax.vmap(jax.random.key)(jnp.asarray([s for _, s in pts]))
    runs = []
    for pb, pr in zip(probs, pres):
        params = pr.params.replace(
            d_sc=jnp.asarray([g[0] / m.resolution_m for g, _ in pts], jnp.float32),
            d_sa=jnp.asarray([g[1] / m.resolution_m for g, _ in pts], jnp.float32),
            w_clear=jnp.asarray([g[2] for g, _ in pts], jnp.float32))
        out = jax.device_get(solver(pad_graph(pb.graph, shape), params, keys))
        opt = optimal_path(pb).length
        for i, (g, _seed) in enumerate(pts):
            ok = bool(out.success[i])
            path = np.asarray(out.best_xy[i][: int(out.n_moves[i]) + 1], float) if ok else None
            length = float(np.sum(np.hypot(*np.diff(path, axis=0).T))) if ok else math.inf
            runs.append(dict(grid=g, planned=ok, path=path, ratio=length / opt))
    followed = iter(NAV.follow_runs(m, runs, CL.MATLAB_PURSUIT, regulated=False))
    for r in runs:
        r["clean"] = False
        if r["planned"]:
            f = next(followed)
            r["clean"] = bool(f["reached"] and not f["collided"])
    return runs


def main(argv=None):
    args = parse_args(argv)
    grid = list(itertools.product(args.d_sc, args.d_sa, args.w_clear))
    stats = {g: dict(runs=0, clean=0, ratios=[]) for g in grid}
    cases = NAV.CASES[: args.maps or len(NAV.CASES)]
    for case in cases:
        if case.path is not None and not os.path.exists(case.path):
            continue
        for r in case_runs(case, args, grid):
            st = stats[r["grid"]]
            st["runs"] += 1
            st["clean"] += int(r["clean"])
            if r["planned"]:
                st["ratios"].append(r["ratio"])
        print(f"{case.name}: done", flush=True)
    rows = []
    for g, st in stats.items():
        price = (float(np.median(st["ratios"])) - 1) * 100 if st["ratios"] else math.inf
        rows.append((g, 100.0 * st["clean"] / max(st["runs"], 1), price, st["runs"]))
    rows.sort(key=lambda r: (r[2] > 5.0, -r[1], r[2]))
    v = versions()
    table = [(k, f"{g[0]:g}", f"{g[1]:g}", f"{g[2]:g}", n, f"{clean:.1f}", f"{price:.2f}")
             for k, (g, clean, price, n) in enumerate(rows, 1)]
    head = ("rank", "d_sc (m)", "d_sa (m)", "w_clear", "runs", "reached, no collision %", "median length above optimum %")
    with _results.recorded() as rec:
        print(f"\n## safe preset tuning ({v['device']}, jax {v['jax']}): query seed {args.query_seed}, "
              f"colony seeds {args.seeds}, {args.queries} queries per map, MATLAB 0.5 m lookahead\n")
        print("| rank | d_sc (m) | d_sa (m) | w_clear | runs | reached, no collision % | median length above optimum % |")
        print("|---|---|---|---|---|---|---|")
        for row in table:
            print("| " + " | ".join(map(str, row)) + " |")
    _results.write_results("tune_safe", [(None, rec.getvalue().lstrip("\n"))], (head, table[:5]),
                           title="Tuning the safe preset's clearance band and weight",
                           folder=_results.results_folder(args), script=__file__, argv=argv)


if __name__ == "__main__":
    main()
