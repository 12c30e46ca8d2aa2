"""The report: its head, the key findings, the claims table, the detail sections (from
:mod:`claims`), the figures list; and the Headline table of the results page."""
from __future__ import annotations

import functools
import math
import re

import numpy as np

from . import claims as C
from .measures import fmt_it, med
from .specs import BASE, BOOT, Q_LINE, THESIS, WINDOW, sel


def intro(c: C.Context, args, meta_lines) -> list[str]:
    n_iters, S = c.n_iters, len(sel(c.df))
    lines = [
        "# Chapter 4 of the thesis over seeds",
        "",
        f"Built-in map (a reconstruction: the thesis's own map is not public), start (50, 50), goal (250, 250), "
        f"spacing 10, radius 150, robot radius 10 px; `thesis` preset (10 ants, {n_iters} iterations, rho = xi = 0.05, "
        f"q0 = 0.9, c1 = c2 = 0.5, literal deposit Q = 1, cap 10 waypoints); {S} seeds per setting "
        f"(seeds 0..{S - 1}, common random numbers: seed k is `fuzzy-acs plan --preset thesis --seed k` with the same "
        f"values). Exact lattice optimum: **{c.opt_len:.4f} px**. Trails = distinct ant paths in an iteration "
        f"(`n_paths`); 'one trail from iteration T' = T is 1 + the last iteration whose {WINDOW}-iteration running "
        f"median of the trail count is >= 2 (an isolated exploring ant is not a trail); the thesis's figures draw the "
        f"ants' paths of the last 20 iterations. Made by `python experiments/thesis_ch4"
        f"{' --small' if args.small else ''}{'' if args.seeds == 64 else f' --seeds {args.seeds}'}"
        f"{'' if args.iters is None else f' --iters {args.iters}'}`.",
        "",
        meta_lines,
        "",
    ]
    if args.small:
        lines += ["**Smoke run (`--small`): few seeds and iterations; the numbers below mean nothing.**", ""]
    return lines


def key_findings(c: C.Context) -> list[str]:
    df, tvb, n_iters, show, boot, opt_len = c.df, c.tvb, c.n_iters, c.show, c.boot, c.opt_len
    bi2 = c.e2["best_iteration"].to_numpy()
    allmin = df.loc[df["length"].idxmin()]
    L = ["## Key findings", ""]
    L.append(f"1. **tau0 is inert with the literal deposit.** tau0 = 1 and tau0 = 2 give the same best path in "
             f"{c.ident} of {len(c.e1)} seeds (Q = 1): every update is linear in (tau, tau0, Q), so a run depends only "
             f"on Q / tau0, and with Q = 1 the deposit is ~1e-4 of tau0.")
    L.append(f"2. **With Q = 1 the colony settles on a dead trail.** {tvb[1.0]['arrived'][:, 0].mean():.0%} of the ants "
             f"reach the goal in the first iteration, {tvb[1.0]['arrived'][:, -10:].mean():.1%} in the last ten; the one "
             f"trail left (median from it {fmt_it(med(c.s2), n_iters)}) reaches the goal in "
             f"{tvb[1.0]['walk_reaches_goal']} of {tvb[1.0]['seeds']} seeds. The best path is what the few early "
             f"arrivals found (last improvement at it {med(bi2):g}, median).")
    if show:
        L.append(f"3. **The thesis's tau0 finding appears with Q / L ~ tau0** (thesis update order, Q in "
                 f"{{{c.found_qs}}}): closest at Q = {show['deposit_q']:g}"
                 + (" (the straight start-goal line)" if abs(show['deposit_q'] - Q_LINE) < 1e-6 else "")
                 + f", one trail from it {fmt_it(show['s2'], n_iters)} at tau0 = 2 vs {fmt_it(show['s1'], n_iters)} at "
                 f"tau0 = 1 (thesis 68 vs 76; tau0 1 later in {show['later1']}, earlier in {show['later2']} of "
                 f"{show['seeds']} seeds, sign test p = {show['p']:.1g}). There too the settled trail is mostly a dead "
                 f"end; with a deposit large enough for the ants to converge onto arriving paths (Q >= 1024) tau0 = 1 "
                 f"settles earlier instead.")
    else:
        L.append("3. **No deposit scale or update order tried reproduces the thesis's tau0 finding.**")
    L.append(f"4. **Best of 8:** median {med(boot):.2f} px over {BOOT} bootstrap groups (5-95 % "
             f"{np.percentile(boot, 5):.2f}-{np.percentile(boot, 95):.2f}); the thesis's 363.27 px is reached by "
             f"{(boot <= THESIS['best_of_8'] + 1e-3).mean():.0%} of the groups; the best of all {len(df)} colonies of "
             f"every setting is {allmin['length']:.2f} px ({allmin['length'] - opt_len:.2f} px above the lattice "
             f"optimum {opt_len:.2f} px; "
             + ", ".join(f"{k} {allmin[k]:g}" if k != "variant" else f"{allmin[k]}" for k in BASE)
             + f", seed {allmin['seed']}); {int((df['gap_percent'] < 1e-3).sum())} colonies find the optimum itself.")
    L.append("")
    return L


