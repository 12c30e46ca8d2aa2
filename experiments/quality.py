"""Solution quality: the gap to the exact lattice optimum over many seeds, as three studies.

* The built-in map (thesis start and goal, spacing 10, radius 150, robot radius 10): the
  ``default`` and ``thesis`` presets, ``--seeds-builtin`` seeds (64: seeds 0 .. 63).
* ``../shared/maps``: arena, random-32-32-20, Berlin_0_256 and AR0500SR with the ``default``
  preset, ``--queries`` scenario queries per map x ``--seeds`` seeds (32: seeds 0 .. 31), point
  robot (robot radius 0). The queries are the scenario rows at evenly spaced positions of the
  later (longer) half of each ``.scen`` file (:func:`pick_rows`); with the default 4 queries:
  arena rows 80, 106, 133, 159; random-32-32-20 rows 204, 272, 340, 408; Berlin_0_256 rows 465,
  620, 774, 929; AR0500SR rows 100, 133, 166, 199 (0-based). ``experiments/tune_default.py``
  tunes the default preset's grid on other rows and on seeds from 1000, so these numbers are
  held out from that tuning (not from every design choice: the wavefront goal term was chosen
  by looking at this table's AR0500SR runs, see the README). On AR0500SR the gap to the Anya any-angle optimum is reported too. Caveat: Anya's
  points are cell *corners* and it may touch obstacle corners; our nodes are cell *centres* (a
  half-cell shift of both ends against the obstacles) and our collision rule never touches a
  blocked cell, and the lattice restricts the angles, so that gap mixes the lattice's cost with
  the conventions' difference.

Each part is a study (``fuzzy_acs_jax.study``: one compiled program per shape bucket, results in
a folder of Parquet files), run into a temporary folder, or into ``--runs`` (kept; a rerun with the
same settings resumes and reuses it). A bucket's queries share the largest of their waypoint caps
(the ``max_steps`` column of each row says which), so a short query of a shared map may walk up to
a longer query's cap.

The gap of a run is ``length / optimum - 1`` on the same graph (same moves, same lengths); a run
is optimal when it is within 1e-6 of the optimum; a failed run counts as an infinite gap. Prints
a markdown table; the last line reads ``median gap, default preset, built-in map: N.NN %``. Writes
the page ``docs/results/quality.md`` (``--results DIR``; a ``--small`` run writes none unless given).

Run: ``python experiments/quality.py`` (about 30 minutes on 2 idle cores, 61 minutes on 2 loaded ones; the
generated 512 x 512 maps at spacing 1 and the Milan any-angle queries take most of it).
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import os
import sys
import tempfile
import time

import numpy as np

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.study import Query, StudySpec, load_results, run_study, summarize
from fuzzy_acs_jax.util import versions

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import _results  # experiments/_results.py: the results page

SHARED = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps"))

# label, map file, scenario file, spacing, radius
CASES = [
    ("arena", "movingai/arena.map", "movingai/arena.map.scen", 1, 10.0),
    ("random-32-32-20", "movingai/random-32-32-20.map", "movingai/random-32-32-20-random-1.scen", 1, 8.0),
    ("Berlin_0_256", "movingai/Berlin_0_256.map", "movingai/Berlin_0_256.map.scen", 2, 20.0),
    ("AR0500SR", "anyangle/AR0500SR.map", "anyangle/AR0500SR.map.scen", 2, 20.0),
]
PARTS = ("builtin", "shared", "random", "random1", "narrow", "turn", "anyangle")
BUILTIN = dict(map="builtin", start=maps.THESIS_START, goal=maps.THESIS_GOAL, spacing=10, radius=150.0,
               robot_radius=10.0)


def far_queries(m, spacing: int, radius: float, margin: int = 8):
    """Two far queries on a generated map: lattice nodes of the move graph's largest connected
    component nearest the corners (margin, margin) -> (W-1-margin, H-1-margin) and (margin,
    H-1-margin) -> (W-1-margin, margin), so the exact optimum exists. [((sx, sy), (gx, gy)), ...]"""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from fuzzy_acs_jax import build_problem

    free = np.argwhere(~m.occupied)  # (y, x); any two free pixels: the problem's own start and goal
    pb = build_problem(m, tuple(free[0][::-1]), tuple(free[-1][::-1]), spacing=spacing, radius=radius,
                       robot_radius=0.0)
    nbr = np.asarray(pb.graph.nbr)[: pb.n_lattice]
    rows, cols = np.nonzero(nbr >= 0)
    keep = nbr[rows, cols] < pb.n_lattice
    adj = coo_matrix((np.ones(keep.sum()), (rows[keep], nbr[rows, cols][keep])), shape=(pb.n_lattice,) * 2)
    _, label = connected_components(adj, directed=True, connection="weak")
    big = np.flatnonzero(label == np.bincount(label).argmax())
    xy = np.asarray(pb.graph.xy)[big].astype(int)
    h, w = m.occupied.shape
    lo_x, hi_x, lo_y, hi_y = margin, w - 1 - margin, margin, h - 1 - margin

    def near(x, y):
        return tuple(int(v) for v in xy[np.argmin((xy[:, 0] - x) ** 2 + (xy[:, 1] - y) ** 2)])
    return [(near(lo_x, lo_y), near(hi_x, hi_y)), (near(lo_x, hi_y), near(hi_x, lo_y))]


def generated_queries(root: str, map_seeds, spacing: int, radius: float, size: int = 512, density: float = 0.2):
    """[(label, Query)]: ``maps.random_map(size, size, density, seed)`` per seed, written as a
    MovingAI file under ``root/maps`` (the study records its sha256), with :func:`far_queries`
    chosen at spacing 4 (a spacing-4 lattice node is a node at spacing 1 and 2 as well)."""
    out = []
    for seed in map_seeds:
        m = maps.random_map(size, size, density, seed)
        path = maps.save_movingai(os.path.join(root, "maps", f"{m.source}.map"), m)
        for k, (s, g) in enumerate(far_queries(m, 4, 32.0)):
            out.append((f"{m.source} q{k}", Query(map=os.path.abspath(path), start=s, goal=g, spacing=spacing,
                                                   radius=radius, robot_radius=0.0)))
    return out


def map_queries(m, n: int, seed: int = 0, pool: int = 64):
    """n far queries on a map without a scenario file: ``pool`` random pairs of free pixels of its
    largest 4-connected free component (connected under either contact convention), the n
    farthest apart, from ``numpy.random.default_rng(seed)``. [((sx, sy), (gx, gy)), ...]"""
    from scipy import ndimage

    lab, _ = ndimage.label(~m.occupied)
    big = np.bincount(lab.ravel())[1:].argmax() + 1
    yx = np.argwhere(lab == big)
    rng = np.random.default_rng(seed)
    pairs = rng.integers(0, len(yx), size=(pool, 2))
    d = np.hypot(*(yx[pairs[:, 0]] - yx[pairs[:, 1]]).T)
    pick = pairs[np.argsort(-d, kind="stable")[:n]]
    return [(tuple(int(v) for v in yx[a][::-1]), tuple(int(v) for v in yx[b][::-1])) for a, b in pick]


def pick_rows(n_rows: int, n: int) -> list[int]:
    """n 0-based rows at evenly spaced positions of the later (longer) half of a scenario file."""
    return np.linspace(n_rows // 2, n_rows - 1, n).round().astype(int).tolist()


def shared_queries(maps_dir: str, rows_of) -> list[tuple[str, Query]]:
    """[(label, Query)] per case; ``rows_of(n_rows)`` gives the scenario rows to take."""
    out = []
    for label, mp, sc, spacing, radius in CASES:
        scen = os.path.join(maps_dir, sc)
        rows = tuple(rows_of(len(maps.load_scen(scen))))
        out.append((label, Query(map=os.path.abspath(os.path.join(maps_dir, mp)), scen=os.path.abspath(scen),
                                 scen_rows=rows, spacing=spacing, radius=radius, robot_radius=0.0)))
    return out


def anya_lengths(path):
    """{(sx, sy, gx, gy): Anya optimal any-angle length} from joined_AR0500SR.csv."""
    out = {}
    with open(path) as fh:
        for row in csv.DictReader(fh):
            out[(int(row["sx"]), int(row["sy"]), int(row["gx"]), int(row["gy"]))] = float(row["anya_len"])
    return out


def seed_text(seeds) -> str:
    seeds = list(seeds)
    if len(seeds) == 1:
        return str(seeds[0])
    return f"{seeds[0]} .. {seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else ", ".join(map(str, seeds))


def run(name, spec, root, memory_gb=2.0):
    """Runs (or resumes) ``spec`` into ``root/name`` and returns its table (one row per colony)."""
    folder = os.path.join(root, name)
    print(f"  study {name}: {len(spec.queries)} query tables x {spec.seeds} seeds, preset {spec.preset}",
          file=sys.stderr, flush=True)
    res = run_study(spec, folder, memory_gb=memory_gb, progress=sys.stderr.isatty())
    df = load_results(folder)
    df.attrs["run"] = res
    return df


def seconds_per_colony(df) -> float:
    """A study's wall time less its compiles, per colony it computed (problem builds included)."""
    r = df.attrs["run"]
    return (r.wall_s - r.compile_s) / max(r.colonies, 1)


