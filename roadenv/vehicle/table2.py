"""Reproduction of the seed paper's Table 2: the car on a class C road at 70 km/h.

The paper (section 7) drives the Table 1 sedan over a four-wheel class C road at
70 km/h, with the right tracks built without (eq. 16) and with (eq. 20) its frequency
compensation, and reports the RMS of body acceleration, pitch, roll and the four
tyre forces. Here each column is the mean over ``seeds`` random roads, with a 95 %
confidence interval (Student t), and the SAME seeds serve both columns (common
random numbers: the left tracks are identical, only the right ones differ), so the
difference between the columns is measured with far less noise than either column.

Difference column. The paper's differences are relative to the WITH-compensation
value: Ac 10.8 % = (0.4081 - 0.3638) / 0.4081 (relative to "without" it would be
12.2 %), roll 46.4 % = (0.0017 - 0.00091) / 0.0017 (87 % otherwise), FL and RL 0.5 %.
Its FR and RR entries (32.7 %, 31.4 %) match neither basis: (1010.0 - 682.4) / 1010.0
= 32.4 % and (1053.4 - 719.0) / 1053.4 = 31.7 %, i.e. their last digits look swapped.
:func:`paper_difference` implements the paper's formula, ``(with - without) / with``.

Besides the simulated means, :func:`expected_rms` gives the infinite-seed value from
the spectra: for each band bin of the road, the response phasor of the four wheel
inputs (left track, right track = coh x left + sqrt(1 - coh^2) x independent when
compensated, coh x left without; rear = front delayed by L / V, eqs. 10-17) through
the state-space transfer function, squared and summed.

Ac_rms: the paper calls it the "weighted RMS of acceleration" without saying which
weighting; both the unweighted and the ISO 2631-1 Wk-weighted RMS of the heave
acceleration at the centre of gravity are reported.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from roadenv._progress import progress_iter
from roadenv._validation import (
    check_choice,
    check_nonnegative,
    check_positive,
    check_positive_int,
)
from roadenv.comfort import weighting_response
from roadenv.road.generate import generate_profile
from roadenv.road.iso8608 import ISO_CLASSES
from roadenv.road.profile import FourWheelProfile
from roadenv.vehicle import model
from roadenv.vehicle.params import ModelOptions, VehicleParams
from roadenv.vehicle.simulate import ride_metrics, simulate


@dataclass(frozen=True)
class Row:
    """One row of Table 2: its key, label, unit and the paper's figures."""

    key: str
    label: str
    unit: str
    paper_without: float | None  # Table 2, "Without compensation"
    paper_with: float | None  # Table 2, "With compensation"
    paper_difference: float | None  # Table 2, "Difference" as printed [%]


#: The rows, in the paper's order, with its values (Table 2). The paper has one Ac_rms
#: row; it is compared with both the unweighted and the Wk-weighted RMS.
ROWS: tuple[Row, ...] = (
    Row("ac_rms", "Ac_rms, unweighted", "m/s^2", 0.3638, 0.4081, 10.8),
    Row("ac_rms_wk", "Ac_rms, Wk-weighted", "m/s^2", 0.3638, 0.4081, 10.8),
    Row("pitch_rms", "alpha_rms (pitch)", "rad", 0.0062, 0.0062, 0.0),
    Row("roll_rms", "beta_rms (roll)", "rad", 9.10e-4, 0.0017, 46.4),
    Row("ft_fl_rms", "Ft_FL_rms", "N", 1011.5, 1016.2, 0.5),
    Row("ft_fr_rms", "Ft_FR_rms", "N", 682.4, 1010.0, 32.7),
    Row("ft_rl_rms", "Ft_RL_rms", "N", 1051.4, 1056.6, 0.5),
    Row("ft_rr_rms", "Ft_RR_rms", "N", 719.0, 1053.4, 31.4),
)
ROW_KEYS: tuple[str, ...] = tuple(r.key for r in ROWS)


