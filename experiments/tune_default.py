"""The study that chose the ``default`` preset (fuzzy_acs_jax/presets.py), on a tuning set kept
apart from the one ``experiments/quality.py`` reports.

The ``default`` preset (10 ants x 100 iterations, local search on) with a grid over the variant
(a static ColonyConfig axis: one compiled program per value), q0, the goal-term exponent beta3
and the band exponent beta2 (traced Params axes), reporting the gap to the exact lattice optimum:

* the built-in map (thesis start and goal, spacing 10, radius 150, robot radius 10), ``--seeds``
  seeds from ``--seed-base`` (32: seeds 1000 .. 1031; quality.py uses seeds 0 .. 63 there);
* generated 512 x 512 random maps, 20 % single-pixel obstacles (``maps.random_map``, map seeds
  100, 101, 102; quality.py reports seeds 0, 1, 2), quality.py's two far queries per map, spacing
  4, radius 32, point robot, ``--seeds-gen`` seeds from ``--seed-base`` (2: 1000, 1001), over a
  grid of the goal term's metric (graph / wavefront: static axes) and form (excess / ratio), q0
  and beta3 (``--no-generated`` skips it: about 6 minutes);
* the shared maps (``../shared/maps``: arena, random-32-32-20, Berlin_0_256, AR0500SR, with
  quality.py's spacing, radius and point robot), ``--queries`` scenario rows per map x
  ``--seeds-maps`` seeds from ``--seed-base`` (2 x 8: seeds 1000 .. 1007). The tuning rows are
  the rows just *before* each of quality.py's rows (quality.py takes 4 evenly spaced rows of the
  later half of each ``.scen`` file; these are its neighbours in the same length buckets), the
  first ``--queries`` of them: arena 79, 105, 132, 158; random-32-32-20 203, 271, 339, 407;
  Berlin_0_256 464, 619, 773, 928; AR0500SR 99, 132, 165, 198 (0-based). The script checks
  that they miss quality.py's rows (at its default ``--queries 4``) and prints the rows it used.

The grid's values were first chosen on the built-in map (and the wavefront goal term by looking
at quality.py's AR0500SR runs, see the README); this script keeps the grid tuning off
quality.py's queries and seeds, so that quality.py's table is held out from it.

Each part is a study (``fuzzy_acs_jax.study``) run into a temporary folder or ``--out``. The ``s``
column is the built-in study's wall time (compiles included) per grid point. The last table ranks
the grid points on the shared maps (median gap, then the mean gap with a failed run counted as
infinite, then p90, then the built-in median gap) and says where the preset's values rank.

Run: ``python experiments/tune_default.py [--seeds 32] [--seeds-maps 8] [--queries 2]``
(about 10 minutes on 2 cores); ``--small`` is the test suite's smoke run (one value per traced
axis, both variants, the built-in map only). Prints markdown tables.
"""
from __future__ import annotations

import argparse
import contextlib
import itertools
import os
import runpy
import sys
import tempfile
import time

from fuzzy_acs_jax.io import versions
from fuzzy_acs_jax.study import load_results, run_study
from fuzzy_acs_jax.study_report import summarize
from fuzzy_acs_jax.study_spec import Query, StudySpec

HERE = os.path.dirname(os.path.abspath(__file__))
QUALITY = runpy.run_path(os.path.join(HERE, "quality.py"))  # its CASES, rows and built-in query
QUALITY_QUERIES = 4  # quality.py's default --queries
GRID = {"variant": ["acs1997", "thesis"], "q0": [0.0, 0.5, 0.9], "beta3": [2.0, 4.0, 8.0], "beta2": [0.0, 1.0]}
DEFAULT = {"variant": "acs1997", "q0": 0.5, "beta3": 8.0, "beta2": 1.0}  # the preset's values
# generated 512 x 512 random maps (issue 8): the goal term's metric and form, q0, beta3
GEN_GRID = {"goal_metric": ["graph", "wavefront"], "goal_form": ["excess", "ratio"], "q0": [0.5, 0.9],
            "beta3": [4.0, 8.0]}
GEN_DEFAULT = {"goal_metric": "graph", "goal_form": "excess", "q0": 0.5, "beta3": 8.0}
GEN_MAP_SEEDS = (100, 101, 102)  # quality.py reports map seeds 0, 1, 2


def tuning_rows(n_rows: int, k: int) -> list[int]:
    """The rows just before quality.py's rows (its default 4), the first k; never one of them."""
    held_out = QUALITY["pick_rows"](n_rows, QUALITY_QUERIES)
    rows = [r - 1 for r in held_out][:k]
    assert not set(rows) & set(held_out), (rows, held_out)
    return rows


