"""The generalised Lloyd controller: centroidal configurations on every chart of the paper.

Reference values are exact (closed forms, fine quadrature and a scipy minimiser), never
pasted; tolerances are stated in grid cells.
"""

import numpy as np
import pytest
from scipy.optimize import minimize

from coverage_env.geometry import (
    GridSpace,
    euclidean_lloyd,
    euclidean_lloyd_step,
    geodesic_voronoi,
    coverage_functional,
    lloyd,
)
from coverage_env.geometry.lloyd import lloyd_velocity, move_robots

from coverage_env.geometry.topology import euler_characteristic

from geometry_refs import exact_H_const, great_circle, pairwise_angles_deg


def _euclidean_centroids(space, positions):
    """Centroids of the straight-line Voronoi cells of ``positions`` (nearest robot by
    Euclidean distance over the vertices): the exact cells of a convex flat domain, not
    the package's tessellation."""
    d2 = ((space.coords[None] - positions[:, None]) ** 2).sum(-1)
    own = np.argmin(d2, axis=0)
    w = space.volume
    return np.array([np.average(space.coords[own == k], axis=0, weights=w[own == k])
                     for k in range(len(positions))])


def _pre_polish(res):
    """Positions where the gradient iteration stopped (before the one-cell local search)."""
    return res.trajectory[len(res.trajectory) - 1 - res.polish_moves]


def _assert_stopped_at_a_critical_point(space, res, cells=1.0, direction=None):
    """It stopped by itself (tolerance or stall, not the step budget), and where it stopped
    the mass-normalised step -- the metric distance to the cell's centroid -- is under
    ``cells`` grid edges: a stall far from the centroids would mean a wrong gradient."""
    assert res.reason in ("tolerance", "stalled"), res.reason
    p = _pre_polish(res)
    t = geodesic_voronoi(space, p, res.tessellation.offsets, direction=direction)
    u = lloyd_velocity(space, t)
    step = np.sqrt(np.einsum("ki,kij,kj->k", u, t.site_metric, u)).max()
    edge = float(np.median(space.costs[:, :4][np.isfinite(space.costs[:, :4])]))
    assert step < cells * edge, (res.reason, step / edge)


@pytest.mark.parametrize("n_robots", [4, 9])
@pytest.mark.parametrize("direction", ["path_average", "first_edge"])
def test_unit_square_converges_to_a_centroidal_voronoi_configuration(n_robots, direction):
    n = 100
    h = 1 / n
    s = GridSpace.plane(np.ones((n, n), bool), cell_size=h)
    start = np.random.default_rng(n_robots).uniform(0.05, 0.95, (n_robots, 2))
    res = lloyd(s, start, direction=direction)
    assert res.iterations < 200
    # why it stopped: for 4 robots every step fell below tol (a tenth of a cell); 9 robots
    # stall (no halved step lowers H) -- then the mass-normalised step is still short,
    # under one cell (measured 0.52 / 0.38 cells), not a wrong gradient far from the centroids
    u = lloyd_velocity(s, geodesic_voronoi(s, _pre_polish(res), direction=direction))
    step = np.linalg.norm(u, axis=1).max()
    if n_robots == 4:
        assert res.reason == "tolerance" and step < 0.1 * h
    else:
        assert res.reason == "stalled" and step < 1.0 * h
    # H as recorded is H re-evaluated at the recorded positions, and it went down each step
    H = [coverage_functional(s, geodesic_voronoi(s, p, direction=direction)) for p in res.trajectory]
    np.testing.assert_allclose(H, res.H, rtol=1e-12)
    assert np.all(np.diff(H) < 0)
    # the final configuration is the square CVT (2 x 2 or 3 x 3 squares of side a): with
    # exact distances over the vertices, H = n_robots * a^4 / 6 - h^2 / 6 (the midpoint
    # rule's deficit, 2 * h^2 / 12 per unit area), plus at most sum_k m_k delta_k^2 <= h^2
    # for robots within delta_k <= h of their squares' centres (H is quadratic about a CVT)
    H_opt = n_robots * (1 / np.sqrt(n_robots)) ** 4 / 6 - h**2 / 6
    H_end = exact_H_const(s.coords, s.volume, res.positions, np.eye(2))
    assert H_opt - 1e-12 <= H_end <= H_opt + h**2
    assert H_end < exact_H_const(s.coords, s.volume, start, np.eye(2))
    # every robot within 1 cell of the centroid of its exact (straight-line) cell
    err_cells = np.linalg.norm(_euclidean_centroids(s, res.positions) - res.positions, axis=1) / h
    assert err_cells.max() < 1.0  # measured <= 0.29 cells
    # the straight-line centroids of the package's step agree in a convex domain
    c = euclidean_lloyd_step(s, res.positions)
    assert np.linalg.norm(c - res.positions, axis=1).max() / h < 1.5


