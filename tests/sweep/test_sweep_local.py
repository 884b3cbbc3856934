"""Sweeps on a local Ray instance (one per module): a grid over seeds, a failing trial,
ASHA stopping a trial, and optuna with seeds."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from roadenv.cli.main import main
from roadenv.sweep import run_sweep
from roadenv.sweep.results import TAIL_COLUMNS
from tests.sweep.conftest import write_spec

pytestmark = [pytest.mark.integration, pytest.mark.usefixtures("local_ray")]

GRID = '[grid]\n"env.reward.tyre" = [0.3, 0.6]\n'


def _csv_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], [dict(zip(rows[0], r, strict=True)) for r in rows[1:]]


def test_grid_of_two_configurations_and_two_seeds(tmp_path: Path) -> None:
    import ray

    spec = write_spec(tmp_path / "grid.toml", 'seeds = [0, 1]\nsearch = "grid"', tail=GRID)
    out = tmp_path / "sweep"
    log = io.StringIO()
    res = run_sweep(spec, out, log=log)

    assert res.complete and len(res.rows) == 4
    assert [r["status"] for r in res.rows] == ["ok"] * 4
    header, rows = _csv_rows(out / "results.csv")
    assert header == ["trial", "config", "seed", "env.reward.tyre", *TAIL_COLUMNS]
    assert [(r["trial"], r["seed"], r["env.reward.tyre"]) for r in rows] == [
        ("c000-s0", "0", "0.3"),
        ("c000-s1", "1", "0.3"),
        ("c001-s0", "0", "0.6"),
        ("c001-s1", "1", "0.6"),
    ]
    doc = json.loads((out / "results.json").read_text())
    assert [t["trial"] for t in doc["trials"]] == [r["trial"] for r in rows]
    node_ids = {n["NodeID"] for n in ray.nodes()}
    for r, j in zip(rows, doc["trials"], strict=True):
        run = Path(r["run_dir"])
        assert run == out / "trials" / r["trial"]
        # A complete train.py run directory.
        for name in ("config.json", "command.txt", "model.zip", "vecnormalize.pkl",
                     "training.json", "learning_curve.png", "checkpoints/latest.json",
                     "eval/results.json", "eval/targets.json", "trial.json"):  # fmt: skip
            assert (run / name).is_file(), name
        cfg = json.loads((run / "config.json").read_text())
        assert cfg["seed"] == int(r["seed"]) and cfg["timesteps"] == 2048
        assert cfg["env_kwargs"]["reward"]["tyre"] == float(r["env.reward.tyre"])
        assert j["timesteps"] == json.loads((run / "training.json").read_text())["num_timesteps"]
        # reward, comfort and tyre load are the run's own evaluation against passive.
        ev = json.loads((run / "eval" / "results.json").read_text())["conditions"][0]["agents"]
        assert j["reward"] == ev["ppo"]["mean_reward"]["mean"]
        assert j["comfort_pct"] == ev["ppo"]["body_acc_weighted_rms"]["vs_passive_pct"]
        assert j["tyre_pct"] == ev["ppo"]["tire_force_rms"]["vs_passive_pct"]
        assert j["node"] in node_ids
    summary = (out / "summary.md").read_text()
    assert "| 0 | 0.3 | 2 / 2 |" in summary and "| 1 | 0.6 | 2 / 2 |" in summary
    conf = json.loads((out / "summary.json").read_text())["configurations"]
    for c in conf:
        mine = [t for t in doc["trials"] if t["config"] == c["config"]]
        assert c["metrics"]["reward"]["per_seed"] == pytest.approx(
            [t["reward"] for t in mine], rel=1e-12
        )
        assert c["metrics"]["comfort_pct"]["per_seed"] == pytest.approx(
            [t["comfort_pct"] for t in mine], rel=1e-9
        )
    assert (out / "front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = log.getvalue()
    assert "4 of 4 done (4 ok, 0 stopped), 0 running, 0 failed; best reward" in text
    assert "started c001-s1" in text


@pytest.mark.slow  # a Ray sweep end to end: test_grid_of_two_... covers it in CI
def test_failing_trial_is_an_error_row_and_the_sweep_goes_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = write_spec(tmp_path / "fail.toml", "seeds = [0]", tail=GRID)
    out = tmp_path / "sweep"
    # A file where trial c001-s0's run directory must go: that trial cannot run.
    (out / "trials").mkdir(parents=True)
    (out / "trials" / "c001-s0").write_text("in the way\n")
    code = main(["sweep", str(spec), "--out", str(out)])
    assert code == 1  # finished, with a failed trial
    _, rows = _csv_rows(out / "results.csv")
    by = {r["trial"]: r for r in rows}
    assert by["c000-s0"]["status"] == "ok" and by["c000-s0"]["reward"] != ""
    bad = by["c001-s0"]
    assert bad["status"] == "error" and bad["reward"] == "" and bad["node"] != ""
    assert bad["message"].startswith("FileExistsError") or "NotADirectory" in bad["message"]
    assert "\n" not in bad["message"]
    assert "c001-s0 (error)" in (out / "summary.md").read_text()
    err = capsys.readouterr().err
    assert "c001-s0 error on node" in err and "1 failed" in err


@pytest.mark.slow  # a Ray sweep end to end: test_grid_of_two_... covers it in CI
def test_asha_stops_the_worse_trial(tmp_path: Path) -> None:
    """Trials run one at a time; at the first rung (1,024 steps) the second trial's
    validation reward (tyre weight 5, on its own reward) is far below the first's."""
    spec = write_spec(
        tmp_path / "asha.toml",
        'seeds = [0]\nscheduler = "asha"\n[asha]\ngrace_period = 1024\nreduction_factor = 2',
        extra_train="eval_freq = 1024",
        tail='[grid]\n"env.reward.tyre" = [0.3, 5.0]\n',
    )
    res = run_sweep(spec, tmp_path / "sweep", max_concurrent=1, progress=False)
    assert res.complete
    by = {r["trial"]: r for r in res.rows}
    assert by["c000-s0"]["status"] == "ok" and by["c000-s0"]["timesteps"] == 2048
    stopped = by["c001-s0"]
    assert stopped["status"] == "stopped"
    assert stopped["timesteps"] == 1024 and stopped["reward"] is None
    assert stopped["val_metric"] < by["c000-s0"]["val_metric"]
    run = Path(stopped["run_dir"])
    assert (run / "checkpoints" / "latest.json").is_file() and not (run / "model.zip").exists()


