"""The trainer (roadenv.training.train): saved policies, reproducibility, resume rules,
checkpoints, the sb3-contrib and n-step algorithms, two time scales, the validation-best
model, budgets in whole rollouts (train.py itself: tests/cli/test_train.py).

Budgets are tiny (a few thousand env steps); what is tested is the plumbing, not learning.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import pytest

from roadenv.training import make_train_config, train
from roadenv.training.checkpoint import CheckpointError, latest_checkpoint
from tests.training.runs import QUIET, tiny


@pytest.mark.integration
def test_saved_policy_acts_like_the_trained_model(tmp_path: Path) -> None:
    from agents import load_policy
    from roadenv import make_sb3_vec_env

    cfg = tiny("ppo", 1024)
    train(cfg, QUIET, tmp_path / "run")
    policy = load_policy(tmp_path / "run")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    venv = VecNormalize.load(
        str(tmp_path / "run" / "vecnormalize.pkl"), make_sb3_vec_env(2, seed=5)
    )
    venv.training = False
    model = PPO.load(str(tmp_path / "run" / "model.zip"), device="cpu")
    raw = venv.venv.reset()
    for _ in range(20):
        expected, _ = model.predict(venv.normalize_obs(raw), deterministic=True)
        got, _ = policy.predict(raw, deterministic=True)
        np.testing.assert_array_equal(got, expected)
        raw, _, _, _ = venv.venv.step(expected)


@pytest.mark.integration
def test_same_seed_same_result(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    params = []
    for name in ("a", "b"):
        train(tiny("ppo", 1024, seed=3), QUIET, tmp_path / name)
        model = PPO.load(str(tmp_path / name / "model.zip"), device="cpu")
        params.append([p.detach().numpy().copy() for p in model.policy.parameters()])
    for pa, pb in zip(*params, strict=True):
        np.testing.assert_array_equal(pa, pb)
    ea = (tmp_path / "a" / "episodes.csv").read_text().splitlines()
    eb = (tmp_path / "b" / "episodes.csv").read_text().splitlines()
    # Same episodes (the wall-clock column aside).
    assert [r.rsplit(",", 1)[0] for r in ea] == [r.rsplit(",", 1)[0] for r in eb]


@pytest.mark.integration
def test_a_linear_learning_rate_budget_cannot_change(tmp_path: Path) -> None:
    import dataclasses

    from roadenv.training.run import RunDirError

    run = tmp_path / "run"
    cfg = tiny("ppo", 1024)
    cfg = dataclasses.replace(cfg, preset=dataclasses.replace(cfg.preset, lr_schedule="linear"))
    train(cfg, QUIET, run)
    before = {n: (run / n).read_bytes() for n in ("config.json", "command.txt", "episodes.csv")}
    with pytest.raises(RunDirError, match="'linear' schedule"):
        train(dataclasses.replace(cfg, timesteps=2048), QUIET, run, resume=True)
    # Refused before anything was written.
    assert {n: (run / n).read_bytes() for n in before} == before


@pytest.mark.integration
def test_a_budget_raise_cut_short_before_its_first_checkpoint_resumes(tmp_path: Path) -> None:
    """config.json already at the new budget, the latest checkpoint still at the old one."""
    import dataclasses

    run = tmp_path / "run"
    cfg = tiny("ppo", 1024)
    train(cfg, QUIET, run)
    raised = dataclasses.replace(cfg, timesteps=2048)
    doc = json.loads((run / "config.json").read_text())
    doc.update(raised.to_dict(), config_digest=raised.digest(), budget_history=[1024])
    (run / "config.json").write_text(json.dumps(doc))
    assert latest_checkpoint(run).num_timesteps == 1024
    res = train(raised, QUIET, run, resume=True)
    assert res.num_timesteps == 2048 and res.session_timesteps == 1024
    # Without the history the old checkpoint is another configuration's.
    doc["budget_history"] = []
    doc["timesteps"] = 4096
    (run / "config.json").write_text(json.dumps(doc))
    ckpt = latest_checkpoint(run)
    old = json.loads((ckpt.path / "state.json").read_text())
    old["config_digest"] = cfg.digest()
    (ckpt.path / "state.json").write_text(json.dumps(old))
    with pytest.raises(CheckpointError, match="written by another configuration"):
        train(dataclasses.replace(cfg, timesteps=4096), QUIET, run, resume=True)


@pytest.mark.integration
def test_a_checkpoint_of_another_configuration_is_refused(tmp_path: Path) -> None:
    import dataclasses

    run = tmp_path / "run"
    cfg = tiny("ppo", 1024)
    train(cfg, QUIET, run)
    edited = dataclasses.replace(cfg, preset=dataclasses.replace(cfg.preset, n_epochs=3))
    doc = json.loads((run / "config.json").read_text())
    doc.update(edited.to_dict())
    (run / "config.json").write_text(json.dumps(doc))
    with pytest.raises(CheckpointError, match="written by another configuration"):
        train(edited, QUIET, run, resume=True)


@pytest.mark.integration
@pytest.mark.parametrize("algo", ["tqc", "crossq"])
def test_sb3_contrib_algorithms_train_save_and_load(tmp_path: Path, algo: str) -> None:
    from agents import load_policy

    config = make_train_config(
        algo, f"{algo}-fast", timesteps=600, n_envs=2, env_kwargs={"episode_seconds": 0.5}
    )
    result = train(config, QUIET, tmp_path / algo, log=open(os.devnull, "w"))
    assert result.completed and result.num_timesteps >= 600
    policy = load_policy(tmp_path / algo)
    assert type(policy.model).__name__ == {"tqc": "TQC", "crossq": "CrossQ"}[algo]
    actions, _ = policy.predict(np.zeros((3, len(policy.observation_names)), dtype=np.float32))
    assert actions.shape == (3, 4)
    assert (latest_checkpoint(tmp_path / algo).path / "replay_buffer.pkl").is_file()


@pytest.mark.integration
def test_an_n_step_sac_trains_on_n_step_targets(tmp_path: Path) -> None:
    from stable_baselines3 import SAC
    from stable_baselines3.common.buffers import NStepReplayBuffer

    config = make_train_config(
        "sac", "sac-fast", timesteps=600, n_envs=2, env_kwargs={"episode_seconds": 0.5}
    )
    config = dataclasses.replace(config, preset=dataclasses.replace(config.preset, n_step=4))
    result = train(config, QUIET, tmp_path / "n4", log=open(os.devnull, "w"))
    assert result.completed
    model = SAC.load(str(tmp_path / "n4" / "model.zip"), device="cpu")
    assert model.replay_buffer_class is NStepReplayBuffer
    assert model.replay_buffer_kwargs == {"n_steps": 4, "gamma": config.preset.gamma}
    # The critic's targets: discount gamma^4 where no episode ends within 4 steps
    # (most samples: episodes are 50 steps), gamma^k (k < 4) where one does.
    model.load_replay_buffer(str(latest_checkpoint(tmp_path / "n4").path / "replay_buffer.pkl"))
    discounts = model.replay_buffer.sample(512).discounts.numpy().ravel()
    gamma = config.preset.gamma
    powers = gamma ** np.arange(1, 5)
    assert np.isclose(discounts[:, None], powers[None, :]).any(axis=1).all()
    assert np.isclose(discounts, gamma**4).mean() > 0.8
    doc = json.loads((tmp_path / "n4" / "config.json").read_text())
    assert doc["hyperparameters"]["n_step"] == 4


def test_the_reference_law_has_the_policys_information() -> None:
    from roadenv.envs.config import make_config
    from roadenv.training.final_evaluation import same_information_laws

    sensors = same_information_laws(make_config())
    assert {"skyhook", "sh_add", "lqr_kf"} <= set(sensors)
    # The full-state laws do not bind to the sensors (a preview law without a preview
    # in the layout is its zero-preview case, the same information).
    assert not {"lqr", "preview_lqr", "passive"} & set(sensors)
    full = same_information_laws(make_config(obs_mode="full"))
    assert "lqr" in full and "skyhook" not in full and "lqr_kf" not in full
    preview = make_config(preview_points=10, preview_distance=3.0, preview_rear=True)
    assert "preview_lqr_kf" in same_information_laws(preview)
    assert "preview_lqr" in same_information_laws(make_config(obs_mode="full", **{
        k: getattr(preview, k) for k in ("preview_points", "preview_distance", "preview_rear")
    }))  # fmt: skip


def test_a_preset_that_keeps_its_best_checkpoint_validates_and_evaluates_it(
    tmp_path: Path,
) -> None:
    """model_checkpoint="best": the run validates on the preset's period although the
    run's options give none, and the final evaluation loads best/, not model.zip."""
    from roadenv.rundir import RunDirError
    from roadenv.training.final_evaluation import evaluate_run
    from roadenv.training.run import policy_dir

    config = make_train_config(
        "sac", "sac-fast", timesteps=600, n_envs=2, env_kwargs={"episode_seconds": 0.5}
    )
    preset = dataclasses.replace(
        config.preset, model_checkpoint="best", eval_freq=200, learning_starts=100
    )
    config = dataclasses.replace(config, preset=preset)
    run = tmp_path / "best"
    with pytest.raises(RunDirError, match="keeps its validation-best checkpoint"):
        policy_dir(run, config)  # nothing trained yet
    assert QUIET.eval_freq == 0
    options = dataclasses.replace(QUIET, eval_val_episodes=1)
    # A budget that never reaches a validation is refused before any work is done.
    with pytest.raises(ValueError, match=r"must reach a validation \(eval_freq 800\)"):
        train(config, dataclasses.replace(options, eval_freq=800), run)
    assert not run.exists()
    assert train(config, options, run, log=open(os.devnull, "w")).completed
    rows = (run / "validation.csv").read_text().splitlines()
    assert len(rows) == 1 + 3  # validated at 200, 400 and 600 steps
    doc = json.loads((run / "config.json").read_text())
    assert doc["options"]["eval_freq"] == 200
    assert policy_dir(run, config) == run / "best"
    # The final evaluation never opens the run's own model.zip: it loads best/.
    (run / "model.zip").write_bytes(b"not a model")
    evaluated = dataclasses.replace(options, eval_episodes=1, baselines=("skyhook",))
    res, _ = evaluate_run(run, config, evaluated, log=open(os.devnull, "w"))
    assert np.isfinite(res.conditions[0].per_episode["sac"]["mean_reward"]).all()
    assert (run / "eval" / "results.json").is_file()
    # A preset whose model is the final one keeps the run's own model.zip.
    final = dataclasses.replace(preset, model_checkpoint="final")
    assert policy_dir(run, dataclasses.replace(config, preset=final)) == run


