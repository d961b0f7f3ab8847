"""Faults of the evaluation: corrupt records, a sweep killed outright, two sweeps in one folder,
a full disk, an unwritable --out, workers orphaned by a killed parent.  Each checks the
outputs against an uninterrupted run, byte for byte but for the timing column."""

from __future__ import annotations

import csv
import errno
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from baselines import evaluate

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--scenarios", "l_shape_coverage", "--policies", "geodesic_lloyd,random", "--max-cycles", "12",
        "--no-progress"]


def _untimed(csv_path: Path) -> bytes:
    """summary.csv without its machine-dependent column (ms_per_step)."""
    rows = list(csv.reader(io.StringIO(csv_path.read_text())))
    drop = [i for i, c in enumerate(rows[0]) if c in evaluate.TIMING_FIELDS]
    out = io.StringIO()
    w = csv.writer(out)
    for r in rows:
        w.writerow([v for i, v in enumerate(r) if i not in drop])
    return out.getvalue().encode()


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    out = tmp_path_factory.mktemp("clean")
    assert evaluate.main(ARGS + ["--seeds", "0-2", "--out", str(out)]) == 0
    return out


def test_corrupt_records_are_run_again_and_the_summary_is_the_same(clean, tmp_path, capsys):
    out = tmp_path / "sweep"
    assert evaluate.main(ARGS + ["--seeds", "0-2", "--out", str(out)]) == 0
    eps = sorted((out / "episodes").glob("*.json"))
    assert len(eps) == 6
    eps[0].write_text("[1, 2, 3]")                       # a JSON list
    eps[1].write_text(eps[1].read_text()[:200])           # cut mid-file
    rec = json.loads(eps[2].read_text())
    del rec["metrics"]["final_H"]                         # a field missing
    eps[2].write_text(json.dumps(rec))
    rec = json.loads(eps[3].read_text())
    rec["config"]["package"] = "0.0.0"                    # made by another version
    eps[3].write_text(json.dumps(rec))
    capsys.readouterr()
    assert evaluate.main(ARGS + ["--seeds", "0-2", "--out", str(out)]) == 0
    assert "2 episodes found done and skipped, 4 run" in capsys.readouterr().out
    assert _untimed(out / "summary.csv") == _untimed(clean / "summary.csv")


def test_a_sweep_killed_outright_resumes_to_the_same_summary(clean, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "baselines.evaluate", *ARGS, "--seeds", "0-2", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not list((out / "episodes").glob("*.json")):
            time.sleep(0.05)
        proc.kill()                                       # SIGKILL: nothing runs on the way out
    finally:
        proc.wait()
    done = list((out / "episodes").glob("*.json"))
    assert 1 <= len(done) < 6 and not list(out.glob("summary.*"))
    assert evaluate.main(ARGS + ["--seeds", "0-2", "--out", str(out)]) == 0
    assert _untimed(out / "summary.csv") == _untimed(clean / "summary.csv")
    assert not list(out.rglob("*.tmp"))


def test_a_second_sweep_into_the_same_folder_stops_at_once(tmp_path, capsys):
    out = tmp_path / "busy"
    out.mkdir()
    with evaluate.SweepLock(out):
        with pytest.raises(SystemExit) as e:
            evaluate.main(ARGS + ["--seeds", "0", "--out", str(out)])
    assert e.value.code == 2
    assert "another sweep" in capsys.readouterr().err
    assert not (out / "episodes").exists()


def test_a_full_disk_leaves_the_old_summary_whole(clean, tmp_path, monkeypatch):
    out = tmp_path / "full"
    assert evaluate.main(ARGS + ["--seeds", "0-2", "--out", str(out)]) == 0
    before = (out / "summary.csv").read_bytes()
    real = os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(evaluate.os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        evaluate.main(ARGS + ["--seeds", "0-2", "--out", str(out)])
    monkeypatch.setattr(evaluate.os, "fsync", real)
    assert (out / "summary.csv").read_bytes() == before
    assert not list(out.rglob("*.tmp"))


def test_an_unwritable_out_is_refused_before_any_episode(tmp_path, capsys):
    f = tmp_path / "a_file"
    f.write_text("x")
    for bad in (f, f / "sub"):
        with pytest.raises(SystemExit) as e:
            evaluate.main(ARGS + ["--seeds", "0", "--out", str(bad)])
        assert e.value.code == 2
    err = capsys.readouterr().err
    assert "exists and is not a folder" in err and "cannot write there" in err


def test_a_huge_seed_range_is_refused_before_it_is_built():
    with pytest.raises(ValueError, match="more than 100,000"):
        evaluate.parse_seeds("0-100000000")


def _children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            kids += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            pass
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux's /proc")
def test_workers_exit_when_the_sweep_is_killed(tmp_path):
    out = tmp_path / "orphans"
    cmd = [sys.executable, "-m", "baselines.evaluate", "--scenarios", "office_exploration", "--policies",
           "random", "--seeds", "0-3", "--max-cycles", "1000", "--workers", "2", "--no-progress", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kids: list[int] = []
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            kids = [k for k in _children(proc.pid) if _alive(k)]
            if len(kids) >= 2:
                break
            time.sleep(0.2)
        assert len(kids) >= 2, "the workers never started"
        time.sleep(1.0)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.2)
    assert not any(_alive(k) for k in kids), "workers outlived the killed sweep"
