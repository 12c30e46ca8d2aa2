"""Scenes: what changes on a map while the robot drives (moving discs, obstacles that appear and
disappear) and what the robot can sense (a range sensor; without one it knows the static map).

>>> from fuzzy_acs_jax import maps
>>> from fuzzy_acs_jax.dynamic import load_scene, random_scene
>>> m = maps.builtin_map()
>>> scene = load_scene("examples/scenes/crossing.toml", m)        # checked against the map
>>> scene = random_scene(m, (50, 50), (250, 250), n_obstacles=5, speed_mps=0.3, seed=0)

A scene file (TOML; every key, its unit and default in docs/dynamic.md): coordinates in map
pixels (x = column, y = row, as the CLI's), rectangles inclusive, times in seconds, sizes and
speeds in metres::

    [[obstacle]]            # a moving disc
    radius_m = 0.2
    speed_mps = 0.25        # or times_s = [...]: one duration per segment
    waypoints = [[300, 60], [60, 260]]
    loop = true             # back and forth along the waypoints (false: stop at the end)
    offset_s = 0.0          # how far along its trajectory it is at t = 0 [s]

    [[blocked]]             # a static obstacle that appears (and, with to_s, disappears)
    rect = [120, 100, 140, 160]   # x0, y0, x1, y1; or disc = [x, y] with radius_px
    from_s = 5.0

    [sensor]                # the robot knows only what it has sensed (no static map)
    kind = "lidar"          # or "ir5" (the thesis's Qbot: 5 beams at 0..180 degrees, 1.5 m)
    beams = 180
    range_m = 4.0
    fov_deg = 360
    noise_m = 0.0

The arrays the JAX side uses (:class:`SceneArrays`) are padded to static counts, so scenes with
as many discs and blocks batch into one program (``jax.vmap`` over scenes).
"""
from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Mapping

import numpy as np

from .. import maps as maps_lib
from ..util import pytree_dataclass, read_toml

__all__ = ["SceneError", "MovingDisc", "Blocked", "Sensor", "Scene", "SceneArrays", "load_scene", "scene_from_dict",
           "random_scene", "SENSOR_KINDS", "DEFAULT_SENSOR", "IR5_ANGLES_DEG"]

SENSOR_KINDS = ("lidar", "ir5")

#: The thesis's Qbot (its section on the polar obstacle density): five infrared range sensors at
#: 0, 45, 90, 135 and 180 degrees from the robot's right side, i.e. -90 .. +90 degrees from its
#: heading, each reading up to d_th = 1.5 m.
IR5_ANGLES_DEG = (-90.0, -45.0, 0.0, 45.0, 90.0)
IR5_RANGE_M = 1.5

_TOP_KEYS = ("obstacle", "blocked", "sensor")
_OBSTACLE_KEYS = ("radius_m", "speed_mps", "times_s", "waypoints", "loop", "offset_s")
_BLOCKED_KEYS = ("rect", "disc", "radius_px", "from_s", "to_s")
_SENSOR_KEYS = ("kind", "beams", "range_m", "fov_deg", "noise_m")


class SceneError(ValueError):
    """A scene that cannot run; the message names the file (or "scene"), the key and the value."""


@dataclasses.dataclass(frozen=True)
class MovingDisc:
    """A disc moving along pixel waypoints: f64[K, 2] (x, y) px, ``times_s`` f64[K - 1] per segment.

    ``loop``: back and forth along the waypoints; else it stops at the last one. ``offset_s``: how
    far along its trajectory it is at t = 0."""

    radius_m: float
    waypoints: np.ndarray
    times_s: np.ndarray
    loop: bool = True
    offset_s: float = 0.0

    @property
    def duration_s(self) -> float:
        return float(np.sum(self.times_s))

    def position(self, t: float) -> np.ndarray:
        """(x, y) px at time ``t`` s (host NumPy; :func:`world.disc_positions` is the JAX one)."""
        wp, cum = self.waypoints, np.concatenate([[0.0], np.cumsum(self.times_s)])
        total = cum[-1]
        tau = t + self.offset_s
        if total <= 0:
            return wp[0].astype(float)
        tau = (total - abs(total - tau % (2 * total))) if self.loop else min(max(tau, 0.0), total)
        k = int(np.clip(np.searchsorted(cum, tau, side="right") - 1, 0, len(wp) - 2))
        f = (tau - cum[k]) / self.times_s[k] if self.times_s[k] > 0 else 0.0
        return wp[k] + f * (wp[k + 1] - wp[k])


