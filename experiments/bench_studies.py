"""Studies benchmark: throughput against a single-problem sweep, resume after SIGKILL, devices,
processes and the memory budget, in one run.

1. **Throughput.** A study of 12 queries on 4 shared maps (3 scenario rows each of arena,
   random-32-32-20, Berlin_0_256 and AR0500SR, at spacings and radii that give 500 - 820 nodes
   per query, the thesis's size) x 4 grid points (q0 x alpha) x ``--seeds`` seeds (64: 3,072
   colonies), the ``thesis`` preset with ``--iters`` iterations (50), run in this process
   (``run_study``, default memory budget): wall time, compiles (study.json's ``compiles``
   against its layout's buckets), colonies / s, and colonies / s against ``sweep.sweep`` of the
   same total size (the same 4 grid points x 12 x ``--seeds`` seeds) on one of its queries (the
   middle query of the bucket of median padded size) with the same config and the same
   colonies per call; and against one sweep per bucket (its middle query, its colonies, its
   chunk: the same work as single-problem sweeps, since queries differ in cost). Compile time
   is measured apart on both sides (the study's ``compile_s``; the sweeps' from JAX's
   compile-duration events), so the warm ratio compares running colonies (the study's layout,
   rows and Parquet files included).
2. **SIGKILL and resume.** A smaller study (the 3 random-32-32-20 rows: one bucket; the same
   grid, seeds and config), cut by a small ``--memory-gb`` into about 6 chunks, run by
   ``fuzzy-acs study run`` in a subprocess, killed with SIGKILL as soon as its first chunk file
   appears, then rerun: chunk files at the kill, chunks the rerun computed, chunks lost (at
   most the one in flight), and its table against an uninterrupted run of the same command
   (``pandas.testing.assert_frame_equal``, exact, every column; waypoints compared as text).
   The killed run and its rerun share a persistent compilation cache (so the rerun does not
   compile; the other runs have none).
3. **Devices.** That study with ``--devices 2`` (two host devices on CPU) against ``--devices
   1`` (the uninterrupted run): the same table, and the ratio of wall times.
4. **Processes.** That study by two processes (``--coordinator localhost:PORT --num-processes 2
   --process-id 0/1``, one device each, one shared ``--out``) against one: the same table, the
   ratio of wall times.
5. **Memory.** The uninterrupted run's peak RSS (``os.wait4`` in a small launcher that forks
   it: a child started straight from this large process would carry this process's peak over
   exec) against the budget plus the baseline, the peak RSS of a process that imports jax,
   pyarrow and the package and runs one tiny colony; also the resumed run's peak (no compile in
   it); with the chunk count and what one chunk of the whole study would need
   (``study.colony_bytes``).

Subprocess wall times are study.json's ``wall_s`` (compiles included; the slowest process when
there are two) and, apart, the whole command (interpreter start, imports, resolve). Every
subprocess gets one CPU device unless ``--devices 2`` asks for two (``XLA_FLAGS`` device counts
are dropped from its environment).

``--small`` is the test suite's smoke run (< 40 s): one bucket of 2 random-32-32-20 rows x 4
seeds x 2 iterations; the in-process study (at the small budget) stands as the uninterrupted
reference and the resumed run's peak RSS as the memory measurement; the run to kill starts
beside the in-process study; devices, processes and the per-bucket sweeps are skipped. Its
numbers mean nothing.

Run: ``python experiments/bench_studies.py`` (about 6 minutes on 2 cores). Prints markdown tables;
the last line reads ``study vs sweep: N.NNx colonies / s (warm), ...``.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import signal
import sys
import tempfile
import time

import jax
import numpy as np
import pandas as pd

from fuzzy_acs_jax.study import (
    DEFAULT_MEMORY_GB,
    Query,
    StudySpec,
    colony_bytes,
    load_results,
    plan_layout,
    resolve,
    run_study,
    summarize,
    sweep,
)
from fuzzy_acs_jax.util import versions

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import _results  # noqa: E402  experiments/_results.py: the results page
from _study_procs import (  # noqa: E402  experiments/_study_procs.py: the subprocesses
    BASELINE,
    Child,
    KillRun,
    cli,
    free_port,
    last_run,
    note,
    same_table,
    stop_children,
)

SHARED = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "maps"))

# label, map file, scenario file, spacing, radius, scenario rows (0-based): 500 - 820 nodes each
CASES = [
    ("arena", "movingai/arena.map", "movingai/arena.map.scen", 2, 12.0, (40, 60, 80)),
    ("random-32-32-20", "movingai/random-32-32-20.map", "movingai/random-32-32-20-random-1.scen", 1, 6.0,
     (102, 153, 204)),
    ("Berlin_0_256", "movingai/Berlin_0_256.map", "movingai/Berlin_0_256.map.scen", 8, 48.0, (232, 348, 465)),
    ("AR0500SR", "anyangle/AR0500SR.map", "anyangle/AR0500SR.map.scen", 6, 36.0, (50, 70, 80)),
]
SUB_CASE = 1  # the subprocess study: random-32-32-20 (one bucket)
GRID = {"q0": [0.5, 0.9], "alpha": [1.0, 2.0]}
PRESET = "thesis"
SUB_CHUNKS = 6  # about this many chunks for the subprocess study


def query(maps_dir, case, n_rows=None) -> Query:
    label, mp, sc, spacing, radius, rows = case
    return Query(map=os.path.join(maps_dir, mp), scen=os.path.join(maps_dir, sc), scen_rows=tuple(rows[:n_rows]),
                 spacing=spacing, radius=radius, robot_radius=0.0)


def spec_of(name, seeds, iters, queries) -> StudySpec:
    return StudySpec(name=name, preset=PRESET, seeds=seeds, config={"n_iters": iters}, grid=GRID, queries=queries)


def toml_text(spec: StudySpec) -> str:
    """The TOML declaration of ``spec`` (the subprocess runs read it)."""
    j = json.dumps  # TOML basic strings and arrays of numbers read like JSON ones
    lines = [f"name = {j(spec.name)}", f"preset = {j(spec.preset)}", f"seeds = {spec.seeds}", "", "[config]"]
    lines += [f"{k} = {j(v)}" for k, v in spec.config.items()] + ["", "[grid]"]
    lines += [f"{k} = {j(v)}" for k, v in spec.grid.items()]
    for q in spec.queries:
        lines += ["", "[[query]]", f"map = {j(q.map)}", f"scen = {j(q.scen)}", f"scen_rows = {j(list(q.scen_rows))}",
                  f"spacing = {q.spacing}", f"radius = {q.radius!r}", f"robot_radius = {q.robot_radius!r}"]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------------------
# The parts
# ----------------------------------------------------------------------------------------------
def compile_timer():
    """A running total of JAX's trace + lowering + backend compile durations in this process, s."""
    total = {"s": 0.0}

    def listen(name, secs, **kw):
        if name.startswith("/jax/core/compile/"):
            total["s"] += secs
    jax.monitoring.register_event_duration_secs_listener(listen)
    total["listener"] = listen
    return total


