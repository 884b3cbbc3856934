"""``evaluate``: every agent on the same roads, per condition, with statistics against passive.

Common random numbers: in every condition, each agent drives the same ``episodes``
roads (env i seeded ``seed + i``). The env draws its roads from its seed alone, not
from the observation mode, so an agent that needs ``obs_mode="full"`` still sees the
same roads, and so does one with a road preview (the preview does not change the
road buffer). The harness checks this (a hash of the road buffers) and warns if the
agents' options changed the roads.

The oracle (:class:`roadenv.evaluation.oracle.Oracle`, the non-causal semi-active
optimum) is an agent of its own kind: it is solved on every road of a condition, then
its commands are replayed through the same vector env as the other agents drive, so
its metrics are the env's own.

A :class:`SeedGroup` (several training runs of one recipe, one per seed) is one agent
too: each run drives the condition's roads as a plain agent would, and the group's
per-episode values are the mean over its runs on each road, so its change against
passive, its paired test and its gap closed are those of a plain agent. Over the runs
it also gets, per metric, the mean and the interquartile mean of the per-run means and
their bootstrap intervals (:func:`roadenv.evaluation.aggregate.aggregate_seeds`). As
every run drives the same roads (a crossed design), each bootstrap resample draws the
runs and one set of roads shared by all of them (``road_resampling="shared"``): the
road-to-road spread is common to every run and does not shrink with more runs.

:func:`evaluate` checks its inputs and binds every agent to every condition's env
before any episode runs, then drives each condition (``_Condition``: its result and the
envs its agents share) with one driver per agent, of three kinds (the ``_Driver``
protocol): a plain policy, a seed group (its runs as plain policies) and the oracle;
the statistics against passive come last.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from agents import make_agent
from agents.base import LayoutSource, Policy
from roadenv._progress import progress_bar
from roadenv._validation import check_positive_int
from roadenv.envs.config import RideConfig, make_config
from roadenv.envs.core import measured_road
from roadenv.envs.observation import LAYOUT_OPTIONS, observation_names
from roadenv.evaluation.aggregate import SeedAggregate, aggregate_seeds
from roadenv.evaluation.oracle import Oracle, ReplayPolicy
from roadenv.evaluation.results import REFERENCE, ConditionResult, EvaluationResult, is_road_file
from roadenv.evaluation.rollout import METRICS, Rollout, body_acc_psd, env_for, rollout
from roadenv.evaluation.seeds import check_evaluation_seeds
from roadenv.evaluation.stats import summarize

if TYPE_CHECKING:
    from roadenv.envs.vector import RoadRideVectorEnv

#: Env options an agent's ``env_options`` may set (its observation layout: mode, preview,
#: control rate); every other option is the evaluation's, the same for all agents.
POLICY_ENV_KEYS: tuple[str, ...] = LAYOUT_OPTIONS
#: Options set by each condition, not by ``env_options``.
CONDITION_KEYS: tuple[str, ...] = ("road_class", "speed_kmh", "road_file")
#: The paper's condition (seed paper section 7): ISO class C at 70 km/h.
DEFAULT_CONDITIONS: tuple[tuple[str, float], ...] = (("C", 70.0),)
#: Bootstrap resamples of a seed group's intervals (``evaluate(seed_resamples=...)``).
SEED_RESAMPLES = 10_000
#: How a seed group's bootstrap draws roads: every run drove the same roads, so one draw
#: of roads per resample is shared by all runs (see the module docstring).
SEED_ROAD_RESAMPLING = "shared"
#: Seed of the bootstrap's Generator (the same resampled runs and roads for every metric).
SEED_BOOTSTRAP_SEED = 0


@dataclass(frozen=True, eq=False)
class SeedGroup:
    """Several training runs of one recipe (one per seed), evaluated as one agent.

    Attributes:
        runs: run name -> policy (e.g. :func:`agents.load_policy` of each run
            directory), at least two; each is bound to every condition's env on its
            own, so the runs may differ in layout (a frame stack, a residual policy).

    Raises:
        ValueError: fewer than two runs, an empty run name, or a run without
            ``predict`` (a group, an oracle).
    """

    runs: Mapping[str, Policy]

    def __post_init__(self) -> None:
        runs = dict(self.runs)
        if len(runs) < 2:
            raise ValueError(
                f"a seed group needs at least two runs, got {len(runs)}; evaluate one run "
                "as a plain agent"
            )
        for name, policy in runs.items():
            if not isinstance(name, str) or not name:
                raise ValueError(
                    f"run names of a seed group must be non-empty strings, got {name!r}"
                )
            if isinstance(policy, (SeedGroup, Oracle)) or not callable(
                getattr(policy, "predict", None)
            ):
                raise ValueError(f"run {name!r} of a seed group has no predict(observation, ...)")
        object.__setattr__(self, "runs", runs)


def parse_conditions(text: str) -> list[tuple[str, float]]:
    """``"C:70,B:100,D:50"`` -> [("C", 70.0), ("B", 100.0), ("D", 50.0)] (ValueError if bad)."""
    out: list[tuple[str, float]] = []
    for part in str(text).split(","):
        item = part.strip()
        if not item:
            continue
        cls, sep, speed = item.partition(":")
        if not sep:
            raise ValueError(
                f"conditions must be CLASS:SPEED_KMH pairs separated by commas, e.g. C:70,B:100; got {item!r}"
            )
        try:
            v = float(speed)
        except ValueError as exc:
            raise ValueError(f"condition {item!r}: speed must be a number in km/h") from exc
        out.append((cls.strip(), v))
    if not out:
        raise ValueError("conditions must name at least one CLASS:SPEED_KMH pair")
    return check_conditions(out)


def road_options(road: str) -> dict[str, Any]:
    """The env options of a condition's road: ``road_class`` for an ISO class, ``road_file``
    for the path of a road file (.crg, .csv, .npz: a measured road)."""
    return {"road_file": road} if is_road_file(road) else {"road_class": road}


def check_conditions(conditions: Sequence[tuple[str, float]]) -> list[tuple[str, float]]:
    """Validate (road, speed) pairs with the env's own checks; no duplicates.

    A road is an ISO 8608 class or the path of a road file (a measured road, loaded
    here once so that a bad file fails before any episode runs).
    """
    out: list[tuple[str, float]] = []
    for item in conditions:
        if not isinstance(item, (tuple, list)) or len(item) != 2:
            raise ValueError(f"a condition must be a (road_class, speed_kmh) pair, got {item!r}")
        cls, v = str(item[0]), float(item[1])
        cfg = make_config(**road_options(cls), speed_kmh=v)
        if cfg.road_file is not None:
            measured_road(cfg)
        else:
            cls = str(cfg.road_class)  # the class as the config keeps it (upper case)
        if (cls, v) in out:
            raise ValueError(f"condition {cls}:{v:g} is given twice")
        out.append((cls, v))
    if not out:
        raise ValueError("conditions must hold at least one (road_class, speed_kmh) pair")
    return out


def agent_env_options(name: str, agent: Policy | Oracle) -> dict[str, Any]:
    """The options of :data:`POLICY_ENV_KEYS` that ``agent.env_options`` sets.

    Raises:
        ValueError: the agent is bound to a layout that no env options reproduce.
    """
    opts = getattr(agent, "env_options", {})
    if opts is None:
        raise ValueError(
            f"agent {name!r} is bound to a layout given by channel names that no env options "
            "reproduce; bind it to an env or a RideConfig to evaluate it"
        )
    return {k: opts[k] for k in POLICY_ENV_KEYS if k in opts}


def bind_agent(name: str, agent: Policy, env: LayoutSource) -> Policy:
    """``agent`` bound to ``env`` (an env or a RideConfig): its ``bind`` if it has one.

    An agent without ``bind`` that names its ``observation_names`` must name the env's;
    one that names neither is taken as it is (any object with SB3's ``predict``).

    Raises:
        ValueError: the agent cannot read this env's observation.
    """
    names = observation_names(env) if isinstance(env, RideConfig) else env.observation_names
    try:
        bind = getattr(agent, "bind", None)
        bound: Policy = bind(env) if callable(bind) else agent
        own = getattr(bound, "observation_names", None)
        if own is not None and tuple(own) != tuple(names):
            raise ValueError(
                f"bound to a {len(own)}-channel observation, the env has {len(names)} channels"
            )
    except (TypeError, ValueError) as exc:
        raise ValueError(f"agent {name!r}: {exc}") from exc
    return bound


#: What :func:`evaluate` drives: a policy (a controller of :mod:`agents`, a trained
#: policy, anything with SB3's ``predict``), several runs of one recipe, or the oracle.
Agent = Policy | SeedGroup | Oracle
#: The active limit: (road class, speed km/h, the condition's RideConfig) -> the
#: expected reward per step of the optimal active controller.
ActiveBound = Callable[[str, float, RideConfig], float]
#: Relative agreement required between the oracle's optimised reward and its replay.
REPLAY_RTOL = 1e-9


def _agent_record(agent: Agent) -> dict[str, Any]:
    if isinstance(agent, SeedGroup):
        runs = {run: _agent_record(p) | _run_path(p) for run, p in agent.runs.items()}
        return {"class": type(agent).__name__, "runs": runs}
    gains = agent.gains() if hasattr(agent, "gains") else {}
    return {
        "class": type(agent).__name__,
        "gains": gains,
        "env_options": dict(getattr(agent, "env_options", {}) or {}),
    }


def _run_path(policy: Policy) -> dict[str, str]:
    """``{"path": ...}`` of a policy loaded from a run directory, else empty."""
    path = getattr(policy, "path", None)
    return {"path": str(path)} if path else {}


def seed_group_values(runs: Mapping[str, Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """A seed group's per-episode values: metric -> the mean over its runs on each road.

    ``runs``: run -> metric -> (episodes,) values, every run on the same roads.
    """
    first = next(iter(runs.values()))
    return {m: np.mean([per[m] for per in runs.values()], axis=0) for m in first}


def seed_group_stats(
    runs: Mapping[str, Mapping[str, np.ndarray]], n_resamples: int = SEED_RESAMPLES
) -> dict[str, SeedAggregate | None]:
    """A seed group's aggregation over its runs: metric -> :class:`SeedAggregate`.

    Per metric, the (runs, roads) values go to
    :func:`~roadenv.evaluation.aggregate.aggregate_seeds`: the mean and the IQM over runs
    of each run's mean over the roads, with percentile bootstrap intervals that draw
    the runs and one set of roads for all of them (:data:`SEED_ROAD_RESAMPLING`), seeded
    with :data:`SEED_BOOTSTRAP_SEED`. None for a metric with a non-finite value.
    """
    first = next(iter(runs.values()))
    out: dict[str, SeedAggregate | None] = {}
    for m in first:
        values = np.stack([per[m] for per in runs.values()])
        out[m] = (
            aggregate_seeds(
                values,
                n_resamples=n_resamples,
                road_resampling=SEED_ROAD_RESAMPLING,
                seed=SEED_BOOTSTRAP_SEED,
            )
            if np.all(np.isfinite(values))
            else None
        )
    return out


def seed_group_versus(
    runs: Mapping[str, Mapping[str, np.ndarray]],
    others: Mapping[str, np.ndarray],
    n_resamples: int = SEED_RESAMPLES,
) -> dict[str, SeedAggregate | None]:
    """A seed group's mean reward against each single-run agent, paired on the roads.

    Per other agent, the (runs, roads) mean rewards go to
    :func:`~roadenv.evaluation.aggregate.aggregate_seeds` with that agent's rewards on
    the same roads as the reference: each run's value is the % change of its mean
    reward against the agent's (rewards are negative costs, so a positive change is a
    better reward), and every resample draws the runs and one set of roads for both
    (:data:`SEED_ROAD_RESAMPLING`). So the interval holds the spread over runs and the
    roads' effect on the difference, not the road-to-road spread both agents share:
    its lower end above 0 says the group beats the agent at 95 %. None for an agent
    with a non-finite reward.
    """
    values = np.stack([per["mean_reward"] for per in runs.values()])
    finite = bool(np.all(np.isfinite(values)))
    out: dict[str, SeedAggregate | None] = {}
    for name, ref in others.items():
        ok = finite and np.all(np.isfinite(ref)) and np.mean(ref) != 0
        out[name] = (
            aggregate_seeds(
                values,
                np.asarray(ref, dtype=np.float64),
                n_resamples=n_resamples,
                road_resampling=SEED_ROAD_RESAMPLING,
                seed=SEED_BOOTSTRAP_SEED,
            )
            if ok
            else None
        )
    return out


def _mean_psd(
    psds: Sequence[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray] | None:
    """The mean PSD of a group's runs; None if their frequency grids differ (control rates)."""
    f0 = psds[0][0]
    if any(f.shape != f0.shape or not np.array_equal(f, f0) for f, _ in psds):
        return None
    return f0, np.mean([p for _, p in psds], axis=0)


