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
(``PursuitConfig(regulated=True)``), dt 0.1 s, the horizon ``controller_tuning.tuning_horizon``
of the longest path at 0.3 m/s; the start for every path is MATLAB's 0.5 m lookahead and
0.3 m/s with the regulation off.

What runs (times: best wall time of ``repeats`` calls after a warm-up call,
``block_until_ready``; compile = first call - that):

1. A few Adam steps with each batching layout (``controller_tuning.LAYOUTS``), and a 32-point
   probe grid for the grid's seconds per point.
2. Two gradient runs, ``controller_tuning.tune``, ``--steps`` Adam steps on every path at once:
   from MATLAB's start only, and from it plus ``DEFAULT_STARTS`` (four runs per path in one
   batch; the best iterate of all is kept).
3. For each, ``controller_tuning.grid_search`` over the same five numbers and boxes, with the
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
built-in map, 4 paths, 20 steps: a smoke run). Prints a markdown table and writes it to
``experiments/results/tune_controller.md`` (``--out``; not with ``--small``).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import jax  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

from fuzzy_acs_jax import controller_tuning as CT  # noqa: E402
from fuzzy_acs_jax import maps, plan  # noqa: E402
from fuzzy_acs_jax.controller import PursuitConfig, PursuitParams  # noqa: E402
from fuzzy_acs_jax.following import pad_path  # noqa: E402
from fuzzy_acs_jax.io import versions, write_atomic  # noqa: E402
from fuzzy_acs_jax.kinematics import DiffDrive  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED_ROS = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps", "ros"))
RES = 0.05
ROBOT_PX = 4  # 0.2 m
INIT = PursuitParams(lookahead_m=0.5, v_m_s=0.3)  # MATLAB's example numbers, regulation off


