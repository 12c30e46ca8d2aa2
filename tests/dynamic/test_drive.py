"""The no-replanning drive through a scene (issue 21 item 3): with nothing moving it is the
rollout; a disc or a block on the way is a collision with it; a disc that crosses too late is not."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.dynamic import COLLIDED_WITH, drive_scene, scene_from_dict
from fuzzy_acs_jax.pursuit import DiffDrive, PursuitConfig, PursuitParams, pad_path, rollout

RES = 0.05
PATH = np.array([[5.0, 20.0], [30.0, 20.0], [55.0, 32.0]])


@pytest.fixture(scope="module")
def setup():
    occ = np.zeros((40, 60), bool)
    occ[0:10, 20:40] = True
    m = maps.from_array(occ, resolution_m=RES, source="room")
    wp, n = pad_path(PATH * RES, 8)
    start = np.array([PATH[0, 0] * RES, PATH[0, 1] * RES, 0.0], np.float32)
    cfg = PursuitConfig(horizon=600, dt=0.1, max_waypoints=8)
    params = PursuitParams(lookahead_m=0.2, v_m_s=0.4)
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    run = jax.jit(lambda arr: drive_scene(wp, n, start, params, DiffDrive(), cfg, dist, jnp.float32(RES), arr))
    return m, wp, n, start, cfg, params, dist, run


def test_an_empty_scene_is_the_rollout(setup):
    m, wp, n, start, cfg, params, dist, run = setup
    d = jax.device_get(run(scene_from_dict({}, m).arrays()))
    _, met = jax.device_get(rollout(wp, n, start, params, DiffDrive(), cfg, dist, np.float32(RES)))
    assert bool(d.reached) and bool(met.reached) and not bool(d.collided) and COLLIDED_WITH[int(d.collided_with)] == "none"
    assert int(d.steps) == int(met.steps) and float(d.time_to_goal_s) == pytest.approx(float(met.time_to_goal_s))
    assert float(d.min_clearance_m) == pytest.approx(float(met.min_clearance_m), abs=1e-6)
    assert float(d.distance_m) == pytest.approx(float(met.executed_length_m), rel=1e-4)
    assert float(d.min_separation_m) == np.inf


def test_a_disc_in_the_way_or_a_block_that_appears_is_a_collision_with_it(setup):
    m, *_, run = setup
    standing = scene_from_dict({"obstacle": [{"radius_m": 0.2, "waypoints": [[30, 20]]}]}, m).arrays()
    d = jax.device_get(run(standing))
    assert bool(d.collided) and COLLIDED_WITH[int(d.collided_with)] == "moving" and not bool(d.reached)
    assert float(d.min_separation_m) < 0 and np.isnan(float(d.time_to_goal_s))
    door = scene_from_dict({"blocked": [{"rect": [40, 20, 42, 39], "from_s": 1.0}]}, m).arrays()
    d = jax.device_get(run(door))
    assert bool(d.collided) and COLLIDED_WITH[int(d.collided_with)] == "static" and float(d.min_clearance_m) < 0
    late = scene_from_dict({"blocked": [{"rect": [40, 20, 42, 39], "from_s": 60.0}]}, m).arrays()
    assert bool(jax.device_get(run(late)).reached)


def test_a_crossing_disc_meets_the_robot_only_when_timed_to(setup):
    """The disc crosses the first segment at x = 30 - 2; timed to be there when the robot is (it
    drives 0.4 m/s from x = 5), it hits; at the far end of its track then (y = 36), it does not.
    vmap over scenes == each."""
    m, *_, run = setup
    t_robot = (28 - 5) * RES / 0.4
    cross = {"radius_m": 0.2, "speed_mps": 0.3, "waypoints": [[28, 36], [28, 12]], "loop": True}
    to_p = (36 - 20) * RES / 0.3
    hit = scene_from_dict({"obstacle": [{**cross, "offset_s": to_p - t_robot}]}, m).arrays()
    miss = scene_from_dict({"obstacle": [{**cross, "offset_s": -t_robot}]}, m).arrays()
    a, b = jax.device_get(run(hit)), jax.device_get(run(miss))
    assert COLLIDED_WITH[int(a.collided_with)] == "moving" and bool(b.reached) and float(b.min_separation_m) > 0
    both = jax.tree.map(lambda x, y: jnp.stack([x, y]), hit, miss)
    batch = jax.device_get(jax.jit(jax.vmap(run))(both))
    assert [bool(v) for v in batch.collided] == [True, False] and int(batch.steps[1]) == int(b.steps)
