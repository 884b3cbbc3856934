"""Road files: round trips and every bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from roadenv.road import WHEELS, FourWheelRoad, generate_profile
from roadenv.road.io import load_four_wheel_road, load_road, save_profile
from roadenv.road.rig import RigInput


@pytest.fixture(scope="module")
def profile():
    return generate_profile(0, "C", 70.0, 1.0, 500.0)


def test_npz_round_trip(tmp_path: Path, profile) -> None:
    path = save_profile(tmp_path / "r.npz", profile)
    with np.load(path) as npz:
        assert {
            "t",
            "x",
            "FL",
            "FR",
            "RL",
            "RR",
            "target_n",
            "target_psd",
            "target_coherence",
        } <= set(npz.files)
    back = load_road(path)
    np.testing.assert_array_equal(back.t, profile.t)
    np.testing.assert_array_equal(back.x, profile.x)
    np.testing.assert_array_equal(back.heights, profile.heights)
    np.testing.assert_array_equal(back.target_psd, profile.target_psd)
    np.testing.assert_array_equal(back.target_coherence, profile.target_coherence)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.npz"]  # no temp file left


def test_csv_round_trip(tmp_path: Path, profile) -> None:
    path = save_profile(tmp_path / "r.csv", profile)
    assert path.read_text().splitlines()[0] == "t,x,FL,FR,RL,RR"
    back = load_road(path)
    np.testing.assert_allclose(back.t, profile.t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(back.heights, profile.heights, rtol=1e-9, atol=1e-15)
    assert back.target_n is None
    road = load_four_wheel_road(path)
    assert not road.periodic
    np.testing.assert_allclose(road.left, profile.heights[0], rtol=1e-9, atol=1e-15)


def test_measured_csv_resampled_to_a_grid(tmp_path: Path) -> None:
    """dx given: the two tracks are interpolated linearly at x0 + k dx (exact for lines)."""
    x = 3.0 + np.arange(101) * 0.1
    rows = "\n".join(f"{a:.1f},{0.01 * a:.4f},{-0.02 * a:.4f}" for a in x)
    road = load_four_wheel_road(_measured(tmp_path, "x,z_left,z_right\n" + rows + "\n"), dx=0.25)
    assert road.dx == 0.25 and road.x0 == 3.0 and road.n_samples == 41
    np.testing.assert_allclose(road.left, 0.01 * road.x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(road.right, -0.02 * road.x, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="dx = 20 m must be at most"):
        load_four_wheel_road(tmp_path / "measured.csv", dx=20.0)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_rig_input_has_no_x(tmp_path: Path, profile, suffix: str) -> None:
    """t,FL,FR,RL,RR without x: a RigInput with exactly those signals."""
    path = tmp_path / f"rig{suffix}"
    if suffix == ".csv":
        data = np.column_stack([profile.t, *profile.heights])
        np.savetxt(path, data, delimiter=",", header="t,FL,FR,RL,RR", comments="", fmt="%.17g")
    else:
        np.savez(path, t=profile.t, **{w: profile.heights[i] for i, w in enumerate(WHEELS)})
    rig = load_road(path, speed_kmh=50.0)  # a speed is not needed, and not used
    assert isinstance(rig, RigInput) and not hasattr(rig, "x")
    np.testing.assert_array_equal(rig.t, profile.t)
    np.testing.assert_array_equal(rig.heights, profile.heights)
    assert rig.fs == pytest.approx(500.0) and rig.n_samples == profile.n_samples
    np.testing.assert_array_equal(rig.wheel("RL"), profile.heights[2])
    assert rig.duration == pytest.approx(profile.duration)
    with pytest.raises(ValueError, match="rig input.*no distance x"):
        load_four_wheel_road(path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("t,FL,FR,RL\n0,0,0,0\n1,0,0,0\n", "missing column.*RR"),
        ("t,FL,FR,RL,RR\n0,0,0,0,0\n0,0,0,0,0\n", "t must be strictly increasing"),
        ("t,FL,FR,RL,RR\n0,0,0,0,0\n1,0,nan,0,0\n", "FR holds NaN"),
    ],
)
def test_bad_rig_input(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        load_road(_measured(tmp_path, text))
    with pytest.raises(ValueError, match="heights must have shape"):
        RigInput(np.arange(3.0), np.zeros((3, 3)))


def _measured(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "measured.csv"
    p.write_text(text)
    return p


def test_measured_csv(tmp_path: Path) -> None:
    x = np.arange(2000) * 0.05
    zl, zr = 0.01 * np.sin(x), 0.01 * np.cos(x)
    rows = "\n".join(f"{a:.6f},{b:.9f},{c:.9f}" for a, b, c in zip(x, zl, zr, strict=True))
    path = _measured(tmp_path, "# measured profile\nx,z_left,z_right\n" + rows + "\n")
    road = load_four_wheel_road(path)
    assert isinstance(road, FourWheelRoad) and not road.periodic
    assert road.dx == pytest.approx(0.05)
    np.testing.assert_allclose(road.left, zl, atol=1e-9)
    prof = load_road(path, speed_kmh=36.0, wheelbase=3.0)  # 10 m/s, fs = V/dx = 200 Hz
    assert prof.fs == pytest.approx(200.0)
    assert prof.x[0] == pytest.approx(3.0)
    np.testing.assert_allclose(prof.heights[0], np.interp(prof.x, x, zl), atol=1e-9)
    np.testing.assert_allclose(prof.heights[2], np.interp(prof.x - 3.0, x, zl), atol=1e-9)
    with pytest.raises(ValueError, match="speed_kmh"):
        load_road(path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("x,z_left\n0,0\n1,0\n", "missing column.*z_right"),
        ("t,x,FL,FR,RL\n0,0,0,0,0\n1,1,0,0,0\n", "missing column.*RR"),
        ("a,b,c\n0,0,0\n1,0,0\n", "must have columns"),
        ("0,0,0\n1,0,0\n", "header"),
        ("x,z_left,z_right\n0,0,0\n0.1,nan,0\n0.2,0,0\n", "NaN"),
        ("x,z_left,z_right\n0,0,0\n0.1,inf,0\n0.2,0,0\n", "NaN or infinite"),
        ("x,z_left,z_right\n0,0,0\n0.2,0,0\n0.1,0,0\n", "x must be strictly increasing"),
        ("x,z_left,z_right\n0,0,0\n0.1,0,0\n0.3,0,0\n", "uniformly spaced"),
        ("t,x,FL,FR,RL,RR\n0,0,0,0,0,0\n0,1,0,0,0,0\n", "t must be strictly increasing"),
        ("", "empty"),
    ],
)
def test_bad_csv(tmp_path: Path, text: str, match: str) -> None:
    path = _measured(tmp_path, text)
    with pytest.raises(ValueError, match=match):
        load_road(path, speed_kmh=50.0)


def test_bad_npz(tmp_path: Path) -> None:
    p = tmp_path / "bad.npz"
    np.savez(p, t=np.arange(3.0), x=np.arange(3.0), FL=np.zeros(3))
    with pytest.raises(ValueError, match="missing array.*FR, RL, RR"):
        load_road(p)
    q = tmp_path / "nan.npz"
    z = np.zeros(3)
    np.savez(q, t=np.arange(3.0), x=np.arange(3.0), FL=z, FR=z, RL=z, RR=np.array([0, np.nan, 0]))
    with pytest.raises(ValueError, match="RR holds NaN"):
        load_road(q)
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="npz"):
        load_road(tmp_path / "junk.npz")


def test_bad_paths(tmp_path: Path, profile) -> None:
    with pytest.raises(ValueError, match=r"path must end in \.npz or \.csv"):
        save_profile(tmp_path / "r.txt", profile)
    with pytest.raises(ValueError, match=r"path must end in \.npz, \.csv or \.crg"):
        load_road(tmp_path / "r.json")
    with pytest.raises(ValueError, match=r"cannot be written as \.crg.*save_crg"):
        save_profile(tmp_path / "r.crg", profile)
    with pytest.raises(FileNotFoundError):
        load_road(tmp_path / "absent.npz")
    with pytest.raises(ValueError, match="profile"):
        save_profile(tmp_path / "r.npz", "not a profile")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="speed_kmh"):
        load_road(tmp_path / "absent.npz", speed_kmh=-3.0)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_failed_write_leaves_old_file_and_no_temporary(
    tmp_path: Path, profile, monkeypatch: pytest.MonkeyPatch, suffix: str
) -> None:
    """A writer that fails half-way: the previous file is untouched, no temporary is left."""
    import roadenv.road.io as road_io

    target = tmp_path / f"r{suffix}"
    target.write_bytes(b"previous content")

    def half_write(fh, *args, **kwargs) -> None:
        fh.write(b"half" if "b" in getattr(fh, "mode", "") else "half")
        raise OSError("disk full")

    monkeypatch.setattr(road_io.np, "savez", half_write)
    monkeypatch.setattr(road_io.np, "savetxt", half_write)
    with pytest.raises(OSError, match="disk full"):
        save_profile(target, profile)
    assert target.read_bytes() == b"previous content"
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]
