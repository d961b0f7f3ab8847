"""The learned baselines (baselines.learned, python -m baselines.train): short runs on a tiny
map change the parameters and stay finite, the same seed gives the same first update,
--resume continues, bad input is a clear error before training, the window cut from a
global map is the env's egocentric one, and the shipped checkpoints' actions are pinned."""

from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import coverage_env  # noqa: E402

import baselines  # noqa: E402
from baselines import train  # noqa: E402
from baselines.learned import ImitationPolicy, LearnedPolicy, PPOPolicy, shipped_checkpoint  # noqa: E402
from baselines.learned.features import FeatureSpec  # noqa: E402
from baselines.learned.policy import build_model, load_checkpoint  # noqa: E402

SCEN = "procedural_obstacles_coverage"
TINY = json.dumps({"size": [4.0, 4.0], "n_obstacles": 1})
TINY_ENV = dict(map_params={"size": (4.0, 4.0), "n_obstacles": 1}, max_cycles=12)


def _args(algo, out, *more, steps=24, seed=0, window=16):
    return ["--algo", algo, "--scenario", SCEN, "--steps", str(steps), "--envs", "2", "--seed", str(seed),
            "--out", str(out), "--window", str(window), "--max-cycles", "12", "--map-params", TINY,
            "--rollout", "6", "--updates", "3", "--batch", "16", "--epochs", "1", "--minibatch", "16", *more]


def _params(path):
    return {k: v.clone() for k, v in load_checkpoint(path)["model"].items()}


def _init_params(seed=0, window=16, pool=2, n=3, hidden=128):
    from baselines.learned.features import vector_size

    torch.manual_seed(seed)
    return build_model({"window": window, "pool": pool, "vec_dim": vector_size(n), "hidden": hidden}).state_dict()


@pytest.mark.parametrize("algo", ["imitation", "ppo"])
def test_short_run_changes_parameters_and_stays_finite(tmp_path, algo):
    assert train.main(_args(algo, tmp_path / "run")) == 0
    after = _params(tmp_path / "run" / "checkpoint.pt")
    before = _init_params()
    assert all(torch.isfinite(v).all() for v in after.values())
    actor = [k for k in after if k.startswith("pi_")]
    assert any(not torch.equal(before[k], after[k]) for k in actor)
    if algo == "ppo":
        assert any(not torch.equal(before[k], after[k]) for k in after if k.startswith("v_"))
    rows = (tmp_path / "run" / "curve.csv").read_text().splitlines()
    assert rows[0].split(",") == train.CURVE_COLUMNS and len(rows) == 3  # 24 steps / (2 envs x 6)
    for r in rows[1:]:
        vals = [float(x) for x in r.split(",") if x != ""]
        assert all(np.isfinite(vals))
    rec = json.loads((tmp_path / "run" / "policy.json").read_text())
    assert rec["command"].startswith("python -m baselines.train --algo " + algo)
    assert rec["budget"]["env_steps"] == 24 and rec["hardware"]["processes"] == 1
    assert (tmp_path / "run" / "curve.png").stat().st_size > 0
    # the exported policy runs in a global env of the tiny map
    env = coverage_env.parallel_env(SCEN, **TINY_ENV)
    obs, _ = env.reset(seed=3)
    pol = LearnedPolicy(env, checkpoint=tmp_path / "run" / "policy.pt")
    pol.reset()
    act = pol(obs)
    assert sorted(act) == env.possible_agents
    assert all(a.shape == (2,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1) for a in act.values())


@pytest.mark.parametrize("algo", ["imitation", "ppo"])
def test_same_seed_same_first_update(tmp_path, algo):
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        assert train.main(_args(algo, tmp_path / name, steps=12, seed=seed)) == 0
    a, b, c = (_params(tmp_path / n / "checkpoint.pt") for n in "abc")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert any(not torch.equal(a[k], c[k]) for k in a)


