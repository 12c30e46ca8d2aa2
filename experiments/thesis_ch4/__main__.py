"""``python experiments/thesis_ch4``: run (or resume) the studies, rerun what their rows do not
keep, write the report, its figures and its results page (see the package's docstring)."""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time

if "jax" not in sys.modules:  # only when this script starts JAX (not under a test runner)
    os.environ.setdefault("JAX_NUM_CPU_DEVICES", str(max(1, min(os.cpu_count() or 1, 8))))

EXPERIMENTS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if EXPERIMENTS not in sys.path:
    sys.path.insert(0, EXPERIMENTS)  # the package and _results, when run as a folder

import _results
import jax

import thesis_ch4
from fuzzy_acs_jax.colony import get_preset
from fuzzy_acs_jax.util import versions
from thesis_ch4 import figures as F
from thesis_ch4.measures import deposit_rows, med, pick_representative, thesis_readings
from thesis_ch4.report import analyse, headline
from thesis_ch4.reruns import pheromone_snapshots, rerun_point
from thesis_ch4.specs import BASE, CHUNK, DPI, have, run_all, sel, study_specs

FIGURES = ("pheromone", "best_cost", "trails", "deposit", "best_of_8")


def parse_args(argv=None):
    ap = argparse.ArgumentParser(prog="python experiments/thesis_ch4", description=thesis_ch4.__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=None, help="seeds per setting (default 64; 4 with --small)")
    ap.add_argument("--iters", type=int, default=None,
                    help="iterations per colony (default the preset's 100; 10 with --small)")
    ap.add_argument("--small", action="store_true",
                    help="smoke run for the test suite (4 seeds, 10 iterations, one study; without --runs and "
                         "--results its temporary folder is removed at the end)")
    _results.add_args(ap, runs=True)
    args = ap.parse_args(argv)
    _results.runs_folder(args)
    return args


def readings(df) -> tuple[list[dict], int]:
    """The pheromone figure's rows (each a reading and its representative seed) and the thesis
    preset's representative seed. The deposit reading of the extra rows is the analysis's (a first
    pass finds it), or Q = 4096 when no reading shows the thesis's tau0 finding."""
    _, pairs = deposit_rows(df, int(df["n_iters"].iloc[0]))
    _, extra = thesis_readings(pairs)
    rep_seed = pick_representative(df)
    out = [dict(variant="thesis", deposit_q=1.0, tau0=2.0, alpha=2.0, beta1=1.0, beta2=1.0, seed=rep_seed,
                label="alpha 2, tau0 2, Q 1"),
           dict(variant="thesis", deposit_q=1.0, tau0=1.0, alpha=2.0, beta1=1.0, beta2=1.0, seed=rep_seed,
                label="alpha 2, tau0 1, Q 1")]
    if extra is None and have(df, deposit_q=4096.0):
        extra = dict(variant="thesis", deposit_q=4096.0)
    if extra is not None:
        seed = pick_representative(df, variant=extra["variant"], deposit_q=extra["deposit_q"])
        for t0 in (2.0, 1.0):
            out.append(dict(variant=extra["variant"], deposit_q=extra["deposit_q"], tau0=t0, alpha=2.0, beta1=1.0,
                            beta2=1.0, seed=seed, label=f"{extra['variant']}, tau0 {t0:g}, Q {extra['deposit_q']:g}"))
    return out, rep_seed


def reruns(prob, df, iters: int):
    """(pheromone snapshots, {Q: rerun_point} of the thesis order at tau0 = 1, rep, seconds)."""
    t = time.perf_counter()
    rds, rep_seed = readings(df)
    snaps = pheromone_snapshots(prob, rds, iters)
    # every deposit scale of the thesis order, tau0 = 1 (tau0 = 2 at Q is tau0 = 1 at Q / 2)
    tvb = {q: rerun_point(prob, df, iters, deposit_q=q) for q in sorted(set(sel(df, deposit_q=None)["deposit_q"]))}
    t_pher = time.perf_counter() - t
    study_len = [float(sel(df, **{k: rd[k] for k in BASE}).set_index("seed").loc[rd["seed"], "length"])
                 for rd in rds]
    rep = dict(seed=rep_seed, study_length=study_len,
               reproduced=sum(abs(sn[3] - length) < 1e-3 for sn, length in zip(snaps, study_len)))
    return snaps, tvb, rep, t_pher


