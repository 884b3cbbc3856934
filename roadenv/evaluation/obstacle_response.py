"""The car's response over discrete obstacles: one episode per obstacle kind and agent.

Each obstacle of :data:`DEFAULT_OBSTACLES` (half-sine bump, cosine road hump,
one-sided pothole, step; :mod:`roadenv.road.obstacles`) is placed on the road of a
RoadRide-v0 env (``obstacles`` option) at :data:`LEAD_M` metres past the start, and
every agent drives one episode over it, from the same seed (the same road and start).
:func:`obstacle_response` records the heave acceleration at the c.o.g., the tyre
loads and the suspension deflections against the front axle's distance past the
obstacle's leading edge; :func:`plot_obstacle_response` draws them, one column per
obstacle. ``python benchmarks/obstacle_response.py`` writes
``docs/figures/obstacle_response.png`` on a flat measured road.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from agents.base import Policy
from roadenv._validation import check_positive
from roadenv.envs.config import make_config
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.evaluation.harness import bind_agent

#: Front-axle distance from the episode's start to each obstacle's leading edge [m].
LEAD_M = 10.0
#: Distance driven past the point where the rear wheels meet an obstacle [m].
AFTER_M = 12.0
#: Distance before the leading edge that the figure shows [m].
BEFORE_M = 2.0

#: One obstacle of each kind (shapes: :class:`roadenv.road.obstacles.Obstacle`).
DEFAULT_OBSTACLES: dict[str, dict[str, Any]] = {
    "bump": {"kind": "bump", "position": LEAD_M, "height": 0.05, "length": 0.5},
    "hump": {"kind": "hump", "position": LEAD_M, "height": 0.075, "length": 3.7},
    "pothole": {"kind": "pothole", "position": LEAD_M, "height": 0.05, "length": 0.6, "side": "left"},
    "step": {"kind": "step", "position": LEAD_M, "height": 0.03, "length": 0.0},
}  # fmt: skip


@dataclass
class ObstacleTrace:
    """One agent over one obstacle.

    Attributes:
        obstacle: its name (a key of the obstacles given) and spec (the env option).
        agent: the agent's name.
        s: front-axle distance past the obstacle's leading edge [m], at each control step.
        body_acc: heave acceleration at the c.o.g. [m/s^2].
        tyre_load: tyre load over the static load, (4, N), FL FR RL RR [-] (1: static,
            0: the wheel leaves the road).
        deflection: suspension deflection, (4, N) [m] (+ in extension).
        peak_acc: the episode's peak |body_acc| [m/s^2].
        tyre_load_loss: its peak tyre-load loss, max(0, 1 - min tyre_load) [-].
    """

    obstacle: str
    spec: dict[str, Any]
    agent: str
    s: np.ndarray
    body_acc: np.ndarray
    tyre_load: np.ndarray
    deflection: np.ndarray
    peak_acc: float
    tyre_load_loss: float


def obstacle_response(
    agents: Mapping[str, Policy],
    env_options: Mapping[str, Any] | None = None,
    obstacles: Mapping[str, Mapping[str, Any]] | None = None,
    speed_kmh: float = 40.0,
    seed: int = 0,
) -> list[ObstacleTrace]:
    """Drive every agent over every obstacle, one episode each from ``seed``.

    Args:
        agents: name -> agent (a controller of :mod:`agents`, re-bound to each env, or
            any object with SB3's ``predict``).
        env_options: RoadRide-v0 options of every episode (e.g. ``road_file`` of a flat
            road); not ``obstacles``, ``speed_kmh`` or ``episode_seconds``, set here.
        obstacles: name -> obstacle spec (the fields of
            :class:`roadenv.envs.config.ObstacleSpec`, one position); default
            :data:`DEFAULT_OBSTACLES`.
        speed_kmh: driving speed [km/h].
        seed: the episodes' seed (every agent drives the same road).

    Returns:
        One :class:`ObstacleTrace` per obstacle and agent, obstacles first.
    """
    speed = check_positive("speed_kmh", speed_kmh)
    base = dict(env_options or {})
    clash = sorted(set(base) & {"obstacles", "speed_kmh", "episode_seconds"})
    if clash:
        raise ValueError(
            f"env_options must not set {', '.join(clash)}: obstacle_response sets them"
        )
    specs = dict(DEFAULT_OBSTACLES if obstacles is None else obstacles)
    runs = []
    for name, spec in specs.items():
        position = float(spec["position"])
        length = float(spec.get("length", 0.0))
        reach = position + length + make_config(**base).vehicle.wheelbase + AFTER_M
        options = {
            **base,
            "obstacles": [dict(spec)],
            "speed_kmh": speed,
            "episode_seconds": math.ceil(reach / (speed / 3.6) * 10.0) / 10.0,
        }
        make_config(**options)  # every option checked before any episode
        for agent_name in agents:
            runs.append((name, dict(spec), agent_name, options))
    traces = []
    for name, spec, agent_name, options in runs:
        env = RoadRideEnv(**options)
        agent = bind_agent(agent_name, agents[agent_name], env)
        traces.append(_drive(env, agent, agent_name, name, spec, seed))
        env.close()
    return traces


def _drive(
    env: RoadRideEnv, agent: Policy, agent_name: str, name: str, spec: dict[str, Any], seed: int
) -> ObstacleTrace:
    obs, info = env.reset(seed=seed)
    core = env.core
    start = float(core.start[0])
    static = env.config.vehicle.static_tyre_load
    s, acc, load, defl = [], [], [], []
    state: Any = None
    episode_start = np.ones(1, dtype=bool)
    done = False
    while not done:
        action, state = agent.predict(
            obs[None, :], state=state, episode_start=episode_start, deterministic=True
        )
        episode_start = np.zeros(1, dtype=bool)
        obs, _, te, tr, info = env.step(np.asarray(action, dtype=np.float32).reshape(4))
        s.append(float(core.pos[0, 0]) - start - float(spec["position"]))
        acc.append(info["body_acc"])
        load.append(1.0 + info["tire_force"] / static)
        defl.append(info["deflection"])
        done = te or tr
    body_acc = np.array(acc)
    tyre_load = np.array(load).T
    return ObstacleTrace(
        obstacle=name,
        spec=spec,
        agent=agent_name,
        s=np.array(s),
        body_acc=body_acc,
        tyre_load=tyre_load,
        deflection=np.array(defl).T,
        peak_acc=float(np.max(np.abs(body_acc))),
        tyre_load_loss=float(max(0.0, 1.0 - tyre_load.min())),
    )


def _title(spec: Mapping[str, Any]) -> str:
    kind, h, ell = spec["kind"], float(spec["height"]), float(spec["length"])
    side = spec.get("side", "both")
    where = "" if side == "both" else f", {side}"
    if kind == "step":
        ramp = "sharp" if ell == 0 else f"{ell:g} m ramp"
        return f"step {100 * h:g} cm ({ramp})"
    what = "deep" if kind == "pothole" else "high"
    return f"{kind} {100 * h:g} cm {what}, {ell:g} m long{where}"


def plot_obstacle_response(traces: list[ObstacleTrace], wheelbase: float = 2.97) -> Figure:
    """Body acceleration, tyre load and deflection against distance, one column per obstacle.

    Colour: the agent; solid: the front wheel on the obstacle's side (left for the
    default ones), dashed: the rear wheel behind it, which meets the obstacle one
    wheelbase later (the grey lines at 0 and L). The column titles give each agent's
    peak |acceleration| and peak tyre-load loss.
    """
    names = list(dict.fromkeys(t.obstacle for t in traces))
    agents = list(dict.fromkeys(t.agent for t in traces))
    fig = Figure(figsize=(3.4 * len(names), 7.6))
    axes = fig.subplots(3, len(names), squeeze=False, sharex="col")
    cmap = matplotlib.colormaps["tab10"]
    for col, name in enumerate(names):
        rows = [t for t in traces if t.obstacle == name]
        side = rows[0].spec.get("side", "both")
        front, rear = (1, 3) if side == "right" else (0, 2)
        wheel = "right" if side == "right" else "left"
        lines = []
        for t in rows:
            color = "k" if t.agent == "passive" else cmap((agents.index(t.agent)) % 10)
            keep = t.s >= -BEFORE_M
            s = t.s[keep]
            axes[0, col].plot(s, t.body_acc[keep], color=color, lw=1.0, label=t.agent)
            axes[1, col].plot(s, t.tyre_load[front, keep], color=color, lw=1.0)
            axes[1, col].plot(s, t.tyre_load[rear, keep], color=color, lw=1.0, ls="--")
            axes[2, col].plot(s, 1e3 * t.deflection[front, keep], color=color, lw=1.0)
            axes[2, col].plot(s, 1e3 * t.deflection[rear, keep], color=color, lw=1.0, ls="--")
            lines.append(f"{t.agent}: {t.peak_acc:.1f} m/s², loss {t.tyre_load_loss:.2f}")
        axes[0, col].set_title(_title(rows[0].spec) + "\n" + "\n".join(lines), fontsize=8)
        for ax in axes[:, col]:
            ax.axvline(0.0, color="0.6", lw=0.8)
            ax.axvline(wheelbase, color="0.6", lw=0.8, ls="--")
            ax.grid(alpha=0.3)
        axes[1, col].axhline(1.0, color="0.6", lw=0.6)
        axes[1, col].axhline(0.0, color="0.3", lw=0.6)
        axes[2, col].set_xlabel("front axle past the leading edge [m]")
        if col == 0:
            axes[0, col].set_ylabel("heave acc at c.o.g. [m/s²]")
            axes[1, col].set_ylabel(f"tyre load / static, {wheel} [-]")
            axes[2, col].set_ylabel(f"deflection, {wheel} [mm]")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[1, 0].plot([], [], color="0.3", lw=1.0, label="front")
    axes[1, 0].plot([], [], color="0.3", lw=1.0, ls="--", label="rear (one wheelbase later)")
    axes[1, 0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig
