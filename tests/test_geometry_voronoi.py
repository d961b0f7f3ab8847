"""geodesic_voronoi: distances against exact answers, exact power cells, directions, errors."""

import numpy as np
import pytest
import scipy.sparse.csgraph as csgraph
from hypothesis import given, settings
from hypothesis import strategies as st

from coverage_env.geometry import GridSpace, geodesic_voronoi
from coverage_env.geometry.voronoi import _seeds, validate_sites

from geometry_refs import great_circle


# ---------------------------------------------------------------- distances vs exact answers
@pytest.mark.parametrize("connectivity, bound", [(8, 0.0824), (16, 0.0275)])
def test_plane_distance_error_is_the_stencil_bound(connectivity, bound):
    """Obstacle-free plane: ``|q - p| <= d_graph <= (1 + b) |q - p| + 1.5 h``.

    ``b`` is the stencil's worst case: 1/cos(22.5 deg) - 1 = 8.24 % for 8 neighbours,
    1/cos(13.28 deg) - 1 = 2.75 % for 16 (half the widest angle between neighbours); the
    ``1.5 h`` term bounds the start from the robot's continuous position (``(2 + b)`` times
    the half-diagonal ``0.71 h`` of a cell).
    """
    n = 200
    h = 1.0 / n
    s = GridSpace.plane(np.ones((n, n), bool), cell_size=h, connectivity=connectivity)
    p = np.array([0.5013, 0.4987])
    t = geodesic_voronoi(s, [p])
    true = np.linalg.norm(s.coords - p, axis=1)
    assert np.all(t.distance >= true - 1e-12)
    assert np.all(t.distance <= (1 + bound) * true + 1.5 * h)
    far = true > 60 * h
    rel = t.distance[far] / true[far] - 1
    assert rel.max() > 0.8 * bound  # the bound is attained: it is a tight statement


# Measured relative errors beyond 0.3 rad (120 x 240 grid), mean / worst:
#   8 neighbours:  3.5 % / 9.7 % from mid-latitude, 3.8 % / 14 % from near a pole
#   16 neighbours: 1.2 % / 4.5 % from mid-latitude, 2.0 % / 10.5 % from near a pole
# (near the poles the chart's cells are 3:1 slivers, so the stencil is far from isotropic).
@pytest.mark.parametrize("connectivity, mean_bound, bound", [(8, 0.045, 0.15), (16, 0.025, 0.11)])
def test_sphere_matches_great_circle_distance(connectivity, mean_bound, bound):
    s = GridSpace.sphere((120, 240), connectivity=connectivity)
    for p in ([1.2, 0.7], [0.3, 4.0], [2.9, 2.0]):  # mid-latitude and near each pole
        t = geodesic_voronoi(s, [p])
        exact = great_circle(s.coords, np.asarray(p)[None])
        # a graph path is a path on the sphere (its edges' midpoint-rule lengths may
        # undershoot their arcs by O(h^3))
        assert np.all(t.distance >= exact * (1 - 2e-3)), p
        far = exact > 0.3
        rel = t.distance[far] / exact[far] - 1
        assert rel.mean() < mean_bound, p
        assert rel.max() < bound, p
        # the antipode region is reached, over a pole where that is shorter
        assert t.distance.max() == pytest.approx(np.pi, rel=bound)


def test_sphere_paths_cross_the_cap():
    """A vertex just past the north pole is near, through the invisible edges."""
    s = GridSpace.sphere((120, 240), cap=0.05)
    p = np.array([0.1, 0.0])
    q = s.nearest_vertex([0.1, np.pi])
    t = geodesic_voronoi(s, [p])
    assert t.distance[q] == pytest.approx(0.2, abs=0.02)  # not ~ the 0.2 rad... through the chart
    assert t.direction[q, 0] < -0.9  # the path leaves towards the pole (decreasing x)


def test_torus_distances_wrap_around():
    R, r = 2.0, 1.0
    s = GridSpace.torus(R, r, (100, 200))
    h = 2 * np.pi / 200
    t = geodesic_voronoi(s, [s.coords[s.vertex_of_cell(0, 1)]])
    # four cells the short way round the seam, along the circle x = x0 (length (R + r cos x0) h each)
    x0 = s.coords[0, 0]
    q = s.vertex_of_cell(0, 197)
    assert t.distance[q] == pytest.approx(4 * h * (R + r * np.cos(x0)), rel=1e-9)
    # half way round the tube (x -> x + pi) the short way, through the x seam
    q = s.vertex_of_cell(50, 1)
    assert t.distance[q] == pytest.approx(np.pi * r, rel=0.03)
    # the point opposite on the inner equator: half round the tube, then half round the
    # inner equator is a path of length pi r + pi (R - r); the geodesic is no longer
    q = s.vertex_of_cell(50, 101)
    assert t.distance[q] <= (np.pi * r + np.pi * (R - r)) * 1.03