def test_lloyd_stops_and_reports_why():
    s = GridSpace.plane(np.ones((40, 40), bool), cell_size=1 / 40)
    res = lloyd(s, [[0.2, 0.2], [0.3, 0.8]], steps=2, polish=False)
    assert not res.converged and res.reason == "max_steps" and res.iterations == 2
    assert res.trajectory.shape == (len(res.H), 2, 2) and len(res.H) == 3  # both steps taken
    done = lloyd(s, res.positions, steps=500, polish=False)
    # it stops by itself, well before the step budget, with the mass-normalised step (the
    # distance to the cell centroid) under a cell: measured "stalled" at 0.14 cells
    u = lloyd_velocity(s, geodesic_voronoi(s, done.positions))
    assert done.reason in ("tolerance", "stalled") and done.iterations < 100
    assert np.linalg.norm(u, axis=1).max() < 1 / 40
    with pytest.raises(ValueError, match="gain"):
        lloyd(s, [[0.2, 0.2]], gain=-1)


def test_robots_never_step_into_obstacles():
    free = np.ones((40, 40), bool)
    free[20:, 10:30] = False
    s = GridSpace.plane(free, 1.0)
    p = np.array([[19.5, 20.0]])
    out = move_robots(s, p, np.array([[15.0, 0.0]]))
    assert s.is_free(out).all() and out[0, 0] < 20.0


# ------------------------------------------------------------------ sphere patch (Fig. 5)
LO, HI = np.pi / 16, 3 * np.pi / 4


