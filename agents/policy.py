"""Trained Stable-Baselines3 policies as agents: ``load_policy(run_dir_or_model_zip)``.

Two layouts are recognised. A run directory (as ``train.py`` writes it) holds:

- ``model.zip``: the SB3 model (PPO or SAC; TQC or CrossQ from sb3-contrib);
- ``vecnormalize.pkl``: SB3 ``VecNormalize`` statistics, required when the run's config
  says it trained on normalised observations; observations are normalised with its
  ``obs_rms``, ``epsilon`` and ``clip_obs`` (no venv needed);
- ``config.json``: at least ``{"algo": "ppo" | "sac" | "tqc" | "crossq", "env_kwargs": {...}}``
  (:func:`roadenv.rundir.read_run_config`).

An RL Baselines3 Zoo run folder (``python -m rl_zoo3.train ... -f LOG``) is
``LOG/ALGO/ENV_N`` with the model ``ENV.zip`` and the folder ``ENV/`` of
``config.yml``, ``args.yml`` and ``vecnormalize.pkl`` (:func:`roadenv.rundir.find_zoo_run`);
PPO, SAC and TQC (sb3-contrib) load. Give the run folder, its ``ENV/`` folder or any
model zip in it (``best_model.zip``, a checkpoint).

A plain SB3 ``model.save()`` zip with no ``config.json`` beside it loads with
``config={"algo": ..., "env_kwargs": {...}}``, what that file would hold
(``roadenv evaluate --model NAME=model.zip --model-algo ALGO --model-env KEY=VALUE``).

Either way the env kwargs the run trained with give the observation layout; the
policy is bound to it and refuses any other.
"""

from __future__ import annotations

import pickle
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from agents.base import LayoutSource, resolve_layout, restart_flags
from agents.residual import ResidualBase
from roadenv.envs.config import make_config, merge_env_kwargs
from roadenv.envs.observation import layout_options, observation_names
from roadenv.rundir import (
    CONFIG_JSON,
    MODEL_ZIP,
    VECNORMALIZE,
    RunDirError,
    action_repeat_of,
    bare_model_zip,
    check_action_repeat,
    check_run_document,
    find_zoo_run,
    frame_stack_of,
    normalises_observations,
    read_run_config,
    residual_section,
)

#: algo name -> (module, class) of the model that loads it (TQC, CrossQ: sb3-contrib).
ALGO_CLASSES: dict[str, tuple[str, str]] = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "tqc": ("sb3_contrib", "TQC"),
    "crossq": ("sb3_contrib", "CrossQ"),
}


def algo_class(algo: str) -> Any:
    """The SB3 (or sb3-contrib) class of ``algo`` (ValueError naming the valid ones).

    Raises:
        ImportError: sb3-contrib is not installed (``pip install -e ".[contrib]"``).
    """
    import importlib

    if algo not in ALGO_CLASSES:
        raise ValueError(f"algo must be one of {', '.join(ALGO_CLASSES)}, got {algo!r}")
    module, name = ALGO_CLASSES[algo]
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError as exc:
        raise ImportError(f'{algo} needs {module} (pip install -e ".[contrib]"): {exc}') from exc


@dataclass
class PolicyState:
    """The memory of a policy between two ``predict`` calls: the residual's law's (its
    Kalman filter), the network's (its frame stack or recurrent state) and, with an
    action repeat, the network's held action and the control steps since it acted."""

    law: Any = None
    network: Any = None
    held: np.ndarray | None = None
    age: np.ndarray | None = None


