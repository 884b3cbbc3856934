"""RL Baselines3 Zoo (the ``zoo`` extra, in ``[dev]``): hyperparams/*.yml, training, tuning, loading.

- ``hyperparams/ppo.yml``, ``sac.yml`` and ``tqc.yml`` hold the shipped recipes: every
  value is checked against ``models/*/config.json`` and ``roadenv/training/presets.py``.
- ``python -m rl_zoo3.train ... -conf hyperparams/ALGO.yml`` trains PPO, SAC and TQC on
  RoadRide-v0, and ``-optimize`` runs Optuna trials (tiny budgets here).
- The run folder it writes loads with ``agents.load_policy`` and ``roadenv evaluate
  --model``: bound to the layout of the env kwargs it trained with, its observations
  normalised with its own ``vecnormalize.pkl`` exactly as rl-zoo3 normalises them.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from agents import load_policy
from agents.policy import check_policy_path, resolve_run
from roadenv.envs.config import make_config
from roadenv.envs.observation import observation_names
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.rundir import RunDirError, find_zoo_run
from roadenv.training.presets import preset_from_dict

ROOT = Path(__file__).resolve().parents[2]
HYPER = ROOT / "hyperparams"
ENV_ID = "RoadRide-v0"


def _yml(algo: str) -> dict:
    return yaml.safe_load((HYPER / f"{algo}.yml").read_text())[ENV_ID]


def _policy_kwargs(text: str) -> dict:
    # rl-zoo3 evaluates this string with torch.nn in scope; do the same, nothing else.
    return eval(text, {"__builtins__": {}}, {"dict": dict, "nn": torch.nn})  # noqa: S307


# --- the recipes ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("algo", "model_dir"), [("ppo", "ppo-full"), ("sac", "sac"), ("tqc", "sac")]
)
def test_hyperparams_are_the_shipped_recipes(algo: str, model_dir: str) -> None:
    run = json.loads((ROOT / "models" / model_dir / "config.json").read_text())
    preset = preset_from_dict(run["algo"], run["hyperparameters"])
    hp = _yml(algo)
    assert hp["env_kwargs"] == run["env_kwargs"]
    assert hp["n_envs"] == run["n_envs"] == preset.n_envs
    assert hp["n_timesteps"] == run["timesteps"]
    assert hp["policy"] == "MlpPolicy"
    norm = run["hyperparameters"]["normalize"]
    assert eval(hp["normalize"], {"__builtins__": {}}) == norm  # noqa: S307 (a dict literal)
    kw = preset.sb3_kwargs()
    policy_kwargs = kw.pop("policy_kwargs")
    assert preset.lr_schedule == "constant"  # the yml gives a constant learning rate
    for key, value in kw.items():
        assert hp[key] == value, key
    zoo_pk = _policy_kwargs(hp["policy_kwargs"])
    if algo == "tqc":  # TQC's own critics on top of the SAC recipe (sb3-contrib defaults)
        assert zoo_pk.pop("n_quantiles") == 25 and zoo_pk.pop("n_critics") == 2
        assert hp.pop("top_quantiles_to_drop_per_net") == 2
    assert zoo_pk == policy_kwargs
    assert set(hp) - set(kw) == {
        "env_kwargs",
        "n_envs",
        "n_timesteps",
        "policy",
        "normalize",
        "policy_kwargs",
    }


# --- training with rl-zoo3 ---------------------------------------------------------------
# rl-zoo3's own entry point, called once per argument list in one process (its import,
# about 5 s, paid once): ``python -m rl_zoo3.train`` with those arguments.
ZOO_MAIN = """
import json, sys
from rl_zoo3.train import train
for args in json.loads(sys.argv[1]):
    sys.argv = ["rl_zoo3.train", *args]
    train()
