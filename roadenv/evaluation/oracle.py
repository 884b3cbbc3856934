"""The oracle: the best a semi-active car can do on one road, known in advance.

Savaresi & Spelta (2007) bound semi-active performance by the non-causal optimum: the
sequence of damper commands, each within the damper's range, that minimises the cost
over the whole record with the road known beforehand. Here the criterion is the episode's
reward (the env's own, with its configured weights, the default ones unless changed):

    maximise  R(a) = sum_k r_k(a)   over  a in [-1, 1]^(n_steps x 4)

with ``R`` and its exact gradient from :class:`roadenv.envs.adjoint.EpisodeGradient`
(the env's step kernel forward, its discrete adjoint backward), solved by scipy's
L-BFGS-B on the box. The problem is not convex (the damper force is bilinear in the
command and the relative velocity), so the answer is a local optimum near its warm
start: the commands of the best causal agent on that road (by default the tuned
``lqr``), replayed. The best point seen is kept, so the oracle is never worse than its
warm start; it is returned in float32, the env's action type, so replaying it in any
RoadRide-v0 env reproduces its reward exactly.

    from roadenv.envs.config import make_config
    from roadenv.evaluation.oracle import solve_oracle
    res = solve_oracle(make_config(road_class="C", speed_kmh=70.0), seed=24601)
    res.mean_reward, res.warm_start_mean_reward, res.seconds
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents import check_agent_name, default_env_options, make_agent
from agents.base import Policy
from roadenv._io import atomic_path
from roadenv._progress import progress_bar
from roadenv._validation import check_positive_int
from roadenv.envs.adjoint import EpisodeGradient
from roadenv.envs.config import RideConfig, make_config
from roadenv.envs.observation import LAYOUT_OPTIONS

#: The oracle's agent name in the harness and the CLI.
ORACLE = "oracle"
#: Warm-start agent by default: the tuned clipped-optimal LQR (the best causal law
#: without preview in docs/baselines.md).
DEFAULT_WARM_START = "lqr"
#: L-BFGS-B iterations by default: on 10 s roads at C 70 km/h the oracle holds 99.9 %
#: of its improvement over lqr after 100-160 iterations (benchmarks/bench_oracle.py).
DEFAULT_MAXITER = 200


@dataclass(frozen=True)
class OracleResult:
    """The oracle on one road.

    Attributes:
        seed: the road seed.
        actions: (n_steps, 4) float32 commands in [-1, 1] (FL, FR, RL, RR).
        reward: the episode's reward (sum over its steps) under ``actions``.
        mean_reward: reward per step.
        steps: control steps of the episode (n_steps unless it terminated).
        terminated: the episode ended on a physical failure.
        warm_start_reward: the episode's reward under the warm start's commands.
        warm_start_mean_reward: its reward per step.
        iterations: L-BFGS-B iterations.
        evaluations: reward-and-gradient evaluations.
        seconds: wall time of the optimisation (warm start and replay included).
        history: (iterations,) the best episode reward seen after each iteration, over
            the warm start's steps (its reward per step unless the episode length changed).
    """

    seed: int
    actions: np.ndarray
    reward: float
    mean_reward: float
    steps: int
    terminated: bool
    warm_start_reward: float
    warm_start_mean_reward: float
    iterations: int
    evaluations: int
    seconds: float
    history: np.ndarray


def episode_key(road_class: str, speed_kmh: float, seed: int) -> str:
    """The name of an episode's array in ``oracle_actions.npz``: ``C70_24601``."""
    return f"{road_class}{float(speed_kmh):g}_{int(seed)}"


def _agent_config(agent: Any, config: RideConfig) -> RideConfig:
    """``config`` with the observation layout ``agent`` reads (its layout options only)."""
    opts = getattr(agent, "env_options", None) or {}
    layout = {k: v for k, v in opts.items() if k in LAYOUT_OPTIONS}
    cfg = make_config(config, **layout)
    if cfg.n_steps != config.n_steps or cfg.control_hz != config.control_hz:
        raise ValueError(
            f"the warm-start agent runs at control_hz={cfg.control_hz:g}, the oracle's episode "
            f"at {config.control_hz:g}: its commands do not fit the episode"
        )
    return cfg