def _parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--small", action="store_true", help="smoke run: the built-in map, 4 paths, 20 steps")
    p.add_argument("--steps", type=int, default=None, help="Adam steps (default 100, 20 with --small)")
    p.add_argument("--lr", type=float, default=0.1, help="Adam learning rate in u")
    p.add_argument("--queries", type=int, default=2, help="random queries per map (each driven both ways)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=os.path.join(HERE, "results", "tune_controller.md"))
    return p.parse_args()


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

        def add(a, b):
            r = plan(m, a, b, spacing=4, radius=40, robot_radius=ROBOT_PX, preset="safe", seed=0)
            if r.success:
                wp = np.asarray(r.waypoints, np.float64) + [x0, 0]
                paths.extend([(f"{name} {a}->{b}", wp), (f"{name} {b}->{a}", wp[::-1].copy())])
            return r.success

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


def write_text(path, text):
    """``text`` to ``path`` atomically (``io.write_atomic``: a temporary file, then a rename)."""
    def write(tmp):
        with open(tmp, "w") as f:
            f.write(text)

    write_atomic(path, write, suffix=".md")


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
        grid, g_first, g_t = timed(lambda: CT.grid_search(*common, spec, base=INIT), repeats)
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


def main():
    args = _parse()
    steps = args.steps or (20 if args.small else 100)
    repeats = 1 if args.small else 3
    robot = DiffDrive()
    canvas, paths, plan_s = plan_paths(args.small, args.queries, args.seed)
    wp, nv, st, m, horizon = batch(paths)
    n = len(paths)
    config = PursuitConfig(horizon=horizon, dt=0.1, regulated=True, max_waypoints=m)
    dist = maps.distance_field_px(canvas).astype(np.float32)
    common = (wp, nv, st, dist, np.float32(RES), robot, config)
    lines = []

    def out(text=""):
        print(text)
        lines.append(text)

    # the batching layouts (a few Adam steps of the multi-start run each, interleaved rounds: the
    # machine is shared), the grid's cost per point (a probe grid)
    probe = 3 if args.small else 10
    layout_fns = {layout: (lambda layout=layout: CT.tune(*common, INIT, steps=probe, learning_rate=args.lr,
                                                          layout=layout, extra_starts=CT.DEFAULT_STARTS))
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
    per_point = probe_s / 32

    # gradient runs, each against the grid of its own wall time
    runs = [compare("MATLAB's start only", common, steps, args.lr, (), per_point, repeats),
            compare(f"MATLAB's start + {len(CT.DEFAULT_STARTS)} DEFAULT_STARTS", common, steps, args.lr,
                    CT.DEFAULT_STARTS, per_point, repeats)]

    # the gradient at the tuned point (the multi-start run), float64
    main_run = runs[-1]
    grad = main_run["grad"]
    idx = np.nonzero(np.asarray(grad.best_step) >= 0)[0]
    t = time.perf_counter()
    chk = None
    if idx.size:
        with jax.enable_x64(True):
            p64 = jax.tree.map(lambda x: np.asarray(x, np.float64)[idx], grad.params)
            chk = CT.gradient_check(p64, wp[idx].astype(np.float64), nv[idx], st[idx].astype(np.float64),
                                    dist.astype(np.float64), RES, robot, config, h=1e-6)
    fd_s = time.perf_counter() - t

    # the table
    v = versions()
    _, init_obj, init_met = jax.device_get(CT.evaluate(INIT, *common))
    out(f"# Controller tuning: gradient (optax.adam) vs grid search of equal wall time{' (--small)' if args.small else ''}")
    out()
    out(f"device: {v['device']}, {os.cpu_count()} CPU cores (shared); jax {v['jax']}, jaxlib {v['jaxlib']}, optax "
        f"{optax.__version__}, numpy {v['numpy']}; python {v['python']}")
    out()
    out(f"{n} paths ({n // 2} planned with `plan(preset='safe')`, each driven both ways) on a {canvas.shape[1]} x "
        f"{canvas.shape[0]} px canvas at {RES} m/px of {len(tiles(args.small))} maps; 40 cm `DiffDrive()`; regulated "
        f"pure pursuit, dt 0.1 s, horizon {horizon} steps, max_waypoints {m}. Start: MATLAB's lookahead 0.5 m, "
        f"0.3 m/s, regulation off. Adam: {steps} steps, learning rate {args.lr:g} in u, cosine decay, "
        f"`{CT.Temperatures()}`; objective `{CT.ObjectiveWeights()}`. Wall times: best of {repeats} after a "
        f"warm-up (compile = first call - that). Planning took {plan_s:.0f} s.")
    out()
    out("| | start (MATLAB) | " + " | ".join(f"gradient: {r['label']} | grid of equal wall time" for r in runs) + " |")
    out("|---|---:|" + "---:|---:|" * len(runs))

    def row(name, start, fn):
        out(f"| {name} | {start} | " + " | ".join(f"{fn(r['grad'], r)} | {fn(r['grid'], r)}" for r in runs) + " |")

    go = lambda r: np.asarray(r["grad"].objective)  # noqa: E731
    gr = lambda r: np.asarray(r["grid"].objective)  # noqa: E731
    out("| what | - | " + " | ".join(
        f"{r['runs']} run{'s' if r['runs'] > 1 else ''} x {steps} steps per path | "
        + " x ".join(str(len(r['spec'][k])) for k in CT.TUNED) + f" = {math.prod(len(x) for x in r['spec'].values())} points"
        for r in runs) + " |")
    out("| wall time [s] | - | " + " | ".join(f"{r['grad_s']:.2f} | {r['grid_s']:.2f}" for r in runs) + " |")
    out("| grids tried (points; the closest in wall time kept) | - | " + " | ".join(
        f" | {', '.join(str(g) for g in r['grids_tried'])}" for r in runs) + " |")
    out("| compile [s] | - | " + " | ".join(f"{r['grad_compile']:.1f} | {r['grid_compile']:.1f}" for r in runs) + " |")
    out("| **paths where gradient <= grid** (target >= 90 %) | - | " + " | ".join(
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
    out()
    for r in runs:
        out(f"Grid for \"{r['label']}\": " + "; ".join(f"{k} {np.round(r['spec'][k], 3).tolist()}" for k in CT.TUNED)
            + ".")
    out()
    if chk is not None:
        rel, end = chk["rel_err"], chk["at_end"]
        inner = rel[~end]
        out(f"Gradient check at the tuned point of the multi-start run (float64 rollouts of the f32 tuned numbers, "
            f"central differences in u, h = 1e-6; the {idx.size} paths whose kept iterate is an Adam iterate; "
            f"{fd_s:.0f} s): {inner.size} partials inside the boxes: max relative error {np.max(inner):.1e}, median "
            f"{np.median(inner):.1e}, {int(np.sum(inner > 1e-3))} above 1e-3; {int(end.sum())} partials on a box end "
            f"(the difference reaches past it): max relative error {np.max(rel[end]) if end.any() else math.nan:.1e}. "
            "Per parameter (inside the boxes) max: " + ", ".join(
                f"{k} {np.max(rel[~end[:, j], j]) if (~end[:, j]).any() else math.nan:.1e}"
                for j, k in enumerate(CT.TUNED)) + ".")
        out()
    out(f"Batching layout (value and gradient of the surrogate, {1 + len(CT.DEFAULT_STARTS)} runs x {n} paths x "
        f"{horizon} steps, s per evaluation, best of {rounds} interleaved rounds): "
        + ", ".join(f"`{k}` {t:.3f}" for k, t in layout_s.items()) + "; `tune`'s default is `batch`. Grid: "
        f"{1e3 * per_point:.1f} ms per grid point over all {n} paths (a 32-point probe).")
    out()
    r = runs[-1]
    grad, grid = r["grad"], r["grid"]
    wins = go(r) <= gr(r)
    out(f"Per path, \"{r['label']}\" (true objective [s]; numbers: lookahead m / speed m/s / lookahead gain s / "
        "curvature radius m / approach distance m; run: 0 = MATLAB's start, s = DEFAULT_STARTS[s - 1]):")
    out()
    out("| path | start | gradient | grid | gradient's numbers (run) | grid's numbers |")
    out("|---|---:|---:|---:|---|---|")
    for i, (label, _) in enumerate(paths):
        gp = " / ".join(f"{float(np.asarray(getattr(grad.params, k))[i]):.2f}" for k in CT.TUNED)
        rp = " / ".join(f"{float(np.asarray(getattr(grid.params, k))[i]):.2f}" for k in CT.TUNED)
        out(f"| {label} | {init_obj[i]:.2f} | {go(r)[i]:.2f}{'' if wins[i] else ' (worse)'} | {gr(r)[i]:.2f} | "
            f"{gp} ({int(grad.start_index[i])}) | {rp} |")
    out()
    out(f"Made by `python experiments/tune_controller.py{' --small' if args.small else ''}"
        f"{'' if args.steps is None else f' --steps {args.steps}'}{'' if args.lr == 0.1 else f' --lr {args.lr:g}'}"
        f"{'' if args.seed == 0 else f' --seed {args.seed}'}{'' if args.queries == 2 else f' --queries {args.queries}'}`.")
    if not args.small:
        write_text(args.out, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
