"""Benchmark: whole commands on maps of growing size, cold and warm, against an 8-connected A*.

    python experiments/bench_scale.py                 # random 512^2 / 1024^2 .map, a maze, the shared maps
    python experiments/bench_scale.py --sizes 512 1024 2048
    python experiments/bench_scale.py --small         # what the test runs

Each row is one ``fuzzy-acs plan`` (or ``navigate``) command with its default lattice (chosen
from the map: no --spacing, --radius or --nodes) run as a fresh process: "cold" with
empty compile, traced-program and graph caches (a new cache folder), "warm" the same command
again (everything cached). Its columns: the map and its format, the robot radius, the flags,
nodes and slots, the command's own timings (build = the query's build, of which graph = the
map's part; compile; colony; refine), the whole command's wall time from the process's start and
its peak RSS (the step timings are the warm run's), success, and the length over references: the 8-connected optimum without corner
cutting (the MovingAI rule; scipy's Dijkstra on the free pixels, timed here as the A* baseline
on the same query) and the exact any-angle optimum: Anya's where the shared maps give it, else
:class:`exact.visibility.AnyAngleOracle` (a visibility graph over the convex corners, checked
equal to Anya's lengths; "-" where the map has too many corners for it).

Generated maps (seeded): random 20 % single-cell obstacles and a maze (MovingAI ``.map``, robot
radius 0, contact forbidden), and an office floor (``maps.office_map``: 5 cm per pixel, 6 m rooms,
80 cm doors, furniture; a ROS map with the CLI's default 20 cm robot radius, a 40 cm robot), its
query between the free pixels nearest two opposite map corners. Shared maps: AR0500SR (``.map``, contact allowed: the GPPC rule,
Anya's optimum from ``joined_AR0500SR.csv``; Anya's ends are pixel corners, the planner's pixel
centres, so that ratio is the exact one within about 1.5 px over the path's length) and the AWS
small warehouse (ROS map, 2 cm, ``navigate`` with its 20 cm robot).

Bad input (``--bad-input-size``, default 4000): ``fuzzy-acs plan`` on a 4000^2 office floor with a
start inside an obstacle, a start off the map, a goal the robot does not fit at, and a build over
the memory budget: each must exit with code 2 and a one-line error within 2 s of the process's start.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.util import versions

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402  experiments/_results.py: the results page

SHARED = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "..", "shared", "maps")


def octile_optimum(blocked: np.ndarray, start, goal) -> tuple[float, float]:
    """(length, seconds): the 8-connected shortest path without corner cutting (a diagonal step
    needs both side pixels free), scipy's Dijkstra from the start (the A* baseline's answer)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    t = time.perf_counter()
    h, w = blocked.shape
    free = ~blocked
    idx = np.arange(h * w).reshape(h, w)
    a, b, c = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        ys, ye = 0, h - dy
        xs, xe = max(0, -dx), w - max(0, dx)
        src, dst = (slice(ys, ye), slice(xs, xe)), (slice(ys + dy, ye + dy), slice(xs + dx, xe + dx))
        ok = free[src] & free[dst]
        if dy and dx:  # both side pixels free
            ok &= free[ys:ye, xs + dx:xe + dx] & free[ys + dy:ye + dy, xs:xe]
        a.append(idx[src][ok]), b.append(idx[dst][ok]), c.append(np.full(int(ok.sum()), math.hypot(dy, dx)))
    a, b, c = np.concatenate(a), np.concatenate(b), np.concatenate(c)
    g = csr_matrix((np.concatenate([c, c]), (np.concatenate([a, b]), np.concatenate([b, a]))), shape=(h * w, h * w))
    d = dijkstra(g, indices=start[1] * w + start[0], min_only=True)
    return float(d[goal[1] * w + goal[0]]), time.perf_counter() - t


def _free_near(m, xy):
    free = np.argwhere(~m.occupied)
    k = int(np.argmin(((free[:, ::-1] - np.asarray(xy)) ** 2).sum(1)))
    return int(free[k, 1]), int(free[k, 0])


def _rooms(m) -> int:
    """Rooms of an office map: free regions once the doors are closed (a dilation by a door's half width)."""
    from scipy import ndimage

    return int(ndimage.label(~ndimage.binary_dilation(m.occupied, iterations=int(0.4 / m.resolution_m) + 1))[1])


