"""Reading a study: per-group summaries as a markdown table, and figures.

>>> df = load_results("runs/demo")
>>> print(summarize(df, by=["query", "q0"]).to_markdown())   # or report(df, by=...)
>>> plot_report(df, by=["q0"], path="demo.png")

A failed run counts as an infinite gap (as :func:`sweep.gap_summary`), so a group's median gap is
inf when most of its runs fail; the success column says how often that happened.
"""
from __future__ import annotations

import os
import warnings
from typing import Sequence

import numpy as np

from .sweeps import gap_summary

__all__ = ["summarize", "report", "plot_report"]


def _by(df, by) -> list[str]:
    by = ["query"] if by is None else ([by] if isinstance(by, str) else list(by))
    missing = [c for c in by if c not in df.columns]
    if missing:
        raise ValueError(f"--by column(s) {missing} are not in the table; choose from {sorted(df.columns)}")
    return by


def summarize(df, by: Sequence[str] | str | None = None):
    """One row per group of ``by`` (default ``query``): runs, success share, median / p90 gap %,
    share optimal, median length (px). Gap columns are NaN-free: None when no optimum is known."""
    import pandas as pd

    by = _by(df, by)
    rows = []
    for key, grp in df.groupby(by, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        lengths = grp["length"].to_numpy(np.float64)
        ok = grp["success"].to_numpy(bool)
        row = dict(zip(by, key))
        if "query" in by and "map" not in by:  # the query's map by its file name, beside its number
            row["map"] = os.path.basename(str(grp["map"].iloc[0]))
        row.update(runs=len(grp), success=float(ok.mean()),
                   median_length=float(np.median(lengths)) if ok.any() else float("inf"))
        opt = grp["optimal_length"].to_numpy(np.float64)
        if np.all(np.isfinite(opt)):
            s = gap_summary(lengths / opt, 1.0)
            row.update(median_gap=s["median"], p90_gap=s["p90"], optimal=s["optimal"])
        else:
            row.update(median_gap=None, p90_gap=None, optimal=None)
        rows.append(row)
    return pd.DataFrame(rows)


def report(df, by: Sequence[str] | str | None = None) -> str:
    """The markdown table of :func:`summarize`, with a title naming the study and its size."""
    table = summarize(df, by)
    meta = df.attrs.get("study", {})
    name = meta.get("spec", {}).get("name", "study")
    head = [f"## {name}: {len(df)} colonies, {table.shape[0]} groups",
            f"(jax {meta.get('versions', {}).get('jax', '?')} on {', '.join(sorted(set(meta.get('devices', ['?']))))}; "
            f"compiles {meta.get('compiles')}, padding {meta.get('layout', {}).get('padding', 0):.1%})", ""]
    cols = list(table.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in table.to_dict("records"):
        lines.append("| " + " | ".join(_cell(c, r[c]) for c in cols) + " |")
    return "\n".join(head + lines) + "\n"


def _cell(col, v) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "-"
    if col in ("success", "optimal"):
        return f"{v:.0%}"
    if isinstance(v, (float, np.floating)):
        return "inf" if np.isinf(v) else f"{v:.3f}" if col != "query" else f"{v:g}"
    return str(v)


def plot_report(df, by: Sequence[str] | str | None = None, path: str | None = None):
    """Gap (or length) distributions per group; convergence bands (median and inter-quartile
    range of the best cost per iteration) when the study kept ``best_history``."""
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    by = _by(df, by)
    groups = list(df.groupby(by, sort=True))
    has_hist = "best_history" in df.columns
    fig, axes = plt.subplots(1, 2 if has_hist else 1, figsize=(11 if has_hist else 6.5, 4.2), squeeze=False)
    ax = axes[0, 0]
    use_gap = df["optimal_length"].notna().all() and np.isfinite(df["optimal_length"]).all()
    labels, data, fails = [], [], []
    for key, grp in groups:
        key = key if isinstance(key, tuple) else (key,)
        labels.append(", ".join(_query_label(grp.iloc[0]) if c == "query" else f"{c}={_short(v)}"
                                for c, v in zip(by, key)))
        v = grp["gap_percent" if use_gap else "length"].to_numpy(np.float64)
        data.append(v[np.isfinite(v)] if np.isfinite(v).any() else np.array([np.nan]))
        fails.append(int((~grp["success"]).sum()))
    try:
        ax.boxplot(data, orientation="horizontal", showfliers=True)  # matplotlib >= 3.10
    except TypeError:
        ax.boxplot(data, vert=False, showfliers=True)
    ax.set_yticks(range(1, len(labels) + 1), [f"{l} ({f} failed)" if f else l for l, f in zip(labels, fails)],
                  fontsize=8)
    ax.set_xlabel("gap to the exact optimum (%)" if use_gap else "length (px)")
    ax.set_title("runs per group")
    if has_hist:
        ax = axes[0, 1]
        for (_key, grp), label in zip(groups, labels):
            h = np.stack(grp["best_history"].to_numpy()).astype(np.float64)
            if use_gap:  # groups of different scales on one axis: the gap, not the length
                h = (h / grp["optimal_length"].to_numpy(np.float64)[:, None] - 1.0) * 100.0
            h = np.where(np.isfinite(h), h, np.nan)
            if np.isnan(h).all():
                continue
            it = np.arange(1, h.shape[1] + 1)
            with warnings.catch_warnings():  # iterations before any colony has a path: NaN, not a warning
                warnings.simplefilter("ignore", RuntimeWarning)
                lo, med, hi = np.nanpercentile(h, [25, 50, 75], axis=0)
            line, = ax.plot(it, med, lw=1.5, label=label)
            ax.fill_between(it, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
        ax.set_xlabel("iteration")
        ax.set_ylabel("best gap so far (%)" if use_gap else "best cost so far (px)")
        if use_gap:
            ax.set_yscale("symlog", linthresh=0.1)
        ax.set_title("convergence: median and inter-quartile band")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
        plt.close(fig)
    return fig


def _query_label(row) -> str:
    """'<map file> #<query> (x, y) -> (x, y)': a study query as a reader knows it."""
    name = os.path.basename(str(row.get("map", ""))) or "map"
    ends = ""
    if all(k in row for k in ("start_x", "start_y", "goal_x", "goal_y")):
        ends = f" ({row['start_x']:g}, {row['start_y']:g}) -> ({row['goal_x']:g}, {row['goal_y']:g})"
    return f"{name} #{int(row['query'])}{ends}"


def _short(v):
    return f"{v:g}" if isinstance(v, (float, np.floating)) else str(v)
