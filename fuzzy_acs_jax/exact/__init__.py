"""Paths not found by the colony: the exact optima on the move graph and the any-angle refinement."""

from .optimum import OptimumResult, optimal_path, shortest_distances
from .refine import (
    METHODS,
    RefineResult,
    check_path,
    convex_corners,
    path_feasible,
    path_length,
    refine_path,
    shortcut,
    smooth,
)
from .turn_aware import DEFAULT_MAX_WORK, TurnOptimumResult, check_size, turn_optimum

__all__ = [
    "DEFAULT_MAX_WORK", "METHODS", "OptimumResult", "RefineResult", "TurnOptimumResult", "check_path",
    "check_size", "convex_corners", "optimal_path", "path_feasible", "path_length", "refine_path", "shortcut",
    "shortest_distances", "smooth", "turn_optimum"
]