@dataclasses.dataclass(frozen=True)
class Blocked:
    """Pixels blocked from ``from_s`` to ``to_s`` (inf: for good): a rectangle ``rect`` (x0, y0, x1,
    y1 inclusive) or a disc of ``radius_px`` around ``disc`` (x, y) (pixel centres within it)."""

    rect: tuple[int, int, int, int] | None = None
    disc: tuple[float, float] | None = None
    radius_px: float = 0.0
    from_s: float = 0.0
    to_s: float = math.inf

    def mask(self, shape) -> np.ndarray:
        """bool [H, W]: the pixels it blocks."""
        h, w = shape
        out = np.zeros((h, w), bool)
        if self.rect is not None:
            x0, y0, x1, y1 = self.rect
            out[y0:y1 + 1, x0:x1 + 1] = True
        else:
            yy, xx = np.mgrid[0:h, 0:w]
            out = (xx - self.disc[0]) ** 2 + (yy - self.disc[1]) ** 2 <= self.radius_px ** 2
        return out

    def active(self, t: float) -> bool:
        return self.from_s <= t < self.to_s


@dataclasses.dataclass(frozen=True)
class Sensor:
    """A range sensor: ``beams`` rays spread over ``fov_deg`` (centred on the heading; 360 = all
    round, the first beam straight ahead), each reading up to ``range_m``, with Gaussian noise of
    ``noise_m`` (then clipped to [0, range]). ``kind="ir5"``: the thesis's five beams
    (:data:`IR5_ANGLES_DEG`, 1.5 m unless ``range_m`` is given)."""

    kind: str = "lidar"
    beams: int = 360
    range_m: float = 4.0
    fov_deg: float = 360.0
    noise_m: float = 0.0

    def angles_rad(self) -> np.ndarray:
        """f64[B]: each beam's angle from the robot's heading."""
        if self.kind == "ir5":
            return np.radians(np.asarray(IR5_ANGLES_DEG))
        if self.fov_deg >= 360.0:
            return 2 * np.pi * np.arange(self.beams) / self.beams
        if self.beams == 1:
            return np.zeros(1)
        return np.radians(np.linspace(-self.fov_deg / 2, self.fov_deg / 2, self.beams))


#: What a robot without a ``[sensor]`` perceives moving obstacles and new blocks with.
DEFAULT_SENSOR = Sensor()


@dataclasses.dataclass(frozen=True)
class Scene:
    """A checked scene on one map (``load_scene``, ``scene_from_dict``, ``random_scene``).

    ``sensor`` None: the robot knows the static map and sees changes through
    :data:`DEFAULT_SENSOR`; a Sensor: it starts from an empty map and knows only what it senses."""

    obstacles: tuple[MovingDisc, ...] = ()
    blocked: tuple[Blocked, ...] = ()
    sensor: Sensor | None = None
    map_shape: tuple[int, int] = (0, 0)
    resolution_m: float = 1.0
    source: str = "scene"

    @property
    def known_map(self) -> bool:
        return self.sensor is None

    @property
    def perception(self) -> Sensor:
        return DEFAULT_SENSOR if self.sensor is None else self.sensor

    def check_start(self, start, robot_radius_m: float) -> None:
        """A SceneError when at t = 0 a disc overlaps the robot's footprint at ``start`` (x, y) px,
        or an active block covers a pixel within its radius."""
        start = np.asarray(start, float)
        res = self.resolution_m
        for i, ob in enumerate(self.obstacles):
            gap = np.hypot(*(ob.position(0.0) - start)) * res - ob.radius_m - robot_radius_m
            if gap < 0:
                raise SceneError(f"{self.source}: obstacle[{i}] at t = 0 s overlaps the robot at the start "
                                 f"({start[0]:g}, {start[1]:g}) by {-100 * gap:.1f} cm")
        for i, b in enumerate(self.blocked):
            if b.active(0.0):
                ys, xs = np.nonzero(b.mask(self.map_shape))
                d = np.hypot(xs - start[0], ys - start[1]).min() * res if len(xs) else math.inf
                if d <= robot_radius_m:
                    raise SceneError(f"{self.source}: blocked[{i}] is active at t = 0 s within the robot radius "
                                     f"{robot_radius_m:g} m of the start ({start[0]:g}, {start[1]:g})")

    def arrays(self, max_obstacles: int | None = None, max_waypoints: int | None = None,
               max_blocked: int | None = None) -> "SceneArrays":
        """The scene as padded arrays for JAX (see :class:`SceneArrays`); counts default to its own."""
        return SceneArrays.from_scene(self, max_obstacles, max_waypoints, max_blocked)


