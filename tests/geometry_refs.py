"""Exact references for the geometry tests (closed forms and fine quadrature), and an
independent grid graph (``RefGraph``) for the exactness checks of the sweeps.

Nothing here uses the package's graph: the closed forms are the answers the grid
approximates; ``RefGraph`` rebuilds the grid graph from the documented rules.
"""

from __future__ import annotations

import numpy as np


def sphere_xyz(p: np.ndarray) -> np.ndarray:
    """Unit vectors of chart points ``(polar angle, longitude)``."""
    p = np.asarray(p, dtype=float)
    x, y = p[..., 0], p[..., 1]
    return np.stack([np.sin(x) * np.cos(y), np.sin(x) * np.sin(y), np.cos(x)], axis=-1)


def great_circle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Great-circle distance on the unit sphere between chart points (broadcasting)."""
    dot = np.sum(sphere_xyz(a) * sphere_xyz(b), axis=-1)
    return np.arccos(np.clip(dot, -1.0, 1.0))


def pairwise_angles_deg(p: np.ndarray) -> np.ndarray:
    """Sorted pairwise great-circle angles (degrees) between chart points."""
    v = sphere_xyz(p)
    g = np.clip(v @ v.T, -1.0, 1.0)
    iu = np.triu_indices(len(p), 1)
    return np.sort(np.degrees(np.arccos(g[iu])))


def exact_H_const(coords, volume, sites, eta, offsets=None, density=None) -> float:
    """Coverage functional with exact distances for a constant metric ``eta``."""
    d2 = np.stack([np.einsum("mi,ij,mj->m", coords - s, eta, coords - s) for s in sites])
    if offsets is not None:
        d2 = d2 + np.asarray(offsets)[:, None]
    w = volume if density is None else volume * density
    return float((d2.min(axis=0) * w).sum())


def exact_H_sphere(coords, volume, sites, offsets=None) -> float:
    """Coverage functional with exact great-circle distances on the unit sphere."""
    d = great_circle(coords[None, :, :], np.asarray(sites)[:, None, :])
    p = d**2 if offsets is None else d**2 + np.asarray(offsets)[:, None]
    return float((p.min(axis=0) * volume).sum())


# ---------------------------------------------------------------- an independent grid graph
# The reference graph of the power-cell test, built here from the chart's description alone
# (shape, bounds, free cells, periodic axes, neighbourhood and a closed-form metric): no
# GridSpace table, no ``to_csr``, no seeding code of the package is used.
OFFSETS_8 = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)]
OFFSETS_16 = OFFSETS_8 + [(2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1)]


def _crossed_cells(di, dj):
    """Cells (relative) a straight edge crosses: an edge needs them all free."""
    if abs(di) + abs(dj) == 1:
        return []
    if abs(di) == 1 and abs(dj) == 1:
        return [(di, 0), (0, dj)]
    if abs(dj) == 2:
        return [(0, dj // 2), (di, dj // 2)]
    return [(di // 2, 0), (di // 2, dj)]


class RefGraph:
    """Grid graph of a chart, from first principles (see the module note above).

    Vertices are the free cells in row-major order (``np.argwhere(free)``); an edge of
    displacement ``e = (di h_x, dj h_y)`` costs ``sqrt(e^T g(m) e)`` with ``g`` the metric at
    its midpoint ``m``; ``extra`` lists additional edges ``(u, v, cost, chart direction)``
    (the sphere's edges over the poles).  Edge slots are numbered as the package documents
    them: the offsets in order, then one slot for the extra edge.
    """

    def __init__(self, free, lower, upper, metric, periodic=(False, False), connectivity=8,
                 sphere_caps=False):
        self.free = np.asarray(free, bool)
        self.shape = self.free.shape
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.h = (self.upper - self.lower) / np.array(self.shape)
        self.metric = metric  # (2,) point -> (2, 2) tensor
        self.periodic = periodic
        self.offsets = OFFSETS_8 if connectivity == 8 else OFFSETS_16
        self.K = len(self.offsets)
        self.cells = np.argwhere(self.free)
        self.coords = self.lower + (self.cells + 0.5) * self.h
        self.N = len(self.cells)
        self.index = -np.ones(self.shape, int)
        for v, (i, j) in enumerate(self.cells):
            self.index[i, j] = v
        self.adj = [[] for _ in range(self.N)]  # (target, cost, slot)
        for v, (i, j) in enumerate(self.cells):
            for slot, (di, dj) in enumerate(self.offsets):
                w = self._cell(i + di, j + dj)
                if w < 0 or any(self._cell(i + a, j + b) < 0 for a, b in _crossed_cells(di, dj)):
                    continue
                e = np.array([di, dj]) * self.h
                self.adj[v].append((w, self.length(self.coords[v], e), slot))
        self.extra_dir = {}
        if sphere_caps:  # rows nearest the poles: join diametrically opposite vertices
            rows = np.flatnonzero(self.free[:, 0])
            ny = self.shape[1]
            for row, sign, arc in ((rows[0], -1.0, 2 * self.coords[self.index[rows[0], 0], 0]),
                                   (rows[-1], 1.0, 2 * (np.pi - self.coords[self.index[rows[-1], 0], 0]))):
                for j in range(ny):
                    u, w = self.index[row, j], self.index[row, (j + ny // 2) % ny]
                    self.adj[u].append((w, arc, self.K))
                    self.extra_dir[u] = np.array([sign, 0.0])

    def _cell(self, i, j):
        if self.periodic[0]:
            i %= self.shape[0]
        if self.periodic[1]:
            j %= self.shape[1]
        if not (0 <= i < self.shape[0] and 0 <= j < self.shape[1]):
            return -1
        return self.index[i, j]

    def length(self, a, e):
        """Metric length of the chart segment from ``a`` along ``e``, midpoint rule."""
        g = self.metric(a + 0.5 * e)
        return float(np.sqrt(e @ g @ e))

    def delta(self, a, b):
        d = np.asarray(b, float) - np.asarray(a, float)
        for ax in range(2):
            if self.periodic[ax]:
                span = self.upper[ax] - self.lower[ax]
                d[ax] = (d[ax] + span / 2) % span - span / 2
        return d

    def seeds(self, p):
        """Where robot ``p``'s paths start: its cell's vertex and the three vertices of the
        2 x 2 block of cell centres round ``p`` that an edge from its vertex reaches, each
        at the metric length of the straight segment (the package's documented rule).
        Returns ``[(vertex, distance, unit direction robot -> vertex)]``."""
        rel = (np.asarray(p, float) - self.lower) / self.h
        i, j = np.floor(rel).astype(int)
        si = 1 if rel[0] - i >= 0.5 else -1
        sj = 1 if rel[1] - j >= 0.5 else -1
        v0 = self.index[i, j]
        out = []
        g0 = self.metric(np.asarray(p, float))
        for di, dj in ((0, 0), (si, 0), (0, sj), (si, sj)):
            if (di, dj) == (0, 0):
                w = v0
            else:
                slot = self.offsets.index((di, dj))
                hit = [t for t, _, s in self.adj[v0] if s == slot]
                if not hit:  # no edge there (the grid's edge, an obstacle, a cut corner)
                    continue
                w = hit[0]
            d = self.delta(p, self.coords[w])
            n = np.sqrt(d @ g0 @ d)
            out.append((w, self.length(np.asarray(p, float), d), d / n if n > 0 else np.zeros(2)))
        return out

    def sweep(self, p, tol=1e-10):
        """Exact multi-source Dijkstra from robot ``p`` (heapq), then, along the tight edges
        (``|d_u + w - d_v| <= tol d_v``), every shortest path's first-edge code counted.

        Returns ``(D, counts, vectors)``: distances, per-vertex path counts per first-edge
        code (array (N, n_codes)) and each code's metric-unit vector at ``p``.  Codes:
        ``s * (K + 1) + slot`` for the edge leaving seed ``s``, ``S * (K + 1) + s`` for the
        path that is seed ``s`` itself.
        """
        import heapq

        seeds = self.seeds(p)
        S, K1 = len(seeds), self.K + 1
        D = np.full(self.N, np.inf)
        heap = []
        for w, d0, _ in seeds:
            if d0 < D[w]:
                D[w] = d0
            heapq.heappush(heap, (d0, w))
        done = np.zeros(self.N, bool)
        while heap:
            d, u = heapq.heappop(heap)
            if done[u] or d > D[u]:
                continue
            done[u] = True
            for w, c, _ in self.adj[u]:
                if d + c < D[w]:
                    D[w] = d + c
                    heapq.heappush(heap, (d + c, w))
        g0 = self.metric(np.asarray(p, float))
        vec = np.zeros((S * K1 + S, 2))
        for s, (w, _, self_dir) in enumerate(seeds):
            vec[S * K1 + s] = self_dir
            for slot, (di, dj) in enumerate(self.offsets):
                e = np.array([di, dj]) * self.h
                vec[s * K1 + slot] = e / np.sqrt(e @ g0 @ e)
            if w in self.extra_dir:
                e = self.extra_dir[w]
                vec[s * K1 + self.K] = e / np.sqrt(e @ g0 @ e)

        def tight(a, b):
            return abs(a - b) <= tol * b

        # count paths in order of distance; a path that is only a seed is "root" at it
        root = np.zeros((self.N, S))
        for s, (w, d0, _) in enumerate(seeds):
            if tight(d0, D[w]):
                root[w, s] += 1
        counts = np.zeros((self.N, S * K1 + S))
        for u in np.argsort(D, kind="stable"):
            if not np.isfinite(D[u]):
                break
            counts[u, S * K1:] += root[u]
            for w, c, slot in self.adj[u]:
                if tight(D[u] + c, D[w]):
                    # paths past their seed keep their first edge; a path that is seed s
                    # at u gets this edge as its first
                    counts[w, :S * K1] += counts[u, :S * K1]
                    for s in np.flatnonzero(root[u]):
                        counts[w, s * K1 + slot] += root[u, s]
        return D, counts, vec
