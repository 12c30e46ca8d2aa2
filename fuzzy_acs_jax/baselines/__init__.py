"""Float64 NumPy and Numba references: oracles for tests, baselines for benchmarks."""

from .numba_colony import check_config, kernels, prepare, solve_numba, solve_numba_batch
from .numpy_colony import eta_numpy, solve_numpy
from .numpy_graph import distance_field_envelope, feasible_pairs_per_move
from .numpy_pursuit import MatlabPurePursuit, closest_point_on_line, simulate_loop, simulate_vectorized, wrap_to_pi

__all__ = [
    "MatlabPurePursuit", "check_config", "closest_point_on_line", "distance_field_envelope",
    "feasible_pairs_per_move", "eta_numpy", "kernels", "prepare",
    "simulate_loop", "simulate_vectorized", "solve_numba", "solve_numba_batch", "solve_numpy", "wrap_to_pi"
]
