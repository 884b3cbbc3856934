"""The registry of classical laws: ``make_agent(name, **params)`` with the tuned gains by default."""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from agents import laws
from agents.base import Controller
from agents.lqr import ClippedLQR
from roadenv.vehicle.params import VehicleParams

#: Where :mod:`agents.tune` writes the tuned gains and :func:`make_agent` reads them.
TUNED_GAINS_PATH = Path(__file__).with_name("tuned_gains.json")

#: name -> factory(params=VehicleParams, **gains); the order is the one of ``--agents all``.
AGENTS: dict[str, Callable[..., Controller]] = {
    "passive": lambda params=None: laws.PassiveController(params=params),
    "soft": laws.soft,
    "hard": laws.hard,
    "skyhook": laws.Skyhook,
    "skyhook_onoff": laws.SkyhookOnOff,
    "groundhook": laws.Groundhook,
    "hybrid": laws.Hybrid,
    "add": laws.ADD,
    "sh_add": laws.SkyhookADD,
    "lqr": ClippedLQR,
}

#: Tunable parameters of each law (the others have none).
GAIN_NAMES: dict[str, tuple[str, ...]] = {
    "skyhook": ("c_sky",),
    "groundhook": ("c_gnd",),
    "hybrid": ("alpha", "gain"),
    "sh_add": ("alpha",),
    "lqr": ("comfort_gain", "control_weight"),
}


@functools.lru_cache(maxsize=1)
def _tuned_gains_cached(path: str, mtime: float) -> dict[str, dict[str, Any]]:
    data = json.loads(Path(path).read_text())
    gains = data.get("gains", {})
    if not isinstance(gains, dict):
        raise ValueError(f"{path}: 'gains' must be an object of agent -> parameters")
    return {str(k): dict(v) for k, v in gains.items()}


def tuned_gains(path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """The tuned gains per agent from ``agents/tuned_gains.json`` ({} if the file is absent)."""
    p = Path(path) if path is not None else TUNED_GAINS_PATH
    if not p.is_file():
        return {}
    return dict(_tuned_gains_cached(str(p), p.stat().st_mtime))


def check_agent_name(name: str) -> str:
    """Return ``name``, or raise ValueError listing the registered names."""
    if name not in AGENTS:
        raise ValueError(f"unknown agent {name!r}; valid agents: {', '.join(AGENTS)}")
    return name


def make_agent(
    name: str,
    *,
    params: VehicleParams | None = None,
    tuned: bool = True,
    **gains: Any,
) -> Controller:
    """A classical controller by registry name.

    Args:
        name: one of :data:`AGENTS` (passive, soft, hard, skyhook, skyhook_onoff,
            groundhook, hybrid, add, sh_add, lqr).
        params: vehicle whose damper range the law commands (default Table 1's).
        tuned: start from the gains in ``agents/tuned_gains.json`` (True) or from the
            class defaults (False).
        **gains: law parameters (see :data:`GAIN_NAMES`); they override the tuned ones.

    Raises:
        ValueError: unknown agent name or a bad parameter value.
        TypeError: a parameter the law does not have.
    """
    check_agent_name(name)
    valid = GAIN_NAMES.get(name, ())
    unknown = sorted(set(gains) - set(valid))
    if unknown:
        raise TypeError(
            f"unknown parameter(s) {', '.join(unknown)} for agent {name!r}; "
            f"valid: {', '.join(valid) if valid else 'none'}"
        )
    kwargs: dict[str, Any] = {}
    if tuned:
        kwargs.update({k: v for k, v in tuned_gains().get(name, {}).items() if k in valid})
    kwargs.update(gains)
    agent = AGENTS[name](params=params, **kwargs)
    agent.name = name
    return agent