def warm_start_agent(warm_start: Any, config: RideConfig) -> tuple[Any, RideConfig]:
    """The warm-start agent bound to the episode's env (``config`` with its layout).

    ``warm_start`` is a registry name (built with its tuned gains) or an agent with
    ``predict`` (a controller is re-bound with its ``bind``).

    Raises:
        ValueError: an unknown name, an agent without ``predict``, or one whose layout
            changes the control rate.
    """
    if isinstance(warm_start, str):
        cfg = make_config(config, **default_env_options(warm_start))
        return make_agent(warm_start, cfg), cfg
    if not callable(getattr(warm_start, "predict", None)):
        raise ValueError(
            "warm_start must be an agent name, an agent with predict(observation, ...) or an "
            f"(n_steps, 4) array of actions; got {type(warm_start).__name__}"
        )
    cfg = _agent_config(warm_start, config)
    agent = warm_start.bind(cfg) if callable(getattr(warm_start, "bind", None)) else warm_start
    return agent, cfg


def record_actions(agent: Policy, config: RideConfig, seed: int) -> np.ndarray:
    """The actions (n_steps, 4) float32 ``agent`` takes in the episode ``config``, ``seed``.

    The agent drives a RoadRide-v0 env as a batch of one, the way the harness's rollout
    drives it (``state`` and ``episode_start`` passed, actions cast to float32). Rows
    after an early termination repeat the last action (the env never applies them).
    ``agent`` must read ``config``'s observation layout (see :func:`warm_start_agent`).
    """
    from roadenv.envs.ride_env import RoadRideEnv

    env = RoadRideEnv(config=config)
    obs, _ = env.reset(seed=int(seed))
    n = config.n_steps
    actions = np.zeros((n, 4), dtype=np.float32)
    state: Any = None
    start = np.ones(1, dtype=bool)
    t = 0
    for t in range(n):
        a, state = agent.predict(obs[None, :], state=state, episode_start=start, deterministic=True)
        actions[t] = np.asarray(a, dtype=np.float32).reshape(4)
        start = np.zeros(1, dtype=bool)
        obs, _, term, trunc, _ = env.step(actions[t])
        if term or trunc:
            break
    actions[t + 1 :] = actions[t]
    env.close()
    return actions


