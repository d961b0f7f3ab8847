"""Compare policies over scenarios and seeds: one JSON per episode, a CSV, a Markdown summary,
plots, and optionally videos.

Usage::

    python -m baselines.evaluate --scenarios office_exploration --policies geodesic_lloyd,frontier \\
        --seeds 0-4 --out results/ [--max-cycles N] [--workers N] [--ray [--ray-address ADDR]] [--video]

(``coverage-evaluate`` is the same command.)  Scenarios x policies x seeds are run with a
progress bar; each finished episode is written at once to ``OUT/episodes/<scenario>__<policy>__
seed<k>.json``, and a sweep run again skips episodes whose JSON exists with the same settings
(resume).  Then ``OUT/summary.csv`` (one row per episode), ``OUT/summary.md`` (mean, standard
deviation and range over seeds) and ``OUT/<scenario>.png`` (H / H_0 and explored fraction over
time, one line per policy -- the mean over seeds -- with a band from the lowest to the highest
seed) are written from all the sweep's episode files.

Episodes
    ``env = coverage_env.parallel_env(scenario, max_cycles=...)``, ``env.reset(seed=seed)``, the
    policy built for that env and reset (``reset(seed)`` where the policy takes one); robots the
    scenario marks ``external`` are driven by :class:`coverage_env.policies.RoomKeeper` for every
    policy.  The episode runs until the env ends it (termination: exploration done / team at
    rest; truncation at ``max_cycles``).

Metrics (CSV columns)
    ``steps`` (control steps run), ``final_H``, ``H0``, ``H_over_H0``, ``explored_fraction``
    (final), ``steps_to_90`` / ``_95`` / ``_99`` (first step with that explored fraction; empty
    if never reached; 0 on coverage tasks, whose map is known), ``return`` (the episode's
    summed team reward: ``(H_0 - H_T) / G``, see the env), ``map_index`` (a procedural
    scenario's map: its index in the split; empty otherwise), ``path_length`` (m, summed over
    the team's robots, from the observed positions), ``collisions`` (robot-steps in contact,
    summed over the team), ``ms_per_step`` (wall time of policy + env step per control step;
    the only field that differs between runs), ``terminated``, ``sim_failure``.  Curves that
    end early (an exploration episode that terminated) are held at their last value in the
    plots.

Procedural scenarios
    ``--split test`` runs them on the held-out maps (rows and files ``name[test]``); each seed
    draws its own map, so seeds 0-19 are 20 maps.

Parallel runs
    ``--workers N`` runs episodes in N local processes (``spawn``), ``--ray`` on a Ray cluster
    (``ray.init(address=--ray-address)``; a local one by default; ``pip install -e ".[ray]"``).
    Episodes are independent and deterministic for a seed, so the results equal the serial
    run's (``ms_per_step`` aside); ``tests/test_evaluate.py`` checks it.
"""

from __future__ import annotations

import argparse
import csv
import errno
import inspect
import io
import json
import math
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

from coverage_env.episode import THRESHOLDS, first_reached  # one definition, re-exported
from coverage_env.episode import run_episode as run_env_episode

__all__ = ["run_episode", "parse_seeds", "main", "summarise", "CSV_COLUMNS", "THRESHOLDS", "first_reached"]
CSV_COLUMNS = ["scenario", "policy", "seed", "steps", "final_H", "H0", "H_over_H0", "explored_fraction",
               "steps_to_90", "steps_to_95", "steps_to_99", "return", "path_length", "collisions",
               "ms_per_step", "terminated", "sim_failure", "max_cycles", "map_index"]
#: fields that depend on the machine, not on the episode (left out of comparisons)
TIMING_FIELDS = ("ms_per_step", "wall_s")
FORMAT_VERSION = 2
#: the most seeds one sweep takes (a typo like 0-100000000 is refused before anything runs)
MAX_SEEDS = 100_000


