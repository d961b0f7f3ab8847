"""geodesic_voronoi: distances against exact answers, exact power cells, directions, errors."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coverage_env.geometry import GridSpace, geodesic_voronoi

from geometry_refs import RefGraph, great_circle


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


def test_torus_distances_wrap_around_both_seams():
    """Both seams, with sites placed so that the wrap is strictly shorter, exact.

    The torus metric is ``diag(r^2, (R + r cos x)^2)``, so an edge of chart displacement
    ``(dx, dy)`` costs at least ``r |dx|`` and at least ``(R + r cos x_m) |dy|``: a path that
    stays on one circle (a meridian, ``y`` fixed, or a parallel, ``x`` fixed) is a shortest
    graph path, of closed-form length, and these checks hold to rounding (1e-12 relative).
    On a chart without the wrap the same vertices are 95 / 196 steps away, not 5 / 4.
    """
    R, r = 2.0, 1.0
    s = GridSpace.torus(R, r, (100, 200))
    hx, hy = 2 * np.pi / 100, 2 * np.pi / 200
    # x seam (around the tube): row 2 -> row 97 is 5 steps through x = 0, 95 the other way
    t = geodesic_voronoi(s, [s.coords[s.vertex_of_cell(2, 40)]])
    assert t.distance[s.vertex_of_cell(97, 40)] == pytest.approx(5 * r * hx, rel=1e-12)
    assert t.distance[s.vertex_of_cell(7, 40)] == pytest.approx(5 * r * hx, rel=1e-12)
    assert t.direction[s.vertex_of_cell(97, 40), 0] < 0  # it leaves through the seam
    # y seam (around the axis): column 1 -> column 197 is 4 steps through y = 0, along the
    # parallel x = x0 (edge midpoints keep x = x0)
    t = geodesic_voronoi(s, [s.coords[s.vertex_of_cell(0, 1)]])
    x0 = s.coords[0, 0]
    assert t.distance[s.vertex_of_cell(0, 197)] == pytest.approx(4 * hy * (R + r * np.cos(x0)), rel=1e-12)
    assert t.direction[s.vertex_of_cell(0, 197), 1] < 0
    # half way round the tube, along the meridian y = y0: pi r either way
    assert t.distance[s.vertex_of_cell(50, 1)] == pytest.approx(np.pi * r, rel=1e-12)
    # both seams at once (a corner to the opposite corner of the chart): at least the
    # meridian part and the parallel part taken alone (the lower bounds above), and no more
    # than the staircase that takes them one after the other
    t = geodesic_voronoi(s, [s.coords[s.vertex_of_cell(1, 1)]])
    d = t.distance[s.vertex_of_cell(98, 198)]
    x1 = s.coords[s.vertex_of_cell(1, 1), 0]
    cos_min = np.cos(s.coords[s.vertex_of_cell(98, 198), 0])  # the x rows crossed: 98, 99, 0, 1
    assert d >= 3 * r * hx * (1 - 1e-12)
    assert d >= 3 * hy * (R + r * min(cos_min, np.cos(x1))) * (1 - 1e-12)
    assert d <= 3 * r * hx + 3 * hy * (R + r * np.cos(x1)) + 1e-12
    assert d < 20 * r * hx  # versus 97 + 197 steps without the wraps


# ---------------------------------------------------------------- exact power cells
def _sphere_metric(p):
    return np.diag([1.0, np.sin(p[0]) ** 2])


def _torus_metric(R, r):
    return lambda p: np.diag([r * r, (R + r * np.cos(p[0])) ** 2])


def _wavy_metric(p):
    """A position-dependent anisotropic metric, 2 pi-periodic in both chart axes."""
    x, y = p
    return np.array([[1.5 + 0.5 * np.sin(x), 0.3 * np.cos(y)], [0.3 * np.cos(y), 2.0 + 0.5 * np.cos(x + y)]])


def _chart(kind, rng, connectivity):
    """A small random chart as the package builds it, and the test's own graph of it."""
    nx, ny = (int(a) for a in rng.integers(5, 15, 2))
    free = rng.random((nx, ny)) > 0.22
    if free.sum() < 6:
        free[:] = True
    if kind == "plane":
        s = GridSpace.plane(free, cell_size=1.0, connectivity=connectivity)
        ref = RefGraph(free, (0, 0), (nx, ny), lambda p: np.eye(2), connectivity=connectivity)
    elif kind == "sphere":  # no obstacles; a wide cap removes a row at each pole
        cap = float(rng.choice([0.05, 0.4]))
        s = GridSpace.sphere((nx, 2 * ny), cap=cap, connectivity=connectivity)
        ref = RefGraph(s.free, (0, 0), (np.pi, 2 * np.pi), _sphere_metric, periodic=(False, True),
                       connectivity=connectivity, sphere_caps=True)
    elif kind == "torus":
        s = GridSpace.torus(2.0, 0.7, (nx, ny), free=free, connectivity=connectivity)
        ref = RefGraph(free, (0, 0), (2 * np.pi, 2 * np.pi), _torus_metric(2.0, 0.7),
                       periodic=(True, True), connectivity=connectivity)
    else:  # periodic anisotropic metric, periodic in x and maybe y
        periodic = (True, bool(rng.integers(2)))
        s = GridSpace.from_metric(lambda P: np.array([_wavy_metric(q) for q in P]), (0, 0),
                                  (2 * np.pi, 2 * np.pi), (nx, ny), free=free, periodic=periodic,
                                  connectivity=connectivity)
        ref = RefGraph(free, (0, 0), (2 * np.pi, 2 * np.pi), _wavy_metric, periodic=periodic,
                       connectivity=connectivity)
    return s, ref


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from(["plane", "sphere", "torus", "wavy"]),
    n=st.integers(1, 5),
    connectivity=st.sampled_from([8, 16]),
    offsets_kind=st.sampled_from(["random", "integer", "equal"]),
    direction=st.sampled_from(["first_edge", "path_average"]),
)
def test_power_cells_match_an_independent_reference(seed, kind, n, connectivity, offsets_kind, direction):
    """Owners, distances and directions of both sweeps (equal offsets: one label per vertex;
    else per-robot labels) against a graph the test builds itself (``RefGraph``: edges,
    corner rule, wrap, pole edges, midpoint-rule costs from a closed-form metric, the 2 x 2
    seed stencil), a heapq Dijkstra per robot and the argmin of ``d^2 + c_k``.

    Directions: ``first_edge`` must be the first edge of one of the owner's shortest paths;
    ``path_average`` must be the path-count-weighted mean of all of them, with equal offsets
    or distinct ones (see
    ``test_power_sweep_path_average_counts_paths_through_another_robots_pending_label``).
    Tolerances: 1e-9 relative is rounding (distances are sums of a few hundred edges);
    ties are what the package calls ties.
    """
    rng = np.random.default_rng(seed)
    s, ref = _chart(kind, rng, connectivity)
    np.testing.assert_array_equal(ref.coords, s.coords)  # same vertices, same order
    n = min(n, s.n_vertices)
    v = rng.choice(s.n_vertices, size=n, replace=False)
    sites = s.coords[v] + rng.uniform(-0.49, 0.49, (n, 2)) * s.spacing
    scale = float(np.prod(s.upper - s.lower))  # offsets on the scale of d^2
    offsets = rng.uniform(-0.3, 0.03, n) * scale
    if offsets_kind == "integer":  # provoke exact ties
        offsets = np.round(offsets)
    elif offsets_kind == "equal":
        offsets = np.full(n, offsets[0])
    t = geodesic_voronoi(s, sites, offsets, direction=direction)
    sweeps = [ref.sweep(p) for p in sites]
    D = np.array([sw[0] for sw in sweeps])
    P = D**2 + offsets[:, None]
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
    # ... and its distance is the true graph distance
    np.testing.assert_allclose(t.distance[idx], D[own, idx], rtol=1e-9, atol=1e-9)
    assert np.all(np.isinf(t.distance[~reach])) and np.all(t.direction[~reach] == 0)
    # directions, vertex by vertex, in the owner's metric
    for q, k in zip(idx, own):
        _, counts, vec = sweeps[k]
        c = counts[q]
        assert c.sum() >= 1, q
        g = t.site_metric[k]
        if direction == "first_edge":
            err = np.linalg.norm(vec[c > 0] - t.direction[q], axis=1).min()
            assert err < 1e-9, (q, t.direction[q], vec[c > 0])
        else:  # the path-count mean, with equal offsets or not
            z = c @ vec / c.sum()
            nz = np.sqrt(z @ g @ z)
            assert t.coherence[q] == pytest.approx(nz, abs=1e-9)
            if nz > 1e-9:  # else shortest paths leave in opposite directions and cancel
                np.testing.assert_allclose(t.direction[q], z / nz, atol=1e-9, err_msg=str(q))
            else:
                assert np.all(t.direction[q] == 0)
        if np.any(t.direction[q] != 0):
            assert t.direction[q] @ g @ t.direction[q] == pytest.approx(1.0, abs=1e-9)


