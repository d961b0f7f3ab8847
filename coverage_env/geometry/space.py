"""Grid discretisations of 2-D Riemannian charts.

A :class:`GridSpace` is a uniform grid of cells over a rectangle of a coordinate chart
``(x, y)``, restricted to the *free* cells, and turned into a graph whose vertices are the
free cell centres and whose edges join each vertex to its 8 (or 16) grid neighbours.  An
edge ``e`` (a chart displacement) costs its metric length ``sqrt(e^T eta(m) e)`` with the
metric tensor ``eta`` evaluated at the edge midpoint ``m``.  Each vertex carries the volume
element ``sqrt(det eta) * cell area``, so sums over vertices approximate surface integrals.

The graph is stored as a fixed-degree neighbour table (``neighbors``, shape ``(N, K)``,
``-1`` where there is no edge) with matching ``costs``: no sparse matrix, which is what
the compiled Dijkstra kernel in :mod:`coverage_env.geometry.voronoi` walks.

Array convention: grids are indexed ``[i, j]`` with ``i`` along the chart's first
coordinate ``x`` and ``j`` along ``y``; cell ``(i, j)`` has centre
``(lower[0] + (i + 1/2) h_x, lower[1] + (j + 1/2) h_y)``.

Examples
--------
>>> import numpy as np
>>> from coverage_env.geometry import GridSpace
>>> free = np.ones((50, 50), dtype=bool)
>>> free[20:30, 10:40] = False                     # a wall
>>> space = GridSpace.plane(free, cell_size=0.1)
>>> space.n_vertices, space.connectivity
(2200, 8)
>>> space.nearest_vertex([0.05, 0.05]) == space.vertex_of_cell(0, 0)
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ._kernels import cells_of, fill_weights, zeta_points

__all__ = ["GridSpace", "MetricFunction", "ReweightedSpace"]

MetricFunction = Callable[[np.ndarray], np.ndarray]
"""A metric: maps chart points, shape ``(M, 2)``, to tensors, shape ``(M, 2, 2)``."""

# Neighbour offsets (di, dj).  Order is part of the deterministic tie-break contract.
_OFFSETS_8 = np.array(
    [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)], dtype=np.int64
)
_OFFSETS_16 = np.concatenate(
    [
        _OFFSETS_8,
        np.array(
            [(2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1)],
            dtype=np.int64,
        ),
    ]
)


def _corner_cells(di: int, dj: int) -> list[tuple[int, int]]:
    """Cells (relative to the source) that the straight segment of edge (di, dj) crosses.

    An edge is kept only if all of them are free, so no edge cuts an obstacle's corner.
    """
    if abs(di) + abs(dj) == 1:
        return []
    if abs(di) == 1 and abs(dj) == 1:
        return [(di, 0), (0, dj)]
    # knight move: (1, 2) crosses (0, 1) and (1, 1); (2, 1) crosses (1, 0) and (1, 1)
    if abs(dj) == 2:
        return [(0, dj // 2), (di, dj // 2)]
    return [(di // 2, 0), (di // 2, dj)]


@dataclass(frozen=True)
class _Extra:
    """Extra ('invisible') edges beyond the regular grid stencil, e.g. across sphere caps."""

    src: np.ndarray  # (E,) vertex index
    dst: np.ndarray  # (E,) vertex index
    cost: np.ndarray  # (E,) metric length
    direction: np.ndarray  # (E, 2) chart direction of the edge at its source


def _check_metric_values(g: np.ndarray, where: str) -> None:
    if g.ndim != 3 or g.shape[1:] != (2, 2):
        raise ValueError(f"metric must return an array of shape (M, 2, 2), got {g.shape} {where}")
    if not np.all(np.isfinite(g)):
        raise ValueError(f"metric is not finite {where}")
    scale = np.maximum(np.abs(g).max(axis=(1, 2)), 1e-300)
    if np.any(np.abs(g[:, 0, 1] - g[:, 1, 0]) > 1e-9 * scale):
        raise ValueError(f"metric is not symmetric {where}")
    det = g[:, 0, 0] * g[:, 1, 1] - g[:, 0, 1] * g[:, 1, 0]
    if np.any(g[:, 0, 0] <= 0) or np.any(det <= 0):
        raise ValueError(f"metric is not positive-definite {where}")


class GridSpace:
    """A free-cell grid over a 2-D chart, as a graph with metric edge lengths.

    Use the constructors :meth:`plane`, :meth:`from_metric`, :meth:`sphere`,
    :meth:`sphere_patch` and :meth:`torus` rather than ``__init__``.

    Attributes
    ----------
    shape : tuple of int
        Grid shape ``(n_x, n_y)``.
    lower, upper : ndarray, shape (2,)
        Chart rectangle covered by the grid.
    spacing : ndarray, shape (2,)
        Cell size ``(h_x, h_y)`` in chart units.
    free : ndarray of bool, shape ``shape``
        Which cells are vertices.
    periodic : tuple of bool
        Whether each chart axis wraps around.
    connectivity : int
        8 or 16.
    coords : ndarray, shape (N, 2)
        Chart coordinates of the vertices (cell centres).
    cells : ndarray of int, shape (N, 2)
        Grid indices ``(i, j)`` of each vertex.
    volume : ndarray, shape (N,)
        Volume element ``sqrt(det eta) * h_x * h_y`` at each vertex.
    metric_at_vertices : ndarray, shape (N, 2, 2)
        The metric tensor at each vertex.
    neighbors : ndarray of int32, shape (N, K)
        Neighbour table; ``-1`` marks a missing edge.  Columns follow :attr:`offsets`,
        then one column for extra edges (sphere caps) if the chart has them.
    costs : ndarray of float64, shape (N, K)
        Metric length of each edge (``inf`` where there is none).
    name : str
        A short label (``"plane"``, ``"sphere"``, ...).
    """

    def __init__(
        self,
        free: np.ndarray,
        lower: Sequence[float],
        upper: Sequence[float],
        metric: MetricFunction | None,
        *,
        periodic: tuple[bool, bool] = (False, False),
        connectivity: int = 8,
        name: str = "chart",
        direction: str = "path_average",
        _extra: Callable[["GridSpace"], _Extra] | None = None,
        _wrap: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        free = np.asarray(free)
        if free.ndim != 2:
            raise ValueError(f"free must be a 2-D boolean grid, got shape {free.shape}")
        if free.dtype != bool:
            raise ValueError(f"free must be a boolean array, got dtype {free.dtype}")
        if min(free.shape) < 2:
            raise ValueError(f"grid must be at least 2 x 2 cells, got {free.shape}")
        if not free.any():
            raise ValueError("free set is empty: the grid has no free cell")
        if connectivity not in (8, 16):
            raise ValueError(f"connectivity must be 8 or 16, got {connectivity}")
        if direction not in ("first_edge", "path_average"):
            raise ValueError(
                f"direction must be 'first_edge' or 'path_average', got {direction!r}"
            )
        lower = np.asarray(lower, dtype=float).reshape(2)
        upper = np.asarray(upper, dtype=float).reshape(2)
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ValueError("chart bounds must be finite")
        if np.any(upper <= lower):
            raise ValueError(f"chart upper bound {upper} must exceed lower bound {lower}")

        self.name = name
        self.shape = (int(free.shape[0]), int(free.shape[1]))
        self.lower = lower
        self.upper = upper
        self.spacing = (upper - lower) / np.array(self.shape, dtype=float)
        self.free = free.copy()
        self.free.setflags(write=False)
        self.periodic = (bool(periodic[0]), bool(periodic[1]))
        self.connectivity = connectivity
        self.direction = direction
        self._metric = metric
        self._wrap_fn = _wrap
        self._wraps = _wrap is not None or self.periodic[0] or self.periodic[1]

        self.cells = np.argwhere(self.free).astype(np.int64)
        self.n_vertices = int(self.cells.shape[0])
        self.coords = self.lower + (self.cells + 0.5) * self.spacing
        self._index = np.full(self.shape, -1, dtype=np.int64)
        self._index[self.cells[:, 0], self.cells[:, 1]] = np.arange(self.n_vertices)
        self._flat = self.cells[:, 0] * self.shape[1] + self.cells[:, 1]  # raveled cell index

        self.metric_at_vertices = self.metric(self.coords, _where="at the grid vertices")
        det = (
            self.metric_at_vertices[:, 0, 0] * self.metric_at_vertices[:, 1, 1]
            - self.metric_at_vertices[:, 0, 1] ** 2
        )
        self.volume = np.sqrt(det) * float(np.prod(self.spacing))
        self.volume.setflags(write=False)
        # the area element where it is one number (planes): the cell sums then load none
        self._uniform_area = float(self.volume[0]) if np.all(self.volume == self.volume[0]) else None
        self._ones = np.ones(self.n_vertices)  # the default density
        self._ones.setflags(write=False)

        self.offsets = _OFFSETS_8 if connectivity == 8 else _OFFSETS_16
        self._build_edges()
        if _extra is not None:
            self._add_extra_edges(_extra(self))
        else:
            self._extra_direction = None
        finite = self.costs[np.isfinite(self.costs)]
        if finite.size == 0:
            self.min_cost = self.max_cost = 1.0
        else:
            self.min_cost = float(finite.min())
            self.max_cost = float(finite.max())
        self._build_kernel_layout()
        # kernel slot of each stencil offset (di, dj) in [-2, 2]^2, and the slot directions
        self._slot_of = np.full((5, 5), -1, dtype=np.int64)
        self._slot_of[self.offsets[:, 0] + 2, self.offsets[:, 1] + 2] = np.arange(len(self.offsets))
        self._slot_vectors = np.vstack([self.offsets * self.spacing, [1.0, 0.0]])
        self._scratch: dict = {}

    # ------------------------------------------------------------------ constructors
    @classmethod
    def plane(
        cls,
        free: np.ndarray,
        cell_size: float = 1.0,
        origin: Sequence[float] = (0.0, 0.0),
        *,
        connectivity: int = 8,
        direction: str = "path_average",
    ) -> "GridSpace":
        """Euclidean plane with obstacles.

        Parameters
        ----------
        free : ndarray of bool, shape (n_x, n_y)
            ``True`` for free cells; obstacles are the ``False`` cells.  No edge cuts an
            obstacle's corner.
        cell_size : float
            Side of a square cell, in chart units (e.g. metres).
        origin : (float, float)
            Chart coordinates of the grid's lower-left corner (not the first centre).
        connectivity : {8, 16}
            Neighbourhood; 8 (the paper's) by default.
        direction : {"path_average", "first_edge"}
            How the tessellation's direction ``z`` is formed (see
            :func:`~coverage_env.geometry.geodesic_voronoi`).

        Examples
        --------
        >>> import numpy as np
        >>> s = GridSpace.plane(np.ones((10, 20), bool), cell_size=0.5, origin=(1, 2))
        >>> s.coords[0].tolist(), s.upper.tolist()
        ([1.25, 2.25], [6.0, 12.0])
        """
        if not np.isfinite(cell_size) or cell_size <= 0:
            raise ValueError(f"cell_size must be positive, got {cell_size}")
        free = np.asarray(free)
        origin = np.asarray(origin, dtype=float).reshape(2)
        upper = origin + cell_size * np.array(free.shape, dtype=float)
        return cls(
            free, origin, upper, None, connectivity=connectivity, name="plane",
            direction=direction,
        )

    @classmethod
    def from_metric(
        cls,
        metric: MetricFunction | np.ndarray,
        lower: Sequence[float],
        upper: Sequence[float],
        shape: tuple[int, int],
        free: np.ndarray | None = None,
        periodic: tuple[bool, bool] = (False, False),
        *,
        connectivity: int = 8,
        direction: str = "path_average",
        name: str = "chart",
    ) -> "GridSpace":
        """Any Riemannian metric on a chart rectangle.

        Parameters
        ----------
        metric : callable or array_like, shape (2, 2)
            ``metric(points)`` with ``points`` of shape ``(M, 2)`` returns ``(M, 2, 2)``
            symmetric positive-definite tensors; a constant ``(2, 2)`` array is accepted.
        lower, upper : (float, float)
            The chart rectangle.
        shape : (int, int)
            Number of cells along x and y.
        free : ndarray of bool, optional
            Free cells (default: all).
        periodic : (bool, bool)
            Wrap the x and/or y axis (the grid's last cell neighbours its first).

        Examples
        --------
        >>> s = GridSpace.from_metric([[1, 0], [0, 4]], (0, 0), (1, 1), (20, 20))
        >>> round(float(s.volume.sum()), 12)   # sqrt(det) * area = 2
        2.0
        """
        shape = (int(shape[0]), int(shape[1]))
        if min(shape) < 2:
            raise ValueError(f"shape must be at least (2, 2), got {shape}")
        if free is None:
            free = np.ones(shape, dtype=bool)
        free = np.asarray(free)
        if free.shape != shape:
            raise ValueError(f"free has shape {free.shape}, expected {shape}")
        if not callable(metric):
            const = np.asarray(metric, dtype=float)
            if const.shape != (2, 2):
                raise ValueError(f"a constant metric must have shape (2, 2), got {const.shape}")
            _check_metric_values(const[None], "(constant metric)")
            metric = _constant_metric(const)
        for p in periodic:
            if p and min(shape) < 3:
                raise ValueError("a periodic axis needs at least 3 cells")
        return cls(
            free, lower, upper, metric, periodic=periodic, connectivity=connectivity,
            name=name, direction=direction,
        )

    @classmethod
    def sphere(
        cls,
        shape: tuple[int, int] = (300, 600),
        cap: float = 0.05,
        radius: float = 1.0,
        *,
        connectivity: int = 16,
        direction: str = "path_average",
    ) -> "GridSpace":
        """The whole 2-sphere in the chart ``x`` = polar angle, ``y`` = longitude.

        The chart is ``x in (0, pi)``, ``y in [0, 2 pi)`` with metric
        ``radius^2 diag(1, sin^2 x)``, wrapped in ``y``.  The rows of cells whose centres lie
        within ``cap`` radians of a pole are removed (the metric degenerates there), and
        'invisible' edges join each vertex of the first (last) remaining row to the
        diametrically opposite vertex of that row, with the length of the great-circle
        arc over the pole (the paper's Fig. 6).

        Parameters
        ----------
        shape : (int, int)
            Cells along the polar angle and the longitude; the latter must be even.
        cap : float
            Polar-cap radius in radians.
        radius : float
            Sphere radius.
        connectivity : {8, 16}
            16 by default: on an 8-connected grid the first-edge directions are biased
            enough that 4 robots settle into a squashed tetrahedron.

        Examples
        --------
        >>> s = GridSpace.sphere((60, 120))
        >>> round(float(s.volume.sum()), 2)     # 4 pi minus the two polar caps' rows
        12.55
        """
        nx, ny = int(shape[0]), int(shape[1])
        if ny % 2:
            raise ValueError(f"sphere longitude cells must be even, got {ny}")
        if not (0 <= cap < np.pi / 4):
            raise ValueError(f"cap must be in [0, pi/4), got {cap}")
        if radius <= 0:
            raise ValueError(f"radius must be positive, got {radius}")
        xs = (np.arange(nx) + 0.5) * np.pi / nx
        free = np.broadcast_to(((xs > cap) & (xs < np.pi - cap))[:, None], (nx, ny)).copy()
        r2 = radius * radius

        def metric(p: np.ndarray) -> np.ndarray:
            g = np.zeros((p.shape[0], 2, 2))
            g[:, 0, 0] = r2
            g[:, 1, 1] = r2 * np.sin(p[:, 0]) ** 2
            return g

        def extra(space: "GridSpace") -> _Extra:
            rows = np.flatnonzero(free[:, 0])
            src, dst, cost, direc = [], [], [], []
            for row, sign, arc in (
                (rows[0], -1.0, 2 * xs[rows[0]]),
                (rows[-1], 1.0, 2 * (np.pi - xs[rows[-1]])),
            ):
                j = np.arange(ny)
                a = space._index[row, j]
                b = space._index[row, (j + ny // 2) % ny]
                src.append(a)
                dst.append(b)
                cost.append(np.full(ny, radius * arc))
                direc.append(np.tile([sign, 0.0], (ny, 1)))
            return _Extra(
                np.concatenate(src), np.concatenate(dst), np.concatenate(cost),
                np.concatenate(direc),
            )

        def wrap(p: np.ndarray) -> np.ndarray:
            p = np.array(p, dtype=float, copy=True)
            x = np.mod(p[..., 0], 2 * np.pi)
            over = x > np.pi  # passed over a pole: reflect and turn half way round
            p[..., 0] = np.where(over, 2 * np.pi - x, x)
            p[..., 1] = np.mod(p[..., 1] + np.where(over, np.pi, 0.0), 2 * np.pi)
            return p

        # x-mod-2pi above handles both poles: x<0 maps to x+2pi>pi -> 2pi-(x+2pi) = -x.
        return cls(
            free, (0.0, 0.0), (np.pi, 2 * np.pi), metric, periodic=(False, True),
            connectivity=connectivity, name="sphere", direction=direction,
            _extra=extra, _wrap=wrap,
        )

    @classmethod
    def sphere_patch(
        cls,
        x: tuple[float, float] = (np.pi / 16, 3 * np.pi / 4),
        y: tuple[float, float] = (np.pi / 16, 3 * np.pi / 4),
        shape: tuple[int, int] = (200, 200),
        *,
        connectivity: int = 16,
        direction: str = "path_average",
    ) -> "GridSpace":
        """A patch of the unit sphere, metric ``diag(1, sin^2 x)`` (the paper's Fig. 5).

        16-connected by default: on a curved metric shortest paths have no exact ties, so
        averaging cannot undo the 8-neighbour quantisation of the first edge (measured on a
        150 x 150 patch: mean direction error 15 degrees with 8 neighbours, 7 with 16).

        Examples
        --------
        >>> s = GridSpace.sphere_patch(shape=(100, 100))
        >>> exact = (np.cos(np.pi / 16) - np.cos(3 * np.pi / 4)) * (3 * np.pi / 4 - np.pi / 16)
        >>> bool(abs(s.volume.sum() - exact) < 1e-3 * exact)
        True
        """
        if not (0 < x[0] < x[1] < np.pi):
            raise ValueError(f"patch polar range must lie inside (0, pi), got {x}")
        return cls.from_metric(
            _sphere_metric, (x[0], y[0]), (x[1], y[1]), shape, connectivity=connectivity,
            direction=direction, name="sphere_patch",
        )

    @classmethod
    def torus(
        cls,
        R: float = 2.0,
        r: float = 1.0,
        shape: tuple[int, int] = (100, 200),
        free: np.ndarray | None = None,
        *,
        connectivity: int = 16,
        direction: str = "path_average",
    ) -> "GridSpace":
        """A torus of radii ``R > r``: metric ``diag(r^2, (R + r cos x)^2)``, both axes wrap.

        ``x`` is the angle around the tube (``x = 0`` on the outer equator), ``y`` the angle
        around the axis; both in ``[0, 2 pi)``.  16-connected by default (a curved metric;
        see :meth:`sphere_patch`).

        Examples
        --------
        >>> t = GridSpace.torus(2.0, 1.0, (60, 120))
        >>> round(float(t.volume.sum() / (4 * np.pi ** 2 * 2.0 * 1.0)), 6)
        1.0
        """
        if not (R > r > 0):
            raise ValueError(f"torus radii must satisfy R > r > 0, got R={R}, r={r}")

        def metric(p: np.ndarray) -> np.ndarray:
            g = np.zeros((p.shape[0], 2, 2))
            g[:, 0, 0] = r * r
            g[:, 1, 1] = (R + r * np.cos(p[:, 0])) ** 2
            return g

        space = cls.from_metric(
            metric, (0.0, 0.0), (2 * np.pi, 2 * np.pi), shape, free=free,
            periodic=(True, True), connectivity=connectivity, direction=direction,
            name="torus",
        )
        space.radii = (float(R), float(r))
        return space

    # ------------------------------------------------------------------ geometry queries
    def metric(self, points: np.ndarray, *, _where: str = "") -> np.ndarray:
        """Metric tensor at chart points.

        Parameters
        ----------
        points : array_like, shape (M, 2) or (2,)

        Returns
        -------
        ndarray, shape (M, 2, 2) (or (2, 2) for a single point)
        """
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        p = p.reshape(-1, 2)
        if self._metric is None:
            g = np.broadcast_to(np.eye(2), (p.shape[0], 2, 2)).copy()
        else:
            g = np.asarray(self._metric(p), dtype=float)
            if g.shape == (2, 2):
                g = np.broadcast_to(g, (p.shape[0], 2, 2)).copy()
            where = _where or "at the requested points"
            _check_metric_values(g, where)
        return g[0] if single else g

    def wrap(self, points: np.ndarray) -> np.ndarray:
        """Map chart points back into the chart (periodic axes, passes over sphere poles)."""
        p = np.asarray(points, dtype=float)
        if self._wrap_fn is not None:
            return self._wrap_fn(p)
        p = p.copy()
        for a in range(2):
            if self.periodic[a]:
                span = self.upper[a] - self.lower[a]
                p[..., a] = self.lower[a] + np.mod(p[..., a] - self.lower[a], span)
        return p

    def chart_delta(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Chart displacement ``b - a``, taking the short way round periodic axes."""
        d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
        for ax in range(2):
            if self.periodic[ax]:
                span = self.upper[ax] - self.lower[ax]
                d[..., ax] = (d[..., ax] + span / 2) % span - span / 2
        return d

    def cell_of(self, points: np.ndarray) -> np.ndarray:
        """Grid indices ``(i, j)`` of the cells containing chart points; raises outside."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        q = self.wrap(p) if self._wraps else p
        ij = np.empty(q.shape, dtype=np.int64)
        bad = cells_of(q, self.lower, self.spacing, self.upper, self.shape[0], self.shape[1], ij)
        if bad < -1:
            raise ValueError("point coordinates must be finite (got NaN or inf)")
        if bad >= 0:
            raise ValueError(
                f"point {p[bad].tolist()} lies outside the chart "
                f"[{self.lower[0]}, {self.upper[0]}] x [{self.lower[1]}, {self.upper[1]}]"
            )
        return ij

    def vertex_of_cell(self, i: int, j: int) -> int:
        """Vertex index of grid cell ``(i, j)``, or ``-1`` if the cell is not free."""
        return int(self._index[i, j])

    def nearest_vertex(self, points: np.ndarray) -> np.ndarray | int:
        """Vertex whose cell contains each point (``-1`` where that cell is an obstacle).

        Parameters
        ----------
        points : array_like, shape (M, 2) or (2,)

        Returns
        -------
        int or ndarray of int, shape (M,)
        """
        single = np.asarray(points).ndim == 1
        ij = self.cell_of(points)
        v = self._index[ij[:, 0], ij[:, 1]]
        return int(v[0]) if single else v

    def is_free(self, points: np.ndarray) -> np.ndarray:
        """Whether each chart point lies inside the chart in a free cell."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        ok = np.all(np.isfinite(p), axis=1)
        out = np.zeros(p.shape[0], dtype=bool)
        if ok.any():
            q = self.wrap(p[ok])
            rel = np.floor((q - self.lower) / self.spacing).astype(np.int64)
            inside = np.all((rel >= 0) & (rel < np.array(self.shape)), axis=1)
            res = np.zeros(q.shape[0], dtype=bool)
            res[inside] = self.free[rel[inside, 0], rel[inside, 1]]
            out[ok] = res
        return out

    def to_grid(self, values: np.ndarray, fill: float = np.nan) -> np.ndarray:
        """Lay per-vertex values back onto the grid (for plotting); obstacles get ``fill``.

        Examples
        --------
        >>> import numpy as np
        >>> s = GridSpace.plane(np.array([[True, False], [True, True]]))
        >>> s.to_grid(np.arange(3.0)).tolist()
        [[0.0, nan], [1.0, 2.0]]
        """
        values = np.asarray(values)
        if values.shape[0] != self.n_vertices:
            raise ValueError(
                f"values has length {values.shape[0]}, expected one per vertex ({self.n_vertices})"
            )
        dtype = np.result_type(values.dtype, np.asarray(fill).dtype)
        grid = np.full(self.shape + values.shape[1:], fill, dtype=dtype)
        grid[self.cells[:, 0], self.cells[:, 1]] = values
        return grid

    def edge_vectors(self, vertex: int) -> np.ndarray:
        """Chart direction of each edge slot out of ``vertex``, shape (K, 2).

        Regular slots give the grid displacement; the extra slot (sphere caps) gives the
        direction in which the invisible edge leaves the vertex.
        """
        vec = (self.offsets * self.spacing).astype(float)
        if self._extra_direction is not None:
            vec = np.vstack([vec, self._extra_direction[vertex]])
        return vec

    def to_csr(self):
        """The graph as a ``scipy.sparse.csr_matrix`` of edge costs (for baselines)."""
        from scipy.sparse import csr_matrix

        costs = self.costs.ravel()  # a reweighted view's, blocked edges at inf
        rows = np.repeat(np.arange(self.n_vertices), self.neighbors.shape[1])
        cols = self.neighbors.ravel()
        keep = (cols >= 0) & np.isfinite(costs)
        return csr_matrix(
            (costs[keep], (rows[keep], cols[keep])),
            shape=(self.n_vertices, self.n_vertices),
        )

    def __repr__(self) -> str:
        return (
            f"GridSpace({self.name}, shape={self.shape}, vertices={self.n_vertices}, "
            f"connectivity={self.connectivity}, periodic={self.periodic})"
        )

    def reweighted(self, zeta=None, blocked=None) -> "ReweightedSpace":
        """A view of this space with an isotropic weight ``zeta`` per cell and cells removed.

        The view's metric is ``zeta(x) * eta(x)`` (``zeta(x) * I`` on the plane), with
        ``zeta`` interpolated bilinearly from the cell centres, so an edge ``e`` costs its
        base length times ``sqrt(zeta)`` at the edge midpoint: the mean of the two cells of
        an axial edge, of the four cells round a diagonal's corner, of the two cells a
        16-neighbour edge crosses -- what :meth:`from_metric` gives for that metric.  The
        costs are formed inside the sweep from the per-cell array, so building a view costs
        one compiled pass over ``zeta`` (about 0.3 ms on a 284 x 333 map), not a new graph.

        Blocked cells leave the graph: no edge enters them, no diagonal cuts their corner,
        they are never a site and :func:`geodesic_voronoi` gives them owner ``-1``.  Vertex
        indexing stays this space's (density arrays keep their length), and the area
        element ``volume`` is this space's too: ``zeta`` shapes distances only (the
        exploration functional integrates ``phi`` against the floor's own area).

        The view shares this space's topology and sweep scratch arrays (one sweep at a
        time per base space; copy the base for threads).

        Parameters
        ----------
        zeta : array_like, optional
            Positive finite weights, one per vertex, shape ``(N,)``, or a grid of shape
            ``self.shape`` (values on non-free cells are ignored).  Default 1.
        blocked : array_like of bool, optional
            Cells to remove, shape ``(N,)`` or ``self.shape``.

        Returns
        -------
        ReweightedSpace

        Raises
        ------
        ValueError
            For a wrong shape, NaN, infinite, zero or negative weights, or a non-boolean
            ``blocked``.

        Examples
        --------
        >>> import numpy as np
        >>> from coverage_env.geometry import GridSpace, geodesic_voronoi
        >>> base = GridSpace.plane(np.ones((20, 10), bool), cell_size=0.1)
        >>> zeta = np.ones(base.shape); zeta[10:] = 0.25          # right half: half as long
        >>> view = base.reweighted(zeta)
        >>> t = geodesic_voronoi(view, [[0.55, 0.55], [1.45, 0.55]])
        >>> bool((t.owner == 1).sum() > (t.owner == 0).sum())     # the cheap side grows
        True
        >>> blocked = np.zeros(base.shape, bool); blocked[:, 5] = True
        >>> t = geodesic_voronoi(base.reweighted(blocked=blocked), [[0.55, 0.25]])
        >>> int((t.owner < 0).sum())                               # the wall row and beyond
        100
        """
        return ReweightedSpace(self, zeta, blocked)

    # ------------------------------------------------------------------ construction
    def _build_edges(self) -> None:
        n, k = self.n_vertices, len(self.offsets)
        nbr = np.full((n, k), -1, dtype=np.int64)
        cost = np.full((n, k), np.inf)
        shape = np.array(self.shape)
        ci, cj = self.cells[:, 0], self.cells[:, 1]

        def lookup(di: int, dj: int) -> np.ndarray:
            ti, tj = ci + di, cj + dj
            ok = np.ones(n, dtype=bool)
            if self.periodic[0]:
                ti = np.mod(ti, shape[0])
            else:
                ok &= (ti >= 0) & (ti < shape[0])
            if self.periodic[1]:
                tj = np.mod(tj, shape[1])
            else:
                ok &= (tj >= 0) & (tj < shape[1])
            out = np.full(n, -1, dtype=np.int64)
            out[ok] = self._index[ti[ok], tj[ok]]
            return out

        for col, (di, dj) in enumerate(self.offsets):
            tgt = lookup(di, dj)
            ok = tgt >= 0
            for ai, aj in _corner_cells(int(di), int(dj)):
                ok &= lookup(ai, aj) >= 0
            e = np.array([di, dj], dtype=float) * self.spacing
            idx = np.flatnonzero(ok)
            if idx.size:
                mid = self.coords[idx] + 0.5 * e
                g = self.metric(mid, _where="at the edge midpoints")
                length = np.sqrt(np.einsum("i,mij,j->m", e, g, e))
                nbr[idx, col] = tgt[idx]
                cost[idx, col] = length
        self.neighbors = nbr.astype(np.int32)
        self.costs = cost

    def _add_extra_edges(self, extra: _Extra) -> None:
        n = self.n_vertices
        if np.bincount(extra.src, minlength=n).max() > 1:
            raise ValueError("at most one extra edge per vertex is supported")
        col_n = np.full((n, 1), -1, dtype=np.int32)
        col_c = np.full((n, 1), np.inf)
        direc = np.zeros((n, 2))
        col_n[extra.src, 0] = extra.dst
        col_c[extra.src, 0] = extra.cost
        direc[extra.src] = extra.direction
        self.neighbors = np.hstack([self.neighbors, col_n])
        self.costs = np.hstack([self.costs, col_c])
        self._extra_direction = direc

    def _build_kernel_layout(self) -> None:
        """Padded flat layout walked by the compiled sweep (see ``_kernels``)."""
        pad = 2
        nx, ny = self.shape
        px, py = nx + 2 * pad, ny + 2 * pad
        self._stride = py
        n_pad = px * py
        pidx = (self.cells[:, 0] + pad) * py + (self.cells[:, 1] + pad)
        # remap: padded cell -> padded index of the vertex there (ghosts wrap periodic axes)
        gi, gj = np.meshgrid(np.arange(px) - pad, np.arange(py) - pad, indexing="ij")
        ok = np.ones((px, py), dtype=bool)
        for ax, g, size in ((0, gi, nx), (1, gj, ny)):
            if self.periodic[ax]:
                g %= size
            else:
                ok &= (g >= 0) & (g < size)
        vid = np.full((px, py), -1, dtype=np.int64)
        vid[ok] = self._index[gi[ok], gj[ok]]
        remap = np.full((px, py), -1, dtype=np.int64)
        has = vid >= 0
        remap[has] = ((gi[has] + pad) * py + (gj[has] + pad))
        self._remap = remap.ravel().astype(np.int32)
        self._pidx = pidx.astype(np.int64)
        K = len(self.offsets)
        self._poff = (self.offsets[:, 0] * py + self.offsets[:, 1]).astype(np.int64)
        exists = self.neighbors[:, :K] >= 0
        bits = (exists.astype(np.uint32) << np.arange(K, dtype=np.uint32)).sum(axis=1, dtype=np.uint32)
        emask = np.zeros(n_pad, dtype=np.uint32)
        xdst = np.zeros(1, dtype=np.int32)
        xcost = np.zeros(1)
        if self.neighbors.shape[1] > K:
            has_x = self.neighbors[:, K] >= 0
            bits |= has_x.astype(np.uint32) << np.uint32(K)
            xdst = np.zeros(n_pad, dtype=np.int32)
            xcost = np.zeros(n_pad)
            xdst[pidx[has_x]] = pidx[self.neighbors[has_x, K]]
            xcost[pidx[has_x]] = self.costs[has_x, K]
        emask[pidx] = bits
        # signed (unsigned shifts make numba promote to float), and as narrow as the bits
        # allow: the sweeps load it once per vertex (int8 on an 8-connected plane: 6 % of an
        # office sweep, measured); the sign-extended top bit still reads as bit K - 1
        top = int(bits.max(initial=0))
        width = 8 if top < 1 << 8 else 16 if top < 1 << 16 else 32
        emask = emask.astype(f"uint{width}").view(f"int{width}")
        self._emask, self._xdst, self._xcost = emask, xdst, xcost
        # cells averaged at each slot's edge midpoint (bilinear weights from cell centres),
        # read by the sweep only on reweighted views: the two ends of an axial edge, the
        # four cells round a diagonal's corner, the two cells a knight move crosses
        zoff = np.zeros((K, 4), dtype=np.int64)
        for j, (di, dj) in enumerate(self.offsets):
            corners = _corner_cells(int(di), int(dj))
            if not corners:
                cells = [(0, 0), (di, dj)] * 2
            elif abs(di) == 1 and abs(dj) == 1:
                cells = [(0, 0), (di, dj)] + corners
            else:
                cells = corners * 2
            zoff[j] = [a * py + b for a, b in cells]
        self._zoff = zoff
        self._any_blocked = False
        self._zw = None  # per-cell weights: reweighted views only (the sweeps branch on it)
        # deduplicated cost rows (missing edges are masked off, so store them as 0)
        table = np.where(exists, self.costs[:, :K], 0.0)
        ctab, inverse = _unique_rows(table)
        merged = ctab.max(axis=0, initial=0.0)
        if np.all((ctab == 0.0) | (ctab == merged)):
            # one cost per slot (the plane: rows differ only in masked-off edges): one row,
            # and no row index per vertex for the sweeps to load (``crow`` None, pruned)
            self._ctab, self._crow = np.ascontiguousarray(merged[None]), None
        else:
            crow = np.zeros(n_pad, dtype=np.int32)
            crow[pidx] = inverse.reshape(-1).astype(np.int32)
            self._ctab, self._crow = np.ascontiguousarray(ctab), crow
        self._n_pad = n_pad


def _unique_rows(table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(table, axis=0, return_inverse=True)``, fast: unique 1-D hashes of the
    rows, verified (with the exact but slow row sort as the fallback on a collision)."""
    key = table @ np.random.default_rng(0).uniform(1.0, 2.0, table.shape[1])
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    rows = table[first]
    if np.array_equal(rows[inverse], table):
        return rows, inverse
    rows, inverse = np.unique(table, axis=0, return_inverse=True)
    return rows, inverse.reshape(-1)


def _constant_metric(const: np.ndarray) -> MetricFunction:
    def metric(p: np.ndarray) -> np.ndarray:
        return np.broadcast_to(const, (p.shape[0], 2, 2)).copy()

    return metric


def _sphere_metric(p: np.ndarray) -> np.ndarray:
    g = np.zeros((p.shape[0], 2, 2))
    g[:, 0, 0] = 1.0
    g[:, 1, 1] = np.sin(p[:, 0]) ** 2
    return g


def _weight_input(space: GridSpace, values, name: str, dtype) -> tuple[bool, np.ndarray]:
    """``values`` per vertex, shape ``(N,)``, or as a grid of ``space.shape`` (raveled), or
    a scalar (a constant grid): ``(is_grid, flat array)`` for ``_kernels.fill_weights``,
    which checks the values.  Here: shape and dtype."""
    a = np.asarray(values)
    if dtype is bool and a.dtype != bool:
        raise ValueError(f"{name} must be a boolean array, got dtype {a.dtype}")
    if dtype is not bool:
        a = a.astype(np.float64, copy=False)
    if a.ndim == 0:
        return False, np.full(space.n_vertices, a[()])
    if a.shape == space.shape and a.shape != (space.n_vertices,):
        return True, a.ravel()
    if a.shape == (space.n_vertices,):
        return False, a
    raise ValueError(
        f"{name} has shape {np.shape(values)}, expected ({space.n_vertices},) "
        f"(one value per free vertex) or the grid shape {space.shape}"
    )


class ReweightedSpace(GridSpace):
    """A :class:`GridSpace` seen through a per-cell isotropic weight, with cells blocked.

    Made by :meth:`GridSpace.reweighted`; see there.  Everything that takes a space
    (:func:`~coverage_env.geometry.geodesic_voronoi`, :func:`coverage_functional`,
    :func:`coverage_gradient`, :func:`cell_moments`, :func:`lloyd`) takes a view.

    Attributes
    ----------
    base : GridSpace
        The space viewed.
    zeta : ndarray, shape (N,)
        The weight at each vertex (read-only).
    blocked : ndarray of bool, shape (N,)
        Removed vertices (read-only).
    min_cost, max_cost : float
        Bounds on the edge costs (``sqrt`` of the extreme weights times the base's), which
        size the sweep's bucket queue.
    """

    def __init__(self, base: GridSpace, zeta=None, blocked=None) -> None:  # noqa: D107
        if isinstance(base, ReweightedSpace):
            base = base.base
        self.__dict__.update(base.__dict__)  # shared topology, layout and scratch
        self.base = base
        n = base.n_vertices
        z_grid, zarr = _weight_input(base, 1.0 if zeta is None else zeta, "zeta", float)
        b_grid, barr = _weight_input(base, False if blocked is None else blocked, "blocked", bool)
        zw = np.full(base._n_pad, np.inf)
        z = np.empty(n)
        b = np.empty(n, dtype=bool)
        ext = np.empty(3)
        bad = fill_weights(zarr, z_grid, barr, b_grid, base._flat, base._pidx, zw, z, b, ext)
        if bad >= 0:
            value = float(zarr[base._flat[bad]] if z_grid else zarr[bad])
            what = "finite (got NaN or inf)" if not np.isfinite(value) else f"positive, got {value}"
            raise ValueError(f"zeta must be {what} at vertex {bad} (cell {tuple(base.cells[bad].tolist())})")
        z.setflags(write=False)
        b.setflags(write=False)
        self.zeta, self.blocked = z, b
        self._any_blocked = ext[2] < n
        if base.periodic[0] or base.periodic[1]:  # ghost cells carry the wrapped value
            zw = np.where(base._remap >= 0, zw[np.maximum(base._remap, 0)], np.inf)
        self._zw = zw
        zmin, zmax = (float(ext[0]), float(ext[1])) if ext[2] > 0 else (1.0, 1.0)
        self.min_cost = base.min_cost * float(np.sqrt(zmin))
        self.max_cost = base.max_cost * float(np.sqrt(zmax))
        self.name = f"{base.name}, reweighted"

    # the base's attributes that change meaning under the weight
    @property
    def costs(self) -> np.ndarray:
        """Edge costs of the view, shape (N, K) (``inf`` where absent or blocked); built on
        demand with numpy (the sweep forms them itself)."""
        K = len(self.offsets)
        base = self.base
        zs = self._zw[self._pidx[:, None, None] + self._zoff[None]].sum(axis=2)
        c = base.costs.copy()
        ends = self._zw[self._pidx[:, None]] + np.where(base.neighbors[:, :K] >= 0, self._zw[self._pidx[:, None] + self._poff[None]], 0.0)
        with np.errstate(invalid="ignore"):
            c[:, :K] = base.costs[:, :K] * np.sqrt(0.25 * zs) + 0.0 * ends  # inf at blocked ends
        if c.shape[1] > K:
            has = base.neighbors[:, K] >= 0
            src = self._pidx[has]
            zx = self._zw[src] + self._zw[self._xdst[src]]
            c[has, K] = base.costs[has, K] * np.sqrt(0.5 * zx)
        c[~np.isfinite(c)] = np.inf
        return c

    @property
    def metric_at_vertices(self) -> np.ndarray:
        return self.zeta[:, None, None] * self.base.metric_at_vertices

    def zeta_at(self, points) -> np.ndarray:
        """``zeta`` at chart points, interpolated bilinearly from the cell centres.

        Cells that are blocked or not free carry no weight (the rest are renormalised), so a
        point in a free cell always gets a positive finite value.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        q = self.wrap(p) if self._wraps else p
        out = np.empty(q.shape[0])
        zeta_points(self._zw, self._stride, self.lower, self.spacing, self.upper, self._index, self.zeta, q, out)
        if np.isnan(out).any():
            self.cell_of(p[np.isnan(out)])  # raises: a point off the chart, or not finite
        return out

    def metric(self, points, *, _where: str = "") -> np.ndarray:
        p = np.asarray(points, dtype=float)
        g = self.base.metric(p, _where=_where)
        z = self.zeta_at(p.reshape(-1, 2))
        return z[0] * g if p.ndim == 1 else z[:, None, None] * g

    def is_free(self, points) -> np.ndarray:
        """Inside the chart in a free cell that is not blocked."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        out = self.base.is_free(p)
        if self._any_blocked and out.any():
            v = self.base.nearest_vertex(p[out])
            out[np.flatnonzero(out)] = ~self.blocked[v]
        return out

    def reweighted(self, zeta=None, blocked=None) -> "ReweightedSpace":
        """A new view of the same base (weights are not compounded)."""
        return ReweightedSpace(self.base, zeta, blocked)

    def __repr__(self) -> str:
        return (f"ReweightedSpace({self.base!r}, zeta in [{float(self.zeta.min()):.3g}, "
                f"{float(self.zeta.max()):.3g}], blocked={int(self.blocked.sum())})")