@pytree_dataclass
@dataclasses.dataclass(frozen=True)
class SceneArrays:
    """A scene's moving discs and blocks as padded arrays (pytree leaves; ``jax.vmap`` over scenes).

    Attributes:
      disc_wp: f32[N, K, 2] waypoints px (padded: the last repeated); disc_cum: f32[N, K] time at
        each waypoint [s] from the trajectory's start; disc_total: f32[N] its duration [s];
      disc_r_px: f32[N] radius px (0: padding, never hits); disc_loop: bool[N]; disc_offset: f32[N] [s].
      block_box: f32[M, 4] x0, y0, x1, y1 of a rectangle's pixel squares (x0 - 1/2 ...), or of a
        disc block's bounding box; block_disc: f32[M, 3] (x, y, r px) of a disc block (r < 0: a
        rectangle); block_from / block_to: f32[M] [s] (padding: never active).
    """

    disc_wp: Any
    disc_cum: Any
    disc_total: Any
    disc_r_px: Any
    disc_loop: Any
    disc_offset: Any
    block_box: Any
    block_disc: Any
    block_from: Any
    block_to: Any

    @classmethod
    def from_scene(cls, scene: Scene, max_obstacles=None, max_waypoints=None, max_blocked=None) -> "SceneArrays":
        n = max(1, len(scene.obstacles)) if max_obstacles is None else int(max_obstacles)
        k = max([2] + [len(o.waypoints) for o in scene.obstacles]) if max_waypoints is None else int(max_waypoints)
        mb = max(1, len(scene.blocked)) if max_blocked is None else int(max_blocked)
        if len(scene.obstacles) > n or len(scene.blocked) > mb or any(len(o.waypoints) > k for o in scene.obstacles):
            raise SceneError(f"{scene.source}: {len(scene.obstacles)} obstacles / {len(scene.blocked)} blocks do not "
                             f"fit the padding ({n} obstacles of {k} waypoints, {mb} blocks)")
        wp = np.zeros((n, k, 2), np.float32)
        cum = np.zeros((n, k), np.float32)
        total = np.zeros(n, np.float32)
        r = np.zeros(n, np.float32)
        loop = np.zeros(n, bool)
        off = np.zeros(n, np.float32)
        for i, o in enumerate(scene.obstacles):
            c = np.concatenate([[0.0], np.cumsum(o.times_s)])
            pad = k - len(o.waypoints)
            wp[i] = np.concatenate([o.waypoints, np.repeat(o.waypoints[-1:], pad, 0)])
            cum[i] = np.concatenate([c, np.full(pad, c[-1] + 1.0)])  # padded segments are never entered
            total[i], r[i] = c[-1], o.radius_m / scene.resolution_m
            loop[i], off[i] = o.loop, o.offset_s
        box = np.zeros((mb, 4), np.float32)
        disc = np.full((mb, 3), -1.0, np.float32)
        b_from = np.full(mb, np.inf, np.float32)
        b_to = np.full(mb, -np.inf, np.float32)
        for j, b in enumerate(scene.blocked):
            if b.rect is not None:
                x0, y0, x1, y1 = b.rect
                box[j] = (x0 - 0.5, y0 - 0.5, x1 + 0.5, y1 + 0.5)
            else:
                disc[j] = (b.disc[0], b.disc[1], b.radius_px)
                box[j] = (b.disc[0] - b.radius_px - 0.5, b.disc[1] - b.radius_px - 0.5,
                          b.disc[0] + b.radius_px + 0.5, b.disc[1] + b.radius_px + 0.5)
            b_from[j], b_to[j] = b.from_s, b.to_s
        return cls(disc_wp=wp, disc_cum=cum, disc_total=total, disc_r_px=r, disc_loop=loop, disc_offset=off,
                   block_box=box, block_disc=disc, block_from=b_from, block_to=b_to)


