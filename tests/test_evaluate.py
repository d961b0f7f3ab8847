"""The evaluation script: arguments, outputs, resume, and serial == workers == Ray.

Tiny sweeps (the L-shape, 12 steps, 2 seeds); the Ray test starts a local cluster (about
10-20 s) and skips where Ray is not installed.
"""

from __future__ import annotations

import csv
import json
import math

import pytest

from baselines import evaluate
from baselines.evaluate import TIMING_FIELDS, main, parse_seeds, run_sweep

TINY = dict(scenarios=["l_shape_coverage"], policies=["geodesic_lloyd", "random"],
            seeds=[0, 1], max_cycles=12)


def _strip(records):
    out = []
    for r in records:
        m = {k: v for k, v in r["metrics"].items() if k not in TIMING_FIELDS}
        out.append({"config": r["config"], "metrics": m, "traces": r["traces"]})
    return out


# ---------------------------------------------------------------------- arguments
def test_parse_seeds():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3") == [3]
    assert parse_seeds("5,0-1,1") == [0, 1, 5]
    for bad in ("", "a", "0-", "-1", "1-0", "0,,1", "1.5", "0-4x"):
        with pytest.raises(ValueError, match="malformed seed"):
            parse_seeds(bad)


@pytest.mark.parametrize("args, message", [
    (["--scenarios", "l_shape", "--policies", "random"], "unknown scenario 'l_shape'; known: l_shape_coverage"),
    (["--scenarios", "l_shape_coverage", "--policies", "random,lloyd"], "unknown policy 'lloyd'; known: geodesic_lloyd"),
    (["--scenarios", "l_shape_coverage", "--policies", "random", "--seeds", "4-1"], "malformed seed range '4-1'"),
    (["--scenarios", "l_shape_coverage", "--policies", "random", "--seeds", "x"], "malformed seed range 'x'"),
    (["--scenarios", "l_shape_coverage", "--policies", "random", "--max-cycles", "0"], "--max-cycles must be"),
    (["--scenarios", "l_shape_coverage", "--policies", "random", "--workers", "0"], "--workers must be"),
])
def test_bad_arguments_fail_before_any_work(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.setattr(evaluate, "run_sweep", lambda *a, **k: pytest.fail("work started"))
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as e:
        main(args + ["--out", str(out)])
    assert e.value.code != 0
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_out_that_is_a_file(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(evaluate, "run_sweep", lambda *a, **k: pytest.fail("work started"))
    f = tmp_path / "file.txt"
    f.write_text("x")
    with pytest.raises(SystemExit) as e:
        main(["--scenarios", "l_shape_coverage", "--policies", "random", "--out", str(f)])
    assert e.value.code != 0 and "is not a folder" in capsys.readouterr().err
    assert f.read_text() == "x"


# ---------------------------------------------------------------------- outputs and resume
def test_cli_outputs(tmp_path):
    out = tmp_path / "res"
    assert main(["--scenarios", "l_shape_coverage", "--policies", "geodesic_lloyd,random", "--seeds", "0-1",
                 "--max-cycles", "12", "--out", str(out), "--no-progress"]) == 0
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == 4
    need = ["scenario", "policy", "seed", "steps", "final_H", "H_over_H0", "explored_fraction", "steps_to_90",
            "steps_to_95", "steps_to_99", "path_length", "collisions", "ms_per_step"]
    assert all(c in rows[0] for c in need)
    for r in rows:
        assert int(r["steps"]) == 12 and float(r["H_over_H0"]) < 1.0 and float(r["ms_per_step"]) > 0
        rec = json.loads((out / "episodes" / f"l_shape_coverage__{r['policy']}__seed{r['seed']}.json").read_text())
        assert len(rec["traces"]["H"]) == 13
        assert math.isclose(rec["traces"]["H"][-1], float(r["final_H"]))
        assert math.isclose(float(r["final_H"]) / rec["metrics"]["H0"], float(r["H_over_H0"]))
        assert r["steps_to_95"] == "0"   # coverage: the map is known
    md = (out / "summary.md").read_text()
    assert "| geodesic_lloyd | 2 |" in md and "| random | 2 |" in md and "python -m baselines.evaluate" in md
    png = (out / "l_shape_coverage.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


def test_thresholds_never_reached_are_empty(tmp_path):
    recs = run_sweep(["office_exploration"], ["random"], [0], tmp_path, max_cycles=8, progress=False)
    m = recs[0]["metrics"]
    assert m["explored_fraction"] < 0.9 and m["steps_to_90"] is None
    evaluate.write_csv(recs, tmp_path / "s.csv")
    row = next(csv.DictReader(open(tmp_path / "s.csv")))
    assert row["steps_to_90"] == row["steps_to_95"] == row["steps_to_99"] == ""


def test_first_reached():
    got = evaluate.first_reached([0.0, 0.5, 0.95, 0.91, 0.99, 0.99, 1.0])
    assert got == {"steps_to_90": 2, "steps_to_95": 2, "steps_to_99": 4}
    assert evaluate.first_reached([0.2, 0.899999]) == {"steps_to_90": None, "steps_to_95": None,
                                                       "steps_to_99": None}


def test_resume_runs_only_missing_episodes(tmp_path, monkeypatch):
    first = run_sweep(**TINY, out=tmp_path, progress=False)
    assert len(first) == 4
    calls = []
    real = evaluate._run_job
    monkeypatch.setattr(evaluate, "_run_job", lambda job: calls.append(job) or real(job))
    again = run_sweep(**TINY, out=tmp_path, progress=False)
    assert calls == [] and _strip(again) == _strip(first)
    (tmp_path / "episodes" / "l_shape_coverage__random__seed1.json").unlink()
    # a half-written (corrupt) file and one with other settings are run again too
    (tmp_path / "episodes" / "l_shape_coverage__geodesic_lloyd__seed0.json").write_text("{")
    third = run_sweep(**TINY, out=tmp_path, progress=False)
    assert sorted((c["policy"], c["seed"]) for c in calls) == [("geodesic_lloyd", 0), ("random", 1)]
    assert _strip(third) == _strip(first)
    calls.clear()
    other = dict(TINY, max_cycles=13, policies=["random"], seeds=[0])
    run_sweep(**other, out=tmp_path, progress=False)
    assert [(c["policy"], c["seed"], c["max_cycles"]) for c in calls] == [("random", 0, 13)]


def test_serial_workers_and_ray_agree(tmp_path):
    serial = run_sweep(**TINY, out=tmp_path / "serial", progress=False)
    workers = run_sweep(**TINY, out=tmp_path / "workers", workers=2, progress=False)
    assert _strip(workers) == _strip(serial)
    # and a repeated serial run in the same process (scratch arrays, caches) is the same
    again = run_sweep(**TINY, out=tmp_path / "again", progress=False)
    assert _strip(again) == _strip(serial)
    pytest.importorskip("ray", reason='Ray is not installed (pip install -e ".[ray]")')
    on_ray = run_sweep(**TINY, out=tmp_path / "ray", use_ray=True, workers=2, progress=False)
    assert _strip(on_ray) == _strip(serial)


def test_video(tmp_path):
    from coverage_env.render import gl_available

    from conftest import IN_CI

    if not gl_available():
        if IN_CI:
            pytest.fail("no GL backend under CI")
        pytest.skip("no OpenGL backend for rgb_array rendering")
    recs = run_sweep(["l_shape_coverage"], ["random"], [0], tmp_path, max_cycles=4, video=True, progress=False)
    path = tmp_path / "videos" / "l_shape_coverage__random__seed0.mp4"
    written = recs[0]["video"]
    assert written.endswith((".mp4", ".gif"))
    import pathlib

    assert pathlib.Path(written).stat().st_size > 1000
    assert path.exists() or written.endswith(".gif")
