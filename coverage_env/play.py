"""Drive robot 0 from the keyboard while the team runs the reference policy (the paper's Fig. 10).

``python -m coverage_env.play [--scenario office_exploration_heterogeneous] [--seed 0]``
(or ``coverage-play``) opens MuJoCo's viewer on the scenario; robot 0 is the externally
driven robot and the others run :class:`~coverage_env.policies.GeodesicLloydPolicy`, which
plans around it.  Keys (with the viewer focused): arrow up / down change the forward speed,
arrow left / right the turn rate, space stops, ``R`` resets the episode.  The view starts
from the scene's top-down camera (Esc or a mouse drag frees it).  The console prints
H and the explored fraction once a second.  Without a display the command exits with a
message (status 2) instead of failing inside the viewer.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

__all__ = ["main", "KeyboardDriver"]

_UP, _DOWN, _LEFT, _RIGHT, _SPACE, _R = 265, 264, 263, 262, 32, 82  # GLFW key codes


class KeyboardDriver:
    """Keyboard state -> the normalised ``(forward, turn)`` action of one robot.

    Examples
    --------
    >>> d = KeyboardDriver()
    >>> d.key(265); d.key(265); d.key(263)
    >>> d.action().tolist()
    [0.5, 0.25]
    >>> d.key(32); d.action().tolist()
    [0.0, 0.0]
    """

    def __init__(self, step: float = 0.25) -> None:
        self.step = float(step)
        self.forward = 0.0
        self.turn = 0.0
        self.reset_requested = False

    def key(self, code: int) -> None:
        """Handle one key press (GLFW code)."""
        if code == _UP:
            self.forward = min(1.0, self.forward + self.step)
        elif code == _DOWN:
            self.forward = max(-1.0, self.forward - self.step)
        elif code == _LEFT:
            self.turn = min(1.0, self.turn + self.step)
        elif code == _RIGHT:
            self.turn = max(-1.0, self.turn - self.step)
        elif code == _SPACE:
            self.forward = self.turn = 0.0
        elif code == _R:
            self.reset_requested = True

    def action(self) -> np.ndarray:
        return np.array([self.forward, self.turn], np.float32)


def _has_display() -> bool:
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m coverage_env.play", description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="office_exploration_heterogeneous")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    if not _has_display():
        print("coverage_env.play needs a display for MuJoCo's viewer (DISPLAY is not set). "
              "Headless, record a video instead: python -m coverage_env.rollout --scenario "
              f"{a.scenario}", file=sys.stderr)
        return 2
    # MuJoCo's viewer draws through GLFW; the package defaults to EGL (off-screen) otherwise
    os.environ.setdefault("MUJOCO_GL", "glfw")
    import mujoco.viewer

    import coverage_env
    from coverage_env.policies import GeodesicLloydPolicy

    env = coverage_env.parallel_env(a.scenario)
    if 0 not in env.scenario.external:
        env = coverage_env.parallel_env(a.scenario, external=(0,))
    policy = GeodesicLloydPolicy(env)
    driver = KeyboardDriver()
    obs, _ = env.reset(seed=a.seed)
    policy.reset()
    try:
        viewer = mujoco.viewer.launch_passive(env.sim.model, env.sim.data, key_callback=driver.key)
    except Exception as exc:  # no usable GL context behind the display
        print(f"coverage_env.play could not open MuJoCo's viewer: {exc}", file=sys.stderr)
        return 2
    with viewer.lock():  # start from the scene's top-down camera (the mouse frees it)
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        viewer.cam.fixedcamid = env.sim.scene.topdown_camera
    dt = env.sim.scene.config.control_dt
    last_print = 0.0
    with viewer:
        while viewer.is_running():
            t0 = time.perf_counter()
            if driver.reset_requested or not env.agents:
                obs, _ = env.reset()
                policy.reset()
                driver.reset_requested = False
            actions = policy(obs)
            actions["robot_0"] = driver.action()
            obs, rewards, terms, truncs, infos = env.step(actions)
            viewer.sync()
            if infos and time.perf_counter() - last_print > 1.0:
                i0 = next(iter(infos.values()))
                print(f"step {int(i0['step']):5d}  H {i0['H']:10.4g}  explored {100 * i0['explored_fraction']:5.1f} %")
                last_print = time.perf_counter()
            time.sleep(max(0.0, dt - (time.perf_counter() - t0)))
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
