"""Seed groups: several training runs evaluated as one agent (IQM and bootstrap over seeds).

Synthetic per-seed numbers with a hand-computed IQM through the harness's aggregation
and the report; the interval's behaviour (contains the IQM, shrinks with more roads,
covers under the crossed design); and the harness on classical laws standing in for
the runs (fast, no torch): every run on the same roads, exactly as a plain agent.
"""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from agents import make_agent
from roadenv.envs.config import make_config
from roadenv.evaluation import (
    METRICS,
    ConditionResult,
    EvaluationResult,
    Oracle,
    SeedGroup,
    evaluate,
    summarize,
    to_csv,
    to_dict,
    to_json,
    to_markdown,
)
from roadenv.evaluation.aggregate import aggregate_seeds
from roadenv.evaluation.harness import (
    SEED_ROAD_RESAMPLING,
    seed_group_stats,
    seed_group_values,
)
from roadenv.evaluation.report import episodes_csv, save

# 5 runs: per-run means -0.9, -0.70, -0.72, -0.71, -0.5; sorted, the IQM (rliable's
# trim_mean(x, 0.25): floor(5/4) = 1 value dropped at each end) is
# (-0.72 - 0.71 - 0.70) / 3 = -0.71; the mean is -3.53 / 5 = -0.706.
REWARD_MEANS = np.array([-0.9, -0.70, -0.72, -0.71, -0.5])
REWARD_IQM, REWARD_MEAN = -0.71, -0.706
# Wk RMS means 0.40, 0.55, 0.45, 0.90, 0.50: sorted, the middle three 0.45, 0.50, 0.55.
WK_MEANS = np.array([0.40, 0.55, 0.45, 0.90, 0.50])
WK_IQM = (0.45 + 0.50 + 0.55) / 3.0
ROAD_OFFSETS = np.array([0.03, -0.01, -0.05, 0.03])  # sum 0: a run's mean is its level


def _synthetic_runs(rng: np.random.Generator) -> dict[str, dict[str, np.ndarray]]:
    runs: dict[str, dict[str, np.ndarray]] = {}
    for s in range(len(REWARD_MEANS)):
        per = {m: np.abs(rng.normal(1.0, 0.1, ROAD_OFFSETS.size)) for m in METRICS}
        per["mean_reward"] = REWARD_MEANS[s] + ROAD_OFFSETS
        per["body_acc_weighted_rms"] = WK_MEANS[s] + 0.5 * ROAD_OFFSETS
        runs[f"seed{s}"] = per
    return runs


def _synthetic_result(n_resamples: int = 4000) -> EvaluationResult:
    """An evaluation of passive and one seed group of synthetic runs on 4 roads."""
    rng = np.random.default_rng(12)
    runs = _synthetic_runs(rng)
    passive = {m: np.abs(rng.normal(1.0, 0.1, ROAD_OFFSETS.size)) for m in METRICS}
    passive["mean_reward"] = -1.0 + ROAD_OFFSETS
    c = ConditionResult(road_class="C", speed_kmh=70.0)
    c.per_episode = {"passive": passive, "ppo": seed_group_values(runs)}
    c.stats = {
        "passive": {m: summarize(passive[m], None) for m in METRICS},
        "ppo": {m: summarize(c.per_episode["ppo"][m], passive[m]) for m in METRICS},
    }
    c.seed_runs = {"ppo": runs}
    c.seed_stats = {"ppo": seed_group_stats(runs, n_resamples)}
    return EvaluationResult(
        conditions=[c],
        agents=["passive", "ppo"],
        episodes=ROAD_OFFSETS.size,
        seed=0,
        env_options={},
        agent_info={"passive": {"class": "Passive"}, "ppo": {"class": "SeedGroup", "runs": {}}},
        seed_groups={"ppo": tuple(runs)},
    )


