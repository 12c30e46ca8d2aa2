"""The colony's step kernels written for XLA:CPU speed (issue 10) against the plain jnp forms they
replace: the same numbers, bit for bit, so no result of the colony changed."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax.colony import acs as colony
from fuzzy_acs_jax.colony import presets, walk


def test_first_max_and_last_positive_are_argmax_forms():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 37)).astype(np.float32)
    x[::3, 5] = x[::3, 20] = 9.0                       # ties: the first wins
    x[::7] = -np.inf                                   # nothing allowed: index 0
    x[1::5, rng.integers(0, 37)] = -np.inf
    xj = jnp.asarray(x)
    got = jax.vmap(lambda r: walk._first_max(r, jnp.max(r)))(xj)
    np.testing.assert_array_equal(np.asarray(got), np.argmax(x, axis=1))
    pos = np.where(rng.random((400, 37)) < 0.2, rng.random((400, 37)), 0.0).astype(np.float32)
    want = np.where(pos.any(1), 36 - np.argmax(pos[:, ::-1] > 0, axis=1), 0)
    np.testing.assert_array_equal(np.asarray(jax.vmap(walk._last_positive)(jnp.asarray(pos))), want)


@pytest.mark.parametrize("n", [1, 8, 16, 65])
def test_cumsum_chain_is_cumsum_bit_for_bit(n):
    x = jnp.asarray(np.random.default_rng(n).random((200, n)).astype(np.float32) ** 3)
    got = jax.jit(jax.vmap(walk._cumsum))(x)
    np.testing.assert_array_equal(np.asarray(got), np.asarray(jax.jit(lambda v: jnp.cumsum(v, axis=1))(x)))


def test_step_uniforms_are_the_per_step_draws():
    keys = jax.vmap(lambda a: jax.random.fold_in(jax.random.key(3), a))(jnp.arange(5))
    got = walk._step_uniforms(keys, 7, 4)                                  # [T, A, 2]
    want = np.stack([np.stack([np.asarray(jax.random.uniform(jax.random.fold_in(k, t), (2,))) for k in keys])
                     for t in range(7, 11)])
    np.testing.assert_array_equal(np.asarray(got), want)


def test_chunked_uniforms_change_nothing(small_problem, monkeypatch):
    """A backtracking walk longer than RNG_CHUNK refills its buffer: the same colony as one draw."""
    pre = presets.get_preset("default", small_problem)
    cfg = pre.config.replace(n_iters=2, n_ants=4, local_search="none")
    assert cfg.walk_budget > 2
    runs = []
    for chunk in (2, 4096):
        monkeypatch.setattr(walk, "RNG_CHUNK", chunk)
        f = jax.jit(lambda g, p, k, c=cfg: colony._solve(g, p, k, c))   # traced anew per chunk
        runs.append(jax.device_get(f(small_problem.graph, pre.params, jax.random.key(1))))
    for a, b in zip(runs[0], runs[1]):
        np.testing.assert_array_equal(a, b)
    assert runs[0].success and runs[0].n_moves >= 3    # walks of 3+ steps: they passed a refill


def test_batch_wide_early_exit_is_the_full_scan(small_problem):
    """The batched walk ends with the batch's slowest ant (a psum over the named vmap): the same
    bits as scanning the whole budget (the backtracking walk; the stop walk's batch is compared
    with single colonies, whose walk exits early, in test_colony.py)."""
    keys = jax.vmap(jax.random.key)(jnp.arange(6))
    for name in ("default",):
        pre = presets.get_preset(name, small_problem)
        cfg = pre.config.replace(n_iters=4, local_search="none")
        params = pre.params.replace(q0=jnp.linspace(0.2, 0.9, 6))      # swept: a batched leaf too
        a, b = (jax.device_get(colony.make_solver(cfg.replace(early_exit=e), batched=True)(
            small_problem.graph, params, keys)) for e in (True, False))
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
        assert a.success.any()


def test_host_cost_to_go_is_the_jax_relaxation_bit_for_bit(thesis_problem, small_problem):
    """build_problem's cost-to-go is a frontier search in NumPy (no program to compile per shape,
    no round per hop): the f32 bits of the jitted relaxation, from the goal and from nodes that
    reach less, on the built-in map, a small problem and a maze (long move paths)."""
    from fuzzy_acs_jax import maps
    from fuzzy_acs_jax.graph import build, distances

    m = maps.maze_map(96, 96, 4, seed=3)
    free = np.argwhere(~m.occupied)
    maze = build.build_problem(m, tuple(int(v) for v in free[0][::-1]), tuple(int(v) for v in free[-1][::-1]),
                               spacing=2, radius=8, robot_radius=0, n_rays=8)
    for prob in (thesis_problem, small_problem, maze):
        nbr, sl = np.asarray(prob.graph.nbr), np.asarray(prob.graph.step_len)
        for goal in (int(prob.graph.goal), 0, prob.n_nodes // 2):
            want = np.asarray(distances._cost_to_go(jnp.asarray(nbr, jnp.int32), jnp.asarray(sl), goal))
            np.testing.assert_array_equal(distances._cost_to_go_host(nbr, sl, goal), want)
            if goal == int(prob.graph.goal):  # what the build stored (unreachable: its large stand-in)
                ok = np.isfinite(want)
                np.testing.assert_array_equal(np.asarray(prob.graph.goal_cost)[ok], want[ok])


@pytest.mark.parametrize("contact", ["forbidden", "allowed"])
def test_host_wavefront_is_the_jax_relaxation_bit_for_bit(contact):
    """The build's wavefront (a frontier search in NumPy) gives the f32 bits of the jitted
    whole-grid relaxation, unreachable pixels (inf) included: random maps of several densities and
    a maze (one long geodesic)."""
    from fuzzy_acs_jax import maps
    from fuzzy_acs_jax.graph import distances

    rng = np.random.default_rng(7)
    grids = [rng.random((h, w)) < p for (h, w), p in (((23, 41), 0.3), ((50, 17), 0.2), ((64, 64), 0.42))]
    grids += [maps.maze_map(41, 41, 1, seed=3).occupied]  # one long geodesic (the built-in map: checked by hand)
    for occ in grids:
        free = np.argwhere(~occ)
        gy, gx = free[rng.integers(len(free))]
        want = np.asarray(distances.wavefront(jnp.asarray(occ), jnp.asarray([gx, gy], jnp.int32), contact=contact))
        got = distances._wavefront_host(occ, (int(gx), int(gy)), contact)
        assert np.isfinite(want).sum() > 100
        np.testing.assert_array_equal(got, want)


def test_separation_by_the_wavefront_is_the_free_components():
    """build_problem tells a start apart from the goal by the goal's wavefront not reaching it;
    that is the 4-connected free components (scipy's label) telling them apart, both contacts."""
    from fuzzy_acs_jax.graph import bridges, distances

    rng = np.random.default_rng(11)
    seen = set()
    for _ in range(12):
        occ = rng.random((30, 30)) < rng.uniform(0.3, 0.55)
        labels = bridges.free_components(occ)
        free = np.argwhere(~occ)
        goal = free[rng.integers(len(free))]
        for contact in ("forbidden", "allowed"):
            wave = distances._wavefront_host(occ, (int(goal[1]), int(goal[0])), contact)
            same = labels[free[:, 0], free[:, 1]] == labels[goal[0], goal[1]]
            np.testing.assert_array_equal(np.isfinite(wave[free[:, 0], free[:, 1]]), same)
            seen.update(same.tolist())
    assert seen == {True, False}


def test_hops_are_the_unit_cost_relaxation():
    """problem.hops_from (the host BFS behind fewest_moves and the build's reachability) gives the
    move counts of the jitted unit-cost relaxation from every start, unreachable nodes included."""
    from fuzzy_acs_jax import maps
    from fuzzy_acs_jax.exact import optimum
    from fuzzy_acs_jax.graph import build, distances

    rng = np.random.default_rng(3)
    occ = rng.random((40, 40)) < 0.3
    free = np.argwhere(~occ)
    (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
    prob = build.build_problem(maps.from_array(occ), (int(sx), int(sy)), (int(gx), int(gy)), spacing=2,
                                 radius=5.0, robot_radius=0.0)
    graph = prob.graph
    hops, _, _ = optimum._relax(graph, jnp.ones_like(graph.step_len))
    hops = np.asarray(hops)
    want = np.where(np.isfinite(hops), hops, -1).astype(np.int64)
    got = distances.hops_from(np.asarray(graph.nbr), int(graph.start))
    np.testing.assert_array_equal(got, want)
    assert (got < 0).any() and got.max() > 3
    assert distances.fewest_moves(prob) == (None if got[int(graph.goal)] < 0 else int(got[int(graph.goal)]))


@pytest.mark.parametrize("contact", ["forbidden", "allowed"])
def test_lattice_moves_by_symmetry_test_every_pair(contact):
    """_lattice_moves tests only moves to free lattice points and one offset of each opposite
    pair; the table equals testing every source against every offset."""
    from fuzzy_acs_jax.graph import geometry, lattice

    rng = np.random.default_rng(5)
    for spacing, radius in ((1, 4.0), (2, 9.0), (3, 10.0)):
        occ = rng.random((41, 37)) < 0.25
        free = np.argwhere(~occ)
        (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
        nodes = lattice._nodes(occ, spacing, (int(sx), int(sy)), (int(gx), int(gy)))
        stencil = lattice._stencil(spacing, radius)
        pad = lattice._pad_for(radius, spacing)
        free_pad = geometry._padded_free(occ, pad)
        got = lattice._lattice_moves(nodes, stencil, free_pad, pad, spacing, contact)
        offs = stencil.offsets[stencil.in_reach]
        tgt = lattice._stencil_targets(nodes._replace(anchor=nodes.anchor[:nodes.n_lat]), offs)
        want = geometry._feasible_offsets(free_pad, pad, nodes.xy[:nodes.n_lat], offs * spacing, contact) & (tgt >= 0)
        np.testing.assert_array_equal(got, want)
        assert want.any() and not want.all()


def test_local_search_stops_at_the_path_end_with_the_same_paths():
    """drop_pass and move_pass loop to the path's end (m moves), not to the cap S: the same paths
    as the fixed loops over every position (local_search._positions replaced by the fori_loop it
    stands for), for random walks on a random map's moves, both passes, length and turn costs."""
    from fuzzy_acs_jax import maps
    from fuzzy_acs_jax.colony import local_search as ls
    from fuzzy_acs_jax.graph import build

    rm = maps.random_map(40, 40, 0.15, seed=2)
    prob = build.build_problem(rm, (1, 1), (38, 37), spacing=2, radius=8.0, robot_radius=0.0)
    g = prob.graph
    nbr, rng = np.asarray(g.nbr), np.random.default_rng(0)
    paths = np.full((24, 31), -1, np.int32)  # random self-avoiding walks on the moves, 4-30 moves
    for row in paths:
        row[0] = int(g.start)
        for j in range(1, int(rng.integers(5, 31))):
            options = [v for v in nbr[row[j - 1]] if v >= 0 and v not in row[:j]]
            if not options:
                break
            row[j] = options[rng.integers(len(options))]
    paths = jnp.asarray(paths)
    # and one path whose last interior waypoint must move (its position is m - 1): on an open map,
    # (1, 5) -> (3, 5) -> (5, 7) -> (7, 5) becomes ... -> (5, 6) -> (7, 5)
    open_prob = build.build_problem(maps.from_array(np.zeros((10, 10), bool)), (1, 5), (7, 5), spacing=1,
                                      radius=3.0, robot_radius=0.0)
    xy = np.asarray(open_prob.graph.xy).astype(int).tolist()
    kink = jnp.asarray([[xy.index(list(p)) for p in ((1, 5), (3, 5), (5, 7), (7, 5))] + [-1] * 3])
    moved = jax.jit(ls.move_pass)(open_prob.graph, kink[0])
    assert xy[int(moved[2])] == [5, 6], [xy[int(i)] for i in moved if i >= 0]
    fixed = lambda lo, stop, hi, body, carry: jax.lax.fori_loop(lo, hi, body, carry)

    def passes(ps, kinks):  # both passes, the move pass alone under the turn cost, the kink: one program
        return [jax.vmap(lambda q: ls.move_pass(g, ls.drop_pass(g, q)))(ps),
                jax.vmap(lambda q: ls.move_pass(g, q, jnp.float32(2.0)))(ps),
                jax.vmap(lambda q: ls.move_pass(open_prob.graph, q))(kinks)]

    got = jax.jit(passes)(paths, kink)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ls, "_positions", fixed)
        want = jax.jit(lambda ps, ks: passes(ps, ks))(paths, kink)  # a new function: traced again, patched
    for k, (a, b) in enumerate(zip(got, want)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        assert not np.array_equal(np.asarray(a), np.asarray(paths if k < 2 else kink))  # the passes change paths
