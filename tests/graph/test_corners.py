"""``nodes="corners"`` (issue 19, "a query's cost follows its path"): a coarse lattice plus the
convex corners of the inflated obstacles, joined by moves tangent at the corners, plus bridges
where that graph misses a passage. Properties: the corners are the convex ones; every move is
collision-free and tangent at its corners; the pieces are joined wherever the free space is;
its optimum is never below the exact any-angle optimum and, on maps of walls and rooms, shorter
than the connected lattice's with far fewer nodes; ``nodes="auto"`` takes it on such maps."""
import numpy as np
import pytest

from conftest import needs_shared, shared
from fuzzy_acs_jax import maps
from fuzzy_acs_jax.exact import optimum
from fuzzy_acs_jax.exact.visibility import AnyAngleOracle, any_angle_optimum
from fuzzy_acs_jax.graph import build_problem, derived_settings, distances, geometry
from fuzzy_acs_jax.graph.corners import _corner_sides, _taut, convex_corners, corner_map, corner_margin


def test_convex_corners_of_a_square_and_a_wall_end():
    occ = np.zeros((9, 9), bool)
    occ[3:6, 3:6] = True  # a 3 x 3 block: its four convex corners, seen diagonally
    got = {tuple(p) for p in convex_corners(occ).tolist()}
    assert got == {(2, 2), (6, 2), (2, 6), (6, 6)}
    occ = np.zeros((9, 9), bool)
    occ[0:5, 4] = True  # a wall from the top border: only its free end has corners (the border is none)
    assert {tuple(p) for p in convex_corners(occ).tolist()} == {(3, 5), (5, 5)}
    # an L-shaped room: only the obstacle's corner at the bend is convex (the room's corners are concave)
    occ = np.ones((8, 8), bool)
    occ[1:7, 1:3] = False
    occ[5:7, 1:7] = False
    assert {tuple(p) for p in convex_corners(occ).tolist()} == {(2, 5)}


def test_tangent_moves_at_a_corner():
    occ = np.zeros((9, 9), bool)
    occ[3:6, 3:6] = True
    sides = _corner_sides(occ, np.array([[2, 2]]))  # blocked diagonal (+1, +1): dx dy > 0, bit 0
    assert sides.tolist() == [1]
    d = np.array([[1, 0], [0, 1], [3, -1], [-2, 1], [1, 1], [2, 5], [-1, -3]])
    # axis-parallel and the "other" diagonal sense are tangent; into or away from the block along
    # its diagonal sense is not (the line would cut the corner's square)
    assert _taut(np.repeat(sides, len(d)), d).tolist() == [True, True, True, True, False, False, False]
    assert _taut(np.zeros(len(d), np.int8), d).all()  # not a corner: everything


def _office():
    return maps.office_map(240, 300, seed=5, resolution_m=0.1)


def test_office_map_is_seeded_connected_and_round_trips(tmp_path):
    a, b = _office(), _office()
    np.testing.assert_array_equal(a.occupied, b.occupied)
    assert not np.array_equal(a.occupied, maps.office_map(240, 300, seed=6, resolution_m=0.1).occupied)
    from scipy import ndimage

    labels, n = ndimage.label(~maps.inflate(a.occupied, 2.0))  # a 40 cm robot at 10 cm per pixel
    sizes = np.bincount(labels.ravel())[1:]
    assert sizes.max() >= 0.98 * sizes.sum()  # every room reachable through 80 cm doors (furniture pockets aside)
    big = maps.office_map(2048, 2048, seed=7)  # the bench's map: many rooms
    assert labels.max() >= 1 and ndimage.label(~big.occupied)[1] >= 1
    rooms = ndimage.label(~ndimage.binary_dilation(big.occupied, iterations=8))[1]
    assert rooms >= 20
    path = maps.save_ros_yaml(tmp_path / "office.yaml", a)
    back = maps.load_map(path)
    np.testing.assert_array_equal(back.occupied, a.occupied)
    assert back.resolution_m == a.resolution_m and back.origin == a.origin
    with pytest.raises(maps.MapError, match="door_m"):
        maps.office_map(100, 100, seed=0, door_m=float("nan"))


def _free(m, xy, rr):
    free = np.argwhere(~maps.inflate(m.occupied, rr))
    k = np.argmin(((free[:, ::-1] - np.asarray(xy)) ** 2).sum(1))
    return int(free[k, 1]), int(free[k, 0])


