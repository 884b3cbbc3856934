"""``roadenv evaluate`` and ``roadenv tune``: outputs, condition forms, the objectives,
measured roads and the oracle through the command line, one-line errors."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from roadenv.cli.main import main
from roadenv.evaluation.oracle import episode_key

TEST_ROAD = 24601  # an evaluation seed (not a tuning seed), as in tests/evaluation/test_oracle.py


def _err_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err, err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--agents", "passive,skyhok"], "unknown agent 'skyhok'"),
        (["--agents", "skyhook", "--model", "no/such/run"], "does not exist"),
        (["--agents", "skyhook", "--seed", "990", "--episodes", "20"], "tuning seeds"),
        (["--agents", "skyhook", "--conditions", "C:70,Q:50"], "road_class"),
        (["--agents", "skyhook", "--conditions", "C70"], "CLASS:SPEED_KMH"),
        (
            [
                "--agents",
                "skyhook",
                "--road-class",
                "C",
                "--road-class",
                "D",
                "--speed-kmh",
                "1",
                "--speed-kmh",
                "2",
                "--speed-kmh",
                "3",
            ],
            "pair in order",
        ),
        (["--agents", "skyhook", "--episode-seconds", "-1"], "episode_seconds"),
        ([], "nothing to evaluate"),
    ],
)
def test_bad_arguments_are_one_line_errors_and_write_nothing(
    tmp_path: Path, capsys, argv: list[str], message: str
) -> None:
    out = tmp_path / "out"
    episodes = [] if "--episodes" in argv else ["--episodes", "2"]
    rc = main(["evaluate", *argv, *episodes, "--no-progress", "--out", str(out)])
    assert rc == 2
    err = _err_line(capsys)
    assert err.startswith("roadenv evaluate: error:") and message in err
    assert not out.exists()


def test_corrupted_model_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "model.zip").write_bytes(b"\x00garbage")
    (run / "config.json").write_text('{"algo": "ppo", "env_kwargs": {}}')
    out = tmp_path / "out"
    rc = main(["evaluate", "--model", str(run), "--episodes", "2", "--out", str(out)])
    assert rc == 2
    err = _err_line(capsys)
    assert str(run / "model.zip") in err
    assert not out.exists()


@pytest.mark.integration
def test_evaluate_writes_results(tmp_path: Path, capsys) -> None:
    out = tmp_path / "res"
    argv = ["evaluate", "--agents", "skyhook,add", "--episodes", "3", "--episode-seconds", "1"]
    argv += ["--conditions", "C:70,D:50", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| skyhook |" in printed and "### Summary" in printed
    names = {p.name for p in out.iterdir()}
    assert {"results.md", "results.csv", "results.json", "episodes.csv"} <= names
    assert {"metrics_vs_passive.png", "body_acc_psd.png"} <= names
    doc = json.loads((out / "results.json").read_text())
    assert [(c["road_class"], c["speed_kmh"]) for c in doc["conditions"]] == [
        ("C", 70.0),
        ("D", 50.0),
    ]
    assert list(doc["conditions"][0]["agents"]) == ["passive", "skyhook", "add"]
    assert doc["env_options"] == {"episode_seconds": 1.0}


@pytest.mark.integration
def test_road_class_speed_pairs_and_all(tmp_path: Path, capsys) -> None:
    from agents import AGENTS

    out = tmp_path / "res"
    argv = ["evaluate", "--agents", "all", "--episodes", "2", "--episode-seconds", "0.5"]
    argv += ["--road-class", "B", "--speed-kmh", "100", "--speed-kmh", "40", "--out", str(out)]
    assert main([*argv, "--no-progress", "--no-plots"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert [(c["road_class"], c["speed_kmh"]) for c in doc["conditions"]] == [
        ("B", 100.0),
        ("B", 40.0),
    ]
    assert list(doc["conditions"][0]["agents"]) == list(AGENTS)
    assert not (out / "body_acc_psd.png").exists()


def test_tune_command(tmp_path: Path, capsys) -> None:
    out = tmp_path / "gains.json"
    argv = ["tune", "--agents", "sh_add", "--episodes", "2", "--episode-seconds", "0.5"]
    assert main([*argv, "--refine-rounds", "0", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert set(doc["gains"]) == {"sh_add"}
    assert doc["seeds"] == [1000, 1001]
    assert doc["scores"]["sh_add"]["candidates"] == 8
    from agents.registry import tuned_gains

    assert tuned_gains(out)["sh_add"]["alpha"] == doc["gains"]["sh_add"]["alpha"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--agents", "passive"], "no gains to tune"),
        (["--agents", "skyhok"], "unknown agent"),
        (["--seed", "0"], "tuning seeds must lie"),
    ],
)
def test_tune_errors(tmp_path: Path, capsys, argv: list[str], message: str) -> None:
    out = tmp_path / "g.json"
    assert main(["tune", *argv, "--out", str(out)]) == 2
    assert message in _err_line(capsys)
    assert not out.exists()


def test_help_lists_every_agent_of_the_registry(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The --agents help is the registry's list, read when the parser is built."""
    from agents.registry import AGENTS

    monkeypatch.setitem(AGENTS, "a_new_law", AGENTS["skyhook"])
    with pytest.raises(SystemExit) as info:
        main(["evaluate", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    listed = text[text.index("comma-separated laws of the registry (") :].split(")", 1)[0]
    names = [n.strip() for n in listed.split("(", 1)[1].split(",")]
    assert names == list(AGENTS)
    assert "a_new_law" in names and "preview_lqr_kf" in names


def test_cli_objectives_flag(tmp_path: Path) -> None:
    out = tmp_path / "e"
    code = main(["evaluate", "--agents", "skyhook", "--episodes", "2", "--episode-seconds", "0.5",
                 "--objectives", "--out", str(out), "--no-plots", "--no-progress"])  # fmt: skip
    assert code == 0
    text = (out / "objectives.md").read_text()
    assert "| passive |" in text and "| skyhook |" in text
    assert all(
        math.isfinite(float(v))
        for v in next(csv.DictReader((out / "objectives.csv").open())).values()
        if v[:1].isdigit()
    )


def test_cli_evaluate_road_file(tmp_path: Path, measured_csv: Path, capsys) -> None:
    out = tmp_path / "res"
    argv = ["evaluate", "--agents", "skyhook", "--road-file", str(measured_csv)]
    argv += ["--speed-kmh", "50", "--speed-kmh", "30", "--episodes", "2"]
    argv += ["--episode-seconds", "0.5", "--out", str(out), "--no-progress", "--no-plots"]
    assert main(argv) == 0
    assert "### Measured road scan.csv, 30 km/h" in capsys.readouterr().out
    doc = json.loads((out / "results.json").read_text())
    assert [(c["road_class"], c["speed_kmh"]) for c in doc["conditions"]] == [
        (str(measured_csv), 50.0),
        (str(measured_csv), 30.0),
    ]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--road-class", "C"], "give either --road-file or --road-class/--conditions"),
        (["--conditions", "C:70"], "give either --road-file or --road-class/--conditions"),
    ],
)
def test_cli_road_file_errors(tmp_path: Path, measured_csv: Path, capsys, extra, message) -> None:
    out = tmp_path / "res"
    argv = ["evaluate", "--agents", "skyhook", "--road-file", str(measured_csv), *extra]
    assert main([*argv, "--episodes", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err
    assert not out.exists()


@pytest.mark.parametrize(
    "path, message",
    [
        ("no/such/road.crg", "road_file must be an existing road file"),
        ("road.txt", "--road-file must end in .crg, .csv or .npz"),
    ],
)
def test_cli_bad_road_files(tmp_path: Path, capsys, path: str, message: str) -> None:
    out = tmp_path / "res"
    argv = ["evaluate", "--agents", "skyhook", "--road-file", path, "--episodes", "2"]
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err
    assert not out.exists()


@pytest.mark.integration
def test_cli_writes_the_oracle_actions_and_they_replay(tmp_path: Path, capsys) -> None:
    out = tmp_path / "res"
    argv = ["evaluate", "--agents", "lqr,oracle", "--episodes", "2", "--seed", str(TEST_ROAD)]
    argv += ["--episode-seconds", "2", "--oracle-maxiter", "15", "--conditions", "C:70,D:50"]
    assert main([*argv, "--no-progress", "--out", str(out)]) == 0
    assert "gap closed" in capsys.readouterr().out
    names = {p.name for p in out.iterdir()}
    assert {"oracle_actions.npz", "reward_per_step.png"} <= names
    doc = json.loads((out / "results.json").read_text())
    with open(out / "episodes.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["agent"] == "oracle"]
    with np.load(out / "oracle_actions.npz") as z:
        arrays = {k: z[k] for k in z.files}
    assert sorted(arrays) == sorted(
        episode_key(c, v, s)
        for c, v in (("C", 70.0), ("D", 50.0))
        for s in (TEST_ROAD, TEST_ROAD + 1)
    )
    assert "C70_24601" in arrays
    for row in rows:
        key = f"{row['road_class']}{row['speed_kmh']}_{row['seed']}"
        actions = arrays[key]
        assert actions.shape == (200, 4) and np.all(np.abs(actions) <= 1.0)
        env = gym.make(
            "RoadRide-v0",
            road_class=row["road_class"],
            speed_kmh=float(row["speed_kmh"]),
            episode_seconds=2.0,
        )
        env.reset(seed=int(row["seed"]))
        rewards = []
        for a in actions:
            _, r, term, trunc, _ = env.step(a)
            rewards.append(r)
            if term or trunc:
                break
        assert np.mean(rewards) == pytest.approx(float(row["mean_reward"]), rel=1e-6)
    for cond in doc["conditions"]:
        from agents.active_limit import active_bound_reward
        from roadenv.envs.config import make_config

        cfg = make_config(road_class=cond["road_class"], speed_kmh=cond["speed_kmh"],
                          episode_seconds=2.0)  # fmt: skip
        want = active_bound_reward(cond["road_class"], cond["speed_kmh"], cfg)
        assert cond["active_bound_reward"] == pytest.approx(want, rel=1e-12)
        assert cond["oracle"]["warm_start"] == "lqr" and cond["oracle"]["maxiter"] == 15
        assert len(cond["oracle"]["seconds"]) == 2 and cond["oracle"]["seconds_per_road"] > 0
        gaps = {a: v["gap_closed"] for a, v in cond["agents"].items()}
        assert gaps["passive"] == 0.0 and gaps["oracle"] == 1.0 and 0.0 < gaps["lqr"] < 1.0


def test_cli_bad_oracle_warm_start_fails_before_work(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    argv = ["evaluate", "--agents", "oracle", "--oracle-warm-start", "nobody", "--episodes", "1"]
    assert main([*argv, "--seed", str(TEST_ROAD), "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "unknown agent 'nobody'" in err and not out.exists()
