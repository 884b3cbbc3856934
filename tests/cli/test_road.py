"""``roadenv road`` and ``roadenv plot-road``: files written, bad input is one line and exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roadenv.cli.main import main
from roadenv.road.io import load_road

EPS = np.finfo(np.float64).eps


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
    assert "path must end in .npz, .csv or .crg" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.integration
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


@pytest.mark.integration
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
    # one file for each of the paper's Figures 1-3, 5-8 and 10-15
    numbers = {int(n[len("road_fig") :][:2]) for n in names if n.startswith("road_fig")}
    assert {1, 2, 3, 5, 6, 7, 8, 10, 11, 12, 13, 14, 15} <= numbers
    assert not [p for p in (tmp_path / "figs").iterdir() if p.name.startswith(".")]


def test_plot_road_bad_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["plot-road", "--out", str(f)]) == 2
    assert "directory" in capsys.readouterr().err


def _road(tmp_path: Path, name: str, *args: str):
    out = tmp_path / name
    assert main(["road", *args, "--out", str(out)]) == 0
    return load_road(out), np.load(out)


def test_road_defaults_axes_and_targets(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Defaults: class C, 70 km/h, fs 1000 Hz, Ammon coherence for track 1.61 m, rear 2.97 m."""
    from roadenv.road.coherence import ammon_coherence
    from roadenv.road.iso8608 import RoadSpectrum

    prof, npz = _road(tmp_path, "d.npz", "--duration", "2", "--seed", "1")
    v = 70 / 3.6
    np.testing.assert_allclose(npz["t"], np.arange(2000) / 1000.0, rtol=0, atol=1e-12)
    # x is the front-axle distance: x = x0 + V t, starting at least one wheelbase in
    np.testing.assert_allclose(npz["x"], npz["x"][0] + v * npz["t"], rtol=0, atol=1e-9)
    assert 2.97 <= npz["x"][0] < 2.97 + v / 1000.0 + 1e-12
    n = npz["target_n"]
    assert n.min() >= 0.011 and n.max() <= 2.83 and n.size > 100
    spec = RoadSpectrum.from_class("C")
    np.testing.assert_allclose(npz["target_psd"], spec.spatial_psd(n), rtol=1e-12)
    np.testing.assert_allclose(npz["target_coherence"], ammon_coherence(n, "C", 1.61), rtol=1e-12)
    # rear wheels: the front track one wheelbase (2.97 m = 152.7 samples) later, within a sample
    from roadenv.road.estimate import delay_estimate

    for lead, lag in ((0, 2), (1, 3)):
        d = delay_estimate(prof.heights[lead], prof.heights[lag], 1e-3, max_lag=0.5)
        assert abs(d - 2.97 / v) < 1e-3


def test_road_class_track_and_coherence_options_reach_the_file(tmp_path: Path) -> None:
    from roadenv.road.coherence import ammon_coherence
    from roadenv.road.iso8608 import RoadSpectrum

    _, npz = _road(tmp_path, "e.npz", "--road-class", "E", "--track", "2.0", "--duration", "1")
    n = npz["target_n"]
    np.testing.assert_allclose(
        npz["target_psd"], RoadSpectrum.from_class("E").spatial_psd(n), rtol=1e-12
    )
    np.testing.assert_allclose(npz["target_coherence"], ammon_coherence(n, "E", 2.0), rtol=1e-12)
    prof, npz = _road(tmp_path, "none.npz", "--coherence", "none", "--duration", "30")
    np.testing.assert_array_equal(npz["target_coherence"], 0.0)
    assert abs(np.corrcoef(prof.heights[0], prof.heights[1])[0, 1]) < 0.3
    prof, npz = _road(tmp_path, "full.npz", "--coherence", "full", "--duration", "1")
    np.testing.assert_array_equal(npz["target_coherence"], 1.0)
    np.testing.assert_allclose(prof.heights[1], prof.heights[0], rtol=0, atol=1e-15)