def _far_pair(m, rr):
    """(start, goal): free pixels (after inflating by rr) nearest two opposite corners of the map."""
    from scipy import ndimage

    free = ~maps.inflate(m.occupied, rr)
    labels, _ = ndimage.label(free)
    big = labels == np.argmax(np.bincount(labels.ravel())[1:]) + 1
    pts = np.argwhere(big)
    h, w = m.occupied.shape
    ends = []
    for xy in ((0, 0), (w - 1, h - 1)):
        k = int(np.argmin(((pts[:, ::-1] - np.asarray(xy)) ** 2).sum(1)))
        ends.append((int(pts[k, 1]), int(pts[k, 0])))
    return ends[0], ends[1]


def any_angle(blocked, start, goal, contact):
    """(length, seconds) of the exact any-angle optimum (exact.visibility.AnyAngleOracle), or
    (None, s) where the map has too many corners for the oracle."""
    from fuzzy_acs_jax.exact.visibility import AnyAngleOracle

    t = time.perf_counter()
    try:
        return AnyAngleOracle(blocked, contact, max_pairs=10_000_000).length(start, goal), time.perf_counter() - t
    except ValueError:
        return None, time.perf_counter() - t


def cases(args, folder):
    """(name, format, map path, start, goal, robot radius px, command, flags, any-angle optimum)."""
    out = []
    flags = ["--refine"]  # the default command: the lattice is chosen from the map
    for n in args.sizes:
        m = maps.random_map(n, n, 0.2, seed=args.seed)
        path = maps.save_movingai(os.path.join(folder, f"random-{n}-20-s{args.seed}.map"), m)
        out.append((f"random 20 % {n}^2", ".map", path, _free_near(m, (2, 2)), _free_near(m, (n - 3, n - 3)), 0.0,
                    "plan", flags, None))
    for n in args.maze_sizes:
        m = maps.maze_map(n, n, 8, seed=args.seed)
        path = maps.save_movingai(os.path.join(folder, f"maze-{n}-s{args.seed}.map"), m)
        out.append((f"maze {n}^2 (8 px corridors)", ".map", path, _free_near(m, (2, 2)), _free_near(m, (n - 3, n - 3)),
                    0.0, "plan", flags, None))
    for n in args.office_sizes:
        m = maps.office_map(n, n, seed=args.seed)  # 5 cm per pixel, 80 cm doors, 6 m rooms, furniture
        path = maps.save_ros_yaml(os.path.join(folder, f"office-{n}-s{args.seed}.yaml"), m)
        rr = maps.default_robot_radius(m)  # the CLI's default robot: 20 cm (a 40 cm robot), in px
        far = _far_pair(m, rr)
        out.append((f"office {n}^2 at 5 cm ({_rooms(m)} rooms, 80 cm doors)", "ROS", path, *far, rr, "plan", flags,
                    None))
    if args.shared and os.path.isdir(SHARED):
        ar = os.path.join(SHARED, "anyangle", "AR0500SR.map")
        with open(os.path.join(SHARED, "anyangle", "joined_AR0500SR.csv")) as fh:
            row = max(csv.DictReader(fh), key=lambda r: float(r["anya_len"]))  # the longest query
        s, g = (int(row["sx"]), int(row["sy"])), (int(row["gx"]), int(row["gy"]))
        out.append(("AR0500SR (its longest Anya query)", ".map", ar, s, g, 0.0, "plan",
                    ["--contact", "allowed", "--refine"], float(row["anya_len"])))
        wh = os.path.join(SHARED, "ros", "aws_small_warehouse.yaml")
        out.append(("AWS small warehouse 1536 x 1504, 2 cm", "ROS", wh, (200, 800), (1050, 900), 10.0, "navigate", [],
                    None))
    return out


#: Runs a command and reports (exit code, peak RSS KB, wall s) of it alone. A child's ru_maxrss
#: starts from its parent's RSS at the fork (Linux carries the old image's high-water mark across
#: exec), so the command is started from this small interpreter, not from the benchmark's own
#: process (whose maps and Dijkstra graphs would count as the command's).
_WRAP = ("import os, subprocess, sys, time\n"
         "t = time.perf_counter()\n"
         "p = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)\n"
         "err = p.stderr.read()\n"
         "_, status, usage = os.wait4(p.pid, 0)\n"
         "wall = time.perf_counter() - t\n"
         "sys.stderr.buffer.write(err)\n"
         "print(os.waitstatus_to_exitcode(status), usage.ru_maxrss, wall)\n")


