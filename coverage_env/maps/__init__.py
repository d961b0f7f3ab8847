"""Occupancy maps for the coverage environments.

Load ROS ``map_server`` maps (YAML + PGM/PNG) and the built-in maps (``"lshape"``: the paper's
Fig. 4 room with an L-shaped obstacle, 200 x 200 cells; ``"office"``: rooms, doors and
corridors, 284 x 333 cells; both at 0.05 m per cell), keep the largest free component, and
pool onto a coarser planning grid.

Array convention: ``OccupancyMap.free[ix, iy]`` -- x first, y second, ``iy = 0`` is the bottom
edge of the map (the *last* row of the image file). See :mod:`coverage_env.maps.occupancy`.

Example
-------
>>> from coverage_env.maps import load_map
>>> m = load_map("office", keep_largest=True, cell_size=0.1)
>>> m.shape, m.resolution
((142, 167), 0.1)
"""

from .occupancy import OccupancyMap, builtin_maps, largest_component, load_map, read_map_server

__all__ = ["OccupancyMap", "load_map", "read_map_server", "builtin_maps", "largest_component"]
