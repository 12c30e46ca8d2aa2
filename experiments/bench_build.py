"""Benchmark: the move-graph build on generated maps, its two hot kernels against the code they replaced.

    python experiments/bench_build.py                  # 256^2 .. 1024^2 random 20 %, 2048^2 distance field
    python experiments/bench_build.py --small          # what the test runs

Rows:
* distance field: scipy's exact EDT (maps.distance_field) vs the O(H W^2) brute-force envelope it
  replaced (baselines.distance_field_envelope), the same bits (checked here on every map);
* feasible pairs: the collision rule for the extra nodes' candidate moves with each distinct
  offset's touched cells computed once (graph.geometry._feasible_pairs, its per-process cache
  cleared before each timed call) vs once per move (baselines.feasible_pairs_per_move), the same
  answers (checked);
* build: graph.build_problem end to end (nodes "connected", spacing 4, radius 32, robot radius 0).

Each timing is the best of --repeat runs after one warm-up (host NumPy: nothing to compile);
printed as a table with the machine and versions.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.baselines import distance_field_envelope, feasible_pairs_per_move
from fuzzy_acs_jax.graph import build_problem
from fuzzy_acs_jax.graph.geometry import _feasible_pairs, _padded_free, _touched, stencil_offsets
from fuzzy_acs_jax.util import versions

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402  experiments/_results.py: the results page


def _best(fn, repeat):
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def _query(m, rng):
    free = np.argwhere(~maps.inflate(m.occupied, 0.0))
    a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
    return (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))


def _pairs_workload(m, radius, n_src, rng):
    free_pad, pad = _padded_free(m.occupied, int(radius) + 1), int(radius) + 1
    free = np.argwhere(~m.occupied)[:, ::-1]
    src = free[rng.integers(len(free), size=n_src)]
    offs = stencil_offsets(1, radius)
    deltas = offs[rng.integers(len(offs), size=n_src)]
    return free_pad, pad, src, deltas


def run(sizes, field_sizes, radius, n_pairs, repeat, seed):
    rows = []
    rng = np.random.default_rng(seed)
    for n in sorted(set(sizes) | set(field_sizes)):
        m = maps.random_map(n, n, 0.2, seed=seed)
        t_new, d_new = _best(lambda m=m: maps.distance_field(m.occupied), repeat)
        brute = n <= max(sizes)
        t_old, d_old = _best(lambda m=m: distance_field_envelope(m.occupied), 1) if brute else (float("nan"), None)
        same = "yes" if d_old is None or np.array_equal(d_new, d_old) else "NO"
        rows.append(("distance field", f"{n}^2", t_old, t_new, same if brute else "-"))
        if n not in sizes:
            continue
        work = _pairs_workload(m, radius, n_pairs, rng)
        # the per-process cache of touched cells cleared first: one call's cost from nothing
        t_new, ok_new = _best(lambda w=work: (_touched.cache_clear(), _feasible_pairs(*w))[1], repeat)
        t_old, ok_old = _best(lambda w=work: feasible_pairs_per_move(*w), 1)
        rows.append((f"feasible pairs ({n_pairs} moves)", f"{n}^2", t_old, t_new,
                     "yes" if np.array_equal(ok_new, ok_old) else "NO"))
        start, goal = _query(m, rng)
        t_build, prob = _best(lambda m=m, s=start, g=goal: build_problem(m, s, g, spacing=4, radius=radius,
                                                                         robot_radius=0.0, nodes="connected"), 1)
        rows.append((f"build, connected ({prob.n_nodes} nodes)", f"{n}^2", float("nan"), t_build, "-"))
    return rows


HEADER = ("step", "map", "before (s)", "now (s)", "speed-up", "same result")


def table_rows(rows):
    def fmt(v):
        return f"{v:.3f}" if np.isfinite(v) else "-"

    return [(step, size, fmt(old), fmt(new), f"{old / new:.1f}x" if np.isfinite(old) and new > 0 else "-", same)
            for step, size, old, new, same in rows]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024], help="maps with every row")
    ap.add_argument("--field-sizes", type=int, nargs="+", default=[2048], help="maps with the distance field only")
    ap.add_argument("--radius", type=float, default=32.0)
    ap.add_argument("--pairs", type=int, default=100_000, help="candidate moves in the feasible-pairs row")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--small", action="store_true", help="tiny settings (the test)")
    _results.add_args(ap)
    args = ap.parse_args(argv)
    if args.small:
        args.sizes, args.field_sizes, args.pairs, args.repeat, args.radius = [48], [64], 2000, 1, 8.0
    rows = table_rows(run(args.sizes, args.field_sizes, args.radius, args.pairs, args.repeat, args.seed))
    with _results.recorded() as rec:
        v = versions()
        print(f"## Build kernels ({v['device']}, jax {v['jax']}, numpy {v['numpy']}, python {v['python']})")
        print()
        print(_results.md_table(HEADER, rows))
    # the Headline: the largest map with every row, and the distance field of the largest
    top = max(args.sizes)
    head = [r for r in rows if r[1] == f"{top}^2"] + [r for r in rows if r[1] == f"{max(args.field_sizes)}^2"
                                                       and max(args.field_sizes) > top]
    _results.write_results("bench_build", [(None, rec.getvalue())], (HEADER, head),
                           title="Build kernels: the distance field, the feasible pairs, the build",
                           folder=_results.results_folder(args, small=args.small), script=__file__, argv=argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
