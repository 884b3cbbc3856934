"""Aggregate statistics of per-episode metrics: mean, 95 % t interval, change and paired test."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps


@dataclass(frozen=True)
class MetricStats:
    """Summary of one metric of one agent against the reference (nominal passive).

    Attributes:
        mean: mean over episodes.
        ci95: (lo, hi), the 95 % confidence interval of the mean (Student t, n - 1
            degrees of freedom); NaN for a single episode.
        vs_passive_pct: ``100 (mean - mean_ref) / |mean_ref|``; NaN when the reference
            mean is 0 (e.g. no bump contacts).
        p_value: two-sided paired t-test of the per-episode values against the
            reference's on the same roads; 1.0 when every pair is equal, None for the
            reference itself.
    """

    mean: float
    ci95: tuple[float, float]
    vs_passive_pct: float
    p_value: float | None

    def to_dict(self) -> dict[str, object]:
        return {
            "mean": _json_float(self.mean),
            "ci95": [_json_float(self.ci95[0]), _json_float(self.ci95[1])],
            "vs_passive_pct": _json_float(self.vs_passive_pct),
            "p_value": None if self.p_value is None else _json_float(self.p_value),
        }


def _json_float(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def mean_ci95(x: np.ndarray) -> tuple[float, tuple[float, float]]:
    """Mean and 95 % t confidence interval of the mean of ``x``."""
    x = np.asarray(x, dtype=np.float64)
    m = float(np.mean(x))
    n = x.size
    if n < 2:
        return m, (math.nan, math.nan)
    half = float(sps.t.ppf(0.975, n - 1) * np.std(x, ddof=1) / math.sqrt(n))
    return m, (m - half, m + half)


def paired_p_value(x: np.ndarray, ref: np.ndarray) -> float:
    """Two-sided paired t-test p-value of ``x`` against ``ref`` (1.0 if all pairs are equal).

    Constant nonzero differences give 0.0 (an exact shift).
    """
    d = np.asarray(x, dtype=np.float64) - np.asarray(ref, dtype=np.float64)
    if d.size < 2:
        return math.nan
    if np.all(d == 0.0):
        return 1.0
    if np.all(d == d[0]):
        return 0.0
    with np.errstate(all="ignore"):
        return float(sps.ttest_rel(x, ref).pvalue)


def paired_change_ci95(x: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """The 95 % t interval of the % change of ``x``'s mean against ``ref``'s on the same
    roads (paired, as :func:`paired_p_value` tests it): ``100 (mean(d) +- t s_d / sqrt(n))
    / |mean(ref)|`` with d = x - ref per road. Its centre is ``MetricStats.vs_passive_pct``;
    NaN for fewer than 2 roads or a reference mean of 0."""
    x = np.asarray(x, dtype=np.float64)
    r = np.asarray(ref, dtype=np.float64)
    if x.shape != r.shape:
        raise ValueError(f"x and ref must be paired (the same shape), got {x.shape} and {r.shape}")
    m_ref = float(np.mean(r)) if r.size else 0.0
    if x.size < 2 or m_ref == 0.0:
        return (math.nan, math.nan)
    _, (lo, hi) = mean_ci95(x - r)
    scale = 100.0 / abs(m_ref)
    return (scale * lo, scale * hi)


def summarize(x: np.ndarray, ref: np.ndarray | None) -> MetricStats:
    """MetricStats of per-episode values ``x`` against the reference's (None: x is the reference)."""
    m, ci = mean_ci95(x)
    if ref is None:
        return MetricStats(m, ci, 0.0, None)
    m_ref = float(np.mean(ref))
    pct = 100.0 * (m - m_ref) / abs(m_ref) if m_ref != 0.0 else math.nan
    return MetricStats(m, ci, pct, paired_p_value(x, ref))


def gap_closed(r_agent: float, r_passive: float, r_oracle: float) -> float:
    """The share of the semi-active gap an agent closes: ``(R_a - R_p) / (R_o - R_p)``.

    R is the mean reward per step (higher is better) of the agent, of passive dampers
    and of the oracle (the non-causal semi-active optimum) on the same roads: 0 is
    passive, 1 the oracle, negative worse than passive. NaN when the oracle does not
    beat passive (no gap to close).
    """
    gap = float(r_oracle) - float(r_passive)
    if not gap > 0.0:
        return math.nan
    return (float(r_agent) - float(r_passive)) / gap
