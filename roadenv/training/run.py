"""Train PPO, SAC, TQC or CrossQ on RoadRide-v0: fresh runs, checkpoints, signals, ``--resume``.

:func:`train` is the whole training side of ``train.py``: it writes the run
directory (see ``docs/training.md``), trains on the native SB3 VecEnv with
VecNormalize, checkpoints every ``checkpoint_freq`` steps and on SIGINT/SIGTERM,
and on success saves ``model.zip`` and ``vecnormalize.pkl`` at the top of the run
directory, where :func:`agents.load_policy` and ``roadenv evaluate --model`` find them.

Torch runs on one thread (``torch.set_num_threads(1)``): the env steps at more than
50,000 steps/s, so SB3's per-step overhead and small-batch network passes dominate,
and extra threads only cost synchronisation on a small machine. With one thread
and a fixed seed a run is reproducible.
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import shutil
import signal
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from agents.policy import algo_class, residual_base
from roadenv._io import atomic_path, atomic_write_text
from roadenv.rundir import (
    COMMAND_TXT,
    CONFIG_JSON,
    MODEL_ZIP,
    VECNORMALIZE,
    RunDirError,
    read_run_config,
)
from roadenv.training import checkpoint as ck
from roadenv.training.callbacks import (
    EPISODES_CSV,
    VALIDATION_CSV,
    EpisodeLog,
    PeriodicCheckpoint,
    SignalStop,
    TrainingProgress,
    Validation,
    truncate_csv,
)
from roadenv.training.config import (
    VALIDATION_SEED,
    RunOptions,
    TrainConfig,
    config_document,
    config_mismatch,
    train_config_from_document,
)

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv, VecNormalize

#: config.json field: the budgets a run had before ``--resume --timesteps`` changed it.
BUDGET_HISTORY = "budget_history"
TRAINING_JSON = "training.json"
MODEL = MODEL_ZIP
BEST_DIR = "best"
TENSORBOARD_DIR = "tensorboard"
#: Everything a run writes at the top of its directory (``--overwrite`` removes these only).
RUN_FILES = (
    CONFIG_JSON,
    COMMAND_TXT,
    TRAINING_JSON,
    MODEL,
    VECNORMALIZE,
    EPISODES_CSV,
    VALIDATION_CSV,
    "learning_curve.png",
)
RUN_DIRS = (ck.CHECKPOINT_DIR, BEST_DIR, TENSORBOARD_DIR, "eval")


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` did.

    Attributes:
        run_dir: the run directory.
        num_timesteps: env steps trained in total (over every session of the run).
        session_timesteps: env steps trained by this call.
        session_seconds: wall time of this call's training.
        total_seconds: training wall time over every session.
        interrupted: the signal number that stopped training, or None.
        checkpoint: the last checkpoint written.
    """

    run_dir: Path
    num_timesteps: int
    session_timesteps: int
    session_seconds: float
    total_seconds: float
    interrupted: int | None
    checkpoint: Path | None

    @property
    def steps_per_second(self) -> float:
        return self.session_timesteps / self.session_seconds if self.session_seconds > 0 else 0.0

    @property
    def completed(self) -> bool:
        return self.interrupted is None


def setup_torch(seed: int | None = None) -> None:
    """One torch thread, deterministic algorithms (see the module docstring)."""
    import torch

    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True, warn_only=True)
    if seed is not None:
        torch.manual_seed(seed)


