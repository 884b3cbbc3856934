"""Controllers bind to an observation layout by channel name; every misuse is refused."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import roadenv  # noqa: F401  (registers RoadRide-v0)
from agents import AGENTS, default_env_options, layout_options_from_names, make_agent
from agents.registry import tuned_gains
from roadenv.envs.config import make_config
from roadenv.envs.observation import observation_names
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.sb3 import make_sb3_vec_env
from roadenv.envs.vector import RoadRideVectorEnv

SHORT = {"episode_seconds": 0.2}


def _env_kinds(**options):
    """The same layout as a gym env, a gym vector env (native and sync), two SB3 VecEnvs,
    a RideConfig and a tuple of names."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    opts = {**SHORT, **options}
    cfg = make_config(**opts)
    return {
        "gym.make": gym.make("RoadRide-v0", **opts),
        "make_vec": gym.make_vec(
            "RoadRide-v0", num_envs=2, vectorization_mode="vector_entry_point", **opts
        ),
        "sync": gym.vector.SyncVectorEnv([lambda: RoadRideEnv(**opts)] * 2),
        "sb3": VecNormalize(make_sb3_vec_env(2, seed=0, **opts)),
        "dummy": DummyVecEnv([lambda: RoadRideEnv(**opts)] * 2),
        "config": cfg,
        "names": observation_names(cfg),
    }


@pytest.mark.parametrize("kind", ["gym.make", "make_vec", "sync", "sb3", "dummy", "config"])
def test_binding_to_every_kind_of_env_resolves_the_same_columns(kind: str) -> None:
    envs = _env_kinds(preview_points=2, vehicle={"c_max": 4500.0})
    ref = make_agent("sh_add", envs["names"])
    law = make_agent("sh_add", envs[kind])
    assert law.observation_names == ref.observation_names
    np.testing.assert_array_equal(law._columns, ref._columns)
    assert law.params.c_max == 4500.0  # the bound env's car
    assert ref.params.c_max == 5000.0  # names alone: Table 1's car


def test_columns_are_resolved_by_name_not_position() -> None:
    names = observation_names(make_config(preview_points=3))
    shuffled = tuple(reversed(names))
    law = make_agent("skyhook", shuffled, c_sky=2000.0)
    rng = np.random.default_rng(0)
    obs = rng.normal(0, 0.1, size=(20, len(names)))
    # The same physical signals in another column order give the same commands.
    np.testing.assert_array_equal(
        law.damper_coefficients(obs[:, ::-1]),
        make_agent("skyhook", names, c_sky=2000.0).damper_coefficients(obs),
    )


def test_missing_channels_name_themselves_and_their_options() -> None:
    full = make_config(obs_mode="full")
    with pytest.raises(
        ValueError, match=r"skyhook: .*body_vel_FL, body_vel_FR.*obs_mode='sensors'"
    ):
        make_agent("skyhook", full)
    with pytest.raises(ValueError, match=r"lqr: .*heave, pitch, roll.*obs_mode='full'"):
        make_agent("lqr", make_config(preview_points=3))
    # The two layouts are both 28 wide: the names tell them apart.
    assert len(observation_names(full)) == len(observation_names(make_config(preview_points=3)))
    with pytest.raises(TypeError, match="binds to a RoadRide-v0 env"):
        make_agent("skyhook", 22)
    with pytest.raises(ValueError, match="must not repeat"):
        make_agent("skyhook", ("a", "a"))


def test_bound_controller_refuses_another_width() -> None:
    law = make_agent("add", make_config())
    with pytest.raises(ValueError, match="bound to an observation of 22 channels"):
        law.predict(np.zeros((3, 28), dtype=np.float32))
    with pytest.raises(ValueError, match="bound to an observation of 22 channels"):
        law.predict(np.zeros((2, 3, 22), dtype=np.float32))


def test_rollout_refuses_a_controller_bound_to_another_layout() -> None:
    from roadenv.evaluation.rollout import rollout

    law = make_agent("add", make_config(preview_points=3))  # 28 wide
    env = RoadRideVectorEnv(2, obs_mode="full", **SHORT)  # 28 wide too
    with pytest.raises(ValueError, match="add: bound to a 28-channel observation"):
        rollout(_Renamed(law), env, seed=0)
    rollout(law.bind(make_config(obs_mode="sensors")), RoadRideVectorEnv(2, **SHORT), seed=0)


class _Renamed:
    """A controller that hides its bind (as a foreign object would) but names its layout."""

    def __init__(self, law) -> None:
        self._law = law
        self.name = law.name
        self.observation_names = law.observation_names
        self.env_options = law.env_options

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self._law.predict(obs, state, episode_start, deterministic)


def test_layout_options_from_names() -> None:
    for opts in ({}, {"obs_mode": "full"}, {"preview_points": 4, "preview_rear": True}):
        cfg = make_config(**opts)
        got = layout_options_from_names(observation_names(cfg))
        assert got is not None
        assert observation_names(make_config(**got)) == observation_names(cfg)
    # A layout no options give (a shuffled one) has none: the harness refuses it.
    assert layout_options_from_names(("roll_rate", "pitch_rate")) is None
    law = make_agent("skyhook", tuple(reversed(observation_names(make_config()))))
    assert law.env_options is None
    from roadenv.evaluation import evaluate

    with pytest.raises(ValueError, match="no env options reproduce"):
        evaluate({"sky": law}, episodes=2, progress=False)


@pytest.mark.parametrize("name", list(AGENTS))
def test_every_law_binds_to_its_default_options(name: str) -> None:
    cfg = make_config(**SHORT, **default_env_options(name))
    law = make_agent(name, cfg)
    env = RoadRideVectorEnv(3, config=cfg)
    obs, _ = env.reset(seed=0)
    a, _ = law.predict(obs)
    assert a.shape == (3, 4) and np.all(np.abs(a) <= 1.0)
    assert law.bind(env).gains() == law.gains()


def test_missing_or_broken_tuned_gains_are_errors(tmp_path: Path, monkeypatch) -> None:
    from agents import registry

    with pytest.raises(FileNotFoundError, match=r"nope\.json does not exist"):
        tuned_gains(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match=r"cannot read the tuned gains .*bad\.json"):
        tuned_gains(bad)
    bad.write_text('{"gains": [1, 2]}')
    with pytest.raises(ValueError, match=r"bad\.json: 'gains' must be an object"):
        tuned_gains(bad)
    monkeypatch.setattr(registry, "TUNED_GAINS_PATH", tmp_path / "gone.json")
    with pytest.raises(FileNotFoundError, match="gone.json does not exist"):
        make_agent("skyhook", make_config())
    assert make_agent("skyhook", make_config(), tuned=False).c_sky == 2500.0
    assert make_agent("add", make_config()).name == "add"  # no gains: the file is not read


def test_tuning_objective_binds_each_law_to_its_env() -> None:
    from roadenv.evaluation.gain_search import make_objective
    from roadenv.evaluation.rollout import env_for, rollout

    objective = make_objective(3, 1000, "C", 70.0, 0.5)
    got = objective("lqr", {"comfort_gain": 1.0, "control_weight": 0.01})
    env = env_for(3, {"road_class": "C", "speed_kmh": 70.0, "episode_seconds": 0.5,
                      "obs_mode": "full"})  # fmt: skip
    law = make_agent("lqr", env, tuned=False, comfort_gain=1.0, control_weight=0.01)
    assert got == float(rollout(law, env, 1000, record=False).metrics["mean_reward"].mean())
