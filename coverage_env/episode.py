"""One episode runner: the loop ``rollout``, ``baselines.evaluate`` and ``bench env`` share.

:func:`run_episode` steps an env that has just been reset with a policy (and the scripted
drivers of the scenario's ``external`` robots) until the env ends the episode or
``max_steps`` is reached, and returns an :class:`Episode`: the traces of ``H`` and of the
explored fraction, the return, the steps to 90 / 95 / 99 % explored (:data:`THRESHOLDS`,
:func:`first_reached`), the team's path length and contacts, and the time spent in the
policy and the env.  Callers add what is theirs through ``on_step`` (a video frame, a
progress bar).

Examples
--------
>>> import coverage_env
>>> from coverage_env.episode import run_episode
>>> from coverage_env.policies import GeodesicLloydPolicy
>>> env = coverage_env.parallel_env("l_shape_coverage", max_cycles=10)
>>> policy = GeodesicLloydPolicy(env)
>>> obs, infos = env.reset(seed=0)
>>> policy.reset()
>>> ep = run_episode(env, policy, obs, infos)
>>> ep.steps, len(ep.H), ep.truncated, bool(ep.ret > 0)
(10, 11, True, True)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

__all__ = ["Episode", "run_episode", "first_reached", "THRESHOLDS"]

#: Explored fractions whose first step an episode reports (``steps_to_90`` ...).
THRESHOLDS = (0.90, 0.95, 0.99)


def first_reached(explored: Sequence[float], thresholds: Sequence[float] = THRESHOLDS) -> dict:
    """``{"steps_to_90": step, ...}``: the first step (index of the trace, 0 = after reset)
    at which the explored fraction is at or above each threshold; ``None`` if never.

    >>> first_reached([0.0, 0.5, 0.95, 0.91, 0.99, 1.0])
    {'steps_to_90': 2, 'steps_to_95': 2, 'steps_to_99': 4}
    """
    ex = np.asarray(explored, float)
    out = {}
    for th in thresholds:
        hit = np.flatnonzero(ex >= th)
        out[f"steps_to_{round(th * 100)}"] = int(hit[0]) if hit.size else None
    return out


@dataclass
class Episode:
    """What one episode did (see :func:`run_episode`).

    Attributes
    ----------
    steps : int
        Control steps run.
    H, explored : list of float
        ``H`` (the scored functional) and the explored fraction after reset and after each step.
    ret : float
        The summed team reward.
    H0, H_ref : float
        The reward's ``H_0`` and ``H_ref`` (from the reset's infos).
    terminated, truncated : bool
        How it ended (neither when ``max_steps`` stopped it first).
    collisions : float
        Robot-steps in contact, summed over the team (``external`` robots left out).
    path_length : float
        Metres driven, summed over the team (from the observed positions).
    policy_s, env_s : float
        Wall time in the policy (and the external drivers) and in ``env.step``.
    last_infos, last_obs : dict
        The final step's infos (the episode's metrics) and observations (to go on from).
    """

    steps: int = 0
    H: list = field(default_factory=list)
    explored: list = field(default_factory=list)
    ret: float = 0.0
    H0: float = float("nan")
    H_ref: float = float("nan")
    terminated: bool = False
    truncated: bool = False
    collisions: float = 0.0
    path_length: float = 0.0
    policy_s: float = 0.0
    env_s: float = 0.0
    last_infos: dict = field(default_factory=dict)
    last_obs: dict = field(default_factory=dict)

    @property
    def reached(self) -> dict:
        """Steps to each of :data:`THRESHOLDS` explored (:func:`first_reached`)."""
        return first_reached(self.explored)


def _positions(env, obs: dict) -> np.ndarray:
    """The team's observed positions (float32 values as float64): from a Dict observation, or
    the tail of ``env.state()`` in the flat layout."""
    o = next(iter(obs.values())) if obs else None
    if isinstance(o, dict):
        return np.asarray(o["positions"], float)
    return np.asarray(env.state()[-3 * env.n:], float).reshape(env.n, 3)[:, :2]


def run_episode(env, policy: Callable, obs: dict, infos: dict, *, keepers: Sequence = (),
                max_steps: int | None = None,
                on_step: Callable[[int, dict, dict, dict], None] | None = None) -> Episode:
    """Run the episode an env has just been reset into.

    Parameters
    ----------
    env : CoverageParallelEnv
        Reset (``obs, infos`` are what ``reset`` returned); the policy reset too.
    policy : callable
        ``observations -> actions`` for the team (agents it leaves out, like ``external``
        robots without a driver, get a zero action).
    obs, infos : dict
        From ``env.reset``.
    keepers : sequence of callables
        Drivers of the ``external`` robots, called like the policy; their actions win.
    max_steps : int, optional
        Stop after this many steps even if the env goes on (benchmarks).
    on_step : callable, optional
        ``on_step(step, obs, rewards, infos)`` after each step (frames, progress).

    Returns
    -------
    Episode
    """
    a0 = env.possible_agents[0]
    first = infos[a0]
    ep = Episode(H=[float(first["H"])], explored=[float(first["explored_fraction"])], H0=float(first["H_0"]),
                 H_ref=float(first["H_ref"]), last_infos=infos, last_obs=obs)
    team = [i for i in range(env.n) if i not in env.scenario.external]
    prev = _positions(env, obs)
    while env.agents and (max_steps is None or ep.steps < max_steps):
        t0 = time.perf_counter()
        act = dict(policy(obs))
        for keeper in keepers:
            act.update(keeper(obs))
        for a in env.agents:
            act.setdefault(a, np.zeros(2, np.float32))
        t1 = time.perf_counter()
        obs, rewards, terms, truncs, infos = env.step(act)
        t2 = time.perf_counter()
        ep.policy_s += t1 - t0
        ep.env_s += t2 - t1
        ep.steps += 1
        ep.ret += float(rewards[a0])
        ep.terminated = any(terms.values())
        ep.truncated = any(truncs.values())
        last = infos[a0]
        ep.H.append(float(last["H"]))
        ep.explored.append(float(last["explored_fraction"]))
        pos = _positions(env, obs)
        ep.path_length += float(np.linalg.norm(pos[team] - prev[team], axis=1).sum())
        prev = pos
        ep.last_infos, ep.last_obs = infos, obs
        if on_step is not None:
            on_step(ep.steps, obs, rewards, infos)
    ep.collisions = float(sum(ep.last_infos[env.possible_agents[i]]["collisions_total"] for i in team))
    return ep
