"""The claims of Chapter 4, one function each: ``claim(ctx) -> (summary row or None, detail lines)``.

A summary row is (claim, thesis, here, verdict), a row of the report's claims table; the detail
lines are the report section that backs it ([] when the claim has none of its own). ``Context``
holds what several claims share (the study frame, the experiments' groups, the deposit table,
the reruns); :func:`context` builds it once.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .measures import (
    at,
    bootstrap,
    deposit_rows,
    first_one,
    fmt_it,
    iqr,
    med,
    same_paths,
    settle,
    sign_test,
    single_run,
    thesis_readings,
    trails,
    verdict,
)
from .specs import THESIS, have, sel


@dataclasses.dataclass
class Context:
    df: object          # the studies' rows (pandas), one per (setting, seed)
    prob: object        # the built-in map's problem
    opt_len: float      # its exact lattice optimum, px
    tvb: dict           # {Q: rerun_point(...)} of the thesis order at tau0 = 1
    n_iters: int
    e1: object          # alpha 2, tau0 2 (Q = 1, beta 1): the rows, by seed
    e2: object          # alpha 2, tau0 1: the thesis preset
    P1: np.ndarray      # their trail counts per iteration
    P2: np.ndarray
    s1: np.ndarray      # their settling iterations
    s2: np.ndarray
    ident: int          # seeds where tau0 2 and tau0 1 give the same best path
    b21: object         # beta1 2, beta2 1
    b12: object         # beta1 1, beta2 2
    rows: list          # deposit_rows: per (variant, Q, tau0)
    pairs: list         # deposit_rows: per (variant, Q), tau0 1 against 2
    found: list         # thesis_readings: the Q where tau0 1 settles significantly later
    show: dict | None   # the one closest to the thesis's numbers
    found_qs: str
    boot: np.ndarray    # best of 8 seeds at the thesis preset (bootstrap)
    boot_pool: np.ndarray  # best of 8 runs over the Chapter 4 settings


def context(df, prob, opt_len, tvb) -> Context:
    n_iters = int(df["n_iters"].iloc[0])
    e1, e2 = sel(df, tau0=2.0), sel(df, tau0=1.0)
    P1, P2 = trails(e1), trails(e2)
    rows, pairs = deposit_rows(df, n_iters)
    found, show = thesis_readings(pairs)
    boot, boot_pool = bootstrap(df)
    return Context(df=df, prob=prob, opt_len=opt_len, tvb=tvb, n_iters=n_iters, e1=e1, e2=e2, P1=P1, P2=P2,
                   s1=settle(P1), s2=settle(P2), ident=same_paths(e1, e2),
                   b21=sel(df, beta1=2.0, beta2=1.0), b12=sel(df, beta1=1.0, beta2=2.0), rows=rows, pairs=pairs,
                   found=found, show=show, found_qs=", ".join(f"{pr['deposit_q']:g}" for pr in found),
                   boot=boot, boot_pool=boot_pool)


def c1_best_path(c: Context):
    """alpha 2, tau0 2: the best path 392.56 px; details: the alpha = 2 experiments' table."""
    from . import details

    lens1 = c.e1["length"].to_numpy()
    share = float((lens1 <= THESIS["e1_best"] + 1e-3).mean())
    pct = np.percentile(lens1, [10, 90])
    row = ("alpha 2, tau0 2, beta 1: best path 392.5603 px", "392.56 px (one run)",
           f"median {med(lens1):.2f} px (IQR {iqr(lens1)}), 10-90 % {pct[0]:.2f}-{pct[1]:.2f}; "
           f"{share:.0%} of seeds end at <= 392.56", single_run(THESIS["e1_best"], lens1))
    return row, details.alpha2_tau0(c)


def c2_one_trail(c: Context):
    """tau0 2: one trail by iteration 68."""
    n_iters, tvb = c.n_iters, c.tvb
    one68 = float((at(c.P1, 68) == 1).mean())
    ok2 = bool(med(c.s1) <= min(THESIS["e1_one_trail"], n_iters))
    row = ("tau0 2: converged to one trail (a local optimum) by iteration 68", "one trail at it 68",
           f"one trail from it {fmt_it(med(c.s1), n_iters)} (median; IQR {iqr(c.s1)}), first single-path iteration "
           f"{fmt_it(med(first_one(c.P1)), n_iters)} (median); {one68:.0%} of seeds have one path at it 68",
           verdict(True if ok2 else None if one68 >= 0.5 else False)
           + (f" as a count of ant paths, but the trail reaches the goal in only {tvb[1.0]['walk_reaches_goal']} "
              f"of {tvb[1.0]['seeds']} seeds (tau0 = 1, the same runs)"
              if tvb[1.0]["walk_reaches_goal"] < tvb[1.0]["seeds"] / 2 else ""))
    return row, []


