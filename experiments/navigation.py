"""Plan -> follow, judged end to end (issue 9 item 5): does the robot reach the goal?

Usage:
    python experiments/navigation.py [--seeds 3] [--queries 5] [--small] [--maps N] [--no-tuned]
        [--query-seed 0] [--results docs/results | --no-results]

For each map (the built-in map at 2 cm/px; the shared ROS maps ``lse_arena`` and
``turtlebot3_world`` at their 5 cm/px, unknown = blocked; the shared MovingAI maps ``arena`` and
``Berlin_0_256`` taken at 5 cm per cell), ``--queries`` far queries between free pixels the 40 cm
robot fits on (``navigation_queries(seed=--query-seed)``; the built-in map's first query is the
thesis's), and every pipeline:

* ``thesis``, ``default``, ``safe``: the preset's colony, then pure pursuit afterwards;
* ``closed-loop``: the safe preset's walk with the robot driven inside the colony
  (:mod:`fuzzy_acs_jax.pipeline.closed_loop`, MATLAB's 0.5 m lookahead inside);

each path followed by the 40 cm thesis robot (``DiffDrive()``) at MATLAB's controllerPurePursuit
lookahead of 0.5 m (0.3 m/s, ``closed_loop.MATLAB_PURSUIT``), with ``navigate``'s fixed regulated
controller (``pursuit.NAVIGATE_PURSUIT``, chosen by ``experiments/navigate_controller.py`` on query
seed 1) and at the controller tuned for that path by gradient
(:func:`fuzzy_acs_jax.pursuit.tuning.tune`, unless ``--no-tuned``).

Every colony plans for the robot that drives, as ``navigate`` does: robot radius 20 cm in the map's
resolution plus half a pixel (``pipeline.planning_radius_px``). The
colonies of one map and pipeline share one program: the query graphs are padded to one bucket
(``graph.pad_graph``) and the waypoint cap is the largest of the map's queries' preset caps
(the presets' own rule per query would compile once per query); seeds run as one batched call.
Paths are followed in one ``rollout_batch`` per map and controller (one horizon for all: three
times the longest path's driving time; a robot freezes at its goal, so the horizon only caps).

Reported per pipeline and controller: runs, the share that reach the goal without a collision,
the median time to goal (over the runs that did), median minimum footprint clearance, median
planned path length and its ratio to the length optimum on the same move graph; per map the
same share; the closed-loop colony's warm wall time on the built-in map at thesis size (10 ants
x 100 iterations) and its robot steps per second. Figure: one query's trajectories per pipeline.
Output: the page ``navigation.md`` (experiments/_results.py) with ``navigation_trajectories.png``
and the per-run rows ``navigation_runs.csv`` beside it, under ``--results`` (default
``docs/results``; a ``--small`` run writes none unless ``--results`` is given), written
atomically. Run: about 6 minutes on 2 cores.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402  experiments/_results.py: the results page
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from fuzzy_acs_jax import DiffDrive, build_problem, maps
from fuzzy_acs_jax import pipeline as CL
from fuzzy_acs_jax.colony import get_preset, make_solver
from fuzzy_acs_jax.exact import optimal_path
from fuzzy_acs_jax.graph import bucket_shape, graph_shape, pad_graph
from fuzzy_acs_jax.pipeline import planning_radius_px
from fuzzy_acs_jax.pursuit import NAVIGATE_PURSUIT, PursuitConfig, horizon_for, pad_path, rollout_batch
from fuzzy_acs_jax.util import versions
from fuzzy_acs_jax.util.records import write_atomic

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps"))
PIPELINES = ("thesis", "default", "safe", "closed-loop")
ROBOT = DiffDrive()


@dataclasses.dataclass(frozen=True)
class Case:
    name: str
    path: str | None  # None: the built-in map
    resolution_m: float | None  # for maps that carry none
    spacing: int
    radius: float


CASES = (
    Case("built-in", None, None, 10, 150.0),
    Case("lse_arena (ROS)", os.path.join(SHARED, "ros", "lse_arena.yaml"), None, 2, 30.0),
    Case("turtlebot3_world (ROS)", os.path.join(SHARED, "ros", "turtlebot3_world.yaml"), None, 3, 36.0),
    Case("arena (MovingAI)", os.path.join(SHARED, "movingai", "arena.map"), 0.05, 1, 12.0),
    Case("Berlin_0_256 (MovingAI)", os.path.join(SHARED, "movingai", "Berlin_0_256.map"), 0.05, 4, 48.0),
)


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--queries", type=int, default=5, help="queries per map")
    p.add_argument("--query-seed", type=int, default=0, help="seed of the query draw (tuning used 1)")
    p.add_argument("--small", action="store_true", help="smoke run: 2 maps, 2 queries, 1 seed, 20 iterations")
    p.add_argument("--maps", type=int, default=None, help="only the first N maps (default all; 2 with --small)")
    p.add_argument("--no-tuned", action="store_true", help="skip the gradient-tuned controller")
    _results.add_args(p)
    p.add_argument("--out", dest="out_deprecated", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.out_deprecated is not None:
        print("note: --out is deprecated, use --results (the folder of navigation.md and its files)", file=sys.stderr)
        args.results = args.results or args.out_deprecated
    return args


def load(case: Case) -> maps.OccupancyMap:
    """The map; its outer pixels blocked where they are not (Berlin's streets run off the map):
    the follower counts the map edge as an obstacle, the planner's inflation does not."""
    m = maps.builtin_map() if case.path is None else maps.load_map(case.path, resolution_m=case.resolution_m)
    occ = m.occupied.copy()
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    return m if np.array_equal(occ, m.occupied) else dataclasses.replace(m, occupied=occ)


def navigation_queries(m: maps.OccupancyMap, n: int, seed: int, spacing: int, radius: float,
                       pool: int = 48) -> list:
    """n far queries whose endpoints the robot fits on and which its move graph joins:
    ``pool`` random pairs of free pixels of the inflated map (``numpy.random.default_rng(seed)``),
    kept when the exact optimum exists, the n farthest apart. [((sx, sy), (gx, gy)), ...]"""
    r_px = planning_radius_px(ROBOT, m.resolution_m)
    free = np.argwhere(~maps.inflate(m.occupied, r_px + 1.0))
    rng = np.random.default_rng(seed)
    pairs = rng.integers(0, len(free), size=(pool, 2))
    d = np.hypot(*(free[pairs[:, 0]] - free[pairs[:, 1]]).T)
    out = []
    for i in np.argsort(-d, kind="stable"):
        s, g = tuple(int(v) for v in free[pairs[i, 0]][::-1]), tuple(int(v) for v in free[pairs[i, 1]][::-1])
        prob = build_problem(m, s, g, spacing=spacing, radius=radius, robot_radius=r_px)
        if math.isfinite(optimal_path(prob).length):
            out.append((s, g))
        if len(out) == n:
            break
    return out


def pipeline_call(pipe, config, cap, probs, keys, dist, res):
    """One pipeline's batched colony call over the seeds ``keys``: (graph, params) -> result."""
    if pipe == "closed-loop":
        horizon = max(CL.default_horizon(p, CL.MATLAB_PURSUIT, 0.1) for p in probs)
        solver = CL.make_closed_loop_solver(config, CL.loop_config(cap, horizon), batched=True)
        return lambda g, params: solver(g, params, keys, CL.LoopParams(), dist, res)[0]
    solver = make_solver(config, batched=True)
    return lambda g, params: solver(g, params, keys)


def plan_case(case, m, queries, seeds, n_iters, pipelines=PIPELINES):
    """Every pipeline's colonies on one map -> a list of run dicts (path in px or None)."""
    r_px = planning_radius_px(ROBOT, m.resolution_m)  # as navigate plans
    probs = [build_problem(m, s, g, spacing=case.spacing, radius=case.radius, robot_radius=r_px) for s, g in queries]
    opt = [optimal_path(p).length for p in probs]
    shape = bucket_shape([graph_shape(p.graph) for p in probs])
    graphs = [pad_graph(p.graph, shape) for p in probs]
    keys = jax.vmap(jax.random.key)(jnp.asarray(seeds))
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    res = jnp.float32(m.resolution_m)
    runs, timing = [], {}
    for pipe in pipelines:
        base = "safe" if pipe == "closed-loop" else pipe
        pres = [get_preset(base, p) for p in probs]
        cap = max(pr.config.max_steps for pr in pres)
        config = pres[0].config.replace(max_steps=cap, **({} if n_iters is None else {"n_iters": n_iters}))
        call = pipeline_call(pipe, config, cap, probs, keys, dist, res)
        t = time.perf_counter()
        for qi, (g, pr) in enumerate(zip(graphs, pres)):
            out = jax.device_get(call(g, pr.params))
            for si, seed in enumerate(seeds):
                ok = bool(out.success[si])
                path = np.asarray(out.best_xy[si][: int(out.n_moves[si]) + 1], float) if ok else None
                length = float(np.sum(np.hypot(*np.diff(path, axis=0).T))) if ok else math.inf
                runs.append(dict(map=case.name, query=qi, seed=int(seed), pipeline=pipe, planned=ok, path=path,
                                 length_px=length, optimum_px=opt[qi], resolution_m=m.resolution_m))
        timing[pipe] = time.perf_counter() - t
    return runs, timing


def _padded(m, planned):
    """The planned paths as one padded batch in metres: (f32[N, M, 2], i32[N], f32[N, 3] starts)."""
    mw = max(32, 1 << (max(len(r["path"]) for r in planned) - 1).bit_length())
    wp, n = zip(*(pad_path(r["path"] * m.resolution_m, mw) for r in planned))
    wp, n = np.stack(wp), np.stack(n)
    theta = np.arctan2(wp[:, 1, 1] - wp[:, 0, 1], wp[:, 1, 0] - wp[:, 0, 0])
    return wp, n, np.column_stack([wp[:, 0], theta]).astype(np.float32)


def follow_runs(m, runs, params, regulated: bool):
    """reached / collided / time / clearance / trajectory of every planned run (one batched rollout).

    ``params``: a PursuitParams, leaves f32[] (shared) or f32[N] (one per planned run: tuned)."""
    planned = [r for r in runs if r["planned"]]
    if not planned:
        return []
    res = m.resolution_m
    wp, n, start = _padded(m, planned)
    slowest = dataclasses.replace(params, v_m_s=float(np.min(params.v_m_s)))
    horizon = max(horizon_for(r["path"], res, slowest, 0.1, regulated) for r in planned)
    cfg = PursuitConfig(horizon=horizon, dt=0.1, regulated=regulated, max_waypoints=wp.shape[1])
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    traj, met = jax.device_get(rollout_batch(wp, n, start, params, ROBOT, cfg, dist, jnp.float32(res)))
    out = []
    for i in range(len(planned)):
        steps = int(met.steps[i])
        out.append(dict(reached=bool(met.reached[i]), collided=bool(met.collided[i]),
                        time_s=float(met.time_to_goal_s[i]) if met.reached[i] else math.nan,
                        clearance_m=float(met.min_clearance_m[i]),
                        trajectory=np.asarray(traj.poses[i, :steps, :2]) / res))
    return out


#: Adam steps per path of the tuned controller (pursuit.tuning.tune, its DEFAULT_STARTS too).
TUNE_STEPS = 60


def tuned_params(m, runs):
    """One gradient-tuned controller per planned run, all paths of the map in one
    ``pursuit.tuning.tune`` call from MATLAB's 0.5 m / 0.3 m/s (and the module's other
    starts). Returns PursuitParams with leaves f32[N] and the tuning wall time [s]."""
    from fuzzy_acs_jax.pursuit import tuning as CT

    planned = [r for r in runs if r["planned"]]
    wp, n, start = _padded(m, planned)
    longest = max(float(np.sum(np.hypot(*np.diff(r["path"], axis=0).T))) for r in planned) * m.resolution_m
    cfg = PursuitConfig(horizon=CT.tuning_horizon(longest, float(CL.MATLAB_PURSUIT.v_m_s), 0.1), dt=0.1,
                        regulated=True, max_waypoints=wp.shape[1])
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    t = time.perf_counter()
    out = CT.tune(wp, n, start, dist, m.resolution_m, ROBOT, cfg, init=CL.MATLAB_PURSUIT, steps=TUNE_STEPS,
                  extra_starts=CT.DEFAULT_STARTS)
    params = jax.device_get(jax.block_until_ready(out.params))
    return params, time.perf_counter() - t


def summarise(rows, key):
    import pandas as pd

    df = pd.DataFrame(rows)
    out = []
    for k, g in df.groupby(key, sort=False):
        good = g["planned"] & g["reached"].fillna(False).astype(bool) & ~g["collided"].fillna(False).astype(bool)
        ratio = (g["length_px"] / g["optimum_px"])[g["planned"]]
        out.append(dict(zip(key, k if isinstance(k, tuple) else (k,)), runs=len(g),
                        planned=100.0 * g["planned"].mean(), clean=100.0 * good.mean(),
                        time=float(np.nanmedian(g["time_s"][good])) if good.any() else math.nan,
                        clear=float(np.nanmedian(g["clearance_m"][g["planned"]]) * 100) if g["planned"].any() else math.nan,
                        length=float(np.median((g["length_px"] * g["resolution_m"])[g["planned"]])) if g["planned"].any() else math.nan,
                        price=float((np.median(ratio) - 1) * 100) if len(ratio) else math.nan))
    return out


def table(rows, cols, head):
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join(c(r) if callable(c) else str(r[c]) for c in cols) + " |")
    return "\n".join(lines)


