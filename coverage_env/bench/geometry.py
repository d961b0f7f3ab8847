"""Geometry benchmark: one tessellation + gradient, ours vs a plain scipy route.

``python -m coverage_env.bench geometry [--quick] [--repeat N]``

Cases (median of ``--repeat`` runs, milliseconds, one core):

- office: the built-in 284 x 333 office map (about 87,000 free cells), 4 robots;
- lshape: the paper's Fig. 4 world, 200 x 200, 3 robots;
- sphere: the whole sphere, 300 x 600, 4 robots, with the settings that pass the
  tetrahedron test (16 neighbours, path-averaged directions);
- willow: the Willow Garage SLAM map from ``../shared/maps`` when present.

Each case is timed with the paper's plain first edge, with path-averaged (unbiased)
directions, and with exact power cells (distinct offsets), next to the scipy route:
``scipy.sparse.csgraph.dijkstra(min_only=True, return_predecessors=True)`` on the same graph,
first steps found from the predecessors by pointer jumping, gradient by ``np.bincount``.
Then the exploration step (a reweighted view, its sweep and gradient, against the
unweighted call); what in a weight costs the sweep (its values or its irregularity: the
synthetic band drawn several ways, and the view the env tessellates after 100 steps of
``office_exploration`` with its weight replaced by uniform and stepped ones); and how the
time grows with the grid (50^2 to 1024^2) and the team (2 to 64 robots).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from . import one_core, shared_maps_dir
import scipy.sparse.csgraph as csgraph

from coverage_env.geometry import GridSpace, coverage_gradient, geodesic_voronoi

__all__ = ["main", "scipy_route", "time_call"]


def time_call(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` in milliseconds (after one warm-up call)."""
    fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts))


def scipy_route(space: GridSpace, csr, sites: np.ndarray) -> np.ndarray:
    """Tessellation + gradient the plain way: scipy Dijkstra from the robots' vertices.

    First steps come from the predecessor tree by pointer jumping (``O(N log depth)``,
    vectorised), the gradient from ``np.bincount``.
    """
    src = space.nearest_vertex(sites)
    dist, pred, owner_src = csgraph.dijkstra(
        csr, indices=src, min_only=True, return_predecessors=True
    )
    n = space.n_vertices
    is_src = np.zeros(n, dtype=bool)
    is_src[src] = True
    idx = np.arange(n)
    parent = np.where(pred >= 0, pred, idx)
    # anc[v]: v itself once its parent is a source (v is a first step), else its parent
    anc = np.where(is_src[parent] | is_src, idx, parent)
    while True:
        nxt = anc[anc]
        if np.array_equal(nxt, anc):
            break
        anc = nxt
    ok = np.isfinite(dist)
    lut = np.full(n, -1)
    lut[src] = np.arange(len(src))
    owner = lut[owner_src[ok]]
    z = space.coords[anc[ok]] - space.coords[owner_src[ok]]
    nz = np.linalg.norm(z, axis=1)
    nz[nz == 0] = 1.0
    z /= nz[:, None]
    w = dist[ok] * space.volume[ok]
    k = len(sites)
    moment = np.stack(
        [np.bincount(owner, w * z[:, 0], minlength=k), np.bincount(owner, w * z[:, 1], minlength=k)], 1
    )
    return -2.0 * moment


def _ours(space, sites, offsets=None, direction=None):
    def run():
        t = geodesic_voronoi(space, sites, offsets, direction=direction)
        return coverage_gradient(space, t)

    return run


def _free_points(space: GridSpace, fractions) -> np.ndarray:
    """Free vertices nearest to points given as fractions of the chart."""
    from scipy.spatial import cKDTree

    target = space.lower + np.asarray(fractions) * (space.upper - space.lower)
    return space.coords[cKDTree(space.coords).query(target)[1]]


