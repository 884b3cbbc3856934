"""``roadenv road`` and ``roadenv plot-road``: files written, bad input is one line and exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roadenv.cli.main import main
from roadenv.road.io import load_road


def test_road_writes_npz(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "road.npz"
    rc = main(["road", "--duration", "2", "--fs", "500", "--seed", "3", "--out", str(out)])
    assert rc == 0
    line = capsys.readouterr().out.strip()
    assert line.count("\n") == 0 and "RMS mm" in line and "FL" in line
    prof = load_road(out)
    assert prof.heights.shape == (4, 1000)
    assert prof.fs == pytest.approx(500.0)
    assert prof.speed == pytest.approx(70 / 3.6)
    assert 5e-3 < np.std(prof.heights[0]) < 30e-3  # class C, ~15 mm over the band


def test_road_csv_and_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "road.csv"
    rc = main(
        [
            "road",
            "--road-class",
            "A",
            "--coherence",
            "full",
            "--no-compensation",
            "--speed-kmh",
            "50",
            "--duration",
            "1",
            "--wheelbase",
            "2.5",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    prof = load_road(out)
    np.testing.assert_allclose(prof.heights[0], prof.heights[1], atol=1e-12)  # coh = 1
    assert np.std(prof.heights[0]) < 8e-3  # class A


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--speed-kmh", "-5"], "speed_kmh"),
        (["--duration", "0"], "duration"),
        (["--fs", "20"], "fs"),
        (["--wheelbase", "-1"], "wheelbase"),
        (["--track", "0"], "track"),
        (["--seed", "-1"], "seed"),
    ],
)
def test_road_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], match: str
) -> None:
    out = tmp_path / "road.npz"
    rc = main(["road", *args, "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("roadenv road: error: ")
    assert match in err
    assert list(tmp_path.iterdir()) == []


def test_road_bad_extension(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["road", "--out", str(tmp_path / "road.txt")])
    assert rc == 2
    assert "path must end in .npz or .csv" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_road_subprocess(tmp_path: Path) -> None:
    out = tmp_path / "r.npz"
    ok = subprocess.run(
        [sys.executable, "-m", "roadenv.cli.main", "road", "--duration", "1", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ok.returncode == 0, ok.stderr
    assert out.exists()
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "roadenv.cli.main",
            "road",
            "--fs",
            "10",
            "--out",
            str(tmp_path / "bad.npz"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
    assert not (tmp_path / "bad.npz").exists()


def test_plot_road(tmp_path: Path) -> None:
    """All figures are written as PNG (short signals to keep the test fast)."""
    from roadenv.plots.road_plots import write_road_figures

    paths = write_road_figures(tmp_path / "figs", seed=1, duration=60.0)
    assert len(paths) == 16
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    names = {p.name for p in paths}
    assert {
        "road_psd_compensation.png",
        "road_coherence_estimate.png",
        "road_fig08_psd_uncompensated.png",
        "road_fig11_psd_compensated.png",
    } <= names
    assert not [p for p in (tmp_path / "figs").iterdir() if p.name.startswith(".")]


def test_plot_road_bad_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["plot-road", "--out", str(f)]) == 2
    assert "directory" in capsys.readouterr().err
