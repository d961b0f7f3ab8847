"""Occupancy maps: map_server loading, conventions, errors, components, resampling, built-ins."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coverage_env._assets import assets_dir
from coverage_env.maps import OccupancyMap, builtin_maps, largest_component, load_map, read_map_server

from conftest import shared_map


def _write_pgm(path: Path, img: np.ndarray) -> None:
    img = np.asarray(img, np.uint8)
    h, w = img.shape
    path.write_bytes(b"P5\n%d %d\n255\n" % (w, h) + img.tobytes())


def _write_yaml(path: Path, image: str = "m.pgm", **fields) -> Path:
    meta = {"image": image, "resolution": 0.1, "origin": "[0.0, 0.0, 0.0]", "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196}
    meta.update(fields)
    lines = [f"{k}: {v}" for k, v in meta.items() if v is not None]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def tiny_map(tmp_path: Path) -> Path:
    """A 4 (wide) x 3 (tall) image: only the top-left pixel is free, one pixel is grey."""
    img = np.zeros((3, 4), np.uint8)
    img[0, 0] = 254          # top-left: free
    img[2, 3] = 128          # bottom-right: unknown (p = 0.498, between the thresholds)
    img[1, 1] = 254          # middle: free
    _write_pgm(tmp_path / "m.pgm", img)
    return _write_yaml(tmp_path / "m.yaml")


# ----------------------------------------------------------------------------- conventions
def test_array_convention_x_first_row0_is_top(tiny_map: Path) -> None:
    m = read_map_server(tiny_map)
    assert m.shape == (4, 3)                      # (nx, ny) = (image width, image height)
    # top-left image pixel = smallest x, largest y
    assert m.free[0, 2]
    assert m.free[1, 1]
    assert m.free.sum() == 2
    assert not m.free[3, 0]                       # grey pixel (unknown) is an obstacle
    assert m.name == "m" and m.source == tiny_map
    x, y = m.cell_to_world(0, 2)
    assert (x, y) == pytest.approx((0.05, 0.25))


def test_negate_inverts(tmp_path: Path) -> None:
    img = np.zeros((3, 4), np.uint8)
    img[0, 0] = 254
    _write_pgm(tmp_path / "m.pgm", img)
    m = read_map_server(_write_yaml(tmp_path / "n.yaml", negate=1))
    # with negate, dark pixels are free: everything but the top-left pixel
    assert m.free.sum() == 11 and not m.free[0, 2]


def test_thresholds_decide_unknown(tmp_path: Path) -> None:
    img = np.full((2, 2), 128, np.uint8)           # p = 0.498
    img[0, 0] = 254
    _write_pgm(tmp_path / "m.pgm", img)
    strict = read_map_server(_write_yaml(tmp_path / "a.yaml"))
    loose = read_map_server(_write_yaml(tmp_path / "b.yaml", free_thresh=0.6, occupied_thresh=0.9))
    assert strict.free.sum() == 1
    assert loose.free.sum() == 4


def test_png_rgb_and_grey(tmp_path: Path) -> None:
    from PIL import Image

    rgb = np.zeros((5, 6, 3), np.uint8)
    rgb[1:4, 1:5] = 255
    Image.fromarray(rgb).save(tmp_path / "c.png")
    m = read_map_server(_write_yaml(tmp_path / "c.yaml", image="c.png", resolution=0.5))
    assert m.shape == (6, 5) and m.free.sum() == 12 and m.resolution == 0.5
    Image.fromarray(rgb[..., 0]).save(tmp_path / "g.png")
    g = read_map_server(_write_yaml(tmp_path / "g.yaml", image="g.png"))
    assert np.array_equal(g.free, m.free)


@settings(max_examples=60, deadline=None)
@given(x0=st.floats(-50, 50), y0=st.floats(-50, 50), yaw=st.floats(-math.pi, math.pi),
       res=st.floats(0.01, 1.0), ix=st.integers(0, 99), iy=st.integers(0, 79))
def test_cell_world_round_trip(x0, y0, yaw, res, ix, iy) -> None:
    m = OccupancyMap(np.ones((100, 80), bool), res, (x0, y0, yaw))
    w = m.cell_to_world(ix, iy)
    assert tuple(m.world_to_cell(*w)) == (ix, iy)
    # the cell centre is (ix + 0.5, iy + 0.5) cells from the origin, rotated by yaw
    assert np.hypot(*(w - np.array([x0, y0]))) == pytest.approx(
        res * math.hypot(ix + 0.5, iy + 0.5), rel=1e-9, abs=1e-9)
    loc = m.world_to_local(w)
    assert loc == pytest.approx(((ix + 0.5) * res, (iy + 0.5) * res), abs=1e-9)


def test_is_free_world_and_bounds() -> None:
    f = np.zeros((4, 4), bool)
    f[1, 2] = True
    m = OccupancyMap(f, 1.0, (10.0, 0.0, 0.0))
    assert m.is_free_world(11.5, 2.5)
    assert not m.is_free_world(10.5, 2.5)
    assert not m.is_free_world(100.0, 2.5)         # outside the grid
    assert m.in_bounds([[0, 0], [4, 0], [-1, 2]]).tolist() == [True, False, False]


def test_free_is_read_only_and_validated() -> None:
    m = OccupancyMap(np.ones((3, 3)), 0.1)
    with pytest.raises(ValueError):
        m.free[0, 0] = False
    with pytest.raises(ValueError, match="resolution"):
        OccupancyMap(np.ones((3, 3), bool), 0.0)
    with pytest.raises(ValueError, match="2-D"):
        OccupancyMap(np.ones(3, bool), 0.1)


def test_distance_to_obstacle() -> None:
    f = np.ones((9, 9), bool)
    m = OccupancyMap(f, 0.5)
    d = m.distance_to_obstacle()
    assert d[4, 4] == pytest.approx(2.5)           # 5 cells to the outside of the grid
    assert d[0, 0] == pytest.approx(0.5)


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize("text, field", [
    ("image: m.pgm\nresolution: [1, 2\n", "malformed YAML"),
    ("- just\n- a list\n", "malformed map YAML"),
    ("resolution: 0.1\norigin: [0, 0, 0]\n", "'image'"),
    ("image: m.pgm\norigin: [0, 0, 0]\n", "'resolution'"),
    ("image: m.pgm\nresolution: 0.1\n", "'origin'"),
    ("image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\n", "'resolution' must be > 0"),
    ("image: m.pgm\nresolution: -0.5\norigin: [0, 0, 0]\n", "'resolution' must be > 0"),
    ("image: m.pgm\nresolution: abc\norigin: [0, 0, 0]\n", "'resolution' must be a number"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0]\n", "'origin'"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 2\n", "'negate'"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nfree_thresh: 0.7\noccupied_thresh: 0.6\n",
     "out of order"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 1.5\n", "'occupied_thresh'"),
])
def test_malformed_yaml_errors_name_file_and_field(tiny_map: Path, text: str, field: str) -> None:
    bad = tiny_map.parent / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ValueError) as e:
        read_map_server(bad)
    assert str(bad) in str(e.value)
    assert field in str(e.value)


def test_thresholds_out_of_order_names_both_fields(tiny_map: Path) -> None:
    bad = _write_yaml(tiny_map.parent / "t.yaml", free_thresh=0.7, occupied_thresh=0.65)
    with pytest.raises(ValueError, match="free_thresh.*occupied_thresh"):
        read_map_server(bad)


def test_missing_image(tmp_path: Path) -> None:
    y = _write_yaml(tmp_path / "x.yaml", image="nothere.pgm")
    with pytest.raises(FileNotFoundError) as e:
        read_map_server(y)
    assert str(y) in str(e.value) and "'image'" in str(e.value) and "nothere.pgm" in str(e.value)


def test_unreadable_image(tmp_path: Path) -> None:
    (tmp_path / "junk.pgm").write_bytes(b"not an image at all")
    y = _write_yaml(tmp_path / "j.yaml", image="junk.pgm")
    with pytest.raises(ValueError, match="'image'"):
        read_map_server(y)


def test_no_free_cell(tmp_path: Path) -> None:
    _write_pgm(tmp_path / "m.pgm", np.zeros((4, 4), np.uint8))
    y = _write_yaml(tmp_path / "z.yaml")
    with pytest.raises(ValueError) as e:
        read_map_server(y)
    assert str(y) in str(e.value) and "no free cell" in str(e.value) and "free_thresh" in str(e.value)


def test_missing_files_and_names(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no built-in map named 'nope'"):
        load_map("nope")
    with pytest.raises(FileNotFoundError):
        load_map(tmp_path / "absent.yaml")
    with pytest.raises(FileNotFoundError, match="exactly one"):
        load_map(tmp_path)                          # a folder without any YAML


def test_load_folder_with_one_yaml(tiny_map: Path) -> None:
    assert load_map(tiny_map.parent).shape == (4, 3)


# ----------------------------------------------------------------------------- components
def test_largest_component_is_4_connected() -> None:
    f = np.zeros((5, 5), bool)
    f[0, 0] = f[1, 1] = True                      # diagonal neighbours: separate components
    f[3:5, 3:5] = True
    out = largest_component(f)
    assert out.sum() == 4 and out[3:5, 3:5].all()
    assert not largest_component(np.zeros((3, 3), bool)).any()


def test_largest_component_exclude_border() -> None:
    f = np.ones((10, 10), bool)
    f[2:8, 2:8] = False
    f[3:7, 3:7] = True                            # an island inside a ring of obstacle
    assert largest_component(f).sum() == 100 - 36  # the outside ring wins by size
    inner = largest_component(f, exclude_border=True)
    assert inner.sum() == 16 and inner[3:7, 3:7].all()


def test_component_at() -> None:
    f = np.zeros((6, 1), bool)
    f[0:2] = f[3:6] = True
    m = OccupancyMap(f, 1.0)
    assert m.component_at(0.5, 0.5).n_free == 2
    with pytest.raises(ValueError):
        m.component_at(2.5, 0.5)


# ----------------------------------------------------------------------------- resampling
def test_resample_integer_factor_counts() -> None:
    f = np.zeros((8, 6), bool)
    f[0:4, 0:2] = True                            # two full 2x2 blocks
    f[4, 4] = True                                # 1/4 of a block
    m = OccupancyMap(f, 0.05, (1.0, 2.0, 0.3))
    c = m.resample(0.1)
    assert c.shape == (4, 3) and c.resolution == 0.1 and c.origin == m.origin
    assert c.free.sum() == 2 and c.free[0, 0] and c.free[1, 0]
    frac = m.free_fraction(0.1)
    assert frac[2, 2] == pytest.approx(0.25)
    assert m.resample(0.1, min_free_fraction=0.25).free[2, 2]


def test_resample_non_integer_and_padding() -> None:
    m = OccupancyMap(np.ones((10, 7), bool), 0.1)
    c = m.resample(0.3)
    assert c.shape == (4, 3)                      # ceil(1.0 / 0.3), ceil(0.7 / 0.3)
    # the last coarse column covers one real fine column of three: 1/3 free
    assert m.free_fraction(0.3)[3, 0] == pytest.approx(1 / 3)
    assert not c.free[3, 0] and c.free[0, 0]
    with pytest.raises(ValueError, match="finer"):
        m.resample(0.05)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(2, 5))
def test_resample_conservative_rule(seed: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    f = rng.random((23, 17)) < 0.8
    m = OccupancyMap(f, 0.1)
    c = m.resample(0.1 * k, min_free_fraction=1.0)
    for ix, iy in np.argwhere(c.free):             # a coarse free cell is entirely free
        assert f[ix * k:(ix + 1) * k, iy * k:(iy + 1) * k].all()
        assert (ix + 1) * k <= 23 and (iy + 1) * k <= 17


# ----------------------------------------------------------------------------- cropping
def _check_crop(m: OccupancyMap, margin: float) -> None:
    c = m.cropped(margin)
    k = math.ceil(margin / m.resolution - 1e-9)
    xs, ys = np.nonzero(m.free)
    ix0, iy0 = max(0, xs.min() - k), max(0, ys.min() - k)
    ix1, iy1 = min(m.shape[0], xs.max() + 1 + k), min(m.shape[1], ys.max() + 1 + k)
    assert c.shape == (ix1 - ix0, iy1 - iy0)
    assert np.array_equal(c.free, m.free[ix0:ix1, iy0:iy1])        # the free array is the slice
    assert c.n_free == m.n_free                                      # nothing free is cut
    assert c.resolution == m.resolution and c.origin[2] == m.origin[2]
    assert c.name == m.name and c.source == m.source
    ij = np.stack(np.meshgrid(np.arange(c.shape[0]), np.arange(c.shape[1]), indexing="ij"), -1)
    w = c.cell_to_world(ij)
    scale = 1.0 + max(abs(m.origin[0]), abs(m.origin[1])) + max(m.size_m)
    assert np.allclose(w, m.cell_to_world(ij + [ix0, iy0]), rtol=0, atol=1e-12 * scale)
    assert np.array_equal(m.world_to_cell(w), ij + [ix0, iy0])     # same cells of the original
    assert np.array_equal(c.world_to_cell(w), ij)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), x0=st.floats(-50, 50), y0=st.floats(-50, 50),
       yaw=st.floats(-math.pi, math.pi), res=st.sampled_from([0.05, 0.0504, 0.1, 0.25]),
       margin=st.floats(0, 1.5))
def test_cropped_keeps_world_positions(seed, x0, y0, yaw, res, margin) -> None:
    rng = np.random.default_rng(seed)
    nx, ny = rng.integers(1, 40, 2)
    f = np.zeros((nx, ny), bool)
    a, b = sorted(rng.integers(0, nx, 2)), sorted(rng.integers(0, ny, 2))
    f[a[0]:a[1] + 1, b[0]:b[1] + 1] = rng.random((a[1] - a[0] + 1, b[1] - b[0] + 1)) < 0.3
    f[a[0], b[0]] = True
    _check_crop(OccupancyMap(f, res, origin=(x0, y0, yaw), name="r"), margin)


def test_cropped_margin_in_cells_and_clipped() -> None:
    f = np.zeros((20, 10), bool)
    f[5:8, 4:6] = True
    m = OccupancyMap(f, 0.1, origin=(1.0, -2.0, 0.0))
    assert m.cropped(0).shape == (3, 2) and m.cropped(0).origin == pytest.approx((1.5, -1.6, 0.0))
    assert m.cropped(0.1).shape == (5, 4)
    assert m.cropped(0.11).shape == (7, 6)                   # a part cell keeps a whole cell
    assert m.cropped(0.4).shape == (11, 10)                  # clipped in y: no padding
    big = m.cropped(100.0)
    assert big.shape == m.shape and big.origin == m.origin
    assert np.array_equal(big.free, m.free)


def test_cropped_rotated_origin_moves_along_the_grid() -> None:
    f = np.zeros((6, 6), bool)
    f[2, 3] = True
    m = OccupancyMap(f, 1.0, origin=(10.0, 20.0, math.pi / 2))   # grid x axis = world +y
    c = m.cropped(0)
    assert c.shape == (1, 1)
    assert c.origin == pytest.approx((10.0 - 3.0, 20.0 + 2.0, math.pi / 2))
    assert c.cell_to_world(0, 0) == pytest.approx(m.cell_to_world(2, 3))


@pytest.mark.parametrize("bad", [-0.1, -1, float("nan"), float("inf"), "1", None, True])
def test_cropped_bad_margin(bad) -> None:
    m = OccupancyMap(np.ones((3, 3), bool), 0.1)
    with pytest.raises(ValueError, match="margin"):
        m.cropped(bad)


def test_cropped_no_free_cell() -> None:
    m = OccupancyMap(np.zeros((3, 3), bool), 0.1, name="empty")
    with pytest.raises(ValueError, match="no free cell"):
        m.cropped(0.5)


def test_load_map_crop_margin() -> None:
    full = load_map("office", cell_size=0.1)
    c = load_map("office", cell_size=0.1, crop_margin=0.0)   # cropped after resampling
    d = full.cropped(0.0)
    assert np.array_equal(c.free, d.free) and c.origin == d.origin
    assert c.shape == (140, 165) and c.origin == pytest.approx((0.1, 0.1, 0.0))
    with pytest.raises(ValueError, match="margin"):
        load_map("office", crop_margin=-1.0)


# ----------------------------------------------------------------------------- built-ins
def test_builtin_maps() -> None:
    assert builtin_maps() == ["intel", "levine", "lshape", "office", "stata", "willow"]
    assert builtin_maps("drawn") == ["lshape", "office"]
    assert builtin_maps("real") == ["intel", "levine", "stata", "willow"]
    with pytest.raises(ValueError, match="kind"):
        builtin_maps("other")
    ls = load_map("lshape")
    assert ls.shape == (200, 200) and ls.resolution == 0.05
    assert not ls.free[80, 100]                   # the L's vertical bar
    assert not ls.free[120, 70]                   # the L's foot
    assert ls.free[120, 120]                      # inside the L's corner
    assert largest_component(ls.free).sum() == ls.n_free  # one connected room
    of = load_map("office")
    assert of.shape == (284, 333)
    assert 80_000 <= of.n_free <= 95_000
    assert largest_component(of.free).sum() == of.n_free  # every room reachable via doors
    assert not of.free[:, 0].any() and not of.free[0, :].any()  # closed outer wall


def test_builtin_generator_reproduces_committed_files(tmp_path: Path) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_builtin_maps",
                                                  assets_dir() / "maps" / "make_builtin_maps.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main([str(tmp_path)])
    for name in ("lshape.pgm", "lshape.yaml", "office.pgm", "office.yaml"):
        assert (tmp_path / name).read_bytes() == (assets_dir() / "maps" / name).read_bytes(), name


def test_load_map_options() -> None:
    m = load_map("office", keep_largest=True, cell_size=0.25)
    assert m.resolution == 0.25 and m.shape == (57, 67)
    assert largest_component(m.free).sum() == m.n_free


# ----------------------------------------------------------------------------- real maps
REAL = {  # folder: (shape (nx, ny), resolution)
    "willow": ((566, 608), 0.1),
    "intel": ((888, 848), 0.05),
    "levine": ((2048, 2048), 0.05),
    "stata": ((1730, 1300), 0.0504),
}


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_maps_load(name: str) -> None:
    folder = shared_map(name)
    m = load_map(folder)
    by_name = load_map(name)
    assert by_name.source == m.source and np.array_equal(by_name.free, m.free)
    assert by_name.origin == m.origin and by_name.resolution == m.resolution
    shape, res = REAL[name]
    assert m.shape == shape and m.resolution == pytest.approx(res)
    main = m.largest_component()
    assert main.n_free > 0.2 * m.n_free
    if name == "willow":
        assert 100_000 <= main.n_free <= 115_000    # measured 108,671 of 109,207 free cells
    if name == "levine":
        # the light-grey outside (216) counts as free under the default thresholds and joins
        # the white corridors; a lower free_thresh keeps the corridors only, as one component
        assert main.n_free > 4_000_000
        corridors = load_map(folder, free_thresh=0.1)
        assert 50_000 < corridors.n_free < 60_000
        assert corridors.largest_component().n_free == corridors.n_free
        inner = m.largest_component(exclude_border=True)       # the courtyard the loop encloses
        assert inner.n_free < main.n_free and not (inner.free & corridors.free).any()
    if name == "stata":
        assert m.origin[2] == pytest.approx(3.14)
        ix, iy = np.argwhere(main.free)[0]
        assert tuple(m.world_to_cell(*m.cell_to_world(ix, iy))) == (ix, iy)


def test_real_maps_ship_with_licence_and_attribution() -> None:
    readme = (assets_dir() / "maps" / "README.md").read_text()
    for name in REAL:
        folder = assets_dir() / "maps" / name
        files = {p.name for p in folder.iterdir()}
        assert files & {"LICENSE", "licence.txt", "package.xml.LICENSE_SOURCE"}, name
        (yaml_path,) = folder.glob("*.yaml")
        assert f"`{name}/`" in readme
        image = read_map_server(yaml_path).source.parent / yaml_path.read_text().split(
            "image:")[1].split()[0]
        assert image.suffix == ".png" and image.is_file()


def test_pgm_and_png_read_the_same(tmp_path: Path) -> None:
    from PIL import Image

    img = np.random.default_rng(3).integers(0, 256, (7, 9)).astype(np.uint8)
    img[0, 0] = 255
    _write_pgm(tmp_path / "m.pgm", img)
    Image.fromarray(img, mode="L").save(tmp_path / "m.png")
    a = read_map_server(_write_yaml(tmp_path / "a.yaml", image="m.pgm"))
    b = read_map_server(_write_yaml(tmp_path / "b.yaml", image="m.png"))
    assert a.n_free > 0 and np.array_equal(a.free, b.free)
    assert np.array_equal(a.free, ((255.0 - img) / 255.0 < 0.196)[::-1].T)


def test_map_copies_the_callers_array() -> None:
    f = np.ones((3, 3), bool)
    m = OccupancyMap(f, 0.1)
    f[0, 0] = False                               # the caller's array stays writable ...
    assert m.free[0, 0]                           # ... and the map does not change with it