def test_power_sweep_path_average_counts_paths_through_another_robots_pending_label():
    """Two robots, robot 0 nearer but robot 1 stronger (c_1 < c_0): vertex (6, 11) is robot
    1's, reached by two shortest paths that leave west and north-west.  The documented
    path average is their mean.  The pending label of each vertex on the way belongs to
    robot 0, so robot 1's tight arrivals used to be separate labels and the later one was
    dropped (this was a strict xfail); each robot's live label per vertex now collects
    them."""
    free = np.ones((13, 12), bool)
    s = GridSpace.plane(free, cell_size=1.0)
    ref = RefGraph(free, (0, 0), (13, 12), lambda p: np.eye(2))
    sites = np.array([[7.99, 10.51], [8.91, 10.5]])
    t = geodesic_voronoi(s, sites, [-23.0, -29.0], direction="path_average")
    q = s.vertex_of_cell(6, 11)
    assert t.owner[q] == 1
    _, counts, vec = ref.sweep(sites[1])
    z = counts[q] @ vec
    np.testing.assert_allclose(t.direction[q], z / np.linalg.norm(z), atol=1e-9)


def _single_label_power_sweep(ref, sites, offsets):
    """The naive sweep: one label per vertex, the first to settle it, keyed on ``d^2 + c``."""
    import heapq

    heap = [(d0 * d0 + offsets[k], d0, k, w) for k, p in enumerate(sites) for w, d0, _ in ref.seeds(p)]
    heapq.heapify(heap)
    owner = np.full(ref.N, -1)
    while heap:
        _, d, k, u = heapq.heappop(heap)
        if owner[u] >= 0:
            continue
        owner[u] = k
        for w, c, _ in ref.adj[u]:
            if owner[w] < 0:
                heapq.heappush(heap, ((d + c) ** 2 + offsets[k], d + c, k, w))
    return owner


