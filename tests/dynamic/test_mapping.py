"""The unknown static map (issue 21, ``[sensor]``): what a scan teaches the robot, against the
truth and against ``maps.inflate``; the moves the learnt map blocks against a dense host check;
the loop on an unknown corridor map reaching the goal it could not see."""
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax import maps, navigate
from fuzzy_acs_jax.dynamic import Scene, Sensor, SensorConfig, scene_from_dict
from fuzzy_acs_jax.dynamic import mapping as M

R = 3.5  # the planning radius [px]


def _world(seed=0, shape=(40, 60)):
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < 0.08
    occ[18:23, 28:33] = False  # the robot's spot
    return occ


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_one_scan_learns_only_the_truth(seed):
    occ = _world(seed)
    h, w = occ.shape
    scene = scene_from_dict({}, maps.OccupancyMap(occ, 0.05))
    cfg = SensorConfig(angles=tuple(np.linspace(0, 2 * np.pi, 90, endpoint=False)), range_px=25.0)
    band = maps.inflate(np.zeros_like(occ), R)
    pose = jnp.asarray([30.2, 20.4, 0.3], jnp.float32)
    b = jax.jit(lambda p: M.update_map(M.empty_belief(band), p, jnp.asarray(occ), scene.arrays(), 0.0, cfg,
                                       M.disc_offsets(R)))(pose)
    learnt, infl, seen = (np.asarray(x) for x in b)
    assert learnt.any() and not (learnt & ~occ).any()  # every return is a truly blocked pixel
    assert not (seen & occ & ~learnt).any()  # what a beam passed through was free
    # the stamps are maps.inflate's disc, and the edge band is kept
    assert (infl >= band).all()
    assert np.array_equal(infl & ~band, maps.inflate(learnt, R) & ~band)
    # nothing wraps round: the first and last rows and columns hold only what is within range
    ys, xs = np.nonzero(seen)
    assert np.hypot(xs - 30.2, ys - 20.4).max() <= 25.0 + 1.0
    assert seen.mean() > 0.05 and seen.mean() < 1.0


def test_learnt_walls_block_the_moves_a_dense_check_blocks():
    rng = np.random.default_rng(3)
    h, w = 30, 40
    grid = np.zeros((h, w), bool)
    grid[rng.integers(0, h, 12), rng.integers(0, w, 12)] = True
    infl = maps.inflate(grid, R) & ~maps.inflate(np.zeros_like(grid), R)
    xy = rng.uniform(2, [w - 3, h - 3], size=(25, 2)).astype(np.float32)
    nbr = rng.integers(-1, 25, size=(25, 6)).astype(np.int32)
    graph = types.SimpleNamespace(xy=jnp.asarray(xy), nbr=jnp.asarray(nbr))  # the two fields it reads
    n = 64
    got = np.asarray(M.grid_blocked_moves(graph, jnp.asarray(infl), n))
    ts = np.linspace(0, 1, n)
    for i in range(25):
        for j, k in enumerate(nbr[i]):
            if k < 0:
                assert not got[i, j]
                continue
            p = xy[i][None] + ts[:, None] * (xy[k] - xy[i])[None]
            want = infl[np.round(p[:, 1]).astype(int), np.round(p[:, 0]).astype(int)].any()
            assert got[i, j] == want, (i, j)


def test_unknown_corridor_map_is_learnt_and_driven():
    """A wall with one gap the empty-map plan does not know: the lidar sees the wall, the robot
    replans through the gap and reaches the goal without a collision."""
    occ = np.zeros((60, 80), bool)
    occ[:, 38:42] = True
    occ[5:26, 38:42] = False  # the gap, far from the straight line
    m = maps.OccupancyMap(occ, 0.05, source="wall.npy")
    scene = Scene(sensor=Sensor(kind="lidar", beams=120, range_m=2.0), map_shape=m.shape, resolution_m=0.05)
    for replanner in ("exact",):  # the colony replans an unknown map in notebooks/04_dynamic.ipynb's run
        run = navigate(m, (10, 45), (70, 45), scene=scene, replanner=replanner, seed=0, n_iters=5)
        assert run.reached and not run.collided, run.summary()
        assert run.replans >= 1 and 0 < run.sensed_share < 1
        assert not (run.learnt & ~occ).any() and run.learnt[:, 38:42].any()
        p = run.poses_px
        crossing = p[(p[:, 0] > 37) & (p[:, 0] < 43)]
        assert len(crossing) and (crossing[:, 1] < 26).all()  # it went through the gap
