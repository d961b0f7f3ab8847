"""Train the learned baselines: imitation of the reference (DAgger) or independent PPO.

Usage::

    python -m baselines.train --algo {imitation,ppo} --scenario S --steps N --envs K --seed X \\
        --out DIR [--resume] [--window 64] [--time-limit SECONDS] [--init CKPT] [...]

(``pip install -e ".[learn]"`` first: torch, CPU build.)  ``--steps`` counts control steps of
the env (one step moves the whole team; a step labels or acts for every robot), summed over
the ``K`` envs, which are stepped in turn in this one process (``torch.set_num_threads``
``--threads``, 1 by default: the env, not the network, is what costs).  Every env uses the
scenario's ``train`` maps in the ``egocentric`` layout; each episode's reset seed comes from
``(--seed, env index, episode index)``.

Written to ``DIR``:

* ``curve.csv``: one row per iteration -- ``env_steps``, ``labelled_states`` (imitation),
  ``episodes``, ``return_mean`` / ``return_std`` over the episodes the learner drove that ended
  in the iteration (empty if none), ``ref_return_mean`` (imitation: episodes the reference
  drove), ``beta`` (imitation: the chance an episode is driven by the reference), ``loss``,
  ``value_loss`` (PPO), ``entropy`` (the Gaussian's, nats), ``wall_s``, ``steps_per_s``,
  ``explored_mean`` (the explored fraction at the end of the learner's episodes: on
  exploration tasks the return saturates early, this does not);
* ``curve.png``: the return against env steps (mean, with a band of one standard deviation);
* ``checkpoint.pt``: weights, optimiser, counters, random states and the settings, after every
  iteration (``buffer.npz`` beside it: the imitation's aggregated data set, every
  ``--save-every`` seconds and at the end); ``--resume`` continues from it (episodes running
  at the checkpoint are dropped: the envs start new ones, so a resumed run is not bit for bit
  an uninterrupted one; ``--lr`` given with ``--resume`` replaces the saved step size);
  SIGTERM or Ctrl-C ends the iteration under way, saves everything and exits;
* ``policy.pt`` (weights and their input description only, under 1 MB) and ``policy.json``
  (the command, hardware, budget and last curve row): what ``baselines/learned/checkpoints``
  ships.

Imitation (DAgger, Ross, Gordon, Bagnell 2011, with per-episode mixing): each episode is
driven by the reference with probability ``beta`` (1 at the start, falling linearly to
``--beta-min`` over the first ``--beta-decay`` of the steps), by the student otherwise; the
reference (:class:`coverage_env.policies.GeodesicLloydPolicy`, its own instance per env, on
the same observations) labels every robot's state whoever drives, and every label joins
the aggregated data set (FIFO of ``--buffer`` states).  After each iteration the actor takes
``--updates`` Adam steps on minibatches drawn from it: mean squared error of the tanh mean to
the reference's action, plus the Gaussian's negative log-likelihood for its log standard
deviation (the mean held fixed there), so the entropy column means something and PPO can
start from it.

PPO (independent PPO, shared parameters, Schulman et al. 2017; de Witt et al. 2020): every
robot is a sample with the team reward (times ``--reward-scale``), its own value from its own
inputs (a critic with its own trunk), GAE(``--gamma``, ``--lam``), clipped surrogate
(``--clip``), ``--epochs`` passes of ``--minibatch`` samples, advantages normalised per
minibatch, gradient norm clipped at 0.5; truncation at ``max_cycles`` bootstraps from the
value of the last observation, termination does not.  ``--init CKPT`` starts the actor from
an imitation checkpoint (its log standard deviation raised to at least ``--init-log-std``)
and fits the critic alone for ``--critic-warmup`` iterations.  A small implementation of our
own rather than TorchRL's or Stable-Baselines3's pieces: see ``docs/learned.md`` for why.

Bad input -- ``--steps`` < 1, an unknown algorithm or scenario, ``--resume`` without a
checkpoint, a checkpoint (``--resume`` or ``--init``) of another window or team size -- is an
error naming the cause before any env is stepped.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main", "build_parser", "CURVE_COLUMNS"]

ALGOS = ("imitation", "ppo")
CURVE_COLUMNS = ["iteration", "env_steps", "labelled_states", "episodes", "return_mean", "return_std",
                 "ref_return_mean", "beta", "loss", "value_loss", "entropy", "wall_s", "steps_per_s",
                 "explored_mean"]
#: settings a checkpoint must share with the run that resumes it
_FIXED = ("algo", "scenario", "window", "pool", "hidden", "coarse", "action", "envs", "seed", "max_cycles", "map_params")
LOG2PIE = 0.5 * math.log(2 * math.pi * math.e)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m baselines.train", description=__doc__.split("\n")[0])
    p.add_argument("--algo", required=True, help="imitation or ppo")
    p.add_argument("--scenario", required=True)
    p.add_argument("--steps", type=int, required=True, help="env control steps in all (summed over envs)")
    p.add_argument("--envs", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--window", type=int, default=64)
    p.add_argument("--pool", type=int, default=2)
    p.add_argument("--hidden", type=int, default=128)
    p.add_argument("--action", default="drive", choices=("drive", "intent"),
                   help="what the network outputs: the env's action (drive) or the world velocity to "
                        "track (intent: the reference's, turned into the action by its turn-then-drive)")
    p.add_argument("--coarse", type=int, default=0,
                   help="side of a coarse whole-map view beside the window (0: none; the envs then "
                        "run in the global layout)")
    p.add_argument("--max-cycles", type=int, default=None, help="episode length (the scenario's by default)")
    p.add_argument("--map-params", default=None, help="JSON dict of the map generator's arguments")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--time-limit", type=float, default=None, help="stop (and save) after this many seconds")
    p.add_argument("--save-every", type=float, default=300.0, help="seconds between buffer saves")
    p.add_argument("--rollout", type=int, default=None,
                   help="steps per env per iteration (imitation 50, PPO 128)")
    p.add_argument("--lr", type=float, default=None, help="Adam step size (imitation 1e-3, PPO 3e-4)")
    # imitation
    p.add_argument("--updates", type=int, default=100, help="imitation: minibatch steps per iteration")
    p.add_argument("--batch", type=int, default=256, help="imitation: minibatch size")
    p.add_argument("--buffer", type=int, default=200_000, help="imitation: aggregated states kept")
    p.add_argument("--beta-min", type=float, default=0.1)
    p.add_argument("--beta-decay", type=float, default=0.3, help="share of --steps over which beta falls")
    # ppo
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--minibatch", type=int, default=512)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--lam", type=float, default=0.95)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--reward-scale", type=float, default=10.0)
    p.add_argument("--init", default=None, help="PPO: start the actor from this checkpoint")
    p.add_argument("--init-log-std", type=float, default=-1.0)
    p.add_argument("--critic-warmup", type=int, default=None, help="PPO: critic-only iterations (2 with --init)")
    return p


# ---------------------------------------------------------------------- checks
def _settings(args) -> dict:
    mp = json.loads(args.map_params) if args.map_params else None
    if mp is not None and not isinstance(mp, dict):
        raise ValueError(f"--map-params must be a JSON object, got {args.map_params!r}")
    return {"algo": args.algo, "scenario": args.scenario, "window": int(args.window), "pool": int(args.pool),
            "hidden": int(args.hidden), "coarse": int(args.coarse), "action": args.action, "envs": int(args.envs), "seed": int(args.seed),
            "max_cycles": args.max_cycles, "map_params": mp}


def validate(args) -> dict:
    """Every check that needs no env step; returns the run's settings."""
    if args.algo not in ALGOS:
        raise ValueError(f"unknown --algo {args.algo!r}; known: {', '.join(ALGOS)}")
    from coverage_env.tasks import scenario_names

    if args.scenario not in scenario_names():
        raise ValueError(f"unknown --scenario {args.scenario!r}; known: {', '.join(scenario_names())}")
    if args.steps < 1:
        raise ValueError(f"--steps must be at least 1, got {args.steps}")
    if args.envs < 1:
        raise ValueError(f"--envs must be at least 1, got {args.envs}")
    if args.window % args.pool or args.window < 4 * args.pool:
        raise ValueError(f"--window {args.window} must be a multiple of --pool {args.pool} and >= {4 * args.pool}")
    if args.coarse < 0:
        raise ValueError(f"--coarse must be 0 (no whole-map view) or positive, got {args.coarse}")
    if args.max_cycles is not None and args.max_cycles < 1:
        raise ValueError(f"--max-cycles must be at least 1, got {args.max_cycles}")
    if args.init is not None and args.algo != "ppo":
        raise ValueError("--init applies to --algo ppo only")
    out = Path(args.out)
    if args.resume and not (out / "checkpoint.pt").is_file():
        raise FileNotFoundError(f"--resume: no checkpoint at {out / 'checkpoint.pt'}")
    if not args.resume and ((out / "checkpoint.pt").exists() or (out / "curve.csv").exists()):
        raise FileExistsError(f"{out} already holds a run: pass --resume to continue it, or another --out")
    if args.init is not None and not Path(args.init).is_file():
        raise FileNotFoundError(f"--init: checkpoint not found: {args.init}")
    return _settings(args)


