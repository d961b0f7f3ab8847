"""coverage_env: multi-robot coverage and exploration in non-Euclidean metric spaces.

Layers (each a sub-package; lower layers never import higher ones):

- :mod:`coverage_env.geometry` -- pure numpy/scipy/numba: grid charts, geodesic (power)
  Voronoi tessellations, the coverage functional and the generalized Lloyd controller.
- :mod:`coverage_env.maps` -- occupancy maps (ROS ``map_server`` format and built-in maps).
- :mod:`coverage_env.sim` -- MuJoCo scenes with differential-drive robots and a lidar.
- :mod:`coverage_env.render` -- off-screen rendering, 2-D overlays and videos.
"""

__version__ = "0.1.0"