def _cases(quick: bool):
    from coverage_env.maps import load_map

    cases = []
    office = load_map("office")
    sp = GridSpace.plane(office.free, office.resolution)
    cases.append(("office 284x333, 4 robots", sp, _free_points(sp, [[0.2, 0.2], [0.8, 0.2], [0.25, 0.8], [0.8, 0.85]])))
    lshape = load_map("lshape")
    cases.append(("lshape 200x200, 3 robots", GridSpace.plane(lshape.free, lshape.resolution),
                  np.array([[1.0, 9.0], [2.0, 8.5], [8.5, 1.5]])))
    shape = (150, 300) if quick else (300, 600)
    cases.append((f"sphere {shape[0]}x{shape[1]}, 4 robots, 16-conn", GridSpace.sphere(shape),
                  np.array([[1.0, 0.5], [1.3, 1.0], [1.8, 0.7], [1.5, 1.6]])))
    shared = shared_maps_dir() / "willow"
    if shared.is_dir() and not quick:
        try:
            willow = load_map(shared, keep_largest=True)
            sp = GridSpace.plane(willow.free, willow.resolution)
            sites = _free_points(sp, [[0.3, 0.3], [0.7, 0.3], [0.3, 0.7], [0.7, 0.7]])
            cases.append((f"willow {willow.shape[0]}x{willow.shape[1]}, 4 robots", sp, sites))
        except Exception as exc:  # the benchmark must not die on a data problem
            print(f"(willow skipped: {exc})")
    return cases


def _scaling(repeat: int, quick: bool) -> None:
    print("\nscaling with the grid (plane, no obstacles, 4 robots, path-averaged):")
    print(f"  {'grid':>10} {'vertices':>9} {'ours ms':>9} {'scipy ms':>9} {'ratio':>6} {'ns/vertex':>10}")
    sizes = (50, 100, 200, 400) if quick else (50, 100, 200, 400, 700, 1024)
    for n in sizes:
        s = GridSpace.plane(np.ones((n, n), bool), 1.0 / n)
        sites = np.array([[0.2, 0.3], [0.7, 0.2], [0.3, 0.8], [0.8, 0.7]])
        rep = max(3, repeat // (1 + n // 200))
        ours = time_call(_ours(s, sites), rep)
        csr = s.to_csr()
        ref = time_call(lambda: scipy_route(s, csr, sites), max(2, rep // 2))
        print(f"  {n:>5}x{n:<4} {s.n_vertices:>9} {ours:>9.2f} {ref:>9.2f} {ref / ours:>6.1f} {1e6 * ours / s.n_vertices:>10.1f}")
    print("\nscaling with the team (office map, path-averaged):")
    print(f"  {'robots':>6} {'ours ms':>9} {'power ms':>9} {'scipy ms':>9}")
    from coverage_env.maps import load_map

    office = load_map("office")
    s = GridSpace.plane(office.free, office.resolution)
    csr = s.to_csr()
    rng = np.random.default_rng(0)
    for n in (2, 4, 8, 16, 32, 64):
        sites = s.coords[rng.choice(s.n_vertices, n, replace=False)]
        offsets = -rng.uniform(0.0, 1.0, n)
        ours = time_call(_ours(s, sites), repeat)
        power = time_call(_ours(s, sites, offsets), repeat)
        ref = time_call(lambda: scipy_route(s, csr, sites), max(2, repeat // 2))
        print(f"  {n:>6} {ours:>9.2f} {power:>9.2f} {ref:>9.2f}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m coverage_env.bench geometry", description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=30, help="timed runs per measurement (median)")
    ap.add_argument("--quick", action="store_true", help="smaller sphere, no Willow, shorter scaling runs")
    args = ap.parse_args(argv)
    one_core()
    print("geometry: median ms of one tessellation + gradient (one core)")
    print(f"  {'case':<40} {'first edge':>10} {'averaged':>9} {'power':>8} {'scipy':>8} {'ratio':>6}")
    for name, space, sites in _cases(args.quick):
        offsets = -np.linspace(0.0, 1.0, len(sites)) * float(np.mean(space.upper - space.lower)) * 0.05
        fe = time_call(_ours(space, sites, direction="first_edge"), args.repeat)
        av = time_call(_ours(space, sites, direction="path_average"), args.repeat)
        pw = time_call(_ours(space, sites, offsets=offsets), args.repeat)
        csr = space.to_csr()
        ref = time_call(lambda: scipy_route(space, csr, sites), max(3, args.repeat // 3))
        default = av if space.direction == "path_average" else fe
        print(f"  {name:<40} {fe:>10.2f} {av:>9.2f} {pw:>8.2f} {ref:>8.2f} {ref / default:>6.1f}")
    print("  (ratio: scipy route / ours with the space's default directions)")
    _reweighted(args.repeat)
    _weight_structure(max(10, args.repeat // 2))
    _scaling(max(5, args.repeat // 3), args.quick)


def mid_exploration(seed: int = 0):
    """The office mid-exploration, as the env sees it: the whole 284 x 333 grid as the base
    (unknown cells may be free), the left half of the floor explored (zeta = eps_zeta), a
    partly observed band 1 m wide with entropy varying cell by cell, the rest unseen
    (ln 2), and the walls of the explored half blocked (believed occupied)."""
    from coverage_env.maps import load_map

    office = load_map("office")
    nx, ny = office.shape
    base = GridSpace.plane(np.ones((nx, ny), bool), office.resolution)
    rng = np.random.default_rng(seed)
    x = (np.arange(nx) + 0.5) * office.resolution
    mid = float(np.median(x))
    e = np.where(x < mid, 0.01, np.log(2))[:, None] * np.ones((1, ny))
    band = np.abs(x - mid) < 0.5
    e[band] = rng.uniform(0.1, np.log(2), (band.sum(), ny))
    zeta = np.where(e < 0.1, 1e-2, e)
    blocked = ~office.free & (x < mid + 0.5)[:, None]
    free_office = GridSpace.plane(office.free, office.resolution)
    sites = _free_points(free_office, [[0.2, 0.2], [0.8, 0.2], [0.25, 0.8], [0.8, 0.85]])
    return free_office, base, zeta, blocked, sites


def _reweighted(repeat: int) -> None:
    print("\nexploration step (office mid-exploration: 4 robots, half explored, seen walls blocked):")
    office, base, zeta, blocked, sites = mid_exploration()

    def step():
        view = base.reweighted(zeta, blocked)
        return coverage_gradient(view, geodesic_voronoi(view, sites))

    def same_vertices():  # the weight on the office's own free cells: the sweep's overhead alone
        view = office.reweighted(zeta, blocked)
        return coverage_gradient(view, geodesic_voronoi(view, sites))

    view_ms = time_call(lambda: base.reweighted(zeta, blocked), repeat)
    unweighted = time_call(_ours(office, sites), repeat)
    weighted = time_call(step, repeat)
    same = time_call(same_vertices, repeat)
    offsets = 1e-2 * (25.0 - np.array([2.5, 4.0, 3.0, 5.0]) ** 2)
    power = time_call(lambda: coverage_gradient(base.reweighted(zeta, blocked),
                                                geodesic_voronoi(base.reweighted(zeta, blocked), sites, offsets)), repeat)
    print(f"  building the view (zeta, blocked)          {view_ms:8.2f} ms  (budget: well under 1 ms)")
    print(f"  unweighted office (86,746 free cells)      {unweighted:8.2f} ms")
    print(f"  view + tessellation + gradient (94,572)    {weighted:8.2f} ms  = {weighted / unweighted:.2f}x (budget 1.3x)")
    print(f"  the same on the 86,746 free cells only     {same:8.2f} ms  = {same / unweighted:.2f}x (the weight's own cost)")
    print(f"  the same with power cells (radii 2.5-5 m)  {power:8.2f} ms")


def captured_view(steps: int = 100, seed: int = 0):
    """The exploration view the env tessellates after ``steps`` control steps of
    ``office_exploration`` under the reference policy: ``(zeta, blocked, sites)`` on the
    284 x 333 grid (the lidar's fans make the explored boundary irregular)."""
    import coverage_env
    from coverage_env.policies import GeodesicLloydPolicy

    env = coverage_env.parallel_env("office_exploration", max_cycles=steps + 1)
    policy = GeodesicLloydPolicy(env)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    for _ in range(steps):
        obs, *_ = env.step(policy(obs))
    policy(obs)  # this step's geometry: the one the env computed (the planner's cache)
    g = policy.last_geometry
    shape = env.grid.shape
    out = g.space.zeta.reshape(shape).copy(), g.space.blocked.reshape(shape).copy(), g.positions.copy()
    env.close()
    return out


def _weight_structure(repeat: int) -> None:
    """What in a weight costs the sweep: its values or its irregularity (the sweep alone,
    path-averaged; the same graph in each row of a table)."""
    from coverage_env.maps import load_map

    office = load_map("office")
    base = GridSpace.plane(np.ones(office.shape, bool), office.resolution)
    _, _, zeta, blocked, sites = mid_exploration()
    x = base.coords[:, 0].reshape(base.shape)
    mid = float(np.median(x))
    band = np.abs(x - mid) < 0.5
    rng = np.random.default_rng(1)

    def with_band(values):
        z = zeta.copy()
        z[band] = values
        return z

    def sweep(z, b, s):
        view = base.reweighted(z, b)
        return time_call(lambda: geodesic_voronoi(view, s), repeat)

    levels = np.array([0.15, 0.3, 0.45, 0.6])
    rows = [
        ("no band (two levels)", np.where(x < mid - 0.5, 0.01, np.log(2))),
        ("band: a constant 0.4", with_band(0.4)),
        ("band: a smooth ramp 0.1 -> ln 2", with_band(np.interp(x[band], [mid - 0.5, mid + 0.5], [0.1, np.log(2)]))),
        ("band: four levels drawn per cell", with_band(levels[rng.integers(0, 4, int(band.sum()))])),
        ("band: uniform per cell (the bench's)", zeta),
    ]
    w = 50
    print("\nwhat in the weight costs the sweep (the sweep alone, path-averaged):")
    print("  forming edge costs from weights: the 284 x 333 plane, the sites above")
    print(f"    {'the plain plane':<{w}} {time_call(lambda: geodesic_voronoi(base, sites), repeat):6.2f} ms")
    print(f"    {'its view, zeta = 1, nothing blocked (same costs)':<{w}} "
          f"{sweep(np.ones(base.shape), np.zeros(base.shape, bool), sites):6.2f} ms")
    print("  the mid-exploration view above, its partly observed band (1 m, 7 % of the cells) as:")
    for name, z in rows:
        print(f"    {name:<{w}} {sweep(z, blocked, sites):6.2f} ms")
    from coverage_env.exploration import EPS_ZETA

    z, b, s = captured_view(100)
    explored = z == EPS_ZETA  # eq. 10's weight of explored cells, exactly
    print(f"  the env's view after 100 steps of office_exploration ({100 * explored.mean():.0f} % explored), its weight as:")
    for name, zz in (("uniform 1", np.ones(z.shape)), ("uniform ln 2", np.full(z.shape, np.log(2))),
                     ("twofold step explored / unexplored", np.where(explored, 0.25, 1.0)),
                     ("tenfold step (eps_zeta / ln 2)", np.where(explored, EPS_ZETA, np.log(2))),
                     ("eq. 10's weight (what the env sweeps)", z)):
        print(f"    {name:<{w}} {sweep(zz, b, s):6.2f} ms")


if __name__ == "__main__":
    main()
