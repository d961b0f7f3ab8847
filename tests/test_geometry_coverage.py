"""Coverage functional H and its gradient (eq. 6) against exact answers and finite differences.

Tolerances are the measured size of the grid's own error (stated per test), not fudge: the
grid distance is a polygonal norm, so H and its gradient carry the stencil's error.
"""

import numpy as np
import pytest

from coverage_env.geometry import (
    GridSpace,
    cell_moments,
    coverage_functional,
    coverage_gradient,
    geodesic_voronoi,
)

from geometry_refs import exact_H_const, exact_H_sphere


def test_H_of_one_robot_in_the_unit_square():
    """int_[0,1]^2 |q - c|^2 dq = 1/6; the graph overestimates d by the stencil error.

    Bounds derived from the distance bound |q - c| <= d <= (1 + b) |q - c| + 1.5 h (see
    test_plane_distance_error_is_the_stencil_bound): summed over the vertices with the
    midpoint rule (whose sum of |q - c|^2 is 1/6 - h^2/6),
    1/6 - h^2/6 <= H <= sum ((1 + b) r + 1.5 h)^2 dA, computed below; measured +10.4 % (8)
    and +2.6 % (16), the upper bounds are +17.5 % and +6.6 %.  The ratio to the stencil's
    worst case also pins the error from below: H exceeds the exact value by more than
    a third of b (the mean of the stencil's excess over directions is about half of b).
    """
    for connectivity, b in ((8, 0.0824), (16, 0.0275)):
        n = 200
        h = 1 / n
        s = GridSpace.plane(np.ones((n, n), bool), h, connectivity=connectivity)
        H = coverage_functional(s, geodesic_voronoi(s, [[0.5, 0.5]]))
        r = np.linalg.norm(s.coords - 0.5, axis=1)
        upper = float(np.sum(((1 + b) * r + 1.5 * h) ** 2 * s.volume))
        assert 1 / 6 - h**2 / 6 - 1e-12 <= H <= upper
        assert H > (1 + b / 3) / 6


def test_H_includes_power_offsets_and_density():
    s = GridSpace.plane(np.ones((30, 30), bool), 1 / 30)
    t = geodesic_voronoi(s, [[0.25, 0.5], [0.75, 0.5]], offsets=[-0.01, 0.02])
    phi = 1 + s.coords[:, 0]
    expect = np.sum((t.distance**2 + t.offsets[t.owner]) * phi * s.volume)
    assert coverage_functional(s, t, phi) == pytest.approx(expect, rel=1e-12)
    m = cell_moments(s, t, phi)
    assert m.mass.sum() == pytest.approx(np.sum(phi * s.volume))
    # a grid-shaped density is accepted too
    assert coverage_functional(s, t, s.to_grid(phi)) == pytest.approx(expect, rel=1e-12)


def test_proposition_1_example_3_anisotropic_gradient_direction():
    """eta = diag(1, 4): at w = q + [1, 1] h, grad_w d(q, w) is parallel to [1/2, 2]."""
    s = GridSpace.from_metric([[1, 0], [0, 4]], (0, 0), (1, 1), (100, 100))
    qv = s.nearest_vertex([0.305, 0.305])
    w = s.coords[qv] + 0.3
    phi = np.zeros(s.n_vertices)
    phi[qv] = 1.0  # all the density at q: H = d(q, w)^2 dA
    for direction in ("first_edge", "path_average"):
        t = geodesic_voronoi(s, [w], direction=direction)
        assert t.distance[qv] == pytest.approx(np.sqrt(0.09 + 4 * 0.09), rel=1e-9)
        g = coverage_gradient(s, t, phi)[0]
        expect = np.array([0.5, 2.0])
        cos = g @ expect / np.linalg.norm(g) / np.linalg.norm(expect)
        assert cos == pytest.approx(1.0, abs=1e-12)
        # and its size: dH/dw = 2 d grad d = 2 eta (w - q) dA
        np.testing.assert_allclose(g, 2 * np.array([0.3, 1.2]) * s.volume[qv], rtol=1e-9)


def _relative_error(g, f):
    """max_k |g_k - f_k| / max_k |f_k| (robots near their centroid have tiny gradients)."""
    return np.linalg.norm(g - f, axis=1).max() / np.linalg.norm(f, axis=1).max()


def _central_difference(H, sites, steps):
    """dH/dp_k,a by central differences with per-axis steps, shape (n, 2)."""
    f = np.zeros_like(sites)
    for k in range(sites.shape[0]):
        for a in range(2):
            e = np.zeros_like(sites)
            e[k, a] = steps[a]
            f[k, a] = (H(sites + e) - H(sites - e)) / (2 * steps[a])
    return f


def _smooth_density(space):
    rel = (space.coords - space.lower) / (space.upper - space.lower)
    return 1 + 2 * rel[:, 0] * rel[:, 1]


def _exact_H(space, kind, sites, offsets, phi):
    w = space.volume * phi
    if isinstance(kind, str):  # "sphere"
        return exact_H_sphere(space.coords, w, sites, offsets)
    return exact_H_const(space.coords, w, sites, kind, offsets)


SPACES = {
    "plane8": (lambda: GridSpace.plane(np.ones((120, 120), bool), 1 / 120), np.eye(2)),
    "plane16": (
        lambda: GridSpace.plane(np.ones((120, 120), bool), 1 / 120, connectivity=16),
        np.eye(2),
    ),
    "aniso16": (
        lambda: GridSpace.from_metric([[1, 0], [0, 4]], (0, 0), (1, 1), (120, 120), connectivity=16),
        np.diag([1.0, 4.0]),
    ),
    "patch16": (lambda: GridSpace.sphere_patch(shape=(150, 150)), "sphere"),
}


