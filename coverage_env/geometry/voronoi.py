"""Geodesic (power) Voronoi tessellations of a :class:`~coverage_env.geometry.GridSpace`.

Robot ``k`` at chart point ``p_k`` with power offset ``c_k`` owns the vertices ``q`` that
minimise ``f_k(d(q, p_k)) = d(q, p_k)^2 + c_k`` (``c_k = -R_k^2`` for a sensor of radius
``R_k``; all zero gives the ordinary geodesic Voronoi tessellation).  Ties go to the lowest
robot index.  Distances are shortest-path lengths in the grid graph, from the robot's
continuous position: the sweep starts from the free vertices of the robot's cell and of
the grid neighbours whose centres surround it (its 2 x 2 stencil), each at the metric
length of the straight segment to the robot.  So ``d`` and ``H`` vary continuously with
the robots' positions rather than jumping when a robot crosses a cell boundary.

Directions
----------
``Tessellation.direction[q]`` is ``z_{q, p_k}``: the unit vector (in the metric at the
robot, ``z^T eta(p_k) z = 1``) of the first edge out of the robot's vertex on its shortest
path to ``q`` -- the paper's definition when ``direction="first_edge"``.  On an 8-connected
grid those vectors are quantised to 8 directions and the choice among equally short paths
is arbitrary, which biases the control law (4 robots on a sphere settle into a squashed
tetrahedron).  ``direction="path_average"`` (the default) averages the first edge over all
shortest paths, weighted by their number, which removes the bias on flat grids; a
16-connected grid (``GridSpace(..., connectivity=16)``) also cuts it, and the distance error,
from about 8 % to under 3 %.

Examples
--------
>>> import numpy as np
>>> from coverage_env.geometry import GridSpace, geodesic_voronoi
>>> space = GridSpace.plane(np.ones((40, 40), bool), cell_size=0.025)
>>> tess = geodesic_voronoi(space, [[0.25, 0.5], [0.75, 0.5]])
>>> np.bincount(tess.owner).tolist()       # two halves
[800, 800]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._kernels import first_duplicate, plane_seeds, power_voronoi_sweep, voronoi_sweep
from .space import GridSpace

__all__ = ["Tessellation", "geodesic_voronoi", "validate_sites"]


@dataclass(frozen=True)
class Tessellation:
    """Result of :func:`geodesic_voronoi`; per-vertex arrays follow ``space.coords``.

    Attributes
    ----------
    owner : ndarray of int32, shape (N,)
        Robot that owns each vertex, ``-1`` where no robot can reach it.
    distance : ndarray of float64, shape (N,)
        Geodesic distance from the owner (``inf`` where unreachable).
    direction : ndarray of float64, shape (N, 2)
        Unit direction ``z`` (``z^T eta(p_owner) z = 1``) in which the owner's shortest
        path to the vertex leaves the owner; zero where undefined.
    coherence : ndarray of float64, shape (N,)
        Length of the averaged metric-unit first-edge vector before normalisation (1 when
        all shortest paths leave the same way); 1 for ``"first_edge"``.
    sites : ndarray, shape (n, 2)
        Robot positions (chart coordinates, wrapped into the chart).
    offsets : ndarray, shape (n,)
        Power offsets ``c_k``.
    site_vertices : ndarray of int, shape (n,)
        Vertex containing each site.
    site_metric : ndarray, shape (n, 2, 2)
        Metric tensor at each site.
    pops : int
        Work done by the sweep, a cost diagnostic: vertices settled (equal offsets) or
        labels expanded (power cells; about one per vertex, more near cell boundaries).
    reach : float
        The result is complete for every vertex nearer than this to its owner; ``inf``
        unless the sweep stopped early (``cutoff`` or ``targets``), in which case vertices
        beyond it have owner ``-1`` and distance ``inf`` though they may be reachable.
    """

    owner: np.ndarray
    distance: np.ndarray
    direction: np.ndarray
    coherence: np.ndarray
    sites: np.ndarray
    offsets: np.ndarray
    site_vertices: np.ndarray
    site_metric: np.ndarray
    pops: int = field(default=0, compare=False)
    reach: float = np.inf

    @property
    def n_robots(self) -> int:
        return int(self.sites.shape[0])

    @property
    def power(self) -> np.ndarray:
        """``d^2 + c_owner`` per vertex (``inf`` where unreachable)."""
        out = np.full(self.owner.shape, np.inf)
        ok = self.owner >= 0
        out[ok] = self.distance[ok] ** 2 + self.offsets[self.owner[ok]]
        return out


def validate_sites(space: GridSpace, sites, name: str = "sites") -> np.ndarray:
    """Check robot positions and return them as a wrapped float array of shape (n, 2).

    Raises
    ------
    ValueError
        For a wrong shape, non-finite coordinates, a point outside the chart or on an
        obstacle, or two robots at the same point.
    """
    return _validate(space, sites, name)[0]


def _validate(space: GridSpace, sites, name: str = "sites") -> tuple[np.ndarray, np.ndarray]:
    """:func:`validate_sites`, also returning the vertex of each site's cell."""
    p = np.asarray(sites, dtype=float)
    if p.ndim == 1 and p.shape == (2,):
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] == 0:
        raise ValueError(f"{name} must have shape (n, 2) with n >= 1, got {np.shape(sites)}")
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
        raise ValueError(f"{name}[{bad}] = {p[bad].tolist()} is not finite")
    p = space.wrap(p)
    v = space.nearest_vertex(p)  # raises outside the chart
    if v.min() < 0:
        bad = int(np.flatnonzero(v < 0)[0])
        raise ValueError(f"{name}[{bad}] = {p[bad].tolist()} lies on an obstacle (a cell that is not free)")
    if space._any_blocked and space.blocked[v].any():
        bad = int(np.flatnonzero(space.blocked[v])[0])
        raise ValueError(f"{name}[{bad}] = {p[bad].tolist()} lies on a blocked cell")
    if 1 < p.shape[0] <= 64:  # a team: pairwise, compiled
        dup = first_duplicate(p)
        if dup >= 0:
            raise ValueError(f"duplicate {name}: two robots at {p[dup].tolist()}")
    elif p.shape[0] > 64:
        order = np.lexsort((p[:, 1], p[:, 0]))
        same = np.all(p[order[1:]] == p[order[:-1]], axis=1)
        if same.any():
            dup = p[order[np.flatnonzero(same)[0]]]
            raise ValueError(f"duplicate {name}: two robots at {dup.tolist()}")
    return p, v


