"""Controller tuning by gradient (optax.adam through the rollout) vs a grid search of equal wall time.

Issue 9 item 4. Paths: planned with ``fuzzy_acs_jax.plan`` (preset ``safe``, spacing 4 px,
radius 40 px, robot radius 4 px = 0.2 m) on six maps at 0.05 m/px, each path also driven
backwards (goal -> start), on:

* the built-in map, resampled from 0.02 to 0.05 m/px (a cell is blocked where any of the pixels
  it overlaps is): the thesis start / goal and random queries;
* two generated block maps (``maps.random_map`` 24 x 24 at 15 %, each cell 5 x 5 px: 25 cm blocks
  on a 6 m x 6 m floor) and a generated maze (``maps.maze_map``, 14 px = 0.7 m corridors);
* ``../shared/maps/ros``: ``lse_arena`` and the free part of ``turtlebot3_world`` (cropped), when
  that folder exists.

The maps are laid side by side on one canvas (1 px of wall between them) so that one distance
field serves the whole batch (``rollout_batch`` shares one map). The robot is ``DiffDrive()``
(40 cm), the controller MATLAB's pure pursuit with the Regulated-Pure-Pursuit terms
(``PursuitConfig(regulated=True)``), dt 0.1 s, the horizon ``pursuit.tuning.tuning_horizon``
of the longest path at 0.3 m/s; the start for every path is MATLAB's 0.5 m lookahead and
0.3 m/s with the regulation off.

What runs (times: best wall time of ``repeats`` calls after a warm-up call,
``block_until_ready``; compile = first call - that):

1. A few Adam steps with each batching layout (``pursuit.tuning.LAYOUTS``), and a 32-point
   probe grid for the grid's seconds per point.
2. Two gradient runs, ``pursuit.tuning.tune``, ``--steps`` Adam steps on every path at once:
   from MATLAB's start only, and from it plus ``DEFAULT_STARTS`` (four runs per path in one
   batch; the best iterate of all is kept).
3. For each, ``pursuit.tuning.grid_search`` over the same five numbers and boxes, with the
   largest grid (``grid_for_budget``) whose wall time matches the gradient run's: sized from the
   probe, then re-sized from its own measured time (up to three grids; the closest in wall time
   is kept; the sizes tried are printed).
4. Per path: tuned true objective <= grid true objective (target >= 90 % of paths), medians,
   collisions; and ``gradient_check`` of the multi-start run's tuned point in float64 (the f32
   tuned numbers; the partials on a box end are reported apart: there the difference quotient
   reaches past the end, e.g. beyond the top speed where the wheel limits clip).

The learning rate, the temperatures and ``DEFAULT_STARTS`` were chosen on the batches of query
seeds 0 and 1; ``--seed 2`` draws other queries (the held-out check).

Run: ``python experiments/tune_controller.py`` (about 3 minutes on 2 cores, planning included) or ``--small`` (the
built-in map, 4 paths, 20 steps: a smoke run). Prints markdown tables and writes them to the
page ``docs/results/tune_controller.md`` (``--results DIR``; a ``--small`` run writes none unless
``--results`` is given).
"""
from __future__ import annotations

import argparse
import functools
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402  experiments/_results.py: the results page
import jax  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

