"""GridSpace.reweighted: a per-cell isotropic weight and blocked cells on an existing space.

References built here, independently of the view:
- ``GridSpace.from_metric`` with the metric ``zeta(x) * eta(x)``, ``zeta`` interpolated
  bilinearly from the cell centres by scipy's ``RegularGridInterpolator`` (the view's
  definition), so distances, owners and gradients must agree to rounding;
- a weighted graph assembled in the test from the grid (no code of the package) and
  ``scipy.sparse.csgraph.dijkstra``; with robots at cell centres the tessellation's
  distances are exactly graph distances from the robots' vertices.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from coverage_env.geometry import (
    GridSpace,
    cell_moments,
    coverage_functional,
    coverage_gradient,
    geodesic_voronoi,
)

# rounding: both sides sum a few hundred edge costs of relative error ~1e-16 each
RTOL = 1e-9


def _office_like(nx=60, ny=50, seed=0):
    rng = np.random.default_rng(seed)
    free = np.ones((nx, ny), bool)
    free[20:23, 5:40] = False          # a wall with a gap
    free[40:55, 30:33] = False
    free[rng.integers(0, nx, 15), rng.integers(0, ny, 15)] = False  # clutter
    return free


def _bilinear_metric(zeta_grid, lower, spacing, base=None):
    """metric(points) = zeta_bilinear(points) * base(points) (base: identity)."""
    nx, ny = zeta_grid.shape
    xs = lower[0] + (np.arange(nx) + 0.5) * spacing[0]
    ys = lower[1] + (np.arange(ny) + 0.5) * spacing[1]
    interp = RegularGridInterpolator((xs, ys), zeta_grid, method="linear", bounds_error=False, fill_value=None)

    def metric(p):
        z = interp(p)
        g = np.zeros((p.shape[0], 2, 2)) if base is None else base(p)
        if base is None:
            g[:, 0, 0] = g[:, 1, 1] = 1.0
        return z[:, None, None] * g

    return metric


def _random_zeta(shape, lo, hi, seed):
    rng = np.random.default_rng(seed)
    return np.exp(rng.uniform(np.log(lo), np.log(hi), shape))


@pytest.mark.parametrize("connectivity", [8, 16])
def test_view_matches_from_metric(connectivity):
    free = _office_like()
    h = 0.05
    base = GridSpace.plane(free, h, origin=(1.0, -2.0), connectivity=connectivity)
    zeta = _random_zeta(free.shape, 1e-2, 1.0, seed=connectivity)
    view = base.reweighted(zeta)
    ref = GridSpace.from_metric(
        _bilinear_metric(zeta, base.lower, base.spacing), base.lower, base.upper, free.shape, free,
        connectivity=connectivity,
    )
    # the same graph: edge costs to rounding, absent edges alike
    c_view, c_ref = view.costs, ref.costs
    assert np.array_equal(np.isfinite(c_view), np.isfinite(c_ref))
    fin = np.isfinite(c_ref)
    np.testing.assert_allclose(c_view[fin], c_ref[fin], rtol=1e-12)
    sites = np.array([[1.33, -1.71], [2.91, -0.62], [1.52, -0.13], [3.77, -1.9]])
    for offsets in (None, [0.0, -0.02, -0.05, 0.0]):
        tv = geodesic_voronoi(view, sites, offsets)
        tr = geodesic_voronoi(ref, sites, offsets)
        np.testing.assert_allclose(tv.distance, tr.distance, rtol=RTOL)
        np.testing.assert_allclose(tv.site_metric, tr.site_metric, rtol=1e-12)
        # owners agree wherever the power gap between the two best robots is not a tie
        assert np.mean(tv.owner == tr.owner) > 0.999
        # H integrates phi against the floor's own area (zeta shapes distances only), so
        # the reference tessellation is summed with the view's area element
        np.testing.assert_allclose(view.volume, base.volume)
        np.testing.assert_allclose(coverage_functional(view, tv), coverage_functional(view, tr), rtol=RTOL)
        by_hand = np.sum((tv.distance ** 2 + np.asarray(offsets or [0] * 4)[tv.owner]) * h * h)
        np.testing.assert_allclose(coverage_functional(view, tv), by_hand, rtol=RTOL)
        np.testing.assert_allclose(coverage_gradient(view, tv), coverage_gradient(view, tr), rtol=1e-6, atol=1e-12)


def _reference_graph(free, blocked, zeta, h, connectivity):
    """Weighted grid graph built cell by cell: edge (i,j)->(i+di,j+dj) exists when both
    ends and the cells its segment crosses are free and unblocked; it costs
    |e| * sqrt(mean zeta of the cells round its midpoint)."""
    nx, ny = free.shape
    ok = free & ~blocked
    index = -np.ones(free.shape, int)
    index[free] = np.arange(free.sum())
    offs = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)]
    if connectivity == 16:
        offs += [(2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1)]
    rows, cols, vals = [], [], []
    for i in range(nx):
        for j in range(ny):
            if not ok[i, j]:
                continue
            for di, dj in offs:
                ti, tj = i + di, j + dj
                if not (0 <= ti < nx and 0 <= tj < ny and ok[ti, tj]):
                    continue
                if abs(di) + abs(dj) == 1:
                    mids = [(i, j), (ti, tj)]
                elif abs(di) == 1 and abs(dj) == 1:
                    mids = [(i, j), (ti, tj), (i + di, j), (i, j + dj)]
                elif abs(di) == 2:   # a knight move crosses two cells
                    mids = [(i + di // 2, j), (i + di // 2, j + dj)]
                else:
                    mids = [(i, j + dj // 2), (i + di, j + dj // 2)]
                if not all(ok[a, b] for a, b in mids):
                    continue
                length = h * np.hypot(di, dj)
                rows.append(index[i, j])
                cols.append(index[ti, tj])
                vals.append(length * np.sqrt(np.mean([zeta[a, b] for a, b in mids])))
    n = int(free.sum())
    return csr_matrix((vals, (rows, cols)), shape=(n, n))


@pytest.mark.parametrize("connectivity,zrange", [(8, (1e-2, 1.0)), (16, (1e-2, 1.0)), (8, (1e-6, 1.0))])
def test_view_matches_independent_dijkstra_with_blocked_cells(connectivity, zrange):
    free = _office_like(40, 36, seed=3)
    rng = np.random.default_rng(7)
    blocked = np.zeros(free.shape, bool)
    blocked[rng.integers(0, 40, 60), rng.integers(0, 36, 60)] = True
    blocked[10:12, 0:30] = True  # a believed wall
    zeta = _random_zeta(free.shape, *zrange, seed=11)
    h = 0.1
    base = GridSpace.plane(free, h, connectivity=connectivity)
    view = base.reweighted(zeta, blocked)
    cells = np.array([[3, 3], [30, 5], [25, 28], [35, 33]])
    assert np.all(free[cells[:, 0], cells[:, 1]] & ~blocked[cells[:, 0], cells[:, 1]])
    sites = (cells + 0.5) * h                         # at cell centres: exact graph distances
    t = geodesic_voronoi(view, sites)
    graph = _reference_graph(free, blocked, zeta, h, connectivity)
    src = [base.vertex_of_cell(i, j) for i, j in cells]
    d_all = dijkstra(graph, indices=src)
    d_ref = d_all.min(axis=0)
    fin = np.isfinite(d_ref)
    assert np.array_equal(np.isfinite(t.distance), fin)
    np.testing.assert_allclose(t.distance[fin], d_ref[fin], rtol=RTOL)
    # owners: the nearest robot, lowest index on (rounding-level) ties
    srt = np.sort(d_all[:, fin], axis=0)
    clear = srt[1] - srt[0] > 1e-9 * srt[0]
    own_ref = np.argmin(d_all[:, fin], axis=0)
    assert np.array_equal(t.owner[fin][clear], own_ref[clear])
    # blocked vertices are isolated
    bv = blocked[free]
    assert np.all(t.owner[bv] == -1) and np.all(np.isinf(t.distance[bv]))
    assert np.all(t.owner[~fin] == -1)
    # power cells on the same view against the brute force argmin of d^2 + c
    c = np.array([0.0, -0.3, -0.05, -0.6]) * (zrange[0] ** 0.5)
    tp = geodesic_voronoi(view, sites, offsets=c)
    pw = d_all ** 2 + c[:, None]
    own_p = np.argmin(pw[:, fin], axis=0)
    srt = np.sort(pw[:, fin], axis=0)
    clear = srt[1] - srt[0] > 1e-9 * np.abs(srt[0]).clip(1e-12)
    assert np.array_equal(tp.owner[fin][clear], own_p[clear])
    np.testing.assert_allclose(tp.distance[fin], d_all[tp.owner[fin], np.flatnonzero(fin)], rtol=RTOL)


def test_diagonal_never_cuts_a_blocked_corner():
    free = np.ones((3, 3), bool)
    blocked = np.zeros((3, 3), bool)
    blocked[1, 0] = blocked[0, 1] = True   # both cells beside the (0,0)-(1,1) diagonal
    space = GridSpace.plane(free, 1.0).reweighted(blocked=blocked)
    t = geodesic_voronoi(space, [[0.5, 0.5]])
    assert t.owner[space.vertex_of_cell(1, 1)] == -1     # sealed in its corner
    blocked[0, 1] = False                                # one side open: around, not across
    space = GridSpace.plane(free, 1.0).reweighted(blocked=blocked)
    t = geodesic_voronoi(space, [[0.5, 0.5]])
    v = space.vertex_of_cell(1, 1)
    assert t.owner[v] == 0
    # (0,0) -> (0,1) -> (1,1) is 2, the blocked corner forbids the diagonal's sqrt 2
    assert t.distance[v] == pytest.approx(2.0, rel=1e-12)


def test_blocked_site_is_an_error_and_view_is_free_excludes_blocked():
    free = np.ones((10, 10), bool)
    blocked = np.zeros((10, 10), bool)
    blocked[4, 4] = True
    view = GridSpace.plane(free, 1.0).reweighted(blocked=blocked)
    with pytest.raises(ValueError, match="blocked"):
        geodesic_voronoi(view, [[4.5, 4.5]])
    assert view.is_free([[4.5, 4.5], [5.5, 4.5]]).tolist() == [False, True]


def test_unit_weight_view_is_the_base():
    free = _office_like()
    base = GridSpace.plane(free, 0.05)
    sites = [[0.33, 0.21], [2.1, 1.9], [1.4, 0.4]]
    for direction in ("first_edge", "path_average"):
        tb = geodesic_voronoi(base, sites, direction=direction)
        tv = geodesic_voronoi(base.reweighted(), sites, direction=direction)
        np.testing.assert_allclose(tv.distance, tb.distance, rtol=1e-12)
        assert np.array_equal(tv.owner, tb.owner)
        np.testing.assert_allclose(tv.direction, tb.direction, atol=1e-12)


def test_periodic_view_matches_from_metric_on_the_torus():
    R, r, shape = 2.0, 1.0, (40, 60)
    base = GridSpace.torus(R, r, shape)
    zeta = _random_zeta(shape, 0.05, 1.0, seed=5)
    span = 2 * np.pi / np.array(shape)

    def metric(p):
        # periodic bilinear interpolation from cell centres, by hand (wraps both axes)
        rel = np.mod(p, 2 * np.pi) / span - 0.5
        i0 = np.floor(rel).astype(int)
        f = rel - i0
        z = np.zeros(p.shape[0])
        for a in (0, 1):
            for b in (0, 1):
                w = (f[:, 0] if a else 1 - f[:, 0]) * (f[:, 1] if b else 1 - f[:, 1])
                z += w * zeta[(i0[:, 0] + a) % shape[0], (i0[:, 1] + b) % shape[1]]
        g = np.zeros((p.shape[0], 2, 2))
        g[:, 0, 0] = r * r * z
        g[:, 1, 1] = (R + r * np.cos(p[:, 0])) ** 2 * z
        return g

    ref = GridSpace.from_metric(metric, (0, 0), (2 * np.pi, 2 * np.pi), shape, periodic=(True, True),
                                connectivity=16)
    view = base.reweighted(zeta)
    fin = np.isfinite(ref.costs)
    np.testing.assert_allclose(view.costs[fin], ref.costs[fin], rtol=1e-12)
    sites = [[0.1, 0.2], [3.0, 6.1], [5.9, 3.3]]           # two of them next to the seams
    tv, tr = geodesic_voronoi(view, sites), geodesic_voronoi(ref, sites)
    np.testing.assert_allclose(tv.distance, tr.distance, rtol=RTOL)


def test_lloyd_runs_on_a_view():
    from coverage_env.geometry import lloyd

    free = np.ones((40, 40), bool)
    zeta = np.ones((40, 40))
    zeta[:, 20:] = 0.1
    view = GridSpace.plane(free, 0.05).reweighted(zeta)
    res = lloyd(view, [[0.3, 0.3], [1.5, 1.5], [0.4, 1.6]], steps=40, polish=False)
    t = geodesic_voronoi(view, res.positions)
    # re-evaluated at the final positions: lower than at the start
    assert coverage_functional(view, t) < res.H[0]
    assert cell_moments(view, t).mass.sum() == pytest.approx(view.volume.sum())


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"zeta": np.ones((5, 5))}, "zeta has shape"),
        ({"zeta": np.full((10, 10), np.nan)}, "finite"),
        ({"zeta": -np.ones((10, 10))}, "positive"),
        ({"zeta": np.zeros((10, 10))}, "positive"),
        ({"blocked": np.zeros((10, 10))}, "boolean"),
        ({"blocked": np.zeros(7, bool)}, "blocked has shape"),
    ],
)
def test_bad_weights_are_errors(kwargs, match):
    space = GridSpace.plane(np.ones((10, 10), bool), 1.0)
    with pytest.raises(ValueError, match=match):
        space.reweighted(**kwargs)


def test_scratch_rows_only_grow():
    free = _office_like()
    base = GridSpace.plane(free, 0.05)
    sites = [[0.33, 0.21], [2.1, 1.9]]
    geodesic_voronoi(base.reweighted(_random_zeta(free.shape, 1e-6, 1.0, 0)), sites)
    bq = base._scratch["bq"]
    geodesic_voronoi(base.reweighted(_random_zeta(free.shape, 0.5, 1.0, 1)), sites)  # fewer buckets
    assert base._scratch["bq"] is bq


def _band_field(n, h, seed):
    """Eq. 10's zeta for a belief explored on the left (e ~ 0), unexplored on the right
    (ln 2), with a partly observed band between whose entropy varies cell by cell (+-20 %)."""
    rng = np.random.default_rng(seed)
    x = (np.arange(n) + 0.5) * h
    X, _ = np.meshgrid(x, x, indexing="ij")
    e = np.clip((X - 2.0) / 2.0, 0, 1) * np.log(2) * rng.uniform(0.6, 1.0, (n, n))
    return np.where(e < 0.1, 0.01, e)


def _per_robot_errors(space, sites, phi, step):
    t = geodesic_voronoi(space, sites)
    g = coverage_gradient(space, t, phi)
    out = []
    for k in range(len(sites)):
        f = np.zeros(2)
        for a in range(2):
            e = np.zeros_like(sites)
            e[k, a] = step
            f[a] = (coverage_functional(space, geodesic_voronoi(space, sites + e), phi)
                    - coverage_functional(space, geodesic_voronoi(space, sites - e), phi)) / (2 * step)
        size = np.linalg.norm(g[k] - f) / np.linalg.norm(f)
        angle = np.degrees(np.arccos(np.clip(g[k] @ f / np.linalg.norm(g[k]) / np.linalg.norm(f), -1, 1)))
        out.append((size, angle))
    return np.array(out)


# Measured (seeds 0-4, FD over +-3 cells, each robot's own error).  In the band (robots 1-3):
# 8 neighbours up to 43 % in size and 25 deg in direction, 16 neighbours 26 % and 14 deg; in
# explored space (robot 0) 9 % / 2 deg and 6 % / 3 deg.  Quantising e into 4 or 8 levels or a
# 3 x 3 blur of zeta moved single robots by +-10-20 % either way in a trial, so neither is
# applied (README, "Exploration").  Bounds: the worst measured value plus about a quarter.
@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("connectivity,band,explored", [(8, (0.55, 32.0), (0.12, 3.0)), (16, (0.33, 18.0), (0.08, 4.0))])
def test_gradient_in_the_partly_observed_band(connectivity, band, explored, seed):
    n, h = 120, 0.05
    zeta = _band_field(n, h, seed)
    view = GridSpace.plane(np.ones((n, n), bool), h, connectivity=connectivity).reweighted(zeta)
    # robots >= 3 cells from eq. 10's jump at tau (x ~ 2.14), where H is not differentiable
    sites = np.array([[1.0, 3.0], [3.1, 1.2], [3.4, 4.0], [2.8, 2.6]])
    err = _per_robot_errors(view, sites, zeta.ravel(), 3 * h)
    assert err[0, 0] < explored[0] and err[0, 1] < explored[1], err
    assert err[1:, 0].max() < band[0] and err[1:, 1].max() < band[1], err


def test_weighted_sweeps_stay_in_bounds(tmp_path):
    """Both sweeps on reweighted views (blocked cells, periodic ghosts, sphere cap edges,
    16 neighbours), recompiled with NUMBA_BOUNDSCHECK=1 in a subprocess (own cache)."""
    import os
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent(
        """
        import numpy as np
        from coverage_env.geometry import GridSpace, geodesic_voronoi, coverage_gradient
        rng = np.random.default_rng(1)
        free = np.ones((30, 36), bool)
        free[8:22, 14:17] = False
        runs = 0
        for s in (GridSpace.plane(free, 0.1), GridSpace.plane(free, 0.1, connectivity=16),
                  GridSpace.sphere((40, 80)), GridSpace.torus(3.0, 1.0, (30, 60))):
            zeta = np.exp(rng.uniform(np.log(1e-6), 0.0, s.shape))
            blocked = rng.uniform(size=s.shape) < 0.05
            v = s.reweighted(zeta, blocked)
            ok = s.coords[~v.blocked]
            sites = ok[rng.choice(len(ok), 4, replace=False)]
            for offsets in (None, -rng.uniform(0.0, 0.01, 4)):
                for mode in ("first_edge", "path_average"):
                    coverage_gradient(v, geodesic_voronoi(v, sites, offsets, direction=mode))
                    runs += 1
        print("runs", runs)
        """
    )
    env = dict(os.environ, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert int(out.stdout.split()[-1]) == 16, out.stdout


def test_power_sweep_labels_stay_bounded_when_offsets_dwarf_distances():
    """Offsets of ~20 against distances below 1 (a sensor radius in square metres in a metric
    that shrinks lengths tenfold): one robot owns everything, the others' labels are not
    dominated near them.  Each robot may keep one label per vertex, so at most n * N labels
    are expanded; before the per-(vertex, robot) record the sweep expanded 2.2e9 here."""
    n, h = 160, 0.05
    view = GridSpace.plane(np.ones((n, n), bool), h).reweighted(np.full((n, n), 1e-2))
    sites = np.array([[1.5, 1.5], [6.5, 1.5], [1.5, 6.5], [6.5, 6.5]])
    offsets = np.array([18.75, 9.0, 16.0, 0.0])
    t = geodesic_voronoi(view, sites, offsets)
    assert t.pops <= 4 * view.n_vertices
    assert np.all(t.owner == 3)       # d^2 <= 0.64 < 9: the offset-0 robot wins everywhere


def _zeta_reference(view, q):
    """``zeta_at`` by its definition, in plain Python: bilinear from the cell centres over
    the corner cells that are free and not blocked (renormalised; corners off the grid carry
    nothing), else the point's own cell's weight (1 on an obstacle)."""
    nx, ny = view.shape
    z = np.full((nx, ny), np.inf)
    z[view.cells[:, 0], view.cells[:, 1]] = np.where(view.blocked, np.inf, view.zeta)
    out = np.empty(len(q))
    for m, (x, y) in enumerate(q):
        fx = (x - view.lower[0]) / view.spacing[0] - 0.5
        fy = (y - view.lower[1]) / view.spacing[1] - 0.5
        i0, j0 = int(np.floor(fx)), int(np.floor(fy))
        ax, ay = fx - i0, fy - j0
        sn = sd = 0.0
        for a in range(2):
            wa = ax if a else 1.0 - ax
            for b in range(2):
                wgt = wa * (ay if b else 1.0 - ay)
                i, j = i0 + a, j0 + b
                zc = z[i, j] if 0 <= i < nx and 0 <= j < ny else np.inf
                w_ok = wgt if zc < np.inf else 0.0
                sn += w_ok * zc if w_ok > 0.0 else 0.0
                sd += w_ok
        if sd > 0.0:
            out[m] = sn / sd
        else:
            own = view.nearest_vertex([x, y])
            out[m] = view.zeta[own] if own >= 0 else 1.0
    return out


@pytest.mark.parametrize("connectivity", [8, 16])
def test_compiled_seeds_and_zeta_match_the_numpy_route(connectivity):
    """Planes and their views take compiled seeds (``_kernels.plane_seeds``): the same seed
    set as the numpy route that curved charts take (``_wraps = True`` forces it), the same
    values to rounding.  Blocked cells drop the seeds into or across them in both.
    ``zeta_at`` (compiled for every chart) equals its definition bit for bit."""
    from coverage_env.geometry.voronoi import _seeds, _validate

    rng = np.random.default_rng(11)
    base = GridSpace.plane(_office_like(), 0.1, connectivity=connectivity)
    zeta = _random_zeta(base.n_vertices, 1e-3, 1.0, 5)
    for space in (base, base.reweighted(zeta), base.reweighted(zeta, rng.random(base.n_vertices) < 0.3)):
        open_ = ~space.blocked if hasattr(space, "blocked") else np.ones(space.n_vertices, bool)
        dropped = 0
        for _ in range(60):
            p = space.coords[rng.choice(np.flatnonzero(open_), 4, replace=False)]
            p = p + rng.uniform(-0.5, 0.5, p.shape) * space.spacing
            p = p[space.is_free(p)]
            if not len(p):
                continue
            p, v = _validate(space, p)
            g = space.metric(p)
            fast = _seeds(space, p, v, g)
            space._wraps = True
            try:
                slow = _seeds(space, p, v, g)
            finally:
                space._wraps = False
            assert np.array_equal(fast[0], slow[0]) and np.array_equal(fast[1], slow[1])
            for a, b in zip(fast[2:], slow[2:]):
                np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-300)
            if hasattr(space, "zeta_at"):
                q = rng.uniform(space.lower, space.upper, (200, 2))
                assert np.array_equal(space.zeta_at(q), _zeta_reference(space, q))
            dropped += 4 * len(p) - len(fast[0])
        if hasattr(space, "blocked") and space.blocked.any():
            assert dropped > 0  # the blocked-cell rule was exercised