def solve_oracle(
    config: RideConfig,
    seed: int,
    warm_start: Any = DEFAULT_WARM_START,
    maxiter: int = DEFAULT_MAXITER,
) -> OracleResult:
    """The oracle's commands on the road of ``config`` seeded ``seed`` (see the module doc).

    Args:
        config: the episode's configuration (the harness passes the condition's).
        seed: the road seed.
        warm_start: where L-BFGS-B starts: an agent name (default ``"lqr"``, tuned), an
            agent with ``predict`` whose recorded commands on this road are replayed, or
            an (n_steps, 4) array of actions.
        maxiter: L-BFGS-B iterations at most.

    Returns:
        The best commands seen, never worse than the warm start's.

    Raises:
        ValueError: a bad seed, maxiter, or warm start (before any work is done).
    """
    from scipy.optimize import Bounds, minimize
    from threadpoolctl import threadpool_limits

    check_positive_int("maxiter", maxiter)
    t0 = time.perf_counter()
    problem = EpisodeGradient(config, seed)
    if isinstance(warm_start, (np.ndarray, list, tuple)):
        a0 = np.asarray(warm_start, dtype=np.float32)
        if a0.shape != (problem.n_steps, 4):
            raise ValueError(
                f"warm_start actions must have shape ({problem.n_steps}, 4), got {a0.shape}"
            )
        a0 = np.clip(a0, -1.0, 1.0)
    else:
        agent, cfg = warm_start_agent(warm_start, config)
        a0 = record_actions(agent, cfg, seed)
    n = problem.n_steps
    r0 = problem.reward(a0)
    steps0 = problem.steps
    best_reward, best_x = r0, a0.astype(np.float64).ravel()

    def cost(z: np.ndarray) -> tuple[float, np.ndarray]:
        nonlocal best_reward, best_x
        r, g = problem.reward_and_gradient(z.reshape(n, 4))
        if r > best_reward:
            best_reward, best_x = r, z.copy()
        return -r / n, -g.ravel() / n  # minimise minus the reward per step

    history: list[float] = []
    size = 4 * n
    # L-BFGS-B's vector operations (a few thousand entries) in one BLAS thread: spread
    # over threads they cost ten times more on a busy machine (the limit is lifted after).
    with threadpool_limits(limits=1, user_api="blas"):
        res = minimize(
            cost,
            best_x.copy(),
            jac=True,
            method="L-BFGS-B",
            callback=lambda _: history.append(best_reward / steps0),
            bounds=Bounds(-np.ones(size), np.ones(size)),
            options={"maxiter": int(maxiter), "ftol": 1e-12, "gtol": 1e-12},
        )
    # The env's actions are float32: round the best point and keep it only if it still
    # beats the warm start (float32 itself, so exactly the reward r0 on replay).
    a = np.asarray(best_x, dtype=np.float32).reshape(n, 4)
    r = problem.reward(a)
    if not r >= r0:
        a = a0.copy()
        r = problem.reward(a)
    return OracleResult(
        seed=int(seed),
        actions=a,
        reward=float(r),
        mean_reward=float(r / problem.steps),
        steps=problem.steps,
        terminated=problem.terminated,
        warm_start_reward=float(r0),
        warm_start_mean_reward=float(r0 / steps0),
        iterations=int(res.nit),
        evaluations=int(res.nfev),
        seconds=time.perf_counter() - t0,
        history=np.array(history),
    )


class Oracle:
    """The oracle as an agent of :func:`roadenv.evaluation.evaluate`.

    Not a controller (it has no ``predict``: it needs the whole road): the harness
    solves it on every road of a condition with :meth:`solve`, then replays its
    commands through the env, so that every metric is the env's own.

    Args:
        warm_start: an agent name (default ``"lqr"``) or an agent with ``predict``.
        maxiter: L-BFGS-B iterations at most per road.
    """

    name = ORACLE
    #: It reads no observation: its replay runs in the evaluation's env as it is.
    env_options: dict[str, Any] = {}

    def __init__(self, warm_start: Any = DEFAULT_WARM_START, maxiter: int = DEFAULT_MAXITER):
        if isinstance(warm_start, str):
            check_agent_name(warm_start)
        elif not callable(getattr(warm_start, "predict", None)):
            raise ValueError(
                "warm_start must be an agent name or an agent with predict(observation, ...), "
                f"got {type(warm_start).__name__}"
            )
        self.warm_start = warm_start
        self.maxiter = check_positive_int("maxiter", maxiter)

    @property
    def warm_start_name(self) -> str:
        ws = self.warm_start
        return ws if isinstance(ws, str) else str(getattr(ws, "name", type(ws).__name__))

    def gains(self) -> dict[str, Any]:
        """The record of the harness's ``agents`` entry."""
        return {"warm_start": self.warm_start_name, "maxiter": self.maxiter}

    def check(self, config: RideConfig) -> None:
        """Refuse (ValueError) a warm start that cannot drive the episode ``config``."""
        warm_start_agent(self.warm_start, config)

    def check_roads(
        self, env_options: dict[str, Any], road_class: str, speed_kmh: float, seeds: Iterable[int]
    ) -> None:
        """Refuse (ValueError) roads it cannot give commands for: none, for an oracle that
        solves every road it is given (:class:`SavedOracle` holds only some)."""

    def solve(
        self,
        config: RideConfig,
        seeds: Iterable[int],
        progress: bool = True,
        desc: str = ORACLE,
    ) -> list[OracleResult]:
        """The oracle on each road ``seeds`` of ``config``, with its progress over the
        roads (:func:`roadenv._progress.progress_bar`)."""
        seeds = list(seeds)
        out: list[OracleResult] = []
        bar = progress_bar(len(seeds), desc, "roads", enabled=progress, leave=False)
        try:
            for s in seeds:
                res = solve_oracle(config, int(s), self.warm_start, self.maxiter)
                out.append(res)
                bar.set_postfix_str(
                    f"reward/step {res.mean_reward:.3f} (warm start "
                    f"{res.warm_start_mean_reward:.3f}), {res.seconds:.1f} s"
                )
                bar.update(1)
        finally:
            bar.close()
        return out

    def __repr__(self) -> str:
        return f"Oracle(warm_start={self.warm_start_name!r}, maxiter={self.maxiter})"