def _spawn(cmd, env):
    """(exit code, wall s from the command's start, peak RSS GB, stderr) of one command as a fresh process."""
    out = subprocess.run([sys.executable, "-c", _WRAP, *cmd], env=env, capture_output=True, text=True)
    code, rss_kb, wall = out.stdout.split()
    return int(code), float(wall), int(rss_kb) / 2 ** 20, out.stderr


def _run(cmd, env):
    """(wall s, peak RSS GB) of one command as a fresh process; an error names the command."""
    code, wall, rss, err = _spawn(cmd, env)
    if code != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {err[-2000:]}")
    return wall, rss


def measure(case, folder, i):
    name, fmt, path, start, goal, rr, command, flags, anya = case
    out_json = os.path.join(folder, f"case{i}.json")
    cmd = [sys.executable, "-m", "fuzzy_acs_jax.cli", command, path, "--start", *map(str, start), "--goal",
           *map(str, goal), *flags, "--json", out_json, "--quiet"]
    if command == "plan":
        cmd += ["--robot-radius", f"{rr:g}"]
    env = dict(os.environ, FUZZY_ACS_COMPILE_CACHE=os.path.join(folder, f"cache{i}"))
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    cold = _run(cmd, env)
    warm = _run(cmd, env)
    with open(out_json) as fh:
        rec = json.load(fh)
    plan = rec.get("plan", rec)
    t, prob = plan["timing"], plan["problem"]
    m = maps.load_map(path)
    blocked = maps.inflate(m.occupied, rr)
    octile, astar_s = octile_optimum(blocked, start, goal)
    if anya is None:
        anya, _ = any_angle(blocked, start, goal, "allowed" if "allowed" in flags else "forbidden")
    length = plan["length"] if plan["success"] else math.inf
    return dict(name=name, fmt=fmt, rr=rr, flags=" ".join(flags) or "(defaults)", command=command,
                nodes=prob["n_nodes"], slots=prob["n_slots"], build=t.get("build_s", 0.0), graph=t.get("graph_s", 0.0),
                compile=t.get("compile_s", 0.0), colony=t.get("run_s", 0.0), refine=t.get("refine_s", 0.0),
                cold=cold[0], warm=warm[0], rss=max(cold[1], warm[1]), success=plan["success"],
                over_octile=length / octile if math.isfinite(octile) else math.nan,
                over_anya=(length / anya) if anya else None, astar_s=astar_s)


