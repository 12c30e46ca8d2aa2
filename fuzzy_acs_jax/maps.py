"""Occupancy maps: loaders, the distance field and obstacle inflation.

Stage 1 of the pipeline (map -> problem -> colony -> result). Everything here is host-side NumPy:
a map is read once, before anything is compiled.

Coordinates everywhere are pixels, ``x`` = column and ``y`` = row counted from the first row of
the file (the MovingAI convention). A pixel is the closed unit square centred on its integer
coordinates, ``[x - 1/2, x + 1/2] x [y - 1/2, y + 1/2]``.

Formats (see ``../shared/maps/README.md`` for the public benchmark files):

* images (PNG / PGM / BMP / JPEG): grey level below ``threshold * 255`` is an obstacle
  (dark = obstacle, the thesis's black-on-white map, NOTES.md section 1.1);
* ROS ``map_server`` YAML + image: ``p = (255 - v) / 255`` (or ``v / 255`` when ``negate: 1``),
  occupied when ``p > occupied_thresh``, free when ``p < free_thresh``, unknown in between
  (blocked by default); ``resolution`` and ``origin`` are kept;
* MovingAI ``.map`` (``.`` ``G`` ``S`` free; ``@`` ``O`` ``T`` ``W`` blocked) and ``.scen``;
* the 0/1 text matrices of ant-colony papers (1 = obstacle, first line = top row);
* plain boolean arrays (``True`` = obstacle).

Generated maps, reproducible from a seed (:func:`random_map`, :func:`maze_map`), and a MovingAI
writer (:func:`save_movingai`) so that a study can name them as files.

Loaders never evaluate what they read: the YAML reader accepts ``key: value`` lines only.
"""
from __future__ import annotations

import dataclasses
import math
import os
from typing import NamedTuple

import numpy as np

__all__ = [
    "MapError",
    "OccupancyMap",
    "Scenario",
    "from_array",
    "load_map",
    "load_image",
    "load_ros_yaml",
    "load_movingai",
    "load_scen",
    "load_matrix",
    "distance_field",
    "inflate",
    "builtin_map_path",
    "builtin_map",
    "THESIS_START",
    "THESIS_GOAL",
    "distance_field_px",
    "clearance_m",
    "random_map",
    "maze_map",
    "save_movingai",
]

#: The thesis's start and goal in pixels (NOTES.md section 1.1).
THESIS_START = (50, 50)
THESIS_GOAL = (250, 250)


class MapError(ValueError):
    """A map file or array that cannot be used; the message names the file and the problem."""


@dataclasses.dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A 2-D occupancy grid.

    Attributes:
      occupied: bool [H, W]; True = obstacle. Row 0 is the first row of the file.
      resolution_m: metres per pixel (thesis: 1 px = 2 cm).
      origin: (x, y, yaw) of the lower-left pixel in metres (ROS convention); (0, 0, 0) otherwise.
      source: where the map came from (a path or ``"<array>"``), used in error messages.
    """

    occupied: np.ndarray  # bool [H, W]
    resolution_m: float = 0.02
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = "<array>"

    def __post_init__(self):
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.shape[0] == 0 or occ.shape[1] == 0:
            raise MapError(f"map {self.source!r}: expected a non-empty 2-D grid, got shape {occ.shape}")
        if not math.isfinite(self.resolution_m) or self.resolution_m <= 0:
            raise MapError(f"map {self.source!r}: resolution must be > 0 m/px, got {self.resolution_m}")
        occ = occ.astype(bool)
        if occ.all():
            raise MapError(f"map {self.source!r}: every cell is blocked (no free space to plan in)")
        occ.setflags(write=False)
        object.__setattr__(self, "occupied", occ)

    @property
    def height(self) -> int:
        return int(self.occupied.shape[0])

    @property
    def width(self) -> int:
        return int(self.occupied.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    def inside(self, x: float, y: float) -> bool:
        """True when pixel (x, y) lies on the map (x = column, y = row)."""
        return 0 <= x <= self.width - 1 and 0 <= y <= self.height - 1


class Scenario(NamedTuple):
    """One MovingAI ``.scen`` query: pixels, x = column, y = row, 0-based from the top-left."""

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float  # octile length, no corner cutting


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
    """Grey levels uint8 [H, W] of an image file (PIL, which matplotlib depends on)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            if im.mode in ("I;16", "I;16B", "I"):
                arr = np.asarray(im, dtype=np.float64)
                arr = np.round(255.0 * arr / max(arr.max(), 1.0)).astype(np.uint8)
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


