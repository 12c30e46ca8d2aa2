"""The module paths of fuzzy-acs-jax 0.1 (one flat package), kept for one release.

``import fuzzy_acs_jax.problem`` (and the other flat modules of 0.1) warns with a
:class:`DeprecationWarning` and gives a module whose names, private ones included, are looked up
in the modules it was split into (:data:`MOVED`). ``maps``, ``colony``, ``study`` and ``cli`` are
subpackages of the same name; their old private names resolve the same way (:func:`forward`).
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

#: old module -> the modules (under ``fuzzy_acs_jax.``) that hold its names now, the main one first
MOVED = {
    "attract": ("colony.attract", "colony.params", "graph.types",),
    "buckets": ("graph.buckets", "graph.types",),
    "cli": ("cli.commands", "cli.parser", "pursuit.kinematics", "graph.geometry", "graph.types", "pursuit.types",
            "study.spec", "cli.help", "cli.progress", "cli.checks", "cli.study", "pipeline.following",
            "util.compile_cache", "pipeline.navigation", "pipeline.planning", "study.reporting", "maps.resolution",),
    "closed_loop": ("pipeline.closed_loop", "colony.params", "pursuit.kinematics", "graph.types", "pursuit.types",
                    "util.checks", "pursuit.rollouts", "colony.presets", "exact.optimum", "pipeline.planning",),
    "colony": ("colony.acs", "colony.pheromone", "colony.params", "colony.types", "graph.types", "colony.walk",
               "graph.paths",),
    "compile_cache": ("util.compile_cache",),
    "controller": ("pursuit.controller", "pursuit.types", "util.checks", "pursuit.kinematics",),
    "controller_tuning": ("pursuit.tuning.per_path", "pursuit.tuning.types", "pursuit.kinematics",
                          "pursuit.rollouts", "pursuit.types", "pursuit.tuning.boxes", "pursuit.tuning.objectives",
                          "pursuit.tuning.grid", "pursuit.tuning.gradient", "util.checks", "pursuit.controller",
                          "pursuit.paths",),
    "following": ("pipeline.following", "pursuit.kinematics", "graph.geometry", "pursuit.paths", "pipeline.results",
                  "pursuit.types", "plotting", "util.checks", "util.records", "pursuit.rollouts", "maps.resolution",),
    "geometry": ("graph.geometry", "graph.rays"),
    "io": ("util.records",),
    "kinematics": ("pursuit.kinematics", "util.checks",),
    "local_search": ("colony.local_search", "colony.params", "graph.types", "graph.paths",),
    "maps": ("maps.loaders", "maps.occupancy", "maps.generate", "maps.fields", "util.records",),
    "navigate": ("pipeline.navigation", "pipeline.closed_loop", "pursuit.kinematics", "pursuit.paths",
                 "pipeline.results", "pursuit.types", "util.checks", "maps.resolution", "pipeline.following",
                 "util.records",),
    "optimum": ("exact.optimum", "graph.types", "graph.distances",),
    "params": ("colony.params", "util.checks",),
    "planner": ("pipeline.planning", "pipeline.colony_runs", "colony.params", "util.compile_cache", "pipeline.closed_loop", "colony.types",
                "exact.optimum", "pipeline.results", "graph.types", "exact.refine", "exact.turn_aware",
                "maps.resolution", "graph.build", "graph.geometry", "graph.checks", "colony.acs", "colony.attract",
                "graph.distances", "util.records", "colony.presets", "graph.paths", "plotting",),
    "presets": ("colony.presets", "colony.params", "graph.types", "graph.distances",),
    "problem": ("graph.build", "graph.bridges", "graph.geometry", "graph.distances", "graph.types", "graph.lattice",
                "graph.checks", "graph.terms", "util.checks",),
    "reference_numba": ("baselines.numba_colony", "colony.params", "graph.types", "colony.acs",),
    "reference_numpy": ("baselines.numpy_colony", "colony.params", "graph.types",),
    "reference_pursuit_numpy": ("baselines.numpy_pursuit",),
    "refine": ("exact.refine", "exact.visibility", "graph.geometry",),
    "rollout": ("pursuit.rollouts", "pursuit.kinematics", "pursuit.types", "pursuit.controller",),
    "study": ("study.run", "study.folder", "study.layout", "colony.params", "study.spec", "colony.acs", "util.records",),
    "study_report": ("study.reporting", "study.sweeps",),
    "study_spec": ("study.spec", "colony.params", "colony.presets", "graph.types", "graph.build", "colony.acs",
                   "maps.resolution", "exact.optimum",),
    "sweep": ("study.sweeps", "colony.params", "colony.types", "graph.types", "colony.acs",),
    "turn_cost": ("exact.turn_aware", "graph.types", "graph.paths",),
    "updates": ("colony.pheromone", "colony.params",),
    "validation": ("util.checks",),
}
_PREFIX = "fuzzy_acs_jax."


def _find(old: str, name: str):
    """(the value, the module that holds it now) of the 0.1 name ``old.name``."""
    for target in MOVED[old]:
        mod = importlib.import_module(_PREFIX + target)
        if name in vars(mod):
            return getattr(mod, name), mod.__name__
    raise AttributeError(f"module {_PREFIX + old!r} has no attribute {name!r}")


def _lookup(old: str, name: str):
    return _find(old, name)[0]


def forward(old: str):
    """A module ``__getattr__`` that finds the names of the 0.1 module ``old`` where they live now."""

    def __getattr__(name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        value, holder = _find(old, name)
        home = getattr(value, "__module__", None)  # a function's or class's defining module
        where = home if isinstance(home, str) and home.startswith(_PREFIX) else holder
        warnings.warn(f"{_PREFIX + old}.{name} moved to {where} (the old path goes in the next release)",
                      DeprecationWarning, stacklevel=2)
        return value

    return __getattr__


class _Finder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``fuzzy_acs_jax.<old>`` for the 0.1 modules that are no longer files."""

    def find_spec(self, fullname, path=None, target=None):
        old = fullname[len(_PREFIX):] if fullname.startswith(_PREFIX) else None
        if old in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        return None

    def exec_module(self, module):
        old = module.__name__[len(_PREFIX):]
        warnings.warn(f"{module.__name__} moved to {_PREFIX + MOVED[old][0]} and its subpackage (the old path "
                      "goes in the next release)", DeprecationWarning, stacklevel=2)
        module.__getattr__ = lambda name: _lookup(old, name)


def install() -> None:
    """Puts the finder on ``sys.meta_path`` once (the package's ``__init__`` calls it)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
