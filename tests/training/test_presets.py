"""Hyperparameter presets: every preset round-trips through config.json and builds SB3 kwargs."""

from __future__ import annotations

import dataclasses

import pytest

from roadenv.training.presets import PRESETS, get_preset, preset_from_dict, preset_to_dict


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_round_trips_and_builds_sb3_kwargs(name: str) -> None:
    preset = get_preset(name)
    assert preset_from_dict(preset.algo, preset_to_dict(preset)) == preset
    kw = preset.sb3_kwargs()
    assert kw["gamma"] == preset.gamma and "policy_kwargs" in kw


def test_a_linear_schedule_decays_the_learning_rate_to_zero() -> None:
    preset = dataclasses.replace(get_preset("ppo-default"), lr_schedule="linear")
    lr = preset.sb3_kwargs()["learning_rate"]
    # SB3 calls the schedule with the fraction of the budget still to go.
    assert lr(1.0) == pytest.approx(preset.learning_rate)
    assert lr(0.5) == pytest.approx(preset.learning_rate / 2)
    assert lr(0.0) == 0.0
    assert lr(-0.01) == 0.0  # never negative past the end of the budget
    assert isinstance(get_preset("ppo-default").sb3_kwargs()["learning_rate"], float)
