
import subprocess
import sys

import numpy as np
import pytest
from scipy import ndimage

from conftest import needs_shared, shared
from fuzzy_acs_jax import maps


@needs_shared
@pytest.mark.parametrize("name, shape, n_scen, scen", [
    ("arena.map", (49, 49), 160, "arena.map.scen"),
    ("random-32-32-20.map", (32, 32), 409, "random-32-32-20-random-1.scen"),
    ("Berlin_0_256.map", (256, 256), 930, "Berlin_0_256.map.scen"),
])
def test_movingai_maps_and_scenarios(name, shape, n_scen, scen):
    m = maps.load_map(shared("movingai", name))
    assert m.shape == shape
    sc = maps.load_scen(shared("movingai", scen))
    assert len(sc) == n_scen
    for q in sc[:50]:
        assert (q.width, q.height) == (shape[1], shape[0])
        # scenario endpoints are free cells (x = column, y = row)
        assert not m.occupied[q.start[1], q.start[0]] and not m.occupied[q.goal[1], q.goal[0]]


@needs_shared
def test_anyangle_map():
    m = maps.load_map(shared("anyangle", "AR0500SR.map"))
    assert m.shape == (320, 320)
    assert len(maps.load_scen(shared("anyangle", "AR0500SR.map.scen"))) == 200


@needs_shared
def test_ros_yaml_keeps_resolution_origin_and_blocks_unknown():
    m = maps.load_map(shared("ros", "lse_arena.yaml"))
    assert m.shape == (60, 80) and m.resolution_m == pytest.approx(0.05)
    assert len(m.origin) == 3
    t_blocked = maps.load_ros_yaml(shared("ros", "turtlebot3_world.yaml"))
    t_open = maps.load_ros_yaml(shared("ros", "turtlebot3_world.yaml"), unknown_blocked=False)
    assert t_blocked.shape == (384, 384)
    # mostly unknown: blocking unknown blocks strictly more cells
    assert t_blocked.occupied.sum() > t_open.occupied.sum()
    assert t_blocked.occupied.mean() > 0.5


@needs_shared
def test_aco_matrix():
    m = maps.load_map(shared("aco20", "G_classic_20x20.txt"))
    assert m.shape == (20, 20)
    assert not m.occupied[0, 0] and not m.occupied[19, 19]


def test_builtin_map_matches_the_issue():
    m = maps.builtin_map()
    assert (m.width, m.height) == (379, 275)
    d = maps.distance_field(m.occupied)
    for x, y in (maps.THESIS_START, maps.THESIS_GOAL):
        assert d[y, x] >= 10


def test_image_threshold_and_pgm_roundtrip(tmp_path):
    from PIL import Image

    grey = np.full((5, 7), 255, np.uint8)
    grey[1, 2] = 0
    grey[3, 4] = 100  # 100/255 = 0.39: blocked at 0.5, free at 0.3
    for ext in ("png", "pgm", "bmp"):
        p = tmp_path / f"m.{ext}"
        Image.fromarray(grey).save(p)
        m = maps.load_map(str(p))
        assert m.occupied[1, 2] and m.occupied[3, 4] and m.occupied.sum() == 2
        assert maps.load_map(str(p), threshold=0.3).occupied.sum() == 1


@pytest.mark.parametrize("density", [0.002, 0.05, 0.4])
def test_distance_field_is_the_brute_force_minimum_bit_for_bit(density):
    """Every pixel's distance is the float32 of the exact minimum over all obstacle pixels."""
    rng = np.random.default_rng(0)
    occ = rng.random((37, 53)) < density
    occ[rng.integers(37), rng.integers(53)] = True
    oy, ox = np.nonzero(occ)
    yy, xx = np.mgrid[:37, :53]
    d2 = ((yy[..., None] - oy) ** 2 + (xx[..., None] - ox) ** 2).min(axis=-1)
    want = np.sqrt(d2.astype(np.float64)).astype(np.float32)
    np.testing.assert_array_equal(maps.distance_field(occ), want)  # scipy is imported here: the EDT
    np.testing.assert_array_equal(maps.distance_field_envelope(occ), want)
    assert np.isinf(maps.distance_field(np.zeros((4, 5), bool))).all()


