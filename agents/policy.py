"""Trained Stable-Baselines3 policies as agents: ``load_policy(run_dir_or_model_zip)``.

A run directory (as ``train.py`` writes it) holds:

- ``model.zip``: the SB3 model (PPO or SAC);
- ``vecnormalize.pkl`` (optional): SB3 ``VecNormalize`` statistics; observations are
  normalised with its ``obs_rms``, ``epsilon`` and ``clip_obs`` (no venv needed);
- ``config.json``: at least ``{"algo": "ppo" | "sac", "env_kwargs": {...}}``; the
  env kwargs become the policy's ``env_options``.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

#: The algorithms ``config.json`` may name.
ALGOS = ("ppo", "sac")


class SB3Policy:
    """An SB3 model with its observation normalisation, behind the agents' ``predict``.

    Attributes:
        name: display name (the run directory's name by default).
        env_options: the run's ``env_kwargs`` (observation mode, preview, ...).
        model: the loaded SB3 model.
        vecnormalize: the unpickled ``VecNormalize`` (statistics only) or None.
        path: the run directory.
    """

    def __init__(
        self,
        model: Any,
        env_options: dict[str, Any],
        vecnormalize: Any = None,
        name: str = "policy",
        path: Path | None = None,
    ) -> None:
        self.model = model
        self.env_options = dict(env_options)
        self.vecnormalize = vecnormalize
        self.name = name
        self.path = path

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
        """SB3's ``predict`` on normalised observations; float32 actions clipped to [-1, 1]."""
        actions, state = self.model.predict(
            self.normalize(observation),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )
        return np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0), state

    def __repr__(self) -> str:
        return f"SB3Policy({self.name!r}, path={str(self.path)!r})"


def resolve_run(path: str | Path) -> tuple[Path, Path]:
    """(run directory, model.zip) of a run directory or a model zip inside one.

    Raises FileNotFoundError naming the path if there is no model.
    """
    p = Path(path)
    if p.is_dir():
        model = p / "model.zip"
        if not model.is_file():
            raise FileNotFoundError(f"no model.zip in the run directory {str(p)!r}")
        return p, model
    if p.is_file():
        if p.suffix.lower() != ".zip":
            raise ValueError(f"model path must be a run directory or a .zip file, got {str(p)!r}")
        return p.parent, p
    raise FileNotFoundError(f"model path {str(p)!r} does not exist")


def read_run_config(run_dir: Path) -> dict[str, Any]:
    """``config.json`` of a run: algo (ppo | sac) and env_kwargs; ValueError if malformed."""
    cfg_path = run_dir / "config.json"
    if not cfg_path.is_file():
        raise FileNotFoundError(f"no config.json in the run directory {str(run_dir)!r}")
    try:
        cfg = json.loads(cfg_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{str(cfg_path)!r} is not valid JSON: {exc}") from None
    if not isinstance(cfg, dict):
        raise ValueError(f"{str(cfg_path)!r} must hold a JSON object")
    algo = str(cfg.get("algo", "")).lower()
    if algo not in ALGOS:
        raise ValueError(
            f"{str(cfg_path)!r}: 'algo' must be one of {', '.join(ALGOS)}, got {cfg.get('algo')!r}"
        )
    env_kwargs = cfg.get("env_kwargs", {})
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"{str(cfg_path)!r}: 'env_kwargs' must be an object")
    return {**cfg, "algo": algo, "env_kwargs": env_kwargs}


def check_policy_path(path: str | Path) -> None:
    """Fail early (FileNotFoundError / ValueError naming the path) without loading torch.

    Checks the model and config exist, the config is valid and the zip is readable.
    """
    run_dir, model = resolve_run(path)
    read_run_config(run_dir)
    if not zipfile.is_zipfile(model):
        raise ValueError(f"{str(model)!r} is not a valid SB3 model zip (corrupted?)")


def load_policy(path: str | Path, name: str | None = None, device: str = "cpu") -> SB3Policy:
    """Load a trained policy from a run directory or a ``model.zip`` inside one.

    Args:
        path: run directory, or its ``model.zip``.
        name: display name (default: the run directory's name).
        device: torch device for the policy (``cpu``).

    Raises:
        FileNotFoundError: no such path, no model.zip or no config.json.
        ValueError: malformed config.json, corrupted model zip or vecnormalize.pkl.
    """
    check_policy_path(path)
    run_dir, model_path = resolve_run(path)
    cfg = read_run_config(run_dir)
    from stable_baselines3 import PPO, SAC

    cls = {"ppo": PPO, "sac": SAC}[cfg["algo"]]
    try:
        model = cls.load(str(model_path), device=device)
    except Exception as exc:  # SB3 raises a variety of errors on a bad zip
        raise ValueError(
            f"cannot load {str(model_path)!r} as an SB3 {cfg['algo'].upper()} model: "
            f"{type(exc).__name__}: {exc}"
        ) from None
    vecnormalize = None
    vn_path = run_dir / "vecnormalize.pkl"
    if vn_path.is_file():
        try:
            with open(vn_path, "rb") as fh:
                vecnormalize = pickle.load(fh)
            _ = vecnormalize.obs_rms.mean, vecnormalize.obs_rms.var, vecnormalize.clip_obs
        except Exception as exc:
            raise ValueError(
                f"cannot read VecNormalize statistics {str(vn_path)!r}: {type(exc).__name__}: {exc}"
            ) from None
    return SB3Policy(
        model,
        env_options=cfg["env_kwargs"],
        vecnormalize=vecnormalize,
        name=name if name is not None else run_dir.name,
        path=run_dir,
    )
