import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax import buckets, colony, maps, problem
from fuzzy_acs_jax.params import ColonyConfig, Params

CFG = ColonyConfig(n_ants=5, n_iters=10, max_steps=14, local_search="drop_move", goal_metric="wavefront")
FIELDS = ("best_nodes", "best_xy", "best_length", "success", "n_moves", "best_history", "iter_best_history",
          "n_paths", "arrived", "moves")


def second_problem():
    occ = np.zeros((30, 44), bool)
    occ[5:25, 20:23] = True
    return problem.build_problem(maps.from_array(occ, source="second"), (2, 27), (41, 3), spacing=2, radius=7,
                                 robot_radius=1)


def test_padding_is_inert(small_problem):
    g = small_problem.graph
    n, k, n_off, half = buckets.graph_shape(g)
    padded = buckets.pad_graph(g, (n + 37, k + 9, n_off + 5, half + 2))
    p = Params(beta3=2.0, q0=0.5)
    for cfg in (CFG, CFG.replace(variant="mmas", local_search="none")):
        a = jax.device_get(colony.solve(g, p, jax.random.key(3), cfg))
        b = jax.device_get(colony.solve(padded, p, jax.random.key(3), cfg))
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
        np.testing.assert_array_equal(b.tau[:n, :k], a.tau)
    with pytest.raises(ValueError, match="does not fit the bucket"):
        buckets.pad_graph(g, (n - 1, k, n_off, half))


def test_stacked_problems_in_one_program_equal_single_runs(small_problem):
    probs = [small_problem, second_problem()]
    stacked = buckets.stack_graphs([q.graph for q in probs])
    shape = buckets.bucket_shape([buckets.graph_shape(q.graph) for q in probs])
    assert stacked.nbr.shape == (2, shape[0], shape[1]) and shape[0] & (shape[0] - 1) == 0
    p = Params(beta3=2.0, q0=0.5)
    keys = jax.vmap(jax.random.key)(jnp.arange(2))
    out = jax.device_get(jax.jit(jax.vmap(lambda g, k: colony._solve(g, p, k, CFG.replace(early_exit=False))))(
        stacked, keys))
    for i, q in enumerate(probs):
        one = jax.device_get(colony.solve(q.graph, p, jax.random.key(i), CFG))
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(out, name)[i], getattr(one, name), err_msg=f"{i} {name}")
