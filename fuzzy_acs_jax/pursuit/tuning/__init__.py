"""Controller tuning: gradient (optax) and grid search over the pursuit parameters."""

from .boxes import clip_start, constrain, default_boxes, unconstrain
from .gradient import gradient_check, tune, tuning_horizon
from .grid import grid_for_budget, grid_points, grid_search
from .objectives import evaluate, objective, surrogate
from .per_path import tune_for_path
from .types import DEFAULT_STARTS, LAYOUTS, SCHEDULES, TUNED, GridResult, ObjectiveWeights, Temperatures, TuneResult

__all__ = [
    "DEFAULT_STARTS", "GridResult", "LAYOUTS", "ObjectiveWeights", "SCHEDULES", "TUNED", "Temperatures",
    "TuneResult", "clip_start", "constrain", "default_boxes", "evaluate", "gradient_check", "grid_for_budget",
    "grid_points", "grid_search", "objective", "surrogate", "tune", "tune_for_path", "tuning_horizon",
    "unconstrain"
]
