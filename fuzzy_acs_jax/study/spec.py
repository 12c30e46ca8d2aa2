"""A study declaration: maps x queries x parameter grid x seeds, in Python or as a TOML file.

>>> spec = StudySpec(name="demo", preset="default", seeds=8, grid={"q0": [0.5, 0.9]}, config={"n_iters": 50},
...                  queries=[Query(map="builtin", start=(50, 50), goal=(250, 250))])
>>> spec = load_spec("demo.toml")          # the same, from a file (docs/studies.md)
>>> plan = resolve(spec)                   # every check, every map, problem and optimum

The keys, the grid and the checks: docs/studies.md, "The declaration"; what :func:`resolve` returns:
docs/design/studies.md, "Resolving a declaration".
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import os
from typing import Any, Mapping, Sequence

import numpy as np

from .. import maps as maps_lib
from ..colony import PARAM_RANGES, PRESETS, ColonyConfig, Params, check_problem_fits, check_seed, get_preset
from ..exact import optimal_path
from ..graph import Problem, ProblemError
from ..maps import default_robot_radius
from ..pipeline import Planner
from ..util import check_type, read_toml

__all__ = ["SpecError", "Query", "StudySpec", "ResolvedQuery", "ResolvedStudy", "load_spec", "resolve", "STREAMS", "MAX_SEEDS"]


#: How a trial's random key is made. ``common``: ``jax.random.key(seed)`` for every trial (common
#: random numbers: seed k of any trial is ``fuzzy-acs plan --seed k`` on its query and values);
#: ``independent``: ``fold_in(key(seed), trial id)``, a stream of its own per trial.
STREAMS = ("common", "independent")
MAX_SEEDS = 1_000_000

_TOP_KEYS = ("name", "preset", "seeds", "optimal", "streams", "history", "config", "grid", "query")
_QUERY_KEYS = ("map", "start", "goal", "spacing", "radius", "robot_radius", "contact", "nodes", "scen", "scen_rows",
               "scen_buckets")
_CONFIG_FIELDS = tuple(f.name for f in dataclasses.fields(ColonyConfig))


class SpecError(ValueError):
    """A study declaration that cannot run; the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class Query:
    """One planning query, or a set of them from a MovingAI scenario file.

    Attributes:
      map: ``"builtin"`` or a map file (image, ROS YAML, MovingAI ``.map``, 0/1 matrix); a
        relative path is taken from the spec's folder.
      start, goal: (x, y) pixels (the thesis's (50, 50) and (250, 250) on the built-in map);
        leave them out and give ``scen`` to take queries from a scenario file.
      spacing, radius: lattice spacing and reach radius, pixels (``fuzzy-acs plan``'s defaults).
      robot_radius: pixels; default as ``fuzzy-acs plan`` (20 cm on metric maps, 0 on grids).
      contact: the collision convention, ``"forbidden"`` (a move may not touch a blocked square)
        or ``"allowed"`` (the any-angle benchmarks' rule); see ``graph.build_problem``.
      nodes: the node set, ``"lattice"``, ``"connected"``, ``"bridged"`` (extra nodes where the
        lattice misses narrow passages) or ``"corners"`` (the obstacles' convex corners on a coarse
        lattice); see ``graph.build_problem``.
      scen: a MovingAI ``.scen`` file; with ``scen_rows`` (0-based rows) or ``scen_buckets``
        (every row of those buckets).
    """

    map: str = "builtin"
    start: tuple | None = None
    goal: tuple | None = None
    spacing: int = 10
    radius: float = 150.0
    robot_radius: float | None = None
    contact: str = "forbidden"
    nodes: str = "lattice"
    scen: str | None = None
    scen_rows: tuple | None = None
    scen_buckets: tuple | None = None


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """A study: every query x every grid point x every seed, with one preset.

    Attributes:
      name: a label (letters, digits, ``-_.``).
      queries: :class:`Query` list (TOML: ``[[query]]`` tables).
      preset: ``thesis``, ``default``, ``acs1997`` or ``mmas`` (resolved per query, as ``plan``).
      seeds: a count N (seeds 0 .. N-1) or a list of distinct seeds in [0, 2**32).
      optimal: compute each query's exact optimum and every run's gap.
      config: static :class:`ColonyConfig` overrides for every trial (``n_iters = 50``).
      grid: ``{axis: values}``; axes are Params fields (traced) or ColonyConfig fields (static).
      history: keep each run's best cost per iteration (``best_history``, +inf before the first
        path), its distinct ant paths per iteration (``n_paths``: the trails remaining, dead ends
        included) and the share of ants that reached the goal per iteration (``arrived``).
      streams: ``common`` or ``independent`` (see :data:`STREAMS`).
      source: where the spec came from (for messages); base_dir: where relative paths start.
    """

    name: str
    queries: Sequence[Query]
    preset: str = "default"
    seeds: int | Sequence[int] = 8
    optimal: bool = True
    config: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    grid: Mapping[str, Sequence] = dataclasses.field(default_factory=dict)
    history: bool = False
    streams: str = "common"
    source: str = "<python>"
    base_dir: str = "."

    @classmethod
    def from_dict(cls, data: Mapping, source: str = "<dict>", base_dir: str = ".") -> "StudySpec":
        """A spec from parsed TOML (or any mapping of the same keys)."""
        err = _err(source)
        if not isinstance(data, Mapping):
            raise err("", f"a study is a table of keys, got {type(data).__name__}")
        _no_unknown(err, "", data, _TOP_KEYS)
        if "name" not in data:
            raise err("name", "is required")
        raw = data.get("query")
        if raw is None:
            raise err("query", "at least one [[query]] table is required")
        if not isinstance(raw, list) or not all(isinstance(q, Mapping) for q in raw):
            raise err("query", "must be a list of tables ([[query]])")
        queries = []
        for i, q in enumerate(raw):
            _no_unknown(err, f"query[{i}].", q, _QUERY_KEYS)
            queries.append(Query(**{k: tuple(v) if isinstance(v, list) else v for k, v in q.items()}))
        for key in ("config", "grid"):
            if not isinstance(data.get(key, {}), Mapping):
                raise err(key, f"must be a table ([{key}])")
        kw = {k: data[k] for k in ("preset", "seeds", "optimal", "history", "streams") if k in data}
        return cls(name=data["name"], queries=tuple(queries), config=dict(data.get("config", {})),
                   grid=dict(data.get("grid", {})), source=source, base_dir=base_dir, **kw)


