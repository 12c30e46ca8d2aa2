"""Controller tuning (issue 9 item 4): gradients, never-worse, batch independence, grid, surrogate.

Kept small (3 short paths on a 2 m x 3 m map, 130 steps, 6 Adam steps, 2 runs per path) and in
float64, so that three compiled programs serve every test: the tuning scan, ``evaluate`` and the
grid search (about 10 s on 2 cores, mostly the tuning scan's compile).
"""
import dataclasses
import math

import jax
import numpy as np
import pytest

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.pursuit import DiffDrive, PursuitConfig, PursuitParams, pad_path
from fuzzy_acs_jax.pursuit import tuning as CT
from fuzzy_acs_jax.pursuit.tuning import boxes

RES = 0.05
M = 4
CFG = PursuitConfig(horizon=130, regulated=True, max_waypoints=M)
ROBOT = DiffDrive()
INIT = PursuitParams(lookahead_m=0.5, v_m_s=0.3)
STEPS = 6
LR = 0.15
EXTRA = ({"v_m_s": 0.6, "curvature_slowdown_radius_m": 0.5},)  # a second Adam run per path


def _map():
    occ = np.zeros((40, 60), bool)  # 2 m x 3 m
    occ[14:28, 26:34] = True  # a block in the middle
    return maps.from_array(occ, resolution_m=RES, source="tuning-test")


PATHS = [
    np.array([[0.4, 0.4], [2.6, 0.4], [2.6, 1.6]]),  # an L around the block
    np.array([[0.4, 1.6], [0.9, 1.6], [0.9, 0.35], [2.2, 0.35]]),  # two corners, down and under the block
    np.array([[0.35, 1.0], [0.9, 1.0], [1.2, 1.75], [2.6, 1.75]]),  # up over the block's corner, along the top
]


def _batch(paths):
    wp, nv, st = [], [], []
    for p in paths:
        a, k = pad_path(p, M)
        wp.append(a)
        nv.append(k)
        st.append([p[0, 0], p[0, 1], math.atan2(p[1, 1] - p[0, 1], p[1, 0] - p[0, 0])])
    return np.asarray(wp, np.float64), np.asarray(nv, np.int32), np.asarray(st, np.float64)


@pytest.fixture(scope="module")
def problem():
    m = _map()
    return _batch(PATHS), maps.distance_field_px(m.occupied).astype(np.float64)


@pytest.fixture(scope="module")
def tuned(problem):
    (wp, nv, st), dist = problem
    with jax.enable_x64(True):
        batch = jax.device_get(CT.tune(wp, nv, st, dist, RES, ROBOT, CFG, INIT, steps=STEPS, learning_rate=LR,
                                       extra_starts=EXTRA))
        alone = [jax.device_get(CT.tune(wp[[i] * 3], nv[[i] * 3], st[[i] * 3], dist, RES, ROBOT, CFG, INIT,
                                        steps=STEPS, learning_rate=LR, extra_starts=EXTRA))
                 for i in (0, 2)]
    return batch, alone


def test_tuning_never_worse_and_its_numbers_agree(problem, tuned):
    (wp, nv, st), dist = problem
    res, _ = tuned
    assert np.all(res.objective <= res.init_objective)
    assert np.any(res.objective < res.init_objective - 0.1)  # it does improve somewhere
    assert np.all(res.objective <= np.min(res.objective_history, axis=0))
    assert res.history.shape == (STEPS, len(PATHS)) and np.all(np.isfinite(res.history))
    assert set(res.start_index.tolist()) <= {0, 1}
    lo, hi = boxes._check_boxes(None, ROBOT)
    for k, name in enumerate(CT.TUNED):  # every returned value lies in its box
        x = np.asarray(getattr(res.params, name))
        assert x.shape == (len(PATHS),) and np.all((x >= lo[k]) & (x <= hi[k]))
    with jax.enable_x64(True):  # the reported objective is the true objective of the returned params
        _, true, met = jax.device_get(CT.evaluate(res.params, wp, nv, st, dist, RES, ROBOT, CFG))
        _, true0, _ = jax.device_get(CT.evaluate(INIT, wp, nv, st, dist, RES, ROBOT, CFG))
    np.testing.assert_allclose(true, res.objective, rtol=1e-9)
    np.testing.assert_allclose(true0, res.init_objective, rtol=1e-9)
    np.testing.assert_array_equal(met.steps, res.metrics.steps)