def _fmt(v, spec):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def bench_closed_loop(repeats=3):
    """One closed-loop colony on the built-in map at thesis size (the safe preset's 10 ants x 100
    iterations): the first call's compile time, the best warm run of ``repeats`` seeds."""
    prob = build_problem(maps.builtin_map(), maps.THESIS_START, maps.THESIS_GOAL, spacing=10, radius=150,
                         robot_radius=10)
    pre = get_preset("safe", prob)
    runs = [CL.plan_closed_loop(prob, pre.params, pre.config, seed=seed) for seed in range(repeats + 1)]
    best = min(runs[1:], key=lambda r: r.timing["run_s"])
    return best, pre.config, runs[0].timing["compile_s"]


#: the controller whose trajectories the figure draws
FIGURE_CONTROLLER = "navigate"


def figure(rows, m, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PIPELINES), figsize=(4.2 * len(PIPELINES), 3.6))
    for ax, pipe in zip(axes, PIPELINES):
        ax.imshow(m.occupied, cmap="Greys", origin="upper")
        for r in rows:
            if r["pipeline"] != pipe or r["controller"] != FIGURE_CONTROLLER or not r["planned"]:
                continue
            ax.plot(r["path"][:, 0], r["path"][:, 1], "--", color="tab:blue", lw=1)
            tr = r["trajectory"]
            bad = r["collided"]
            ax.plot(tr[:, 0], tr[:, 1], color="tab:red" if bad else "tab:green", lw=1.2)
        ax.set_title(pipe)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("built-in map (379 x 275 px, 2 cm/px), thesis query, every seed: planned (dashed) and driven "
                 "with navigate's controller NAVIGATE_PURSUIT (green: clean, red: collided)", fontsize=9)
    fig.tight_layout()
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"), suffix=".png")
    plt.close(fig)