def claims_table(summary) -> list[str]:
    return (["## The claims", "", "| Chapter 4 claim | thesis (one run) | here, over seeds | verdict |", "|---|---|---|---|"]
            + ["| " + " | ".join(row) + " |" for row in summary] + [""])


def figures(snaps, rep) -> list[str]:
    its = sorted(snaps[0][1])
    return [
        "## Figures",
        "",
        f"* `thesis_ch4_pheromone.png`: per reading, the seed whose settling iterations at tau0 = 2 and 1 are nearest "
        f"the medians; pheromone at iterations {', '.join(map(str, its))}, rerun with "
        f"`colony.init` + `colony.run` in pieces of {functools.reduce(math.gcd, its)} iterations: "
        + "; ".join(f"{rd['label']}, seed {rd['seed']}: final {fl:.2f} px (study row {length:.2f})"
                    for (rd, _, _, fl), length in zip(snaps, rep["study_length"]))
        + f". The reruns reproduce the study's rows: **{rep['reproduced']} of {len(snaps)}**.",
        "* `thesis_ch4_best_cost.png`: best cost per iteration, median and IQR over seeds (Figures 4.3-4.5).",
        "* `thesis_ch4_trails.png`: trails remaining (distinct ant paths) per iteration, median and IQR; last panel: "
        "the share of ants reaching the goal per iteration (reruns).",
        "* `thesis_ch4_deposit.png`: settling iteration and gap against Q / tau0, both update orders.",
        "* `thesis_ch4_best_of_8.png`: the best-of-8 bootstrap distributions against 363.27, 363.06 and the optimum.",
        "",
    ]


#: the order of the detail sections after the claims table (each a claim's details)
DETAIL_ORDER = (C.c4_strongest_trail, C.c1_best_path, C.c6_beta, C.c9_alpha, C.c3_tau0, C.c7_best_of_8)


def analyse(df, prob, opt_len, snaps, rep, args, meta_lines, timing, tvb):
    """The report's text and the deposit reading the figures show (None when no Q shows the
    thesis's tau0 finding); also the claims' context."""
    c = C.context(df, prob, opt_len, tvb)
    done = {claim: claim(c) for claim in C.CLAIMS}
    L = intro(c, args, meta_lines) + key_findings(c) + claims_table([r for r, _ in done.values() if r is not None])
    for claim in DETAIL_ORDER:
        L += done[claim][1]
    L += figures(snaps, rep) + [timing]
    reading_q = c.show["deposit_q"] if c.found else None
    return "\n".join(L) + "\n", reading_q, c


def _bold(verdict_text: str) -> str:
    """The verdict's word(s) ("holds", "partly", "does not hold"), without the explanation."""
    m = re.match(r"\*\*([^*]+)\*\*", verdict_text)
    return m.group(1) if m else verdict_text


def headline(c: C.Context):
    """(header, rows): the page's Headline, six of the claims with the numbers behind them."""
    n_iters, boot, show = c.n_iters, c.boot, c.show
    rows = {claim: claim(c)[0] for claim in (C.c1_best_path, C.c2_one_trail, C.c3_tau0, C.c7_best_of_8,
                                             C.c8_local_optima)}
    gap = c.e2["gap_percent"].to_numpy()
    reading = (f"at Q = {c.found_qs}; closest Q = {show['deposit_q']:g}: {fmt_it(show['s1'], n_iters)} vs "
               f"{fmt_it(show['s2'], n_iters)}" if show else "at no deposit scale tried")
    return (("claim", "thesis (one run)", f"over {len(sel(c.df))} seeds", "verdict"), [
        ("alpha 2, tau0 2: best path", "392.56 px", f"median {med(c.e1['length']):.2f} px",
         _bold(rows[C.c1_best_path][3])),
        ("tau0 2: one trail by iteration 68", "68", f"one trail from it {fmt_it(med(c.s1), n_iters)} (median)",
         _bold(rows[C.c2_one_trail][3])),
        ("tau0 1 keeps two trails longer than tau0 2 (literal Q = 1)", "76 vs 68",
         f"{fmt_it(med(c.s2), n_iters)} vs {fmt_it(med(c.s1), n_iters)}; the same best path in {c.ident} of "
         f"{len(c.e1)} seeds", _bold(rows[C.c3_tau0][3])),
        ("the same, thesis update order with Q / L ~ tau0", "76 vs 68", reading,
         "holds" if show else "does not hold"),
        ("best of 8 runs (Table 4-2)", "363.27 px",
         f"median {med(boot):.2f} px; {(boot <= THESIS['best_of_8'] + 1e-3).mean():.0%} of groups <= 363.27",
         _bold(rows[C.c7_best_of_8][3])),
        ("converges early to local optima", "0.209 px above the hand plan",
         f"{(gap > 1e-3).mean():.0%} of seeds above the lattice optimum {c.opt_len:.2f} px",
         _bold(rows[C.c8_local_optima][3])),
    ])