def load_spec(path: str) -> StudySpec:
    """Reads a TOML study declaration (relative map paths are taken from its folder)."""
    path = os.fspath(path)
    data = read_toml(path, "study spec", SpecError)
    return StudySpec.from_dict(data, source=path, base_dir=os.path.dirname(os.path.abspath(path)))


def _err(source):
    def make(key, text):
        return SpecError(f"{source}: {key}: {text}" if key else f"{source}: {text}")
    return make


def _no_unknown(err, prefix, table, allowed):
    for k in table:
        if k not in allowed:
            raise err(f"{prefix}{k}", f"unknown key; allowed: {', '.join(allowed)}")


# ----------------------------------------------------------------------------------------------
# Resolution: every check, every map and problem, before anything compiles
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True, eq=False)
class ResolvedQuery:
    """One explicit query, its problem and the preset's settings on it."""

    index: int
    map: str                 # "builtin" or an absolute path
    map_sha256: str
    start: tuple[float, float]  # pixels, as declared (ints stay ints)
    goal: tuple[float, float]
    spacing: int
    radius: float
    robot_radius: float
    contact: str
    nodes: str
    scen_row: int | None
    problem: Problem
    params: Params           # the preset's values on this problem (tau0 is a length scale)
    config: ColonyConfig     # the preset's config with the spec's [config] overrides
    optimal_length: float | None  # the exact lattice optimum (inf: unreachable), None if not asked

    def to_json(self) -> dict:
        return {"map": self.map, "map_sha256": self.map_sha256, "start": list(self.start),
                "goal": list(self.goal), "spacing": self.spacing, "radius": self.radius,
                "robot_radius": self.robot_radius, "contact": self.contact, "nodes": self.nodes,
                "scen_row": self.scen_row}