# ---------------------------------------------------------------------- one episode
def _reset_policy(policy, seed: int) -> None:
    try:
        params = inspect.signature(policy.reset).parameters
    except (TypeError, ValueError):
        params = {}
    if "seed" in params:
        policy.reset(seed=seed)
    else:
        policy.reset()


def run_episode(scenario: str, policy: str, seed: int, max_cycles: int | None = None,
                video: str | os.PathLike | None = None, render_size: int = 160,
                policy_kwargs: dict | None = None, overrides: dict | None = None,
                pose_noise: float = 0.0, noise_seed: int = 0) -> dict:
    """Run one episode; return its record (``config``, ``metrics``, ``traces``).

    ``video``: a path for an MP4 of the episode (``render_mode="rgb_array"`` frames of
    ``render_size`` pixels per half; slow where rendering is on the CPU).
    ``overrides``: further scenario fields (for experiments and tests).
    ``pose_noise``: standard deviation (m, rad) of a perturbation of the seed's start poses
    (generator ``noise_seed``), to measure how much tiny differences -- what another machine's
    floating point makes -- grow over an episode (the regression tolerances).
    """
    import coverage_env
    from coverage_env.policies import RoomKeeper

    from . import make_policy

    kw = dict(overrides or {})
    if max_cycles is not None:
        kw["max_cycles"] = int(max_cycles)
    if video is not None:
        kw["render_size"] = int(render_size)
    env = coverage_env.parallel_env(scenario, render_mode="rgb_array" if video is not None else None, **kw)
    writer = None
    try:
        obs, infos = env.reset(seed=int(seed))
        if pose_noise > 0:
            poses = env.sim.poses() + np.random.default_rng(noise_seed).normal(0.0, pose_noise, (env.n, 3))
            obs, infos = env.reset(seed=int(seed), options={"poses": poses})
        pol = make_policy(policy, env, **(policy_kwargs or {}))
        _reset_policy(pol, int(seed))
        keepers = []
        for k in env.scenario.external:
            keeper = RoomKeeper(env, robot=k)
            keeper.reset(obs)
            keepers.append(keeper)
        if video is not None:
            from coverage_env.render import VideoWriter

            Path(video).parent.mkdir(parents=True, exist_ok=True)
            writer = VideoWriter(video, fps=env.metadata["render_fps"])
            writer.append(env.render())

        def frame(step, obs, rewards, infos):
            if writer is not None:
                writer.append(env.render())

        ep = run_env_episode(env, pol, obs, infos, keepers=keepers, on_step=frame)
        a0 = env.possible_agents[0]
        infos, steps, H, explored, H0 = ep.last_infos, ep.steps, ep.H, ep.explored, ep.H[0]
        path, ret, terminated, busy = ep.path_length, ep.ret, ep.terminated, ep.policy_s + ep.env_s
        last = infos[a0]
        reach = first_reached(explored)
        label = scenario_label(scenario, kw.get("map_split"))
        metrics = {
            "scenario": label, "policy": policy, "seed": int(seed), "steps": steps,
            "final_H": H[-1], "H0": H0, "H_over_H0": H[-1] / H0 if H0 > 0 else math.nan,
            "explored_fraction": explored[-1], **reach, "return": ret, "path_length": path,
            "collisions": ep.collisions,
            "ms_per_step": 1000.0 * busy / max(steps, 1), "terminated": bool(terminated),
            "sim_failure": bool(last["sim_failure"]), "max_cycles": int(env.scenario.max_cycles),
            "map_index": env.map_index,
        }
        record = {
            "format": FORMAT_VERSION,
            "config": _config(scenario, policy, seed, env.scenario.max_cycles, kw.get("map_split")),
            "metrics": metrics,
            "traces": {"H": H, "explored_fraction": explored},
        }
        if writer is not None:
            writer.close()
            record["video"] = str(writer.path)
            writer = None
        return record
    finally:
        if writer is not None:
            writer.close()
        env.close()