@pytest.mark.parametrize("contact", geometry.CONTACTS)
def test_corner_graph_moves_are_valid_and_tangent_and_its_optimum_beats_the_lattice(contact):
    m = _office()
    rr = 2.0
    s, g = _free(m, (5, 5), rr), _free(m, (295, 235), rr)
    kw = dict(robot_radius=rr, n_rays=8, contact=contact)
    prob = build_problem(m, s, g, spacing=8, radius=32, nodes="corners", **kw)
    lat = build_problem(m, s, g, spacing=4, radius=32, nodes="connected", **kw)
    assert prob.joined and prob.n_extra > 0 and prob.n_nodes < lat.n_nodes
    nbr, xy = np.asarray(prob.graph.nbr), np.asarray(prob.graph.xy).astype(int)
    rows, cols = np.nonzero(nbr >= 0)
    tgt = nbr[rows, cols]
    # collision-free (the exact rule), within the radius, no duplicates
    assert geometry.segments_feasible(prob.inflated, xy[rows], xy[tgt], contact).all()
    assert (np.hypot(*(xy[tgt] - xy[rows]).T) <= prob.radius + 1e-6).all()
    assert len(set(zip(rows.tolist(), tgt.tolist()))) == len(rows)
    # tangent at every corner end that is a corner extra (not the goal slot, not a bridge)
    corner = np.zeros(len(xy), np.int8)
    e0 = prob.n_nodes - prob.n_extra
    corner[e0:] = _corner_sides(corner_map(prob.inflated, corner_margin(rr)), xy[e0:])
    d = xy[tgt] - xy[rows]
    lattice_end = (rows < prob.n_lattice) | (tgt < prob.n_lattice)
    not_goal = tgt != int(prob.graph.goal)
    assert _taut(corner[rows], d)[not_goal].mean() > 0.99  # (a bridge node may sit on a corner)
    assert _taut(corner[tgt], d).mean() > 0.99
    assert lattice_end.any()
    # optimum: never below the exact any-angle one, and shorter than the connected lattice's here
    opt, base = optimum.optimal_path(prob), optimum.optimal_path(lat)
    assert opt.success and base.success
    exact = any_angle_optimum(prob.inflated, s, g, contact)
    assert exact <= opt.length * (1 + 1e-6)
    assert opt.length < base.length
    assert opt.length <= 1.05 * exact


def test_corners_join_every_piece_the_free_space_joins():
    """A row of rooms with one-pixel doors off every lattice row: the corners and bridges join them."""
    occ = np.zeros((31, 91), bool)
    for x in (15, 30, 45, 60, 75):
        occ[:, x] = True
        occ[7 + x % 13, x] = False  # a door, at odd rows
    m = maps.from_array(occ, source="doors")
    for s, g in (((1, 1), (89, 29)), ((2, 27), (88, 3))):
        prob = build_problem(m, s, g, spacing=6, radius=24, robot_radius=0, n_rays=8, nodes="corners")
        assert prob.joined and distances._reaches(np.asarray(prob.graph.nbr), int(prob.graph.start), int(prob.graph.goal))


def test_auto_takes_corners_on_rooms_and_connected_on_clutter():
    sp, rad, nodes, chosen = derived_settings(maps.office_map(400, 400, seed=1), 4.0)
    assert nodes == "corners" and chosen["nodes"] == "corners"
    assert sp == 8 and rad == 32.0  # twice the robot-radius spacing, the same radius as "connected" would take
    sp, rad, nodes, _ = derived_settings(maps.random_map(400, 400, 0.2, seed=1), 0.0)
    assert nodes == "connected" and sp == 2 and rad == 16.0
    # given: a corners spacing keeps the corners radius rule; given nodes are kept
    assert derived_settings(maps.office_map(400, 400, seed=1), 4.0, spacing=10, nodes="corners")[:3] == (10, 40.0, "corners")
    assert derived_settings(maps.office_map(400, 400, seed=1), 4.0, nodes="connected")[:3] == (4, 32.0, "connected")


@needs_shared
def test_the_any_angle_oracle_equals_anya_on_the_gppc_queries():
    """The oracle (a visibility graph over the convex corners) against Anya's optimal lengths on
    AR0500SR (``contact="allowed"``, the GPPC ends at pixel corners): equal wherever our rule
    admits the ends (an end on the corner two diagonally touching blocked squares share is a
    squeeze under it: inf here, a start for Anya)."""
    import csv

    m = maps.load_map(shared("anyangle", "AR0500SR.map"))
    with open(shared("anyangle", "joined_AR0500SR.csv")) as fh:
        rows = list(csv.DictReader(fh))[:60]
    oracle = AnyAngleOracle(m.occupied, "allowed")
    got = np.array([oracle.length((int(r["sx"]) - 0.5, int(r["sy"]) - 0.5), (int(r["gx"]) - 0.5, int(r["gy"]) - 0.5))
                    for r in rows])
    want = np.array([float(r["anya_len"]) for r in rows])
    ok = np.isfinite(got)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(got[ok], want[ok], rtol=1e-9)
    # an empty map: the straight line; a wall: around its end
    assert any_angle_optimum(np.zeros((5, 5), bool), (0, 0), (4, 3)) == 5.0
    occ = np.zeros((9, 9), bool)
    occ[0:6, 4] = True
    got = any_angle_optimum(occ, (1, 1), (7, 1), "allowed")  # around the wall's end: its two corners
    assert got == pytest.approx(2 * np.hypot(2.5, 4.5) + 1.0, rel=1e-12)
    assert got < any_angle_optimum(occ, (1, 1), (7, 1), "forbidden") < got + 0.1
