"""Results over training seeds: mean, interquartile mean and a bootstrap interval.

The field reports a recipe over several training seeds, not its best run (Agarwal et
al. 2021, "Deep RL at the edge of the statistical precipice", the rliable library).
This module aggregates one metric of several runs of one recipe, each evaluated on
the same number of test roads:

- ``values[s, r]``: the metric of seed ``s`` on road ``r`` (a 1-D array is one value
  per seed, i.e. one road);
- the per-seed value is the mean over roads, or, with a ``reference`` (nominal
  passive on the same roads), the change of that mean against the reference's mean
  in percent, ``100 (mean - mean_ref) / |mean_ref|``, the formula of
  :class:`roadenv.evaluation.stats.MetricStats`;
- over seeds: the mean and the interquartile mean (IQM) of the per-seed values;
- a percentile bootstrap interval of both, resampling seeds and the roads of each
  seed (see :func:`aggregate_seeds`).

IQM convention. rliable's ``aggregate_iqm`` is ``scipy.stats.trim_mean(x, 0.25)``:
sort, drop ``floor(n / 4)`` values at each end, average the rest. For n a multiple
of 4 that is exactly the middle half; otherwise it keeps more than half (n = 5: the
middle 3 of 5). That is the default here, so the numbers equal rliable's. With
``fractional=True`` the IQM is the mean of exactly the middle 50 % of the empirical
distribution: sorted value i (of n) covers the probability mass [(i-1)/n, i/n] and
weighs by its overlap with [1/4, 3/4], divided by 1/2 (n = 5: weights 0, 0.3, 0.4,
0.3, 0); for n a multiple of 4 both conventions agree.

Only numpy is used (and scipy in the tests for comparison); nothing here imports the
env, the agents or the training code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from roadenv._validation import check_choice, check_in_range, check_positive_int

#: Road resampling schemes of :func:`aggregate_seeds`.
ROAD_RESAMPLING = ("within_seed", "shared", "none")
#: Largest number of gathered values per bootstrap chunk (bounds the memory).
_CHUNK_VALUES = 4_000_000


def iqm_weights(n: int, fractional: bool = False) -> np.ndarray:
    """Weights of the sorted values in the interquartile mean of ``n`` values (sum 1).

    ``fractional=False``: rliable's / ``scipy.stats.trim_mean(x, 0.25)`` convention
    (``floor(n / 4)`` values dropped at each end, equal weights on the rest);
    ``fractional=True``: the overlap of each value's mass [(i-1)/n, i/n] with the
    middle half [1/4, 3/4], over 1/2 (see the module docstring).
    """
    n = check_positive_int("n", n)
    if not fractional:
        k = n // 4
        w = np.zeros(n)
        w[k : n - k] = 1.0 / (n - 2 * k)
        return w
    lo = np.arange(n) / n
    hi = np.arange(1, n + 1) / n
    overlap = np.clip(np.minimum(hi, 0.75) - np.maximum(lo, 0.25), 0.0, None)
    return overlap / 0.5


def interquartile_mean(values: Any, axis: int = -1, *, fractional: bool = False) -> Any:
    """The interquartile mean of ``values`` along ``axis`` (see :func:`iqm_weights`).

    Raises:
        ValueError: an empty axis or a NaN / infinite value.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim == 0:
        x = x.reshape(1)
    if x.shape[axis] == 0:
        raise ValueError("values must hold at least one value along axis")
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite everywhere")
    w = iqm_weights(x.shape[axis], fractional)
    out = np.moveaxis(np.sort(x, axis=axis), axis, -1) @ w
    return float(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class SeedAggregate:
    """One metric of one recipe over seeds (see :func:`aggregate_seeds`).

    Attributes:
        per_seed: the per-seed values (mean over roads, or % against the reference).
        mean: mean of ``per_seed``.
        iqm: interquartile mean of ``per_seed``.
        ci95_mean, ci95_iqm: percentile bootstrap intervals (at ``confidence``,
            0.95 unless asked otherwise) of the mean and of the IQM.
        roads: test roads per seed.
        relative: the values are % changes against a reference.
        confidence, n_resamples, road_resampling, fractional, seed: how it was computed.
    """

    per_seed: tuple[float, ...]
    mean: float
    iqm: float
    ci95_mean: tuple[float, float]
    ci95_iqm: tuple[float, float]
    roads: int
    relative: bool
    confidence: float
    n_resamples: int
    road_resampling: str
    fractional: bool
    seed: int

    @property
    def seeds(self) -> int:
        """Number of seeds (runs)."""
        return len(self.per_seed)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (``seeds``, ``mean``, ``iqm``, ``ci95_seeds`` of the IQM, ...)."""
        return {
            "seeds": self.seeds,
            "roads": self.roads,
            "per_seed": list(self.per_seed),
            "mean": self.mean,
            "iqm": self.iqm,
            "ci95_seeds": list(self.ci95_iqm),
            "ci95_seeds_mean": list(self.ci95_mean),
            "relative_pct": self.relative,
            "confidence": self.confidence,
            "n_resamples": self.n_resamples,
            "road_resampling": self.road_resampling,
            "iqm_convention": "fractional" if self.fractional else "trim_mean_0.25",
            "bootstrap_seed": self.seed,
        }


def _as_matrix(name: str, values: Any) -> np.ndarray:
    x = np.asarray(values, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise ValueError(
            f"{name} must be a non-empty (seeds,) or (seeds, roads) array, got shape {x.shape}"
        )
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite everywhere")
    return x


def _per_seed(x: np.ndarray, ref: np.ndarray | None) -> np.ndarray:
    """Per-seed values of gathered arrays (..., seeds, roads) -> (..., seeds)."""
    m = x.mean(axis=-1)
    if ref is None:
        return m
    r = ref.mean(axis=-1)
    return 100.0 * (m - r) / np.abs(r)


def aggregate_seeds(
    values: Any,
    reference: Any = None,
    *,
    n_resamples: int = 10_000,
    confidence: float = 0.95,
    road_resampling: str = "within_seed",
    fractional: bool = False,
    seed: int = 0,
) -> SeedAggregate:
    """Mean, IQM and bootstrap intervals of one metric over seeds (and roads).

    Args:
        values: ``(seeds, roads)`` metric values (or ``(seeds,)``: one value per seed).
        reference: None, or the reference agent's values on the same roads,
            ``(roads,)`` (the same for every seed) or ``(seeds, roads)`` (or ``(seeds,)``
            with 1-D ``values``); the per-seed
            value is then the % change of the mean against the reference's mean.
        n_resamples: bootstrap resamples.
        confidence: level of the intervals, in (0, 1).
        road_resampling: how each resample draws roads (seeds are always drawn with
            replacement, ``seeds`` of them):

            - ``"within_seed"`` (default): each drawn seed draws its own ``roads``
              roads with replacement (a two-stage, nested bootstrap: seeds, then the
              roads of each seed);
            - ``"shared"``: one draw of roads per resample for every seed (the
              crossed design, as when every seed is scored on the same test roads;
              it keeps the road-to-road spread that all seeds share);
            - ``"none"``: roads are kept, only seeds are resampled (with one road per
              seed this is the plain percentile bootstrap of ``scipy.stats.bootstrap``).

            A reference is resampled with the same road indices (paired).
        fractional: IQM convention (module docstring); False is rliable's.
        seed: seed of the numpy Generator, so the interval is reproducible.

    Raises:
        ValueError: a bad shape, a NaN, a reference whose mean is 0, or a bad option.
    """
    x = _as_matrix("values", values)
    n_seeds, n_roads = x.shape
    ref: np.ndarray | None = None
    if reference is not None:
        ref = np.asarray(reference, dtype=np.float64)
        if ref.ndim == 1 and np.ndim(values) == 1:
            ref = ref[:, None]  # one value per seed, like ``values``
        elif ref.ndim == 1 and ref.shape[0] == n_roads:
            ref = np.broadcast_to(ref, x.shape)  # the same roads for every seed
        if ref.shape != x.shape:
            raise ValueError(
                f"reference must have shape ({n_roads},) or {x.shape}, got {np.shape(reference)}"
            )
        if not np.all(np.isfinite(ref)):
            raise ValueError("reference must be finite everywhere")
        if np.any(ref.mean(axis=1) == 0.0):
            raise ValueError("reference mean is 0 for a seed: a % change is undefined")
    n_resamples = check_positive_int("n_resamples", n_resamples)
    check_in_range("confidence", confidence, 0.0, 1.0, lo_open=True, hi_open=True)
    check_choice("road_resampling", road_resampling, ROAD_RESAMPLING)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")

    per_seed = _per_seed(x, ref)
    w = iqm_weights(n_seeds, fractional)
    rng = np.random.default_rng(int(seed))
    means = np.empty(n_resamples)
    iqms = np.empty(n_resamples)
    chunk = max(1, _CHUNK_VALUES // (n_seeds * n_roads))
    road_axis = np.arange(n_roads)
    for start in range(0, n_resamples, chunk):
        b = min(chunk, n_resamples - start)
        s_idx = rng.integers(0, n_seeds, size=(b, n_seeds))[:, :, None]
        if road_resampling == "within_seed":
            r_idx = rng.integers(0, n_roads, size=(b, n_seeds, n_roads))
        elif road_resampling == "shared":
            r_idx = rng.integers(0, n_roads, size=(b, 1, n_roads))
        else:
            r_idx = road_axis[None, None, :]
        xs = x[s_idx, r_idx]
        rs = None if ref is None else ref[s_idx, r_idx]
        ps = _per_seed(xs, rs)  # (b, seeds)
        means[start : start + b] = ps.mean(axis=1)
        iqms[start : start + b] = np.sort(ps, axis=1) @ w
    alpha = 1.0 - float(confidence)
    q = [alpha / 2.0, 1.0 - alpha / 2.0]

    def interval(a: np.ndarray) -> tuple[float, float]:
        lo, hi = np.quantile(a, q)
        return float(lo), float(hi)

    return SeedAggregate(
        per_seed=tuple(float(v) for v in per_seed),
        mean=float(per_seed.mean()),
        iqm=float(np.sort(per_seed) @ w),
        ci95_mean=interval(means),
        ci95_iqm=interval(iqms),
        roads=n_roads,
        relative=ref is not None,
        confidence=float(confidence),
        n_resamples=n_resamples,
        road_resampling=road_resampling,
        fractional=bool(fractional),
        seed=int(seed),
    )


def format_aggregate(agg: SeedAggregate, digits: int = 3, unit: str = "") -> str:
    """``IQM [lo, hi]`` of an aggregate as text (``n/a`` for NaN)."""

    def f(v: float) -> str:
        if not math.isfinite(v):
            return "n/a"
        return f"{v:+.{digits}g}{unit}" if agg.relative else f"{v:.{digits}g}{unit}"

    return f"{f(agg.iqm)} [{f(agg.ci95_iqm[0])}, {f(agg.ci95_iqm[1])}]"
