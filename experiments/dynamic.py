"""Navigation among moving obstacles and on unknown maps (issue 21): generated scenes, the replanning
loop against its baselines, the unknown static map, one replan's time, warm against cold replans.

Usage:
    python experiments/dynamic.py [--scenes 20] [--unknown-queries 4] [--unknown-seeds 3] [--small]
                                  [--map NAME] [--skip-scenes] [--results docs/results | --no-results]

On three maps (the built-in map's thesis query; the shared ROS map ``turtlebot3_world`` 216 144
-> 204 223 at 5 cm; the repo's MovingAI ``arena`` 41 8 -> 9 40 at 5 cm per cell), ``navigate``
with its defaults (the safe preset, ``NAVIGATE_PURSUIT``) plans and drives the static map once;
its path and its mean speed seed ``--scenes`` scenes per map (``dynamic.random_scene``, seed k:
1 + k mod 5 discs of 20 cm at 30-100 % of the robot's mean speed, each timed to cross the path
within 2 s of when the robot gets there). Every scene is driven, all scenes of a map in one
``jax.vmap`` call: along that fixed path (``dynamic.drive_scene``, today's plan-then-follow), and
through the loop (``dynamic.run_loop``) with no replanning, exact replanning and colony replanning
(10 ants x 10 iterations, warm and cold).

Then: one replan on a generated 512^2 office floor, standalone and jitted; warm against cold
replans at equal compute along that floor's path (:func:`warm_vs_cold`); and the unknown static map
(:func:`unknown_rows`: a 360-beam 4 m lidar and the thesis's ir5, per map the query above and
seeded far pairs, each against ``navigate``'s time on the known map). Nothing here was tuned on
these scenes or queries; the loop's settings were fixed while building it on the built-in map's
thesis query (seed 0) and ``examples/scenes/crossing.toml``.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from scipy import ndimage  # noqa: E402

from fuzzy_acs_jax import maps, navigate, plan  # noqa: E402
from fuzzy_acs_jax.colony import get_preset  # noqa: E402
from fuzzy_acs_jax.colony.pheromone import Pheromone  # noqa: E402
from fuzzy_acs_jax.dynamic import (  # noqa: E402
    COLLIDED_WITH,
    LoopConfig,
    LoopParams,
    Scene,
    Sensor,
    drive_scene,
    random_scene,
    replan_once,
    run_loop,
    scene_sensor,
)
from fuzzy_acs_jax.graph import stack_graphs  # noqa: E402
from fuzzy_acs_jax.pipeline import planning_radius_px  # noqa: E402
from fuzzy_acs_jax.pipeline.scenes import (  # noqa: E402
    REPLAN_ANTS,
    REPLAN_ITERS,
    empty_like,
    loop_inputs,
    unknown_map_settings,
)
from fuzzy_acs_jax.pursuit import NAVIGATE_PURSUIT, DiffDrive, horizon_for, pad_path  # noqa: E402
from fuzzy_acs_jax.util import versions  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROS = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps", "ros"))
CASES = (
    ("built-in (thesis query)", None, None, maps.THESIS_START, maps.THESIS_GOAL),
    ("turtlebot3_world (ROS, 5 cm)", os.path.join(ROS, "turtlebot3_world.yaml"), None, (216, 144), (204, 223)),
    ("arena (MovingAI, 5 cm)", os.path.join(HERE, "..", "examples", "maps", "arena.map"), 0.05, (41, 8), (9, 40)),
)
MAX_OBSTACLES = 5
#: the colony's work per replan (ants x iterations) in the loop: navigate's
ANTS, ITERS = REPLAN_ANTS, REPLAN_ITERS
#: (row label, LoopConfig replanner, warm)
LOOPS = (("loop: no replanning (colony plan once)", "none", True), ("loop: exact replanning", "exact", True),
         ("loop: colony replanning, warm", "colony", True), ("loop: colony replanning, cold", "colony", False))
#: each disc's crossing time is drawn within this many seconds of the robot's (random_scene)
JITTER_S = 2.0


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes", type=int, default=20, help="generated scenes per map")
    p.add_argument("--small", action="store_true", help="smoke run: the built-in map, 4 scenes, 10 iterations")
    p.add_argument("--map", default=None, help="only the maps whose name contains this")
    p.add_argument("--unknown-queries", type=int, default=4, help="queries per map on the unknown map (the case's "
                   "first, then seeded far pairs)")
    p.add_argument("--unknown-seeds", type=int, default=3, help="colony seeds per query on the unknown map")
    p.add_argument("--skip-scenes", action="store_true", help="only the unknown-map rows and the replan benchmark")
    _results.add_args(p)
    return p.parse_args(argv)


def scenes_for(m, path_px, robot_speed, n, seed0=0):
    out = []
    for k in range(n):
        rng = np.random.default_rng(10_000 + seed0 + k)
        out.append(random_scene(m, path_px[0], path_px[-1], path=path_px, n_obstacles=1 + k % MAX_OBSTACLES,
                                speed_mps=robot_speed * rng.uniform(0.3, 1.0), radius_m=0.2,
                                robot_speed_mps=robot_speed, jitter_s=JITTER_S, seed=seed0 + k))
    return out


def run_map(name, path, res, start, goal, n_scenes, n_iters):
    nav = navigate(path, start, goal, resolution_m=res, **({} if n_iters is None else {"n_iters": n_iters}))
    assert nav.reached and not nav.collided, (name, nav.summary())
    m, fol = nav.plan.problem.map, nav.follow
    path_px = np.asarray(nav.plan.waypoints, float)
    speed = nav.path_length_m / nav.time_to_goal_s  # the robot's mean speed on the static map
    scenes = scenes_for(m, path_px, speed, n_scenes)
    arrs = [s.arrays(max_obstacles=MAX_OBSTACLES, max_waypoints=2, max_blocked=1) for s in scenes]
    batch = jax.tree.map(lambda *xs: jnp.stack(xs), *arrs)
    wp, n = pad_path(path_px * m.resolution_m, fol.config.max_waypoints)
    start_m = jnp.asarray([path_px[0, 0] * m.resolution_m, path_px[0, 1] * m.resolution_m, fol.start_pose_px[2]],
                          jnp.float32)
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    run = jax.jit(jax.vmap(lambda a: drive_scene(wp, n, start_m, fol.params, DiffDrive(), fol.config, dist,
                                                 jnp.float32(m.resolution_m), a)))
    t = time.perf_counter()
    jax.block_until_ready(run(batch))
    compile_s = time.perf_counter() - t
    t = time.perf_counter()
    out = jax.device_get(jax.block_until_ready(run(batch)))
    wall = time.perf_counter() - t
    clean = out.reached & ~out.collided
    with_moving = out.collided_with == COLLIDED_WITH.index("moving")
    with_static = out.collided_with == COLLIDED_WITH.index("static")
    steps = int(np.sum(out.steps))
    rows = [[name, "fixed path (drive_scene)", str(len(scenes)), f"{100 * clean.mean():.0f}",
             f"{100 * with_moving.mean():.0f}", f"{100 * with_static.mean():.0f}", "0",
             f"{100 * np.median(out.min_separation_m):.1f}", f"{wall * 1e3:.1f}", f"{compile_s:.1f}",
             f"{steps / wall / 1e3:.1f}"]]
    cleans = {"fixed path (drive_scene)": clean}
    for label, replanner, warm in LOOPS:
        row, c = loop_rows(nav, batch, scenes, replanner, warm)
        rows.append([name, label] + row)
        cleans[label] = c
    return rows, cleans


def loop_rows(nav, batch, scenes, replanner, warm):
    """The robot's loop (dynamic.run_loop) on every scene of the map in one vmapped call."""
    prob, fol = nav.plan.problem, nav.follow
    pre = get_preset("safe", prob)
    ccfg = pre.config.replace(n_ants=ANTS, n_iters=ITERS)
    res = prob.map.resolution_m
    pc = dataclasses.replace(fol.config, max_waypoints=ccfg.max_steps + 2)
    cfg = LoopConfig(colony=ccfg, pursuit=pc, sensor=scene_sensor(scenes[0]), replanner=replanner, warm=warm,
                     horizon=fol.config.horizon)
    params = LoopParams(pursuit=fol.params, robot=DiffDrive(), colony=pre.params, radius_px=float(prob.robot_radius))
    dist = jnp.asarray(maps.distance_field_px(prob.map.occupied), jnp.float32)
    start = jnp.asarray([prob.start_xy[0] * res, prob.start_xy[1] * res, fol.start_pose_px[2]], jnp.float32)
    keys = jax.random.split(jax.random.key(0), len(scenes))
    run = jax.jit(jax.vmap(lambda a, k: run_loop(prob.graph, jnp.asarray(prob.inflated), dist, jnp.float32(res), a,
                                                 start, k, params, cfg)))
    t = time.perf_counter()
    jax.block_until_ready(run(batch, keys))
    compile_s = time.perf_counter() - t
    t = time.perf_counter()
    out = jax.device_get(jax.block_until_ready(run(batch, keys)))
    wall = time.perf_counter() - t
    clean = out.reached & ~out.collided
    return [str(len(scenes)), f"{100 * clean.mean():.0f}", f"{100 * (out.collided_with == 2).mean():.0f}",
            f"{100 * (out.collided_with == 1).mean():.0f}", f"{np.mean(out.replans):.1f}",
            f"{100 * np.median(out.min_separation_m):.1f}", f"{wall * 1e3:.1f}", f"{compile_s:.1f}",
            f"{np.sum(out.steps) / wall / 1e3:.1f}"], clean


