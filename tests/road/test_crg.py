"""OpenCRG files: round trips in all four formats, hand-made surfaces, modifiers, bad files."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pyopencrg
import pytest

from roadenv.road import FourWheelRoad, generate_road
from roadenv.road.crg import CRG_FORMATS, save_crg
from roadenv.road.io import load_four_wheel_road, load_road

EPS = np.finfo(np.float64).eps
HALF = 0.805  # half of the default track 1.61 m


def _format_tol(fmt: str, z: np.ndarray) -> np.ndarray:
    """What a format keeps of a value z [m] (|z| < 1 m): the largest storage error.

    KDBI: float64 (exact); KRBI: float32 (2^-24 relative); LDFI: 19 characters, at
    least 14 significant digits; LRFI: 9 characters, 7 decimals or a 4-digit mantissa
    below 1 mm, at most 5e-8 m.
    """
    a = np.abs(z)
    return {"KDBI": 0.0 * a, "KRBI": 2.0**-24 * a, "LDFI": 5e-14 * a, "LRFI": 5e-8 + 0.0 * a}[fmt]


def _eval_tol(z: np.ndarray, k0: float = 0.0) -> np.ndarray:
    """Round-off of PyOpenCRG's bilinear evaluation at cross section k of a track z.

    u_k = u_0 + k du and 1/du are rounded, so the cell coordinate is k within
    2 (k + |u_0| / du) eps: the weight of the neighbouring cross section is that far
    from 0 or 1; a few more operations on values of size max|z|.
    """
    k = np.arange(z.size) + k0
    return 2 * k * EPS * np.max(np.abs(np.diff(z))) + 8 * EPS * np.max(np.abs(z))


def _write(
    path: Path,
    z: np.ndarray,
    u_inc: float,
    v: list[float] | np.ndarray,
    *,
    fmt: str = "KDBI",
    mods: dict | None = None,
    opts: dict | None = None,
    **kwargs,
) -> Path:
    """A hand-made OpenCRG file: grid z (nu, nv) at lateral positions v (right to left)."""
    road = pyopencrg.CrgRoad(z, u_inc=u_inc, v=v, **kwargs)
    road.mods = mods  # None: no $ROAD_CRG_MODS block (OpenCRG's default modifiers)
    for key, value in (opts or {}).items():
        road.set_option(key, value)
    road.save(path, fmt=fmt)
    return path


@pytest.fixture(scope="module")
def generated() -> FourWheelRoad:
    return generate_road(3, road_class="C", length_m=200.0, dx=0.05)


# --------------------------------------------------------------------------------------
# Round trips
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", CRG_FORMATS)
def test_generated_road_round_trip(tmp_path: Path, generated: FourWheelRoad, fmt: str) -> None:
    """Written and read back: the same periodic road, tracks to the format's precision."""
    path = save_crg(tmp_path / "r.crg", generated, fmt=fmt)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.crg"]  # no temporary left
    assert f"#:{fmt}" in path.read_bytes().decode("latin-1").split("$KD_DEFINITION")[1][:20]
    raw = pyopencrg.read(path)  # the library's own checks pass, without a warning
    assert raw.nv == 2 and raw.v.tolist() == [-HALF, HALF]
    assert raw.nu == generated.n_samples + 1  # periodic: the first cross section repeated
    assert raw.get_option("border_mode_u") == 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = load_four_wheel_road(path)
    assert back.periodic and back.rear_delay == "fourier"
    assert back.n_samples == generated.n_samples
    assert back.dx == generated.dx and back.x0 == generated.x0
    assert back.track == 1.61 and back.wheelbase == 2.97
    for mine, orig in ((back.left, generated.left), (back.right, generated.right)):
        err = np.abs(mine - orig)
        assert np.all(err <= _format_tol(fmt, orig) + _eval_tol(orig))
        if fmt != "KDBI":  # the rounding is really there: the tolerance is the format's
            assert err.max() > 0.1 * _format_tol(fmt, orig).max()


