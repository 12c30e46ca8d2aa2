"""Subprocesses of ``bench_studies.py``: the ``fuzzy-acs`` command, a child with its own peak
RSS (a small launcher forks it), a run killed with SIGKILL at its first chunk file, and the
study-folder helpers (chunk files, study.json's last run, tables compared exactly)."""
from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd

CHUNK_FILE = re.compile(r"chunk-\d+\.parquet")

T0 = time.perf_counter()


def note(text: str) -> None:
    """A progress line on stderr, with the seconds since the start."""
    print(f"  [{time.perf_counter() - T0:5.1f} s] {text}", file=sys.stderr, flush=True)


def cli() -> list[str]:
    exe = os.path.join(os.path.dirname(sys.executable), "fuzzy-acs")
    if os.path.exists(exe):
        return [exe]
    return [sys.executable, "-c", "import sys; from fuzzy_acs_jax.cli import main; sys.exit(main())"]


def child_env(cache_dir=None) -> dict:
    env = dict(os.environ)
    env.pop("JAX_NUM_CPU_DEVICES", None)
    flags = re.sub(r"--xla_force_host_platform_device_count=\S+", "", env.get("XLA_FLAGS", "")).strip()
    if flags:
        env["XLA_FLAGS"] = flags
    else:
        env.pop("XLA_FLAGS", None)
    env.setdefault("JAX_PLATFORMS", "cpu")
    if cache_dir:
        env.update(JAX_COMPILATION_CACHE_DIR=cache_dir, JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0")
    return env


# Peak RSS of a command, measured by a small launcher that forks it: a child started straight from
# this (large) process would report this process's peak too (Linux keeps the high-water mark of
# the memory it had before exec, and subprocess uses vfork).
LAUNCH = """
import os, signal, sys
pid = os.fork()
if pid == 0:
    os.execvp(sys.argv[2], sys.argv[2:])
signal.signal(signal.SIGTERM, lambda *a: (os.kill(pid, signal.SIGKILL), os._exit(143)))
_, status, usage = os.wait4(pid, 0)
with open(sys.argv[1], "w") as fh:
    fh.write(str(usage.ru_maxrss))
code = os.waitstatus_to_exitcode(status)
sys.exit(code if code >= 0 else 128 - code)
"""


CHILDREN: list = []  # every subprocess started here; any still running at exit is killed


def stop_children() -> None:
    for c in CHILDREN:
        if c.proc.poll() is None:  # our own child, by its pid (a launcher passes it on to its child)
            c.proc.terminate() if c.peak_file else c.proc.kill()
            c.proc.wait()


class Child:
    """A subprocess; ``measure`` runs it under LAUNCH to read its own peak RSS."""

    def __init__(self, args, log_path, cache_dir=None, measure=True):
        self.args, self.log_path = args, log_path
        self.peak_file = log_path + ".peak_kb" if measure else None
        run = [sys.executable, "-c", LAUNCH, self.peak_file, *args] if measure else args
        self.log = open(log_path, "w")
        self.t0 = time.perf_counter()
        self.proc = subprocess.Popen(run, stdout=self.log, stderr=subprocess.STDOUT, env=child_env(cache_dir))
        self.pid = self.proc.pid
        CHILDREN.append(self)

    def wait(self) -> dict:
        if self.proc.returncode is None:
            self.proc.wait()
        wall = time.perf_counter() - self.t0
        self.log.close()
        peak = float("nan")
        if self.peak_file and os.path.exists(self.peak_file):
            with open(self.peak_file) as fh:
                peak = int(fh.read()) / 1024.0
        return {"rc": self.proc.returncode, "wall_s": wall, "peak_rss_mb": peak}

    def check(self) -> dict:
        r = self.wait()
        if r["rc"] != 0:
            with open(self.log_path) as fh:
                tail = fh.read()[-3000:]
            raise RuntimeError(f"subprocess failed (exit {r['rc']}): {' '.join(self.args)}\n{tail}")
        return r


class KillRun:
    """A study command killed with SIGKILL as soon as its first chunk file appears (a watcher
    thread, so that --small can do other work meanwhile)."""

    def __init__(self, args, folder, log_path, cache_dir=None):
        self.folder = folder
        self.child = Child(args, log_path, cache_dir, measure=False)  # its pid is the study's
        self.thread = threading.Thread(target=self._watch, daemon=True)
        self.thread.start()

    def _watch(self):
        while not chunk_files(self.folder) and self.child.proc.poll() is None:
            time.sleep(0.01)
        if self.child.proc.returncode is None:
            os.kill(self.child.pid, signal.SIGKILL)  # this process's own child, by its pid
        self.result = self.child.wait()
        self.at_kill = len(chunk_files(self.folder))
        self.temps = sum(f.startswith(".tmp-") for f in os.listdir(self.folder))
        note(f"killed (exit {self.result['rc']}) with {self.at_kill} chunk file(s) on disk")

    def join(self) -> "KillRun":
        self.thread.join()
        return self


BASELINE = """
import numpy as np, jax, pyarrow.parquet
from fuzzy_acs_jax import colony, maps
from fuzzy_acs_jax.colony import presets
from fuzzy_acs_jax.graph import build
p = build.build_problem(maps.from_array(np.zeros((12, 12), bool)), (1, 1), (10, 10), spacing=3, radius=5,
                        robot_radius=0)
pre = presets.get_preset("thesis", p)
colony.run_colony(p, pre.params, pre.config.replace(n_iters=1), seed=0)
"""


def chunk_files(folder) -> list[str]:
    return sorted(f for f in (os.listdir(folder) if os.path.isdir(folder) else []) if CHUNK_FILE.fullmatch(f))


def last_run(folder) -> dict:
    with open(os.path.join(folder, "study.json")) as fh:
        meta = json.load(fh)
    return {**meta["runs"][-1], "finished": meta["finished"] is not None, "compiles_all": meta["compiles"]}


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def comparable(df) -> pd.DataFrame:
    """The table with waypoints as text (cells holding arrays of arrays do not compare)."""
    out = df.copy()
    out["waypoints"] = [json.dumps([np.asarray(p).tolist() for p in w]) for w in out["waypoints"]]
    out.attrs = {}
    return out


def same_table(a, b) -> tuple[bool, str]:
    try:
        pd.testing.assert_frame_equal(comparable(a), comparable(b), check_exact=True)
        return True, ""
    except AssertionError as e:
        return False, " ".join(str(e).split())[:200] or "differs"