def _office(size: int):
    """A generated office floor (``maps.office_map``, 5 cm), a far query planned by navigate's
    defaults, 3 discs of a seeded scene on the way: (nav, scene arrays, loop params, distance field)."""
    m = maps.office_map(size, size, seed=0)
    free = np.argwhere(~maps.inflate(m.occupied, 6.0))
    s, g = tuple(int(v) for v in free[0][::-1]), tuple(int(v) for v in free[-1][::-1])
    nav = navigate(m, s, g)
    path = np.asarray(nav.plan.waypoints, float)
    scene = random_scene(m, path[0], path[-1], path=path, n_obstacles=3, speed_mps=0.5, seed=0)
    arr = scene.arrays(max_obstacles=MAX_OBSTACLES, max_waypoints=2, max_blocked=1)
    prob = nav.plan.problem
    params = LoopParams(pursuit=nav.follow.params, robot=DiffDrive(), colony=get_preset("safe", prob).params,
                        radius_px=float(prob.robot_radius))
    return nav, scene, arr, params, jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)


def _replanner(nav, scene, arr, params, dist, replanner, ants, iters):
    """A jitted ``replan_once`` (pose, key, pheromone) -> (path, n_valid, found, pheromone) and the
    pheromone of no previous replan (with it a warm replan is a cold one)."""
    prob, fol = nav.plan.problem, nav.follow
    ccfg = get_preset("safe", prob).config.replace(n_ants=ants, n_iters=iters)
    cfg = LoopConfig(colony=ccfg, pursuit=dataclasses.replace(fol.config, max_waypoints=ccfg.max_steps + 2),
                     sensor=scene_sensor(scene), replanner=replanner, warm=True)
    res = jnp.float32(prob.map.resolution_m)
    f = jax.jit(lambda pose, k, ph: replan_once(prob.graph, jnp.asarray(prob.inflated), dist, res, arr, pose, k,
                                                params, cfg, ph))
    none = Pheromone(jnp.full(prob.graph.nbr.shape, -jnp.inf), jnp.full(prob.graph.nbr.shape, -jnp.inf),
                     jnp.float32(0.0))
    return f, none


