"""Occupancy maps from files: the loaders, the built-in thesis map and a MovingAI writer (host NumPy).

Coordinates are pixels, ``x`` = column and ``y`` = row from the first row of the file (MovingAI's
convention). Formats, by extension: images (dark = obstacle), ROS ``map_server`` YAML + image, MovingAI
``.map`` (and ``.scen`` queries), 0/1 text matrices (1 = obstacle). Loaders never evaluate what they read.

Each format's rules and thresholds: docs/design/graph.md, "Map formats and coordinates".
"""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from ..util.records import write_atomic
from .occupancy import MapError, OccupancyMap, Scenario

__all__ = ["load_map", "load_image", "load_ros_yaml", "load_movingai", "load_scen", "load_matrix", "builtin_map_path", "builtin_map", "save_movingai", "save_ros_yaml"]


# ----------------------------------------------------------------------------------------------
# Loaders
# ----------------------------------------------------------------------------------------------
_IMAGE_EXT = (".png", ".pgm", ".bmp", ".jpg", ".jpeg", ".tif", ".tiff", ".ppm")


def _check_file(path) -> str:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise MapError(f"map file {path!r} does not exist")
    if not os.path.isfile(path):
        raise MapError(f"map path {path!r} is not a file")
    return path


def _read_grey(path: str) -> np.ndarray:
    """Grey levels [H, W] of an image file on the 0 .. 255 scale (PIL, which matplotlib depends
    on): uint8 for 8-bit images; float64 for 16-bit ones, read at their bit depth's scale
    (65535 is white), so a grey is the same fraction of white at either depth."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):  # Pillow opens 16-bit PNG / PGM as these
                arr = np.asarray(im, dtype=np.float64) * (255.0 / 65535.0)
            else:
                arr = np.asarray(im.convert("L"), dtype=np.uint8)
    except (UnidentifiedImageError, OSError, SyntaxError) as err:
        raise MapError(f"map file {path!r} is not a readable image: {err}") from err
    return arr


def load_image(path, threshold: float = 0.5, resolution_m: float = 0.02) -> OccupancyMap:
    """Loads a PNG / PGM / BMP image: grey < ``threshold * 255`` is an obstacle.

    Args:
      path: image file.
      threshold: in (0, 1]; the grey level (as a fraction of white) below which a pixel is blocked.
      resolution_m: metres per pixel (the thesis map: 0.02).
    """
    path = _check_file(path)
    if not (0.0 < threshold <= 1.0) or math.isnan(threshold):
        raise MapError(f"map {path!r}: threshold must be in (0, 1], got {threshold}")
    grey = _read_grey(path)
    return OccupancyMap(grey < threshold * 255.0, resolution_m=resolution_m, source=path)


def _parse_simple_yaml(path: str) -> dict[str, str]:
    """``key: value`` lines of a ROS map YAML; comments and blank lines skipped. No evaluation."""
    out: dict[str, str] = {}
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, raw in enumerate(fh, 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            if ":" not in line:
                raise MapError(f"map yaml {path!r} line {lineno}: expected 'key: value', got {raw.strip()!r}")
            key, value = line.split(":", 1)
            out[key.strip()] = value.strip().strip("'\"")
    return out


def _yaml_float(meta: dict, key: str, path: str, default=None) -> float:
    if key not in meta:
        if default is None:
            raise MapError(f"map yaml {path!r}: missing required key {key!r}")
        return default
    try:
        value = float(meta[key])
    except ValueError:
        raise MapError(f"map yaml {path!r}: {key} must be a number, got {meta[key]!r}") from None
    if not math.isfinite(value):
        raise MapError(f"map yaml {path!r}: {key} must be finite, got {meta[key]!r}")
    return value


def load_ros_yaml(path, unknown_blocked: bool = True) -> OccupancyMap:
    """Loads a ROS ``map_server`` map (YAML + image), trinary mode.

    ``p = (255 - v) / 255`` (``v / 255`` when ``negate: 1``); occupied if ``p > occupied_thresh``,
    free if ``p < free_thresh``, unknown otherwise, and unknown is blocked unless
    ``unknown_blocked=False``. ``resolution`` and ``origin`` are kept; image row 0 is the top.
    """
    path = _check_file(path)
    meta = _parse_simple_yaml(path)
    if "image" not in meta:
        raise MapError(f"map yaml {path!r}: missing required key 'image'")
    image = meta["image"]
    if not os.path.isabs(image):
        image = os.path.join(os.path.dirname(path), image)
    if not os.path.exists(image):
        raise MapError(f"map yaml {path!r}: its image {image!r} does not exist")
    resolution = _yaml_float(meta, "resolution", path)
    occ_t = _yaml_float(meta, "occupied_thresh", path, 0.65)
    free_t = _yaml_float(meta, "free_thresh", path, 0.196)
    negate = int(_yaml_float(meta, "negate", path, 0.0))
    if not (0.0 <= free_t <= occ_t <= 1.0):
        raise MapError(f"map yaml {path!r}: need 0 <= free_thresh <= occupied_thresh <= 1, "
                       f"got free_thresh={free_t}, occupied_thresh={occ_t}")
    origin_txt = meta.get("origin", "[0, 0, 0]").strip("[]()")
    try:
        origin = tuple(float(v) for v in origin_txt.split(","))
    except ValueError:
        raise MapError(f"map yaml {path!r}: origin must be [x, y, yaw], got {meta.get('origin')!r}") from None
    if len(origin) != 3:
        raise MapError(f"map yaml {path!r}: origin must have 3 numbers, got {origin}")
    grey = _read_grey(image).astype(np.float64)
    p = grey / 255.0 if negate else (255.0 - grey) / 255.0
    occupied = p > occ_t
    unknown = ~occupied & ~(p < free_t)
    if unknown_blocked:
        occupied = occupied | unknown
    return OccupancyMap(occupied, resolution_m=resolution, origin=origin, source=path)


_MOVINGAI_FREE = frozenset(".GS")
_MOVINGAI_BLOCKED = frozenset("@OTW")


def load_movingai(path, resolution_m: float = 1.0) -> OccupancyMap:
    """Loads a MovingAI ``.map`` file (``type octile``, ``height``, ``width``, ``map``, rows).

    The grid must be exactly ``height`` rows of ``width`` characters (blank lines at the end of
    the file are ignored); anything else is a :class:`MapError` naming the header value and the
    count found, never a silently cut or padded map.
    """
    path = _check_file(path)
    with open(path, encoding="ascii", errors="replace") as fh:
        lines = [ln.rstrip("\r\n") for ln in fh]
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        i += 1
    if i == len(lines) or "height" not in header or "width" not in header:
        raise MapError(f"map file {path!r}: not a MovingAI map (needs 'height', 'width', 'map' lines)")
    try:
        h, w = int(header["height"]), int(header["width"])
    except ValueError:
        raise MapError(f"map file {path!r}: height/width must be integers, got {header}") from None
    if h < 1 or w < 1:
        raise MapError(f"map file {path!r}: header width {w} x height {h} must both be >= 1")
    rows = lines[i + 1 :]
    while rows and not rows[-1].strip():  # blank lines at the end of the file are not grid rows
        rows.pop()
    if len(rows) != h:
        raise MapError(f"map file {path!r}: header height {h} but {len(rows)} grid rows found "
                       f"(expected {w} x {h} characters)")
    bad = [k for k, r in enumerate(rows) if len(r) != w]
    if bad:
        raise MapError(f"map file {path!r}: header width {w} but grid row {bad[0]} has {len(rows[bad[0]])} "
                       f"characters ({len(bad)} of {h} rows differ)")
    grid = np.array([list(r) for r in rows])
    unknown = set(np.unique(grid)) - _MOVINGAI_FREE - _MOVINGAI_BLOCKED
    if unknown:
        raise MapError(f"map file {path!r}: unknown terrain characters {sorted(unknown)}")
    occupied = ~np.isin(grid, list(_MOVINGAI_FREE))
    return OccupancyMap(occupied, resolution_m=resolution_m, source=path)


def load_scen(path) -> list[Scenario]:
    """Reads a MovingAI ``.scen`` file (``version 1``, tab-separated rows)."""
    path = _check_file(path)
    out: list[Scenario] = []
    with open(path, encoding="ascii", errors="replace") as fh:
        for lineno, raw in enumerate(fh, 1):
            line = raw.rstrip("\r\n")
            if not line.strip() or line.lower().startswith("version"):
                continue
            parts = line.split("\t") if "\t" in line else line.split()
            if len(parts) != 9:
                raise MapError(f"scen file {path!r} line {lineno}: expected 9 fields, got {len(parts)}")
            try:
                b, name, w, h, sx, sy, gx, gy = (int(parts[0]), parts[1], *map(int, parts[2:8]))
                opt = float(parts[8])
            except ValueError:
                raise MapError(f"scen file {path!r} line {lineno}: bad number in {line!r}") from None
            out.append(Scenario(b, name, w, h, (sx, sy), (gx, gy), opt))
    return out


def load_matrix(path) -> OccupancyMap:
    """Reads a 0/1 text matrix (1 = obstacle, first line = top row), whitespace or comma separated."""
    path = _check_file(path)
    rows = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, raw in enumerate(fh, 1):
            line = raw.split("#", 1)[0].replace(",", " ").replace(";", " ").strip()
            if not line:
                continue
            tokens = line.split()
            if any(t not in ("0", "1") for t in tokens):
                raise MapError(f"matrix file {path!r} line {lineno}: values must be 0 or 1, got {raw.strip()!r}")
            vals = [int(t) for t in tokens]
            rows.append(vals)
    if not rows or len({len(r) for r in rows}) != 1:
        raise MapError(f"matrix file {path!r}: expected a non-empty rectangular 0/1 matrix")
    return OccupancyMap(np.array(rows, dtype=bool), resolution_m=1.0, source=path)


def save_movingai(path, m: OccupancyMap) -> str:
    """Writes ``m`` as a MovingAI ``.map`` (``.`` free, ``@`` blocked), atomically; returns the path.
    ``load_movingai`` reads it back bit for bit (resolution is not stored: MovingAI has none)."""

    occ = np.asarray(m.occupied, bool)
    text = (f"type octile\nheight {occ.shape[0]}\nwidth {occ.shape[1]}\nmap\n"
            + "\n".join("".join(r) for r in np.where(occ, "@", ".")) + "\n")

    def write(tmp):
        with open(tmp, "w", encoding="ascii") as fh:
            fh.write(text)
    write_atomic(path, write, suffix=".map")
    return os.fspath(path)


def save_ros_yaml(path, m: OccupancyMap) -> str:
    """Writes ``m`` as a ROS ``map_server`` map: ``path`` (``.yaml``) and its image beside it (the same
    name, ``.pgm``, binary P5: 0 blocked, 254 free), both atomically; returns the YAML's path.
    :func:`load_ros_yaml` reads the cells, resolution and origin back unchanged."""
    path = os.fspath(path)
    if not path.endswith(".yaml"):
        raise MapError(f"save_ros_yaml: the path must end in .yaml, got {path!r}")
    occ = np.asarray(m.occupied, bool)
    image = path[:-len(".yaml")] + ".pgm"
    pixels = np.where(occ, 0, 254).astype(np.uint8)

    def write_image(tmp):
        with open(tmp, "wb") as fh:
            fh.write(f"P5\n{occ.shape[1]} {occ.shape[0]}\n255\n".encode("ascii"))
            fh.write(pixels.tobytes())

    ox, oy, oyaw = m.origin
    text = (f"image: {os.path.basename(image)}\nresolution: {float(m.resolution_m)!r}\n"
            f"origin: [{float(ox)!r}, {float(oy)!r}, {float(oyaw)!r}]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n")

    def write_yaml(tmp):
        with open(tmp, "w", encoding="ascii") as fh:
            fh.write(text)
    write_atomic(image, write_image, suffix=".pgm")
    write_atomic(path, write_yaml, suffix=".yaml")
    return path


def load_map(path, *, threshold: float = 0.5, unknown_blocked: bool = True,
             resolution_m: float | None = None) -> OccupancyMap:
    """Loads any supported map by its file extension (see the module docstring)."""
    path = _check_file(path)
    ext = os.path.splitext(path)[1].lower()
    if ext in (".yaml", ".yml"):
        return load_ros_yaml(path, unknown_blocked=unknown_blocked)
    if ext == ".map":
        return load_movingai(path, resolution_m=resolution_m or 1.0)
    if ext in (".txt", ".csv", ".dat"):
        m = load_matrix(path)
        return dataclasses.replace(m, resolution_m=resolution_m or 1.0)
    if ext in _IMAGE_EXT:
        return load_image(path, threshold=threshold, resolution_m=resolution_m or 0.02)
    raise MapError(f"map file {path!r}: unknown extension {ext!r}; supported: "
                   f"{', '.join(_IMAGE_EXT + ('.yaml', '.map', '.txt'))}")


# ----------------------------------------------------------------------------------------------
# The built-in map
# ----------------------------------------------------------------------------------------------
def builtin_map_path() -> str:
    """Path of the shipped thesis-like map (``fuzzy_acs_jax/data/thesis_map.png``)."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "thesis_map.png")


def builtin_map() -> OccupancyMap:
    """The built-in 379 x 275 px map in the thesis's spirit (the original is not public).

    Made by ``scripts/make_thesis_map.py``; 1 px = 2 cm; start (50, 50), goal (250, 250).
    """
    return load_image(builtin_map_path(), threshold=0.5, resolution_m=0.02)