def test_hand_computed_iqm_and_mean_of_synthetic_seeds() -> None:
    res = _synthetic_result()
    c = res.conditions[0]
    agg = c.seed_stats["ppo"]["mean_reward"]
    assert agg is not None and agg.seeds == 5 and agg.roads == 4
    np.testing.assert_allclose(agg.per_seed, REWARD_MEANS, rtol=0, atol=1e-15)
    assert agg.iqm == pytest.approx(REWARD_IQM, abs=1e-15)
    assert agg.mean == pytest.approx(REWARD_MEAN, abs=1e-15)
    wk = c.seed_stats["ppo"]["body_acc_weighted_rms"]
    assert wk is not None and wk.iqm == pytest.approx(WK_IQM, abs=1e-15)
    # The group's per-road values are the mean over runs: its mean is the mean over
    # runs of the per-run means, its change against passive that of a plain agent.
    st = c.stats["ppo"]["mean_reward"]
    assert st.mean == pytest.approx(REWARD_MEAN, abs=1e-15)
    assert st.vs_passive_pct == pytest.approx(100.0 * (REWARD_MEAN + 1.0), abs=1e-12)
    np.testing.assert_allclose(
        c.per_episode["ppo"]["mean_reward"], REWARD_MEAN + ROAD_OFFSETS, atol=1e-15
    )
    # The bootstrap is the crossed design's, reproducible, and contains its statistic.
    assert agg.road_resampling == SEED_ROAD_RESAMPLING == "shared"
    assert seed_group_stats(c.seed_runs["ppo"], 4000)["mean_reward"] == agg
    for a in c.seed_stats["ppo"].values():
        assert a is not None
        assert a.ci95_iqm[0] <= a.iqm <= a.ci95_iqm[1]
        assert a.ci95_mean[0] <= a.mean <= a.ci95_mean[1]


def test_report_of_a_seed_group() -> None:
    res = _synthetic_result()
    doc = to_dict(res)
    json.loads(to_json(res))  # strict JSON
    ppo = doc["conditions"][0]["agents"]["ppo"]
    assert ppo["seeds"] == 5
    assert set(ppo["iqm"]) == set(ppo["ci95_seeds"]) == set(METRICS)
    assert ppo["iqm"]["mean_reward"] == pytest.approx(REWARD_IQM, abs=1e-15)
    lo, hi = ppo["ci95_seeds"]["mean_reward"]
    assert lo <= REWARD_IQM <= hi
    assert list(ppo["per_seed"]) == [f"seed{s}" for s in range(5)]
    assert [ppo["per_seed"][f"seed{s}"]["mean_reward"] for s in range(5)] == pytest.approx(
        list(REWARD_MEANS), abs=1e-15
    )
    assert ppo["mean_reward"]["mean"] == pytest.approx(REWARD_MEAN, abs=1e-15)
    assert ppo["seed_bootstrap"]["road_resampling"] == "shared"
    assert ppo["seed_bootstrap"]["iqm_convention"] == "trim_mean_0.25"
    assert "seeds" not in doc["conditions"][0]["agents"]["passive"]

    md = to_markdown(res)
    row = next(line for line in md.splitlines() if line.startswith("| ppo (5 seeds) |"))
    cell = row.split(" | ")[11]  # reward/step
    assert cell.startswith(f"-0.71 [{_num(lo)}, {_num(hi)}] (+29.4 %")
    assert "| seed3 |" in md and "| IQM [95 % CI] |" in md and "| mean [95 % CI] |" in md

    rows = list(csv.DictReader(io.StringIO(to_csv(res))))
    r = next(x for x in rows if x["agent"] == "ppo" and x["metric"] == "mean_reward")
    assert r["seeds"] == "5" and float(r["iqm"]) == pytest.approx(REWARD_IQM, abs=1e-15)
    assert float(r["iqm_ci95_lo"]) == lo and float(r["iqm_ci95_hi"]) == hi
    p = next(x for x in rows if x["agent"] == "passive")
    assert p["seeds"] == p["iqm"] == ""
    eps = list(csv.DictReader(io.StringIO(episodes_csv(res))))
    ppo_rows = [x for x in eps if x["agent"] == "ppo"]
    assert len(ppo_rows) == 5 * 4 and {x["run"] for x in ppo_rows} == set(res.seed_groups["ppo"])
    assert float(ppo_rows[4]["mean_reward"]) == REWARD_MEANS[1] + ROAD_OFFSETS[0]


