"""Studies: maps x queries x parameter grid x seeds, sharded, chunked, resumable, stored as a folder.

>>> from fuzzy_acs_jax.study import run_study, load_results
>>> run_study("demo.toml", "runs/demo", memory_gb=2)   # or a StudySpec
>>> df = load_results("runs/demo")                     # a pandas DataFrame, one row per colony

One XLA program per shape bucket, one Parquet file per finished chunk, keys from the trial. Buckets,
chunks, processes and keys: docs/design/studies.md, "A study" and "Chunks, devices and the folder".
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import functools
import glob
import json
import math
import os
import sys
import time
import warnings
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..colony import PARAM_RANGES, ColonyConfig, Params, make_solver
from ..graph import buckets
from ..util import provenance, source_digest, write_json_atomic
from ..util.records import write_atomic
from .folder import (
    FolderLock,
    StudyError,
    check_chunk,
    chunk_metadata,
    chunk_name,
    comparable_spec,
    read_chunks,
    remove_stale_temps,
    study_hash,
)
from .layout import DEFAULT_MEMORY_GB, Bucket, _chunks, _json, plan_layout
from .spec import ResolvedStudy, StudySpec, load_spec, resolve

__all__ = ["StudyError", "StudyRun", "run_study", "load_results"]


# ----------------------------------------------------------------------------------------------
# The program of a bucket
# ----------------------------------------------------------------------------------------------
def _program(stacked, qidx, params, keys, *, config: ColonyConfig):
    """Trials [C]: each gathers its graph from the bucket's stack, then one batched colony (a
    bucket of one query shares its graph: no per-colony copy)."""
    if stacked.start.shape[0] == 1:
        graphs = jax.tree.map(lambda x: x[0], stacked)
    else:
        graphs = jax.tree.map(lambda x: x[qidx], stacked)
    r = make_solver(config, batched=True)(graphs, params, keys)
    return r.best_xy, r.best_length, r.success, r.n_moves, r.best_history, r.n_paths, r.arrived


def _trial_inputs(study: ResolvedStudy, bucket: Bucket, tids: np.ndarray):
    """Host arrays for trials ``tids``: local query index i32[C], Params f32[C] leaves, seeds
    u32[C], trial ids u32[C]."""
    qs, gs, ss = np.vectorize(study.trial)(tids) if len(tids) else (tids, tids, tids)
    local = {q: i for i, q in enumerate(bucket.queries)}
    fields = {}
    for name in PARAM_RANGES:
        col = np.array([getattr(study.queries[q].params, name) for q in qs], dtype=np.float32)
        if name in study.axes:
            j = study.axes.index(name)
            col = np.array([study.points[g][j] for g in gs], dtype=np.float32)
        fields[name] = col
    seeds = np.array([study.seeds[s] for s in ss], dtype=np.uint32)
    return np.array([local[q] for q in qs], np.int32), fields, seeds, tids.astype(np.uint32)


#: Compiled study programs of this process, by (config, shape, stack size, rays, call size,
#: devices): the 16 most recent.
_EXECUTABLES: dict = {}


class _Runner:
    """Compiles a bucket once (per process) and runs its chunks on a 1-D device mesh."""

    def __init__(self, study: ResolvedStudy, devices):
        from jax.sharding import Mesh, NamedSharding
        from jax.sharding import PartitionSpec as P

        self.study = study
        self.mesh = Mesh(np.asarray(devices), ("trial",))
        self.split = NamedSharding(self.mesh, P("trial"))
        self.whole = NamedSharding(self.mesh, P())
        self.n_dev = len(devices)
        self.compiled: dict = {}
        self.compiles = 0
        self.compile_s = 0.0

    def _put(self, bucket: Bucket, tids: np.ndarray):
        call = -(-bucket.chunk // self.n_dev) * self.n_dev
        idx = np.arange(call) % len(tids)  # pad by repeating trials: one shape per bucket
        qidx, fields, seeds, ids = _trial_inputs(self.study, bucket, tids[idx])
        keys = jax.vmap(jax.random.key)(jnp.asarray(seeds))
        if self.study.spec.streams == "independent":
            keys = jax.vmap(jax.random.fold_in)(keys, jnp.asarray(ids))
        params = Params(**{k: jnp.asarray(v) for k, v in fields.items()})
        put = functools.partial(jax.device_put, device=self.split)
        return put(jnp.asarray(qidx)), jax.tree.map(put, params), put(keys)

    def run(self, bucket: Bucket, tids: np.ndarray):
        inputs = self._put(bucket, tids)
        if bucket.index not in self.compiled:
            graphs = [self.study.queries[q].problem.graph for q in bucket.queries]
            stacked = jax.device_put(buckets.stack_graphs(graphs, bucket.shape), self.whole)
            key = (bucket.config, bucket.shape, len(bucket.queries), graphs[0].rays.shape[1],
                   -(-bucket.chunk // self.n_dev) * self.n_dev, tuple(self.mesh.devices.tolist()))
            if key not in _EXECUTABLES:  # a rerun in the same process (a notebook) compiles nothing
                t = time.perf_counter()
                fn = jax.jit(functools.partial(_program, config=bucket.config))
                _EXECUTABLES[key] = fn.lower(stacked, *inputs).compile()
                self.compile_s += time.perf_counter() - t
                self.compiles += 1
                while len(_EXECUTABLES) > 16:
                    _EXECUTABLES.pop(next(iter(_EXECUTABLES)))
            self.compiled[bucket.index] = (stacked, _EXECUTABLES[key])
        stacked, exe = self.compiled[bucket.index]
        out = jax.device_get(exe(stacked, *inputs))
        return [x[: len(tids)] for x in out]

    def drop(self, bucket: Bucket):
        self.compiled.pop(bucket.index, None)


# ----------------------------------------------------------------------------------------------
# Rows and files
# ----------------------------------------------------------------------------------------------
def _rows(study: ResolvedStudy, bucket: Bucket, tids, out) -> dict:
    best_xy, length, success, n_moves, hist, n_paths, arrived = out
    cols: dict = {k: [] for k in ("trial", "query", "map", "scen_row", "start_x", "start_y", "goal_x", "goal_y",
                                  "spacing", "radius", "robot_radius", "contact", "nodes")}
    for a in study.axes:
        cols[a] = []
    extra = {k: [] for k in ("seed", "success", "reason", "length", "optimal_length", "gap_percent", "n_moves",
                             "best_iteration", "waypoints", "preset", "n_ants", "n_iters", "max_steps", "bucket")}
    cols.update(extra)
    if study.spec.history:
        cols["best_history"], cols["n_paths"], cols["arrived"] = [], [], []
    for i, tid in enumerate(np.asarray(tids).tolist()):
        qi, g, s = study.trial(tid)
        q = study.queries[qi]
        ok = bool(success[i])
        m = int(n_moves[i])
        opt = q.optimal_length
        L = float(length[i]) if ok else math.inf
        h = np.asarray(hist[i], np.float64)
        if ok:
            reason = ""
        elif opt is not None and not math.isfinite(opt):
            reason = "unreachable: no sequence of collision-free moves joins start and goal"
        else:
            reason = f"no ant reached the goal within max_steps={bucket.config.max_steps}"
            if bucket.config.dead_end == "backtrack":
                reason += f" (backtracking, {bucket.config.walk_budget} steps)"
        if opt is None or not math.isfinite(opt):
            gap = None
        else:
            gap = (L / opt - 1.0) * 100.0 if ok else math.inf
        for k, v in (("trial", tid), ("query", qi), ("map", q.map), ("scen_row", -1 if q.scen_row is None else q.scen_row),
                     ("start_x", float(q.start[0])), ("start_y", float(q.start[1])), ("goal_x", float(q.goal[0])),
                     ("goal_y", float(q.goal[1])), ("spacing", q.spacing), ("radius", q.radius),
                     ("robot_radius", q.robot_radius), ("contact", q.contact), ("nodes", q.nodes), ("seed", study.seeds[s]), ("success", ok), ("reason", reason),
                     ("length", L), ("optimal_length", opt), ("gap_percent", gap), ("n_moves", m if ok else 0),
                     ("best_iteration", int(np.argmax(h == h[-1])) + 1 if ok else -1),
                     ("waypoints", np.asarray(best_xy[i][: m + 1], np.float64).tolist() if ok else []),
                     ("preset", study.spec.preset), ("n_ants", bucket.config.n_ants),
                     ("n_iters", bucket.config.n_iters), ("max_steps", bucket.config.max_steps),
                     ("bucket", bucket.index)):
            cols[k].append(v)
        for j, a in enumerate(study.axes):
            cols[a].append(_json(study.points[g][j]))
        if study.spec.history:
            cols["best_history"].append(h.tolist())
            cols["n_paths"].append(np.asarray(n_paths[i]).tolist())
            cols["arrived"].append(np.asarray(arrived[i], np.float64).tolist())
    return cols


def _schema(study: ResolvedStudy):
    import pyarrow as pa

    f64, i64 = pa.float64(), pa.int64()
    fields = [("trial", i64), ("query", i64), ("map", pa.string()), ("scen_row", i64), ("start_x", f64),
              ("start_y", f64), ("goal_x", f64), ("goal_y", f64), ("spacing", i64), ("radius", f64),
              ("robot_radius", f64), ("contact", pa.string()), ("nodes", pa.string())]
    for a in study.axes:
        if a in PARAM_RANGES:
            fields.append((a, f64))
        else:
            v = study.spec.grid[a][0]
            fields.append((a, pa.bool_() if isinstance(v, bool) else i64 if isinstance(v, int) else
                           f64 if isinstance(v, float) else pa.string()))
    fields += [("seed", i64), ("success", pa.bool_()), ("reason", pa.string()), ("length", f64),
               ("optimal_length", f64), ("gap_percent", f64), ("n_moves", i64), ("best_iteration", i64),
               ("waypoints", pa.list_(pa.list_(f64, 2))), ("preset", pa.string()), ("n_ants", i64),
               ("n_iters", i64), ("max_steps", i64), ("bucket", i64)]
    if study.spec.history:
        fields += [("best_history", pa.list_(f64)), ("n_paths", pa.list_(i64)), ("arrived", pa.list_(f64))]
    return pa.schema(fields)


def _write_parquet_atomic(path: str, cols: dict, schema, metadata: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pydict(cols, schema=schema.with_metadata({**(schema.metadata or {}), **metadata}))
    write_atomic(path, lambda tmp: pq.write_table(table, tmp), ".parquet")


def _chunk_path(folder: str, cid: int) -> str:
    return os.path.join(folder, chunk_name(cid))


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


# ----------------------------------------------------------------------------------------------
# The folder
# ----------------------------------------------------------------------------------------------
def _read_json(path: str) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except ValueError as err:
        raise StudyError(f"{path}: not valid JSON ({err}); restore it, or delete the folder to start again") from None


def _diff(a, b, prefix="") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _diff(a.get(k), b.get(k), f"{prefix}{k}.")
        return out
    return [] if a == b else [prefix.rstrip(".")]


def _open_folder(folder: str, study: ResolvedStudy) -> dict | None:
    """The folder's study.json when it is this study's; None when the folder is new or empty."""
    meta_path = os.path.join(folder, "study.json")
    if not os.path.exists(meta_path):
        if os.path.isdir(folder) and any(not n.startswith(".") for n in os.listdir(folder)):
            raise StudyError(f"{folder}: not empty and has no study.json; refusing to write a study into it")
        return None
    meta = _read_json(meta_path)
    spec = comparable_spec(study.to_json())
    if comparable_spec(meta.get("spec", {})) != spec:
        where = ", ".join(_diff(comparable_spec(meta.get("spec", {})), spec)[:6])
        raise StudyError(f"{folder} holds study {meta.get('spec', {}).get('name')!r} made from a different spec "
                         f"(differs in: {where}); use another --out folder, or delete this one to start again")
    return meta


def _barrier(name: str) -> None:
    if jax.process_count() > 1:
        from jax._src import distributed

        distributed.global_state.client.wait_at_barrier(name, 7 * 24 * 3600 * 1000)


@dataclasses.dataclass(frozen=True)
class StudyRun:
    """What one call of :func:`run_study` did (this process)."""

    folder: str
    finished: bool         # every chunk of the study is on disk
    chunks_run: int        # chunks this call computed
    chunks_skipped: int    # chunks already on disk (a resume) or another process's
    colonies: int          # colonies this call computed
    compiles: int
    compile_s: float
    wall_s: float


def run_study(spec: StudySpec | ResolvedStudy | str, out: str, *, memory_gb: float = DEFAULT_MEMORY_GB,
              devices: int | None = None, chunk: int | None = None, progress: bool | Callable = False,
              max_chunks: int | None = None, strict: bool = False, log: Callable[[str], None] | None = None
              ) -> StudyRun:
    """Runs (or resumes) a study into the folder ``out``.

    Args:
      spec: a :class:`StudySpec`, a TOML path, or a :func:`study_spec.resolve` result.
      out: the study folder (made if absent; a folder of another spec is refused).
      memory_gb: the budget for one chunk's arrays over the local devices (sets the chunk size
        when the folder is made; a resume keeps the folder's layout).
      devices: local devices to shard over (default all).
      chunk: colonies per chunk, instead of the memory budget.
      progress: True for a tqdm bar (colonies, colonies/s, ETA) on stderr, or ``f(done, total)``.
      max_chunks: stop after this many chunks (a rerun resumes).
      strict: refuse to resume a folder written by other code (source digest) or other versions;
        by default that is a warning.
      log: ``f(line)`` for what a resume found (recomputed chunks, stale files, other code);
        default: :func:`warnings.warn`.

    Returns:
      :class:`StudyRun`. Raises SpecError / StudyError / ValueError before anything compiles; a
      second writer of the same folder is refused (StudyError) while the first holds its lock.
    """
    t0 = time.perf_counter()
    study = spec if isinstance(spec, ResolvedStudy) else resolve(load_spec(spec) if isinstance(spec, (str, os.PathLike)) else spec)
    local = jax.local_devices()
    if devices is not None:
        if isinstance(devices, bool) or not isinstance(devices, int) or not 1 <= devices <= len(local):
            raise ValueError(f"devices must be an integer in [1, {len(local)}] (the local devices), got {devices!r}; "
                             "on CPU set JAX_NUM_CPU_DEVICES=N before JAX starts for N devices")
        local = local[:devices]
    if max_chunks is not None and (isinstance(max_chunks, bool) or not isinstance(max_chunks, int) or max_chunks < 0):
        raise ValueError(f"max_chunks must be an integer >= 0, got {max_chunks!r}")
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1):
        raise ValueError(f"chunk must be an integer >= 1, got {chunk!r}")
    log = log or (lambda line: warnings.warn(line, stacklevel=3))
    folder = os.path.abspath(os.fspath(out))
    pid = jax.process_index()
    # process 0 holds the folder's lock from before it first looks at the folder to the end
    with (FolderLock(folder) if pid == 0 else contextlib.nullcontext()):
        return _run_locked(study, folder, local, memory_gb, chunk, progress, max_chunks, strict, log, t0)


def _run_locked(study, folder, local, memory_gb, chunk, progress, max_chunks, strict, log, t0) -> StudyRun:
    layout = plan_layout(study, memory_gb, chunk)
    meta = _open_folder(folder, study)
    if meta is not None:  # a resume keeps the chunk sizes the folder was made with
        sizes = {b["index"]: b["chunk"] for b in meta["layout"]["buckets"]}
        layout = [dataclasses.replace(b, chunk=sizes[b.index]) for b in layout]
    pid, n_proc = jax.process_index(), jax.process_count()
    started = _now()
    prov = provenance()
    code = {"git_commit": prov["git_commit"], "source_digest": source_digest(), "versions": prov["versions"]}
    if pid == 0:
        if meta is not None:
            _check_same_code(folder, meta, code, strict, log)
            stale = remove_stale_temps(folder)
            if stale:
                log(f"{folder}: removed {len(stale)} temporary file(s) a stopped run left ({', '.join(stale[:3])})")
        os.makedirs(folder, exist_ok=True)
        base = meta or {"spec": study.to_json(), "started": started, "finished": None, "runs": []}
        base.update({"versions": prov["versions"], "devices": prov["devices"], "platform": prov["platform"],
                     "git_commit": prov["git_commit"], "source_digest": code["source_digest"], "host": prov["host"],
                     "compiles": None, "layout": _layout_json(layout),
                     # a folder keeps the hash it was made with (None: made before chunks recorded it)
                     "study_hash": study_hash(study.to_json(), _layout_json(layout)) if meta is None
                     else meta.get("study_hash")})
        write_json_atomic(os.path.join(folder, "study.json"), base)
        for old in glob.glob(os.path.join(folder, "runs", "process-*.json")):
            os.unlink(old)  # earlier calls' records live on in study.json's "runs"
        digest = base["study_hash"]  # None: a folder from before chunks recorded their study
    _barrier("fuzzy_acs_study_open")
    if pid != 0:
        digest = _read_json(os.path.join(folder, "study.json")).get("study_hash")

    todo, skipped = [], 0
    for cid, b, tids in _chunks(layout):
        if cid % n_proc != pid:
            continue
        path = _chunk_path(folder, cid)
        if os.path.exists(path):
            why, _ = check_chunk(path, digest, cid, tids)
            if why is None:
                skipped += 1
                continue
            log(f"{path}: {why}; recomputing it")
            os.unlink(path)
        todo.append((cid, b, tids))
    if max_chunks is not None:
        todo = todo[:max_chunks]
    total = sum(len(t) for _, _, t in todo)
    bar = _progress(progress, total)
    runner = _Runner(study, local)
    schema = _schema(study)
    done = 0
    for i, (cid, b, tids) in enumerate(todo):
        out_arrays = runner.run(b, tids)
        _write_parquet_atomic(_chunk_path(folder, cid), _rows(study, b, tids, out_arrays), schema,
                              chunk_metadata(digest or "", cid, tids))
        done += len(tids)
        bar(len(tids), done, total)
        if i + 1 == len(todo) or todo[i + 1][1] is not b:
            runner.drop(b)  # chunks come in bucket order: this bucket is done here
    bar(0, None, total)
    wall = time.perf_counter() - t0
    record = {"process": pid, "of": n_proc, "host": prov["host"], "devices": [str(d) for d in local],
              "started": started, "ended": _now(), "chunks_run": len(todo), "colonies": done,
              "compiles": runner.compiles, "compile_s": round(runner.compile_s, 3), "wall_s": round(wall, 3), **code}
    write_json_atomic(os.path.join(folder, "runs", f"process-{pid:04d}.json"), record)
    _barrier("fuzzy_acs_study_done")
    finished = all(os.path.exists(_chunk_path(folder, cid)) for cid, _, _ in _chunks(layout))
    if pid == 0:
        meta = _read_json(os.path.join(folder, "study.json"))
        records = [_read_json(p) for p in sorted(glob.glob(os.path.join(folder, "runs", "process-*.json")))]
        meta["compiles"] = sum(r["compiles"] for r in records)
        meta["runs"].append({"started": started, "ended": _now(), "processes": n_proc,
                             "chunks_run": sum(r["chunks_run"] for r in records),
                             "colonies": sum(r["colonies"] for r in records), "compiles": meta["compiles"],
                             "compile_s": sum(r["compile_s"] for r in records),
                             "wall_s": max(r["wall_s"] for r in records), **code})
        meta["finished"] = _now() if finished else None
        write_json_atomic(os.path.join(folder, "study.json"), meta)
    return StudyRun(folder, finished, len(todo), skipped, done, runner.compiles, runner.compile_s, wall)


def _check_same_code(folder: str, meta: dict, code: dict, strict: bool, log) -> None:
    """Warns (or with ``strict`` refuses) when a resume runs other code or versions than the
    folder's last run: chunks written before and after may then differ."""
    last = (meta.get("runs") or [{}])[-1]
    before = {"source_digest": last.get("source_digest", meta.get("source_digest")),
              "versions": last.get("versions", meta.get("versions"))}
    differ = [k for k in before if before[k] is not None and before[k] != code[k]]
    if before["source_digest"] is None:
        differ.append("source_digest (not recorded)")
    if not differ:
        return
    what = ", ".join(differ)
    if strict:
        raise StudyError(f"{folder}: its chunks were written by other code ({what} differ); --strict refuses to "
                         "resume it: rerun without --strict, or use another --out")
    log(f"{folder}: resuming with other code than its last run ({what} differ); chunks written before and "
        "after may differ (--strict refuses)")


