"""Table 2 reproduction: the paper's pattern, the Difference formula, the spectral check."""

from __future__ import annotations

import json

import numpy as np
import pytest

from roadenv.vehicle.table2 import (
    ROW_KEYS,
    ROWS,
    Table2Config,
    expected_rms,
    mean_ci,
    paper_difference,
    road_profile,
    run_table2,
)


@pytest.fixture(scope="module")
def result():
    return run_table2(Table2Config(seeds=2, duration=40.0, skip=5.0))


def _diff(summary: list[dict], key: str) -> float:
    return next(s for s in summary if s["key"] == key)["difference_pct"]


def test_two_seeds_show_the_papers_pattern(result) -> None:
    s = result.summary()
    # Left-side tyre forces and pitch: nearly unchanged (the left tracks are identical).
    for key in ("ft_fl_rms", "ft_rl_rms", "pitch_rms"):
        assert abs(_diff(s, key)) < 3.0, key
    # Roll and right-side tyre forces: much larger with compensation.
    for key in ("roll_rms", "ft_fr_rms", "ft_rr_rms"):
        assert _diff(s, key) > 30.0, key
    # Body acceleration (weighted and unweighted) larger with compensation.
    assert _diff(s, "ac_rms_wk") > 5.0 and _diff(s, "ac_rms") > 5.0
    # Compensated right tyres carry the left tyres' load variation (same PSD).
    row = {x["key"]: x for x in s}
    assert row["ft_fr_rms"]["with_mean"] == pytest.approx(row["ft_fl_rms"]["with_mean"], rel=0.05)


def test_common_random_numbers_left_tracks_identical() -> None:
    cfg = Table2Config(seeds=2, duration=5.0, skip=1.0)
    a, b = road_profile(cfg, 7, False), road_profile(cfg, 7, True)
    np.testing.assert_array_equal(a.heights[[0, 2]], b.heights[[0, 2]])  # FL, RL
    assert not np.allclose(a.heights[1], b.heights[1])  # FR differs


def test_simulation_agrees_with_the_spectral_expectation(result) -> None:
    """Two 35 s records per column: each RMS within 8 % of its infinite-seed value."""
    for values, theory in ((result.without, result.theory_without),
                           (result.with_, result.theory_with)):  # fmt: skip
        np.testing.assert_allclose(values.mean(axis=0), theory, rtol=0.08)


def test_expected_rms_of_a_single_cosine_is_closed_form() -> None:
    """Spectral formula vs. a hand-made one-bin road: heave acc RMS = |H| A / sqrt(2)."""
    from roadenv.vehicle import model
    from roadenv.vehicle.params import VehicleParams

    cfg = Table2Config(seeds=2, duration=5.0, skip=1.0)
    prof = road_profile(cfg, 0, True)
    n0 = prof.target_n[50]
    dn = float(np.mean(np.diff(prof.target_n)))
    gd = np.zeros_like(prof.target_psd)
    gd[50] = 1e-4
    coh = np.ones_like(gd)  # left == right: heave and pitch only

    class OneBin:
        target_n, target_psd, target_coherence, speed = prof.target_n, gd, coh, prof.speed

    rms = expected_rms(OneBin(), compensate=True)  # type: ignore[arg-type]
    p = VehicleParams()
    f = prof.speed * n0
    h = model.state_space(p).frequency_response(np.array([f]))[0]
    u = np.array([1, 1, 1, 1]) * np.exp(-2j * np.pi * f * p.wheelbase / prof.speed) ** np.array(
        [0, 0, 1, 1]
    )
    amp = np.sqrt(2 * gd[50] * dn)  # cosine amplitude of a bin of variance Gd dn
    assert rms[0] == pytest.approx(abs(h[0] @ u) * amp / np.sqrt(2), rel=1e-12)
    assert rms[ROW_KEYS.index("roll_rms")] == pytest.approx(0.0, abs=1e-15)


def test_paper_difference_is_relative_to_with_compensation() -> None:
    """Checked row by row against the paper's printed Difference column."""
    printed = {r.key: r.paper_difference for r in ROWS}
    recomputed = {r.key: paper_difference(r.paper_without, r.paper_with) for r in ROWS}
    assert recomputed["ac_rms"] == pytest.approx(10.855, abs=1e-3)  # printed 10.8 (truncated)
    assert recomputed["roll_rms"] == pytest.approx(46.47, abs=1e-2)  # printed 46.4 (truncated)
    for key in ("ac_rms", "roll_rms", "ft_fl_rms", "ft_rl_rms", "pitch_rms"):
        assert abs(recomputed[key] - printed[key]) < 0.1, key
    # Relative to WITHOUT it would be 12.2 % and 86.8 %: not what the paper prints.
    assert 100 * (0.4081 - 0.3638) / 0.3638 == pytest.approx(12.18, abs=0.01)
    # FR and RR: the printed 32.7 / 31.4 match neither basis; 32.4 / 31.7 is the formula's.
    assert recomputed["ft_fr_rms"] == pytest.approx(32.44, abs=0.01)
    assert recomputed["ft_rr_rms"] == pytest.approx(31.74, abs=0.01)
    assert 100 * (1010.0 - 682.4) / 682.4 == pytest.approx(48.0, abs=0.05)


def test_mean_ci_uses_student_t() -> None:
    mean, half = mean_ci(np.array([1.0, 2.0, 3.0]))
    assert mean == 2.0 and half == pytest.approx(4.302653 * 1.0 / np.sqrt(3), rel=1e-6)


def test_outputs_markdown_and_json(result) -> None:
    md = result.to_markdown()
    assert md.count("\n|") == len(ROWS) + 2  # header, separator, rows
    assert "0.4081" in md and "Wk-weighted" in md
    d = json.loads(json.dumps(result.to_dict()))
    assert [r["key"] for r in d["rows"]] == list(ROW_KEYS)
    assert d["seeds"] == [0, 1] and len(d["per_seed"]["with"]["roll_rms"]) == 2


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"seeds": 1}, "seeds"), ({"seeds": 0}, "seeds"), ({"skip": 99.5}, "skip"),
     ({"road_class": "Z"}, "road_class"), ({"fs": -1.0}, "fs"), ({"first_seed": -1}, "first")],
)  # fmt: skip
def test_config_validation(kwargs, name) -> None:
    with pytest.raises(ValueError, match=name):
        Table2Config(**kwargs)