def test_batched_tuning_equals_each_path_alone(tuned):
    """Path i tuned among the others == path i tuned with only copies of itself (same shapes, so
    the same program: any coupling between paths - Adam state, best iterate - would show)."""
    res, alone = tuned
    for i, a in zip((0, 2), alone):
        for name in CT.TUNED:
            np.testing.assert_allclose(np.asarray(getattr(res.params, name))[i], np.asarray(getattr(a.params, name)),
                                       rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(np.broadcast_to(res.history[:, i:i + 1], a.history.shape), a.history, rtol=1e-9)
        np.testing.assert_allclose(a.objective, res.objective[i], rtol=1e-9)
        np.testing.assert_array_equal(a.start_index, res.start_index[i])


def test_gradient_matches_finite_differences_at_the_tuned_point(problem, tuned):
    (wp, nv, st), dist = problem
    res, _ = tuned
    assert np.all(res.best_step >= 0)  # an Adam iterate was kept on every path (its gradient is reported)
    with jax.enable_x64(True):
        chk = CT.gradient_check(res.params, wp, nv, st, dist, RES, ROBOT, CFG, grad=res.gradient, h=1e-6)
    np.testing.assert_allclose(chk["surrogate"], res.surrogate, rtol=1e-9)
    np.testing.assert_allclose(chk["grad"], chk["fd"], rtol=1e-4, atol=1e-6)
    assert np.all(np.abs(chk["grad"][:, :3]).max(axis=0) > 1e-3)  # lookahead, speed, lookahead gain act


def test_grid_search_best_is_the_brute_force_minimum(problem):
    (wp, nv, st), dist = problem
    grid = {"lookahead_m": [0.3, 0.7], "v_m_s": [0.25, 0.5], "lookahead_gain_s": [0.0],
            "curvature_slowdown_radius_m": [0.0, 1.0], "approach_slowdown_dist_m": [0.5]}
    with jax.enable_x64(True):
        g = jax.device_get(CT.grid_search(wp, nv, st, dist, RES, ROBOT, CFG, grid, base=INIT, chunk=3))
        pts = CT.grid_points(grid)
        brute = []
        for row in pts:
            p = dataclasses.replace(INIT, **{n: float(v) for n, v in zip(CT.TUNED, row)})
            brute.append(jax.device_get(CT.evaluate(p, wp, nv, st, dist, RES, ROBOT, CFG))[1])
    brute = np.asarray(brute)  # [G, N]
    assert pts.shape == (8, 5) and g.objectives.shape == (8, 3)
    np.testing.assert_allclose(g.objectives, brute, rtol=1e-9)
    np.testing.assert_allclose(g.objective, brute.min(axis=0), rtol=1e-9)
    np.testing.assert_allclose(brute[g.index, np.arange(3)], brute.min(axis=0), rtol=1e-9)
    for k, name in enumerate(CT.TUNED):
        np.testing.assert_array_equal(np.asarray(getattr(g.params, name)), pts[g.index, k])


def test_surrogate_tends_to_the_true_objective(problem, tuned):
    """|surrogate - objective| shrinks with the temperatures, within the bound of the module
    docstring: tau (w_xte + w_clear + w_collision) log(T + 2) + tau (w_clear + w_collision) log 2
    (soft-max / soft-min over T + 2 entries, the softplus hinges); the goal sigmoid adds nothing
    measurable on a reached path."""
    (wp, nv, st), dist = problem
    res, _ = tuned
    w = CT.ObjectiveWeights()
    ws = w.w_clear_s_per_m + w.w_collision_s_per_m
    gaps, bounds = [], []
    with jax.enable_x64(True):
        for tau in (0.02, 1e-3, 1e-4, 1e-6):
            temps = CT.Temperatures(goal_m=tau, clearance_m=tau, cross_track_m=tau)
            surr, true, met = jax.device_get(CT.evaluate(res.params, wp, nv, st, dist, RES, ROBOT, CFG, w, temps))
            gaps.append(np.abs(surr - true))
            bounds.append(tau * ((w.w_xte_s_per_m + ws) * math.log(CFG.horizon + 2) + ws * math.log(2)))
    assert np.all(met.reached) and not np.any(met.collided)
    gaps = np.asarray(gaps)
    assert np.all(gaps[1:] <= np.asarray(bounds)[1:, None]), gaps
    assert np.all(gaps[-1] < 1e-3), gaps
    assert np.all(np.diff(gaps, axis=0) <= 1e-12), gaps


def test_grid_for_budget_fills_the_budget():
    g = CT.grid_for_budget(10.0, 0.1, robot=ROBOT)  # at most 100 points
    sizes = [len(g[n]) for n in CT.TUNED]
    assert math.prod(sizes) <= 100 and all(math.prod(sizes) * (s + 1) / s > 100 for s in sizes)
    lo, hi = boxes._check_boxes(None, ROBOT)
    assert g["lookahead_m"][0] == lo[0] and g["v_m_s"][-1] == hi[1] == 1.0
    tiny = CT.grid_for_budget(1.0, 0.2, robot=ROBOT)  # 5 points: the last names drop to 1 value
    assert math.prod(len(v) for v in tiny.values()) <= 5 and len(tiny["lookahead_m"]) == 2


def test_bad_inputs_raise_naming_the_value(problem):
    (wp, nv, st), dist = problem
    args = (wp, nv, st, dist, RES, ROBOT, CFG)
    bad = wp.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="paths_m"):
        CT.tune(bad, *args[1:])
    with pytest.raises(ValueError, match="steps"):
        CT.tune(*args, steps=-3)
    with pytest.raises(ValueError, match="learning_rate"):
        CT.tune(*args, learning_rate=0.0)
    with pytest.raises(ValueError, match=r"paths_m must have shape \(N, max_waypoints=4, 2\)"):
        CT.tune(wp[:, :3], *args[1:])
    with pytest.raises(ValueError, match="n_valid"):
        CT.tune(wp, nv[:2], *args[2:])
    with pytest.raises(ValueError, match=r"n_valid\[0\] = 1"):
        CT.tune(wp, np.array([1, 2, 2], np.int32), *args[2:])
    with pytest.raises(ValueError, match="starts"):
        CT.tune(wp, nv, st[:, :2], *args[3:])
    with pytest.raises(ValueError, match="regulated"):
        CT.tune(*args[:6], dataclasses.replace(CFG, regulated=False))
    with pytest.raises(ValueError, match="init.lookahead_m = 3.0"):
        CT.tune(*args, init=PursuitParams(lookahead_m=3.0))
    with pytest.raises(ValueError, match="distance_px"):
        CT.tune(wp, nv, st, None, RES, ROBOT, CFG)
    with pytest.raises(ValueError, match="boxes"):
        CT.tune(*args, boxes={"lookahead_m": (0.1, 1.0)})
    with pytest.raises(ValueError, match="grid"):
        CT.grid_search(*args, {"lookahead_m": [0.5]})
    with pytest.raises(ValueError, match="v_m_s"):
        CT.grid_search(*args, {n: [0.0] if n == "v_m_s" else [0.5] for n in CT.TUNED})
    m = _map()
    with pytest.raises(ValueError, match="waypoints_px"):
        CT.tune_for_path(np.full((3, 2), np.nan), m)
    with pytest.raises(ValueError, match="waypoints_px"):
        CT.tune_for_path(np.zeros((3, 3)), m)
    with pytest.raises(ValueError, match="resolution_m"):
        CT.tune_for_path(PATHS[0] / RES, m, resolution_m=-1.0)
    with pytest.raises(ValueError, match="steps"):
        CT.tune_for_path(PATHS[0] / RES, m, steps=0)
    with pytest.raises(ValueError, match="outside"):
        CT.tune_for_path(PATHS[0] / RES + 100.0, m)
    with pytest.raises(ValueError, match="occupancy_map"):
        CT.tune_for_path(PATHS[0] / RES, np.zeros((40, 60), bool))
