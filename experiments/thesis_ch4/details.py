"""The report's detail sections, one function per section: ``section(ctx) -> lines``.

Each backs a claim of :mod:`claims` (which calls it); ``ctx`` is a :class:`claims.Context`.
"""
from __future__ import annotations

import math

import numpy as np

from .measures import (
    at,
    first_one,
    fmt_it,
    iqr,
    med,
    pair_prob,
    path_length,
    route_feasible,
    scale_checks,
    settle,
    share_route,
    trails,
)
from .specs import BOOT, BOOT_SEED, HAND_PLAN, Q_LINE, THESIS, THESIS_ROUTE, have, sel


def goal_reach(c) -> list[str]:
    """Do the ants reach the goal? (claim 4): the reruns' share of arriving ants and the final walk."""
    L = []
    w = L.append
    df, tvb, n_iters = c.df, c.tvb, c.n_iters
    r0 = c.tvb[1.0]
    n0 = r0["seeds"]
    w("## Do the ants reach the goal?")
    w("")
    w("A study row keeps the best cost and the distinct ant paths per iteration, not the share of ants that reach "
      "the goal (`IterationMetrics.arrived`), so every seed of the thesis update order at tau0 = 1 and each Q was "
      "rerun with `colony.init` + `colony.run` (the reruns reproduce the study's final lengths in "
      f"{sum(v['reproduced'] for v in tvb.values())} of {sum(v['seeds'] for v in tvb.values())} colonies). "
      "'Walk' = the exploitation walk on the final table (argmax tau^alpha eta from the start, the goal taken "
      "when in reach), i.e. the trail the colony is left with.")
    w("")
    its = [i for i in (1, 10, 20, 50, n_iters) if i <= n_iters]
    w("| Q | ants reaching the goal at it " + " / ".join(map(str, its)) + " (mean over seeds) | seeds with no "
      "arrival in the last 10 its | walk reaches the goal | walk = best path found | last improvement (median) |")
    w("|---|---|---|---|---|---|")
    for q, v in tvb.items():
        A = v["arrived"]
        w(f"| {q:g} | " + " / ".join(f"{A[:, i - 1].mean():.0%}" for i in its)
          + f" | {int((A[:, -10:].max(axis=1) == 0).sum())} / {v['seeds']} | {v['walk_reaches_goal']} / {v['seeds']} | "
          f"{v['walk_is_best']} / {v['seeds']} | {med(sel(df, deposit_q=q)['best_iteration']):g} |")
    w("")
    A0 = tvb[1.0]["arrived"]
    w(f"With the literal deposit the deposit cannot mark the paths that arrive, so the colony reinforces whatever "
      f"the ants walk: {A0[:, 0].mean():.0%} of the ants reach the goal in the first iteration and "
      f"{A0[:, -10:].mean():.1%} in the last ten; the single trail the colony settles on "
      f"{'is a dead end (10 waypoints that never reach the goal) in ' + str(n0 - r0['walk_reaches_goal']) + ' of ' + str(n0) + ' seeds' if r0['walk_reaches_goal'] < n0 else 'reaches the goal'}, "
      "and the best path is whatever the few early arrivals found (hence the early last improvement). "
      "'Trails remaining' therefore counts dead trails too; a larger Q turns the deposit into the guide.")
    w("")
    return L


def alpha2_tau0(c) -> list[str]:
    """alpha = 2 with tau0 = 2 and tau0 = 1 (claims 1-3; Figures 4.1-4.3)."""
    L = []
    w = L.append
    df, n_iters, e1, e2, P1, P2, s1, s2, ident = c.df, c.n_iters, c.e1, c.e2, c.P1, c.P2, c.s1, c.s2, c.ident
    w("## alpha = 2 with tau0 = 2 and tau0 = 1 (Figures 4.1-4.3)")
    w("")
    w("| setting | seeds | median length (px) | IQR | gap % (median) | last improvement (median) | first single path | "
      "one trail from (median, IQR) | one path at it 68 | >= 2 paths at it 76 |")
    w("|---|---|---|---|---|---|---|---|---|---|")
    for name, g, P, s in (("alpha 2, tau0 2, beta 1", e1, P1, s1), ("alpha 2, tau0 1, beta 1", e2, P2, s2)):
        w(f"| {name} | {len(g)} | {med(g['length']):.2f} | {iqr(g['length'])} | {med(g['gap_percent']):.2f} | "
          f"{med(g['best_iteration']):g} | {fmt_it(med(first_one(P)), n_iters)} | {fmt_it(med(s), n_iters)} ({iqr(s)}) | "
          f"{(at(P, 68) == 1).mean():.0%} | {(at(P, 76) >= 2).mean():.0%} |")
    w("")
    vc = e2["length"].round(2).value_counts()
    w("Final lengths at the thesis preset (tau0 = 1), most common first: " + ", ".join(
        f"{v:.2f} px x {c}" for v, c in vc.head(6).items()) + f" ({len(vc)} distinct). The thesis route "
      f"{THESIS_ROUTE} is {path_length(THESIS_ROUTE):.4f} px; {share_route(df, THESIS_ROUTE)} of the "
      f"{len(e2)} seeds end on it.")
    w("")
    w(f"tau0 = 1 and tau0 = 2 give the same best path in **{ident} of {len(e1)}** seeds at Q = 1 (the deposit "
      f"rho (c1 + c2) Q / L = {0.05 / med(e2['length']):.1e} per iteration, {0.05 / med(e2['length']):.0e} of tau0 = 1, "
      f"with the steady level Q / L = {1 / med(e2['length']):.4f}; evaporation and the local update are linear in "
      f"(tau, tau0), so tau0 only scales the table). A difference of 8 iterations between two single runs is "
      f"ordinary seed-to-seed spread here: the settling iteration's IQR is {iqr(s2)} at either tau0, and two "
      f"independent seeds differ by >= 8 iterations in the thesis's direction with probability "
      f"{pair_prob(s2, 8):.0%}.")
    w("")
    return L


