"""Figures of the road model, reproducing the seed paper's Figures 1-3, 5-15.

All figures use temporal frequency [Hz] at the driving speed, as in the paper, with
the ISO 8608 line Gq(f) = Gd(f / V) / V (eq. 2). They are built on
``matplotlib.figure.Figure`` (no pyplot, no backend set) and written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from roadenv._io import atomic_path
from roadenv._validation import check_choice, check_positive
from roadenv.road.coherence import TRACK_DEFAULT, ammon_coherence
from roadenv.road.estimate import coherence_estimate, temporal_psd_welch
from roadenv.road.generate import generate_profile
from roadenv.road.iso8608 import ISO_CLASSES, RoadSpectrum
from roadenv.road.profile import WHEELS, FourWheelProfile

COLOURS = {"FL": "tab:blue", "FR": "tab:red", "RL": "tab:cyan", "RR": "tab:orange"}


@dataclass(frozen=True)
class RoadFigureCase:
    """The road set behind the figures: one seed, class, speed; four coherence variants.

    Attributes:
        road_class: ISO class.
        speed_kmh: driving speed [km/h].
        seed: random seed (all variants share the left track).
        fs: sampling frequency [Hz].
        duration: signal length for the spectra [s] (long, so Welch averages well).
        nperseg: Welch segment [samples].
        track: track width [m].
    """

    road_class: str = "C"
    speed_kmh: float = 70.0
    seed: int = 0
    fs: float = 500.0
    duration: float = 1200.0
    nperseg: int = 8192
    track: float = TRACK_DEFAULT

    @property
    def speed(self) -> float:
        """Speed [m/s]."""
        return self.speed_kmh / 3.6

    @property
    def spectrum(self) -> RoadSpectrum:
        """ISO spectrum of the class."""
        return RoadSpectrum.from_class(self.road_class)

    def profile(self, coherence: str = "ammon", compensate: bool = True) -> FourWheelProfile:
        """The four wheel inputs for one variant."""
        return generate_profile(
            self.seed,
            self.road_class,
            self.speed_kmh,
            self.duration,
            self.fs,
            coherence=coherence,
            compensate=compensate,
            track=self.track,
        )


def _iso_line(ax, case: RoadFigureCase, f: np.ndarray, **style: object) -> None:
    g = case.spectrum.temporal_psd(f, case.speed)
    ok = g > 0
    kw: dict[str, object] = {"color": "k", "lw": 2.0, **style}
    ax.loglog(f[ok], g[ok], "-", label=f"ISO 8608 class {case.road_class}", **kw)


def _psd_axes(ax, case: RoadFigureCase) -> tuple[float, float]:
    spec = case.spectrum
    f_lo, f_hi = spec.n_min * case.speed, spec.n_max * case.speed
    ax.set_xlim(f_lo * 0.8, f_hi * 1.25)
    ax.set_xlabel("temporal frequency f [Hz]")
    ax.set_ylabel("PSD Gq(f) [m$^2$/Hz]")
    ax.grid(True, which="both", alpha=0.3)
    return f_lo, f_hi


def _band(f: np.ndarray, case: RoadFigureCase) -> np.ndarray:
    spec = case.spectrum
    return (f >= spec.n_min * case.speed) & (f <= spec.n_max * case.speed)


def fig_time(
    profile: FourWheelProfile,
    wheels: tuple[str, ...],
    title: str,
    window: float = 5.0,
    styles: tuple[str, ...] | None = None,
) -> Figure:
    """Time signals of the given wheels over the first ``window`` seconds (Figs. 1, 5-7...)."""
    fig = Figure(figsize=(8, 3.6), layout="constrained")
    ax = fig.add_subplot()
    sel = profile.t <= profile.t[0] + window
    for i, w in enumerate(wheels):
        ls = "-" if styles is None else styles[i]
        ax.plot(profile.t[sel], 1000 * profile.wheel(w)[sel], ls, label=w, color=COLOURS[w], lw=1.0)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("road height [mm]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return fig


def fig_single_psd(case: RoadFigureCase, profile: FourWheelProfile) -> Figure:
    """Fig. 2: PSD of one simulated track against the ISO line."""
    fig = Figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    f, p = temporal_psd_welch(profile.wheel("FL"), profile.fs, nperseg=case.nperseg)
    band = _band(f, case)
    ax.loglog(f[band], p[band], color=COLOURS["FL"], lw=1.0, label="simulated (Welch)")
    _iso_line(ax, case, f[band])
    _psd_axes(ax, case)
    ax.set_title(f"Single track PSD vs ISO 8608 (class {case.road_class}, {case.speed_kmh:g} km/h)")
    ax.legend()
    return fig


def fig_coherence_target(case: RoadFigureCase) -> Figure:
    """Fig. 3: target coherence coh(f) of the left and right tracks (Ammon, eq. 8)."""
    fig = Figure(figsize=(6.5, 4.2), layout="constrained")
    ax = fig.add_subplot()
    spec = case.spectrum
    n = np.geomspace(spec.n_min, spec.n_max, 400)
    for c in ISO_CLASSES[:5]:
        style = "-" if c == case.road_class else ":"
        lw = 2.0 if c == case.road_class else 1.0
        ax.semilogx(
            n * case.speed, ammon_coherence(n, c, case.track), style, lw=lw, label=f"class {c}"
        )
    ax.set_xlabel(f"temporal frequency f [Hz] at {case.speed_kmh:g} km/h")
    ax.set_ylabel("coherence coh(f) [-]")
    ax.set_ylim(0, 1.05)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(f"Left/right coherence, Ammon's form, track {case.track:g} m")
    ax.legend()
    return fig


def fig_four_psd(case: RoadFigureCase, profile: FourWheelProfile, title: str) -> Figure:
    """Figs. 8, 11, 13, 15: PSD of the four tracks against the ISO line (2 x 2 panels)."""
    fig = Figure(figsize=(9, 6.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True, sharey=True)
    for ax, w in zip(axes.ravel(), WHEELS, strict=True):
        f, p = temporal_psd_welch(profile.wheel(w), profile.fs, nperseg=case.nperseg)
        band = _band(f, case)
        ax.loglog(f[band], p[band], color=COLOURS[w], lw=1.0, label=f"{w} simulated")
        _iso_line(ax, case, f[band])
        _psd_axes(ax, case)
        ax.legend(loc="lower left", fontsize=8)
        ax.set_title(w)
    fig.suptitle(title)
    return fig


def fig_deficit(uncomp: FourWheelProfile, comp: FourWheelProfile, window: float = 5.0) -> Figure:
    """Fig. 9: the deficit signal IFFT(Delta Q) added to the right track by eq. (20)."""
    fig = Figure(figsize=(8, 3.6), layout="constrained")
    ax = fig.add_subplot()
    sel = comp.t <= comp.t[0] + window
    deficit = comp.wheel("FR") - uncomp.wheel("FR")
    ax.plot(
        comp.t[sel],
        1000 * uncomp.wheel("FR")[sel],
        color="0.5",
        lw=1.0,
        label="FR without compensation (coh Q1)",
    )
    ax.plot(
        comp.t[sel],
        1000 * deficit[sel],
        color="tab:green",
        lw=1.0,
        label="deficit signal from $\\Delta G = G(1-coh^2)$",
    )
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("road height [mm]")
    ax.set_title("Compensation signal (eq. 20, new random phases)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return fig


#: Styles of the four wheels in the compensation figure: where the estimates coincide
#: (RL is FL one wheelbase later, the same spectrum) each stays visible by its marker.
COMPENSATION_STYLES = {
    "FL": {"ls": "-", "marker": "o"},
    "FR": {"ls": "--", "marker": "s"},
    "RL": {"ls": ":", "marker": "^"},
    "RR": {"ls": "-.", "marker": "v"},
}
#: Log-spaced bands per decade over which the compensation figure averages the estimates.
BANDS_PER_DECADE = 10


def _log_bands(
    f: np.ndarray, p: np.ndarray, f_lo: float, f_hi: float
) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``p`` over log-spaced bands of ``f`` in [f_lo, f_hi]; (band centres, means)."""
    n = int(np.ceil(BANDS_PER_DECADE * np.log10(f_hi / f_lo)))
    edges = np.geomspace(f_lo, f_hi, n + 1)
    idx = np.digitize(f, edges) - 1
    keep = [k for k in range(n) if np.any(idx == k)]
    centres = np.sqrt(edges[:-1] * edges[1:])[keep]
    return centres, np.array([p[idx == k].mean() for k in keep])


