"""coverage_env: multi-robot coverage and exploration in non-Euclidean metric spaces.

``coverage_env.parallel_env(scenario, **overrides)`` is the PettingZoo ``ParallelEnv`` and
``coverage_env.env(...)`` its AEC version; :mod:`coverage_env.policies` has the reference
policy.  Layers (each a sub-package; lower layers never import higher ones):

- :mod:`coverage_env.geometry` -- pure numpy/scipy/numba: grid charts, geodesic (power)
  Voronoi tessellations, the coverage functional and the generalized Lloyd controller.
- :mod:`coverage_env.exploration` -- pure: the team's occupancy belief, entropy, eq. 10.
- :mod:`coverage_env.maps` -- occupancy maps (ROS ``map_server`` format and built-in maps).
- :mod:`coverage_env.tasks` -- pure: the scenario registry, the team's per-step geometry.
- :mod:`coverage_env.policies` -- pure: the geodesic-Lloyd reference policy and its helpers.
- :mod:`coverage_env.sim` -- MuJoCo scenes with differential-drive robots and a lidar.
- :mod:`coverage_env.render` -- off-screen rendering, 2-D overlays and videos.
- :mod:`coverage_env.envs` -- the PettingZoo environments (glue).
"""

__version__ = "0.1.0"

__all__ = ["parallel_env", "env", "__version__"]


def parallel_env(scenario="office_exploration", render_mode=None, **overrides):
    """The PettingZoo ``ParallelEnv`` of a scenario (see :mod:`coverage_env.envs.multi_robot`)."""
    from .envs import parallel_env as make

    return make(scenario, render_mode=render_mode, **overrides)


def env(scenario="office_exploration", render_mode=None, **overrides):
    """The AEC version of :func:`parallel_env`."""
    from .envs import env as make

    return make(scenario, render_mode=render_mode, **overrides)
