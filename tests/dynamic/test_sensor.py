"""The range sensor (issue 21 item 1) against a brute-force reference, its beam layouts, noise and
batching."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.dynamic import (
    IR5_ANGLES_DEG,
    SensorConfig,
    beam_endpoints,
    disc_positions,
    scene_from_dict,
    scene_sensor,
    sense,
    sensor_config,
)

RES = 0.05


@pytest.fixture(scope="module")
def world():
    occ = np.zeros((40, 60), bool)
    occ[10:30, 28:32] = True
    occ[0:4, 40:60] = True
    m = maps.from_array(occ, resolution_m=RES, source="room")
    scene = scene_from_dict({"obstacle": [{"radius_m": 0.15, "speed_mps": 0.2, "waypoints": [[12, 12], [12, 30]]}],
                             "blocked": [{"rect": [45, 20, 50, 26], "from_s": 2.0},
                                         {"disc": [18, 34], "radius_px": 2, "to_s": 100.0}],
                             "sensor": {"kind": "lidar", "beams": 36, "range_m": 1.5}}, m)
    return m, scene


def _reference(pose, occ, scene, t, angles, range_px, step=0.01):
    """Each beam marched every 0.01 px: the nearest pixel blocked or off the map, inside an active
    block (a rectangle's squares, a disc block's centres within r + 1/2) or a disc: the first hit."""
    h, w = occ.shape
    ss = np.arange(1, int(round(range_px / step)) + 1) * step  # [S]
    out = []
    for a in angles:
        p = pose[None, :2] + ss[:, None] * np.array([math.cos(pose[2] + a), math.sin(pose[2] + a)])
        ix, iy = np.round(p[:, 0]).astype(int), np.round(p[:, 1]).astype(int)
        off = (ix < 0) | (iy < 0) | (ix >= w) | (iy >= h)
        hit = off | occ[np.clip(iy, 0, h - 1), np.clip(ix, 0, w - 1)]
        for b in scene.blocked:
            if b.active(t) and b.rect is not None:
                x0, y0, x1, y1 = b.rect
                hit |= (x0 - 0.5 <= p[:, 0]) & (p[:, 0] <= x1 + 0.5) & (y0 - 0.5 <= p[:, 1]) & (p[:, 1] <= y1 + 0.5)
            elif b.active(t):
                hit |= np.hypot(*(p - b.disc).T) <= b.radius_px + 0.5
        for o in scene.obstacles:
            hit |= np.hypot(*(p - o.position(t)).T) <= o.radius_m / RES
        out.append(ss[np.argmax(hit)] if hit.any() else range_px)
    return np.array(out)


def test_readings_match_a_fine_march(world):
    """The sampler's sample points are a subset of the march's, so it never reads shorter; it reads
    at most one step (0.5 px) longer except where a beam only grazes a square's corner; the discs
    are exact."""
    m, scene = world
    cfg = scene_sensor(scene)
    assert len(cfg.angles) == 36 and cfg.range_px == pytest.approx(30.0)
    arr = scene.arrays()
    rng = np.random.default_rng(0)
    free = np.argwhere(~maps.inflate(m.occupied, 2.0))
    jsense = jax.jit(lambda p, t: sense(p, jnp.asarray(m.occupied), arr, t, cfg))
    n_far = n = 0
    for i in range(12):
        y, x = free[rng.integers(len(free))]
        pose = np.array([x + rng.uniform(-0.4, 0.4), y + rng.uniform(-0.4, 0.4), rng.uniform(-np.pi, np.pi)])
        t = float(rng.uniform(0.0, 6.0))
        got, hit = jax.device_get(jsense(jnp.asarray(pose, jnp.float32), jnp.float32(t)))
        want = _reference(pose, m.occupied, scene, t, cfg.angles, cfg.range_px)
        assert np.all(got >= want - 0.02), (i, got - want)
        far = got > want + cfg.step_px + 0.02
        n_far += int(far.sum())
        n += len(got)
        assert np.array_equal(hit, got < cfg.range_px)
    assert n_far <= 0.03 * n, n_far


def test_a_disc_is_read_exactly_and_blocks_appear_and_go(world):
    m, scene = world
    arr = scene.arrays()
    cfg = SensorConfig(angles=(0.0, math.pi / 2), range_px=30.0)
    occ = jnp.asarray(m.occupied)
    c = np.asarray(disc_positions(arr, 1.0))[0]  # the disc at t = 1 s
    pose = jnp.array([c[0] - 8.0, c[1], 0.0], jnp.float32)
    ranges, _ = sense(pose, occ, arr, 1.0, cfg)
    assert float(ranges[0]) == pytest.approx(8.0 - 0.15 / RES, abs=1e-4)
    east = jnp.array([40.0, 23.0, 0.0], jnp.float32)  # looking at the rectangle block (x0 - 1/2 = 44.5)
    before, _ = sense(east, occ, arr, 1.9, cfg)
    after, _ = sense(east, occ, arr, 2.0, cfg)
    assert float(after[0]) == pytest.approx(4.5, abs=0.5) and float(before[0]) > 10.0
    ends = beam_endpoints(east, after, cfg)
    np.testing.assert_allclose(np.asarray(ends[0]), [40.0 + float(after[0]), 23.0], atol=1e-5)


def test_ir5_and_fov_layouts():
    from fuzzy_acs_jax.dynamic import Sensor

    ir5 = sensor_config(Sensor(kind="ir5", range_m=1.5), 0.05)
    np.testing.assert_allclose(np.degrees(ir5.angles), IR5_ANGLES_DEG)
    assert ir5.range_px == pytest.approx(30.0)
    half = Sensor(beams=5, fov_deg=90.0).angles_rad()
    np.testing.assert_allclose(np.degrees(half), [-45, -22.5, 0, 22.5, 45])
    full = Sensor(beams=4).angles_rad()
    np.testing.assert_allclose(np.degrees(full), [0, 90, 180, 270])
    with pytest.raises(ValueError, match="range_px"):
        SensorConfig(angles=(0.0,), range_px=0.0)


def test_vmapped_over_robots_equals_each_and_noise_is_seeded_and_clipped(world):
    m, scene = world
    arr = scene.arrays()
    occ = jnp.asarray(m.occupied)
    cfg = scene_sensor(scene)
    poses = jnp.array([[5.0, 5.0, 0.3], [20.0, 35.0, -1.0], [50.0, 10.0, 2.0]], jnp.float32)
    one = jax.jit(lambda p: sense(p, occ, arr, 3.0, cfg)[0])
    batch = jax.jit(jax.vmap(one))(poses)
    for i in range(3):
        np.testing.assert_array_equal(np.asarray(batch[i]), np.asarray(one(poses[i])))
    noisy = SensorConfig(angles=cfg.angles, range_px=cfg.range_px, noise_px=2.0)
    with pytest.raises(ValueError, match="needs key="):
        sense(poses[0], occ, arr, 3.0, noisy)
    draw = jax.jit(lambda kk: sense(poses[0], occ, arr, 3.0, noisy, key=kk)[0])
    k = jax.random.key(7)
    a, b, clean = np.asarray(draw(k)), np.asarray(draw(k)), np.asarray(one(poses[0]))
    np.testing.assert_array_equal(a, b)
    assert np.all((a >= 0) & (a <= cfg.range_px)) and not np.array_equal(a, clean)
    draws = np.asarray(jax.jit(jax.vmap(draw))(jax.random.split(k, 400)))
    inner = (clean > 8) & (clean < cfg.range_px - 8)  # away from the clipping
    assert inner.any() and np.all(np.abs(draws.mean(0)[inner] - clean[inner]) < 0.5)