def fmt(s):
    return f"{s['median_gap']:.3f} | {s['p90_gap']:.3f} | {s['optimal']:.0%} | {s['success']:.0%}"


def warm_colony_seconds(query: Query, repeats: int = 3) -> float:
    """Wall time of one warm colony (batch 1, the default preset, block_until_ready; compile apart)."""
    import jax

    from fuzzy_acs_jax import build_problem, colony
    from fuzzy_acs_jax.colony import presets

    pb = build_problem(maps.load_map(query.map), query.start, query.goal, spacing=query.spacing,
                       radius=query.radius, robot_radius=query.robot_radius or 0.0)
    pre = presets.get_preset("default", pb)
    solve = colony.make_solver(pre.config)
    jax.block_until_ready(solve(pb.graph, pre.params, jax.random.key(0)))
    times = []
    for k in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(solve(pb.graph, pre.params, jax.random.key(k + 1)))
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def generated_part(root, args, config):
    """Rows for the generated 512 x 512 random maps (issue 8): spacing 4 / radius 32 and spacing 1 /
    radius 8, the default preset (and at spacing 4 the previous default: wavefront ratio goal term,
    q0 0.5, the thesis's stop at dead ends)."""
    rows, used, compiles = [], [], 0
    old = {"q0": [0.5], "goal_metric": ["wavefront"], "goal_form": ["ratio"], "dead_end": ["stop"]}
    for spacing, radius in args.generated:
        labelled = generated_queries(root, args.map_seeds, spacing, radius, size=args.size)
        queries = [q for _, q in labelled]
        for name, grid in (("default", {}), ("previous default", old))[: 2 if spacing == 4 and not args.small else 1]:
            spec = StudySpec(name=f"quality-random512-s{spacing}-{name.replace(' ', '-')}", preset="default",
                             seeds=args.seeds_generated, config=config, grid=grid, queries=queries)
            df = run(spec.name, spec, root)
            compiles += df.attrs["study"]["compiles"]
            s = summarize(df.assign(all=1), by="all").iloc[0]
            batch = seconds_per_colony(df)
            warm = warm_colony_seconds(queries[0]) if name == "default" and not args.small else float("nan")
            rows.append(f"| random {args.size} x {args.size}, 20 % (spacing {spacing}, radius {radius:g}) | {name} | {len(queries)} | "
                        f"{args.seeds_generated} | {df.groupby('query')['optimal_length'].first().mean():.2f} (mean) | "
                        f"{fmt(s)} | - | {warm:.2f} s warm, {batch:.2f} s in the study |")
        used.append(f"random {args.size} x {args.size} maps (maps.random_map, density 0.2) at spacing {spacing}, map seeds "
                    f"{seed_text(args.map_seeds)}, "
                    f"far queries {'; '.join(f'{q.start} -> {q.goal}' for q in queries)}, "
                    f"seeds {seed_text(range(args.seeds_generated))}")
    return rows, used, compiles


