"""ISO 2631-1 weighting: analog response, digital design and ride metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from roadenv import comfort
from roadenv.comfort import iso2631

# ISO 2631-1:1997 check values |Wk| (domain facts, section 3).
CHECK_WK = {1.0: 0.482, 2.0: 0.531, 4.0: 0.967, 6.3: 1.054, 16.0: 0.768}

# ISO 2631-1:1997 one-third-octave table of the principal weightings (factor x 1000) at
# the nominal band frequencies. The Wd entry at 10 Hz (printed 212) is left out: the
# Annex A formula gives 201.7 there and the printed value is a known misprint.
NOMINAL = [0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5,
           3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0,
           80.0, 100.0, 125.0, 160.0, 200.0, 250.0, 315.0, 400.0]  # fmt: skip
TABLE_WK = [31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631, 804,
            967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132, 88.7,
            54.0, 28.5, 15.2, 7.90, 3.98, 1.95]  # fmt: skip
TABLE_WD = [62.4, 97.3, 158, 243, 365, 530, 713, 853, 944, 992, 1011, 1008, 968, 890, 776,
            642, 512, 409, 323, 253, None, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1,
            14.1, 8.63, 4.55, 2.43, 1.26, 0.64, 0.31]  # fmt: skip

FS_LIST = [1000.0, 400.0, 200.0, 100.0]


def _half_last_digit(v: float) -> float:
    """Half a unit of the last printed digit: 3 significant figures, 2 decimals below 1."""
    return 0.5 * 10.0 ** (math.floor(math.log10(v)) - 2) if v >= 1.0 else 0.005


# ----------------------------------------------------------------------------- analog


@pytest.mark.parametrize("f, expected", sorted(CHECK_WK.items()))
def test_wk_check_values(f: float, expected: float) -> None:
    got = abs(comfort.weighting_response(f, "k"))
    assert got == pytest.approx(expected, rel=0.005)


@pytest.mark.parametrize("kind, table", [("k", TABLE_WK), ("d", TABLE_WD)])
def test_iso_table_values(kind: str, table: list[float | None]) -> None:
    got = 1000.0 * np.abs(comfort.weighting_response(NOMINAL, kind))
    for f, g, t in zip(NOMINAL, got, table, strict=True):
        if t is None:
            continue
        tol = max(0.005 * t, _half_last_digit(t) + 1e-9)
        assert abs(g - t) <= tol, f"{kind} at {f} Hz: {g:.4g} vs table {t}"


def _factor_formula(f: np.ndarray, p: comfort.WeightingParameters) -> np.ndarray:
    """The domain-facts formulas written out factor by factor (normalised forms)."""
    s = 2j * np.pi * f
    w = [2 * np.pi * x if x is not None else None for x in (p.f1, p.f2, p.f3, p.f4, p.f5, p.f6)]
    w1, w2, w3, w4, w5, w6 = w
    hh = s**2 / (s**2 + w1 * s / p.q1 + w1**2)
    hl = w2**2 / (s**2 + w2 * s / p.q2 + w2**2)
    ht = (1 + s / w3) / (1 + s / (p.q4 * w4) + (s / w4) ** 2)
    h = hh * hl * ht
    if p.has_upward_step:
        h *= (w5 / w6) ** 2 * (1 + s / (p.q5 * w5) + (s / w5) ** 2)
        h /= 1 + s / (p.q6 * w6) + (s / w6) ** 2
    return h


@pytest.mark.parametrize("kind", ["k", "d"])
def test_response_equals_factor_formulas(kind: str) -> None:
    f = np.geomspace(0.01, 1000.0, 300)
    got = comfort.weighting_response(f, kind)
    want = _factor_formula(f, comfort.weighting_parameters(kind))
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_response_limits() -> None:
    assert comfort.weighting_response(0.0, "k") == 0.0  # high-pass: zero gain at DC
    # Wk plateau between the band limits and the transition: the step's DC gain (f5/f6)^2.
    assert abs(comfort.weighting_response(1.0, "k")) == pytest.approx((2.37 / 3.35) ** 2, rel=0.04)
    assert comfort.weighting_response([[1.0, 2.0]], "d").shape == (1, 2)


def test_parameters_are_frozen() -> None:
    with pytest.raises(AttributeError):
        comfort.WK.f1 = 0.5  # type: ignore[misc]
    assert comfort.WK.has_upward_step and not comfort.WD.has_upward_step


# ---------------------------------------------------------------------------- digital


def _digital_gain(kind: str, fs: float, f: np.ndarray) -> np.ndarray:
    _, h = signal.sosfreqz(comfort.weighting_sos(kind, fs), worN=f, fs=fs)
    return np.abs(h)


@pytest.mark.parametrize(
    "kind, fs",
    [(k, fs) for k in "kd" for fs in FS_LIST + [250.0, 1e4]] + [("d", 16.0)],
)
def test_digital_is_prewarped_bilinear_section_by_section(kind: str, fs: float) -> None:
    """H_d(e^{j w T}) = prod_i H_i(j W_i) with W_i = w_i tan(w T/2) / tan(w_i T/2)."""
    f = np.geomspace(0.1, 0.49 * fs, 400)  # sosfreqz loses digits below ~1e-4 fs
    _, hd = signal.sosfreqz(comfort.weighting_sos(kind, fs), worN=f, fs=fs)
    want = np.ones_like(f, dtype=complex)
    for sec in iso2631._analog_sections(comfort.weighting_parameters(kind)):
        if sec.name == "lowpass" and sec.f_char > comfort.LOWPASS_MAX_FRACTION * fs:
            continue
        fw = sec.f_char * np.tan(np.pi * f / fs) / np.tan(np.pi * sec.f_char / fs)
        s = 2j * np.pi * fw
        want *= np.polyval(sec.b, s) / np.polyval(sec.a, s)
    np.testing.assert_allclose(hd, want, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("kind", ["k", "d"])
@pytest.mark.parametrize("fs", FS_LIST)
def test_digital_matches_analog_within_2_percent_to_0p075_fs(kind: str, fs: float) -> None:
    f = np.geomspace(0.5, 0.075 * fs, 400)
    ratio = _digital_gain(kind, fs, f) / np.abs(comfort.weighting_response(f, kind))
    assert np.max(np.abs(ratio - 1.0)) <= 0.02


@pytest.mark.parametrize("fs", FS_LIST)
def test_digital_wk_at_check_frequencies(fs: float) -> None:
    """Check values within 1 % up to 0.08 fs, within 3 % above (16 Hz at fs = 100 Hz)."""
    f = np.array(sorted(CHECK_WK))
    ratio = _digital_gain("k", fs, f) / np.abs(comfort.weighting_response(f, "k"))
    tol = np.where(f <= 0.08 * fs, 0.01, 0.03)
    assert np.all(np.abs(ratio - 1.0) <= tol)


def test_env_rate_wk_within_2_percent_to_15_hz() -> None:
    f = np.geomspace(0.5, 15.0, 300)
    ratio = _digital_gain("k", 100.0, f) / np.abs(comfort.weighting_response(f, "k"))
    assert np.max(np.abs(ratio - 1.0)) <= 0.02


@pytest.mark.parametrize("kind", ["k", "d"])
def test_minimum_rate_accuracy_up_to_f4(kind: str) -> None:
    fs = comfort.min_sampling_rate(kind)
    f4 = comfort.weighting_parameters(kind).f4
    f = np.geomspace(0.5, f4, 300)
    ratio = _digital_gain(kind, fs, f) / np.abs(comfort.weighting_response(f, kind))
    assert np.max(np.abs(ratio - 1.0)) <= 0.01


def test_minimum_rate_is_enforced() -> None:
    assert comfort.min_sampling_rate("k") == 100.0
    assert comfort.min_sampling_rate("d") == 16.0
    comfort.weighting_sos("k", 100.0)
    comfort.weighting_sos("d", 16.0)
    with pytest.raises(ValueError, match=r"^fs must be >= 100 Hz"):
        comfort.weighting_sos("k", 99.0)
    with pytest.raises(ValueError, match=r"^fs must be >= 16 Hz"):
        comfort.weighting_sos("d", 15.9)


def test_lowpass_omission_rule() -> None:
    # f2 = 100 Hz is realised iff f2 <= 0.4 fs, i.e. fs >= 250 Hz.
    assert comfort.weighting_sos("k", 249.0).shape == (3, 6)
    assert comfort.weighting_sos("k", 250.0).shape == (4, 6)
    assert comfort.weighting_sos("d", 200.0).shape == (2, 6)
    assert comfort.weighting_sos("d", 1000.0).shape == (3, 6)
    # The omitted factor is the Butterworth low-pass 1/sqrt(1 + (f/f2)^4): its gain is
    # >= 0.9992 below 20 Hz and >= 0.970 below 50 Hz (the Nyquist frequency at 100 Hz).
    secs = iso2631._analog_sections(comfort.WK)
    (lowpass,) = [sec for sec in secs if sec.name == "lowpass"]
    for f_hi, bound in ((20.0, 0.9992), (50.0, 0.970)):
        s = 2j * np.pi * np.linspace(0.0, f_hi, 500)
        gain = np.abs(np.polyval(lowpass.b, s) / np.polyval(lowpass.a, s))
        assert gain.min() >= bound
        np.testing.assert_allclose(gain, 1.0 / np.sqrt(1.0 + (s.imag / (2 * np.pi * 100)) ** 4))


@pytest.mark.parametrize("kind", ["k", "d"])
@pytest.mark.parametrize("fs", FS_LIST)
def test_sos_format_and_stability(kind: str, fs: float) -> None:
    sos = comfort.weighting_sos(kind, fs)
    assert sos.dtype == np.float64 and sos.shape[1] == 6 and sos.flags.c_contiguous
    assert np.all(sos[:, 3] == 1.0)
    _, p, _ = signal.sos2zpk(sos)
    assert np.all(np.abs(p) < 1.0)


def test_design_is_cached_and_copies_are_independent() -> None:
    iso2631._design.cache_clear()
    a = comfort.weighting_sos("k", 100.0)
    a[:] = 0.0
    b = comfort.weighting_sos("k", 100.0)
    info = iso2631._design.cache_info()
    assert info.misses == 1 and info.hits == 1
    assert np.all(b[:, 3] == 1.0)


# ---------------------------------------------------------------------------- metrics


@pytest.mark.parametrize("fs", [100.0, 1000.0])
def test_sine_weighted_rms(fs: float) -> None:
    amp, f0 = 2.0, 4.0
    t = np.arange(int(120 * fs)) / fs
    x = amp * np.sin(2 * np.pi * f0 * t)
    want = amp / math.sqrt(2.0) * abs(comfort.weighting_response(f0, "k"))
    assert comfort.weighted_rms(x, fs, "k") == pytest.approx(want, rel=0.01)


@pytest.mark.parametrize("fs, f0, cycles", [(100.0, 4.0, 37), (1000.0, 6.3, 63), (50.0, 1.0, 9)])
def test_vdv_of_weighted_sine_closed_form(fs: float, f0: float, cycles: int) -> None:
    amp = 1.7
    n = round(cycles * fs / f0)
    t = np.arange(n) / fs
    a_w = amp * np.sin(2 * np.pi * f0 * t)
    duration = n / fs
    want = (3.0 * duration / 8.0) ** 0.25 * amp  # integral of sin^4 over full cycles = 3T/8
    assert comfort.vdv_of_weighted(a_w, fs) == pytest.approx(want, rel=1e-12)


def test_vdv_is_not_divided_by_duration() -> None:
    fs = 100.0
    a_w = np.sin(2 * np.pi * 4.0 * np.arange(1000) / fs)
    one = comfort.vdv_of_weighted(a_w, fs)
    two = comfort.vdv_of_weighted(np.tile(a_w, 2), fs)
    assert two / one == pytest.approx(2.0**0.25, rel=1e-12)


def test_vdv_weights_then_integrates() -> None:
    rng = np.random.default_rng(3)
    x = rng.standard_normal((2, 2000))
    want = comfort.vdv_of_weighted(comfort.weighted_acceleration(x, 100.0), 100.0)
    np.testing.assert_allclose(comfort.vdv(x, 100.0), want, rtol=1e-14)


def test_running_rms_of_sine_is_constant() -> None:
    fs, amp = 100.0, 0.8
    a_w = amp * np.sin(2 * np.pi * 4.0 * np.arange(1000) / fs)  # 4 full cycles per 1 s
    r = comfort.running_rms(a_w, fs, tau=1.0)
    assert r.shape == (1000 - 100 + 1,)
    np.testing.assert_allclose(r, amp / math.sqrt(2.0), rtol=1e-10)


def test_running_rms_of_burst() -> None:
    fs = 100.0
    a_w = np.zeros(1000)
    a_w[300:400] = 2.0  # a 1 s rectangular burst
    r = comfort.running_rms(a_w, fs)
    assert r.max() == pytest.approx(2.0, rel=1e-12)
    assert np.sqrt(np.mean(a_w**2)) == pytest.approx(2.0 / math.sqrt(10.0))


@pytest.mark.parametrize("fs", [100.0, 1000.0])
def test_mtvv_of_constant_sine_equals_rms(fs: float) -> None:
    t = np.arange(int(60 * fs)) / fs
    x = 1.5 * np.sin(2 * np.pi * 4.0 * t)
    assert comfort.mtvv(x, fs) == pytest.approx(comfort.weighted_rms(x, fs), rel=0.01)


def test_mtvv_of_shock_exceeds_rms() -> None:
    fs = 100.0
    x = np.zeros(3000)
    x[1500:1520] = 5.0
    assert comfort.mtvv(x, fs) / comfort.weighted_rms(x, fs) > 1.5


def test_crest_factor() -> None:
    fs = 100.0
    t = np.arange(int(120 * fs)) / fs
    ramp = np.clip(t / 10.0, 0.0, 1.0)  # slow start: no filter transient overshoot
    x = ramp * np.sin(2 * np.pi * 4.0 * t)
    assert comfort.crest_factor(x, fs) == pytest.approx(math.sqrt(2.0), rel=0.03)
    a_w = comfort.weighted_acceleration(x, fs)
    want = np.max(np.abs(a_w)) / np.sqrt(np.mean(a_w**2))
    assert comfort.crest_factor(x, fs) == pytest.approx(want, rel=1e-14)
    assert math.isnan(comfort.crest_factor(np.zeros(500), fs))


def test_axis_handling() -> None:
    rng = np.random.default_rng(4)
    x = rng.standard_normal((3, 1500))
    by_row = comfort.weighted_rms(x, 100.0, axis=-1)
    by_col = comfort.weighted_rms(x.T, 100.0, axis=0)
    assert by_row.shape == (3,)
    np.testing.assert_allclose(by_row, by_col, rtol=1e-14)
    np.testing.assert_allclose(comfort.mtvv(x.T, 100.0, axis=0), comfort.mtvv(x, 100.0))
    assert isinstance(comfort.weighted_rms(x[0], 100.0), float)


# ------------------------------------------------------------------------- comfort bands


@pytest.mark.parametrize(
    "value, labels",
    [
        (0.0, ("not uncomfortable",)),
        (0.3149, ("not uncomfortable",)),
        (0.315, ("a little uncomfortable",)),
        (0.55, ("a little uncomfortable", "fairly uncomfortable")),
        (0.7, ("fairly uncomfortable",)),
        (0.9, ("fairly uncomfortable", "uncomfortable")),
        (1.1, ("uncomfortable",)),
        (1.3, ("uncomfortable", "very uncomfortable")),
        (2.2, ("very uncomfortable", "extremely uncomfortable")),
        (3.0, ("extremely uncomfortable",)),
    ],
)
def test_comfort_bands(value: float, labels: tuple[str, ...]) -> None:
    assert comfort.comfort_bands(value) == labels
    assert comfort.comfort_band(value) == " / ".join(labels)


def test_comfort_metrics() -> None:
    rng = np.random.default_rng(5)
    fs = 100.0
    x = 0.8 * rng.standard_normal(3000)
    m = comfort.comfort_metrics(x, fs, "k")
    assert set(m) == {
        "kind", "fs", "duration", "rms", "weighted_rms", "vdv", "mtvv", "crest_factor", "comfort"
    }  # fmt: skip
    assert m["duration"] == pytest.approx(30.0)
    assert m["rms"] == pytest.approx(np.sqrt(np.mean(x**2)), rel=1e-14)
    assert m["weighted_rms"] == pytest.approx(comfort.weighted_rms(x, fs), rel=1e-14)
    assert m["vdv"] == pytest.approx(comfort.vdv(x, fs), rel=1e-14)
    assert m["mtvv"] == pytest.approx(comfort.mtvv(x, fs), rel=1e-14)
    assert m["crest_factor"] == pytest.approx(comfort.crest_factor(x, fs), rel=1e-14)
    assert m["comfort"] == comfort.comfort_band(m["weighted_rms"])
    short = comfort.RideComfort.from_acceleration(x[:50], fs)
    assert math.isnan(short.mtvv)
    with pytest.raises(AttributeError):
        short.vdv = 0.0  # type: ignore[misc]


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("fs", [0.0, -100.0, float("nan"), float("inf"), "fast"])
def test_bad_fs(fs: object) -> None:
    x = np.zeros(200)
    with pytest.raises(ValueError, match=r"^fs "):
        comfort.weighted_acceleration(x, fs)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^fs "):
        comfort.weighting_sos("k", fs)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^fs "):
        comfort.vdv_of_weighted(x, fs)  # type: ignore[arg-type]


def test_nan_in_acc() -> None:
    x = np.zeros(200)
    x[17] = np.nan
    for fn in (comfort.weighted_acceleration, comfort.weighted_rms, comfort.vdv, comfort.mtvv,
               comfort.crest_factor, comfort.comfort_metrics):  # fmt: skip
        with pytest.raises(ValueError, match=r"^acc must be finite"):
            fn(x, 100.0)
    with pytest.raises(ValueError, match=r"^a_w must be finite"):
        comfort.vdv_of_weighted(x, 100.0)


def test_unknown_kind() -> None:
    with pytest.raises(ValueError, match=r"^kind must be one of k, d"):
        comfort.weighting_response(1.0, "w")
    with pytest.raises(ValueError, match=r"^kind "):
        comfort.weighting_sos("Wk", 100.0)
    with pytest.raises(ValueError, match=r"^kind "):
        comfort.weighted_rms(np.zeros(200), 100.0, kind="x")


def test_other_bad_input() -> None:
    with pytest.raises(ValueError, match=r"^f must be >= 0"):
        comfort.weighting_response(-1.0)
    with pytest.raises(ValueError, match=r"^axis "):
        comfort.weighted_rms(np.zeros((2, 200)), 100.0, axis=2)
    with pytest.raises(ValueError, match=r"^acc must have at least one dimension"):
        comfort.weighted_rms(1.0, 100.0)
    with pytest.raises(ValueError, match=r"^a_w must have at least round\(tau \* fs\) = 100"):
        comfort.mtvv(np.zeros(99), 100.0)
    with pytest.raises(ValueError, match=r"^tau "):
        comfort.running_rms(np.zeros(99), 100.0, tau=-1.0)
    with pytest.raises(ValueError, match=r"^a_w_rms "):
        comfort.comfort_band(-0.1)
    with pytest.raises(ValueError, match=r"^acc must be 1-D"):
        comfort.comfort_metrics(np.zeros((2, 200)), 100.0)
