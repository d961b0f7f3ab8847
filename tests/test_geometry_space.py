"""GridSpace: construction, charts, volumes, edges and input validation."""

import numpy as np
import pytest

from coverage_env.geometry import GridSpace


def test_plane_layout_and_coordinates():
    free = np.ones((10, 20), bool)
    free[3, 4] = False
    s = GridSpace.plane(free, cell_size=0.5, origin=(1.0, 2.0))
    assert s.n_vertices == 199
    assert s.coords.shape == (199, 2)
    np.testing.assert_allclose(s.coords[0], [1.25, 2.25])
    np.testing.assert_allclose(s.upper, [6.0, 12.0])
    np.testing.assert_allclose(s.volume, 0.25)
    assert s.vertex_of_cell(3, 4) == -1
    v = s.nearest_vertex([1.25 + 0.5 * 7, 2.25 + 0.5 * 9])
    np.testing.assert_array_equal(s.cells[v], [7, 9])
    grid = s.to_grid(np.arange(s.n_vertices, dtype=float))
    assert np.isnan(grid[3, 4]) and grid[7, 9] == v


def test_no_edge_cuts_an_obstacle_corner():
    free = np.ones((3, 3), bool)
    free[1, 0] = False  # a corner of the diagonal (0, 0) -> (1, 1), which needs (1, 0) and (0, 1)
    s = GridSpace.plane(free)
    a, b = s.vertex_of_cell(0, 0), s.vertex_of_cell(1, 1)
    assert b not in s.neighbors[a]
    # the other diagonal, whose corner cells are free, exists
    c, d = s.vertex_of_cell(0, 1), s.vertex_of_cell(1, 2)
    assert d in s.neighbors[c]
    # a knight move crossing the blocked cell is absent with 16 neighbours
    s16 = GridSpace.plane(free, connectivity=16)
    assert s16.vertex_of_cell(2, 1) not in s16.neighbors[s16.vertex_of_cell(0, 0)]
    assert s16.vertex_of_cell(1, 2) in s16.neighbors[s16.vertex_of_cell(0, 0)]


def test_edge_costs_are_metric_lengths():
    s = GridSpace.from_metric([[1, 0], [0, 4]], (0, 0), (1, 1), (10, 10))
    v = s.vertex_of_cell(5, 5)
    costs = dict(zip(map(tuple, s.offsets.tolist()), s.costs[v]))
    h = 0.1
    assert costs[(1, 0)] == pytest.approx(h)
    assert costs[(0, 1)] == pytest.approx(2 * h)
    assert costs[(1, 1)] == pytest.approx(np.sqrt(5) * h)
    np.testing.assert_allclose(s.volume.sum(), 2.0)


def test_sphere_volume_and_pole_edges():
    s = GridSpace.sphere((60, 120), cap=0.05)
    xs = (np.arange(60) + 0.5) * np.pi / 60
    kept = xs[(xs > 0.05) & (xs < np.pi - 0.05)]
    # the midpoint rule in x of the kept band vs the exact band area
    band = 2 * np.pi * (np.cos(kept[0] - np.pi / 120) - np.cos(kept[-1] + np.pi / 120))
    assert s.volume.sum() == pytest.approx(band, rel=2e-4)
    # invisible edges join diametrically opposite vertices of the first row, over the pole
    row0 = np.flatnonzero(s.cells[:, 0] == s.cells[:, 0].min())
    v = row0[0]
    w = s.neighbors[v, -1]
    assert s.cells[w, 0] == s.cells[v, 0]
    assert (s.cells[w, 1] - s.cells[v, 1]) % 120 == 60
    assert s.costs[v, -1] == pytest.approx(2 * s.coords[v, 0])


def test_sphere_wrap_crosses_poles():
    s = GridSpace.sphere((30, 60))
    p = s.wrap(np.array([[-0.1, 0.5], [np.pi + 0.2, 6.0], [1.0, 7.0]]))
    np.testing.assert_allclose(p[0], [0.1, 0.5 + np.pi])
    np.testing.assert_allclose(p[1], [np.pi - 0.2, (6.0 + np.pi) % (2 * np.pi)])
    np.testing.assert_allclose(p[2], [1.0, 7.0 - 2 * np.pi])


def test_torus_volume_and_wrapping_edges():
    R, r = 2.0, 0.5
    t = GridSpace.torus(R, r, (40, 80))
    assert t.volume.sum() == pytest.approx(4 * np.pi**2 * R * r, rel=1e-12)
    v = t.vertex_of_cell(0, 0)
    nbr_cells = {tuple(c) for c in t.cells[t.neighbors[v][t.neighbors[v] >= 0]].tolist()}
    assert (39, 0) in nbr_cells and (0, 79) in nbr_cells and (39, 79) in nbr_cells


