"""Occupancy maps: loading (ROS ``map_server`` format, built-in maps), components, resampling.

Array convention
----------------
:class:`OccupancyMap` stores a bool grid ``free`` of shape ``(nx, ny)`` indexed
``free[ix, iy]``: the **first index is x** (columns of the image, left to right) and the
**second index is y** (rows of the image, *bottom to top*). ``free[0, 0]`` is the lower-left
cell of the map, i.e. the *last* row, first column of the image file. This is the
``map_server`` image transposed and flipped: ``free = image_free[::-1, :].T``.

Cell ``(ix, iy)`` covers the square ``[ix, ix + 1) x [iy, iy + 1)`` times ``resolution`` in the
map's *local* frame (metres, axes along the grid). ``origin = (x0, y0, yaw)`` is the pose of
that local frame in the world, exactly as in ``map_server``: the lower-left corner of cell
``(0, 0)`` sits at ``(x0, y0)`` and the grid's x axis points at angle ``yaw``. The centre of cell
``(ix, iy)`` is therefore::

    world = (x0, y0) + R(yaw) @ ((ix + 0.5) * resolution, (iy + 0.5) * resolution)

Use :meth:`OccupancyMap.cell_to_world` / :meth:`OccupancyMap.world_to_cell` (and the
``_local`` variants, which ignore the origin) rather than redoing this by hand.

Everything that is not *free* (occupied or unknown) is an obstacle.

Built-in maps
-------------
:func:`builtin_maps` lists the maps shipped in the package's ``assets/maps``: the drawn
``lshape`` and ``office`` (``assets/maps/<name>.yaml``) and the real floor plans ``intel``,
``levine``, ``stata`` and ``willow`` (``assets/maps/<name>/``, each folder holding one
``map_server`` YAML, its image and its licence; ``assets/maps/README.md`` gives source,
licence and attribution). In a wheel the folder is ``coverage_env/assets/maps``; in a source
checkout or an editable install it is the repository's top-level ``assets/maps``
(:func:`coverage_env._assets.assets_dir`). Settings the real maps need:

=========  ===========================================================================
``willow`` ``keep_largest=True`` (laser leaks through windows: spikes and islands)
``intel``  none (three grey levels only); its 0.05 m resolution is assumed
``levine`` ``free_thresh=0.1``: its outside is light grey (216, p = 0.153), free under
           ``map_server``'s default 0.196, and joins the corridors
``stata``  none; its origin has a yaw of 3.14 (handled by the coordinate methods)
=========  ===========================================================================

Large mostly-empty grids (Levine is 2048 x 2048 cells, most of them outside the building)
shrink with :meth:`OccupancyMap.cropped` / ``load_map(..., crop_margin=...)``.

Example
-------
>>> from coverage_env.maps import load_map
>>> m = load_map("lshape")
>>> m.shape, m.resolution
((200, 200), 0.05)
>>> bool(m.free[0, 0]), bool(m.free[10, 10])   # wall corner, free floor
(False, True)
>>> levine = load_map("levine", free_thresh=0.1, crop_margin=2.0)   # corridors, 2 m around
>>> levine.shape, levine.resolution
((732, 509), 0.05)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from .._assets import assets_dir

__all__ = [
    "OccupancyMap",
    "load_map",
    "read_map_server",
    "builtin_maps",
    "largest_component",
    "DRAWN_MAPS",
    "REAL_MAPS",
]


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A 2-D occupancy grid: which cells are free, how big a cell is, and where the grid sits.

    Parameters
    ----------
    free : numpy.ndarray
        Bool array of shape ``(nx, ny)``, indexed ``free[ix, iy]`` (x first, y second, ``iy = 0``
        is the bottom edge). True = free space; everything else is an obstacle.
    resolution : float
        Cell edge length in metres (> 0).
    origin : tuple of float
        ``(x, y, yaw)``: world pose of the lower-left corner of cell ``(0, 0)``
        (``map_server`` convention).
    name : str
        A label (the built-in name or the YAML file's stem).
    source : pathlib.Path or None
        The file the map was read from, if any.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.maps import OccupancyMap
    >>> m = OccupancyMap(np.ones((4, 3), bool), resolution=0.5, origin=(1.0, 2.0, 0.0))
    >>> m.cell_to_world(0, 0)
    array([1.25, 2.25])
    >>> m.world_to_cell(2.9, 2.1)
    array([3, 0])
    """

    free: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = ""
    source: Path | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        free = np.asarray(self.free)
        if free.ndim != 2:
            raise ValueError(f"OccupancyMap.free must be 2-D, got shape {free.shape}")
        free = np.array(free, dtype=bool, order="C", copy=True)  # own copy: read-only below
        free.setflags(write=False)
        object.__setattr__(self, "free", free)
        res = float(self.resolution)
        if not (math.isfinite(res) and res > 0):
            raise ValueError(f"OccupancyMap.resolution must be > 0, got {self.resolution!r}")
        object.__setattr__(self, "resolution", res)
        origin = tuple(float(v) for v in self.origin)
        if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
            raise ValueError(f"OccupancyMap.origin must be 3 finite numbers, got {self.origin!r}")
        object.__setattr__(self, "origin", origin)

    # ------------------------------------------------------------------ basic properties
    @property
    def shape(self) -> tuple[int, int]:
        """``(nx, ny)``: number of cells along x and along y."""
        return self.free.shape  # type: ignore[return-value]

    @property
    def n_free(self) -> int:
        """Number of free cells."""
        return int(self.free.sum())

    @property
    def size_m(self) -> tuple[float, float]:
        """Extent of the grid in metres, ``(nx * resolution, ny * resolution)``."""
        nx, ny = self.shape
        return nx * self.resolution, ny * self.resolution

    @property
    def occupied(self) -> np.ndarray:
        """``~free``: the obstacle mask (occupied or unknown), same indexing as ``free``."""
        return ~self.free

    def __repr__(self) -> str:  # concise: the grid itself is large
        return (f"OccupancyMap(name={self.name!r}, shape={self.shape}, resolution={self.resolution}, "
                f"origin={self.origin}, n_free={self.n_free})")

    # ------------------------------------------------------------------ coordinates
    def _rot(self) -> tuple[float, float]:
        yaw = self.origin[2]
        return math.cos(yaw), math.sin(yaw)

    def local_to_world(self, local: Any) -> np.ndarray:
        """Map-local metres (grid axes, origin at the grid's lower-left corner) -> world metres.

        Parameters
        ----------
        local : array_like, shape (..., 2)

        Returns
        -------
        numpy.ndarray, shape (..., 2)
        """
        p = np.asarray(local, dtype=float)
        c, s = self._rot()
        x = self.origin[0] + c * p[..., 0] - s * p[..., 1]
        y = self.origin[1] + s * p[..., 0] + c * p[..., 1]
        return np.stack([x, y], axis=-1)

    def world_to_local(self, world: Any) -> np.ndarray:
        """World metres -> map-local metres (inverse of :meth:`local_to_world`)."""
        p = np.asarray(world, dtype=float)
        c, s = self._rot()
        dx, dy = p[..., 0] - self.origin[0], p[..., 1] - self.origin[1]
        return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)

    def cell_to_world(self, ix: Any, iy: Any = None) -> np.ndarray:
        """Centre of cell(s) ``(ix, iy)`` in world metres.

        Parameters
        ----------
        ix, iy : array_like of int
            Cell indices (broadcast together). Alternatively pass one array of shape
            ``(..., 2)`` as ``ix`` and leave ``iy`` out.

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            World ``(x, y)``.

        Examples
        --------
        >>> import numpy as np
        >>> from coverage_env.maps import OccupancyMap
        >>> OccupancyMap(np.ones((2, 2), bool), 0.1).cell_to_world([[0, 0], [1, 1]])
        array([[0.05, 0.05],
               [0.15, 0.15]])
        """
        idx = _pair(ix, iy)
        return self.local_to_world((idx + 0.5) * self.resolution)

    def world_to_cell(self, x: Any, y: Any = None) -> np.ndarray:
        """Index ``(ix, iy)`` of the cell containing world point(s) ``(x, y)`` (floor; may be
        out of bounds -- check with :meth:`in_bounds`).

        Returns
        -------
        numpy.ndarray of int, shape (..., 2)
        """
        loc = self.world_to_local(_pair(x, y))
        return np.floor(loc / self.resolution).astype(np.int64)

    def in_bounds(self, ix: Any, iy: Any = None) -> np.ndarray:
        """Whether cell indices lie inside the grid."""
        idx = np.asarray(_pair(ix, iy))
        nx, ny = self.shape
        return (idx[..., 0] >= 0) & (idx[..., 0] < nx) & (idx[..., 1] >= 0) & (idx[..., 1] < ny)

    def is_free_world(self, x: Any, y: Any = None) -> np.ndarray:
        """Whether world point(s) fall in a free cell (outside the grid counts as not free)."""
        idx = self.world_to_cell(x, y)
        ok = self.in_bounds(idx)
        nx, ny = self.shape
        ix = np.clip(idx[..., 0], 0, nx - 1)
        iy = np.clip(idx[..., 1], 0, ny - 1)
        return ok & self.free[ix, iy]

    # ------------------------------------------------------------------ derived maps
    def with_free(self, free: np.ndarray, name: str | None = None) -> "OccupancyMap":
        """A copy with another ``free`` grid of the same shape (same resolution and origin)."""
        free = np.asarray(free, dtype=bool)
        if free.shape != self.shape:
            raise ValueError(f"shape {free.shape} != map shape {self.shape}")
        return dataclasses.replace(self, free=free, name=self.name if name is None else name)

    def largest_component(self, exclude_border: bool = False) -> "OccupancyMap":
        """Keep only the largest 4-connected free component (see :func:`largest_component`)."""
        return self.with_free(largest_component(self.free, exclude_border=exclude_border))

    def component_at(self, x: float, y: float) -> "OccupancyMap":
        """Keep only the 4-connected free component containing world point ``(x, y)``.

        Raises
        ------
        ValueError
            If the point is not in a free cell.
        """
        ix, iy = (int(v) for v in self.world_to_cell(x, y))
        if not (0 <= ix < self.shape[0] and 0 <= iy < self.shape[1]) or not self.free[ix, iy]:
            raise ValueError(f"point ({x}, {y}) is not in a free cell of map {self.name!r}")
        labels, _ = ndimage.label(self.free)
        return self.with_free(labels == labels[ix, iy])

    def resample(self, cell_size: float, min_free_fraction: float = 0.5) -> "OccupancyMap":
        """Pool onto a coarser planning grid with cells ``cell_size`` metres wide.

        Coarse cell ``k`` along an axis covers the fine cells ``floor(k r) .. floor((k + 1) r) - 1``
        with ``r = cell_size / resolution`` (so non-integer ratios work); cells of the coarse
        grid that stick out past the fine grid count the missing part as obstacle. A coarse cell
        is free when at least ``min_free_fraction`` of its area is free (``1.0`` = only
        entirely free cells, conservative; small values keep narrow doors open).

        Parameters
        ----------
        cell_size : float
            New cell edge in metres; must be >= the current ``resolution``.
        min_free_fraction : float
            Threshold in ``(0, 1]``.

        Returns
        -------
        OccupancyMap
            Same ``origin``; ``resolution = cell_size``; shape
            ``ceil(n * resolution / cell_size)`` per axis.

        Examples
        --------
        >>> from coverage_env.maps import load_map
        >>> coarse = load_map("office").resample(0.25)
        >>> coarse.shape, coarse.resolution
        ((57, 67), 0.25)
        """
        cell_size = float(cell_size)
        if not (math.isfinite(cell_size) and cell_size > 0):
            raise ValueError(f"cell_size must be > 0, got {cell_size!r}")
        if cell_size < self.resolution * (1 - 1e-9):
            raise ValueError(f"cell_size {cell_size} is finer than the map resolution "
                             f"{self.resolution}; only coarsening is supported")
        if not (0.0 < min_free_fraction <= 1.0):
            raise ValueError(f"min_free_fraction must be in (0, 1], got {min_free_fraction!r}")
        r = cell_size / self.resolution
        frac = _pool_fraction(self.free, r)
        free = frac >= min_free_fraction - 1e-12
        return OccupancyMap(free, cell_size, self.origin, name=self.name, source=self.source)

    def cropped(self, margin: float) -> "OccupancyMap":
        """The map cut to the bounding box of its free cells, grown by ``margin`` metres.

        The box grows by ``ceil(margin / resolution)`` cells on every side (so at least
        ``margin`` metres of the map around the free space are kept) and is clipped to the
        grid: nothing is padded beyond the original image. No free cell is cut. Every kept
        cell keeps its world position: the new ``origin`` is the world position of the kept
        block's lower-left corner, with the same yaw (a rotated map's origin moves along its
        own axes). ``name`` and ``source`` are kept.

        Parameters
        ----------
        margin : float
            Metres of map to keep around the free cells' bounding box (>= 0). Pass at least
            the sensor radius when rays must be able to hit the walls around the free space.

        Returns
        -------
        OccupancyMap
            ``free`` equals ``self.free[ix0:ix1, iy0:iy1]``, and cell ``(i, j)`` of the crop is
            cell ``(i + ix0, j + iy0)`` of this map.

        Raises
        ------
        ValueError
            ``margin`` negative or not finite, or the map has no free cell.

        Examples
        --------
        >>> import numpy as np
        >>> from coverage_env.maps import OccupancyMap
        >>> f = np.zeros((10, 8), bool); f[4:6, 3:5] = True
        >>> m = OccupancyMap(f, 0.5, origin=(1.0, 2.0, 0.0))
        >>> c = m.cropped(1.0)                      # 1 m = 2 cells around the 2 x 2 free block
        >>> c.shape, c.origin
        ((6, 6), (2.0, 2.5, 0.0))
        >>> bool((c.cell_to_world(2, 2) == m.cell_to_world(4, 3)).all())
        True
        """
        margin = _check_margin(margin)
        if not self.free.any():
            raise ValueError(f"cannot crop map {self.name!r}: it has no free cell")
        k = int(math.ceil(margin / self.resolution - 1e-9)) if margin > 0 else 0
        xs = np.flatnonzero(self.free.any(axis=1))
        ys = np.flatnonzero(self.free.any(axis=0))
        nx, ny = self.shape
        ix0, ix1 = max(0, int(xs[0]) - k), min(nx, int(xs[-1]) + 1 + k)
        iy0, iy1 = max(0, int(ys[0]) - k), min(ny, int(ys[-1]) + 1 + k)
        if (ix0, iy0, ix1, iy1) == (0, 0, nx, ny):
            return self
        if ix0 == 0 and iy0 == 0:
            origin = self.origin
        else:
            x, y = self.local_to_world((ix0 * self.resolution, iy0 * self.resolution))
            origin = (float(x), float(y), self.origin[2])
        return OccupancyMap(self.free[ix0:ix1, iy0:iy1], self.resolution, origin,
                            name=self.name, source=self.source)

    def free_fraction(self, cell_size: float) -> np.ndarray:
        """Fraction of free area in each coarse cell of width ``cell_size`` (floats in [0, 1])."""
        return _pool_fraction(self.free, float(cell_size) / self.resolution)

    def distance_to_obstacle(self) -> np.ndarray:
        """Euclidean distance (metres) from each cell centre to the nearest non-free cell
        centre; 0 on obstacles. Cells outside the grid count as obstacles."""
        padded = np.pad(self.free, 1, constant_values=False)
        d = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
        return d * self.resolution


