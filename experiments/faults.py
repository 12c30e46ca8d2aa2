"""Fault injection on `fuzzy-acs study run` (issue 20): do the tables stay right, and do the
commands fail politely?

Every run is the CLI in a subprocess, on one study of one-colony chunks (a seeded random 32 x 32
map, 20 % blocked; ``--seeds`` seeds -> as many chunks). The faults:

1. **SIGKILL at seeded random times** (plus one in the first second and one near the end), each
   followed by a resume: are finished chunks ever lost or rewritten (their mtimes), and does the
   final table equal the uninterrupted run's?
2. **Broken chunks**: in a finished copy, chunk 1 replaced by a copy of chunk 2, chunk 3 truncated,
   chunk 4 garbage, a stray extra chunk file: `study report` must refuse naming them, a resume must
   recompute exactly those three, and the table then equals the reference.
3. **Two different specs started together** into one new folder: one must be refused (exit 2,
   naming the holder), the other finish with its own table.
4. **A full disk** (RLIMIT_FSIZE of 4 kB: every chunk write fails): one line, no traceback, then a
   resume without the limit gives the reference table.
5. **SIGINT and SIGTERM** mid-run: exit 130 / 143 with one line, no temporary file left.

Counted for each: silently wrong tables (a command said done and the table differs), lost
finished chunks, tracebacks on stderr. ``--small`` is the suite's smoke run.
"""
from __future__ import annotations

import argparse
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import _results
import numpy as np

SPEC = """name = "{name}"
preset = "acs1997"
seeds = {seeds}
[config]
n_iters = {iters}
n_ants = 4
[[query]]
map = "m.txt"
start = [1, 1]
goal = [30, 30]
spacing = 2
radius = 8
"""


def make_spec(folder, name, seeds, iters):
    os.makedirs(folder, exist_ok=True)
    rng = np.random.default_rng(7)
    occ = (rng.random((32, 32)) < 0.2).astype(int)
    occ[:4, :4] = 0
    occ[-4:, -4:] = 0
    np.savetxt(os.path.join(folder, "m.txt"), occ, fmt="%d")
    path = os.path.join(folder, f"{name}.toml")
    with open(path, "w") as fh:
        fh.write(SPEC.format(name=name, seeds=seeds, iters=iters))
    return path


