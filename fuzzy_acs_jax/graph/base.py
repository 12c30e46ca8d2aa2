"""The query-independent part of a build (:class:`MapBase`), built once per map and settings.

:func:`build_problem` spends most of its time on what does not depend on the start and goal: the
distance field and the inflated map, the free-space components, the lattice's feasible moves and
their segment clearances, the lattice nodes' polar rays and (``nodes="connected"`` /
``"bridged"``) the extra nodes that join the lattice's pieces. :func:`map_base` computes those
once; ``build_problem(..., base=...)`` then does only the query's part (the start and goal nodes
and their moves, the goal's wavefront and cost-to-go, the compact table). The result is the same
problem, bit for bit, as a build without a base (tested). :func:`save_base` / :func:`load_base`
keep a base on disk as plain arrays (``.npz``, read without pickle, checked on load).
"""
from __future__ import annotations

import hashlib
import json
import os
import zipfile
from typing import NamedTuple

import numpy as np

from .. import maps as maps_lib
from ..util.records import write_atomic
from .bridges import _corner_extras, _join_lattice, _pixel_graph, free_components
from .checks import _check_settings
from .corners import corner_margin
from .geometry import _padded_free
from .lattice import _lattice_moves, _lattice_nodes, _moves, _pad_for, _stencil, _stencil_targets, _with_extras
from .terms import _pair_clearance, _rays, _segment_clearance
from .types import ProblemError

__all__ = ["MapBase", "map_base", "base_key", "save_base", "load_base", "BASE_FORMAT"]

#: The on-disk layout's version (part of every key: a file of another layout is never read as this one).
BASE_FORMAT = 3


class MapBase(NamedTuple):
    """What every query on one map and one set of build settings shares (host arrays).

    n_lat = free lattice points, n_reach = stencil offsets in reach (``0 < |o| spacing <= radius``).

    Attributes:
      key: :func:`base_key` of the map and settings (hex).
      settings: the checked build settings (spacing, radius, robot_radius, n_rays, ray_range,
        contact, nodes).
      distance: f32 [H, W] distance field; inflated: bool [H, W].
      labels: int32 [H, W] free-space components (:func:`free_components`), or None (``"lattice"``).
      lattice_ok: bool [n_lat, n_reach] the lattice moves (:func:`lattice._lattice_moves`).
      seg_clear: f32 [n_lat, n_reach] their segment clearances (0 where infeasible).
      rays: f32 [n_lat, n_rays] the lattice nodes' polar rays.
      bridges: int64 [m, 2] extra node pixels that join the lattice's pieces (none for ``"lattice"``),
        chosen with no start or goal to avoid (a query whose start or goal is one of them, or whose
        goal is a lattice point, builds its own).
      bridge_ok: bool [m, n_off] the bridge nodes' stencil moves; into_src, into_k: int64 [e] the
        moves into bridge node ``into_k`` from node ``into_src`` (lattice, then bridges), without a
        start or goal (:func:`lattice._moves` ``cached``).
      bridge_seg: f32 [m, n_off], into_seg: f32 [e] those moves' segment clearances (0 where
        infeasible); bridge_rays: f32 [m, n_rays] the bridge nodes' polar rays. (``"corners"``: the
        corners are "bridge" nodes here, first, then the bridges.)
      taut_sides: int8 [c] ``"corners"``: the first c bridge nodes' corner sides (their moves are
        tangent there; :func:`lattice._moves` ``taut``), else empty.
    """

    key: str
    settings: dict
    distance: np.ndarray
    inflated: np.ndarray
    labels: np.ndarray | None
    lattice_ok: np.ndarray
    seg_clear: np.ndarray
    rays: np.ndarray
    bridges: np.ndarray
    bridge_ok: np.ndarray
    into_src: np.ndarray
    into_k: np.ndarray
    bridge_seg: np.ndarray
    into_seg: np.ndarray
    bridge_rays: np.ndarray
    taut_sides: np.ndarray

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self[2:] if isinstance(a, np.ndarray))