def bench_replan(size: int = 512, repeats: int = 5):
    """One replan on the office floor of :func:`_office`, standalone and jitted, from the query's
    start with the belief of one scan: the colony warm (its pheromone fed back), cold, and the exact
    search; the best of ``repeats`` calls after a first (compile) call. Returns table rows."""
    nav, scene, arr, params, dist = _office(size)
    prob = nav.plan.problem
    path = np.asarray(nav.plan.waypoints, float)
    res = prob.map.resolution_m
    pose = jnp.asarray([path[0, 0] * res, path[0, 1] * res, 0.0], jnp.float32)
    rows = []
    for label, replanner, warm in (("colony, warm", "colony", True), ("colony, cold", "colony", False),
                                   ("exact search", "exact", True)):
        f, none = _replanner(nav, scene, arr, params, dist, replanner, ANTS, ITERS)
        t = time.perf_counter()
        _, _, found, ph = jax.block_until_ready(f(pose, jax.random.key(0), none))
        compile_s = time.perf_counter() - t
        times = []
        for i in range(repeats):  # warm: the previous replan's pheromone fed back; cold: none
            t = time.perf_counter()
            _, _, found, ph = jax.block_until_ready(f(pose, jax.random.key(1 + i), ph if warm else none))
            times.append(time.perf_counter() - t)
        rows.append([f"office {size}^2 (5 cm), {int(prob.graph.nbr.shape[0])} nodes x {int(prob.graph.nbr.shape[1])} "
                     "slots", label, f"{min(times) * 1e3:.1f}", f"{compile_s:.1f}", str(bool(found))])
    return rows


