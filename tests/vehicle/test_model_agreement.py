"""The linear state-space model and the numba core describe the same car (eqs. 21-23).

Closed-form checks: Jacobian, modal frequencies, free vibration, and steady-state
sinusoidal response against the transfer function at the environment's default
integration (h = 5 ms, two RK4 sub-steps per 10 ms interval).
"""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.vehicle import core, model
from roadenv.vehicle.params import ModelOptions, VehicleParams

from .helpers import drive, fit_phasor, sine_road, zero_crossing_frequency

P = VehicleParams()


def _numerical_jacobian(p: VehicleParams, damping: np.ndarray, x0: np.ndarray):
    """Central-difference Jacobians of core.derivative w.r.t. state (14x14) and road (14x4)."""
    prow = core.param_row(p)
    o = core.pack_options(ModelOptions())
    zr0 = np.zeros(4)

    def f(x: np.ndarray, zr: np.ndarray) -> np.ndarray:
        dx = np.empty(14)
        core.derivative(x, prow, damping, zr, o, dx)
        return dx

    step = 1e-3  # the linear model is exactly linear: any step works, roundoff decides
    jx = np.empty((14, 14))
    for j in range(14):
        e = np.zeros(14)
        e[j] = step
        jx[:, j] = (f(x0 + e, zr0) - f(x0 - e, zr0)) / (2 * step)
    ju = np.empty((14, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = step
        ju[:, j] = (f(x0, zr0 + e) - f(x0, zr0 - e)) / (2 * step)
    return jx, ju


@pytest.mark.parametrize("damping", ["passive", "random", "zero"])
def test_state_space_equals_jacobian_of_core(damping: str) -> None:
    rng = np.random.default_rng(3)
    c = {
        "passive": P.passive_damping,
        "random": rng.uniform(P.c_min, P.c_max, 4),
        "zero": np.zeros(4),
    }[damping]
    ss = model.state_space(P, damping=c)
    x0 = rng.normal(0.0, 0.01, 14)  # linear: the base point must not matter
    jx, ju = _numerical_jacobian(P, c, x0)
    for mat, jac in ((ss.A, jx), (ss.B, ju)):
        atol = 1e-12 * np.abs(mat).max(axis=1, keepdims=True)  # structural zeros
        assert np.all(np.abs(jac - mat) <= 1e-9 * np.abs(mat) + atol)

    # Same sparsity: the comparison is not passed by two matrices of zeros.
    # (A's left/right-symmetric couplings hold roundoff ~1e-13: not structural entries.)
    def pattern(a: np.ndarray) -> np.ndarray:
        return np.abs(a) > 1e-9 * np.abs(a).max()

    assert np.array_equal(pattern(jx), pattern(ss.A)) and pattern(ss.A).sum() >= 40
    assert np.array_equal(pattern(ju), pattern(ss.B)) and pattern(ss.B).sum() == 4


def test_natural_frequencies_agree_three_ways_and_lie_in_published_ranges() -> None:
    f, _ = model.natural_frequencies(P)
    m = model.mass_matrix(P)
    k = model.stiffness_matrix(P)
    f_eig = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real)) / (2 * np.pi)
    np.testing.assert_allclose(f, f_eig, rtol=1e-10)
    ev = np.linalg.eigvals(model.state_space(P, damping=np.zeros(4)).A)
    assert np.abs(ev.real).max() < 1e-9 * np.abs(ev).max()  # undamped: on the imaginary axis
    np.testing.assert_allclose(np.sort(ev.imag[ev.imag > 0]) / (2 * np.pi), f, rtol=1e-10)
    np.testing.assert_allclose(np.sort(-ev.imag[ev.imag < 0]) / (2 * np.pi), f, rtol=1e-10)
    body, wheel = f[:3], f[3:]
    assert np.all((body >= 1.1) & (body <= 1.6)), body  # heave, pitch, roll (domain facts 4)
    assert np.all((wheel >= 10.3) & (wheel <= 10.7)), wheel  # four wheel-hop modes


@pytest.mark.parametrize("mode", range(7))
def test_free_vibration_on_a_mode_shape_oscillates_at_its_frequency(mode: int) -> None:
    f, phi = model.natural_frequencies(P)
    m = model.mass_matrix(P)
    shape = phi[:, mode] / np.abs(phi[:, mode]).max()
    x0 = np.concatenate([0.01 * shape, np.zeros(7)])  # 1 cm at the largest DOF, at rest
    t, xs, _, _ = drive(x0, 1000, damping=np.zeros(4))  # 10 s, default integration
    eta = xs[:, :7] @ m @ phi  # modal coordinates (phi^T M phi = I)
    # Only the started mode moves.
    others = np.delete(eta, mode, axis=1)
    assert np.abs(others).max() < 1e-6 * np.abs(eta[:, mode]).max()
    # The modal coordinate and the largest physical DOF both oscillate at f_mode.
    dof = int(np.argmax(np.abs(shape)))
    for signal in (eta[:, mode], xs[:, dof]):
        f_sim = zero_crossing_frequency(t, signal)
        assert abs(f_sim / f[mode] - 1.0) < 0.005, (f_sim, f[mode])


