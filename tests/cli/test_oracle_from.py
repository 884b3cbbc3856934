"""``roadenv evaluate --oracle-from DIR``: the saved oracle replayed instead of solved."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from roadenv.cli.main import main

TEST_ROAD = 24601
BASE = ["--episodes", "2", "--seed", str(TEST_ROAD), "--episode-seconds", "2", "--no-progress"]


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> Path:
    """An evaluation with the oracle solved on two short roads at two conditions."""
    out = tmp_path_factory.mktemp("solved")
    argv = ["evaluate", "--agents", "lqr,oracle", "--oracle-maxiter", "10", *BASE]
    assert main([*argv, "--conditions", "C:70,D:50", "--out", str(out)]) == 0
    return out


def _gaps(out: Path) -> dict:
    doc = json.loads((out / "results.json").read_text())
    return {
        (c["road_class"], c["speed_kmh"]): {
            "oracle": c["oracle"]["mean_reward"],
            "gap": {a: v.get("gap_closed") for a, v in c["agents"].items()},
        }
        for c in doc["conditions"]
    }


def test_replayed_oracle_gives_the_solved_rewards_and_gaps(solved: Path, tmp_path: Path) -> None:
    out = tmp_path / "again"
    argv = ["evaluate", "--agents", "lqr,skyhook,oracle", "--oracle-from", str(solved), *BASE]
    assert main([*argv, "--conditions", "D:50", "--out", str(out)]) == 0
    before, after = _gaps(solved), _gaps(out)
    assert after[("D", 50.0)]["oracle"] == before[("D", 50.0)]["oracle"]
    assert after[("D", 50.0)]["gap"]["lqr"] == before[("D", 50.0)]["gap"]["lqr"]
    assert after[("D", 50.0)]["gap"]["skyhook"] is not None
    assert "replayed" in (out / "results.md").read_text()


def test_observation_noise_may_differ(solved: Path, tmp_path: Path) -> None:
    argv = ["evaluate", "--agents", "lqr_kf,oracle", "--oracle-from", str(solved), *BASE]
    argv += ["--env-kwarg", "sensor_noise=0.05", "--conditions", "C:70"]
    assert main([*argv, "--out", str(tmp_path / "noisy")]) == 0
    gaps = _gaps(tmp_path / "noisy")[("C", 70.0)]
    assert gaps["oracle"] == _gaps(solved)[("C", 70.0)]["oracle"]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--conditions", "B:100"], "no commands for B 100 km/h road(s) 24601..24602"),
        (["--conditions", "C:70", "--seed", "24603"], "road(s) 24603..24604"),
        (["--conditions", "C:70", "--env-kwarg", "payload_kg=300"], "only the observation's"),
    ],
)
def test_roads_or_a_car_it_was_not_solved_for_are_refused_before_any_work(
    solved: Path, tmp_path: Path, capsys, extra: list[str], message: str
) -> None:
    out = tmp_path / "refused"
    argv = ["evaluate", "--agents", "lqr,oracle", "--oracle-from", str(solved), *BASE, *extra]
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "--oracle-from" in err
    assert not out.exists()


def test_a_directory_without_the_oracle_is_refused(tmp_path: Path, capsys) -> None:
    argv = ["evaluate", "--agents", "lqr,oracle", "--oracle-from", str(tmp_path), *BASE]
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert "no oracle_actions.npz, episodes.csv, results.json there" in capsys.readouterr().err


def test_oracle_from_needs_the_oracle_among_the_agents(solved: Path, tmp_path: Path, capsys):
    argv = ["evaluate", "--agents", "lqr", "--oracle-from", str(solved), *BASE]
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert "add 'oracle' to --agents" in capsys.readouterr().err
