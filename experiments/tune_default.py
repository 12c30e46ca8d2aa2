"""The study that chose the ``default`` preset (fuzzy_acs_jax/presets.py).

On the built-in map (thesis start and goal, spacing 10, radius 150, robot radius 10), 10 ants x
100 iterations, local search on: a grid over the variant, q0, the goal-term exponent beta3 and the
band exponent beta2, 32 seeds each, reporting the gap to the exact lattice optimum.

Run: ``python experiments/tune_default.py [--seeds 32]``; prints a markdown table.
"""
import argparse
import itertools
import time

import jax
import numpy as np

from fuzzy_acs_jax import maps, optimum, presets, problem
from fuzzy_acs_jax.sweep import gap_summary, sweep


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=32)
    ap.add_argument("--small", action="store_true", help="one value per axis (the test suite's smoke run)")
    ap.add_argument("--iters", type=int, default=None, help="iterations per colony (default: the preset's)")
    args = ap.parse_args()
    prob = problem.build_problem(maps.builtin_map(), maps.THESIS_START, maps.THESIS_GOAL)
    opt = optimum.optimal_path(prob).length
    base = presets.get_preset("default", prob)
    grid = {"q0": [0.0, 0.5, 0.9], "beta3": [2.0, 4.0, 8.0], "beta2": [0.0, 1.0]}
    if args.small:
        grid = {k: v[:1] for k, v in grid.items()}
    print(f"built-in map, optimum {opt:.4f} px, {args.seeds} seeds, jax {jax.__version__} on {jax.devices()[0].platform}")
    print()
    print("| variant | q0 | beta3 | beta2 | median gap % | p90 % | optimal | s |")
    print("|---|---|---|---|---|---|---|---|")
    for variant in ("acs1997", "thesis"):
        cfg = base.config.replace(variant=variant, **({"n_iters": args.iters} if args.iters else {}))
        t = time.perf_counter()
        res = sweep(prob, grid, list(range(args.seeds)), cfg, base.params)
        dt = time.perf_counter() - t
        for idx in itertools.product(*[range(len(v)) for v in grid.values()]):
            s = gap_summary(res.result.best_length[idx], opt)
            vals = [grid[k][i] for k, i in zip(grid, idx)]
            print(f"| {variant} | {vals[0]:g} | {vals[1]:g} | {vals[2]:g} | {s['median']:.3f} | {s['p90']:.3f} | "
                  f"{s['optimal']:.0%} | {dt / np.prod([len(v) for v in grid.values()]):.1f} |")


if __name__ == "__main__":
    main()