class SB3Policy:
    """An SB3 model with its observation normalisation, bound to its training layout.

    Attributes:
        name: display name (the run directory's name by default).
        observation_names: the layout the policy was trained on.
        env_options: the layout options of its training env (observation mode,
            preview, control rate).
        train_env_kwargs: every RoadRide-v0 option of its training env.
        model: the loaded SB3 model.
        vecnormalize: the unpickled ``VecNormalize`` (statistics only) or None.
        path: the run directory.
        frame_stack: the number of (normalised) observations the model sees at once,
            oldest first, as SB3's ``VecFrameStack`` stacks them in training: a fresh
            episode starts from zeros. With more than one, ``predict`` keeps the stack
            of each env of the batch in SB3's ``state`` (pass back the returned state
            and ``episode_start``, as ``evaluate_policy`` and the harness do).
        residual: the law under a residual policy (:mod:`agents.residual`), or None:
            the network then sees the observation with the law's commands appended and
            its output corrects them. The law's memory and the frame stack travel
            together in ``state`` as a :class:`PolicyState`.
        action_repeat: the network acts at the first control step of each episode and
            every ``action_repeat`` steps after it, and its action is held in between
            (a residual's law still acts at every step), as
            :class:`roadenv.training.repeat.ActionRepeatVecEnv` trains it.
    """

    def __init__(
        self,
        model: Any,
        env_kwargs: dict[str, Any],
        vecnormalize: Any = None,
        name: str = "policy",
        path: Path | None = None,
        frame_stack: int = 1,
        residual: ResidualBase | None = None,
        action_repeat: int = 1,
    ) -> None:
        cfg = make_config(**env_kwargs)
        if isinstance(frame_stack, bool) or not isinstance(frame_stack, int) or frame_stack < 1:
            raise ValueError(f"frame_stack must be an integer >= 1, got {frame_stack!r}")
        self.action_repeat = check_action_repeat(action_repeat, frame_stack)
        self.frame_stack = frame_stack
        self.model = model
        self.train_env_kwargs = dict(env_kwargs)
        self.observation_names = observation_names(cfg)
        self.env_options: dict[str, Any] = layout_options(cfg)
        self.vecnormalize = vecnormalize
        self.name = name
        self.path = path
        self.residual = residual
        if residual is not None and residual.observation_names != self.observation_names:
            raise ValueError(
                f"policy {name!r}: its residual law {residual.law_name!r} is bound to a "
                f"{len(residual.observation_names)}-channel observation, the policy to "
                f"{len(self.observation_names)} channels"
            )

    @property
    def network_width(self) -> int:
        """Width of one observation of the network (before the frame stack)."""
        extra = len(self.residual.extra_names) if self.residual is not None else 0
        return len(self.observation_names) + extra

    def bind(self, env: LayoutSource) -> SB3Policy:
        """This policy, after checking that ``env`` has its training layout.

        Raises:
            ValueError: the layouts differ (naming the first channels that differ).
        """
        check_same_layout(self.name, self.observation_names, self.env_options, env)
        return self

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """Observations as the policy saw them in training (VecNormalize, if any)."""
        obs = np.asarray(observation, dtype=np.float32)
        vn = self.vecnormalize
        if vn is None or not getattr(vn, "norm_obs", False):
            return obs
        rms = vn.obs_rms
        out = np.clip((obs - rms.mean) / np.sqrt(rms.var + vn.epsilon), -vn.clip_obs, vn.clip_obs)
        return out.astype(np.float32)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict`` on normalised observations; float32 actions clipped to [-1, 1].

        Raises:
            ValueError: the observation's width is not the training layout's.
        """
        width = np.shape(observation)[-1] if np.ndim(observation) else 0
        if np.ndim(observation) not in (1, 2) or width != len(self.observation_names):
            raise ValueError(
                f"policy {self.name!r}: trained on an observation of "
                f"{len(self.observation_names)} channels (env options {self.env_options}); "
                f"got shape {np.shape(observation)}"
            )
        if self.residual is None and self.action_repeat == 1:
            return self._network_actions(
                self.normalize(observation), state, episode_start, deterministic
            )
        st = state if isinstance(state, PolicyState) else PolicyState()
        law, law_state = None, None
        net_obs = observation
        if self.residual is not None:
            law, law_state = self.residual.law_actions(observation, st.law, episode_start)
            net_obs = self.residual.augment(observation, law, law_state)
        if self.action_repeat == 1:
            action, net_state = self._network_actions(
                self.normalize(net_obs), st.network, episode_start, deterministic
            )
            held, age = None, None
        else:
            action, net_state, held, age = self._held_actions(
                net_obs, st, episode_start, deterministic
            )
        if self.residual is not None:
            action = self.residual.combine(law, action)
        return action, PolicyState(law_state, net_state, held, age)

    def _held_actions(
        self,
        net_obs: np.ndarray,
        st: PolicyState,
        episode_start: np.ndarray | None,
        deterministic: bool,
    ) -> tuple[np.ndarray, Any, np.ndarray, np.ndarray]:
        """The network's action under the action repeat: new for the envs whose episode
        starts or whose last action is ``action_repeat`` steps old, held for the others;
        (action, network state, held actions, their ages) with ages after this step."""
        single = np.ndim(net_obs) == 1
        batch = np.asarray(net_obs)[None, :] if single else np.asarray(net_obs)
        n = batch.shape[0]
        if st.held is None:
            held = np.zeros((n, 4), dtype=np.float32)
            age = np.zeros(n, dtype=np.int64)
            act = np.ones(n, dtype=bool)
        else:
            if np.shape(st.held) != (n, 4) or np.shape(st.age) != (n,):
                raise ValueError(
                    f"policy {self.name!r}: state holds the held actions of "
                    f"{np.shape(st.held)[0]} envs, the observation is of {n}; pass the "
                    "state returned for the same batch of envs (or None to start)"
                )
            held = np.array(st.held, dtype=np.float32, copy=True)
            age = np.array(st.age, dtype=np.int64, copy=True)
            act = (age >= self.action_repeat) | restart_flags(self.name, episode_start, n)
        net_state = st.network
        if act.any():
            new, net_state = self._network_actions(
                self.normalize(batch), st.network, None, deterministic
            )
            held[act] = new[act]
        age[act] = 0
        age += 1
        return (held[0].copy() if single else held.copy()), net_state, held, age

    def _network_actions(
        self, obs: np.ndarray, state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """The model's actions on normalised observations, through the frame stack."""
        if self.frame_stack > 1:
            obs, state = self.stack(obs, state, episode_start)
        return np.clip(self._forward(obs, deterministic), -1.0, 1.0), state

    def _forward(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        """The network's actions on a (batch of) model input(s), bit for bit what
        ``model.predict`` returns for PPO, SAC, TQC and CrossQ on this Box action space,
        without its per-call checks and conversions (most of a batch of one's time).
        Memoryless, as every policy here."""
        import torch

        single = obs.ndim == 1
        x = torch.as_tensor(obs[None, :] if single else obs, device=self.model.policy.device)
        with torch.no_grad():
            actions = self.model.policy._predict(x, deterministic=deterministic)
        out = actions.cpu().numpy()
        if self.model.policy.squash_output:  # SAC's family: the rescaling predict applies
            out = self.model.policy.unscale_action(out)
        out = out.astype(np.float32, copy=False)
        return out[0] if single else out

    def stack(
        self, obs: np.ndarray, stacked: np.ndarray | None, episode_start: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The frame stack after ``obs``: :func:`stack_frames` with this policy's depth."""
        return stack_frames(obs, stacked, episode_start, self.frame_stack)

    def __repr__(self) -> str:
        return f"SB3Policy({self.name!r}, path={str(self.path)!r})"


def check_same_layout(
    name: str, trained: Sequence[str], env_options: dict[str, Any], env: LayoutSource
) -> None:
    """Refuse (ValueError) an ``env`` whose observation is not the ``trained`` layout of
    policy ``name``: other channels (the first that differ are named) or, when ``env``
    carries its configuration, the same channels under other layout options (a preview
    over another distance, another control rate: the same names, other meanings; a
    policy without a preview reads no preview option)."""
    names, config = resolve_layout(env)
    if tuple(names) != tuple(trained):
        diff = [
            f"{i}: {a!r} vs {b!r}"
            for i, (a, b) in enumerate(zip(trained, names, strict=False))
            if a != b
        ][:3]
        raise ValueError(
            f"policy {name!r} was trained on a {len(trained)}-channel observation (env "
            f"options {env_options}); the env has {len(names)} channels"
            + (f", differing at {'; '.join(diff)}" if diff else "")
        )
    if config is None:
        return
    have = layout_options(config)
    unread = ("preview_distance", "preview_rear") if not env_options.get("preview_points") else ()
    other = {
        k: have[k] for k, v in env_options.items() if k in have and k not in unread and have[k] != v
    }
    if other:
        raise ValueError(
            f"policy {name!r} was trained with "
            + ", ".join(f"{k}={env_options[k]!r}" for k in other)
            + "; the env has "
            + ", ".join(f"{k}={v!r}" for k, v in other.items())
            + f" (make the env with the policy's env_options: {env_options})"
        )


_FLOAT32, _BOOL = np.dtype(np.float32), np.dtype(np.bool_)


def stack_frames(
    obs: np.ndarray,
    stacked: np.ndarray | None,
    episode_start: np.ndarray | None,
    depth: int,
    out: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The frame stack of ``depth`` observations after ``obs``: (model input, new stack).

    SB3's ``VecFrameStack`` rule: the stack rolls by one frame and the newest goes last;
    an env whose episode starts (or with no stack yet) restarts from zeros. ``obs`` is
    one observation (d,) or a batch (n, d); the stack is (n, d * depth) float32,
    written into ``out`` if given (which may be ``stacked`` itself: rolled in place).
    One compiled call does the roll (about 5 µs for a batch of one).

    Raises:
        ValueError: ``depth`` not an integer >= 1, ``obs`` not (d,) or (n, d), or ``out``
            not a writable float32 C-contiguous (n, d * depth) array.
    """
    if not (type(depth) is int or isinstance(depth, np.integer)) or depth < 1:
        raise ValueError(f"depth must be an integer >= 1, got {depth!r}")
    obs = np.asarray(obs)
    if obs.ndim not in (1, 2):
        raise ValueError(
            f"obs must be one observation (d,) or a batch (n, d), got shape {obs.shape}"
        )
    single = obs.ndim == 1
    batch = obs.reshape(1, -1) if single else obs
    if batch.dtype != _FLOAT32 or not batch.flags.c_contiguous:
        batch = np.ascontiguousarray(batch, dtype=np.float32)
    n, d = batch.shape
    width = d * depth
    if out is None:
        new = np.empty((n, width), dtype=np.float32)
    elif (
        not isinstance(out, np.ndarray)
        or out.shape != (n, width)
        or out.dtype != _FLOAT32
        or not (out.flags.c_contiguous and out.flags.writeable)
    ):
        raise ValueError(
            f"out must be a writable float32 C-contiguous array of shape {(n, width)}, got "
            f"{getattr(out, 'dtype', type(out).__name__)} {np.shape(out)}"
        )
    else:
        new = out
    if stacked is None or np.shape(stacked) != (n, width):
        _push_frame(new, new, batch, np.ones(n, dtype=np.bool_))
    else:
        if stacked is not new:  # (rolling ``out`` in place is the loops' case)
            stacked = np.ascontiguousarray(stacked, dtype=np.float32)
        _push_frame(new, stacked, batch, _restart_mask(episode_start, n))
    return (new[0] if single else new), new


def _restart_mask(episode_start: Any, n: int) -> np.ndarray:
    """``episode_start`` as the contiguous boolean (n,) the compiled roll reads."""
    if (
        isinstance(episode_start, np.ndarray)
        and episode_start.dtype == _BOOL
        and episode_start.shape == (n,)
        and episode_start.flags.c_contiguous
    ):
        return episode_start  # SB3's own flags: no copy
    return np.ascontiguousarray(restart_flags("frame stack", episode_start, n))


@nb.njit(cache=True, nogil=True)
def _push_frame(
    new: np.ndarray, stacked: np.ndarray, frame: np.ndarray, restart: np.ndarray
) -> None:
    """Row i of ``new``: row i of ``stacked`` less its oldest frame (zeros where
    ``restart[i]``), then ``frame[i]``. ``new`` may be ``stacked``: the copy runs forward."""
    n, width = new.shape
    d = frame.shape[1]
    keep = width - d
    for i in range(n):
        if restart[i]:
            for j in range(keep):
                new[i, j] = 0.0
        else:
            for j in range(keep):
                new[i, j] = stacked[i, j + d]
        for j in range(d):
            new[i, keep + j] = frame[i, j]


def resolve_run(path: str | Path) -> tuple[Path, Path]:
    """(run directory, model zip) of a run directory, an rl-zoo3 run folder, or a model
    zip inside either.

    Raises FileNotFoundError naming the path if there is no model.
    """
    p = Path(path)
    zoo = find_zoo_run(p) if p.exists() else None
    if zoo is not None:
        return zoo.run_dir, zoo.model
    if p.is_dir():
        model = p / MODEL_ZIP
        if not model.is_file():
            raise FileNotFoundError(f"no {MODEL_ZIP} in the run directory {str(p)!r}")
        return p, model
    if p.is_file():
        if p.suffix.lower() != ".zip":
            raise ValueError(f"model path must be a run directory or a .zip file, got {str(p)!r}")
        return p.parent, p
    raise FileNotFoundError(f"model path {str(p)!r} does not exist")


#: ``config=`` of a model zip with no config.json beside it: what a config.json holds.
BARE_MODEL_CONFIG = '{"algo": "ppo", "env_kwargs": {"obs_mode": "full", ...}}'


def _run_files(
    path: str | Path, config: dict[str, Any] | None = None
) -> tuple[Path, Path, Path, dict[str, Any]]:
    """(run directory, model zip, vecnormalize.pkl path, config document) of ``path``."""
    p = Path(path)
    zoo = find_zoo_run(p) if p.exists() else None
    if zoo is not None:
        _no_config_for_a_run(p, config)
        return zoo.run_dir, zoo.model, zoo.vecnormalize, zoo.document()
    run_dir, model = resolve_run(p)
    if not bare_model_zip(model):
        _no_config_for_a_run(p, config)
        return run_dir, model, run_dir / VECNORMALIZE, read_run_config(run_dir)
    if config is None:
        raise RunDirError(
            f"{model} is a model zip with no {CONFIG_JSON} beside it: give its algorithm and "
            f"the RoadRide-v0 options it trained with, as config={BARE_MODEL_CONFIG}, or "
            f"write them to {run_dir / CONFIG_JSON}"
        )
    return run_dir, model, run_dir / VECNORMALIZE, check_run_document(config, "config")


def _no_config_for_a_run(path: Path, config: dict[str, Any] | None) -> None:
    if config is not None:
        raise ValueError(
            f"{str(path)!r} is a run with its own config: config= is for a model zip with "
            f"no {CONFIG_JSON} beside it"
        )


def check_policy_path(path: str | Path, config: dict[str, Any] | None = None) -> dict[str, Any]:
    """Fail early (FileNotFoundError / ValueError naming the path) without loading torch.

    Checks the model and config exist, the config is valid, its env options are
    RoadRide-v0's, the zip is readable and the normalisation statistics are there
    when the run trained on normalised observations. Returns the config document
    (for an rl-zoo3 run, :meth:`roadenv.rundir.ZooRun.document`). ``config``: the
    document of a model zip with no config.json beside it (see :func:`load_policy`).
    """
    return _checked_run_files(path, config)[3]


def _checked_run_files(
    path: str | Path, config: dict[str, Any] | None = None
) -> tuple[Path, Path, Path, dict[str, Any]]:
    """:func:`_run_files` of ``path`` after the checks of :func:`check_policy_path`."""
    run_dir, model, vn_path, cfg = _run_files(path, config)
    if config is not None:
        where: Any = "config"
    elif cfg.get("source") != "rl-zoo3":
        where = run_dir / "config.json"
    else:
        where = vn_path.parent
    try:
        make_config(**cfg["env_kwargs"])
    except (TypeError, ValueError) as exc:
        raise RunDirError(f"{where}: env_kwargs: {exc}") from exc
    if not zipfile.is_zipfile(model):
        raise ValueError(f"{str(model)!r} is not a valid SB3 model zip (corrupted?)")
    if normalises_observations(cfg) and not vn_path.is_file():
        raise RunDirError(
            f"{vn_path.parent}: the run trained on normalised observations "
            f"(hyperparameters' normalize) but {VECNORMALIZE} is missing; without it the "
            "policy would see raw observations"
        )
    return run_dir, model, vn_path, cfg


def load_policy(
    path: str | Path,
    name: str | None = None,
    device: str = "cpu",
    config: dict[str, Any] | None = None,
) -> SB3Policy:
    """Load a trained policy from a run directory, an rl-zoo3 run folder, or a model zip.

    Args:
        path: run directory (``train.py``) or rl-zoo3 run folder, or a model zip in one,
            or a plain SB3 ``model.save()`` zip with ``config``.
        name: display name (default: the run directory's name).
        device: torch device for the policy (``cpu``).
        config: for a model zip with no config.json beside it, what a config.json would
            hold: ``{"algo": "ppo" | "sac" | "tqc" | "crossq", "env_kwargs": {...}}``,
            the RoadRide-v0 options it trained with (its observation layout); a
            ``vecnormalize.pkl`` beside the zip normalises its observations. Not for a
            run with its own config.

    Raises:
        FileNotFoundError: no such path, no model or no config.
        ValueError: malformed config, corrupted model zip or vecnormalize.pkl, or
            a missing vecnormalize.pkl for a run that normalised its observations.
    """
    run_dir, model_path, vn_path, cfg = _checked_run_files(path, config)
    repeat = action_repeat_of(cfg)  # before any loading: a bad config is refused first
    cls = algo_class(cfg["algo"])
    try:
        model = cls.load(str(model_path), device=device)
    except Exception as exc:  # SB3 raises a variety of errors on a bad zip
        raise ValueError(
            f"cannot load {str(model_path)!r} as an SB3 {cfg['algo'].upper()} model: "
            f"{type(exc).__name__}: {exc}"
        ) from exc
    vecnormalize = None
    if vn_path.is_file():
        try:
            with open(vn_path, "rb") as fh:
                vecnormalize = pickle.load(fh)
            _ = vecnormalize.obs_rms.mean, vecnormalize.obs_rms.var, vecnormalize.clip_obs
        except Exception as exc:
            raise ValueError(
                f"cannot read VecNormalize statistics {str(vn_path)!r}: {type(exc).__name__}: {exc}"
            ) from exc
    policy = SB3Policy(
        model,
        env_kwargs=cfg["env_kwargs"],
        vecnormalize=vecnormalize,
        name=name if name is not None else run_dir.name,
        path=run_dir,
        frame_stack=frame_stack_of(cfg),
        residual=residual_base(cfg),
        action_repeat=repeat,
    )
    trained = getattr(getattr(model, "observation_space", None), "shape", None)
    if trained is not None and tuple(trained) != (policy.network_width * policy.frame_stack,):
        residual = policy.residual
        raise RunDirError(
            f"{model_path}: the model observes shape {tuple(trained)}, but the env options "
            f"the run trained with give {len(policy.observation_names)} channels "
            f"(frame_stack {policy.frame_stack}"
            + (f", residual over {residual.law_name}" if residual is not None else "")
            + ")"
        )
    return policy


def residual_base(doc: dict[str, Any]) -> ResidualBase | None:
    """The law under the run's residual policy (designed as in training), or None.

    The law is designed for the run's env options with the section's ``env`` over them
    (:func:`roadenv.rundir.residual_section`).
    """
    section = residual_section(doc)
    if section is None:
        return None
    law = section.get("law")
    if not isinstance(law, str):
        raise RunDirError(
            f"config.json: hyperparameters.residual.law must be a law name, got {law!r}"
        )
    options = {k: section[k] for k in ("scale", "observe", "roughness") if k in section}
    try:
        config = make_config(**merge_env_kwargs(doc["env_kwargs"], section["env"]))
        return ResidualBase(law, config, **options)
    except (TypeError, ValueError) as exc:
        raise RunDirError(f"config.json: residual law {law!r}: {exc}") from exc
