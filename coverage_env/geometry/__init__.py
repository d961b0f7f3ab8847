"""Geometry core: grid charts, geodesic power Voronoi, coverage functional, Lloyd.

Pure numpy / scipy / numba; nothing here imports MuJoCo.

- :class:`GridSpace` -- a uniform grid over a 2-D chart as a graph with metric edge lengths
  (plane with obstacles, any metric, sphere, sphere patch, torus).
- :func:`geodesic_voronoi` -- exact geodesic power-Voronoi tessellation with first-edge
  directions (one compiled multi-source Dijkstra sweep).
- :func:`coverage_functional`, :func:`coverage_gradient`, :func:`cell_moments` -- ``H`` and
  its gradient (the paper's eqs. 1 and 6).
- :func:`lloyd` -- the generalised continuous-time Lloyd descent (eqs. 7, 9).
- :func:`euclidean_lloyd` -- the straight-line (Cortes et al.) Lloyd baseline.
- :func:`euler_characteristic` -- whether a cell is simply connected (Fig. 7).
"""

from .coverage import CellMoments, cell_moments, check_density, coverage_functional, coverage_gradient
from .euclidean import euclidean_lloyd, euclidean_lloyd_step, euclidean_voronoi
from .lloyd import LloydResult, lloyd, lloyd_velocity
from .space import GridSpace
from .topology import euler_characteristic
from .voronoi import Tessellation, geodesic_voronoi, validate_sites

__all__ = [
    "GridSpace",
    "Tessellation",
    "geodesic_voronoi",
    "validate_sites",
    "CellMoments",
    "cell_moments",
    "check_density",
    "coverage_functional",
    "coverage_gradient",
    "LloydResult",
    "lloyd",
    "lloyd_velocity",
    "euclidean_voronoi",
    "euclidean_lloyd_step",
    "euclidean_lloyd",
    "euler_characteristic",
]
