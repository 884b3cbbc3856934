"""The env card (the docstring of ``roadenv.envs.RoadRideEnv``) and docs/env.md agree,
and the card names every option, observation channel, reward term and info key the
env has, with the defaults the code has."""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import inspect
import re
from types import ModuleType

import gymnasium as gym
import numpy as np
import pytest

import roadenv  # noqa: F401  (registers RoadRide-v0)
from roadenv.envs import ObstacleSpec, RewardWeights, RideConfig, RoadRideEnv
from roadenv.envs.ride_env import RoadRideEnv as _Env
from roadenv.vehicle.params import VehicleParams

from ._markdown import ROOT

DOC = inspect.cleandoc(RoadRideEnv.__doc__ or "")


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_env_md", ROOT / "docs" / "make_env_md.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _table(heading: str) -> list[list[str]]:
    """The cells of the first table after ``## heading`` in the card (header row dropped)."""
    section = DOC.split(f"## {heading}\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    return [[c.strip() for c in row.strip("|").split("|")] for row in rows[2:]]


def _ticked(name: str) -> bool:
    return f"`{name}`" in DOC


def test_docs_env_md_is_the_card() -> None:
    gen = _generator()
    page = (ROOT / "docs" / "env.md").read_text(encoding="utf-8")
    assert gen.render(page) == page, "docs/env.md is out of date: run python docs/make_env_md.py"
    assert gen.card() in page


def test_every_option_with_its_default() -> None:
    rows = {r[0].strip("`"): r[1] for r in _table("Arguments")}
    fields = {f.name: f for f in dataclasses.fields(RideConfig)}
    assert sorted(rows) == sorted(fields), "the Arguments table lists RideConfig's fields"
    factories = {"vehicle": "`VehicleParams()`", "reward": "`RewardWeights()`"}
    for name, field in fields.items():
        if name in factories:
            assert rows[name] == factories[name]
            assert (
                field.default_factory()
                == {"vehicle": VehicleParams, "reward": RewardWeights}[name]()
            )  # type: ignore[misc]
        else:
            assert ast.literal_eval(rows[name].strip("`")) == field.default, name


def test_every_reward_term_with_its_weight() -> None:
    weights = RewardWeights()
    rows = {r[0]: r[-1] for r in _table("Rewards")}
    assert sorted(rows) == sorted(["comfort", "roll", "tyre", "travel", "bump", "terminal"])
    for term, weight in rows.items():
        if term != "terminal":
            assert float(weight) == getattr(weights, term), term
    for f in dataclasses.fields(RewardWeights):
        assert _ticked(f.name), f.name
    for f in dataclasses.fields(ObstacleSpec):
        assert _ticked(f.name), f.name


def _documented(name: str) -> bool:
    corner = re.fullmatch(r"(.+)_(FL|FR|RL|RR)", name)
    if corner:
        return _ticked(f"{corner.group(1)}_FL..RR")
    indexed = re.fullmatch(r"(.+)_\d+", name)
    if indexed:
        return _ticked(f"{indexed.group(1)}_j") or _ticked(f"{indexed.group(1)}_k")
    return _ticked(name)


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"obs_mode": "full"},
        {"obs_mode": "full", "control_hz": 250},
        {"preview_points": 3, "preview_rear": True, "observe_speed": True},
    ],
    ids=["sensors", "full", "full-250Hz", "preview-rear-speed"],
)
def test_every_observation_channel(options: dict) -> None:
    env = _Env(**options)
    names = env.observation_names
    assert env.observation_space.shape == (len(names),)
    missing = [n for n in names if not _documented(n)]
    assert missing == []


def test_layout_sizes_and_action() -> None:
    assert len(_Env().observation_names) == 22 and "22 entries" in DOC
    assert len(_Env(obs_mode="full").observation_names) == 28 and "28 entries" in DOC
    env = _Env()
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    assert "`Box(-1, 1, (4,), float32)`" in DOC
    params = VehicleParams()
    assert f"[{params.c_min:.0f}, {params.c_max:.0f}] N s/m" in DOC


def test_every_info_key() -> None:
    env = gym.make("RoadRide-v0", episode_seconds=0.05)
    _, info = env.reset(seed=0)
    keys = set(info)
    for _ in range(5):
        *_, info = env.step(env.action_space.sample())
        keys |= set(info)
    assert sorted(k for k in keys if not _ticked(k)) == []