def beta(c) -> list[str]:
    """beta1 = 2, beta2 = 1 against beta1 = 1, beta2 = 2 (claim 6); [] without a beta axis."""
    L = []
    w = L.append
    df, n_iters, e2, b21, b12 = c.df, c.n_iters, c.e2, c.b21, c.b12
    if len(b21) and len(b12):
        w("## beta1 = 2, beta2 = 1 vs beta1 = 1, beta2 = 2 (tau0 = 1; Figures 4.4, 4.5)")
        w("")
        w("| setting | median length | gap % | last improvement (median, IQR) | share improving after it 10 | after it 30 | "
          "one trail from |")
        w("|---|---|---|---|---|---|---|")
        for name, g in (("beta1 2, beta2 1", b21), ("beta1 1, beta2 2", b12), ("beta1 1, beta2 1", e2),
                        ("beta1 2, beta2 2", sel(df, beta1=2.0, beta2=2.0))):
            if not len(g):
                continue
            bi = g["best_iteration"].to_numpy()
            w(f"| {name} | {med(g['length']):.2f} | {med(g['gap_percent']):.2f} | {med(bi):g} ({iqr(bi)}) | "
              f"{(bi > 10).mean():.0%} | {(bi > 30).mean():.0%} | {fmt_it(med(settle(trails(g))), n_iters)} |")
        w("")
    return L


def alpha(c) -> list[str]:
    """alpha 1, 2, 4 (claim 9); [] without them."""
    L = []
    w = L.append
    df, n_iters = c.df, c.n_iters
    if all(have(df, alpha=a) for a in (1.0, 2.0, 4.0)):
        w("## alpha (tau0 = 1, beta 1; conclusion: large alpha converges fast, not to the optimum)")
        w("")
        w("| alpha | median length | gap % (median) | optimum reached | last improvement | first single path | one trail from |")
        w("|---|---|---|---|---|---|---|")
        for a in (1.0, 2.0, 4.0):
            g = sel(df, alpha=a)
            P = trails(g)
            w(f"| {a:g} | {med(g['length']):.2f} | {med(g['gap_percent']):.2f} | {(g['gap_percent'] < 1e-3).mean():.0%} | "
              f"{med(g['best_iteration']):g} | {fmt_it(med(first_one(P)), n_iters)} | {fmt_it(med(settle(P)), n_iters)} |")
        w("")
    return L


