"""Drive the 7-DOF car over a four-wheel road profile and compute its ride metrics.

:func:`simulate` takes a :class:`roadenv.road.profile.FourWheelProfile` (time t [s],
heights (4, N) [m] under FL, FR, RL, RR) and fixed damper coefficients, and integrates
the seed paper's eqs. (21)-(23) with the numba core (:mod:`roadenv.vehicle.core`,
the only implementation of the equations): one classical RK4 step per sample
interval of the file, the road at the middle of an interval being the mean of its
ends (linear interpolation), as in :func:`roadenv.vehicle.core.simulate_series`.
A file sampled more coarsely than ``max_step`` is first refined by linear
interpolation, which is the same road, so the step never exceeds ``max_step``.

:func:`ride_metrics` reduces a :class:`Response` to the quantities of the paper's
Table 2 (RMS body acceleration, pitch and roll angle, dynamic tyre forces) plus the
ISO 2631-1 Wk-weighted RMS and VDV of the body acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from roadenv._numba import announce_compilation
from roadenv._validation import check_finite_array, check_nonnegative, check_positive
from roadenv.comfort import vdv_of_weighted, weighted_acceleration
from roadenv.road.profile import FourWheelProfile, TimeSeries, check_wheel_inputs
from roadenv.vehicle import core, model
from roadenv.vehicle.params import CORNERS, ModelOptions, VehicleParams

#: Largest RK4 step [s] :func:`simulate` takes by default (the environment's h = 5 ms;
#: the steady-state sine response is then within 0.3 % of the transfer function up
#: to 20 Hz, see ``docs/vehicle.md``).
MAX_STEP_DEFAULT = 0.005

#: Initial conditions accepted by :func:`simulate`.
STARTS: tuple[str, ...] = ("equilibrium", "zero")


@dataclass(frozen=True, eq=False)
class Response(TimeSeries):
    """The car's response to a road, one column per road sample (N samples).

    Attributes:
        t: time [s], (N,).
        body_acc: heave acceleration of the body at the centre of gravity [m/s^2], (N,).
        pitch: pitch angle alpha [rad], (N,); + front down (eq. 21: z_f = z - alpha l_f).
        roll: roll angle beta [rad], (N,); + left up (eq. 21: z_l = z + beta w/2).
        pitch_acc: [rad/s^2], (N,).
        roll_acc: [rad/s^2], (N,).
        tire_force: dynamic tyre force k_t (z_road - z_u) [N], (4, N), FL FR RL RR;
            + pushing the wheel up; clipped at -static load when the tyre is unilateral.
        deflection: suspension deflection d = body corner - wheel [m], (4, N);
            + in extension (rebound).
        deflection_rate: dd/dt [m/s], (4, N).
        damper_force: c dd/dt [N], (4, N).
        bump_force: bump-stop force [N], (4, N); 0 when clear or stops off.
        corner_acc: body vertical acceleration above each wheel [m/s^2], (4, N).
        wheel_acc: unsprung-mass acceleration [m/s^2], (4, N).
        road: road height under each wheel [m], (4, N).
        damper_energy: energy dissipated by the four dampers since t[0] [J], (N,).
        state: the 14-entry state of :mod:`roadenv.vehicle.core` at each sample, (N, 14).
        damping: the damper coefficients used [N s/m], (4,).
        static_load: static tyre load per corner [N], (4,) (lift-off when tire_force
            reaches -static_load).
    """

    t: NDArray[np.float64]
    body_acc: NDArray[np.float64]
    pitch: NDArray[np.float64]
    roll: NDArray[np.float64]
    pitch_acc: NDArray[np.float64]
    roll_acc: NDArray[np.float64]
    tire_force: NDArray[np.float64]
    deflection: NDArray[np.float64]
    deflection_rate: NDArray[np.float64]
    damper_force: NDArray[np.float64]
    bump_force: NDArray[np.float64]
    corner_acc: NDArray[np.float64]
    wheel_acc: NDArray[np.float64]
    road: NDArray[np.float64]
    damper_energy: NDArray[np.float64]
    state: NDArray[np.float64]
    damping: NDArray[np.float64]
    static_load: NDArray[np.float64]

    @property
    def tyre_force(self) -> NDArray[np.float64]:
        """Alias of :attr:`tire_force` in the project's spelling (model.OUTPUTS)."""
        return self.tire_force

    def window(self, skip: float = 0.0) -> Response:
        """The response from ``t[0] + skip`` seconds on (to drop an initial transient)."""
        skip = check_nonnegative("skip", skip)
        k = int(np.searchsorted(self.t, self.t[0] + skip - 1e-9 * max(1.0, skip)))
        if self.t.size - k < 2:
            raise ValueError(
                f"skip must leave at least 2 samples; got skip = {skip:g} s of a "
                f"{self.duration:g} s response"
            )
        fields: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if name in ("damping", "static_load"):
                fields[name] = v
            elif name == "damper_energy":
                fields[name] = _readonly(v[k:] - v[k])
            elif name == "state":
                fields[name] = v[k:]
            else:
                fields[name] = v[..., k:]
        return Response(**fields)


