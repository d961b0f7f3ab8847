"""What the learned policies read, as arrays (numpy only, no torch).

One robot's input is

* ``window``: the egocentric ``window x window`` crop of ``maps`` (north up, the env's
  ``obs_layout="egocentric"``: channels entropy / occupancy / robots' cells; outside the
  grid entropy 0, occupancy 1), average-pooled by ``pool`` (2: a 64-cell window at 0.05 m
  becomes 32 x 32 cells of 0.1 m), channels first: ``(3, window // pool, window // pool)``;
* ``vector``: own position scaled to ``[-1, 1]`` over the grid, ``cos`` / ``sin`` of the
  yaw, ``agent_id``, and for each teammate its ``(dx, dy)`` in this robot's frame and in the
  world frame (over the grid's longest side ``L``), its distance over ``L`` and
  ``cos`` / ``sin`` of its ``dyaw``.

From an egocentric env the window is the observation's ``maps``; from a global one it is cut
here from the shared map exactly as the env cuts it (``crop_window``; a test holds them
equal), so a checkpoint trained egocentric runs in ``python -m baselines.evaluate``'s global
envs.  Nothing here reads the simulator or the truth: observations and the grid's static
geometry only (decentralised: each robot sees its window, its pose and its teammates'
relative poses).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FeatureSpec", "crop_window", "vector_size"]


def vector_size(n: int) -> int:
    """Length of the vector input for a team of ``n`` robots."""
    return 4 + n + 7 * (n - 1)


def crop_window(maps: np.ndarray, ci: int, cj: int, w: int) -> np.ndarray:
    """The env's egocentric crop of a global ``(nx, ny, 3)`` map at cell ``(ci, cj)``:
    outside the grid entropy 0, occupancy 1, no robot (channel 2 of the global map already
    marks every robot's cell, so the crop marks those inside the window, as the env does)."""
    h = w // 2
    out = np.zeros((w, w, 3), np.float32)
    out[..., 1] = 1.0
    nx, ny = maps.shape[:2]
    x0, y0 = ci - h, cj - h
    sx, sy = max(0, x0), max(0, y0)
    ex, ey = min(nx, x0 + w), min(ny, y0 + w)
    if ex > sx and ey > sy:
        out[sx - x0:ex - x0, sy - y0:ey - y0] = maps[sx:ex, sy:ey]
    return out


class FeatureSpec:
    """Turns one step's observations into the network's arrays for a fixed env.

    Parameters
    ----------
    env : CoverageParallelEnv (or its static description: ``scenario``, ``grid``,
        ``possible_agents``)
    window : int
        The window (cells) the network was trained on.
    pool : int
        Average-pooling factor applied to the window.
    """

    def __init__(self, env, window: int, pool: int = 2) -> None:
        s = env.scenario
        if s.obs_layout == "flat":
            raise ValueError("the learned policies read Dict observations: use obs_layout='egocentric' "
                             "or 'global', not 'flat'")
        if window % pool or window < 2 * pool:
            raise ValueError(f"window {window} must be a multiple of pool {pool} and at least {2 * pool}")
        if s.obs_layout == "egocentric" and int(s.window) != int(window):
            raise ValueError(f"the checkpoint reads a {window}-cell egocentric window; this env gives "
                             f"{s.window} (set window={window})")
        self.layout = s.obs_layout
        self.window, self.pool = int(window), int(pool)
        self.agents = list(env.possible_agents)
        self.n = len(self.agents)
        self.team = [a for i, a in enumerate(self.agents) if i not in tuple(s.external)]
        g = env.grid
        self.grid = g
        self.shape = tuple(int(v) for v in g.shape)
        size = np.asarray(g.size_m, float)
        self.L = float(size.max())
        self.centre = np.asarray(g.local_to_world(size / 2.0), float).reshape(2)
        self.half = size / 2.0
        self.vec_dim = vector_size(self.n)
        self.side = self.window // self.pool

    def _pool(self, win: np.ndarray) -> np.ndarray:
        p, s = self.pool, self.side
        x = win.reshape(s, p, s, p, 3).mean(axis=(1, 3))
        return np.ascontiguousarray(x.transpose(2, 0, 1), dtype=np.float32)

    def windows(self, observations: dict, agents) -> np.ndarray:
        """``(len(agents), 3, side, side)`` pooled windows."""
        out = np.empty((len(agents), 3, self.side, self.side), np.float32)
        if self.layout == "egocentric":
            for k, a in enumerate(agents):
                out[k] = self._pool(np.asarray(observations[a]["maps"], np.float32))
            return out
        maps = np.asarray(observations[agents[0]]["maps"])
        for k, a in enumerate(agents):
            pose = np.asarray(observations[a]["pose"], np.float32)
            c = np.asarray(self.grid.world_to_cell(pose[0], pose[1])).reshape(2)
            c = np.clip(c, 0, np.array(self.shape) - 1)
            out[k] = self._pool(crop_window(maps, int(c[0]), int(c[1]), self.window))
        return out

    def vectors(self, observations: dict, agents) -> np.ndarray:
        """``(len(agents), vec_dim)`` vector inputs."""
        out = np.empty((len(agents), self.vec_dim), np.float32)
        for k, a in enumerate(agents):
            o = observations[a]
            pose = np.asarray(o["pose"], np.float64)
            pos = np.asarray(o["positions"], np.float64)
            me = int(np.argmax(o["agent_id"]))
            mates = np.asarray(o["teammates"], np.float64)
            others = np.delete(pos, me, axis=0) - pose[:2]
            rel = (pose[:2] - self.centre) / self.half
            v = [rel, [np.cos(pose[2]), np.sin(pose[2])], np.asarray(o["agent_id"], np.float64),
                 (mates[:, :2] / self.L).ravel(), (others / self.L).ravel(),
                 np.linalg.norm(mates[:, :2], axis=1) / self.L,
                 np.cos(mates[:, 2]), np.sin(mates[:, 2])]
            out[k] = np.concatenate([np.ravel(x) for x in v]).astype(np.float32)
        return out

    def __call__(self, observations: dict, agents=None):
        agents = self.team if agents is None else list(agents)
        return self.windows(observations, agents), self.vectors(observations, agents)
