"""Navigation among moving obstacles (issue 21): generated scenes and the no-replanning baseline.

Usage:
    python experiments/dynamic.py [--scenes 20] [--small] [--results docs/results | --no-results]

On three maps (the built-in map's thesis query; the shared ROS map ``turtlebot3_world`` 216 144
-> 204 223 at 5 cm; the repo's MovingAI ``arena`` 41 8 -> 9 40 at 5 cm per cell), ``navigate``
with its defaults (the safe preset, ``NAVIGATE_PURSUIT``) plans and drives the static map once;
its path and its mean speed seed ``--scenes`` scenes per map (``dynamic.random_scene``, seed k:
1 + k mod 5 discs of 20 cm at 30-100 % of the robot's mean speed, each timed to cross the path
within 2 s of when the robot gets there). Every scene is then driven along that fixed path with the same
controller (``dynamic.drive_scene``, all scenes of a map in one ``jax.vmap`` call): today's
plan-then-follow, the no-replanning baseline.

Reported per map: scenes, the share reaching the goal without a collision, colliding with a moving
disc or with the static map, the median smallest separation from the discs; the batched drive's
warm wall time (compile apart) and robot steps per second. The replanning loop (sense, belief,
replan, follow) and its other baselines are not built yet, so their rows are absent.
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

from fuzzy_acs_jax import maps, navigate  # noqa: E402
from fuzzy_acs_jax.colony import get_preset  # noqa: E402
from fuzzy_acs_jax.colony.pheromone import Pheromone  # noqa: E402
from fuzzy_acs_jax.dynamic import (  # noqa: E402
    COLLIDED_WITH,
    LoopConfig,
    LoopParams,
    drive_scene,
    random_scene,
    replan_once,
    run_loop,
    scene_sensor,
)
from fuzzy_acs_jax.pursuit import DiffDrive, pad_path  # noqa: E402
from fuzzy_acs_jax.util import versions  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROS = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps", "ros"))
CASES = (
    ("built-in (thesis query)", None, None, maps.THESIS_START, maps.THESIS_GOAL),
    ("turtlebot3_world (ROS, 5 cm)", os.path.join(ROS, "turtlebot3_world.yaml"), None, (216, 144), (204, 223)),
    ("arena (MovingAI, 5 cm)", os.path.join(HERE, "..", "examples", "maps", "arena.map"), 0.05, (41, 8), (9, 40)),
)
MAX_OBSTACLES = 5
#: the colony's work per replan (ants x iterations) in the loop
ANTS, ITERS = 10, 10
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


def bench_replan(size: int = 512, repeats: int = 5):
    """One replan on a generated office floor (``maps.office_map``, 5 cm), standalone and jitted:
    a far query planned by navigate's defaults, 3 discs seen on the way; the colony warm (its
    pheromone fed back), cold, and the exact search; the best of ``repeats`` warm calls after a
    first (compile) call. Returns table rows."""
    m = maps.office_map(size, size, seed=0)
    free = np.argwhere(~maps.inflate(m.occupied, 6.0))
    s, g = tuple(int(v) for v in free[0][::-1]), tuple(int(v) for v in free[-1][::-1])
    nav = navigate(m, s, g)
    prob, fol = nav.plan.problem, nav.follow
    path = np.asarray(nav.plan.waypoints, float)
    scene = random_scene(m, path[0], path[-1], path=path, n_obstacles=3, speed_mps=0.5, seed=0)
    arr = scene.arrays(max_obstacles=MAX_OBSTACLES, max_waypoints=2, max_blocked=1)
    pre = get_preset("safe", prob)
    ccfg = pre.config.replace(n_ants=ANTS, n_iters=ITERS)
    res = m.resolution_m
    params = LoopParams(pursuit=fol.params, robot=DiffDrive(), colony=pre.params, radius_px=float(prob.robot_radius))
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    pose = jnp.asarray([path[0, 0] * res, path[0, 1] * res, 0.0], jnp.float32)
    rows = []
    for label, replanner, warm in (("colony, warm", "colony", True), ("colony, cold", "colony", False),
                                   ("exact search", "exact", True)):
        cfg = LoopConfig(colony=ccfg, pursuit=dataclasses.replace(fol.config, max_waypoints=ccfg.max_steps + 2),
                         sensor=scene_sensor(scene), replanner=replanner, warm=warm)
        f = jax.jit(lambda k, ph, c=cfg: replan_once(prob.graph, jnp.asarray(prob.inflated), dist, jnp.float32(res), arr,
                                                     pose, k, params, c, ph))
        none = Pheromone(jnp.full(prob.graph.nbr.shape, -jnp.inf), jnp.full(prob.graph.nbr.shape, -jnp.inf),
                         jnp.float32(0.0))
        t = time.perf_counter()
        _, _, found, ph = jax.block_until_ready(f(jax.random.key(0), none))
        compile_s = time.perf_counter() - t
        times = []
        for i in range(repeats):  # warm: the previous replan's pheromone fed back
            t = time.perf_counter()
            _, _, found, ph = jax.block_until_ready(f(jax.random.key(1 + i), ph))
            times.append(time.perf_counter() - t)
        best = min(times)
        rows.append([f"office {size}^2 (5 cm), {int(prob.graph.nbr.shape[0])} nodes x {int(prob.graph.nbr.shape[1])} "
                     "slots", label, f"{best * 1e3:.1f}", f"{compile_s:.1f}", str(bool(found))])
    return rows


def main(argv=None):
    args = _parse(argv)
    cases = CASES[:1] if args.small else [c for c in CASES if c[1] is None or os.path.exists(c[1])]
    cases = [c for c in cases if args.map is None or args.map in c[0]]
    n_scenes = 4 if args.small else args.scenes
    t0 = time.perf_counter()
    rows, cleans = [], {}
    for case in cases:
        r, c = run_map(*case, n_scenes, 10 if args.small else None)
        rows += r
        for k, v in c.items():
            cleans.setdefault(k, []).append(v)
        for row in r:
            print(" | ".join(row), flush=True)
    total = [["all", k, str(sum(len(x) for x in v)), f"{100 * np.concatenate(v).mean():.0f}"] for k, v in cleans.items()]
    bench = bench_replan(128 if args.small else 512, 1 if args.small else 5)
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
            + "\n")
    print(text)
    _results.write_results("dynamic", [(None, text)], (["robot", "reached, no collision %"],
                                                      [[r[1], r[3]] for r in total]),
                           title="Navigation among moving obstacles", folder=_results.results_folder(args, args.small),
                           script=__file__, argv=argv)


if __name__ == "__main__":
    main()