@dataclasses.dataclass(frozen=True, eq=False)
class ResolvedStudy:
    """A checked study: explicit queries, grid points (outer product, declared order), seeds."""

    spec: StudySpec
    queries: tuple[ResolvedQuery, ...]
    axes: tuple[str, ...]
    points: tuple[tuple, ...]      # every grid point, values in axis order
    seeds: tuple[int, ...]
    static_axes: tuple[str, ...]   # the ColonyConfig axes (one program per value)

    @property
    def n_trials(self) -> int:
        return len(self.queries) * len(self.points) * len(self.seeds)

    def trial(self, tid: int) -> tuple[int, int, int]:
        """(query index, grid point index, seed index) of trial id ``tid`` (query-major)."""
        q, rest = divmod(tid, len(self.points) * len(self.seeds))
        g, s = divmod(rest, len(self.seeds))
        return q, g, s

    def to_json(self) -> dict:
        """The resolved spec a result folder is bound to (JSON types only)."""
        s = self.spec
        return {"name": s.name, "preset": s.preset, "seeds": list(self.seeds), "optimal": bool(s.optimal),
                "streams": s.streams, "history": bool(s.history), "config": dict(sorted(s.config.items())),
                "grid": {a: [_plain(v) for v in s.grid[a]] for a in self.axes},
                "queries": [q.to_json() for q in self.queries]}


