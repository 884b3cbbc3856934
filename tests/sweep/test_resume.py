"""``--resume`` after a killed driver: finished trials never train again, the trial
that was running goes on from its last checkpoint, and the rest run."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from roadenv.cli.main import main
from tests.sweep.conftest import write_spec

pytestmark = pytest.mark.slow  # kills a Ray sweep and resumes it: over two minutes

pytest.importorskip("ray")
ROOT = Path(__file__).resolve().parents[2]
BUDGET = 6144


def _sweep(*args: str, **kw: object) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "roadenv.cli.main", "sweep", *args]
    return subprocess.Popen(cmd, cwd=ROOT, **kw)  # type: ignore[call-overload]


def _ok_trials(out: Path) -> list[str]:
    try:
        rows = json.loads((out / "results.json").read_text())["trials"]
    except (OSError, ValueError, KeyError):
        return []
    return [r["trial"] for r in rows if r["status"] == "ok"]


def test_resume_after_a_killed_driver(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path / "resume.toml", "seeds = [0, 1, 2]", timesteps=BUDGET)
    out = tmp_path / "sweep"
    log = open(tmp_path / "first.log", "w")  # noqa: SIM115 - closed below
    # One trial at a time, in its own session: the kill takes the driver, the local
    # Ray instance it started and the trial's worker.
    first = _sweep(str(spec), "--out", str(out), "--max-concurrent", "1",
                   stdout=log, stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    latest = out / "trials" / "c000-s1" / "checkpoints" / "latest.json"
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and first.poll() is None:
            if _ok_trials(out) == ["c000-s0"] and latest.is_file():
                break
            time.sleep(0.05)
        assert first.poll() is None, (tmp_path / "first.log").read_text()[-3000:]
        # The driver's session (with the local Ray instance), and the trial's worker:
        # Ray starts it in a session of its own, and it would train on for a few
        # seconds before it notices (the run directory's lock covers that case).
        worker = int(
            re.findall(r"\(pid (\d+)\)", (latest.parents[1] / "trial.log").read_text())[-1]
        )
        os.killpg(first.pid, signal.SIGKILL)
        os.kill(worker, signal.SIGKILL)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
        first.wait()
        log.close()
    time.sleep(1.0)
    done = out / "trials" / "c000-s0"
    mtime = (done / "training.json").stat().st_mtime_ns
    step = json.loads(latest.read_text())["num_timesteps"]
    assert 0 < step < BUDGET
    assert not (out / "trials" / "c000-s1" / "trial.json").exists()

    second = _sweep(str(spec), "--out", str(out), "--resume",
                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)  # fmt: skip
    text, _ = second.communicate(timeout=400)
    assert second.returncode == 0, text[-3000:]

    rows = json.loads((out / "results.json").read_text())["trials"]
    assert [(r["trial"], r["status"]) for r in rows] == [
        ("c000-s0", "ok"),
        ("c000-s1", "ok"),
        ("c000-s2", "ok"),
    ]
    assert all(r["timesteps"] == BUDGET for r in rows)
    # The finished trial never trained again.
    assert (done / "training.json").stat().st_mtime_ns == mtime
    assert (done / "trial.log").read_text().count("--- trial") == 1
    # The interrupted one went on from its checkpoint with the resume machinery.
    log1 = (out / "trials" / "c000-s1" / "trial.log").read_text()
    assert log1.count("--- trial") == 2 and "resuming from its last checkpoint" in log1
    assert f"from step_{step:09d} at {step:,} of {BUDGET:,} steps" in log1
    assert f"training PPO (ppo-fast) for {BUDGET - step:,} steps" in log1
    # The results files are whole JSON / CSV, rewritten atomically.
    assert len((out / "results.csv").read_text().splitlines()) == 4

    # A resume with another spec, and a fresh sweep into a sweep directory: one-line
    # errors, exit code 2.
    other = write_spec(tmp_path / "other.toml", "seeds = [0, 1]", timesteps=BUDGET)
    for args, msg in (
        (
            (str(other), "--out", str(out), "--resume"),
            "differs from the one the sweep started with",
        ),
        ((str(spec), "--out", str(out)), "already holds a sweep; continue it with --resume"),
        ((str(spec), "--out", str(tmp_path / "none"), "--resume"), "holds no sweep"),
    ):
        assert main(["sweep", *args]) == 2  # before any Ray instance starts
        err = capsys.readouterr().err
        assert msg in err and err.count("\n") == 1, err
