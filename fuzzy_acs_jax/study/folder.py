"""The study folder: one writer at a time, chunk files that prove what they hold, reading it back.

A chunk file's Parquet metadata (key ``fuzzy_acs``) records the study's hash (its resolved spec and
layout), the chunk id and the chunk's trial ids. A resume checks every chunk it would skip and
recomputes one that is unreadable, another study's, another chunk's or incomplete; reading checks
the chunk files the layout names and nothing else. Design: docs/design/studies.md, "Chunks, devices and the folder".
"""
from __future__ import annotations

import contextlib
import datetime
import fcntl
import glob
import hashlib
import json
import os
import platform
import warnings

import numpy as np

__all__ = ["StudyError", "FolderLock", "study_hash", "chunk_name", "chunk_metadata", "check_chunk",
           "remove_stale_temps", "read_chunks"]

META_KEY = b"fuzzy_acs"
LOCK_NAME = ".lock"
_CHUNK_GLOB = "chunk-*.parquet"


class StudyError(ValueError):
    """A study folder that cannot be used as asked (another spec, not a study, incomplete, in use)."""


def study_hash(spec_json: dict, layout_json: dict) -> str:
    """sha256 of the resolved spec and the layout (chunk sizes included): what a chunk belongs to."""
    text = json.dumps({"spec": comparable_spec(spec_json), "layout": layout_json}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def comparable_spec(spec_json: dict) -> dict:
    """The spec without the maps' paths: a map is its sha256 (a moved folder and its maps resume)."""
    out = dict(spec_json)
    out["queries"] = [{k: v for k, v in q.items() if k != "map"} for q in spec_json.get("queries", [])]
    return out


def chunk_name(cid: int) -> str:
    return f"chunk-{cid:06d}.parquet"


def chunk_metadata(digest: str, cid: int, trials) -> dict:
    """The Parquet key-value metadata of chunk ``cid`` (bytes -> bytes)."""
    body = {"study": digest, "chunk": int(cid), "trials": [int(t) for t in trials]}
    return {META_KEY: json.dumps(body).encode()}


def check_chunk(path: str, digest: str | None, cid: int, trials=None,
                columns=("trial",)) -> tuple[str | None, object]:
    """(why the file is not chunk ``cid`` of the study ``digest``, or None; the table it read).

    One read of the file: ``columns`` (default the ``trial`` column alone; None for all) and the
    key-value metadata, which pyarrow keeps in the table's schema. ``trials``: the ids the chunk
    must hold (None: those its metadata names). A file without the metadata (written before it
    existed, or ``digest`` None) is checked by its trial ids alone.
    """
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path, columns=None if columns is None else list(columns))
        got = table.column("trial").to_numpy()
    except Exception as err:  # pyarrow raises ArrowInvalid, OSError, KeyError, ... on a broken file
        return f"unreadable ({type(err).__name__}: {str(err)[:120]})", None
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is not None:
        try:
            meta = json.loads(raw)
        except ValueError:
            return "its metadata is not JSON", None
        if digest is not None and meta.get("study") != digest:
            return "written by another study or layout", None
        if meta.get("chunk") != cid:
            return f"holds chunk {meta.get('chunk')}, not {cid}", None
        if trials is None:
            trials = meta.get("trials", [])
    if trials is not None and (len(got) != len(trials) or not np.array_equal(np.sort(got), np.sort(trials))):
        return f"holds {len(got)} rows, not the chunk's {len(trials)} trials", None
    return None, table


def remove_stale_temps(folder: str) -> list[str]:
    """Deletes the temporary files a killed writer left (``.tmp-*`` in the folder and runs/);
    called under the lock, before any writer starts. The names removed."""
    out = []
    for pattern in (os.path.join(folder, ".tmp-*"), os.path.join(folder, "runs", ".tmp-*")):
        for path in glob.glob(pattern):
            try:
                os.unlink(path)
                out.append(os.path.basename(path))
            except FileNotFoundError:
                pass
    return out


class FolderLock:
    """An exclusive OS lock (``flock``) on ``FOLDER/.lock``: released by the kernel when the
    process dies, so a killed run never blocks the next. The file names the holder."""

    def __init__(self, folder: str):
        self.folder = folder
        self.path = os.path.join(folder, LOCK_NAME)
        self._fd = None

    def __enter__(self):
        self._made = not os.path.isdir(self.folder)
        os.makedirs(self.folder, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = json.loads(os.read(fd, 4096) or b"{}")
            except ValueError:
                holder = {}
            os.close(fd)
            who = f"pid {holder.get('pid', '?')} on {holder.get('host', '?')}, since {holder.get('since', '?')}"
            raise StudyError(f"{self.folder}: another 'fuzzy-acs study run' is writing this folder ({who}); "
                             "wait for it to end, or use another --out") from None
        os.ftruncate(fd, 0)
        since = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        os.write(fd, json.dumps({"pid": os.getpid(), "host": platform.node(), "since": since}).encode())
        self._fd = fd
        return self

    def __exit__(self, *exc):
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            if not os.path.exists(os.path.join(self.folder, "study.json")):  # refused before writing: leave no trace
                with contextlib.suppress(OSError):
                    os.unlink(self.path)
                    if self._made:
                        os.rmdir(self.folder)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
        return False


def read_chunks(folder: str, meta: dict, allow_partial: bool):
    """The pyarrow tables of the chunk files the layout names, checked; refuses (StudyError) or,
    with ``allow_partial``, warns about missing or bad ones, naming them."""
    n = meta["layout"]["n_chunks"]
    digest = meta.get("study_hash")
    if digest is None:
        warnings.warn(f"{folder}: written before chunk files recorded their study; checking trial ids only",
                      stacklevel=3)
    named = {chunk_name(c) for c in range(n)}
    stray = sorted(os.path.basename(p) for p in glob.glob(os.path.join(folder, _CHUNK_GLOB))
                   if os.path.basename(p) not in named)
    if stray:
        warnings.warn(f"{folder}: ignoring files the layout does not name: {', '.join(stray[:5])}", stacklevel=3)
    tables, missing, bad, seen = [], [], [], []
    for cid in range(n):
        path = os.path.join(folder, chunk_name(cid))
        if not os.path.exists(path):
            missing.append(chunk_name(cid))
            continue
        why, table = check_chunk(path, digest, cid, columns=None)
        if why is not None:
            bad.append(f"{chunk_name(cid)} ({why})")
            continue
        tables.append(table)
        seen.append(table.column("trial").to_numpy())
    ids = np.concatenate(seen) if seen else np.zeros(0, np.int64)
    uniq, counts = np.unique(ids, return_counts=True)
    dup = uniq[counts > 1]
    if dup.size:
        bad.append(f"trials {dup[:5].tolist()} appear in more than one chunk")
    if bad:
        raise StudyError(f"{folder}: {len(bad)} chunk file(s) are not this study's: {'; '.join(bad[:4])}; "
                         "rerun the same 'fuzzy-acs study run' to recompute them")
    if missing:
        msg = (f"{folder}: study {meta['spec']['name']!r} is unfinished ({n - len(missing)} of {n} chunks; "
               f"missing {', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''})")
        if not allow_partial:
            raise StudyError(msg + "; rerun the same 'fuzzy-acs study run' to finish it, or report it with "
                             "--partial (allow_partial=True in Python)")
        warnings.warn(msg, stacklevel=3)
    elif len(ids) != meta["layout"]["n_trials"]:
        raise StudyError(f"{folder}: the chunks hold {len(ids)} trials, the layout {meta['layout']['n_trials']}")
    return tables
