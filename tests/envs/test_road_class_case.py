"""A road class is accepted in either case everywhere, and kept in upper case."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import roadenv  # noqa: F401  (registers RoadRide-v0)
from roadenv.envs.config import make_config
from roadenv.evaluation.harness import parse_conditions
from roadenv.road import generate_road
from roadenv.road.iso8608 import RoadSpectrum, iso_class
from roadenv.training.config import parse_env_value


def test_gym_make_takes_a_lower_case_class_and_drives_the_same_road() -> None:
    lower = gym.make("RoadRide-v0", road_class="d", episode_seconds=0.2)
    upper = gym.make("RoadRide-v0", road_class="D", episode_seconds=0.2)
    assert lower.unwrapped.config.road_class == "D"
    obs_l, info_l = lower.reset(seed=4)
    obs_u, info_u = upper.reset(seed=4)
    np.testing.assert_array_equal(obs_l, obs_u)
    np.testing.assert_array_equal(lower.unwrapped.core.road, upper.unwrapped.core.road)
    assert info_l["road_class_index"] == info_u["road_class_index"] == 3


def test_a_tuple_of_classes_is_upper_cased_and_a_bad_one_named() -> None:
    assert make_config(road_class=("b", "C", "d")).road_class == ("B", "C", "D")
    assert make_config(road_class=["e"]).road_class == ("E",)
    with pytest.raises(ValueError, match=r"road_class must be one of A, B, C, D, E, F, G, H"):
        make_config(road_class=("c", "z"))
    with pytest.raises(ValueError, match="road_class must be one of"):
        make_config(road_class=3)


def test_a_measured_road_with_a_lower_case_default_class_is_not_refused(tmp_path) -> None:
    road = generate_road(0, road_class="c", length_m=200.0)
    path = tmp_path / "r.csv"
    np.savetxt(path, np.column_stack([road.x, road.left, road.right]), delimiter=",")
    assert make_config(road_file=str(path), road_class="c").road_class == "C"


def test_generators_spectra_conditions_and_training_options_agree() -> None:
    assert iso_class("h") == "H"
    assert RoadSpectrum.from_class("b") == RoadSpectrum.from_class("B")
    np.testing.assert_array_equal(
        generate_road(2, road_class="e", length_m=150.0).left,
        generate_road(2, road_class="E", length_m=150.0).left,
    )
    assert parse_conditions("c:70,B:100") == [("C", 70.0), ("B", 100.0)]
    with pytest.raises(ValueError, match="given twice"):
        parse_conditions("c:70,C:70")
    assert parse_env_value("road_class", "b,c") == ("B", "C")
    with pytest.raises(ValueError, match="road_class must be one of"):
        parse_env_value("road_class", "x")
