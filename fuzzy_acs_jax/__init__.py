"""fuzzy-acs-jax: Fuzzy-Ant Colony System path planning for nonholonomic mobile robots, in JAX.

The pipeline follows the data, one module per stage:

* :mod:`~fuzzy_acs_jax.maps` - load / inflate -> :class:`OccupancyMap`
* :mod:`~fuzzy_acs_jax.geometry` - stencil, touched cells, the collision rule, rays
* :mod:`~fuzzy_acs_jax.problem` - lattice, moves, compact table -> :class:`Problem`
* :mod:`~fuzzy_acs_jax.attract` - fuzzy, polar and goal attractiveness
* :mod:`~fuzzy_acs_jax.updates` - pheromone table, local and global updates (thesis / ACS-1997 / MMAS)
* :mod:`~fuzzy_acs_jax.local_search` - path lengths and the drop / move local search
* :mod:`~fuzzy_acs_jax.colony` - ``init`` / ``step`` / ``solve`` as one XLA program -> :class:`ColonyResult`
* :mod:`~fuzzy_acs_jax.optimum` - the exact optimum on the same graph
* :mod:`~fuzzy_acs_jax.sweep` - parameter grids x seeds in one call
* :mod:`~fuzzy_acs_jax.buckets` - pad move graphs to a shared shape: many problems, one program
* :mod:`~fuzzy_acs_jax.study_spec`, :mod:`~fuzzy_acs_jax.study`, :mod:`~fuzzy_acs_jax.study_report` - declared
  studies (maps x queries x grid x seeds): sharded, chunked, resumable, a folder of Parquet files
* :mod:`~fuzzy_acs_jax.planner` - ``plan(...)`` -> :class:`PlanResult` (JSON, figures)
* :mod:`~fuzzy_acs_jax.kinematics` - differential drive, exact arc / Euler
* :mod:`~fuzzy_acs_jax.controller` - the pure pursuit law (MATLAB and geometric modes, regulation)
* :mod:`~fuzzy_acs_jax.rollout` - the ``lax.scan`` rollout, the batch layout, metrics
* :mod:`~fuzzy_acs_jax.following` - ``follow(plan)`` -> :class:`FollowResult` (JSON, figures, GIF)
* :mod:`~fuzzy_acs_jax.navigate` - ``navigate(map, start, goal)`` = plan -> refine -> follow ->
  :class:`NavigateResult` (the verdict: reached, collided, time, clearance, length driven)
"""
import time as _time

_IMPORT_START = _time.perf_counter()  # the CLI's "import_s" starts here

from .colony import ColonyConfig, ColonyResult, Params, get_preset, run_colony, solve
from .exact import optimal_path
from .graph import Problem, build_problem
from .maps import OccupancyMap, builtin_map, load_map, load_scen
from .pipeline import FollowResult, NavigateResult, PlanResult, follow, navigate, plan, plan_problem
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

__all__ = ["ColonyConfig", "ColonyResult", "DiffDrive", "FollowResult", "NavigateResult", "OccupancyMap", "Params",
           "PlanResult", "Problem", "PursuitConfig", "PursuitParams", "build_problem", "builtin_map", "follow",
           "get_preset", "load_map", "load_scen", "navigate", "optimal_path", "plan", "plan_problem", "run_colony",
           "solve", "sweep", "Query", "StudySpec", "load_spec", "run_study", "load_results",
           "enable_compile_cache"]

_IMPORT_END = _time.perf_counter()
