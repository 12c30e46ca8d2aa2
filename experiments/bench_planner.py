"""Planner benchmark: JAX colonies vs the NumPy reference, in one run.

Thesis size: the built-in map (379 x 275 px), spacing 10, radius 150, robot radius 10, the
``thesis`` preset (10 ants x 100 iterations, cap 10). Prints a markdown table with the device and
versions; the last line reads ``speedup vs numpy at batch 1024: N.Nx``.

Method: every JAX number is measured after a warm-up call, with ``block_until_ready``; compile
time is measured apart (``lower().compile()``). The NumPy reference (``reference_numpy.py``) runs
``--numpy-colonies`` colonies with different seeds in the same process. Candidate evaluations:
*nominal* = what the batched program computes (colonies x iterations x ants x cap x padded slots),
*useful* = the moves the ants really made x the feasible slots of the node they left (mean K).
The "fused op" row measures a simple fused elementwise + reduction JAX program on this machine,
the practical ceiling for per-candidate work. Peak memory is the process's peak RSS; the
512 x 512 map case runs in its own process so that its peak is its own.

Run: ``python experiments/bench_planner.py`` (about 2 minutes on 2 cores).
"""
from __future__ import annotations

import argparse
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

from fuzzy_acs_jax import colony, maps, presets, problem
from fuzzy_acs_jax.io import versions
from fuzzy_acs_jax.reference_numpy import solve_numpy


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