@dataclass(frozen=True)
class Table2Config:
    """The experiment. Defaults: the paper's case (class C, 70 km/h, passive car)."""

    seeds: int = 20  # number of road seeds (the same for both columns)
    first_seed: int = 0  # seeds are first_seed .. first_seed + seeds - 1
    road_class: str = "C"  # ISO 8608 class
    speed_kmh: float = 70.0  # [km/h]
    duration: float = 100.0  # simulated length per road, including the skip [s]
    skip: float = 5.0  # initial transient left out of the statistics [s]
    fs: float = 1000.0  # road sampling = RK4 step 1 ms [Hz]
    coherence: str = "ammon"  # left/right coherence model (eq. 8, Chrono's parameters)

    def __post_init__(self) -> None:
        check_positive_int("seeds", self.seeds)
        if isinstance(self.first_seed, bool) or not isinstance(self.first_seed, int):
            raise ValueError(f"first_seed must be an integer, got {self.first_seed!r}")
        if self.first_seed < 0:
            raise ValueError(f"first_seed must be >= 0, got {self.first_seed!r}")
        check_choice("road_class", self.road_class, ISO_CLASSES)
        check_positive("speed_kmh", self.speed_kmh)
        check_positive("duration", self.duration)
        check_nonnegative("skip", self.skip)
        check_positive("fs", self.fs)
        if self.skip >= self.duration - 1.0:
            raise ValueError(
                f"skip must be at least 1 s shorter than duration, got skip = {self.skip:g} s, "
                f"duration = {self.duration:g} s"
            )
        if self.seeds < 2:
            raise ValueError(f"seeds must be >= 2 for a confidence interval, got {self.seeds}")


def paper_difference(without: float, with_: float) -> float:
    """The paper's Difference column [%]: ``(with - without) / with * 100``."""
    return float("nan") if with_ == 0 else 100.0 * (with_ - without) / with_


def mean_ci(samples: NDArray[np.float64], level: float = 0.95) -> tuple[float, float]:
    """Mean and half-width of its ``level`` confidence interval (Student t, n - 1 dof)."""
    x = np.asarray(samples, dtype=float)
    n = x.size
    if n < 2:
        return float(x.mean()), float("nan")
    half = stats.t.ppf(0.5 + 0.5 * level, n - 1) * x.std(ddof=1) / math.sqrt(n)
    return float(x.mean()), float(half)


def row_values(metrics: dict[str, Any]) -> NDArray[np.float64]:
    """The Table 2 quantities, in :data:`ROWS` order, from :func:`ride_metrics` output."""
    ft = metrics["tire_force_rms"]
    return np.array(
        [
            metrics["body_acc_rms"],
            metrics["body_acc_weighted_rms"],
            metrics["pitch_rms"],
            metrics["roll_rms"],
            *ft,
        ]
    )


def road_profile(config: Table2Config, seed: int, compensate: bool) -> FourWheelProfile:
    """The road of one seed and one column."""
    return generate_profile(
        seed,
        config.road_class,
        config.speed_kmh,
        config.duration,
        config.fs,
        coherence=config.coherence,
        compensate=compensate,
    )


def response_power(
    h: NDArray[np.complex128],
    f: NDArray[np.float64],
    coh: NDArray[np.float64],
    compensate: bool,
    delay: float,
) -> NDArray[np.float64]:
    """Output power per unit left-track PSD of the four-wheel road, shape (K, m).

    The output PSD of each channel is ``Gq(f) * response_power`` (``Gq`` the left
    track's temporal PSD). ``h`` (K, m, 4) is the transfer function at ``f`` (K,) [Hz]
    from the road heights FL, FR, RL, RR; ``coh`` (K,) the left/right coherence;
    ``delay`` = L / V [s] (eq. 10). Right track: coh x left (eq. 16) plus, when
    ``compensate``, an independent part of PSD (1 - coh^2) Gq (eq. 20); rear wheels:
    the front inputs delayed (eqs. 14-17). So
    ``|H_L + coh H_R|^2 + (1 - coh^2) |H_R|^2`` (the last term only when compensated),
    with ``H_L = H_FL + e^{-j w delay} H_RL`` and ``H_R = H_FR + e^{-j w delay} H_RR``.
    """
    lag = np.exp(-2j * np.pi * np.asarray(f) * delay)[:, None]
    h_left = h[:, :, 0] + lag * h[:, :, 2]
    h_right = h[:, :, 1] + lag * h[:, :, 3]
    c = np.asarray(coh)[:, None]
    power = np.abs(h_left + c * h_right) ** 2
    if compensate:
        power = power + (1.0 - c**2) * np.abs(h_right) ** 2
    return power