def _check_meta(meta: dict, settings: dict, n_agents: int, what: str) -> None:
    if int(meta["n_agents"]) != n_agents:
        raise ValueError(f"{what} is for a team of {meta['n_agents']} robots; {settings['scenario']} has {n_agents}")
    if meta.get("obs_layout", "egocentric") != "egocentric" or int(meta["window"]) != settings["window"] \
            or int(meta["pool"]) != settings["pool"]:
        raise ValueError(f"{what} reads a {meta.get('obs_layout')} window of {meta['window']} cells "
                         f"(pool {meta['pool']}); this run uses egocentric {settings['window']} (pool {settings['pool']})")
    if int(meta["hidden"]) != settings["hidden"]:
        raise ValueError(f"{what} has hidden={meta['hidden']}; this run uses {settings['hidden']}")
    if int(meta.get("coarse", 0)) != settings["coarse"]:
        raise ValueError(f"{what} has coarse={meta.get('coarse', 0)}; this run uses {settings['coarse']}")
    if meta.get("action", "drive") != settings["action"]:
        raise ValueError(f"{what} outputs {meta.get('action', 'drive')!r}; this run uses --action {settings['action']}")


def hardware() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import torch

    return {"cpu": cpu, "logical_cores": os.cpu_count(), "torch_threads": torch.get_num_threads(),
            "processes": 1, "python": platform.python_version(), "torch": torch.__version__,
            "platform": platform.platform()}


