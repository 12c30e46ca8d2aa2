"""The lattice move graph (the planning problem): built on the host, read by the device."""

from .bridges import free_components
from .buckets import ROUNDINGS, bucket_shape, graph_shape, pad_graph, round_shape, stack_graphs
from .build import build_problem
from .checks import check_nodes
from .corners import convex_corners
from .defaults import NODE_CHOICES, check_memory, default_memory_gb, derived_settings, estimate
from .distances import fewest_moves, hops_from, wavefront
from .geometry import (
    CONTACTS,
    EXACT_SCALE,
    check_contact,
    segment_cells,
    segment_contacts,
    segment_corners,
    segment_feasible,
    segments_feasible,
    stencil_offsets,
)
from .paths import PathCost, abs_turn, check_weights, move_theta, path_cost, path_cost_jnp, path_length, slots_of
from .types import NODE_SETS, MoveGraph, Problem, ProblemError

__all__ = [
    "convex_corners",
    "CONTACTS", "EXACT_SCALE", "MoveGraph", "NODE_CHOICES", "NODE_SETS", "PathCost", "Problem", "ProblemError", "ROUNDINGS",
    "abs_turn", "bucket_shape", "build_problem", "check_contact", "check_memory", "check_nodes", "check_weights",
    "default_memory_gb", "derived_settings", "estimate", "fewest_moves",
    "free_components", "graph_shape", "hops_from", "move_theta", "pad_graph", "path_cost", "path_cost_jnp",
    "path_length", "round_shape", "segment_cells", "segment_contacts", "segment_corners", "segment_feasible",
    "segments_feasible", "slots_of", "stack_graphs", "stencil_offsets", "wavefront"
]