def expected_rms(
    profile: FourWheelProfile,
    compensate: bool,
    params: VehicleParams | None = None,
) -> NDArray[np.float64]:
    """Infinite-seed RMS of the Table 2 quantities, in :data:`ROWS` order, from the spectra.

    Uses the band bins of ``profile``'s target (n_k, Gd(n_k), coh(n_k); Delta n their
    spacing). Each bin is a cosine of variance Gd Delta n on the left track; the
    right track is coh x left plus (compensated) an independent part of variance
    (1 - coh^2) Gd Delta n; rear wheels see the front ones L / V later. Output
    mean square = sum over bins of Gd Delta n (|H_L + coh H_R|^2 + s^2 |H_R|^2), with
    H_L = H_FL + e^{-j w tau} H_RL, H_R = H_FR + e^{-j w tau} H_RR and s^2 = 1 - coh^2
    (0 without compensation). The Wk row multiplies by |Wk(f)|^2 (analog).
    """
    p = params if params is not None else VehicleParams()
    if profile.target_n is None or profile.target_psd is None or profile.target_coherence is None:
        raise ValueError("profile must carry its target spectrum (a generated profile)")
    n = np.asarray(profile.target_n)
    gd = np.asarray(profile.target_psd)
    coh = np.asarray(profile.target_coherence)
    dn = float(np.mean(np.diff(n)))
    v = profile.speed
    f = v * n
    ss = model.state_space(p, outputs=("heave_acc", "pitch", "roll", "tyre_force"))
    h = ss.frequency_response(f)  # (K, 7, 4): heave_acc, pitch, roll, Ft x4
    power = response_power(h, f, coh, compensate, p.wheelbase / v)
    var = gd[:, None] * dn * power  # (K, 7)
    wk2 = np.abs(weighting_response(f, "k")) ** 2
    ms = var.sum(axis=0)
    ms_wk = float((var[:, 0] * wk2).sum())
    return np.sqrt(np.concatenate([[ms[0], ms_wk], ms[1:]]))


