"""Planner benchmark: JAX colonies vs the NumPy reference and the Numba colony, in one run.

Thesis size: the built-in map (379 x 275 px), spacing 10, radius 150, robot radius 10, the
``thesis`` preset (10 ants x 100 iterations, cap 10). Prints a markdown table with the device and
versions; the last two lines read ``speedup vs numpy at batch 1024: N.Nx`` and
``speedup vs numba (parallel) at batch 1024: N.Nx`` (JAX batch 1024 colonies / s over the Numba
prange colonies / s, thesis workload).

Numba baseline (``fuzzy_acs_jax/baselines/numba_colony.py``, skipped with ``--skip-numba``): the same colony as plain
``@numba.njit`` loops in float64 on the same move table and the same attractiveness (computed
once, outside the timing: the heuristic build is shared, the colony loop is compared). Rows: one
colony at a time on one core, and ``--numba-batch`` colonies (default 1024, the JAX batch's seed
count) with ``numba.prange`` over colonies on all of Numba's threads. Its compile time (or the
load from Numba's on-disk cache, ``cache=True``) is the first call minus a warm one, measured
apart. The same Numba-vs-JAX rows follow for the ``default`` preset's workload (acs1997,
backtracking walk, drop/move local search) on the built-in map and on the 512 x 512 map, with
ratio rows, and a check per workload that every baseline gives the JAX colony's length
distribution (medians, quartiles, a two-sided Mann-Whitney p-value when scipy is installed).

Method: every JAX number is measured after a warm-up call, with ``block_until_ready``; compile
time is measured apart (``lower().compile()``). The NumPy reference (``fuzzy_acs_jax/baselines/numpy_colony.py``) runs
``--numpy-colonies`` colonies with different seeds in the same process. Candidate evaluations:
*nominal* = what the batched program computes (colonies x iterations x ants x cap x padded slots),
*useful* = the moves the ants really made x the feasible slots of the node they left (mean K).
The "fused op" row measures a simple fused elementwise + reduction JAX program on this machine,
the practical ceiling for per-candidate work. Peak memory is the process's peak RSS; the
512 x 512 map case runs in its own process so that its peak is its own.

Run: ``python experiments/bench_planner.py`` (about 7 minutes on 2 cores; ``--skip-numba`` without the Numba rows).
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import resource
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import _results  # noqa: E402  experiments/_results.py: the results page

from fuzzy_acs_jax import colony, maps
from fuzzy_acs_jax.baselines import solve_numpy
from fuzzy_acs_jax.colony import presets
from fuzzy_acs_jax.graph import build
from fuzzy_acs_jax.util import versions

THESIS_ROW = ("| run | time per call (s) | compile (s) | colonies / s | candidates / s, nominal | candidates / s, useful "
              "| peak RSS (MB) | vs NumPy | median length (px) |")


def peak_rss_mb() -> float:
    """Peak resident memory of this process (VmHWM; ru_maxrss survives exec on Linux)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def timed(fn, repeat=1):
    best = float("inf")
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t)
    return best, out


def fused_rate() -> float:
    """Elements per second of a fused multiply-add-compare-reduce on 16M floats."""
    x = jnp.linspace(0.0, 1.0, 1 << 24, dtype=jnp.float32)
    f = jax.jit(lambda a: jnp.sum(jnp.where(a * 1.7 + 0.3 > 1.0, a, 0.0)))
    jax.block_until_ready(f(x))
    dt, _ = timed(lambda: f(x), repeat=5)
    return x.size / dt


