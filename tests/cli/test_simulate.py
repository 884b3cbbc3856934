"""``roadenv simulate``: files written, metrics, one-line errors with nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from roadenv.cli.main import main
from roadenv.comfort import vdv, weighted_rms
from roadenv.road.generate import generate_profile
from roadenv.road.io import load_road, save_profile
from roadenv.vehicle.params import VehicleParams
from roadenv.vehicle.simulate import ride_metrics, simulate


@pytest.fixture(scope="module")
def road_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("road") / "road.npz"
    save_profile(path, generate_profile(3, "C", 70.0, 4.0, 500.0))
    return path


def test_simulate_writes_response_and_metrics(road_file: Path, tmp_path: Path, capsys) -> None:
    out, js = tmp_path / "resp.npz", tmp_path / "metrics.json"
    code = main(
        ["simulate", "--road", str(road_file), "--damping", "2300,2300,2400,2400",
         "--out", str(out), "--json", str(js)]
    )  # fmt: skip
    assert code == 0 and "wrote" in capsys.readouterr().out
    profile = load_road(road_file)
    n = profile.n_samples
    with np.load(out) as z:
        assert z["t"].shape == z["body_acc"].shape == z["pitch"].shape == z["roll"].shape == (n,)
        assert z["tire_force"].shape == z["deflection"].shape == (4, n)
        ref = simulate(profile, VehicleParams().passive_damping)
        np.testing.assert_array_equal(z["t"], profile.t)
        for name in ("body_acc", "pitch", "roll", "tire_force", "deflection"):
            np.testing.assert_array_equal(z[name], getattr(ref, name), err_msg=name)
        assert np.abs(z["roll"]).max() > 0 and np.abs(z["tire_force"]).max() > 100.0
    metrics = json.loads(js.read_text())
    expected = ride_metrics(ref)
    for key in ("body_acc_rms", "body_acc_weighted_rms", "vdv", "pitch_rms", "roll_rms"):
        assert metrics[key] == pytest.approx(expected[key], rel=1e-12)
    for key in ("tire_force_rms", "deflection_rms"):
        assert len(metrics[key]) == 4
        np.testing.assert_allclose(metrics[key], expected[key], rtol=1e-12)
    # the RMS values are those of the written signals (no --skip: the whole record)
    with np.load(out) as z:
        for key, name in (("tire_force_rms", "tire_force"), ("deflection_rms", "deflection")):
            rms = np.sqrt(np.mean(z[name] ** 2, axis=1))
            np.testing.assert_allclose(metrics[key], rms, rtol=1e-9)
        assert metrics["body_acc_rms"] == pytest.approx(np.sqrt(np.mean(z["body_acc"] ** 2)))
        assert metrics["pitch_rms"] == pytest.approx(np.sqrt(np.mean(z["pitch"] ** 2)))
        assert metrics["roll_rms"] == pytest.approx(np.sqrt(np.mean(z["roll"] ** 2)))
        fs = 1.0 / (z["t"][1] - z["t"][0])
        assert metrics["body_acc_weighted_rms"] == pytest.approx(
            weighted_rms(z["body_acc"], fs, kind="k"), rel=1e-9
        )
        assert metrics["vdv"] == pytest.approx(vdv(z["body_acc"], fs, kind="k"), rel=1e-9)
        assert metrics["body_acc_weighted_rms"] < metrics["body_acc_rms"]  # Wk < 1 below 4 Hz
    assert metrics["damping"] == [2300.0, 2300.0, 2400.0, 2400.0]
    assert not list(tmp_path.glob(".*tmp*"))  # no temporary left behind


def test_simulate_measured_profile_needs_speed(tmp_path: Path) -> None:
    x = np.arange(0.0, 60.0, 0.05)
    z = 0.005 * np.sin(2 * np.pi * x / 7.0)
    csv = tmp_path / "measured.csv"
    np.savetxt(csv, np.column_stack([x, z, -z]), delimiter=",", header="x,z_left,z_right",
               comments="")  # fmt: skip
    out = tmp_path / "resp.npz"
    assert main(["simulate", "--road", str(csv), "--damping", "2000", "--out", str(out)]) == 2
    assert not out.exists()
    args = ["simulate", "--road", str(csv), "--damping", "2000", "--speed-kmh", "36"]
    assert main([*args, "--tyre", "unilateral", "--out", str(out)]) == 0
    with np.load(out) as r:
        assert np.abs(r["roll"]).max() > 0  # left against right: roll
        assert np.abs(r["body_acc"][200:]).max() < 1e-6 * np.abs(r["roll"]).max() + 1e-9


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"--damping": "-5"}, "damping"),
        ({"--damping": "1,2,3"}, "damping"),
        ({"--damping": "soft"}, "damping"),
        ({"--damping": "nan"}, "damping"),
        ({"--out": "resp.txt"}, "--out"),
        ({"--json": "m.txt"}, "--json"),
        ({"--road": "missing.npz"}, "no such road file"),
        ({"--road": "road.txt"}, "path must end"),
        ({"--skip": "-1"}, "skip"),
        ({"--skip": "100"}, "skip"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(
    road_file: Path, tmp_path: Path, capsys, change: dict[str, str], message: str
) -> None:
    opts = {"--road": str(road_file), "--damping": "2000", "--out": "resp.npz",
            "--json": "m.json"}  # fmt: skip
    opts.update(change)
    for key in ("--out", "--json", "--road"):
        if not Path(opts[key]).is_absolute():
            opts[key] = str(tmp_path / opts[key])
    argv = ["simulate"] + [item for kv in opts.items() for item in kv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err and err.startswith("roadenv simulate: error")
    assert list(tmp_path.iterdir()) == []


def test_bad_road_content_is_rejected(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,FL,FR,RL,RR\n0,0,0,0,0,0\n0.1,1,nan,0,0,0\n0.2,2,0,0,0,0\n")
    out = tmp_path / "r.npz"
    assert main(["simulate", "--road", str(bad), "--damping", "1000", "--out", str(out)]) == 2
    bad.write_text("t,x,FL,FR,RL,RR\n0,0,0,0,0,0\n0.2,1,0,0,0,0\n0.1,2,0,0,0,0\n")
    assert main(["simulate", "--road", str(bad), "--damping", "1000", "--out", str(out)]) == 2
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x,FL,FR,RL\n0,0,0,0,0\n0.1,1,0,0,0\n", "RR"),
        ("x,z_left\n0,0\n0.05,0\n", "z_right"),
        ("t,x,FL,FR,RL,RR\n0,0,0,0,0,0\n0.1,1,inf,0,0,0\n0.2,2,0,0,0,0\n", "infinite"),
        ("t,x,FL,FR,RL,RR\n0,0,0,0,0,0\n0.2,1,0,0,0,0\n0.1,2,0,0,0,0\n", "increasing"),
    ],
)
def test_bad_road_file_is_one_line_naming_the_problem(
    tmp_path: Path, capsys, text: str, message: str
) -> None:
    road = tmp_path / "bad.csv"
    road.write_text(text)
    out, js = tmp_path / "r.npz", tmp_path / "m.json"
    argv = ["simulate", "--road", str(road), "--damping", "1000", "--speed-kmh", "36"]
    assert main([*argv, "--out", str(out), "--json", str(js)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("roadenv simulate: error") and message in err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]


def test_simulate_a_rig_input_without_x(road_file: Path, tmp_path: Path) -> None:
    """A four-poster rig CSV (t, FL, FR, RL, RR): the same response as the profile it plays."""
    profile = load_road(road_file)
    rig = tmp_path / "rig.csv"
    data = np.column_stack([profile.t, *profile.heights])
    np.savetxt(rig, data, delimiter=",", header="t,FL,FR,RL,RR", comments="", fmt="%.17g")
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    assert main(["simulate", "--road", str(road_file), "--damping", "2000", "--out", str(a)]) == 0
    assert main(["simulate", "--road", str(rig), "--damping", "2000", "--out", str(b)]) == 0
    with np.load(a) as za, np.load(b) as zb:
        for name in za.files:
            np.testing.assert_array_equal(za[name], zb[name], err_msg=name)


def test_simulate_an_opencrg_road(tmp_path: Path, capsys) -> None:
    """--road FILE.crg --speed-kmh V: the response over the road the file was written from."""
    from roadenv.road import generate_road
    from roadenv.road.crg import save_crg

    road = generate_road(5, road_class="C", length_m=120.0, dx=0.05)
    crg = save_crg(tmp_path / "r.crg", road)
    out = tmp_path / "resp.npz"
    assert main(["simulate", "--road", str(crg), "--damping", "2300,2300,2400,2400",
                 "--speed-kmh", "54", "--out", str(out)]) == 0  # fmt: skip
    assert "wrote" in capsys.readouterr().out
    ref = simulate(road.time_series(15.0), VehicleParams().passive_damping)
    with np.load(out) as z:
        np.testing.assert_array_equal(z["t"], ref.t)
        assert z["t"][1] == pytest.approx(0.05 / 15.0)  # fs = V / dx
        # the tracks read back to ~1e-15 m and the car is linear: the same response to
        # round-off (measured: 6e-14 of the largest tyre force)
        for name in ("body_acc", "pitch", "roll", "tire_force", "deflection"):
            scale = np.abs(getattr(ref, name)).max()
            np.testing.assert_allclose(z[name], getattr(ref, name), rtol=0, atol=1e-12 * scale)


def test_simulate_bad_opencrg_input_is_one_line_nothing_written(tmp_path: Path, capsys) -> None:
    from roadenv.road import generate_road
    from roadenv.road.crg import save_crg

    good = save_crg(tmp_path / "good.crg", generate_road(0, length_m=100.0))
    bad = tmp_path / "bad.crg"
    bad.write_bytes(good.read_bytes()[:-500])  # truncated
    runs = [
        (["--road", str(bad), "--speed-kmh", "50"], "bad.crg: not a valid OpenCRG file"),
        (["--road", str(good)], "needs speed_kmh"),
        (["--road", str(good), "--speed-kmh", "50", "--lateral-offset", "0.2"], "outside"),
        (["--road", str(tmp_path / "none.crg"), "--speed-kmh", "50"], "no such road file"),
    ]
    for args, message in runs:
        out, js = tmp_path / "r.npz", tmp_path / "m.json"
        argv = ["simulate", *args, "--damping", "2000", "--out", str(out), "--json", str(js)]
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("roadenv simulate: error") and message in err
        assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.crg", "good.crg"]
    npz = tmp_path / "p.npz"
    save_profile(npz, generate_profile(0, "C", 50.0, 1.0, 200.0))
    argv = ["simulate", "--road", str(npz), "--damping", "2000", "--lateral-offset", "0.1"]
    assert main([*argv, "--out", str(tmp_path / "r.npz")]) == 2
    assert "lateral_offset applies to a .crg" in capsys.readouterr().err