def print_ranked(table, axes, default_key, cells, top=None):
    """Markdown rows ``| rank | cells(axis values, row) |`` of a ranked table, the default marked;
    with ``top``, only the first ``top`` rows and the default's."""
    for i, (key, r) in enumerate(table.iterrows(), 1):
        if top is None or i <= top or key == default_key:
            mark = " (default)" if key == default_key else ""
            print(f"| {i}{mark} | {cells(dict(zip(axes, key)), r)} |")


def run(spec, root):
    folder = os.path.join(root, spec.name)
    print(f"  study {spec.name}: {len(spec.queries)} query tables x {len(spec.seeds)} seeds x "
          f"{len(list(itertools.product(*spec.grid.values())))} grid points", file=sys.stderr, flush=True)
    res = run_study(spec, folder, progress=sys.stderr.isatty())
    df = load_results(folder)
    df.attrs["run"] = res
    return df


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=32, help="seeds on the built-in map (default 32)")
    ap.add_argument("--seeds-maps", type=int, default=8, help="seeds per query on the shared maps (default 8)")
    ap.add_argument("--seed-base", type=int, default=1000, help="first seed (default 1000; quality.py uses 0 ..)")
    ap.add_argument("--queries", type=int, default=2, choices=range(0, QUALITY_QUERIES + 1),
                    help="tuning rows per shared map, 0 .. 4 (default 2)")
    ap.add_argument("--maps", default=QUALITY["SHARED"], help="folder of the shared benchmark maps")
    ap.add_argument("--small", action="store_true", help="one value per traced axis, both variants, the built-in "
                    "map only (the test suite's smoke run)")
    ap.add_argument("--seeds-gen", type=int, default=2, help="seeds per query on the generated maps (default 2)")
    ap.add_argument("--no-generated", action="store_true", help="skip the generated 512 x 512 maps")
    ap.add_argument("--iters", type=int, default=None, help="iterations per colony (default: the preset's)")
    ap.add_argument("--out", default=None, help="keep the study folders here (default: a temporary folder)")
    args = ap.parse_args()
    grid = {k: (v if k == "variant" else v[:1]) for k, v in GRID.items()} if args.small else dict(GRID)
    config = {"n_iters": args.iters} if args.iters else {}
    seeds = list(range(args.seed_base, args.seed_base + args.seeds))
    seeds_maps = list(range(args.seed_base, args.seed_base + args.seeds_maps))
    shared = not args.small and args.queries > 0 and os.path.isdir(args.maps)
    axes = list(grid)
    n_points = len(list(itertools.product(*grid.values())))

    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        root = args.out or stack.enter_context(tempfile.TemporaryDirectory(prefix="tune-default-"))
        spec = StudySpec(name="tune-builtin", preset="default", seeds=seeds, grid=grid, config=config,
                         queries=[Query(**QUALITY["BUILTIN"])])
        t = time.perf_counter()
        df_b = run(spec, root)
        s_per_point = (time.perf_counter() - t) / n_points
        compiles = df_b.attrs["study"]["compiles"]
        by_b = summarize(df_b, by=axes).set_index(axes)
        opt = df_b["optimal_length"].iloc[0]
        by_m, used = None, []
        if shared:
            labelled = QUALITY["shared_queries"](args.maps, lambda n: tuning_rows(n, args.queries))
            spec = StudySpec(name="tune-shared", preset="default", seeds=seeds_maps, grid=grid, config=config,
                             queries=[q for _, q in labelled])
            df_m = run(spec, root)
            compiles += df_m.attrs["study"]["compiles"]
            label_of = {q.map: label for label, q in labelled}
            df_m["label"] = [label_of[m] for m in df_m["map"]]
            by_m = summarize(df_m, by=axes).set_index(axes)
            # the mean gap uses every run (a failed run is an infinite gap): it separates settings
            # whose medians are all 0
            by_m["mean_gap"] = df_m["gap_percent"].fillna(float("inf")).groupby(
                [df_m[a] for a in axes]).mean()
            per_map = summarize(df_m, by=axes + ["label"]).set_index(axes + ["label"])
            for label, q in labelled:
                sc = os.path.basename(q.scen)
                used.append(f"{label}: scenario rows {', '.join(map(str, q.scen_rows))} of {sc}")
        gen = None
        if not args.small and not args.no_generated:
            labelled = QUALITY["generated_queries"](root, GEN_MAP_SEEDS, 4, 32.0)
            spec = StudySpec(name="tune-generated", preset="default", seeds=seeds[:args.seeds_gen], grid=GEN_GRID,
                             config=config, queries=[q for _, q in labelled])
            df_g = run(spec, root)
            compiles += df_g.attrs["study"]["compiles"]
            gaxes = list(GEN_GRID)
            gen = summarize(df_g, by=gaxes).set_index(gaxes)
            gen["mean_gap"] = df_g["gap_percent"].fillna(float("inf")).groupby([df_g[a] for a in gaxes]).mean()
            gen = gen.sort_values(["success", "median_gap", "mean_gap"], ascending=[False, True, True], kind="stable")
            gen_queries = [f"{label} {q.start} -> {q.goal}" for label, q in labelled]
    wall = time.perf_counter() - t0

    v = versions()
    print(f"## Tuning the default preset ({v['device']}, jax {v['jax']}, numpy {v['numpy']}, {wall:.0f} s, "
          f"{compiles} compiles)")
    print()
    print("Tuning set, disjoint from experiments/quality.py's (seeds 0 .., its scenario rows):")
    print()
    print(f"* built-in map, thesis start and goal, optimum {opt:.4f} px: seeds {QUALITY['seed_text'](seeds)}")
    if shared:
        for u in used:
            print(f"* {u}, seeds {QUALITY['seed_text'](seeds_maps)}")
    else:
        why = "--small" if args.small else "--queries 0" if args.queries == 0 else f"not found at {args.maps}"
        print(f"* shared maps: skipped ({why})")
    if gen is not None:
        print(f"* generated maps: {'; '.join(gen_queries)}; seeds {QUALITY['seed_text'](seeds[:args.seeds_gen])}")
    print()
    if gen is not None:
        print("### Generated 512 x 512 random maps (spacing 4, radius 32; ranked by success, median gap, mean gap)")
        print()
        print("| rank | goal_metric | goal_form | q0 | beta3 | success | median gap % | mean gap % | p90 % | optimal |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        print_ranked(gen, list(GEN_GRID), tuple(GEN_DEFAULT[a] for a in GEN_GRID),
                     lambda d, r: f"{d['goal_metric']} | {d['goal_form']} | {d['q0']:g} | {d['beta3']:g} | "
                                  f"{r['success']:.0%} | {r['median_gap']:.3f} | {r['mean_gap']:.3f} | "
                                  f"{r['p90_gap']:.3f} | {r['optimal']:.0%}")
        print()
    print("### Built-in map")
    print()
    print("| variant | q0 | beta3 | beta2 | median gap % | p90 % | optimal | s |")
    print("|---|---|---|---|---|---|---|---|")
    for key, s in by_b.iterrows():
        d = dict(zip(axes, key))
        print(f"| {d['variant']} | {d['q0']:g} | {d['beta3']:g} | {d['beta2']:g} | {s['median_gap']:.3f} | "
              f"{s['p90_gap']:.3f} | {s['optimal']:.0%} | {s_per_point:.1f} |")
    if by_m is None:
        return
    labels = [label for label, *_ in QUALITY["CASES"]]
    print()
    print(f"### Shared maps ({args.queries} row(s) per map x {args.seeds_maps} seeds; a failed run counts as an "
          "infinite gap)")
    print()
    print("| variant | q0 | beta3 | beta2 | median gap % | mean gap % | p90 % | optimal | success | "
          + " | ".join(f"{l} median %" for l in labels) + " |")
    print("|---|---|---|---|---|---|---|---|---|" + "---|" * len(labels))
    for key, s in by_m.iterrows():
        d = dict(zip(axes, key))
        cells = [f"{per_map.loc[(*key, l), 'median_gap']:.3f}" for l in labels]
        print(f"| {d['variant']} | {d['q0']:g} | {d['beta3']:g} | {d['beta2']:g} | {s['median_gap']:.3f} | "
              f"{s['mean_gap']:.3f} | {s['p90_gap']:.3f} | {s['optimal']:.0%} | {s['success']:.0%} | "
              + " | ".join(cells) + " |")
    rank = by_m[["median_gap", "mean_gap", "p90_gap"]].join(
        by_b[["median_gap"]].rename(columns={"median_gap": "builtin"}))
    rank = rank.sort_values(["median_gap", "mean_gap", "p90_gap", "builtin"], kind="stable")
    print()
    print("### Ranking on the tuning set (shared-map median gap, then mean, then p90, then built-in median)")
    print()
    print("| rank | variant | q0 | beta3 | beta2 | maps median % | maps mean % | maps p90 % | built-in median % |")
    print("|---|---|---|---|---|---|---|---|---|")
    default_key = tuple(DEFAULT[a] for a in axes)
    print_ranked(rank, axes, default_key,
                 lambda d, r: f"{d['variant']} | {d['q0']:g} | {d['beta3']:g} | {d['beta2']:g} | "
                              f"{r['median_gap']:.3f} | {r['mean_gap']:.3f} | {r['p90_gap']:.3f} | {r['builtin']:.3f}",
                 top=5)
    pos = list(rank.index).index(default_key) + 1
    print()
    print(f"the default preset (variant {DEFAULT['variant']}, q0 {DEFAULT['q0']:g}, beta3 {DEFAULT['beta3']:g}, "
          f"beta2 {DEFAULT['beta2']:g}) ranks {pos} of {len(rank)} on the tuning set")


if __name__ == "__main__":
    main()