def timed_sweep(q, config, n_seeds, chunk, compile_total) -> tuple[float, float, int]:
    """(wall s, compile s, colonies) of sweep.sweep on query ``q`` over GRID x n_seeds seeds."""
    c0 = compile_total["s"]
    t = time.perf_counter()
    sw = sweep(q.problem, GRID, list(range(n_seeds)), config, q.params, chunk=chunk)
    jax.block_until_ready(sw.result.best_length)
    return time.perf_counter() - t, compile_total["s"] - c0, int(np.size(sw.result.best_length))


def throughput(study, folder, memory_gb, compile_total, maps_dir, devices=None) -> dict:
    """The study in this process, then sweeps of the same size: one on the middle query of the
    bucket of median padded size, and one per bucket (its middle query, its colonies)."""
    res = run_study(study, folder, memory_gb=memory_gb, devices=devices, progress=sys.stderr.isatty())
    df = load_results(folder)
    meta = df.attrs["study"]
    layout = plan_layout(study, memory_gb)
    assert [b.chunk for b in layout] == [b["chunk"] for b in meta["layout"]["buckets"]]
    n_pts = len(study.points)
    bk = sorted(layout, key=lambda b: b.shape[0] * b.shape[1])[len(layout) // 2]
    q = study.queries[bk.queries[len(bk.queries) // 2]]
    note(f"sweep: {n_pts} grid points x {len(df) // n_pts} seeds on query {q.index}")
    one = timed_sweep(q, bk.config, len(df) // n_pts, bk.chunk, compile_total)
    per = [0.0, 0.0, 0]
    if len(layout) > 1:
        note(f"sweeps: one per bucket ({len(layout)})")
        for b in layout:
            r = timed_sweep(study.queries[b.queries[len(b.queries) // 2]], b.config, len(b.trials) // n_pts, b.chunk,
                            compile_total)
            per = [x + y for x, y in zip(per, r)]
    label = next(c[0] for c in CASES if os.path.join(maps_dir, c[1]) == q.map)
    return {"df": df, "folder": folder, "n": len(df), "queries": len(study.queries), "points": n_pts,
            "seeds": len(study.seeds), "wall_s": res.wall_s, "compile_s": res.compile_s,
            "compiles": meta["compiles"], "buckets": len(meta["layout"]["buckets"]),
            "chunks": meta["layout"]["n_chunks"], "padding": meta["layout"]["padding"],
            "sweep": one, "sweeps": per if len(layout) > 1 else None, "sweep_chunk": bk.chunk, "config": bk.config,
            "sweep_chunks": sum(b.n_chunks for b in layout),
            "sweep_query": f"query {q.index}: {label} row {q.scen_row} ({q.problem.n_nodes} nodes, "
                           f"K = {q.problem.n_slots})",
            "nodes": [f"{x.problem.n_nodes} x {x.problem.n_slots}" for x in study.queries]}


def sub_budget(study) -> tuple[float, int, float]:
    """A --memory-gb that cuts ``study`` into about SUB_CHUNKS chunks; chunks; one-chunk GB."""
    one = plan_layout(study, 1e6)[0]
    per = colony_bytes(one.shape, one.config, study.queries[0].problem.graph.rays.shape[1])
    memory_gb = float(f"{per * -(-study.n_trials // SUB_CHUNKS) / 2 ** 30:.3g}")
    return memory_gb, sum(b.n_chunks for b in plan_layout(study, memory_gb)), per * study.n_trials / 2 ** 30


def study_cmd(spec_path, out, memory_gb, *extra) -> list[str]:
    return cli() + ["study", "run", spec_path, "--out", out, "--memory-gb", f"{memory_gb:g}", "--quiet", *extra]


def log_path(root, name) -> str:
    os.makedirs(os.path.join(root, "logs"), exist_ok=True)
    return os.path.join(root, "logs", name + ".log")


def start_kill(spec_path, memory_gb, root) -> KillRun:
    """The run to kill, and meanwhile the baseline-RSS process. The killed run and its rerun share
    a persistent compilation cache (the rerun loads the program the killed run compiled), so the
    rerun's peak RSS is the chunks' without a compile."""
    cache = os.path.join(root, "jax-cache")
    kill_dir = os.path.join(root, "killed")
    kill = KillRun(study_cmd(spec_path, kill_dir, memory_gb, "--devices", "1"), kill_dir, log_path(root, "killed"),
                   cache)
    kill.baseline = Child([sys.executable, "-c", BASELINE], log_path(root, "baseline"))
    return kill


def subprocess_parts(spec_path, memory_gb, n_chunks, root, small, ref_folder=None, kill=None) -> dict:
    """Reference, SIGKILL + resume, 2 devices, 2 processes, memory: ``fuzzy-acs study run``."""
    cache = os.path.join(root, "jax-cache")
    cmd = lambda out, *extra: study_cmd(spec_path, out, memory_gb, *extra)
    log = lambda name: log_path(root, name)
    out = {}

    if ref_folder is None:
        note("subprocess: uninterrupted, --devices 1")
        ref_folder = os.path.join(root, "ref")
        r = Child(cmd(ref_folder, "--devices", "1"), log("ref")).check()
        out.update(ref_wall=last_run(ref_folder)["wall_s"], ref_cmd_wall=r["wall_s"], peak_mb=r["peak_rss_mb"],
                   peak_of="the uninterrupted run (it compiles its program)")
    ref_df = load_results(ref_folder)

    if kill is None:
        note("subprocess: SIGKILL after the first chunk file, then rerun")
        kill = start_kill(spec_path, memory_gb, root)
    kill.join()
    kill_dir = kill.folder
    killed, at_kill, temps = kill.result, kill.at_kill, kill.temps
    out["baseline_mb"] = kill.baseline.check()["peak_rss_mb"]
    note("subprocess: the same command again (resume)")
    rerun = Child(cmd(kill_dir, "--devices", "1"), log("resumed"), cache).check()
    run = last_run(kill_dir)
    out["rerun_peak_mb"] = rerun["peak_rss_mb"]
    if small:
        out.update(peak_mb=rerun["peak_rss_mb"], peak_of="the resumed run (--small; its program from the persistent cache)")
    # The killed process runs its chunks in order: it was inside the chunk after its last file (or
    # just between two), so at most that one is lost; no finished chunk is run again when the
    # rerun computes exactly the chunks without a file.
    was_killed = killed["rc"] == -signal.SIGKILL
    out.update(killed_rc=killed["rc"], at_kill=at_kill, temps_left=temps, rerun_chunks=run["chunks_run"],
               finished=run["finished"], rerun_exact=run["chunks_run"] == n_chunks - at_kill,
               lost=int(was_killed and at_kill < n_chunks))
    out["resume_equal"], out["resume_diff"] = same_table(load_results(kill_dir), ref_df)
    if small:
        return out

    note("subprocess: --devices 2")
    dev_dir = os.path.join(root, "devices2")
    r = Child(cmd(dev_dir, "--devices", "2"), log("devices2")).check()
    out.update(dev2_wall=last_run(dev_dir)["wall_s"], dev2_cmd_wall=r["wall_s"])
    out["dev2_equal"], out["dev2_diff"] = same_table(load_results(dev_dir), ref_df)

    note("subprocess: 2 processes")
    proc_dir = os.path.join(root, "processes2")
    port = free_port()
    kids = [Child(cmd(proc_dir, "--devices", "1", "--coordinator", f"localhost:{port}", "--num-processes", "2",
                      "--process-id", str(i)), log(f"process{i}")) for i in range(2)]
    rs = [k.check() for k in kids]
    run = last_run(proc_dir)
    out.update(proc2_wall=run["wall_s"], proc2_cmd_wall=max(r["wall_s"] for r in rs), proc2_compiles=run["compiles"])
    out["proc2_equal"], out["proc2_diff"] = same_table(load_results(proc_dir), ref_df)
    return out


# ----------------------------------------------------------------------------------------------
def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=64, help="seeds per query and grid point (default 64)")
    ap.add_argument("--iters", type=int, default=50, help="iterations per colony (default 50)")
    ap.add_argument("--maps", default=SHARED, help="folder of the shared benchmark maps")
    ap.add_argument("--small", action="store_true", help="the test suite's smoke run (< 40 s)")
    _results.add_args(ap, runs=True)
    args = ap.parse_args(argv)
    _results.runs_folder(args)
    if args.small:
        args.seeds, args.iters = min(args.seeds, 4), 2
    return args


def run_parts(args) -> dict:
    """The throughput study and the subprocess parts, in a folder of their own (``--runs`` or a
    temporary one): a dict of what the tables print."""
    with contextlib.ExitStack() as stack:
        compile_total = compile_timer()
        stack.callback(jax.monitoring.unregister_event_duration_listener, compile_total["listener"])
        root = args.runs or stack.enter_context(tempfile.TemporaryDirectory(prefix="bench-studies-"))
        os.makedirs(root, exist_ok=True)
        stack.callback(stop_children)  # before the folder goes, on any error
        sub_case = CASES[SUB_CASE]
        sub_spec = spec_of("bench-sub", args.seeds, args.iters, [query(args.maps, sub_case, 2 if args.small else None)])
        sub_path = os.path.join(root, "sub.toml")
        with open(sub_path, "w") as fh:
            fh.write(toml_text(sub_spec))
        sub_study = resolve(sub_spec)
        memory_gb, n_chunks, one_chunk_gb = sub_budget(sub_study)

        t = time.perf_counter()
        if args.small:  # the small study stands for the throughput study and the reference run
            study, budget, cases = sub_study, memory_gb, [sub_case]
        else:
            cases = CASES
            study = resolve(spec_of("bench-throughput", args.seeds, args.iters, [query(args.maps, c) for c in CASES]))
            budget = DEFAULT_MEMORY_GB
        resolve_s = time.perf_counter() - t
        # --small: the run to kill (and the baseline) start now, beside the in-process study
        kill = start_kill(sub_path, memory_gb, root) if args.small else None
        note(f"throughput study: {study.n_trials} colonies")
        tp = throughput(study, os.path.join(root, "throughput"), budget, compile_total, args.maps,
                        devices=1 if args.small else None)
        sub = subprocess_parts(sub_path, memory_gb, n_chunks, root, args.small,
                               ref_folder=tp["folder"] if args.small else None, kill=kill)
    return dict(tp=tp, sub=sub, cases=cases, sub_case=sub_case, sub_study=sub_study, memory_gb=memory_gb,
                n_chunks=n_chunks, one_chunk_gb=one_chunk_gb, resolve_s=resolve_s)


def _rate(wall, comp, n):
    return n / (wall - comp), n / wall


def print_throughput(args, r, total, load0) -> list:
    """The head and the throughput tables; returns the study-vs-sweep ratios [(warm, with compile)]."""
    tp = r["tp"]
    v = versions()
    cfg = tp["config"]
    print(f"## Studies benchmark ({v['device']}, {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
          f"{total:.0f} s in all{', --small' if args.small else ''})")
    print()
    print(f"1-minute load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end (other work on this "
          "machine shares its cores; the ratios below are as noisy as that).")
    print()
    print(f"jax {v['jax']}, jaxlib {v['jaxlib']}, numpy {v['numpy']}, pandas {pd.__version__}, python {v['python']}; "
          f"{PRESET} preset, {cfg.n_ants} ants x {cfg.n_iters} iterations, cap {cfg.max_steps}; grid "
          + " x ".join(f"{k} {vals}" for k, vals in GRID.items()) + "; point robot")
    print()
    n_rows = 2 if args.small else None
    print(f"### Throughput: {tp['queries']} queries x {tp['points']} grid points x {tp['seeds']} seeds = "
          f"{tp['n']} colonies")
    print()
    print("Queries: " + "; ".join(f"{c[0]} rows {', '.join(map(str, c[5][:n_rows]))} (spacing {c[3]}, radius {c[4]:g})"
                                  for c in r["cases"]) + f". Resolve (problems and optima) {r['resolve_s']:.1f} s, apart.")
    print()
    warm_s, cold_s = _rate(tp["wall_s"], tp["compile_s"], tp["n"])
    refs = [(f"sweep, {tp['sweep_query']}, chunk {tp['sweep_chunk']}", tp["sweep"], 1,
             -(-tp["sweep"][2] // tp["sweep_chunk"]))]
    if tp["sweeps"]:
        refs.append(("sweeps, one per bucket (its middle query, its colonies, its chunk)", tp["sweeps"],
                     tp["buckets"], tp["sweep_chunks"]))
    ratios = [(warm_s / _rate(*x)[0], cold_s / _rate(*x)[1]) for _, x, _, _ in refs]
    print("| run | colonies | wall (s) | compile (s) | compiles | buckets | chunks | colonies / s (warm) | "
          "colonies / s (with compile) | study vs this (warm) | study vs this (with compile) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print(f"| study, run_study (padding {tp['padding']:.1%}) | {tp['n']} | {tp['wall_s']:.1f} | {tp['compile_s']:.1f} | "
          f"{tp['compiles']} | {tp['buckets']} | {tp['chunks']} | {warm_s:.1f} | {cold_s:.1f} | - | - |")
    for (name, (wall, comp, n), compiles, chunks), (w, c) in zip(refs, ratios):
        print(f"| {name} | {n} | {wall:.1f} | {comp:.1f} | {compiles} | - | {chunks} | {_rate(wall, comp, n)[0]:.1f} | "
              f"{_rate(wall, comp, n)[1]:.1f} | {w:.2f}x | {c:.2f}x |")
    print()
    print("Warm: wall time less compile time. The study's wall includes its layout, host transfers, rows and "
          "Parquet files; a sweep's, its host transfers.")
    print()
    print_queries(tp)
    return ratios


def print_queries(tp):
    print("| query | map | scen row | nodes x K | runs | success | median gap % | p90 gap % | optimal |")
    print("|---|---|---|---|---|---|---|---|---|")
    df = tp["df"]
    for r in summarize(df, by="query").to_dict("records"):
        first = df[df["query"] == r["query"]].iloc[0]
        gap = ("-", "-", "-") if r["median_gap"] is None else (
            f"{r['median_gap']:.3f}", f"{r['p90_gap']:.3f}", f"{r['optimal']:.0%}")
        print(f"| {r['query']} | {os.path.splitext(os.path.basename(first['map']))[0]} | {first['scen_row']} | "
              f"{tp['nodes'][r['query']]} | {r['runs']} | {r['success']:.0%} | {' | '.join(gap)} |")
    print()


def print_subprocesses(args, r):
    """The resume, devices and processes table and the SIGKILL line."""
    sub, memory_gb, n_chunks = r["sub"], r["memory_gb"], r["n_chunks"]
    print("### Resume, devices, processes, memory: `fuzzy-acs study run` in subprocesses")
    print()
    print(f"Study: {r['sub_case'][0]} rows {', '.join(map(str, r['sub_study'].spec.queries[0].scen_rows))}, the same "
          f"grid, seeds and config: {r['sub_study'].n_trials} colonies in one bucket; --memory-gb {memory_gb:g} -> "
          f"{n_chunks} chunks (one chunk of the whole study would need {r['one_chunk_gb']:.3f} GB by colony_bytes).")
    print()
    print("| run | study wall (s) | command wall (s) | table equal to the uninterrupted run | wall ratio vs 1 device, 1 process |")
    print("|---|---|---|---|---|")
    if args.small:
        print("| uninterrupted: the in-process throughput study (--small) | - | - | - | - |")
    else:
        print(f"| uninterrupted, --devices 1 | {sub['ref_wall']:.1f} | {sub['ref_cmd_wall']:.1f} | - | 1.00 |")
    print(f"| SIGKILL after the first chunk file, then the same command | - | - | {_eq(sub, 'resume')} | - |")
    if args.small:
        print("| --devices 2; 2 processes | skipped (--small) | | | |")
    else:
        print(f"| --devices 2 | {sub['dev2_wall']:.1f} | {sub['dev2_cmd_wall']:.1f} | {_eq(sub, 'dev2')} | "
              f"{sub['ref_wall'] / sub['dev2_wall']:.2f}x faster |")
        print(f"| 2 processes x 1 device (--coordinator localhost; {sub['proc2_compiles']} compiles) | "
              f"{sub['proc2_wall']:.1f} | {sub['proc2_cmd_wall']:.1f} | {_eq(sub, 'proc2')} | "
              f"{sub['ref_wall'] / sub['proc2_wall']:.2f}x faster |")
    print()
    print(f"SIGKILL: exit {sub['killed_rc']}, {sub['at_kill']} of {n_chunks} chunk files on disk at the kill "
          f"({sub['temps_left']} temporary file(s) left); the rerun computed {sub['rerun_chunks']} chunks and finished "
          f"the study: {sub['finished']}; chunks lost: {sub['lost']} (the one in flight); "
          + ("no finished chunk was run again." if sub["rerun_exact"] else "SOME FINISHED CHUNKS WERE RUN AGAIN."))
    print()


def print_memory(args, r, ratios) -> bool:
    """The memory table and the summary line; returns whether the peak stayed within the budget."""
    sub, memory_gb, n_chunks, tp = r["sub"], r["memory_gb"], r["n_chunks"], r["tp"]
    budget_mb = memory_gb * 1024
    within = sub["peak_mb"] <= sub["baseline_mb"] + budget_mb
    print("| memory | MB |")
    print("|---|---|")
    print(f"| budget, --memory-gb {memory_gb:g} ({n_chunks} chunks; one chunk would need "
          f"{r['one_chunk_gb'] * 1024:.0f}) | {budget_mb:.0f} |")
    print(f"| baseline: peak RSS of a process that imports jax, pyarrow and the package and runs one tiny colony | "
          f"{sub['baseline_mb']:.0f} |")
    print(f"| peak RSS of {sub['peak_of']} | {sub['peak_mb']:.0f} |")
    if not args.small:
        print(f"| peak RSS of the resumed run after the SIGKILL ({sub['rerun_chunks']} chunks; its program from the "
              f"persistent compilation cache the killed run filled, no compile) | {sub['rerun_peak_mb']:.0f} |")
    print(f"| peak - baseline | {sub['peak_mb'] - sub['baseline_mb']:.0f} ({'within' if within else 'OVER'} the "
          "budget) |")
    if not args.small:
        print(f"| resumed peak - baseline | {sub['rerun_peak_mb'] - sub['baseline_mb']:.0f} |")
    print()
    parts = [f"study vs sweep: {ratios[0][0]:.2f}x colonies / s (warm), {ratios[0][1]:.2f}x with compiles"
             + (f" (vs one sweep per bucket: {ratios[1][0]:.2f}x, {ratios[1][1]:.2f}x)" if len(ratios) > 1 else ""),
             f"compiles {tp['compiles']} <= buckets {tp['buckets']}: {tp['compiles'] <= tp['buckets']}",
             f"resume equal: {sub['resume_equal']}, chunks lost {sub['lost']}"]
    if not args.small:
        parts.append(f"2 devices {sub['ref_wall'] / sub['dev2_wall']:.2f}x (equal: {sub['dev2_equal']}), "
                     f"2 processes {sub['ref_wall'] / sub['proc2_wall']:.2f}x (equal: {sub['proc2_equal']})")
    parts.append(f"peak {sub['peak_mb']:.0f} MB <= baseline {sub['baseline_mb']:.0f} + budget {budget_mb:.0f} MB: "
                 f"{within}")
    print("; ".join(parts))
    return within


def headline(r, within):
    """(header, rows): the study against the sweeps (warm colonies / s), the resume, the memory."""
    tp, sub = r["tp"], r["sub"]
    rows = [(f"`run_study`, {tp['buckets']} shape bucket(s)", tp["n"], f"{tp['wall_s']:.1f}", tp["compiles"],
             f"{_rate(tp['wall_s'], tp['compile_s'], tp['n'])[0]:.1f}")]
    sweeps = [("one `sweep` on one query", tp["sweep"], 1)]
    if tp["sweeps"]:
        sweeps.append(("one `sweep` per bucket", tp["sweeps"], tp["buckets"]))
    rows += [(name, n, f"{wall:.1f}", compiles, f"{_rate(wall, comp, n)[0]:.1f}")
             for name, (wall, comp, n), compiles in sweeps]
    rows.append(("killed after the first chunk, then rerun", "-", "-", "-",
                 "table equal" if sub["resume_equal"] else "TABLE DIFFERS"))
    rows.append(("peak RSS within baseline + --memory-gb", "-", "-", "-",
                 f"{'yes' if within else 'NO'} ({sub['peak_mb']:.0f} MB)"))
    return ("run", "colonies", "wall (s)", "compiles", "colonies / s (warm)"), rows


def main(argv=None):
    args = parse_args(argv)
    if not os.path.isdir(args.maps):
        sys.exit(f"bench_studies.py: the shared maps are not at {args.maps} (--maps)")
    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    r = run_parts(args)
    total = time.perf_counter() - t0
    with _results.recorded() as rec:
        ratios = print_throughput(args, r, total, load0)
        print_subprocesses(args, r)
        within = print_memory(args, r, ratios)
    _results.write_results("bench_studies", [(None, rec.getvalue())], headline(r, within),
                           title="Studies benchmark: throughput, resume, devices, processes, memory",
                           folder=_results.results_folder(args, args.small), script=__file__, argv=argv)


def _eq(sub, key):
    return "yes" if sub[f"{key}_equal"] else f"NO: {sub[f'{key}_diff']}"


if __name__ == "__main__":
    main()