def _num(x: float) -> str:
    from roadenv.evaluation.report import _num as num

    return num(x)


def test_interval_shrinks_with_more_roads() -> None:
    # Runs differ a little; roads (shared by every run) a lot: the interval narrows
    # like 1 / sqrt(roads) towards the runs' own spread.
    rng = np.random.default_rng(5)
    seeds = rng.normal(0.0, 0.01, (6, 1))
    widths = []
    for roads in (8, 32, 128):
        x = seeds + rng.normal(0.0, 0.2, (1, roads)) + rng.normal(0.0, 0.05, (6, roads))
        agg = seed_group_stats({f"s{i}": {"m": x[i]} for i in range(6)}, 4000)["m"]
        assert agg is not None and agg.ci95_iqm[0] <= agg.iqm <= agg.ci95_iqm[1]
        widths.append(agg.ci95_iqm[1] - agg.ci95_iqm[0])
    assert widths[1] < 0.7 * widths[0] and widths[2] < 0.7 * widths[1], widths


def test_shared_road_draws_cover_when_every_run_drives_the_same_roads() -> None:
    # The crossed design: x[s, r] = road effect r (common to every run) + noise. The
    # mean's true variance keeps the road variance / roads; resampling each run's roads
    # on its own (within_seed) divides it by the runs again and under-covers.
    rng = np.random.default_rng(0)
    n, hits = 300, {"shared": 0, "within_seed": 0}
    for k in range(n):
        x = rng.normal(0.0, 1.0, (1, 20)) + rng.normal(0.0, 0.2, (5, 20))
        for mode in hits:
            a = aggregate_seeds(x, n_resamples=1000, road_resampling=mode, seed=k)
            hits[mode] += a.ci95_mean[0] <= 0.0 <= a.ci95_mean[1]
    assert hits["shared"] / n > 0.88  # ~0.92: the percentile bootstrap on 20 roads
    assert hits["within_seed"] / n < 0.75  # ~0.61


@pytest.fixture(scope="module")
def law_group():
    """Four skyhook gains stand in for four training runs (cheap, and they differ)."""
    sky = {
        f"seed{i}": make_agent("skyhook", make_config(), c_sky=c)
        for i, c in enumerate((1000.0, 2000.0, 3000.0, 4000.0))
    }
    plain = make_agent("skyhook", make_config(), c_sky=2000.0)
    lqr = make_agent("lqr", make_config(obs_mode="full"))
    kwargs = {
        "episodes": 4,
        "seed": 7,
        "conditions": [("C", 70.0), ("D", 50.0)],
        "env_options": {"episode_seconds": 1.0},
        "progress": False,
        "seed_resamples": 2000,
    }
    with_group = evaluate({"sky": SeedGroup(sky), "sky2000": plain, "lqr": lqr}, **kwargs)
    alone = evaluate({"sky2000": plain, "lqr": lqr}, **kwargs)
    return with_group, alone