def from_array(occupied, resolution_m: float = 1.0, source: str = "<array>") -> OccupancyMap:
    """Wraps a boolean array (True = obstacle; [H, W], row 0 = top)."""
    arr = np.asarray(occupied)
    if arr.dtype != bool:
        if not np.issubdtype(arr.dtype, np.number) or not np.all(np.isfinite(arr)):
            raise MapError(f"map {source!r}: array must be boolean or finite numbers, got dtype {arr.dtype}")
        arr = arr != 0
    return OccupancyMap(arr, resolution_m=resolution_m, source=source)


def random_map(height: int, width: int, density: float, seed: int, resolution_m: float = 1.0) -> OccupancyMap:
    """Single-pixel random obstacles: ``numpy.random.default_rng(seed).random((height, width)) <
    density`` (the MovingAI "random" maps' recipe; issue 8's 512 x 512, 20 % maps)."""
    _check_generated(height, width, seed)
    if not 0.0 <= float(density) < 1.0:
        raise MapError(f"random_map: density must be in [0, 1), got {density!r}")
    occ = np.random.default_rng(int(seed)).random((int(height), int(width))) < float(density)
    return OccupancyMap(occ, resolution_m=resolution_m, source=f"random-{height}x{width}-{density:g}-seed{seed}")


def maze_map(height: int, width: int, corridor: int, seed: int, wall: int = 1, resolution_m: float = 1.0) -> OccupancyMap:
    """A perfect maze (one path between any two cells; randomised depth-first carving, the
    "recursive backtracker") of ``corridor``-pixel corridors and ``wall``-pixel walls, from ``seed``.

    Cells are ``corridor`` x ``corridor`` squares on a pitch of ``corridor + wall`` pixels; the
    border is wall, and pixels beyond the last whole cell stay blocked.
    """
    _check_generated(height, width, seed)
    for name, v in (("corridor", corridor), ("wall", wall)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise MapError(f"maze_map: {name} must be an integer >= 1, got {v!r}")
    pitch = corridor + wall
    ny, nx = (height - wall) // pitch, (width - wall) // pitch
    if ny < 1 or nx < 1:
        raise MapError(f"maze_map: a {width} x {height} map holds no {corridor}-pixel cell with {wall}-pixel walls")
    rng = np.random.default_rng(int(seed))
    occ = np.ones((height, width), bool)

    def carve(cy, cx, dy=0, dx=0):  # the cell, and the wall towards the cell at (cy + dy, cx + dx)
        y0, x0 = wall + cy * pitch, wall + cx * pitch
        occ[y0:y0 + corridor, x0:x0 + corridor] = False
        if dy or dx:
            ys = slice(y0 + corridor, y0 + pitch) if dy > 0 else (slice(y0 - wall, y0) if dy < 0 else slice(y0, y0 + corridor))
            xs = slice(x0 + corridor, x0 + pitch) if dx > 0 else (slice(x0 - wall, x0) if dx < 0 else slice(x0, x0 + corridor))
            occ[ys, xs] = False

    seen = np.zeros((ny, nx), bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    carve(0, 0)
    while stack:
        cy, cx = stack[-1]
        nbrs = [(cy + dy, cx + dx, dy, dx) for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= cy + dy < ny and 0 <= cx + dx < nx and not seen[cy + dy, cx + dx]]
        if not nbrs:
            stack.pop()
            continue
        y, x, dy, dx = nbrs[rng.integers(len(nbrs))]
        carve(cy, cx, dy, dx)
        carve(y, x)
        seen[y, x] = True
        stack.append((y, x))
    return OccupancyMap(occ, resolution_m=resolution_m, source=f"maze-{height}x{width}-c{corridor}-w{wall}-seed{seed}")


def _check_generated(height, width, seed):
    for name, v in (("height", height), ("width", width)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 65536:
            raise MapError(f"generated map: {name} must be an integer in [1, 65536], got {v!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 63:
        raise MapError(f"generated map: seed must be an integer in [0, 2**63), got {seed!r}")


def save_movingai(path, m: OccupancyMap) -> str:
    """Writes ``m`` as a MovingAI ``.map`` (``.`` free, ``@`` blocked), atomically; returns the path.
    ``load_movingai`` reads it back bit for bit (resolution is not stored: MovingAI has none)."""
    from .io import write_atomic

    occ = np.asarray(m.occupied, bool)
    text = (f"type octile\nheight {occ.shape[0]}\nwidth {occ.shape[1]}\nmap\n"
            + "\n".join("".join(r) for r in np.where(occ, "@", ".")) + "\n")

    def write(tmp):
        with open(tmp, "w", encoding="ascii") as fh:
            fh.write(text)
    write_atomic(path, write, suffix=".map")
    return os.fspath(path)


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
# Distance field and inflation
# ----------------------------------------------------------------------------------------------
def distance_field(occupied: np.ndarray, chunk: int = 32) -> np.ndarray:
    """Exact Euclidean distance from each pixel centre to the nearest obstacle pixel centre.

    Two passes (Danielsson / Felzenszwalb-Huttenlocher separable form): the vertical distance
    to the nearest obstacle in each column, then ``D[y, x] = min_k g[y, k]^2 + (x - k)^2``
    evaluated exactly (a brute-force minimum over k in row chunks: O(H W^2), < 1 s at 512 x 512).

    Args:
      occupied: bool [H, W].
    Returns:
      float32 [H, W] in pixels; 0 on obstacles; ``inf`` everywhere when there is no obstacle.
    """
    occ = np.asarray(occupied, dtype=bool)
    h, w = occ.shape
    if not occ.any():
        return np.full((h, w), np.inf, dtype=np.float32)
    big = float(h + w) ** 2
    # Pass 1: distance along the column to the nearest obstacle (forward then backward scan).
    g = np.full((h, w), big, dtype=np.float64)
    last = np.full(w, -np.inf)
    for y in range(h):
        last = np.where(occ[y], y, last)
        g[y] = y - last
    last = np.full(w, np.inf)
    for y in range(h - 1, -1, -1):
        last = np.where(occ[y], y, last)
        g[y] = np.minimum(g[y], last - y)
    g2 = np.where(np.isfinite(g), g, big) ** 2  # [H, W]
    # Pass 2: exact lower envelope by brute force over k, chunked over rows.
    xs = np.arange(w, dtype=np.float64)
    dx2 = (xs[:, None] - xs[None, :]) ** 2  # [W(x), W(k)]
    out = np.empty((h, w), dtype=np.float64)
    for y0 in range(0, h, chunk):
        blk = g2[y0 : y0 + chunk]  # [c, W(k)]
        out[y0 : y0 + chunk] = np.min(blk[:, None, :] + dx2[None, :, :], axis=2)
    return np.sqrt(out).astype(np.float32)


def inflate(occupied: np.ndarray, robot_radius_px: float, dist: np.ndarray | None = None) -> np.ndarray:
    """Obstacles grown by a disk: a pixel is blocked when its centre lies within
    ``robot_radius_px`` of an obstacle pixel's centre (``distance <= r``); r = 0 is a point robot.

    Args:
      occupied: bool [H, W].
      robot_radius_px: >= 0, pixels.
      dist: optional precomputed :func:`distance_field` of ``occupied``.
    Returns:
      bool [H, W]: the configuration-space obstacles of the robot's centre.
    """
    if not math.isfinite(robot_radius_px) or robot_radius_px < 0:
        raise ValueError(f"robot_radius must be a finite number >= 0 px, got {robot_radius_px}")
    occ = np.asarray(occupied, dtype=bool)
    if robot_radius_px == 0:
        return occ.copy()
    if dist is None:
        dist = distance_field(occ)
    return occ | (dist <= robot_radius_px)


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


# ----------------------------------------------------------------------------------------------
# Clearance of a robot footprint (used by the pure pursuit rollout, fuzzy_acs_jax.rollout)
# ----------------------------------------------------------------------------------------------
def distance_field_px(occupancy: np.ndarray, dist: np.ndarray | None = None) -> np.ndarray:
    """:func:`distance_field` capped at H + W, for :func:`clearance_m`.

    The cap keeps the bilinear lookup from multiplying an infinity by a zero weight on a map with
    no obstacle.

    Args:
      occupancy: bool [H, W], True = blocked.
      dist: optional precomputed :func:`distance_field` of ``occupancy`` (``Problem.distance``).
    Returns:
      f32 [H, W] distance in pixels (0 on blocked pixels; H + W where nothing is blocked).
    """
    occ = np.asarray(occupancy, bool)
    if occ.ndim != 2:
        raise ValueError(f"occupancy must be a 2-D bool array, got shape {occ.shape}")
    h, w = occ.shape
    return np.minimum(distance_field(occ) if dist is None else dist, np.float32(h + w))


def clearance_m(position, distance_px, resolution_m, footprint_radius_m):
    """Clearance [m] of a disk footprint centred at ``position`` (JAX, traceable).

    clearance = resolution * min(D(p) - 1/2, distance to the map edge) - footprint radius, with D
    the bilinear interpolation of the distance field at p = position / resolution (pixels,
    x = column, y = row, pixel centres at integers). The half pixel turns the centre-to-centre
    distance into the distance to the blocked pixel's square (exact along the axes, at most
    0.21 px optimistic on diagonals). The map edge (half a pixel beyond the outer pixel centres)
    counts as an obstacle.

    Args:
      position: f32 [2, *B] (x, y) [m].
      distance_px: f32 [H, W] from :func:`distance_field_px`.
      resolution_m: f32 [] metres per pixel.
      footprint_radius_m: f32 [] or [*B] [m].
    Returns:
      f32 [*B]; negative means the footprint overlaps a blocked pixel or leaves the map.
    """
    import jax.numpy as jnp  # maps is host-side NumPy; only this helper runs under jit

    h, w = distance_px.shape
    p0 = position[0] / resolution_m
    p1 = position[1] / resolution_m
    x = jnp.clip(p0, 0.0, w - 1.0)
    y = jnp.clip(p1, 0.0, h - 1.0)
    x0 = jnp.clip(jnp.floor(x), 0, max(w - 2, 0)).astype(jnp.int32)
    y0 = jnp.clip(jnp.floor(y), 0, max(h - 2, 0)).astype(jnp.int32)
    x1 = jnp.minimum(x0 + 1, w - 1)
    y1 = jnp.minimum(y0 + 1, h - 1)
    fx = x - x0
    fy = y - y0
    top = (1 - fx) * distance_px[y0, x0] + fx * distance_px[y0, x1]
    bottom = (1 - fx) * distance_px[y1, x0] + fx * distance_px[y1, x1]
    d = (1 - fy) * top + fy * bottom - 0.5
    edge = jnp.minimum(jnp.minimum(p0 + 0.5, w - 0.5 - p0), jnp.minimum(p1 + 0.5, h - 0.5 - p1))
    return resolution_m * jnp.minimum(d, edge) - footprint_radius_m