def run_cases(cases, args, seeds, n_q, n_iters, results):
    """Plans and follows on every map: (rows, wall times per map); the figure of the built-in map's
    thesis query goes to ``results`` (when not None)."""
    controllers = ["MATLAB 0.5 m", "navigate"] + ([] if args.no_tuned else ["tuned"])
    rows, times = [], {}
    for case in cases:
        m = load(case)
        qs = navigation_queries(m, n_q, args.query_seed, case.spacing, case.radius)
        if case.path is None:
            qs = [(maps.THESIS_START, maps.THESIS_GOAL)] + qs[: n_q - 1]
        print(f"{case.name}: {len(qs)} queries, planning ...", flush=True)
        runs, times[case.name] = plan_case(case, m, qs, seeds, n_iters)
        for ctrl in controllers:
            params = NAVIGATE_PURSUIT if ctrl == "navigate" else CL.MATLAB_PURSUIT
            if ctrl == "tuned":
                params, times[case.name]["tuning"] = tuned_params(m, runs)
            followed = iter(follow_runs(m, runs, params, regulated=ctrl != "MATLAB 0.5 m"))
            for r in runs:
                f = next(followed) if r["planned"] else dict(reached=False, collided=False, time_s=math.nan,
                                                             clearance_m=math.nan, trajectory=None)
                rows.append({**r, **f, "controller": ctrl})
        if case.path is None and results is not None:
            fig_rows = [r for r in rows if r["map"] == case.name and r["query"] == 0]
            figure(fig_rows, m, os.path.join(results, "navigation_trajectories.png"))
    return rows, times


