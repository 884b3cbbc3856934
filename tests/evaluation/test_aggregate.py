"""Seed aggregation: IQM against hand-computed values, bootstrap against scipy and by coverage."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from roadenv.evaluation.aggregate import (
    aggregate_seeds,
    format_aggregate,
    interquartile_mean,
    iqm_weights,
)


@pytest.mark.parametrize(
    ("values", "trim", "fractional"),
    [
        # n = 4: the middle two; both conventions agree.
        ([4.0, 1.0, 3.0, 2.0], 2.5, 2.5),
        # n = 5, sorted 1 2 3 10 100: trim drops one value at each end -> (2+3+10)/3;
        # fractional weights 0, .3, .4, .3, 0 -> .6 + 1.2 + 3 = 4.8.
        ([10.0, 1.0, 3.0, 2.0, 100.0], 5.0, 4.8),
        # n = 6, sorted 1 2 4 8 16 60: trim drops one -> (2+4+8+16)/4 = 7.5;
        # fractional weights 0, 1/6, 1/3, 1/3, 1/6, 0 -> 1/3 + 4/3 + 8/3 + 16/6 = 7.
        ([60.0, 2.0, 16.0, 1.0, 8.0, 4.0], 7.5, 7.0),
        # n = 3: trim drops nothing -> 2; fractional weights 1/6, 2/3, 1/6 -> 1/6 + 4/3 + 6/6.
        ([1.0, 2.0, 6.0], 3.0, 1.0 / 6.0 + 4.0 / 3.0 + 1.0),
        # n = 8: the middle four 3 4 5 6 whatever the outlier.
        ([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 80.0], 4.5, 4.5),
        # n = 1: the value.
        ([-0.7], -0.7, -0.7),
    ],
)
def test_iqm_hand_computed(values: list[float], trim: float, fractional: float) -> None:
    assert interquartile_mean(values) == pytest.approx(trim, rel=1e-12)
    assert interquartile_mean(values, fractional=True) == pytest.approx(fractional, rel=1e-12)


def test_iqm_default_is_rliable_trim_mean() -> None:
    rng = np.random.default_rng(3)
    for n in range(1, 23):
        x = rng.standard_normal(n) ** 3
        assert interquartile_mean(x) == pytest.approx(sps.trim_mean(x, 0.25), rel=1e-12, abs=1e-15)
    x = rng.standard_normal((7, 9))
    np.testing.assert_allclose(interquartile_mean(x, axis=0), sps.trim_mean(x, 0.25, axis=0))


def test_iqm_weights_sum_to_one_and_agree_on_multiples_of_four() -> None:
    for n in range(1, 41):
        for frac in (False, True):
            w = iqm_weights(n, frac)
            assert w.sum() == pytest.approx(1.0, abs=1e-12)
            assert np.all(w >= 0) and np.allclose(w, w[::-1])  # symmetric
        if n % 4 == 0:
            np.testing.assert_allclose(iqm_weights(n, True), iqm_weights(n, False), atol=1e-15)


def test_iqm_rejects_empty_and_nan() -> None:
    with pytest.raises(ValueError, match="at least one"):
        interquartile_mean([])
    with pytest.raises(ValueError, match="finite"):
        interquartile_mean([1.0, np.nan])


def test_per_seed_values_mean_and_percent_against_reference() -> None:
    # 3 seeds x 4 roads: seed means 1, 2, 3; reference mean 2 on every seed.
    x = np.array([[0.0, 1.0, 1.0, 2.0], [2.0, 2.0, 2.0, 2.0], [1.0, 5.0, 3.0, 3.0]])
    ref = np.array([1.0, 3.0, 2.0, 2.0])
    a = aggregate_seeds(x, n_resamples=200)
    assert a.per_seed == pytest.approx((1.0, 2.0, 3.0))
    assert a.mean == pytest.approx(2.0) and a.iqm == pytest.approx(2.0)
    assert a.seeds == 3 and a.roads == 4 and not a.relative
    r = aggregate_seeds(x, ref, n_resamples=200)
    # 100 (mean - 2) / 2: -50, 0, +50 %, the formula of MetricStats.vs_passive_pct.
    assert r.per_seed == pytest.approx((-50.0, 0.0, 50.0))
    assert r.relative and r.mean == pytest.approx(0.0, abs=1e-12)
    # A per-seed reference (seeds, roads) gives the same when every row is ref.
    r2 = aggregate_seeds(x, np.tile(ref, (3, 1)), n_resamples=200)
    assert r2.per_seed == pytest.approx(r.per_seed)
    assert r2.ci95_iqm == pytest.approx(r.ci95_iqm)


def test_constant_values_give_a_degenerate_interval() -> None:
    a = aggregate_seeds(np.full((5, 7), -0.9), n_resamples=500)
    assert a.ci95_mean == pytest.approx((-0.9, -0.9)) and a.ci95_iqm == pytest.approx((-0.9, -0.9))


def test_bootstrap_is_reproducible_and_seeded() -> None:
    rng = np.random.default_rng(0)
    x = rng.standard_normal((5, 20))
    a = aggregate_seeds(x, seed=7, n_resamples=2000)
    b = aggregate_seeds(x, seed=7, n_resamples=2000)
    c = aggregate_seeds(x, seed=8, n_resamples=2000)
    assert a == b
    assert a.ci95_iqm != c.ci95_iqm


@pytest.mark.parametrize("statistic", ["mean", "iqm"])
def test_seed_bootstrap_agrees_with_scipy(statistic: str) -> None:
    """One value per seed: the percentile bootstrap of scipy.stats.bootstrap.

    Both draw 40,000 resamples from independent streams, so the endpoints differ by
    Monte Carlo error only: the SE of a 2.5 % quantile is about 0.013 bootstrap SDs
    per method, so 0.08 bootstrap SDs is about 4 SE of the difference.
    """
    rng = np.random.default_rng(11)
    x = rng.gamma(2.0, 1.0, size=12)
    ours = aggregate_seeds(x, n_resamples=40_000, road_resampling="none", seed=1)
    if statistic == "mean":
        fn, lo_hi = np.mean, ours.ci95_mean
    else:

        def fn(v: np.ndarray, axis: int = -1) -> np.ndarray:
            return sps.trim_mean(v, 0.25, axis=axis)

        lo_hi = ours.ci95_iqm
    ref = sps.bootstrap(
        (x,), fn, n_resamples=40_000, method="percentile", confidence_level=0.95, rng=2
    )
    sd = float(ref.standard_error)
    assert lo_hi[0] == pytest.approx(ref.confidence_interval.low, abs=0.08 * sd)
    assert lo_hi[1] == pytest.approx(ref.confidence_interval.high, abs=0.08 * sd)


def test_nested_bootstrap_covers_the_true_mean() -> None:
    """Coverage of a known mean on synthetic draws of the nested model.

    x[s, r] = 5 + a_s + e_sr with a_s ~ N(0, 1) (seed effect) and e_sr ~ N(0, 2^2)
    (road noise of each seed): the model the default "within_seed" resampling
    assumes. 20 seeds x 5 roads, 400 draws: the 95 % interval of the mean must cover
    5 in 95 % +- 2.5 % of the draws (about 2.3 binomial SE). With 5 seeds the
    percentile interval undercovers (about 0.87-0.92, measured): see docs/sweep.md.
    """
    rng = np.random.default_rng(123)
    hits_mean = hits_iqm = 0
    draws = 400
    for k in range(draws):
        x = 5.0 + rng.standard_normal((20, 1)) + 2.0 * rng.standard_normal((20, 5))
        a = aggregate_seeds(x, n_resamples=1000, seed=k)
        hits_mean += a.ci95_mean[0] <= 5.0 <= a.ci95_mean[1]
        hits_iqm += a.ci95_iqm[0] <= 5.0 <= a.ci95_iqm[1]
    assert 0.925 <= hits_mean / draws <= 0.975
    # The IQM of a symmetric distribution is its mean: its interval must cover 5 too.
    assert 0.925 <= hits_iqm / draws <= 0.985


def test_road_resampling_modes_order_the_width() -> None:
    """Roads shared by every seed: "shared" keeps the common road spread, "none" drops it."""
    rng = np.random.default_rng(5)
    road = 3.0 * rng.standard_normal(30)  # a road effect common to every seed
    x = 1.0 + 0.1 * rng.standard_normal((6, 1)) + road[None, :] + 0.1 * rng.standard_normal((6, 30))
    width = {}
    for mode in ("none", "within_seed", "shared"):
        a = aggregate_seeds(x, n_resamples=4000, road_resampling=mode, seed=0)
        width[mode] = a.ci95_mean[1] - a.ci95_mean[0]
    # sd of the mean of the common road effect: 3 / sqrt(30) = 0.55 -> width ~ 2.1;
    # within-seed draws average it over 6 independent draws -> ~ 2.1 / sqrt(6).
    assert width["none"] < 0.3 < width["within_seed"] < width["shared"]
    assert width["shared"] == pytest.approx(2 * 1.96 * 3.0 / np.sqrt(30), rel=0.3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"values": []}, "values must be"),
        ({"values": [[1.0, np.inf]]}, "finite"),
        ({"values": [[1.0, 2.0]], "reference": [1.0, 2.0, 3.0]}, "reference must have shape"),
        ({"values": [[1.0, 2.0]], "reference": [1.0, -1.0]}, "mean is 0"),
        ({"values": [1.0], "n_resamples": 0}, "n_resamples"),
        ({"values": [1.0], "confidence": 1.0}, "confidence"),
        ({"values": [1.0], "road_resampling": "both"}, "road_resampling"),
        ({"values": [1.0], "seed": -1}, "seed"),
    ],
)
def test_bad_input(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        aggregate_seeds(**kwargs)


def test_format_and_dict() -> None:
    a = aggregate_seeds([[1.0, 3.0], [2.0, 2.0]], [[2.0, 2.0], [2.0, 2.0]], n_resamples=100)
    d = a.to_dict()
    assert d["seeds"] == 2 and d["iqm"] == 0.0 and len(d["ci95_seeds"]) == 2
    assert format_aggregate(a).startswith("+0 [")