def test_every_run_drives_the_roads_a_plain_agent_drives(law_group) -> None:
    res, alone = law_group
    assert res.agents == ["passive", "sky", "sky2000", "lqr"]
    assert res.seed_groups == {"sky": ("seed0", "seed1", "seed2", "seed3")}
    assert res.agent_info["sky"]["class"] == "SeedGroup"
    assert res.agent_info["sky"]["runs"]["seed1"]["gains"] == {"c_sky": 2000.0}
    for c, c_alone in zip(res.conditions, alone.conditions, strict=True):
        assert c.roads_match
        runs = c.seed_runs["sky"]
        assert list(runs) == list(res.seed_groups["sky"])
        for m in METRICS:
            # Run seed1 is the plain sky2000, bit for bit: same roads, same binding.
            np.testing.assert_array_equal(runs["seed1"][m], c.per_episode["sky2000"][m])
            # A group beside them changes nothing for the plain agents.
            for name in ("passive", "sky2000", "lqr"):
                np.testing.assert_array_equal(c.per_episode[name][m], c_alone.per_episode[name][m])
            group = np.mean([runs[r][m] for r in runs], axis=0)
            np.testing.assert_array_equal(c.per_episode["sky"][m], group)
            assert c.stats["sky"][m] == summarize(group, c.per_episode["passive"][m])
            agg = c.seed_stats["sky"][m]
            assert agg is not None
            per_run = sorted(float(np.mean(runs[r][m])) for r in runs)
            assert agg.iqm == pytest.approx((per_run[1] + per_run[2]) / 2.0, rel=1e-12, abs=1e-15)
        # Against every plain agent, on the very rewards of the table, paired.
        assert list(c.seed_versus["sky"]) == ["passive", "sky2000", "lqr"]
        v = c.seed_versus["sky"]["lqr"]
        ref = c.per_episode["lqr"]["mean_reward"]
        expected = [100.0 * (np.mean(runs[r]["mean_reward"]) / abs(ref.mean()) + 1.0) for r in runs]
        assert v is not None
        np.testing.assert_allclose(v.per_seed, expected, rtol=1e-12)
        f, p = c.psd["sky"]
        np.testing.assert_array_equal(f, c.psd["sky2000"][0])
        assert np.all(p > 0)
    for c in alone.conditions:
        assert c.seed_runs == {} and c.seed_stats == {}
    assert alone.seed_groups == {}
    doc = to_dict(alone)
    assert all(
        set(a) == set(METRICS) | {"gap_closed"} for a in doc["conditions"][0]["agents"].values()
    )
    assert "run" not in episodes_csv(alone).splitlines()[0].split(",")
    assert "iqm" not in to_csv(alone).splitlines()[0].split(",")


@pytest.mark.integration
def test_seed_group_files_and_figures(law_group, tmp_path) -> None:
    res, _ = law_group
    written = {p.name for p in save(res, tmp_path)}
    assert {"reward_per_step.png", "metrics_vs_passive.png", "body_acc_psd.png"} <= written
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["conditions"][1]["agents"]["sky"]["seeds"] == 4
    assert "sky (4 seeds)" in (tmp_path / "results.md").read_text()


class _CountingOracle(Oracle):
    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.solved = 0

    def solve(self, *args, **kwargs):
        self.solved += 1
        return super().solve(*args, **kwargs)


def test_the_oracle_is_solved_per_condition_not_per_seed() -> None:
    sky = {
        f"s{i}": make_agent("skyhook", make_config(), c_sky=c)
        for i, c in enumerate((1500.0, 2500.0))
    }
    oracle = _CountingOracle(maxiter=3)
    res = evaluate(
        {"sky": SeedGroup(sky), "oracle": oracle},
        episodes=2,
        seed=7,
        conditions=[("C", 70.0), ("B", 100.0)],
        env_options={"episode_seconds": 0.5},
        progress=False,
        seed_resamples=500,
    )
    assert oracle.solved == 2  # one solve per condition, both runs scored against it
    for i, c in enumerate(res.conditions):
        assert len(c.oracle) == 2
        r = {
            n: float(np.mean(c.per_episode[n]["mean_reward"])) for n in ("sky", "passive", "oracle")
        }
        want = (r["sky"] - r["passive"]) / (r["oracle"] - r["passive"])
        assert res.gap_closed(i, "sky") == pytest.approx(want, rel=1e-12)
        runs = c.seed_runs["sky"]
        assert r["sky"] == pytest.approx(
            np.mean([np.mean(v["mean_reward"]) for v in runs.values()])
        )


