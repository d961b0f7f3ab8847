"""The team's geometry at one control step: the tessellation both the env and the policy use.

:class:`TeamPlanner` turns what the robots observe -- their positions and the team's maps --
into the coverage functional of the paper and the quantities the control law needs:

* **coverage tasks** (known map): the plane over the planning grid's free cells, ``phi = 1``,
  the Euclidean metric; ``H`` is eq. 1.
* **exploration tasks**: the plane over *every* cell of the planning grid (unknown cells may
  be free), reweighted every step (:meth:`GridSpace.reweighted`) with eq. 10's metric weight
  ``zeta`` from the entropy map and with the cells believed occupied removed; ``phi`` is eq.
  10's density.  ``H`` integrates ``phi`` against the floor's cell area; ``zeta`` shapes the
  distances only.

Heterogeneous sensors make it a power diagram, ``f_k(d) = d^2 + c_k``.  **Offsets' units:**
``d`` is a metric length, and in explored space (where sensors have done their work) the
metric is ``eps_zeta * I``, so a sensor radius ``R_k`` (metres) is ``sqrt(eps_zeta) R_k`` long
there and ``c_k = eps_zeta * (R_max^2 - R_k^2)`` (``1 * (...)`` on coverage tasks).  Shifting
all offsets by a constant changes no cell and no gradient; the shift makes the largest
sensor's offset 0, so every ``c_k >= 0`` and ``H > 0`` (the reward divides by ``H_0``).  With
``-R_k^2`` in square metres instead, a 5 m sensor would own nearly every explored cell
(distances there are a tenth of the metres), which the tests rule out.

The env computes :class:`TeamGeometry` for its reward from the same float32 arrays it puts
in the observations (entropy / ln 2, occupancy probability, positions), and so does the
reference policy from the observations.  Each planner keeps a one-entry cache keyed on
those inputs' *values*; the env exposes its planner (``env.planner``) and the reference
policy built on an env uses that one, so the second call of a step is free without either
side reading the other's state (a miss only costs time, never changes a result).  Two envs
in one process have two planners and two caches: they never evict each other.

The functional an env rewards integrates over a *scoring mask* (:meth:`TeamPlanner.scored`):
on exploration tasks the floor cells a robot could ever observe, since the cells that are
not floor (wall interiors, the outside of a building) are never seen, keep their
unexplored density for ever and would dominate ``H`` at the end of a complete exploration.
The tessellation and the law are unchanged by the mask: they see only observations.

Chart coordinates are the planning grid's local frame (metres from its lower-left corner,
axes along the grid); :meth:`TeamPlanner.to_chart` / :meth:`to_world` convert.

Examples
--------
>>> import numpy as np
>>> from coverage_env.tasks.team import TeamPlanner
>>> free = np.ones((40, 30), bool); free[20, 5:30] = False
>>> planner = TeamPlanner(free.shape, 0.1, task="coverage", free=free)
>>> g = planner([[0.55, 0.55], [3.05, 2.55]])
>>> g.tess.owner.max(), bool(g.H > 0)
(np.int32(1), True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numba import njit

from ..exploration import observed_fields, power_offsets
from ..geometry import (CellMoments, GridSpace, Tessellation, cell_moments, check_density, geodesic_voronoi, lloyd,
                        lloyd_velocity)

__all__ = ["GridFrame", "TeamGeometry", "TeamPlanner"]

LN2 = math.log(2.0)


class GridFrame:
    """The chart of a planning grid: metres from its lower-left corner, axes along the grid.

    Examples
    --------
    >>> import numpy as np
    >>> f = GridFrame((1.0, 2.0, np.pi / 2))
    >>> f.to_chart([1.0, 3.0]).round(6).tolist(), f.to_world([1.0, 0.0]).round(6).tolist()
    ([1.0, 0.0], [1.0, 3.0])
    """

    def __init__(self, origin: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        self.origin = tuple(float(v) for v in origin) + (0.0,) * (3 - len(origin))
        self._cos, self._sin = math.cos(self.origin[2]), math.sin(self.origin[2])

    def to_chart(self, world) -> np.ndarray:
        """World ``(..., 2)`` -> chart (the grid's local frame), float64."""
        p = np.asarray(world, dtype=np.float64)[..., :2] - np.asarray(self.origin[:2])
        c, s = self._cos, self._sin
        return np.stack([c * p[..., 0] + s * p[..., 1], -s * p[..., 0] + c * p[..., 1]], axis=-1)

    def to_world(self, chart, *, vector: bool = False) -> np.ndarray:
        """Chart ``(..., 2)`` -> world (a direction with ``vector=True``)."""
        p = np.asarray(chart, dtype=np.float64)
        c, s = self._cos, self._sin
        out = np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1)
        return out if vector else out + np.asarray(self.origin[:2])