# --- steady-state sinusoidal response ---------------------------------------------------
PATTERNS = {
    "heave": np.array([1.0, 1.0, 1.0, 1.0]),  # all four wheels in phase
    "roll": np.array([1.0, -1.0, 1.0, -1.0]),  # left + against right -
    "pitch": np.array([1.0, 1.0, -1.0, -1.0]),  # front against rear
}
FREQS = [0.5, 1.0, 1.3, 2.0, 3.5, 5.0, 8.0, 10.5, 12.0, 15.0, 20.0]  # [Hz]
CHANNELS = ["heave_acc", "pitch", "roll"] + [f"tyre_force_{c}" for c in "FL FR RL RR".split()]
CHANNELS += [f"deflection_{c}" for c in "FL FR RL RR".split()]
MAG_TOL = 0.01  # relative magnitude error
PHASE_TOL = 0.25  # [deg]; the lead's and our measurements stay below 0.05 deg


def _simulated_channels(xs: np.ndarray, outs: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [
            outs[:, core.OUT_HEAVE_ACC],
            xs[:, core.STATE_PITCH],
            xs[:, core.STATE_ROLL],
            outs[:, core.OUT_TYRE_FORCE : core.OUT_TYRE_FORCE + 4],
            outs[:, core.OUT_DEFLECTION : core.OUT_DEFLECTION + 4],
        ]
    )


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("freq", FREQS)
def test_sinusoidal_response_equals_transfer_function(pattern: str, freq: float) -> None:
    amp = 0.01  # [m]
    u = amp * PATTERNS[pattern]
    n_periods = max(2, int(np.ceil(2.0 * freq)))
    window = n_periods / freq  # integer number of periods [s]
    settle = 8.0  # slowest decay ~ 2.3 1/s: transients < 1e-8 after 8 s
    n = int(round((settle + window) / 0.01))
    t, xs, outs, _ = drive(np.zeros(14), n, road=sine_road(freq, PATTERNS[pattern], amp))
    sel = t > t[-1] - window - 1e-9
    y_sim = fit_phasor(t[sel], _simulated_channels(xs, outs)[sel], freq)
    ss = model.state_space(P)
    names = list(ss.output_names)
    h = ss.frequency_response(np.array([freq]))[0] @ u
    y_ref = h[[names.index(c) for c in CHANNELS]]
    # Channels that vanish by symmetry: roll under heave and pitch; heave and pitch under roll.
    zero = {"heave": ["roll"], "pitch": ["roll"], "roll": ["heave_acc", "pitch"]}[pattern]
    for i, ch in enumerate(CHANNELS):
        if ch in zero:
            assert abs(y_sim[i]) <= 1e-12 * abs(y_sim).max(), ch
            continue
        mag_err = abs(abs(y_sim[i]) / abs(y_ref[i]) - 1.0)
        phase_err = abs(np.degrees(np.angle(y_sim[i] / y_ref[i])))
        assert mag_err < MAG_TOL, (ch, mag_err)
        assert phase_err < PHASE_TOL, (ch, phase_err)


def test_heave_acceleration_error_is_tiny_at_default_integration() -> None:
    """The lead's figure: heave acceleration within 0.03 % of H(f) up to 20 Hz (here 0.05 %)."""
    ss = model.state_space(P, outputs=("heave_acc",))
    for freq in (1.0, 5.0, 10.5, 20.0):
        window = max(2, int(np.ceil(2.0 * freq))) / freq
        n = int(round((8.0 + window) / 0.01))
        t, _, outs, _ = drive(np.zeros(14), n, road=sine_road(freq, PATTERNS["heave"]))
        sel = t > t[-1] - window - 1e-9
        y = fit_phasor(t[sel], outs[sel, core.OUT_HEAVE_ACC], freq)
        h = ss.frequency_response(np.array([freq]))[0, 0] @ (0.01 * PATTERNS["heave"])
        assert abs(y / h - 1.0) < 5e-4, freq


def test_symmetric_left_right_input_gives_exactly_zero_roll() -> None:
    rng = np.random.default_rng(5)
    a = rng.normal(0, 0.01, 4)

    def road(t: np.ndarray) -> np.ndarray:  # left == right, front and rear different
        front = a[0] * np.sin(2 * np.pi * 1.7 * t) + a[1] * np.sin(2 * np.pi * 11.0 * t)
        rear = a[2] * np.sin(2 * np.pi * 2.9 * t) + a[3] * np.sin(2 * np.pi * 7.0 * t)
        return np.column_stack([front, front, rear, rear])

    x0 = np.zeros(14)
    x0[[0, 1, 7, 8]] = rng.normal(0, 0.01, 4)
    for options in (ModelOptions(), ModelOptions(tyre="unilateral", bump_stops=True)):
        _, xs, outs, _ = drive(x0, 300, road=road, options=options)
        assert np.abs(xs[:, [0, 1]]).max() > 1e-4  # the body does move
        assert np.abs(xs[:, [core.STATE_ROLL, core.STATE_ROLL_RATE]]).max() <= 1e-15
        assert np.abs(outs[:, core.OUT_ROLL_ACC]).max() <= 1e-15