def cli(*args, limit_fsize=None):
    def pre():
        if limit_fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_fsize, limit_fsize))
    return subprocess.Popen([sys.executable, "-m", "fuzzy_acs_jax.cli", "study", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=pre)


def run_study(spec, out, **kw):
    p = cli("run", spec, "--out", out, "--memory-gb", "0.00001", "--quiet", **kw)
    stdout, stderr = p.communicate()
    return p.returncode, stderr


def table(out):
    from fuzzy_acs_jax.study import load_results

    df = load_results(out)
    return df.drop(columns=["map", "waypoints"]), [list(map(tuple, w)) for w in df["waypoints"]]


def same(out, ref) -> bool:
    try:
        a = table(out)
    except Exception:
        return False
    return a[0].equals(ref[0]) and a[1] == ref[1]


def chunks(out):
    """{chunk file: mtime} of a folder ({} before it exists)."""
    if not os.path.isdir(out):
        return {}
    return {f: os.stat(os.path.join(out, f)).st_mtime_ns for f in os.listdir(out) if f.startswith("chunk-")}


def tracebacks(*errs):
    return sum("Traceback" in e for e in errs)


def kills(spec, root, ref, n_kills, full_s, rng):
    out = os.path.join(root, "killed")
    lost = rewritten = tb = 0
    times = [0.5] + [rng.uniform(1.0, full_s) for _ in range(n_kills - 2)] + [0.95 * full_s]
    for t in times:
        before = chunks(out)
        p = cli("run", spec, "--out", out, "--memory-gb", "0.00001", "--quiet")
        time.sleep(t)
        p.kill()
        _, err = p.communicate()
        tb += tracebacks(err)
        after = chunks(out)
        lost += sum(f not in after for f in before)
        rewritten += sum(f in after and after[f] != m for f, m in before.items())
    before = chunks(out)
    rc, err = run_study(spec, out)
    after = chunks(out)
    rewritten += sum(after[f] != m for f, m in before.items() if f in after)
    wrong = int(rc == 0 and not same(out, ref))
    return ["SIGKILL at random times + resume", len(times), wrong, lost + rewritten, tb + tracebacks(err),
            f"{len(before)} of {len(after)} chunks were done before the last resume"]


def broken(spec, ref_out, root, ref):
    out = os.path.join(root, "broken")
    shutil.copytree(ref_out, out)
    c = lambda i: os.path.join(out, f"chunk-{i:06d}.parquet")  # noqa: E731
    shutil.copy(c(2), c(1))
    with open(c(3), "r+b") as fh:
        fh.truncate(os.path.getsize(c(3)) // 2)
    with open(c(4), "wb") as fh:
        fh.write(b"PAR1 garbage PAR1")
    shutil.copy(c(2), c(999))
    p = cli("report", out)
    _, rep_err = p.communicate()
    refused = p.returncode == 2 and "chunk-000001.parquet" in rep_err
    rc, err = run_study(spec, out)
    recomputed = err.count("recomputing it")
    wrong = int(not refused) + int(rc == 0 and not same(out, ref))
    return ["swap / truncate / garbage / stray chunk", 1, wrong, 0, tracebacks(rep_err, err),
            f"report refused: {refused}; resume recomputed {recomputed} of 3"]


def two_specs(spec, other, root, ref):
    out = os.path.join(root, "two")
    ps = [cli("run", s, "--out", out, "--memory-gb", "0.00001", "--quiet") for s in (spec, other)]
    res = [p.communicate() + (p.returncode,) for p in ps]
    codes = sorted(r[2] for r in res)
    refused = codes == [0, 2] and any("is writing this folder" in r[1] for r in res)
    winner = spec if res[0][2] == 0 else other
    ok = refused and (winner != spec or same(out, ref))
    return ["two different specs into one folder", 1, int(not ok), 0, tracebacks(*(r[1] for r in res)),
            f"exit statuses {codes}"]


def full_disk(spec, root, ref):
    out = os.path.join(root, "full")
    rc, err = run_study(spec, out, limit_fsize=4096)
    lines = [ln for ln in err.splitlines() if ln.strip()]  # JAX may warn first that its cache cannot be written
    polite = rc == 1 and bool(lines) and lines[-1].startswith("fuzzy-acs study run: error:") and "too large" in lines[-1]
    rc2, err2 = run_study(spec, out)
    wrong = int(not polite) + int(rc2 == 0 and not same(out, ref))
    return ["disk full (RLIMIT_FSIZE 4 kB), then resume", 1, wrong, 0, tracebacks(err, err2),
            f"first run: exit {rc}, {len(lines)} line(s)"]


def signals(spec, root, ref):
    rows_ok, tb = 0, 0
    for sig, code in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
        out = os.path.join(root, f"sig{int(sig)}")
        p = cli("run", spec, "--out", out, "--memory-gb", "0.00001", "--quiet")
        while not (os.path.isdir(out) and any(f.startswith("chunk-") for f in os.listdir(out))) and p.poll() is None:
            time.sleep(0.02)
        p.send_signal(sig)
        _, err = p.communicate()
        tb += tracebacks(err)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        temps = [f for f in os.listdir(out) if f.startswith(".tmp-")]
        rows_ok += p.returncode == code and len(lines) == 1 and "rerun the same command" in lines[0] and not temps
        rc, err = run_study(spec, out)
        rows_ok -= int(rc == 0 and not same(out, ref))
    return ["SIGINT / SIGTERM mid-run, then resume", 2, 2 - rows_ok, 0, tb, f"{rows_ok} of 2 polite and equal"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=72, help="colonies = chunks (default 72)")
    ap.add_argument("--iters", type=int, default=200, help="colony iterations (default 200)")
    ap.add_argument("--kills", type=int, default=10, help="SIGKILLs (default 10, at least 2)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill times (default 0)")
    ap.add_argument("--small", action="store_true", help="the suite's smoke run: 12 chunks, 2 kills")
    _results.add_args(ap)
    args = ap.parse_args(argv)
    if args.small:
        args.seeds, args.iters, args.kills = 12, 40, 2
    rng = random.Random(args.seed)
    t_all = time.perf_counter()
    with tempfile.TemporaryDirectory() as root:
        spec = make_spec(root, "faults", args.seeds, args.iters)
        other = make_spec(root, "faults-other", args.seeds - 1, args.iters)
        t0 = time.perf_counter()
        ref_out = os.path.join(root, "ref")
        rc, err = run_study(spec, ref_out)
        full_s = time.perf_counter() - t0
        if rc != 0:
            print(err, file=sys.stderr)
            return 1
        ref = table(ref_out)
        rows = [kills(spec, root, ref, max(args.kills, 2), full_s, rng), broken(spec, ref_out, root, ref),
                two_specs(spec, other, root, ref), full_disk(spec, root, ref), signals(spec, root, ref)]
    header = ["fault", "runs", "silently wrong tables", "lost or rerun finished chunks", "tracebacks", "detail"]
    with _results.recorded() as rec:
        print(f"## Faults on `study run` ({args.seeds} one-colony chunks, {args.iters} iterations; the "
              f"uninterrupted run took {full_s:.1f} s; all {time.perf_counter() - t_all:.0f} s)\n")
        print(_results.md_table(header, rows))
    _results.write_results("faults", [(None, rec.getvalue())], (header[:5], [r[:5] for r in rows]),
                           title="Fault injection on study run", folder=_results.results_folder(args, args.small),
                           script=__file__, argv=argv)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