@pytest.mark.slow  # a Ray sweep end to end: test_grid_of_two_... covers it in CI
def test_optuna_runs_each_configuration_once_per_seed(tmp_path: Path) -> None:
    spec = write_spec(
        tmp_path / "optuna.toml",
        'seeds = [0, 1]\nsearch = "optuna"\nsamples = 1\nsearch_seed = 3',
        extra_train="eval_freq = 1024",
        tail="[space]\nlearning_rate = { low = 1e-4, high = 1e-3, log = true }\n",
    )
    res = run_sweep(spec, tmp_path / "sweep", progress=False)
    assert res.complete and [r["status"] for r in res.rows] == ["ok", "ok"]
    assert {r["seed"] for r in res.rows} == {0, 1}
    lrs = {r["learning_rate"] for r in res.rows}
    assert len(lrs) == 1 and 1e-4 <= lrs.pop() <= 1e-3
    assert {r["config"] for r in res.rows} == {0}
    for r in res.rows:
        cfg = json.loads((Path(r["run_dir"]) / "config.json").read_text())
        assert cfg["hyperparameters"]["learning_rate"] == r["learning_rate"]
        assert Path(r["run_dir"]).name == f"{r['trial']}" and r["trial"].endswith(f"-s{r['seed']}")


#: A listening socket's local address in /proc/net/tcp and tcp6: 127.0.0.1, ::ffff:127.0.0.1, ::1.
_LOOPBACK_HEX = {"0100007F", "0000000000000000FFFF00000100007F", "00000000000000000000000001000000"}


def _listeners() -> dict[int, set[str]]:
    """Port -> the local addresses (hex, as the kernel lists them) listening on it."""
    out: dict[int, set[str]] = {}
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(name).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A":  # LISTEN
                host, port = local.split(":")
                out.setdefault(int(port, 16), set()).add(host)
    return out


def test_the_local_instance_listens_on_127_0_0_1_only() -> None:
    """run_sweep's local Ray (init_local_ray, as the fixture starts it): its GCS, raylet and
    object manager listen on the loopback interface only; Ray's switch is restored."""
    import os

    import ray
    from ray._private import ray_constants

    from roadenv.sweep.driver import RAY_CLUSTER_SWITCH

    host, _, port = ray.get_runtime_context().gcs_address.rpartition(":")
    assert host == "127.0.0.1"
    assert RAY_CLUSTER_SWITCH not in os.environ and ray_constants.ENABLE_RAY_CLUSTER
    if not Path("/proc/net/tcp").is_file():
        pytest.skip("no /proc/net/tcp on this system")
    node = next(n for n in ray.nodes() if n["Alive"])
    assert node["NodeManagerAddress"] == "127.0.0.1"
    listening = _listeners()
    for p in (int(port), node["NodeManagerPort"], node["ObjectManagerPort"]):
        assert listening[p] and listening[p] <= _LOOPBACK_HEX, (p, listening[p])
