"""The Ray Tune driver of a sweep: :func:`run_sweep`.

Ray Tune runs the trials (:func:`roadenv.sweep.trial.run_trial`, one CPU each) with
a ``Tuner``: grid and random configurations as one ``grid_search`` over the trials
(each configuration with each seed), optuna through ``OptunaSearch`` wrapped in a
``Repeater`` (each proposed configuration runs once per seed, and optuna is told
the mean of their validation metric). ``scheduler = "asha"`` adds an
``ASHAScheduler`` on the validation metric over env steps. The experiment state is
in ``OUT/tune`` (``storage_path=OUT``), so ``--resume`` is ``Tuner.restore``.

Without an address Ray starts a local instance with this machine's cores; with one
the driver joins that cluster (``ray.init(address=...)``). On a cluster ``OUT`` must
be a path every node sees (a shared file system): the trials write their run
directories there, and an interrupted trial resumes from its checkpoint on
whichever node Ray Tune restarts it.
"""

from __future__ import annotations

import datetime
import json
import logging
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ray.tune import Callback

from roadenv._io import atomic_write_text
from roadenv.sweep.results import best_row, make_row, write_results, write_summary
from roadenv.sweep.spec import SweepError, SweepSpec, Trial, load_spec, point_digest
from roadenv.sweep.trial import TRIALS_DIR, read_record, trial_from_config

