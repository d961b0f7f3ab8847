"""The learned policies' interface: ``policy = LearnedPolicy(env, checkpoint=...)``,
``policy.reset()``, ``actions = policy(observations)``, like every baseline.

The network is shared by the team: each robot's action is the Gaussian's mean for its own
inputs (:mod:`baselines.learned.features`), so the policy is deterministic and decentralised.
It runs on an env of the checkpoint's team size in the ``egocentric`` layout with the
checkpoint's window, or in the ``global`` layout (the window is cut from the shared map the
way the env cuts it; a checkpoint with the whole-map view runs in the ``global`` layout
only); anything else is a ``ValueError`` naming the mismatch.

A checkpoint's ``meta["action"]`` says what the network's two outputs are: ``"drive"``
(the env's action, forward and turn, as trained before 0.2.0's intent head) or ``"intent"``
(the world velocity the robot should track, over its top speed: what the reference's
turn-then-drive command tracks, :attr:`coverage_env.policies.TeamPolicy.intent`); an intent
becomes the env's action by the same turn-then-drive every policy of the project drives
with (:func:`drive_intents`).

Without ``checkpoint=`` a policy loads the one shipped for the env's task: coverage tasks
``checkpoints/{algo}.pt`` (trained on ``procedural_obstacles_coverage``), exploration tasks
``checkpoints/{algo}_exploration.pt`` (trained on ``procedural_office_exploration``) where
one is shipped; where none is, a ``FileNotFoundError`` says so.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .features import FeatureSpec, vector_size

__all__ = ["drive_intents", "ACTIONS", "LearnedPolicy", "ImitationPolicy", "PPOPolicy", "BestLearnedPolicy", "CHECKPOINT_DIR",
           "shipped_checkpoint", "load_checkpoint", "check_compatible", "require_torch", "BEST"]

CHECKPOINT_DIR = Path(__file__).resolve().parent / "checkpoints"
#: the algorithm whose shipped checkpoint ``learned`` loads, per task (the better on the test maps)
BEST = {"coverage": "imitation", "exploration": "imitation"}
#: what a shipped checkpoint's file name adds to the algorithm's, per task
TASK_SUFFIX = {"coverage": "", "exploration": "_exploration"}
FORMAT = 1
#: what a network's two outputs can be (``meta["action"]``; ``drive`` where a checkpoint says none)
ACTIONS = ("drive", "intent")


def drive_intents(intents, yaws, max_linear, max_angular) -> np.ndarray:
    """The env's normalised actions ``(n, 2)`` float32 that track ``intents`` (``(n, 2)``: world
    velocities over each robot's top speed, clipped to the unit disc) from headings ``yaws``
    by turn-then-drive (:func:`coverage_env.policies.control.unicycle_command`, the drive of
    the reference policy and the baselines).

    >>> drive_intents([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0], [0.5, 0.5], [2.0, 2.0]).tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    """
    from coverage_env.policies.control import unicycle_command

    u = np.asarray(intents, float).reshape(-1, 2)
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    u = u / np.maximum(norm, 1.0)
    lin = np.broadcast_to(np.asarray(max_linear, float), (len(u),))
    ang = np.broadcast_to(np.asarray(max_angular, float), (len(u),))
    out = np.empty((len(u), 2), np.float32)
    for k, (v, yaw) in enumerate(zip(u * lin[:, None], np.asarray(yaws, float).reshape(-1))):
        fwd, turn = unicycle_command(v, float(yaw), lin[k], ang[k])
        out[k] = (fwd / lin[k], turn / ang[k])
    return out


def action_kind(meta: dict) -> str:
    """``meta["action"]`` (``drive`` for checkpoints written before the intent head)."""
    kind = meta.get("action", "drive")
    if kind not in ACTIONS:
        raise ValueError(f"checkpoint's action {kind!r} is not one of {', '.join(ACTIONS)}")
    return kind


def require_torch():
    try:
        import torch
    except ImportError:  # pragma: no cover - exercised only without torch
        raise ImportError("the learned policies need torch: pip install -e \".[learn]\" "
                          "(CPU build: pip install torch==2.13.0)") from None
    return torch


def shipped_checkpoint(algo: str, task: str = "coverage") -> Path:
    """Path of the shipped checkpoint for ``algo`` (``imitation`` or ``ppo``) on ``task``
    (``coverage`` or ``exploration``); it may not exist (nothing shipped for that pair)."""
    if task not in TASK_SUFFIX:
        raise ValueError(f"unknown task {task!r}; known: {', '.join(TASK_SUFFIX)}")
    return CHECKPOINT_DIR / f"{algo}{TASK_SUFFIX[task]}.pt"


def load_checkpoint(path) -> dict:
    """A checkpoint's dict (``meta``, ``model`` and, for training checkpoints, more); a clear
    ``FileNotFoundError`` / ``ValueError`` for a missing or foreign file."""
    torch = require_torch()
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint not found: {path}")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # a truncated or non-torch file
        raise ValueError(f"cannot read checkpoint {path}: {e}") from None
    if not isinstance(ck, dict) or ck.get("format") != FORMAT or "meta" not in ck or "model" not in ck:
        raise ValueError(f"{path} is not a baselines.learned checkpoint (format {FORMAT})")
    return ck


def check_compatible(meta: dict, env, source: str = "checkpoint") -> None:
    """``ValueError`` unless ``env`` gives the inputs ``meta`` was trained on."""
    s = env.scenario
    n = len(env.possible_agents)
    if int(meta["n_agents"]) != n or int(meta["vec_dim"]) != vector_size(n):
        raise ValueError(f"{source} is for a team of {meta['n_agents']} robots; this env has {n}")
    if s.obs_layout not in ("egocentric", "global"):
        raise ValueError(f"{source} reads egocentric windows; obs_layout={s.obs_layout!r} is not supported "
                         "(use 'egocentric' or 'global')")
    if s.obs_layout == "egocentric" and int(s.window) != int(meta["window"]):
        raise ValueError(f"{source} was trained on a {meta['window']}-cell egocentric window; "
                         f"this env's window is {s.window}")
    if int(meta.get("coarse", 0)) and s.obs_layout != "global":
        raise ValueError(f"{source} reads a {meta['coarse']} x {meta['coarse']} view of the whole map; "
                         f"obs_layout={s.obs_layout!r} holds none (use 'global')")


def build_model(meta: dict):
    from .model import ActorCritic

    return ActorCritic(int(meta["window"]) // int(meta["pool"]), int(meta["vec_dim"]), int(meta["hidden"]),
                       coarse=int(meta.get("coarse", 0)))


class LearnedPolicy:
    """A trained shared-parameter network driving the team (see the module docstring).

    Parameters
    ----------
    env : CoverageParallelEnv (or its static description)
    checkpoint : path, optional
        A checkpoint written by ``python -m baselines.train`` (``policy.pt`` or a training
        ``checkpoint.pt``); by default the one shipped for :attr:`algo` and the env's task.
    threads : int or None
        ``torch.set_num_threads`` for the process (1 by default: the network is small, and
        on a loaded 2-core host two threads made a call 59 ms against 7.6 ms); ``None``
        leaves torch's setting alone.
    """

    name = "learned"
    algo = "imitation"

    def __init__(self, env, *, checkpoint=None, threads: int | None = 1, **_ignored) -> None:
        torch = require_torch()
        if threads is not None:
            torch.set_num_threads(int(threads))
        self.torch = torch
        if checkpoint is None:
            path, missing = self._shipped(env.scenario)
            if missing:
                raise FileNotFoundError(f"{missing}; pass checkpoint=PATH (a policy.pt that python -m "
                                        "baselines.train wrote)")
        else:
            path = Path(checkpoint)
        ck = load_checkpoint(path)
        self.meta = dict(ck["meta"])
        check_compatible(self.meta, env, source=f"checkpoint {path.name}")
        self.path = path
        self.features = FeatureSpec(env, int(self.meta["window"]), int(self.meta["pool"]),
                                    int(self.meta.get("coarse", 0)))
        self.model = build_model(self.meta)
        self.model.load_state_dict(ck["model"])
        self.model.eval()
        self.team = self.features.team
        self.action = action_kind(self.meta)
        self._index = {a: i for i, a in enumerate(env.possible_agents)}
        self._max_linear = np.broadcast_to(np.asarray(env.max_linear, float), (len(self._index),))
        self._max_angular = np.broadcast_to(np.asarray(env.max_angular, float), (len(self._index),))

    @classmethod
    def algo_for(cls, task: str) -> str:
        """The algorithm whose shipped checkpoint this policy loads on ``task``."""
        return cls.algo

    @classmethod
    def _shipped(cls, scenario) -> tuple[Path, str | None]:
        """The shipped checkpoint for ``scenario``'s task, and why it is missing (or ``None``)."""
        task = getattr(scenario, "task", "coverage")
        algo = cls.algo_for(task)
        path = shipped_checkpoint(algo, task)
        missing = None if path.is_file() else f"no {algo} checkpoint is shipped for {task} tasks ({path.name})"
        return path, missing

    @classmethod
    def unavailable(cls, scenario) -> str | None:
        """Why this policy cannot run ``scenario`` with its shipped checkpoint (torch
        missing, none shipped for its task), or ``None``: what ``baselines.evaluate`` checks
        before the first episode."""
        try:
            require_torch()
        except ImportError as e:
            return str(e)
        path, missing = cls._shipped(scenario)
        if missing:
            return missing
        from types import SimpleNamespace

        probe = SimpleNamespace(scenario=scenario, possible_agents=range(int(scenario.n_robots)))
        try:
            check_compatible(load_checkpoint(path)["meta"], probe, source=f"checkpoint {path.name}")
        except ValueError as e:
            return str(e)
        return None

    def reset(self, seed: int | None = None) -> None:
        """Nothing to reset (the policy is memoryless and deterministic)."""

    def act(self, observations: dict, agents=None) -> np.ndarray:
        """``(len(agents), 2)`` float32 outputs of the network (the mean) for ``agents`` (the
        team by default): actions, or intents (:attr:`action`)."""
        agents = self.team if agents is None else list(agents)
        inputs = self.features(observations, agents)
        torch = self.torch
        with torch.no_grad():
            mean, _ = self.model.actor(*(torch.from_numpy(x) for x in inputs))
        return mean.numpy().astype(np.float32)

    def __call__(self, observations: dict) -> dict:
        agents = [a for a in self.team if a in observations]
        if not agents:
            return {}
        acts = self.act(observations, agents)
        if self.action == "intent":
            acts = self.to_env(acts, observations, agents)
        return {a: np.clip(acts[k], -1.0, 1.0).astype(np.float32) for k, a in enumerate(agents)}

    def to_env(self, intents, observations: dict, agents) -> np.ndarray:
        """Env actions for ``agents`` tracking their ``intents`` from their observed headings."""
        idx = [self._index[a] for a in agents]
        yaws = [float(observations[a]["pose"][2]) for a in agents]
        return drive_intents(intents, yaws, self._max_linear[idx], self._max_angular[idx])

    def describe(self) -> dict:
        """The training record shipped beside the checkpoint (command, hardware, budget)."""
        side = self.path.with_suffix(".json")
        return json.loads(side.read_text()) if side.is_file() else {}


class BestLearnedPolicy(LearnedPolicy):
    """The better of the two trained policies on the held-out maps of the env's task
    (``BEST``); see :class:`LearnedPolicy`."""

    name = "learned"

    @classmethod
    def algo_for(cls, task: str) -> str:
        return BEST.get(task, BEST["coverage"])


class ImitationPolicy(LearnedPolicy):
    """The network trained by imitation of the reference (behaviour cloning with DAgger
    relabelling, ``python -m baselines.train --algo imitation``); see :class:`LearnedPolicy`."""

    name = "imitation"
    algo = "imitation"


class PPOPolicy(LearnedPolicy):
    """The network trained by independent PPO from the team reward
    (``python -m baselines.train --algo ppo``); see :class:`LearnedPolicy`."""

    name = "ppo"
    algo = "ppo"