def test_csr_matches_neighbour_table():
    free = np.random.default_rng(0).random((15, 12)) > 0.2
    s = GridSpace.plane(free, connectivity=16)
    A = s.to_csr()
    assert A.nnz == int((s.neighbors >= 0).sum())
    assert abs(A - A.T).max() < 1e-12  # undirected


@pytest.mark.parametrize(
    "metric, message",
    [
        (lambda p: np.tile([[1.0, 0.3], [0.0, 1.0]], (len(p), 1, 1)), "not symmetric"),
        (lambda p: np.tile([[1.0, 2.0], [2.0, 1.0]], (len(p), 1, 1)), "positive-definite"),
        (lambda p: np.tile([[np.nan, 0], [0, 1.0]], (len(p), 1, 1)), "not finite"),
        (lambda p: np.ones((len(p), 3)), "shape"),
        ([[1.0, 0.0], [0.0, -1.0]], "positive-definite"),
    ],
)
def test_bad_metric_is_a_clear_error(metric, message):
    with pytest.raises(ValueError, match=message):
        GridSpace.from_metric(metric, (0, 0), (1, 1), (8, 8))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(free=np.zeros((5, 5), bool)), "free set is empty"),
        (dict(free=np.ones((5, 5))), "boolean"),
        (dict(free=np.ones(5, bool)), "2-D"),
        (dict(free=np.ones((5, 5), bool), cell_size=0.0), "cell_size"),
        (dict(free=np.ones((5, 5), bool), connectivity=6), "connectivity"),
        (dict(free=np.ones((5, 5), bool), direction="best"), "direction"),
    ],
)
def test_bad_plane_input_is_a_clear_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        GridSpace.plane(**kwargs)


def test_bad_chart_constructor_input():
    with pytest.raises(ValueError, match="even"):
        GridSpace.sphere((10, 21))
    with pytest.raises(ValueError, match="R > r"):
        GridSpace.torus(1.0, 2.0)
    with pytest.raises(ValueError, match="exceed"):
        GridSpace.from_metric(np.eye(2), (1, 0), (0, 1), (5, 5))
    with pytest.raises(ValueError, match="shape"):
        GridSpace.from_metric(np.eye(2), (0, 0), (1, 1), (5, 5), free=np.ones((4, 5), bool))


def test_points_outside_or_nan():
    s = GridSpace.plane(np.ones((5, 5), bool))
    with pytest.raises(ValueError, match="outside the chart"):
        s.nearest_vertex([5.5, 1.0])
    with pytest.raises(ValueError, match="finite"):
        s.nearest_vertex([np.nan, 1.0])
    assert not s.is_free([[5.5, 1.0], [np.nan, 0.0]]).any()
    assert s.is_free([4.99, 4.99])[0]


def test_compiled_cell_lookup_matches_the_floor_of_the_chart_coordinates():
    """Cells are found with a compiled pass (``_kernels.cells_of``, after wrapping where the
    chart wraps); it must give ``floor((p - lower) / spacing)`` (the reference below, in
    numpy), with points on the upper boundary in the last cell, and raise outside or for
    NaN."""
    rng = np.random.default_rng(3)
    free = rng.random((37, 23)) < 0.8
    free[0, 0] = True
    s = GridSpace.plane(free, 0.07, origin=(-1.3, 2.1))

    def reference(pts):
        ij = np.floor((pts - s.lower) / s.spacing).astype(np.int64)
        for ax in range(2):
            on_edge = (ij[:, ax] == s.shape[ax]) & (pts[:, ax] <= s.upper[ax] * (1 + 1e-12))
            ij[on_edge, ax] = s.shape[ax] - 1
        assert np.all((ij >= 0) & (ij < np.array(s.shape)))
        return ij

    pts = s.lower + rng.uniform(0, 1, (5000, 2)) * (s.upper - s.lower)
    edges = np.array([[s.upper[0], s.lower[1]], [s.lower[0], s.upper[1]], s.upper, s.lower,
                      [s.upper[0] * (1 + 1e-13), 2.5]])   # on the boundary: the last cells
    pts = np.vstack([pts, edges, s.coords[:50]])
    ref = reference(pts)
    assert np.array_equal(s.cell_of(pts), ref)
    assert np.array_equal(s.nearest_vertex(pts), [s.vertex_of_cell(i, j) for i, j in ref])
    assert np.array_equal(ref[-50:], s.cells[:50])
    for bad in ([[s.upper[0] + 1e-3, 2.5]], [[s.lower[0] - 1e-9, 2.5]], [[0.0, 1e300]], [[-1e300, 3.0]]):
        with pytest.raises(ValueError, match="outside the chart"):
            s.cell_of(bad)
    with pytest.raises(ValueError, match="finite"):
        s.cell_of([[0.0, 3.0], [np.inf, 3.0]])
