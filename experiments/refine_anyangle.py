"""Any-angle refinement against the any-angle optimum: AR0500SR and Milan_1_1024 with Anya's lengths.

For each map, ``--queries`` of the 200 benchmark queries (rows at evenly spaced positions of the
result files, 0-based: ``round(linspace(0, 199, n))``), the GPPC rule (``contact="allowed"``),
a point robot (robot radius 0), and each lattice spacing asked for:

1. build the lattice problem (radius ``--radius-factor`` x spacing) and its exact lattice optimum
   (``optimum.optimal_path``);
2. put the query's ends where Anya has them: Anya's points are pixel *corners* (cell (x, y) is the
   square [x, x+1] x [y, y+1]), ours are pixel centres (pixel (x, y) is [x - 1/2, x + 1/2] x ...),
   so Anya's start (sx, sy) is our (sx - 1/2, sy - 1/2). The path refined is
   ``corner -> lattice optimum -> corner`` (a half-diagonal stub inside the free end pixel at each
   end): it joins Anya's own points, so ``length / anya >= 1`` exactly, and a ratio of 1 is the
   any-angle optimum itself;
3. ``refine.refine_path(..., continuous=False)`` (the exact shortcut) on it.

Reported per map and spacing: the ratio to Anya of the lattice path (with the stubs) and of the
refined path (median, p90, max), the refinement's wall time per query (median, p90), and, from the
result files, Theta*'s ratio and its time column (microseconds, as the benchmark writes it) and
Anya's ``runt_micro``. The queries are the first ``--queries`` rows of a fixed permutation (numpy seed 0)
whose corner ends can be joined: our rule refuses any segment through a pixel corner where two
diagonally touching pixels are blocked, its own endpoints included, so a query that starts or ends
in such a (concave) corner is passed over (counted in the table).

Run: ``python experiments/refine_anyangle.py`` (32 queries per map and spacing; about 15 minutes on
2 busy cores: building the lattice problem, its wavefront above all, is the slow part, 10+ s per
Milan query) or ``--small`` (8 queries, AR0500SR spacing 2, Milan spacing 4; a few minutes).
"""
from __future__ import annotations

import argparse
import csv
import os
import platform
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)
import _results  # experiments/_results.py: the results page
import jax  # noqa: E402

from fuzzy_acs_jax import colony, maps
from fuzzy_acs_jax.colony import presets
from fuzzy_acs_jax.exact import optimal_path, path_length, refine_path
from fuzzy_acs_jax.graph import build, segments_feasible

_distance_field = maps.distance_field
_cache = {}


def _cached_distance_field(occupied, *a, **k):
    """maps.distance_field, once per map (build_problem computes it for every query; 4 s on Milan)."""
    key = (occupied.shape, hash(np.packbits(occupied).tobytes()))
    if key not in _cache:
        _cache[key] = _distance_field(occupied, *a, **k)
    return _cache[key].copy()


maps.distance_field = _cached_distance_field  # the same values, computed once

MAPS = {"AR0500SR": "AR0500SR.map", "Milan_1_1024": "Milan_1_1024.map"}


def read_queries(folder: str, name: str):
    """[(start, goal, anya length, anya us, theta* length, theta* time)] for the 200 queries."""
    out = []
    with open(os.path.join(folder, f"anya_{name}_result.csv")) as fh:
        for row in csv.DictReader(fh, delimiter=";"):
            s = tuple(int(v) for v in row["start"].strip("()").split(","))
            g = tuple(int(v) for v in row["target"].strip("()").split(","))
            out.append([s, g, float(row["length"]), float(row["runt_micro"]), None, None])
    path = os.path.join(folder, f"theta_star_{name}_result.csv")
    if os.path.exists(path):
        with open(path) as fh:
            for row in csv.DictReader(fh):
                i = int(row["Index"])
                if i < len(out):
                    out[i][4], out[i][5] = float(row["length"]), float(row["time"])
    return out


def stub_ok(occupied, query) -> bool:
    """Both half-diagonal stubs (Anya's corner -> our pixel centre) pass the exact rule."""
    (sx, sy), (gx, gy) = query[0], query[1]
    p = np.array([[sx - 0.5, sy - 0.5], [gx - 0.5, gy - 0.5]])
    return bool(segments_feasible(occupied, p, np.array([[sx, sy], [gx, gy]], np.float64), "allowed").all())