"""


def _zoo(*runs: list[str], cwd: Path) -> subprocess.CompletedProcess:
    # One torch thread: on 2 shared cores torch's default threads spin against each other
    # (a SAC gradient step took 0.7 s instead of 0.03 s under load).
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    common = ["--env", ENV_ID, "--gym-packages", "roadenv", "--num-threads", "1"]
    cmd = [sys.executable, "-c", ZOO_MAIN, json.dumps([common + list(r) for r in runs])]
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return res


TINY = {
    "ppo": ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"],
    "sac": ["n_envs:1", "learning_starts:64", "batch_size:32", "buffer_size:1000"],
    "tqc": ["n_envs:1", "learning_starts:64", "batch_size:32", "buffer_size:1000"],
}


@pytest.fixture(scope="module")
def zoo_runs(tmp_path_factory) -> dict[str, Path]:
    """One tiny rl-zoo3 run per algorithm, with the shipped hyperparameter files."""
    logs = tmp_path_factory.mktemp("zoo")
    _zoo(
        *(
            ["--algo", algo, "-conf", str(HYPER / f"{algo}.yml"), "-n", "256", "-f", str(logs),
             "--eval-freq", "-1", "--seed", "0", "--device", "cpu", "-params", *params]
            for algo, params in TINY.items()
        ),
        cwd=logs,
    )  # fmt: skip
    return {algo: logs / algo / f"{ENV_ID}_1" for algo in TINY}


@pytest.mark.integration
def test_zoo_run_folder_layout_is_recognised(zoo_runs: dict[str, Path]) -> None:
    run = zoo_runs["ppo"]
    assert (run / f"{ENV_ID}.zip").is_file() and (run / ENV_ID / "vecnormalize.pkl").is_file()
    for path in (run, run / ENV_ID, run / f"{ENV_ID}.zip"):
        zoo = find_zoo_run(path)
        assert zoo is not None and zoo.algo == "ppo" and zoo.run_dir == run
        assert zoo.env_kwargs == _yml("ppo")["env_kwargs"]
        assert resolve_run(path) == (run, run / f"{ENV_ID}.zip")
    doc = check_policy_path(run)
    assert doc["source"] == "rl-zoo3" and doc["hyperparameters"]["normalize"]["norm_obs"]
    assert find_zoo_run(ROOT / "models" / "ppo-full") is None  # a train.py run is not a zoo run


@pytest.mark.integration
@pytest.mark.parametrize("algo", list(TINY))
def test_zoo_policy_is_bound_to_its_layout_and_normalised_as_rl_zoo3_does(
    zoo_runs: dict[str, Path], algo: str
) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    run = zoo_runs[algo]
    pol = load_policy(run)
    assert type(pol.model).__name__ == algo.upper()
    env_kwargs = _yml(algo)["env_kwargs"]
    assert pol.observation_names == observation_names(make_config(**env_kwargs))
    assert len(pol.observation_names) == 68  # full state + four-wheel preview
    # A layout it was not trained on is refused, before any step.
    with pytest.raises(ValueError, match="was trained on a 68-channel observation"):
        pol.bind(RoadRideEnv())
    pol.bind(RoadRideEnv(**env_kwargs))
    # rl-zoo3's own route: VecNormalize.load on the env, then model.predict.
    venv = VecNormalize.load(
        str(run / ENV_ID / "vecnormalize.pkl"), DummyVecEnv([lambda: RoadRideEnv(**env_kwargs)])
    )
    venv.training = False
    env = RoadRideEnv(**env_kwargs)
    obs, _ = env.reset(seed=3)
    batch = []
    for _ in range(20):
        batch.append(obs)
        obs, *_ = env.step(pol.predict(obs)[0])
    batch = np.asarray(batch)
    ours, _ = pol.predict(batch)
    theirs, _ = pol.model.predict(venv.normalize_obs(batch), deterministic=True)
    np.testing.assert_array_equal(ours, np.clip(theirs, -1, 1))
    assert not np.array_equal(pol.normalize(batch), batch)  # the statistics are applied


@pytest.mark.integration
def test_roadenv_evaluate_takes_a_zoo_run(zoo_runs: dict[str, Path], tmp_path: Path) -> None:
    from roadenv.cli.main import main

    out = tmp_path / "eval"
    code = main(
        ["evaluate", "--agents", "skyhook", "--model", f"zoo_ppo={zoo_runs['ppo']}",
         "--model", str(zoo_runs["tqc"]), "--episodes", "2", "--episode-seconds", "0.5",
         "--out", str(out), "--no-plots", "--no-progress"]
    )  # fmt: skip
    assert code == 0
    doc = json.loads((out / "results.json").read_text())
    assert list(doc["agents"]) == ["passive", "skyhook", "zoo_ppo", f"{ENV_ID}_1"]
    for name in ("zoo_ppo", f"{ENV_ID}_1"):
        opts = doc["agents"][name]["env_options"]
        assert opts["obs_mode"] == "full" and opts["preview_points"] == 10
        assert opts["preview_rear"] is True and opts["preview_distance"] == 3.0
    assert doc["conditions"][0]["roads_match"]


@pytest.mark.integration
def test_zoo_run_refusals(zoo_runs: dict[str, Path], tmp_path: Path) -> None:
    src = zoo_runs["ppo"]
    run = tmp_path / "ppo" / f"{ENV_ID}_1"
    shutil.copytree(src, run)
    (run / ENV_ID / "vecnormalize.pkl").unlink()
    with pytest.raises(RunDirError, match="vecnormalize.pkl is missing"):
        check_policy_path(run)
    shutil.copy(src / ENV_ID / "vecnormalize.pkl", run / ENV_ID / "vecnormalize.pkl")
    config = run / ENV_ID / "config.yml"
    text = config.read_text()
    config.write_text(
        text.replace(
            "- - batch_size",
            "- - env_wrapper\n    - sb3_contrib.common.wrappers.TimeFeatureWrapper\n  - - batch_size",
        )
    )
    with pytest.raises(RunDirError, match="wrapped its env"):
        check_policy_path(run)
    config.write_text(text)
    args = run / ENV_ID / "args.yml"
    args.write_text(args.read_text().replace("- ppo\n", "- a2c\n", 1))
    with pytest.raises(RunDirError, match="algo must be one of ppo, sac, tqc"):
        check_policy_path(run)
    args.write_text(
        (src / ENV_ID / "args.yml").read_text().replace(f"- {ENV_ID}\n", "- CartPole-v1\n")
    )
    with pytest.raises(RunDirError, match="env must be one of RoadRide-v0"):
        check_policy_path(run)


@pytest.mark.slow  # rl-zoo3 tunes with optuna: minutes
def test_optuna_tuning_runs(tmp_path: Path) -> None:
    # Two random trials of 512 steps, one evaluation episode of 1 s each (the command-line
    # env kwargs replace the file's, as in rl-zoo3).
    _zoo(
        ["--algo", "ppo", "-conf", str(HYPER / "ppo.yml"), "-n", "512", "-f", str(tmp_path),
         "--seed", "0", "--device", "cpu", "-optimize", "--n-trials", "2", "--n-jobs", "1",
         "--sampler", "random", "--pruner", "none", "--n-evaluations", "1",
         "--eval-episodes", "1", "--no-optim-plots", "-params", "n_envs:2",
         "--env-kwargs", "episode_seconds:1.0"],
        cwd=tmp_path,
    )  # fmt: skip
    reports = list((tmp_path / "ppo").glob(f"report_{ENV_ID}_2-trials-512-random-none_*.csv"))
    assert len(reports) == 1
    lines = reports[0].read_text().splitlines()
    assert len(lines) == 3  # header and two finished trials
    assert all(",COMPLETE" in line for line in lines[1:])