def _check_margin(margin: Any) -> float:
    if isinstance(margin, bool) or not isinstance(margin, (int, float, np.integer, np.floating)):
        raise ValueError(f"margin must be a number of metres >= 0, got {margin!r}")
    margin = float(margin)
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a finite number of metres >= 0, got {margin!r}")
    return margin


def _pair(a: Any, b: Any) -> np.ndarray:
    if b is None:
        arr = np.asarray(a)
        if arr.shape[-1:] != (2,):
            raise ValueError(f"expected an array of shape (..., 2), got {arr.shape}")
        return arr
    a, b = np.broadcast_arrays(np.asarray(a), np.asarray(b))
    return np.stack([a, b], axis=-1)


def _edges(n: int, r: float) -> np.ndarray:
    nc = max(1, int(math.ceil(n / r - 1e-9)))
    return np.floor(np.arange(nc + 1) * r + 1e-9).astype(np.int64)


def _pool_fraction(free: np.ndarray, r: float) -> np.ndarray:
    nx, ny = free.shape
    ex, ey = _edges(nx, r), _edges(ny, r)
    # Pad the fine grid with obstacle up to the last edge, then sum blocks with reduceat.
    px, py = int(ex[-1]), int(ey[-1])
    f = np.zeros((max(px, nx), max(py, ny)), dtype=np.int64)
    f[:nx, :ny] = free
    s = np.add.reduceat(np.add.reduceat(f, ex[:-1], axis=0), ey[:-1], axis=1)
    area = np.outer(np.diff(ex), np.diff(ey))
    return s / np.maximum(area, 1)


