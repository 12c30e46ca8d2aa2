"""The report's figures (``thesis_ch4_*.png``).

``draw_trails`` is not ``fuzzy_acs_jax.plotting.draw_pheromone``: it draws the edges within a
linear cut of the strongest (the thesis's last-20-iterations look), where ``draw_pheromone`` draws
the 400 strongest on a log scale; it shares the map drawing and the colour with that module.
"""
from __future__ import annotations

import numpy as np

from .measures import hist, trails
from .specs import DPI, THESIS, TRAIL_CUT, have, sel


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _band(ax, X, label, color=None, step=False, ls="-"):
    it = np.arange(1, X.shape[1] + 1)
    with np.errstate(invalid="ignore"):
        lo, md, hi = np.percentile(X, [25, 50, 75], axis=0)
    lo, md, hi = (np.where(np.isfinite(v), v, np.nan) for v in (lo, md, hi))
    kw = dict(where="mid") if step else {}
    plot = ax.step if step else ax.plot
    line, = plot(it, md, ls, lw=1.6, color=color, label=label, **kw)
    ax.fill_between(it, lo, hi, color=line.get_color(), alpha=0.18, lw=0, step="mid" if step else None)
    return line


def draw_trails(ax, prob, tau, cut=TRAIL_CUT) -> int:
    """The edges whose pheromone is within ``cut`` of the strongest and above the untouched level,
    wider and darker when stronger.

    Linear in tau (``plotting.draw_pheromone`` draws the 400 strongest edges on a log scale, which
    in the thesis variant is nearly every edge an ant has crossed): with cut = (1 - rho)^20 an
    edge last reinforced 20 iterations ago is at the edge of visibility, as the thesis's figures
    draw the ants' paths of the last 20 iterations. The untouched level (edges no ant has crossed,
    all equal: the most common value, as in ``draw_pheromone``) is background and never drawn.
    Returns the number of edges drawn.
    """
    from matplotlib.collections import LineCollection

    from fuzzy_acs_jax.plotting import _PHEROMONE

    tau = np.asarray(tau, np.float64)
    nbr, xy = np.asarray(prob.graph.nbr), np.asarray(prob.graph.xy)
    ok = (nbr >= 0) & np.isfinite(tau) & (tau > 0)
    if not ok.any():
        return 0
    bins = np.round(np.log(tau[ok]) / 1e-4)
    values, counts = np.unique(bins, return_counts=True)
    background = float(np.max(tau[ok][bins == values[np.argmax(counts)]]))
    top = float(np.max(tau[ok]))
    floor = max(cut * top, background * (1.0 + 1e-3))
    rows, cols = np.nonzero(ok & (tau >= floor))
    if not len(rows):
        return 0
    strength = (tau[rows, cols] - floor) / max(top - floor, 1e-30)
    order = np.argsort(strength)
    rows, cols, strength = rows[order], cols[order], strength[order]
    colors = np.zeros((len(rows), 4))
    colors[:, :3] = _PHEROMONE
    colors[:, 3] = 0.25 + 0.6 * strength
    ax.add_collection(LineCollection(np.stack([xy[rows], xy[nbr[rows, cols]]], axis=1), colors=colors,
                                     linewidths=0.8 + 4.5 * strength, zorder=1.5, capstyle="round"))
    return len(rows)