def base_key(occupancy: maps_lib.OccupancyMap, settings: dict, digest: str = "") -> str:
    """sha256 over the map's cells and shape, the build settings, :data:`BASE_FORMAT` and ``digest``
    (the package's source digest for the disk cache: a base from other code is never used)."""
    h = hashlib.sha256()
    occ = np.ascontiguousarray(occupancy.occupied, dtype=bool)
    h.update(repr(occ.shape).encode() + b"\0" + occ.tobytes() + b"\0")
    h.update(json.dumps(settings, sort_keys=True).encode() + b"\0")
    h.update(f"{BASE_FORMAT}\0{digest}".encode())
    return h.hexdigest()


def map_base(occupancy: maps_lib.OccupancyMap, *, spacing: int = 10, radius: float = 150.0,
             robot_radius: float = 10.0, n_rays: int = 72, ray_range: float | None = None,
             contact: str = "forbidden", nodes: str = "lattice", digest: str = "") -> MapBase:
    """The query-independent part of :func:`build_problem` for these settings (the same arguments
    and checks); ``digest`` goes into the key only. Raises :class:`ProblemError` for bad settings."""
    spacing, radius, robot_radius, n_rays, ray_range = _check_settings(
        occupancy, spacing, radius, robot_radius, n_rays, ray_range, contact, nodes)
    settings = dict(spacing=spacing, radius=radius, robot_radius=robot_radius, n_rays=n_rays,
                    ray_range=ray_range, contact=contact, nodes=nodes)
    dist = maps_lib.distance_field(occupancy.occupied)
    inflated = maps_lib.inflate(occupancy.occupied, robot_radius, dist)
    if inflated.all():
        raise ProblemError(f"map {occupancy.source!r}: no free cell is left after inflating by robot radius "
                           f"{robot_radius:g} px")
    lat = _lattice_nodes(inflated, spacing)  # no start or goal: every lattice point is a plain node
    stencil = _stencil(spacing, radius)
    pad = _pad_for(radius, spacing)
    free_pad = _padded_free(inflated, pad)
    ok = _lattice_moves(lat, stencil, free_pad, pad, spacing, contact)
    tgt = _stencil_targets(lat, stencil.offsets[stencil.in_reach])
    seg = _segment_clearance(lat.xy, np.where(ok, tgt, -1), ok, dist, robot_radius)
    labels, bridges, taut = None, np.zeros((0, 2), np.int64), None
    if nodes != "lattice":
        labels = free_components(inflated).astype(np.int32)
        if spacing > 1:
            def pixels():
                return _pixel_graph(inflated, contact, diagonal=radius * radius >= 2.0)

            if nodes == "corners":
                extra, taut = _corner_extras(lat._replace(start=-1, goal=-1), stencil, inflated, spacing, radius,
                                             contact, ok, pixels, free_pad, pad, corner_margin(robot_radius))
            else:
                extra = _join_lattice(lat, stencil, ok, inflated, pixels, free_pad, pad, radius, contact, avoid=())
            bridges = np.asarray(extra, np.int64).reshape(-1, 2)
    n_off = len(stencil.offsets)
    ext_ok, into_src, into_k = np.zeros((0, n_off), bool), np.zeros(0, np.int64), np.zeros(0, np.int64)
    ext_seg, into_seg = np.zeros((0, n_off), np.float32), np.zeros(0, np.float32)
    if len(bridges):  # the bridges' moves, with no start or goal (a query adds its own: lattice._moves)
        nb = _with_extras(lat._replace(start=-1, goal=-1), bridges, spacing)
        full = _moves(nb, stencil, inflated, spacing, radius, contact, ok, taut=taut)
        ext_ok, into_src, into_k = full.ok[lat.n_lat:, :-1], full.ext_src, full.ext_k
        e0 = lat.n_lat
        rows, cols = np.nonzero(ext_ok)
        ext_seg = np.zeros(ext_ok.shape, np.float32)
        ext_seg[rows, cols] = _move_clearance(nb.xy[e0 + rows], full.nbr[e0 + rows, cols], nb.xy, dist, robot_radius)
        into_seg = _move_clearance(nb.xy[into_src], e0 + into_k, nb.xy, dist, robot_radius)
    rays = _rays(occupancy.occupied, np.concatenate([lat.xy, bridges]), n_rays, ray_range) if lat.n_lat + len(bridges) \
        else np.zeros((0, n_rays), np.float32)
    rays = np.asarray(rays, np.float32)
    return MapBase(key=base_key(occupancy, settings, digest), settings=settings, distance=dist, inflated=inflated,
                   labels=labels, lattice_ok=ok, seg_clear=seg.astype(np.float32), rays=rays[:lat.n_lat],
                   bridges=bridges, bridge_ok=ext_ok, into_src=into_src, into_k=into_k, bridge_seg=ext_seg,
                   into_seg=into_seg, bridge_rays=rays[lat.n_lat:],
                   taut_sides=np.zeros(0, np.int8) if taut is None else np.asarray(taut, np.int8))