# ---------------------------------------------------------------------- the trainer
class Trainer:
    def __init__(self, args, settings: dict, argv) -> None:
        import torch

        import coverage_env
        from baselines.learned.features import FeatureSpec
        from baselines.learned.policy import build_model, load_checkpoint

        self.torch = torch
        torch.set_num_threads(max(1, int(args.threads)))
        self.args, self.settings = args, settings
        self.argv = list(argv)
        self.out = Path(args.out)
        # the whole-map view needs the global layout (the features cut the same window from it)
        layout = "global" if settings["coarse"] else "egocentric"
        kw = {"obs_layout": layout, "window": settings["window"], "map_split": "train"}
        if settings["max_cycles"] is not None:
            kw["max_cycles"] = settings["max_cycles"]
        if settings["map_params"]:
            kw["map_params"] = settings["map_params"]
        probe = coverage_env.parallel_env(settings["scenario"], **kw)  # scenario errors before training
        self.n = len(probe.possible_agents)
        self.agents = list(probe.possible_agents)
        resume = load_checkpoint(self.out / "checkpoint.pt") if args.resume else None
        if resume is not None:
            saved = resume["settings"]
            saved = {"coarse": 0, "action": "drive", **saved}  # runs from before these options
            diff = {k: (saved.get(k), settings[k]) for k in _FIXED if saved.get(k) != settings[k]}
            _check_meta(resume["meta"], settings, self.n, f"checkpoint {self.out / 'checkpoint.pt'}")
            if diff:
                raise ValueError(f"--resume: the checkpoint was trained with other settings {diff} "
                                 "(saved, asked)")
        init = None
        if args.init is not None and resume is None:
            init = load_checkpoint(args.init)
            _check_meta(init["meta"], settings, self.n, f"--init checkpoint {args.init}")
        self.envs = [probe] + [coverage_env.parallel_env(settings["scenario"], **kw) for _ in range(args.envs - 1)]
        self.features = FeatureSpec(probe, settings["window"], settings["pool"], settings["coarse"])
        self.meta = {"format_note": "baselines.learned", "algo": args.algo, "scenario": settings["scenario"],
                     "scenario_version": getattr(probe.scenario, "version", None),
                     "n_agents": self.n, "obs_layout": "egocentric", "window": settings["window"],
                     "pool": settings["pool"], "vec_dim": self.features.vec_dim, "hidden": settings["hidden"]}
        if settings["coarse"]:  # only then, so a checkpoint without the view reads as before
            self.meta["coarse"] = settings["coarse"]
        self.meta["action"] = settings["action"]
        lin = np.broadcast_to(np.asarray(probe.max_linear, float), (self.n,))
        self._max_linear, self._max_angular = lin, np.broadcast_to(np.asarray(probe.max_angular, float), (self.n,))
        torch.manual_seed(settings["seed"])
        self.rng = np.random.default_rng([settings["seed"], 7])
        self.model = build_model(self.meta)
        if init is not None:
            state = {k: v for k, v in init["model"].items() if not k.startswith("v_")}
            self.model.load_state_dict(state, strict=False)
            with torch.no_grad():
                self.model.log_std.clamp_(min=float(args.init_log_std))
        lr = args.lr if args.lr is not None else (1e-3 if args.algo == "imitation" else 3e-4)
        params = self.model.actor_parameters() + [self.model.log_std]
        if args.algo == "ppo":
            params += list(self.model.v_trunk.parameters()) + list(self.model.v_head.parameters())
        self.opt = torch.optim.Adam(params, lr=lr)
        self.iteration = 0
        self.env_steps = 0
        self.episodes = 0
        self.wall = 0.0
        self.ep_count = [0] * args.envs
        if resume is not None:
            self.model.load_state_dict(resume["model"])
            self.opt.load_state_dict(resume["optimizer"])
            c = resume["counters"]
            self.iteration, self.env_steps, self.episodes, self.wall = (c["iteration"], c["env_steps"],
                                                                         c["episodes"], c["wall"])
            self.ep_count = list(c["ep_count"])
            self.rng.bit_generator.state = resume["numpy_rng"]
            torch.set_rng_state(resume["torch_rng"])
            if args.lr is not None:  # an --lr given to --resume replaces the saved step size
                for g in self.opt.param_groups:
                    g["lr"] = float(args.lr)
            self.load_extra(resume)
        self.obs = [None] * args.envs
        self.ep_return = [0.0] * args.envs
        for k in range(args.envs):
            self._reset_env(k)

    # -- envs
    def _episode_seed(self, k: int) -> int:
        ss = np.random.SeedSequence([self.settings["seed"], k, self.ep_count[k]])
        return int(ss.generate_state(1)[0] % (2 ** 31))

    def _reset_env(self, k: int) -> None:
        obs, _ = self.envs[k].reset(seed=self._episode_seed(k))
        self.ep_count[k] += 1
        self.obs[k] = obs
        self.ep_return[k] = 0.0
        self.on_reset(k)

    def on_reset(self, k: int) -> None:
        pass

    def load_extra(self, ck: dict) -> None:
        pass

    def extra_state(self) -> dict:
        return {}

    def env_actions(self, k: int, out: np.ndarray) -> np.ndarray:
        """The env's actions ``(n, 2)`` for env ``k`` from the network's outputs ``out``
        (clipped to ``[-1, 1]``; intents go through turn-then-drive from the observed headings)."""
        out = np.clip(out, -1.0, 1.0)
        if self.settings["action"] == "intent":
            from baselines.learned.policy import drive_intents

            yaws = [float(self.obs[k][a]["pose"][2]) for a in self.agents]
            out = drive_intents(out, yaws, self._max_linear, self._max_angular)
        return out.astype(np.float32)

    def tensors(self, obs_list) -> tuple:
        """Stacked inputs (windows, vectors[, views]) of every robot of every env in
        ``obs_list``: each ``(len * n, ...)``."""
        per_env = [self.features(obs, self.agents) for obs in obs_list]
        return tuple(np.concatenate(parts) for parts in zip(*per_env))

    # -- files
    def save(self, final: bool = False) -> None:
        torch = self.torch
        self.out.mkdir(parents=True, exist_ok=True)
        ck = {"format": 1, "meta": self.meta, "settings": self.settings, "model": self.model.state_dict(),
              "optimizer": self.opt.state_dict(),
              "counters": {"iteration": self.iteration, "env_steps": self.env_steps, "episodes": self.episodes,
                           "wall": self.wall, "ep_count": list(self.ep_count)},
              "numpy_rng": self.rng.bit_generator.state, "torch_rng": torch.get_rng_state(), **self.extra_state()}
        tmp = self.out / "checkpoint.pt.tmp"
        torch.save(ck, tmp)
        os.replace(tmp, self.out / "checkpoint.pt")
        small = {"format": 1, "meta": self.meta, "model": {k: v.clone() for k, v in self.model.state_dict().items()}}
        torch.save(small, self.out / "policy.pt")

    def write_record(self, last_row: dict) -> None:
        rec = {"command": "python -m baselines.train " + " ".join(shlex.quote(a) for a in self.argv),
               "meta": self.meta, "settings": self.settings, "hardware": hardware(),
               "budget": {"env_steps": self.env_steps, "episodes": self.episodes, "wall_s": round(self.wall, 1),
                          "labelled_states": last_row.get("labelled_states")},
               "last_curve_row": last_row}
        (self.out / "policy.json").write_text(json.dumps(rec, indent=2, default=str) + "\n")

    def append_row(self, row: dict) -> None:
        path = self.out / "curve.csv"
        new = not path.is_file()
        columns = CURVE_COLUMNS
        if not new:  # a resumed run keeps its file's columns (older runs had fewer)
            with open(path, newline="") as f:
                columns = next(csv.reader(f), None) or CURVE_COLUMNS
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow({k: ("" if row.get(k) is None else row[k]) for k in columns})

    def run(self) -> dict:
        from tqdm import tqdm

        args = self.args
        bar = tqdm(total=args.steps, initial=min(self.env_steps, args.steps), unit="step",
                   desc=f"{args.algo} {self.settings['scenario']}", file=sys.stderr)
        self.out.mkdir(parents=True, exist_ok=True)
        t_start = time.perf_counter()
        wall0 = self.wall
        last_buffer_save = time.perf_counter()
        row = {}
        stop = []
        import signal

        def _stop(signum, frame):  # SIGTERM / SIGINT: finish the iteration, save, exit
            stop.append(signum)

        old_handlers = {sig: signal.signal(sig, _stop) for sig in (signal.SIGTERM, signal.SIGINT)}
        while self.env_steps < args.steps and not stop:
            t0 = time.perf_counter()
            steps0 = self.env_steps
            row = self.iterate()
            self.iteration += 1
            self.wall = wall0 + time.perf_counter() - t_start
            row.update(iteration=self.iteration, env_steps=self.env_steps, episodes=self.episodes,
                       wall_s=round(self.wall, 2),
                       steps_per_s=round((self.env_steps - steps0) / max(time.perf_counter() - t0, 1e-9), 2))
            for key in ("return_mean", "return_std", "ref_return_mean", "loss", "value_loss", "entropy", "beta",
                        "explored_mean"):
                if row.get(key) is not None:
                    if not math.isfinite(float(row[key])):
                        raise FloatingPointError(f"{key} is {row[key]} at iteration {self.iteration}")
                    row[key] = round(float(row[key]), 5)
            self.append_row(row)
            save_buffer = time.perf_counter() - last_buffer_save > args.save_every
            self.save()
            if save_buffer:
                self.save_buffer()
                last_buffer_save = time.perf_counter()
            bar.update(self.env_steps - steps0)
            bar.set_postfix({k: row[k] for k in ("return_mean", "loss", "entropy") if row.get(k) is not None})
            if args.time_limit is not None and self.wall - wall0 > args.time_limit:
                print(f"\n--time-limit {args.time_limit:g} s reached at {self.env_steps} steps", file=sys.stderr)
                break
        for sig, h in old_handlers.items():
            signal.signal(sig, h)
        if stop:
            print(f"\nstopped by signal {stop[0]} at {self.env_steps} steps (saved; --resume continues)",
                  file=sys.stderr)
        bar.close()
        self.save(final=True)
        self.save_buffer()
        self.write_record(row)
        plot_curve(self.out / "curve.csv", self.out / "curve.png", title=f"{args.algo} on {self.settings['scenario']}",
                   explored=self.envs[0].scenario.task == "exploration")
        print(f"wrote {self.out / 'curve.csv'}, {self.out / 'curve.png'}, {self.out / 'checkpoint.pt'}, "
              f"{self.out / 'policy.pt'}, {self.out / 'policy.json'}")
        return row

    def save_buffer(self) -> None:
        pass


