"""Scenes (issue 21 item 1): the TOML keys and their checks, disc trajectories (host == JAX), the
padded arrays, the generator's crossings."""
import math
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.dynamic import (
    MovingDisc,
    Scene,
    SceneError,
    block_clearance_m,
    disc_positions,
    load_scene,
    moving_separation_m,
    random_scene,
    scene_from_dict,
)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RES = 0.05


@pytest.fixture(scope="module")
def room():
    occ = np.zeros((40, 60), bool)
    occ[10:30, 28:32] = True
    return maps.from_array(occ, resolution_m=RES, source="room")


def test_the_example_scene_loads_on_the_builtin_map():
    m = maps.builtin_map()
    s = load_scene(os.path.join(REPO, "examples", "scenes", "crossing.toml"), m)
    assert len(s.obstacles) == 2 and len(s.blocked) == 1 and s.known_map and s.perception.range_m == 4.0
    a = s.obstacles[0]
    assert a.duration_s == pytest.approx(32 * 0.02 / 0.25)
    s.check_start(maps.THESIS_START, 0.2)
    assert not s.blocked[0].active(19.9) and s.blocked[0].active(20.0)


def test_host_and_jax_trajectories_agree_and_loop_or_stop(room):
    """Back and forth with loop, stopped at the end without; an offset shifts time; padding (more
    waypoints, more discs) changes nothing."""
    scene = scene_from_dict({"obstacle": [
        {"radius_m": 0.2, "speed_mps": 0.5, "waypoints": [[5, 5], [45, 5], [45, 35]], "loop": True},
        {"radius_m": 0.1, "times_s": [2.0], "waypoints": [[50, 30], [50, 10]], "loop": False, "offset_s": 1.0},
        {"radius_m": 0.3, "waypoints": [[8, 35]]},  # one waypoint: a standing disc
    ]}, room)
    a, b, c = scene.obstacles
    assert a.duration_s == pytest.approx((40 + 30) * RES / 0.5)
    np.testing.assert_allclose(a.position(0.0), [5, 5])
    np.testing.assert_allclose(a.position(a.duration_s), [45, 35], atol=1e-9)
    np.testing.assert_allclose(a.position(2 * a.duration_s), [5, 5], atol=1e-9)  # and back
    np.testing.assert_allclose(b.position(0.0), [50, 20])  # 1 s of 2 along 20 px: halfway
    np.testing.assert_allclose(b.position(10.0), [50, 10])  # stopped at the end
    np.testing.assert_allclose(c.position(7.0), [8, 35])
    ts = np.linspace(-3.0, 25.0, 113)
    for arr in (scene.arrays(), scene.arrays(max_obstacles=5, max_waypoints=6)):
        got = np.asarray(jax.vmap(lambda t, a=arr: disc_positions(a, t))(jnp.asarray(ts, jnp.float32)))
        want = np.array([[o.position(t) for o in scene.obstacles] for t in ts])
        np.testing.assert_allclose(got[:, :3], want, atol=2e-3)
        assert np.all(np.asarray(arr.disc_r_px)[3:] == 0)  # padding never hits


def test_separation_and_block_clearance(room):
    scene = scene_from_dict({"obstacle": [{"radius_m": 0.2, "waypoints": [[20, 20]]}],
                             "blocked": [{"rect": [40, 10, 44, 20], "from_s": 5.0, "to_s": 8.0},
                                         {"disc": [10, 30], "radius_px": 2}]}, room)
    arr = scene.arrays()
    sep = float(moving_separation_m(arr, 0.0, jnp.array([30.0, 20.0]), 0.2, RES))
    assert sep == pytest.approx(10 * RES - 0.2 - 0.2, abs=1e-6)
    p = jnp.array([36.0, 15.0])  # 4 px left of the rectangle's pixel squares (x0 - 1/2 = 39.5): 3.5 px
    assert float(block_clearance_m(arr, 4.9, p, 0.1, RES)) == pytest.approx((np.hypot(26, 15) - 2.5) * RES - 0.1,
                                                                             abs=1e-5)  # only the disc block
    assert float(block_clearance_m(arr, 6.0, p, 0.1, RES)) == pytest.approx(3.5 * RES - 0.1, abs=1e-6)
    assert float(block_clearance_m(arr, 8.0, p, 0.1, RES)) > 0.5  # gone again at to_s


