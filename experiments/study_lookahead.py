"""Which pure pursuit lookahead keeps the 40 cm thesis robot off the obstacles?

Follows the exact lattice optimum of the built-in map (spacing 10, radius 150, robot radius
10 px = 20 cm) with MATLAB's controller at v = 0.3 m/s, max omega 2 rad/s, dt 0.1 s, the exact
arc, for a range of lookahead distances: one ``jax.vmap`` over the controller parameters, one
call. Prints a markdown table; this chose ``fuzzy_acs_jax.pursuit.THESIS_PURSUIT`` (lookahead 0.2 m).

Run: ``python experiments/study_lookahead.py`` (a few seconds; writes ``docs/results/study_lookahead.md``,
``--results DIR`` / ``--no-results``).
"""
import argparse
import dataclasses
import math
import os
import sys

import jax
import jax.numpy as jnp
import numpy as np

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.exact import optimum
from fuzzy_acs_jax.graph import build
from fuzzy_acs_jax.maps import distance_field_px
from fuzzy_acs_jax.pursuit import THESIS_PURSUIT, DiffDrive, PursuitConfig, horizon_for, pad_path, rollout
from fuzzy_acs_jax.util import versions

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402  experiments/_results.py: the results page


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    _results.add_args(ap)
    args = ap.parse_args(argv)
    m = maps.builtin_map()
    prob = build.build_problem(m, maps.THESIS_START, maps.THESIS_GOAL, spacing=10, radius=150, robot_radius=10)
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
    with _results.recorded() as rec:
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
    # the Headline: the chosen 0.2 m (THESIS_PURSUIT), MATLAB's 0.5 m and two beside them
    rows = [(f"{la:.2f}", str(bool(met.reached[i])), f"{float(met.time_to_goal_s[i]):.1f}", str(bool(met.collided[i])),
             f"{100 * float(met.min_clearance_m[i]):.1f}") for i, la in enumerate(lookaheads)
            if round(float(la), 2) in (0.1, 0.2, 0.3, 0.5)]
    _results.write_results("study_lookahead", [(None, rec.getvalue())],
                           (("lookahead (m)", "reached", "time (s)", "collided", "min clearance (cm)"), rows),
                           title="Lookahead study: which lookahead keeps the 40 cm robot off the obstacles",
                           folder=_results.results_folder(args), script=__file__, argv=argv)


if __name__ == "__main__":
    main()