def _env_kwargs(
    base: Mapping[str, Any], name: str, agent: Policy | Oracle, road_class: str, speed_kmh: float
) -> dict[str, Any]:
    """The env options ``agent`` drives a condition with: the evaluation's, its layout's
    (:func:`agent_env_options`) and the condition's (:func:`sensor_options`)."""
    return sensor_options(
        {
            **base,
            **agent_env_options(name, agent),
            **road_options(road_class),
            "speed_kmh": speed_kmh,
        }
    )


def sensor_options(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """``kwargs`` without ``preview_noise`` where the layout has no preview: the error of a
    preview sensor concerns only the agents that read one (passive dampers among the
    others)."""
    out = dict(kwargs)
    if not out.get("preview_points"):
        out.pop("preview_noise", None)
    return out


def _agent_config(
    base: Mapping[str, Any], name: str, agent: Policy | Oracle, road_class: str, speed_kmh: float
) -> RideConfig:
    try:
        return make_config(**_env_kwargs(base, name, agent, road_class, speed_kmh))
    except TypeError as exc:
        raise ValueError(f"agent {name!r}: {exc}") from exc


# --- one condition, driven by every agent --------------------------------------------
class _Condition:
    """One condition being driven: its result, and the vector envs its agents share
    (one per set of env options; every agent's episode i on road ``seed + i``)."""

    def __init__(
        self,
        road_class: str,
        speed_kmh: float,
        base: Mapping[str, Any],
        *,
        episodes: int,
        seed: int,
        psd: bool,
        progress: bool,
        bar: Any,
    ) -> None:
        self.key = (road_class, speed_kmh)
        self.base = base
        self.episodes, self.seed, self.psd, self.progress = episodes, seed, psd, progress
        self.result = ConditionResult(road_class=road_class, speed_kmh=speed_kmh)
        self._bar = bar
        self._envs: dict[str, RoadRideVectorEnv] = {}
        self.digests: set[str] = set()

    def kwargs(self, name: str, agent: Policy | Oracle) -> dict[str, Any]:
        return _env_kwargs(self.base, name, agent, *self.key)

    def show(self, label: str) -> None:
        """Name the drive under way on the progress bar."""
        self._bar.set_postfix_str(f"{self.key[0]} {self.key[1]:g} km/h: {label}")

    def rollout(self, label: str, policy: Policy, kwargs: Mapping[str, Any]) -> Rollout:
        """``policy`` over the condition's roads in the env of ``kwargs`` (one drive)."""
        self.show(label)
        key = repr(sorted(kwargs.items()))
        if key not in self._envs:
            self._envs[key] = env_for(self.episodes, dict(kwargs))
        r = rollout(policy, self._envs[key], self.seed, record=self.psd)
        self.digests.add(r.road_digest)
        self._bar.update(1)
        return r

    def record(self, name: str, r: Rollout) -> None:
        """An agent's per-episode metrics (and PSD) from its rollout."""
        self.result.per_episode[name] = r.metrics
        if self.psd:
            self.result.psd[name] = body_acc_psd(r)

    def close(self) -> None:
        for env in self._envs.values():
            env.close()


class _Driver(Protocol):
    """How one agent of an evaluation drives a condition: a plain policy, a seed group
    (each run as a plain policy), or the oracle (solved on the roads, then replayed)."""

    name: str
    #: Drives per condition (units of the progress bar).
    drives: int

    def prepare(
        self, road_class: str, speed_kmh: float, base: Mapping[str, Any], seeds: range
    ) -> None:
        """Check the agent can drive the condition (ValueError otherwise), before any
        episode runs; bind it to the env it will drive."""

    def drive(self, cond: _Condition) -> None:
        """Drive the condition's roads and record the agent's values in its result."""


class _PolicyDriver:
    """A policy with ``predict``, bound to each condition's env before any episode."""

    drives = 1

    def __init__(self, name: str, policy: Policy) -> None:
        self.name, self.policy = name, policy
        self._bound: dict[tuple[str, float], Policy] = {}

    def prepare(
        self, road_class: str, speed_kmh: float, base: Mapping[str, Any], seeds: range
    ) -> None:
        cfg = _agent_config(base, self.name, self.policy, road_class, speed_kmh)
        self._bound[road_class, speed_kmh] = bind_agent(self.name, self.policy, cfg)

    def rollout(self, cond: _Condition) -> Rollout:
        return cond.rollout(self.name, self._bound[cond.key], cond.kwargs(self.name, self.policy))

    def drive(self, cond: _Condition) -> None:
        cond.record(self.name, self.rollout(cond))


class _SeedGroupDriver:
    """A :class:`SeedGroup`: each run drives as a plain policy (``NAME/RUN``); the
    group's values are the mean over its runs on each road, its PSD their mean."""

    def __init__(self, name: str, group: SeedGroup) -> None:
        self.name = name
        self.runs = {run: _PolicyDriver(f"{name}/{run}", p) for run, p in group.runs.items()}
        self.drives = len(self.runs)

    def prepare(
        self, road_class: str, speed_kmh: float, base: Mapping[str, Any], seeds: range
    ) -> None:
        for run in self.runs.values():
            run.prepare(road_class, speed_kmh, base, seeds)

    def drive(self, cond: _Condition) -> None:
        rollouts = {run: driver.rollout(cond) for run, driver in self.runs.items()}
        runs = {run: r.metrics for run, r in rollouts.items()}
        cres = cond.result
        cres.seed_runs[self.name] = runs
        cres.per_episode[self.name] = seed_group_values(runs)
        if cond.psd:
            mean_psd = _mean_psd([body_acc_psd(r) for r in rollouts.values()])
            if mean_psd is not None:
                cres.psd[self.name] = mean_psd


class _OracleDriver:
    """The :class:`~roadenv.evaluation.oracle.Oracle`: solved on every road of the
    condition, its commands replayed through the same env as the other agents drive
    (so its metrics are the env's own), and the replay checked against the solution."""

    drives = 1

    def __init__(self, name: str, oracle: Oracle) -> None:
        self.name, self.oracle = name, oracle

    def prepare(
        self, road_class: str, speed_kmh: float, base: Mapping[str, Any], seeds: range
    ) -> None:
        cfg = _agent_config(base, self.name, self.oracle, road_class, speed_kmh)
        try:
            self.oracle.check(cfg)
            self.oracle.check_roads(dict(base), road_class, speed_kmh, seeds)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"agent {self.name!r}: {exc}") from exc

    def drive(self, cond: _Condition) -> None:
        cond.show(self.name)
        kwargs = cond.kwargs(self.name, self.oracle)
        road, speed = cond.key
        cres = cond.result
        cres.oracle = self.oracle.solve(
            make_config(**kwargs),
            range(cond.seed, cond.seed + cond.episodes),
            progress=cond.progress,
            desc=f"{self.name} {road} {speed:g} km/h",
        )
        replay = ReplayPolicy(np.stack([o.actions for o in cres.oracle]))
        r = cond.rollout(self.name, replay, kwargs)
        _check_replay(self.name, cres, r.metrics["mean_reward"])
        cond.record(self.name, r)


