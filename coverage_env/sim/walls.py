"""Turn an occupancy grid into few axis-aligned wall boxes.

A 284 x 333 office has ~8,000 occupied cells; one MuJoCo geom per cell would make collision
detection and ray casting slow. :func:`merge_boxes` covers the *required* cells with greedy
maximal rectangles (seeded in scan order; of the two maximal rectangles through a seed, the
one covering more uncovered required cells wins) that may cover any obstacle cell but never a
free cell, so the free space the robots see is exactly the grid's free space. Boxes may
overlap (static geoms never collide with each other, so overlap costs nothing).
:func:`wall_boxes` requires every obstacle cell (solid walls in renders); ``merge_boxes``
alone defaults to the obstacle cells touching free space.

Real SLAM maps have ragged boundaries and specks of noise; :func:`simplify_obstacles` offers
the usual simplifications (drop unreachable free pockets, a morphological opening/closing,
pooling to a coarser grid), and :class:`WallReport` says what they cost in fidelity.

Example
-------
>>> import numpy as np
>>> from coverage_env.sim.walls import merge_boxes
>>> solid = np.zeros((6, 5), bool); solid[0] = solid[-1] = True; solid[:, 0] = solid[:, -1] = True
>>> boxes = merge_boxes(solid)
>>> len(boxes)   # a ring of walls: four rectangles
4
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from ..maps import OccupancyMap, largest_component

__all__ = ["merge_boxes", "boxes_to_mask", "simplify_obstacles", "WallReport", "wall_boxes"]


@numba.njit(cache=True)
def _grow(solid, i, j, first_j):  # pragma: no cover - jit
    """Maximal solid rectangle through (i, j): grow fully along one axis, then the other."""
    nx, ny = solid.shape
    if first_j:
        j0 = j
        while j0 > 0 and solid[i, j0 - 1]:
            j0 -= 1
        j1 = j + 1
        while j1 < ny and solid[i, j1]:
            j1 += 1
        i0 = i
        while i0 > 0:
            ok = True
            for jj in range(j0, j1):
                if not solid[i0 - 1, jj]:
                    ok = False
                    break
            if not ok:
                break
            i0 -= 1
        i1 = i + 1
        while i1 < nx:
            ok = True
            for jj in range(j0, j1):
                if not solid[i1, jj]:
                    ok = False
                    break
            if not ok:
                break
            i1 += 1
    else:
        i0 = i
        while i0 > 0 and solid[i0 - 1, j]:
            i0 -= 1
        i1 = i + 1
        while i1 < nx and solid[i1, j]:
            i1 += 1
        j0 = j
        while j0 > 0:
            ok = True
            for ii in range(i0, i1):
                if not solid[ii, j0 - 1]:
                    ok = False
                    break
            if not ok:
                break
            j0 -= 1
        j1 = j + 1
        while j1 < ny:
            ok = True
            for ii in range(i0, i1):
                if not solid[ii, j1]:
                    ok = False
                    break
            if not ok:
                break
            j1 += 1
    return i0, j0, i1, j1


@numba.njit(cache=True)
def _count(todo, i0, j0, i1, j1):  # pragma: no cover - jit
    c = 0
    for ii in range(i0, i1):
        for jj in range(j0, j1):
            if todo[ii, jj]:
                c += 1
    return c


@numba.njit(cache=True)
def _greedy(solid: np.ndarray, required: np.ndarray) -> np.ndarray:  # pragma: no cover - jit
    nx, ny = solid.shape
    todo = required.copy()
    out = np.empty((1024, 4), dtype=np.int64)
    n = 0
    for i in range(nx):
        for j in range(ny):
            if not todo[i, j]:
                continue
            # Two candidate maximal rectangles through the seed; keep the one that covers
            # more still-uncovered required cells.
            a0, b0, a1, b1 = _grow(solid, i, j, True)
            c0, d0, c1, d1 = _grow(solid, i, j, False)
            if _count(todo, c0, d0, c1, d1) > _count(todo, a0, b0, a1, b1):
                a0, b0, a1, b1 = c0, d0, c1, d1
            for ii in range(a0, a1):
                for jj in range(b0, b1):
                    todo[ii, jj] = False
            if n == out.shape[0]:
                bigger = np.empty((out.shape[0] * 2, 4), dtype=np.int64)
                bigger[:n] = out[:n]
                out = bigger
            out[n, 0] = a0
            out[n, 1] = b0
            out[n, 2] = a1
            out[n, 3] = b1
            n += 1
    return out[:n].copy()


def merge_boxes(solid: np.ndarray, required: np.ndarray | None = None) -> np.ndarray:
    """Cover ``required`` cells with few rectangles lying inside ``solid``.

    Parameters
    ----------
    solid : numpy.ndarray of bool, shape (nx, ny)
        Cells a box may cover (obstacles).
    required : numpy.ndarray of bool, optional
        Cells that must be covered (a subset of ``solid``). Default: the obstacle cells that
        touch a non-solid cell (8-neighbourhood); interior obstacle cells may or may not be
        covered. Nothing is added outside the grid: pad ``solid`` first when free cells touch
        its edge (:func:`wall_boxes` does).

    Returns
    -------
    numpy.ndarray of int64, shape (n_boxes, 4)
        Rows ``(i0, j0, i1, j1)``: box covering ``i0 <= ix < i1``, ``j0 <= iy < j1``.
        The sweep is tried along both axes and the shorter result kept.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.sim import merge_boxes
    >>> solid = np.zeros((4, 4), bool); solid[:, 0] = True; solid[0, :] = True   # an L
    >>> merge_boxes(solid).tolist()
    [[0, 0, 1, 4], [0, 0, 4, 1]]
    """
    solid = np.ascontiguousarray(solid, dtype=bool)
    if required is None:
        required = solid & ndimage.binary_dilation(~solid, np.ones((3, 3), bool))
    required = np.ascontiguousarray(required & solid, dtype=bool)
    if not required.any():
        return np.zeros((0, 4), dtype=np.int64)
    a = _greedy(solid, required)
    b = _greedy(np.ascontiguousarray(solid.T), np.ascontiguousarray(required.T))[:, [1, 0, 3, 2]]
    return a if len(a) <= len(b) else b


def boxes_to_mask(boxes: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Rasterise boxes ``(i0, j0, i1, j1)`` back to a bool grid (True = covered)."""
    m = np.zeros(shape, dtype=bool)
    for i0, j0, i1, j1 in np.asarray(boxes):
        m[i0:i1, j0:j1] = True
    return m