def _base_env(config: TrainConfig, rng_states: Sequence[dict[str, Any]] | None = None) -> VecEnv:
    """The native SB3 VecEnv in a VecMonitor, seeded (fresh) or with restored RNG states;
    a residual recipe's law wraps it first (:class:`ResidualVecEnv`), and with
    ``residual.baseline`` the law's reward on the same roads is taken off the monitored
    reward (:class:`~roadenv.training.baseline.LawBaselineVecEnv`); with
    ``action_repeat`` above 1 each step of the result is that many of the env's
    (:class:`~roadenv.training.repeat.ActionRepeatVecEnv`)."""
    from stable_baselines3.common.vec_env import VecMonitor

    from roadenv.envs.sb3 import make_sb3_vec_env, native_vec_env

    with warnings.catch_warnings():
        # SB3 asks the env for render_mode before the env has set it.
        warnings.filterwarnings("ignore", message="The `render_mode` attribute")
        seed = None if rng_states is not None else config.env_seed
        venv = make_sb3_vec_env(config.n_envs, seed=seed, monitor=False, **config.env_kwargs)
    if rng_states is not None:
        if len(rng_states) != config.n_envs:
            raise ck.CheckpointError(
                f"the checkpoint holds {len(rng_states)} env RNG states, the config {config.n_envs} envs"
            )
        for i, state in enumerate(rng_states):
            native_vec_env(venv, "a checkpoint's RNG states").core.rngs[i] = ck.rng_from_json(state)
    base = residual_base(config.to_dict())
    if base is not None:
        from roadenv.training.residual import ResidualVecEnv

        venv = ResidualVecEnv(venv, base)
    venv = VecMonitor(venv)
    residual = config.preset.residual
    if base is not None and residual is not None and residual.baseline:
        from roadenv.training.baseline import LawBaselineVecEnv

        venv = LawBaselineVecEnv(venv, base)
    if config.preset.action_repeat > 1:
        from roadenv.training.repeat import ActionRepeatVecEnv

        venv = ActionRepeatVecEnv(venv, config.preset.action_repeat)
    return venv


def make_training_env(config: TrainConfig) -> VecNormalize:
    """A fresh training env: native SB3 VecEnv, VecMonitor, VecNormalize (gamma matched)."""
    from stable_baselines3.common.vec_env import VecNormalize

    norm = config.preset.normalize
    return VecNormalize(
        _base_env(config),
        training=True,
        norm_obs=norm.norm_obs,
        norm_reward=norm.norm_reward,
        clip_obs=norm.clip_obs,
        clip_reward=norm.clip_reward,
        gamma=config.preset.gamma,
    )


def with_frame_stack(venv: VecEnv, config: TrainConfig) -> VecEnv:
    """``venv`` in SB3's ``VecFrameStack`` when the preset stacks frames, else ``venv``.

    The stack sits outside VecNormalize, so the policy stacks normalised observations
    (as :class:`agents.SB3Policy` does when it drives an env).
    """
    n = config.preset.frame_stack
    if n == 1:
        return venv
    from stable_baselines3.common.vec_env import VecFrameStack

    return VecFrameStack(venv, n_stack=n)


def make_model(
    config: TrainConfig, venv: VecEnv, tensorboard_log: str | None = None, verbose: int = 0
) -> Any:
    """A fresh SB3 model of the config's algorithm and preset on ``venv``."""
    return algo_class(config.algo)(
        "MlpPolicy",
        venv,
        seed=config.seed,
        device="cpu",
        verbose=verbose,
        tensorboard_log=tensorboard_log,
        **config.preset.sb3_kwargs(),
    )


def env_rng_states(venv: VecEnv) -> list[dict[str, Any]]:
    """The RNG state of every env slot of the training env (through its wrappers)."""
    from roadenv.envs.sb3 import native_vec_env

    return [ck.rng_state_to_json(g) for g in native_vec_env(venv, "env_rng_states").core.rngs]


def read_saved_config(run_dir: Path) -> tuple[TrainConfig, dict[str, Any]]:
    """The TrainConfig and the document saved in ``run_dir/config.json``."""
    try:
        doc = read_run_config(run_dir)
    except RunDirError as exc:
        raise RunDirError(f"cannot resume: {exc}") from exc
    return train_config_from_document(doc, str(run_dir / CONFIG_JSON)), doc


def check_resume_config(
    run_dir: Path, saved: TrainConfig, wanted: TrainConfig | None
) -> TrainConfig:
    """The config to resume with; RunDirError if ``wanted`` (the command line) differs.

    ``saved`` is the config of ``run_dir/config.json`` (:func:`read_saved_config`).
    Only the budget ``timesteps`` may differ from it (to train a run longer): the
    result is the saved config with ``wanted``'s budget.
    """
    if wanted is None:
        return saved
    diff = config_mismatch(saved, dataclasses.replace(wanted, timesteps=saved.timesteps))
    if diff:
        raise RunDirError(
            f"cannot resume {run_dir}: the command line differs from "
            f"{run_dir / CONFIG_JSON} in {'; '.join(diff)}"
        )
    return dataclasses.replace(saved, timesteps=wanted.timesteps)