def _driver(name: str, agent: Agent) -> _Driver:
    """The driver of agent ``name``: an oracle, a seed group or a plain policy."""
    if isinstance(agent, Oracle):
        return _OracleDriver(name, agent)
    if isinstance(agent, SeedGroup):
        return _SeedGroupDriver(name, agent)
    return _PolicyDriver(name, agent)


def _check_replay(name: str, cres: ConditionResult, replayed: np.ndarray) -> None:
    """The replayed episodes must pay the reward the oracle optimised (same env, same bits)."""
    solved = np.array([o.mean_reward for o in cres.oracle])
    if not np.allclose(replayed, solved, rtol=REPLAY_RTOL, atol=0.0):
        worst = int(np.argmax(np.abs(replayed - solved)))
        raise RuntimeError(
            f"{name} {cres.label}: replaying the commands of road {cres.oracle[worst].seed} "
            f"gives {replayed[worst]!r} reward per step, the optimisation {solved[worst]!r}"
        )


def _statistics(cres: ConditionResult, order: Sequence[str], seed_resamples: int) -> None:
    """Every agent's statistics against passive on the same roads; a seed group's
    aggregation over its runs and its paired comparison with every single-run agent."""
    ref = cres.per_episode[REFERENCE]
    for name in order:
        per = cres.per_episode[name]
        cres.stats[name] = {
            m: summarize(per[m], None if name == REFERENCE else ref[m]) for m in METRICS
        }
    for name, runs in cres.seed_runs.items():
        cres.seed_stats[name] = seed_group_stats(runs, seed_resamples)
        others = {
            o: cres.per_episode[o]["mean_reward"]
            for o in order
            if o not in cres.seed_runs and "mean_reward" in cres.per_episode.get(o, {})
        }
        cres.seed_versus[name] = seed_group_versus(runs, others, seed_resamples)


