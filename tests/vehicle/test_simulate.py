"""roadenv.vehicle.simulate: driving a FourWheelProfile, validation, ride metrics."""

from __future__ import annotations

import types

import numpy as np
import pytest

from roadenv.comfort import weighting_response
from roadenv.road.profile import FourWheelProfile
from roadenv.vehicle import core, model
from roadenv.vehicle.params import ModelOptions, VehicleParams
from roadenv.vehicle.simulate import (
    Response,
    check_damping,
    equilibrium_state,
    ride_metrics,
    simulate,
)

P = VehicleParams()
PATTERN_HEAVE = np.array([1.0, 1.0, 1.0, 1.0])
PATTERN_ROLL = np.array([1.0, -1.0, 1.0, -1.0])


def sine_profile(
    freq: float, pattern: np.ndarray, amp: float = 0.01, duration: float = 12.0,
    fs: float = 1000.0,
) -> FourWheelProfile:  # fmt: skip
    """A profile of heights amp * pattern_i * sin(2 pi f t) [m] (x = 70 km/h * t)."""
    t = np.arange(int(round(duration * fs)) + 1) / fs
    heights = amp * pattern[:, None] * np.sin(2 * np.pi * freq * t)[None, :]
    return FourWheelProfile(t, t * 70.0 / 3.6, heights)


def _phasor(t: np.ndarray, y: np.ndarray, freq: float) -> complex:
    w = 2 * np.pi * freq
    basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(coef[0] - 1j * coef[1])


def test_simulate_series_equals_stepping_advance_one_bitwise() -> None:
    rng = np.random.default_rng(1)
    n = 500
    t = np.cumsum(rng.uniform(0.5e-3, 2e-3, n))  # non-uniform steps too
    road = np.ascontiguousarray(rng.normal(0, 0.01, (n, 4)))
    c_cmd = np.ascontiguousarray(rng.uniform(P.c_min, P.c_max, (n, 4)))
    o = core.pack_options(ModelOptions(tyre="unilateral", bump_stops=True, damper_lag=0.01))
    prow = core.param_row(P)
    x1, x2 = np.zeros(14), np.zeros(14)
    c1, c2 = P.passive_damping.copy(), P.passive_damping.copy()
    out1, out2 = np.empty((n, core.N_OUT)), np.empty((n, core.N_OUT))
    states = np.empty((n, 14))
    core.simulate_series(x1, c1, prow, o, c_cmd, road, t, out1, states)
    core.outputs(x2, c2, prow, o, road[0].copy(), out2[0])
    assert np.array_equal(states[0], x2)
    for k in range(n - 1):
        stages = np.ascontiguousarray([road[k], 0.5 * (road[k] + road[k + 1]), road[k + 1]])
        core.advance_one(x2, c2, prow, o, c_cmd[k].copy(), stages, t[k + 1] - t[k], 1, out2[k + 1])
        assert np.array_equal(states[k + 1], x2)
    assert np.array_equal(out1, out2) and np.array_equal(x1, x2) and np.array_equal(c1, c2)


@pytest.mark.parametrize(("freq", "pattern"), [(1.2, "heave"), (4.0, "heave"), (10.5, "roll")])
def test_simulated_sine_response_matches_transfer_function(freq: float, pattern: str) -> None:
    pat = PATTERN_HEAVE if pattern == "heave" else PATTERN_ROLL
    resp = simulate(sine_profile(freq, pat), P.passive_damping)
    ss = model.state_space(P)
    h = ss.frequency_response(np.array([freq]))[0] @ (-0.01j * pat)  # sin = Re(-j e^{jwt})
    names = list(ss.output_names)
    sel = resp.t >= 8.0
    sim = {
        "heave_acc": resp.body_acc,
        "roll": resp.roll,
        "tyre_force_FL": resp.tire_force[0],
        "deflection_RR": resp.deflection[3],
    }
    for name, y in sim.items():
        ref = h[names.index(name)]
        if abs(ref) < 1e-12:  # roll under heave, heave under roll: zero by symmetry
            assert np.abs(y[sel]).max() < 1e-12
            continue
        # fs = 1 kHz file: road mid-step by linear interpolation, error ~ (w h)^2 / 8
        assert abs(_phasor(resp.t[sel], y[sel], freq) / ref - 1.0) < 5e-3, name


def test_coarse_profile_is_refined_to_max_step() -> None:
    prof = sine_profile(3.0, PATTERN_HEAVE, fs=50.0, duration=4.0)  # 20 ms > 5 ms
    resp = simulate(prof, 2000.0)
    # The same road at 4x the rate (linear interpolation is exact on it) gives the same car.
    tf = np.linspace(0.0, 4.0, 4 * 200 + 1)
    fine = FourWheelProfile(
        tf, tf * 70 / 3.6, np.stack([np.interp(tf, prof.t, h) for h in prof.heights])
    )
    ref = simulate(fine, 2000.0)
    np.testing.assert_allclose(resp.body_acc, ref.body_acc[::4], rtol=0, atol=1e-12)
    np.testing.assert_allclose(resp.pitch, ref.pitch[::4], rtol=0, atol=1e-15)
    assert resp.t.size == prof.t.size and np.array_equal(resp.t, prof.t)
    np.testing.assert_allclose(resp.damper_energy, ref.damper_energy[::4], rtol=1e-12)


