"""The robot's loop (issue 21 item 2): replanning on the masked move graph against today's
plan-then-follow; the exact replanner's cost-to-go against scipy's Dijkstra; the geometry the
belief masks moves with against brute force; the warm start; vmapped == each.

One corridor map (two ways round a block), compiled once per replanner for the module."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from fuzzy_acs_jax import build_problem, maps
from fuzzy_acs_jax.colony import get_preset
from fuzzy_acs_jax.colony.pheromone import Pheromone
from fuzzy_acs_jax.dynamic import LoopConfig, LoopParams, SensorConfig, drive_scene, run_loop, scene_from_dict
from fuzzy_acs_jax.dynamic import replan as R
from fuzzy_acs_jax.pursuit import NAVIGATE_PURSUIT, DiffDrive, PursuitConfig, pad_path

RES = 0.05
START, GOAL = (5, 20), (75, 20)
DOOR = {"blocked": [{"rect": [54, 28, 58, 39], "from_s": 0.5}]}  # closes the lower way round
CROSS = {"obstacle": [{"radius_m": 0.2, "speed_mps": 0.4, "waypoints": [[25, 39], [25, 26]], "loop": True}],
         "blocked": [{"rect": [0, 0, 1, 1], "from_s": 1e6}]}  # a disc crossing the lower way (same padding)


@pytest.fixture(scope="module")
def setup():
    occ = np.zeros((40, 80), bool)
    occ[12:28, 30:50] = True
    m = maps.from_array(occ, resolution_m=RES, source="corridors")
    prob = build_problem(m, START, GOAL, spacing=2, radius=8, robot_radius=0.2 / RES + 0.5)
    pre = get_preset("safe", prob)
    pre = pre._replace(config=pre.config.replace(local_search="none", dead_end="stop"))  # a smaller program to compile
    ccfg = pre.config.replace(n_ants=8, n_iters=10)
    sensor = SensorConfig(angles=tuple(np.linspace(0, 2 * np.pi, 90, endpoint=False)), range_px=80.0)
    pc = PursuitConfig(horizon=1, dt=0.1, regulated=True, max_waypoints=ccfg.max_steps + 2)
    params = LoopParams(pursuit=NAVIGATE_PURSUIT, robot=DiffDrive(), colony=pre.params, radius_px=0.2 / RES + 0.5)
    dist = jnp.asarray(maps.distance_field_px(m.occupied), jnp.float32)
    start = jnp.array([START[0] * RES, START[1] * RES, 0.0], jnp.float32)
    programs = {}

    def run(replanner):
        if replanner not in programs:
            cfg = LoopConfig(colony=ccfg, pursuit=pc, sensor=sensor, replanner=replanner, horizon=600)
            programs[replanner] = jax.jit(lambda a, k: run_loop(prob.graph, jnp.asarray(prob.inflated), dist,
                                                                jnp.float32(RES), a, start, k, params, cfg))
        return programs[replanner]

    scenes = {name: scene_from_dict(d, m).arrays(max_obstacles=1, max_blocked=1) for name, d in
              (("door", DOOR), ("cross", CROSS))}
    return m, prob, pre, scenes, run, (dist, start, pc)


def _get(out):
    return jax.tree.map(lambda x: np.asarray(x), jax.device_get(out))


def test_the_loop_end_to_end(setup):
    """One test, so that one xdist worker compiles the three loop programs once:
    (1) replanning (exact, colony) reaches where plan-then-follow collides, with the door closing
    the lower way and with a disc crossing it; (2) vmapped over scenes and keys == each;
    (3) replanner="none" is today's pipeline: its one plan (the colony's, on the static map, the
    same whatever the scene) driven by drive_scene through the same scene."""
    m, prob, pre, scenes, run, (dist, start, pc) = setup
    key = jax.random.key(0)
    for scene, kind in (("door", 1), ("cross", 2)):
        none = _get(run("none")(scenes[scene], key))
        assert bool(none.collided) and int(none.collided_with) == kind and int(none.replans) == 0
        for replanner in ("exact", "colony"):
            out = _get(run(replanner)(scenes[scene], key))
            assert bool(out.reached) and not bool(out.collided), (scene, replanner, out)
            assert float(out.min_clearance_m) > 0 and float(out.min_separation_m) > 0
            assert np.isfinite(float(out.time_to_goal_s)) and bool(out.planned)
    door = _get(run("exact")(scenes["door"], key))
    assert int(door.replans) >= 1 and int(door.replan_found) >= 1 and float(door.replan_cost_px) > 0

    f = run("exact")
    both = jax.tree.map(lambda a, b: jnp.stack([a, b]), scenes["door"], scenes["cross"])
    keys = jax.random.split(jax.random.key(3), 2)
    batch = _get(jax.jit(jax.vmap(f))(both, keys))
    for i, name in enumerate(("door", "cross")):
        one = _get(f(scenes[name], keys[i]))
        for field in one._fields:  # counts and flags equal; float metrics to float32 rounding (fusion)
            for b_leaf, o_leaf in zip(jax.tree.leaves(getattr(batch, field)), jax.tree.leaves(getattr(one, field))):
                np.testing.assert_allclose(b_leaf[i], o_leaf, rtol=1e-6, atol=1e-6, err_msg=f"{name} {field}")
        assert int(batch.steps[i]) == int(one.steps) and int(batch.replans[i]) == int(one.replans)

    cfg = PursuitConfig(horizon=600, dt=0.1, regulated=True, max_waypoints=pc.max_waypoints)
    a, b = _get(run("none")(scenes["door"], key)), _get(run("none")(scenes["cross"], key))
    np.testing.assert_array_equal(a.path, b.path)  # planned blind: the scene does not change the plan
    for name in ("door", "cross"):
        out = _get(run("none")(scenes[name], key))
        assert np.allclose(out.path[0], START) and np.allclose(out.path[int(out.n_path) - 1], GOAL)
        wp, n = pad_path(out.path[: int(out.n_path)] * RES, pc.max_waypoints)
        d = _get(drive_scene(wp, n, start, NAVIGATE_PURSUIT, DiffDrive(), cfg, dist, jnp.float32(RES), scenes[name]))
        assert int(out.steps) == int(d.steps) and int(out.collided_with) == int(d.collided_with), name
        assert float(out.min_clearance_m) == pytest.approx(float(d.min_clearance_m), abs=1e-5)
        assert float(out.min_separation_m) == pytest.approx(float(d.min_separation_m), abs=1e-5)


def test_cost_to_go_is_dijkstra_on_the_masked_graph(setup):
    m, prob, *_ = setup
    g = prob.graph
    boxes = jnp.array([[50.0, 26.0, 60.0, 39.0]])
    blocked = np.asarray(R.blocked_moves(g, boxes, jnp.array([True]), jnp.array([[20.0, 6.0, 3.0]]), 4.5))
    assert blocked.any() and not blocked.all()
    ctg = np.asarray(R.cost_to_go(g, jnp.asarray(blocked)))
    nbr, w = np.asarray(g.nbr), np.asarray(g.step_len, np.float64)
    rows, cols = np.nonzero((nbr >= 0) & ~blocked)
    # reverse graph: distance from the goal along reversed moves = cost-to-go
    mat = csr_matrix((w[rows, cols], (nbr[rows, cols], rows)), shape=(len(nbr), len(nbr)))
    ref = dijkstra(mat, indices=int(g.goal))
    finite = np.isfinite(ref)
    np.testing.assert_allclose(ctg[finite], ref[finite], rtol=1e-5, atol=1e-3)
    assert np.all(ctg[~finite] >= float(R.UNREACHABLE))


def test_segment_distances_match_brute_force():
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 20, (200, 2)).astype(np.float32)
    b = rng.uniform(0, 20, (200, 2)).astype(np.float32)
    lo = rng.uniform(0, 15, (200, 2))
    box = np.concatenate([lo, lo + rng.uniform(0.5, 5, (200, 2))], axis=1).astype(np.float32)
    got = np.asarray(R.segment_box_distance(jnp.asarray(a), jnp.asarray(b), jnp.asarray(box)))
    ts = np.linspace(0, 1, 4001)[:, None, None]
    pts = a[None] + ts * (b - a)[None]  # [T, 200, 2]
    dx = np.maximum(np.maximum(box[:, 0] - pts[..., 0], pts[..., 0] - box[:, 2]), 0)
    dy = np.maximum(np.maximum(box[:, 1] - pts[..., 1], pts[..., 1] - box[:, 3]), 0)
    ref = np.hypot(dx, dy).min(0)
    np.testing.assert_allclose(got, ref, atol=0.01)
    assert (got == 0).sum() == (ref < 1e-6).sum()


def test_the_warm_start_keeps_evaporated_pheromone_and_resets_new_moves():
    fresh = Pheromone(jnp.array([[np.log(2.0), np.log(2.0), -np.inf]]), jnp.zeros((1, 3)), jnp.float32(0.0))
    prev = Pheromone(jnp.array([[1.0, -np.inf, 3.0]]), jnp.zeros((1, 3)), jnp.float32(0.5))
    eta = jnp.array([[0.0, -1.0, 0.0]])
    out = R.warm_pheromone(fresh, eta, prev, 0.1, 2.0)
    np.testing.assert_allclose(np.asarray(out.log_tau), [[1.5 + np.log(0.9), np.log(2.0), -np.inf]], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(out.log_w)[0, :2], 2.0 * np.asarray(out.log_tau)[0, :2] + [0.0, -1.0])


def test_bad_loop_configs_are_named(setup):
    m, prob, pre, *_ = setup
    sensor = SensorConfig(angles=(0.0,), range_px=10.0)
    with pytest.raises(ValueError, match="max_waypoints must be colony.max_steps \\+ 2"):
        LoopConfig(colony=pre.config, pursuit=PursuitConfig(max_waypoints=4), sensor=sensor)
    with pytest.raises(ValueError, match="replanner"):
        LoopConfig(colony=pre.config, pursuit=PursuitConfig(max_waypoints=pre.config.max_steps + 2), sensor=sensor,
                   replanner="dstar")