def _move_clearance(src_xy, tgt, xy, dist, robot_radius):
    """f32 [m]: :func:`terms._segment_clearance` of the moves src_xy -> xy[tgt] (the same numbers)."""
    vals = _pair_clearance(src_xy, xy[tgt] - src_xy, dist)
    return np.minimum(vals - robot_radius, 1e6).astype(np.float32)


_ARRAYS = ("distance", "inflated", "lattice_ok", "seg_clear", "rays", "bridges", "bridge_ok", "into_src", "into_k",
           "bridge_seg", "into_seg", "bridge_rays", "taut_sides")
_DTYPES = {"distance": np.float32, "inflated": np.bool_, "lattice_ok": np.bool_, "seg_clear": np.float32,
           "rays": np.float32, "bridges": np.int64, "labels": np.int32, "bridge_ok": np.bool_, "into_src": np.int64,
           "into_k": np.int64, "bridge_seg": np.float32, "into_seg": np.float32, "bridge_rays": np.float32,
           "taut_sides": np.int8}


def save_base(path: str, base: MapBase) -> None:
    """Writes ``base`` to ``path`` (``.npz``, uncompressed, atomic: complete or absent)."""
    meta = json.dumps({"key": base.key, "settings": base.settings, "format": BASE_FORMAT})
    arrays = {k: getattr(base, k) for k in _ARRAYS}
    if base.labels is not None:
        arrays["labels"] = base.labels

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.frombuffer(meta.encode(), dtype=np.uint8), **arrays)

    write_atomic(path, write, suffix=".npz")


def load_base(path: str, key: str) -> MapBase | None:
    """The base in ``path`` if it is a complete file of :func:`save_base` for ``key``, else None
    (absent, truncated, another key or layout, wrong dtypes or shapes). Never unpickles."""
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode())
            if meta.get("key") != key or meta.get("format") != BASE_FORMAT:
                return None
            arrays = {k: z[k] for k in _ARRAYS + (("labels",) if "labels" in z.files else ())}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, UnicodeDecodeError):
        return None
    if any(a.dtype != _DTYPES[k] for k, a in arrays.items()):
        return None
    s = meta["settings"]
    ok, seg, rays = arrays["lattice_ok"], arrays["seg_clear"], arrays["rays"]
    shapes_ok = (arrays["distance"].shape == arrays["inflated"].shape and arrays["distance"].ndim == 2
                 and ok.ndim == 2 and seg.shape == ok.shape and rays.shape == (ok.shape[0], s["n_rays"])
                 and arrays["bridges"].ndim == 2 and arrays["bridges"].shape[1] == 2
                 and arrays["bridge_ok"].shape[0] == arrays["bridges"].shape[0]
                 and arrays["into_src"].shape == arrays["into_k"].shape == arrays["into_seg"].shape
                 and arrays["bridge_seg"].shape == arrays["bridge_ok"].shape
                 and arrays["bridge_rays"].shape == (arrays["bridges"].shape[0], s["n_rays"])
                 and arrays["taut_sides"].ndim == 1 and len(arrays["taut_sides"]) <= arrays["bridges"].shape[0]
                 and ("labels" not in arrays or arrays["labels"].shape == arrays["inflated"].shape))
    if not shapes_ok:
        return None
    return MapBase(key=key, settings=s, distance=arrays["distance"], inflated=arrays["inflated"],
                   labels=arrays.get("labels"), lattice_ok=ok, seg_clear=seg, rays=rays, bridges=arrays["bridges"],
                   bridge_ok=arrays["bridge_ok"], into_src=arrays["into_src"], into_k=arrays["into_k"],
                   bridge_seg=arrays["bridge_seg"], into_seg=arrays["into_seg"], bridge_rays=arrays["bridge_rays"],
                   taut_sides=arrays["taut_sides"])


def base_file(folder: str, key: str) -> str:
    """Where the base of ``key`` lives in a cache folder."""
    return os.path.join(folder, key[:40] + ".npz")
