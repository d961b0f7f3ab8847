"""Baselines for the coverage_env benchmark, with the reference policy's interface.

``policy = make_policy(name, env)``; ``policy.reset()`` after ``env.reset`` (baselines also
take ``reset(seed)``), then ``actions = policy(observations)`` -- actions for the team, never
for ``external`` robots.  Registry names:

- ``geodesic_lloyd``: the reference, :class:`coverage_env.policies.GeodesicLloydPolicy`
- ``euclidean_lloyd``: :class:`EuclideanLloydPolicy` (Cortes et al. 2004)
- ``discrete_search``: :class:`DiscreteSearchPolicy` (Durham, Carli, Frasca, Bullo 2012)
- ``frontier``: :class:`FrontierPolicy` (ROS explore_lite style)
- ``random``: :class:`RandomWalkPolicy` (random walk with wall avoidance)
- ``learned``, ``imitation``, ``ppo``: the shared-parameter networks of :mod:`baselines.learned`
  (imitation of the reference with DAgger; independent PPO from the reward; ``learned`` the
  better of the two on the held-out maps), each loading its checkpoint shipped in
  ``baselines/learned/checkpoints``; they need torch (``pip install -e ".[learn]"``), the
  rest of the package does not

``python -m baselines.evaluate`` compares them (see :mod:`baselines.evaluate`).

Examples
--------
>>> import coverage_env, baselines
>>> baselines.policy_names()
['geodesic_lloyd', 'euclidean_lloyd', 'discrete_search', 'frontier', 'random', 'learned', 'imitation', 'ppo']
>>> env = coverage_env.parallel_env("l_shape_coverage", max_cycles=3)
>>> obs, _ = env.reset(seed=0)
>>> policy = baselines.make_policy("euclidean_lloyd", env)
>>> policy.reset()
>>> sorted(policy(obs))
['robot_0', 'robot_1', 'robot_2']
"""

from __future__ import annotations

from coverage_env.policies import GeodesicLloydPolicy

from .discrete_search import DiscreteSearchPolicy
from .euclidean_lloyd import EuclideanLloydPolicy
from .frontier import FrontierPolicy
from .learned import BestLearnedPolicy, ImitationPolicy, PPOPolicy
from .random_walk import RandomWalkPolicy

__all__ = ["GeodesicLloydPolicy", "EuclideanLloydPolicy", "DiscreteSearchPolicy", "FrontierPolicy",
           "RandomWalkPolicy", "BestLearnedPolicy", "ImitationPolicy", "PPOPolicy", "POLICIES", "policy_names", "make_policy"]

POLICIES = {
    "geodesic_lloyd": GeodesicLloydPolicy,
    "euclidean_lloyd": EuclideanLloydPolicy,
    "discrete_search": DiscreteSearchPolicy,
    "frontier": FrontierPolicy,
    "random": RandomWalkPolicy,
    "learned": BestLearnedPolicy,
    "imitation": ImitationPolicy,
    "ppo": PPOPolicy,
}


def policy_names() -> list[str]:
    """Registered policy names, the reference first."""
    return list(POLICIES)


def make_policy(name: str, env, **kwargs):
    """Build the policy ``name`` for ``env`` (a clear error for an unknown name)."""
    try:
        cls = POLICIES[name]
    except KeyError:
        raise ValueError(f"unknown policy {name!r}; known: {', '.join(POLICIES)}") from None
    return cls(env, **kwargs)
