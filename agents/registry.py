"""The registry of classical laws: ``make_agent(name, env, **gains)``, tuned gains by default."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

from agents import laws
from agents.base import Controller, LayoutSource, resolve_layout
from agents.kalman import LQRKF, PreviewLQRKF
from agents.lqr import ClippedLQR
from agents.mpc import MPC, PreviewMPC, PreviewMPCKF
from agents.preview import PreviewLQR
from agents.schedule import ScheduledLaw, is_scheduled

#: Where ``roadenv tune`` writes the tuned gains and :func:`make_agent` reads them.
TUNED_GAINS_PATH = Path(__file__).with_name("tuned_gains.json")

#: name -> controller class; the order is the one of ``--agents all``.
AGENTS: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (
        laws.PassiveController,
        laws.Soft,
        laws.Hard,
        laws.Skyhook,
        laws.SkyhookOnOff,
        laws.Groundhook,
        laws.Hybrid,
        laws.ADD,
        laws.SkyhookADD,
        ClippedLQR,
        PreviewLQR,
        LQRKF,
        PreviewLQRKF,
        MPC,
        PreviewMPC,
        PreviewMPCKF,
    )
}

#: Tunable parameters of each law (the others have none).
GAIN_NAMES: dict[str, tuple[str, ...]] = {
    "skyhook": ("c_sky",),
    "groundhook": ("c_gnd",),
    "hybrid": ("alpha", "gain"),
    "sh_add": ("alpha",),
    "lqr": ("comfort_gain", "control_weight"),
    "preview_lqr": ("comfort_gain", "control_weight"),
    "lqr_kf": ("comfort_gain", "control_weight"),
    "preview_lqr_kf": ("comfort_gain", "control_weight"),
}

#: Options of the laws that ``roadenv tune`` does not tune (their defaults were chosen by
#: a study of their own: the MPC's in experiments/mpc_tuning); make_agent takes them.
OPTION_NAMES: dict[str, tuple[str, ...]] = {
    "mpc": ("horizon", "iterations", "preview"),
    "preview_mpc": ("horizon", "iterations", "preview"),
    "preview_mpc_kf": ("horizon", "iterations"),
}


@functools.lru_cache(maxsize=4)
def _tuned_gains_cached(path: str, mtime: float) -> dict[str, dict[str, Any]]:
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read the tuned gains {path}: {exc}") from exc
    gains = data.get("gains") if isinstance(data, dict) else None
    if not isinstance(gains, dict) or not all(isinstance(v, dict) for v in gains.values()):
        raise ValueError(f"{path}: 'gains' must be an object of agent -> {{parameter: value}}")
    return {str(k): dict(v) for k, v in gains.items()}


def tuned_gains(path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """The tuned gains per agent from ``agents/tuned_gains.json`` (or ``path``).

    Raises:
        FileNotFoundError: the file does not exist (naming it).
        ValueError: it is not a readable tuning document (naming it).
    """
    p = Path(path) if path is not None else TUNED_GAINS_PATH
    if not p.is_file():
        raise FileNotFoundError(
            f"the tuned gains file {p} does not exist; run `roadenv tune` to write it, or "
            "pass tuned=False for the laws' default gains"
        )
    return dict(_tuned_gains_cached(str(p), p.stat().st_mtime))


def check_agent_name(name: str) -> str:
    """Return ``name``, or raise ValueError listing the registered names."""
    if name not in AGENTS:
        raise ValueError(f"unknown agent {name!r}; valid agents: {', '.join(AGENTS)}")
    return name


def default_env_options(name: str) -> dict[str, Any]:
    """Env options that give law ``name`` an observation with the channels it reads."""
    return dict(AGENTS[check_agent_name(name)].default_env_options)


def make_agent(name: str, env: LayoutSource, *, tuned: bool = True, **gains: Any) -> Controller:
    """A classical controller by registry name, bound to ``env``'s observation layout.

    Args:
        name: one of :data:`AGENTS` (passive, soft, hard, skyhook, skyhook_onoff,
            groundhook, hybrid, add, sh_add, lqr, preview_lqr, lqr_kf, preview_lqr_kf).
        env: what the controller is bound to: a RoadRide-v0 env, a Gymnasium vector
            env, an SB3 VecEnv, a :class:`~roadenv.envs.RideConfig` or a tuple of
            observation channel names (see :func:`agents.base.resolve_layout`). Its
            car gives the damper range the law commands.
        tuned: start from the gains in ``agents/tuned_gains.json`` (True) or from the
            class defaults (False).
        **gains: law parameters (see :data:`GAIN_NAMES`); they override the tuned ones.

    A law designed for one speed (``preview_lqr``, ``lqr_kf``, ``preview_lqr_kf``) bound
    to an env that draws its speed from a range and observes it (``observe_speed=True``)
    is scheduled on the speed: a :class:`agents.schedule.ScheduledLaw`.

    Raises:
        ValueError: unknown agent name, a bad parameter value, or a layout without a
            channel the law reads (naming it and the options that provide it).
        TypeError: a parameter the law does not have, or an ``env`` of another kind.
        FileNotFoundError: ``tuned=True`` and the tuned gains file is missing.
    """
    check_agent_name(name)
    tunable = GAIN_NAMES.get(name, ())
    valid = (*tunable, *OPTION_NAMES.get(name, ()))
    unknown = sorted(set(gains) - set(valid))
    if unknown:
        raise TypeError(
            f"unknown parameter(s) {', '.join(unknown)} for agent {name!r}; "
            f"valid: {', '.join(valid) if valid else 'none'}"
        )
    kwargs: dict[str, Any] = {}
    if tuned and tunable:
        kwargs.update({k: v for k, v in tuned_gains().get(name, {}).items() if k in tunable})
    kwargs.update(gains)
    cls = AGENTS[name]
    if cls.speed_dependent and is_scheduled(resolve_layout(env)[1]):
        return ScheduledLaw(cls, env, **kwargs)
    return cls(env, **kwargs)