SWEEP_JSON = "sweep.json"
SPEC_COPY = "spec.toml"
TUNE_DIR = "tune"


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        out_dir: the sweep directory.
        rows: one results row per finished trial (see :mod:`roadenv.sweep.results`).
        complete: every trial finished (ok, stopped or error); False if interrupted.
        files: the results files written.
    """

    out_dir: Path
    rows: list[dict[str, Any]]
    complete: bool
    files: list[Path]

    def count(self, status: str) -> int:
        return sum(r["status"] == status for r in self.rows)


def _same_document(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


def _prepare_out(out: Path, spec: SweepSpec, resume: bool, spec_text: str | None) -> bool:
    """Check ``out`` for a fresh sweep or a resume; returns whether Tune state can be restored."""
    meta = out / SWEEP_JSON
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out must be a directory, got the file {out}")
    if resume:
        if not meta.is_file():
            raise SweepError(f"cannot resume: {out} holds no sweep ({meta} is missing)")
        try:
            saved = json.loads(meta.read_text())
        except ValueError as exc:
            raise SweepError(f"cannot resume: {meta} is not valid JSON ({exc})") from exc
        if not _same_document(saved.get("document", {}), spec.document):
            raise SweepError(
                f"cannot resume {out}: the spec {spec.source} differs from the one the sweep "
                f"started with ({out / SPEC_COPY}); resume with that spec or use another --out"
            )
        from ray.tune import Tuner

        return bool(Tuner.can_restore(str(out / TUNE_DIR)))
    if meta.exists():
        raise SweepError(
            f"{out} already holds a sweep; continue it with --resume, or choose another --out"
        )
    out.mkdir(parents=True, exist_ok=True)
    if spec_text is not None:
        atomic_write_text(out / SPEC_COPY, spec_text)
    doc = {
        "spec": spec.source,
        "document": spec.document,
        "created": datetime.datetime.now().isoformat(timespec="seconds"),
        "command": " ".join(sys.argv),
    }
    atomic_write_text(meta, json.dumps(doc, indent=2, default=str) + "\n")
    return False


class _Tracker:
    """One results row per finished trial (as Ray Tune reports them), and progress lines."""

    def __init__(self, spec: SweepSpec, out: Path, total: int, log: Any, progress: bool):
        self.spec = spec
        self.out = out
        self.total = total
        self.log = log
        self.progress = progress
        self.records: dict[str, dict[str, Any]] = {}
        self.rows: dict[str, dict[str, Any]] = {}
        self.running: set[str] = set()
        self.config_index: dict[str, int] = {}
        self.seeded = False

    def trial(self, ray_trial: Any) -> Trial:
        t = trial_from_config(self.spec, ray_trial.config)
        if t.config is None:  # optuna: configurations numbered as they are proposed
            d = point_digest(t.point)
            t = Trial(
                t.name, t.seed, t.point, self.config_index.setdefault(d, len(self.config_index))
            )
        return t

    def update(self, ray_trial: Any, errored: bool | None = None) -> dict[str, Any]:
        """The row of a finished trial: ``ok`` if its record says so, else ``error``
        (it raised) or ``stopped`` (the scheduler ended it)."""
        t = self.trial(ray_trial)
        run_dir = self.out / TRIALS_DIR / t.name
        if errored is None:
            errored = str(ray_trial.status) == "ERROR"
        self.running.discard(t.name)
        last = ray_trial.last_result or {}
        record = None
        if isinstance(last.get("record"), str):
            record = json.loads(last["record"])
        if record is None or record.get("status") != "ok":
            record = read_record(run_dir) or record
        common = (self.spec, t.name, t.config, t.seed, t.point)
        if record is not None and record.get("status") == "ok" and not errored:
            self.records[t.name] = record
            row = make_row(*common, "ok", run_dir, record=record)
        elif errored:
            row = make_row(
                *common,
                "error",
                run_dir,
                node=(record or {}).get("node") or last.get("node"),
                message=_error_message(ray_trial, record),
            )
        else:
            row = make_row(
                *common,
                "stopped",
                run_dir,
                node=last.get("node"),
                timesteps=last.get("timesteps"),
                val_metric=last.get(self.spec.tune_metric),
                message="stopped by the scheduler",
            )
        self.rows[t.name] = row
        return row

    def write(self) -> list[Path]:
        rows = list(self.rows.values())
        return write_results(self.out, self.spec, rows, trials_total=self.total)

    def say(self, text: str) -> None:
        if self.progress:
            print(f"sweep: {text}", file=self.log, flush=True)

    def status_line(self, running: str = "running") -> str:
        rows = list(self.rows.values())
        ok = sum(r["status"] == "ok" for r in rows)
        stopped = sum(r["status"] == "stopped" for r in rows)
        failed = sum(r["status"] == "error" for r in rows)
        text = (
            f"{ok + stopped + failed} of {self.total} done ({ok} ok, {stopped} stopped), "
            f"{len(self.running)} {running}, {failed} failed"
        )
        best = best_row(self.spec, rows)
        if best is not None:
            field = self.spec.result_field
            text += f"; best {field} {best[field]:.4g}: {best['trial']}"
        return text


def _error_message(ray_trial: Any, record: Mapping[str, Any] | None) -> str:
    """One line: the trial's own record of its exception, else Ray Tune's error files."""
    if record is not None and record.get("message"):
        return str(record["message"])
    cause: Any = None
    path = ray_trial.pickled_error_file  # the driver's copy (storage is synced later)
    if path and Path(path).is_file():
        from ray import cloudpickle

        try:
            err = cloudpickle.loads(Path(path).read_bytes())
            cause = getattr(err, "cause", None) or err
        except Exception:  # noqa: BLE001 - an error that cannot be unpickled here
            cause = None
    if cause is not None:
        text = f"{type(cause).__name__}: {cause}"
    elif ray_trial.error_file and Path(ray_trial.error_file).is_file():
        lines = [x for x in Path(ray_trial.error_file).read_text().splitlines() if x.strip()]
        text = lines[-1] if lines else "the trial failed"
    else:
        text = "the trial failed (no error message was recorded)"
    return " ".join(text.split())[:2000]


def _row_summary(row: Mapping[str, Any]) -> str:
    if row["status"] == "ok":
        return (
            f"reward {row['reward']:.4g}, Wk {row['comfort_pct']:+.1f} %, "
            f"tyre {row['tyre_pct']:+.1f} %"
        )
    if row["status"] == "stopped":
        return f"stopped by the scheduler at {row.get('timesteps')} steps"
    return str(row.get("message"))


#: The tracker of the running :func:`run_sweep` (one Tuner runs at a time in a
#: process). Ray Tune pickles the run config, and so the callback, into
#: ``tune/tuner.pkl`` and unpickles it on restore: the callback keeps no state of its
#: own and reports to this tracker.
_ACTIVE: list[_Tracker] = []


class _Progress(Callback):  # type: ignore[misc]
    """Ray Tune callback: a row per finished trial, the results files, progress lines."""

    @property
    def tracker(self) -> _Tracker:
        return _ACTIVE[-1]

    def _seed(self, trials: list) -> None:
        """Rows of the trials that had finished before a restore (no event comes for them)."""
        tr = self.tracker
        if tr.seeded:
            return
        tr.seeded = True
        for trial in trials:
            if str(trial.status) in ("TERMINATED", "ERROR"):
                tr.update(trial)
        if tr.rows:
            tr.write()
            n = len(tr.rows)
            tr.say(f"{n} trial{'' if n == 1 else 's'} had finished before: {tr.status_line()}")

    def on_step_begin(self, iteration: int, trials: list, **info: Any) -> None:
        self._seed(trials)

    def on_experiment_end(self, trials: list, **info: Any) -> None:
        self._seed(trials)

    def on_trial_start(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        tr = self.tracker
        t = tr.trial(trial)
        tr.running.add(t.name)
        where = ", ".join(f"{k}={v!r}" for k, v in t.point.items())
        tr.say(f"started {t.name} ({where + ', ' if where else ''}seed {t.seed})")

    def on_trial_result(
        self, iteration: int, trials: list, trial: Any, result: dict, **info: Any
    ) -> None:
        if result.get("final") or not result.get("timesteps"):
            return  # the final result and the start report are not validations
        tr = self.tracker
        t = tr.trial(trial)
        value = float(result.get(tr.spec.tune_metric, float("nan")))
        tr.say(
            f"{t.name}: {int(result.get('timesteps', 0)):,} steps, validation "
            f"{tr.spec.metric} {value:.4g}"
        )

    def _finished(self, trial: Any, errored: bool) -> None:
        tr = self.tracker
        row = tr.update(trial, errored=errored)
        tr.write()
        node = str(row.get("node") or "?")[:8]
        tr.say(
            f"{row['trial']} {row['status']} on node {node} ({_row_summary(row)}); "
            f"{tr.status_line()}"
        )

    def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        self._finished(trial, errored=False)

    def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        self._finished(trial, errored=True)


def run_sweep(
    spec: SweepSpec | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    address: str | None = None,
    resume: bool = False,
    max_concurrent: int | None = None,
    num_cpus: int | None = None,
    progress: bool = True,
    log: Any = None,
) -> SweepResult:
    """Run (or, with ``resume=True``, continue) the sweep of ``spec`` in ``out``.

    Args:
        spec: a :class:`SweepSpec` or the path of a TOML spec (checked before Ray starts).
        out: the sweep directory: ``trials/NAME/`` (one run directory per trial),
            ``results.csv``, ``results.json``, ``summary.md``, ``summary.json``,
            ``front.png``, ``spec.toml``, ``sweep.json`` and Ray Tune's ``tune/``.
        address: a running Ray cluster to join (``HOST:PORT``); None starts a local
            Ray instance (unless Ray is already initialised in this process, which is
            then used as it is).
        resume: continue the sweep in ``out`` (Ray Tune's restore): finished trials
            are kept, interrupted ones go on from their last checkpoint.
        max_concurrent: at most this many trials at once (default: one per CPU).
        num_cpus: CPUs of a local instance (default: this machine's cores).
        progress: print progress lines (trials done, running, failed, the best).
        log: where progress goes (default stderr).

    Raises:
        SpecError, SweepError: a bad spec, output directory or resume (before Ray starts).
    """
    from roadenv._validation import check_positive_int

    spec_text = None
    if not isinstance(spec, SweepSpec):
        spec_path = Path(spec)
        spec = load_spec(spec_path)
        spec_text = spec_path.read_text()
    if max_concurrent is not None:
        max_concurrent = check_positive_int("max_concurrent", max_concurrent)
    if num_cpus is not None:
        num_cpus = check_positive_int("num_cpus", num_cpus)
    if address is not None and (not isinstance(address, str) or not address.strip()):
        raise SweepError(f"address must be HOST:PORT of a Ray cluster, got {address!r}")
    out_dir = Path(out).resolve()
    import ray

    restorable = _prepare_out(out_dir, spec, resume, spec_text)
    stream = log if log is not None else sys.stderr

    started = False
    if not ray.is_initialized():
        if address is None:
            init_local_ray(num_cpus or os.cpu_count() or 1)
        else:
            ray.init(address=address, **_RAY_INIT)
        started = True
    try:
        return _fit(ray, spec, out_dir, resume and restorable, max_concurrent, progress, stream)
    finally:
        _ACTIVE.clear()
        if started:
            ray.shutdown()


#: ``ray.init`` options of the driver: no dashboard, no worker logs, Ray's warnings only.
_RAY_INIT: dict[str, Any] = {
    "include_dashboard": False,
    "log_to_driver": False,
    "logging_level": logging.WARNING,
}
#: Ray's switch of multi-node clusters. Off (its default on Windows and macOS), Ray takes
#: 127.0.0.1 as the node's address and its servers listen there only; on (the default on
#: Linux), a local instance takes the machine's outward address and listens on every
#: interface.
RAY_CLUSTER_SWITCH = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
#: Node addresses only this machine reaches.
LOOPBACK = ("127.0.0.1", "::1")


def init_local_ray(num_cpus: int) -> str:
    """Start a local Ray instance of ``num_cpus`` CPUs that only this machine can reach.

    Ray's cluster switch (:data:`RAY_CLUSTER_SWITCH`) is off while ``ray.init`` starts
    the instance: in the environment the processes it starts inherit (the GCS, the
    raylet and, through it, the workers) and in Ray's constant that this process reads
    when it picks the node's address. Afterwards both are as they were, and Ray keeps
    the address it took. Returns the GCS address (``127.0.0.1:PORT``); warns if Ray
    took another one (a Ray whose switch works otherwise).
    """
    import warnings

    import ray
    from ray._private import ray_constants

    saved_env = os.environ.get(RAY_CLUSTER_SWITCH)
    saved = getattr(ray_constants, "ENABLE_RAY_CLUSTER", None)
    os.environ[RAY_CLUSTER_SWITCH] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        # "local": a new instance even if a cluster runs on this machine.
        ray.init(address="local", num_cpus=num_cpus, **_RAY_INIT)
    finally:
        if saved_env is None:
            os.environ.pop(RAY_CLUSTER_SWITCH, None)
        else:
            os.environ[RAY_CLUSTER_SWITCH] = saved_env
        if saved is not None:
            ray_constants.ENABLE_RAY_CLUSTER = saved
    address = str(ray.get_runtime_context().gcs_address)
    if address.rpartition(":")[0].strip("[]") not in LOOPBACK:
        warnings.warn(
            f"the local Ray instance took the address {address}, not 127.0.0.1: other "
            "machines may reach it (see docs/sweep.md, 'Keeping the cluster private')",
            stacklevel=2,
        )
    return address


def _fit(
    ray: Any,
    spec: SweepSpec,
    out: Path,
    restore: bool,
    max_concurrent: int | None,
    progress: bool,
    stream: Any,
) -> SweepResult:
    from ray import tune

    from roadenv.sweep.trial import run_trial

    cpus = int(ray.cluster_resources().get("CPU", 0))
    nodes = sum(1 for n in ray.nodes() if n.get("Alive"))
    if spec.search == "optuna":
        total = spec.samples * len(spec.seeds)
        param_space: dict[str, Any] = {"point": {k: ax.to_tune() for k, ax in spec.space.items()}}
    else:
        trials = spec.trials()
        total = len(trials)
        param_space = {"trial": tune.grid_search([t.to_dict() for t in trials])}
    tracker = _Tracker(spec, out, total, stream, progress)
    _ACTIVE[:] = [tracker]
    if restore:
        tracker.say(
            f"resuming {total} trials ({spec.search}, {spec.scheduler}) on {nodes} Ray node(s) "
            f"with {cpus} CPUs; results in {out}"
        )
        if max_concurrent is not None:
            tracker.say("note: a resumed sweep keeps the --max-concurrent it started with")
    else:
        tracker.say(
            f"starting {total} trials ({spec.search}, {spec.scheduler}) on {nodes} Ray node(s) "
            f"with {cpus} CPUs, at most {max_concurrent or cpus} at once; results in {out}"
        )
    trainable = tune.with_resources(
        tune.with_parameters(run_trial, spec_json=spec.to_json(), out_dir=str(out)), {"cpu": 1}
    )
    if restore:
        tuner = tune.Tuner.restore(
            str(out / TUNE_DIR),
            trainable,
            resume_unfinished=True,
            resume_errored=False,
            restart_errored=False,
        )
    else:
        run_config = tune.RunConfig(
            name=TUNE_DIR,
            storage_path=str(out),
            verbose=0,
            callbacks=[_Progress()],
            failure_config=tune.FailureConfig(max_failures=0),
        )
        tuner = tune.Tuner(
            trainable,
            param_space=param_space,
            tune_config=_tune_config(spec, total, max_concurrent),
            run_config=run_config,
        )
    tuner.fit()
    # Rows come from the callback: a trial gets one when Ray Tune reports it complete
    # (or failed), so trials an interruption ended have none and run on with --resume.
    rows = list(tracker.rows.values())
    complete = len(rows) == total
    files = tracker.write()
    files += write_summary(out, spec, rows, tracker.records)
    if complete:
        tracker.say(f"finished: {tracker.status_line()}")
    else:
        tracker.say(
            f"interrupted: {tracker.status_line('interrupted')}; continue with: roadenv sweep "
            f"{spec.source} --out {out} --resume"
        )
    return SweepResult(out_dir=out, rows=rows, complete=complete, files=files)


def _tune_config(spec: SweepSpec, total: int, max_concurrent: int | None) -> Any:
    from ray import tune

    kwargs: dict[str, Any] = {"max_concurrent_trials": max_concurrent, "reuse_actors": True}
    if spec.scheduler == "asha" or spec.search == "optuna":
        # Given once here, Ray Tune hands metric and mode to the searcher and scheduler.
        kwargs.update(metric=spec.tune_metric, mode=spec.metric_mode)
    if spec.search == "optuna":
        import optuna
        from ray.tune.search import Repeater
        from ray.tune.search.optuna import OptunaSearch

        searcher = OptunaSearch(sampler=optuna.samplers.TPESampler(seed=spec.search_seed))
        kwargs["search_alg"] = Repeater(searcher, repeat=len(spec.seeds), set_index=True)
        kwargs["num_samples"] = total
    if spec.scheduler == "asha":
        from ray.tune.schedulers import ASHAScheduler

        kwargs["scheduler"] = ASHAScheduler(
            time_attr="timesteps",
            max_t=spec.max_timesteps(),
            grace_period=spec.grace_period or int(spec.train.get("eval_freq", 0)),
            reduction_factor=spec.reduction_factor,
        )
    return tune.TuneConfig(**kwargs)
