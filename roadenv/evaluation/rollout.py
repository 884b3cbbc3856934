"""Batched rollouts: N first episodes of one policy in one RoadRideVectorEnv, with ride metrics.

All N episodes run at once (observation batch -> ``predict`` -> step). Env i is
seeded ``seed + i``; an env is masked out after its first episode ends (with the
vector env's NEXT_STEP autoreset, the step after a ``done`` starts a new episode,
which is never counted). Metrics are accumulated online per episode, so memory
grows only with the stored body-acceleration record (for the PSD).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from roadenv.comfort import vdv_of_weighted
from roadenv.comfort.metrics import RIDE_METRICS
from roadenv.envs.mo_env import OBJECTIVES, TERMINAL_SHARE, reward_weight_vector
from roadenv.vehicle.params import CORNERS

if TYPE_CHECKING:
    from agents.base import Policy
    from roadenv.envs.vector import RoadRideVectorEnv

#: Per-episode metrics: name -> (unit, definition). Lower is better for all but
#: ``mean_reward``.
METRICS: dict[str, tuple[str, str]] = {
    "body_acc_weighted_rms": RIDE_METRICS["body_acc_weighted_rms"],
    "body_acc_rms": RIDE_METRICS["body_acc_rms"],
    "vdv": RIDE_METRICS["vdv"],
    "body_acc_max": RIDE_METRICS["body_acc_max"],
    "roll_rms": RIDE_METRICS["roll_rms"],
    "pitch_rms": RIDE_METRICS["pitch_rms"],
    "tire_force_rms": ("N", "RMS dynamic tyre force, mean of the four corners"),
    **{f"tire_force_rms_{c}": ("N", f"RMS dynamic tyre force, {c}") for c in CORNERS},
    "tire_load_rel_rms": ("-", "RMS dynamic / static tyre load, mean of the four corners"),
    "tire_load_loss_max": (RIDE_METRICS["tire_load_loss_max"][0], "peak tyre-load loss: max over time and the four wheels of max(0, -dynamic / static tyre load) (1: lift-off)"),
    "deflection_rms": ("m", "RMS suspension deflection, mean of the four corners"),
    "deflection_max": ("m", "largest |suspension deflection| over the four corners"),
    "bump_contacts": ("count", "bump-stop contact events: steps at which a wheel's bump force becomes nonzero, summed over wheels"),
    "mean_reward": ("1/step", "mean env reward per step (default weights unless env options change them)"),
    "damper_energy": RIDE_METRICS["damper_energy"],
    "terminated": ("fraction", "1 if the episode ended on a physical failure (lift-off, overtravel), else 0"),
    **{
        f"objective_{name}": (
            "1/step",
            f"MORoadRide-v0 objective {name}: mean per step of the reward's {name} term before "
            "its weight (with the terminal penalty's share); minus the vector reward's mean",
        )
        for name in OBJECTIVES
    },
}  # fmt: skip
#: The per-objective metrics (MORoadRide-v0's objectives, as costs: lower is better).
OBJECTIVE_METRICS: tuple[str, ...] = tuple(f"objective_{name}" for name in OBJECTIVES)

#: Metrics where a higher value is better.
HIGHER_IS_BETTER = frozenset({"mean_reward"})


@dataclass
class Rollout:
    """The first episode of each env of a batch: per-episode metrics and the acceleration record.

    Attributes:
        metrics: metric name -> (n,) per-episode values (see :data:`METRICS`).
        lengths: (n,) control steps of each episode.
        body_acc: (max_steps, n) heave acceleration at the c.o.g. [m/s^2] at the control
            rate (NaN after an episode's end).
        fs: control rate [Hz].
        seeds: (n,) the road seed of each episode.
        road_digest: a hash of the roads driven (common random numbers check).
    """

    metrics: dict[str, np.ndarray]
    lengths: np.ndarray
    body_acc: np.ndarray
    fs: float
    seeds: np.ndarray
    road_digest: str


def env_for(episodes: int, env_kwargs: Mapping[str, Any]) -> RoadRideVectorEnv:
    """A RoadRideVectorEnv of ``episodes`` envs with these options."""
    from roadenv.envs.vector import RoadRideVectorEnv

    return RoadRideVectorEnv(num_envs=episodes, **dict(env_kwargs))


def _road_digest(env: RoadRideVectorEnv) -> str:
    """A hash of the roads and the start offsets of the episodes just reset."""
    import hashlib

    core = env.core
    road = core.road[:1] if core.road.strides[0] == 0 else core.road  # a shared road: once
    h = hashlib.sha1(np.ascontiguousarray(road).tobytes())
    h.update(np.ascontiguousarray(core.start).tobytes())
    return h.hexdigest()[:16]


def rollout(policy: Policy, env: RoadRideVectorEnv, seed: int, record: bool = True) -> Rollout:
    """Run the first episode of every env of ``env`` (a RoadRideVectorEnv) under ``policy``.

    Args:
        policy: any object with SB3's ``predict`` (batched observations); one that
            names its ``observation_names`` must name the env's (ValueError otherwise).
        env: the vector env; it is reset with ``seed`` (env i seeded seed + i).
        seed: road seed of env 0.
        record: keep the heave acceleration record (for the PSD).
    """
    own = getattr(policy, "observation_names", None)
    if own is not None and tuple(own) != tuple(env.observation_names):
        raise ValueError(
            f"{getattr(policy, 'name', type(policy).__name__)}: bound to a {len(own)}-channel "
            f"observation, the env has {len(env.observation_names)} channels; bind the "
            "controller to this env"
        )
    n = env.num_envs
    cfg = env.config
    max_steps = cfg.n_steps
    obs, info = env.reset(seed=seed)
    digest = _road_digest(env)
    static = np.array(
        [cfg.vehicle.with_payload(float(m)).static_tyre_load for m in info["payload_kg"]]
    )
    active = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    terminated = np.zeros(n, dtype=bool)
    s_aw2 = np.zeros(n)
    s_acc2 = np.zeros(n)
    s_roll2 = np.zeros(n)
    s_pitch2 = np.zeros(n)
    s_tf2 = np.zeros((n, 4))
    s_rel2 = np.zeros((n, 4))
    s_d2 = np.zeros((n, 4))
    d_max = np.zeros(n)
    acc_max = np.zeros(n)
    loss_max = np.zeros(n)  # largest (static - tyre load) / static, never below 0
    contacts = np.zeros(n)
    s_reward = np.zeros(n)
    s_energy = np.zeros(n)
    in_contact = np.zeros((n, 4), dtype=bool)
    # The objectives are the reward's terms before their weights: info holds them with
    # the weights applied (RideCore.terms), so divide the weights out (a zero weight
    # leaves its objective unmeasured: NaN).
    weights = reward_weight_vector(cfg.reward)
    unweight = np.where(weights > 0.0, 1.0 / np.where(weights > 0.0, weights, 1.0), np.nan)
    s_obj = np.zeros((n, len(OBJECTIVES)))
    acc_rec = np.full((max_steps if record else 0, n), np.nan)
    aw_rec = np.zeros((max_steps, n))  # zero after an episode's end
    state: Any = None
    episode_start = np.ones(n, dtype=bool)
    for t in range(max_steps):
        actions, state = policy.predict(
            obs, state=state, episode_start=episode_start, deterministic=True
        )
        obs, reward, term, trunc, info = env.step(np.asarray(actions, dtype=np.float32))
        m = active
        mf = m.astype(np.float64)
        aw = info["weighted_acc"]
        s_aw2 += mf * aw**2
        aw_rec[t] = mf * aw
        acc = info["body_acc"]
        s_acc2 += mf * acc**2
        acc_max = np.where(m, np.maximum(acc_max, np.abs(acc)), acc_max)
        s_roll2 += mf * info["roll"] ** 2
        s_pitch2 += mf * info["pitch"] ** 2
        tf = info["tire_force"]
        s_tf2 += mf[:, None] * tf**2
        rel = tf / static
        s_rel2 += mf[:, None] * rel**2
        loss_max = np.where(m, np.maximum(loss_max, -rel.min(axis=1)), loss_max)
        d = info["deflection"]
        s_d2 += mf[:, None] * d**2
        d_max = np.where(m, np.maximum(d_max, np.abs(d).max(axis=1)), d_max)
        contact = info["bump_force"] != 0.0
        contacts += mf * np.sum(contact & ~in_contact, axis=1)
        in_contact = contact
        s_reward += mf * reward
        s_energy += mf * info["damper_energy"]
        terms = np.stack([info[f"reward_{name}"] for name in OBJECTIVES], axis=1)
        s_obj += mf[:, None] * (
            terms * unweight + info["reward_terminal"][:, None] * TERMINAL_SHARE
        )
        if record:
            acc_rec[t, m] = acc[m]
        steps += m
        terminated |= m & term
        done = term | trunc
        episode_start = done
        active = m & ~done
        if not active.any():
            break
    if active.any():  # cannot happen: the env truncates at n_steps
        raise RuntimeError(f"{int(active.sum())} episode(s) did not end within {max_steps} steps")
    k = steps.astype(np.float64)
    fs = float(cfg.control_hz)
    metrics: dict[str, np.ndarray] = {
        "body_acc_weighted_rms": np.sqrt(s_aw2 / k),
        "body_acc_rms": np.sqrt(s_acc2 / k),
        "vdv": np.asarray(vdv_of_weighted(aw_rec, fs, axis=0), dtype=np.float64).reshape(n),
        "body_acc_max": acc_max,
        "roll_rms": np.sqrt(s_roll2 / k),
        "pitch_rms": np.sqrt(s_pitch2 / k),
    }
    tf_rms = np.sqrt(s_tf2 / k[:, None])
    metrics["tire_force_rms"] = tf_rms.mean(axis=1)
    for i, c in enumerate(CORNERS):
        metrics[f"tire_force_rms_{c}"] = tf_rms[:, i]
    metrics["tire_load_rel_rms"] = np.sqrt(s_rel2 / k[:, None]).mean(axis=1)
    metrics["tire_load_loss_max"] = loss_max
    metrics["deflection_rms"] = np.sqrt(s_d2 / k[:, None]).mean(axis=1)
    metrics["deflection_max"] = d_max
    metrics["bump_contacts"] = contacts
    metrics["mean_reward"] = s_reward / k
    metrics["damper_energy"] = s_energy
    metrics["terminated"] = terminated.astype(np.float64)
    for j, name in enumerate(OBJECTIVE_METRICS):
        metrics[name] = s_obj[:, j] / k
    assert set(metrics) == set(METRICS)
    return Rollout(
        metrics={name: metrics[name] for name in METRICS},
        lengths=steps,
        body_acc=acc_rec,
        fs=fs,
        seeds=np.arange(seed, seed + n),
        road_digest=digest,
    )


def body_acc_psd(r: Rollout, nperseg: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD of the heave acceleration [(m/s^2)^2/Hz], averaged over full-length episodes.

    Episodes that ended early are left out (all of them if every episode did).
    Returns (f [Hz], psd); empty arrays without a record.
    """
    from scipy.signal import welch

    if r.body_acc.size == 0:
        return np.zeros(0), np.zeros(0)
    full = r.lengths == r.lengths.max()
    x = r.body_acc[: int(r.lengths.max()), full].T
    seg = min(nperseg, x.shape[1])
    f, p = welch(x, fs=r.fs, nperseg=seg, axis=-1)
    return f, p.mean(axis=0)