def _budget_history(doc: dict[str, Any]) -> list[int]:
    """The earlier budgets of a run whose budget was changed on resume."""
    hist = doc.get(BUDGET_HISTORY, [])
    if not isinstance(hist, list) or not all(isinstance(t, int) for t in hist):
        raise RunDirError(f"{BUDGET_HISTORY} in {CONFIG_JSON} must be a list of integers")
    return hist


def _check_new_budget(run: Path, saved: TrainConfig, config: TrainConfig, done: int) -> None:
    """RunDirError unless the run can be continued to ``config.timesteps``."""
    if config.timesteps == saved.timesteps:
        return
    if config.preset.lr_schedule != "constant":
        raise RunDirError(
            f"cannot change the budget of {run} from {saved.timesteps:,} to "
            f"{config.timesteps:,} steps: its learning rate follows a "
            f"{config.preset.lr_schedule!r} schedule over the budget (only 'constant' may change)"
        )
    if config.timesteps < done:
        raise RunDirError(
            f"--timesteps must be at least the {done:,} steps {run} has trained, "
            f"got {config.timesteps:,}"
        )


def _command_line(command: str | Sequence[str] | None) -> str:
    """The command as one shell line (this process's command line by default)."""
    if command is None:
        command = [sys.executable, *sys.argv]
    return command if isinstance(command, str) else shlex.join(command)


def prepare_fresh_run_dir(run_dir: Path, overwrite: bool) -> None:
    """Create ``run_dir``; refuse an existing run unless ``overwrite`` (then clear our files)."""
    existing = [n for n in (*RUN_FILES, *RUN_DIRS) if (run_dir / n).exists()]
    if existing and not overwrite:
        raise RunDirError(
            f"run directory {run_dir} already holds a run ({', '.join(existing)}); "
            "continue it with --resume, or pass --overwrite, or choose another --run-dir"
        )
    for n in existing:
        p = run_dir / n
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink()
    run_dir.mkdir(parents=True, exist_ok=True)


def _save_run_files(run_dir: Path, model: Any, venv: VecNormalize) -> None:
    """``model.zip`` and ``vecnormalize.pkl`` at the top of the run directory, atomically."""
    with atomic_path(run_dir / MODEL) as tmp:
        model.save(str(tmp))
    with atomic_path(run_dir / VECNORMALIZE) as tmp:
        venv.save(str(tmp))


def with_preset_validation(config: TrainConfig, options: RunOptions) -> RunOptions:
    """``options`` with the preset's validation period where they give none."""
    freq = config.preset.eval_freq
    if options.eval_freq == 0 and freq > 0:
        return dataclasses.replace(options, eval_freq=freq)
    return options


def policy_dir(run_dir: str | Path, config: TrainConfig) -> Path:
    """Where the run's policy is: ``run_dir``, or its ``best/`` for a preset whose model
    is the validation-best checkpoint (RunDirError if the run has none yet)."""
    run = Path(run_dir)
    if config.preset.model_checkpoint != "best":
        return run
    best = run / BEST_DIR
    if not (best / MODEL).is_file():
        raise RunDirError(
            f"{run}: preset {config.preset.name!r} keeps its validation-best checkpoint, "
            f"and {best} holds no {MODEL} (no validation has run)"
        )
    return best


def _save_best(run_dir: Path, model: Any, venv: VecNormalize) -> None:
    best = run_dir / BEST_DIR
    best.mkdir(exist_ok=True)
    _save_run_files(best, model, venv)
    shutil.copyfile(run_dir / CONFIG_JSON, best / CONFIG_JSON)


