"""``roadenv evaluate`` and ``roadenv tune``: outputs, condition forms, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from roadenv.cli.main import main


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