# ---------------------------------------------------------------- exact power cells
def _brute_force(space, sites, offsets):
    """Per-robot scipy Dijkstra from the same seeds, then argmin of d^2 + c_k."""
    p = validate_sites(space, sites)
    sv, sk, sd, _, _ = _seeds(space, p, space.nearest_vertex(p), space.metric(p))
    G = space.to_csr()
    D = np.full((len(p), space.n_vertices), np.inf)
    for s in range(len(sv)):
        D[sk[s]] = np.minimum(D[sk[s]], csgraph.dijkstra(G, indices=sv[s]) + sd[s])
    return D, D**2 + np.asarray(offsets)[:, None]


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    nx=st.integers(4, 14),
    ny=st.integers(4, 14),
    n=st.integers(1, 5),
    connectivity=st.sampled_from([8, 16]),
    offsets_kind=st.sampled_from(["random", "integer", "equal"]),
    direction=st.sampled_from(["first_edge", "path_average"]),
)
def test_power_cells_match_brute_force(seed, nx, ny, n, connectivity, offsets_kind, direction):
    """Both sweeps (equal offsets: one label per vertex; else per-robot labels) are exact."""
    rng = np.random.default_rng(seed)
    free = rng.random((nx, ny)) > 0.25
    if free.sum() < n + 1:
        free[:] = True
    s = GridSpace.plane(free, cell_size=1.0, connectivity=connectivity)
    v = rng.choice(s.n_vertices, size=n, replace=False)
    sites = s.coords[v] + rng.uniform(-0.49, 0.49, (n, 2))
    offsets = rng.uniform(-40, 5, n)
    if offsets_kind == "integer":  # provoke exact ties
        offsets = np.round(offsets)
    elif offsets_kind == "equal":
        offsets = np.full(n, offsets[0])
    t = geodesic_voronoi(s, sites, offsets, direction=direction)
    D, P = _brute_force(s, sites, offsets)
    best = P.min(axis=0)
    reach = np.isfinite(best)
    np.testing.assert_array_equal(t.owner >= 0, reach)
    idx = np.flatnonzero(reach)
    own = t.owner[idx]
    # the owner attains the minimum power (up to rounding) ...
    np.testing.assert_allclose(P[own, idx], best[idx], rtol=1e-9, atol=1e-9)
    # ... is the lowest index among the robots that attain it ...
    tied = np.abs(P[:, idx] - best[idx]) <= 1e-9 * np.maximum(1.0, np.abs(best[idx]))
    assert np.all(own == np.argmax(tied, axis=0))
    # ... and its distance is the true geodesic distance
    np.testing.assert_allclose(t.distance[idx], D[own, idx], rtol=1e-9, atol=1e-9)
    assert np.all(np.isinf(t.distance[~reach]))


def test_single_label_power_dijkstra_would_be_wrong_here():
    """A configuration where keying one label per vertex on d^2 + c swallows a cell.

    Robot 1 has a large sensor (c = -R^2) far away; robot 0 sits next to a corridor.  The
    exact answer gives robot 0 the vertices around it; this pins that down.
    """
    free = np.ones((60, 3), bool)
    s = GridSpace.plane(free)
    sites = [[5.5, 1.5], [55.5, 1.5]]
    t = geodesic_voronoi(s, sites, offsets=[0.0, -1500.0])
    # robot 1's power at x is (55.5 - x)^2 - 1500; robot 0's is (x - 5.5)^2.
    x = s.coords[:, 0]
    expect = np.where((x - 5.5) ** 2 <= (55.5 - x) ** 2 - 1500, 0, 1)
    mid_row = s.cells[:, 1] == 1
    np.testing.assert_array_equal(t.owner[mid_row], expect[mid_row])
    assert (t.owner == 0).sum() > 0 and t.owner[s.nearest_vertex([5.5, 1.5])] == 0


def test_ties_go_to_the_lowest_index_and_results_are_deterministic():
    s = GridSpace.plane(np.ones((21, 21), bool))
    sites = [[15.5, 10.5], [5.5, 10.5]]
    t1 = geodesic_voronoi(s, sites)
    t2 = geodesic_voronoi(s, sites)
    mid = s.cells[:, 0] == 10  # equidistant column
    assert np.all(t1.owner[mid] == 0)
    for a in ("owner", "distance", "direction"):
        np.testing.assert_array_equal(getattr(t1, a), getattr(t2, a))


def test_unreachable_vertices():
    free = np.ones((10, 10), bool)
    free[5, :] = False
    s = GridSpace.plane(free)
    t = geodesic_voronoi(s, [[1.5, 1.5]])
    far_side = s.cells[:, 0] > 5
    assert np.all(t.owner[far_side] == -1)
    assert np.all(np.isinf(t.distance[far_side]))
    assert np.all(t.direction[far_side] == 0)
    assert np.all(t.owner[~far_side] == 0)