_MODES = {"first_edge": False, "path_average": True}


def _seeds(space: GridSpace, sites: np.ndarray, site_v: np.ndarray, g_site: np.ndarray):
    """Seed labels: for each robot, its cell's vertex and the surrounding 2 x 2 stencil.

    Each seed starts at the metric length of the straight segment from the robot (metric
    at the segment's midpoint), so distances vary continuously with the robot's position.
    Returns flat arrays over the valid seeds: vertex, robot, initial distance, the
    direction of the seed itself and the metric-unit direction of each edge slot out of it.
    """
    n = sites.shape[0]
    K = len(space.offsets)
    if space._metric is None and not space._wraps and space._extra_direction is None:
        # a plane (or a reweighted view of one): the same seeds, compiled (a tenth of the time)
        m_cap = 4 * n
        w, robot, d0 = np.empty(m_cap, np.int64), np.empty(m_cap, np.int64), np.empty(m_cap)
        self_dir, edge = np.empty((m_cap, 2)), np.empty((m_cap, K + 1, 2))
        view = space._zw is not None
        m = plane_seeds(sites, space.lower, space.spacing, space.upper, np.asarray(site_v, np.int64),
                        space._slot_of, space.neighbors, space.coords, space._index,
                        space._zw if view else None, space.zeta if view else space._ones, space._pidx,
                        space._zoff, space._stride, g_site, space._slot_vectors, w, robot, d0, self_dir, edge)
        return w[:m], robot[:m], d0[:m], self_dir[:m], edge[:m]
    rel = (sites - space.lower) / space.spacing
    up = (rel - np.floor(rel)) >= 0.5
    si = np.where(up[:, 0], 1, -1)
    sj = np.where(up[:, 1], 1, -1)
    z = np.zeros(n, dtype=np.int64)
    di = np.stack([z, si, z, si], axis=1)
    dj = np.stack([z, z, sj, sj], axis=1)
    slot = space._slot_of[di + 2, dj + 2]  # (n, 4); -1 for (0, 0)
    v0 = np.asarray(site_v, dtype=np.int64)[:, None]
    w = np.where(slot >= 0, space.neighbors[v0, np.maximum(slot, 0)], v0)  # edge exists => no corner cut
    valid = w >= 0
    if space._any_blocked:  # nor into or across a blocked cell
        cells = space._pidx[v0][..., None] + space._zoff[np.maximum(slot, 0)]
        valid &= (slot < 0) | np.isfinite(space._zw[cells].sum(axis=2))
    robot = np.broadcast_to(np.arange(n)[:, None], w.shape)[valid]
    w = w[valid]
    delta = space.chart_delta(sites[robot], space.coords[w])
    gm = space.metric(sites[robot] + 0.5 * delta)
    d0 = np.sqrt(np.einsum("mi,mij,mj->m", delta, gm, delta))
    gs = g_site[robot]
    dn = np.sqrt(np.einsum("mi,mij,mj->m", delta, gs, delta))
    self_dir = np.divide(delta, dn[:, None], out=np.zeros_like(delta), where=dn[:, None] > 0)
    evec = np.broadcast_to(space._slot_vectors, (w.shape[0], K + 1, 2)).copy()
    if space._extra_direction is not None:
        xd = space._extra_direction[w]
        has = np.any(xd != 0, axis=1)
        evec[has, K] = xd[has]
    en = np.sqrt(np.einsum("mki,mij,mkj->mk", evec, gs, evec))
    return w, robot.astype(np.int64), d0, self_dir, evec / en[..., None]


