"""The coverage functional and its gradient.

For robots at ``p_k`` with power offsets ``c_k`` and a density ``phi`` on the space,

.. math::  H = \\sum_k \\sum_{q \\in V_k} f_k(d(q, p_k)) \\, \\phi(q) \\, dA(q),
           \\qquad f_k(d) = d^2 + c_k,

with ``dA = sqrt(det eta) * cell area`` (``GridSpace.volume``).  On a reweighted view
(:meth:`GridSpace.reweighted`, the exploration metric ``zeta * I``) ``dA`` stays the base
space's: ``phi`` is integrated against the floor's own area, and ``zeta`` shapes the
distances ``d`` only (a decision of the exploration model, not an approximation).  Its
gradient with respect
to a robot's chart position (a covector; the paper's eq. 6, general anisotropic form) is

.. math::  \\partial H / \\partial p_k = -2 \\sum_{q \\in V_k} d(q, p_k)\\,
           \\frac{\\eta(p_k) z_{q,p_k}}{\\sqrt{z^T \\eta(p_k) z}} \\, \\phi(q) \\, dA(q),

where ``z_{q,p_k}`` points from the robot along its shortest path to ``q``.  The sign is
negative because moving the robot towards ``q`` shortens ``d(q, p_k)``.

Examples
--------
>>> import numpy as np
>>> from coverage_env.geometry import GridSpace, geodesic_voronoi, coverage_functional
>>> space = GridSpace.plane(np.ones((100, 100), bool), cell_size=0.01, connectivity=16)
>>> t = geodesic_voronoi(space, [[0.5, 0.5]])
>>> round(coverage_functional(space, t), 2)  # 1/6 = int |q - c|^2 (+2.6 % grid error)
0.17
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._kernels import cell_sums, check_values
from .space import GridSpace
from .voronoi import Tessellation

__all__ = [
    "CellMoments",
    "cell_moments",
    "coverage_functional",
    "coverage_gradient",
    "check_density",
]


def check_density(space: GridSpace, density, check_finite: bool = True) -> np.ndarray:
    """Validate a per-vertex density; ``None`` means ``phi = 1``.

    ``check_finite=False`` checks the shape only (see :func:`cell_moments`).

    Raises
    ------
    ValueError
        If the length differs from ``space.n_vertices`` or values are negative or not finite.
    """
    if density is None:
        return space._ones
    phi = np.asarray(density, dtype=float)
    if phi.shape == space.shape and phi.shape != (space.n_vertices,):
        phi = phi[space.free]
    if phi.shape != (space.n_vertices,):
        raise ValueError(
            f"density has shape {np.shape(density)}, expected ({space.n_vertices},) "
            f"(one value per free vertex) or the grid shape {space.shape}"
        )
    phi = np.ascontiguousarray(phi)
    if not check_finite:
        return phi
    bad = check_values(phi)
    if bad == 1:
        raise ValueError("density must be finite")
    if bad == 2:
        raise ValueError("density must be non-negative")
    return phi


@dataclass(frozen=True)
class CellMoments:
    """Per-robot integrals over the robots' cells.

    Attributes
    ----------
    mass : ndarray, shape (n,)
        ``sum_{q in V_k} phi dA``.
    moment : ndarray, shape (n, 2)
        ``sum_{q in V_k} d(q, p_k) z_{q,p_k} phi dA``: in flat space, ``mass * (centroid - p_k)``.
    cost : ndarray, shape (n,)
        Each robot's share of ``H``.
    """

    mass: np.ndarray
    moment: np.ndarray
    cost: np.ndarray

    @property
    def H(self) -> float:
        return float(self.cost.sum())


def cell_moments(space: GridSpace, tess: Tessellation, density=None, *, check_finite: bool = True) -> CellMoments:
    """Mass, first geodesic moment and coverage cost of each robot's cell (one pass).

    ``check_finite=False`` skips the scan of the density for NaN, inf and negative values
    (its shape is still checked), like scipy's flag of that name: for densities valid by
    construction, as eq. 10's (the scan costs nearly as much as the sums).
    """
    phi = check_density(space, density, check_finite)
    n = tess.n_robots
    mass, moment, cost = np.empty(n), np.empty((n, 2)), np.empty(n)
    area = space._uniform_area
    cell_sums(tess.owner, tess.distance, tess.direction, None if phi is space._ones else phi,
              space.volume if area is None else None, 0.0 if area is None else area, tess.offsets, mass, moment, cost)
    return CellMoments(mass=mass, moment=moment, cost=cost)


def coverage_functional(space: GridSpace, tess: Tessellation, density=None) -> float:
    """The coverage functional ``H`` (eq. 1 with ``f_k = d^2 + c_k``).

    Parameters
    ----------
    space : GridSpace
    tess : Tessellation
        From :func:`~coverage_env.geometry.geodesic_voronoi` on the same space.
    density : array_like, shape (N,) or ``space.shape``, optional
        ``phi`` at the vertices (default 1).

    Returns
    -------
    float
    """
    return cell_moments(space, tess, density).H


def coverage_gradient(space: GridSpace, tess: Tessellation, density=None) -> np.ndarray:
    """Gradient of ``H`` with respect to the robots' chart positions, shape (n, 2).

    A covector: ``dH ~ grad . dp``.  The steepest-descent velocity in the chart is
    ``-eta(p_k)^{-1} grad_k``.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.geometry import GridSpace, geodesic_voronoi
    >>> space = GridSpace.plane(np.ones((40, 40), bool), cell_size=0.025)
    >>> t = geodesic_voronoi(space, [[0.3, 0.5]])
    >>> g = coverage_gradient(space, t)       # moving right (to the centroid) lowers H
    >>> bool(g[0, 0] < 0 and abs(g[0, 1]) < 1e-3)
    True
    """
    m = cell_moments(space, tess, density)
    return -2.0 * np.einsum("kij,kj->ki", tess.site_metric, m.moment)
