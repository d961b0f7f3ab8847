"""Procedural maps: offices and obstacle halls generated from a seed, with train / test splits.

Two generators, each a pure function of a seed (an ``int`` or a :class:`numpy.random.Generator`)
and of keyword parameters with visible defaults, returning an
:class:`~coverage_env.maps.OccupancyMap` (``free[ix, iy]``, x first, ``iy = 0`` at the bottom,
origin ``(0, 0, 0)``):

* :func:`office_map` -- a rectangular floor split into rooms (recursive splits) on one or two
  corridors, walls ``wall_thickness`` thick, doors ``door_width`` wide, and furniture (tables
  and cabinets, as boxes) in the rooms;
* :func:`obstacles_map` -- an open hall with boxes (optionally rotated) and round obstacles,
  like the paper's Fig. 4 room, every gap between two obstacles (or an obstacle and the wall)
  at least ``min_gap`` wide.

Guarantees (tested over hundreds of seeds):

* **Deterministic**: the same seed and parameters give the same map, bit for bit.
* **Fixed shape**: the grid is ``(round(size[0] / resolution), round(size[1] / resolution))``
  whatever the seed; the outer boundary (``wall_thickness``) is wall.
* **Connected for the body**: a disc robot of radius ``body_radius`` fits at a cell centre
  where every obstacle cell centre is at least ``T = body_radius + clearance + resolution / 2``
  away (:func:`configuration_space`). Those cells form **one** 4-connected component, and
  every free cell lies within ``sqrt(2) T`` of one of them (room corners stay free): pockets
  the body cannot get near (behind a cabinet, between a table and the wall) are filled, so
  every free cell can be reached and seen from close by. The free cells are one 4-connected
  component too.

Train / test splits
-------------------
:func:`map_seed` turns ``(split, index)`` into a generator seed: a 128-bit hash of the index
(:class:`numpy.random.SeedSequence` with a fixed entropy and the split as spawn key) whose
lowest bit is the split (``"train"`` even, ``"test"`` odd), so the two seed streams are
disjoint by construction. :func:`procedural_map` ``(kind, seed, split)`` builds the map of an
episode seed in a split. Calling a generator with a small integer directly gives a map of
neither split's stream.

Impossible requests (rooms, doors or corridors too narrow for the body, a size too small for
one room, more obstacles than the hall holds) are a :class:`ValueError` naming the parameter;
every retry loop is capped and says why it gave up.

Example
-------
>>> from coverage_env.maps.procedural import office_map, obstacles_map, procedural_map
>>> m = office_map(0)
>>> m.shape, m.resolution
((320, 240), 0.05)
>>> bool((m.free == office_map(0).free).all())        # the same seed, the same map
True
>>> procedural_map("obstacles", 3, split="test", size=(6.0, 6.0), resolution=0.1,
...                n_obstacles=4).shape
(60, 60)
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Callable

import numpy as np
from scipy import ndimage

from .occupancy import OccupancyMap

__all__ = [
    "office_map",
    "obstacles_map",
    "procedural_map",
    "map_seed",
    "configuration_space",
    "BODY_RADIUS",
    "SPLITS",
    "KINDS",
]

#: Default body radius (m): the chassis cylinder of the package's robot
#: (``assets/robots/diffbot/diffbot.xml``, geom ``chassis``; ``coverage_env.sim.robot_body_radius``
#: reads it). A constant here so that the maps layer needs no MuJoCo.
BODY_RADIUS = 0.17

#: The splits :func:`map_seed` and :func:`procedural_map` accept (index = lowest seed bit).
SPLITS = ("train", "test")

#: The kinds :func:`procedural_map` accepts.
KINDS = ("office", "obstacles")

# Fixed entropy of the split streams ("coverage_env.maps" in ASCII). Changing it changes
# every split's maps.
_ENTROPY = int.from_bytes(b"coverage_env.maps", "big")

_MAX_LAYOUT_TRIES = 100    # office: room layouts drawn before giving up on connected doors
_FURNITURE_TRIES = 10      # office: tries per piece of furniture before leaving it out
_OBSTACLE_TRIES = 200      # obstacles: tries per obstacle before starting the hall again
_OBSTACLE_RESTARTS = 20    # obstacles: fresh halls before giving up
_OBSTACLE_FILL = 0.4       # obstacles: the most of the floor their claims may take
_FILL_ROUNDS = 10          # pocket filling rounds (converges in one or two)
_KEEP = math.sqrt(2)       # free cells kept within _KEEP * (the body's clearance) of the body


# ---------------------------------------------------------------------- validation helpers
def _rng(seed: Any) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, Integral) or int(seed) < 0:
        raise ValueError(f"seed must be an int >= 0 or a numpy Generator, got {seed!r}")
    return np.random.default_rng(int(seed))


def _pos(name: str, value: Any, *, zero_ok: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(float(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    v = float(value)
    if v < 0 or (v == 0 and not zero_ok):
        raise ValueError(f"{name} must be {'>= 0' if zero_ok else '> 0'}, got {value!r}")
    return v


def _range(name: str, value: Any, *, integer: bool = False) -> tuple:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high), got {value!r}") from None
    if integer:
        for v in (lo, hi):
            if isinstance(v, bool) or not isinstance(v, Integral) or v < 0:
                raise ValueError(f"{name} must be a pair of ints >= 0, got {value!r}")
        lo, hi = int(lo), int(hi)
    else:
        lo, hi = _pos(name, lo), _pos(name, hi)
    if lo > hi:
        raise ValueError(f"{name} must have low <= high, got {value!r}")
    return lo, hi


def _grid(size: Any, resolution: Any) -> tuple[int, int, float]:
    try:
        sx, sy = size
    except (TypeError, ValueError):
        raise ValueError(f"size must be a pair (width, height) in metres, got {size!r}") from None
    sx, sy = _pos("size", sx), _pos("size", sy)
    res = _pos("resolution", resolution)
    return int(round(sx / res)), int(round(sy / res)), res


def _fit_cells(resolution: float, body_radius: float, clearance: float) -> float:
    """The clearance (cells, centre to centre) a cell needs for the body to stand on it."""
    return (body_radius + clearance) / resolution + 0.5


def _min_passage(resolution: float, body_radius: float, clearance: float) -> float:
    """Narrowest opening (m, a whole number of cells) the body can pass: ``2 ceil(T) - 1``."""
    return (2 * math.ceil(_fit_cells(resolution, body_radius, clearance) - 1e-9) - 1) * resolution


def _cells(metres: float, resolution: float) -> int:
    return max(1, int(round(metres / resolution)))


# ---------------------------------------------------------------------- body connectivity
def _fits(free: np.ndarray, t_cells: float) -> np.ndarray:
    d = ndimage.distance_transform_edt(np.pad(free, 1, constant_values=False))[1:-1, 1:-1]
    return d >= t_cells - 1e-9


def _n_components(mask: np.ndarray) -> int:
    return int(ndimage.label(mask)[1])


def _near(mask: np.ndarray, bbox: tuple[int, int, int, int], reach: float):
    """Distances (cells) to the True cells of ``mask`` (all inside ``bbox = (x0, x1, y0, y1)``)
    on the window ``bbox`` grown by ``reach``: ``(window slices, distances)``; cells outside
    the window are farther than ``reach``."""
    g = int(math.ceil(reach)) + 1
    nx, ny = mask.shape
    win = (slice(max(0, bbox[0] - g), min(nx, bbox[1] + g)),
           slice(max(0, bbox[2] - g), min(ny, bbox[3] + g)))
    return win, ndimage.distance_transform_edt(~mask[win])


def _cut_keeps_body_connected(fits: np.ndarray, mask: np.ndarray, bbox, t_cells: float):
    """The body cells once ``mask`` becomes obstacle, if they stay one component, else None."""
    win, d = _near(mask, bbox, t_cells)
    trial = fits.copy()
    trial[win] &= d >= t_cells - 1e-9
    return trial if _n_components(trial) == 1 else None


def configuration_space(m: OccupancyMap, body_radius: float = BODY_RADIUS,
                        clearance: float = 0.05) -> np.ndarray:
    """Cells where a disc body of radius ``body_radius`` can stand, with ``clearance`` to spare.

    A cell qualifies when every obstacle cell centre (cells outside the grid count as
    obstacles) is at least ``body_radius + clearance + resolution / 2`` from its centre. With a
    ``clearance`` of at least ``0.21 * resolution`` the body's disc then stays clear of every
    obstacle *square* while it moves between two 4-neighbouring qualifying cells.

    Parameters
    ----------
    m : OccupancyMap
    body_radius : float
        Metres (> 0).
    clearance : float
        Extra metres (>= 0) between the body and any obstacle.

    Returns
    -------
    numpy.ndarray of bool
        Same shape as ``m.free``; True where the body's centre may be.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.maps import OccupancyMap
    >>> from coverage_env.maps.procedural import configuration_space
    >>> f = np.zeros((30, 20), bool); f[1:-1, 1:-1] = True          # a 1.4 x 0.9 m room
    >>> c = configuration_space(OccupancyMap(f, 0.05), body_radius=0.17, clearance=0.05)
    >>> int(c.sum()), c[:, 10].nonzero()[0][[0, -1]].tolist()      # 5 cells from each wall
    (200, [5, 24])
    """
    body_radius = _pos("body_radius", body_radius)
    clearance = _pos("clearance", clearance, zero_ok=True)
    return _fits(m.free, _fit_cells(m.resolution, body_radius, clearance))


def _fill_unreachable(free: np.ndarray, t_cells: float, what: str) -> np.ndarray:
    """Keep the free cells within ``sqrt(2) t_cells`` of the largest body component (and
    4-connected to it); repeat until the body's configuration space is one component.

    Cells within ``t_cells`` of a body cell are free (that is what a body cell is), so the
    body cells keep their clearance and the kept cells are one 4-connected set; the radius
    ``sqrt(2) t_cells`` keeps the corners of rooms, which the body's disc cannot enter.
    """
    for _ in range(_FILL_ROUNDS):
        fits = _fits(free, t_cells)
        labels, n = ndimage.label(fits)
        if n == 0:
            raise ValueError(f"{what}: the body fits nowhere on the map")
        counts = np.bincount(labels.ravel())
        counts[0] = 0
        main = labels == int(np.argmax(counts))
        near = free & (ndimage.distance_transform_edt(~main) < _KEEP * t_cells - 1e-9)
        near_labels, _ = ndimage.label(near)
        new = near_labels == near_labels[tuple(np.argwhere(main)[0])]
        if n == 1 and np.array_equal(new, free):
            return free
        free = new
    raise RuntimeError(f"{what}: filling the pockets the body cannot reach did not settle in "
                       f"{_FILL_ROUNDS} rounds")


# ---------------------------------------------------------------------- office
def _split_1d(rng: np.random.Generator, lo: int, hi: int, gap: int, min_cells: int,
              middle: bool = False) -> int | None:
    """A cut ``s`` with parts ``[lo, s)`` and ``[s + gap, hi)`` both >= ``min_cells``."""
    a, b = lo + min_cells, hi - gap - min_cells
    if a > b:
        return None
    if middle:   # corridors: within the middle third of the allowed range
        third = (b - a) // 3
        a, b = a + third, b - third
    return int(rng.integers(a, b + 1))


def _bsp_rooms(rng, rect, t, min_cells, max_cells) -> list[tuple[int, int, int, int]]:
    """Split ``rect = (x0, x1, y0, y1)`` (interior cells) into rooms, walls ``t`` cells thick."""
    out, todo = [], [rect]
    while todo:
        x0, x1, y0, y1 = todo.pop()
        w, h = x1 - x0, y1 - y0
        axes = [ax for ax, n in ((0, w), (1, h)) if n > max_cells and n >= 2 * min_cells + t]
        if not axes:
            out.append((x0, x1, y0, y1))
            continue
        ax = max(axes, key=lambda k: (w, h)[k])       # cut the longer side when both can be
        if ax == 0:
            s = _split_1d(rng, x0, x1, t, min_cells)
            todo += [(x0, s, y0, y1), (s + t, x1, y0, y1)]
        else:
            s = _split_1d(rng, y0, y1, t, min_cells)
            todo += [(x0, x1, y0, s), (x0, x1, s + t, y1)]
    return out


class _UnionFind:
    def __init__(self, n: int) -> None:
        self.p = list(range(n))

    def find(self, i: int) -> int:
        while self.p[i] != i:
            self.p[i] = self.p[self.p[i]]
            i = self.p[i]
        return i

    def union(self, i: int, j: int) -> bool:
        a, b = self.find(i), self.find(j)
        if a == b:
            return False
        self.p[b] = a
        return True


def _office_layout(rng, nx, ny, t, min_cells, max_cells, n_corridors, corr):
    """Rooms and corridors as interior rectangles; corridor pieces that touch are joined."""
    root = (t, nx - t, t, ny - t)
    x0, x1, y0, y1 = root
    regions, corridors, joined = [root], [], []
    if n_corridors >= 1:
        long_x = (x1 - x0) >= (y1 - y0)
        if long_x:    # the corridor runs along y, across the longer side
            s = _split_1d(rng, x0, x1, 2 * t + corr, min_cells, middle=True)
            corridors.append((s + t, s + t + corr, y0, y1))
            regions = [(x0, s, y0, y1), (s + 2 * t + corr, x1, y0, y1)]
        else:
            s = _split_1d(rng, y0, y1, 2 * t + corr, min_cells, middle=True)
            corridors.append((x0, x1, s + t, s + t + corr))
            regions = [(x0, x1, y0, s), (x0, x1, s + 2 * t + corr, y1)]
        if n_corridors == 2:   # a cross corridor through both halves, joined to the first
            cx0, cx1, cy0, cy1 = corridors[0]
            new_regions = []
            if long_x:
                s = _split_1d(rng, y0, y1, 2 * t + corr, min_cells, middle=True)
                a, b = s + t, s + t + corr
                corridors += [(x0, cx0, a, b), (cx1, x1, a, b)]
                for rx0, rx1, ry0, ry1 in regions:
                    new_regions += [(rx0, rx1, ry0, s), (rx0, rx1, s + 2 * t + corr, ry1)]
            else:
                s = _split_1d(rng, x0, x1, 2 * t + corr, min_cells, middle=True)
                a, b = s + t, s + t + corr
                corridors += [(a, b, y0, cy0), (a, b, cy1, y1)]
                for rx0, rx1, ry0, ry1 in regions:
                    new_regions += [(rx0, s, ry0, ry1), (s + 2 * t + corr, rx1, ry0, ry1)]
            regions = new_regions
            joined = [(0, 1), (0, 2)]
    rooms = [r for reg in regions for r in _bsp_rooms(rng, reg, t, min_cells, max_cells)]
    return rooms, corridors, joined


def _wall_between(a, b, t: int):
    """``(axis, wall_lo, lo, hi)`` of the wall between interiors ``a`` and ``b``, or None.

    ``axis`` 0: a wall of constant x (cells ``wall_lo .. wall_lo + t - 1``) spanning ``y`` in
    ``[lo, hi)``; axis 1 likewise with x and y swapped.
    """
    for ax, (p0, p1, q0, q1), (r0, r1, s0, s1) in ((0, a, b), (1, (a[2], a[3], a[0], a[1]),
                                                           (b[2], b[3], b[0], b[1]))):
        if p1 + t == r0:
            wall = p1
        elif r1 + t == p0:
            wall = r1
        else:
            continue
        lo, hi = max(q0, s0), min(q1, s1)
        if hi > lo:
            return ax, wall, lo, hi
    return None


def office_map(seed: int | np.random.Generator, size: tuple[float, float] = (16.0, 12.0),
               resolution: float = 0.05, *, wall_thickness: float = 0.1,
               door_width: float = 0.9, min_room_size: float = 2.5, max_room_size: float = 5.0,
               n_corridors: int = 1, corridor_width: float = 1.6, extra_door_prob: float = 0.2,
               furniture_per_room: tuple[int, int] = (0, 3),
               furniture_size: tuple[float, float] = (0.6, 1.8),
               furniture_depth: tuple[float, float] = (0.4, 0.9),
               body_radius: float = BODY_RADIUS, clearance: float = 0.05) -> OccupancyMap:
    """A random office floor: rooms on corridors, doors, furniture.

    The floor (``size``, outer wall ``wall_thickness`` thick) is cut across its longer side by a
    corridor (``n_corridors=2``: and by a cross corridor through both halves); the remaining
    blocks are split recursively, each cut a wall ``wall_thickness`` thick at a random
    position, until no room is longer than ``max_room_size`` on a side (a block too small to
    cut into two rooms of ``min_room_size`` stays whole). Doors ``door_width`` wide are cut,
    at random places along shared walls and clear of the corners by a wall thickness: one from
    every room that touches a corridor to it, then enough random ones to connect every room,
    then each other possible door with probability ``extra_door_prob`` (loops). Each room
    gets ``furniture_per_room`` pieces (uniform count), boxes ``furniture_size`` long and
    ``furniture_depth`` deep (never deeper than long), half of them flush against a wall with
    the long side along it (cabinets), the rest anywhere in any orientation (tables); a piece
    that would cut the body's free space in two, stand in a doorway, or leave the body no
    way past it in the room is drawn again, and after ten tries left out. Pockets the body
    cannot reach are filled (see :func:`configuration_space` and the module's guarantees).

    Parameters
    ----------
    seed : int or numpy.random.Generator
        An int >= 0, or a Generator (which is advanced).
    size : (float, float)
        Floor width and height in metres, outer walls included.
    resolution : float
        Metres per cell.
    wall_thickness : float
        Metres; rounded to whole cells (>= 1).
    door_width : float
        Metres; at least the narrowest opening the body passes,
        ``(2 ceil((body_radius + clearance) / resolution + 0.5) - 1) * resolution``.
    min_room_size, max_room_size : float
        Metres: no room side is shorter than ``min_room_size`` (which must hold a door and its
        two frames); blocks longer than ``max_room_size`` are split when they can be.
    n_corridors : {0, 1, 2}
        Corridors: none, one, or two crossing.
    corridor_width : float
        Metres; at least the narrowest opening the body passes.
    extra_door_prob : float
        Probability in [0, 1] of a door on each shared wall not needed for connection.
    furniture_per_room : (int, int)
        Lowest and highest number of pieces per room.
    furniture_size : (float, float)
        Lowest and highest length (long side) of a piece, metres.
    furniture_depth : (float, float)
        Lowest and highest depth (short side) of a piece, metres.
    body_radius, clearance : float
        The body the map must let through, see :func:`configuration_space`.

    Returns
    -------
    OccupancyMap
        Shape ``(round(size[0] / resolution), round(size[1] / resolution))``, origin
        ``(0, 0, 0)``, name ``"office-<seed>"`` (``"office"`` for a Generator).

    Raises
    ------
    ValueError
        A parameter out of range, named in the message: ``door_width`` or ``corridor_width``
        narrower than the body needs, ``min_room_size`` too small for a door or for the body,
        ``size`` too small for a room (or for the corridors), ``n_corridors`` not 0-2, ...;
        or no connected room layout in 100 tries.

    Examples
    --------
    >>> from coverage_env.maps.procedural import office_map
    >>> m = office_map(7, size=(8.0, 6.0), resolution=0.1)
    >>> m.shape, m.name
    ((80, 60), 'office-7')
    >>> bool(m.free[0].any() or m.free[:, 0].any())      # the outer boundary is wall
    False
    """
    rng = _rng(seed)
    nx, ny, res = _grid(size, resolution)
    body_radius = _pos("body_radius", body_radius)
    clearance = _pos("clearance", clearance, zero_ok=True)
    wall_thickness = _pos("wall_thickness", wall_thickness)
    if wall_thickness < res / 2:
        raise ValueError(f"wall_thickness={wall_thickness} m is under half a cell "
                         f"(resolution={res} m)")
    door_width = _pos("door_width", door_width)
    corridor_width = _pos("corridor_width", corridor_width)
    min_room_size = _pos("min_room_size", min_room_size)
    max_room_size = _pos("max_room_size", max_room_size)
    if max_room_size < min_room_size:
        raise ValueError(f"max_room_size={max_room_size} must be >= min_room_size={min_room_size}")
    if isinstance(n_corridors, bool) or not isinstance(n_corridors, Integral) \
            or n_corridors not in (0, 1, 2):
        raise ValueError(f"n_corridors must be 0, 1 or 2, got {n_corridors!r}")
    extra_door_prob = _pos("extra_door_prob", extra_door_prob, zero_ok=True)
    if extra_door_prob > 1:
        raise ValueError(f"extra_door_prob must be in [0, 1], got {extra_door_prob}")
    f_lo, f_hi = _range("furniture_per_room", furniture_per_room, integer=True)
    s_lo, s_hi = _range("furniture_size", furniture_size)
    d_lo, d_hi = _range("furniture_depth", furniture_depth)
    if res > body_radius:
        raise ValueError(f"resolution={res} m is coarser than body_radius={body_radius} m")

    t = _cells(wall_thickness, res)
    w = _cells(door_width, res)
    corr = _cells(corridor_width, res)
    min_cells = int(math.ceil(min_room_size / res - 1e-9))
    max_cells = int(math.floor(max_room_size / res + 1e-9))
    t_fit = _fit_cells(res, body_radius, clearance)
    passage = _min_passage(res, body_radius, clearance)
    if (w + 1) // 2 < t_fit - 1e-9:
        raise ValueError(f"door_width={door_width} m ({w} cells) is too narrow for the body "
                         f"(body_radius={body_radius}, clearance={clearance}): at least "
                         f"{passage:.3g} m")
    if (corr + 1) // 2 < t_fit - 1e-9:
        raise ValueError(f"corridor_width={corridor_width} m is too narrow for the body "
                         f"(body_radius={body_radius}, clearance={clearance}): at least "
                         f"{passage:.3g} m")
    if (min_cells + 1) // 2 < t_fit - 1e-9:
        raise ValueError(f"min_room_size={min_room_size} m is too small for the body "
                         f"(body_radius={body_radius}, clearance={clearance}): at least "
                         f"{passage:.3g} m")
    if min_cells < w + 2 * t:
        raise ValueError(f"min_room_size={min_room_size} m is too small to hold a door "
                         f"(door_width={door_width}) with its frames (2 x wall_thickness): at "
                         f"least {(w + 2 * t) * res:.3g} m")
    inner = (nx - 2 * t, ny - 2 * t)
    if min(inner) < min_cells:
        raise ValueError(f"size={tuple(size)} is too small for one room of min_room_size="
                         f"{min_room_size} m inside walls of {t * res:.3g} m")
    need = 2 * min_cells + 2 * t + corr
    if n_corridors >= 1 and max(inner) < need:
        raise ValueError(f"size={tuple(size)} is too small for n_corridors={n_corridors}: the "
                         f"longer side needs {need * res + 2 * t * res:.3g} m for a corridor "
                         f"of {corridor_width} m between two rooms")
    if n_corridors == 2 and min(inner) < need:
        raise ValueError(f"size={tuple(size)} is too small for n_corridors=2: the shorter side "
                         f"needs {need * res + 2 * t * res:.3g} m for the cross corridor")

    what = f"office_map(seed={seed!r})"
    for _ in range(_MAX_LAYOUT_TRIES):
        rooms, corridors, joined = _office_layout(rng, nx, ny, t, min_cells, max_cells,
                                                  int(n_corridors), corr)
        leaves = rooms + corridors
        is_corr = [False] * len(rooms) + [True] * len(corridors)
        uf = _UnionFind(len(leaves))
        for a, b in joined:
            uf.union(len(rooms) + a, len(rooms) + b)
        edges = []
        for i in range(len(leaves)):
            for j in range(i + 1, len(leaves)):
                wall = _wall_between(leaves[i], leaves[j], t)
                if wall is not None and wall[3] - wall[2] >= w + 2 * t:
                    edges.append((i, j) + wall)
        order = rng.permutation(len(edges))
        chosen = set()
        for i in range(len(rooms)):       # every room on a corridor gets a door to one
            opts = [k for k in order if i in edges[k][:2] and is_corr[edges[k][0] + edges[k][1] - i]]
            if opts:
                chosen.add(int(opts[0]))
                uf.union(*edges[opts[0]][:2])
        for k in order:                   # connect the rest
            if uf.union(*edges[k][:2]):
                chosen.add(int(k))
        if len({uf.find(i) for i in range(len(leaves))}) == 1:
            break
    else:
        raise ValueError(f"{what}: no room layout with every room reachable through doors in "
                         f"{_MAX_LAYOUT_TRIES} tries; raise min_room_size or lower door_width")
    extra = rng.random(len(edges)) < extra_door_prob
    chosen |= {k for k in range(len(edges)) if extra[k]}

    free = np.zeros((nx, ny), dtype=bool)
    for x0, x1, y0, y1 in leaves:
        free[x0:x1, y0:y1] = True
    keepout = np.zeros_like(free)
    for k in sorted(chosen):
        _, _, ax, wall, lo, hi = edges[k]
        d = int(rng.integers(lo + t, hi - t - w + 1))
        if ax == 0:
            free[wall:wall + t, d:d + w] = True
            keepout[max(0, wall - w):wall + t + w, max(0, d - t):d + w + t] = True
        else:
            free[d:d + w, wall:wall + t] = True
            keepout[max(0, d - t):d + w + t, max(0, wall - w):wall + t + w] = True

    # furniture: a piece may not stand in a doorway nor cut the body's space in two
    fits = _fits(free, t_fit)
    if _n_components(fits) != 1:
        raise RuntimeError(f"{what}: rooms and doors left the body's space in pieces")
    piece = np.zeros_like(free)
    for x0, x1, y0, y1 in rooms:
        for _ in range(int(rng.integers(f_lo, f_hi + 1))):
            for _ in range(_FURNITURE_TRIES):
                length = _cells(float(rng.uniform(s_lo, s_hi)), res)
                depth = min(length, _cells(float(rng.uniform(d_lo, d_hi)), res))
                cabinet = rng.random() < 0.5
                side = int(rng.integers(4))      # cabinets: the wall they stand against
                a, b = (length, depth) if side >= 2 else (depth, length)
                if a > x1 - x0 - 2 * t_fit or b > y1 - y0 - 2 * t_fit:
                    continue                     # leave the body room to pass it
                px = int(rng.integers(x0, x1 - a + 1))
                py = int(rng.integers(y0, y1 - b + 1))
                if cabinet:
                    px = (x0, x1 - a, px, px)[side]
                    py = (py, py, y0, y1 - b)[side]
                if keepout[px:px + a, py:py + b].any():
                    continue                     # in a doorway
                piece[:] = False
                piece[px:px + a, py:py + b] = True
                trial = _cut_keeps_body_connected(fits, piece, (px, px + a, py, py + b), t_fit)
                if trial is not None:
                    free[px:px + a, py:py + b] = False
                    fits = trial
                    break
    free = _fill_unreachable(free, t_fit, what)
    name = "office" if isinstance(seed, np.random.Generator) else f"office-{int(seed)}"
    return OccupancyMap(free, res, (0.0, 0.0, 0.0), name=name)


# ---------------------------------------------------------------------- obstacles
def _box_mask(shape, cx, cy, a, b, yaw):
    """Cells whose centre lies in the ``a`` x ``b`` box centred at ``(cx, cy)`` (cells)."""
    nx, ny = shape
    r = 0.5 * math.hypot(a, b) + 1
    x0, x1 = max(0, int(cx - r)), min(nx, int(cx + r) + 2)
    y0, y1 = max(0, int(cy - r)), min(ny, int(cy + r) + 2)
    xs = np.arange(x0, x1)[:, None] + 0.5 - cx
    ys = np.arange(y0, y1)[None, :] + 0.5 - cy
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = c * xs + s * ys, -s * xs + c * ys
    m = np.zeros(shape, dtype=bool)
    m[x0:x1, y0:y1] = (np.abs(u) <= a / 2) & (np.abs(v) <= b / 2)
    return m


def _disc_mask(shape, cx, cy, r):
    nx, ny = shape
    x0, x1 = max(0, int(cx - r) - 1), min(nx, int(cx + r) + 2)
    y0, y1 = max(0, int(cy - r) - 1), min(ny, int(cy + r) + 2)
    xs = np.arange(x0, x1)[:, None] + 0.5 - cx
    ys = np.arange(y0, y1)[None, :] + 0.5 - cy
    m = np.zeros(shape, dtype=bool)
    m[x0:x1, y0:y1] = xs ** 2 + ys ** 2 <= r * r
    return m


def obstacles_map(seed: int | np.random.Generator, size: tuple[float, float] = (10.0, 10.0),
                  resolution: float = 0.05, *, wall_thickness: float = 0.1,
                  n_obstacles: int = 10, box_size: tuple[float, float] = (0.4, 2.0),
                  disc_radius: tuple[float, float] = (0.2, 0.6), round_fraction: float = 0.4,
                  rotate_boxes: bool = True, min_gap: float = 0.6,
                  body_radius: float = BODY_RADIUS, clearance: float = 0.05) -> OccupancyMap:
    """A random open hall with box and round obstacles.

    ``n_obstacles`` obstacles are placed one at a time at uniform random positions: with
    probability ``round_fraction`` a disc of radius drawn from ``disc_radius``, otherwise a box
    with sides drawn from ``box_size`` (turned by a uniform random angle when
    ``rotate_boxes``). A draw is rejected, and drawn again, when it does not fit in the hall
    or comes closer than
    ``min_gap`` to the outer wall or to an obstacle already placed, or cuts the body's free
    space in two. When an obstacle finds no place in 200 draws the hall is started again,
    and after 20 such starts the call gives up with a :class:`ValueError`. Pockets the body
    cannot reach are filled.

    Parameters
    ----------
    seed : int or numpy.random.Generator
        An int >= 0, or a Generator (which is advanced).
    size : (float, float)
        Hall width and height in metres, outer walls included.
    resolution : float
        Metres per cell.
    wall_thickness : float
        Metres; rounded to whole cells (>= 1).
    n_obstacles : int
        How many obstacles (>= 0).
    box_size : (float, float)
        Lowest and highest side of a box, metres.
    disc_radius : (float, float)
        Lowest and highest radius of a round obstacle, metres.
    round_fraction : float
        Probability in [0, 1] that an obstacle is round.
    rotate_boxes : bool
        Turn boxes by a random angle (else they are axis-aligned).
    min_gap : float
        Narrowest gap (m) between two obstacles or an obstacle and the wall; at least the
        narrowest opening the body passes (see :func:`office_map`'s ``door_width``).
    body_radius, clearance : float
        The body the map must let through, see :func:`configuration_space`.

    Returns
    -------
    OccupancyMap
        Shape ``(round(size[0] / resolution), round(size[1] / resolution))``, origin
        ``(0, 0, 0)``, name ``"obstacles-<seed>"`` (``"obstacles"`` for a Generator).

    Raises
    ------
    ValueError
        A parameter out of range, named in the message (``min_gap`` narrower than the body
        needs, obstacles whose smallest size does not fit in the hall, ``n_obstacles`` whose areas grown by
        ``min_gap`` would cover over 40 % of the floor, ``size`` too small, ...), or the
        obstacles did not all fit in 20 starts.

    Examples
    --------
    >>> from coverage_env.maps.procedural import obstacles_map
    >>> m = obstacles_map(1, size=(6.0, 4.0), resolution=0.1, n_obstacles=2)
    >>> m.shape, m.name
    ((60, 40), 'obstacles-1')
    """
    rng = _rng(seed)
    nx, ny, res = _grid(size, resolution)
    body_radius = _pos("body_radius", body_radius)
    clearance = _pos("clearance", clearance, zero_ok=True)
    wall_thickness = _pos("wall_thickness", wall_thickness)
    if wall_thickness < res / 2:
        raise ValueError(f"wall_thickness={wall_thickness} m is under half a cell "
                         f"(resolution={res} m)")
    if isinstance(n_obstacles, bool) or not isinstance(n_obstacles, Integral) or n_obstacles < 0:
        raise ValueError(f"n_obstacles must be an int >= 0, got {n_obstacles!r}")
    n_obstacles = int(n_obstacles)
    b_lo, b_hi = _range("box_size", box_size)
    r_lo, r_hi = _range("disc_radius", disc_radius)
    round_fraction = _pos("round_fraction", round_fraction, zero_ok=True)
    if round_fraction > 1:
        raise ValueError(f"round_fraction must be in [0, 1], got {round_fraction}")
    min_gap = _pos("min_gap", min_gap)
    if res > body_radius:
        raise ValueError(f"resolution={res} m is coarser than body_radius={body_radius} m")
    t = _cells(wall_thickness, res)
    t_fit = _fit_cells(res, body_radius, clearance)
    passage = _min_passage(res, body_radius, clearance)
    gap_cells = int(math.ceil(min_gap / res - 1e-9))
    if (gap_cells + 1) // 2 < t_fit - 1e-9:
        raise ValueError(f"min_gap={min_gap} m is too narrow for the body (body_radius="
                         f"{body_radius}, clearance={clearance}): at least {passage:.3g} m")
    inner = (np.array([nx, ny]) - 2 * t) * res
    if inner.min() < 2 * min_gap:
        raise ValueError(f"size={tuple(size)} is too small: the hall inside its walls must be at "
                         f"least 2 x min_gap = {2 * min_gap:.3g} m wide")
    use_boxes, use_discs = round_fraction < 1, round_fraction > 0
    # a draw too large for the hall is drawn again; even the smallest must fit
    if n_obstacles and use_boxes and b_lo + 2 * min_gap > inner.min():
        raise ValueError(f"box_size={tuple(box_size)}: a box of {b_lo} m with min_gap={min_gap} m "
                         f"around it does not fit in the hall ({inner[0]:.3g} x {inner[1]:.3g} m)")
    if n_obstacles and use_discs and 2 * (r_lo + min_gap) > inner.min():
        raise ValueError(f"disc_radius={tuple(disc_radius)}: a disc of radius {r_lo} m with "
                         f"min_gap={min_gap} m around it does not fit in the hall")
    # each obstacle claims its area grown by half the gap on every side, on the floor less
    # half a gap along the walls; random placement stalls well before the floor is full
    box_claim = ((b_lo + b_hi) / 2 + min_gap) ** 2
    disc_claim = math.pi * ((r_lo + r_hi) / 2 + min_gap / 2) ** 2
    claim = n_obstacles * (round_fraction * disc_claim + (1 - round_fraction) * box_claim)
    floor = float(np.prod(inner - min_gap))
    if claim > _OBSTACLE_FILL * floor:
        raise ValueError(f"n_obstacles={n_obstacles} do not fit: with min_gap={min_gap} m they "
                         f"claim about {claim:.3g} m^2, over {_OBSTACLE_FILL:.0%} of the "
                         f"{floor:.3g} m^2 they can stand on")

    what = f"obstacles_map(seed={seed!r})"
    hall = np.zeros((nx, ny), dtype=bool)
    hall[t:nx - t, t:ny - t] = True
    lo_edge = t + gap_cells + 1            # centre range: the obstacle min_gap from the walls
    best = 0
    for _ in range(_OBSTACLE_RESTARTS):
        free = hall.copy()
        dist = ndimage.distance_transform_edt(free)
        fits = _fits(free, t_fit)
        placed = 0
        for placed in range(n_obstacles):
            for _ in range(_OBSTACLE_TRIES):
                if use_discs and (not use_boxes or rng.random() < round_fraction):
                    r = float(rng.uniform(r_lo, r_hi)) / res
                    ex = ey = r
                    shape = ("disc", r)
                else:
                    a, b = (float(v) / res for v in rng.uniform(b_lo, b_hi, 2))
                    yaw = float(rng.uniform(0, math.pi)) if rotate_boxes else 0.0
                    ex = (abs(a * math.cos(yaw)) + abs(b * math.sin(yaw))) / 2
                    ey = (abs(a * math.sin(yaw)) + abs(b * math.cos(yaw))) / 2
                    shape = ("box", a, b, yaw)
                if 2 * (lo_edge + ex) > nx or 2 * (lo_edge + ey) > ny:
                    continue
                cx = float(rng.uniform(lo_edge + ex, nx - lo_edge - ex))
                cy = float(rng.uniform(lo_edge + ey, ny - lo_edge - ey))
                if shape[0] == "disc":
                    mask = _disc_mask((nx, ny), cx, cy, shape[1])
                else:
                    mask = _box_mask((nx, ny), cx, cy, *shape[1:])
                if not mask.any() or dist[mask].min() < gap_cells + 1 - 1e-9:
                    continue      # too close to the wall or to an obstacle
                xs, ys = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
                bbox = (int(xs[0]), int(xs[-1]) + 1, int(ys[0]), int(ys[-1]) + 1)
                trial = _cut_keeps_body_connected(fits, mask, bbox, t_fit)
                if trial is None:
                    continue
                free &= ~mask
                fits = trial
                win, d = _near(mask, bbox, gap_cells + 1)
                dist[win] = np.minimum(dist[win], d)
                break
            else:
                best = max(best, placed)
                break             # obstacle `placed` found no place: start the hall again
        else:
            break
    else:
        raise ValueError(f"{what}: in {_OBSTACLE_RESTARTS} attempts the hall never held all "
                         f"n_obstacles={n_obstacles} (at best {best} placed, then the next found no place "
                         f"min_gap={min_gap} m from the others in {_OBSTACLE_TRIES} tries): "
                         f"lower n_obstacles, the obstacle sizes or min_gap")
    free = _fill_unreachable(free, t_fit, what)
    name = "obstacles" if isinstance(seed, np.random.Generator) else f"obstacles-{int(seed)}"
    return OccupancyMap(free, res, (0.0, 0.0, 0.0), name=name)


# ---------------------------------------------------------------------- splits
def map_seed(split: str, index: int) -> int:
    """The generator seed of map ``index`` of a split.

    ``SeedSequence(entropy=<fixed>, spawn_key=(split_id, index))`` hashed to 128 bits, the
    lowest bit replaced by the split's id (``"train"`` 0, ``"test"`` 1): train seeds are even
    and test seeds odd, so no seed (hence no map) of one split is a seed of the other.

    Parameters
    ----------
    split : {"train", "test"}
    index : int
        >= 0, e.g. an episode seed.

    Returns
    -------
    int
        A non-negative int below ``2**128``, for :func:`office_map` / :func:`obstacles_map`.

    Examples
    --------
    >>> from coverage_env.maps.procedural import map_seed
    >>> map_seed("train", 0) % 2, map_seed("test", 0) % 2
    (0, 1)
    >>> map_seed("train", 5) == map_seed("train", 5) != map_seed("train", 6)
    True
    """
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    if isinstance(index, bool) or not isinstance(index, Integral) or index < 0:
        raise ValueError(f"index must be an int >= 0, got {index!r}")
    sid = SPLITS.index(split)
    words = np.random.SeedSequence(_ENTROPY, spawn_key=(sid, int(index))).generate_state(4)
    h = sum(int(v) << (32 * i) for i, v in enumerate(words))
    return (h & ~1) | sid


_GENERATORS: dict[str, Callable[..., OccupancyMap]] = {"office": office_map,
                                                        "obstacles": obstacles_map}


def procedural_map(kind: str, seed: int, split: str = "train", **params: Any) -> OccupancyMap:
    """The map of episode ``seed`` in ``split``: ``<kind>_map(map_seed(split, seed), **params)``.

    Parameters
    ----------
    kind : {"office", "obstacles"}
        :func:`office_map` or :func:`obstacles_map`.
    seed : int
        Episode seed (>= 0), the index into the split's seed stream.
    split : {"train", "test"}
        Which stream; the two share no map.
    **params
        The generator's keyword parameters (``size``, ``resolution``, ...).

    Returns
    -------
    OccupancyMap
        Named ``"<kind>-<split>-<seed>"``.

    Examples
    --------
    >>> from coverage_env.maps.procedural import procedural_map
    >>> a = procedural_map("office", 0, size=(8.0, 6.0), resolution=0.1)
    >>> b = procedural_map("office", 0, split="test", size=(8.0, 6.0), resolution=0.1)
    >>> a.name, a.shape == b.shape, bool((a.free == b.free).all())
    ('office-train-0', True, False)
    """
    if kind not in _GENERATORS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    m = _GENERATORS[kind](map_seed(split, seed), **params)
    return OccupancyMap(m.free, m.resolution, m.origin, name=f"{kind}-{split}-{int(seed)}")