def pick(occupied, queries, n: int):
    """The first n queries, in the order of a fixed permutation of the rows (numpy seed 0), whose
    stubs are valid; and the rows skipped on the way (their corner end is a concave or squeeze
    corner of the obstacles: our rule refuses a segment through such a corner, endpoints included)."""
    order = np.random.default_rng(0).permutation(len(queries)).tolist()
    rows, skipped = [], []
    for i in order:
        if len(rows) == n:
            break
        (rows if stub_ok(occupied, queries[i]) else skipped).append(i)
    return sorted(rows), skipped


def run_one(m, query, spacing: int, radius: float, source: str = "optimum", seed: int = 0):
    """One query: the lattice optimum's path (``source="optimum"``) or the default preset colony's
    best path with ``seed`` (``"colony"``, what ``fuzzy-acs plan --refine shortcut`` refines), then
    the exact shortcut between Anya's corner points."""
    (sx, sy), (gx, gy), anya = query[0], query[1], query[2]
    prob = build.build_problem(m, (sx, sy), (gx, gy), spacing=spacing, radius=radius, robot_radius=0, n_rays=8,
                                 contact="allowed")
    opt = optimal_path(prob)
    if not opt.success:
        return None, "lattice: unreachable"
    lattice_gap, colony_s = 0.0, 0.0
    path = np.asarray(opt.waypoints, np.float64)
    if source == "colony":
        pre = presets.get_preset("default", prob)
        solve = colony.make_solver(pre.config)
        jax.block_until_ready(solve(prob.graph, pre.params, jax.random.key(seed)))  # compile apart
        t = time.perf_counter()
        res = jax.device_get(solve(prob.graph, pre.params, jax.random.key(seed)))
        colony_s = time.perf_counter() - t
        if not res.success:
            return None, "colony: no path"
        path = np.asarray(res.best_xy[: int(res.n_moves) + 1], np.float64)
        lattice_gap = float(res.best_length) / opt.length - 1.0
    xy = np.concatenate([[[sx - 0.5, sy - 0.5]], path, [[gx - 0.5, gy - 0.5]]])
    try:
        t = time.perf_counter()
        res = refine_path(prob, xy, continuous=False)
        dt = time.perf_counter() - t
    except ValueError as err:  # a stub at a squeeze corner
        return None, f"stub: {err}"
    return {"lattice": path_length(xy) / anya, "refined": res.length / anya, "time_s": dt,
            "n_candidates": res.n_candidates, "passes": res.passes, "valid": res.valid,
            "lattice_gap": lattice_gap, "colony_s": colony_s}, ""


def q(values, p):
    return float(np.percentile(np.asarray(values, np.float64), p)) if len(values) else float("nan")


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--maps", default=os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps", "anyangle")),
                    help="folder with the maps and the Anya / Theta* result files (default ../shared/maps/anyangle)")
    ap.add_argument("--queries", type=int, default=32, help="queries per map, evenly spaced of the 200 (default 32)")
    ap.add_argument("--spacing-ar", default=None, help="AR0500SR lattice spacings (default 1,2; 2 with --small; "
                    "'' for none)")
    ap.add_argument("--spacing-milan", default=None, help="Milan_1_1024 lattice spacings (default 4; '' for none)")
    ap.add_argument("--radius-factor", type=float, default=4.0, help="reach radius = this x spacing (default 4)")
    ap.add_argument("--source", default="optimum,colony",
                    help="paths to refine, comma list: 'optimum' (the lattice optimum's), 'colony' (the default "
                         "preset colony's best, seed = the query's row; colony time warm, compile apart) "
                         "(default both)")
    ap.add_argument("--small", action="store_true", help="at most 8 queries, AR0500SR spacing 2, Milan spacing 4")
    _results.add_args(ap)
    args = ap.parse_args(argv)
    if args.small:
        args.queries = min(args.queries, 8)
    args.spacing_ar = ("2" if args.small else "1,2") if args.spacing_ar is None else args.spacing_ar
    args.spacing_milan = "4" if args.spacing_milan is None else args.spacing_milan
    args.sources = args.source.split(",")
    if set(args.sources) - {"optimum", "colony"}:
        ap.error(f"--source: unknown {sorted(set(args.sources) - {'optimum', 'colony'})}")
    return args


