"""Chooses the fixed regulated controller ``fuzzy-acs navigate`` drives with (issue 20 item 6).

Usage:
    python experiments/navigate_controller.py [--seeds 3] [--queries 8] [--query-seed 1] [--small]
        [--results docs/results | --no-results]

On the maps of ``experiments/navigation.py`` (built-in, lse_arena, turtlebot3_world, arena,
Berlin_0_256; the 40 cm thesis robot), the ``safe`` preset's colony plans ``--queries`` far
queries per map (``navigation.navigation_queries(seed=--query-seed)``; the default query seed 1
is the tuning seed, disjoint from the seed 0 that ``navigation.py`` reports, and the built-in
map's thesis query is not added here) with ``--seeds`` colony seeds. Every path is then driven
with every point of a grid of regulated pure pursuit settings (``GRID``; goal radius 0.1 m,
dt 0.1 s, as ``navigate`` drives): lookahead, speed, lookahead gain, curvature
slow-down radius, the angular speed limit and the rotate-in-place threshold (Nav2's Regulated Pure Pursuit terms,
``pursuit.controller``). A grid chunk is one ``rollout_batch`` of paths x points robots.

The chosen point is the one whose worst map has the largest share of runs that reach the goal
without a collision (a default must work on any map); among those, the most such runs over all
maps, then the largest 10th percentile of the minimum footprint clearance (rounded to 1 cm), then
the shortest median time to goal. It is written into the package as
``fuzzy_acs_jax.pursuit.NAVIGATE_PURSUIT`` by hand, and ``navigation.py`` measures it on the
reported queries. Output: the page ``navigate_controller.md`` (the best points, the chosen one
per map). Run: about 5 minutes on 2 cores.
"""
from __future__ import annotations

import argparse
import itertools
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import navigation as nav  # noqa: E402  experiments/navigation.py: maps, queries, colonies
import numpy as np  # noqa: E402

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.pursuit import NAVIGATE_PURSUIT, PursuitConfig, PursuitParams, horizon_for, rollout_batch
from fuzzy_acs_jax.util import versions

#: The grid (name -> values); the fields not named keep PursuitParams' defaults.
GRID = {
    "lookahead_m": (0.15, 0.2, 0.25, 0.3, 0.4),
    "v_m_s": (0.4, 0.6, 0.8, 1.0),
    "max_omega": (2.0, 3.0),
    "lookahead_gain_s": (0.0, 0.15, 0.3, 0.6),
    "curvature_slowdown_radius_m": (0.0, 0.5, 1.0, 1.5),
    "rotate_threshold_rad": (math.inf, 0.785),
}


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=3, help="colony seeds per query")
    p.add_argument("--queries", type=int, default=8, help="queries per map")
    p.add_argument("--query-seed", type=int, default=1, help="seed of the query draw (navigation.py reports 0)")
    p.add_argument("--small", action="store_true", help="smoke run: 2 maps, 2 queries, 1 seed, 20 iterations")
    p.add_argument("--chunk", type=int, default=12, help="grid points per rollout_batch")
    _results.add_args(p)
    return p.parse_args(argv)


def grid_points() -> list[dict]:
    return [dict(zip(GRID, vals)) for vals in itertools.product(*GRID.values())]


def drive_grid(m, planned, points, chunk):
    """Every planned path driven with every grid point: dict of arrays [G, N] (clean, clearance_m, time_s)."""
    res = m.resolution_m
    wp, n, start = nav._padded(m, planned)
    slowest = PursuitParams(v_m_s=min(GRID["v_m_s"]))
    horizon = max(horizon_for(r["path"], res, slowest, 0.1, regulated=True) for r in planned)  # as follow sizes it
    cfg = PursuitConfig(horizon=horizon, dt=0.1, regulated=True, max_waypoints=wp.shape[1])
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    k = len(planned)
    out = {"clean": [], "clearance_m": [], "time_s": []}
    for c0 in range(0, len(points), chunk):
        pts = points[c0:c0 + chunk]
        pts = pts + [pts[-1]] * (chunk - len(pts))  # one shape for every chunk: one compile
        fields = {name: np.repeat(np.asarray([p[name] for p in pts], np.float32), k) for name in GRID}
        params = PursuitParams(**fields)
        tile = lambda x: np.tile(x, (chunk,) + (1,) * (x.ndim - 1))  # noqa: E731  robot c * k + i
        _, met = jax.device_get(rollout_batch(tile(wp), tile(n), tile(start), params, nav.ROBOT, cfg, dist,
                                              jnp.float32(res)))
        take = min(chunk, len(points) - c0)
        clean = (met.reached & ~met.collided).reshape(chunk, k)[:take]
        out["clean"].append(clean)
        out["clearance_m"].append(np.asarray(met.min_clearance_m).reshape(chunk, k)[:take])
        out["time_s"].append(np.where(clean, np.asarray(met.time_to_goal_s).reshape(chunk, k)[:take], np.nan))
    return {key: np.concatenate(v) for key, v in out.items()}