from fuzzy_acs_jax import maps, plan
from fuzzy_acs_jax.pursuit import DiffDrive, PursuitConfig, PursuitParams, pad_path
from fuzzy_acs_jax.pursuit import tuning as CT
from fuzzy_acs_jax.util import versions

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED_ROS = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps", "ros"))
RES = 0.05
ROBOT_PX = 4  # 0.2 m
INIT = PursuitParams(lookahead_m=0.5, v_m_s=0.3)  # MATLAB's example numbers, regulation off


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--small", action="store_true", help="smoke run: the built-in map, 4 paths, 20 steps")
    p.add_argument("--steps", type=int, default=None, help="Adam steps (default 100, 20 with --small)")
    p.add_argument("--lr", type=float, default=0.1, help="Adam learning rate in u")
    p.add_argument("--queries", type=int, default=2, help="random queries per map (each driven both ways)")
    p.add_argument("--seed", type=int, default=0)
    _results.add_args(p)
    p.add_argument("--out", dest="out_deprecated", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.out_deprecated is not None:  # the old flag: a file; its folder now holds tune_controller.md
        print("note: --out FILE is deprecated, use --results DIR (the page is DIR/tune_controller.md)", file=sys.stderr)
        args.results = args.results or os.path.dirname(os.path.abspath(args.out_deprecated))
    return args


# ----------------------------------------------------------------------------------------------
# Maps and paths
# ----------------------------------------------------------------------------------------------
def resample_any(occ: np.ndarray, src_res: float, dst_res: float) -> np.ndarray:
    """Blocked where any source pixel the destination cell overlaps is blocked."""
    h, w = occ.shape
    f = dst_res / src_res
    hh, ww = int(math.floor(h / f)), int(math.floor(w / f))
    out = np.zeros((hh, ww), bool)
    for r in range(hh):
        r0, r1 = int(math.floor(r * f)), int(math.ceil((r + 1) * f))
        rows = occ[r0:r1]
        for c in range(ww):
            out[r, c] = rows[:, int(math.floor(c * f)):int(math.ceil((c + 1) * f))].any()
    return out


def tiles(small: bool):
    """(name, occupancy bool[H, W] at RES, fixed queries px) of every map."""
    b = maps.builtin_map()
    builtin = resample_any(b.occupied, b.resolution_m, RES)
    s = b.resolution_m / RES
    thesis = ((round(maps.THESIS_START[0] * s), round(maps.THESIS_START[1] * s)),
              (round(maps.THESIS_GOAL[0] * s), round(maps.THESIS_GOAL[1] * s)))
    out = [("built-in (0.05 m)", builtin, [thesis])]
    if small:
        return out
    for seed in (1, 2):
        blocks = np.kron(maps.random_map(24, 24, 0.15, seed=seed).occupied, np.ones((5, 5), bool))
        out.append((f"blocks seed {seed}", blocks, []))
    out.append(("maze 0.7 m", maps.maze_map(100, 100, corridor=14, wall=2, seed=3).occupied, []))
    if os.path.isdir(SHARED_ROS):
        lse = maps.load_map(os.path.join(SHARED_ROS, "lse_arena.yaml"))
        out.append(("lse_arena", lse.occupied, []))
        tb = maps.load_map(os.path.join(SHARED_ROS, "turtlebot3_world.yaml")).occupied
        ys, xs = np.nonzero(~tb)
        out.append(("turtlebot3_world", tb[ys.min() - 2:ys.max() + 3, xs.min() - 2:xs.max() + 3], []))
    return out


def free_cells(occ):
    """(xs, ys) of the cells whose clearance (the map edge counting as blocked) leaves the robot
    radius + 2 px."""
    d = maps.distance_field(np.pad(occ, 1, constant_values=True))[1:-1, 1:-1]
    ys, xs = np.nonzero(d > ROBOT_PX + 2)
    return xs, ys


def add_path(paths, m, name, x0, a, b) -> bool:
    """Plans a -> b on map ``m`` (its tile at x0 on the canvas); when it succeeds, appends the path
    both ways to ``paths`` (canvas px). Returns whether it did."""
    r = plan(m, a, b, spacing=4, radius=40, robot_radius=ROBOT_PX, preset="safe", seed=0)
    if r.success:
        wp = np.asarray(r.waypoints, np.float64) + [x0, 0]
        paths.extend([(f"{name} {a}->{b}", wp), (f"{name} {b}->{a}", wp[::-1].copy())])
    return r.success


def plan_paths(small: bool, n_queries: int, seed: int):
    """Planned paths on a canvas of the maps: (canvas occ, [(label, waypoints px on the canvas)], s).

    Per map: its fixed queries, then random pairs of free cells >= 2.5 m apart until ``n_queries``
    of them plan (at most 10 tries); each path is also driven backwards."""
    rng = np.random.default_rng(seed)
    ts = tiles(small)
    height = max(t[1].shape[0] for t in ts)
    width = sum(t[1].shape[1] for t in ts) + len(ts) - 1
    canvas = np.ones((height, width), bool)
    paths, x0 = [], 0
    t0 = time.perf_counter()
    for name, occ, fixed in ts:
        h, w = occ.shape
        canvas[:h, x0:x0 + w] = occ
        m = maps.from_array(occ, resolution_m=RES, source=name)
        xs, ys = free_cells(occ)
        add = functools.partial(add_path, paths, m, name, x0)
        for a, b in fixed:
            add(a, b)
        want, got, tries = (1 if small else n_queries), 0, 0
        for _ in range(1000):
            if got == want or tries == 10:
                break
            i, j = rng.integers(len(xs), size=2)
            a, b = (int(xs[i]), int(ys[i])), (int(xs[j]), int(ys[j]))
            if math.hypot(a[0] - b[0], a[1] - b[1]) >= 2.5 / RES:
                tries += 1
                got += add(a, b)
        x0 += w + 1
    return canvas, paths, time.perf_counter() - t0


def batch(paths):
    """(paths_m f32[N, M, 2], n_valid i32[N], starts f32[N, 3], M, horizon): the horizon is
    ``tuning_horizon`` of the longest path at the start's 0.3 m/s."""
    m = max(8, 1 << (max(len(w) for _, w in paths) - 1).bit_length())
    longest = max(float(np.sum(np.hypot(*(w[1:] - w[:-1]).T))) * RES for _, w in paths)
    horizon = CT.tuning_horizon(longest, float(INIT.v_m_s), 0.1)
    wp, nv, st = [], [], []
    for _, w in paths:
        a, k = pad_path(w * RES, m)
        wp.append(a)
        nv.append(k)
        st.append([w[0, 0] * RES, w[0, 1] * RES, math.atan2(w[1, 1] - w[0, 1], w[1, 0] - w[0, 0])])
    return np.asarray(wp, np.float32), np.asarray(nv, np.int32), np.asarray(st, np.float32), m, horizon


# ----------------------------------------------------------------------------------------------
# Timing
# ----------------------------------------------------------------------------------------------
def timed(fn, repeats=1):
    """(result, first call s (compile + run), best later run s)."""
    t = time.perf_counter()
    out = jax.block_until_ready(fn())
    first = time.perf_counter() - t
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        out = jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t)
    return jax.device_get(out), first, best


