"""``roadenv table2``: the table printed and written, bad input is one line and exit 2."""

from __future__ import annotations

import json

import pytest

from roadenv.cli.main import main


def test_cli_table2_prints_and_writes_json(tmp_path, capsys) -> None:
    js = tmp_path / "t2.json"
    argv = ["table2", "--seeds", "2", "--duration", "8", "--skip", "2", "--json", str(js)]
    assert main([*argv, "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "| Ft_RR_rms |" in out and js.exists()
    assert json.loads(js.read_text())["config"]["seeds"] == 2


@pytest.mark.parametrize(
    "argv", [["--seeds", "1"], ["--json", "t.txt"], ["--skip", "-2"], ["--fs", "10"]]
)
def test_cli_table2_bad_input(tmp_path, capsys, argv) -> None:
    argv = [a if not a.endswith(".txt") else str(tmp_path / a) for a in argv]
    assert main(["table2", "--no-progress", "--duration", "8", *argv]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []
