"""Roll out the reference policy on a scenario: a video, a picture, and the final numbers.

``python -m coverage_env.rollout --scenario office_exploration --out runs/`` (or the
``coverage-rollout`` console script) runs :class:`~coverage_env.policies.GeodesicLloydPolicy`
for one episode and writes, in ``--out``:

- ``{scenario}_seed{seed}.mp4``: every step's frame (the MuJoCo top-down view beside the
  coverage overlay: entropy, cells, robots, tracks, a caption with step, H and explored);
- ``{scenario}_seed{seed}_final.png``: the final tessellation over the entropy map;
- ``{scenario}_seed{seed}.json``: the summary, and H and the explored fraction at every step

(``{scenario}_{map}_seed{seed}.*`` with ``--map``), and prints the final ``H``, ``H / H_0``,
``H_ref``, the episode's return, the explored fraction, the steps to 90 / 95 / 99 % explored
and every file it wrote.  ``--map PATH --cell-size 0.2`` runs the scenario on another map (a ROS map
YAML; ``--free-thresh`` overrides its threshold).  ``--no-video`` skips the frames (rendering on a CPU-only machine costs about as
much as the simulation); ``--every N`` keeps every N-th frame.  On the heterogeneous scenario
robot 0 is driven by the scripted :class:`~coverage_env.policies.RoomKeeper`.

Examples
--------
>>> from coverage_env.rollout import rollout
>>> r = rollout("l_shape_coverage", out=None, max_cycles=15, video=False, progress=False)
>>> r["steps"], bool(r["final_H"] < r["H0"])
(15, True)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

__all__ = ["rollout", "main"]



def rollout(scenario: str = "office_exploration", *, seed: int = 0, out: str | Path | None = "runs",
            max_cycles: int | None = None, video: bool = True, every: int = 1, size: int | None = None,
            progress: bool = True, **overrides) -> dict:
    """Run one episode of the reference policy; returns the summary (see the module docstring).

    Parameters
    ----------
    scenario : str
        A registered scenario name.
    seed : int
    out : str or Path, optional
        Output folder (created); ``None`` writes nothing.
    max_cycles : int, optional
        Episode length (default the scenario's).
    video : bool
        Write the MP4 (needs a GL backend; EGL on CPU machines).
    every : int
        Keep every ``every``-th frame.
    size : int, optional
        Frame height (each half), pixels.
    progress : bool
        A progress bar on stderr.
    **overrides
        Other scenario options.
    """
    import coverage_env
    from coverage_env.episode import run_episode
    from coverage_env.policies import GeodesicLloydPolicy, RoomKeeper
    from coverage_env.tasks import get_scenario

    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    if max_cycles is not None:
        overrides["max_cycles"] = max_cycles
    if size is not None:
        overrides["render_size"] = size
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    out_dir = None if out is None else Path(out)
    if out_dir is not None and out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out {out_dir} exists and is not a folder")
    want_frames = video and out_dir is not None
    # the env first: a bad scenario option or map file is an error before anything is written
    env = coverage_env.parallel_env(scenario, render_mode="rgb_array" if want_frames else None, **overrides)
    if out_dir is not None:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            env.close()
            raise ValueError(f"--out {out_dir}: cannot write there ({e.strerror or e})") from None
    spec = env.scenario
    # a map other than the scenario's own goes into the file names (no run overwrites another's)
    own_map = get_scenario(spec.name).map
    tag = "" if spec.map == own_map else "_" + Path(str(spec.map)).stem
    stem = f"{spec.name}{tag}_seed{seed}"
    policy = GeodesicLloydPolicy(env)
    keepers = [RoomKeeper(env, robot=k) for k in spec.external]
    obs, infos = env.reset(seed=seed)
    policy.reset()
    for kp in keepers:
        kp.reset(obs)
    writer = None
    if want_frames:
        from coverage_env.render import VideoWriter

        writer = VideoWriter(out_dir / f"{stem}.mp4", fps=env.metadata["render_fps"] / every)
        writer.append(env.frame(note=_modes_note(policy)))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=spec.max_cycles, desc=spec.name, unit="step", disable=None)  # off without a TTY

    def on_step(step, obs, rewards, infos):
        last = next(iter(infos.values()))
        if writer is not None and (step % every == 0 or not env.agents):
            writer.append(env.frame(note=_modes_note(policy)))
        if bar is not None:
            bar.update(1)
            bar.set_postfix(H=f"{last['H']:.4g}", explored=f"{100 * last['explored_fraction']:.1f}%")

    t0 = time.perf_counter()
    try:
        ep = run_episode(env, policy, obs, infos, keepers=keepers, on_step=on_step)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    wall = time.perf_counter() - t0
    last = next(iter(ep.last_infos.values()))
    H0 = ep.H[0]
    summary = {
        "scenario": spec.id, "seed": seed, "steps": ep.steps, "H0": H0, "final_H": ep.H[-1],
        "H_over_H0": ep.H[-1] / H0, "H_ref": ep.H_ref, "return": ep.ret,
        "explored_fraction": ep.explored[-1], **ep.reached, "collisions": ep.collisions,
        "sim_failure": bool(last["sim_failure"]), "ms_per_step": 1e3 * wall / max(ep.steps, 1),
    }
    H, explored = ep.H, ep.explored
    if out_dir is not None:
        _final_picture(env, out_dir / f"{stem}_final.png", step=ep.steps, H=ep.H[-1])
        (out_dir / f"{stem}.json").write_text(json.dumps({**summary, "H": H, "explored": explored}, indent=1))
        summary["video"] = str(writer.path) if writer is not None else None
        summary["picture"] = str(out_dir / f"{stem}_final.png")
        summary["record"] = str(out_dir / f"{stem}.json")
    env.close()
    return summary


def _modes_note(policy) -> str | None:
    """What each robot of the reference policy is doing (``policy.modes``), for the caption."""
    modes = getattr(policy, "modes", None)
    if modes is None:
        return None
    if not modes:  # before the first step: the line is kept, so every frame has one size
        return "policy: -"
    return "policy: " + "  ".join(f"{a.replace('robot_', 'r')} {m}" for a, m in modes.items())


def _final_picture(env, path: Path, *, step: int, H: float) -> None:
    """The final tessellation: each robot's cell tinted over the team's entropy map and its
    believed walls (the overlay alone; no GL needed), under a caption bar."""
    import imageio.v2 as imageio

    from coverage_env.render import caption_bar, format_caption

    img = env.overlay(2 * env.scenario.render_size)
    explored = env.explored_fraction() if env.exploration else None
    text = format_caption(step=step, H=H, explored=explored) + "\n" + env.overlay_legend()
    imageio.imwrite(path, caption_bar(img, text))


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    from coverage_env.tasks import scenario_names

    p = argparse.ArgumentParser(prog="python -m coverage_env.rollout", description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="office_exploration", help=f"one of {', '.join(scenario_names())}")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs", help="output folder (default runs/)")
    p.add_argument("--max-cycles", type=int, default=None, help="episode length (default the scenario's)")
    p.add_argument("--no-video", action="store_true", help="skip the MP4")
    p.add_argument("--every", type=int, default=1, help="keep every N-th frame")
    p.add_argument("--size", type=int, default=None, help="frame height of each half, px")
    p.add_argument("--map", default=None, help="another map: a built-in name or a ROS map YAML")
    p.add_argument("--cell-size", type=float, default=None, help="planning-grid cell, m")
    p.add_argument("--free-thresh", type=float, default=None, help="override the map YAML's free_thresh")
    a = p.parse_args(argv)
    extra = {k: v for k, v in (("map", a.map), ("cell_size", a.cell_size), ("free_thresh", a.free_thresh))
             if v is not None}
    try:
        r = rollout(a.scenario, seed=a.seed, out=a.out, max_cycles=a.max_cycles, video=not a.no_video,
                    every=a.every, size=a.size, **extra)
    except (ValueError, OSError) as exc:  # bad options, map files: a message, not a traceback
        p.error(str(exc))
    print(f"{r['scenario']} seed {r['seed']}: {r['steps']} steps, {r['ms_per_step']:.1f} ms/step")
    print(f"final H = {r['final_H']:.6g}  (H / H_0 = {r['H_over_H0']:.4f}, H_0 = {r['H0']:.6g}, "
          f"H_ref = {r['H_ref']:.6g})  return = {r['return']:.4f}")
    print(f"explored = {100 * r['explored_fraction']:.2f} %  "
          + "  ".join(f"{k[9:]}%: {v if v is not None else '-'}" for k, v in r.items() if k.startswith("steps_to_")))
    print(f"collisions (robot-steps in contact) = {r['collisions']:.0f}")
    if r.get("video"):
        print(f"wrote {r['video']}")
    for key in ("picture", "record"):
        if r.get(key):
            print(f"wrote {r[key]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