# ---------------------------------------------------------------- directions
def _angle_error_deg(s, t, p):
    true = s.coords - p
    n = np.linalg.norm(true, axis=1)
    far = n > 10 * s.spacing[0]
    cos = np.sum(true[far] / n[far, None] * t.direction[far], axis=1)
    return np.degrees(np.arccos(np.clip(cos, -1, 1)))


def test_path_average_removes_the_first_edge_bias_on_flat_grids():
    n = 150
    s = GridSpace.plane(np.ones((n, n), bool), cell_size=1.0 / n)
    p = np.array([0.4013, 0.5521])
    avg = _angle_error_deg(s, geodesic_voronoi(s, [p], direction="path_average"), p)
    first = _angle_error_deg(s, geodesic_voronoi(s, [p], direction="first_edge"), p)
    # measured: mean 2.7 / max 6.5 deg averaged vs mean 13.7 / max 40 deg for the first edge
    assert avg.mean() < 4.0 and avg.max() < 10.0
    assert first.mean() > 10.0


def test_directions_are_unit_in_the_robot_metric():
    s = GridSpace.from_metric([[1.0, 0.2], [0.2, 3.0]], (0, 0), (1, 1), (40, 40))
    t = geodesic_voronoi(s, [[0.3, 0.3], [0.7, 0.6]])
    g = t.site_metric[t.owner]
    q = np.einsum("mi,mij,mj->m", t.direction, g, t.direction)
    np.testing.assert_allclose(q, 1.0, atol=1e-12)


def test_path_counts_do_not_overflow_on_large_grids():
    n = 600  # path counts reach binomial(1200, 600) ~ 1e359 here, past float64
    s = GridSpace.plane(np.ones((n, n), bool), cell_size=1.0 / n)
    t = geodesic_voronoi(s, [[0.0005, 0.0005]])
    assert np.all(np.isfinite(t.direction))
    assert np.all(t.coherence > 0)
    far = s.nearest_vertex([0.999, 0.6])
    true = s.coords[far] / np.linalg.norm(s.coords[far])
    assert np.degrees(np.arccos(true @ t.direction[far])) < 7.0  # the flat-grid max error


@pytest.mark.parametrize("offsets", [None, [0.0, -0.02, -0.05]])
def test_sweeps_grow_their_work_arrays_and_give_the_same_answer(offsets):
    """Start from one-entry buckets and a four-label pool: the sweep reports overflow,
    the caller doubles the arrays and reruns until it fits, with the same result."""
    free = np.ones((60, 70), bool)
    free[20:45, 30:34] = False
    s = GridSpace.plane(free, cell_size=1.0 / 60)
    sites = [[0.2, 0.3], [0.8, 0.9], [0.5, 0.1]]
    ref = geodesic_voronoi(s, sites, offsets)
    small = GridSpace.plane(free, cell_size=1.0 / 60)
    geodesic_voronoi(small, sites, offsets)  # builds the scratch arrays
    sc = small._scratch
    sc["bcap"] = 1
    sc["bq"] = np.empty((sc["bq"].shape[0], 1), dtype=np.int32)
    for key in ("ld", "li", "la", "fstack"):
        sc[key] = sc[key][:4].copy()
    t = geodesic_voronoi(small, sites, offsets)
    assert sc["bq"].shape[1] > 1
    if offsets is not None:
        assert sc["ld"].shape[0] > 4
    np.testing.assert_array_equal(t.owner, ref.owner)
    np.testing.assert_array_equal(t.distance, ref.distance)
    np.testing.assert_array_equal(t.direction, ref.direction)


# ---------------------------------------------------------------- input validation
@pytest.mark.parametrize(
    "sites, offsets, message",
    [
        ([[11.0, 1.0]], None, "outside the chart"),
        ([[2.5, 2.5]], None, "obstacle"),
        ([[np.nan, 1.0]], None, "not finite"),
        ([[1.5, 1.5], [1.5, 1.5]], None, "duplicate"),
        ([[1.5, 1.5, 0.0]], None, "shape"),
        (np.zeros((0, 2)), None, "shape"),
        ([[1.5, 1.5]], [0.0, 1.0], "one value per robot"),
        ([[1.5, 1.5]], [np.inf], "finite"),
    ],
)
def test_bad_sites_and_offsets_are_clear_errors(sites, offsets, message):
    free = np.ones((10, 10), bool)
    free[2, 2] = False
    s = GridSpace.plane(free)
    with pytest.raises(ValueError, match=message):
        geodesic_voronoi(s, sites, offsets)