def bad_input_cases(folder, size: int, seed: int):
    """(what, argv tail, map path) of the bad-input rows on a ``size``^2 office floor at 5 cm (a ROS
    map): a start inside an obstacle, a start off the map, a goal the 40 cm robot does not fit at
    (free, but within its radius of a wall), and a build over the memory budget (spacing 1 on the
    whole floor, the default budget)."""
    m = maps.office_map(size, size, seed=seed)
    path = maps.save_ros_yaml(os.path.join(folder, f"office-{size}-s{seed}.yaml"), m)
    rr = maps.default_robot_radius(m)
    s, g = _far_pair(m, rr)
    blocked = np.argwhere(m.occupied)
    wall = blocked[len(blocked) // 2][::-1]
    free = ~m.occupied
    tight = np.argwhere(free & maps.inflate(m.occupied, rr))[0][::-1]  # free, but the robot does not fit
    xy = lambda p: [str(int(v)) for v in p]  # noqa: E731
    return path, [
        ("start inside an obstacle", ["--start", *xy(wall), "--goal", *xy(g)]),
        ("start off the map", ["--start", str(size + 10), "5", "--goal", *xy(g)]),
        ("goal too close to a wall for the robot", ["--start", *xy(s), "--goal", *xy(tight)]),
        ("over the memory budget (--spacing 1)", ["--start", *xy(s), "--goal", *xy(g), "--spacing", "1"]),
    ]


def bad_input(folder, size: int, seed: int):
    """Rows (case, exit code, wall s from the process's start, peak RSS GB, the error's first line)."""
    path, todo = bad_input_cases(folder, size, seed)
    rows = []
    for what, tail in todo:
        env = dict(os.environ, FUZZY_ACS_COMPILE_CACHE=os.path.join(folder, "cache-bad"))
        code, wall, rss, err = _spawn([sys.executable, "-m", "fuzzy_acs_jax.cli", "plan", path, *tail], env)
        err = err.strip().splitlines()
        line = next((x for x in err if "error" in x.lower()), err[-1] if err else "")
        rows.append((what, code, f"{wall:.2f}", f"{rss:.2f}", line.replace("|", "/")[:240]))
    return rows


HEADER = ("map", "format", "robot r (px)", "command and flags", "nodes", "slots", "build s (graph s)", "compile s",
          "colony s", "refine s", "whole cold s", "whole warm s", "peak RSS GB", "found", "length / 8-conn. opt.",
          "length / any-angle opt.", "8-conn. Dijkstra s")


def row(r):
    f = lambda v: f"{v:.2f}"  # noqa: E731
    return (r["name"], r["fmt"], f"{r['rr']:g}", f"{r['command']} {r['flags']}", r["nodes"], r["slots"],
            f"{r['build']:.2f} ({r['graph']:.2f})", f(r["compile"]), f(r["colony"]), f(r["refine"]), f(r["cold"]),
            f(r["warm"]), f"{r['rss']:.2f}", "yes" if r["success"] else "NO", f"{r['over_octile']:.4f}",
            "-" if r["over_anya"] is None else f"{r['over_anya']:.4f}", f"{r['astar_s']:.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[512, 1024], help="random 20 %% maps, px a side")
    ap.add_argument("--maze-sizes", type=int, nargs="*", default=[512], help="maze maps, px a side")
    ap.add_argument("--office-sizes", type=int, nargs="*", default=[2048], help="office floors at 5 cm (ROS maps), px a side")
    ap.add_argument("--no-shared", dest="shared", action="store_false", help="leave out the shared maps")
    ap.add_argument("--seed", type=int, default=7, help="the generated maps' seed (not one tuned on)")
    ap.add_argument("--bad-input-size", type=int, default=4000,
                    help="the bad-input rows' office floor, px a side (0: none)")
    ap.add_argument("--small", action="store_true", help="tiny settings (the test)")
    _results.add_args(ap)
    args = ap.parse_args(argv)
    if args.small:
        args.sizes, args.maze_sizes, args.office_sizes, args.shared = [], [], [160], False
        args.bad_input_size = min(args.bad_input_size, 160)
    rows, bad = [], []
    with tempfile.TemporaryDirectory() as folder:
        for i, case in enumerate(cases(args, folder)):
            print(f"[{i + 1}] {case[0]} ...", file=sys.stderr, flush=True)
            rows.append(row(measure(case, folder, i)))
        if args.bad_input_size:
            print(f"bad input on a {args.bad_input_size}^2 office floor ...", file=sys.stderr, flush=True)
            bad = bad_input(folder, args.bad_input_size, args.seed)
    with _results.recorded() as rec:
        v = versions()
        print(f"## Whole commands, cold and warm ({v['device']}, {os.cpu_count()} cores, jax {v['jax']}, "
              f"numpy {v['numpy']}, python {v['python']})")
        print()
        print(_results.md_table(HEADER, rows))
        if bad:
            print()
            print(f"## Bad input: `fuzzy-acs plan` on a {args.bad_input_size}^2 office floor at 5 cm (ROS map, 40 cm "
                  "robot), a fresh process each, wall time from its start")
            print()
            print(_results.md_table(("case", "exit code", "wall s", "peak RSS GB", "what it says"), bad))
    head = [(r[0], r[3], r[10], r[11], r[12], r[13], r[14]) for r in rows]
    _results.write_results("bench_scale", [(None, rec.getvalue())],
                           (("map", "command and flags", "cold s", "warm s", "peak RSS GB", "found", "length / 8-conn. opt."), head),
                           title="Scale: whole commands on growing maps, cold and warm",
                           folder=_results.results_folder(args, small=args.small), script=__file__, argv=argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