NARROW = ("room-32-32-4", "random-64-64-20", "warehouse-10-20-10-2-1")  # ../shared/maps/movingai, no .scen


def narrow_part(root, args, config):
    """Rows for the maps whose one-cell doors and aisles the lattice misses at coarse spacing: success
    where the map connects start and goal (every map_queries pair: one 4-connected free component),
    spacings 1 and 2 (radius 6 x spacing, point robot), the lattice and the ``connected`` node set."""
    rows, used, compiles = [], [], 0
    for label in NARROW:
        path = os.path.join(args.maps, "movingai", f"{label}.map")
        if not os.path.isfile(path):
            rows.append(f"| {label}: not found at {args.maps} | | | | | | | | | |")
            continue
        pairs = map_queries(maps.load_map(path), args.narrow_queries, seed=0)
        for spacing in (1, 2):
            for nodes in ("lattice", "connected") if spacing > 1 else ("lattice",):
                queries = [Query(map=os.path.abspath(path), start=s, goal=g, spacing=spacing, radius=6.0 * spacing,
                                 robot_radius=0.0, nodes=nodes) for s, g in pairs]
                spec = StudySpec(name=f"quality-{label}-s{spacing}-{nodes}", preset="default", seeds=args.seeds_narrow,
                                 config=config, queries=queries)
                df = run(spec.name, spec, root)
                compiles += df.attrs["study"]["compiles"]
                joined = df.groupby("query")["optimal_length"].first().map(np.isfinite)
                s_all = summarize(df.assign(all=1), by="all").iloc[0]
                s_ok = df[df["optimal_length"].map(np.isfinite)]
                gap = summarize(s_ok.assign(all=1), by="all").iloc[0] if len(s_ok) else None
                batch = seconds_per_colony(df)
                rows.append(f"| {label} (spacing {spacing}, radius {6 * spacing}, nodes {nodes}) | default | {len(pairs)} | "
                            f"{args.seeds_narrow} | {int(joined.sum())} of {len(pairs)} joined by the move graph | "
                            f"{'-' if gap is None else f'{gap.median_gap:.3f}'} | {'-' if gap is None else f'{gap.p90_gap:.3f}'} | "
                            f"{'-' if gap is None else f'{gap.optimal:.0%}'} | {s_all.success:.0%} | - | {batch:.2f} s in the study |")
        used.append(f"{label}: map_queries(seed 0) {'; '.join(f'{s} -> {g}' for s, g in pairs)} (all joined by "
                    f"the free space), seeds {seed_text(range(args.seeds_narrow))}")
    return rows, used, compiles


