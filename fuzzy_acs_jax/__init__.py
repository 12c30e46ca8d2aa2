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

from .colony import ColonyResult, run_colony, solve
from .following import FollowResult, follow
from .kinematics import DiffDrive
from .maps import OccupancyMap, builtin_map, load_map, load_scen
from .navigate import NavigateResult, navigate
from .optimum import optimal_path
from .params import ColonyConfig, Params
from .planner import PlanResult, plan, plan_problem
from .presets import get_preset
from .problem import Problem, build_problem
from .controller import PursuitConfig, PursuitParams
from .sweep import sweep
from .study import load_results, run_study
from .study_spec import Query, StudySpec, load_spec
from .compile_cache import enable_compile_cache  # opt-in: importing it turns nothing on

__version__ = "0.1.0"

__all__ = ["ColonyConfig", "ColonyResult", "DiffDrive", "FollowResult", "NavigateResult", "OccupancyMap", "Params",
           "PlanResult", "Problem", "PursuitConfig", "PursuitParams", "build_problem", "builtin_map", "follow",
           "get_preset", "load_map", "load_scen", "navigate", "optimal_path", "plan", "plan_problem", "run_colony",
           "solve", "sweep", "Query", "StudySpec", "load_spec", "run_study", "load_results",
           "enable_compile_cache"]

_IMPORT_END = _time.perf_counter()