def test_single_label_power_dijkstra_would_be_wrong_here():
    """A 2-D case where keying one label per vertex on ``d^2 + c`` swallows a cell.

    Robot 1 (c = -400) sits 8.3 cells from robot 0 (c = 0), so at every seed vertex of robot
    0 robot 1's power is below (8.3 + 1.5)^2 - 400 < 0 <= robot 0's: a one-label sweep
    settles robot 0's seeds with robot 1 (the key only grows along a path) and robot 0 owns
    nothing.  Exactly, robot 0 owns the far side of the plane (x < ~10 on the power
    bisector of the straight-line distances; up to x = 16.5 on some rows with the
    8-neighbour distances), because its geodesics run through robot 1's cell.
    """
    free = np.ones((48, 32), bool)
    s = GridSpace.plane(free)
    ref = RefGraph(free, (0, 0), (48, 32), lambda p: np.eye(2))
    sites = np.array([[30.3, 16.4], [38.6, 16.2]])
    offsets = np.array([0.0, -400.0])
    naive = _single_label_power_sweep(ref, sites, offsets)
    D = np.array([ref.sweep(p)[0] for p in sites])
    exact = np.argmin(D**2 + offsets[:, None], axis=0)  # no exact ties: sites off the lattice
    assert (naive == 0).sum() == 0
    assert (exact == 0).sum() > 200 and s.coords[exact == 0, 0].max() < 20
    assert exact[s.nearest_vertex(sites[0])] == 1  # robot 0 is outside its own cell
    t = geodesic_voronoi(s, sites, offsets)
    np.testing.assert_array_equal(t.owner, exact)
    assert not np.array_equal(t.owner, naive)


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