def median(x):
    return float(np.median(np.asarray(x, np.float64)))


def compare(label, common, steps, lr, extra, per_point, repeats):
    """One gradient run and the grid of its wall time: a dict of everything the table prints.

    The grid is sized by ``grid_for_budget`` from the seconds per point, then re-sized (up to
    three grids) from its own measured seconds per point while it runs under 90 % of the
    gradient's wall time; the grid whose wall time is closest to the gradient's is kept."""
    grad, first, t = timed(lambda: CT.tune(*common, INIT, steps=steps, learning_rate=lr, extra_starts=extra),
                           repeats)
    tried = []
    spec = CT.grid_for_budget(t, per_point)
    for _ in range(3):
        grid, g_first, g_t = timed(functools.partial(CT.grid_search, *common, spec, base=INIT), repeats)
        size = math.prod(len(x) for x in spec.values())
        tried.append((abs(g_t - t), dict(spec=spec, grid=grid, grid_s=g_t, grid_compile=g_first - g_t, size=size)))
        if g_t >= 0.9 * t:
            break
        spec = CT.grid_for_budget(t, g_t / size)
        if math.prod(len(x) for x in spec.values()) <= size:
            break
    best = min(tried, key=lambda x: x[0])[1]
    return dict(label=label, grad=grad, grad_s=t, grad_compile=first - t, runs=1 + len(extra),
                grids_tried=[x[1]["size"] for x in tried], **best)