def _validation_evaluator(
    config: TrainConfig, venv: VecNormalize, episodes: int
) -> Callable[[Any], dict[str, float]]:
    """``evaluate(model)``: deterministic episodes on the validation roads (fixed seeds).

    Besides the means of :data:`VALIDATION_METRICS`, it gives ``comfort_pct`` and
    ``tyre_pct``: the Wk-weighted RMS body acceleration and the RMS dynamic tyre force
    against nominal passive dampers on the same roads [%] (the targets' measures).
    """
    from agents import make_agent
    from agents.policy import SB3Policy
    from roadenv.evaluation.rollout import env_for, rollout

    env = env_for(episodes, config.env_kwargs)
    residual = residual_base(config.to_dict())
    ref = rollout(make_agent("passive", env), env, VALIDATION_SEED, record=False).metrics
    ref_wk = float(np.mean(ref["body_acc_weighted_rms"]))
    ref_tyre = float(np.mean(ref["tire_force_rms"]))

    def evaluate(model: Any) -> dict[str, float]:
        policy = SB3Policy(
            model,
            env_kwargs=config.env_kwargs,
            vecnormalize=venv,
            name="val",
            frame_stack=config.preset.frame_stack,
            residual=residual,
            action_repeat=config.preset.action_repeat,
        )
        r = rollout(policy, env, VALIDATION_SEED, record=False)
        out = {k: float(np.mean(r.metrics[k])) for k in VALIDATION_METRICS}
        out["comfort_pct"] = 100.0 * (out["body_acc_weighted_rms"] / ref_wk - 1.0)
        out["tyre_pct"] = 100.0 * (out["tire_force_rms"] / ref_tyre - 1.0)
        return out

    return evaluate


#: Episode metrics the periodic validation averages (rollout names).
VALIDATION_METRICS = (
    "mean_reward",
    "body_acc_weighted_rms",
    "tire_force_rms",
    "bump_contacts",
    "terminated",
)