def _config(scenario, policy, seed, max_cycles, split=None) -> dict:
    """What defines an episode: a stored record with another config is run again (the
    scenario's id with its version, the policy's name and default settings, the package's
    version, the seed, the length and the split)."""
    import coverage_env
    from coverage_env.tasks import get_scenario

    cfg = {"scenario": scenario, "scenario_id": get_scenario(scenario).id, "policy": policy,
           "policy_settings": _policy_settings(policy), "package": coverage_env.__version__,
           "seed": int(seed), "max_cycles": int(max_cycles)}
    if split is not None:
        cfg["map_split"] = split
    return cfg


def _policy_settings(policy: str) -> str:
    """The policy class's constructor defaults, as text (a changed default redoes its episodes)."""
    from . import POLICIES

    cls = POLICIES.get(policy)
    if cls is None:
        return ""
    try:
        sig = inspect.signature(cls.__init__)
    except (TypeError, ValueError):
        return cls.__qualname__
    parts = [f"{k}={v.default!r}" for k, v in sig.parameters.items()
             if v.default is not inspect.Parameter.empty and v.kind is not v.VAR_KEYWORD]
    return f"{cls.__module__}.{cls.__qualname__}(" + ", ".join(parts) + ")"


def scenario_label(scenario: str, split: str | None) -> str:
    """How a sweep names a scenario: ``name``, or ``name[test]`` on a procedural scenario's
    test split (its files and table rows)."""
    return scenario if split in (None, "train") else f"{scenario}[{split}]"


def _split_for(scenario: str, split: str | None) -> str | None:
    """The ``map_split`` override for a procedural scenario (``None`` for the others)."""
    from coverage_env.tasks import get_scenario, procedural_kind

    return split if split is not None and procedural_kind(get_scenario(scenario).map) else None


def _run_job(job: dict) -> dict:
    """Worker entry point (module level: picklable for spawn and Ray)."""
    split = job.get("map_split")
    return run_episode(job["scenario"], job["policy"], job["seed"], job["max_cycles"], job.get("video"),
                       overrides=None if split is None else {"map_split": split})


# ---------------------------------------------------------------------- arguments
def parse_seeds(text: str) -> list[int]:
    """``"0-4"``, ``"3"``, ``"0,2,5"``, ``"0-2,7"`` -> sorted unique seeds (ValueError otherwise).

    >>> parse_seeds("0-2,7")
    [0, 1, 2, 7]
    >>> parse_seeds("4-1")
    Traceback (most recent call last):
    ...
    ValueError: malformed seed range '4-1': the end is below the start
    """
    out: set[int] = set()
    parts = [p.strip() for p in str(text).split(",")]
    if not text or not all(parts):
        raise ValueError(f"malformed seeds {text!r}: use e.g. 0-4, 3 or 0,2,5")
    for part in parts:
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise ValueError(f"malformed seed range {part!r}: use e.g. 0-4, 3 or 0,2,5 "
                             f"(non-negative integers)")
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) is not None else a
        if b < a:
            raise ValueError(f"malformed seed range {part!r}: the end is below the start")
        if b - a + 1 + len(out) > MAX_SEEDS:
            raise ValueError(f"seeds {text!r} ask for more than {MAX_SEEDS:,} episodes per scenario and policy")
        out.update(range(a, b + 1))
    return sorted(out)