def _check_common_roads(cond: _Condition) -> None:
    """Record whether every agent drove the same roads; warn if not."""
    cres = cond.result
    cres.roads_match = len(cond.digests) == 1
    if not cres.roads_match:
        warnings.warn(
            f"condition {cres.road_class} {cres.speed_kmh:g} km/h: agents drove different "
            "roads (their env options change the road buffer); paired statistics are not "
            "common-random-number comparisons",
            RuntimeWarning,
            stacklevel=3,
        )


# --- the evaluation --------------------------------------------------------------------
def _agent_pool(agents: Mapping[str, Agent], base: Mapping[str, Any]) -> dict[str, Agent]:
    """Name -> agent, passive first (nominal passive dampers of the evaluated car, added
    if absent); ValueError for an agent that cannot be driven."""
    pool: dict[str, Agent] = {}
    if REFERENCE not in agents:
        # Nominal passive dampers of the evaluated car (its c_min/c_max map the action).
        pool[REFERENCE] = make_agent(REFERENCE, make_config(**sensor_options(base)))
    for name, agent in agents.items():
        if not isinstance(agent, (Oracle, SeedGroup)) and not callable(
            getattr(agent, "predict", None)
        ):
            raise ValueError(f"agent {name!r} has no predict(observation, ...) method")
        pool[str(name)] = agent
    oracles = [n for n, a in pool.items() if isinstance(a, Oracle)]
    if len(oracles) > 1:
        raise ValueError(f"at most one oracle per evaluation, got {', '.join(oracles)}")
    if isinstance(pool[REFERENCE], SeedGroup):
        raise ValueError(f"the reference {REFERENCE!r} must be one agent, not a seed group")
    return {REFERENCE: pool[REFERENCE], **{n: a for n, a in pool.items() if n != REFERENCE}}