def largest_component(free: np.ndarray, exclude_border: bool = False) -> np.ndarray:
    """Keep only the largest 4-connected component of a bool free mask.

    4-connectivity (edge neighbours) is used, so two free regions touching only at a corner
    are separate: a robot cannot pass through a diagonal pinch.

    Parameters
    ----------
    free : numpy.ndarray of bool
    exclude_border : bool
        Ignore components that touch the edge of the grid. Use it for maps whose *outside*
        is drawn free and is closed off from the inside (the outside is then by far the
        largest component).
        Do not use it for SLAM maps whose interior leaks to the edge through windows
        (Willow Garage, Stata).

    Returns
    -------
    numpy.ndarray of bool
        Same shape; True only on the chosen component. All False when there is none.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.maps import largest_component
    >>> f = np.array([[1, 1, 0, 1]], bool)
    >>> largest_component(f)
    array([[ True,  True, False, False]])
    """
    free = np.asarray(free, dtype=bool)
    labels, n = ndimage.label(free)
    counts = np.bincount(labels.ravel(), minlength=n + 1)
    counts[0] = 0
    if exclude_border:
        edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
        counts[np.unique(edge)] = 0
    if counts.max(initial=0) == 0:
        return np.zeros_like(free)
    return labels == int(np.argmax(counts))