def test_a_small_map_in_a_fresh_process_takes_the_envelope_and_imports_no_scipy():
    """The CLI's start-up: the built-in map's field without scipy.ndimage's 0.2-0.3 s import."""
    code = ("import sys, numpy as np; from fuzzy_acs_jax import maps; m = maps.builtin_map(); "
            "d = maps.distance_field(m.occupied); print('scipy.ndimage' in sys.modules, float(d.max()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    m = maps.builtin_map()
    assert out == ["False", str(float(maps.distance_field(m.occupied).max()))]


@pytest.mark.parametrize("r", [0, 1, 2.5, 6])
def test_inflation_is_a_disk_dilation(r):
    occ = np.zeros((31, 31), bool)
    occ[15, 15] = True
    occ[3, 27] = True
    inf = maps.inflate(occ, r)
    ring = np.pad(occ, 1, constant_values=True)  # off the map counts as blocked: the ring just outside
    yy, xx = np.mgrid[0:31, 0:31]
    brute = occ.copy()
    for (oy, ox) in zip(*np.nonzero(ring)):
        brute |= (yy - (oy - 1)) ** 2 + (xx - (ox - 1)) ** 2 <= r * r
    np.testing.assert_array_equal(inf, brute)
    assert inf[0].any() == (r >= 1)  # the ring's own row is 1 px away


def test_bad_maps(tmp_path):
    with pytest.raises(maps.MapError, match="does not exist"):
        maps.load_map(str(tmp_path / "missing.png"))
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image at all")
    with pytest.raises(maps.MapError, match="not a readable image"):
        maps.load_map(str(junk))
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    with pytest.raises(maps.MapError, match="non-empty"):
        maps.load_map(str(empty))
    full = tmp_path / "full.txt"
    full.write_text("1 1\n1 1\n")
    with pytest.raises(maps.MapError, match="every cell is blocked"):
        maps.load_map(str(full))
    with pytest.raises(maps.MapError, match="non-empty 2-D"):
        maps.from_array(np.zeros((0, 4), bool))
    with pytest.raises(maps.MapError, match="finite"):
        maps.from_array(np.array([[0.0, np.nan]]))
    bad_yaml = tmp_path / "m.yaml"
    bad_yaml.write_text("image: nothere.pgm\nresolution: 0.05\n")
    with pytest.raises(maps.MapError, match="does not exist"):
        maps.load_map(str(bad_yaml))
    with pytest.raises(maps.MapError, match="unknown extension"):
        (tmp_path / "m.xyz").write_text("x")
        maps.load_map(str(tmp_path / "m.xyz"))
    with pytest.raises(ValueError, match="robot_radius"):
        maps.inflate(np.zeros((3, 3), bool), -1)


def test_matrix_accepts_only_zeros_and_ones(tmp_path):
    for text in ("0 inf\n0 0\n", "0 0.5\n0 0\n", "0 2\n0 0\n"):
        p = tmp_path / "m.txt"
        p.write_text(text)
        with pytest.raises(maps.MapError, match="values must be 0 or 1"):
            maps.load_map(str(p))


def _write_map(tmp_path, height, width, rows, name="m.map"):
    p = tmp_path / name
    p.write_text(f"type octile\nheight {height}\nwidth {width}\nmap\n" + "".join(r + "\n" for r in rows))
    return str(p)


def test_movingai_reads_exactly_the_header_grid(tmp_path):
    m = maps.load_map(_write_map(tmp_path, 2, 3, ["..@", "T.G", "", ""]))  # trailing blank lines are fine
    assert (m.width, m.height) == (3, 2)
    np.testing.assert_array_equal(m.occupied, [[False, False, True], [True, False, False]])


@pytest.mark.parametrize("height, width, rows, match", [
    # more rows than the header: used to be cut to the header silently (a goal there was "outside")
    (2, 3, ["...", "...", "..@"], r"header height 2 but 3 grid rows found"),
    (3, 3, ["...", "..."], r"header height 3 but 2 grid rows found"),
    (2, 3, ["....", "..."], r"header width 3 but grid row 0 has 4 characters \(1 of 2 rows differ\)"),
    (2, 3, ["...", ".."], r"header width 3 but grid row 1 has 2 characters"),
    (3, 3, ["...", "", "..."], r"header width 3 but grid row 1 has 0 characters"),
    (0, 3, [], r"header width 3 x height 0 must both be >= 1"),
])
def test_movingai_rejects_a_grid_that_differs_from_its_header(tmp_path, height, width, rows, match):
    path = _write_map(tmp_path, height, width, rows)
    with pytest.raises(maps.MapError, match=match) as err:
        maps.load_map(path)
    assert path in str(err.value)


def test_generated_maps_are_reproducible_and_what_they_say(tmp_path):

    r = maps.random_map(64, 48, 0.2, seed=3)
    assert r.occupied.shape == (64, 48) and r.source == "random-64x48-0.2-seed3"
    np.testing.assert_array_equal(r.occupied, np.random.default_rng(3).random((64, 48)) < 0.2)
    assert not np.array_equal(r.occupied, maps.random_map(64, 48, 0.2, seed=4).occupied)
    back = maps.load_movingai(maps.save_movingai(str(tmp_path / "r.map"), r))
    np.testing.assert_array_equal(back.occupied, r.occupied)
    m = maps.maze_map(43, 43, corridor=2, seed=1)
    np.testing.assert_array_equal(m.occupied, maps.maze_map(43, 43, corridor=2, seed=1).occupied)
    assert m.occupied[0].all() and m.occupied[:, 0].all()  # walled
    _, n_comp = ndimage.label(~m.occupied)
    assert n_comp == 1  # every cell reachable
    # a perfect maze: the cells (2 x 2 squares on a pitch of 3) and the carved walls between them
    # form a tree (cells - 1 openings)
    cells = (~m.occupied[1::3, 1::3])[:14, :14]
    open_h = ~m.occupied[1:43:3, 3:42:3][:14, :13]  # wall pixels between horizontal neighbours
    open_v = ~m.occupied[3:42:3, 1:43:3][:13, :14]
    assert cells.all() and open_h.sum() + open_v.sum() == cells.size - 1


@pytest.mark.parametrize("call, match", [
    (lambda: maps.random_map(0, 10, 0.2, 0), "height must be an integer in"),
    (lambda: maps.random_map(10, 10, 1.0, 0), r"density must be in \[0, 1\)"),
    (lambda: maps.random_map(10, 10, 0.2, -1), "seed must be an integer"),
    (lambda: maps.maze_map(10, 10, 0, 0), "corridor must be an integer >= 1"),
    (lambda: maps.maze_map(3, 3, 4, 0), "holds no 4-pixel cell"),
])
def test_generated_maps_bad_input(call, match):
    with pytest.raises(maps.MapError, match=match):
        call()