# map label -> (map, w_turn px per radian, w_moves px per move) for the turn-aware rows
TURN_CASES = {"built-in": ("builtin", 60.0, 0.0),
              "room-32-32-4": ("movingai/room-32-32-4.map", 4.0, 0.0),
              "random-64-64-20": ("movingai/random-64-64-20.map", 4.0, 0.0)}


def turn_part(args):
    """Turn-aware cost (thesis 5.2.1): the default preset with ``cost="turn"`` against the exact
    lifted-graph optimum (exact.turn_aware.turn_optimum) on the same cost, one far query per map."""
    import jax
    import jax.numpy as jnp

    from fuzzy_acs_jax import build_problem, colony
    from fuzzy_acs_jax.colony import presets
    from fuzzy_acs_jax.exact import optimum, turn_aware
    from fuzzy_acs_jax.graph import paths

    rows, used = [], []
    for label, (mp, w_turn, w_moves) in TURN_CASES.items():
        if mp == "builtin":
            pb = build_problem(maps.builtin_map(), maps.THESIS_START, maps.THESIS_GOAL, spacing=10, radius=150.0,
                               robot_radius=10.0)
            what = "thesis start and goal"
        else:
            path = os.path.join(args.maps, mp)
            if not os.path.isfile(path):
                rows.append(f"| {label}: not found at {args.maps} | | | | | | | | | |")
                continue
            m = maps.load_map(path)
            (start, goal), = map_queries(m, 1, seed=0)
            pb = build_problem(m, start, goal, spacing=1, radius=6.0, robot_radius=0.0)
            what = f"map_queries(seed 0) {start} -> {goal}, spacing 1, radius 6, point robot"
        exact = turn_aware.turn_optimum(pb, w_turn, w_moves)
        lopt = optimum.optimal_path(pb)
        lcost = paths.path_cost(lopt.waypoints, w_turn, w_moves).cost
        pre = presets.get_preset("default", pb, cost="turn")
        params = pre.params.replace(w_turn=w_turn, w_moves=w_moves)
        solve = colony.make_solver(pre.config, batched=True)
        keys = jax.vmap(jax.random.key)(jnp.arange(args.seeds_turn))
        jax.block_until_ready(solve(pb.graph, params, keys))
        t = time.perf_counter()
        res = jax.device_get(solve(pb.graph, params, keys))
        per = (time.perf_counter() - t) / args.seeds_turn
        gap = 100.0 * (np.asarray(res.best_length, np.float64) / exact.cost - 1.0)
        gap = np.where(np.asarray(res.success), gap, np.inf)
        rows.append(f"| {label} | {w_turn:g} / {w_moves:g} | {args.seeds_turn} | {exact.cost:.2f} "
                    f"({exact.length:.2f} px, {exact.turn:.2f} rad) | {lcost:.2f} ({lopt.length:.2f} px) | "
                    f"{np.median(gap):.3f} | {np.quantile(gap, 0.9):.3f} | {np.mean(gap <= 1e-4):.0%} | "
                    f"{np.mean(res.success):.0%} | {per:.2f} |")
        used.append(f"turn-aware, {label}: {what}, seeds {seed_text(range(args.seeds_turn))}")
    return rows, used


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=32, help="seeds per query on the shared maps (default 32: 0 .. 31)")
    ap.add_argument("--seeds-builtin", type=int, default=64, help="seeds on the built-in map (default 64: 0 .. 63)")
    ap.add_argument("--queries", type=int, default=4, help="scenario queries per shared map (default 4)")
    ap.add_argument("--maps", default=SHARED, help="folder of the shared benchmark maps")
    ap.add_argument("--iters", type=int, default=None, help="iterations per colony (default: the preset's)")
    ap.add_argument("--parts", default=",".join(PARTS), help=f"comma list of parts to run (default all: {','.join(PARTS)})")
    ap.add_argument("--map-seeds", default="0,1,2", help="seeds of the generated random maps (default 0,1,2; "
                    "tune_default.py tunes on 100, 101, 102)")
    ap.add_argument("--seeds-generated", type=int, default=16, help="seeds per generated-map query (default 16)")
    ap.add_argument("--size", type=int, default=512, help="side of the generated random maps, px (default 512)")
    ap.add_argument("--seeds-turn", type=int, default=32, help="seeds per turn-aware query (default 32)")
    ap.add_argument("--narrow-queries", type=int, default=8, help="queries per narrow-passage map (default 8)")
    ap.add_argument("--seeds-narrow", type=int, default=8, help="seeds per narrow-passage query (default 8)")
    ap.add_argument("--anyangle-queries", type=int, default=32, help="queries per any-angle map (default 32)")
    ap.add_argument("--small", action="store_true", help="the test suite's smoke run: the generated part only, one "
                    "48 x 48 map, one seed, 2 iterations, no timing")
    _results.add_args(ap, runs=True)
    args = ap.parse_args(argv)
    _results.runs_folder(args)
    if args.small:
        args.parts, args.size, args.map_seeds, args.seeds_generated, args.iters = "random", 48, "0", 1, 2
    args.map_seeds = [int(v) for v in args.map_seeds.split(",")]
    args.part_set = set(args.parts.split(","))
    if args.part_set - set(PARTS):
        ap.error(f"--parts: unknown {sorted(args.part_set - set(PARTS))}; choose from {','.join(PARTS)}")
    args.generated = [sg for sg, name in (((4, 32.0), "random"), ((1, 8.0), "random1")) if name in args.part_set]
    return args