def score(per_map, g):
    """The ranking key of grid point g (higher is better): the worst map's share of clean runs, then
    all clean runs, the 10th percentile of the minimum clearance [cm, rounded], minus the median time."""
    clean = np.concatenate([r["clean"][g] for r in per_map.values()])
    clear = np.concatenate([r["clearance_m"][g] for r in per_map.values()])
    time_s = np.concatenate([r["time_s"][g] for r in per_map.values()])
    worst = min(float(np.mean(r["clean"][g])) for r in per_map.values())
    t = float(np.nanmedian(time_s)) if np.any(clean) else math.inf
    return (round(worst, 6), int(np.sum(clean)), round(float(np.percentile(clear, 10)) * 100), -t)


def _row(p, clean, clear, time_s, worst):
    t = float(np.nanmedian(time_s)) if np.any(clean) else math.nan
    vals = [nav._fmt(p[name], "g") for name in GRID]
    return vals + [f"{100 * worst:.1f}", f"{100 * np.mean(clean):.1f}", f"{100 * np.percentile(clear, 10):.1f}",
                   f"{100 * np.median(clear):.1f}", nav._fmt(t, ".1f")]


def main(argv=None):
    args = _parse(argv)
    seeds = list(range(1 if args.small else args.seeds))
    n_q = 2 if args.small else args.queries
    cases = [c for c in nav.CASES[: 2 if args.small else None] if c.path is None or os.path.exists(c.path)]
    points = grid_points()
    t0 = time.perf_counter()
    per_map = {}
    for case in cases:
        m = nav.load(case)
        qs = nav.navigation_queries(m, n_q, args.query_seed, case.spacing, case.radius)
        print(f"{case.name}: {len(qs)} queries, planning (safe) ...", flush=True)
        runs, _ = nav.plan_case(case, m, qs, seeds, 20 if args.small else None, pipelines=("safe",))
        planned = [r for r in runs if r["planned"]]
        t = time.perf_counter()
        per_map[case.name] = drive_grid(m, planned, points, args.chunk)
        print(f"  {len(planned)} paths x {len(points)} points driven in {time.perf_counter() - t:.1f} s", flush=True)
    wall = time.perf_counter() - t0
    allr = {key: np.concatenate([v[key] for v in per_map.values()], axis=1) for key in ("clean", "clearance_m", "time_s")}
    keys = [score(per_map, g) for g in range(len(points))]
    order = sorted(range(len(points)), key=lambda g: keys[g], reverse=True)
    best = order[0]
    head = list(GRID) + ["worst map's clean %", "reached, no collision %", "p10 min clearance (cm)", "median min clearance (cm)",
                         "median time to goal (s)"]
    row = lambda g, r: _row(points[g], r["clean"][g], r["clearance_m"][g], r["time_s"][g],  # noqa: E731
                            keys[g][0] if r is allr else np.mean(r["clean"][g]))
    shipped = {name: float(getattr(NAVIGATE_PURSUIT, name)) for name in GRID}
    v = versions()
    n_runs = allr["clean"].shape[1]
    text = [f"`python experiments/navigate_controller.py --seeds {len(seeds)} --queries {n_q} --query-seed "
            f"{args.query_seed}{' --small' if args.small else ''}`: {len(cases)} maps, {n_runs} safe-preset paths, "
            f"{len(points)} grid points, {wall:.0f} s on {v['device']} (jax {v['jax']}).", "",
            "The ten best points over all runs (regulated pure pursuit, goal radius 0.1 m, dt 0.1 s):", "", _results.md_table(head, [row(g, allr) for g in order[:10]]), "",
            "The chosen point on each map:", "",
            _results.md_table(["map"] + head[len(GRID):], [[name] + row(best, r)[len(GRID):]
                                                             for name, r in per_map.items()]), "",
            f"Chosen: {points[best]}. Shipped as `NAVIGATE_PURSUIT`: {shipped}"
            + (" (the same)." if all(math.isclose(shipped[k_], points[best][k_]) for k_ in GRID) else
               " (differs: update the package or say why).")]
    out = "\n".join(text) + "\n"
    print(out)
    chosen = row(best, allr)
    headline = (["controller", "worst map's clean %", "reached, no collision %", "median time to goal (s)"],
                [["chosen", chosen[len(GRID)], chosen[len(GRID) + 1], chosen[-1]]])
    _results.write_results("navigate_controller", [(None, out)], headline,
                           title="The fixed controller of navigate", folder=_results.results_folder(args, args.small),
                           script=__file__, argv=argv)


if __name__ == "__main__":
    main()
