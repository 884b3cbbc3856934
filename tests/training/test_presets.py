"""Hyperparameter presets: every preset round-trips through config.json and builds SB3 kwargs."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from roadenv.training.presets import (
    PRESETS,
    ResidualPreset,
    get_preset,
    legacy_hyperparameters,
    preset_from_dict,
    preset_to_dict,
)

ROOT = Path(__file__).resolve().parents[2]
#: Every run directory's config.json in the repository (models/, results/), old and new.
SAVED_CONFIGS = sorted(
    p.relative_to(ROOT).as_posix()
    for p in (*ROOT.glob("models/**/config.json"), *ROOT.glob("results/**/config.json"))
    if not (p.parent / "imitation.json").is_file()  # a DAgger student: no PPO checkpoints
)


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_round_trips_and_builds_sb3_kwargs(name: str) -> None:
    preset = get_preset(name)
    assert preset_from_dict(preset.algo, preset_to_dict(preset)) == preset
    kw = preset.sb3_kwargs()
    assert kw["gamma"] == preset.gamma and "policy_kwargs" in kw
    import torch.nn as nn

    assert issubclass(kw["policy_kwargs"]["activation_fn"], nn.Module)


@pytest.mark.parametrize("name", [n for n, p in PRESETS.items() if p.residual is not None])
def test_every_built_in_residual_law_is_in_the_registry(name: str) -> None:
    """The built-in presets are made without the registry (it imports every law); their
    laws are checked here, as every other preset is checked when it is made."""
    from agents.residual import check_residual

    p = get_preset(name)
    if p.residual is None:
        return
    check_residual(p.residual.law, p.residual.scale, p.residual.observe)
    with pytest.raises(ValueError, match="unknown agent"):
        dataclasses.replace(p.residual, law=p.residual.law + "_x")


def test_a_linear_schedule_decays_the_learning_rate_to_zero() -> None:
    preset = dataclasses.replace(get_preset("ppo-default"), lr_schedule="linear")
    lr = preset.sb3_kwargs()["learning_rate"]
    # SB3 calls the schedule with the fraction of the budget still to go.
    assert lr(1.0) == pytest.approx(preset.learning_rate)
    assert lr(0.5) == pytest.approx(preset.learning_rate / 2)
    assert lr(0.0) == 0.0
    assert lr(-0.01) == 0.0  # never negative past the end of the budget
    assert isinstance(get_preset("ppo-default").sb3_kwargs()["learning_rate"], float)


def test_a_run_saved_before_a_new_field_keeps_its_digest() -> None:
    """A config.json written before a hyperparameter existed (here action_repeat)
    resumes: its digest is one of the config's digests while the field has its
    default, and not once the field is set away from it."""
    import dataclasses
    import hashlib
    import json

    from roadenv.training import make_train_config

    cfg = make_train_config("ppo", "ppo-fast", timesteps=1024, n_envs=4)
    doc = cfg.to_dict()
    del doc["hyperparameters"]["action_repeat"]
    old = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
    saved_keys = list(doc["hyperparameters"])
    assert old != cfg.digest()
    assert cfg.digests() == {cfg.digest()}
    assert cfg.digests(saved_keys) == {cfg.digest(), old}
    changed = dataclasses.replace(
        cfg,
        preset=dataclasses.replace(cfg.preset, action_repeat=2),
    )
    assert old not in changed.digests(saved_keys)
    assert changed.digests(saved_keys) == {changed.digest()}


def test_n_step_returns_use_sb3s_n_step_buffer_and_bad_values_are_refused() -> None:
    from stable_baselines3.common.buffers import NStepReplayBuffer

    one = get_preset("sac-default").sb3_kwargs()
    assert "replay_buffer_class" not in one  # the one-step target by default
    preset = dataclasses.replace(get_preset("tqc-default"), n_step=8, gamma=0.98)
    kw = preset.sb3_kwargs()
    assert kw["replay_buffer_class"] is NStepReplayBuffer
    assert kw["replay_buffer_kwargs"] == {"n_steps": 8, "gamma": 0.98}
    for bad in (0, 1001, 2.5, True):
        with pytest.raises(ValueError, match=r"n_step must be an integer in \[1, 1000\]"):
            dataclasses.replace(get_preset("sac-default"), n_step=bad)


def test_a_retired_field_reads_at_its_inert_value_only() -> None:
    """actor_lr_ratio and residual_penalty left the presets (experiments/sac_drift_knobs):
    a config.json that holds one at the value that had no effect reads and resumes
    (its checkpoints' digest is one of the config's); any other value is refused."""
    import hashlib
    import json

    from roadenv.training import make_train_config
    from roadenv.training.config import train_config_from_document

    cfg = make_train_config("sac", "sac-fast", timesteps=1024)
    doc = cfg.to_dict()
    doc["hyperparameters"] = legacy_hyperparameters(doc["hyperparameters"])
    assert doc["hyperparameters"]["actor_lr_ratio"] == 1.0
    old = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
    back = train_config_from_document(doc, "config.json")
    assert back == cfg
    assert old in back.digests(doc["hyperparameters"]) and old != back.digest()
    for key, value in (("actor_lr_ratio", 0.25), ("residual_penalty", 0.1)):
        bad = {**doc["hyperparameters"], key: value}
        with pytest.raises(ValueError, match=rf"{key} = {value}: the field left the presets"):
            preset_from_dict("sac", bad)


def test_sac_n30_is_the_recipe_of_its_seeds() -> None:
    """The off-policy recipe of the README's "Over seeds" (models/sac-n30-seeds)."""
    p = get_preset("sac-n30")
    assert (p.algo, p.timesteps, p.n_envs, p.learning_rate, p.n_step) == (
        "sac",
        200_000,
        4,
        1e-4,
        30,
    )
    assert p.residual == ResidualPreset("preview_lqr_kf", 0.5, observe="change", baseline=True)
    assert (p.model_checkpoint, p.eval_freq) == ("best", 10_000)
    assert p.gamma == 0.99 and p.ent_coef == "auto"