#: the paired comparison's budget per replan (ants x iterations): small, so a cold start is not optimal
PAIRED_ANTS, PAIRED_ITERS = 4, 2


def _length(path, n):
    p = np.asarray(path)[: int(n)]
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def warm_vs_cold(size: int = 512, n_poses: int = 20, seeds: int = 5):
    """Warm against cold replans at equal compute (:data:`PAIRED_ANTS` x :data:`PAIRED_ITERS`), paired:
    the robot at ``n_poses`` poses along the office query's path (in order), each seen with the
    scene's discs; the warm chain feeds each replan's pheromone to the next, the cold replan at the
    same pose starts from tau0, both with the same key; the exact search beside them. Returns
    (the summary row, counts)."""
    nav, scene, arr, params, dist = _office(size)
    res = nav.plan.problem.map.resolution_m
    path = np.asarray(nav.plan.waypoints, float)
    seg = np.hypot(*np.diff(path, axis=0).T)
    at = np.concatenate([[0.0], np.cumsum(seg)])
    poses = []
    for s in np.linspace(0.0, at[-1], n_poses + 2)[1:-1]:
        k = min(int(np.searchsorted(at, s, side="right")) - 1, len(seg) - 1)
        xy = path[k] + (s - at[k]) / seg[k] * (path[k + 1] - path[k])
        d = path[k + 1] - path[k]
        poses.append(jnp.asarray([xy[0] * res, xy[1] * res, np.arctan2(d[1], d[0])], jnp.float32))
    colony, none = _replanner(nav, scene, arr, params, dist, "colony", PAIRED_ANTS, PAIRED_ITERS)
    exact, _ = _replanner(nav, scene, arr, params, dist, "exact", PAIRED_ANTS, PAIRED_ITERS)
    jax.block_until_ready((colony(poses[0], jax.random.key(0), none), exact(poses[0], jax.random.key(0), none)))
    warm_c, cold_c, exact_c, times = [], [], [], {"warm": [], "cold": [], "exact": []}

    def timed(name, f, *a):
        t = time.perf_counter()
        out = jax.block_until_ready(f(*a))
        times[name].append(time.perf_counter() - t)
        return out

    for seed in range(seeds):
        ph = none
        for i, pose in enumerate(poses):
            key = jax.random.fold_in(jax.random.key(seed), i)
            pw, nw, fw, ph_next = timed("warm", colony, pose, key, ph)
            pc, nc, fc, _ = timed("cold", colony, pose, key, none)
            pe, ne, fe, _ = timed("exact", exact, pose, key, none)
            if i > 0 and bool(fw) and bool(fc) and bool(fe):  # the first replan has no previous one: warm == cold
                warm_c.append(_length(pw, nw))
                cold_c.append(_length(pc, nc))
                exact_c.append(_length(pe, ne))
            ph = ph_next if bool(fw) else ph
    w, c, e = np.asarray(warm_c), np.asarray(cold_c), np.asarray(exact_c)
    better, worse = int(np.sum(w < c - 1e-3)), int(np.sum(w > c + 1e-3))
    ms = {k: 1e3 * float(np.median(v)) for k, v in times.items()}
    row = [f"office {size}^2 (5 cm)", f"{PAIRED_ANTS} x {PAIRED_ITERS}", str(len(w)), str(better), str(worse),
           str(len(w) - better - worse), f"{np.median(w / c):.4f}", f"{np.median(c / e):.4f}", f"{np.median(w / e):.4f}",
           f"{ms['warm']:.1f}", f"{ms['cold']:.1f}", f"{ms['exact']:.1f}"]
    return row, (better, worse)


