"""``roadenv evaluate --model NAME=model.zip``: a plain SB3 ``model.save()`` file, with its
algorithm and env options on the command line instead of a config.json."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from roadenv.cli.main import main

SHORT = ["--episodes", "2", "--episode-seconds", "0.3", "--no-plots", "--no-progress"]


@pytest.fixture(scope="module")
def model_zip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An untrained PPO on the full observation, saved as SB3 saves it (no config.json)."""
    from stable_baselines3 import PPO

    from roadenv.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(2, seed=0, monitor=False, obs_mode="full", episode_seconds=0.3)
    path = tmp_path_factory.mktemp("plain") / "my_model.zip"
    PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu").save(path)
    return path


def _error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


def test_a_plain_zip_evaluates_with_its_algorithm_and_options(
    model_zip: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    argv = ["evaluate", "--model", f"mine={model_zip}", "--model-algo", "ppo"]
    rc = main([*argv, "--model-env", "obs_mode=full", "--out", str(out), *SHORT])
    assert rc == 0, capsys.readouterr().err
    agents = json.loads((out / "results.json").read_text())["conditions"][0]["agents"]
    assert set(agents) == {"passive", "mine"}
    assert not (model_zip.parent / "config.json").exists()  # nothing written beside it


def test_without_its_options_the_error_says_what_config_json_holds(
    model_zip: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["evaluate", "--model", f"mine={model_zip}", "--out", str(tmp_path), *SHORT])
    assert rc == 2
    err = _error(capsys)
    assert "--model-algo ALGO --model-env KEY=VALUE" in err
    assert f"write {model_zip.parent / 'config.json'} holding" in err
    assert '{"algo": "ppo", "env_kwargs": {' in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ([], "the model observes shape (28,)"),  # trained on obs_mode=full, given the default
        (["--model-env", "obs_mode=full"], None),  # without --model-algo
        (["--model-env", "no_such_option=1"], "unknown RoadRide-v0 option 'no_such_option'"),
    ],
)
def test_wrong_options_are_one_line_errors(
    model_zip: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    message: str | None,
) -> None:
    algo = [] if message is None else ["--model-algo", "ppo"]
    argv = ["evaluate", "--model", str(model_zip), *algo, *extra, "--out", str(tmp_path)]
    assert main([*argv, *SHORT]) == 2
    assert (message or "--model-env needs --model-algo") in _error(capsys)


def test_the_options_are_refused_for_a_run_with_its_own_config(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = Path(__file__).resolve().parents[2]
    argv = ["evaluate", "--model", str(root / "models" / "ppo"), "--model-algo", "ppo"]
    assert main([*argv, "--out", str(tmp_path), *SHORT]) == 2
    assert "no --model is one" in _error(capsys)