def test_resume_continues(tmp_path):
    out = tmp_path / "run"
    assert train.main(_args("imitation", out, steps=12)) == 0
    assert train.main(_args("imitation", out, "--resume", steps=36)) == 0
    rows = (out / "curve.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[1]) for r in rows] == [12, 24, 36]
    ck = load_checkpoint(out / "checkpoint.pt")
    assert ck["counters"]["env_steps"] == 36 and ck["labelled"] == 36 * 3


def _error(capsys, argv, match):
    with pytest.raises(SystemExit) as e:
        train.main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert match in err, err


def test_bad_input(tmp_path, capsys):
    _error(capsys, _args("imitation", tmp_path / "x", steps=0), "--steps must be at least 1, got 0")
    _error(capsys, _args("sac", tmp_path / "x"), "unknown --algo 'sac'; known: imitation, ppo")
    bad = _args("ppo", tmp_path / "x")
    bad[bad.index(SCEN)] = "nope_coverage"
    _error(capsys, bad, "unknown --scenario 'nope_coverage'")
    _error(capsys, _args("ppo", tmp_path / "x", "--resume"), "--resume: no checkpoint at")
    _error(capsys, _args("ppo", tmp_path / "x", "--init", str(tmp_path / "none.pt")),
           "--init: checkpoint not found")
    assert not (tmp_path / "x").exists()  # nothing was trained or written
    # a checkpoint of another window or team size
    assert train.main(_args("imitation", tmp_path / "w16", steps=12)) == 0
    _error(capsys, _args("imitation", tmp_path / "w16", "--resume", window=24), "reads a egocentric window of 16")
    _error(capsys, _args("ppo", tmp_path / "y", "--init", str(tmp_path / "w16" / "policy.pt"), window=24),
           "reads a egocentric window of 16 cells")
    _error(capsys, _args("imitation", tmp_path / "w16"), "already holds a run: pass --resume")
    _error(capsys, _args("imitation", tmp_path / "w16", "--resume", "--coarse", "8"),
           "has coarse=0; this run uses 8")
    _error(capsys, _args("imitation", tmp_path / "z", "--coarse", "-1"), "--coarse must be 0")
    pt = tmp_path / "w16" / "policy.pt"
    with pytest.raises(ValueError, match="team of 3 robots; this env has 2"):
        LearnedPolicy(coverage_env.parallel_env(SCEN, n_robots=2, **TINY_ENV), checkpoint=pt)
    with pytest.raises(ValueError, match="16-cell egocentric window; this env's window is 32"):
        LearnedPolicy(coverage_env.parallel_env(SCEN, obs_layout="egocentric", window=32, **TINY_ENV), checkpoint=pt)
    with pytest.raises(ValueError, match="obs_layout='flat' is not supported"):
        LearnedPolicy(coverage_env.parallel_env(SCEN, obs_layout="flat", **TINY_ENV), checkpoint=pt)
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        LearnedPolicy(coverage_env.parallel_env(SCEN, **TINY_ENV), checkpoint=tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot read checkpoint"):
        LearnedPolicy(coverage_env.parallel_env(SCEN, **TINY_ENV), checkpoint=tmp_path / "junk.pt")


def test_window_from_global_map_is_the_envs_egocentric_window():
    kw = dict(TINY_ENV, max_cycles=5)
    g = coverage_env.parallel_env(SCEN, **kw)
    e = coverage_env.parallel_env(SCEN, obs_layout="egocentric", window=16, **kw)
    fg, fe = FeatureSpec(g, 16), FeatureSpec(e, 16)
    og, _ = g.reset(seed=5)
    oe, _ = e.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(4):
        wg, vg = fg(og)
        we, ve = fe(oe)
        assert np.array_equal(wg, we) and np.array_equal(vg, ve)
        act = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in g.agents}
        og, *_ = g.step(act)
        oe, *_ = e.step(act)



@pytest.mark.parametrize("algo", ["imitation", "ppo"])
def test_short_run_with_the_whole_map_view(tmp_path, algo):
    out = tmp_path / "run"
    assert train.main(_args(algo, out, "--coarse", "8", steps=12)) == 0
    ck = load_checkpoint(out / "checkpoint.pt")
    assert ck["meta"]["coarse"] == 8
    after = ck["model"]
    assert all(torch.isfinite(v).all() for v in after.values())
    torch.manual_seed(0)
    before = build_model(ck["meta"]).state_dict()
    view = [k for k in after if k.startswith("pi_trunk.view_")]
    assert view and any(not torch.equal(before[k], after[k]) for k in view)
    if algo == "imitation":  # the aggregated data set keeps the views and --resume reads them back
        assert train.main(_args(algo, out, "--coarse", "8", "--resume", steps=24)) == 0
        assert load_checkpoint(out / "checkpoint.pt")["labelled"] == 24 * 3
        z = np.load(out / "buffer.npz")
        assert z["view"].shape == (72, 4, 8, 8) and z["view"].dtype == np.uint8
    env = coverage_env.parallel_env(SCEN, **TINY_ENV)
    obs, _ = env.reset(seed=1)
    act = LearnedPolicy(env, checkpoint=out / "policy.pt")(obs)
    assert all(np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1) for a in act.values())
    with pytest.raises(ValueError, match="8 x 8 view of the whole map; obs_layout='egocentric' holds none"):
        LearnedPolicy(coverage_env.parallel_env(SCEN, obs_layout="egocentric", window=16, **TINY_ENV),
                      checkpoint=out / "policy.pt")