@dataclass(frozen=True)
class Table2Result:
    """Per-seed values and their summaries.

    Attributes:
        config: the experiment.
        seeds: the road seeds used (the same for both columns).
        without: values per seed, shape (seeds, len(ROWS)), without compensation.
        with_: the same with compensation.
        theory_without, theory_with: :func:`expected_rms` (infinite-seed values).
    """

    config: Table2Config
    seeds: tuple[int, ...]
    without: NDArray[np.float64]
    with_: NDArray[np.float64]
    theory_without: NDArray[np.float64]
    theory_with: NDArray[np.float64]
    rows: tuple[Row, ...] = field(default=ROWS)

    def summary(self) -> list[dict[str, Any]]:
        """One dict per row: means, 95 % CI half-widths, difference, theory, paper."""
        out = []
        for j, row in enumerate(self.rows):
            wo, wo_ci = mean_ci(self.without[:, j])
            wi, wi_ci = mean_ci(self.with_[:, j])
            per_seed = [paper_difference(a, b) for a, b in zip(self.without[:, j],
                                                              self.with_[:, j], strict=True)]  # fmt: skip
            d_mean, d_ci = mean_ci(np.array(per_seed))
            recomputed = (
                paper_difference(row.paper_without, row.paper_with)
                if row.paper_without is not None and row.paper_with is not None
                else None
            )
            out.append(
                {
                    "key": row.key,
                    "label": row.label,
                    "unit": row.unit,
                    "without_mean": wo,
                    "without_ci95": wo_ci,
                    "with_mean": wi,
                    "with_ci95": wi_ci,
                    "difference_pct": paper_difference(wo, wi),
                    "difference_paired_mean_pct": d_mean,
                    "difference_paired_ci95_pct": d_ci,
                    "theory_without": float(self.theory_without[j]),
                    "theory_with": float(self.theory_with[j]),
                    "theory_difference_pct": paper_difference(
                        float(self.theory_without[j]), float(self.theory_with[j])
                    ),
                    "paper_without": row.paper_without,
                    "paper_with": row.paper_with,
                    "paper_difference_pct": row.paper_difference,
                    "paper_difference_recomputed_pct": recomputed,
                }
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: config, summary rows, and the per-seed values."""
        return {
            "config": asdict(self.config),
            "difference_formula": "(with - without) / with * 100 (the paper's)",
            "rows": self.summary(),
            "seeds": list(self.seeds),
            "per_seed": {
                "without": {r.key: self.without[:, j].tolist() for j, r in enumerate(self.rows)},
                "with": {r.key: self.with_[:, j].tolist() for j, r in enumerate(self.rows)},
            },
        }

    def to_markdown(self) -> str:
        """The table in Markdown, ours beside the paper's."""
        c = self.config
        lines = [
            f"Table 2 reproduction: class {c.road_class}, {c.speed_kmh:g} km/h, passive "
            f"dampers, linear tyre, {c.coherence} coherence; {len(self.seeds)} seeds "
            f"({self.seeds[0]}..{self.seeds[-1]}, common to both columns), {c.duration:g} s "
            f"at {c.fs:g} Hz, first {c.skip:g} s skipped; mean +- 95 % CI (t).",
            "",
            "| Result | Unit | Without | With | Difference | Paired diff. | Theory "
            "w/o / with | Paper w/o | Paper with | Paper diff. (printed / recomputed) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for s in self.summary():
            lines.append(
                f"| {s['label']} | {s['unit']} "
                f"| {_fmt(s['without_mean'])} +- {_fmt(s['without_ci95'], 2)} "
                f"| {_fmt(s['with_mean'])} +- {_fmt(s['with_ci95'], 2)} "
                f"| {s['difference_pct']:.1f} % "
                f"| {s['difference_paired_mean_pct']:.1f} +- "
                f"{s['difference_paired_ci95_pct']:.1f} % "
                f"| {_fmt(s['theory_without'])} / {_fmt(s['theory_with'])} "
                f"| {_paper(s['paper_without'])} | {_paper(s['paper_with'])} "
                f"| {s['paper_difference_pct']:.1f} / "
                f"{s['paper_difference_recomputed_pct']:.1f} % |"
            )
        lines += [
            "",
            "Difference = (with - without) / with, the paper's formula, on the means; "
            "paired = the same per seed, mean +- 95 % CI.",
        ]
        return "\n".join(lines)


def _paper(x: float | None) -> str:
    """A paper figure as printed (``:g``)."""
    return "-" if x is None else f"{x:g}"


def _fmt(x: float | None, digits: int = 4) -> str:
    if x is None or not np.isfinite(x):
        return "-"
    if x == 0:
        return "0"
    mag = math.floor(math.log10(abs(x)))
    if -3 <= mag < 5:
        return f"{x:.{max(0, digits - 1 - mag)}f}"
    return f"{x:.{digits - 1}e}"


def run_table2(
    config: Table2Config | None = None,
    *,
    params: VehicleParams | None = None,
    progress: bool | Callable[[Sequence[int]], Any] = False,
) -> Table2Result:
    """Simulate both columns over ``config.seeds`` roads (common random numbers).

    Args:
        config: the experiment (default :class:`Table2Config`).
        params: the car (default Table 1 with the nominal passive damping); the dampers
            are passive at ``params.passive_damping``, tyre linear, no options.
        progress: True to show the progress over the seeds on stderr
            (:func:`roadenv._progress.progress_bar`).
    """
    cfg = config if config is not None else Table2Config()
    p = params if params is not None else VehicleParams()
    options = ModelOptions()  # the paper's linear model
    seeds = tuple(range(cfg.first_seed, cfg.first_seed + cfg.seeds))
    iterator: Any = seeds
    if progress is True:
        iterator = progress_iter(seeds, "Table 2 seeds", "seeds")
    values = np.empty((2, len(seeds), len(ROWS)))
    theory: list[NDArray[np.float64]] = []
    for i, seed in enumerate(iterator):
        for col, compensate in enumerate((False, True)):
            profile = road_profile(cfg, seed, compensate)
            if i == 0:
                theory.append(expected_rms(profile, compensate, p))
            response = simulate(profile, p.passive_damping, p, options)
            values[col, i] = row_values(ride_metrics(response, skip=cfg.skip))
    return Table2Result(cfg, seeds, values[0], values[1], theory[0], theory[1])