@pytest.mark.integration
@pytest.mark.parametrize(
    ("algo", "steps", "trained", "rollout"),
    [
        ("ppo", 1500, 2048, "whole rollouts of 1,024 steps (256 x 4 envs)"),
        ("sac", 1001, 1004, "whole collections of 4 steps (1 x 4 envs)"),
    ],
)
def test_a_budget_rounded_up_to_whole_rollouts_is_said_and_is_the_bars_total(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    algo: str,
    steps: int,
    trained: int,
    rollout: str,
) -> None:
    """SB3 trains whole rollouts: the run says so in one line, and its progress (plain
    lines: stderr is not a terminal here) counts to the steps it trains."""
    import io

    log = io.StringIO()
    options = dataclasses.replace(QUIET, progress_bar=True)
    res = train(tiny(algo, steps), options, tmp_path / "run", log=log)
    assert res.num_timesteps == trained
    said = [line for line in log.getvalue().splitlines() if "rounded up" in line]
    assert said == [
        f"{steps:,} steps rounded up to {trained:,}: {algo.upper()} trains in {rollout}"
    ]
    assert f"for {trained:,} steps on 4 envs" in log.getvalue()
    lines = capsys.readouterr().err.splitlines()
    progress = [line for line in lines if line.startswith("training: ")]
    assert progress and progress[-1].startswith(f"training: {trained:,}/{trained:,} steps (100 %)")


@pytest.mark.integration
def test_a_whole_budget_is_not_said_to_be_rounded(tmp_path: Path) -> None:
    import io

    log = io.StringIO()
    train(tiny("ppo", 1024), QUIET, tmp_path / "run", log=log)
    assert "rounded up" not in log.getvalue()
