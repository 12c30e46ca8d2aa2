"""The closed-loop colony (issue 9 item 3): the robot's drive inside the colony.

Properties: the metrics-only drive loop equals the scan rollout up to each robot's stop; the
colony's best path is one the robot drives cleanly, and following it afterwards with the same
controller reproduces the time and clearance the colony saw; a batch's seed k is the single run
with seed k; new controller numbers do not recompile; nothing drivable is a result, never NaN.
"""
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax import DiffDrive, build_problem, maps, navigate, plan
from fuzzy_acs_jax.colony import get_preset
from fuzzy_acs_jax.pipeline import closed_loop, planning
from fuzzy_acs_jax.pursuit import PursuitConfig, PursuitParams, drive, pad_path, rollout_batch

RES = 0.05


def _room():
    """A 40 x 40 px room at 5 cm/px with a wall and a gap: 2 m x 2 m."""
    occ = np.zeros((40, 40), bool)
    occ[:, 18:22] = True
    occ[8:16, 18:22] = False
    return maps.from_array(occ, resolution_m=RES, source="room")


@pytest.fixture(scope="module")
def room_problem():
    return build_problem(_room(), (4, 34), (35, 34), spacing=3, radius=12, robot_radius=0.15 / RES)


def test_drive_equals_the_scan_rollout_until_each_robot_stops():
    m = _room()
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    paths = [np.array([[4, 34], [8, 12], [32, 12], [35, 34]]), np.array([[4, 34], [35, 34]]),  # the 2nd crosses the wall
             np.array([[4, 30], [6, 12], [34, 12], [35, 30]])]
    wp, n = zip(*(pad_path(np.asarray(p, float) * RES, 6) for p in paths))
    wp, n = np.stack(wp), np.stack(n)
    theta = np.arctan2(wp[:, 1, 1] - wp[:, 0, 1], wp[:, 1, 0] - wp[:, 0, 0])
    start = np.column_stack([wp[:, 0], theta]).astype(np.float32)
    params, robot = PursuitParams(lookahead_m=0.3, v_m_s=0.3), DiffDrive(footprint_radius_m=0.1)
    cfg = PursuitConfig(horizon=400, max_waypoints=6)
    _, met = rollout_batch(wp, n, start, params, robot, cfg, dist, jnp.float32(RES))
    d = jax.jit(lambda *a: drive(*a, params, robot, cfg, dist, jnp.float32(RES)))(
        jnp.asarray(wp[:, :, 0].T), jnp.asarray(wp[:, :, 1].T), jnp.asarray(n), jnp.asarray(start.T))
    np.testing.assert_array_equal(np.asarray(d.collided), np.asarray(met.collided))
    assert list(np.asarray(d.collided)) == [False, True, False]
    clean = ~np.asarray(met.collided)
    np.testing.assert_array_equal(np.asarray(d.reached)[clean], np.asarray(met.reached)[clean])
    np.testing.assert_array_equal(np.asarray(d.steps)[clean], np.asarray(met.steps)[clean])
    np.testing.assert_allclose(np.asarray(d.min_clearance_m)[clean], np.asarray(met.min_clearance_m)[clean], atol=1e-6)
    assert int(d.loop_steps) == int(np.max(np.asarray(d.steps)))  # the loop ends with its slowest robot
    assert np.asarray(d.steps)[1] < np.asarray(met.steps)[1]       # the collided robot stopped early


def _config(problem):
    pre = get_preset("safe", problem)
    return pre.params, pre.config.replace(n_ants=6, n_iters=8)