def big_problem():
    """The 512 x 512 random-discs map at spacing 4, radius 40 (seed 0)."""
    rng = np.random.default_rng(0)
    occ = np.zeros((512, 512), bool)
    yy, xx = np.mgrid[0:512, 0:512]
    for _ in range(60):
        cx, cy, r = rng.integers(20, 492), rng.integers(20, 492), rng.integers(6, 22)
        occ |= (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
    occ[:12, :12] = occ[-12:, -12:] = False
    return build.build_problem(maps.from_array(occ), (4, 4), (507, 507), spacing=4, radius=40, robot_radius=2)


def big_case(args) -> dict:
    """The 512 x 512 map, default preset: memory of build + one colony (the peak RSS is taken
    there), then the Numba-vs-JAX comparison (one colony warm, the batched solver at
    ``--big-batch``, Numba one at a time and with prange at ``--big-numba-batch``)."""
    t = time.perf_counter()
    prob = big_problem()
    build = time.perf_counter() - t
    pre = presets.get_preset("default", prob)
    config = pre.config.replace(n_iters=args.iters) if args.iters else pre.config
    t = time.perf_counter()
    res = colony.run_colony(prob, pre.params, config, seed=0)
    run = time.perf_counter() - t
    out = {"n_nodes": prob.n_nodes, "n_slots": prob.n_slots, "build_s": build, "colony_s": run,
           "success": bool(res.success), "length": float(res.best_length), "peak_rss_mb": peak_rss_mb(),
           "max_steps": config.max_steps, "walk_budget": config.walk_budget, "n_iters": config.n_iters}
    if args.big_batch:
        jx = jax_rows(prob, pre.params, config, [args.big_batch], repeat_one=1)
        out["jax"] = {k: v for k, v in jx.items() if k != "lengths"}
        out["jax_lengths"] = jx["lengths"][args.big_batch].tolist()
    if not args.skip_numba:
        nb = numba_rows(prob, pre.params, config, args.big_numba_serial, args.big_numba_batch)
        out["numba"] = {k: v for k, v in nb.items() if k != "lengths"}
        out["numba_lengths"] = nb["lengths"].tolist()
    return out


def jax_one(prob, params, config, repeat: int):
    """One colony: compile apart (``lower().compile()``), a warm-up call, then the best of
    ``repeat`` calls: (s, compile s, the last result)."""
    g = prob.graph
    t = time.perf_counter()
    compiled = colony.make_solver(config).lower(g, params, jax.random.key(0)).compile()
    compile_one = time.perf_counter() - t
    jax.block_until_ready(compiled(g, params, jax.random.key(0)))
    one, out1 = timed(lambda: compiled(g, params, jax.random.key(1)), repeat=repeat)
    return one, compile_one, out1


def jax_batches(prob, params, config, batches, warm_batch=True):
    """The batched solver at each batch, compile apart (with ``warm_batch=False`` the first call of
    the compiled batch is the timed one): ({batch: s, compile_s, moves, peak_rss_mb}, {batch: lengths})."""
    g = prob.graph
    timing, lengths = {}, {}
    for b in batches:
        keys = jax.vmap(jax.random.key)(jnp.arange(b))
        t = time.perf_counter()
        comp = colony.make_solver(config, batched=True).lower(g, params, keys).compile()
        c_time = time.perf_counter() - t
        if warm_batch:
            jax.block_until_ready(comp(g, params, keys))
        dt, out = timed(functools.partial(comp, g, params, keys), repeat=2 if b <= 64 and warm_batch else 1)
        timing[b] = {"s": dt, "compile_s": c_time, "moves": float(np.sum(np.asarray(out.moves))),
                     "peak_rss_mb": peak_rss_mb()}
        lengths[b] = np.asarray(out.best_length, np.float64)
    return timing, lengths


def jax_rows(prob, params, config, batches, repeat_one=3, warm_batch=True) -> dict:
    """JAX timings: one colony (warm), and the batched solver at each batch (:func:`jax_batches`).
    The 512 x 512 batch is warm too, like the Numba batch beside it: its first call also pays the
    first touch of ~3 GB of new pheromone and output buffers, which in this VM varied between runs
    from 70 to 240 ms a colony."""
    one, compile_one, out1 = jax_one(prob, params, config, repeat_one)
    batch, lengths = jax_batches(prob, params, config, batches, warm_batch)
    return {"one_s": one, "compile_one_s": compile_one, "one_length": float(out1.best_length),
            "batch": batch, "lengths": lengths}


def numba_rows(prob, params, config, n_serial: int, n_batch: int) -> dict:
    """Numba timings: compile (first call minus a warm one) apart, then ``n_serial`` colonies one
    at a time and ``n_batch`` colonies with prange (seeds 0 .. n_batch - 1)."""
    import numba

    from fuzzy_acs_jax.baselines import numba_colony as rn

    args = rn.prepare(prob, params, config)  # the shared heuristic build, outside the timing
    one, par, _ = rn.kernels()
    nodes = np.full(config.max_steps + 1, -1, np.int64)
    t = time.perf_counter()
    one(*args, np.uint64(0), nodes)
    first = time.perf_counter() - t
    t = time.perf_counter()
    moves = 0
    serial_lengths = []
    for s in range(n_serial):
        length, m = one(*args, np.uint64(s), nodes)
        moves += m
        serial_lengths.append(float(length))
    serial = (time.perf_counter() - t) / n_serial
    seeds = np.arange(n_batch, dtype=np.uint64)
    lengths, n_moves = np.empty(n_batch), np.zeros(n_batch, np.int64)
    paths = np.full((n_batch, config.max_steps + 1), -1, np.int64)
    k = min(2, n_batch)
    t = time.perf_counter()
    par(*args, seeds[:k], lengths[:k], n_moves[:k], paths[:k])
    first_par = time.perf_counter() - t
    t = time.perf_counter()
    par(*args, seeds, lengths, n_moves, paths)
    batch = time.perf_counter() - t
    return {"serial_s": serial, "serial_moves": moves / n_serial, "compile_s": max(first - serial, 0.0),
            "compile_par_s": max(first_par - k * serial, 0.0), "batch_s": batch, "batch_n": n_batch,
            "batch_moves": float(n_moves.sum()), "threads": numba.get_num_threads(), "lengths": lengths,
            "serial_median": median_len(serial_lengths)}


#: lengths are compared rounded to this many px: JAX keeps f32 lengths, Numba and NumPy sum the same
#: f32 move lengths in f64, so one path reads e.g. 386.62826538 and 386.62827301; unrounded, the
#: ranks of a sample piled on a few paths split by implementation and the test reports a
#: "difference" (p = 4e-19 at 1024 colonies) that is only the storage precision
LENGTH_ROUND_PX = 1e-3


def distribution_line(name: str, samples: dict) -> str:
    """Medians, quartiles and a two-sided Mann-Whitney p-value of each baseline against JAX, on
    lengths rounded to LENGTH_ROUND_PX."""
    try:
        from scipy.stats import mannwhitneyu
    except ImportError:  # scipy is in the test extra, not a dependency
        mannwhitneyu = None
    ref_name, ref = next(iter(samples.items()))
    parts = []
    for label, x in samples.items():
        x = np.round(np.asarray(x, np.float64) / LENGTH_ROUND_PX) * LENGTH_ROUND_PX
        ok = x[np.isfinite(x)]
        q = np.percentile(ok, [25, 50, 75]) if ok.size else [np.nan] * 3
        part = f"{label} (n = {x.size}, success {np.mean(np.isfinite(x)):.0%}): median {q[1]:.2f}, IQR {q[0]:.2f}-{q[2]:.2f}"
        if label != ref_name:
            if mannwhitneyu is not None and ok.size and np.isfinite(ref).any():
                r = np.round(np.asarray(ref, np.float64) / LENGTH_ROUND_PX) * LENGTH_ROUND_PX
                p = mannwhitneyu(ok, r[np.isfinite(r)], alternative="two-sided").pvalue
                part += f", Mann-Whitney p = {p:.3g} vs {ref_name}"
            else:
                part += ", no test (scipy missing)"
        parts.append(part)
    return f"check, {name}: " + "; ".join(parts)


def ratio_rows(label: str, jx: dict, nb: dict | None, batch: int) -> list:
    """Markdown rows of one workload: JAX one colony and batch, Numba one and prange, ratios."""
    jb = jx["batch"][batch]
    med = lambda x: f"{np.median(np.asarray(x)[np.isfinite(x)]):.2f}" if np.isfinite(x).any() else "-"  # noqa: E731
    rows = [(f"{label}: JAX, one colony (warm)", f"{jx['one_s'] * 1e3:.1f}", f"{1 / jx['one_s']:.1f}",
             f"{jx['compile_one_s']:.2f}", f"{jx['one_length']:.2f}"),
            (f"{label}: JAX, batch {batch}", f"{jb['s'] / batch * 1e3:.2f}", f"{batch / jb['s']:.1f}",
             f"{jb['compile_s']:.2f}", med(jx["lengths"][batch]))]
    if nb is not None:
        rows += [(f"{label}: Numba, one colony at a time (1 core)", f"{nb['serial_s'] * 1e3:.1f}",
                  f"{1 / nb['serial_s']:.1f}", f"{nb['compile_s']:.2f}", nb["serial_median"]),
                 (f"{label}: Numba, {nb['batch_n']} colonies with prange ({nb['threads']} cores)",
                  f"{nb['batch_s'] / nb['batch_n'] * 1e3:.2f}", f"{nb['batch_n'] / nb['batch_s']:.1f}",
                  f"{nb['compile_par_s']:.2f}", med(nb["lengths"])),
                 (f"{label}: ratio JAX batch {batch} / Numba prange (colonies / s)", "-",
                  f"{(batch / jb['s']) / (nb['batch_n'] / nb['batch_s']):.2f}x", "-", "-"),
                 (f"{label}: ratio JAX one colony / Numba one colony", "-",
                  f"{nb['serial_s'] / jx['one_s']:.2f}x", "-", "-")]
    return rows


def median_len(x) -> str:
    x = np.asarray(x, np.float64)
    return f"{np.median(x[np.isfinite(x)]):.2f}" if np.isfinite(x).any() else "-"


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024])
    ap.add_argument("--numpy-colonies", type=int, default=10)
    ap.add_argument("--iters", type=int, default=None, help="iterations per colony (default: the preset's 100)")
    ap.add_argument("--big-case", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--skip-big", action="store_true", help="skip the 512 x 512 map case")
    ap.add_argument("--skip-numba", action="store_true", help="skip the Numba baseline rows")
    ap.add_argument("--numba-batch", type=int, default=1024,
                    help="colonies of the Numba prange rows (thesis and default workloads; default 1024)")
    ap.add_argument("--numba-colonies", type=int, default=64, help="colonies of the one-at-a-time Numba rows")
    ap.add_argument("--default-batch", type=int, default=256,
                    help="JAX batch of the default-preset workload on the built-in map (0 = skip that workload)")
    ap.add_argument("--big-batch", type=int, default=64, help="JAX batch on the 512 x 512 map (0 = none)")
    ap.add_argument("--big-numba-batch", type=int, default=64, help="Numba prange colonies on the 512 x 512 map")
    ap.add_argument("--big-numba-serial", type=int, default=2, help="Numba one-at-a-time colonies on the 512 x 512 map")
    _results.add_args(ap)
    return ap.parse_args(argv)


def numpy_reference(prob, params, config, n: int):
    """The NumPy reference, ``n`` colonies with seeds 0 .. n - 1 in this process: (s per colony,
    moves in all, lengths)."""
    t = time.perf_counter()
    moves, lengths = 0, []
    for s in range(n):
        ref = solve_numpy(prob, params, config, seed=s)
        moves += ref["moves"]
        lengths.append(ref["best_length"])
    return (time.perf_counter() - t) / n, moves, lengths


def thesis_workload(prob, params, config, args, kp, mean_k) -> dict:
    """The thesis workload's rows: NumPy, JAX one colony and batches, Numba; with what the
    report's other lines need."""
    warm_one, compile_one, out1 = jax_one(prob, params, config, repeat=5)
    np_time, np_moves, np_lengths = numpy_reference(prob, params, config, args.numpy_colonies)
    np_rate = 1.0 / np_time
    rss_before_batches = peak_rss_mb()
    batches, batch_lengths = jax_batches(prob, params, config, args.batches)
    rows, batch_rates, batch_useful = [], {}, {}
    for b, r in batches.items():
        dt, nominal, useful = r["s"], b * config.n_iters * config.n_ants * config.max_steps * kp, r["moves"] * mean_k
        batch_rates[b], batch_useful[b] = b / dt, useful / dt
        rows.append((f"JAX, batch {b}", f"{dt:.3f}", f"{r['compile_s']:.2f}", f"{b / dt:.1f}", f"{nominal / dt:.2e}",
                     f"{useful / dt:.2e}", f"{r['peak_rss_mb']:.0f}", f"{b / dt / np_rate:.1f}x",
                     median_len(batch_lengths[b])))
    np_useful = np_moves / args.numpy_colonies * mean_k / np_time
    rows.insert(0, (f"NumPy reference, 1 colony (mean of {args.numpy_colonies} seeds)", f"{np_time:.3f}", "-",
                    f"{np_rate:.1f}", "-", f"{np_useful:.2e}", f"{rss_before_batches:.0f}", "1.0x", median_len(np_lengths)))
    rows.insert(1, ("JAX, one colony (warm)", f"{warm_one:.4f}", f"{compile_one:.2f}", f"{1 / warm_one:.1f}", "-",
                    f"{float(np.sum(np.asarray(out1.moves))) * mean_k / warm_one:.2e}", f"{rss_before_batches:.0f}",
                    f"{(1 / warm_one) / np_rate:.1f}x", f"{float(out1.best_length):.2f}"))
    nb = None
    if not args.skip_numba:
        nb = numba_rows(prob, params, config, args.numba_colonies, args.numba_batch)
        rows.insert(2, ("Numba, one colony at a time (1 core)", f"{nb['serial_s']:.4f}", f"{nb['compile_s']:.2f}",
                        f"{1 / nb['serial_s']:.1f}", "-", f"{nb['serial_moves'] * mean_k / nb['serial_s']:.2e}",
                        f"{peak_rss_mb():.0f}", f"{(1 / nb['serial_s']) / np_rate:.1f}x", nb["serial_median"]))
        nb_rate = nb["batch_n"] / nb["batch_s"]
        rows.insert(3, (f"Numba, {nb['batch_n']} colonies with prange ({nb['threads']} cores)",
                        f"{nb['batch_s']:.3f}", f"{nb['compile_par_s']:.2f}", f"{nb_rate:.1f}", "-",
                        f"{nb['batch_moves'] * mean_k / nb['batch_s']:.2e}", f"{peak_rss_mb():.0f}",
                        f"{nb_rate / np_rate:.1f}x", median_len(nb["lengths"])))
    fr = fused_rate()
    rows.append(("fused JAX op (this machine's ceiling)", "-", "-", "-", f"{fr:.2e} elements / s", "-", "-", "-", "-"))
    return dict(rows=rows, batch_rates=batch_rates, batch_useful=batch_useful, batch_lengths=batch_lengths,
                np_lengths=np_lengths, np_rate=np_rate, one_rate=1 / warm_one, nb=nb, fused=fr)


def other_workloads(prob, args):
    """The default preset's workload on the built-in map (in this process) and the 512 x 512 map
    case (in its own process, so that its peak RSS is its own): (default or None, big or None)."""
    dflt = None
    if args.default_batch:
        dpre = presets.get_preset("default", prob)
        dconfig = dpre.config.replace(n_iters=args.iters) if args.iters else dpre.config
        dflt = {"config": dconfig, "jax": jax_rows(prob, dpre.params, dconfig, [args.default_batch])}
        if not args.skip_numba:
            dflt["numba"] = numba_rows(prob, dpre.params, dconfig, args.numba_colonies, args.numba_batch)
    big = None
    if not args.skip_big:
        cmd = [sys.executable, os.path.abspath(__file__), "--big-case", "--big-batch", str(args.big_batch),
               "--big-numba-batch", str(args.big_numba_batch), "--big-numba-serial", str(args.big_numba_serial)]
        cmd += ["--skip-numba"] if args.skip_numba else []
        cmd += ["--iters", str(args.iters)] if args.iters else []
        proc = subprocess.run(cmd, capture_output=True, text=True)
        big = json.loads(proc.stdout.strip().splitlines()[-1]) if proc.returncode == 0 else {"error": proc.stderr[-500:]}
    return dflt, big


def print_thesis_table(prob, config, kp, mean_k, th, big):
    v = versions()
    print(f"## Planner benchmark ({v['device']}, {os.cpu_count()} cores, {platform.processor() or platform.machine()})")
    print()
    print(f"jax {v['jax']}, jaxlib {v['jaxlib']}, numpy {v['numpy']}, python {v['python']}; "
          f"thesis preset on the built-in map: {prob.n_nodes} nodes, K = {prob.n_slots} feasible slots "
          f"(padded {kp}, mean {mean_k:.1f}), {config.n_ants} ants x {config.n_iters} iterations, cap {config.max_steps}")
    print()
    print(THESIS_ROW)
    print("|---|---|---|---|---|---|---|---|---|")
    for r in th["rows"]:
        print("| " + " | ".join(r) + " |")
    if big is not None:
        if "error" in big:
            print(f"| 512 x 512 map, spacing 4, radius 40 | failed: {big['error']} |")
        else:
            print(f"| 512 x 512 map, spacing 4, radius 40, default preset | colony {big['colony_s']:.2f} (build {big['build_s']:.1f}) "
                  f"| - | - | {big['n_nodes']} nodes x K = {big['n_slots']} | success {big['success']} | {big['peak_rss_mb']:.0f} | - "
                  f"| {big['length']:.2f} |")
    print()


def print_workloads(args, config, th, dflt, big) -> list[str]:
    """The Numba-vs-JAX rows of the default preset's workloads; returns the check lines."""
    nb = th["nb"]
    checks = [distribution_line("thesis workload", {f"JAX batch {b}": th["batch_lengths"][b] for b in args.batches[-1:]}
                                | {f"NumPy ({args.numpy_colonies})": th["np_lengths"]}
                                | ({f"Numba prange ({nb['batch_n']})": nb["lengths"]} if nb else {}))]
    wl = []
    if dflt is not None:
        wl.append(("default preset, built-in map", dflt["jax"], dflt.get("numba"), args.default_batch, dflt["config"]))
    if big is not None and "jax" in big:
        bj = dict(big["jax"], lengths={args.big_batch: np.asarray(big["jax_lengths"])})
        bj["batch"] = {int(k): v for k, v in bj["batch"].items()}
        bn = dict(big["numba"], lengths=np.asarray(big["numba_lengths"])) if "numba" in big else None
        wl.append(("default preset, 512 x 512 map", bj, bn, args.big_batch, big))
    if not wl:
        return checks
    print("Numba vs JAX on the default preset's workload (acs1997, backtracking walk, drop/move local search); "
          "time per colony, warm; compile apart (Numba: or the load from its on-disk cache):")
    print()
    print("| run | ms per colony | colonies / s | compile (s) | median length (px) |")
    print("|---|---|---|---|---|")
    for label, jx, nbd, b, _cfg in wl:
        for r in ratio_rows(label, jx, nbd, b):
            print("| " + " | ".join(r) + " |")
        checks.append(distribution_line(label, {f"JAX batch {b}": jx["lengths"][b]}
                                        | ({f"Numba prange ({nbd['batch_n']})": nbd["lengths"]} if nbd else {})))
    print()
    for label, _jx, _nbd, _b, cfg in wl:
        steps = (cfg.max_steps, cfg.walk_budget, cfg.n_iters) if not isinstance(cfg, dict) else (
            cfg["max_steps"], cfg["walk_budget"], cfg["n_iters"])
        print(f"{label}: cap {steps[0]}, walk budget {steps[1]} steps, {steps[2]} iterations, {config.n_ants} ants")
    print()
    return checks


def print_footer(checks, th):
    for line in checks:
        print(line)
    print()
    fr, batch_useful, batch_rates, nb = th["fused"], th["batch_useful"], th["batch_rates"], th["nb"]
    if 1024 in batch_useful:
        print(f"JAX batch 1024 reaches {batch_useful[1024] / fr:.1%} of the fused-op ceiling "
              f"(useful candidates / s {batch_useful[1024]:.2e} over {fr:.2e} fused elements / s)")
        print()
    print("What limits the ratio: a batch's walk runs until its slowest ant is done (a done ant still costs a "
          "masked step; NumPy and Numba ants stop at the goal), so useful work is a fraction of nominal; per "
          "candidate the step is a few gathers (weight row, neighbour row, visited flags), an exp and a "
          "two-level roulette, which run below the fused-op ceiling because gathers do not vectorise as well.")
    print()
    print(f"speedup vs numpy at batch 1024: {batch_rates.get(1024, float('nan')) / th['np_rate']:.1f}x")
    nb_rate = nb["batch_n"] / nb["batch_s"] if nb else float("nan")
    print(f"speedup vs numba (parallel) at batch 1024: {batch_rates.get(1024, float('nan')) / nb_rate:.1f}x")


def headline(th, dflt, big, args):
    """(header, rows): colonies / s per workload and implementation (the tables' rows, in short)."""
    nb = th["nb"]
    b = max(th["batch_rates"])
    rows = [("thesis preset", f"{th['np_rate']:.1f}", f"{th['one_rate']:.1f}", f"{th['batch_rates'][b]:.1f} (batch {b})",
             f"{nb['batch_n'] / nb['batch_s']:.1f}" if nb else "-")]
    work = [("default preset", dflt and dflt["jax"], dflt and dflt.get("numba"), args.default_batch)]
    if big is not None and "jax" in big:
        work.append(("default preset, 512 x 512 map", big["jax"], big.get("numba"), args.big_batch))
    for label, jx, nbd, batch in work:
        if not jx:
            continue
        jb = jx["batch"].get(batch, jx["batch"].get(str(batch)))  # the 512 x 512 case's keys come back as text
        rows.append((label, "-", f"{1 / jx['one_s']:.1f}", f"{batch / jb['s']:.1f} (batch {batch})",
                     f"{nbd['batch_n'] / nbd['batch_s']:.1f}" if nbd else "-"))
    return ("workload (colonies / s)", "NumPy", "JAX, one colony", "JAX, batched", "Numba, prange over colonies"), rows


def main(argv=None):
    args = parse_args(argv)
    if args.big_case:
        print(json.dumps(big_case(args)))
        return
    prob = build.build_problem(maps.builtin_map(), maps.THESIS_START, maps.THESIS_GOAL,
                               spacing=10, radius=150, robot_radius=10)
    pre = presets.get_preset("thesis")
    params, config = pre.params, pre.config
    if args.iters:
        config = config.replace(n_iters=args.iters)
    kp = -(-prob.n_slots // config.roulette_block) * config.roulette_block  # the roulette pads each row to this
    mean_k = float(np.mean(np.sum(np.asarray(prob.graph.nbr) >= 0, axis=1)))
    th = thesis_workload(prob, params, config, args, kp, mean_k)
    dflt, big = other_workloads(prob, args)
    with _results.recorded() as rec:
        print_thesis_table(prob, config, kp, mean_k, th, big)
        checks = print_workloads(args, config, th, dflt, big)
        print_footer(checks, th)
    _results.write_results("bench_planner", [(None, rec.getvalue())], headline(th, dflt, big, args),
                           title="Planner benchmark: JAX colonies against NumPy and Numba",
                           folder=_results.results_folder(args), script=__file__, argv=argv)


if __name__ == "__main__":
    main()
