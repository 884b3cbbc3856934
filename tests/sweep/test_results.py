"""The sweep's files from synthetic trials (no Ray): rows, summary over seeds, the front."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from roadenv.sweep import parse_spec
from roadenv.sweep.plots import pareto_front
from roadenv.sweep.results import make_row, summarize, write_results, write_summary

SPEC = parse_spec(
    {
        "seeds": [0, 1, 2, 3, 4],
        "train": {"preset": "ppo-fast", "eval_episodes": 3},
        "grid": {"env.reward.tyre": [0.3, 0.6]},
    },
    source="synthetic.toml",
)


def _record(name: str, wk_scale: float, reward: float) -> dict:
    """Three test roads: passive Wk 1, 2, 3 (mean 2); the policy's is ``wk_scale`` times."""
    wk_passive = [1.0, 2.0, 3.0]
    return {
        "trial": name,
        "status": "ok",
        "node": "n" * 56,
        "reward": reward,
        "comfort_pct": 100.0 * (wk_scale - 1.0),
        "tyre_pct": 2.0,
        "timesteps": 4096,
        "per_road": {
            "policy": {
                "mean_reward": [reward - 0.1, reward, reward + 0.1],
                "body_acc_weighted_rms": [wk_scale * w for w in wk_passive],
                "tire_force_rms": [1.02, 2.04, 3.06],
            },
            "passive": {
                "mean_reward": [-1.0, -1.0, -1.0],
                "body_acc_weighted_rms": wk_passive,
                "tire_force_rms": [1.0, 2.0, 3.0],
            },
        },
        "baselines": {"lqr": {"reward": -0.87, "comfort_pct": -16.7, "tyre_pct": 6.6}},
    }


def _rows_and_records() -> tuple[list[dict], dict[str, dict]]:
    rows, records = [], {}
    # Configuration 0: five seeds with Wk -10, -20, -5, -30, -15 % (sorted -30 -20 -15 -10 -5:
    # IQM of 5, rliable's convention, is the mean of the middle three: -15).
    for seed, scale, reward in zip(
        range(5), (0.9, 0.8, 0.95, 0.7, 0.85), (-0.9, -0.8, -0.95, -0.7, -0.85), strict=True
    ):
        name = f"c000-s{seed}"
        rec = _record(name, scale, reward)
        records[name] = rec
        rows.append(
            make_row(SPEC, name, 0, seed, {"env.reward.tyre": 0.3}, "ok", f"/x/{name}", record=rec)
        )
    # Configuration 1: one ok seed, one stopped by ASHA, one error.
    rec = _record("c001-s0", 0.9, -0.9)
    records["c001-s0"] = rec
    rows.append(
        make_row(SPEC, "c001-s0", 1, 0, {"env.reward.tyre": 0.6}, "ok", "/x/c001-s0", record=rec)
    )
    rows.append(make_row(SPEC, "c001-s1", 1, 1, {"env.reward.tyre": 0.6}, "stopped", "/x/c001-s1",
                         node="m" * 56, timesteps=1024, val_metric=-3.5))  # fmt: skip
    rows.append(make_row(SPEC, "c001-s2", 1, 2, {"env.reward.tyre": 0.6}, "error", "/x/c001-s2",
                         message="FileExistsError: [Errno 17] File exists"))  # fmt: skip
    return rows, records


def test_summary_aggregates_the_ok_seeds_of_each_configuration() -> None:
    rows, records = _rows_and_records()
    s0, s1 = summarize(rows, records, SPEC, n_resamples=2000)
    assert s0.n_ok == 5 and s1.n_ok == 1 and s1.statuses == ("ok", "stopped", "error")
    wk = s0.metrics["comfort_pct"]
    assert wk.per_seed == pytest.approx((-10.0, -20.0, -5.0, -30.0, -15.0))
    assert wk.per_seed == pytest.approx(tuple(r["comfort_pct"] for r in rows[:5]))
    assert wk.iqm == pytest.approx(-15.0) and wk.mean == pytest.approx(-16.0)
    assert wk.ci95_iqm[0] < -15.0 < wk.ci95_iqm[1]
    assert s0.metrics["reward"].iqm == pytest.approx(-0.85)
    assert s0.metrics["tyre_pct"].per_seed == pytest.approx((2.0,) * 5)
    assert s1.metrics["comfort_pct"].per_seed == pytest.approx((-10.0,))
    assert s0.baselines == {"lqr": pytest.approx((-16.7, 6.6, -0.87))}


def test_results_and_summary_files(tmp_path: Path) -> None:
    rows, records = _rows_and_records()
    write_results(tmp_path, SPEC, rows)
    files = write_summary(tmp_path, SPEC, rows, records)
    assert [f.name for f in files] == ["summary.md", "summary.json", "front.png"]
    with open(tmp_path / "results.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    doc = json.loads((tmp_path / "results.json").read_text())
    assert (
        [r["trial"] for r in table]
        == [r["trial"] for r in doc["trials"]]
        == [r["trial"] for r in rows]
    )
    stopped = next(r for r in table if r["status"] == "stopped")
    assert (
        stopped["reward"] == "" and stopped["timesteps"] == "1024" and stopped["node"] == "m" * 56
    )
    err = next(r for r in doc["trials"] if r["status"] == "error")
    assert err["reward"] is None and err["message"].startswith("FileExistsError")
    md = (tmp_path / "summary.md").read_text()
    assert "| 0 | 0.3 | 5 / 5 | -0.85 [" in md and "| 1 | 0.6 | 1 / 3 |" in md
    assert "c001-s1 (stopped), c001-s2 (error)" in md and "| lqr | -0.87 | -16.7 | +6.6 |" in md
    assert (tmp_path / "front.png").read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((tmp_path / "summary.json").read_text())["configurations"]
    assert summary[0]["metrics"]["comfort_pct"]["iqm"] == pytest.approx(-15.0)
    assert summary[0]["metrics"]["comfort_pct"]["seeds"] == 5


def test_pareto_front() -> None:
    x = np.array([1.0, 2.0, 0.5, 3.0, 2.0])
    y = np.array([-5.0, -10.0, 0.0, -9.0, -12.0])
    # (0.5, 0) and (1, -5) and (2, -12) are on the front; (2, -10), (3, -9) are beaten.
    assert pareto_front(x, y).tolist() == [2, 0, 4]


def test_make_row_rejects_an_unknown_status() -> None:
    with pytest.raises(ValueError, match="status must be one of ok, stopped, error"):
        make_row(SPEC, "t", 0, 0, {}, "running", "/x")
