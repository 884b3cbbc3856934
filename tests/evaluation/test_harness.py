"""The evaluation harness: common roads, masking after the first episode, statistics, layout."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from agents import make_agent
from roadenv.comfort import vdv_of_weighted
from roadenv.envs.config import make_config
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.evaluation import (
    METRICS,
    evaluate,
    parse_conditions,
    rollout,
    save,
    to_csv,
    to_json,
    to_markdown,
)
from roadenv.evaluation.rollout import env_for
from roadenv.evaluation.seeds import check_evaluation_seeds, check_tuning_seeds

SHORT = {"episode_seconds": 3.0}


@pytest.fixture(scope="module")
def result_two_conditions():
    return evaluate(
        _agents(),
        episodes=8,
        seed=0,
        conditions=[("C", 70.0), ("D", 50.0)],
        env_options=SHORT,
        progress=False,
    )


def _agents() -> dict:
    # Skyhook at a textbook comfort gain (the tuned one trades comfort for tyre load).
    return {
        "skyhook": make_agent("skyhook", make_config(), c_sky=2500.0),
        "lqr": make_agent("lqr", make_config(obs_mode="full")),
        "soft": make_agent("soft", make_config()),
    }


def _single_env_metrics(agent, seed: int, **options) -> dict[str, float]:
    """The metrics of one episode driven through the single env, step by step."""
    env = RoadRideEnv(**options)
    obs, info = env.reset(seed=seed)
    f0 = env.config.vehicle.static_tyre_load
    rec: dict[str, list] = {k: [] for k in ("aw", "acc", "roll", "tf", "d", "bump", "r", "e")}
    terminated = False
    while True:
        action, _ = agent.predict(obs)
        obs, r, term, trunc, info = env.step(action)
        rec["aw"].append(info["weighted_acc"])
        rec["acc"].append(info["body_acc"])
        rec["roll"].append(info["roll"])
        rec["tf"].append(info["tire_force"])
        rec["d"].append(info["deflection"])
        rec["bump"].append(info["bump_force"] != 0)
        rec["r"].append(r)
        rec["e"].append(info["damper_energy"])
        if term or trunc:
            terminated = term
            break
    aw = np.array(rec["aw"])
    tf = np.array(rec["tf"])
    bump = np.array(rec["bump"])
    prev = np.vstack([np.zeros((1, 4), bool), bump[:-1]])
    return {
        "body_acc_weighted_rms": float(np.sqrt(np.mean(aw**2))),
        "body_acc_rms": float(np.sqrt(np.mean(np.square(rec["acc"])))),
        "vdv": float(vdv_of_weighted(aw, env.config.control_hz)),
        "roll_rms": float(np.sqrt(np.mean(np.square(rec["roll"])))),
        "tire_force_rms_FL": float(np.sqrt(np.mean(tf[:, 0] ** 2))),
        "tire_load_rel_rms": float(np.mean(np.sqrt(np.mean((tf / f0) ** 2, axis=0)))),
        "deflection_max": float(np.abs(rec["d"]).max()),
        "bump_contacts": float(np.sum(bump & ~prev)),
        "mean_reward": float(np.mean(rec["r"])),
        "damper_energy": float(np.sum(rec["e"])),
        "terminated": float(terminated),
        "steps": float(len(rec["r"])),
    }


def test_rollout_equals_single_env_episodes_including_early_termination() -> None:
    # Soft dampers on a class-E road at 40 km/h terminate some episodes early: the batched rollout
    # must count each env's first episode only, exactly as a single env sees it.
    options = {"road_class": "E", "speed_kmh": 40.0, "episode_seconds": 3.0}
    env = env_for(8, options)
    agent = make_agent("soft", env)
    r = rollout(agent, env, seed=40)
    assert r.metrics["terminated"].any(), "the case must include a terminated episode"
    assert not r.metrics["terminated"].all()
    for i in range(8):
        ref = _single_env_metrics(agent, 40 + i, **options)
        assert r.lengths[i] == ref.pop("steps")
        for name, value in ref.items():
            assert r.metrics[name][i] == pytest.approx(value, rel=1e-9, abs=1e-12), (i, name)


def test_skyhook_beats_passive_on_comfort(result_two_conditions) -> None:
    for cond in result_two_conditions.conditions:
        st = cond.stats["skyhook"]["body_acc_weighted_rms"]
        assert st.vs_passive_pct < -10.0
        assert st.p_value is not None and st.p_value < 0.01
        sky = cond.per_episode["skyhook"]["body_acc_weighted_rms"]
        pas = cond.per_episode["passive"]["body_acc_weighted_rms"]
        assert np.all(sky < pas)


def test_tuned_lqr_beats_passive_on_reward(result_two_conditions) -> None:
    # Tuned on seeds 1000+, scored here on seeds 0..7 at the tuning condition.
    st = result_two_conditions.condition("C", 70.0).stats["lqr"]["mean_reward"]
    assert st.vs_passive_pct > 3.0 and st.p_value < 0.01


def test_same_seed_same_numbers_and_common_roads(result_two_conditions) -> None:
    again = evaluate(
        _agents(),
        episodes=8,
        seed=0,
        conditions=[("C", 70.0), ("D", 50.0)],
        env_options=SHORT,
        progress=False,
    )
    assert to_json(again) == to_json(result_two_conditions)
    for cond in again.conditions:
        assert cond.roads_match  # lqr reads the full observation: same roads
    other = evaluate({}, episodes=8, seed=100, env_options=SHORT, progress=False)
    a = other.conditions[0].per_episode["passive"]["body_acc_weighted_rms"]
    b = result_two_conditions.conditions[0].per_episode["passive"]["body_acc_weighted_rms"]
    assert not np.allclose(a, b)


def test_json_layout(result_two_conditions) -> None:
    doc = json.loads(to_json(result_two_conditions))
    assert [c["road_class"] for c in doc["conditions"]] == ["C", "D"]
    assert [c["speed_kmh"] for c in doc["conditions"]] == [70.0, 50.0]
    for cond in doc["conditions"]:
        assert list(cond["agents"]) == ["passive", "skyhook", "lqr", "soft"]
        assert cond["active_bound_reward"] is None and cond["oracle"] is None
        for agent, metrics in cond["agents"].items():
            assert metrics.pop("gap_closed") is None  # no oracle in this evaluation
            assert set(metrics) == set(METRICS)
            for m, st in metrics.items():
                assert set(st) == {"mean", "ci95", "vs_passive_pct", "p_value"}
                assert isinstance(st["ci95"], list) and len(st["ci95"]) == 2
                if st["mean"] is not None and st["ci95"][0] is not None:
                    assert st["ci95"][0] <= st["mean"] <= st["ci95"][1], (agent, m)
            ref = metrics["body_acc_weighted_rms"]
            if agent == "passive":
                assert ref["vs_passive_pct"] == 0.0 and ref["p_value"] is None
            else:
                assert 0.0 <= ref["p_value"] <= 1.0
    assert set(doc["summary"]["skyhook"]) == {"C 70 km/h", "D 50 km/h"}
    assert doc["seeds"] == [0, 7]
    assert doc["agents"]["lqr"]["env_options"]["obs_mode"] == "full"


def test_vs_passive_and_ci_definitions(result_two_conditions) -> None:
    from scipy import stats

    cond = result_two_conditions.conditions[0]
    x = cond.per_episode["skyhook"]["vdv"]
    p = cond.per_episode["passive"]["vdv"]
    st = cond.stats["skyhook"]["vdv"]
    assert st.mean == pytest.approx(x.mean())
    assert st.vs_passive_pct == pytest.approx(100 * (x.mean() - p.mean()) / p.mean())
    assert st.p_value == pytest.approx(stats.ttest_rel(x, p).pvalue)
    half = stats.t.ppf(0.975, 7) * x.std(ddof=1) / math.sqrt(8)
    assert st.ci95[1] - st.ci95[0] == pytest.approx(2 * half)


def test_markdown_and_csv(result_two_conditions) -> None:
    md = to_markdown(result_two_conditions)
    assert "### Road class C, 70 km/h" in md and "### Road class D, 50 km/h" in md
    assert "### Summary" in md
    assert md.count("| skyhook |") == 3
    csv_text = to_csv(result_two_conditions)
    lines = csv_text.strip().splitlines()
    assert lines[0].startswith("road_class,speed_kmh,agent,metric")
    assert len(lines) == 1 + 2 * 4 * len(METRICS)


@pytest.mark.integration
def test_save_writes_every_file(tmp_path, result_two_conditions) -> None:
    written = save(result_two_conditions, tmp_path / "out")
    names = sorted(p.name for p in written)
    assert names == sorted(
        [
            "results.md",
            "results.csv",
            "results.json",
            "episodes.csv",
            "metrics_vs_passive.png",
            "body_acc_psd.png",
            "comfort_vs_tyre.png",
            "reward_per_step.png",
        ]
    )
    for p in written:
        assert p.stat().st_size > 0
    assert not list((tmp_path / "out").glob(".*tmp*"))


def test_seed_separation() -> None:
    assert check_evaluation_seeds(0, 50) == range(0, 50)
    with pytest.raises(ValueError, match="overlap the tuning seeds"):
        check_evaluation_seeds(990, 20)
    with pytest.raises(ValueError, match="overlap the tuning seeds"):
        evaluate({}, episodes=4, seed=1000, progress=False)
    assert check_tuning_seeds(1000, 32) == range(1000, 1032)
    with pytest.raises(ValueError, match="tuning seeds must lie"):
        check_tuning_seeds(0, 32)


def test_bad_arguments_fail_before_work() -> None:
    with pytest.raises(ValueError, match="road_class"):
        evaluate({}, episodes=2, conditions=[("Z", 70.0)], progress=False)
    with pytest.raises(ValueError, match="conditions set them"):
        evaluate({}, episodes=2, env_options={"road_class": "D"}, progress=False)
    with pytest.raises(ValueError, match="no predict"):
        evaluate({"x": object()}, episodes=2, progress=False)
    with pytest.raises(ValueError, match="episodes"):
        evaluate({}, episodes=0, progress=False)


def test_parse_conditions() -> None:
    assert parse_conditions("C:70, b:100,D:50") == [("C", 70.0), ("B", 100.0), ("D", 50.0)]
    for bad in ("C70", "C:fast", "", "C:70,C:70", "Q:70"):
        with pytest.raises(ValueError):
            parse_conditions(bad)


def test_every_law_commands_the_evaluated_cars_damper_range() -> None:
    # The harness re-binds each law to the env it drives, so a law bound to the default
    # car follows the evaluated car's damper range (300..4000 here), as the passive
    # reference the harness adds does.
    car = {"vehicle": {"c_max": 4000.0}, "episode_seconds": 1.0}
    auto = evaluate({}, episodes=2, env_options=car, progress=False, psd=False)
    own = make_agent("hard", make_config(**car))
    default = make_agent("hard", make_config())  # bound to the default 300..5000 car
    ref = evaluate(
        {"passive": make_agent("passive", make_config(**car)), "own": own, "default": default},
        episodes=2,
        env_options=car,
        progress=False,
        psd=False,
    )
    per = ref.conditions[0].per_episode
    np.testing.assert_array_equal(
        auto.conditions[0].per_episode["passive"]["body_acc_weighted_rms"],
        per["passive"]["body_acc_weighted_rms"],
    )
    np.testing.assert_array_equal(per["own"]["mean_reward"], per["default"]["mean_reward"])
    env = env_for(2, car)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(default.bind(env).predict(obs)[0], 1.0)  # c_max of this car


def test_tradeoff_figure_puts_each_agent_at_its_changes(result_two_conditions) -> None:
    from roadenv.evaluation.figures import plot_comfort_vs_tyre

    res = result_two_conditions
    fig = plot_comfort_vs_tyre(res)
    assert len(fig.axes) == len(res.conditions)
    for ax, cond in zip(fig.axes, res.conditions, strict=True):
        points = sorted(
            (round(float(x), 9), round(float(y), 9))
            for line in ax.lines
            if line.get_marker() == "o"
            for x, y in zip(line.get_xdata(), line.get_ydata(), strict=True)
        )
        expected = sorted(
            (
                round(cond.stats[a]["tire_load_rel_rms"].vs_passive_pct, 9),
                round(cond.stats[a]["body_acc_weighted_rms"].vs_passive_pct, 9),
            )
            for a in res.agents
        )
        assert points == expected
        assert (0.0, 0.0) in points  # passive is the origin


def test_one_set_of_ride_metric_names() -> None:
    """roadenv simulate and the evaluation name and unit a shared metric the same way."""
    from roadenv.comfort.metrics import RIDE_METRICS
    from roadenv.vehicle.simulate import ride_metrics, simulate, sine_profile

    shared = set(METRICS) & set(RIDE_METRICS)
    assert {"body_acc_weighted_rms", "vdv", "tire_load_rel_rms", "deflection_max"} <= shared
    for name in shared:
        assert METRICS[name][0] == RIDE_METRICS[name][0], name
    response = simulate(sine_profile(1.5, (1, 1, 1, 1), duration=2.0, fs=500.0), 2300.0)
    keys = set(ride_metrics(response)) - {"duration", "fs", "skip", "corners"}
    assert keys <= set(RIDE_METRICS), keys - set(RIDE_METRICS)


def _error_bar_ends(container) -> tuple[tuple[float, float], tuple[float, float]]:
    """(x interval, y interval) drawn by one ``errorbar`` call."""
    xs, ys = container.lines[2]  # the x then the y bar segments
    (x0, _), (x1, _) = xs.get_segments()[0]
    (_, y0), (_, y1) = ys.get_segments()[0]
    return (x0, x1), (y0, y1)


def test_tradeoff_intervals_are_paired_and_passive_has_none(result_two_conditions) -> None:
    """The error bars are the t intervals of the per-road changes against passive (what
    the tables' paired t-tests see), not the unpaired intervals of the means."""
    from scipy import stats as sps

    from roadenv.evaluation.figures import plot_comfort_vs_tyre

    res = result_two_conditions
    fig = plot_comfort_vs_tyre(res)
    for ax, cond in zip(fig.axes, res.conditions, strict=True):
        bars = {c.get_label(): c for c in ax.containers}
        assert not bars["passive"].has_xerr and not bars["passive"].has_yerr
        ref = cond.per_episode["passive"]
        for agent in res.agents[1:]:
            got = _error_bar_ends(bars[agent])
            for axis, metric in enumerate(("tire_load_rel_rms", "body_acc_weighted_rms")):
                d = cond.per_episode[agent][metric] - ref[metric]
                t = sps.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size)
                want = 100.0 * (d.mean() + np.array([-t, t])) / abs(ref[metric].mean())
                np.testing.assert_allclose(got[axis], want, rtol=1e-9)
                unpaired = np.asarray(cond.stats[agent][metric].ci95)
                assert not np.allclose(want, 100.0 * (unpaired / abs(ref[metric].mean()) - 1))


def test_the_evaluations_progress_is_plain_lines_in_a_log(capsys) -> None:
    """stderr is not a terminal here: the progress is lines, flushed as the job runs."""
    evaluate({}, episodes=2, env_options={"episode_seconds": 0.2}, progress=True, psd=False)
    lines = capsys.readouterr().err.splitlines()
    assert lines and lines[-1].startswith("evaluate: 1/1 agents (100 %)")
    assert lines[-1].endswith("; C 70 km/h: passive")