def test_whole_map_view_pools_the_shared_map():
    env = coverage_env.parallel_env(SCEN, **dict(TINY_ENV, map_params={"size": (4.0, 3.0), "n_obstacles": 1}))
    obs, _ = env.reset(seed=2)
    f = FeatureSpec(env, 16, coarse=8)
    views = f.views(obs, env.possible_agents)
    maps = np.asarray(obs[env.possible_agents[0]]["maps"], np.float64)
    nx, ny = maps.shape[:2]
    k = f.view_factor
    assert k == -(-max(nx, ny) // 8) and nx > ny  # a 4 x 3 m map: padded on y
    # a view cell is the mean over its k x k block, cells beyond the grid counting as wall
    for (i, j) in [(0, 0), (3, 5), (7, 7), (2, (ny - 1) // k)]:
        block = np.zeros((k, k, 3))
        block[..., 1] = 1.0
        part = maps[i * k:(i + 1) * k, j * k:(j + 1) * k]
        block[:part.shape[0], :part.shape[1]] = part
        np.testing.assert_allclose(views[0, :3, i, j], block.mean(axis=(0, 1)), atol=1e-6)
    assert np.all(views[:, 1, :, -1] == 1.0) and np.all(views[:, 0, :, -1] == 0.0)  # all padding
    assert np.array_equal(views[0, :3], views[1, :3])   # the shared part is the same for the team
    for r, a in enumerate(env.possible_agents):        # channel 3: this robot's cell only
        assert views[r, 3].sum() == 1.0
        i, j = np.argwhere(views[r, 3])[0]
        c = f._cell(obs[a]["pose"])
        assert (i, j) == (c[0] // k, c[1] // k)
    with pytest.raises(ValueError, match="view of the whole map; the 'egocentric' layout holds none"):
        FeatureSpec(coverage_env.parallel_env(SCEN, obs_layout="egocentric", window=16, **TINY_ENV), 16, coarse=8)


# Actions of the shipped checkpoints for the first observation of procedural_obstacles_coverage
# (global layout, map_split="test", reset(seed=0)).  Regenerate after retraining with
#   python -c "import tests.test_learned as t; t.print_pins()"
PINNED = {
    "imitation": [[0.0, 1.0], [0.457653, -0.952642], [0.327049, 1.0]],
    "ppo": [[0.603554, 0.956711], [0.446353, -0.912762], [0.205767, 0.935035]],
}
# ... and the network's own outputs (the intent head's world velocities; for a drive head
# the same as the actions), which the turn-then-drive's saturation cannot hide
PINNED_RAW = {
    "imitation": [[0.883218, -0.218457], [0.9271, -0.085973], [0.895956, -0.28664]],
    "ppo": [[0.603554, 0.956711], [0.446353, -0.912762], [0.205767, 0.935035]],
}


def _pinned_obs():
    env = coverage_env.parallel_env(SCEN, map_split="test")
    obs, _ = env.reset(seed=0)
    return env, obs


def print_pins():  # pragma: no cover - a helper for regenerating PINNED
    env, obs = _pinned_obs()
    for algo, cls in (("imitation", ImitationPolicy), ("ppo", PPOPolicy)):
        if shipped_checkpoint(algo).is_file():
            pol = cls(env)
            act = pol(obs)
            print(algo, [[round(float(x), 6) for x in act[a]] for a in env.possible_agents],
                  "raw", [[round(float(x), 6) for x in r] for r in pol.act(obs)])


@pytest.mark.parametrize("algo", ["imitation", "ppo"])
def test_shipped_checkpoint_actions_pinned(algo):
    if PINNED[algo] is None or not shipped_checkpoint(algo).is_file():
        pytest.skip(f"no shipped {algo} checkpoint")
    env, obs = _pinned_obs()
    pol = baselines.make_policy(algo, env)
    pol.reset()
    act = pol(obs)
    got = np.array([act[a] for a in env.possible_agents])
    np.testing.assert_allclose(got, np.array(PINNED[algo]), atol=2e-5)
    np.testing.assert_allclose(pol.act(obs), np.array(PINNED_RAW[algo]), atol=2e-5)
    rec = pol.describe()
    assert rec["command"].startswith(f"python -m baselines.train --algo {algo} --scenario {SCEN}")
    assert shipped_checkpoint(algo).stat().st_size < 2_000_000


# The shipped exploration checkpoint (whole-map view, intent head) on the first observation
# of procedural_office_exploration (global layout, map_split="test", reset(seed=0)): actions,
# then the network's outputs.  Regenerate after retraining with the loop of this test.
PINNED_EXPLORATION = (
    [[0.0, 1.0], [0.0, 1.0], [0.0, -1.0], [0.290273, 0.048994]],
    [[-0.502084, 0.685755], [-0.641974, 0.392347], [-0.704386, -0.254863], [0.123029, -0.263446]],
)


def test_shipped_exploration_checkpoint_actions_pinned():
    path = shipped_checkpoint("imitation", "exploration")
    if not path.is_file():
        pytest.skip("no shipped exploration checkpoint")
    env = coverage_env.parallel_env("procedural_office_exploration", map_split="test")
    obs, _ = env.reset(seed=0)
    pol = baselines.make_policy("learned", env)
    assert pol.path == path and pol.meta["coarse"] > 0 and pol.action == "intent"
    act = pol(obs)
    np.testing.assert_allclose(np.array([act[a] for a in env.possible_agents]), PINNED_EXPLORATION[0], atol=2e-5)
    np.testing.assert_allclose(pol.act(obs), PINNED_EXPLORATION[1], atol=2e-5)
    assert pol.describe()["command"].startswith("python -m baselines.train --algo imitation "
                                                "--scenario procedural_office_exploration")
    assert path.stat().st_size < 2_000_000


def test_registry_names():
    names = baselines.policy_names()
    assert {"learned", "imitation", "ppo"} <= set(names)
    assert baselines.POLICIES["imitation"] is ImitationPolicy and baselines.POLICIES["ppo"] is PPOPolicy


@pytest.mark.parametrize("name", ["learned", "imitation", "ppo"])
@pytest.mark.parametrize("scen", ["procedural_obstacles_coverage", "procedural_office_exploration"])
def test_each_task_loads_its_own_shipped_checkpoint_or_says_none(name, scen):
    from baselines.learned.policy import BEST

    env = coverage_env.parallel_env(scen, map_split="test")
    task = env.scenario.task
    algo = BEST[task] if name == "learned" else name
    path = shipped_checkpoint(algo, task)
    assert path.name == (f"{algo}.pt" if task == "coverage" else f"{algo}_exploration.pt")
    if not path.is_file():
        with pytest.raises(FileNotFoundError, match=f"no {algo} checkpoint is shipped for {task} tasks"):
            baselines.make_policy(name, env)
        return
    pol = baselines.make_policy(name, env)
    assert pol.path == path and pol.meta["scenario"] == scen
    obs, _ = env.reset(seed=0)
    act = pol(obs)
    assert sorted(act) == env.possible_agents and all(np.all(np.abs(a) <= 1) for a in act.values())
    with pytest.raises(ValueError, match="unknown task 'surface'"):
        shipped_checkpoint(algo, "surface")


def test_evaluate_refuses_a_learned_policy_it_cannot_load_before_any_episode(tmp_path, capsys):
    from baselines import evaluate

    bad = [(n, s) for n in ("imitation", "ppo") for s in ("procedural_obstacles_coverage",
                                                           "procedural_office_exploration", "office_coverage")
           if baselines.POLICIES[n].unavailable(coverage_env.tasks.get_scenario(s))]
    assert ("imitation", "office_coverage") in bad  # a team of 4: the shipped network is for 3
    for name, scen in bad:
        with pytest.raises(SystemExit) as e:
            evaluate.main(["--scenarios", scen, "--policies", f"random,{name}", "--seeds", "0",
                           "--out", str(tmp_path / "out"), "--no-progress"])
        assert e.value.code == 2
        assert f"{name} on {scen}: " in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_resume_reads_a_run_from_before_the_whole_map_view(tmp_path):
    out = tmp_path / "run"
    assert train.main(_args("imitation", out, steps=12)) == 0
    ck = torch.load(out / "checkpoint.pt", weights_only=False)
    del ck["settings"]["coarse"]  # what checkpoints written before --coarse existed hold
    assert "coarse" not in ck["meta"]
    torch.save(ck, out / "checkpoint.pt")
    curve = out / "curve.csv"  # and its curve had no explored_mean column
    old = [r.split(",")[:-1] for r in curve.read_text().splitlines()]
    curve.write_text("\n".join(",".join(r) for r in old) + "\n")
    assert train.main(_args("imitation", out, "--resume", steps=24)) == 0
    assert load_checkpoint(out / "checkpoint.pt")["counters"]["env_steps"] == 24
    rows = [r.split(",") for r in curve.read_text().splitlines()]
    assert rows[0] == train.CURVE_COLUMNS[:-1] and all(len(r) == len(rows[0]) for r in rows)
    assert [int(r[1]) for r in rows[1:]] == [12, 24]


def test_the_reference_intent_is_what_its_command_tracks():
    from baselines.learned.policy import drive_intents
    from coverage_env.policies import GeodesicLloydPolicy

    env = coverage_env.parallel_env(SCEN, **dict(TINY_ENV, max_cycles=30))
    obs, _ = env.reset(seed=4)
    ref = GeodesicLloydPolicy(env)
    ref.reset()
    lin, ang = np.asarray(env.max_linear, float), np.asarray(env.max_angular, float)
    moving = 0
    for _ in range(25):
        act = ref(obs)
        yaws = [float(obs[a]["pose"][2]) for a in env.agents]
        got = drive_intents(ref.intent / lin[:, None], yaws, lin, ang)
        want = np.array([act[a] for a in env.agents])
        np.testing.assert_allclose(got[:, 1], want[:, 1], atol=1e-5)   # the turn: always the same
        same_fwd = np.isclose(got[:, 0], want[:, 0], atol=1e-5)
        assert np.all(same_fwd | (want[:, 0] == 0.0))  # or a guard stopped the forward drive
        moving += int(np.sum(np.abs(want[:, 0]) > 0.05))
        obs, *_ = env.step(act)
    assert moving > 10


def test_short_run_learning_the_intent(tmp_path, capsys):
    from baselines.learned.policy import drive_intents

    out = tmp_path / "run"
    assert train.main(_args("imitation", out, "--action", "intent", steps=12)) == 0
    ck = load_checkpoint(out / "policy.pt")
    assert ck["meta"]["action"] == "intent"
    assert all(torch.isfinite(v).all() for v in ck["model"].values())
    z = np.load(out / "buffer.npz")
    assert np.all(np.linalg.norm(z["act"], axis=1) <= 1.0 + 1e-5)   # intents within the top speed
    env = coverage_env.parallel_env(SCEN, **TINY_ENV)
    obs, _ = env.reset(seed=1)
    pol = LearnedPolicy(env, checkpoint=out / "policy.pt")
    raw = pol.act(obs)
    yaws = [float(obs[a]["pose"][2]) for a in env.possible_agents]
    want = drive_intents(raw, yaws, env.max_linear, env.max_angular)
    act = pol(obs)
    np.testing.assert_allclose(np.array([act[a] for a in env.possible_agents]), want, atol=1e-6)
    capsys.readouterr()
    _error(capsys, _args("imitation", out, "--resume", "--action", "drive", steps=24),
           "outputs 'intent'; this run uses --action drive")
