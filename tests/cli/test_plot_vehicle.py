"""``roadenv plot-vehicle``: the figures written, a bad --out is one line and exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from roadenv.cli.main import main


def test_cli_plot_vehicle_bad_out_is_one_line(tmp_path: Path, capsys) -> None:
    f = tmp_path / "file.png"
    f.write_text("x")
    assert main(["plot-vehicle", "--out", str(f), "--duration", "30"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.slow
def test_cli_plot_vehicle_default(tmp_path: Path) -> None:
    assert main(["plot-vehicle", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "transmissibility.png").stat().st_size > 50_000