def simplify_obstacles(free: np.ndarray, *, keep_largest: bool = True, exclude_border: bool = False,
                       opening: int = 0, closing: int = 0) -> np.ndarray:
    """Simplify a free mask before walls are built from its complement.

    Parameters
    ----------
    free : numpy.ndarray of bool
    keep_largest : bool
        Fill unreachable free pockets (keep the largest 4-connected free component).
    exclude_border : bool
        Passed to :func:`coverage_env.maps.largest_component`.
    opening : int
        Radius (cells) of a binary opening of the *free* space: removes free spikes and
        slivers thinner than ``2 * opening + 1`` cells (laser leaks through windows).
    closing : int
        Radius (cells) of a binary closing of the free space: removes obstacle specks and
        notches up to ``2 * closing`` cells thick (SLAM noise) -- and also walls that thin,
        so keep it to 1 on maps whose walls are at least 3 cells thick.

    Returns
    -------
    numpy.ndarray of bool
        The simplified free mask (same shape).
    """
    f = np.asarray(free, dtype=bool).copy()
    if keep_largest:  # first, so that exclude_border sees the map as drawn
        f = largest_component(f, exclude_border=exclude_border)
    cross = ndimage.generate_binary_structure(2, 1)
    if closing > 0:
        # Cells beyond the grid's edge count as obstacle (pad with False), as in the scene.
        st = ndimage.iterate_structure(cross, closing)
        g = np.pad(f, closing, constant_values=False)
        f = ndimage.binary_closing(g, st)[closing:-closing, closing:-closing] | f
    if opening > 0:
        f = ndimage.binary_opening(f, ndimage.iterate_structure(cross, opening))
    if keep_largest and (opening > 0 or closing > 0):
        f = largest_component(f)
    return f


