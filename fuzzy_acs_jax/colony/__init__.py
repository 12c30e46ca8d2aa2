"""The Ant Colony System: parameters, attractiveness, pheromone, the ants' walk, the ACS loop."""

from ..util import compat
from .acs import check_problem_fits, check_seed, init, make_solver, result, run, run_colony, solve, step
from .attract import (
    edge_cost,
    eta_fuzzy,
    eta_goal,
    eta_polar,
    eta_power,
    goal_h,
    log_eta,
    log_eta_goal,
    membership,
    polar_density,
)
from .local_search import drop_pass, move_pass
from .params import (
    BACKTRACK_BUDGET,
    COSTS,
    DEAD_ENDS,
    EVAPORATION,
    GOAL_FORMS,
    GOAL_METRICS,
    LOCAL_SEARCH,
    MEMBERSHIPS,
    PARAM_RANGES,
    POLAR_MODES,
    VARIANTS,
    ColonyConfig,
    Params,
)
from .pheromone import (
    GLOBAL_UPDATES,
    LOG_EVAP_FLOOR,
    RENORM_EVERY,
    BestPath,
    Pheromone,
    global_update,
    init_pheromone,
    local_update,
    mmas_limits,
    renormalise,
    true_tau,
)
from .presets import PRESETS, Preset, default_max_steps, get_preset
from .types import ColonyResult, ColonyState, IterationMetrics
from .walk import roulette

__all__ = [
    "BACKTRACK_BUDGET", "BestPath", "COSTS", "ColonyConfig", "ColonyResult", "ColonyState", "DEAD_ENDS",
    "EVAPORATION", "GLOBAL_UPDATES", "GOAL_FORMS", "GOAL_METRICS", "IterationMetrics", "LOCAL_SEARCH",
    "LOG_EVAP_FLOOR", "MEMBERSHIPS", "PARAM_RANGES", "POLAR_MODES", "PRESETS", "Params", "Pheromone", "Preset",
    "RENORM_EVERY", "VARIANTS", "check_problem_fits", "check_seed", "default_max_steps", "drop_pass", "edge_cost",
    "eta_fuzzy", "eta_goal", "eta_polar", "eta_power", "get_preset", "global_update", "goal_h", "init",
    "init_pheromone", "local_update", "log_eta", "log_eta_goal", "make_solver", "membership", "mmas_limits",
    "move_pass", "polar_density", "renormalise", "result", "roulette", "run", "run_colony", "solve", "step",
    "true_tau"
]

__getattr__ = compat.forward("colony")  # the private names of 0.1's flat module, for one release, with a warning
