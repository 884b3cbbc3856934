"""One trial of a sweep, inside a Ray worker: one ordinary ``train.py`` run.

:func:`run_trial` is the Ray Tune function trainable. It builds the trial's
:class:`~roadenv.training.TrainConfig` and :class:`~roadenv.training.RunOptions`
from the spec (:meth:`~roadenv.sweep.spec.SweepSpec.build`), trains and evaluates
with :func:`roadenv.training.train_and_evaluate`, as ``train.py`` does, in
``OUT/trials/NAME`` (its own run directory, with its config, model, checkpoints,
learning curve and evaluation on the test roads, as ``train.py`` writes them),
reports every periodic validation to Ray Tune (what ASHA and optuna rank), and
writes ``trial.json``.

Faults:

- a run directory with a checkpoint resumes from it (``train(..., resume=True)``,
  the ``--resume`` machinery), so a trial interrupted by a killed driver or a lost
  node goes on from its last checkpoint when Ray Tune restarts it;
- a run directory whose ``trial.json`` says ``ok`` is finished: the trial reports
  it again and trains nothing;
- an exception is written to ``trial.json`` (status ``error``, its message) and
  raised again, so that Ray Tune records the trial as failed and goes on.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import time
import traceback
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from roadenv._io import atomic_write_text
from roadenv.sweep.spec import METRICS, SweepSpec, Trial, spec_from_json

TRIALS_DIR = "trials"
RECORD = "trial.json"
TRIAL_LOG = "trial.log"
LOCK = ".trial.lock"
RECORD_VERSION = 1
#: Per-road metrics kept in ``trial.json`` (for the seed aggregation of the summary).
PER_ROAD_METRICS = ("mean_reward", "body_acc_weighted_rms", "tire_force_rms")


def trial_from_config(spec: SweepSpec, config: Mapping[str, Any]) -> Trial:
    """The trial of a Ray Tune config: a grid/random ``trial`` entry, or optuna's point."""
    if "trial" in config:
        return Trial.from_dict(config["trial"])
    return spec.optuna_trial(dict(config["point"]), int(config.get("__trial_index__", 0)))


def read_record(run_dir: str | Path) -> dict[str, Any] | None:
    """The ``trial.json`` of a run directory, or None if it has none (or an unreadable one)."""
    path = Path(run_dir) / RECORD
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _last_validation(run_dir: Path, column: str) -> float:
    from roadenv.training.callbacks import VALIDATION_CSV, read_csv

    val = read_csv(run_dir / VALIDATION_CSV)
    if not val or column not in val or val[column].size == 0:
        return math.nan
    return float(val[column][-1])


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _evaluation_record(result: Any, agent: str) -> dict[str, Any]:
    """Scores of the trial's policy and of the baselines on its test roads (condition 0)."""
    c = result.conditions[0]
    out: dict[str, Any] = {
        "condition": [c.road_class, c.speed_kmh],
        "test_roads": [result.seed, result.seed + result.episodes - 1],
        "per_road": {
            name: {m: [float(v) for v in c.per_episode[name][m]] for m in PER_ROAD_METRICS}
            for name in (agent, result.reference)
        },
        "baselines": {},
    }
    for name in result.agents:
        st = c.stats[name]
        scores = {
            "reward": _finite(st["mean_reward"].mean),
            "comfort_pct": _finite(st["body_acc_weighted_rms"].vs_passive_pct),
            "tyre_pct": _finite(st["tire_force_rms"].vs_passive_pct),
        }
        if name == agent:
            out.update(scores)
        elif name != result.reference:
            out["baselines"][name] = scores
    out["per_road"]["policy"] = out["per_road"].pop(agent)
    return out


def final_report(spec: SweepSpec, record: Mapping[str, Any]) -> dict[str, Any]:
    """What a finished trial reports to Ray Tune (the record travels along as JSON)."""
    val = record.get("val_metric")
    return {
        "timesteps": int(record.get("timesteps") or 0),
        spec.tune_metric: math.nan if val is None else float(val),
        "node": record.get("node") or "",
        "final": 1,
        "reward": record.get("reward"),
        "comfort_pct": record.get("comfort_pct"),
        "tyre_pct": record.get("tyre_pct"),
        "record": json.dumps(record),
    }