def _names(text: str, known: list[str], what: str) -> list[str]:
    names = [t.strip() for t in str(text).split(",") if t.strip()]
    if not names:
        raise ValueError(f"no {what} given; known: {', '.join(known)}")
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"unknown {what} {', '.join(map(repr, bad))}; known: {', '.join(known)}")
    return list(dict.fromkeys(names))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m baselines.evaluate",
        description="Run scenarios x policies x seeds; write per-episode JSON, summary.csv, "
                    "summary.md and plots to --out (finished episodes are not run again).")
    p.add_argument("--scenarios", required=True, help="comma-separated scenario names")
    p.add_argument("--policies", required=True,
                   help="comma-separated policy names (geodesic_lloyd, euclidean_lloyd, "
                        "discrete_search, frontier, random)")
    p.add_argument("--seeds", default="0-4", help="seeds: 0-4, 3, 0,2,5 (default 0-4)")
    p.add_argument("--out", required=True, help="output folder (created)")
    p.add_argument("--max-cycles", type=int, default=None, help="episode length override")
    p.add_argument("--split", choices=("train", "test"), default=None,
                   help="map split of the procedural scenarios (default train; others ignore it); "
                        "test rows are named scenario[test]")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--ray", action="store_true", help="run the episodes on a Ray cluster")
    p.add_argument("--ray-address", default=None,
                   help="Ray cluster address for --ray (default: start a local one)")
    p.add_argument("--video", action="store_true", help="write an MP4 per episode (slow)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _validate(args, parser) -> tuple[list[str], list[str], list[int], Path]:
    from coverage_env.tasks import scenario_names

    from . import policy_names

    try:
        scenarios = _names(args.scenarios, scenario_names(), "scenario")
        policies = _names(args.policies, policy_names(), "policy")
        seeds = parse_seeds(args.seeds)
    except ValueError as e:
        parser.error(str(e))
    problems = _unavailable(scenarios, policies)
    if problems:
        parser.error("; ".join(problems))
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        parser.error(f"--out {str(out)!r} exists and is not a folder")
    if args.max_cycles is not None and args.max_cycles < 1:
        parser.error(f"--max-cycles must be a positive integer, got {args.max_cycles}")
    if args.workers < 1:
        parser.error(f"--workers must be at least 1, got {args.workers}")
    if args.ray_address and not args.ray:
        parser.error("--ray-address needs --ray")
    if args.ray:
        try:
            import ray  # noqa: F401
        except ImportError:
            parser.error('--ray needs Ray: pip install -e ".[ray]" (or pip install "ray>=2.9")')
    problem = _unwritable(out)  # last: a bad argument leaves no folder behind
    if problem:
        parser.error(f"--out {str(out)!r}: {problem}")
    return scenarios, policies, seeds, out


def _unavailable(scenarios, policies) -> list[str]:
    """``policy on scenario: why`` for every pair a policy says it cannot run (a learned
    policy with no checkpoint shipped for the scenario's task, or without torch)."""
    from coverage_env.tasks import get_scenario

    from . import POLICIES

    out = []
    for po in policies:
        check = getattr(POLICIES[po], "unavailable", None)
        if check is None:
            continue
        for sc in scenarios:
            why = check(get_scenario(sc))
            if why:
                out.append(f"{po} on {sc}: {why}")
    return out


def _unwritable(out: Path) -> str | None:
    """Why the sweep could not write into ``out`` (checked before the first episode), or
    ``None``: it is made if missing, and a probe file is written and removed."""
    if out.exists() and not out.is_dir():
        return "exists and is not a folder"
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write_probe.{os.getpid()}"
        probe.write_bytes(b"ok")
        probe.unlink()
    except OSError as e:
        return f"cannot write there ({e.strerror or e})"
    return None


class SweepLock:
    """One sweep at a time per output folder (``OUT/.sweep.lock``, an advisory lock the OS
    drops when the process ends, killed or not): a second sweep into the same folder stops at
    once with the first one's pid instead of racing it for the same files."""

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / ".sweep.lock"
        self._f = None

    def __enter__(self):
        import fcntl

        self._f = open(self.path, "a+")
        try:
            fcntl.flock(self._f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            self._f.seek(0)
            holder = self._f.read().strip() or "another process"
            self._f.close()
            self._f = None
            if e.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise RuntimeError(f"another sweep ({holder}) is writing to {self.path.parent}; wait for it or "
                                   "use another --out") from None
            raise
        self._f.seek(0)
        self._f.truncate()
        self._f.write(f"pid {os.getpid()}")
        self._f.flush()
        return self

    def __exit__(self, *exc) -> None:
        if self._f is not None:
            self._f.close()  # releases the lock
            self._f = None


def _worker_init(parent: int) -> None:
    """Worker processes: leave SIGINT to the parent (which lets running episodes finish), and
    exit when the parent is gone (killed with SIGKILL: no orphan keeps computing)."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, daemon=True).start()


# ---------------------------------------------------------------------- the sweep
def episode_path(out: Path, scenario: str, policy: str, seed: int) -> Path:
    return Path(out) / "episodes" / f"{scenario}__{policy}__seed{seed}.json"


def _load_done(path: Path, config: dict) -> dict | None:
    """The stored record if it is a finished episode with the same settings."""
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("format") != FORMAT_VERSION or rec.get("config") != config:
        return None
    m, tr = rec.get("metrics"), rec.get("traces")
    if not (isinstance(m, dict) and all(k in m for k in CSV_COLUMNS) and isinstance(tr, dict)
            and isinstance(tr.get("H"), list) and isinstance(tr.get("explored_fraction"), list)):
        return None  # a malformed record (cut, hand-edited, another tool's): run it again
    return rec


def _write_json(path: Path, record: dict) -> None:
    _write_atomic(path, json.dumps(record, indent=1, allow_nan=True))


def _write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``path`` through a temporary file of this process's own name and an atomic
    rename: an interrupted or failed write (a full disk) leaves the old file whole."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{time.monotonic_ns()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(text.encode() if isinstance(text, str) else text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def _effective_max_cycles(scenario: str, max_cycles: int | None) -> int:
    from coverage_env.tasks import get_scenario

    return int(max_cycles) if max_cycles is not None else int(get_scenario(scenario).max_cycles)


def run_sweep(scenarios, policies, seeds, out, *, max_cycles=None, workers=1, use_ray=False,
              ray_address=None, video=False, progress=True, split=None, stats: dict | None = None) -> list[dict]:
    """Run the missing episodes of the sweep; return all its records (in sweep order).

    ``split``: the procedural scenarios' map split (``"test"`` rows are ``name[test]``)."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs, records = [], {}
    for sc in scenarios:
        mc = _effective_max_cycles(sc, max_cycles)
        sp = _split_for(sc, split)
        label = scenario_label(sc, sp)
        for po in policies:
            for seed in seeds:
                cfg = _config(sc, po, seed, mc, sp)
                path = episode_path(out, label, po, seed)
                rec = _load_done(path, cfg) if path.exists() else None
                if rec is not None:
                    records[(label, po, seed)] = rec
                    continue
                job = {"scenario": sc, "policy": po, "seed": seed, "max_cycles": mc, "label": label}
                if sp is not None:
                    job["map_split"] = sp
                if video:
                    job["video"] = str(out / "videos" / f"{label}__{po}__seed{seed}.mp4")
                jobs.append(job)
    if stats is not None:
        stats["found"], stats["ran"] = len(records), len(jobs)
    bar = tqdm(total=len(jobs), desc="episodes", unit="ep", disable=not progress or not jobs,
               dynamic_ncols=True, file=sys.stderr)

    def finish(job, rec):
        _write_json(episode_path(out, job["label"], job["policy"], job["seed"]), rec)
        records[(job["label"], job["policy"], job["seed"])] = rec
        m = rec["metrics"]
        bar.set_postfix_str(f"{job['policy']} {job['scenario']} s{job['seed']}: "
                            f"H/H0 {m['H_over_H0']:.3f} expl {m['explored_fraction']:.3f}")
        bar.update(1)

    try:
        if not jobs:
            pass
        elif use_ray:
            _run_ray(jobs, finish, ray_address, workers)
        elif workers > 1:
            import concurrent.futures as cf
            import multiprocessing as mp

            ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                        initializer=_worker_init, initargs=(os.getpid(),))
            futs = {}
            try:
                futs = {ex.submit(_run_job, j): j for j in jobs}
                for f in cf.as_completed(futs):
                    finish(futs[f], f.result())
            except KeyboardInterrupt:
                # Ctrl-C: no new episode starts; those running finish and are saved
                for f in futs:
                    f.cancel()
                running = [f for f in futs if not f.cancelled()]
                print(f"\ninterrupted: saving the {sum(not f.done() for f in running)} episodes still running "
                      "(Ctrl-C again to abandon them)", file=sys.stderr)
                for f in cf.as_completed(running):
                    if not f.cancelled() and f.exception() is None:
                        finish(futs[f], f.result())
                raise
            finally:
                ex.shutdown(wait=True, cancel_futures=True)
        else:
            for j in jobs:
                finish(j, _run_job(j))
    finally:
        bar.close()
    labels = [scenario_label(sc, _split_for(sc, split)) for sc in scenarios]
    return [records[(lb, po, sd)] for lb in labels for po in policies for sd in seeds
            if (lb, po, sd) in records]


def _run_ray(jobs, finish, address, workers) -> None:
    import ray

    root = str(Path(__file__).resolve().parent.parent)
    started = False
    if not ray.is_initialized():
        kw = {"runtime_env": {"env_vars": {"PYTHONPATH": os.pathsep.join(
            [root] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))}},
              "include_dashboard": False, "log_to_driver": False}
        if address is None:
            kw["num_cpus"] = max(1, int(workers))
        ray.init(address=address, **kw)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(_run_job)
        pending = {remote.remote(j): j for j in jobs}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                finish(pending.pop(ref), ray.get(ref))
    finally:
        if started:
            ray.shutdown()