def _plain(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    return v


def _sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _check_top(spec: StudySpec, err):
    if not isinstance(spec.name, str) or not spec.name or not all(c.isalnum() or c in "-_." for c in spec.name):
        raise err("name", f"must be a non-empty string of letters, digits and -_. , got {spec.name!r}")
    if spec.preset not in PRESETS:
        raise err("preset", f"must be one of {', '.join(PRESETS)}, got {spec.preset!r}")
    for key in ("optimal", "history"):
        if not isinstance(getattr(spec, key), bool):
            raise err(key, f"must be true or false, got {getattr(spec, key)!r}")
    if spec.streams not in STREAMS:
        raise err("streams", f"must be one of {', '.join(STREAMS)}, got {spec.streams!r}")


def _seeds(spec: StudySpec, err) -> tuple[int, ...]:
    s = spec.seeds
    if isinstance(s, bool):
        raise err("seeds", f"must be a count or a list of integers, got {s!r}")
    if isinstance(s, (int, np.integer)):
        if not 1 <= int(s) <= MAX_SEEDS:
            raise err("seeds", f"a count must be in [1, {MAX_SEEDS}], got {s}")
        return tuple(range(int(s)))
    if not isinstance(s, (list, tuple)) or not s:
        raise err("seeds", f"must be a count or a non-empty list of integers, got {s!r}")
    out = []
    for v in s:
        try:
            out.append(check_seed(v))
        except ValueError as e:
            raise err("seeds", str(e)) from None
    if len(set(out)) != len(out):
        raise err("seeds", f"has repeated seeds {sorted(v for v in set(out) if out.count(v) > 1)}")
    if len(out) > MAX_SEEDS:
        raise err("seeds", f"at most {MAX_SEEDS} seeds, got {len(out)}")
    return tuple(out)


def _config_overrides(spec: StudySpec, err) -> dict:
    for k in spec.config:
        if k not in _CONFIG_FIELDS:
            raise err(f"config.{k}", f"unknown colony setting; allowed: {', '.join(_CONFIG_FIELDS)}")
    try:
        ColonyConfig().replace(**spec.config)
    except (TypeError, ValueError) as e:
        raise err("config", str(e)) from None
    return dict(spec.config)


def _grid(spec: StudySpec, err) -> tuple[tuple[str, ...], tuple[str, ...]]:
    axes = tuple(spec.grid)
    for a in axes:
        vals = spec.grid[a]
        key = f"grid.{a}"
        if a in spec.config:
            raise err(key, "is also set in [config]; set it in one place")
        if a not in PARAM_RANGES and a not in _CONFIG_FIELDS:
            raise err(key, f"unknown parameter; Params: {', '.join(PARAM_RANGES)}; "
                           f"ColonyConfig: {', '.join(_CONFIG_FIELDS)}")
        if not isinstance(vals, (list, tuple)) or len(vals) == 0:
            raise err(key, f"must be a non-empty list of values, got {vals!r}")
        if len(set(map(repr, vals))) != len(vals):
            raise err(key, f"has repeated values {list(vals)}")
        try:
            if a in PARAM_RANGES:
                if any(isinstance(v, (bool, str)) or not isinstance(v, (int, float)) for v in vals):
                    raise ValueError(f"values must be numbers, got {list(vals)}")
                Params().replace(**{a: np.asarray(vals, np.float32)})
            else:
                for v in vals:
                    ColonyConfig().replace(**{a: v})
        except (TypeError, ValueError) as e:
            raise err(key, str(e)) from None
    return axes, tuple(a for a in axes if a in _CONFIG_FIELDS)


def _path(spec: StudySpec, value, err, key) -> str:
    if not isinstance(value, str) or not value:
        raise err(key, f"must be a file path, got {value!r}")
    path = value if os.path.isabs(value) else os.path.normpath(os.path.join(spec.base_dir, value))
    if not os.path.isfile(path):
        raise err(key, f"file not found: {value!r} (looked for {path})")
    return path


def _xy(value, err, key):
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise err(key, f"must be [x, y] in pixels, got {value!r}")
    return tuple(value)


def _expand(spec: StudySpec, i: int, q: Query, err):
    """[(map path or builtin, map, start, goal, scen row)] of one [[query]] table."""
    key = f"query[{i}]"
    if q.map == "builtin":
        m, path, digest = maps_lib.builtin_map(), "builtin", _sha256(maps_lib.builtin_map_path())
    else:
        path = _path(spec, q.map, err, f"{key}.map")
        try:
            m = maps_lib.load_map(path)
        except maps_lib.MapError as e:
            raise err(f"{key}.map", str(e)) from None
        digest = _sha256(path)
    if q.scen is None:
        if q.scen_rows is not None or q.scen_buckets is not None:
            raise err(key, "scen_rows / scen_buckets need scen")
        start, goal = q.start, q.goal
        if q.map == "builtin":
            start = maps_lib.THESIS_START if start is None else start
            goal = maps_lib.THESIS_GOAL if goal is None else goal
        if start is None or goal is None:
            raise err(key, "start and goal (or scen) are required for a map other than the built-in one")
        return m, path, digest, [(_xy(start, err, f"{key}.start"), _xy(goal, err, f"{key}.goal"), None)]
    if q.start is not None or q.goal is not None:
        raise err(key, "give start and goal, or scen, not both")
    scen_path = _path(spec, q.scen, err, f"{key}.scen")
    try:
        rows = maps_lib.load_scen(scen_path)
    except maps_lib.MapError as e:
        raise err(f"{key}.scen", str(e)) from None
    if (q.scen_rows is None) == (q.scen_buckets is None):
        raise err(key, "a scen query needs scen_rows or scen_buckets (one of them)")
    if q.scen_rows is not None:
        picked = []
        for r in q.scen_rows:
            if isinstance(r, bool) or not isinstance(r, int) or not 0 <= r < len(rows):
                raise err(f"{key}.scen_rows", f"row {r!r} is not in [0, {len(rows) - 1}] of {q.scen}")
            picked.append(r)
    else:
        buckets = set(q.scen_buckets)
        picked = [r for r, row in enumerate(rows) if row.bucket in buckets]
        if not picked:
            raise err(f"{key}.scen_buckets", f"no row of {q.scen} is in buckets {sorted(buckets)}")
    return m, path, digest, [(rows[r].start, rows[r].goal, r) for r in picked]


def _number(err, key, value, lo, integer=False):
    ok = (isinstance(value, int) if integer else isinstance(value, (int, float))) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value < lo:
        raise err(key, f"must be {'an integer' if integer else 'a number'} >= {lo}, got {value!r}")
    return value


def resolve(spec: StudySpec, *, progress=None) -> ResolvedStudy:
    """Checks a spec, expands scenario queries, builds every problem and (if asked) optimum.

    Raises:
      SpecError naming the file and key, before anything compiles.
    """
    check_type(spec, StudySpec, "a study needs a StudySpec (or load_spec(path))", error=SpecError)
    err = _err(spec.source)
    _check_top(spec, err)
    seeds = _seeds(spec, err)
    overrides = _config_overrides(spec, err)
    axes, static_axes = _grid(spec, err)
    if overrides.get("cost", "length") != "length" or "cost" in spec.grid:
        key = "config.cost" if "cost" in overrides else "grid.cost"
        raise err(key, "studies plan under cost = 'length' only: the rows' gap is to the length optimum "
                       "(the turn-aware optimum is exact.turn_optimum; see experiments/quality.py --parts turn)")
    if not spec.queries:
        raise err("query", "at least one query is required")
    resolved = []
    for i, q in enumerate(spec.queries):
        if not isinstance(q, Query):
            raise err(f"query[{i}]", f"must be a Query, got {type(q).__name__}")
        key = f"query[{i}]"
        spacing = _number(err, f"{key}.spacing", q.spacing, 1, integer=True)
        radius = float(_number(err, f"{key}.radius", q.radius, 0))
        m, path, digest, cases = _expand(spec, i, q, err)
        rr = default_robot_radius(m) if q.robot_radius is None else float(
            _number(err, f"{key}.robot_radius", q.robot_radius, 0))
        try:  # one planner per query: its map's part is built once for all its cases
            planner = Planner(m, spacing=spacing, radius=radius, robot_radius=rr, contact=q.contact, nodes=q.nodes)
        except (ProblemError, ValueError) as e:
            raise err(key, str(e)) from None
        for start, goal, row in cases:
            where = key + (f" (scen row {row})" if row is not None else "")
            if progress:
                progress(f"building query {len(resolved)}: {os.path.basename(path)} {start} -> {goal}")
            try:
                prob = planner.problem(start, goal)
            except (ProblemError, ValueError) as e:
                raise err(where, str(e)) from None
            pre = get_preset(spec.preset, prob)
            try:
                config = pre.config.replace(**overrides)
            except ValueError as e:
                raise err("config", str(e)) from None
            if config.cost != "length":
                raise err("preset", f"{spec.preset!r} plans under cost = {config.cost!r}; studies plan under "
                                    "cost = 'length' only (their gap is to the length optimum)")
            for point in itertools.product(*[tuple(spec.grid[a]) for a in static_axes]):
                try:
                    check_problem_fits(prob.n_nodes, config.replace(**dict(zip(static_axes, point))))
                except ValueError as e:
                    raise err(where, str(e)) from None
            opt = optimal_path(prob).length if spec.optimal else None
            resolved.append(ResolvedQuery(
                index=len(resolved), map=path, map_sha256=digest, start=tuple(_plain(v) for v in start),
                goal=tuple(_plain(v) for v in goal), spacing=int(spacing), radius=radius, robot_radius=float(rr),
                contact=q.contact, nodes=q.nodes,
                scen_row=row, problem=prob, params=pre.params, config=config,
                optimal_length=None if opt is None else float(opt)))
    points = tuple(itertools.product(*[tuple(spec.grid[a]) for a in axes]))
    return ResolvedStudy(spec=spec, queries=tuple(resolved), axes=axes, points=points, seeds=seeds,
                         static_axes=static_axes)