def test_measured_road_round_trip_keeps_start_and_is_not_periodic(tmp_path: Path) -> None:
    x = 12.5 + 0.02 * np.arange(700)
    left, right = 0.01 * np.sin(x), 0.004 * np.cos(3 * x)
    road = FourWheelRoad(left, right, 0.02, periodic=False, x0=12.5, wheelbase=2.5, track=1.5)
    path = save_crg(tmp_path / "m.crg", road)
    assert pyopencrg.read(path).get_option("border_mode_u") == 2  # OpenCRG's default
    back = load_four_wheel_road(path, wheelbase=2.5, track=1.5)
    assert not back.periodic and back.n_samples == 700 and back.x0 == 12.5
    assert np.all(np.abs(back.left - left) <= _eval_tol(left, 12.5 / 0.02))
    assert np.all(np.abs(back.right - right) <= _eval_tol(right, 12.5 / 0.02))


def test_header_comments_name_tracks_wheelbase_and_targets(
    tmp_path: Path, generated: FourWheelRoad
) -> None:
    path = save_crg(tmp_path / "r.crg", generated, comments=["my note", "two\nlines"])
    comments = pyopencrg.read(path).comments
    text = "\n".join(comments)
    assert "left wheel track at v = +0.805 m, right at v = -0.805 m" in text
    assert "wheelbase 2.97 m" in text and "my note" in comments and "lines" in comments
    rows = comments[comments.index("n [cycles/m]  Gd(n) [m^3]  coherence [-]") + 1 :]
    assert len(rows) >= 10
    n, gd, coh = (np.array(c) for c in zip(*[map(float, r.split()) for r in rows], strict=True))
    idx = np.searchsorted(generated.target_n, n * (1 - 1e-6))
    np.testing.assert_allclose(n, generated.target_n[idx], rtol=5e-6)  # 6 digits written
    np.testing.assert_allclose(gd, generated.target_psd[idx], rtol=5e-6)
    np.testing.assert_allclose(coh, generated.target_coherence[idx], rtol=5e-6)
    assert n[0] == pytest.approx(generated.target_n[0]) and n[-1] == pytest.approx(2.83, 1e-2)