# ---------------------------------------------------------------------- loading
_DEFAULTS = {"negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}


#: The drawn built-in maps (``assets/maps/<name>.yaml``, made by ``make_builtin_maps.py``).
DRAWN_MAPS = ("lshape", "office")
#: The real floor plans shipped with the package (``assets/maps/<name>/``, one YAML each).
REAL_MAPS = ("intel", "levine", "stata", "willow")


def _folder_yamls(folder: Path) -> list[Path]:
    return sorted(folder.glob("*.yaml")) + sorted(folder.glob("*.yml"))


def _builtin_index() -> dict[str, Path]:
    """Name -> YAML of every shipped map: ``maps/<name>.yaml`` and ``maps/<name>/<one>.yaml``."""
    root = assets_dir() / "maps"
    index = {p.stem: p for p in root.glob("*.yaml")}
    for d in root.iterdir():
        if d.is_dir() and d.name not in index:
            yamls = _folder_yamls(d)
            if len(yamls) == 1:
                index[d.name] = yamls[0]
    return index


def builtin_maps(kind: str = "all") -> list[str]:
    """Names of the maps shipped with the package (``load_map(name)`` accepts them).

    Parameters
    ----------
    kind : {"all", "drawn", "real"}
        ``"drawn"``: the maps drawn in code (:data:`DRAWN_MAPS`: ``lshape``, ``office``);
        ``"real"``: the real floor plans (:data:`REAL_MAPS`: Intel lab, Levine Hall, MIT Stata
        basement, Willow Garage; see ``assets/maps/README.md`` for sources and licences);
        ``"all"``: both.

    Returns
    -------
    list of str
        Sorted names.

    Examples
    --------
    >>> from coverage_env.maps import builtin_maps
    >>> builtin_maps()
    ['intel', 'levine', 'lshape', 'office', 'stata', 'willow']
    >>> builtin_maps("drawn")
    ['lshape', 'office']
    """
    if kind not in ("all", "drawn", "real"):
        raise ValueError(f"kind must be 'all', 'drawn' or 'real', got {kind!r}")
    names = sorted(_builtin_index())
    if kind == "drawn":
        return [n for n in names if n in DRAWN_MAPS]
    if kind == "real":
        return [n for n in names if n in REAL_MAPS]
    return names


def load_map(name_or_path: str | Path, *, keep_largest: bool = False,
             exclude_border: bool = False, cell_size: float | None = None,
             min_free_fraction: float = 0.5, crop_margin: float | None = None,
             **overrides: Any) -> OccupancyMap:
    """Load a built-in map by name, a ``map_server`` YAML file, or a folder holding one.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        A built-in name (see :func:`builtin_maps`: ``"lshape"``, ``"office"``, and the real
        floor plans ``"intel"``, ``"levine"``, ``"stata"``, ``"willow"``), a path to a YAML
        file, or a directory containing exactly one ``*.yaml``. A name that is also an
        existing path in the working directory is read as the path.
    keep_largest : bool
        Keep only the largest free component (see :func:`largest_component`), applied at full
        resolution before any resampling.
    exclude_border : bool
        With ``keep_largest``: ignore components touching the grid's edge (for maps whose
        outside is drawn free and closed off from the inside).
    cell_size : float, optional
        If given, resample to this planning cell size (metres), see
        :meth:`OccupancyMap.resample`.
    min_free_fraction : float
        Passed to :meth:`OccupancyMap.resample`.
    crop_margin : float, optional
        If given, cut the map to its free cells' bounding box grown by this many metres
        (:meth:`OccupancyMap.cropped`), applied last: after ``keep_largest`` and after
        resampling, so the result equals ``load_map(...).cropped(crop_margin)`` and the
        planning cells are those of the uncropped map.
    **overrides
        ``negate``, ``occupied_thresh``, ``free_thresh``: replace the YAML's values (see
        :func:`read_map_server`).

    Returns
    -------
    OccupancyMap

    Raises
    ------
    FileNotFoundError
        Unknown name / missing YAML / missing image (the message names the file and field).
    ValueError
        Malformed YAML or field, or an image with no free cell.

    Examples
    --------
    >>> from coverage_env.maps import load_map
    >>> office = load_map("office")
    >>> office.shape
    (284, 333)
    >>> load_map("office", cell_size=0.1).shape
    (142, 167)
    >>> load_map("office", crop_margin=0.0).shape    # the outer wall goes, the floor stays
    (280, 329)
    """
    if crop_margin is not None:
        crop_margin = _check_margin(crop_margin)
    path = _resolve(name_or_path)
    m = read_map_server(path, **overrides)
    if keep_largest:
        m = m.largest_component(exclude_border=exclude_border)
        if not m.free.any():
            raise ValueError(f"{path}: no free component left (exclude_border={exclude_border})")
    if cell_size is not None:
        m = m.resample(cell_size, min_free_fraction=min_free_fraction)
        if not m.free.any():
            raise ValueError(f"{path}: no free cell left after resampling to cell_size={cell_size} "
                             f"with min_free_fraction={min_free_fraction}")
    if crop_margin is not None:
        m = m.cropped(crop_margin)
    return m


def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if isinstance(name_or_path, str) and p.suffix == "" and not p.exists() and "/" not in name_or_path:
        index = _builtin_index()
        if name_or_path in index:
            return index[name_or_path]
        raise FileNotFoundError(f"no built-in map named {name_or_path!r} (available: "
                                f"{', '.join(sorted(index))}) and no such file")
    if p.is_dir():
        yamls = _folder_yamls(p)
        if len(yamls) != 1:
            raise FileNotFoundError(f"{p}: expected exactly one map YAML in the folder, "
                                    f"found {len(yamls)}")
        return yamls[0]
    if not p.is_file():
        raise FileNotFoundError(f"map file not found: {p}")
    return p


def _num(meta: dict, key: str, path: Path) -> float:
    v = meta[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{path}: field {key!r} must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{path}: field {key!r} must be finite, got {v!r}")
    return v


def read_map_server(yaml_path: str | Path, *, negate: int | None = None,
                    occupied_thresh: float | None = None,
                    free_thresh: float | None = None) -> OccupancyMap:
    """Read a ROS ``map_server`` map (YAML naming a PGM/PNG image).

    Semantics follow ``map_server``: with ``negate: 0`` a pixel's occupancy probability is
    ``p = (255 - value) / 255`` (``value / 255`` with ``negate: 1``); colour images are averaged
    over their colour channels (alpha ignored). The cell is free when ``p < free_thresh``;
    occupied (``p > occupied_thresh``) and unknown (in between) are both obstacles here. For
    ``mode: raw`` a value of 0 is free, anything else an obstacle.

    Parameters
    ----------
    yaml_path : str or pathlib.Path
    negate, occupied_thresh, free_thresh : optional
        Replace the YAML's values. Useful where a map draws its outside in a light grey
        that ``map_server``'s default ``free_thresh`` counts as free: Levine Hall's corridors
        are white (255) and its outside grey (216, p = 0.153), so ``free_thresh=0.1`` keeps
        only the corridors.

    Returns
    -------
    OccupancyMap
        ``free[ix, iy]`` (x first, ``iy = 0`` = the image's bottom row), ``name`` = YAML stem.

    Raises
    ------
    FileNotFoundError
        The YAML or its ``image`` file does not exist.
    ValueError
        Malformed YAML, a missing or invalid field (``image``, ``resolution`` <= 0, ``origin``
        not 3 numbers, ``negate`` not 0/1, thresholds outside [0, 1] or ``free_thresh`` >=
        ``occupied_thresh``), an unreadable image, or an image with no free cell.

    Examples
    --------
    >>> from coverage_env._assets import assets_dir
    >>> from coverage_env.maps import read_map_server
    >>> read_map_server(assets_dir() / "maps" / "lshape.yaml").name
    'lshape'
    """
    import yaml  # PyYAML

    path = Path(yaml_path)
    if not path.is_file():
        raise FileNotFoundError(f"map YAML not found: {path}")
    try:
        meta = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: malformed YAML: {e}") from e
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: malformed map YAML: expected a mapping of fields, "
                         f"got {type(meta).__name__}")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise ValueError(f"{path}: missing required field {key!r}")
    meta = {**_DEFAULTS, **meta}
    for key, val in (("negate", negate), ("occupied_thresh", occupied_thresh),
                     ("free_thresh", free_thresh)):
        if val is not None:
            meta[key] = val

    image = meta["image"]
    if not isinstance(image, str) or not image:
        raise ValueError(f"{path}: field 'image' must be a file name, got {image!r}")
    resolution = _num(meta, "resolution", path)
    if resolution <= 0:
        raise ValueError(f"{path}: field 'resolution' must be > 0, got {resolution}")
    origin = meta["origin"]
    if (not isinstance(origin, (list, tuple)) or len(origin) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in origin)
            or not all(math.isfinite(float(v)) for v in origin)):
        raise ValueError(f"{path}: field 'origin' must be a list of 3 numbers [x, y, yaw], "
                         f"got {origin!r}")
    negate = meta["negate"]
    if not isinstance(negate, (bool, int, float)) or negate not in (0, 1):
        raise ValueError(f"{path}: field 'negate' must be 0 or 1, got {negate!r}")
    occ_t = _num(meta, "occupied_thresh", path)
    free_t = _num(meta, "free_thresh", path)
    for key, v in (("occupied_thresh", occ_t), ("free_thresh", free_t)):
        if not 0.0 <= v <= 1.0:
            raise ValueError(f"{path}: field {key!r} must be in [0, 1], got {v}")
    if not free_t < occ_t:
        raise ValueError(f"{path}: thresholds out of order: field 'free_thresh' ({free_t}) must "
                         f"be < field 'occupied_thresh' ({occ_t})")
    mode = str(meta["mode"]).lower()
    if mode not in ("trinary", "scale", "raw"):
        raise ValueError(f"{path}: field 'mode' must be trinary, scale or raw, got {meta['mode']!r}")

    img_path = Path(image)
    if not img_path.is_absolute():
        img_path = path.parent / img_path
    if not img_path.is_file():
        raise FileNotFoundError(f"{path}: field 'image' names {image!r}, but {img_path} "
                                f"does not exist")
    pixels = _read_image(img_path, path)

    if mode == "raw":
        free_img = pixels == 0
    else:
        p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
        free_img = p < free_t
    if not free_img.any():
        raise ValueError(f"{path}: image {img_path.name} has no free cell (no pixel with "
                         f"occupancy below field 'free_thresh' = {free_t}, negate = {int(negate)})")
    free = np.ascontiguousarray(free_img[::-1, :].T)
    return OccupancyMap(free, resolution, tuple(float(v) for v in origin), name=path.stem,
                        source=path)


def _read_image(img_path: Path, yaml_path: Path) -> np.ndarray:
    """Grey values (float, 0..255 scale) of an image, rows from the top."""
    try:
        from PIL import Image

        with Image.open(img_path) as im:
            im.load()
            mode = im.mode
            arr = np.asarray(im)
    except Exception as e:  # PIL raises several types for corrupt files
        raise ValueError(f"{yaml_path}: field 'image': cannot read {img_path}: {e}") from e
    arr = arr.astype(np.float64)
    if mode in ("I;16", "I;16B", "I;16L", "I") and arr.max(initial=0) > 255:
        arr = arr * (255.0 / 65535.0)
    if arr.ndim == 3:
        arr = arr[..., :3].mean(axis=-1) if arr.shape[-1] >= 3 else arr[..., 0]
    if arr.ndim != 2 or arr.size == 0:
        raise ValueError(f"{yaml_path}: field 'image': {img_path} is not a 2-D image "
                         f"(shape {arr.shape})")
    return arr
