import jax
import numpy as np
import pytest

from fuzzy_acs_jax import colony, maps
from fuzzy_acs_jax.colony import ColonyConfig, Params
from fuzzy_acs_jax.graph import buckets, build

CFG = ColonyConfig(n_ants=5, n_iters=10, max_steps=14, local_search="drop_move", goal_metric="wavefront")
FIELDS = ("best_nodes", "best_xy", "best_length", "success", "n_moves", "best_history", "iter_best_history",
          "n_paths", "arrived", "moves")


def second_problem():
    occ = np.zeros((30, 44), bool)
    occ[5:25, 20:23] = True
    return build.build_problem(maps.from_array(occ, source="second"), (2, 27), (41, 3), spacing=2, radius=7,
                                 robot_radius=1)


def test_padding_is_inert(small_problem):
    g = small_problem.graph
    n, k, n_off, half = buckets.graph_shape(g)
    padded = buckets.pad_graph(g, (n + 37, k + 9, n_off + 5, half + 2))
    p = Params(beta3=2.0, q0=0.5)
    cfg = CFG.replace(variant="mmas")  # MMAS's trail limits and the local search both read the padding
    a = jax.device_get(colony.solve(g, p, jax.random.key(3), cfg))
    b = jax.device_get(colony.solve(padded, p, jax.random.key(3), cfg))
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    np.testing.assert_array_equal(b.tau[:n, :k], a.tau)
    with pytest.raises(ValueError, match="does not fit the bucket"):
        buckets.pad_graph(g, (n - 1, k, n_off, half))


def test_stacked_shapes_and_roundings(small_problem):
    """Shapes only: that a stacked bucket runs as the single problems do is test_study's
    test_rows_are_single_runs_and_valid (study rows == single runs, bit for bit)."""
    probs = [small_problem, second_problem()]
    shapes = [buckets.graph_shape(q.graph) for q in probs]
    for rounding in buckets.ROUNDINGS:
        shape = buckets.bucket_shape(shapes, rounding)
        stacked = buckets.stack_graphs([q.graph for q in probs], shape)
        assert stacked.nbr.shape == (2, shape[0], shape[1]) and stacked.start.shape == (2,)
        assert shape[0] >= max(s[0] for s in shapes) and shape[1] >= max(s[1] for s in shapes)
        assert shape[2:] == (max(s[2] for s in shapes), max(s[3] for s in shapes))
    assert [buckets.round_shape(n, 9, "pow2") for n in (1, 5, 8, 9)] == [(1, 16), (8, 16), (8, 16), (16, 16)]
    # quarter octaves: at most 25 % padding in nodes, slots to a multiple of 8
    for n in range(1, 5000):
        r, k = buckets.round_shape(n, n, "quarter")
        assert n <= r <= max(n * 1.25, 8) and k % 8 == 0 and n <= k < n + 8
    with pytest.raises(ValueError, match="rounding"):
        buckets.round_shape(3, 3, "pow3")