def test_a_bad_model_checkpoint_is_refused() -> None:
    base = get_preset("sac-default")
    with pytest.raises(ValueError, match="model_checkpoint must be one of"):
        dataclasses.replace(base, model_checkpoint="last")
    with pytest.raises(ValueError, match=r"model_checkpoint 'best' needs eval_freq > 0"):
        dataclasses.replace(base, model_checkpoint="best")
    with pytest.raises(ValueError, match="eval_freq must be an integer >= 0"):
        dataclasses.replace(get_preset("ppo-default"), eval_freq=-1)


@pytest.mark.parametrize("path", SAVED_CONFIGS)
def test_every_saved_run_config_reads_and_its_digest_resumes(path: str) -> None:
    """Every config.json in the repository, whichever layout wrote it (the residual as
    flat residual_* fields or as one section), rebuilds its TrainConfig, and the digest
    it recorded is one its checkpoints may carry (so the run would resume). The trials
    of experiments/sac_drift_knobs are refused for their retired fields."""
    from roadenv.training.config import train_config_from_document

    doc = json.loads((ROOT / path).read_text())
    hyper = doc["hyperparameters"]
    if hyper.get("actor_lr_ratio", 1.0) != 1.0 or hyper.get("residual_penalty", 0.0) != 0.0:
        with pytest.raises(ValueError, match="the field left the presets"):
            train_config_from_document(doc, path)
        return
    cfg = train_config_from_document(doc, path)
    budgets = (cfg.timesteps, *doc.get("budget_history", []))
    accepted = {d for t in budgets for d in dataclasses.replace(cfg, timesteps=t).digests(hyper)}
    assert doc["config_digest"] in accepted
