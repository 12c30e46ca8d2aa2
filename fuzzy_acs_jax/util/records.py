"""Provenance and files: package versions, the device, and atomic JSON writes for every command.

Results written to disk are complete or absent: :func:`write_json_atomic` writes a temporary
file beside the target, fsyncs it and renames it into place.
"""
from __future__ import annotations

import datetime
import functools
import json
import math
import os
import platform
import re
import tempfile
import tomllib

import jax
import numpy as np

__all__ = ["versions", "provenance", "git_commit", "write_json_atomic", "finite_or_none", "read_toml"]


def _device_name(dev) -> str:
    return f"{dev.platform}:{getattr(dev, 'device_kind', '')}"


def versions() -> dict:
    """Package versions, Python and the default device, for every result file and table."""
    from importlib.metadata import PackageNotFoundError, version

    import jaxlib

    try:
        pkg = version("fuzzy-acs-jax")
    except PackageNotFoundError:
        pkg = "unknown"
    return {"fuzzy_acs_jax": pkg, "jax": jax.__version__, "jaxlib": jaxlib.__version__,
            "numpy": np.__version__, "python": platform.python_version(), "device": _device_name(jax.devices()[0])}


def git_commit() -> str | None:
    """The project's git commit (with ``+dirty`` when the tree has changes), or None outside a
    checkout (an installed wheel) or without git."""
    import subprocess

    here = os.path.dirname(os.path.abspath(__file__))
    try:
        run = functools.partial(subprocess.run, cwd=here, capture_output=True, text=True, timeout=5, check=True)
        commit = run(["git", "rev-parse", "HEAD"]).stdout.strip()
        dirty = bool(run(["git", "status", "--porcelain", "--untracked-files=no"]).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("+dirty" if dirty else "") if commit else None


def provenance() -> dict:
    """Where and with what a result was made: versions, devices, platform, git commit, host, time."""
    return {"versions": versions(), "platform": jax.default_backend(),
            "devices": [_device_name(d) for d in jax.devices()],
            "git_commit": git_commit(), "host": platform.node(),
            "time": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


def finite_or_none(x):
    """A float for JSON: None where it is NaN or infinite (JSON has neither)."""
    x = float(x)
    return x if math.isfinite(x) else None


def write_atomic(path: str, write, suffix: str = "") -> None:
    """Calls ``write(tmp)`` on a temporary file beside ``path``, syncs it, then renames it to
    ``path``: the file is complete or absent (a killed writer leaves only a ``.tmp-*`` name)."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    who = re.sub(r"[^A-Za-z0-9_.-]", "_", platform.node())[:40]  # a stale one names its writer
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{who}-{os.getpid()}-", suffix=suffix, dir=folder)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; a result file is an ordinary file
        os.close(fd)
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json_atomic(path: str, obj) -> None:
    """Writes JSON to a temporary file beside ``path``, then renames: complete or absent."""
    text = json.dumps(obj, indent=2, allow_nan=False) + "\n"  # fails before any file is touched

    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)
    write_atomic(path, write, ".json")


def read_toml(path, what: str, error=ValueError) -> dict:
    """A TOML file's table; ``error`` ("PATH: <what> not found" / "PATH: not valid TOML: ...") when
    it is missing or malformed. TOML is data: nothing in it is evaluated."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise error(f"{path}: {what} not found")
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as e:
        raise error(f"{path}: not valid TOML: {e}") from None