@pytest.mark.parametrize("data, message", [
    ({"obstacle": [{"radius_m": 0.2, "speed_mps": 0.3, "waypoints": [[5, 5], [70, 5]]}]},
     r"obstacle\[0\].waypoints\[1\]: \[70, 5\] is off the 60 x 40 px map"),
    ({"obstacle": [{"radius_m": 0.2, "speed_mps": -1, "waypoints": [[5, 5], [9, 5]]}]},
     r"obstacle\[0\].speed_mps: must be > 0, got -1"),
    ({"obstacle": [{"radius_m": 0, "speed_mps": 1, "waypoints": [[5, 5], [9, 5]]}]},
     r"obstacle\[0\].radius_m: must be > 0, got 0"),
    ({"obstacle": [{"radius_m": 0.1, "waypoints": [[5, 5], [9, 5]]}]}, "needs speed_mps"),
    ({"obstacle": [{"radius_m": 0.1, "speed_mps": 1, "times_s": [1], "waypoints": [[5, 5], [9, 5]]}]},
     "not both"),
    ({"obstacle": [{"radius_m": 0.1, "speed_m": 1, "waypoints": [[5, 5]]}]}, r"obstacle\[0\].speed_m: unknown key"),
    ({"sensor": {"kind": "lidar", "range_m": 0}}, r"sensor.range_m: must be > 0, got 0"),
    ({"sensor": {"kind": "sonar"}}, "sensor.kind: must be one of lidar, ir5"),
    ({"sensor": {"kind": "ir5", "beams": 9}}, "ir5 has its five fixed beams"),
    ({"blocked": [{"rect": [10, 10, 5, 20]}]}, r"blocked\[0\].rect: \[10, 10, 5, 20\] must satisfy"),
    ({"blocked": [{"rect": [1, 1, 2, 2], "from_s": 3, "to_s": 1}]}, r"blocked\[0\].to_s: must be after from_s"),
    ({"wall": []}, "wall: unknown key"),
])
def test_bad_scenes_name_the_key_and_the_value(room, data, message):
    with pytest.raises(SceneError, match=message):
        scene_from_dict(data, room, source="s.toml")


def test_an_obstacle_on_the_start_at_t0_is_refused(room, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[[obstacle]]\nradius_m = 0.2\nspeed_mps = 0.3\nwaypoints = [[8, 8], [20, 8]]\n"
                    "[[blocked]]\nrect = [0, 30, 5, 39]\n")
    scene = load_scene(str(path), room)
    with pytest.raises(SceneError, match=r"s.toml: obstacle\[0\] at t = 0 s overlaps the robot at the start"):
        scene.check_start((10, 8), 0.2)
    with pytest.raises(SceneError, match=r"blocked\[0\] is active at t = 0 s within the robot radius"):
        scene.check_start((8, 33), 0.2)
    scene.check_start((20, 30), 0.2)
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(str(tmp_path / "none.toml"), room)
    (tmp_path / "bad.toml").write_text("[[obstacle]\n")
    with pytest.raises(SceneError, match="bad.toml: not valid TOML"):
        load_scene(str(tmp_path / "bad.toml"), room)


def test_random_scenes_cross_the_path_when_the_robot_gets_there(room):
    """Each disc passes its crossing point when a robot at robot_speed_mps along the path does;
    the same seed gives the same scene, another seed another."""
    path = np.array([[5.0, 35.0], [20.0, 5.0], [55.0, 5.0]])
    s = random_scene(room, path[0], path[-1], path=path, n_obstacles=4, speed_mps=0.4, radius_m=0.15,
                     robot_speed_mps=0.5, seed=3)
    assert len(s.obstacles) == 4 and s.known_map
    seg = np.diff(path, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*seg.T))])
    for ob in s.obstacles:
        a, b = ob.waypoints
        # the crossing point: where its segment meets the path; the robot reaches it at arc length / speed
        best = None
        for k in range(len(seg)):
            m = np.column_stack([b - a, -seg[k]])
            if abs(np.linalg.det(m)) < 1e-9:
                continue
            u, v = np.linalg.solve(m, path[k] - a)
            if -1e-9 <= u <= 1 + 1e-9 and -1e-9 <= v <= 1 + 1e-9:
                best = (path[k] + v * seg[k], cum[k] + v * np.hypot(*seg[k]))
        assert best is not None
        point, s_px = best
        t_robot = s_px * RES / 0.5
        assert np.hypot(*(ob.position(t_robot) - point)) < 0.5  # the disc is there then (px)
        assert ob.radius_m == 0.15 and ob.loop
    again = random_scene(room, path[0], path[-1], path=path, n_obstacles=4, speed_mps=0.4, radius_m=0.15,
                         robot_speed_mps=0.5, seed=3)
    assert all(np.array_equal(x.waypoints, y.waypoints) and x.offset_s == y.offset_s
               for x, y in zip(s.obstacles, again.obstacles))
    other = random_scene(room, path[0], path[-1], path=path, n_obstacles=4, seed=4)
    assert not np.array_equal(other.obstacles[0].waypoints, s.obstacles[0].waypoints)
    for t in (0.0,):  # none on the robot at the start
        assert all(np.hypot(*(o.position(t) - path[0])) * RES > 0.15 + 0.2 for o in s.obstacles)
    assert math.isfinite(s.obstacles[0].duration_s)


def test_a_scene_is_a_dataclass_of_plain_parts():
    s = Scene(obstacles=(MovingDisc(0.1, np.array([[1.0, 1.0], [2.0, 1.0]]), np.array([1.0])),), map_shape=(5, 5))
    assert s.arrays().disc_wp.shape == (1, 2, 2) and s.perception.kind == "lidar"
