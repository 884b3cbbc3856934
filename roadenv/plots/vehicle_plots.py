"""Figures of the 7-DOF ride model: body-acceleration PSD on a road, transmissibilities.

* ``body_acc_psd.png``: Welch PSD of the heave acceleration at the centre of gravity,
  plain and ISO 2631-1 Wk-weighted, simulated over a class C road at 70 km/h (with
  and without the paper's compensation), beside the spectral prediction
  ``Gq(f) * response_power`` of :func:`roadenv.vehicle.table2.response_power`.
* ``transmissibility.png``: Bode magnitude and phase of heave acceleration (heave
  input), pitch (front against rear), roll (left against right) and the front-left
  tyre force (heave input) per metre of road, from the state-space transfer function
  for c_min, the passive setting and c_max, with simulated steady-state points
  (:func:`roadenv.vehicle.simulate.sine_response`) on the passive curve.

Built on ``matplotlib.figure.Figure`` (no pyplot, no backend set) and written atomically.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy import signal

from roadenv._io import atomic_path
from roadenv._validation import check_positive
from roadenv.comfort import weighted_acceleration, weighting_response
from roadenv.road.generate import generate_profile
from roadenv.vehicle import model
from roadenv.vehicle.params import VehicleParams
from roadenv.vehicle.simulate import simulate, sine_response
from roadenv.vehicle.table2 import response_power

#: Input patterns (FL, FR, RL, RR) of the transmissibility panels.
PATTERNS: dict[str, np.ndarray] = {
    "heave": np.array([1.0, 1.0, 1.0, 1.0]),
    "pitch": np.array([1.0, 1.0, -1.0, -1.0]),
    "roll": np.array([1.0, -1.0, 1.0, -1.0]),
}

#: (output channel, input pattern, axis label) of each transmissibility row.
PANELS: tuple[tuple[str, str, str], ...] = (
    ("heave_acc", "heave", "heave acc. / road [m/s^2 per m]"),
    ("pitch", "pitch", "pitch / road [rad per m]"),
    ("roll", "roll", "roll / road [rad per m]"),
    ("tyre_force_FL", "heave", "tyre force FL / road [N per m]"),
)


@dataclass(frozen=True)
class VehicleFigureCase:
    """Settings of the vehicle figures.

    Attributes:
        road_class: ISO class of the PSD figure's road.
        speed_kmh: speed [km/h].
        seed: road seed.
        duration: simulated length for the PSD [s].
        fs: road sampling and RK4 rate [Hz].
        nperseg: Welch segment [samples].
        skip: transient left out of the PSD [s].
        sim_freqs: frequencies of the simulated transmissibility points [Hz].
    """

    road_class: str = "C"
    speed_kmh: float = 70.0
    seed: int = 0
    duration: float = 300.0
    fs: float = 500.0
    nperseg: int = 4096
    skip: float = 5.0
    sim_freqs: tuple[float, ...] = (0.5, 1.0, 1.5, 2.5, 4.0, 7.0, 10.5, 14.0, 20.0)


def body_acc_psd_figure(case: VehicleFigureCase, params: VehicleParams | None = None) -> Figure:
    """PSD of the body heave acceleration, plain and Wk-weighted, simulated vs spectral."""
    p = params if params is not None else VehicleParams()
    fig = Figure(figsize=(8.0, 5.2), constrained_layout=True)
    ax = fig.add_subplot()
    ss = model.state_space(p, outputs=("heave_acc",))
    for compensate, style in ((True, "-"), (False, "--")):
        prof = generate_profile(
            case.seed, case.road_class, case.speed_kmh, case.duration, case.fs,
            compensate=compensate,
        )  # fmt: skip
        resp = simulate(prof, p.passive_damping, p)
        k0 = int(round(case.skip * case.fs))
        a = resp.body_acc
        a_w = weighted_acceleration(a, case.fs, "k")
        label = "with compensation" if compensate else "without compensation"
        for sig, colour, name in ((a, "tab:blue", "plain"), (a_w, "tab:red", "Wk-weighted")):
            f, pxx = signal.welch(sig[k0:], fs=case.fs, nperseg=case.nperseg)
            ax.loglog(f[1:], pxx[1:], style, color=colour, lw=1.0, alpha=0.75,
                      label=f"simulated, {name}, {label}")  # fmt: skip
        # Spectral prediction on the road's own band bins.
        n = np.asarray(prof.target_n)
        v = prof.speed
        fk = v * n
        gq = np.asarray(prof.target_psd) / v  # eq. (2)
        h = ss.frequency_response(fk)
        power = response_power(h, fk, np.asarray(prof.target_coherence), compensate,
                               p.wheelbase / v)[:, 0]  # fmt: skip
        wk2 = np.abs(weighting_response(fk, "k")) ** 2
        ax.loglog(fk, gq * power, style, color="k", lw=1.4,
                  label=f"spectral prediction, plain, {label}")  # fmt: skip
        ax.loglog(fk, gq * power * wk2, style, color="0.45", lw=1.4,
                  label=f"spectral prediction, Wk, {label}")  # fmt: skip
    ax.set_xlim(0.3, 60.0)
    ax.set_ylim(1e-5, 30.0)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD of heave acceleration at c.o.g. [(m/s^2)^2/Hz]")
    ax.set_title(
        f"Body acceleration, ISO class {case.road_class} at {case.speed_kmh:g} km/h, passive "
        f"dampers ({p.damping_front:g}/{p.damping_rear:g} N s/m), seed {case.seed}"
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", ncols=2)
    return fig


def transmissibility_figure(case: VehicleFigureCase, params: VehicleParams | None = None) -> Figure:
    """Bode magnitude and phase per metre of road, state space vs simulated points."""
    p = params if params is not None else VehicleParams()
    f = np.geomspace(0.3, 30.0, 600)
    settings = (
        ("c_min", np.full(4, p.c_min), "tab:green", 1.0),
        ("passive", p.passive_damping, "k", 1.6),
        ("c_max", np.full(4, p.c_max), "tab:purple", 1.0),
    )
    fig = Figure(figsize=(10.0, 11.0), constrained_layout=True)
    axes = fig.subplots(len(PANELS), 2, sharex=True)
    names = None
    curves: dict[str, np.ndarray] = {}
    for label, c, _, _ in settings:
        ss = model.state_space(p, damping=c)
        names = list(ss.output_names)
        curves[label] = ss.frequency_response(f)
    assert names is not None
    sim: dict[str, dict[float, dict[str, complex]]] = {}
    for pattern in {pat for _, pat, _ in PANELS}:
        sim[pattern] = {
            fq: sine_response(fq, PATTERNS[pattern], p.passive_damping, p) for fq in case.sim_freqs
        }
    for row, (channel, pattern, ylabel) in enumerate(PANELS):
        ax_m, ax_p = axes[row]
        j = names.index(channel)
        for label, c, colour, lw in settings:
            hh = curves[label][:, j, :] @ PATTERNS[pattern]
            cname = (
                f"{label} ({c[0]:g}/{c[2]:g} N s/m)"
                if label == "passive"
                else (f"{label} ({c[0]:g} N s/m)")
            )
            ax_m.loglog(f, np.abs(hh), color=colour, lw=lw, label=f"state space, {cname}")
            ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(hh))), color=colour, lw=lw)
        pts = np.array([sim[pattern][fq][channel] for fq in case.sim_freqs])
        ref = curves["passive"][:, j, :] @ PATTERNS[pattern]
        ref_phase = np.degrees(np.unwrap(np.angle(ref)))
        # Put the simulated phase on the same branch as the unwrapped curve.
        ph = np.degrees(np.angle(pts))
        branch = np.interp(np.log(case.sim_freqs), np.log(f), ref_phase)
        ph = ph + 360.0 * np.round((branch - ph) / 360.0)
        ax_m.loglog(case.sim_freqs, np.abs(pts), "o", mfc="none", mec="tab:red", ms=7,
                    label="simulated (RK4, passive)")  # fmt: skip
        ax_p.semilogx(case.sim_freqs, ph, "o", mfc="none", mec="tab:red", ms=7)
        ax_m.set_ylabel(ylabel)
        ax_p.set_ylabel("phase [deg]")
        for ax in (ax_m, ax_p):
            ax.grid(True, which="both", alpha=0.3)
        input_name = {"heave": "all wheels in phase", "pitch": "front against rear",
                      "roll": "left against right"}[pattern]  # fmt: skip
        ax_m.set_title(f"{channel}, input: {input_name}", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="lower left")
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    fig.suptitle("7-DOF car (Table 1): transmissibility per metre of road input")
    return fig


def _save(fig: Figure, path: Path, dpi: int = 120) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi)
    return path


def write_vehicle_figures(
    out_dir: str | os.PathLike[str],
    case: VehicleFigureCase | None = None,
    params: VehicleParams | None = None,
) -> list[Path]:
    """Write the vehicle figures into ``out_dir`` (created); return their paths."""
    c = case if case is not None else VehicleFigureCase()
    check_positive("duration", c.duration)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a directory, got the file {str(out)!r}")
    figures = {
        "body_acc_psd.png": body_acc_psd_figure(c, params),
        "transmissibility.png": transmissibility_figure(c, params),
    }
    out.mkdir(parents=True, exist_ok=True)
    return [_save(fig, out / name) for name, fig in figures.items()]