def test_response_layout_and_read_only() -> None:
    prof = sine_profile(2.0, PATTERN_ROLL, duration=2.0)
    resp = simulate(prof, [2300, 2300, 2400, 2400])
    n = prof.t.size
    for name in ("t", "body_acc", "pitch", "roll", "damper_energy"):
        assert getattr(resp, name).shape == (n,)
    for name in ("tire_force", "deflection", "damper_force", "road", "corner_acc"):
        assert getattr(resp, name).shape == (4, n)
        assert not getattr(resp, name).flags.writeable
    assert resp.state.shape == (n, 14) and resp.tyre_force is resp.tire_force
    np.testing.assert_array_equal(resp.road, prof.heights)
    with pytest.raises(ValueError):
        resp.body_acc[0] = 1.0
    # The response is the core's: tyre force = k_t (z_road - z_u) with z_u from the state.
    np.testing.assert_allclose(
        resp.tire_force, P.tyre_stiffness[:, None] * (resp.road - resp.state[:, 3:7].T), atol=1e-9
    )


def test_equilibrium_start_on_a_raised_road_stays_at_rest() -> None:
    t = np.arange(2001) / 1000.0
    heights = np.array([0.05, 0.04, -0.02, 0.01])[:, None] * np.ones_like(t)  # warped, fixed
    prof = FourWheelProfile(t, t * 10.0, heights)
    resp = simulate(prof, P.passive_damping)
    assert np.abs(resp.body_acc).max() < 1e-12 and np.abs(resp.state[:, 7:]).max() < 1e-12
    x = equilibrium_state(P, heights[:, 0])
    dx = np.empty(14)
    core.derivative(x, core.param_row(P), P.passive_damping, heights[:, 0],
                    core.pack_options(ModelOptions()), dx)  # fmt: skip
    assert np.abs(dx).max() < 1e-12
    # From the zero state the same road is a step: the car moves.
    moved = simulate(prof, P.passive_damping, start="zero")
    assert np.abs(moved.body_acc).max() > 1.0


@pytest.mark.parametrize(
    "bad", [np.nan, -1.0, [1.0, 2.0, 3.0], [1, 2, 3, np.inf], "soft", [[1, 2], [3, 4]]]
)
def test_bad_damping_is_rejected_before_work(bad) -> None:
    with pytest.raises(ValueError, match="damping"):
        check_damping(bad)
    with pytest.raises(ValueError, match="damping"):
        simulate(sine_profile(1.0, PATTERN_HEAVE, duration=1.0), bad)


def test_scalar_damping_means_four_equal_values() -> None:
    np.testing.assert_array_equal(check_damping(1500), [1500.0] * 4)


@pytest.mark.parametrize(
    ("t", "heights", "message"),
    [
        (np.array([0.0, 0.1, 0.1, 0.2]), np.zeros((4, 4)), "strictly increasing"),
        (np.array([0.0, 0.2, 0.1, 0.3]), np.zeros((4, 4)), "strictly increasing"),
        (np.arange(4.0), np.array([[0, np.nan, 0, 0]] * 4), "NaN or infinite"),
        (np.arange(4.0), np.array([[0, 0, np.inf, 0]] * 4), "NaN or infinite"),
        (np.arange(4.0), np.zeros((3, 4)), r"shape \(4, 4\)"),
    ],
)
def test_bad_road_is_rejected_before_work(t, heights, message) -> None:
    road = types.SimpleNamespace(t=t, heights=heights)  # FourWheelProfile would refuse it
    with pytest.raises(ValueError, match=message):
        simulate(road, 2000.0)


def test_ride_metrics_of_a_sine_equal_closed_forms() -> None:
    freq, amp = 4.0, 0.01
    resp = simulate(sine_profile(freq, PATTERN_HEAVE, amp=amp, duration=14.0), P.passive_damping)
    m = ride_metrics(resp, skip=8.0)
    h = model.state_space(P).frequency_response(np.array([freq]))[0] @ (amp * PATTERN_HEAVE)
    names = list(model.state_space(P).output_names)
    acc_rms = abs(h[names.index("heave_acc")]) / np.sqrt(2)
    assert m["body_acc_rms"] == pytest.approx(acc_rms, rel=5e-3)
    wk = abs(weighting_response(freq, "k"))  # 0.967 at 4 Hz (ISO 2631-1)
    assert m["body_acc_weighted_rms"] == pytest.approx(wk * acc_rms, rel=0.01)
    assert m["pitch_rms"] == pytest.approx(abs(h[names.index("pitch")]) / np.sqrt(2), rel=5e-3)
    assert m["roll_rms"] == 0.0  # symmetric input: exactly no roll
    ft = [abs(h[names.index(f"tyre_force_{c}")]) / np.sqrt(2) for c in ("FL", "FR", "RL", "RR")]
    np.testing.assert_allclose(m["tire_force_rms"], ft, rtol=5e-3)
    assert len(m["deflection_rms"]) == 4 and m["lift_off_fraction"] == [0.0] * 4
    # VDV of a sine: (integral a_w^4 dt)^(1/4) = a_w,rms (1.5 T)^(1/4)
    assert m["vdv"] == pytest.approx(m["body_acc_weighted_rms"] * (1.5 * m["duration"]) ** 0.25,
                                     rel=0.01)  # fmt: skip
    # Dissipated power equals the mean of c d'^2.
    power = np.mean(np.sum(resp.damping[:, None] * resp.deflection_rate**2, axis=0)[resp.t >= 8])
    assert m["damper_power"] == pytest.approx(power, rel=1e-3)


def test_ride_metrics_validation() -> None:
    resp = simulate(sine_profile(1.0, PATTERN_HEAVE, duration=1.0), 2000.0)
    with pytest.raises(ValueError, match="skip"):
        ride_metrics(resp, skip=5.0)
    with pytest.raises(ValueError, match="skip"):
        ride_metrics(resp, skip=-1.0)
    with pytest.raises(ValueError, match="Response"):
        ride_metrics("resp")  # type: ignore[arg-type]
    assert isinstance(resp, Response)