def test_seed_group_errors() -> None:
    sky = make_agent("skyhook", make_config())
    with pytest.raises(ValueError, match="at least two runs, got 1"):
        SeedGroup({"seed0": sky})
    with pytest.raises(ValueError, match="run 'b' of a seed group has no predict"):
        SeedGroup({"a": sky, "b": object()})
    with pytest.raises(ValueError, match="no predict"):
        SeedGroup({"a": sky, "b": SeedGroup({"x": sky, "y": sky})})
    with pytest.raises(ValueError, match="non-empty"):
        SeedGroup({"a": sky, "": sky})
    group = SeedGroup({"a": sky, "b": sky})
    with pytest.raises(ValueError, match="reference 'passive' must be one agent"):
        evaluate({"passive": group}, episodes=1, progress=False)
    with pytest.raises(ValueError, match="seed_resamples"):
        evaluate({"g": group}, episodes=1, progress=False, seed_resamples=0)
    # A run that cannot read its env is refused before any episode runs, named.

    class OneChannel:
        observation_names = ("body_acc",)

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            raise AssertionError("never driven")

    bad = OneChannel()
    with pytest.raises(ValueError, match="agent 'g/b': bound to a 1-channel observation"):
        evaluate({"g": SeedGroup({"a": sky, "b": bad})}, episodes=1, progress=False)


def test_the_paired_comparison_sees_a_gain_the_road_spread_hides() -> None:
    """Runs 0.5 to 1.5 % better than a law on every road, over roads whose spread is far
    larger: the absolute interval straddles the law's mean, the paired one is the
    seeds' gains (hand-computed IQM 1.0 %), above 0, whatever roads a resample draws."""
    from roadenv.evaluation.harness import seed_group_versus

    rng = np.random.default_rng(5)
    law = -0.72 * (1.0 + 0.3 * rng.standard_normal(50))  # roads from -0.4 to -1.2
    gains = np.array([0.005, 0.008, 0.010, 0.012, 0.015])
    runs = {f"seed{s}": {"mean_reward": law * (1.0 - g)} for s, g in enumerate(gains)}
    absolute = seed_group_stats(runs, 4000)["mean_reward"]
    assert absolute is not None and absolute.ci95_iqm[0] < law.mean() < absolute.ci95_iqm[1]
    versus = seed_group_versus(runs, {"law": law, "bad": np.full(50, np.nan)}, 4000)
    v = versus["law"]
    assert versus["bad"] is None
    assert v is not None and v.relative and v.road_resampling == "shared"
    np.testing.assert_allclose(v.per_seed, 100.0 * gains, rtol=1e-12)
    assert v.iqm == pytest.approx(1.0, abs=1e-12)
    assert 0.5 - 1e-12 <= v.ci95_iqm[0] < 1.0 < v.ci95_iqm[1] <= 1.5 + 1e-12

    res = _synthetic_result()
    c = res.conditions[0]
    c.seed_versus = {"ppo": seed_group_versus(runs, {"passive": law}, 4000)}
    rec = to_dict(res)["conditions"][0]["agents"]["ppo"]["reward_versus"]["passive"]
    assert rec["iqm_pct"] == pytest.approx(1.0, abs=1e-12)
    assert rec["ci95_pct"][0] > 0 and len(rec["per_seed_pct"]) == 5
    md = to_markdown(res)
    assert "| passive | +1.00 [" in md and "| yes |" in md


def test_a_seed_groups_change_interval_is_paired_on_the_roads() -> None:
    """The figures' interval of a group's change against passive: the bootstrap of the
    per-run changes with passive drawn on the same roads, centred on the table's change."""
    res = _synthetic_result()
    c = res.conditions[0]
    assert c.change_ci95("passive", "body_acc_weighted_rms", "passive") is None
    runs = np.stack([per["body_acc_weighted_rms"] for per in c.seed_runs["ppo"].values()])
    ref = c.per_episode["passive"]["body_acc_weighted_rms"]
    agg = c.seed_stats["ppo"]["body_acc_weighted_rms"]
    want = aggregate_seeds(
        runs, ref, n_resamples=agg.n_resamples, road_resampling=SEED_ROAD_RESAMPLING
    )
    lo, hi = c.change_ci95("ppo", "body_acc_weighted_rms", "passive")
    assert (lo, hi) == want.ci95_mean
    assert lo < c.stats["ppo"]["body_acc_weighted_rms"].vs_passive_pct < hi