def fig_psd_compensation(
    case: RoadFigureCase, uncomp: FourWheelProfile, comp: FourWheelProfile
) -> Figure:
    """Key figure: the four PSDs without (Fig. 8) and with (Fig. 11) compensation.

    Top: the Welch estimates of the four tracks, averaged over log-spaced bands
    (:data:`BANDS_PER_DECADE`), each in its own colour, line style and marker, drawn
    over a thin ISO line; a second axis gives the wavenumber n = f / V [cycles/m]
    (eq. 2). Bottom: each estimate against the ISO line [dB], where the four can be
    told apart within a fraction of a decibel.
    """
    fig = Figure(figsize=(11, 7.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True, height_ratios=[2.2, 1])
    v = case.speed
    spec = case.spectrum
    f_lo, f_hi = spec.n_min * v, spec.n_max * v
    for col, (prof, title) in enumerate(
        ((uncomp, "without compensation (eq. 16)"), (comp, "with compensation (eq. 20)"))
    ):
        ax, ax_db = axes[0, col], axes[1, col]
        for k, w in enumerate(WHEELS):
            f, p = temporal_psd_welch(prof.wheel(w), prof.fs, nperseg=case.nperseg)
            fc, pc = _log_bands(f, p, f_lo, f_hi)
            iso = spec.temporal_psd(fc, v)
            style = {
                "color": COLOURS[w], "lw": 1.2, "ms": 4, "mfc": "none", "zorder": 3,
                "markevery": (k, 4), **COMPENSATION_STYLES[w],
            }  # fmt: skip
            ax.loglog(fc, pc, label=w, **style)
            ax_db.semilogx(fc, 10 * np.log10(pc / iso), label=w, **style)
        _iso_line(ax, case, np.geomspace(f_lo, f_hi, 200), color="0.45", lw=0.8, zorder=2)
        ax_db.axhline(0.0, color="0.45", lw=0.8, zorder=2, label="ISO 8608")
        _psd_axes(ax, case)
        ax.set_xlabel("")
        top = ax.secondary_xaxis("top", functions=(lambda f: f / v, lambda n: n * v))
        top.set_xlabel("wavenumber n [cycles/m]")
        ax.set_title(title)
        ax.legend(loc="lower left", fontsize=8)
        ax_db.set_xlabel("temporal frequency f [Hz]")
        ax_db.set_ylabel("estimate / ISO [dB]")
        ax_db.grid(True, which="both", alpha=0.3)
    axes[1, 1].set_ylim(-3, 3)
    axes[0, 1].sharey(axes[0, 0])
    fig.suptitle(
        f"Four wheel PSDs, class {case.road_class}, {case.speed_kmh:g} km/h, Ammon coherence "
        f"(Welch estimates averaged over {BANDS_PER_DECADE} bands per decade)"
    )
    return fig


def fig_coherence_estimate(
    case: RoadFigureCase, uncomp: FourWheelProfile, comp: FourWheelProfile
) -> Figure:
    """Target coherence against the estimate from the generated FL / FR signals."""
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.add_subplot()
    for prof, label, colour in (
        (comp, "estimated, with compensation", "tab:blue"),
        (uncomp, "estimated, without compensation", "tab:red"),
    ):
        f, c = coherence_estimate(
            prof.wheel("FL"), prof.wheel("FR"), 1.0 / prof.fs, nperseg=case.nperseg
        )
        band = _band(f, case)
        ax.semilogx(f[band], c[band], color=colour, lw=0.9, label=label)
    spec = case.spectrum
    n = np.geomspace(spec.n_min, spec.n_max, 400)
    ax.semilogx(
        n * case.speed,
        ammon_coherence(n, case.road_class, case.track),
        "k-",
        lw=2,
        label="target coh(f), eq. (8)",
    )
    n_avg = int(2 * comp.n_samples / case.nperseg) - 1
    ax.axhline(
        1.0 / np.sqrt(n_avg),
        color="0.5",
        ls=":",
        lw=1,
        label=f"estimator floor ~1/sqrt(K), K = {n_avg}",
    )
    ax.set_xlabel("temporal frequency f [Hz]")
    ax.set_ylabel("coherence |Gxy| / sqrt(Gxx Gyy) [-]")
    ax.set_ylim(0, 1.08)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("Left/right coherence: target vs estimate (FL, FR)")
    ax.legend(loc="lower left", fontsize=8)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 110) -> Path:
    """Write ``fig`` as PNG atomically."""
    target = Path(path)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return target