def _exact_half_patch_centroid():
    """The point minimising int d_gc(q, p)^2 dA over the half patch y < (LO + HI) / 2."""
    m = 400
    xs = LO + (np.arange(m) + 0.5) * (HI - LO) / m
    ys = LO + (np.arange(m // 2) + 0.5) * (HI - LO) / m
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    q = np.stack([X, Y], -1).reshape(-1, 2)
    dA = (np.sin(X) * ((HI - LO) / m) ** 2).ravel()
    res = minimize(lambda p: np.sum(great_circle(q, p[None]) ** 2 * dA), [1.3, 0.8], method="Nelder-Mead",
                   options=dict(xatol=1e-7, fatol=1e-12))
    return res.x, dA.sum()


def _great_circle_cell_areas(sites, m=1200):
    xs = LO + (np.arange(m) + 0.5) * (HI - LO) / m
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    q = np.stack([X, Y], -1)
    d = np.stack([great_circle(q, s) for s in sites])
    dA = np.sin(X) * ((HI - LO) / m) ** 2
    own = d.argmin(axis=0)
    return np.array([dA[own == k].sum() for k in range(len(sites))])


def test_sphere_patch_symmetric_split_sits_nearer_the_equator(capsys):
    """Fig. 5: two robots split the patch by longitude; with true surface area their
    centroids sit nearer the equator than a flat-chart computation puts them."""
    shape = (150, 150)
    curved = GridSpace.sphere_patch(shape=shape)
    flat = GridSpace.from_metric(np.eye(2), (LO, LO), (HI, HI), shape)
    start = [[0.42, 0.40], [0.42, 0.50]]
    res = lloyd(curved, start)
    res_flat = lloyd(flat, start)
    _assert_stopped_at_a_critical_point(curved, res)
    _assert_stopped_at_a_critical_point(flat, res_flat)
    t = res.tessellation
    true_area = np.bincount(t.owner, weights=curved.volume, minlength=2)
    chart_area = np.bincount(t.owner, minlength=2) * np.prod(curved.spacing)
    exact_p, exact_half_area = _exact_half_patch_centroid()
    ref_area = _great_circle_cell_areas(res.positions)
    with capsys.disabled():
        print(f"\n  Fig. 5 symmetric split: robots {np.round(res.positions, 3).tolist()}, "
              f"flat-chart robots {np.round(res_flat.positions, 3).tolist()}, exact x* = {exact_p[0]:.3f}\n"
              f"  true areas {np.round(true_area, 4).tolist()} (great-circle cells {np.round(ref_area, 4).tolist()}, "
              f"exact half {exact_half_area:.4f}), chart areas {np.round(chart_area, 4).tolist()}")
    # nearer the equator than the flat chart puts them
    assert np.all(np.abs(res.positions[:, 0] - np.pi / 2) < np.abs(res_flat.positions[:, 0] - np.pi / 2))
    # at the exact centroid of the half patch (by symmetry for the second robot), within 3.5 cells
    h = curved.spacing[0]
    assert abs(res.positions[0, 0] - exact_p[0]) < 3.5 * h
    assert abs(res.positions[1, 0] - exact_p[0]) < 3.5 * h
    assert abs(res.positions[0, 1] - exact_p[1]) < 3.5 * h
    assert abs(res.positions[1, 1] - (LO + HI - exact_p[1])) < 3.5 * h
    # equal true areas (the symmetric split), matching the exact great-circle cells
    np.testing.assert_allclose(true_area, exact_half_area, rtol=0.02)
    np.testing.assert_allclose(true_area, ref_area, rtol=0.02)


def test_sphere_patch_latitude_split_is_another_stable_configuration():
    """From a diagonal start the robots split by latitude: unequal chart areas, and
    (not equal, but nearly) true areas that match the exact great-circle cells."""
    s = GridSpace.sphere_patch(shape=(150, 150))
    res = lloyd(s, [[0.42, 0.45], [0.45, 0.42]])
    t = res.tessellation
    true_area = np.bincount(t.owner, weights=s.volume, minlength=2)
    chart_area = np.bincount(t.owner, minlength=2) * np.prod(s.spacing)
    np.testing.assert_allclose(true_area, _great_circle_cell_areas(res.positions), rtol=0.02)
    assert abs(res.positions[0, 0] - res.positions[1, 0]) > 0.5  # split by latitude
    assert chart_area.max() / chart_area.min() > 1.2
    # lower H than the symmetric split: the patch has more than one stable configuration
    sym = lloyd(s, [[0.42, 0.40], [0.42, 0.50]])
    assert res.H[-1] < sym.H[-1]


# ------------------------------------------------------------------ whole sphere (Fig. 6)
START4 = np.array([[1.0, 0.5], [1.3, 1.0], [1.8, 0.7], [1.5, 1.6]])
TETRA = np.degrees(np.arccos(-1 / 3))  # 109.47


def test_whole_sphere_four_robots_form_a_regular_tetrahedron():
    s = GridSpace.sphere((150, 300))  # defaults: 16 neighbours, path-averaged directions
    res = lloyd(s, START4)
    _assert_stopped_at_a_critical_point(s, res)
    angles = pairwise_angles_deg(res.positions)
    assert np.abs(angles - TETRA).max() < 1.5  # measured 0.6 deg


def test_known_trap_first_edge_bias_squashes_the_tetrahedron():
    """The pure gradient flow (no final local search): with 8 neighbours the quantised first
    edge settles the robots into a squashed tetrahedron (about 98 and 116 degrees); with
    16 neighbours the same flow stays near the regular one."""
    s8 = GridSpace.sphere((150, 300), connectivity=8, direction="first_edge")
    a8 = pairwise_angles_deg(lloyd(s8, START4, polish=False).positions)
    assert np.abs(a8 - TETRA).max() > 8.0  # measured 10.7 deg
    s16 = GridSpace.sphere((150, 300))
    a16 = pairwise_angles_deg(lloyd(s16, START4, polish=False, steps=500).positions)
    assert np.abs(a16 - TETRA).max() < 4.0  # measured 3.3 deg (1.8 with 300 x 600)


# ------------------------------------------------------------------ torus (Fig. 7)
def test_torus_with_an_obstacle_has_a_cell_that_is_not_simply_connected():
    """5 robots on a torus with a disc obstacle on the outer equator.  A cell that wraps
    around the tube or surrounds the obstacle has Euler characteristic 0, a disc 1; over
    four seeded starts at least one converged configuration has a cell that is a band
    round the tube (measured: seeds 0 and 1): non-empty, holding its robot, with a whole
    meridian circle (a column of the chart, all x) inside it -- a closed loop round the
    tube that no disc contains.  The runs are deterministic (a rerun is identical)."""
    shape = (100, 200)
    x = (np.arange(shape[0]) + 0.5) * 2 * np.pi / shape[0]
    y = (np.arange(shape[1]) + 0.5) * 2 * np.pi / shape[1]
    X, Y = np.meshgrid(x, y, indexing="ij")
    dx = (X + np.pi) % (2 * np.pi) - np.pi
    free = ~(dx**2 + (Y - np.pi) ** 2 < 0.5**2)
    s = GridSpace.torus(2.0, 1.0, shape, free=free)
    bands = []
    for seed in range(4):
        start = s.coords[np.random.default_rng(seed).choice(s.n_vertices, 5, replace=False)]
        res = lloyd(s, start, polish=False)
        _assert_stopped_at_a_critical_point(s, res)
        grid = s.to_grid(res.tessellation.owner, fill=-1)
        for k in range(5):
            cell = grid == k
            assert cell.sum() > 0.05 * s.n_vertices  # a real cell (measured >= 2350 of 39,000)
            assert res.tessellation.owner[s.nearest_vertex(res.positions[k])] == k
            chi = euler_characteristic(cell, periodic=(True, True))
            assert chi in (0, 1), (seed, k, chi)
            wraps_tube = bool(cell.all(axis=0).any())
            if chi == 0:
                assert wraps_tube, (seed, k)  # here chi = 0 means: a band round the tube
                bands.append((seed, k))
            else:
                assert not wraps_tube
        if seed == 0:
            again = lloyd(s, start, polish=False)
            np.testing.assert_array_equal(again.positions, res.positions)
            np.testing.assert_array_equal(again.tessellation.owner, res.tessellation.owner)
    assert bands, "no seed gave a band round the tube"


# ------------------------------------------------------------------ L-shaped obstacle (Fig. 4)
@pytest.fixture(scope="module")
def lshape():
    from coverage_env.maps import load_map

    m = load_map("lshape")
    return GridSpace.plane(m.free, cell_size=m.resolution, origin=m.origin[:2])


def test_lshape_geodesic_lloyd_converges_where_the_euclidean_one_fails(lshape):
    s = lshape
    start = np.array([[1.0, 9.0], [2.0, 8.5], [1.5, 8.0]])
    geo = lloyd(s, start)
    euc = euclidean_lloyd(s, start)
    _assert_stopped_at_a_critical_point(s, geo)
    # every robot in free space all the way: the straight chart segment of each accepted
    # step (steps reach 6 m here) sampled at half a cell, not only the accepted end points
    T = geo.trajectory
    n_sub = int(np.ceil(np.linalg.norm(np.diff(T, axis=0), axis=2).max() / (0.5 * s.spacing[0]))) + 1
    t = np.linspace(0.0, 1.0, n_sub)[:, None, None, None]
    assert s.is_free((T[:-1] + t * (T[1:] - T[:-1])).reshape(-1, 2)).all()
    # the straight-line centroid fell inside the obstacle, and a robot ended against it
    assert (~euc.centroid_free).any()
    assert euc.blocked[-1].any()
    H_geo = geo.H[-1]
    H_euc = coverage_functional(s, geodesic_voronoi(s, euc.positions))
    assert H_geo < 0.7 * H_euc  # measured 604 vs 1167