def c3_tau0(c: Context):
    """tau0 1: two trails until 76, so tau0 affects convergence; details: the deposit section."""
    from . import details

    n_iters, show = c.n_iters, c.show
    multi76 = float((at(c.P2, 76) >= 2).mean())
    up, down, p = sign_test(c.s2, c.s1)
    row = ("tau0 1: two trails survive until iteration 76, so tau0 affects convergence",
           "2 trails until it 76 (vs one at 68 with tau0 2)",
           f"one trail from it {fmt_it(med(c.s2), n_iters)} (median; IQR {iqr(c.s2)}); {multi76:.0%} of seeds have >= 2 "
           f"paths at it 76; tau0 1 and tau0 2 give the same best path in {c.ident} of {len(c.e1)} seeds and "
           f"settle later in {up} / earlier in {down} (sign test p = {p:.2g})",
           (verdict(True) if p < 0.05 and up > down else verdict(None) if up > down else verdict(False))
           + " with the literal Q = 1 (tau0 only scales the table); "
           + (f"it appears with the thesis update order at Q = {c.found_qs} (Q / L ~ tau0), "
              f"closest to the thesis at Q = {show['deposit_q']:g}: one trail from it {fmt_it(show['s2'], n_iters)} "
              f"(tau0 2) vs {fmt_it(show['s1'], n_iters)} (tau0 1), tau0 1 later in {show['later1']} of "
              f"{show['seeds']} seeds"
              if show else "no reading tried shows it") + " (deposit section)")
    return row, details.deposit(c)


def c4_strongest_trail(c: Context):
    """The strongest trail is not necessarily the shortest path (Figure 4.1); details: do the ants
    reach the goal?"""
    from . import details

    r0 = c.tvb[1.0]
    n0 = r0["seeds"]
    late0 = float(r0["arrived"][:, -10:].mean())
    row = ("the trail with the most pheromone is not necessarily the shortest path (Figure 4.1)",
           "one trail left, not the best path",
           f"at Q = 1 the final exploitation walk (argmax tau^alpha eta from the start, what an ant does with "
           f"probability q0) is the best path found in {r0['walk_is_best']} of {n0} seeds and reaches the goal "
           f"in {r0['walk_reaches_goal']}; {late0:.1%} of the ants reach the goal in the last 10 iterations "
           f"(see 'Do the ants reach the goal?')",
           verdict(r0["walk_is_best"] < n0 / 2) + (f": the one trail left is a dead end in "
                                                    f"{n0 - r0['walk_reaches_goal']} of {n0} seeds"
                                                    if r0["walk_reaches_goal"] < n0 / 2 else ""))
    return row, details.goal_reach(c)


def c5_last_improvement(c: Context):
    """tau0 1: the best cost stops falling after iteration 7."""
    bi2 = c.e2["best_iteration"].to_numpy()
    row = ("tau0 1: the best cost stops falling after iteration 7", "last improvement at it 7",
           f"last improvement at it {med(bi2):g} (median; IQR {iqr(bi2)}); {(bi2 <= 7).mean():.0%} of seeds "
           f"by it 7", single_run(THESIS["e2_last_improvement"], bi2))
    return row, []


def c6_beta(c: Context):
    """beta1 2 / beta2 1 stops improving at 10, beta1 1 / beta2 2 at 30; details: the beta table.
    (None, []) when the study has no beta axis."""
    from . import details

    b21, b12 = c.b21, c.b12
    if not (len(b21) and len(b12)):
        return None, []
    x, y = b21["best_iteration"].to_numpy(), b12["best_iteration"].to_numpy()
    up5, down5, p5 = sign_test(y, x)
    ok5 = med(y) > med(x) and p5 < 0.05
    row = ("beta1 2 / beta2 1 stops improving after it 10; beta1 1 / beta2 2 keeps improving until it 30",
           "it 10 vs it 30",
           f"last improvement it {med(x):g} (IQR {iqr(x)}) vs it {med(y):g} (IQR {iqr(y)}); the second later in "
           f"{up5}, earlier in {down5} seeds (sign test p = {p5:.2g}); median gaps "
           f"{med(b21['gap_percent']):.2f} % vs {med(b12['gap_percent']):.2f} %",
           verdict(True) if ok5 and med(y) >= 2 * med(x) else verdict(None) + ": same direction, smaller"
           if ok5 else verdict(False) + f": no significant difference (p = {p5:.2g})")
    return row, details.beta(c)