#: the unknown map's sensors (issue 21: a lidar of 4 m; the thesis's Qbot)
#: (label, sensor, the robot's top speed m/s: navigate's 1 m/s, or the thesis robot's 0.3 m/s)
UNKNOWN_SENSORS = (("lidar, 360 beams, 4 m", Sensor(kind="lidar", beams=360, range_m=4.0), None),
                   ("ir5 (the thesis's Qbot), 1.5 m", Sensor(kind="ir5", range_m=1.5), None),
                   ("ir5, 1.5 m, at the thesis robot's 0.3 m/s", Sensor(kind="ir5", range_m=1.5), 0.3))
UNKNOWN_LOOPS = (("colony, warm", "colony", True), ("exact", "exact", True))


def queries_for(m, r_px, start, goal, n, seed=20_000):
    """The case's query, then seeded far pairs (at least 40 % of the diagonal of the free space's
    bounding box apart) in the free space the case's start is in (the inflated map's component)."""
    free = ~maps.inflate(m.occupied, r_px + 1.0)
    lab, _ = ndimage.label(free)
    ys, xs = np.nonzero(lab == lab[start[1], start[0]])
    far = 0.4 * np.hypot(xs.max() - xs.min(), ys.max() - ys.min())
    rng = np.random.default_rng(seed)
    out = [(tuple(start), tuple(goal))]
    for _ in range(100_000):
        if len(out) == n:
            return out
        i, j = rng.integers(len(xs), size=2)
        if np.hypot(xs[i] - xs[j], ys[i] - ys[j]) >= far:
            out.append(((int(xs[i]), int(ys[i])), (int(xs[j]), int(ys[j]))))
    raise RuntimeError(f"queries_for: no {n} far pairs in {m.source}")