def measure_layouts(common, args, robot, repeats):
    """The batching layouts (a few Adam steps of the multi-start run each, interleaved rounds: the
    machine is shared) and the grid's cost per point (a probe grid): (s per evaluation by layout,
    rounds, grid s per point)."""
    probe = 3 if args.small else 10
    layout_fns = {layout: functools.partial(CT.tune, *common, INIT, steps=probe, learning_rate=args.lr,
                                            layout=layout, extra_starts=CT.DEFAULT_STARTS)
                  for layout in CT.LAYOUTS}
    for f in layout_fns.values():
        jax.block_until_ready(f())
    layout_s = {layout: math.inf for layout in CT.LAYOUTS}
    rounds = 1 if args.small else 5
    for _ in range(rounds):
        for layout, f in layout_fns.items():
            t = time.perf_counter()
            jax.block_until_ready(f())
            layout_s[layout] = min(layout_s[layout], (time.perf_counter() - t) / (probe + 2))
    probe_grid = CT.grid_for_budget(1.0, 1.0 / 32, robot=robot)  # 2 values each: 32 points
    _, _, probe_s = timed(lambda: CT.grid_search(*common, probe_grid, base=INIT), repeats)
    return layout_s, rounds, probe_s / 32


def check_gradient(grad, common):
    """``gradient_check`` in float64 at the tuned point of the paths whose kept iterate is an Adam
    iterate: (check or None, those paths, seconds)."""
    wp, nv, st, dist, _, robot, config = common
    idx = np.nonzero(np.asarray(grad.best_step) >= 0)[0]
    t = time.perf_counter()
    chk = None
    if idx.size:
        with jax.enable_x64(True):
            p64 = jax.tree.map(lambda x: np.asarray(x, np.float64)[idx], grad.params)
            chk = CT.gradient_check(p64, wp[idx].astype(np.float64), nv[idx], st[idx].astype(np.float64),
                                    dist.astype(np.float64), RES, robot, config, h=1e-6)
    return chk, idx, time.perf_counter() - t


def print_comparison(runs, steps, n, init):
    """The main table: the start, each gradient run and the grid of its wall time."""
    _, init_obj, init_met = init
    print("| | start (MATLAB) | " + " | ".join(f"gradient: {r['label']} | grid of equal wall time" for r in runs) + " |")
    print("|---|---:|" + "---:|---:|" * len(runs))

    def row(name, start, fn):
        print(f"| {name} | {start} | " + " | ".join(f"{fn(r['grad'], r)} | {fn(r['grid'], r)}" for r in runs) + " |")

    go = lambda r: np.asarray(r["grad"].objective)  # noqa: E731
    gr = lambda r: np.asarray(r["grid"].objective)  # noqa: E731
    print("| what | - | " + " | ".join(
        f"{r['runs']} run{'s' if r['runs'] > 1 else ''} x {steps} steps per path | "
        + " x ".join(str(len(r['spec'][k])) for k in CT.TUNED) + f" = {math.prod(len(x) for x in r['spec'].values())} points"
        for r in runs) + " |")
    print("| wall time [s] | - | " + " | ".join(f"{r['grad_s']:.2f} | {r['grid_s']:.2f}" for r in runs) + " |")
    print("| grids tried (points; the closest in wall time kept) | - | " + " | ".join(
        f" | {', '.join(str(g) for g in r['grids_tried'])}" for r in runs) + " |")
    print("| compile [s] | - | " + " | ".join(f"{r['grad_compile']:.1f} | {r['grid_compile']:.1f}" for r in runs) + " |")
    print("| **paths where gradient <= grid** (target >= 90 %) | - | " + " | ".join(
        f"**{np.mean(go(r) <= gr(r)):.0%}** ({int(np.sum(go(r) <= gr(r)))} of {n}) | " for r in runs) + " |")
    row("median true objective [s]", f"{median(init_obj):.2f}", lambda x, r: f"{median(x.objective):.2f}")
    row("mean true objective [s]", f"{np.mean(init_obj):.2f}", lambda x, r: f"{np.mean(x.objective):.2f}")
    row("paths improved over the start", "-", lambda x, r: f"{int(np.sum(np.asarray(x.objective) < init_obj))}")
    row("reached the goal", f"{int(np.sum(init_met.reached))}", lambda x, r: f"{int(np.sum(x.metrics.reached))}")
    row("median time to goal [s]", f"{median(init_met.time_to_goal_s):.1f}",
        lambda x, r: f"{median(x.metrics.time_to_goal_s):.1f}")
    row("median min clearance [cm]", f"{100 * median(init_met.min_clearance_m):.1f}",
        lambda x, r: f"{100 * median(x.metrics.min_clearance_m):.1f}")
    row("collisions (min clearance < 0)", f"{int(np.sum(init_met.collided))}",
        lambda x, r: f"{int(np.sum(x.metrics.collided))}")
    row("median max cross-track [cm]", f"{100 * median(init_met.cross_track_max_m):.1f}",
        lambda x, r: f"{100 * median(x.metrics.cross_track_max_m):.1f}")
    print()


