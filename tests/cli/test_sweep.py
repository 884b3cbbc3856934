"""``roadenv sweep``: a bad spec is one line and exit 2, before any Ray instance starts
(the sweeps themselves: tests/sweep/)."""

from __future__ import annotations

from pathlib import Path

import pytest

from roadenv.cli.main import main
from tests.sweep.conftest import write_spec


def test_cli_bad_spec_is_one_line_exit_2_and_starts_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = write_spec(tmp_path / "s.toml", "seeds = [0]", tail='[grid]\n"env.reward.tyre" = []\n')
    out = tmp_path / "out"
    code = main(["sweep", str(spec), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("roadenv sweep: error: ")
    assert "'env.reward.tyre' is empty" in err
    assert not out.exists()  # nothing written, no Ray instance started