def _scratch(space: GridSpace, nbuckets: int) -> dict:
    """Work arrays of the sweep, kept on the space between calls (no page faults per call).

    Not thread-safe: concurrent sweeps over one space must use copies of the space.
    """
    sc = space._scratch
    if not sc:
        n_pad = space._n_pad
        sc.update(
            vs=np.empty((n_pad, 4)), pdir=np.empty((n_pad, 2)),
            vd=np.empty(n_pad), vk=np.empty(n_pad, dtype=np.int32), vf=np.empty(n_pad, dtype=np.int32),
            av=np.empty((n_pad, 4)), bq=np.empty((0, 0), dtype=np.int32),
            bn=np.empty(0, dtype=np.int64), bcap=0,
        )
    if sc["bq"].shape[0] < nbuckets or sc["bq"].shape[1] < sc["bcap"]:
        # a bucket holds the entries of one band of distances, W wide: a few wavefronts'
        # worth; start at twice an even share and double on overflow.  Rows only grow: a
        # sweep uses the first ``nbuckets`` (reweighted views change the count every call)
        rows = max(nbuckets, sc["bq"].shape[0])
        bcap = max(sc["bcap"], 1024, 2 * (space.n_vertices // rows))
        sc["bcap"] = bcap
        sc["bq"] = np.empty((rows, bcap), dtype=np.int32)
        sc["bn"] = np.empty(rows, dtype=np.int64)
    return sc


def _robot_scratch(space: GridSpace, n: int, average: bool):
    """Per-(vertex, robot) label slots of the power sweep, ``(M, Np)`` with ``M`` a power of
    two >= n (robot-major), growing: each robot's label distance, first-edge code and (path
    averages) accumulators at each vertex, and how many rows are in their initial state.

    44 bytes per slot of address space (``M * Np`` slots: 17 MB for the office map's 4
    robots, 270 MB for 64); the distances are touched in full, the accumulators only where a
    robot's labels go (about one slot per vertex), so most of their pages stay untouched."""
    sc = space._scratch
    kd = sc.get("kd")
    if kd is None or kd.shape[0] < n:
        m = 1 << max(2, int(np.ceil(np.log2(n))))
        if space._n_pad * m >= 2**31:
            raise ValueError(f"{n} robots on {space._n_pad} padded cells need more label slots "
                             "than the sweep's 32-bit bucket entries address")
        sc["kd"] = np.empty((m, space._n_pad))
        sc["kc"] = np.empty((m, space._n_pad), dtype=np.int32)
        sc.pop("ka", None)
        sc["clean"] = np.zeros(1, dtype=np.int64)  # the sweep initialises them first
    if average and "ka" not in sc:
        sc["ka"] = np.empty((sc["kd"].shape[0] * space._n_pad, 4))
    return sc["kd"], sc["kc"], sc["ka"] if average else None, sc["clean"]


def _grow(space: GridSpace) -> None:
    """Make room after a sweep reported a full bucket (-1): twice the bucket capacity."""
    sc = space._scratch
    sc["bcap"] = 2 * sc["bq"].shape[1]
    sc["bq"] = np.empty((sc["bq"].shape[0], sc["bcap"]), dtype=np.int32)


def geodesic_voronoi(
    space: GridSpace,
    sites,
    offsets=None,
    *,
    direction: str | None = None,
    cutoff: float | None = None,
    targets=None,
    target_slack: float = 0.0,
) -> Tessellation:
    """Geodesic power-Voronoi tessellation of ``space`` by robots at ``sites``.

    Parameters
    ----------
    space : GridSpace
        The discretised chart.
    sites : array_like, shape (n, 2)
        Robot positions in chart coordinates; each must lie in a free cell.
    offsets : array_like, shape (n,), optional
        Power offsets ``c_k`` of ``f_k(d) = d^2 + c_k`` (e.g. ``-R_k**2`` for sensor radius
        ``R_k``).  Ownership is the exact argmin of ``d^2 + c_k`` over robots (ties: lowest
        index), computed with per-(vertex, robot) labels.  Default: all zero.
    direction : {"path_average", "first_edge"}, optional
        How ``z`` is formed (see the module docstring); default ``space.direction``.
    cutoff : float, optional
        Stop the sweep once every vertex left is farther than this from every robot
        (equal offsets only): those vertices get owner ``-1`` and distance ``inf``, and
        ``Tessellation.reach`` says how far the result is complete.  Like networkx's
        ``cutoff``; a sweep's cost grows with the area it covers.
    targets : array_like of int or bool, optional
        Vertex indices, or a boolean mask over the vertices: stop ``target_slack`` beyond
        the nearest of them (equal offsets only; combines with ``cutoff``).  With one robot
        this is a goal-directed search: the distance to the nearest target is exact, and so
        is every distance up to it plus the slack.
    target_slack : float
        How far beyond the nearest target the sweep goes on (metric length, >= 0).

    Returns
    -------
    Tessellation

    Raises
    ------
    ValueError
        For invalid sites (see :func:`validate_sites`), offsets, or stopping arguments
        (a negative or NaN ``cutoff`` or slack, targets out of range, an early stop with
        distinct offsets).

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.geometry import GridSpace, geodesic_voronoi
    >>> space = GridSpace.plane(np.ones((30, 30), bool), cell_size=1.0)
    >>> t = geodesic_voronoi(space, [[5.5, 5.5], [24.5, 24.5]], offsets=[0.0, -100.0])
    >>> bool((t.owner == 1).sum() > (t.owner == 0).sum())   # the larger sensor wins more
    True
    >>> goal = space.nearest_vertex([[20.5, 5.5]])             # 15 cells east of robot 0
    >>> t = geodesic_voronoi(space, [[5.5, 5.5]], targets=goal, target_slack=1.0)
    >>> float(t.distance[goal[0]]), bool(t.reach <= 17.0), int((t.owner < 0).sum()) > 0
    (15.0, True, True)
    """
    p, site_v = _validate(space, sites)
    n = p.shape[0]
    if offsets is None:
        c = np.zeros(n)
    else:
        c = np.asarray(offsets, dtype=float).reshape(-1)
        if c.shape != (n,):
            raise ValueError(f"offsets must have one value per robot ({n}), got shape {np.shape(offsets)}")
        if not np.all(np.isfinite(c)):
            raise ValueError("offsets must be finite")
    mode = space.direction if direction is None else direction
    if mode not in _MODES:
        raise ValueError(f"direction must be one of {sorted(_MODES)}, got {mode!r}")
    g_site = space.metric(p)
    sv, sk, sd, sself, sedge = _seeds(space, p, site_v, g_site)
    width = space.min_cost * (1.0 - 1e-9)
    nbuckets = 1 << int(np.ceil(np.log2(max(space.max_cost, float(sd.max())) / width + 2)))
    N = space.n_vertices
    owner = np.empty(N, dtype=np.int32)
    dist = np.empty(N)
    direc = np.empty((N, 2))
    coherence = np.empty(N)
    scratch = _scratch(space, nbuckets)
    dirs = np.concatenate([sedge.reshape(-1, 2), sself])
    average = _MODES[mode]
    wrap = bool(space.periodic[0] or space.periodic[1])
    layout = (space._remap if wrap else None, space._emask, space._poff, space._crow, space._ctab, space._xdst,
              space._xcost, space._zw, space._zoff)
    equal = bool(np.all(c == c[0]))
    limit, stop, slack = _stopping(space, cutoff, targets, target_slack, equal)
    reach = np.empty(1)
    while True:
        if equal:  # plain geodesic Voronoi, one label per vertex
            pops = voronoi_sweep(
                *layout, space._pidx[sv], sk, sd, dirs, width, nbuckets, limit, stop,
                slack, reach, space._pidx,
                scratch["vd"], scratch["vk"], scratch["vf"], scratch["av"] if average else None, scratch["bq"],
                scratch["bn"], g_site, owner, dist, direc, coherence,
            )
        else:
            kd, kc, ka, clean = _robot_scratch(space, n, average)
            pops = power_voronoi_sweep(
                *layout, space._pidx[sv], sk, sd, dirs, c, width, nbuckets,
                space._pidx, scratch["vs"], scratch["pdir"], scratch["bq"], scratch["bn"], kd, kc, ka,
                clean, g_site, owner, dist, direc, coherence,
            )
        if pops >= 0:
            break
        _grow(space)
        scratch = _scratch(space, nbuckets)
    return Tessellation(
        owner=owner, distance=dist, direction=direc, coherence=coherence, sites=p,
        offsets=c, site_vertices=np.asarray(site_v), site_metric=g_site, pops=int(pops),
        reach=float(reach[0]) if equal else np.inf,
    )


def _stopping(space: GridSpace, cutoff, targets, slack, equal: bool):
    """Checked early-stop arguments for the sweep: (cutoff, padded stop flags or None, slack)."""
    limit = np.inf if cutoff is None else float(cutoff)
    slack = float(slack)
    if not limit >= 0.0:
        raise ValueError(f"cutoff must be >= 0, got {cutoff!r}")
    if not (slack >= 0.0 and np.isfinite(slack)):
        raise ValueError(f"target_slack must be finite and >= 0, got {slack!r}")
    if (cutoff is not None or targets is not None) and not equal:
        raise ValueError("cutoff and targets need equal offsets (a power cell's owner can be "
                         "farther than a robot it beats)")
    if targets is None:
        return limit, None, slack
    t = np.asarray(targets)
    n = space.n_vertices
    if t.dtype == bool:
        if t.shape != (n,):
            raise ValueError(f"a targets mask must have shape ({n},), got {t.shape}")
        idx = np.flatnonzero(t)
    else:
        if not np.issubdtype(t.dtype, np.integer):
            raise ValueError(f"targets must be vertex indices or a boolean mask, got dtype {t.dtype}")
        idx = t.reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise ValueError(f"targets must be vertex indices in [0, {n}), got {int(idx.min())}..{int(idx.max())}")
    stop = np.zeros(space._n_pad, dtype=bool)
    stop[space._pidx[idx]] = True
    return limit, stop, slack