def whole_rollouts(model: Any, steps: int) -> tuple[int, str]:
    """The steps SB3 trains when asked for ``steps`` more, and what it trains them in.

    SB3 stops only between rollouts: PPO collects ``n_steps`` steps of each of its
    ``n_envs`` envs before each update, an off-policy algorithm ``train_freq`` steps of
    each env, so it trains ``steps`` rounded up to a whole number of those. Returns
    (the rounded steps, the rollout in words, e.g. ``16,384 steps (512 x 32 envs)``).
    """
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
    from stable_baselines3.common.type_aliases import TrainFrequencyUnit

    n_envs = int(model.n_envs)
    if isinstance(model, OnPolicyAlgorithm):
        per_env, what = int(model.n_steps), "rollouts"
    elif model.train_freq.unit == TrainFrequencyUnit.STEP:
        per_env, what = int(model.train_freq.frequency), "collections"
    else:  # train_freq in episodes: no fixed size (presets do not use it)
        return int(steps), "episodes"
    chunk = per_env * n_envs
    rounded = -(-int(steps) // chunk) * chunk
    return rounded, f"whole {what} of {chunk:,} steps ({per_env:,} x {n_envs} envs)"


@dataclass
class _Session:
    """One call of :func:`train`: the run, its model and training env, and where the
    call starts (the step count, wall time and best validation of earlier sessions)."""

    run: Path
    config: TrainConfig
    options: RunOptions
    model: Any
    venv: VecNormalize
    digest: str
    resumed: bool
    wall_offset: float = 0.0
    best_validation: float = -np.inf

    @property
    def remaining(self) -> int:
        return self.config.timesteps - int(self.model.num_timesteps)


def _fresh_session(
    config: TrainConfig,
    options: RunOptions,
    run: Path,
    *,
    overwrite: bool,
    command: str | Sequence[str] | None,
    tensorboard: str | None,
) -> _Session:
    """A new run in ``run``: its directory prepared, ``config.json`` and ``command.txt``
    written first, a fresh training env and model."""
    prepare_fresh_run_dir(run, overwrite)
    atomic_write_text(
        run / CONFIG_JSON, json.dumps(config_document(config, options), indent=2) + "\n"
    )
    atomic_write_text(run / COMMAND_TXT, _command_line(command) + "\n")
    venv = make_training_env(config)
    model = make_model(
        config, with_frame_stack(venv, config), tensorboard_log=tensorboard, verbose=options.verbose
    )
    return _Session(run, config, options, model, venv, config.digest(), resumed=False)


def _resumed_session(
    config: TrainConfig,
    options: RunOptions,
    run: Path,
    *,
    command: str | Sequence[str] | None,
    tensorboard: str | None,
    out: IO[str],
) -> _Session:
    """The run in ``run`` from its latest checkpoint: the saved config with ``config``'s
    budget (:func:`check_resume_config`), the model, VecNormalize statistics, replay
    buffer, env and torch RNG states; a new budget is recorded once all is checked."""
    saved, saved_doc = read_saved_config(run)
    # The saved config with the given budget (an equal config written otherwise,
    # e.g. with a default given explicitly, resumes as the saved one).
    config = check_resume_config(run, saved, config)
    history = _budget_history(saved_doc)
    # A checkpoint matches this config at the current or any earlier budget.
    accepted = {
        d
        for t in (config.timesteps, saved.timesteps, *history)
        for d in dataclasses.replace(config, timesteps=t).digests(saved_doc["hyperparameters"])
    }
    ckpt = ck.latest_checkpoint(run)
    if ckpt.state.get("config_digest") not in accepted:
        raise ck.CheckpointError(
            f"checkpoint {ckpt.path} was written by another configuration than "
            f"{run / CONFIG_JSON} (config digest {ckpt.state.get('config_digest')!r}, "
            f"expected one of {', '.join(sorted(accepted))})"
        )
    _check_new_budget(run, saved, config, ckpt.num_timesteps)
    venv, model = _load_checkpoint(ckpt, config, options, tensorboard)
    session = _Session(
        run,
        config,
        options,
        model,
        venv,
        config.digest(),
        resumed=True,
        wall_offset=float(ckpt.state.get("elapsed_s", 0.0)),
        best_validation=float(ckpt.state.get("best_validation", -np.inf) or -np.inf),
    )
    truncate_csv(run / EPISODES_CSV, ckpt.num_timesteps)
    truncate_csv(run / VALIDATION_CSV, ckpt.num_timesteps)
    if config.timesteps != saved.timesteps:
        # Everything checked: record the new budget and the command that set it.
        # command.txt first: once config.json has the new budget, the command that
        # set it is on record.
        lines = (run / COMMAND_TXT).read_text() if (run / COMMAND_TXT).is_file() else ""
        atomic_write_text(run / COMMAND_TXT, lines + _command_line(command) + "\n")
        saved_doc.update(config.to_dict())
        saved_doc["config_digest"] = session.digest
        saved_doc[BUDGET_HISTORY] = [*history, saved.timesteps]
        atomic_write_text(run / CONFIG_JSON, json.dumps(saved_doc, indent=2) + "\n")
        verb = "raised" if config.timesteps > saved.timesteps else "lowered"
        print(
            f"budget of {run} {verb} from {saved.timesteps:,} to {config.timesteps:,} steps",
            file=out,
        )
    print(
        f"resuming {run} from {ckpt.path.name} at {ckpt.num_timesteps:,} of "
        f"{config.timesteps:,} steps",
        file=out,
    )
    return session


def _load_checkpoint(
    ckpt: ck.Checkpoint, config: TrainConfig, options: RunOptions, tensorboard: str | None
) -> tuple[VecNormalize, Any]:
    """(training env, model) of ``ckpt``, its RNG states restored; CheckpointError for a
    file that does not load or a step count that disagrees with ``state.json``."""
    from stable_baselines3.common.vec_env import VecNormalize

    base = _base_env(config, rng_states=ckpt.state.get("env_rng"))
    try:
        venv = VecNormalize.load(str(ckpt.vecnormalize), base)
    except Exception as exc:
        raise ck.CheckpointError(
            f"cannot load VecNormalize statistics {ckpt.vecnormalize}: {type(exc).__name__}: {exc}"
        ) from exc
    venv.training = True
    try:
        model = algo_class(config.algo).load(
            str(ckpt.model),
            env=with_frame_stack(venv, config),
            device="cpu",
            tensorboard_log=tensorboard,
            verbose=options.verbose,
        )
    except Exception as exc:
        raise ck.CheckpointError(
            f"cannot load model {ckpt.model}: {type(exc).__name__}: {exc}"
        ) from exc
    if int(model.num_timesteps) != ckpt.num_timesteps:
        raise ck.CheckpointError(
            f"checkpoint {ckpt.path}: model.zip is at {model.num_timesteps} steps, "
            f"state.json says {ckpt.num_timesteps}"
        )
    if ckpt.replay_buffer is not None:
        try:
            model.load_replay_buffer(str(ckpt.replay_buffer))
        except Exception as exc:
            raise ck.CheckpointError(
                f"cannot load replay buffer {ckpt.replay_buffer}: {type(exc).__name__}: {exc}"
            ) from exc
    if "torch_rng" in ckpt.state:
        ck.torch_rng_from_json(ckpt.state["torch_rng"])
    return venv, model


class _Watch:
    """The callbacks of a session (signals, the episode log, checkpoints, validation)
    and the checkpoint they and the finish write."""

    def __init__(
        self,
        session: _Session,
        on_validation: Callable[[int, dict[str, float]], None] | None,
    ) -> None:
        self.session = session
        run, options = session.run, session.options
        self.stop = SignalStop()
        self.episode_log = EpisodeLog(run / EPISODES_CSV, wall_offset=session.wall_offset)
        self.validation: Validation | None = None
        self.started = time.perf_counter()
        self.callbacks: list[Any] = [self.stop, self.episode_log]
        if options.checkpoint_freq > 0:
            self.callbacks.append(PeriodicCheckpoint(options.checkpoint_freq, self.checkpoint))
        if options.eval_freq > 0:
            venv = session.venv
            self.validation = Validation(
                options.eval_freq,
                _validation_evaluator(session.config, venv, options.eval_val_episodes),
                run / VALIDATION_CSV,
                on_best=lambda m: _save_best(run, m, venv),
                best=session.best_validation,
                wall_offset=session.wall_offset,
                on_result=on_validation,
            )
            self.callbacks.append(self.validation)

    def elapsed(self) -> float:
        """Training wall time over every session of the run [s]."""
        return self.session.wall_offset + time.perf_counter() - self.started

    def checkpoint(self) -> ck.Checkpoint:
        """Write a checkpoint of the session now (with the env RNG states and the best
        validation so far)."""
        s = self.session
        self.episode_log.flush()
        best = None if self.validation is None else self.validation.best
        return ck.save_checkpoint(
            s.run,
            s.model,
            s.venv,
            config_digest=s.digest,
            save_replay_buffer=s.config.algo != "ppo",  # the off-policy algorithms
            extra_state={
                "env_rng": env_rng_states(s.venv),
                "elapsed_s": self.elapsed(),
                "best_validation": best if best is not None and np.isfinite(best) else None,
            },
        )


def _learn(session: _Session, watch: _Watch, out: IO[str]) -> float:
    """Train the session's remaining steps under its callbacks; the session's seconds."""
    from stable_baselines3.common.callbacks import CallbackList

    config, options, model = session.config, session.options, session.model
    trained, rollout = whole_rollouts(model, session.remaining)
    if trained != session.remaining:
        print(
            f"{session.remaining:,} steps rounded up to {trained:,}: {config.algo.upper()} "
            f"trains in {rollout}",
            file=out,
        )
    print(
        f"training {config.algo.upper()} ({config.preset.name}) for {trained:,} steps on "
        f"{config.n_envs} envs, seed {config.seed} -> {session.run}",
        file=out,
    )
    out.flush()
    callbacks = list(watch.callbacks)
    if options.progress_bar:
        callbacks.append(TrainingProgress(trained))
    if not options.tensorboard:
        # SB3 makes an SB3-<date> folder in the system's temp directory when it has no
        # logger folder: give it the run directory (nothing is written there but stdout).
        from stable_baselines3.common.logger import configure

        model.set_logger(configure(str(session.run), ["stdout"] if options.verbose >= 1 else []))
    with watch.stop:
        model.learn(
            total_timesteps=session.remaining,
            callback=CallbackList(callbacks),
            reset_num_timesteps=not session.resumed,
            tb_log_name=config.algo,
        )
    return time.perf_counter() - watch.started


def _finish(
    session: _Session, watch: _Watch, start_steps: int, seconds: float, out: IO[str]
) -> TrainResult:
    """The last checkpoint; on completion the run's model files and ``training.json``,
    on a signal the ``--resume`` command."""
    run, config, model = session.run, session.config, session.model
    last = watch.checkpoint()
    steps = int(model.num_timesteps) - start_steps
    if watch.stop.received is not None:
        name = signal.Signals(watch.stop.received).name
        print(
            f"{name} received: stopped at {model.num_timesteps:,} of {config.timesteps:,} steps; "
            f"checkpoint {last.path}; continue with: python train.py --resume {run}",
            file=out,
        )
    else:
        _save_run_files(run, model, session.venv)
        stats = {
            "num_timesteps": int(model.num_timesteps),
            "wall_seconds": round(watch.elapsed(), 2),
            "session_steps_per_second": round(steps / seconds, 1) if seconds > 0 else None,
            "torch_threads": 1,
        }
        atomic_write_text(run / TRAINING_JSON, json.dumps(stats, indent=2) + "\n")
    session.venv.close()
    return TrainResult(
        run_dir=run,
        num_timesteps=int(model.num_timesteps),
        session_timesteps=steps,
        session_seconds=seconds,
        total_seconds=watch.elapsed(),
        interrupted=watch.stop.received,
        checkpoint=last.path,
    )


def train(
    config: TrainConfig,
    options: RunOptions,
    run_dir: str | Path,
    *,
    resume: bool = False,
    overwrite: bool = False,
    command: str | Sequence[str] | None = None,
    log: IO[str] | None = None,
    on_validation: Callable[[int, dict[str, float]], None] | None = None,
) -> TrainResult:
    """Train (or continue, with ``resume=True``) the run in ``run_dir``.

    Fresh: ``run_dir`` must not hold a run (unless ``overwrite``); writes
    ``config.json`` and ``command.txt`` first. Resume: ``config`` must equal the one
    in ``run_dir/config.json`` except for its budget (:func:`check_resume_config`);
    training continues from the latest checkpoint with its VecNormalize statistics,
    env RNG states, torch RNG state and ``num_timesteps`` until ``config.timesteps``.

    On SIGINT/SIGTERM training stops at the next env step and a checkpoint is written;
    the result's ``interrupted`` holds the signal. On completion a final checkpoint,
    ``model.zip``, ``vecnormalize.pkl`` and ``training.json`` are written.
    ``on_validation(num_timesteps, row)`` is called after every periodic validation
    (``options.eval_freq``, or the preset's ``eval_freq`` where that is 0), e.g. to
    report it to a Ray Tune scheduler. ``log`` takes the progress lines (stdout).

    Raises:
        RunDirError, CheckpointError: see the conditions above (one-line messages).
    """
    out = log if log is not None else sys.stdout
    run = Path(run_dir)
    # A preset whose model is its validation-best checkpoint validates on its own period.
    options = with_preset_validation(config, options)
    if config.preset.model_checkpoint == "best" and not 0 < options.eval_freq <= config.timesteps:
        raise ValueError(
            f"preset {config.preset.name!r} keeps its validation-best checkpoint: the budget "
            f"({config.timesteps:,} steps) must reach a validation (eval_freq "
            f"{options.eval_freq:,})"
        )
    setup_torch(config.seed)
    tensorboard = str(run / TENSORBOARD_DIR) if options.tensorboard else None
    if resume:
        session = _resumed_session(
            config, options, run, command=command, tensorboard=tensorboard, out=out
        )
    else:
        session = _fresh_session(
            config, options, run, overwrite=overwrite, command=command, tensorboard=tensorboard
        )
    start_steps = int(session.model.num_timesteps)
    if session.remaining <= 0:
        # A complete run: nothing is trained and nothing is rewritten.
        print(
            f"{run} is already complete ({start_steps:,} of {session.config.timesteps:,} "
            "steps): nothing to train",
            file=out,
        )
        session.venv.close()
        return TrainResult(
            run_dir=run,
            num_timesteps=start_steps,
            session_timesteps=0,
            session_seconds=0.0,
            total_seconds=session.wall_offset,
            interrupted=None,
            checkpoint=ck.latest_checkpoint(run).path,
        )
    watch = _Watch(session, on_validation)
    seconds = _learn(session, watch, out)
    return _finish(session, watch, start_steps, seconds, out)
