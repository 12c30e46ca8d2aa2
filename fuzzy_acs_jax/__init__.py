"""fuzzy-acs-jax: Fuzzy-Ant Colony System path planning for nonholonomic mobile robots, in JAX.

The subpackages follow the data, each importing only those before it (``tests/test_layering.py``):

* :mod:`~fuzzy_acs_jax.util` - argument checks, provenance and atomic writes, the compile cache
* :mod:`~fuzzy_acs_jax.maps` - load, generate, inflate -> :class:`OccupancyMap`
* :mod:`~fuzzy_acs_jax.graph` - lattice, moves, node sets, distances -> :class:`Problem`
* :mod:`~fuzzy_acs_jax.colony` - the fuzzy / polar / goal attractiveness, pheromone, the ants'
  walk, ``init`` / ``step`` / ``solve`` as one XLA program -> :class:`ColonyResult`
* :mod:`~fuzzy_acs_jax.exact` - exact optima on the same graph (length, turn-aware) and the
  any-angle refinement
* :mod:`~fuzzy_acs_jax.pursuit` - differential drive, pure pursuit, the ``lax.scan`` rollout,
  controller tuning
* :mod:`~fuzzy_acs_jax.pipeline` - ``plan`` / ``follow`` / ``navigate`` and the closed-loop colony ->
  :class:`PlanResult`, :class:`FollowResult`, :class:`NavigateResult` (JSON, figures, GIFs)
* :mod:`~fuzzy_acs_jax.study` - parameter sweeps in one call; declared studies (maps x queries x
  grid x seeds), sharded, chunked, resumable, a folder of Parquet files
* :mod:`~fuzzy_acs_jax.baselines` - float64 NumPy and Numba references (tests and benchmarks)
* :mod:`~fuzzy_acs_jax.cli` - the ``fuzzy-acs`` command
"""
import time as _time

_IMPORT_START = _time.perf_counter()  # the CLI's "import_s" starts here

from .colony import ColonyConfig, ColonyResult, Params, get_preset, run_colony, solve
from .exact import optimal_path
from .graph import Problem, build_problem
from .maps import OccupancyMap, builtin_map, load_map, load_scen
from .pipeline import FollowResult, NavigateResult, Planner, PlanResult, follow, navigate, plan, plan_problem
from .pursuit import DiffDrive, PursuitConfig, PursuitParams
from .study import Query, StudySpec, load_results, load_spec, run_study, sweep
from .util import compat as _compat
from .util import enable_compile_cache  # opt-in: importing it turns nothing on

_compat.install()  # the 0.1 module paths (fuzzy_acs_jax.problem, ...) for one release, with a warning


def __getattr__(name: str):
    """``fuzzy_acs_jax.<0.1 module>`` without an import statement (one release, with a warning)."""
    if name in _compat.MOVED:
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__version__ = "0.1.0"

__all__ = [
    "ColonyConfig", "ColonyResult", "DiffDrive", "FollowResult", "NavigateResult", "OccupancyMap", "Params",
    "PlanResult", "Planner", "Problem", "PursuitConfig", "PursuitParams", "build_problem", "builtin_map", "follow",
    "get_preset", "load_map", "load_scen", "navigate", "optimal_path", "plan", "plan_problem", "run_colony",
    "solve", "sweep", "Query", "StudySpec", "load_spec", "run_study", "load_results", "enable_compile_cache"
]

_IMPORT_END = _time.perf_counter()
