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

from ._kernels import power_voronoi_sweep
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
    p = np.asarray(sites, dtype=float)
    if p.ndim == 1 and p.shape == (2,):
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] == 0:
        raise ValueError(f"{name} must have shape (n, 2) with n >= 1, got {np.shape(sites)}")
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
        raise ValueError(f"{name}[{bad}] = {p[bad].tolist()} is not finite")
    p = space.wrap(p)
    v = space.nearest_vertex(p)  # raises outside the chart
    if np.any(v < 0):
        bad = int(np.flatnonzero(v < 0)[0])
        raise ValueError(f"{name}[{bad}] = {p[bad].tolist()} lies on an obstacle (a cell that is not free)")
    if p.shape[0] > 1:
        _, first, counts = np.unique(p, axis=0, return_index=True, return_counts=True)
        if np.any(counts > 1):
            dup = p[first[np.flatnonzero(counts > 1)[0]]]
            raise ValueError(f"duplicate {name}: two robots at {dup.tolist()}")
    return p


_MODES = {"first_edge": False, "path_average": True}


def _pad_slots(vec: np.ndarray, n: int) -> np.ndarray:
    """Edge vectors for every kernel slot (the extra slot is (1, 0) where a chart has none)."""
    if vec.shape[0] < n:
        vec = np.vstack([vec, np.tile([1.0, 0.0], (n - vec.shape[0], 1))])
    unused = ~np.any(vec != 0, axis=1)
    if unused.any():
        vec = vec.copy()
        vec[unused] = (1.0, 0.0)
    return vec


def _seeds(space: GridSpace, sites: np.ndarray, site_v: np.ndarray, g_site: np.ndarray):
    """Seed labels: for each robot, its cell's vertex and the surrounding 2 x 2 stencil."""
    rel = (sites - space.lower) / space.spacing
    frac = rel - np.floor(rel)
    # neighbour slot of the stencil: step +1 where the point sits in the upper half of its cell
    si = np.where(frac[:, 0] >= 0.5, 1, -1)
    sj = np.where(frac[:, 1] >= 0.5, 1, -1)
    offs = [tuple(o) for o in space.offsets.tolist()]
    K = len(space.offsets)
    sv, sk, sd, sself, sedge = [], [], [], [], []
    for k in range(sites.shape[0]):
        v0 = int(site_v[k])
        cand = [v0]
        for di, dj in ((int(si[k]), 0), (0, int(sj[k])), (int(si[k]), int(sj[k]))):
            col = offs.index((di, dj))
            w = int(space.neighbors[v0, col])  # edge exists => no corner is cut
            if w >= 0:
                cand.append(w)
        evec = _pad_slots(space.edge_vectors(v0), K + 1)
        g = g_site[k]
        enorm = np.sqrt(np.einsum("ki,ij,kj->k", evec, g, evec))
        unit_edges = evec / enorm[:, None]
        for w in cand:
            delta = space.chart_delta(sites[k], space.coords[w])
            mid = sites[k] + 0.5 * delta
            gm = space.metric(mid) if w != v0 else g
            d0 = float(np.sqrt(delta @ gm @ delta))
            if d0 > 0:
                self_dir = delta / np.sqrt(delta @ g @ delta)
            else:
                self_dir = np.zeros(2)
            sv.append(w)
            sk.append(k)
            sd.append(d0)
            sself.append(self_dir)
            if w == v0:
                sedge.append(unit_edges)
            else:
                ev = _pad_slots(space.edge_vectors(w), K + 1)
                en = np.sqrt(np.einsum("ki,ij,kj->k", ev, g, ev))
                sedge.append(ev / en[:, None])
    return (
        np.asarray(sv, dtype=np.int64),
        np.asarray(sk, dtype=np.int64),
        np.asarray(sd, dtype=float),
        np.asarray(sself, dtype=float).reshape(-1, 2),
        np.asarray(sedge, dtype=float).reshape(-1, K + 1, 2),
    )


def _scratch(space: GridSpace, nbuckets: int) -> dict:
    """Work arrays of the sweep, kept on the space between calls (no page faults per call).

    Not thread-safe: concurrent sweeps over one space must use copies of the space.
    """
    sc = space._scratch
    if not sc:
        n_pad = space._n_pad
        cap = 2 * space.n_vertices + 64
        sc.update(
            vs=np.empty((n_pad, 4)), av=np.empty((n_pad, 4)), pdir=np.empty((n_pad, 2)),
            ld=np.empty(cap), li=np.empty((cap, 3), dtype=np.int32), la=np.empty((cap, 4)),
            pnext=np.empty(cap, dtype=np.int32),
            head=np.empty(0, dtype=np.int32),
        )
    if sc["head"].shape[0] < nbuckets:
        sc["head"] = np.empty(nbuckets, dtype=np.int32)
    return sc


def _grow_labels(space: GridSpace) -> None:
    sc = space._scratch
    cap = 2 * sc["ld"].shape[0]
    sc.update(
        ld=np.empty(cap), li=np.empty((cap, 3), dtype=np.int32), la=np.empty((cap, 4)),
        pnext=np.empty(cap, dtype=np.int32),
    )


def geodesic_voronoi(
    space: GridSpace,
    sites,
    offsets=None,
    *,
    direction: str | None = None,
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

    Returns
    -------
    Tessellation

    Raises
    ------
    ValueError
        For invalid sites (see :func:`validate_sites`) or offsets.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.geometry import GridSpace, geodesic_voronoi
    >>> space = GridSpace.plane(np.ones((30, 30), bool), cell_size=1.0)
    >>> t = geodesic_voronoi(space, [[5.5, 5.5], [24.5, 24.5]], offsets=[0.0, -100.0])
    >>> bool((t.owner == 1).sum() > (t.owner == 0).sum())   # the larger sensor wins more
    True
    """
    p = validate_sites(space, sites)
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
    site_v = space.nearest_vertex(p)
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
    while True:
        pops = power_voronoi_sweep(
            space._remap, space._emask, space._poff, space._crow, space._ctab,
            space._xdst, space._xcost, space._pidx[sv], sk, sd,
            np.concatenate([sedge.reshape(-1, 2), sself]), c,
            _MODES[mode], width, nbuckets, space._pidx,
            scratch["vs"], scratch["av"], scratch["pdir"], scratch["ld"], scratch["li"],
            scratch["la"], scratch["pnext"], scratch["head"], g_site, owner, dist, direc,
            coherence,
        )
        if pops >= 0:
            break
        _grow_labels(space)
        scratch = _scratch(space, nbuckets)
    return Tessellation(
        owner=owner, distance=dist, direction=direc, coherence=coherence, sites=p,
        offsets=c, site_vertices=np.asarray(site_v), site_metric=g_site, pops=int(pops),
    )