def builtin_part(root, args, config):
    """Rows for the built-in map, the default and thesis presets; {preset: its summary}."""
    rows, used, compiles, builtin = [], [], 0, {}
    for preset in ("default", "thesis"):
        spec = StudySpec(name=f"quality-builtin-{preset}", preset=preset, seeds=args.seeds_builtin,
                         config=config, queries=[Query(**BUILTIN)])
        df = run(spec.name, spec, root)
        compiles += df.attrs["study"]["compiles"]
        s = summarize(df, by="query").iloc[0]
        builtin[preset] = s
        rows.append(f"| built-in (thesis-like) | {preset} | 1 | {args.seeds_builtin} | "
                    f"{df['optimal_length'].iloc[0]:.2f} | {fmt(s)} | - |")
    used.append(f"built-in map, thesis start {maps.THESIS_START} and goal {maps.THESIS_GOAL}: "
                f"seeds {seed_text(range(args.seeds_builtin))}")
    return rows, used, compiles, builtin


def shared_part(root, args, config):
    """Rows for the shared maps' scenario queries (the gap to Anya on AR0500SR too)."""
    if not os.path.isdir(args.maps):
        return [f"| shared maps not found at {args.maps} | | | | | | | | | |"], [], 0
    rows, used = [], []
    anya = anya_lengths(os.path.join(args.maps, "anyangle", "joined_AR0500SR.csv"))
    labelled = shared_queries(args.maps, lambda n: pick_rows(n, args.queries))
    spec = StudySpec(name="quality-shared", preset="default", seeds=args.seeds, config=config,
                     queries=[q for _, q in labelled])
    df = run(spec.name, spec, root)
    label_of = {q.map: label for label, q in labelled}
    df["label"] = [label_of[m] for m in df["map"]]
    per_map = summarize(df, by="label").set_index("label")
    for label, _mp, sc, spacing, radius in CASES:
        sub = df[df["label"] == label]
        opts = sub.groupby("query")["optimal_length"].first()
        anya_gaps = []
        if label == "AR0500SR":
            for _, g in sub.groupby("query"):
                key = (int(g["start_x"].iloc[0]), int(g["start_y"].iloc[0]),
                       int(g["goal_x"].iloc[0]), int(g["goal_y"].iloc[0]))
                if key in anya:
                    anya_gaps.append(np.median(g["length"].to_numpy(np.float64)) / anya[key] - 1.0)
        anya_txt = f"{100 * np.median(anya_gaps):.2f} % (median over queries)" if anya_gaps else "-"
        rows.append(f"| {label} (spacing {spacing}, radius {radius:g}) | default | {len(opts)} | {args.seeds} | "
                    f"{opts.mean():.2f} (mean) | {fmt(per_map.loc[label])} | {anya_txt} |")
        used.append(f"{label}: scenario rows {', '.join(map(str, sorted(sub['scen_row'].unique())))} "
                    f"of {os.path.basename(sc)}, seeds {seed_text(range(args.seeds))}")
    return rows, used, df.attrs["study"]["compiles"]