# ----------------------------------------------------------------------------------------------
# Reading and checking
# ----------------------------------------------------------------------------------------------
def load_scene(path, occupancy: maps_lib.OccupancyMap) -> Scene:
    """Reads a TOML scene and checks it against ``occupancy`` (its size and resolution)."""
    path = os.fspath(path)
    return scene_from_dict(read_toml(path, "scene file", SceneError), occupancy, source=path)


def _number(err, key, v, lo=None, hi=None, lo_open=False, inf_ok=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise err(key, f"must be a number, got {v!r}")
    v = float(v)
    if math.isnan(v) or (math.isinf(v) and not inf_ok):
        raise err(key, f"must be a finite number, got {v!r}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise err(key, f"must be {'>' if lo_open else '>='} {lo:g}, got {v:g}")
    if hi is not None and v > hi:
        raise err(key, f"must be <= {hi:g}, got {v:g}")
    return v


def _point(err, key, v, shape) -> tuple[float, float]:
    h, w = shape
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise err(key, f"must be [x, y] pixels, got {v!r}")
    x, y = (_number(err, key, c) for c in v)
    if not (0 <= x <= w - 1 and 0 <= y <= h - 1):
        raise err(key, f"[{x:g}, {y:g}] is off the {w} x {h} px map (x in [0, {w - 1}], y in [0, {h - 1}])")
    return x, y


def _errors(source):
    def make(key, text):
        return SceneError(f"{source}: {key}: {text}")
    return make


def _unknown(err, prefix, table, allowed):
    if not isinstance(table, Mapping):
        raise err(prefix.rstrip("."), f"must be a table, got {table!r}")
    for k in table:
        if k not in allowed:
            raise err(f"{prefix}{k}", f"unknown key; allowed: {', '.join(allowed)}")


def _obstacle(err, key, t, shape, res) -> MovingDisc:
    _unknown(err, f"{key}.", t, _OBSTACLE_KEYS)
    if "radius_m" not in t or "waypoints" not in t:
        raise err(key, "needs radius_m and waypoints")
    radius = _number(err, f"{key}.radius_m", t["radius_m"], 0.0, lo_open=True)
    pts = t["waypoints"]
    if not isinstance(pts, list) or not pts:
        raise err(f"{key}.waypoints", f"must be a list of [x, y] pixels, got {pts!r}")
    wp = np.array([_point(err, f"{key}.waypoints[{i}]", p, shape) for i, p in enumerate(pts)], float)
    if len(wp) == 1:
        wp = np.concatenate([wp, wp])
    seg = np.hypot(*np.diff(wp, axis=0).T) * res  # [m]
    if "speed_mps" in t and "times_s" in t:
        raise err(key, "give speed_mps or times_s, not both")
    if "times_s" in t:
        times = t["times_s"]
        if not isinstance(times, list) or len(times) != len(seg):
            raise err(f"{key}.times_s", f"must be {len(seg)} durations (one per segment), got {times!r}")
        times = np.array([_number(err, f"{key}.times_s[{i}]", v, 0.0, lo_open=True) for i, v in enumerate(times)])
    elif np.any(seg > 0):
        if "speed_mps" not in t:
            raise err(key, "a moving obstacle needs speed_mps (m/s) or times_s (s per segment)")
        speed = _number(err, f"{key}.speed_mps", t["speed_mps"], 0.0, lo_open=True)
        times = seg / speed
    else:
        times = np.zeros(len(seg))
    loop = t.get("loop", True)
    if not isinstance(loop, bool):
        raise err(f"{key}.loop", f"must be true or false, got {loop!r}")
    offset = _number(err, f"{key}.offset_s", t.get("offset_s", 0.0))
    return MovingDisc(radius_m=radius, waypoints=wp, times_s=times, loop=loop, offset_s=offset)


def _blocked(err, key, t, shape) -> Blocked:
    _unknown(err, f"{key}.", t, _BLOCKED_KEYS)
    h, w = shape
    if ("rect" in t) == ("disc" in t):
        raise err(key, "give rect = [x0, y0, x1, y1] or disc = [x, y] with radius_px")
    rect = disc = None
    radius = 0.0
    if "rect" in t:
        r = t["rect"]
        if not isinstance(r, list) or len(r) != 4 or not all(isinstance(v, int) and not isinstance(v, bool) for v in r):
            raise err(f"{key}.rect", f"must be four integer pixels [x0, y0, x1, y1], got {r!r}")
        x0, y0, x1, y1 = r
        if not (0 <= x0 <= x1 <= w - 1 and 0 <= y0 <= y1 <= h - 1):
            raise err(f"{key}.rect", f"{r} must satisfy 0 <= x0 <= x1 <= {w - 1} and 0 <= y0 <= y1 <= {h - 1} "
                                     f"(the {w} x {h} px map; inclusive)")
        rect = (x0, y0, x1, y1)
        if "radius_px" in t:
            raise err(f"{key}.radius_px", "is for a disc")
    else:
        disc = _point(err, f"{key}.disc", t["disc"], shape)
        radius = _number(err, f"{key}.radius_px", t.get("radius_px", 0.0), 0.0)
    t0 = _number(err, f"{key}.from_s", t.get("from_s", 0.0), 0.0)
    t1 = _number(err, f"{key}.to_s", t.get("to_s", math.inf), inf_ok=True)
    if t1 <= t0:
        raise err(f"{key}.to_s", f"must be after from_s = {t0:g} s, got {t1:g}")
    return Blocked(rect=rect, disc=disc, radius_px=radius, from_s=t0, to_s=t1)


def _sensor(err, t) -> Sensor:
    _unknown(err, "sensor.", t, _SENSOR_KEYS)
    kind = t.get("kind", "lidar")
    if kind not in SENSOR_KINDS:
        raise err("sensor.kind", f"must be one of {', '.join(SENSOR_KINDS)}, got {kind!r}")
    if kind == "ir5" and ("beams" in t or "fov_deg" in t):
        raise err("sensor", "ir5 has its five fixed beams: leave out beams and fov_deg")
    beams = t.get("beams", 360)
    if isinstance(beams, bool) or not isinstance(beams, int) or not 1 <= beams <= 4096:
        raise err("sensor.beams", f"must be an integer in [1, 4096], got {beams!r}")
    rng = _number(err, "sensor.range_m", t.get("range_m", IR5_RANGE_M if kind == "ir5" else 4.0), 0.0, lo_open=True)
    fov = _number(err, "sensor.fov_deg", t.get("fov_deg", 360.0), 0.0, 360.0, lo_open=True)
    noise = _number(err, "sensor.noise_m", t.get("noise_m", 0.0), 0.0)
    return Sensor(kind=kind, beams=5 if kind == "ir5" else beams, range_m=rng, fov_deg=180.0 if kind == "ir5" else fov,
                  noise_m=noise)


def scene_from_dict(data: Mapping, occupancy: maps_lib.OccupancyMap, source: str = "scene") -> Scene:
    """A :class:`Scene` from a parsed TOML table, checked against ``occupancy``; a SceneError names
    the key and the value."""
    err = _errors(source)
    _unknown(err, "", data, _TOP_KEYS)
    shape, res = occupancy.shape, float(occupancy.resolution_m)
    obs = data.get("obstacle", [])
    blk = data.get("blocked", [])
    for name, v in (("obstacle", obs), ("blocked", blk)):
        if not isinstance(v, list):
            raise err(name, f"must be an array of tables ([[{name}]]), got {v!r}")
    obstacles = tuple(_obstacle(err, f"obstacle[{i}]", t, shape, res) for i, t in enumerate(obs))
    blocked = tuple(_blocked(err, f"blocked[{i}]", t, shape) for i, t in enumerate(blk))
    sensor = _sensor(err, data["sensor"]) if "sensor" in data else None
    return Scene(obstacles=obstacles, blocked=blocked, sensor=sensor, map_shape=shape, resolution_m=res, source=source)


# ----------------------------------------------------------------------------------------------
# Generated scenes
# ----------------------------------------------------------------------------------------------
def _along(path, s):
    """The point at arc length s [px] along the polyline path f64[P, 2] and the unit tangent there."""
    seg = np.diff(path, axis=0)
    lens = np.hypot(*seg.T)
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
    f = (s - cum[k]) / lens[k] if lens[k] > 0 else 0.0
    return path[k] + f * seg[k], seg[k] / max(lens[k], 1e-12)


def _reach(free, p, direction, max_px):
    """How far [px] from p along direction the disc's centre stays on free pixels (<= max_px)."""
    h, w = free.shape
    last = 0.0
    for d in np.arange(1.0, max_px + 1e-9, 1.0):
        q = np.rint(p + d * direction).astype(int)
        if not (0 <= q[0] < w and 0 <= q[1] < h) or not free[q[1], q[0]]:
            break
        last = d
    return last


def random_scene(occupancy: maps_lib.OccupancyMap, start, goal, *, n_obstacles: int = 5, speed_mps: float = 0.3,
                 radius_m: float = 0.2, path=None, robot_speed_mps: float = 0.3, robot_radius_m: float = 0.2,
                 cross_m: float = 3.0, jitter_s: float = 0.0, sensor: Sensor | None = None,
                 seed: int = 0) -> Scene:
    """``n_obstacles`` discs that cross the robot's way, timed to meet it (a seeded draw).

    Each disc crosses ``path`` (waypoints px; default the straight start-goal line) at a point drawn
    uniformly between 20 % and 85 % of its length, at an angle drawn within 30 degrees of square,
    back and forth over up to ``cross_m`` metres of free space (it stops short of static obstacles
    grown by its radius), and is timed to pass the crossing point when a robot driving the path at
    ``robot_speed_mps`` from t = 0 gets there, give or take a time drawn uniformly within
    ``jitter_s`` (0: exactly then, so a robot that does not replan meets it). No disc overlaps the
    robot at the start at t = 0 (a draw that would is redrawn).

    Returns a :class:`Scene` with ``sensor`` as given (None: the static map is known).
    """
    check = _errors("random_scene")
    n = int(n_obstacles)
    if n < 0:
        raise check("n_obstacles", f"must be >= 0, got {n_obstacles!r}")
    for key, v in (("speed_mps", speed_mps), ("radius_m", radius_m), ("robot_speed_mps", robot_speed_mps),
                   ("cross_m", cross_m)):
        _number(check, key, v, 0.0, lo_open=True)
    _number(check, "jitter_s", jitter_s, 0.0)
    res = float(occupancy.resolution_m)
    pts = np.asarray([start, goal] if path is None else path, float)
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    if length <= 0:
        raise check("path", "has zero length")
    r_px = radius_m / res
    free = ~maps_lib.inflate(occupancy.occupied, r_px)
    rng = np.random.default_rng(seed)
    obstacles = []
    for i in range(n):
        for _ in range(100):
            s = rng.uniform(0.2, 0.85) * length
            p, tangent = _along(pts, s)
            ang = math.pi / 2 + rng.uniform(-math.pi / 6, math.pi / 6)
            d = np.array([tangent[0] * math.cos(ang) - tangent[1] * math.sin(ang),
                          tangent[0] * math.sin(ang) + tangent[1] * math.cos(ang)])
            half = cross_m / 2 / res
            a = p - _reach(free, p, -d, half) * d
            b = p + _reach(free, p, d, half) * d
            if np.hypot(*(b - a)) < 2 * r_px:
                continue  # no room to cross here
            to_p = float(np.hypot(*(p - a))) * res / speed_mps
            disc = MovingDisc(radius_m=radius_m, waypoints=np.stack([a, b]),
                              times_s=np.array([float(np.hypot(*(b - a))) * res / speed_mps]), loop=True,
                              offset_s=to_p - s * res / robot_speed_mps + rng.uniform(-jitter_s, jitter_s))
            gap = np.hypot(*(disc.position(0.0) - pts[0])) * res - radius_m - robot_radius_m
            if gap > 0.05:
                obstacles.append(disc)
                break
        else:
            raise check("n_obstacles", f"could not place obstacle {i} crossing the path (no free room)")
    return Scene(obstacles=tuple(obstacles), sensor=sensor, map_shape=occupancy.shape, resolution_m=res,
                 source=f"random_scene(seed={seed})")