def evaluate(
    agents: Mapping[str, Agent],
    episodes: int,
    seed: int = 0,
    conditions: Sequence[tuple[str, float]] = DEFAULT_CONDITIONS,
    env_options: Mapping[str, Any] | None = None,
    progress: bool = True,
    psd: bool = True,
    active_bound: ActiveBound | None = None,
    seed_resamples: int = SEED_RESAMPLES,
) -> EvaluationResult:
    """Drive every agent over the same ``episodes`` roads in each condition.

    Args:
        agents: name -> policy: a controller of :mod:`agents` (``make_agent``,
            ``load_policy``), or any object with SB3's ``predict``. In each condition
            an agent drives an env with its own ``env_options`` (its observation
            layout) and the evaluation's; a controller is re-bound to that env with
            its ``bind`` (so a law follows the env's car and reward), and an agent
            that cannot read the env's layout is refused before any episode runs.
            Nominal passive dampers are added as ``"passive"`` if absent: every
            statistic is against them. A :class:`SeedGroup` is one agent of several
            runs: each run drives the same roads (bound on its own), and the group's
            values are the mean over its runs on each road; its per-run values and
            their aggregation over runs are in ``ConditionResult.seed_runs`` and
            ``seed_stats``.
        episodes: roads per agent and condition (all run at once in one vector env).
        seed: road seed of episode 0; episode i uses seed + i. Must not overlap the
            tuning seeds (1000..1999, :mod:`roadenv.evaluation.seeds`).
        conditions: (road, speed km/h) pairs; default the paper's (C, 70). A road is
            an ISO 8608 class or the path of a road file (.crg, .csv, .npz): a
            measured road, on which every agent starts its episode i at the same
            offset (drawn from seed + i).
        env_options: RoadRide-v0 options for every agent (e.g. ``episode_seconds``,
            ``damper_lag``, ``sensor_noise``, ``preview_noise``: the latter only for the
            agents whose layout has a preview); not ``road_class``/``speed_kmh`` (set
            by the conditions). An agent's own ``env_options`` set only
            :data:`POLICY_ENV_KEYS` (its observation layout and control rate).
            An :class:`~roadenv.evaluation.oracle.Oracle` among the agents (at most one)
            is solved on every road, its commands replayed; every agent then gets its
            ``gap_closed`` (:meth:`ConditionResult.gap_closed`). The oracle is solved
            once per condition, whatever seed groups there are.
        progress: show the progress over the drives (agents and runs) x conditions (and
            over the oracle's roads): a bar on a terminal, plain lines in a log
            (:func:`roadenv._progress.progress_bar`).
        psd: keep the heave-acceleration PSD of each agent (for the figure; a seed
            group's is the mean over its runs).
        active_bound: the active limit per condition (:data:`ActiveBound`), stored as
            ``ConditionResult.active_bound_reward``; None leaves it unset.
        seed_resamples: bootstrap resamples of a seed group's intervals.

    Raises:
        ValueError: bad episodes/seed/conditions/options, an agent without predict, or
            an agent that cannot read its env's observation; all are checked before
            any episode runs.
    """
    check_evaluation_seeds(seed, episodes)
    seed_resamples = check_positive_int("seed_resamples", seed_resamples)
    conds = check_conditions(conditions)
    base = dict(env_options or {})
    clash = sorted(set(base) & set(CONDITION_KEYS))
    if clash:
        raise ValueError(f"env_options must not set {', '.join(clash)}: the conditions set them")
    pool = _agent_pool(agents, base)
    if active_bound is not None and not callable(active_bound):
        raise ValueError("active_bound must be a function (road_class, speed_kmh, config)")
    order = list(pool)
    drivers = [_driver(name, agent) for name, agent in pool.items()]
    # Validate every env configuration and binding before running anything; the agents
    # bound here (to the config of the env they will drive) are the ones that run.
    for cls, v in conds:
        shared = make_config(**sensor_options({**base, **road_options(cls), "speed_kmh": v}))
        if shared.road_file is not None:
            measured_road(shared)  # the file, and the obstacles on it
        for driver in drivers:
            driver.prepare(cls, v, base, range(seed, seed + episodes))

    results: list[ConditionResult] = []
    n_drives = sum(d.drives for d in drivers)
    bar = progress_bar(len(conds) * n_drives, "evaluate", "agents", enabled=progress)
    try:
        for cls, v in conds:
            cond = _Condition(
                cls, v, base, episodes=episodes, seed=seed, psd=psd, progress=progress, bar=bar
            )
            try:
                for driver in drivers:
                    driver.drive(cond)
            finally:
                cond.close()
            _check_common_roads(cond)
            _statistics(cond.result, order, seed_resamples)
            if active_bound is not None and not is_road_file(cls):  # an ISO spectrum's limit
                cond.result.active_bound_reward = float(
                    active_bound(
                        cls,
                        v,
                        make_config(**sensor_options({**base, "road_class": cls, "speed_kmh": v})),
                    )
                )
            results.append(cond.result)
    finally:
        bar.close()
    oracles = [name for name, agent in pool.items() if isinstance(agent, Oracle)]
    return EvaluationResult(
        conditions=results,
        agents=order,
        episodes=int(episodes),
        seed=int(seed),
        env_options=base,
        agent_info={name: _agent_record(pool[name]) for name in order},
        oracle=oracles[0] if oracles else None,
        seed_groups={
            name: tuple(agent.runs) for name, agent in pool.items() if isinstance(agent, SeedGroup)
        },
    )