def print_checks(runs, check, layouts, n, horizon):
    """The grids' values, the gradient check and the layouts' timings."""
    chk, idx, fd_s = check
    layout_s, rounds, per_point = layouts
    for r in runs:
        print(f"Grid for \"{r['label']}\": " + "; ".join(f"{k} {np.round(r['spec'][k], 3).tolist()}" for k in CT.TUNED)
              + ".")
    print()
    if chk is not None:
        rel, end = chk["rel_err"], chk["at_end"]
        inner = rel[~end]
        print(f"Gradient check at the tuned point of the multi-start run (float64 rollouts of the f32 tuned numbers, "
              f"central differences in u, h = 1e-6; the {idx.size} paths whose kept iterate is an Adam iterate; "
              f"{fd_s:.0f} s): {inner.size} partials inside the boxes: max relative error {np.max(inner):.1e}, median "
              f"{np.median(inner):.1e}, {int(np.sum(inner > 1e-3))} above 1e-3; {int(end.sum())} partials on a box end "
              f"(the difference reaches past it): max relative error {np.max(rel[end]) if end.any() else math.nan:.1e}. "
              "Per parameter (inside the boxes) max: " + ", ".join(
                  f"{k} {np.max(rel[~end[:, j], j]) if (~end[:, j]).any() else math.nan:.1e}"
                  for j, k in enumerate(CT.TUNED)) + ".")
        print()
    print(f"Batching layout (value and gradient of the surrogate, {1 + len(CT.DEFAULT_STARTS)} runs x {n} paths x "
          f"{horizon} steps, s per evaluation, best of {rounds} interleaved rounds): "
          + ", ".join(f"`{k}` {t:.3f}" for k, t in layout_s.items()) + "; `tune`'s default is `batch`. Grid: "
          f"{1e3 * per_point:.1f} ms per grid point over all {n} paths (a 32-point probe).")
    print()


def print_per_path(r, paths, init_obj):
    """Per path of the multi-start run: the objectives and the tuned numbers."""
    grad, grid = r["grad"], r["grid"]
    go, gr = np.asarray(grad.objective), np.asarray(grid.objective)
    wins = go <= gr
    print(f"Per path, \"{r['label']}\" (true objective [s]; numbers: lookahead m / speed m/s / lookahead gain s / "
          "curvature radius m / approach distance m; run: 0 = MATLAB's start, s = DEFAULT_STARTS[s - 1]):")
    print()
    print("| path | start | gradient | grid | gradient's numbers (run) | grid's numbers |")
    print("|---|---:|---:|---:|---|---|")
    for i, (label, _) in enumerate(paths):
        gp = " / ".join(f"{float(np.asarray(getattr(grad.params, k))[i]):.2f}" for k in CT.TUNED)
        rp = " / ".join(f"{float(np.asarray(getattr(grid.params, k))[i]):.2f}" for k in CT.TUNED)
        print(f"| {label} | {init_obj[i]:.2f} | {go[i]:.2f}{'' if wins[i] else ' (worse)'} | {gr[i]:.2f} | "
              f"{gp} ({int(grad.start_index[i])}) | {rp} |")
    print()