def write_road_figures(
    out_dir: str | os.PathLike[str],
    *,
    seed: int = 0,
    road_class: str = "C",
    speed_kmh: float = 70.0,
    duration: float = 1200.0,
) -> list[Path]:
    """Write every road figure into ``out_dir`` (created if needed); return the paths.

    ``duration`` [s] is the length of the signals behind the spectra (long, so the
    Welch estimates average well); the time plots show the first 5 s.
    """
    road_class = check_choice("road_class", road_class, ISO_CLASSES)
    speed_kmh = check_positive("speed_kmh", speed_kmh)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out must be a directory, got the file {str(out)!r}")
    duration = check_positive("duration", duration)
    case = RoadFigureCase(road_class=road_class, speed_kmh=speed_kmh, seed=seed, duration=duration)
    comp = case.profile("ammon", True)
    uncomp = case.profile("ammon", False)
    coh0 = case.profile("none", True)
    coh1 = case.profile("full", True)
    tag = f"class {road_class}, {speed_kmh:g} km/h"
    figures: list[tuple[str, Callable[[], Figure]]] = [
        (
            "road_fig01_single_track_time",
            lambda: fig_time(comp, ("FL",), f"Single-track road signal ({tag})"),
        ),
        ("road_fig02_single_track_psd", lambda: fig_single_psd(case, comp)),
        ("road_fig03_coherence_target", lambda: fig_coherence_target(case)),
        (
            "road_fig05_lf_lr_time",
            lambda: fig_time(uncomp, ("FL", "RL"), f"LF vs LR: delay L/V ({tag})"),
        ),
        (
            "road_fig06_rf_rr_time",
            lambda: fig_time(uncomp, ("FR", "RR"), f"RF vs RR: delay L/V ({tag})"),
        ),
        (
            "road_fig07_lf_rf_time_uncompensated",
            lambda: fig_time(uncomp, ("FL", "FR"), f"LF vs RF without compensation ({tag})"),
        ),
        (
            "road_fig08_psd_uncompensated",
            lambda: fig_four_psd(case, uncomp, f"Four PSDs without compensation ({tag})"),
        ),
        ("road_fig09_deficit_signal", lambda: fig_deficit(uncomp, comp)),
        (
            "road_fig10_lf_rf_time_compensated",
            lambda: fig_time(comp, ("FL", "FR"), f"LF vs RF with compensation ({tag})"),
        ),
        (
            "road_fig11_psd_compensated",
            lambda: fig_four_psd(case, comp, f"Four PSDs with compensation ({tag})"),
        ),
        (
            "road_fig12_coh0_time",
            lambda: fig_time(coh0, ("FL", "FR", "RL"), f"coh = 0: independent left/right ({tag})"),
        ),
        ("road_fig13_coh0_psd", lambda: fig_four_psd(case, coh0, f"Four PSDs, coh = 0 ({tag})")),
        (
            "road_fig14_coh1_time",
            lambda: fig_time(
                coh1,
                ("FL", "FR", "RL"),
                f"coh = 1: identical left/right ({tag})",
                styles=("-", "--", "-"),
            ),
        ),
        ("road_fig15_coh1_psd", lambda: fig_four_psd(case, coh1, f"Four PSDs, coh = 1 ({tag})")),
        ("road_psd_compensation", lambda: fig_psd_compensation(case, uncomp, comp)),
        ("road_coherence_estimate", lambda: fig_coherence_estimate(case, uncomp, comp)),
    ]
    paths = []
    for name, make in figures:
        paths.append(save_figure(make(), out / f"{name}.png"))
    return paths
