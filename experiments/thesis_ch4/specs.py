"""The studies of Chapter 4 (their specs, constants and runner) and row selection."""
from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from fuzzy_acs_jax.study import Query, StudySpec, load_results, resolve, run_study

# What Chapter 4 reports (NOTES.md 1.7; thesis sections 4.1-4.3, 5.1), single runs.
THESIS = {"e1_best": 392.5603, "e1_one_trail": 68, "e2_two_trails": 76, "e2_last_improvement": 7,
          "e3_b1_last": 10, "e3_b2_last": 30, "best_of_8": 363.2724, "hand": 363.0634}
THESIS_ROUTE = [(50, 50), (80, 50), (90, 160), (110, 240), (250, 250)]
HAND_PLAN = [(50, 50), (80, 60), (100, 240), (250, 250)]
QUERY = dict(map="builtin", spacing=10, radius=150.0, robot_radius=10.0)
# The thesis preset's values of every axis used here: rows of a study without an axis get these.
BASE = {"variant": "thesis", "deposit_q": 1.0, "tau0": 1.0, "alpha": 2.0, "beta1": 1.0, "beta2": 1.0}
KEY = list(BASE) + ["seed"]
# Q ladder: powers of sqrt(2) around the path length (~390 px), so (tau0 2, Q) has the partner (tau0 1, Q / 2),
# and Q = the straight start-goal line (NOTES.md section 3's example of a length scale).
Q_LINE = math.hypot(THESIS_ROUTE[-1][0] - THESIS_ROUTE[0][0], THESIS_ROUTE[-1][1] - THESIS_ROUTE[0][1])
DEPOSIT_Q = [1.0, 2.0, 16.0, 64.0, 128.0, 181.0, 256.0, Q_LINE, 362.0, 512.0, 724.0, 1024.0, 4096.0]
TRAIL_CUT = 0.95 ** 20  # pheromone figure: edges within (1 - rho)^20 of the strongest (~ the last 20 iterations)
CHECKPOINTS = (8, 20, 40, 68, 76, 100)  # pheromone snapshots (multiples of 4: pieces of 4 iterations)
WINDOW = 9        # running median of the trail count (isolated exploration spikes are not trails)
DPI = 110         # figures (60 with --small)
CHUNK = 256       # colonies per study chunk (full run)
BOOT = 20000      # bootstrap replicates
BOOT_SEED = 2017  # numpy default_rng seed of every bootstrap


def study_specs(seeds: int, iters: int, small: bool) -> list[StudySpec]:
    common = dict(preset="thesis", seeds=seeds, history=True, optimal=True, config={"n_iters": iters},
                  queries=(Query(**QUERY),))
    if small:  # one study, one compile: every axis, two values at most
        return [StudySpec(name="thesis_ch4_small", grid={
            "variant": ["thesis"], "deposit_q": [1.0, 512.0], "tau0": [1.0, 2.0], "alpha": [1.0, 2.0],
            "beta1": [1.0, 2.0], "beta2": [1.0, 2.0]}, **common)]
    return [
        StudySpec(name="thesis_ch4_params", grid={"alpha": [1.0, 2.0, 4.0], "beta1": [1.0, 2.0],
                                                  "beta2": [1.0, 2.0]}, **common),
        StudySpec(name="thesis_ch4_deposit", grid={
            "variant": ["thesis", "acs1997"], "deposit_q": DEPOSIT_Q, "tau0": [1.0, 2.0]}, **common),
    ]


def run_all(specs, out: str, progress: bool, chunk: int | None = None):
    """Runs (or resumes) every study; returns (combined frame, [StudyRun], [meta], duplicates check,
    the problem of the first study's query)."""
    import pandas as pd

    frames, runs, metas, prob = [], [], [], None
    for spec in specs:
        folder = os.path.join(out, f"{spec.name}-s{spec.seeds}-i{spec.config['n_iters']}")
        t = time.perf_counter()
        resolved = resolve(spec)  # the problem is built once, here
        prob = prob or resolved.queries[0].problem
        r = run_study(resolved, folder, progress=progress, chunk=chunk)
        runs.append(r)
        df = load_results(folder)
        metas.append(df.attrs["study"])
        print(f"[{spec.name}] {len(df)} colonies, {r.compiles} compile(s) {r.compile_s:.1f} s, "
              f"{time.perf_counter() - t:.1f} s -> {folder}", file=sys.stderr)
        for k, v in BASE.items():
            if k not in df.columns:
                df[k] = v
        df["study"] = spec.name
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    df["deposit_q"] = df["deposit_q"].astype(float)
    for k in ("tau0", "alpha", "beta1", "beta2"):
        df[k] = df[k].astype(float)
    # The same (point, seed) in two studies must be the same run (common random numbers).
    dup = df.duplicated(KEY, keep=False)
    same, pairs = 0, 0
    for _, g in df[dup].groupby(KEY):
        pairs += 1
        a, b = g.iloc[0], g.iloc[1]
        same += int(a["length"] == b["length"] and list(a["n_paths"]) == list(b["n_paths"]))
    df = df.drop_duplicates(KEY, keep="first").reset_index(drop=True)
    return df, runs, metas, (same, pairs), prob


def sel(df, **kw):
    """Rows of one grid point (the thesis preset's values for the axes not named; None: any), by seed."""
    point = {**BASE, **kw}
    m = np.ones(len(df), bool)
    for k, v in point.items():
        if v is not None:
            m &= (df[k] == v).to_numpy()
    return df[m].sort_values("seed").reset_index(drop=True)


def have(df, **kw) -> bool:
    return len(sel(df, **kw)) > 0
