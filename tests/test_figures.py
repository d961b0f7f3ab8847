"""The paper-figure reproduction (``python -m coverage_env.figures``), run once in --quick mode.

Checks that the four PNGs are written and decode to real pictures, and that the numbers the
script prints and returns say what the figures are meant to show.
"""

import contextlib
import io
import subprocess
import sys

import numpy as np
import pytest

mpl_image = pytest.importorskip("matplotlib.image")

from coverage_env import figures  # noqa: E402

from geometry_refs import pairwise_angles_deg  # noqa: E402

TETRA = np.degrees(np.arccos(-1 / 3))
FILES = {
    "fig4": "fig4_lshape.png",
    "fig5": "fig5_sphere_patch.png",
    "fig6": "fig6_sphere.png",
    "fig7": "fig7_torus.png",
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        report = figures.main(["--quick", "--out", str(out), "--no-progress"])
    return out, report, buf.getvalue()


@pytest.mark.parametrize("key", sorted(FILES))
def test_png_is_written_and_is_a_real_picture(run, key):
    out, report, _ = run
    path = out / FILES[key]
    assert path.is_file()
    assert report["files"][key] == str(path)
    img = mpl_image.imread(path)
    h, w = img.shape[:2]
    assert 500 <= h <= 1600 and 1200 <= w <= 2600, (h, w)  # ~150 dpi, a dozen inches wide
    rgb = np.round(img[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
    colours = np.unique(rgb, axis=0)
    assert len(colours) > 200  # backgrounds, cells, robots, text: far more than a blank canvas
    not_white = np.any(rgb < 245, axis=1).mean()
    assert 0.2 < not_white < 0.98
    # the robot colours are there (blue, red, green of the palette), not only greys
    sat = rgb.max(axis=1).astype(int) - rgb.min(axis=1)
    assert (sat > 80).mean() > 0.002


def test_fig4_geodesic_beats_the_straight_line_lloyd(run):
    r = run[1]["fig4"]
    g, e = r["geodesic"], r["euclidean"]
    assert g["converged"] and g["always_in_free_space"]
    assert g["H_final"] < g["H_start"]
    assert g["H_final"] < 0.7 * e["H_final"]  # the geometry tests measured 604 vs 1167
    assert e["centroid_in_obstacle"] and e["blocked"]
    assert e["blocked_at_end_robots"]  # a robot ends against the obstacle


def test_fig5_true_area_centroids_sit_nearer_the_equator(run):
    r = run[1]["fig5"]
    sym, lat = r["symmetric"], r["latitude"]
    # symmetric split: both robots nearer the equator than the flat-chart computation
    assert np.all(np.array(sym["equator_distance"]) < np.array(sym["flat_equator_distance"]))
    for c in (sym, lat):
        np.testing.assert_allclose(c["true_area"], c["great_circle_area"], rtol=0.03)
        # cells tile the patch, in true and in chart area
        assert sum(c["true_area"]) == pytest.approx(r["patch_true_area"], rel=1e-4)
        assert sum(c["chart_area"]) == pytest.approx(r["patch_chart_area"], rel=1e-4)
    # nearly equal true areas for the symmetric split, unequal chart areas for the latitude split
    assert max(sym["true_area"]) / min(sym["true_area"]) < 1.05
    assert max(lat["chart_area"]) / min(lat["chart_area"]) > 1.2
    assert abs(lat["positions"][0][0] - lat["positions"][1][0]) > 0.5
    assert lat["H_final"] < sym["H_final"]


def test_fig6_whole_sphere_is_a_regular_tetrahedron(run):
    r = run[1]["fig6"]
    assert len(r["angles_deg"]) == 6
    # the angles recomputed from the robots' positions with the closed form (not the
    # figure's own helper); positions are reported to 4 decimals: 1e-4 rad = 0.006 deg
    angles = pairwise_angles_deg(np.array(r["positions"]))
    np.testing.assert_allclose(r["angles_deg"], angles, atol=0.02)
    assert np.abs(angles - TETRA).max() < 2.0
    assert sum(r["cell_true_areas"]) == pytest.approx(4 * np.pi, rel=0.01)  # less the two small caps


def test_fig7_torus_has_a_cell_that_is_not_simply_connected(run):
    r = run[1]["fig7"]
    chis = r["euler_characteristic"]
    assert len(chis) == 5 and all(c <= 1 for c in chis)
    assert r["not_simply_connected"] == [k for k, c in enumerate(chis) if c != 1]
    assert r["not_simply_connected"], "none of the 4 seeds gave an annulus at the quick size"
    assert r["seeds_tried"][r["seed"]] == chis
    # the odd cells are bands round the tube, and the run is deterministic: redoing the
    # chosen seed's run here gives the reported positions, and a cell with a whole
    # meridian circle (a chart column, all x) inside it for each odd cell
    assert all(r["not_simply_connected_kind"][k] == "a band around the tube" for k in r["not_simply_connected"])
    from coverage_env.geometry import GridSpace, lloyd

    shape = tuple(r["grid"])
    s = GridSpace.torus(figures.TORUS_R, figures.TORUS_r, shape, free=figures._torus_free(shape))
    start = s.coords[np.random.default_rng(r["seed"]).choice(s.n_vertices, figures.TORUS_ROBOTS, replace=False)]
    res = lloyd(s, start, polish=False)
    np.testing.assert_allclose(res.positions, r["positions"], atol=1e-4)  # reported to 4 decimals
    grid = s.to_grid(res.tessellation.owner, fill=-1)
    for k in range(len(chis)):
        assert (grid == k).sum() > 0.05 * s.n_vertices
        assert (grid == k).all(axis=0).any() == (k in r["not_simply_connected"])


def test_printed_report_carries_the_returned_numbers(run):
    _, r, text = run
    assert f"{r['fig4']['geodesic']['H_final']:.1f}" in text
    assert f"{r['fig4']['euclidean']['H_final']:.1f}" in text
    assert f"{r['fig6']['max_angle_error_deg']:.2f}" in text
    assert str(r["fig7"]["euler_characteristic"]) in text
    assert r["mode"] == "quick"


def test_boundary_segments_follow_the_owner_grid():
    g = np.array([[0, 0, 1], [0, -1, 1], [2, 2, 2]])
    segs = figures.boundary_segments(g, (0.0, 0.0), (1.0, 2.0))
    # rows are x, columns y: 0|1 in row 0 (at y = 4), 0|2 and 1|2 between rows 1 and 2 (at x = 2);
    # nothing next to the -1 cell
    expected = {((0.0, 4.0), (1.0, 4.0)), ((2.0, 0.0), (2.0, 2.0)), ((2.0, 4.0), (2.0, 6.0))}
    got = {tuple(map(tuple, s)) for s in segs.tolist()}
    assert got == expected


def test_geometry_layer_does_not_import_matplotlib():
    code = "import sys, coverage_env.geometry; sys.exit('matplotlib' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
