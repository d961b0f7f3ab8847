"""Policies that drive the team from observations: the geodesic-Lloyd reference policy and
the scripted stand-in for an externally driven robot.  Pure: no MuJoCo.

- :class:`GeodesicLloydPolicy` -- the paper's control law with its greedy fallback.
- :class:`RoomKeeper` -- a scripted driver that keeps one robot inside its room (the
  externally driven robot of ``office_exploration_heterogeneous``, Fig. 10).
- :mod:`coverage_env.policies.control` -- the low-level drive and wall guard they share.
"""

from .lloyd import GeodesicLloydPolicy
from .scripted import RoomKeeper

__all__ = ["GeodesicLloydPolicy", "RoomKeeper"]