# ---------------------------------------------------------------------- reports
def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_csv(records, path: Path) -> None:
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(CSV_COLUMNS)
    for rec in records:
        m = rec["metrics"]
        w.writerow([_fmt(m.get(c)) for c in CSV_COLUMNS])
    _write_atomic(path, buf.getvalue())


def _stats(values) -> dict:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if v.size == 0:
        return {"n": 0}
    return {"n": int(v.size), "mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max())}


def summarise(records) -> dict:
    """``{scenario: {policy: {metric: stats}}}`` over seeds (mean, sample std, min, max, n)."""
    out: dict = {}
    for rec in records:
        m = rec["metrics"]
        out.setdefault(m["scenario"], {}).setdefault(m["policy"], []).append(m)
    keys = ["steps", "return", "H_over_H0", "final_H", "explored_fraction", "steps_to_90", "steps_to_95",
            "steps_to_99", "path_length", "collisions", "ms_per_step"]
    res: dict = {}
    for sc, pols in out.items():
        res[sc] = {}
        for po, ms in pols.items():
            res[sc][po] = {"seeds": [m["seed"] for m in ms]}
            for k in keys:
                res[sc][po][k] = _stats([m.get(k) for m in ms])
    return res


def _ms(st: dict, digits: int = 3, total: int | None = None) -> str:
    if st.get("n", 0) == 0:
        return "never" if total else "-"
    s = f"{st['mean']:.{digits}f} ± {st['std']:.{digits}f} [{st['min']:.{digits}f}, {st['max']:.{digits}f}]"
    if total is not None and st["n"] < total:
        s += f" ({st['n']}/{total} seeds)"
    return s


def write_markdown(records, path: Path, command: str | None = None) -> None:
    summ = summarise(records)
    lines = ["# Evaluation summary", ""]
    if command:
        lines += ["Command:", "", "```bash", command, "```", ""]
    lines += ["Mean ± sample standard deviation [min, max] over seeds; steps are 0.1 s control "
              "steps; `steps_to_X`: first step with X explored (over the seeds that reached it).", ""]
    for sc, pols in summ.items():
        lines += [f"## {sc}", "",
                  "| policy | seeds | return | steps to 90 % | steps to 95 % | steps to 99 % | final H | "
                  "final H / H0 | explored | path (m) | collisions | ms / step |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for po, st in pols.items():
            n = len(st["seeds"])
            lines.append(
                f"| {po} | {n} | {_ms(st['return'], 3)} | {_ms(st['steps_to_90'], 0, n)} | "
                f"{_ms(st['steps_to_95'], 0, n)} | "
                f"{_ms(st['steps_to_99'], 0, n)} | {_ms(st['final_H'], 1)} | {_ms(st['H_over_H0'], 3)} | "
                f"{_ms(st['explored_fraction'], 3)} | {_ms(st['path_length'], 0)} | "
                f"{_ms(st['collisions'], 0)} | {_ms(st['ms_per_step'], 1)} |")
        lines.append("")
    _write_atomic(path, "\n".join(lines))


def _padded(traces, length: int) -> np.ndarray:
    out = np.empty((len(traces), length))
    for i, t in enumerate(traces):
        t = np.asarray(t, float)
        out[i, : len(t)] = t
        out[i, len(t):] = t[-1]
    return out


def write_plots(records, out: Path) -> list[Path]:
    """One PNG per scenario: H / H0 and explored fraction against time (s), mean line and
    min-max band over seeds per policy."""
    try:
        import matplotlib
    except ImportError:
        print("matplotlib is not installed: no plots (pip install -e \".[figures]\")", file=sys.stderr)
        return []
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by: dict = {}
    for rec in records:
        m = rec["metrics"]
        by.setdefault(m["scenario"], {}).setdefault(m["policy"], []).append(rec)
    paths = []
    for sc, pols in by.items():
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for k, (po, recs) in enumerate(pols.items()):
            color = f"C{k}"
            length = max(len(r["traces"]["H"]) for r in recs)
            t = np.arange(length) * 0.1
            H = _padded([np.asarray(r["traces"]["H"]) / r["metrics"]["H0"] for r in recs], length)
            E = _padded([r["traces"]["explored_fraction"] for r in recs], length)
            for ax, Y in zip(axes, (H, E)):
                ax.plot(t, Y.mean(axis=0), color=color, label=f"{po} ({len(recs)} seeds)", lw=1.5)
                ax.fill_between(t, Y.min(axis=0), Y.max(axis=0), color=color, alpha=0.2, lw=0)
        axes[0].set_ylabel("H / H0")
        axes[1].set_ylabel("explored fraction")
        for ax in axes:
            ax.set_xlabel("time (s)")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8)
        fig.suptitle(f"{sc}: mean over seeds, band = min-max")
        fig.tight_layout()
        p = Path(out) / f"{sc}.png"
        buf = io.BytesIO()
        fig.savefig(buf, dpi=110, format="png")
        _write_atomic(p, buf.getvalue())
        plt.close(fig)
        paths.append(p)
    return paths


# ---------------------------------------------------------------------- entry point
def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    scenarios, policies, seeds, out = _validate(args, parser)
    try:
        with SweepLock(out):
            stats: dict = {}
            records = run_sweep(scenarios, policies, seeds, out, max_cycles=args.max_cycles,
                                workers=args.workers, use_ray=args.ray, ray_address=args.ray_address,
                                video=args.video, progress=not args.no_progress, split=args.split, stats=stats)
            write_csv(records, out / "summary.csv")
            cmd = "python -m baselines.evaluate " + " ".join(sys.argv[1:] if argv is None else list(argv))
            write_markdown(records, out / "summary.md", command=cmd)
            plots = write_plots(records, out)
    except RuntimeError as e:
        parser.exit(2, f"{parser.prog}: error: {e}\n")
    except KeyboardInterrupt:
        print("interrupted: the finished episodes are saved; run the same command again to resume",
              file=sys.stderr)
        return 130
    print(f"{stats.get('found', 0)} episodes found done and skipped, {stats.get('ran', 0)} run")
    for p in [out / "summary.csv", out / "summary.md", *plots]:
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