# --------------------------------------------------------------------------------------
# Hand-made surfaces
# --------------------------------------------------------------------------------------
def _plane_grid(nu: int, du: float, v: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    u = du * np.arange(nu)
    return a + b * u[:, None] + c * v[None, :]


@pytest.mark.parametrize("fmt", CRG_FORMATS)
@pytest.mark.parametrize("offset", [0.0, 0.3])
def test_plane_gives_the_tracks_of_the_plane(tmp_path: Path, fmt: str, offset: float) -> None:
    """z = a + b u + c v, v grid every 0.5 m (the tracks between grid columns): exact."""
    v = np.linspace(-2.0, 2.0, 9)
    a, b, c = 0.02, 0.004, -0.01
    grid = _plane_grid(501, 0.1, v, a, b, c)
    path = _write(tmp_path / "p.crg", grid, 0.1, v, fmt=fmt, mods={})
    road = load_four_wheel_road(path, lateral_offset=offset)
    u = 0.1 * np.arange(501)
    assert road.dx == pytest.approx(0.1, abs=1e-15) and road.n_samples == 501
    tol = _format_tol(fmt, np.abs(grid).max()) + 64 * EPS * np.abs(grid).max()
    np.testing.assert_allclose(road.left, a + b * u + c * (HALF + offset), rtol=0, atol=tol)
    np.testing.assert_allclose(road.right, a + b * u + c * (-HALF + offset), rtol=0, atol=tol)


def test_plane_resampled_to_another_grid(tmp_path: Path) -> None:
    """dx = 0.25 m over cross sections every 0.1 m: u = k dx up to the last one <= 50 m."""
    v = np.linspace(-1.0, 1.0, 5)
    grid = _plane_grid(501, 0.1, v, 0.0, 0.01, 0.02)
    path = _write(tmp_path / "p.crg", grid, 0.1, v, mods={})
    road = load_four_wheel_road(path, dx=0.25)
    u = 0.25 * np.arange(201)
    assert road.dx == 0.25 and road.n_samples == 201 and not road.periodic
    np.testing.assert_allclose(road.left, 0.01 * u + 0.02 * HALF, rtol=0, atol=64 * EPS)
    np.testing.assert_allclose(road.right, 0.01 * u - 0.02 * HALF, rtol=0, atol=64 * EPS)


def test_linear_in_v_with_slope_and_banking(tmp_path: Path) -> None:
    """Grid c v, reference line slope s and banking beta: z = c v + s u + beta v."""
    v = np.array([-1.0, 0.0, 1.0])
    nu, du, c, s, beta = 301, 0.05, 0.03, 0.02, -0.01
    grid = np.broadcast_to(c * v, (nu, 3)).copy()
    path = _write(tmp_path / "b.crg", grid, du, v, mods={}, slope=s, banking=beta)
    road = load_four_wheel_road(path)
    u = du * np.arange(nu)
    np.testing.assert_allclose(road.left, (c + beta) * HALF + s * u, rtol=0, atol=1e-15)
    np.testing.assert_allclose(road.right, -(c + beta) * HALF + s * u, rtol=0, atol=1e-15)


# --------------------------------------------------------------------------------------
# Modifiers and options
# --------------------------------------------------------------------------------------
V5 = np.linspace(-1.0, 1.0, 5)  # 0.5 m apart: 0.805 m lies between columns
A, B, C = 0.03, 0.002, 0.01


def _plane_file(tmp_path: Path, mods: dict | None, **kwargs) -> Path:
    return _write(
        tmp_path / "m.crg", _plane_grid(201, 0.1, V5, A, B, C), 0.1, V5, mods=mods, **kwargs
    )


def test_default_modifiers_move_the_start_to_zero(tmp_path: Path) -> None:
    """No $ROAD_CRG_MODS block: OpenCRG puts the surface at (u_start, v = 0) at z = 0."""
    road = load_four_wheel_road(_plane_file(tmp_path, None))
    u = 0.1 * np.arange(201)
    np.testing.assert_allclose(road.left, B * u + C * HALF, rtol=0, atol=1e-15)
    np.testing.assert_allclose(road.right, B * u - C * HALF, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("mods", "left", "dx"),
    [
        ({"scale_z_grid": 2.0}, lambda x: 2 * (A + B * x + C * HALF), 0.1),
        ({"scale_length": 2.0}, lambda x: A + B * x / 2 + C * HALF, 0.2),
        ({"scale_width": 2.0}, lambda x: A + B * x + C * HALF / 2, 0.1),
        ({"refline_offset_z": 0.5}, lambda x: 0.5 + A + B * x + C * HALF, 0.1),
        ({"refpoint_u": 10.0, "refpoint_z": 1.0}, lambda x: 1.0 + B * (x - 10.0) + C * HALF, 0.1),
    ],
)
def test_modifiers_are_applied(tmp_path: Path, mods: dict, left, dx: float) -> None:
    road = load_four_wheel_road(_plane_file(tmp_path, mods))
    assert road.dx == pytest.approx(dx, rel=1e-15)
    np.testing.assert_allclose(road.left, left(road.x), rtol=0, atol=1e-14)


def test_nan_modifiers(tmp_path: Path) -> None:
    """grid_nan_mode 1 fills NaN with grid_nan_offset; 0 keeps them: an error on the track."""
    v = np.array([-HALF, 0.0, HALF])
    z = np.zeros((100, 3))
    z[40:45, 2] = np.nan  # the left track, 2.0 to 2.2 m
    path = _write(
        tmp_path / "n.crg", z, 0.05, v, mods={"grid_nan_mode": 1, "grid_nan_offset": 0.01}
    )
    road = load_four_wheel_road(path)
    expect = np.zeros(100)
    expect[40:45] = 0.01
    np.testing.assert_array_equal(road.left, expect)
    np.testing.assert_array_equal(road.right, 0.0)
    keep = _write(tmp_path / "k.crg", z, 0.05, v, mods={"grid_nan_mode": 0})
    with pytest.raises(ValueError, match=r"k\.crg.*NaN on the left track.*u = 2 m"):
        load_four_wheel_road(keep)


def test_smoothing_zone_option(tmp_path: Path) -> None:
    """border_smooth_ubeg = 2 m blends a 5 cm plateau up from the start elevation 0."""
    z = np.full((201, 2), 0.05)
    path = _write(
        tmp_path / "s.crg", z, 0.05, [-HALF, HALF], mods={}, opts={"border_smooth_ubeg": 2.0}
    )
    road = load_four_wheel_road(path)
    np.testing.assert_allclose(road.left, 0.05 * np.minimum(road.x / 2.0, 1.0), rtol=0, atol=1e-16)


def test_repeat_option_makes_a_periodic_road_when_the_grid_fits(tmp_path: Path) -> None:
    z = np.zeros((101, 2))
    z[:, 1] = np.sin(2 * np.pi * np.arange(101) / 100)  # closes: z[100] = z[0]
    path = _write(tmp_path / "p.crg", z, 0.1, [-HALF, HALF], mods={}, opts={"border_mode_u": 3})
    road = load_four_wheel_road(path)
    assert road.periodic and road.n_samples == 100 and road.period == pytest.approx(10.0)
    assert not load_four_wheel_road(path, dx=0.3).periodic  # 10 m is not a whole number of 0.3 m


# --------------------------------------------------------------------------------------
# Driving it, and bad files
# --------------------------------------------------------------------------------------
def test_load_road_drives_a_crg_at_a_speed(tmp_path: Path, generated: FourWheelRoad) -> None:
    path = save_crg(tmp_path / "r.crg", generated)
    prof = load_road(path, speed_kmh=36.0)
    ref = generated.time_series(10.0)
    assert prof.fs == pytest.approx(200.0) and prof.n_samples == ref.n_samples
    np.testing.assert_array_equal(prof.x, ref.x)
    tol = _eval_tol(generated.left).max() + _eval_tol(generated.right).max()
    np.testing.assert_allclose(prof.heights, ref.heights, rtol=0, atol=2 * tol)
    with pytest.raises(ValueError, match="needs speed_kmh"):
        load_road(path)


def _truncated(src: Path, dst: Path, keep: float) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * keep)])
    return dst