def table_row(name, m, queries, rows, passed_over, spacing, source, radius_factor):
    """One row of the table: every picked query of one map, spacing and path source. Returns the
    markdown row and (map, spacing, source, queries, refined / Anya median, max, Theta* / Anya median)."""
    radius = radius_factor * spacing
    got, skipped = [], []
    for i in rows:
        r, why = run_one(m, queries[i], spacing, radius, source, seed=i)
        if r is None:
            skipped.append(f"{i}: {why[:60]}")
            continue
        assert r["valid"] and r["refined"] >= 1 - 1e-9, (name, i, r)
        got.append((i, r))
    lat = [r["lattice"] for _, r in got]
    ref = [r["refined"] for _, r in got]
    tms = [1e3 * r["time_s"] for _, r in got]
    cand = [r["n_candidates"] for _, r in got]
    th = [queries[i][4] / queries[i][2] for i, _ in got if queries[i][4] is not None]
    th_t = [queries[i][5] for i, _ in got if queries[i][5] is not None]
    an_t = [queries[i][3] for i, _ in got]
    cgap = [100 * r["lattice_gap"] for _, r in got]
    cs = [r["colony_s"] for _, r in got]
    colony_cells = f"{q(cgap, 50):.3f} | {q(cs, 50):.2f}" if source == "colony" else "- | -"
    top = max(ref) if ref else float("nan")
    line = (f"| {name} | {spacing} | {radius:g} | {source} | {len(got)} (+{len(passed_over)} passed over) | "
            f"{q(lat, 50):.4f} | {q(lat, 90):.4f} | {q(ref, 50):.5f} | {q(ref, 90):.5f} | {top:.5f} "
            f"| {q(tms, 50):.1f} | {q(tms, 90):.1f} | {q(cand, 50):.0f} | {colony_cells} "
            f"| {q(th, 50):.5f} | {q(th_t, 50):.0f} | {q(an_t, 50):.0f} | {len(skipped)} |")
    for s in skipped:
        print(f"  skipped {name} spacing {spacing} query {s}", file=sys.stderr)
    return line, (name, spacing, source, len(got), f"{q(ref, 50):.5f}", f"{top:.5f}", f"{q(th, 50):.5f}")


def print_tables(args) -> list:
    """Prints the table (a row as soon as it is done); returns the Headline's rows."""
    dev = jax.devices()[0]
    print(f"device: {dev.platform} ({getattr(dev, 'device_kind', '?')}), {os.cpu_count()} CPU cores; jax "
          f"{jax.__version__}, numpy {np.__version__}; python {platform.python_version()}")
    print()
    print("| map | spacing | radius | path | queries | lattice / Anya median | p90 | refined / Anya median | p90 | max "
          "| refine time median (ms) | p90 (ms) | candidates (median) | colony gap to lattice optimum median % "
          "| colony time median (s) | Theta* / Anya median | Theta* time median (us) | Anya time median (us) | skipped |")
    print("|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    head = []
    for name, spacings in (("AR0500SR", args.spacing_ar), ("Milan_1_1024", args.spacing_milan)):
        if not spacings:
            continue
        m = maps.load_map(os.path.join(args.maps, MAPS[name]))
        queries = read_queries(args.maps, name)
        rows, passed_over = pick(m.occupied, queries, args.queries)
        print(f"  {name}: rows {rows}; passed over (corner end refused by the rule): {passed_over}", file=sys.stderr)
        for spacing, source in ((int(s), src) for s in spacings.split(",") for src in args.sources):
            line, h = table_row(name, m, queries, rows, passed_over, spacing, source, args.radius_factor)
            print(line, flush=True)
            head.append(h)
    print()
    print("Ratios are lengths over Anya's optimum between the same corner points; the lattice path includes "
          "the two half-diagonal stubs from Anya's corners to the pixel centres. Refinement: "
          "refine.refine_path(continuous=False), the exact shortcut; its time excludes building the lattice. "
          "'colony' rows refine the default preset colony's best path (one seed per query: its row number).")
    return head


def main(argv=None) -> int:
    args = parse_args(argv)
    if not os.path.isdir(args.maps):
        print(f"no map folder {args.maps!r}", file=sys.stderr)
        return 2
    with _results.recorded() as rec:
        head = print_tables(args)
    _results.write_results(
        "refine_anyangle", [(None, rec.getvalue())],
        (("map", "spacing", "path", "queries", "refined / Anya median", "max", "Theta* / Anya median"), head),
        title="Any-angle refinement against Anya's optimum", folder=_results.results_folder(args, args.small),
        script=__file__, argv=argv)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