@dataclass(frozen=True)
class WallReport:
    """How the scene's walls were built and what the simplification cost.

    Attributes
    ----------
    n_boxes : int
        Number of wall box geoms in the scene.
    cell_size : float
        Grid resolution (m) the boxes were built on.
    free_cells : int
        Free cells of the source map at its own resolution (after ``keep_largest`` if the
        report's map was cut to one component before the scene was built).
    blocked_free_cells : int
        Free cells of the source map (largest component) now inside a wall box -- free space
        the simplification took away (at source resolution).
    opened_obstacle_cells : int
        Obstacle cells of the source map that are now reachable floor -- obstacles the
        simplification removed (at source resolution).
    """

    n_boxes: int
    cell_size: float
    free_cells: int
    blocked_free_cells: int
    opened_obstacle_cells: int

    @property
    def blocked_fraction(self) -> float:
        """``blocked_free_cells / free_cells``."""
        return self.blocked_free_cells / max(self.free_cells, 1)

    def __str__(self) -> str:
        return (f"{self.n_boxes} wall boxes on a {self.cell_size:g} m grid; fidelity cost: "
                f"{self.blocked_free_cells} free cells blocked ({100 * self.blocked_fraction:.2f}%), "
                f"{self.opened_obstacle_cells} obstacle cells opened")


def wall_boxes(occ: OccupancyMap, *, cell_size: float | None = None, min_free_fraction: float = 0.5,
               keep_largest: bool = True, exclude_border: bool = False, opening: int = 0,
               closing: int = 0) -> tuple[np.ndarray, OccupancyMap, WallReport]:
    """Boxes for the walls of ``occ`` after optional simplification.

    Parameters
    ----------
    occ : OccupancyMap
    cell_size : float, optional
        Pool to this coarser grid first (``OccupancyMap.resample``); boxes then live on it.
    min_free_fraction : float
        Threshold for pooling.
    keep_largest, exclude_border, opening, closing
        See :func:`simplify_obstacles` (applied on the pooled grid).

    Returns
    -------
    boxes : numpy.ndarray, shape (n, 4)
        Cell rectangles ``(i0, j0, i1, j1)`` on ``wall_map``'s grid; indices may reach one cell
        outside the grid (-1 or n) where free space touches the grid's edge.
    wall_map : OccupancyMap
        The grid the boxes were built on; ``wall_map.free`` is the floor the robots can reach:
        exactly the cells no box covers.
    report : WallReport

    Examples
    --------
    >>> from coverage_env.maps import load_map
    >>> from coverage_env.sim.walls import wall_boxes
    >>> boxes, wall_map, report = wall_boxes(load_map("lshape"))
    >>> report.n_boxes, report.blocked_free_cells
    (6, 0)
    """
    # Choose the component at the source resolution (pooling can open thin outer walls and
    # join the inside of a building to its drawn-free outside), then pool and simplify.
    src_free = largest_component(occ.free, exclude_border=exclude_border) if keep_largest else occ.free
    src = occ.with_free(src_free)
    grid = src if cell_size is None else src.resample(cell_size, min_free_fraction)
    free = simplify_obstacles(grid.free, keep_largest=keep_largest, opening=opening,
                              closing=closing)
    if not free.any():
        raise ValueError(f"map {occ.name!r}: no free cell left after simplification")
    # Pad with one ring of obstacle so free cells on the grid's edge are fenced in too; box
    # indices are shifted back, so a fence box may start at index -1. Every obstacle cell is
    # covered (not only those touching free space): ~1-2% more boxes on SLAM maps, and the
    # walls look solid from above instead of showing floor through unreachable pockets.
    solid = np.pad(~free, 1, constant_values=True)
    boxes = merge_boxes(solid, required=solid) - 1
    wall_map = grid.with_free(free)

    # Fidelity against the source map at its own resolution.
    covered = boxes_to_mask(np.maximum(boxes, 0), grid.shape)
    if cell_size is not None:
        covered = _upsample_mask(covered, grid, occ)
        reach = _upsample_mask(free, grid, occ)
    else:
        reach = free
    blocked = int((src_free & covered).sum())
    opened = int((reach & ~covered & ~occ.free).sum())
    report = WallReport(n_boxes=len(boxes), cell_size=grid.resolution, free_cells=int(src_free.sum()),
                        blocked_free_cells=blocked, opened_obstacle_cells=opened)
    return boxes, wall_map, report


def _upsample_mask(mask: np.ndarray, coarse: OccupancyMap, fine: OccupancyMap) -> np.ndarray:
    """Value of the coarse cell containing each fine cell centre."""
    nx, ny = fine.shape
    r = fine.resolution / coarse.resolution
    ix = np.minimum(((np.arange(nx) + 0.5) * r).astype(np.int64), coarse.shape[0] - 1)
    iy = np.minimum(((np.arange(ny) + 0.5) * r).astype(np.int64), coarse.shape[1] - 1)
    return mask[np.ix_(ix, iy)]