def test_best_path_is_driven_cleanly_and_follow_reproduces_it(room_problem):
    params, config = _config(room_problem)
    loop = closed_loop.LoopParams(pursuit=PursuitParams(lookahead_m=0.3), robot=DiffDrive(footprint_radius_m=0.15))
    res = planning.plan_closed_loop(room_problem, params, config, loop=loop, seed=3)
    assert res.success, res.reason
    cl = res.closed_loop
    hist = np.asarray(res.colony.best_history)
    assert np.all(np.diff(hist[np.isfinite(hist)]) <= 0)          # the best robot cost never gets worse
    assert math.isclose(float(hist[-1]), cl["robot_cost"], rel_tol=1e-6)
    # planned and followed by the same robot through navigate(): the same program (cached), the same
    # path, and the drive afterwards reproduces the one inside the colony
    nav = navigate(room_problem.map, room_problem.start_xy, room_problem.goal_xy, spacing=3, radius=12,
                   nodes=room_problem.nodes, robot_radius=room_problem.robot_radius,
                   robot=loop.robot, pursuit=loop.pursuit, preset="safe", seed=3, n_ants=6, n_iters=8,
                   closed_loop=True)
    np.testing.assert_array_equal(nav.plan.waypoints, res.waypoints)
    assert nav.reached and not nav.collided and nav.plan.closed_loop["controller"] == closed_loop.ClosedLoop(loop).describe()
    assert math.isclose(nav.time_to_goal_s, cl["time_to_goal_s"], rel_tol=1e-6)
    assert math.isclose(nav.min_clearance_m, cl["min_clearance_m"], abs_tol=1e-5)
    short = max(0.0, float(loop.margin_m) - cl["min_clearance_m"])
    expect = (cl["time_to_goal_s"] * float(loop.pursuit.v_m_s) + float(loop.w_margin) * short) / RES
    assert math.isclose(cl["robot_cost"], expect, rel_tol=1e-5)
    assert cl["robot_steps"] > 0 and cl["robot_steps_per_s"] > 0
    assert res.cost >= res.length - 1e-3  # the path's own (clearance) cost, never below its length
    # the same run through plan(): the same program, the same path
    again = plan(room_problem.map, room_problem.start_xy, room_problem.goal_xy, spacing=3, radius=12,
                 nodes=room_problem.nodes, robot_radius=room_problem.robot_radius, preset="safe", seed=3, n_ants=6, n_iters=8,
                 closed_loop=closed_loop.ClosedLoop(loop))
    np.testing.assert_array_equal(again.waypoints, res.waypoints)
    assert again.timing["compile_s"] < 1.0 and again.closed_loop["robot_cost"] == cl["robot_cost"]


def test_batched_seed_k_equals_single_and_no_recompile_across_controllers(room_problem):
    params, config = _config(room_problem)  # the same settings as the test above: its program is reused
    horizon = closed_loop.default_horizon(room_problem, closed_loop.MATLAB_PURSUIT, 0.1)
    pconfig = closed_loop.loop_config(config.max_steps, horizon)
    dist = jnp.asarray(maps.distance_field_px(room_problem.map.occupied), jnp.float32)
    res = jnp.float32(RES)
    g = room_problem.graph
    many = closed_loop.make_closed_loop_solver(config, pconfig, batched=True)
    las = jnp.array([0.3, 0.5, 0.3], jnp.float32)
    loops = closed_loop.LoopParams(pursuit=PursuitParams(lookahead_m=las, v_m_s=0.3),
                          robot=DiffDrive(footprint_radius_m=0.15))
    keys = jax.vmap(jax.random.key)(jnp.arange(3))
    out, stats, base = jax.device_get(many(g, params, keys, loops, dist, res))
    n_programs = len(closed_loop._COMPILED)
    for k in (0, 2):
        lp = closed_loop.LoopParams(pursuit=PursuitParams(lookahead_m=float(las[k]), v_m_s=0.3),
                           robot=DiffDrive(footprint_radius_m=0.15))
        one = planning.plan_closed_loop(room_problem, params, config, loop=lp, seed=k)
        np.testing.assert_array_equal(one.colony.best_nodes, out.best_nodes[k])
        np.testing.assert_allclose(one.colony.best_history, out.best_history[k], rtol=1e-6)
        assert one.closed_loop["robot_steps"] == int(np.sum(stats.robot_steps[k]))
    assert len(closed_loop._COMPILED) <= n_programs + 1  # two controllers, one single-colony program


def test_nothing_drivable_is_a_result_not_nan(room_problem):
    # planned for a 15 cm robot; driven with a 60 cm wide one, which the 40 cm gap cannot pass
    params, config = _config(room_problem)
    first = closed_loop.LoopParams(pursuit=PursuitParams(lookahead_m=0.3), robot=DiffDrive(footprint_radius_m=0.15))
    planning.plan_closed_loop(room_problem, params, config, loop=first, seed=3)  # the first test's (cached there)
    loop = closed_loop.LoopParams(pursuit=PursuitParams(lookahead_m=0.3), robot=DiffDrive(footprint_radius_m=0.3))
    res = planning.plan_closed_loop(room_problem, params, config, loop=loop, seed=3)
    assert res.timing["compile_s"] < 1.0  # the same program: only the numbers changed
    assert not res.success and "without a collision" in res.reason
    cl = res.closed_loop
    assert cl["robot_cost"] == math.inf and cl["time_to_goal_s"] is None and res.waypoints.shape == (0, 2)
    assert np.all(np.isfinite(cl["drivable"])) and np.all(np.asarray(cl["drivable"]) == 0)
    json.dumps(res.to_json(), allow_nan=False)  # complete, and no NaN


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="margin_m"):
        closed_loop.LoopParams(margin_m=-1.0)
    with pytest.raises(ValueError, match="turn"):
        plan(cost="turn", closed_loop=closed_loop.ClosedLoop())
    with pytest.raises(ValueError, match="ClosedLoop"):
        plan(closed_loop=True)
    with pytest.raises(ValueError, match="max_waypoints"):
        closed_loop.make_closed_loop_solver(get_preset("thesis").config, PursuitConfig(max_waypoints=4))
