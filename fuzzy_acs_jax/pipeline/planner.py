"""Where :class:`pipeline.Planner` keeps its bases: this process, and a folder on disk.

A planner keeps what every query on its map shares (the distance field, the inflated map, the
lattice's moves and their clearances, the lattice nodes' rays, the bridges of the narrow-passage
node sets: :class:`graph.MapBase`), in this process and, when a cache folder is set, on disk
(plain ``.npz`` arrays keyed by the map's cells, every build setting and the package's source
digest). A query then builds only its own part: the start and goal nodes and their moves, the
goal's wavefront and cost-to-go. ``plan()``, ``navigate()``, studies and the CLI go through it.
"""
from __future__ import annotations

import collections
import os
import threading
import time
from typing import Callable

from .. import maps as maps_lib
from ..graph.base import MapBase, base_file, load_base, map_base, save_base
from ..util import enabled_dir, source_digest

__all__ = ["cached_base", "GRAPH_CACHE_SUBDIR", "GRAPH_CACHE_MAX_GB", "graph_cache_dir", "clear_memory_cache"]

#: The graph cache's folder inside the compile cache's folder.
GRAPH_CACHE_SUBDIR = "graphs"
#: The graph cache's size cap: past it the least recently used files are removed.
GRAPH_CACHE_MAX_GB = 2.0
#: Bases kept in this process (the most recently used).
MEMORY_BASES = 4

_lock = threading.Lock()
_memory: collections.OrderedDict[str, MapBase] = collections.OrderedDict()


def clear_memory_cache() -> None:
    """Forgets the bases this process keeps (a new Planner then reads the disk cache or builds)."""
    with _lock:
        _memory.clear()


def graph_cache_dir(graph_cache=None) -> str | None:
    """The folder a planner caches bases in: ``graph_cache`` when it is a path, None when it is
    False, and by default (None) ``<compile cache>/graphs`` when this process's compile cache is
    on (the CLI turns it on; see :func:`util.enable_compile_cache`), else no disk cache."""
    if graph_cache is False:
        return None
    if isinstance(graph_cache, (str, os.PathLike)):
        return os.path.abspath(os.fspath(graph_cache))
    if graph_cache not in (None, True):
        raise ValueError(f"graph_cache must be None, True, False or a folder path, got {graph_cache!r}")
    root = enabled_dir()
    return None if root is None else os.path.join(root, GRAPH_CACHE_SUBDIR)


def _prune(folder: str, max_bytes: float) -> None:
    """Removes the least recently used ``.npz`` files until the folder holds at most ``max_bytes``."""
    try:
        files = [os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(".npz")]
        stats = sorted((((st := os.stat(f)).st_atime, st.st_size, f) for f in files), reverse=True)
    except OSError:
        return
    total = 0
    for _, size, f in stats:
        total += size
        if total > max_bytes:
            try:
                os.remove(f)
            except OSError:
                pass


def cached_base(occupancy: maps_lib.OccupancyMap, settings: dict, key: str, cache_dir: str | None,
                progress: Callable[[str], None] | None = None, timing: dict | None = None) -> MapBase:
    """The :class:`graph.MapBase` of ``key`` (:func:`graph.base.base_key` of the map and the
    checked ``settings``): from this process, else from ``cache_dir`` (checked on load: a broken
    or foreign file is rebuilt), else built with :func:`graph.base.map_base` and written there
    (atomically; a folder that cannot be written is noted in ``timing`` and the run goes on).
    ``timing`` gets ``base_s`` and ``base_source`` (``"memory"``, ``"disk"`` or ``"built"``)."""
    timing = {} if timing is None else timing
    t = time.perf_counter()
    source = "memory"
    with _lock:
        base = _memory.get(key)
        if base is not None:
            _memory.move_to_end(key)
    path = None if cache_dir is None else base_file(cache_dir, key)
    if base is None and path is not None:
        base, source = load_base(path, key), "disk"
        if base is not None:
            try:
                os.utime(path)  # least recently used first out
            except OSError:
                pass
    if base is None:
        if progress:
            progress("building the lattice and the moves")
        base, source = map_base(occupancy, **settings, digest=source_digest()), "built"
        if path is not None:
            try:
                save_base(path, base)
                _prune(cache_dir, GRAPH_CACHE_MAX_GB * 2 ** 30)
            except OSError as err:
                timing["graph_cache_error"] = err.strerror or str(err)
    with _lock:
        _memory[key] = base
        _memory.move_to_end(key)
        while len(_memory) > MEMORY_BASES:
            _memory.popitem(last=False)
    timing.update(base_s=time.perf_counter() - t, base_source=source)
    return base