def c7_best_of_8(c: Context):
    """Best of 8 runs (Table 4-2) 363.27 px; details: the bootstrap table and reference lengths."""
    from . import details

    boot, boot_pool, opt_len = c.boot, c.boot_pool, c.opt_len
    p_best8 = float((boot <= THESIS["best_of_8"] + 1e-3).mean())
    row = ("best of 8 runs (Table 4-2): 363.2724 px", "363.27 px",
           f"best of 8 seeds: median {med(boot):.2f} px (IQR {iqr(boot)}, 5-95 % "
           f"{np.percentile(boot, 5):.2f}-{np.percentile(boot, 95):.2f}); P(<= 363.27) = {p_best8:.0%}; "
           f"P(= optimum {opt_len:.2f}) = {(boot <= opt_len + 1e-3).mean():.0%}"
           + (f"; over the Chapter 4 settings: median {med(boot_pool):.2f} px, P(<= 363.27) = "
              f"{(boot_pool <= THESIS['best_of_8'] + 1e-3).mean():.0%}" if len(boot_pool) else ""),
           single_run(THESIS["best_of_8"], boot))
    return row, details.best_of_8(c)


def c8_local_optima(c: Context):
    """The colony converges early to local optima (conclusion 5.1)."""
    gap = c.e2["gap_percent"].to_numpy()
    bi2 = c.e2["best_iteration"].to_numpy()
    above = float((gap > 1e-3).mean())
    final1 = float((at(c.P2, c.n_iters) <= 1).mean())
    row = ("the colony converges early to local optima (conclusion 5.1)", "0.209 px above the hand plan",
           f"{above:.0%} of seeds end above the lattice optimum (median gap {med(gap):.2f} %), last improvement "
           f"at it {med(bi2):g} (median), {final1:.0%} end on a single path", verdict(above >= 0.5))
    return row, []


def c9_alpha(c: Context):
    """A large alpha converges fast but not to the optimum (conclusion 5.1); details: the alpha
    table. (None, []) when the study lacks alpha 1, 2 or 4."""
    from . import details

    df, n_iters = c.df, c.n_iters
    if not all(have(df, alpha=a) for a in (1.0, 2.0, 4.0)):
        return None, []
    ga = {a: sel(df, alpha=a) for a in (1.0, 2.0, 4.0)}
    sa = {a: settle(trails(g)) for a, g in ga.items()}
    fa = {a: first_one(trails(g)) for a, g in ga.items()}
    gp = {a: g["gap_percent"].to_numpy() for a, g in ga.items()}
    faster = med(fa[4.0]) <= med(fa[2.0]) <= med(fa[1.0])
    worse = med(gp[4.0]) >= med(gp[1.0]) and (gp[4.0] < 1e-3).mean() <= (gp[1.0] < 1e-3).mean()
    row = ("a large alpha converges fast but not to the optimum (conclusion 5.1)", "qualitative",
           "alpha 1 / 2 / 4: first single-path it " + " / ".join(fmt_it(med(fa[a]), n_iters) for a in ga)
           + ", one trail from it " + " / ".join(fmt_it(med(sa[a]), n_iters) for a in ga)
           + ", median gap " + " / ".join(f"{med(gp[a]):.2f}" for a in ga) + " %, optimum reached "
           + " / ".join(f"{(gp[a] < 1e-3).mean():.0%}" for a in ga),
           verdict(True if faster and worse else None if faster or worse else False))
    return row, details.alpha(c)


#: In the claims table's order.
CLAIMS = (c1_best_path, c2_one_trail, c3_tau0, c4_strongest_trail, c5_last_improvement, c6_beta, c7_best_of_8,
          c8_local_optima, c9_alpha)
