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
from coverage_env.geometry.lloyd import move_robots

from coverage_env.geometry.topology import euler_characteristic

from geometry_refs import great_circle, pairwise_angles_deg


def _cell_centroids(space, tess):
    w = space.volume
    return np.array(
        [np.average(space.coords[tess.owner == k], axis=0, weights=w[tess.owner == k]) for k in range(tess.n_robots)]
    )


@pytest.mark.parametrize("n_robots", [4, 9])
@pytest.mark.parametrize("direction", ["path_average", "first_edge"])
def test_unit_square_converges_to_a_centroidal_voronoi_configuration(n_robots, direction):
    n = 100
    s = GridSpace.plane(np.ones((n, n), bool), cell_size=1 / n)
    start = np.random.default_rng(n_robots).uniform(0.05, 0.95, (n_robots, 2))
    res = lloyd(s, start, direction=direction)
    assert res.converged
    assert res.iterations < 200
    assert np.all(np.diff(res.H) < 0)  # strictly decreasing: no cycling
    err_cells = np.linalg.norm(_cell_centroids(s, res.tessellation) - res.positions, axis=1) * n
    assert err_cells.max() < 1.0  # measured <= 0.55 cells
    # the straight-line centroids agree in a convex domain
    c = euclidean_lloyd_step(s, res.positions)
    assert np.linalg.norm(c - res.positions, axis=1).max() * n < 1.5


def test_lloyd_stops_and_reports_why():
    s = GridSpace.plane(np.ones((40, 40), bool), cell_size=1 / 40)
    res = lloyd(s, [[0.2, 0.2], [0.3, 0.8]], steps=2, polish=False)
    assert not res.converged and res.reason == "max_steps" and res.iterations == 2
    assert res.trajectory.shape == (len(res.H), 2, 2)
    done = lloyd(s, res.positions, steps=500)
    assert done.converged and done.reason in ("tolerance", "stalled")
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
    assert res.converged and res_flat.converged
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
    assert res.converged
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
    four seeded starts at least one converged configuration has such a cell (measured:
    two of the four)."""
    shape = (100, 200)
    x = (np.arange(shape[0]) + 0.5) * 2 * np.pi / shape[0]
    y = (np.arange(shape[1]) + 0.5) * 2 * np.pi / shape[1]
    X, Y = np.meshgrid(x, y, indexing="ij")
    dx = (X + np.pi) % (2 * np.pi) - np.pi
    free = ~(dx**2 + (Y - np.pi) ** 2 < 0.5**2)
    s = GridSpace.torus(2.0, 1.0, shape, free=free)
    chis = []
    for seed in range(4):
        start = s.coords[np.random.default_rng(seed).choice(s.n_vertices, 5, replace=False)]
        res = lloyd(s, start, polish=False)
        assert res.converged
        assert s.is_free(res.positions).all()
        grid = s.to_grid(res.tessellation.owner, fill=-1)
        chis.append([euler_characteristic(grid == k, periodic=(True, True)) for k in range(5)])
    chis = np.array(chis)
    assert np.all(chis <= 1)
    assert (chis != 1).any()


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
    assert geo.converged
    assert s.is_free(geo.trajectory.reshape(-1, 2)).all()  # every robot in free space, always
    # the straight-line centroid fell inside the obstacle, and a robot ended against it
    assert (~euc.centroid_free).any()
    assert euc.blocked[-1].any()
    H_geo = geo.H[-1]
    H_euc = coverage_functional(s, geodesic_voronoi(s, euc.positions))
    assert H_geo < 0.7 * H_euc  # measured 604 vs 1167
