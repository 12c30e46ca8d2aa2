"""Which pure pursuit lookahead keeps the 40 cm thesis robot off the obstacles?

Follows the exact lattice optimum of the built-in map (spacing 10, radius 150, robot radius
10 px = 20 cm) with MATLAB's controller at v = 0.3 m/s, max omega 2 rad/s, dt 0.1 s, the exact
arc, for a range of lookahead distances: one ``jax.vmap`` over the controller parameters, one
call. Prints a markdown table; this chose ``following.THESIS_PURSUIT`` (lookahead 0.2 m).

Run: ``python experiments/study_lookahead.py``.
"""
import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from fuzzy_acs_jax import maps, optimum, problem
from fuzzy_acs_jax.controller import PursuitConfig
from fuzzy_acs_jax.following import THESIS_PURSUIT, horizon_for, pad_path
from fuzzy_acs_jax.io import versions
from fuzzy_acs_jax.kinematics import DiffDrive
from fuzzy_acs_jax.maps import distance_field_px
from fuzzy_acs_jax.rollout import rollout


def main():
    m = maps.builtin_map()
    prob = problem.build_problem(m, maps.THESIS_START, maps.THESIS_GOAL, spacing=10, radius=150, robot_radius=10)
    opt = optimum.optimal_path(prob)
    res = m.resolution_m
    wp = opt.waypoints * res
    lookaheads = np.array([0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6], np.float32)
    cfg = PursuitConfig(horizon=horizon_for(opt.waypoints, res, THESIS_PURSUIT, 0.1), dt=0.1)
    padded, n = pad_path(wp, cfg.max_waypoints)
    start = np.array([wp[0, 0], wp[0, 1], math.atan2(wp[1, 1] - wp[0, 1], wp[1, 0] - wp[0, 0])], np.float32)
    dist = distance_field_px(m.occupied)
    params = dataclasses.replace(THESIS_PURSUIT, lookahead_m=jnp.asarray(lookaheads))
    axes = jax.tree_util.tree_map(lambda x: 0 if jnp.ndim(x) else None, params)
    run = jax.vmap(lambda p: rollout(padded, n, start, p, DiffDrive(), cfg, dist, np.float32(res))[1], in_axes=(axes,))
    met = jax.device_get(run(params))
    v = versions()
    print(f"## Lookahead study: the optimum path of the built-in map ({opt.length:.2f} px), 40 cm robot "
          f"({v['device']}, jax {v['jax']})")
    print()
    print("| lookahead (m) | reached | time (s) | collided | min clearance (cm) | max cross-track (cm) | mean cross-track (cm) |")
    print("|---|---|---|---|---|---|---|")
    for i, la in enumerate(lookaheads):
        print(f"| {la:.2f} | {bool(met.reached[i])} | {float(met.time_to_goal_s[i]):.1f} | {bool(met.collided[i])} | "
              f"{100 * float(met.min_clearance_m[i]):.1f} | {100 * float(met.cross_track_max_m[i]):.1f} | "
              f"{100 * float(met.cross_track_mean_m[i]):.2f} |")


if __name__ == "__main__":
    main()
