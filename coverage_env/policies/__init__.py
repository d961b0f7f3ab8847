"""Policies that drive the team from observations: the geodesic-Lloyd reference policy, the
base every team policy builds on, and the scripted stand-in for an externally driven robot.
Pure: no MuJoCo.

- :class:`GeodesicLloydPolicy` -- the paper's control law with its greedy fallback, and its
  parameters :class:`LloydConfig` (:mod:`coverage_env.policies.lloyd`).
- :class:`TeamPolicy` -- the base of the team policies (the reference and the baselines): the
  read of the maps and poses in every observation layout, the wall guard, the teammate stop
  and the drive (:mod:`coverage_env.policies.base`).
- :class:`RoomKeeper` -- a scripted driver that keeps one robot inside its room (the
  externally driven robot of ``office_exploration_heterogeneous``, Fig. 10).
- :mod:`coverage_env.policies.control` -- the low-level drive and wall guard they share.
- :mod:`coverage_env.policies.navigation` -- the configuration space, carrot following and
  frontier cells they plan with.
"""

from . import control, navigation
from .base import TeamPolicy
from .lloyd import GeodesicLloydPolicy, LloydConfig
from .scripted import RoomKeeper

__all__ = ["GeodesicLloydPolicy", "LloydConfig", "TeamPolicy", "RoomKeeper", "control", "navigation"]
