"""Occupancy maps for the coverage environments.

Load ROS ``map_server`` maps (YAML + PGM/PNG) and the built-in maps, keep the largest free
component, crop to the free space, and pool onto a coarser planning grid.

Built-in maps (``load_map(name)``, :func:`builtin_maps`):

* drawn in code, 0.05 m per cell: ``"lshape"`` (the paper's Fig. 4 room with an L-shaped
  obstacle, 200 x 200 cells) and ``"office"`` (rooms, doors and corridors, 284 x 333 cells);
* real floor plans (SLAM maps from public robotics repositories; sources, licences and
  attributions in ``assets/maps/README.md``): ``"willow"`` (Willow Garage, 566 x 608 at
  0.1 m; keep the largest component), ``"intel"`` (Intel Research Lab, 888 x 848 at 0.05 m,
  resolution assumed), ``"levine"`` (Levine Hall, 2048 x 2048 at 0.05 m; load it with
  ``free_thresh=0.1``, its outside is light grey) and ``"stata"`` (MIT Stata Center
  basement, 1730 x 1300 at 0.0504 m, origin yaw 3.14).

Generated maps (:mod:`coverage_env.maps.procedural`): :func:`office_map` (rooms, corridors,
doors, furniture) and :func:`obstacles_map` (an open hall with boxes and discs), pure
functions of a seed, connected for a disc robot; :func:`procedural_map` with
:func:`map_seed` gives disjoint ``"train"`` / ``"test"`` streams of them.

Array convention: ``OccupancyMap.free[ix, iy]`` -- x first, y second, ``iy = 0`` is the bottom
edge of the map (the *last* row of the image file). See :mod:`coverage_env.maps.occupancy`.

Example
-------
>>> from coverage_env.maps import load_map
>>> m = load_map("office", keep_largest=True, cell_size=0.1)
>>> m.shape, m.resolution
((142, 167), 0.1)
"""

from .occupancy import (DRAWN_MAPS, REAL_MAPS, OccupancyMap, builtin_maps, largest_component,
                        load_map, read_map_server)
from .procedural import (configuration_space, map_seed, obstacles_map, office_map,
                         procedural_map)

__all__ = ["OccupancyMap", "load_map", "read_map_server", "builtin_maps", "largest_component",
           "DRAWN_MAPS", "REAL_MAPS", "office_map", "obstacles_map", "procedural_map",
           "map_seed", "configuration_space"]