def headline(text):
    """(header, rows): four rows of the main table (wall time, paths won, median objective, collisions)."""
    lines = text.splitlines()
    cells = lambda line: [c.strip() for c in line.strip().strip("|").split("|")]  # noqa: E731
    head = cells(next(ln for ln in lines if ln.startswith("| | start (MATLAB)")))
    head[0] = "what"
    keys = ("| wall time", "| **paths where", "| median true objective", "| collisions")
    return head, [cells(next(ln for ln in lines if ln.startswith(k))) for k in keys]


def main(argv=None):
    args = _parse(argv)
    steps = args.steps or (20 if args.small else 100)
    repeats = 1 if args.small else 3
    robot = DiffDrive()
    canvas, paths, plan_s = plan_paths(args.small, args.queries, args.seed)
    wp, nv, st, m, horizon = batch(paths)
    n = len(paths)
    config = PursuitConfig(horizon=horizon, dt=0.1, regulated=True, max_waypoints=m)
    dist = maps.distance_field_px(canvas).astype(np.float32)
    common = (wp, nv, st, dist, np.float32(RES), robot, config)
    layouts = measure_layouts(common, args, robot, repeats)
    # gradient runs, each against the grid of its own wall time
    runs = [compare("MATLAB's start only", common, steps, args.lr, (), layouts[2], repeats),
            compare(f"MATLAB's start + {len(CT.DEFAULT_STARTS)} DEFAULT_STARTS", common, steps, args.lr,
                    CT.DEFAULT_STARTS, layouts[2], repeats)]
    check = check_gradient(runs[-1]["grad"], common)  # the multi-start run's tuned point, float64
    v = versions()
    init = jax.device_get(CT.evaluate(INIT, *common))
    with _results.recorded() as rec:
        print(f"# Controller tuning: gradient (optax.adam) vs grid search of equal wall time"
              f"{' (--small)' if args.small else ''}")
        print()
        print(f"device: {v['device']}, {os.cpu_count()} CPU cores (shared); jax {v['jax']}, jaxlib {v['jaxlib']}, "
              f"optax {optax.__version__}, numpy {v['numpy']}; python {v['python']}")
        print()
        print(f"{n} paths ({n // 2} planned with `plan(preset='safe')`, each driven both ways) on a {canvas.shape[1]} x "
              f"{canvas.shape[0]} px canvas at {RES} m/px of {len(tiles(args.small))} maps; 40 cm `DiffDrive()`; "
              f"regulated pure pursuit, dt 0.1 s, horizon {horizon} steps, max_waypoints {m}. Start: MATLAB's lookahead "
              f"0.5 m, 0.3 m/s, regulation off. Adam: {steps} steps, learning rate {args.lr:g} in u, cosine decay, "
              f"`{CT.Temperatures()}`; objective `{CT.ObjectiveWeights()}`. Wall times: best of {repeats} after a "
              f"warm-up (compile = first call - that). Planning took {plan_s:.0f} s.")
        print()
        print_comparison(runs, steps, n, init)
        print_checks(runs, check, layouts, n, horizon)
        print_per_path(runs[-1], paths, init[1])
        print(f"Made by `python experiments/tune_controller.py{' --small' if args.small else ''}"
              f"{'' if args.steps is None else f' --steps {args.steps}'}{'' if args.lr == 0.1 else f' --lr {args.lr:g}'}"
              f"{'' if args.seed == 0 else f' --seed {args.seed}'}"
              f"{'' if args.queries == 2 else f' --queries {args.queries}'}`.")
    text = rec.getvalue()
    _results.write_results("tune_controller", [(None, text.split("\n", 2)[2])], headline(text),
                           title="Controller tuning: gradient (optax.adam) against a grid search of equal wall time",
                           folder=_results.results_folder(args, args.small), script=__file__, argv=argv)


if __name__ == "__main__":
    main()