class Imitation(Trainer):
    def __init__(self, args, settings, argv) -> None:
        from coverage_env.policies import GeodesicLloydPolicy

        self._refs_cls = GeodesicLloydPolicy
        self.cap = int(args.buffer)
        self.driver = [True] * args.envs  # True: the reference drives this episode
        self.refs = None
        self._pending_buffer = None
        super().__init__(args, settings, argv)
        if self._pending_buffer is None:
            self.buf = self._empty_buffer()
            self.b_n = 0        # states ever added
        else:
            self.buf, self.b_n = self._pending_buffer

    def _empty_buffer(self) -> dict:
        """The aggregated data set's arrays: maps as ``uint8`` (``win``, ``view``), the rest float32."""
        f, cap = self.features, self.cap
        buf = {"win": np.zeros((cap, 3, f.side, f.side), np.uint8),
               "vec": np.zeros((cap, f.vec_dim), np.float32),
               "act": np.zeros((cap, 2), np.float32)}
        if f.coarse:
            from baselines.learned.features import VIEW_CHANNELS

            buf["view"] = np.zeros((cap, VIEW_CHANNELS, f.coarse, f.coarse), np.uint8)
        return buf

    def load_extra(self, ck) -> None:
        path = self.out / "buffer.npz"
        if path.is_file():
            z = np.load(path)
            buf = self._empty_buffer()
            m = min(len(z["act"]), self.cap)
            for key, arr in buf.items():
                arr[:m] = z[key][-m:]
            self._pending_buffer = (buf, m)
        self._labelled = int(ck.get("labelled", 0))

    def extra_state(self) -> dict:
        return {"labelled": self.labelled}

    @property
    def labelled(self) -> int:
        return getattr(self, "_labelled", 0)

    def save_buffer(self) -> None:
        m = min(self.b_n, self.cap)
        if m == 0:
            return
        order = (np.arange(self.b_n - m, self.b_n) % self.cap)  # oldest first
        tmp = self.out / "buffer.tmp.npz"
        np.savez(tmp, **{key: arr[order] for key, arr in self.buf.items()})
        os.replace(tmp, self.out / "buffer.npz")

    def beta(self) -> float:
        span = max(self.args.beta_decay * self.args.steps, 1.0)
        return max(self.args.beta_min, 1.0 - self.env_steps / span)

    def on_reset(self, k: int) -> None:
        if self.refs is None:
            self.refs = [None] * self.args.envs
        if self.refs[k] is None:
            self.refs[k] = self._refs_cls(self.envs[k])
        self.refs[k].reset()
        # the first episodes are the reference's; later ones the student's with chance 1 - beta
        self.driver[k] = bool(self.rng.random() < self.beta()) if self.env_steps > 0 else True

    def add(self, inputs: tuple, act) -> None:
        m = len(act)
        idx = (np.arange(self.b_n, self.b_n + m) % self.cap)
        for key, x in zip(("win", "vec", "view"), inputs):
            arr = self.buf[key]
            arr[idx] = np.rint(np.clip(x, 0.0, 1.0) * 255.0).astype(np.uint8) if arr.dtype == np.uint8 else x
        self.buf["act"][idx] = act
        self.b_n += m
        self._labelled = self.labelled + m

    def iterate(self) -> dict:
        torch = self.torch
        args = self.args
        T = args.rollout or 50
        n = self.n
        stu_returns, ref_returns, explored = [], [], []
        beta = self.beta()
        for _ in range(T):
            labels, targets = [], []
            for k in range(args.envs):
                act = self.refs[k](self.obs[k])
                labels.append(np.stack([np.asarray(act[a], np.float32) for a in self.agents]))
                # what the student learns: the reference's action, or the intent behind it
                targets.append(labels[-1] if self.settings["action"] == "drive" else
                               (self.refs[k].intent / self._max_linear[:, None]).astype(np.float32))
            inputs = self.tensors(self.obs)
            self.add(inputs, np.concatenate(targets))
            with torch.no_grad():
                mean, _ = self.model.actor(*(torch.from_numpy(x) for x in inputs))
            mean = mean.numpy()
            for k, env in enumerate(self.envs):
                acts = labels[k] if self.driver[k] else self.env_actions(k, mean[k * n:(k + 1) * n])
                obs, rew, terms, truncs, infos = env.step({a: acts[i].astype(np.float32)
                                                           for i, a in enumerate(self.agents)})
                self.env_steps += 1
                self.ep_return[k] += float(rew[self.agents[0]])
                self.obs[k] = obs
                if any(terms.values()) or any(truncs.values()) or not env.agents:
                    (ref_returns if self.driver[k] else stu_returns).append(self.ep_return[k])
                    if not self.driver[k]:
                        explored.append(_explored(infos, self.agents))
                    self.episodes += 1
                    self._reset_env(k)
        # updates on the aggregated data
        m = min(self.b_n, self.cap)
        losses, ents = [], []
        self.model.train()
        for _ in range(args.updates):
            idx = self.rng.integers(0, m, size=min(args.batch, m))
            x = [torch.from_numpy(self.buf["win"][idx].astype(np.float32) * (1.0 / 255.0)),
                 torch.from_numpy(self.buf["vec"][idx])]
            if "view" in self.buf:
                x.append(torch.from_numpy(self.buf["view"][idx].astype(np.float32) * (1.0 / 255.0)))
            y = torch.from_numpy(self.buf["act"][idx])
            mean, log_std = self.model.actor(*x)
            mse = ((mean - y) ** 2).sum(-1).mean()
            nll = (((mean.detach() - y) ** 2) / (2 * torch.exp(2 * log_std)) + log_std).sum(-1).mean()
            loss = mse + 0.01 * nll
            self.opt.zero_grad()
            loss.backward()
            self.opt.step()
            losses.append(float(mse.detach()))
        ent = float((LOG2PIE + self.model.log_std.detach()).sum())
        return {"labelled_states": self.labelled, "beta": beta, "loss": float(np.mean(losses)), "entropy": ent,
                "return_mean": float(np.mean(stu_returns)) if stu_returns else None,
                "return_std": float(np.std(stu_returns)) if stu_returns else None,
                "ref_return_mean": float(np.mean(ref_returns)) if ref_returns else None,
                "explored_mean": _finite_mean(explored)}