class ReplayPolicy:
    """Replays fixed action sequences: env i of a batch gets ``actions[i, t]`` at step t.

    The step counter travels in SB3's ``state`` (None at the first call), so one object
    replays any number of rollouts. ``actions`` (n_envs, n_steps, 4).
    """

    name = "replay"
    env_options: dict[str, Any] = {}  # it reads no observation: any layout will do

    def __init__(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float32)
        if a.ndim != 3 or a.shape[2] != 4:
            raise ValueError(f"actions must have shape (n_envs, n_steps, 4), got {a.shape}")
        self.actions = a

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        t = 0 if state is None else int(state)
        if np.shape(observation)[0] != self.actions.shape[0]:
            raise ValueError(
                f"replaying {self.actions.shape[0]} episodes, got a batch of "
                f"{np.shape(observation)[0]} observations"
            )
        if t >= self.actions.shape[1]:
            raise ValueError(f"replay asked for step {t} of {self.actions.shape[1]}-step episodes")
        return self.actions[:, t], t + 1


#: The env options a saved oracle may differ in from the evaluation that replays it:
#: they change what a controller reads, never the car, the road or the reward.
OBSERVATION_ONLY_OPTIONS = frozenset(LAYOUT_OPTIONS) | {"sensor_noise", "preview_noise"}