def test_road_no_compensation_flag(tmp_path: Path) -> None:
    """--no-compensation: same left track, right track far below ISO at high wavenumbers.

    60 s at 70 km/h (1167 m), Welch segment 4096 samples, band 1 to 2.83 cycles/m,
    where coh^2 < 0.002 (class C, 1.61 m). Measured against ISO: compensated tracks
    within 0.06 dB, uncompensated FR and RR -34.1 dB.
    """
    from roadenv.road.estimate import band_psd_error_db, temporal_psd_welch
    from roadenv.road.iso8608 import RoadSpectrum

    args = ("--duration", "60", "--seed", "7")
    comp, _ = _road(tmp_path, "c.npz", *args)
    unc, _ = _road(tmp_path, "u.npz", *args, "--no-compensation")
    np.testing.assert_array_equal(comp.heights[[0, 2]], unc.heights[[0, 2]])  # left unchanged
    assert not np.allclose(comp.heights[1], unc.heights[1])
    spec, v = RoadSpectrum.from_class("C"), 70 / 3.6

    def err_db(z: np.ndarray) -> float:
        f, p = temporal_psd_welch(z, 1000.0, nperseg=4096)
        _, err = band_psd_error_db(
            f, p, lambda ff: spec.temporal_psd(ff, v), f_lo=1.0 * v, f_hi=2.83 * v
        )
        return float(err[0])

    for i in range(4):
        assert abs(err_db(comp.heights[i])) < 1.0, i
    assert abs(err_db(unc.heights[0])) < 1.0
    assert err_db(unc.heights[1]) < -20.0
    assert err_db(unc.heights[3]) < -20.0


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--road-class", "Z"], "--road-class: invalid choice: 'Z'"),
        (["--coherence", "isotropicish"], "--coherence: invalid choice"),
        (["--speed-kmh", "fast"], "--speed-kmh: invalid float value"),
        (["--fs", "1e"], "--fs: invalid float value"),
    ],
)
def test_road_usage_errors_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], match: str
) -> None:
    """An unknown class or a value that is not a number: one line, exit 2, nothing written."""
    with pytest.raises(SystemExit) as exc:
        main(["road", *args, "--out", str(tmp_path / "r.npz")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("roadenv road: error: ") and match in err
    assert list(tmp_path.iterdir()) == []


def test_missing_out_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["road"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "required: --out" in err


# --------------------------------------------------------------------------------------
# OpenCRG output and obstacles
# --------------------------------------------------------------------------------------
def test_road_writes_crg(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--out .crg: the spatial road of generate_road, tracks at +-track/2, targets in comments."""
    import pyopencrg

    from roadenv.road import generate_road
    from roadenv.road.io import load_four_wheel_road

    out = tmp_path / "r.crg"
    args = ["road", "--road-class", "D", "--length-m", "150", "--dx", "0.04", "--seed", "4"]
    assert main([*args, "--track", "1.5", "--out", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.count("\n") == 0 and "3750 samples every 0.04 m" in line and "KDBI" in line
    ref = generate_road(4, road_class="D", length_m=150.0, dx=0.04, track=1.5)
    back = load_four_wheel_road(out, track=1.5)
    assert back.periodic and back.n_samples == ref.n_samples == 3750 and back.dx == 0.04
    k = np.arange(ref.n_samples)
    for mine, orig in ((back.left, ref.left), (back.right, ref.right)):
        tol = 2 * k * EPS * np.abs(np.diff(orig)).max() + 8 * EPS * np.abs(orig).max()
        assert np.all(np.abs(mine - orig) <= tol)
    raw = pyopencrg.read(out)
    assert raw.v.tolist() == [-0.75, 0.75]
    text = " ".join(raw.comments)
    for part in (
        "class D",
        "Gd(n0) = 0.001024 m^3",
        "w = 2",
        "band 0.011 to 2.83 cycles/m",
        "Omega_p = 1.6 rad/m, p = 0.8",
        "B = 1.5 m",
        "with the frequency compensation",
        "seed 4",
    ):
        assert part in text, part
    kr = tmp_path / "k.crg"
    assert main(["road", "--length-m", "100", "--crg-format", "LRFI", "--out", str(kr)]) == 0
    assert b"#:LRFI" in kr.read_bytes()[:4000]


@pytest.mark.parametrize(
    ("out", "extra", "match"),
    [
        ("r.crg", ["--fs", "500"], "--fs applies to a time profile"),
        ("r.crg", ["--speed-kmh", "50", "--duration", "3"], "--speed-kmh, --duration apply"),
        ("r.npz", ["--dx", "0.1"], "--dx applies to a .crg road"),
        ("r.csv", ["--crg-format", "KRBI"], "--crg-format applies"),
        ("r.crg", ["--dx", "0.0005"], "minimal increment"),
        ("r.crg", ["--pothole", "10,0.03,0.3"], "--pothole must be"),
        ("r.crg", ["--bump", "990,0.03,20"], "must lie on the road"),
        ("r.npz", ["--hump", "500,0.05,3"], "must start where a wheel passes"),
        ("r.npz", ["--step", "20,0"], "height of a step must be non-zero"),
    ],
)
def test_road_bad_output_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], out: str, extra: list[str], match: str
) -> None:
    rc = main(["road", *extra, "--out", str(tmp_path / out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("roadenv road: error: ") and match in err
    assert list(tmp_path.iterdir()) == []


def test_road_obstacles_on_a_profile(tmp_path: Path) -> None:
    """Each wheel gets the obstacles' closed form: at x in front, at x - L behind."""
    from roadenv.road import generate_profile
    from roadenv.road.obstacles import Obstacle, obstacle_tracks

    out = tmp_path / "o.npz"
    args = ["--duration", "6", "--seed", "2", "--wheelbase", "2.6"]
    obs_args = ["--bump", "40,0.05,0.5,right", "--pothole", "60,0.03,0.4,left", "--step", "80,0.01"]
    assert main(["road", *args, *obs_args, "--out", str(out)]) == 0
    prof = load_road(out)
    ref = generate_profile(2, "C", 70.0, 6.0, 1000.0, wheelbase=2.6)
    obs = [
        Obstacle("bump", 40.0, 0.05, 0.5, "right"),
        Obstacle("pothole", 60.0, 0.03, 0.4, "left"),
        Obstacle("step", 80.0, 0.01, 0.0),
    ]
    added = prof.heights - ref.heights
    expect = np.concatenate([obstacle_tracks(ref.x, obs), obstacle_tracks(ref.x - 2.6, obs)])
    np.testing.assert_allclose(added, expect, rtol=0, atol=4 * EPS * 0.1)
    # the top of the bump lies within half a sample (9.7 mm) of a sample: 1 - cos(pi 9.7/500)
    assert added[1].max() == pytest.approx(0.05, rel=1.9e-3)
    assert added[0].min() == pytest.approx(-0.03, rel=1e-12)


def test_road_obstacles_on_a_crg(tmp_path: Path) -> None:
    from roadenv.road import generate_road
    from roadenv.road.io import load_four_wheel_road
    from roadenv.road.obstacles import Obstacle

    out = tmp_path / "o.crg"
    assert main(["road", "--length-m", "120", "--hump", "30,0.07,3.7", "--out", str(out)]) == 0
    back = load_four_wheel_road(out)
    ref = generate_road(0, road_class="C", length_m=120.0, dx=0.05)
    hump = Obstacle("hump", 30.0, 0.07, 3.7).profile(ref.x)
    for mine, orig in ((back.left, ref.left), (back.right, ref.right)):
        np.testing.assert_allclose(mine - orig, hump, rtol=0, atol=1e-15)


def test_road_takes_a_lower_case_class(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--road-class d`` is class D, as RoadRide-v0's ``road_class="d"``."""
    files = []
    for cls in ("d", "D"):
        out = tmp_path / f"road_{cls}.npz"
        assert main(["road", "--road-class", cls, "--duration", "1", "--out", str(out)]) == 0
        assert "class D," in capsys.readouterr().out
        files.append(load_road(out).heights)
    np.testing.assert_array_equal(files[0], files[1])