class PPO(Trainer):
    def __init__(self, args, settings, argv) -> None:
        super().__init__(args, settings, argv)
        if args.critic_warmup is not None:
            self.warmup = int(args.critic_warmup)
        else:
            self.warmup = 2 if args.init is not None else 0

    def iterate(self) -> dict:
        torch = self.torch
        args = self.args
        T = args.rollout or 128
        K, n = args.envs, self.n
        f = self.features
        X = [np.zeros((T, K * n, 3, f.side, f.side), np.float32), np.zeros((T, K * n, f.vec_dim), np.float32)]
        if f.coarse:
            from baselines.learned.features import VIEW_CHANNELS

            X.append(np.zeros((T, K * n, VIEW_CHANNELS, f.coarse, f.coarse), np.float32))
        A = np.zeros((T, K * n, 2), np.float32)
        LP = np.zeros((T, K * n), np.float32)
        VAL = np.zeros((T + 1, K * n), np.float32)
        R = np.zeros((T, K * n), np.float32)
        NONTERM = np.ones((T, K * n), np.float32)   # 0 where the episode ended at this step
        BOOT = np.zeros((T, K * n), np.float32)     # value of the last obs at a truncation
        returns, explored = [], []
        self.model.eval()
        for t in range(T):
            inputs = self.tensors(self.obs)
            with torch.no_grad():
                tx = [torch.from_numpy(x) for x in inputs]
                mean, log_std = self.model.actor(*tx)
                dist = torch.distributions.Normal(mean, log_std.exp())
                a = dist.sample()
                VAL[t] = self.model.value(*tx).numpy()
                LP[t] = dist.log_prob(a).sum(-1).numpy()
            for buf, x in zip(X, inputs):
                buf[t] = x
            A[t] = a.numpy()
            raw = a.numpy()
            for k, env in enumerate(self.envs):
                act = self.env_actions(k, raw[k * n:(k + 1) * n])
                obs, rew, terms, truncs, infos = env.step({ag: act[i] for i, ag in enumerate(self.agents)})
                self.env_steps += 1
                r = float(rew[self.agents[0]])
                self.ep_return[k] += r
                R[t, k * n:(k + 1) * n] = r * args.reward_scale
                term, trunc = any(terms.values()), any(truncs.values()) or not env.agents
                if term or trunc:
                    NONTERM[t, k * n:(k + 1) * n] = 0.0
                    if trunc and not term:
                        last_inputs = f(obs, self.agents)
                        with torch.no_grad():
                            BOOT[t, k * n:(k + 1) * n] = self.model.value(
                                *(torch.from_numpy(x) for x in last_inputs)).numpy()
                    returns.append(self.ep_return[k])
                    explored.append(_explored(infos, self.agents))
                    self.episodes += 1
                    self._reset_env(k)
                else:
                    self.obs[k] = obs
        with torch.no_grad():
            VAL[T] = self.model.value(*(torch.from_numpy(x) for x in self.tensors(self.obs))).numpy()
        # GAE
        adv = np.zeros((T, K * n), np.float32)
        last = np.zeros(K * n, np.float32)
        for t in reversed(range(T)):
            nxt = NONTERM[t] * VAL[t + 1] + (1 - NONTERM[t]) * BOOT[t]
            delta = R[t] + args.gamma * nxt - VAL[t]
            last = delta + args.gamma * args.lam * NONTERM[t] * last
            adv[t] = last
        ret = adv + VAL[:T]
        N = T * K * n
        bx = [torch.from_numpy(x.reshape(N, *x.shape[2:])) for x in X]
        ba = torch.from_numpy(A.reshape(N, 2))
        blp, badv, bret = (torch.from_numpy(x.reshape(N)) for x in (LP, adv, ret))
        critic_only = self.iteration < self.warmup
        pls, vls = [], []
        self.model.train()
        for _ in range(args.epochs):
            perm = torch.from_numpy(self.rng.permutation(N))
            for s in range(0, N, args.minibatch):
                idx = perm[s:s + args.minibatch]
                vpred = self.model.value(*(x[idx] for x in bx))
                vloss = ((vpred - bret[idx]) ** 2).mean()
                if critic_only:
                    loss = args.vf_coef * vloss
                    pl = torch.zeros(())
                else:
                    mean, log_std = self.model.actor(*(x[idx] for x in bx))
                    dist = torch.distributions.Normal(mean, log_std.exp())
                    lp = dist.log_prob(ba[idx]).sum(-1)
                    ratio = torch.exp(lp - blp[idx])
                    a_ = badv[idx]
                    a_ = (a_ - a_.mean()) / (a_.std() + 1e-8)
                    pl = -torch.min(ratio * a_, torch.clamp(ratio, 1 - args.clip, 1 + args.clip) * a_).mean()
                    ent = dist.entropy().sum(-1).mean()
                    loss = pl + args.vf_coef * vloss - args.ent_coef * ent
                self.opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.model.parameters(), 0.5)
                self.opt.step()
                pls.append(float(pl.detach()))
                vls.append(float(vloss.detach()))
        ent = float((LOG2PIE + self.model.log_std.detach()).sum())
        return {"loss": float(np.mean(pls)), "value_loss": float(np.mean(vls)), "entropy": ent,
                "return_mean": float(np.mean(returns)) if returns else None,
                "return_std": float(np.std(returns)) if returns else None,
                "explored_mean": _finite_mean(explored)}