class SavedOracle(Oracle):
    """The oracle's commands saved by an earlier evaluation, replayed instead of solved.

    ``roadenv evaluate --oracle-from DIR``. The oracle costs minutes per road; an
    evaluation that adds agents (or observation noise) on roads already solved reuses
    its commands: ``DIR/oracle_actions.npz`` (one array per episode,
    :func:`episode_key`), with the rewards they earned (``DIR/episodes.csv``) and the
    env options they were solved under (``DIR/results.json``). The harness replays
    them and checks that each road pays the saved reward, as it checks a fresh
    solution, so commands from another car or another road cannot pass unnoticed.

    Args:
        directory: an evaluation's output directory (``roadenv evaluate --out``) that
            holds the oracle.

    Raises:
        ValueError: ``directory`` lacks the oracle's files, or they disagree.
    """

    def __init__(self, directory: Any) -> None:
        import csv
        import json
        from pathlib import Path

        root = Path(directory)
        files = {n: root / n for n in ("oracle_actions.npz", "episodes.csv", "results.json")}
        missing = [n for n, f in files.items() if not f.is_file()]
        if missing:
            raise ValueError(
                f"--oracle-from {str(root)!r}: no {', '.join(missing)} there; give the --out "
                "directory of a roadenv evaluate run with the oracle among its agents"
            )
        with np.load(files["oracle_actions.npz"]) as z:
            self.actions = {k: np.asarray(z[k], dtype=np.float32) for k in z.files}
        with open(files["episodes.csv"], newline="", encoding="utf-8") as f:
            rows = [r for r in csv.DictReader(f) if r["agent"] == ORACLE]
        terminated = {
            episode_key(r["road_class"], float(r["speed_kmh"]), int(r["seed"])): (
                float(r["terminated"]) > 0
            )
            for r in rows
        }
        doc = json.loads(files["results.json"].read_text(encoding="utf-8"))
        # The optimised reward of each road, as the solving run recorded it.
        self.rewards = {
            episode_key(c["road_class"], float(c["speed_kmh"]), int(s)): float(r)
            for c in doc.get("conditions", [])
            if c.get("oracle")
            for s, r in zip(c["oracle"]["seeds"], c["oracle"]["mean_reward"], strict=True)
        }
        self.terminated = terminated
        if not self.actions or not (set(self.actions) == set(self.rewards) == set(terminated)):
            raise ValueError(
                f"--oracle-from {str(root)!r}: oracle_actions.npz, results.json and "
                "episodes.csv name different episodes of the oracle (or none)"
            )
        self.directory = root
        self.saved_env_options: dict[str, Any] = dict(doc.get("env_options") or {})

    def gains(self) -> dict[str, Any]:
        return {"saved": str(self.directory)}

    def check(self, config: RideConfig) -> None:
        """Nothing to bind: :meth:`check_roads` checks the roads and the car."""

    def check_roads(
        self, env_options: dict[str, Any], road_class: str, speed_kmh: float, seeds: Iterable[int]
    ) -> None:
        """Refuse (ValueError) roads without saved commands, or a car, road or reward
        other than the saved evaluation's (options beyond the observation's differ)."""
        physical = {k: v for k, v in env_options.items() if k not in OBSERVATION_ONLY_OPTIONS}
        saved = {
            k: v for k, v in self.saved_env_options.items() if k not in OBSERVATION_ONLY_OPTIONS
        }
        if physical != saved:
            raise ValueError(
                f"--oracle-from {str(self.directory)!r} was solved with env options {saved}, "
                f"this evaluation sets {physical}: only the observation's options "
                f"({', '.join(sorted(OBSERVATION_ONLY_OPTIONS))}) may differ"
            )
        lost = [s for s in seeds if episode_key(road_class, speed_kmh, s) not in self.actions]
        if lost:
            held = sorted({k.rsplit("_", 1)[0] for k in self.actions})
            raise ValueError(
                f"--oracle-from {str(self.directory)!r} has no commands for {road_class} "
                f"{speed_kmh:g} km/h road(s) {lost[0]}..{lost[-1]} ({len(lost)} roads); it "
                f"holds {len(self.actions)} episodes at {', '.join(held)}"
            )

    def solve(
        self,
        config: RideConfig,
        seeds: Iterable[int],
        progress: bool = True,
        desc: str = ORACLE,
    ) -> list[OracleResult]:
        """The saved commands and rewards of each road ``seeds`` of ``config``."""
        out = []
        for s in seeds:
            key = episode_key(config.road_class, config.speed_kmh, int(s))
            actions = self.actions[key]
            if actions.shape != (config.n_steps, 4):
                raise ValueError(
                    f"--oracle-from {str(self.directory)!r}: episode {key} has "
                    f"{actions.shape[0]} steps, this evaluation {config.n_steps}"
                )
            mean, terminated = self.rewards[key], self.terminated[key]
            nan = float("nan")
            out.append(
                OracleResult(
                    seed=int(s),
                    actions=actions,
                    reward=mean * config.n_steps,
                    mean_reward=mean,
                    steps=config.n_steps,
                    terminated=terminated,
                    warm_start_reward=nan,
                    warm_start_mean_reward=nan,
                    iterations=0,
                    evaluations=0,
                    seconds=0.0,
                    history=np.zeros(0),
                )
            )
        return out

    def __repr__(self) -> str:
        return f"SavedOracle({str(self.directory)!r})"


def save_actions(path: Any, arrays: dict[str, np.ndarray]) -> None:
    """Write ``oracle_actions.npz`` (one (n_steps, 4) float32 array per episode) atomically."""
    named: dict[str, Any] = {k: np.asarray(v, dtype=np.float32) for k, v in arrays.items()}
    with atomic_path(path) as tmp:
        np.savez(tmp, **named)


def oracle_actions(results: Sequence[OracleResult], road_class: str, speed_kmh: float) -> dict:
    """name -> actions of each road, named by :func:`episode_key`."""
    return {episode_key(road_class, speed_kmh, r.seed): r.actions for r in results}