def unknown_rows(name, path, res, start, goal, n_queries, seeds):
    """The unknown static map (a scene with only a [sensor]): per query, ``navigate`` on the known
    map gives the reference time to goal; the loop on the empty map's lattice learns the map, every
    query x seed of a map in one vmapped call per sensor and replanner."""
    m, start, goal = maps.load_plan_map(path, start, goal, res)
    r = planning_radius_px(DiffDrive(), m.resolution_m)
    queries = queries_for(m, r, start, goal, n_queries)
    known = [navigate(m, s, g) for s, g in queries]
    empty = empty_like(m)
    plans = [plan(empty, s, g, robot_radius=r, preset="safe", **unknown_map_settings(r)) for s, g in queries]
    steps = max(get_preset("safe", p.problem).config.max_steps for p in plans)
    # three times the known map's drives at 0.3 m/s (the slowest robot below), at least 1000 steps
    horizon = max(horizon_for(np.asarray(k.plan.waypoints), m.resolution_m, NAVIGATE_PURSUIT, 0.1, True)
                  for k in known)
    rows = []
    for sensor_name, sensor, speed in UNKNOWN_SENSORS:
        pursuit = NAVIGATE_PURSUIT if speed is None else dataclasses.replace(NAVIGATE_PURSUIT, v_m_s=speed)
        scene = Scene(sensor=sensor, map_shape=m.shape, resolution_m=m.resolution_m, source=f"[sensor] {sensor.kind}")
        arr = scene.arrays(max_obstacles=1, max_waypoints=2, max_blocked=1)
        for label, replanner, warm in UNKNOWN_LOOPS:
            li = [loop_inputs(p, scene, m, robot=DiffDrive(), pursuit=pursuit, replanner=replanner,
                              warm_start=warm, max_steps=steps, horizon=horizon) for p in plans]
            cfg = li[0].config
            assert all(x.config == cfg for x in li), "the queries' loop configs differ"
            reps = [x for x in li for _ in range(seeds)]
            graphs = stack_graphs([x.graph for x in reps])
            stack = jax.tree.map(lambda *xs: jnp.stack(xs), *[(x.inflated, x.start_pose, x.params) for x in reps])
            keys = jax.random.split(jax.random.key(0), len(reps))
            dist = li[0].distance_px
            run = jax.jit(jax.vmap(lambda g, st, k, d=dist, a=arr, c=cfg: run_loop(
                g, st[0], d, jnp.float32(m.resolution_m), a, st[1], k, st[2], c)))
            t = time.perf_counter()
            jax.block_until_ready(run(graphs, stack, keys))
            compile_s = time.perf_counter() - t
            t = time.perf_counter()
            out = jax.device_get(jax.block_until_ready(run(graphs, stack, keys)))
            wall = time.perf_counter() - t
            ref = np.repeat([k.time_to_goal_s if k.reached and not k.collided else np.nan for k in known], seeds)
            clean = out.reached & ~out.collided
            ratio = np.where(clean, out.time_to_goal_s / ref, np.nan)
            ok = ratio[np.isfinite(ratio)]
            rows.append([name, sensor_name, label, str(len(reps)), f"{100 * clean.mean():.0f}",
                         f"{100 * out.collided.mean():.0f}",
                         f"{np.median(ok):.2f}" if len(ok) else "-", f"{np.max(ok):.2f}" if len(ok) else "-",
                         f"{100 * np.mean(ok <= 1.5):.0f}" if len(ok) else "-",
                         f"{100 * np.median(out.sensed):.0f}", f"{np.mean(out.replans):.1f}",
                         f"{wall:.1f}", f"{compile_s:.1f}"])
            print(" | ".join(rows[-1]), flush=True)
    return rows