def fig_pheromone(prob, snaps, path, n_iters, dpi=DPI):
    from fuzzy_acs_jax.plotting import draw_map

    plt = _plt()
    cols = sorted(snaps[0][1])
    fig, axes = plt.subplots(len(snaps), len(cols), figsize=(3.0 * len(cols), 2.5 * len(snaps)), squeeze=False)
    for r, (rd, sn, n_paths, _) in enumerate(snaps):
        for c, it in enumerate(cols):
            ax = axes[r, c]
            tau, xy, L = sn[it]
            draw_map(ax, prob)
            n = draw_trails(ax, prob, tau)
            if len(xy):
                ax.plot(xy[:, 0], xy[:, 1], "--", color="tab:red", lw=1.0, zorder=3)
            ax.set_xlim(-0.5, prob.map.width - 0.5)
            ax.set_ylim(prob.map.height - 0.5, -0.5)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_xlabel("")
            ax.set_ylabel(f"{rd['label']}\nseed {rd['seed']}" if c == 0 else "", fontsize=8)
            ax.set_title(f"it {it}: {int(n_paths[it - 1])} ant path(s), {n} edges\nbest so far {L:.1f} px", fontsize=7)
    fig.suptitle(f"Pheromone trails (teal: edges above the untouched level with tau >= (1 - rho)^20 = {TRAIL_CUT:.2f} of "
                 f"the strongest; wider = stronger) and the best path so far (red dashes)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def fig_best_cost(df, opt, path, dpi=DPI):
    plt = _plt()
    panels = [("alpha 2, beta 1: tau0 2 vs tau0 1 (Q = 1)", [(dict(tau0=2.0), "tau0 = 2"), (dict(tau0=1.0), "tau0 = 1")],
               [(THESIS["e2_last_improvement"], "thesis: no fall after it 7")]),
              ("beta (tau0 = 1)", [(dict(beta1=2.0, beta2=1.0), "beta1 = 2, beta2 = 1"),
                                   (dict(beta1=1.0, beta2=2.0), "beta1 = 1, beta2 = 2")],
               [(THESIS["e3_b1_last"], "thesis: it 10"), (THESIS["e3_b2_last"], "thesis: it 30")]),
              ("alpha (tau0 = 1, beta 1)", [(dict(alpha=a), f"alpha = {a:g}") for a in (1.0, 2.0, 4.0)], [])]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, (title, groups, marks) in zip(axes, panels):
        for kw, label in groups:
            g = sel(df, **kw)
            if len(g):
                _band(ax, hist(g), f"{label} ({len(g)} seeds)")
        ax.axhline(opt, color="tab:green", ls="--", lw=1, label=f"lattice optimum {opt:.2f}")
        ax.axhline(THESIS["best_of_8"], color="k", ls=":", lw=1, label="thesis best of 8: 363.27")
        if "tau0" in title:
            ax.axhline(THESIS["e1_best"], color="tab:red", ls=":", lw=1, label="thesis alpha 2 tau0 2: 392.56")
        for x, lab in marks:
            ax.axvline(x, color="0.5", ls="-.", lw=0.8)
            ax.text(x, 0.6, " " + lab, transform=ax.get_xaxis_transform(), fontsize=7, va="top", rotation=90)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("iteration")
        ax.set_ylabel("best cost so far (px): median, IQR band")
        ax.set_ylim(opt - 5, opt * 1.22)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def fig_trails(df, reading_q, path, tvb=None, dpi=DPI):
    plt = _plt()
    panels = [("literal Q = 1: tau0 2 vs tau0 1", [(dict(tau0=2.0), "tau0 = 2", "-"), (dict(tau0=1.0), "tau0 = 1", "--")])]
    if reading_q is not None:
        panels.append((f"Q = {reading_q:g} (thesis update): tau0 2 vs 1",
                       [(dict(tau0=2.0, deposit_q=reading_q), "tau0 = 2", "-"),
                        (dict(tau0=1.0, deposit_q=reading_q), "tau0 = 1", "--")]))
    panels.append(("alpha (tau0 = 1, Q = 1)", [(dict(alpha=a), f"alpha = {a:g}", "-") for a in (1.0, 2.0, 4.0)]))
    panels.append(("acs1997 update order: tau0 = 1", [(dict(variant="acs1997", deposit_q=q), f"Q = {q:g}", "-")
                                                      for q in (1.0, 256.0, 4096.0)]))
    panels = [p for p in panels if any(have(df, **kw) for kw, _, _ in p[1])]
    n_ax = len(panels) + (1 if tvb else 0)
    fig, axes = plt.subplots(1, n_ax, figsize=(4.6 * n_ax, 4.0), squeeze=False)
    if tvb:
        ax = axes[0, -1]
        qs = [q for q in tvb if q in (1.0, reading_q, 1024.0, 4096.0)] or list(tvb)[:4]
        for q in qs:
            A = tvb[q]["arrived"]
            it = np.arange(1, A.shape[1] + 1)
            ax.plot(it, A.mean(axis=0), lw=1.5, label=f"Q = {q:g}")
        ax.set_title("ants reaching the goal (thesis update, tau0 = 1)", fontsize=10)
        ax.set_xlabel("iteration")
        ax.set_ylabel("share of the 10 ants, mean over seeds")
        ax.set_ylim(0, 1.02)
        ax.legend(fontsize=7, loc="upper left")
    for ax, (title, groups) in zip(axes[0], panels):
        for kw, label, ls in groups:
            g = sel(df, **kw)
            if len(g):
                _band(ax, trails(g), f"{label} ({len(g)} seeds)", step=True, ls=ls)
        for x, lab in ((THESIS["e1_one_trail"], "68"), (THESIS["e2_two_trails"], "76")):
            ax.axvline(x, color="0.5", ls="-.", lw=0.8)
            ax.text(x, 0.62, f" thesis {lab}", transform=ax.get_xaxis_transform(), fontsize=7, va="top", rotation=90)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("iteration")
        ax.set_ylabel("distinct ant paths (trails): median, IQR")
        ax.set_ylim(0, 10.5)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def fig_deposit(rows, path, length, dpi=DPI):
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.2))
    for v, color in (("thesis", "tab:blue"), ("acs1997", "tab:orange")):
        for t0, mk in ((1.0, "o"), (2.0, "s")):
            rr = [r for r in rows if r["variant"] == v and r["tau0"] == t0]
            if not rr:
                continue
            x = np.array([r["deposit_q"] / t0 for r in rr])
            s = np.array([[r["settle_q1"], r["settle_med"], r["settle_q3"]] for r in rr])
            a1.errorbar(x * (1.04 if t0 == 2 else 1.0), s[:, 1], yerr=[s[:, 1] - s[:, 0], s[:, 2] - s[:, 1]], fmt=mk,
                        color=color, mfc="none" if t0 == 2 else color, capsize=2, label=f"{v}, tau0 = {t0:g}")
            a2.plot(x * (1.04 if t0 == 2 else 1.0), [r["gap_mean"] for r in rr], mk, color=color,
                    mfc="none" if t0 == 2 else color, label=f"{v}, tau0 = {t0:g}")
    for ax in (a1, a2):
        ax.axvline(length, color="tab:green", ls="--", lw=0.8)
        ax.text(length, 0.02, f" Q / tau0 = median path length {length:.0f} px", transform=ax.get_xaxis_transform(),
                fontsize=7, rotation=90, va="bottom", color="tab:green")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("Q / tau0 (the only scale a run depends on)")
        ax.legend(fontsize=7)
    a1.axhline(THESIS["e1_one_trail"], color="0.5", ls="-.", lw=0.8)
    a1.axhline(THESIS["e2_two_trails"], color="0.5", ls=":", lw=0.8)
    a1.set_ylabel("iteration from which one trail remains\n(median, IQR; >n_iters = never)")
    a1.set_title("convergence vs deposit scale (thesis: 68 at tau0 2, 76 at tau0 1)", fontsize=10)
    a2.set_ylabel("mean gap to the lattice optimum (%)")
    a2.set_title("final cost vs deposit scale", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def fig_best_of_8(boot_preset, boot_pool, opt, path, dpi=DPI):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    lo = min(opt, float(np.min(boot_preset))) - 2
    hi = float(np.percentile(np.concatenate([boot_preset, boot_pool]), 99.5)) + 2
    bins = np.linspace(lo, hi, 80)
    ax.hist(boot_preset, bins=bins, alpha=0.55, label="thesis preset (alpha 2, tau0 1, beta 1)", density=True)
    if len(boot_pool):
        ax.hist(boot_pool, bins=bins, alpha=0.45, label="8 runs over the Chapter 4 settings", density=True)
    for x, lab, c in ((opt, f"lattice optimum {opt:.2f}", "tab:green"),
                      (THESIS["hand"], "thesis hand plan 363.06", "k"),
                      (THESIS["best_of_8"], "thesis best of 8: 363.27", "tab:red")):
        ax.axvline(x, color=c, ls="--", lw=1, label=lab)
    ax.set_xlabel("best of 8 runs (px)")
    ax.set_ylabel("density (bootstrap)")
    ax.set_title(f"Best of 8 seeds, {len(boot_preset)} bootstrap groups", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