@dataclass(frozen=True)
class TeamGeometry:
    """One step's geometry.  Per-vertex arrays follow ``space.coords`` (chart coordinates).

    Attributes
    ----------
    space : GridSpace
        The space tessellated (a reweighted view on exploration tasks).
    tess : Tessellation
    moments : CellMoments
    phi : ndarray, shape (N,)
        Density per vertex.
    entropy : ndarray, shape (N,)
        Entropy (nats) per vertex (zeros on coverage tasks).
    H : float
        The coverage functional.
    H_k : ndarray, shape (n,)
        Each robot's cell term (``H = sum H_k``).
    velocity : ndarray, shape (n, 2)
        The reference law ``u_k = sum d z phi dA / sum phi dA`` (chart units; in flat space
        the step to the cell's centroid).
    positions : ndarray, shape (n, 2)
        Robot positions used (chart).
    """

    space: GridSpace
    tess: Tessellation
    moments: CellMoments
    phi: np.ndarray
    entropy: np.ndarray
    H: float
    H_k: np.ndarray
    velocity: np.ndarray
    positions: np.ndarray


class TeamPlanner(GridFrame):
    """Builds a :class:`TeamGeometry` from observed maps and positions.

    Parameters
    ----------
    shape : (int, int)
        Planning grid ``(nx, ny)``.
    resolution : float
        Cell size, m.
    origin : (x, y, yaw)
        World pose of the grid's lower-left corner.
    task : {"coverage", "exploration"}
    free : ndarray of bool, optional
        The known free cells (coverage tasks; required there).
    radii : sequence of float, optional
        Sensor radii (power offsets; default equal).
    tau, eps_phi, eps_zeta, occupied_threshold : float
        Eq. 10 and the blocking rule (exploration tasks).
    """

    def __init__(self, shape: tuple[int, int], resolution: float, origin: Sequence[float] = (0.0, 0.0, 0.0),
                 *, task: str = "exploration", free: np.ndarray | None = None,
                 radii: Sequence[float] | None = None, tau: float = 0.1, eps_phi: float = 1e-3,
                 eps_zeta: float = 1e-2, occupied_threshold: float = 0.8) -> None:
        if task not in ("coverage", "exploration"):
            raise ValueError(f"task must be 'coverage' or 'exploration', got {task!r}")
        super().__init__(origin)
        self.shape = (int(shape[0]), int(shape[1]))
        self.resolution = float(resolution)
        self.task = task
        self.tau, self.eps_phi, self.eps_zeta = float(tau), float(eps_phi), float(eps_zeta)
        self.occupied_threshold = float(occupied_threshold)
        if task == "coverage":
            if free is None:
                raise ValueError("a coverage task needs the known free cells (free=...)")
            free = np.asarray(free, dtype=bool)
            if free.shape != self.shape:
                raise ValueError(f"free has shape {free.shape}, expected {self.shape}")
        else:
            free = np.ones(self.shape, dtype=bool)
        self.free = free
        self.space = GridSpace.plane(free, self.resolution)
        self.radii = None if radii is None else tuple(float(r) for r in radii)
        scale = 1.0 if task == "coverage" else self.eps_zeta
        self.offsets = None
        if self.radii is not None and len(set(self.radii)) > 1:
            self.offsets = power_offsets(self.radii, scale)
        self._key = (self.shape, self.resolution, self.origin, task, self.radii, self.tau, self.eps_phi,
                     self.eps_zeta, self.occupied_threshold)
        self._last: tuple | None = None  # this planner's one-entry cache: (key arrays..., result)

    @classmethod
    def for_scenario(cls, scenario, grid) -> "TeamPlanner":
        """The planner of a scenario on a planning grid (an ``OccupancyMap``): its task, sensor
        radii and eq. 10 parameters; on coverage tasks the grid's free cells are the known map."""
        s = scenario
        return cls(grid.shape, grid.resolution, grid.origin, task=s.task,
                   free=None if s.task == "exploration" else grid.free, radii=s.radii(), tau=s.tau,
                   eps_phi=s.eps_phi, eps_zeta=s.eps_zeta, occupied_threshold=s.occupied_threshold)

    def serves(self, scenario, grid) -> bool:
        """Whether this planner computes what :meth:`for_scenario` of ``scenario`` and ``grid``
        would (the same grid frame, task, radii, eq. 10 parameters and known free cells),
        without building that planner: an env's new map, or a policy asking whether it may
        share the env's planner and its cache."""
        s = scenario
        shape = (int(grid.shape[0]), int(grid.shape[1]))
        key = (shape, float(grid.resolution), GridFrame(grid.origin).origin, s.task,
               tuple(float(r) for r in s.radii()), float(s.tau), float(s.eps_phi), float(s.eps_zeta),
               float(s.occupied_threshold))
        return key == self._key and (s.task == "exploration" or np.array_equal(grid.free, self.free))

    def scored(self, geo: "TeamGeometry", mask: np.ndarray | None) -> tuple[float, np.ndarray]:
        """``(H, H_k)`` of ``geo`` integrated over the grid cells ``mask`` only (the same
        tessellation, distances and density; cells outside the mask count 0).  ``mask=None``
        is the whole space: ``(geo.H, geo.H_k)``.

        Parameters
        ----------
        geo : TeamGeometry
            A geometry this planner computed.
        mask : ndarray of bool, shape ``self.shape``, optional
            The cells to integrate over.
        """
        if mask is None:
            return float(geo.H), geo.H_k.copy()
        mask = np.asarray(mask, bool)
        if mask.shape != self.shape:
            raise ValueError(f"mask has shape {mask.shape}, expected {self.shape}")
        space = geo.space
        keep = mask[space.free]  # per vertex (vertices are the free cells, row-major)
        phi = np.where(keep, geo.phi, 0.0)
        mom = cell_moments(space, geo.tess, phi, check_finite=False)
        return mom.H, mom.cost.copy()

    def descent_H(self, positions, steps: int = 300) -> float:
        """The coverage functional where the geometry core's point-robot Lloyd descent
        (:func:`~coverage_env.geometry.lloyd`, no polish) ends from world ``positions``
        (coverage tasks): the reference an episode's return is normalised by.

        Raises
        ------
        ValueError
            On an exploration task (its map is unknown: there is no fixed functional to
            descend).
        """
        if self.task != "coverage":
            raise ValueError("descent_H needs a known map (a coverage task)")
        chart = self._snap(self.to_chart(np.asarray(positions, dtype=np.float64)))
        res = lloyd(self.space, chart, offsets=self.offsets, steps=int(steps), polish=False)
        return float(res.H[-1])

    # ------------------------------------------------------------------ the step
    def __call__(self, positions, entropy: np.ndarray | None = None,
                 occupancy: np.ndarray | None = None) -> TeamGeometry:
        """The geometry for robots at world ``positions`` (n, 2).

        ``entropy`` (normalised by ln 2, in [0, 1]) and ``occupancy`` (probability) are grids
        of the planning grid's shape, as in the observation (exploration tasks only).
        """
        pos = np.asarray(positions)
        if pos.ndim != 2 or pos.shape[1] < 2:
            raise ValueError(f"positions must have shape (n, 2), got {pos.shape}")
        if self.task == "exploration":
            if entropy is None or occupancy is None:
                raise ValueError("an exploration task needs the entropy and occupancy maps")
            entropy = np.asarray(entropy)
            occupancy = np.asarray(occupancy)
            if entropy.shape != self.shape or occupancy.shape != self.shape:
                raise ValueError(f"maps must have the grid's shape {self.shape}, got "
                                 f"{entropy.shape} and {occupancy.shape}")
        last = self._last
        if (last is not None and last[0] == self._key and np.array_equal(last[1], pos)
                and _same_maps(last[2], last[3], entropy, occupancy)
                and (self.task == "exploration" or np.array_equal(last[4], self.free))):
            return last[5]
        geo = self._compute(pos, entropy, occupancy)
        self._last = (self._key, pos.copy(), None if entropy is None else entropy.copy(),
                             None if occupancy is None else occupancy.copy(), self.free, geo)
        return geo

    def _compute(self, pos, entropy, occupancy) -> TeamGeometry:
        base = self.space
        chart = self._snap(self.to_chart(pos))
        if self.task == "coverage":
            space = base
            phi = check_density(base, None)  # phi = 1: the space's shared array of ones
            ent = np.zeros(base.n_vertices)
        else:
            if entropy.dtype not in (np.float32, np.float64):  # ints, float16: the compiled pass takes these two
                entropy = entropy.astype(np.float64)
            if occupancy.dtype not in (np.float32, np.float64):
                occupancy = occupancy.astype(np.float64)
            # eq. 10 and the cells believed occupied, in one pass; all cells are vertices
            # (row-major), so the flat arrays are per vertex
            e, phi, zeta, blocked = observed_fields(entropy, occupancy, self.tau, self.eps_phi, self.eps_zeta,
                                                    self.occupied_threshold, entropy_scale=LN2)
            v = base.nearest_vertex(chart)
            blocked[v] = False  # a robot stands there: free, whatever the belief says
            space = base.reweighted(zeta, blocked)
            ent = e
        tess = geodesic_voronoi(space, chart, self.offsets)
        mom = cell_moments(space, tess, phi, check_finite=False)  # phi: eq. 10's or 1, valid by construction
        u = lloyd_velocity(space, tess, moments=mom)
        return TeamGeometry(space=space, tess=tess, moments=mom, phi=phi, entropy=ent, H=mom.H,
                            H_k=mom.cost.copy(), velocity=u, positions=chart)

    def _snap(self, chart: np.ndarray) -> np.ndarray:
        """Positions in a cell that is no vertex (coarse grids next to walls) move to the
        nearest vertex's centre; positions outside the grid are clipped into it."""
        s = self.space
        eps = 1e-9 * self.resolution
        chart = np.clip(chart, s.lower + eps, s.upper - eps)
        v = s.nearest_vertex(chart)
        bad = v < 0
        if bad.any():
            d = np.linalg.norm(s.coords[None, :, :] - chart[bad][:, None, :], axis=2)
            chart = chart.copy()
            chart[bad] = s.coords[np.argmin(d, axis=1)]
        return chart


def _same_maps(ce, co, e, o) -> bool:
    """``np.array_equal(ce, e) and np.array_equal(co, o)`` (``None`` equals only ``None``),
    the two maps compared in one compiled pass: the observed maps are channels of one
    interleaved image, so the pass reads it once (the planner's overhead in the env loop,
    both calls of a step less their computation: 0.50 -> 0.39 ms)."""
    if ce is None or e is None or co is None or o is None:
        return ce is None and e is None and co is None and o is None
    if not (ce.shape == e.shape == co.shape == o.shape) or e.ndim != 2:
        return ce.shape == e.shape and co.shape == o.shape and np.array_equal(ce, e) and np.array_equal(co, o)
    return bool(_equal_pairs(ce, co, e, o))


@njit(cache=True, nogil=True)
def _equal_pairs(ca, cb, a, b):  # pragma: no cover - jit
    nx, ny = a.shape
    for i in range(nx):
        for j in range(ny):
            if a[i, j] != ca[i, j] or b[i, j] != cb[i, j]:
                return False
    return True