def _stop_spaces():
    rng = np.random.default_rng(3)
    free = np.ones((40, 30), bool)
    free[10:30, 12:14] = False
    plane = GridSpace.plane(free, 0.1)
    view = plane.reweighted(np.exp(rng.uniform(np.log(1e-3), 0.0, free.shape)),
                            rng.uniform(size=free.shape) < 0.05)
    return [("plane", plane), ("view", view), ("torus", GridSpace.torus(3.0, 1.0, (30, 60))),
            ("plane16", GridSpace.plane(free, 0.1, connectivity=16))]


@pytest.mark.parametrize("name, s", _stop_spaces(), ids=lambda x: x if isinstance(x, str) else "")
@pytest.mark.parametrize("direction", ["first_edge", "path_average"])
def test_early_stop_is_exact_up_to_its_reach(name, s, direction):
    """A sweep stopped by ``cutoff`` or ``targets`` agrees with the full sweep, bit for bit,
    on every vertex nearer than ``reach`` (and ``reach`` is at least the cutoff); the rest
    is unsettled (owner -1, inf), and it did less work."""
    ok = np.flatnonzero(~s.blocked) if hasattr(s, "blocked") else np.arange(s.n_vertices)
    rng = np.random.default_rng(0)
    sites = s.coords[rng.choice(ok, 2, replace=False)]
    full = geodesic_voronoi(s, sites, direction=direction)
    assert full.reach == np.inf
    reached = np.isfinite(full.distance)
    cut = float(np.median(full.distance[reached]))
    goal = ok[np.argsort(full.distance[ok])[len(ok) // 3]]  # a third of the way out
    slack = 0.25 * cut
    for kw in ({"cutoff": cut}, {"targets": [goal], "target_slack": slack},
               {"targets": np.isin(np.arange(s.n_vertices), [goal]), "target_slack": slack}):
        part = geodesic_voronoi(s, sites, direction=direction, **kw)
        bound = kw.get("cutoff", full.distance[goal] + slack)
        assert part.reach >= bound and np.isfinite(part.reach), kw
        inside = full.distance < part.reach
        assert inside.sum() < reached.sum() and part.pops < full.pops, kw
        for a in ("owner", "distance", "direction", "coherence"):
            np.testing.assert_array_equal(getattr(part, a)[inside], getattr(full, a)[inside], err_msg=str(kw))
        settled = part.owner >= 0
        np.testing.assert_array_equal(settled, inside & reached, err_msg=str(kw))  # no more, no less
        assert np.all(np.isinf(part.distance[~settled])), kw


def test_early_stop_arguments_are_checked():
    s = GridSpace.plane(np.ones((10, 10), bool))
    sites = [[1.5, 1.5], [7.5, 7.5]]
    t = geodesic_voronoi(s, sites, targets=np.zeros(s.n_vertices, bool))  # no target: a full sweep
    assert t.reach == np.inf and np.all(t.owner >= 0)
    for kw, message in [({"cutoff": -1.0}, "cutoff"), ({"cutoff": np.nan}, "cutoff"),
                        ({"targets": [100]}, "targets"), ({"targets": [-1]}, "targets"),
                        ({"targets": [0.5]}, "targets"), ({"targets": np.ones(5, bool)}, "mask"),
                        ({"targets": [3], "target_slack": -0.1}, "target_slack")]:
        with pytest.raises(ValueError, match=message):
            geodesic_voronoi(s, sites, **kw)
    with pytest.raises(ValueError, match="equal offsets"):
        geodesic_voronoi(s, sites, [0.0, -1.0], cutoff=2.0)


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
    """Start from one-entry buckets: the sweep reports overflow, the caller doubles them
    and reruns until they fit, with the same result (the power sweep's per-vertex records,
    left dirty by each aborted run, are filled again)."""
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
    t = geodesic_voronoi(small, sites, offsets)
    assert sc["bq"].shape[1] > 1
    np.testing.assert_array_equal(t.owner, ref.owner)
    np.testing.assert_array_equal(t.distance, ref.distance)
    np.testing.assert_array_equal(t.direction, ref.direction)


def test_power_sweeps_in_a_row_match_fresh_spaces():
    """The power sweep leaves its per-vertex records as it found them (it resets them in
    its output pass instead of filling them first).  A run of sweeps on one space and its
    reweighted views -- teams of 2, 3, 5, 2, 6 and 4 robots (more robots than the records
    were reset for; records growing past their first 4 columns), equal offsets in between,
    views with blocked cells -- gives what each sweep gives on a space of its own, bit for
    bit.  (The overflow path, which leaves them dirty, is the test above.)"""
    rng = np.random.default_rng(7)
    free = np.ones((50, 60), bool)
    free[15:35, 25:28] = False
    zeta = rng.uniform(0.01, 1.0, free.shape)
    blocked = np.zeros(free.shape, bool)
    blocked.flat[rng.choice(free.size, 200, replace=False)] = True
    open_cells = np.argwhere(free & ~blocked)

    def sites_for(n, sp):
        return (open_cells[rng.choice(len(open_cells), n, replace=False)] + 0.5) * 0.02

    shared = GridSpace.plane(free, cell_size=0.02)
    runs = [(2, "power", False), (3, "power", True), (4, "equal", True), (5, "power", False),
            (2, "power", True), (6, "power", False), (3, "equal", False), (4, "power", True)]
    for n, kind, view in runs:
        fresh = GridSpace.plane(free, cell_size=0.02)
        sites = sites_for(n, fresh)
        offsets = None if kind == "equal" else -rng.uniform(0.0, 0.05, n)
        a = shared.reweighted(zeta, blocked) if view else shared
        b = fresh.reweighted(zeta, blocked) if view else fresh
        t, ref = geodesic_voronoi(a, sites, offsets), geodesic_voronoi(b, sites, offsets)
        for field in ("owner", "distance", "direction", "coherence"):
            np.testing.assert_array_equal(getattr(t, field), getattr(ref, field), err_msg=f"{n} {kind} {field}")


def test_power_sweep_refuses_more_label_slots_than_its_bucket_entries_address():
    """A bucket entry is a 32-bit slot number ``v << s | k``: a grid and team too large for
    it is a clear error before anything is allocated (2**28 padded cells: 4 robots fit, 5
    need 8 slots a vertex)."""
    from types import SimpleNamespace

    from coverage_env.geometry.voronoi import _robot_scratch

    big = SimpleNamespace(_scratch={}, _n_pad=2**28 + 1)
    with pytest.raises(ValueError, match="32-bit"):
        _robot_scratch(big, 5, True)
    assert big._scratch == {}
    small = SimpleNamespace(_scratch={}, _n_pad=1000)
    kd, kc, ka, clean = _robot_scratch(small, 5, True)
    assert kd.shape == kc.shape == (8, 1000) and ka.shape == (8000, 4) and clean[0] == 0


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
