"""``roadenv evaluate --env-kwarg KEY=VALUE``: every agent under extra env options."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from roadenv.cli.evaluate import env_kwargs_from_args
from roadenv.cli.main import main


def test_values_are_json_or_strings() -> None:
    got = env_kwargs_from_args(
        ["sensor_noise=0.02", "payload_kg=[0, 300]", "bump_stops=false", "tyre=linear"]
    )
    assert got == {
        "sensor_noise": 0.02,
        "payload_kg": (0, 300),
        "bump_stops": False,
        "tyre": "linear",
    }


@pytest.mark.parametrize(
    "pairs, message",
    [
        (["sensor_noise"], "KEY=VALUE"),
        (["preview_points=5"], "layout is each agent's own"),
        (["obs_mode=full"], "layout is each agent's own"),
        (["speed_kmh=50"], "use --conditions"),
        (["payload_kg=1", "payload_kg=2"], "given twice"),
    ],
)
def test_bad_pairs_are_refused(pairs: list[str], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        env_kwargs_from_args(pairs)


def test_laws_and_the_reference_drive_under_the_extra_options(tmp_path: Path, capsys) -> None:
    """preview_noise reaches the previewing law and not passive (which has no preview);
    sensor_noise and payload reach every agent: the results record them."""
    out = tmp_path / "out"
    argv = ["evaluate", "--agents", "skyhook,preview_lqr_kf", "--episodes", "2",
            "--episode-seconds", "1", "--no-progress", "--no-plots", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    clean = json.loads((out / "results.json").read_text())
    noisy_out = tmp_path / "noisy"
    argv[-1] = str(noisy_out)
    extra = ["--env-kwarg", "sensor_noise=0.05", "--env-kwarg", "preview_noise=0.005",
             "--env-kwarg", "payload_kg=300"]  # fmt: skip
    assert main([*argv, *extra]) == 0
    capsys.readouterr()
    noisy = json.loads((noisy_out / "results.json").read_text())
    assert noisy["env_options"] == {
        "sensor_noise": 0.05, "preview_noise": 0.005, "payload_kg": 300, "episode_seconds": 1.0
    }  # fmt: skip

    def reward(doc: dict, agent: str) -> float:
        return doc["conditions"][0]["agents"][agent]["mean_reward"]["mean"]

    for agent in ("passive", "skyhook", "preview_lqr_kf"):
        assert reward(noisy, agent) != reward(clean, agent)
