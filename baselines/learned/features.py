"""What the learned policies read, as arrays (numpy only, no torch).

One robot's input is

* ``window``: the egocentric ``window x window`` crop of ``maps`` (north up, the env's
  ``obs_layout="egocentric"``: channels entropy / occupancy / robots' cells; outside the
  grid entropy 0, occupancy 1), average-pooled by ``pool`` (2: a 64-cell window at 0.05 m
  becomes 32 x 32 cells of 0.1 m), channels first: ``(3, window // pool, window // pool)``;
* ``vector``: own position scaled to ``[-1, 1]`` over the grid, ``cos`` / ``sin`` of the
  yaw, ``agent_id``, and for each teammate its ``(dx, dy)`` in this robot's frame and in the
  world frame (over the grid's longest side ``L``), its distance over ``L`` and
  ``cos`` / ``sin`` of its ``dyaw``;
* ``view`` (only with ``coarse > 0``): the whole shared map in the world frame, padded to a
  square (outside the grid entropy 0, occupancy 1) and average-pooled to
  ``coarse x coarse`` cells, channels entropy / occupancy / robots' cells / this robot's
  cell: ``(4, coarse, coarse)``.  It is what a local window cannot show on an exploration
  task: where the unexplored floor is.  It needs the ``global`` layout (the egocentric
  observation holds no whole map).

From an egocentric env the window is the observation's ``maps``; from a global one it is cut
here from the shared map exactly as the env cuts it (``crop_window``; a test holds them
equal), so a checkpoint trained egocentric runs in ``python -m baselines.evaluate``'s global
envs.  Nothing here reads the simulator or the truth: observations and the grid's static
geometry only (decentralised: each robot sees its window, its pose and its teammates'
relative poses).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FeatureSpec", "crop_window", "vector_size", "VIEW_CHANNELS"]

#: channels of the coarse whole-map view
VIEW_CHANNELS = 4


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
    coarse : int
        Side (cells) of the coarse whole-map view; 0 for none.
    """

    def __init__(self, env, window: int, pool: int = 2, coarse: int = 0) -> None:
        s = env.scenario
        if s.obs_layout == "flat":
            raise ValueError("the learned policies read Dict observations: use obs_layout='egocentric' "
                             "or 'global', not 'flat'")
        if window % pool or window < 2 * pool:
            raise ValueError(f"window {window} must be a multiple of pool {pool} and at least {2 * pool}")
        if s.obs_layout == "egocentric" and int(s.window) != int(window):
            raise ValueError(f"the checkpoint reads a {window}-cell egocentric window; this env gives "
                             f"{s.window} (set window={window})")
        coarse = int(coarse)
        if coarse < 0:
            raise ValueError(f"coarse must be 0 (no whole-map view) or positive, got {coarse}")
        if coarse and s.obs_layout != "global":
            raise ValueError(f"the checkpoint reads a {coarse} x {coarse} view of the whole map; the "
                             f"{s.obs_layout!r} layout holds none (use obs_layout='global')")
        self.layout = s.obs_layout
        self.coarse = coarse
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
        if coarse:
            nx, ny = self.shape
            self.view_factor = -(-max(nx, ny) // coarse)   # cells of the grid per view cell
            if self.view_factor < 1 or coarse > max(nx, ny):
                raise ValueError(f"coarse {coarse} is finer than the grid {self.shape}")

    def view_base(self, maps: np.ndarray) -> np.ndarray:
        """The team's shared part of the view: ``(3, coarse, coarse)`` pooled from ``maps``."""
        c, f = self.coarse, self.view_factor
        S = c * f
        nx, ny = maps.shape[:2]
        pad = np.zeros((S, S, 3), np.float32)
        pad[..., 1] = 1.0
        pad[:nx, :ny] = maps
        x = pad.reshape(c, f, c, f, 3).mean(axis=(1, 3))
        return np.ascontiguousarray(x.transpose(2, 0, 1), dtype=np.float32)

    def views(self, observations: dict, agents) -> np.ndarray:
        """``(len(agents), 4, coarse, coarse)`` whole-map views (the shared map is pooled once)."""
        c = self.coarse
        out = np.zeros((len(agents), VIEW_CHANNELS, c, c), np.float32)
        out[:, :3] = self.view_base(np.asarray(observations[agents[0]]["maps"]))
        for k, a in enumerate(agents):
            i, j = self._cell(observations[a]["pose"]) // self.view_factor
            out[k, 3, i, j] = 1.0
        return out

    def _cell(self, pose) -> np.ndarray:
        pose = np.asarray(pose, np.float32)
        c = np.asarray(self.grid.world_to_cell(pose[0], pose[1])).reshape(2)
        return np.clip(c, 0, np.array(self.shape) - 1).astype(int)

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
            c = self._cell(observations[a]["pose"])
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

    def __call__(self, observations: dict, agents=None) -> tuple:
        """The network's inputs for ``agents``: ``(windows, vectors)``, and the views with
        ``coarse > 0``."""
        agents = self.team if agents is None else list(agents)
        out = (self.windows(observations, agents), self.vectors(observations, agents))
        if self.coarse:
            out += (self.views(observations, agents),)
        return out