def run_trial(config: dict[str, Any], *, spec_json: str, out_dir: str) -> None:
    """The Ray Tune function trainable of a sweep (see the module docstring)."""
    import ray
    from ray import tune

    spec = spec_from_json(spec_json)
    trial = trial_from_config(spec, config)
    run = Path(out_dir) / TRIALS_DIR / trial.name
    node = ray.get_runtime_context().get_node_id()
    done = read_record(run)
    if done is not None and done.get("status") == "ok":
        tune.report(final_report(spec, done))  # finished before: never trains again
        return
    # A first report names the node, so that even a trial that fails before its first
    # validation has one (its metric is NaN at step 0: no scheduler rung is that low).
    tune.report({"timesteps": 0, spec.tune_metric: math.nan, "node": node, "final": 0})
    record: dict[str, Any] = {
        "record_version": RECORD_VERSION,
        "trial": trial.name,
        "config": trial.config,
        "seed": trial.seed,
        "point": trial.point,
        "status": "error",
        "message": None,
        "node": node,
        "run_dir": str(run),
    }
    try:
        run.mkdir(parents=True, exist_ok=True)
        with _exclusive(run, trial.name):
            done = read_record(run)  # a process that held the lock may have finished it
            if done is not None and done.get("status") == "ok":
                record = done
            else:
                _train_and_evaluate(spec, trial, run, node, record, tune.report)
                atomic_write_text(run / RECORD, json.dumps(record, indent=2) + "\n")
    except Exception as exc:
        record["message"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        record["traceback"] = traceback.format_exc()
        try:
            atomic_write_text(run / RECORD, json.dumps(record, indent=2) + "\n")
        except OSError:
            pass  # the run directory itself is unusable: Ray Tune still records the error
        raise
    tune.report(final_report(spec, record))


@contextlib.contextmanager
def _exclusive(run: Path, name: str) -> Iterator[None]:
    """Hold an exclusive lock on the run directory while the trial trains in it.

    A worker of a killed driver can train on for a few seconds before Ray ends it; the
    restarted trial waits for it here, then resumes from the checkpoint it left. The
    lock is released when its process ends, however it ends.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on Linux / macOS
        yield
        return
    with open(run / LOCK, "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            with open(run / TRIAL_LOG, "a") as log:
                print(f"--- trial {name}: waiting for the process that still trains it", file=log)
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _train_and_evaluate(
    spec: SweepSpec,
    trial: Trial,
    run: Path,
    node: str,
    record: dict[str, Any],
    report: Any,
) -> None:
    """Train (or resume) the run in ``run``, evaluate it, and fill ``record`` in."""
    from roadenv.training.checkpoint import CHECKPOINT_DIR, LATEST
    from roadenv.training.train_and_evaluate import train_and_evaluate

    cfg, opts = spec.build(trial.point, trial.seed)
    column = METRICS[spec.metric][0]

    def on_validation(step: int, row: dict[str, float]) -> None:
        if step >= cfg.timesteps:
            return  # the final report carries the last validation, after the evaluation
        report({"timesteps": step, spec.tune_metric: float(row[column]), "node": node, "final": 0})

    t0 = time.perf_counter()
    with open(run / TRIAL_LOG, "a") as log, warnings.catch_warnings():
        resume = (run / CHECKPOINT_DIR / LATEST).is_file()
        warnings.filterwarnings("ignore", message="The `render_mode` attribute")
        how = "resuming from its last checkpoint" if resume else "fresh"
        print(
            f"--- trial {trial.name} on node {node} (pid {os.getpid()}): {how}",
            file=log,
            flush=True,
        )
        command = f"roadenv sweep {spec.source} --out {run.parent.parent} (trial {trial.name})"
        outcome = train_and_evaluate(
            cfg,
            opts,
            run,
            resume=resume,
            overwrite=not resume,
            command=command,
            log=log,
            on_validation=on_validation,
            title=f"{cfg.algo.upper()} ({cfg.preset.name}, seed {cfg.seed}), sweep trial {trial.name}",
            # A trial whose training finished before its evaluation did is evaluated now.
            reevaluate=True,
        )
        log.flush()
    result, res = outcome.training, outcome.evaluation
    if not result.completed:
        raise RuntimeError(
            f"training stopped by signal {result.interrupted} at {result.num_timesteps} steps"
        )
    if res is None:  # a spec's trials evaluate on eval_episodes >= 1 roads
        raise RuntimeError(f"trial {trial.name} was not evaluated")
    record.update(_evaluation_record(res, cfg.algo))
    record.update(
        status="ok",
        node=node,
        resumed=resume,
        timesteps=result.num_timesteps,
        train_seconds=round(result.total_seconds, 2),
        session_seconds=round(time.perf_counter() - t0, 2),
        val_metric=_finite(_last_validation(run, column)),
    )