def big_case() -> dict:
    """A 512 x 512 map at spacing 4, radius 40, default preset: memory of build + one colony."""
    rng = np.random.default_rng(0)
    occ = np.zeros((512, 512), bool)
    yy, xx = np.mgrid[0:512, 0:512]
    for _ in range(60):
        cx, cy, r = rng.integers(20, 492), rng.integers(20, 492), rng.integers(6, 22)
        occ |= (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
    occ[:12, :12] = occ[-12:, -12:] = False
    t = time.perf_counter()
    prob = problem.build_problem(maps.from_array(occ), (4, 4), (507, 507), spacing=4, radius=40, robot_radius=2)
    build = time.perf_counter() - t
    pre = presets.get_preset("default", prob)
    t = time.perf_counter()
    res = colony.run_colony(prob, pre.params, pre.config, seed=0)
    run = time.perf_counter() - t
    return {"n_nodes": prob.n_nodes, "n_slots": prob.n_slots, "build_s": build, "colony_s": run,
            "success": bool(res.success), "length": float(res.best_length), "peak_rss_mb": peak_rss_mb()}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024])
    ap.add_argument("--numpy-colonies", type=int, default=10)
    ap.add_argument("--iters", type=int, default=None, help="iterations per colony (default: the preset's 100)")
    ap.add_argument("--big-case", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--skip-big", action="store_true", help="skip the 512 x 512 memory case")
    args = ap.parse_args()
    if args.big_case:
        print(json.dumps(big_case()))
        return

    prob = problem.build_problem(maps.builtin_map(), maps.THESIS_START, maps.THESIS_GOAL,
                                 spacing=10, radius=150, robot_radius=10)
    pre = presets.get_preset("thesis")
    params, config = pre.params, pre.config
    if args.iters:
        config = config.replace(n_iters=args.iters)
    g = prob.graph
    kp = -(-prob.n_slots // config.roulette_block) * config.roulette_block  # the roulette pads each row to this
    mean_k = float(np.mean(np.sum(np.asarray(g.nbr) >= 0, axis=1)))
    rows = []

    # One colony: compile apart, then warm.
    t = time.perf_counter()
    compiled = colony.make_solver(config).lower(g, params, jax.random.key(0)).compile()
    compile_one = time.perf_counter() - t
    jax.block_until_ready(compiled(g, params, jax.random.key(0)))
    warm_one, out1 = timed(lambda: compiled(g, params, jax.random.key(1)), repeat=5)

    # NumPy reference, same process, several seeds.
    t = time.perf_counter()
    np_moves = 0
    for s in range(args.numpy_colonies):
        np_moves += solve_numpy(prob, params, config, seed=s)["moves"]
    np_time = (time.perf_counter() - t) / args.numpy_colonies
    np_rate = 1.0 / np_time
    rss_before_batches = peak_rss_mb()

    batch_rates = {}
    for b in args.batches:
        keys = jax.vmap(jax.random.key)(jnp.arange(b))
        t = time.perf_counter()
        comp = colony.make_solver(config, batched=True).lower(g, params, keys).compile()
        c_time = time.perf_counter() - t
        jax.block_until_ready(comp(g, params, keys))
        dt, out = timed(lambda: comp(g, params, keys), repeat=2 if b <= 64 else 1)
        moves = float(np.sum(np.asarray(out.moves)))
        nominal = b * config.n_iters * config.n_ants * config.max_steps * kp
        useful = moves * mean_k
        batch_rates[b] = b / dt
        rows.append((f"JAX, batch {b}", f"{dt:.3f}", f"{c_time:.2f}", f"{b / dt:.1f}", f"{nominal / dt:.2e}",
                     f"{useful / dt:.2e}", f"{peak_rss_mb():.0f}", f"{b / dt / np_rate:.1f}x"))
    np_useful = np_moves / args.numpy_colonies * mean_k / np_time
    rows.insert(0, (f"NumPy reference, 1 colony (mean of {args.numpy_colonies} seeds)", f"{np_time:.3f}", "-",
                    f"{np_rate:.1f}", "-", f"{np_useful:.2e}", f"{rss_before_batches:.0f}", "1.0x"))
    rows.insert(1, ("JAX, one colony (warm)", f"{warm_one:.4f}", f"{compile_one:.2f}", f"{1 / warm_one:.1f}", "-",
                    f"{float(np.sum(np.asarray(out1.moves))) * mean_k / warm_one:.2e}", f"{rss_before_batches:.0f}",
                    f"{(1 / warm_one) / np_rate:.1f}x"))
    fr = fused_rate()
    rows.append(("fused JAX op (this machine's ceiling)", "-", "-", "-", f"{fr:.2e} elements / s", "-", "-", "-"))

    big = None
    if not args.skip_big:
        proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--big-case"], capture_output=True, text=True)
        big = json.loads(proc.stdout.strip().splitlines()[-1]) if proc.returncode == 0 else {"error": proc.stderr[-500:]}

    v = versions()
    print(f"## Planner benchmark ({v['device']}, {os.cpu_count()} cores, {platform.processor() or platform.machine()})")
    print()
    print(f"jax {v['jax']}, jaxlib {v['jaxlib']}, numpy {v['numpy']}, python {v['python']}; "
          f"thesis preset on the built-in map: {prob.n_nodes} nodes, K = {prob.n_slots} feasible slots "
          f"(padded {kp}, mean {mean_k:.1f}), {config.n_ants} ants x {config.n_iters} iterations, cap {config.max_steps}")
    print()
    print("| run | time per call (s) | compile (s) | colonies / s | candidates / s, nominal | candidates / s, useful | peak RSS (MB) | vs NumPy |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    if big is not None:
        if "error" in big:
            print(f"| 512 x 512 map, spacing 4, radius 40 | failed: {big['error']} |")
        else:
            print(f"| 512 x 512 map, spacing 4, radius 40, default preset | colony {big['colony_s']:.2f} (build {big['build_s']:.1f}) "
                  f"| - | - | {big['n_nodes']} nodes x K = {big['n_slots']} | success {big['success']} | {big['peak_rss_mb']:.0f} | - |")
    print()
    print("What limits the ratio: the batched walk computes every ant's full cap of steps (a done ant "
          "still costs a masked step; NumPy ants stop at the goal), so useful work is a fraction of nominal; "
          "per candidate the step is a few gathers (weight row, neighbour row, visited flags) and a two-level "
          "roulette, which run below the fused-op ceiling because gathers do not vectorise as well.")
    print()
    print(f"speedup vs numpy at batch 1024: {batch_rates.get(1024, float('nan')) / np_rate:.1f}x")


if __name__ == "__main__":
    main()
