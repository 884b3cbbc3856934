"""``python train.py`` end to end: smoke runs, SIGINT and --resume, new budgets,
mismatched checkpoints, bad options, --seeds (the trainer itself: tests/training/).

Budgets are tiny (a few thousand env steps); what is tested is the plumbing, not learning.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from roadenv.training import train
from roadenv.training.checkpoint import CheckpointError, latest_checkpoint
from tests.training.runs import QUIET, tiny

ROOT = Path(__file__).resolve().parents[2]


def run_train(
    *args: str, timeout: float = 300.0, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(ROOT / "train.py"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
        env=env,
    )


@pytest.mark.integration
@pytest.mark.parametrize(
    ("algo", "steps", "extra"),
    [("ppo", "1024", ("--env-kwarg", "reward.tyre=0.6")), ("sac", "2200", ())],
)
def test_train_py_smoke_run_writes_a_complete_run_directory(
    tmp_path: Path, algo: str, steps: str, extra: tuple[str, ...]
) -> None:
    run = tmp_path / algo
    preset = f"{algo}-fast"
    scratch = tmp_path / "tmp"  # the system's temp directory, as the run sees it
    scratch.mkdir()
    proc = run_train(
        "--algo", algo, "--preset", preset, "--timesteps", steps, "--n-envs", "2",
        "--run-dir", str(run), "--eval-episodes", "2", "--baselines", "skyhook",
        "--no-progress", *extra,
        env={**os.environ, "TMPDIR": str(scratch)},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    # Nothing of ours outside the run directory: SB3 makes an SB3-<date> folder in the
    # temp directory when it has no logger folder (torch may keep its own caches there).
    assert [p.name for p in scratch.iterdir() if p.name.startswith("SB3-")] == []
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "command.txt",
                 "training.json", "learning_curve.png", "episodes.csv"):  # fmt: skip
        assert (run / name).is_file(), name
    doc = json.loads((run / "config.json").read_text())
    assert doc["algo"] == algo and doc["timesteps"] == int(steps)
    assert "--timesteps" in (run / "command.txt").read_text()
    assert json.loads((run / "training.json").read_text())["num_timesteps"] >= int(steps)
    results = json.loads((run / "eval" / "results.json").read_text())
    # The table scores on the default reward, whatever reward the policy trained on.
    assert doc["env_kwargs"].get("reward", {}).get("tyre", 0.3) == (0.6 if extra else 0.3)
    assert "reward" not in results["env_options"]
    agents = results["conditions"][0]["agents"]
    assert {"passive", "skyhook", run.name} <= set(agents)
    assert "mean_reward" in agents[run.name]
    # The printed table names the trained policy and passive.
    assert "| passive |" in proc.stdout and f"| {run.name} |" in proc.stdout


@pytest.mark.slow  # two minutes; tests/training/test_run.py resumes from checkpoints in CI
def test_sigint_checkpoints_and_resume_continues_the_step_count(tmp_path: Path) -> None:
    run = tmp_path / "run"
    budget = 100_000
    proc = subprocess.Popen(
        [
            sys.executable,
            str(ROOT / "train.py"),
            "--preset",
            "ppo-fast",
            "--timesteps",
            str(budget),
            "--n-envs",
            "4",
            "--run-dir",
            str(run),
            "--eval-episodes",
            "0",
            "--checkpoint-freq",
            "2048",
            "--no-progress",
        ],  # fmt: skip
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    t0 = time.monotonic()
    while not list((run / "checkpoints").glob("*/state.json")) and time.monotonic() - t0 < 120:
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "--resume" in out
    stopped = latest_checkpoint(run).num_timesteps
    assert 0 < stopped < budget
    assert not (run / "model.zip").exists()  # an interrupted run has no final model
    # Resume with fewer steps to go: raise nothing, continue from the checkpoint.
    cfg_doc = json.loads((run / "config.json").read_text())
    assert cfg_doc["timesteps"] == budget
    res = run_train("--resume", str(run), "--no-progress", "--eval-episodes", "0", timeout=600)
    assert res.returncode == 0, res.stderr
    assert f"at {stopped:,} of {budget:,} steps" in res.stdout
    done = json.loads((run / "training.json").read_text())["num_timesteps"]
    assert budget <= done < budget + 4 * 256
    steps = [int(r.split(",")[0]) for r in (run / "episodes.csv").read_text().splitlines()[1:]]
    assert steps == sorted(steps) and steps[-1] <= done


@pytest.mark.slow  # trains twice; the budget rules are checked in CI by test_run.py
def test_resume_with_a_new_budget_trains_the_run_longer(tmp_path: Path) -> None:

    run = tmp_path / "run"
    cfg = tiny("ppo", 1024)
    train(cfg, QUIET, run, command="train.py --timesteps 1024")
    res = train(dataclasses.replace(cfg, timesteps=2048), QUIET, run, resume=True,
                command="train.py --resume run --timesteps 2048")  # fmt: skip
    assert res.num_timesteps == 2048 and res.session_timesteps == 1024
    doc = json.loads((run / "config.json").read_text())
    assert doc["timesteps"] == 2048 and doc["budget_history"] == [1024]
    assert (run / "command.txt").read_text().splitlines() == [
        "train.py --timesteps 1024",
        "train.py --resume run --timesteps 2048",
    ]
    assert latest_checkpoint(run).num_timesteps == 2048
    # Resuming again at the new budget finds nothing to train and rewrites nothing.
    files = [run / "model.zip", run / "training.json", latest_checkpoint(run).path / "state.json"]
    before = [f.read_bytes() for f in files]
    again = train(dataclasses.replace(cfg, timesteps=2048), QUIET, run, resume=True)
    assert again.session_timesteps == 0 and again.num_timesteps == 2048
    assert [f.read_bytes() for f in files] == before
    # The command line: below the steps already trained is a clear error.
    proc = run_train("--resume", str(run), "--timesteps", "1000", "--no-progress")
    assert proc.returncode == 2 and "at least the 2,048 steps" in proc.stderr
    # Any other field must still match.
    proc = run_train("--resume", str(run), "--timesteps", "4096", "--n-envs", "8", "--no-progress")
    assert proc.returncode == 2 and "n_envs" in proc.stderr
    assert json.loads((run / "config.json").read_text())["timesteps"] == 2048


@pytest.mark.integration
def test_resume_rejects_mismatched_and_corrupted_checkpoints(tmp_path: Path) -> None:
    run = tmp_path / "run"
    train(tiny("ppo", 1024), QUIET, run)
    # A different configuration than the saved one.
    res = run_train("--resume", str(run), "--seed", "7", "--no-progress")
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "seed" in res.stderr
    res = run_train("--resume", str(run), "--algo", "sac", "--no-progress")
    assert res.returncode == 2 and "algo (saved 'ppo', given 'sac')" in res.stderr
    # A corrupted checkpoint model.
    ckpt = latest_checkpoint(run)
    ckpt.model.write_bytes(b"not a zip")
    with pytest.raises(CheckpointError, match="corrupted checkpoint file"):
        train(tiny("ppo", 1024), QUIET, run, resume=True)
    res = run_train("--resume", str(run), "--no-progress")
    assert res.returncode == 2 and res.stderr.startswith("train.py: error:")
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (["--timesteps", "0"], "timesteps"),
        (["--n-envs", "0"], "n_envs"),
        (["--env-kwarg", "speed_kmh=-5"], "speed_kmh"),
        (["--env-kwarg", "no_such_option=1"], "no_such_option"),
        (["--algo", "sac", "--preset", "ppo-fast"], "preset"),
    ],
)
def test_bad_options_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], word: str
) -> None:
    """train.py's main (as ``python train.py`` runs it, in this process)."""
    from roadenv.training.cli import main

    assert main([*args, "--run-dir", str(tmp_path / "x"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("train.py: error:") and err.count("\n") == 1 and word in err, err
    assert not (tmp_path / "x").exists()


@pytest.mark.integration
def test_seeds_write_one_run_directory_per_seed_and_resume(tmp_path: Path) -> None:
    parent = tmp_path / "study"
    args = (
        "--preset", "ppo-fast", "--timesteps", "512", "--n-envs", "2", "--seeds", "3,5",
        "--run-dir", str(parent), "--eval-episodes", "0", "--no-progress",
        "--env-kwarg", "episode_seconds=0.5",
    )  # fmt: skip
    proc = run_train(*args)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in parent.iterdir()) == ["seed3", "seed5"]
    for seed in (3, 5):
        doc = json.loads((parent / f"seed{seed}" / "config.json").read_text())
        assert doc["seed"] == seed and doc["timesteps"] == 512
        assert doc["train_env_seed"] == 1_000_000 + 1_000 * seed
        assert (parent / f"seed{seed}" / "model.zip").is_file()
    weights = (parent / "seed3" / "model.zip").read_bytes()
    # The same command again resumes: both runs are complete, nothing is retrained.
    again = run_train(*args)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("already complete") == 2
    assert (parent / "seed3" / "model.zip").read_bytes() == weights
    bad = run_train(*args[:-2], "--seed", "1")
    assert bad.returncode == 2 and "give neither --seed nor --resume" in bad.stderr
    dup = run_train("--seeds", "1,1", "--run-dir", str(tmp_path / "x"))
    assert dup.returncode == 2 and "seed 1 is given twice" in dup.stderr


@pytest.mark.integration
def test_corrupted_model_file_is_a_clear_error(tmp_path: Path) -> None:
    from agents import load_policy

    run = tmp_path / "run"
    train(tiny("ppo", 1024), QUIET, run)
    (run / "model.zip").write_bytes(b"\x00garbage")
    with pytest.raises(ValueError, match="model.zip.* not a valid SB3 model zip"):
        load_policy(run)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "roadenv.cli.main",
            "evaluate",
            "--agents",
            "passive",
            "--model",
            str(run),
            "--episodes",
            "2",
            "--out",
            str(tmp_path / "ev"),
        ],  # fmt: skip
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert proc.returncode != 0
    assert "model.zip" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "ev").exists() or not any((tmp_path / "ev").iterdir())
