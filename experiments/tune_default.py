"""The study that chose the ``default`` preset (fuzzy_acs_jax/colony/presets.py), on a tuning set kept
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

Each part is a study (``fuzzy_acs_jax.study``) run into a temporary folder or ``--runs``. The ``s``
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

from fuzzy_acs_jax.study import Query, StudySpec, load_results, run_study, summarize
from fuzzy_acs_jax.util import versions

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import _results  # noqa: E402  experiments/_results.py: the results page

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


def parse_args(argv=None):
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
    _results.add_args(ap, runs=True)
    args = ap.parse_args(argv)
    _results.runs_folder(args)
    return args


def shared_part(root, args, grid, config):
    """The shared maps' tuning rows: (summary by grid point with the mean gap, by grid point and
    map, the rows used); the mean gap uses every run (a failed run is an infinite gap): it
    separates settings whose medians are all 0."""
    axes = list(grid)
    seeds_maps = list(range(args.seed_base, args.seed_base + args.seeds_maps))
    labelled = QUALITY["shared_queries"](args.maps, lambda n: tuning_rows(n, args.queries))
    spec = StudySpec(name="tune-shared", preset="default", seeds=seeds_maps, grid=grid, config=config,
                     queries=[q for _, q in labelled])
    df_m = run(spec, root)
    label_of = {q.map: label for label, q in labelled}
    df_m["label"] = [label_of[m] for m in df_m["map"]]
    by_m = summarize(df_m, by=axes).set_index(axes)
    by_m["mean_gap"] = df_m["gap_percent"].fillna(float("inf")).groupby([df_m[a] for a in axes]).mean()
    per_map = summarize(df_m, by=axes + ["label"]).set_index(axes + ["label"])
    used = [f"{label}: scenario rows {', '.join(map(str, q.scen_rows))} of {os.path.basename(q.scen)}"
            for label, q in labelled]
    return by_m, per_map, used, df_m.attrs["study"]["compiles"]


def generated_part(root, args, seeds, config):
    """The generated maps over GEN_GRID, ranked: (table, queries, compiles)."""
    labelled = QUALITY["generated_queries"](root, GEN_MAP_SEEDS, 4, 32.0)
    spec = StudySpec(name="tune-generated", preset="default", seeds=seeds[:args.seeds_gen], grid=GEN_GRID,
                     config=config, queries=[q for _, q in labelled])
    df_g = run(spec, root)
    gaxes = list(GEN_GRID)
    gen = summarize(df_g, by=gaxes).set_index(gaxes)
    gen["mean_gap"] = df_g["gap_percent"].fillna(float("inf")).groupby([df_g[a] for a in gaxes]).mean()
    gen = gen.sort_values(["success", "median_gap", "mean_gap"], ascending=[False, True, True], kind="stable")
    return gen, [f"{label} {q.start} -> {q.goal}" for label, q in labelled], df_g.attrs["study"]["compiles"]


def run_all(args, grid):
    """Every study: a dict of what the tables print."""
    config = {"n_iters": args.iters} if args.iters else {}
    seeds = list(range(args.seed_base, args.seed_base + args.seeds))
    shared = not args.small and args.queries > 0 and os.path.isdir(args.maps)
    n_points = len(list(itertools.product(*grid.values())))
    r = dict(seeds=seeds, shared=shared, by_m=None, used=[], gen=None)
    with contextlib.ExitStack() as stack:
        root = args.runs or stack.enter_context(tempfile.TemporaryDirectory(prefix="tune-default-"))
        spec = StudySpec(name="tune-builtin", preset="default", seeds=seeds, grid=grid, config=config,
                         queries=[Query(**QUALITY["BUILTIN"])])
        t = time.perf_counter()
        df_b = run(spec, root)
        r.update(s_per_point=(time.perf_counter() - t) / n_points, compiles=df_b.attrs["study"]["compiles"],
                 by_b=summarize(df_b, by=list(grid)).set_index(list(grid)), opt=df_b["optimal_length"].iloc[0])
        if shared:
            r["by_m"], r["per_map"], r["used"], c = shared_part(root, args, grid, config)
            r["compiles"] += c
        if not args.small and not args.no_generated:
            r["gen"], r["gen_queries"], c = generated_part(root, args, seeds, config)
            r["compiles"] += c
    return r


def print_sets(args, r, wall):
    v = versions()
    print(f"## Tuning the default preset ({v['device']}, jax {v['jax']}, numpy {v['numpy']}, {wall:.0f} s, "
          f"{r['compiles']} compiles)")
    print()
    print("Tuning set, disjoint from experiments/quality.py's (seeds 0 .., its scenario rows):")
    print()
    print(f"* built-in map, thesis start and goal, optimum {r['opt']:.4f} px: seeds {QUALITY['seed_text'](r['seeds'])}")
    if r["shared"]:
        seeds_maps = list(range(args.seed_base, args.seed_base + args.seeds_maps))
        for u in r["used"]:
            print(f"* {u}, seeds {QUALITY['seed_text'](seeds_maps)}")
    else:
        why = "--small" if args.small else "--queries 0" if args.queries == 0 else f"not found at {args.maps}"
        print(f"* shared maps: skipped ({why})")
    if r["gen"] is not None:
        print(f"* generated maps: {'; '.join(r['gen_queries'])}; seeds {QUALITY['seed_text'](r['seeds'][:args.seeds_gen])}")
    print()
    if r["gen"] is not None:
        print("### Generated 512 x 512 random maps (spacing 4, radius 32; ranked by success, median gap, mean gap)")
        print()
        print("| rank | goal_metric | goal_form | q0 | beta3 | success | median gap % | mean gap % | p90 % | optimal |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        print_ranked(r["gen"], list(GEN_GRID), tuple(GEN_DEFAULT[a] for a in GEN_GRID),
                     lambda d, x: f"{d['goal_metric']} | {d['goal_form']} | {d['q0']:g} | {d['beta3']:g} | "
                                  f"{x['success']:.0%} | {x['median_gap']:.3f} | {x['mean_gap']:.3f} | "
                                  f"{x['p90_gap']:.3f} | {x['optimal']:.0%}")
        print()


def _cell(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def print_tables(args, grid, r) -> list:
    """The built-in and shared-map tables and the ranking; returns the Headline's rows."""
    axes = list(grid)
    print("### Built-in map")
    print()
    print("| variant | q0 | beta3 | beta2 | median gap % | p90 % | optimal | s |")
    print("|---|---|---|---|---|---|---|---|")
    for key, s in r["by_b"].iterrows():
        d = dict(zip(axes, key))
        print(f"| {d['variant']} | {d['q0']:g} | {d['beta3']:g} | {d['beta2']:g} | {s['median_gap']:.3f} | "
              f"{s['p90_gap']:.3f} | {s['optimal']:.0%} | {r['s_per_point']:.1f} |")
    by_m, by_b = r["by_m"], r["by_b"]
    default_key = tuple(DEFAULT[a] for a in axes)
    if by_m is None:
        best = by_b.sort_values(["median_gap", "p90_gap"], kind="stable")
        return [(str(i), *map(_cell, key), "-", f"{s['median_gap']:.3f}")
                for i, (key, s) in enumerate(best.head(4).iterrows(), 1)]
    labels = [label for label, *_ in QUALITY["CASES"]]
    print()
    print(f"### Shared maps ({args.queries} row(s) per map x {args.seeds_maps} seeds; a failed run counts as an "
          "infinite gap)")
    print()
    print("| variant | q0 | beta3 | beta2 | median gap % | mean gap % | p90 % | optimal | success | "
          + " | ".join(f"{lb} median %" for lb in labels) + " |")
    print("|---|---|---|---|---|---|---|---|---|" + "---|" * len(labels))
    for key, s in by_m.iterrows():
        d = dict(zip(axes, key))
        cells = [f"{r['per_map'].loc[(*key, lb), 'median_gap']:.3f}" for lb in labels]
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
    print_ranked(rank, axes, default_key,
                 lambda d, x: f"{d['variant']} | {d['q0']:g} | {d['beta3']:g} | {d['beta2']:g} | "
                              f"{x['median_gap']:.3f} | {x['mean_gap']:.3f} | {x['p90_gap']:.3f} | {x['builtin']:.3f}",
                 top=5)
    pos = list(rank.index).index(default_key) + 1
    print()
    print(f"the default preset (variant {DEFAULT['variant']}, q0 {DEFAULT['q0']:g}, beta3 {DEFAULT['beta3']:g}, "
          f"beta2 {DEFAULT['beta2']:g}) ranks {pos} of {len(rank)} on the tuning set")
    return [(f"{i}{' (default)' if key == default_key else ''}", *map(_cell, key), f"{x['median_gap']:.3f}",
             f"{x['builtin']:.3f}") for i, (key, x) in enumerate(rank.iterrows(), 1) if key == default_key or i <= 3]


def main(argv=None):
    args = parse_args(argv)
    grid = {k: (v if k == "variant" else v[:1]) for k, v in GRID.items()} if args.small else dict(GRID)
    t0 = time.perf_counter()
    r = run_all(args, grid)
    with _results.recorded() as rec:
        print_sets(args, r, time.perf_counter() - t0)
        rows = print_tables(args, grid, r)
    head = ("rank", *grid, "shared maps median gap %", "built-in median gap %")
    _results.write_results("tune_default", [(None, rec.getvalue())], (head, rows),
                           title="Tuning the default preset", folder=_results.results_folder(args, args.small),
                           script=__file__, argv=argv)


if __name__ == "__main__":
    main()