def _bad_files(tmp_path: Path, generated: FourWheelRoad) -> dict[str, tuple[Path, str]]:
    kdbi = save_crg(tmp_path / "ok_b.crg", generated, fmt="KDBI")
    ldfi = save_crg(tmp_path / "ok_t.crg", generated, fmt="LDFI")
    text = ldfi.read_bytes()
    head = tmp_path / "head.crg"
    head.write_bytes(text[: text.index(b"$$$$$$$$$$")])
    empty = tmp_path / "empty.crg"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.crg"
    junk.write_bytes(np.random.default_rng(0).bytes(600))
    nan_tail = np.zeros((50, 2))
    nan_tail[10:] = np.nan
    short = np.zeros((41, 2))  # 2 m: shorter than the wheelbase
    return {
        "empty": (empty, "not a readable OpenCRG file"),
        "junk": (junk, "not a readable OpenCRG file"),
        "binary truncated": (_truncated(kdbi, tmp_path / "tb.crg", 0.6), "truncated"),
        "text truncated": (_truncated(ldfi, tmp_path / "tt.crg", 0.6), "header u range"),
        "header only": (head, "at least 2 cross sections"),
        "all NaN": (_write(tmp_path / "an.crg", np.full((50, 2)  , np.nan), 0.05, [-HALF, HALF]), "cross sections"),
        "NaN tail": (_write(tmp_path / "nt.crg", nan_tail, 0.05, [-HALF, HALF]), "header u range"),
        "too short": (_write(tmp_path / "sh.crg", short, 0.05, [-HALF, HALF], mods={}), "too short for the wheelbase 2.97"),
        "too narrow": (_write(tmp_path / "na.crg", np.zeros((100, 2)), 0.05, [-0.5, 0.5], mods={}), "outside the road's lateral range"),
    }  # fmt: skip


def test_bad_files_are_one_line_errors_naming_file_and_problem(
    tmp_path: Path, generated: FourWheelRoad
) -> None:
    for what, (path, problem) in _bad_files(tmp_path, generated).items():
        with pytest.raises(ValueError) as info:
            load_four_wheel_road(path)
        msg = str(info.value)
        assert "\n" not in msg, what
        assert msg.startswith(str(path)), what
        assert problem in msg, (what, msg)
    with pytest.raises(FileNotFoundError, match="no such road file"):
        load_four_wheel_road(tmp_path / "absent.crg")


def test_bad_arguments(tmp_path: Path, generated: FourWheelRoad) -> None:
    path = save_crg(tmp_path / "r.crg", generated)
    for kwargs, match in (
        ({"dx": 0.0}, "dx"),
        ({"dx": 500.0}, "dx = 500 m must be at most"),
        ({"lateral_offset": float("nan")}, "lateral_offset"),
        ({"track": -1.0}, "track"),
        ({"wheelbase": -1.0}, "wheelbase"),
    ):
        with pytest.raises(ValueError, match=match):
            load_four_wheel_road(path, **kwargs)
    csv = tmp_path / "m.csv"
    csv.write_text("x,z_left,z_right\n0,0,0\n0.1,0,0\n")
    with pytest.raises(ValueError, match="lateral_offset applies to a .crg"):
        load_four_wheel_road(csv, lateral_offset=0.2)
    for kwargs, match, exc in (
        ({"path": tmp_path / "r.npz"}, "must end in .crg", ValueError),
        ({"road": "not a road"}, "FourWheelRoad", TypeError),
        ({"fmt": "XYZ"}, "fmt must be one of KRBI, KDBI, LRFI, LDFI", ValueError),
        ({"road": FourWheelRoad(np.zeros(9), np.zeros(9), 5e-4)}, "minimal increment", ValueError),
    ):
        args = {"path": tmp_path / "w.crg", "road": generated} | kwargs
        with pytest.raises(exc, match=match):
            save_crg(args.pop("path"), args.pop("road"), **args)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv", "r.crg"]