def deposit(c) -> list[str]:
    """The deposit scale Q and the update order: where tau0 changes the convergence (claim 3)."""
    L = []
    w = L.append
    df, n_iters, rows, pairs = c.df, c.n_iters, c.rows, c.pairs
    checks = scale_checks(df)
    L_med = med(c.e2["length"])
    w("## Deposit scale Q and update order: where does tau0 change the convergence?")
    w("")
    w("Each update is linear in (tau, tau0, Q) and a choice depends only on ratios of tau in a row, so a run "
      "depends on Q / tau0 alone; tau0 = 2 at Q is the tau0 = 1 run at Q / 2. Checks, (tau0 = 2, Q = 2q) against "
      "(tau0 = 1, Q = q), same best path: " + (", ".join(f"{v} q = {q:g}: {s} / {n}" for v, q, s, n in checks) or "-")
      + " (mathematically the same run: a difference is float32 rounding of log tau that flips a roulette draw; "
      "it spreads further in the acs1997 order, whose ants keep exploring to the end). Q = "
      f"{Q_LINE:.2f} is the straight start-goal line (NOTES.md section 3's example of a length scale); the median "
      f"final path is L = {L_med:.1f} px, so Q / L = tau0 = 1 at Q ~ {L_med:.0f}.")
    w("")
    w("| update | Q | tau0 | gap % (median / mean) | optimum | first single path | one trail from (median, IQR) | "
      "never one trail | one path at it 68 | >= 2 paths at it 76 |")
    w("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        w(f"| {r['variant']} | {r['deposit_q']:g} | {r['tau0']:g} | {r['gap_med']:.2f} / {r['gap_mean']:.2f} | "
          f"{r['optimal']:.0%} | {fmt_it(r['first1_med'], n_iters)} | {fmt_it(r['settle_med'], n_iters)} "
          f"({r['settle_q1']:g}-{r['settle_q3']:g}) | {r['never']:.0%} | {r['one68']:.0%} | {r['multi76']:.0%} |")
    w("")
    w("Paired by seed (common random numbers), tau0 = 1 against tau0 = 2 at the same Q. The thesis's finding is "
      "tau0 = 1 settling *later* (two trails until 76 against one from 68); 'yes' = significantly later (sign "
      "test p < 0.05) with medians near the thesis's (tau0 2 by ~80, tau0 1 at 70 or later).")
    w("")
    w("| update | Q | same best path | tau0 1 later | tau0 1 earlier | sign test p | independent-groups p | "
      "median one trail from: tau0 1 / tau0 2 | thesis pattern |")
    w("|---|---|---|---|---|---|---|---|---|")
    yes, reverse = [], []
    for pr in pairs:
        sig = pr["p"] < 0.05 and pr["later1"] > pr["later2"]
        near = pr["s2"] <= 80 and pr["s1"] >= 70 and pr["s1"] > pr["s2"]
        mark = "yes" if sig and near else "direction only" if sig else "no"
        if sig and near:
            yes.append(pr)
        if pr["p"] < 0.05 and pr["later2"] > pr["later1"]:
            reverse.append(pr)
        w(f"| {pr['variant']} | {pr['deposit_q']:g} | {pr['same']} / {pr['seeds']} | {pr['later1']} | {pr['later2']} | "
          f"{pr['p']:.2g} | {pr['p_indep']:.2g} | {fmt_it(pr['s1'], n_iters)} / {fmt_it(pr['s2'], n_iters)} | {mark} |")
    w("")
    L += deposit_reading(c, yes, reverse)
    return L


def deposit_reading(c, yes, reverse) -> list[str]:
    """The deposit section's conclusion: the reading (Q) under which the thesis's tau0 finding
    appears, if any; and the acs1997 order's behaviour. ``yes``, ``reverse``: the pairs that match
    the thesis's numbers, and those where tau0 = 1 settles significantly earlier."""
    L = []
    w = L.append
    tvb, n_iters, rows, pairs, found, show = c.tvb, c.n_iters, c.rows, c.pairs, c.found, c.show
    found_qs = c.found_qs
    L_med = med(c.e2["length"])
    if found:
        closest = show
        qs = [pr["deposit_q"] for pr in found]
        w(f"**Reading under which the finding appears:** the thesis update order (evaporate every edge, then "
          f"deposit on the iteration-best and global-best paths) with a deposit scale Q in "
          f"{{{found_qs}}}, i.e. Q / L = {min(qs) / L_med:.2f}-{max(qs) / L_med:.2f} with L the median path: the "
          f"best trail's steady pheromone Q / L is of the order of tau0. There tau0 = 1 settles significantly later "
          f"than tau0 = 2 (paired by seed). Closest to the thesis's 76 vs 68: Q = {closest['deposit_q']:g}, one trail "
          f"from it {fmt_it(closest['s1'], n_iters)} (tau0 1) vs {fmt_it(closest['s2'], n_iters)} (tau0 2), tau0 1 "
          f"later in {closest['later1']} and earlier in {closest['later2']} of {closest['seeds']} seeds (sign test "
          f"p = {closest['p']:.2g}; as two independent groups p = {closest['p_indep']:.2g}). "
          + ("Readings that also match the thesis's numbers: " + ", ".join(f"Q = {pr['deposit_q']:g}" for pr in yes)
             + ". " if yes else "None of them matches the thesis's numbers as well as its direction. ")
          + ("With a larger deposit the effect reverses (tau0 = 1 settles significantly earlier) at Q = "
             + ", ".join(f"{pr['deposit_q']:g}" for pr in reverse) + ": " if reverse else "")
          + "the settling iteration rises with Q / tau0 up to about Q / L ~ 1 and falls beyond it (see "
          "`thesis_ch4_deposit.png`), so halving Q / tau0 (tau0 = 2) delays convergence on one side and hastens "
          "it on the other. A reading of this kind (for example Q = the straight line or the path length, "
          "cost normalised by a length scale) reproduces the thesis's observation; the literal 1 / L does not. "
          + ("Caveat: in this range the trail the colony settles on still rarely reaches the goal (final "
             "exploitation walk reaches it in " + ", ".join(
                 f"{tvb[q]['walk_reaches_goal']} / {tvb[q]['seeds']} at Q = {q:g}" for q in qs if q in tvb)
             + "); where it does (Q >= 1024: " + ", ".join(
                 f"{tvb[q]['walk_reaches_goal']} / {tvb[q]['seeds']}" for q in tvb if q >= 1024)
             + ") tau0 = 1 settles earlier, not later. So the thesis's tau0 observation is reproduced as a count "
             "of ant paths, in a regime where most settled trails are dead ends."
             if any(q in tvb for q in qs) else ""))
    else:
        w("**No reading tried reproduces the finding**: at no Q does tau0 = 1 settle significantly later than "
          "tau0 = 2 with the thesis update order when paired by seed (sign test p < 0.05).")
    w("")
    acs = [r for r in rows if r["variant"] == "acs1997"]
    if acs:
        nev = [r["never"] for r in acs]
        sig_acs = [pr for pr in pairs if pr["variant"] == "acs1997" and pr["p"] < 0.05]
        w(f"With the `acs1997` order (the global update touches only the best-so-far edges, nothing else "
          f"evaporates, and the local update pulls every crossed edge back to tau0) {min(nev):.0%}-{max(nev):.0%} of "
          f"the seeds never settle on one trail within {n_iters} iterations at the Q tried, and tau0 = 1 against 2 "
          f"differs significantly at " + (", ".join(f"Q = {pr['deposit_q']:g}" for pr in sig_acs) or "no Q")
          + ". The `mmas` variant was not tried: it has no local update (the one place tau0 acts after the start) "
          "and clamps the table to [tau_min, tau_max] from the first iteration.")
        w("")
    return L