# ======================================================================================
# Validation
# ======================================================================================
def check_damping(damping: ArrayLike) -> NDArray[np.float64]:
    """Damper coefficients [N s/m] as four values FL, FR, RL, RR: finite and >= 0.

    ``damping`` is one value for all four corners or four values.
    """
    try:
        arr = np.asarray(damping, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"damping must be a number or four numbers [N s/m], got {damping!r}"
        ) from exc
    if arr.ndim == 0:
        arr = np.full(4, float(arr))
    if arr.shape != (4,):
        raise ValueError(
            f"damping must be one value or four values (FL, FR, RL, RR) [N s/m], got shape "
            f"{arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
        raise ValueError(f"damping must be finite and >= 0 N s/m, got {arr.tolist()!r}")
    return arr.copy()


def _check_profile(profile: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """t (N,) and heights (4, N) of a road profile, validated."""
    for name in ("t", "heights"):
        if not hasattr(profile, name):
            raise ValueError(
                f"profile must be a FourWheelProfile (with t and heights), got "
                f"{type(profile).__name__}"
            )
    return check_wheel_inputs(profile.t, profile.heights, prefix="profile ")


# ======================================================================================
# Simulation
# ======================================================================================
def equilibrium_state(params: VehicleParams, road_heights: ArrayLike) -> NDArray[np.float64]:
    """Static equilibrium (14,) of the linear car standing on road heights (4,) [m].

    ``q = K^-1 [0; K_t] z_road`` (eq. 22 with all rates zero,
    :func:`roadenv.vehicle.model.static_road_gain`): starting a simulation here avoids
    the step input a non-zero initial road height would give.
    """
    z = check_finite_array("road_heights", road_heights)
    if z.shape != (4,):
        raise ValueError(f"road_heights must be four values, got shape {z.shape}")
    x = np.zeros(core.N_STATE)
    x[:7] = model.static_road_gain(params) @ z
    return x


def _refine(
    t: NDArray[np.float64], h: NDArray[np.float64], factor: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Split every sample interval into ``factor`` equal ones (linear interpolation)."""
    frac = np.arange(factor) / factor
    tf = np.concatenate([(t[:-1, None] + np.diff(t)[:, None] * frac).ravel(), t[-1:]])
    hf = np.stack([np.interp(tf, t, row) for row in h])
    return tf, hf


def simulate(
    profile: Any,
    damping: ArrayLike,
    params: VehicleParams | None = None,
    options: ModelOptions | None = None,
    *,
    start: str = "equilibrium",
    max_step: float = MAX_STEP_DEFAULT,
) -> Response:
    """Drive the car over ``profile`` with fixed damper coefficients ``damping``.

    Args:
        profile: a :class:`roadenv.road.profile.FourWheelProfile` (or any object with
            ``t`` (N,) [s], strictly increasing, and ``heights`` (4, N) [m], finite).
        damping: one value or four values FL, FR, RL, RR [N s/m], finite and >= 0
            (the paper's passive car: ``VehicleParams().passive_damping``).
        params: the car (default: Table 1 with the nominal passive damping).
        options: non-linear options (default: none, the paper's linear model).
        start: ``"equilibrium"`` (default): at rest in static equilibrium on the
            initial road heights; ``"zero"``: the zero state (a step if z(0) != 0).
        max_step: largest RK4 step [s]; coarser files are refined by linear
            interpolation and the response is returned at the file's own samples.

    Returns:
        The :class:`Response` at the profile's sample times.
    """
    t, heights = _check_profile(profile)
    c = check_damping(damping)
    p = params if params is not None else VehicleParams()
    opt = options if options is not None else ModelOptions()
    if not isinstance(p, VehicleParams):
        raise ValueError(f"params must be a VehicleParams, got {type(p).__name__}")
    if not isinstance(opt, ModelOptions):
        raise ValueError(f"options must be a ModelOptions, got {type(opt).__name__}")
    if start not in STARTS:
        raise ValueError(f"start must be one of {', '.join(STARTS)}; got {start!r}")
    max_step = check_positive("max_step", max_step)

    factor = max(1, math.ceil(float(np.max(np.diff(t))) / max_step - 1e-9))
    tf, hf = _refine(t, heights, factor) if factor > 1 else (t, heights)
    road = np.ascontiguousarray(hf.T)
    tf = np.ascontiguousarray(tf)
    n = tf.size
    x = equilibrium_state(p, road[0]) if start == "equilibrium" else np.zeros(core.N_STATE)
    c_act = c.copy()
    c_cmd = np.ascontiguousarray(np.broadcast_to(c, (n, 4)))
    out = np.empty((n, core.N_OUT))
    states = np.empty((n, core.N_STATE))
    prow, orow = core.param_row(p), core.pack_options(opt)
    announce_compilation(core.simulate_series)
    core.simulate_series(x, c_act, prow, orow, c_cmd, road, tf, out, states)
    energy = np.concatenate([[0.0], np.cumsum(out[1:, core.OUT_DAMPER_ENERGY])])
    if factor > 1:
        out, states, energy = out[::factor], states[::factor], energy[::factor]

    def corners(first: int) -> NDArray[np.float64]:
        return _readonly(np.ascontiguousarray(out[:, first : first + 4].T))

    return Response(
        t=_readonly(t.copy()),
        body_acc=_readonly(out[:, core.OUT_HEAVE_ACC].copy()),
        pitch=_readonly(states[:, core.STATE_PITCH].copy()),
        roll=_readonly(states[:, core.STATE_ROLL].copy()),
        pitch_acc=_readonly(out[:, core.OUT_PITCH_ACC].copy()),
        roll_acc=_readonly(out[:, core.OUT_ROLL_ACC].copy()),
        tire_force=corners(core.OUT_TYRE_FORCE),
        deflection=corners(core.OUT_DEFLECTION),
        deflection_rate=corners(core.OUT_DEFLECTION_RATE),
        damper_force=corners(core.OUT_DAMPER_FORCE),
        bump_force=corners(core.OUT_BUMP_FORCE),
        corner_acc=corners(core.OUT_CORNER_ACC),
        wheel_acc=corners(core.OUT_WHEEL_ACC),
        road=corners(core.OUT_ROAD),
        damper_energy=_readonly(energy),
        state=_readonly(np.ascontiguousarray(states)),
        damping=_readonly(c),
        static_load=_readonly(p.static_tyre_load),
    )


# ======================================================================================
# Metrics
# ======================================================================================
def _rms(x: NDArray[np.float64], axis: int = -1) -> NDArray[np.float64]:
    return np.sqrt(np.mean(np.square(x), axis=axis))


def uniform_fs(t: NDArray[np.float64]) -> float:
    """Sampling frequency [Hz] of a uniformly sampled t, or ValueError if it is not uniform."""
    steps = np.diff(t)
    dt = float((t[-1] - t[0]) / (t.size - 1))
    if np.max(np.abs(steps - dt)) > 1e-6 * dt:
        raise ValueError(
            "the response must be uniformly sampled for the ISO 2631 weighting; got steps "
            f"{steps.min():g} to {steps.max():g} s"
        )
    return 1.0 / dt


def ride_metrics(response: Response, *, skip: float = 0.0) -> dict[str, Any]:
    """Ride metrics of a response (the seed paper's Table 2 quantities and ISO 2631-1).

    The Wk weighting runs over the whole record (from rest) and the statistics are
    taken from ``t[0] + skip`` on, so ``skip`` drops the filter's and the car's
    initial transients.

    Returns a JSON-ready dict:
        body_acc_rms: RMS heave acceleration at the c.o.g. [m/s^2] (unweighted);
        body_acc_weighted_rms: ISO 2631-1 Wk-weighted RMS of it [m/s^2];
        vdv: vibration dose value of the Wk-weighted acceleration [m/s^1.75];
        body_acc_max: peak |heave acceleration| [m/s^2];
        pitch_rms, roll_rms: [rad] (Table 2's alpha_rms, beta_rms);
        tire_force_rms: RMS dynamic tyre force, four values FL FR RL RR [N] (Ft_rms);
        tire_load_rel_rms: tire_force_rms / static load, four values [-];
        tire_load_loss_max: peak tyre-load loss, max(0, -tire_force / static load)
            over the record, four values [-] (1: the wheel lifts off);
        deflection_rms: RMS suspension deflection, four values [m];
        deflection_max: peak |deflection|, four values [m];
        lift_off_fraction: share of samples with tire_force <= -static load, four values;
        damper_power: mean power dissipated by the dampers [W];
        duration [s], fs [Hz], skip [s], corners (the order of the four-value lists).
    """
    if not isinstance(response, Response):
        raise ValueError(f"response must be a Response, got {type(response).__name__}")
    skip = check_nonnegative("skip", skip)
    fs = uniform_fs(response.t)
    a_w_full = weighted_acceleration(response.body_acc, fs, kind="k")
    win = response.window(skip)
    k0 = response.n_samples - win.n_samples
    a_w = a_w_full[k0:]
    load = win.static_load[:, None]
    return {
        "body_acc_rms": float(_rms(win.body_acc)),
        "body_acc_weighted_rms": float(_rms(a_w)),
        "vdv": float(vdv_of_weighted(a_w, fs)),
        "body_acc_max": float(np.max(np.abs(win.body_acc))),
        "pitch_rms": float(_rms(win.pitch)),
        "roll_rms": float(_rms(win.roll)),
        "tire_force_rms": _rms(win.tire_force).tolist(),
        "tire_load_rel_rms": (_rms(win.tire_force) / win.static_load).tolist(),
        "tire_load_loss_max": np.maximum(0.0, np.max(-win.tire_force / load, axis=1)).tolist(),
        "deflection_rms": _rms(win.deflection).tolist(),
        "deflection_max": np.max(np.abs(win.deflection), axis=1).tolist(),
        "lift_off_fraction": np.mean(win.tire_force <= -load, axis=1).tolist(),
        "damper_power": float(win.damper_energy[-1] / win.duration),
        "duration": win.duration,
        "fs": fs,
        "skip": skip,
        "corners": list(CORNERS),
    }


def _readonly(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.asarray(a)
    a.flags.writeable = False
    return a


# ======================================================================================
# Steady-state sine response (for transmissibility plots and checks)
# ======================================================================================
#: Channels of :func:`sine_response`, named as in :data:`roadenv.vehicle.model.OUTPUTS`.
SINE_CHANNELS: tuple[str, ...] = (
    "heave_acc",
    "pitch",
    "roll",
    *(f"tyre_force_{c}" for c in CORNERS),
    *(f"deflection_{c}" for c in CORNERS),
)


def sine_profile(
    freq: float,
    pattern: ArrayLike,
    *,
    amplitude: float = 0.01,
    duration: float = 10.0,
    fs: float = 1000.0,
    speed: float = 70.0 / 3.6,
) -> FourWheelProfile:
    """A :class:`FourWheelProfile` of heights ``amplitude * pattern_i * cos(2 pi f t)`` [m].

    ``pattern`` (4,) weights the wheels FL, FR, RL, RR: (1, 1, 1, 1) heave, (1, -1, 1, -1)
    roll, (1, 1, -1, -1) pitch. x = speed * t [m] (metadata only).
    """
    f = check_positive("freq", freq)
    pat = check_finite_array("pattern", pattern)
    if pat.shape != (4,):
        raise ValueError(f"pattern must be four values (FL, FR, RL, RR), got shape {pat.shape}")
    n = int(round(check_positive("duration", duration) * check_positive("fs", fs))) + 1
    t = np.arange(n) / fs
    heights = check_positive("amplitude", amplitude) * pat[:, None] * np.cos(2 * np.pi * f * t)
    return FourWheelProfile(t, check_positive("speed", speed) * t, heights)


def fit_phasor(t: ArrayLike, y: ArrayLike, freq: float) -> NDArray[np.complex128]:
    """Least-squares complex amplitude Y of ``y(t) ~ Re(Y exp(j 2 pi f t)) + const``.

    ``y`` is (N,) or (N, m); returns () or (m,) complex.
    """
    t = np.asarray(t, dtype=float)
    w = 2.0 * np.pi * freq
    basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, np.asarray(y, dtype=float), rcond=None)
    return coef[0] - 1j * coef[1]


def sine_response(
    freq: float,
    pattern: ArrayLike,
    damping: ArrayLike,
    params: VehicleParams | None = None,
    options: ModelOptions | None = None,
    *,
    amplitude: float = 0.01,
    settle: float = 8.0,
    fs: float = 1000.0,
) -> dict[str, complex]:
    """Simulated steady-state response per metre of road to a sinusoidal input.

    Drives :func:`simulate` over :func:`sine_profile`, lets ``settle`` seconds of
    transient die out (slowest decay of the passive car ~ 2.3 1/s), fits a sine over an
    integer number of periods and divides by ``amplitude``: the result compares with
    ``H(j 2 pi f) @ pattern`` of :meth:`roadenv.vehicle.model.StateSpace.frequency_response`.
    Keys: :data:`SINE_CHANNELS`.
    """
    f = check_positive("freq", freq)
    n_periods = max(2, math.ceil(2.0 * f))
    window = n_periods / f
    prof = sine_profile(f, pattern, amplitude=amplitude, duration=settle + window, fs=fs)
    resp = simulate(prof, damping, params, options)
    sel = resp.t > resp.t[-1] - window - 0.5 / fs
    y = np.column_stack([resp.body_acc, resp.pitch, resp.roll, resp.tire_force.T,
                         resp.deflection.T])  # fmt: skip
    phasors = fit_phasor(resp.t[sel], y[sel], f) / amplitude
    return {name: complex(v) for name, v in zip(SINE_CHANNELS, phasors, strict=True)}
