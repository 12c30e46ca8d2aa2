"""Makes fuzzy_acs_jax/data/thesis_map.png, the built-in map in the spirit of the thesis.

The thesis's own map (Pamungkas 2017, 275 rows x 379 columns, 1 px = 2 cm) is not public; this
script draws a map of the same size with the same start (50, 50) and goal (250, 250), and checks
the properties the project relies on (issue 2):

* start and goal free with clearance >= 10 px (the 40 cm robot's radius);
* the straight segment start -> goal blocked;
* at least two distinct corridors (homotopy classes) to the goal: closing the left corridor
  still leaves a path;
* the thesis's best route (50,50) (80,50) (90,160) (110,240) (250,250) (363.2724 px) and its
  manual plan (50,50) (80,60) (100,240) (250,250) (363.0634 px) collision-free for a 10 px robot;
* the exact lattice optimum (spacing 10, radius 150, robot radius 10) at most 363.27 px.

Run: ``python scripts/make_thesis_map.py`` (writes the PNG and prints the checks).
"""
import math
import os
import sys

import numpy as np
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.exact import optimum
from fuzzy_acs_jax.graph import build, geometry

H, W = 275, 379
THESIS_ROUTE = [(50, 50), (80, 50), (90, 160), (110, 240), (250, 250)]
MANUAL_ROUTE = [(50, 50), (80, 60), (100, 240), (250, 250)]


def draw() -> np.ndarray:
    """bool [H, W], True = obstacle."""
    yy, xx = np.mgrid[0:H, 0:W]
    occ = np.zeros((H, W), dtype=bool)

    def rect(x0, y0, x1, y1):
        occ[(xx >= x0) & (xx <= x1) & (yy >= y0) & (yy <= y1)] = True

    def disk(cx, cy, r):
        occ[(xx - cx) ** 2 + (yy - cy) ** 2 <= r * r] = True

    def poly(pts):
        pts = np.asarray(pts, float)
        inside = np.ones((H, W), dtype=bool)
        for (x0, y0), (x1, y1) in zip(pts, np.roll(pts, -1, axis=0)):  # convex, clockwise on screen
            inside &= (x1 - x0) * (yy - y0) - (y1 - y0) * (xx - x0) >= 0
        occ[inside] = True

    # Outer wall.
    rect(0, 0, W - 1, 3); rect(0, H - 4, W - 1, H - 1); rect(0, 0, 3, H - 1); rect(W - 4, 0, W - 1, H - 1)
    # West block: forces the route to step east before it turns south (thesis: (50,50) -> (80,50)).
    poly([(4, 80), (70, 72), (72, 215), (4, 215)])
    rect(4, 215, 40, 271)
    # Central block across the straight line start -> goal; its south-west corner shapes the
    # thesis's descent (90,160) -> (110,240) and the run east along y ~ 245.
    poly([(120, 40), (222, 52), (236, 222), (120, 226)])
    # Obstacle field east of the central block: the second corridor (north, then down the east side).
    disk(275, 95, 16)
    disk(320, 160, 18)
    rect(262, 185, 300, 205)
    disk(340, 60, 12)
    # Small obstacles in the south corridor and near the goal, so the last leg has to choose.
    disk(190, 266, 4)
    rect(300, 235, 312, 271)
    return occ


def route_ok(prob, route) -> bool:
    return all(geometry.segment_feasible(prob.inflated, p, q) for p, q in zip(route[:-1], route[1:]))


def length(route) -> float:
    return sum(math.dist(p, q) for p, q in zip(route[:-1], route[1:]))


def main() -> int:
    occ = draw()
    m = maps.from_array(occ, resolution_m=0.02, source="thesis_map")
    prob = build.build_problem(m, (50, 50), (250, 250), spacing=10, radius=150, robot_radius=10)
    checks = {}
    dist = prob.distance
    checks["start clearance >= 10 px"] = float(dist[50, 50]) >= 10
    checks["goal clearance >= 10 px"] = float(dist[250, 250]) >= 10
    checks["straight line blocked"] = not geometry.segment_feasible(occ, (50, 50), (250, 250))
    checks[f"thesis route feasible ({length(THESIS_ROUTE):.4f} px)"] = route_ok(prob, THESIS_ROUTE)
    checks[f"manual route feasible ({length(MANUAL_ROUTE):.4f} px)"] = route_ok(prob, MANUAL_ROUTE)
    opt = optimum.optimal_path(prob)
    checks[f"lattice optimum <= 363.27 px (got {opt.length:.4f}, {opt.waypoints.astype(int).tolist()})"] = (
        opt.success and opt.length <= 363.27)
    # Second corridor: close the west corridor (x in 58..128 for y in 150..275) and plan again.
    occ2 = occ.copy()
    occ2[150:275, 58:128] = True
    prob2 = build.build_problem(maps.from_array(occ2), (50, 50), (250, 250), spacing=10, radius=150, robot_radius=10)
    opt2 = optimum.optimal_path(prob2)
    checks[f"second corridor exists (optimum without the west corridor {opt2.length:.1f} px)"] = opt2.success
    for k, v in checks.items():
        print(("ok   " if v else "FAIL ") + k)
    if not all(checks.values()):
        return 1
    out = os.path.join(os.path.dirname(HERE), "fuzzy_acs_jax", "data", "thesis_map.png")
    Image.fromarray(np.where(occ, 0, 255).astype(np.uint8), mode="L").save(out, optimize=True)
    print("wrote", out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