def best_of_8(c) -> list[str]:
    """Best of 8 runs (Table 4-2; claim 7): the bootstrap and the reference lengths."""
    L = []
    w = L.append
    prob, opt_len, boot, boot_pool = c.prob, c.opt_len, c.boot, c.boot_pool
    base_len = c.e2["length"].to_numpy()
    n = len(base_len)
    disjoint = [float(base_len[i:i + 8].min()) for i in range(0, n - 7, 8)]
    w("## Best of 8 runs (Table 4-2)")
    w("")
    w(f"Bootstrap: {BOOT} groups of 8 distinct seeds out of {n} at the thesis preset (alpha 2, tau0 1, beta 1), "
      f"numpy `default_rng({BOOT_SEED})`; and groups of 8 runs each at a different Chapter 4 setting "
      f"(alpha {{1, 2, 4}} x beta1 {{1, 2}} x beta2 {{1, 2}}; Table 4-2 is the best over 8 experiments with different "
      f"parameters), `default_rng({BOOT_SEED + 1})`.")
    w("")
    w("| | median | IQR | 5-95 % | P(<= thesis 363.2724) | P(<= hand plan 363.0634) | P(= optimum) |")
    w("|---|---|---|---|---|---|---|")
    for name, b in (("thesis preset", boot), ("Chapter 4 settings", boot_pool)):
        if len(b):
            w(f"| {name} | {med(b):.2f} | {iqr(b)} | {np.percentile(b, 5):.2f}-{np.percentile(b, 95):.2f} | "
              f"{(b <= THESIS['best_of_8'] + 1e-3).mean():.1%} | {(b <= THESIS['hand'] + 1e-3).mean():.1%} | "
              f"{(b <= opt_len + 1e-3).mean():.1%} |")
    w("")
    w(f"The {len(disjoint)} disjoint groups of 8 seeds (0-7, 8-15, ...): "
      + (", ".join(f"{d:.2f}" for d in disjoint) + " px." if disjoint else "none (fewer than 8 seeds)."))
    w("")
    hand_ok = route_feasible(prob, HAND_PLAN)
    w(f"Reference lengths: thesis best of 8 {THESIS['best_of_8']} px (route {THESIS_ROUTE}, {path_length(THESIS_ROUTE):.4f} px "
      f"recomputed, {'a feasible move sequence' if route_feasible(prob, THESIS_ROUTE) else 'NOT a feasible move sequence'} "
      f"on this lattice); hand plan {THESIS['hand']} px ({path_length(HAND_PLAN):.4f} recomputed; its hop "
      f"(80, 60) -> (100, 240) is {math.hypot(20, 180):.1f} px, longer than the 150 px reach radius, so it is "
      f"{'a feasible' if hand_ok else 'not a'} move sequence here); exact lattice optimum of this map "
      f"{opt_len:.4f} px ({(THESIS['best_of_8'] / opt_len - 1) * 100:.2f} % below the thesis's best; the maps differ).")
    w("")
    return L