HEAD = ["pipeline", "controller", "runs", "planned %", "reached, no collision %", "median time to goal (s)",
        "median min clearance (cm)", "median path length (m)", "median length above optimum %"]
COLS = ["pipeline", "controller", "runs", lambda r: _fmt(r["planned"], ".0f"), lambda r: _fmt(r["clean"], ".1f"),
        lambda r: _fmt(r["time"], ".1f"), lambda r: _fmt(r["clear"], ".1f"), lambda r: _fmt(r["length"], ".2f"),
        lambda r: _fmt(r["price"], ".2f")]


def report(rows, times, args, cases, seeds, n_q, wall, bench) -> tuple[str, list]:
    """The markdown the script prints, and the per-pipeline summary (the Headline's rows)."""
    cl, cl_config, cl_compile = bench
    info = cl.closed_loop
    v = versions()
    by_pipe = summarise(rows, ["pipeline", "controller"])
    by_map = summarise(rows, ["map", "pipeline", "controller"])
    text = [f"## Navigation: plan -> follow ({v['device']}, jax {v['jax']}, numpy {v['numpy']}, "
            f"Python {v['python']})", "",
            f"`python experiments/navigation.py{' --small' if args.small else ''} --seeds {len(seeds)} --queries {n_q} "
            f"--query-seed {args.query_seed}`: {len(cases)} maps, {len(seeds)} seeds, 40 cm robot, "
            f"{wall:.0f} s.", "", table(by_pipe, COLS, HEAD), "",
            "Per map (reached without collision %):", "",
            table(by_map, ["map"] + COLS[:2] + [COLS[4], COLS[6], COLS[8]],
                  ["map", "pipeline", "controller", "reached, no collision %", "median min clearance (cm)",
                   "median length above optimum %"]), "",
            f"Closed-loop colony, built-in map, thesis size ({cl_config.n_ants} ants x {cl_config.n_iters} "
            f"iterations = {cl_config.n_ants * cl_config.n_iters} rollouts), warm: {cl.timing['run_s']:.3f} s, "
            f"{info['robot_steps']} robot steps ({info['robot_steps_per_s'] / 1e6:.2f} M robot steps/s), compile "
            f"{cl_compile:.1f} s apart; its path: {cl.length:.2f} px, the robot at 0.5 m lookahead reached the goal "
            f"in {info['time_to_goal_s']:.1f} s with {100 * info['min_clearance_m']:.1f} cm to spare.", ""]
    text.append("Wall time per map (colonies of all pipelines, seeds batched; tuning of all its paths, compile "
                "included): " + ", ".join(f"{k} {sum(v_ for p, v_ in t.items() if p != 'tuning'):.1f} s"
                                          + (f" + tuning {t['tuning']:.1f} s" if "tuning" in t else "")
                                          for k, t in times.items()))
    return "\n".join(text) + "\n", by_pipe


