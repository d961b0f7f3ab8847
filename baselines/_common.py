"""What the baselines share: :class:`coverage_env.policies.TeamPolicy`, the base of every team
policy (the read of the maps and poses, the frames, the configuration-space planner, the
wall guard and the drive), kept importable here under its old path.

Everything it offers works from the observations (the ``global`` layout's ``maps``, ``pose``,
``positions``; ``env.state()`` in the layouts without the whole-grid maps) and the env's
static description (grid geometry, robot limits, the scenario); nothing reads the simulator
or ``env.truth_free``.  Every baseline gets the reference policy's low-level controller and
differs only in where it wants to go.
"""

from __future__ import annotations

from coverage_env.policies.base import LN2, TeamPolicy

__all__ = ["LN2", "TeamPolicy"]
