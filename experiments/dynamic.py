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
from fuzzy_acs_jax.dynamic import COLLIDED_WITH, drive_scene, random_scene  # noqa: E402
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
#: each disc's crossing time is drawn within this many seconds of the robot's (random_scene)
JITTER_S = 2.0


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes", type=int, default=20, help="generated scenes per map")
    p.add_argument("--small", action="store_true", help="smoke run: the built-in map, 4 scenes, 10 iterations")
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
    return [name, str(len(scenes)), f"{100 * clean.mean():.0f}", f"{100 * with_moving.mean():.0f}",
            f"{100 * with_static.mean():.0f}", f"{100 * np.median(out.min_separation_m):.1f}",
            f"{wall * 1e3:.1f}", f"{compile_s:.1f}", f"{steps / wall / 1e6:.2f}"], clean


def main(argv=None):
    args = _parse(argv)
    cases = CASES[:1] if args.small else [c for c in CASES if c[1] is None or os.path.exists(c[1])]
    n_scenes = 4 if args.small else args.scenes
    t0 = time.perf_counter()
    rows, cleans = [], []
    for case in cases:
        row, clean = run_map(*case, n_scenes, 10 if args.small else None)
        rows.append(row)
        cleans.append(clean)
        print(" | ".join(row), flush=True)
    allc = np.concatenate(cleans)
    rows.append(["all", str(len(allc)), f"{100 * allc.mean():.0f}", "", "", "", "", "", ""])
    v = versions()
    head = ["map", "scenes", "no replanning: reached, no collision %", "collided with a moving disc %",
            "collided with the static map %", "median min separation (cm)", "batched drive, warm (ms)",
            "compile (s)", "M robot steps/s"]
    text = (f"`python experiments/dynamic.py --scenes {n_scenes}{' --small' if args.small else ''}`: "
            f"{len(cases)} maps, {time.perf_counter() - t0:.0f} s on {v['device']} (jax {v['jax']}).\n\n"
            + _results.md_table(head, rows) + "\n\nThe replanning rows (warm and cold colony, exact search) are not "
            "built yet.\n")
    print(text)
    _results.write_results("dynamic", [(None, text)], (["map", "no replanning: reached, no collision %"],
                                                      [[r[0], r[2]] for r in rows]),
                           title="Navigation among moving obstacles", folder=_results.results_folder(args, args.small),
                           script=__file__, argv=argv)


if __name__ == "__main__":
    main()
