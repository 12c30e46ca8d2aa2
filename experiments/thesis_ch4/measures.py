"""Per-colony measures (trails, settling iteration), the paired and unpaired tests, the best-of-8
bootstrap and the deposit-scale table."""
from __future__ import annotations

import math

import numpy as np

from .specs import BOOT, BOOT_SEED, THESIS, WINDOW, sel


def trails(g) -> np.ndarray:
    return np.stack(g["n_paths"].to_numpy()).astype(np.int64)


def hist(g) -> np.ndarray:
    return np.stack(g["best_history"].to_numpy()).astype(np.float64)


def first_one(P) -> np.ndarray:
    """First iteration (1-based) with a single ant path; n_iters + 1 when never."""
    hit = P <= 1
    return np.where(hit.any(1), hit.argmax(1) + 1, P.shape[1] + 1)


def running_median(P, w=WINDOW) -> np.ndarray:
    h = w // 2
    pad = np.pad(P.astype(np.float64), ((0, 0), (h, h)), mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(pad, w, axis=1)
    return np.median(win, axis=-1)


def settle(P) -> np.ndarray:
    """The iteration from which one trail remains: 1 + the last iteration whose running median
    (WINDOW iterations) of the trail count is >= 2; n_iters + 1 when it never settles."""
    m = running_median(P) >= 2
    last = np.where(m.any(1), P.shape[1] - np.argmax(m[:, ::-1], axis=1), 0)
    return last + 1


def at(P, it) -> np.ndarray:
    """Trail counts at iteration ``it`` (1-based), or the last iteration when the run is shorter."""
    return P[:, min(it, P.shape[1]) - 1]


def same_paths(a, b) -> int:
    return int(sum(list(map(tuple, x)) == list(map(tuple, y)) for x, y in zip(a["waypoints"], b["waypoints"])))


def med(x) -> float:
    return float(np.median(np.asarray(x, np.float64)))


def iqr(x) -> str:
    lo, hi = np.percentile(np.asarray(x, np.float64), [25, 75])
    return f"{lo:.4g}-{hi:.4g}"


def fmt_it(v, n_iters) -> str:
    return f">{n_iters}" if v > n_iters else f"{v:g}"


def sign_test(a, b):
    """Paired: (seeds a > b, seeds a < b, exact two-sided binomial p over the untied)."""
    a, b = np.asarray(a), np.asarray(b)
    up, down = int((a > b).sum()), int((a < b).sum())
    n = up + down
    if n == 0:
        return up, down, 1.0
    probs = np.array([math.comb(n, k) for k in range(n + 1)], np.float64) / 2.0 ** n
    p = float(probs[probs <= probs[up] * (1 + 1e-9)].sum())
    return up, down, min(p, 1.0)


def rank_test(a, b) -> float:
    """Two-sided Mann-Whitney p of two independent groups (normal approximation with the tie
    correction and continuity; the thesis compared single runs)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    x = np.concatenate([a, b])
    n1, n2, n = len(a), len(b), len(a) + len(b)
    vals, inv, counts = np.unique(x, return_inverse=True, return_counts=True)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    ranks = (start + (counts + 1) / 2.0)[inv]          # average ranks, 1-based
    u = ranks[:n1].sum() - n1 * (n1 + 1) / 2.0
    var = n1 * n2 / 12.0 * ((n + 1) - float(np.sum(counts ** 3 - counts)) / (n * (n - 1)))
    if var <= 0:
        return 1.0
    z = (abs(u - n1 * n2 / 2.0) - 0.5) / math.sqrt(var)
    return float(min(1.0, math.erfc(max(z, 0.0) / math.sqrt(2.0))))


def path_length(pts) -> float:
    p = np.asarray(pts, np.float64)
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def bootstrap(df):
    """Best of 8: (groups of 8 distinct seeds at the thesis preset, groups of 8 runs at 8 distinct
    Chapter 4 settings (alpha x beta1 x beta2), each with a random seed); BOOT groups each."""
    lengths = sel(df)["length"].to_numpy()
    n = len(lengths)
    k = min(8, n)
    rng = np.random.default_rng(BOOT_SEED)
    boot = lengths[np.argsort(rng.random((BOOT, n)), axis=1)[:, :k]].min(axis=1)
    pool = [sel(df, alpha=a, beta1=b1, beta2=b2) for a in (1.0, 2.0, 4.0) for b1 in (1.0, 2.0) for b2 in (1.0, 2.0)]
    pool = [g for g in pool if len(g) == n]
    if len(pool) < 8:
        return boot, np.zeros(0)
    M = np.stack([g["length"].to_numpy() for g in pool])  # [settings, seeds]
    rng2 = np.random.default_rng(BOOT_SEED + 1)
    sets = np.argsort(rng2.random((BOOT, len(pool))), axis=1)[:, :8]
    return boot, M[sets, rng2.integers(0, n, size=(BOOT, 8))].min(axis=1)


def share_route(df, route) -> str:
    g = sel(df)
    r = [tuple(map(float, p)) for p in route]
    n = sum([tuple(map(float, p)) for p in w] == r for w in g["waypoints"])
    return str(n)


def pair_prob(s, d) -> float:
    """P(X - Y >= d) for two independent draws of the settling iteration."""
    s = np.asarray(s, np.float64)
    return float((s[:, None] - s[None, :] >= d).mean())


def route_feasible(prob, route) -> bool:
    xy = np.asarray(prob.graph.xy)
    nbr = np.asarray(prob.graph.nbr)
    idx = []
    for p in route:
        hit = np.nonzero(np.all(np.isclose(xy, p), axis=1))[0]
        if not len(hit):
            return False
        idx.append(int(hit[0]))
    return all(b in set(nbr[a].tolist()) for a, b in zip(idx, idx[1:]))


def pick_representative(df, **point) -> int:
    """The seed whose settling iterations at tau0 = 2 and tau0 = 1 (and final length at tau0 = 2)
    are nearest the medians over seeds, at the grid point ``point``."""
    g2, g1 = sel(df, tau0=2.0, **point), sel(df, tau0=1.0, **point)
    s2, s1 = settle(trails(g2)), settle(trails(g1))
    L = g2["length"].to_numpy()
    score = np.abs(s2 - np.median(s2)) + np.abs(s1 - np.median(s1)) + np.abs(L - np.median(L)) / 10.0
    return int(g2["seed"].iloc[int(np.argmin(score))])


def deposit_rows(df, n_iters):
    """Per (variant, Q, tau0): convergence and cost; per (variant, Q): paired tau0 comparison."""
    rows, pairs = [], []
    variants = sorted(set(df["variant"]), key=lambda v: (v != "thesis", v))
    for v in variants:
        for q in sorted(set(df[df["variant"] == v]["deposit_q"])):
            gs = {}
            for t0 in (1.0, 2.0):
                g = sel(df, variant=v, deposit_q=q, tau0=t0)
                if not len(g):
                    continue
                P = trails(g)
                s = settle(P)
                gs[t0] = (g, s, P)
                rows.append(dict(variant=v, deposit_q=q, tau0=t0, seeds=len(g), gap_med=med(g["gap_percent"]),
                                 gap_mean=float(np.mean(g["gap_percent"])), len_mean=float(np.mean(g["length"])),
                                 optimal=float((g["gap_percent"] < 1e-3).mean()), settle_med=med(s),
                                 settle_q1=float(np.percentile(s, 25)), settle_q3=float(np.percentile(s, 75)),
                                 first1_med=med(first_one(P)), one68=float((at(P, 68) == 1).mean()),
                                 multi76=float((at(P, 76) >= 2).mean()), t68=med(at(P, 68)), t76=med(at(P, 76)),
                                 never=float((s > n_iters).mean())))
            if len(gs) == 2:
                (g1, s1, _), (g2, s2, _) = gs[1.0], gs[2.0]
                up, down, p = sign_test(s1, s2)
                pairs.append(dict(variant=v, deposit_q=q, seeds=len(g1), same=same_paths(g1, g2), later1=up, later2=down,
                                  p=p, p_indep=rank_test(s1, s2), s1=med(s1), s2=med(s2)))
    return rows, pairs


def scale_checks(df):
    """(tau0 = 2, Q = 2q) against (tau0 = 1, Q = q): [(variant, q, same paths, seeds)]."""
    out = []
    for v in sorted(set(df["variant"])):
        qs = set(df[df["variant"] == v]["deposit_q"])
        for q in sorted(qs):
            if q > 1 and 2 * q in qs or (q == 1.0 and 2.0 in qs):
                a, b = sel(df, variant=v, deposit_q=q, tau0=1.0), sel(df, variant=v, deposit_q=2 * q, tau0=2.0)
                if len(a) and len(a) == len(b):
                    out.append((v, q, same_paths(a, b), len(a)))
    return out


def thesis_readings(pairs):
    """The thesis-order readings (Q) where tau0 = 1 settles significantly later than tau0 = 2
    (paired sign test p < 0.05), and the one whose medians are closest to the thesis's 76 / 68."""
    found = [pr for pr in pairs if pr["variant"] == "thesis" and pr["p"] < 0.05 and pr["later1"] > pr["later2"]]
    closest = min(found, key=lambda pr: abs(pr["s2"] - THESIS["e1_one_trail"]) + abs(pr["s1"] - THESIS["e2_two_trails"]),
                  default=None)
    return found, closest


def verdict(ok) -> str:
    return {True: "**holds**", False: "**does not hold**", None: "**partly**"}[ok]


def single_run(value, samples, lower_is_thesis=True) -> str:
    """Where one reported number falls among the seeds: typical (inside the IQR), possible (5-95 %)
    or not. Its percentile is the share of seeds at or below it."""
    x = np.asarray(samples, np.float64)
    pct = float((x <= value + 1e-3).mean())
    lo, hi = float((x < value - 1e-3).mean()), pct   # ties span [lo, hi]
    if hi >= 0.25 and lo <= 0.75:
        return f"{verdict(True)}: a typical run ({pct:.0%} of seeds at or below it)"
    if hi >= 0.05 and lo <= 0.95:
        return f"{verdict(None)}: possible, not typical ({pct:.0%} of seeds at or below it)"
    return f"{verdict(False)}: {pct:.0%} of seeds at or below it"