def meta_line(metas, runs, dup) -> str:
    dup_same, dup_pairs = dup
    v = versions()
    devs = sorted({d for m in metas for d in m.get("devices", [])})
    return (f"Device: {v['device']} ({len(jax.devices())} JAX device(s): {', '.join(devs)}); versions: "
            + ", ".join(f"{k} {v[k]}" for k in ("fuzzy_acs_jax", "jax", "jaxlib", "numpy", "python"))
            + f"; git {metas[0].get('git_commit')}. Studies: " + ", ".join(
                f"`{m['spec']['name']}` ({m['layout']['n_trials']} colonies, grid "
                + " x ".join(f"{a} {vals}" for a, vals in m['spec']['grid'].items()) + ")" for m in metas)
            + f"; the {dup_pairs} (setting, seed) runs present in two studies agree in {dup_same}.")


def write_figures(c, snaps, reading_q, folder: str, dpi: int) -> dict:
    """The five figures into ``folder``; {name: path}."""
    os.makedirs(folder, exist_ok=True)
    paths = {k: os.path.join(folder, f"thesis_ch4_{k}.png") for k in FIGURES}
    F.fig_pheromone(c.prob, snaps, paths["pheromone"], c.n_iters, dpi=dpi)
    F.fig_best_cost(c.df, c.opt_len, paths["best_cost"], dpi=dpi)
    F.fig_trails(c.df, reading_q, paths["trails"], c.tvb, dpi=dpi)
    F.fig_deposit(c.rows, paths["deposit"], med(sel(c.df)["length"]), dpi=dpi)
    F.fig_best_of_8(c.boot, c.boot_pool, c.opt_len, paths["best_of_8"], dpi=dpi)
    return paths


def write_page(text: str, c, folder: str, argv) -> None:
    """The results page: the report (its title the page's) and the figures shown."""
    body = text.split("\n", 2)[2]  # the report less its title line and the blank line after it
    images = "\n".join(f"![thesis_ch4_{k}.png](thesis_ch4_{k}.png)" for k in FIGURES)
    _results.write_results("thesis_ch4", [(None, body), ("Figure images", images)], headline(c),
                           title="Chapter 4 of the thesis over seeds", folder=folder, script=__file__, argv=argv)


def main(argv=None):
    t_start = time.perf_counter()
    args = parse_args(argv)
    seeds = args.seeds or (4 if args.small else 64)
    iters = args.iters or (10 if args.small else get_preset("thesis").config.n_iters)
    args.seeds = seeds
    out = args.runs or tempfile.mkdtemp(prefix="thesis_ch4_runs-", dir=tempfile.gettempdir())
    results = (None if args.no_results else args.results
               or (os.path.join(out, "results") if args.small else _results.RESULTS_DIR))

    # equal chunks: one program shape for the thesis-variant buckets of both studies
    df, runs, metas, dup, prob = run_all(study_specs(seeds, iters, args.small), out, progress=not args.small,
                                         chunk=None if args.small else CHUNK)
    t_studies = time.perf_counter() - t_start
    opt_len = float(df["optimal_length"].iloc[0])
    snaps, tvb, rep, t_pher = reruns(prob, df, iters)

    analysis_t0 = time.perf_counter()
    # the timing line is filled in after the figures
    text, reading_q, c = analyse(df, prob, opt_len, snaps, rep, args, meta_line(metas, runs, dup), "{TIMING}", tvb)
    if results is not None:
        write_figures(c, snaps, reading_q, results, 60 if args.small else DPI)
    total = time.perf_counter() - t_start
    timing = (f"Wall time: {total:.0f} s in all ({t_studies:.0f} s for the studies, {sum(r.compiles for r in runs)} "
              f"compile(s) {sum(r.compile_s for r in runs):.0f} s; {t_pher:.0f} s for the pheromone reruns; "
              f"{time.perf_counter() - analysis_t0:.0f} s analysis and figures) on {os.cpu_count()} CPU core(s).")
    text = text.replace("{TIMING}", timing)
    print(text)
    if results is not None:
        write_page(text, c, results, argv)
    if args.small and args.runs is None:
        shutil.rmtree(out, ignore_errors=True)  # a smoke run leaves no study folders behind
        print(f"smoke run: removed {out} (give --runs to keep the study folders, --results the page)"
              + (f"; wrote {os.path.join(results, 'thesis_ch4.md')}" if args.results and results else ""))
    elif results is not None:
        print(f"wrote {os.path.join(results, 'thesis_ch4.md')} and {len(FIGURES)} figures to {results}; "
              f"study folders under {out}")
    else:
        print(f"no results page (--no-results); study folders under {out}")
    return text


if __name__ == "__main__":
    main()