# measured worst errors over 3 random starts: 7.3 %, 2.3 %, 6.4 %, 5.0 %
@pytest.mark.parametrize("name, tol", [("plane8", 0.10), ("plane16", 0.04), ("aniso16", 0.09), ("patch16", 0.08)])
def test_gradient_of_one_robot_matches_the_exact_derivative(name, tol):
    """One robot (no cell boundaries), smooth density: the gradient vs a central difference
    of H computed with exact distances (closed forms) at 1e-4 of the chart."""
    make, kind = SPACES[name]
    s = make()
    span = s.upper - s.lower
    phi = _smooth_density(s)
    rng = np.random.default_rng(11)
    for _ in range(3):
        sites = s.lower + span * rng.uniform(0.15, 0.85, (1, 2))
        g = coverage_gradient(s, geodesic_voronoi(s, sites), phi)
        f = _central_difference(lambda p: _exact_H(s, kind, p, None, phi), sites, 1e-4 * span)[0]
        assert _relative_error(g, f[None]) < tol
        assert g[0] @ f > 0  # the sign: a wrong sign gives an error of 2


# Each robot's own error |g_k - f_k| against a central difference f_k of H over +-3 cells,
# measured over the three trials: plane16 at most 4.7 % of |f_k| where |f_k| > 0.03, and
# 0.0009 absolute for a robot near its centroid (|f_k| = 0.009: 10 %); aniso16 up to 25 %
# (a robot with |f_k| = 0.44; the others under 6 %), the first-edge bias of a stretched
# stencil (about 9.7 % of the largest robot's gradient, what this test used to bound).
# Bound: rel * |f_k| + floor, with floor an absolute allowance for near-zero gradients.
@pytest.mark.parametrize("name, rel, floor", [("plane16", 0.06, 0.0015), ("aniso16", 0.30, 0.003)])
def test_gradient_matches_finite_difference_of_H(name, rel, floor):
    """Three robots, with and without power offsets: eq. 6 has no boundary terms."""
    make, _ = SPACES[name]
    s = make()
    span = s.upper - s.lower
    phi = _smooth_density(s)
    rng = np.random.default_rng(11)
    for trial in range(3):
        sites = s.lower + span * rng.uniform(0.15, 0.85, (3, 2))
        offsets = -rng.uniform(0, 0.02, 3) * np.prod(span) if trial == 2 else None
        g = coverage_gradient(s, geodesic_voronoi(s, sites, offsets), phi)

        def H(p):
            return coverage_functional(s, geodesic_voronoi(s, p, offsets), phi)

        f = _central_difference(H, sites, 3 * s.spacing)
        err = np.linalg.norm(g - f, axis=1)
        assert np.all(err <= rel * np.linalg.norm(f, axis=1) + floor), (trial, err, f)
        assert np.all(np.sum(g * f, axis=1) > 0), trial  # each robot's sign


def test_gradient_direction_on_the_sphere_patch_with_several_robots():
    """Curved metric, three robots: each gradient within 25 degrees of the exact derivative.

    Known limitation, measured: on a curved chart the first edge of a shortest path is biased
    (no exact ties to average over), so a robot's gradient can be off by up to ~30 % in size
    (e.g. robot at (1.95, 1.46): -0.376 vs -0.175 along x with 16 neighbours), the direction
    much less.  A finer grid does not help (the bias is scale-free); 16 neighbours do.
    """
    make, kind = SPACES["patch16"]
    s = make()
    span = s.upper - s.lower
    phi = np.ones(s.n_vertices)
    rng = np.random.default_rng(3)
    for _ in range(3):
        sites = s.lower + span * rng.uniform(0.15, 0.85, (3, 2))
        g = coverage_gradient(s, geodesic_voronoi(s, sites), phi)
        f = _central_difference(lambda p: _exact_H(s, kind, p, None, phi), sites, 1e-4 * span)
        big = np.linalg.norm(f, axis=1) > 0.2 * np.linalg.norm(f, axis=1).max()
        cos = np.sum(g * f, axis=1) / np.linalg.norm(g, axis=1) / np.linalg.norm(f, axis=1)
        assert np.all(cos[big] > np.cos(np.radians(25)))


def test_density_length_is_checked():
    s = GridSpace.plane(np.ones((10, 10), bool))
    t = geodesic_voronoi(s, [[2.5, 2.5]])
    with pytest.raises(ValueError, match="one value per free vertex"):
        coverage_functional(s, t, np.ones(99))
    with pytest.raises(ValueError, match="non-negative"):
        coverage_gradient(s, t, -np.ones(100))
    with pytest.raises(ValueError, match="finite"):
        coverage_functional(s, t, np.full(100, np.nan))


def test_check_finite_false_skips_the_value_scan_only():
    """``check_finite=False`` gives the same moments for a valid density, lets a NaN through
    unchecked (it is the caller's promise), and still rejects a wrong length."""
    s = GridSpace.plane(np.ones((10, 10), bool))
    t = geodesic_voronoi(s, [[2.5, 2.5], [7.5, 6.5]])
    phi = np.random.default_rng(0).uniform(0.0, 2.0, 100)
    a, b = cell_moments(s, t, phi), cell_moments(s, t, phi, check_finite=False)
    np.testing.assert_array_equal(a.moment, b.moment)
    np.testing.assert_array_equal(a.cost, b.cost)
    phi[3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        cell_moments(s, t, phi)
    assert np.isnan(cell_moments(s, t, phi, check_finite=False).H)
    with pytest.raises(ValueError, match="one value per free vertex"):
        cell_moments(s, t, np.ones(99), check_finite=False)