def main(argv=None):
    args = _parse(argv)
    cases = CASES[:1] if args.small else [c for c in CASES if c[1] is None or os.path.exists(c[1])]
    cases = [c for c in cases if args.map is None or args.map in c[0]]
    n_scenes = 4 if args.small else args.scenes
    t0 = time.perf_counter()
    rows, cleans, unknown = [], {}, []
    for case in cases:
        unknown += unknown_rows(*case, 2 if args.small else args.unknown_queries, 1 if args.small else args.unknown_seeds)
    for case in [] if args.skip_scenes else cases:
        r, c = run_map(*case, n_scenes, 10 if args.small else None)
        rows += r
        for k, v in c.items():
            cleans.setdefault(k, []).append(v)
        for row in r:
            print(" | ".join(row), flush=True)
    total = [["all", k, str(sum(len(x) for x in v)), f"{100 * np.concatenate(v).mean():.0f}"] for k, v in cleans.items()]
    bench = bench_replan(128 if args.small else 512, 1 if args.small else 5)
    paired, _ = warm_vs_cold(128 if args.small else 512, 4 if args.small else 20, 1 if args.small else 5)
    print(" | ".join(paired), flush=True)
    v = versions()
    head = ["map", "robot", "scenes", "reached, no collision %", "collided with a moving disc %",
            "collided with the static map %", "replans (mean)", "median min separation (cm)",
            "all scenes, warm (ms)", "compile (s)", "k robot steps/s"]
    text = (f"`python experiments/dynamic.py --scenes {n_scenes}{' --small' if args.small else ''}`: "
            f"{len(cases)} maps, {time.perf_counter() - t0:.0f} s on {v['device']} (jax {v['jax']}). Work per colony "
            f"replan: {ANTS} ants x {ITERS} iterations.\n\n" + _results.md_table(head, rows) + "\n\nAll maps:\n\n"
            + _results.md_table(["", "robot", "scenes", "reached, no collision %"], total)
            + "\n\nOne replan, standalone and jitted (the belief of one scan with 3 discs; best of 5 warm calls; "
            f"{ANTS} ants x {ITERS} iterations):\n\n"
            + _results.md_table(["map", "replanner", "one replan, warm (ms)", "compile (s)", "found a path"], bench)
            + "\n\nWarm against cold replans at equal compute, paired (the office query's path, "
            f"{4 if args.small else 20} poses along it in order, the scene's 3 discs seen; the warm chain feeds each "
            "replan's pheromone to the next, the cold replan at the same pose and key starts from tau0; path cost = "
            "length in px from the robot; pairs where all three found a path; times: median per call):\n\n"
            + _results.md_table(["map", "ants x iterations", "pairs", "warm strictly better", "warm strictly worse",
                                 "equal", "warm / cold, median", "cold / exact, median", "warm / exact, median",
                                 "warm (ms)", "cold (ms)", "exact (ms)"], [paired])
            + "\n\nThe unknown static map (a scene with only a `[sensor]`, no moving obstacles): the robot plans on the "
            "empty map's lattice (`pipeline.scenes.unknown_map_settings`) and learns the map from its returns. "
            f"{2 if args.small else args.unknown_queries} queries per map (the map's query above, then seeded far "
            f"pairs) x {1 if args.small else args.unknown_seeds} seeds; the time ratio is against `navigate` on the "
            "known map for the same query (runs that reached it without a collision):\n\n"
            + _results.md_table(["map", "sensor", "replanner", "runs", "reached, no collision %", "collided %",
                                 "time / known-map time, median", "max", "within 1.5x %", "map sensed, median %",
                                 "replans (mean)", "all runs, warm (s)", "compile (s)"], unknown)
            + "\n")
    print(text)
    head = [[f"moving discs, {r[1]}", r[2], r[3]] for r in total if "no replanning" not in r[1]]
    for sensor_name, _, _ in UNKNOWN_SENSORS[:2]:  # the unknown map, pooled over the maps, at 1 m/s
        for label, _, _ in UNKNOWN_LOOPS[:1]:
            rs = [r for r in unknown if r[1] == sensor_name and r[2] == label]
            runs = sum(int(r[3]) for r in rs)
            share = sum(int(r[3]) * float(r[4]) for r in rs) / max(runs, 1)
            head.append([f"unknown map, {sensor_name}, {label}", str(runs), f"{share:.0f}"])
    _results.write_results("dynamic", [(None, text)], (["robot", "runs", "reached, no collision %"], head),
                           title="Navigation among moving obstacles and on unknown maps", folder=_results.results_folder(args, args.small),
                           script=__file__, argv=argv)


if __name__ == "__main__":
    main()
