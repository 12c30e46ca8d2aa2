"""The colony's budget on maps other than the built-in one: ants x iterations against time and length.

    python experiments/colony_budget.py            # the tuning maps (map seed 3)
    python experiments/colony_budget.py --seed 7   # bench_scale's maps (the ones reported there)

The ``default`` preset runs 10 ants x 100 iterations (tuned on the built-in map's lattice). On a
generated map's default lattice the colony's best path is within about 1.5 % of its final length
after a few iterations, and the refinement (``--refine``) takes every path to about the same
any-angle length, so most of the iterations buy little. For each budget (ants, iterations) this
runs ``Planner.plan(..., refine=True)`` with the map's default lattice and seeds 0 .. ``--seeds``-1
on a random 20 % map, a maze (8 px corridors) and an office floor at 5 cm (40 cm robot), each a far
query (the free pixels nearest two opposite corners), and prints per map and budget the colony's
run time (median over seeds, warm: the compile is done once before), the lattice path's and the
refined path's length over the 10 x 100 budget's (median, max over seeds) and whether every run
found a path. Map seed 3 is the tuning set (``pipeline.planning.MAP_COLONY`` was chosen on it);
bench_scale.py reports on map seed 7.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.pipeline.planning import Planner
from fuzzy_acs_jax.util import versions

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402
from bench_scale import _far_pair, _free_near  # noqa: E402

BUDGETS = ((10, 100), (10, 30), (20, 20), (20, 30), (40, 10))


def tuning_maps(seed: int, size: int):
    out = []
    m = maps.random_map(size, size, 0.2, seed=seed)
    out.append((f"random 20 % {size}^2", m, 0.0, _free_near(m, (2, 2)), _free_near(m, (size - 3, size - 3))))
    m = maps.maze_map(size, size, 8, seed=seed)
    out.append((f"maze {size}^2", m, 0.0, _free_near(m, (2, 2)), _free_near(m, (size - 3, size - 3))))
    m = maps.office_map(2 * size, 2 * size, seed=seed)
    rr = maps.default_robot_radius(m)
    out.append((f"office {2 * size}^2 at 5 cm", m, rr, *_far_pair(m, rr)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=3, help="the maps' seed (3: the tuning set)")
    ap.add_argument("--size", type=int, default=512, help="random and maze maps, px a side (the office: twice)")
    ap.add_argument("--seeds", type=int, default=3, help="colony seeds 0 .. N-1 per budget")
    _results.add_args(ap)
    args = ap.parse_args(argv)
    rows = []
    for name, m, rr, s, g in tuning_maps(args.seed, args.size):
        planner = Planner(m, robot_radius=rr, graph_cache=False)
        ref = {}
        for ants, iters in BUDGETS:
            planner.plan(s, g, n_ants=ants, n_iters=iters, seed=0)  # compile (and the build) first
            runs = []
            for seed in range(args.seeds):
                r = planner.plan(s, g, n_ants=ants, n_iters=iters, seed=seed, refine=True)
                runs.append((r.success, r.timing["run_s"], r.lattice_length, r.length))
                print(f"{name} {ants} x {iters} seed {seed}: {r.timing['run_s']:.2f} s {r.lattice_length:.1f} "
                      f"{r.length:.1f}", file=sys.stderr, flush=True)
            if (ants, iters) == BUDGETS[0]:
                ref = {i: (lat, fin) for i, (_, _, lat, fin) in enumerate(runs)}
            lat = [run[2] / ref[i][0] for i, run in enumerate(runs)]
            fin = [run[3] / ref[i][1] for i, run in enumerate(runs)]
            rows.append((name, f"{ants} x {iters}", f"{np.median([r[1] for r in runs]):.2f}",
                         f"{np.median(lat):.4f}", f"{max(lat):.4f}", f"{np.median(fin):.4f}", f"{max(fin):.4f}",
                         "yes" if all(r[0] for r in runs) else "NO"))
    v = versions()
    header = ("map", "ants x iterations", "colony s (median)", "lattice / 10 x 100 (median)", "(max)",
              "refined / 10 x 100 (median)", "(max)", "all found")
    with _results.recorded() as rec:
        print(f"## Colony budget, map seed {args.seed} ({v['device']}, {os.cpu_count()} cores, jax {v['jax']}; "
              f"colony seeds 0 .. {args.seeds - 1})")
        print()
        print(_results.md_table(header, rows))
    head = [r for r in rows if r[1] in ("10 x 100", "20 x 20")]  # the preset's budget and MAP_COLONY's
    _results.write_results(f"colony_budget_seed{args.seed}", [(None, rec.getvalue())], (header, head),
                           title="Colony budget on generated maps", folder=_results.results_folder(args, small=False),
                           script=__file__, argv=argv)
    return 0


if __name__ == "__main__":
    t = time.perf_counter()
    code = main()
    print(f"{time.perf_counter() - t:.0f} s", file=sys.stderr)
    sys.exit(code)