def _finite_mean(values) -> float | None:
    vals = [v for v in values if math.isfinite(v)]
    return float(np.mean(vals)) if vals else None


def _explored(infos: dict, agents) -> float:
    """The explored fraction an episode ended at (any robot's info: the team's value)."""
    for a in agents:
        if a in infos and "explored_fraction" in infos[a]:
            return float(infos[a]["explored_fraction"])
    return math.nan


def plot_curve(csv_path, png_path, title: str = "", explored: bool = False) -> bool:
    """The return against env steps from ``curve.csv`` (mean and a one-std band), and with
    ``explored`` a second panel of ``explored_mean``; False if matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no curve.png (pip install matplotlib)", file=sys.stderr)
        return False
    rows = list(csv.DictReader(open(csv_path)))
    pts = [(float(r["env_steps"]), float(r["return_mean"]), float(r["return_std"] or 0)) for r in rows
           if r["return_mean"] not in ("", None)]
    ref = [(float(r["env_steps"]), float(r["ref_return_mean"])) for r in rows
           if r.get("ref_return_mean") not in ("", None)]
    ex = [(float(r["env_steps"]), float(r["explored_mean"])) for r in rows
          if r.get("explored_mean") not in ("", None)] if explored else []
    if ex:
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.6), dpi=110)
        x, y = map(np.array, zip(*ex))
        ax2.plot(x, y, ".-", ms=3, lw=0.8)
        ax2.set_xlabel("env steps (train maps)")
        ax2.set_ylabel("explored at the episode's end")
        ax2.set_title("learner's episodes")
        ax2.grid(alpha=0.3)
    else:
        fig, ax = plt.subplots(figsize=(6, 3.6), dpi=110)
    if pts:
        x, y, s = map(np.array, zip(*pts))
        ax.plot(x, y, lw=0.8, alpha=0.6, label="learner's episodes")
        ax.fill_between(x, y - s, y + s, alpha=0.2)
        if len(y) >= 20:  # a running median over a tenth of the points: the trend under the noise
            w = max(3, len(y) // 10)
            med = np.array([np.median(y[max(0, i - w + 1):i + 1]) for i in range(len(y))])
            ax.plot(x, med, color="C3", lw=1.6, label=f"running median ({w} iterations)")
        # a rare episode far off (a start where the normaliser's floor applies) would flatten the
        # rest: keep the axis on the 1st-99th percentiles and say how many points lie beyond
        lo, hi = np.percentile(y, [1, 99])
        pad = 0.15 * max(hi - lo, 1e-6)
        off = int(np.sum((y < lo - pad) | (y > hi + pad)))
        if off:
            ax.set_ylim(lo - pad, hi + pad)
            ax.text(0.01, 0.02, f"{off} point(s) off the scale", transform=ax.transAxes, fontsize=7)
    if ref:
        x, y = map(np.array, zip(*ref))
        ax.plot(x, y, ".", ms=3, color="gray", label="reference-driven episodes")
    ax.set_xlabel("env steps (train maps)")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if pts or ref:
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(png_path)
    plt.close(fig)
    return True


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    try:
        settings = validate(args)
        from baselines.learned.policy import require_torch

        require_torch()
        trainer = (Imitation if args.algo == "imitation" else PPO)(args, settings, argv)
    except (ValueError, FileNotFoundError, FileExistsError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    trainer.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