def headline(by_pipe):
    """(header, rows): per pipeline, the % of runs reaching the goal without a collision, with MATLAB's
    controller and the tuned one; and the planned length's price."""
    clean = {(r["pipeline"], r["controller"]): r for r in by_pipe}
    ctrls = list(dict.fromkeys(r["controller"] for r in by_pipe))
    names = {"MATLAB 0.5 m": "MATLAB controller, 0.5 m lookahead", "navigate": "NAVIGATE_PURSUIT (fixed, regulated)",
             "tuned": "tuned controller"}
    return (["pipeline"] + [names.get(c, c) for c in ctrls] + ["median length above optimum %"],
            [[p] + [_fmt(clean[(p, c)]["clean"], ".1f") if (p, c) in clean else "-" for c in ctrls]
             + [_fmt(clean[(p, ctrls[0])]["price"], ".2f") if (p, ctrls[0]) in clean else "-"]
             for p in PIPELINES])


def main(argv=None):
    args = _parse(argv)
    seeds = list(range(1 if args.small else args.seeds))
    n_q = 2 if args.small else args.queries
    n_iters = 20 if args.small else None
    cases = CASES[: args.maps or (2 if args.small else len(CASES))]
    cases = [c for c in cases if c.path is None or os.path.exists(c.path)]
    results = _results.results_folder(args, args.small)
    t0 = time.perf_counter()
    rows, times = run_cases(cases, args, seeds, n_q, n_iters, results)
    wall = time.perf_counter() - t0
    if results is not None:
        import pandas as pd

        csv = pd.DataFrame([{k: v_ for k, v_ in r.items() if k not in ("path", "trajectory")} for r in rows])
        write_atomic(os.path.join(results, "navigation_runs.csv"), lambda tmp: csv.to_csv(tmp, index=False),
                     suffix=".csv")
    bench = bench_closed_loop(1 if args.small else 3)
    out, by_pipe = report(rows, times, args, cases, seeds, n_q, wall, bench)
    print(out)
    files = ("Files beside this page: `navigation_trajectories.png` (the built-in map's thesis query, every "
             "pipeline, navigate's controller) and `navigation_runs.csv` (every run).\n\n"
             "![navigation_trajectories.png](navigation_trajectories.png)")
    _results.write_results("navigation", [(None, out), ("Files", files)], headline(by_pipe),
                           title="Navigation: plan, then follow", folder=results, script=__file__, argv=argv)


if __name__ == "__main__":
    main()