def test_failed_write_leaves_old_file_and_no_temporary(
    tmp_path: Path, generated: FourWheelRoad, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "r.crg"
    target.write_bytes(b"previous content")

    def half_write(self, path, fmt="KRBI") -> None:
        Path(path).write_bytes(b"half")
        raise OSError("disk full")

    monkeypatch.setattr(pyopencrg.CrgRoad, "save", half_write)
    with pytest.raises(OSError, match="disk full"):
        save_crg(target, generated)
    assert target.read_bytes() == b"previous content"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.crg"]


def test_check_warnings_are_one_warning(tmp_path: Path) -> None:
    """A u increment of 12.5 mm is not a multiple of OpenCRG's 1 mm: one warning, one line."""
    road = FourWheelRoad(np.zeros(400), np.zeros(400), 0.0125, periodic=False)
    path = save_crg(tmp_path / "w.crg", road)
    with pytest.warns(UserWarning) as record:
        load_four_wheel_road(path)
    assert len(record) == 1 and "\n" not in str(record[0].message)
    assert str(path) in str(record[0].message) and "multiple of 0.001" in str(record[0].message)


def test_missing_pyopencrg_names_the_extra(
    tmp_path: Path, generated: FourWheelRoad, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = save_crg(tmp_path / "r.crg", generated)
    monkeypatch.setitem(sys.modules, "pyopencrg", None)  # import fails
    with pytest.raises(ImportError, match=r"pip install 'roadenv\[crg\]'"):
        load_four_wheel_road(path)
    with pytest.raises(ImportError, match="PyOpenCRG"):
        save_crg(tmp_path / "s.crg", generated)
    assert not (tmp_path / "s.crg").exists()


def _with_value(src: Path, dst: Path, text: bytes) -> Path:
    """A copy of the text file ``src`` with its first data value replaced by ``text``."""
    data = src.read_bytes()
    start = data.index(b"\n", data.index(b"$$$$$$$$$$")) + 1
    width = data.index(b" ", start + 1) - start  # LRFI: 10 characters a value
    dst.write_bytes(data[:start] + text.rjust(width) + data[start + width :])
    return dst


def test_a_corrupted_value_is_one_line_without_library_warnings(
    tmp_path: Path, generated: FourWheelRoad
) -> None:
    """An infinite height (on which PyOpenCRG's evaluation warns, RuntimeWarning with
    lines of its source) is a one-line error, and nothing else is issued."""
    bad = _with_value(
        save_crg(tmp_path / "ok.crg", generated, fmt="LRFI"), tmp_path / "inf.crg", b"-inf"
    )
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        with pytest.raises(ValueError) as info:
            load_four_wheel_road(bad)
    assert [str(w.message) for w in record] == []
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(bad))
    assert "1 cross section(s) hold an infinite height (first at u = 0.000 m" in msg


def test_library_warnings_of_a_good_file_are_one_line_each(
    tmp_path: Path, generated: FourWheelRoad, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = save_crg(tmp_path / "r.crg", generated)
    apply_mods = pyopencrg.CrgRoad.apply_mods

    def noisy(self):  # a library warning over two lines, and a numpy one
        warnings.warn("reference point lies on a NaN area:\n  the elevation is used", stacklevel=2)
        np.array([1e308]) * 10.0
        return apply_mods(self)

    monkeypatch.setattr(pyopencrg.CrgRoad, "apply_mods", noisy)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        road = load_four_wheel_road(path)
    assert road.n_samples == generated.n_samples
    assert [str(w.message) for w in record] == [
        f"{path}: PyOpenCRG: reference point lies on a NaN area: the elevation is used"
    ]