def run_parts(args):
    """Every part asked for: (table rows, queries and seeds used, compiles, turn-aware rows, the
    built-in summaries {preset: row})."""
    parts, config = args.part_set, ({"n_iters": args.iters} if args.iters else {})
    rows, used, compiles, turn_rows, builtin = [], [], 0, [], {}
    with contextlib.ExitStack() as stack:
        root = args.runs or stack.enter_context(tempfile.TemporaryDirectory(prefix="quality-"))
        if "builtin" in parts:
            rows, used, compiles, builtin = builtin_part(root, args, config)
        if args.generated:
            r, u, c = generated_part(root, args, config)
            rows, used, compiles = rows + r, used + u, compiles + c
        if "narrow" in parts:
            r, u, c = narrow_part(root, args, config)
            rows, used, compiles = rows + r, used + u, compiles + c
        if "turn" in parts:
            turn_rows, u = turn_part(args)
            used += u
        if "shared" in parts:
            r, u, c = shared_part(root, args, config)
            rows, used, compiles = rows + r, used + u, compiles + c
    return rows, used, compiles, turn_rows, builtin


def print_tables(args, rows, used, compiles, turn_rows, builtin, wall):
    v = versions()
    print(f"## Quality: gap to the exact lattice optimum ({v['device']}, jax {v['jax']}, numpy {v['numpy']}, "
          f"{wall:.0f} s, {compiles} compiles)")
    print()
    print("Held out from the grid tuning of the default preset (experiments/tune_default.py uses seeds from "
          "1000 and other scenario rows). Queries and seeds:")
    print()
    for u in used:
        print(f"* {u}")
    print()
    print("| map | preset | queries | seeds | optimum (px) | median gap % | p90 gap % | optimal | success | gap to Anya "
          "| time per colony |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(r if r.count("|") >= 12 else r + " - |")
    print()
    if turn_rows:
        print("### Turn-aware cost (length + w_turn x turn + w_moves x moves; default preset with cost='turn')")
        print()
        print("Gap to the exact optimum of the same cost on the lifted graph (turn_cost.turn_optimum). The "
              "length-optimal path's turn-aware cost is beside it, so the difference the weights make shows.")
        print()
        print("| map | w_turn / w_moves | seeds | turn-aware optimum (length, turn) | length optimum's cost (length) "
              "| median gap % | p90 gap % | optimal | success | s per colony (batch) |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for r in turn_rows:
            print(r)
        print()
    print("The thesis preset falls short for the reasons NOTES.md gives: no goal term (the walk is "
          "undirected within the 10-waypoint cap, so few ants arrive), q0 = 0.9 with alpha = 2 converges early "
          "onto the first trail found, the literal 1 / L deposit is smaller than tau0 so the best trail is not "
          "reinforced, and there is no local search.")
    print()
    if "anyangle" in args.part_set:
        print("### Any-angle: the colony's path refined (fuzzy-acs plan --refine shortcut) against Anya")
        print()
        import runpy

        anyangle = runpy.run_path(os.path.join(HERE, "refine_anyangle.py"))
        anyangle["main"](["--maps", os.path.join(args.maps, "anyangle"), "--source", "colony",
                          "--queries", str(args.anyangle_queries), "--spacing-ar", "2", "--spacing-milan", "4",
                          "--no-results"])
        print()
    if "default" in builtin:
        print(f"median gap, default preset, built-in map: {builtin['default']['median_gap']:.2f} %")


#: the Headline's rows: the main table's rows whose first cell starts with one of these, in this order
HEADLINE_ROWS = ("built-in (thesis-like) | default", "built-in (thesis-like) | thesis",
                 "random 512 x 512, 20 % (spacing 4, radius 32) | default", "Berlin_0_256", "AR0500SR",
                 "random 48 x 48")


def headline(rows):
    """(header, rows): a few rows of the main table, its gap columns."""
    cells = [[c.strip() for c in r.strip("|").split("|")] for r in rows]
    picked = []
    for key in HEADLINE_ROWS:
        picked += [c for c in cells if " | ".join(c[:2]).startswith(key) and c not in picked][:1]
    return (("map", "preset", "seeds", "median gap %", "p90 gap %", "optimal", "success"),
            [(c[0], c[1], c[3], c[5], c[6], c[7], c[8]) for c in picked] or [("-",) * 7])


def main(argv=None):
    args = parse_args(argv)
    t0 = time.perf_counter()
    rows, used, compiles, turn_rows, builtin = run_parts(args)
    with _results.recorded() as rec:
        print_tables(args, rows, used, compiles, turn_rows, builtin, time.perf_counter() - t0)
    _results.write_results("quality", [(None, rec.getvalue())], headline(rows),
                           title="Quality: the gap to the exact lattice optimum",
                           folder=_results.results_folder(args, args.small), script=__file__, argv=argv)


if __name__ == "__main__":
    main()