def _layout_json(layout: list[Bucket]) -> dict:
    n_real = sum(len(b.trials) for b in layout)
    work = sum(len(b.trials) * (1 + b.padding) for b in layout)
    return {"buckets": [b.to_json() for b in layout], "n_chunks": sum(b.n_chunks for b in layout),
            "n_trials": n_real, "padding": round(work / max(n_real, 1) - 1.0, 6)}


def _progress(progress, total: int):
    """f(step, done, total); done None closes the bar."""
    if callable(progress):
        return lambda step, done, tot: done is not None and progress(done, tot)
    if not progress or total == 0:
        return lambda *a: None
    from tqdm.auto import tqdm

    bar = tqdm(total=total, unit="colony", file=sys.stderr, smoothing=0.1, dynamic_ncols=True)

    def step(n, done, tot):
        if done is None:
            bar.close()
        else:
            bar.update(n)
    return step


# ----------------------------------------------------------------------------------------------
# Reading
# ----------------------------------------------------------------------------------------------
def load_results(folder: str, *, allow_partial: bool = False):
    """The study's table: a pandas DataFrame, one row per colony, ordered by trial id.

    ``df.attrs["study"]`` holds study.json. Reads only the chunk files the layout names, each
    checked (its study, chunk id and trials; :mod:`study.folder`), and the trials unique. An
    unfinished study raises :class:`StudyError` (rerun to finish it) unless ``allow_partial``
    (then a warning names the missing chunks); a foreign or broken chunk always raises. Only
    Parquet files are read; nothing is unpickled.
    """
    import pandas as pd
    import pyarrow as pa

    meta_path = os.path.join(os.fspath(folder), "study.json")
    if not os.path.isfile(meta_path):
        raise StudyError(f"{folder}: not a study folder (no study.json)")
    meta = _read_json(meta_path)
    tables = read_chunks(os.fspath(folder), meta, allow_partial)
    if not tables:
        df = pd.DataFrame()
    else:
        df = pa.concat_tables([t.replace_schema_metadata(None) for t in tables]).to_pandas()
        df = df.sort_values("trial", kind="stable").reset_index(drop=True)
    df.attrs["study"] = meta
    return df
