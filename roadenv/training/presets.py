"""Typed hyperparameter presets for PPO, SAC, TQC and CrossQ on RoadRide-v0.

A preset is a frozen dataclass; ``--preset NAME`` picks one from :data:`PRESETS` and
nothing is ever parsed from a string into code. Variants are made with
:func:`dataclasses.replace`. :meth:`PPOPreset.sb3_kwargs` / :meth:`SACPreset.sb3_kwargs`
turn a preset into the keyword arguments of the SB3 constructor.

The values of ``ppo-default`` and ``sac-default`` are the ones the shipped policies
in ``models/`` were trained with (see ``docs/training.md`` for how they were tuned).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from roadenv._validation import check_choice, check_positive
from roadenv.rundir import LEGACY_RESIDUAL_FIELDS, check_action_repeat, residual_hyperparameters

#: Activation functions a preset may name -> their torch.nn class (a lookup table, not
#: ``eval``; torch is imported when a model is built, :func:`activation_class`).
ACTIVATIONS: dict[str, str] = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU"}
#: Learning-rate schedules a preset may name.
LR_SCHEDULES = ("constant", "linear")
#: A recipe's model: the run's final model.zip, or its validation-best checkpoint best/.
MODEL_CHECKPOINTS = ("final", "best")


def activation_class(name: str) -> Any:
    """The ``torch.nn`` class of the activation ``name`` (one of :data:`ACTIVATIONS`)."""
    import torch.nn as nn

    return getattr(nn, ACTIVATIONS[check_choice("activation", name, ACTIVATIONS)])


#: While the built-in presets at the end of this module are made, their residual laws
#: are not looked up in the registry (that imports every law, and torch through them,
#: so ``train.py --help`` would take seconds); tests/training/test_presets.py checks
#: them. Every other preset (``dataclasses.replace``, a saved config) is checked whole.
_BUILT_INS_UNCHECKED = True


def _linear(initial: float) -> Callable[[float], float]:
    def schedule(progress_remaining: float) -> float:
        # SB3 updates the progress after each rollout, so the last PPO update of a
        # budget that is not a whole number of rollouts sees it slightly below zero.
        return max(progress_remaining, 0.0) * initial

    return schedule


def _check_flag(name: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, got {value!r}")


def _check_options(name: str, value: Any) -> None:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a dict of RoadRide-v0 options, got {value!r}")


@dataclass(frozen=True)
class NormalizePreset:
    """VecNormalize settings (observations and rewards; the discount is the algorithm's)."""

    norm_obs: bool = True  # running mean/std of the observations
    norm_reward: bool = True  # scale rewards by the std of the discounted return
    clip_obs: float = 10.0  # clip normalised observations to +-clip_obs
    clip_reward: float = 10.0  # clip normalised rewards to +-clip_reward


@dataclass(frozen=True)
class ResidualPreset:
    """A residual policy (:mod:`agents.residual`): the network corrects a classical law.

    The damper command is ``clip(a_law + scale * clip(r, -1, 1), -1, 1)``, ``a_law``
    the law's command and ``r`` the network's output. Bad values raise ValueError
    naming the field (``residual.scale``, ...).
    """

    law: str  # registry name of the law (agents.AGENTS), e.g. "preview_lqr_kf"
    scale: float = 1.0  # the correction's reach in action units, in (0, 2]
    # What the law is designed for: the run's env options with these over them.
    env: dict[str, Any] = dataclasses.field(default_factory=dict)
    # What the network sees besides the observation: the law's command (command), also
    # its Kalman estimate (estimate), or also the command's change (change).
    observe: str = "command"
    # Train on the reward minus the law's reward on the same road (an input-driven
    # baseline: roadenv.training.baseline); evaluation keeps the true reward.
    baseline: bool = False
    # The network also sees the road's roughness from the preview (agents.residual's
    # ROUGHNESS_CHANNEL): what tells the classes apart where they are drawn.
    roughness: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.law, str):
            raise ValueError(f"residual.law must be a law name, got {self.law!r}")
        if not _BUILT_INS_UNCHECKED:
            from agents.residual import check_residual

            check_residual(self.law, self.scale, self.observe)
        _check_options("residual.env", self.env)
        _check_flag("residual.baseline", self.baseline)
        _check_flag("residual.roughness", self.roughness)


@dataclass(frozen=True)
class BasePreset:
    """What every algorithm's preset holds: the budget, the envs, the network, the
    observation and the recipe's residual and model. Bad values raise ValueError naming
    the field. A subclass names its algorithm (:attr:`algo`), adds the algorithm's own
    hyperparameters and builds its SB3 keyword arguments (:meth:`sb3_kwargs`)."""

    name: str
    timesteps: int  # default training budget (policy steps over all envs)
    n_envs: int  # parallel episodes in the native SB3 VecEnv
    learning_rate: float = 3e-4
    lr_schedule: str = "constant"  # constant | linear (decays to 0 at the end of the budget)
    batch_size: int = 256  # minibatch size
    gamma: float = 0.99  # discount per decision (100 Hz: horizon ~1 s); VecNormalize uses it
    net_arch: tuple[int, ...] = (256, 256)  # hidden layers of every network
    activation: str = "relu"  # one of ACTIVATIONS
    log_std_init: float = 0.0  # initial log std of the Gaussian policy
    use_sde: bool = False  # generalised state-dependent exploration
    sde_sample_freq: int = -1
    normalize: NormalizePreset = NormalizePreset()
    # The policy sees its last frame_stack (normalised) observations, oldest first
    # (SB3 VecFrameStack; a fresh episode starts from zeros); 1 = no history.
    frame_stack: int = 1
    # The network acts every action_repeat control steps and its action is held in
    # between (a residual's law still acts at every step); SB3 then counts decisions:
    # timesteps, n_steps, eval and checkpoint periods are in decisions of
    # action_repeat env steps each, and gamma is per decision
    # (roadenv.training.repeat).
    action_repeat: int = 1
    # RoadRide-v0 options of the recipe (observation, reward weights): a run's env
    # options are these with the explicit ones over them (:func:`roadenv.envs.config.merge_env_kwargs`).
    env: dict[str, Any] = dataclasses.field(default_factory=dict)
    # The classical law the network corrects; None: the network commands the dampers alone.
    residual: ResidualPreset | None = None
    # The recipe's model: "final" (the run's model.zip) or "best", the run's
    # validation-best checkpoint best/ (picked on the validation roads), which the
    # final evaluation then evaluates. eval_freq: the recipe's validation period in
    # SB3 steps, used when the run gives none (--eval-freq 0 or not given).
    model_checkpoint: str = "final"
    eval_freq: int = 0

    @property
    def algo(self) -> str:
        """The algorithm's name (:data:`roadenv.rundir.ALGOS`)."""
        raise NotImplementedError

    def __post_init__(self) -> None:
        for name in ("timesteps", "n_envs", "learning_rate", "batch_size"):
            check_positive(name, getattr(self, name))
        check_choice("lr_schedule", self.lr_schedule, LR_SCHEDULES)
        check_choice("activation", self.activation, ACTIVATIONS)
        if (
            isinstance(self.frame_stack, bool)
            or not isinstance(self.frame_stack, int)
            or not 1 <= self.frame_stack <= 64
        ):
            raise ValueError(f"frame_stack must be an integer in [1, 64], got {self.frame_stack!r}")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {self.gamma!r}")
        check_action_repeat(self.action_repeat, self.frame_stack)
        _check_options("env", self.env)
        if self.residual is not None and not isinstance(self.residual, ResidualPreset):
            raise ValueError(f"residual must be a ResidualPreset or None, got {self.residual!r}")
        check_choice("model_checkpoint", self.model_checkpoint, MODEL_CHECKPOINTS)
        freq = self.eval_freq
        if isinstance(freq, bool) or not isinstance(freq, int) or freq < 0:
            raise ValueError(f"eval_freq must be an integer >= 0, got {freq!r}")
        if self.model_checkpoint == "best" and freq == 0:
            raise ValueError(
                "model_checkpoint 'best' needs eval_freq > 0 (the validation that picks it)"
            )

    def schedule(self) -> float | Callable[[float], float]:
        """SB3's ``learning_rate``: the rate, or its linear decay over the budget."""
        if self.lr_schedule == "linear":
            return _linear(self.learning_rate)
        return self.learning_rate

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of the algorithm's SB3 class (without env, seed, device)."""
        raise NotImplementedError


@dataclass(frozen=True)
class PPOPreset(BasePreset):
    """PPO hyperparameters (SB3 names), the default budget and the number of envs."""

    batch_size: int = 1024
    net_arch: tuple[int, ...] = (64, 64)  # the policy's and the value net's
    activation: str = "tanh"
    n_steps: int = 256  # rollout length per env; a rollout is n_steps * n_envs steps
    n_epochs: int = 10
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    target_kl: float | None = None
    ortho_init: bool = True

    @property
    def algo(self) -> str:
        return "ppo"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("n_steps", self.n_steps)

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``stable_baselines3.PPO`` (without env, seed, device)."""
        return {
            "learning_rate": self.schedule(),
            "n_steps": self.n_steps,
            "batch_size": self.batch_size,
            "n_epochs": self.n_epochs,
            "gamma": self.gamma,
            "gae_lambda": self.gae_lambda,
            "clip_range": self.clip_range,
            "ent_coef": self.ent_coef,
            "vf_coef": self.vf_coef,
            "max_grad_norm": self.max_grad_norm,
            "target_kl": self.target_kl,
            "use_sde": self.use_sde,
            "sde_sample_freq": self.sde_sample_freq,
            "policy_kwargs": {
                "net_arch": {"pi": list(self.net_arch), "vf": list(self.net_arch)},
                "activation_fn": activation_class(self.activation),
                "log_std_init": self.log_std_init,
                "ortho_init": self.ortho_init,
            },
        }


@dataclass(frozen=True)
class SACPreset(BasePreset):
    """SAC hyperparameters (SB3 names), the default budget and the number of envs.

    With ``n_envs`` envs, one ``train_freq`` step collects ``n_envs`` transitions, so
    the ratio of gradient steps to env steps is ``gradient_steps / (train_freq * n_envs)``.
    """

    log_std_init: float = -3.0  # only with use_sde
    buffer_size: int = 1_000_000
    learning_starts: int = 5_000  # env steps of random actions before training starts
    tau: float = 0.005
    train_freq: int = 1  # in steps of the VecEnv (each one n_envs transitions)
    gradient_steps: int = 1
    ent_coef: str | float = "auto"  # "auto", "auto_0.1" or a number
    target_entropy: str | float = "auto"
    # n-step returns (SB3's NStepReplayBuffer): the critic's target sums n discounted
    # rewards before it bootstraps, so a cost that comes some steps after the action
    # reaches the critic sooner; 1 = the one-step target.
    n_step: int = 1

    @property
    def algo(self) -> str:
        return "sac"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("buffer_size", self.buffer_size)
        check_positive("train_freq", self.train_freq)
        if (
            isinstance(self.n_step, bool)
            or not isinstance(self.n_step, int)
            or not 1 <= self.n_step <= 1000
        ):
            raise ValueError(f"n_step must be an integer in [1, 1000], got {self.n_step!r}")
        if isinstance(self.ent_coef, str) and not self.ent_coef.startswith("auto"):
            raise ValueError(
                f"ent_coef must be 'auto', 'auto_<init>' or a number, got {self.ent_coef!r}"
            )

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``stable_baselines3.SAC`` (without env, seed, device)."""
        policy_kwargs: dict[str, Any] = {
            "net_arch": list(self.net_arch),
            "activation_fn": activation_class(self.activation),
        }
        if self.use_sde:
            policy_kwargs["log_std_init"] = self.log_std_init
        buffer: dict[str, Any] = {}
        if self.n_step > 1:
            from stable_baselines3.common.buffers import NStepReplayBuffer

            buffer = {
                "replay_buffer_class": NStepReplayBuffer,
                "replay_buffer_kwargs": {"n_steps": self.n_step, "gamma": self.gamma},
            }
        return {
            "learning_rate": self.schedule(),
            "buffer_size": self.buffer_size,
            "learning_starts": self.learning_starts,
            "batch_size": self.batch_size,
            "tau": self.tau,
            "gamma": self.gamma,
            "train_freq": self.train_freq,
            "gradient_steps": self.gradient_steps,
            "ent_coef": self.ent_coef,
            "target_entropy": self.target_entropy,
            "use_sde": self.use_sde,
            "sde_sample_freq": self.sde_sample_freq,
            "policy_kwargs": policy_kwargs,
            **buffer,
        }


@dataclass(frozen=True)
class TQCPreset(SACPreset):
    """TQC (sb3-contrib; Kuznetsov et al. 2020): SAC with distributional critics whose
    top quantiles are dropped, against overestimation."""

    n_quantiles: int = 25  # quantiles per critic
    n_critics: int = 2
    top_quantiles_to_drop_per_net: int = 2

    @property
    def algo(self) -> str:
        return "tqc"

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("n_quantiles", "n_critics"):
            check_positive(name, getattr(self, name))
        if not 0 <= self.top_quantiles_to_drop_per_net < self.n_quantiles:
            raise ValueError(
                "top_quantiles_to_drop_per_net must be in [0, n_quantiles), got "
                f"{self.top_quantiles_to_drop_per_net!r}"
            )

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``sb3_contrib.TQC`` (without env, seed, device)."""
        kw = super().sb3_kwargs()
        kw["top_quantiles_to_drop_per_net"] = self.top_quantiles_to_drop_per_net
        kw["policy_kwargs"].update(n_quantiles=self.n_quantiles, n_critics=self.n_critics)
        return kw


@dataclass(frozen=True)
class CrossQPreset(SACPreset):
    """CrossQ (sb3-contrib; Bhatt et al. 2024): SAC without target networks, with batch
    renormalisation in the critics and a delayed actor (``tau`` is unused)."""

    learning_rate: float = 1e-3
    policy_delay: int = 3  # critic updates per actor update

    @property
    def algo(self) -> str:
        return "crossq"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("policy_delay", self.policy_delay)

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``sb3_contrib.CrossQ`` (without env, seed, device)."""
        kw = super().sb3_kwargs()
        del kw["tau"]  # no target networks
        kw["policy_delay"] = self.policy_delay
        return kw


Preset = PPOPreset | SACPreset | TQCPreset | CrossQPreset

#: The observation of the default recipes: what a production car could measure (the
#: ``sensors`` channels), a front preview sensor (10 points over 3 m) and the rear
#: wheels' road remembered from it.
REALISTIC_ENV: dict[str, Any] = {
    "obs_mode": "sensors",
    "preview_points": 10,
    "preview_distance": 3.0,
    "preview_rear": True,
}


#: The default recipes' residual: the network corrects preview_lqr_kf (the classical
#: law with the same information) by up to +-0.5, seeing the law's command.
REALISTIC_RESIDUAL = ResidualPreset(law="preview_lqr_kf", scale=0.5)
#: ... also seeing the command's change, and learning on the reward minus the law's own
#: on the same roads (roadenv.training.baseline).
_BASELINE_CHANGE = dataclasses.replace(REALISTIC_RESIDUAL, observe="change", baseline=True)


def _realistic(residual: ResidualPreset = REALISTIC_RESIDUAL) -> dict[str, Any]:
    """The preset fields of a recipe on REALISTIC_ENV (a fresh env dict for each preset)
    whose network corrects ``residual``."""
    return {"residual": residual, "env": dict(REALISTIC_ENV)}


_PPO_FULL = PPOPreset(
    name="ppo-full",
    timesteps=8_000_000,
    n_envs=32,
    n_steps=512,
    batch_size=4096,
    gamma=0.98,
    net_arch=(128, 128),
    log_std_init=-1.0,
)
# The recipe of the full-observation policy models/sac (trained 600,000 steps).
_SAC_FULL = SACPreset(name="sac-full", timesteps=100_000, n_envs=4, train_freq=1, gradient_steps=1)

# The main command's recipe: ppo-full's PPO with a longer horizon (gamma 0.99,
# lambda 0.98 per control step: a softer damper's comfort comes at once, its cost in
# wheel and body motion later), as a residual on the realistic observation, acting
# every 2 control steps. About 9 minutes (docs/training.md: the trials behind it).
_PPO_DEFAULT = dataclasses.replace(
    _PPO_FULL,
    name="ppo-default",
    # The network acts every 2 control steps (50 Hz), its law at every step: 4 M
    # decisions are 8 M env steps. Gamma and lambda are per decision: 0.99 and 0.98
    # per control step.
    action_repeat=2,
    timesteps=4_000_000,
    gamma=0.99**2,
    gae_lambda=0.98**2,
    # The network also sees the law's command change, and learns on the reward
    # minus the law's own on the same roads (roadenv.training.baseline).
    **_realistic(_BASELINE_CHANGE),
)

_PRESET_LIST: tuple[Preset, ...] = (
    # What a production car could run: the sensors, a 10-point front preview over 3 m
    # and the rear wheels' road remembered from it (the recipe: _PPO_DEFAULT above).
    _PPO_DEFAULT,
    _PPO_FULL,
    # One policy for many roads (models/ppo-general): the realistic observation and the
    # episode's speed (a speedometer), the class drawn from B, C and D, the speed from
    # 40 to 110 km/h and the payload from 0 to 300 kg each episode. The residual's law
    # is scheduled on the observed speed (agents.schedule: designed every 5 km/h, class
    # C, no payload); the network (256 x 256) also sees the road's roughness from the
    # preview. ppo-default's recipe acting at every control step for 8 M steps; about
    # 45 minutes on 2 cores, and
    # models/ppo-general is the run's validation-best checkpoint (best/, at 4 M).
    dataclasses.replace(
        _PPO_DEFAULT,
        name="ppo-general",
        timesteps=8_000_000,
        # As models/ppo-general was trained: the network at every control step.
        action_repeat=1,
        gamma=0.99,
        gae_lambda=0.98,
        residual=dataclasses.replace(
            _BASELINE_CHANGE, env={"road_class": "C", "payload_kg": 0.0}, roughness=True
        ),
        net_arch=(256, 256),
        env={
            **REALISTIC_ENV,
            "observe_speed": True,
            # Lists, as config.json holds them (a preset round-trips through it).
            "road_class": ["B", "C", "D"],
            "speed_kmh": [40.0, 110.0],
            "payload_kg": [0.0, 300.0],
        },
    ),
    # A quick look (about 20 s): the old small setting, 16 envs x 256 steps.
    PPOPreset(name="ppo-fast", timesteps=200_000, n_envs=16, log_std_init=-1.0),
    # ppo-default's observation and law on SAC, as the first residual recipe (the law's
    # command only, no baseline), with which its seeds were measured: about 10 minutes.
    dataclasses.replace(_SAC_FULL, name="sac-default", **_realistic()),
    # The off-policy recipe measured over seeds against the law (docs/training.md):
    # residual SAC with ppo-default's baseline and change, 30-step returns and a
    # learning rate of 1e-4 (at 3e-4 it drifts from its law after 40 k to 60 k steps,
    # at 1e-4 after 140 k to 160 k); its model is the run's validation-best
    # checkpoint (best/, validated every 10 k steps). 14 to 16 minutes beside another
    # run.
    dataclasses.replace(
        _SAC_FULL,
        name="sac-n30",
        timesteps=200_000,
        learning_rate=1e-4,
        n_step=30,
        model_checkpoint="best",
        eval_freq=10_000,
        **_realistic(_BASELINE_CHANGE),
    ),
    _SAC_FULL,
    SACPreset(
        name="sac-fast", timesteps=20_000, n_envs=4, learning_starts=2_000, net_arch=(64, 64)
    ),
    TQCPreset(name="tqc-default", timesteps=100_000, n_envs=4, **_realistic()),
    TQCPreset(
        name="tqc-fast", timesteps=20_000, n_envs=4, learning_starts=2_000, net_arch=(64, 64)
    ),
    CrossQPreset(name="crossq-default", timesteps=100_000, n_envs=4, **_realistic()),
    CrossQPreset(
        name="crossq-fast", timesteps=20_000, n_envs=4, learning_starts=2_000, net_arch=(64, 64)
    ),
)

_BUILT_INS_UNCHECKED = False

#: Every preset by name.
PRESETS: dict[str, Preset] = {p.name: p for p in _PRESET_LIST}
#: The preset ``--algo`` picks when ``--preset`` is not given.
DEFAULT_PRESET: dict[str, str] = {
    "ppo": "ppo-default",
    "sac": "sac-default",
    "tqc": "tqc-default",
    "crossq": "crossq-default",
}


#: Hyperparameters that left the presets with the trials that used them
#: (``experiments/sac_drift_knobs/``), and the value at which they had no effect: a
#: ``config.json`` that holds one at that value reads as if it did not.
RETIRED_HYPERPARAMETERS: dict[str, Any] = {"residual_penalty": 0.0, "actor_lr_ratio": 1.0}


def get_preset(name: str, presets: Mapping[str, Preset] = PRESETS) -> Preset:
    """The preset called ``name`` in ``presets`` (the shipped ones by default, e.g. also a
    preset file's: :mod:`roadenv.training.preset_file`); ValueError listing the valid
    names otherwise."""
    if name not in presets:
        raise ValueError(f"unknown preset {name!r}; valid presets: {', '.join(presets)}")
    return presets[name]


def preset_to_dict(preset: Preset) -> dict[str, Any]:
    """A JSON-ready dict of every field (tuples as lists)."""
    return {k: _plain(v) for k, v in dataclasses.asdict(preset).items()}


def preset_defaults(cls: type[Any]) -> dict[str, Any]:
    """The defaults of a preset class's (or a section's) fields, as
    :func:`preset_to_dict` writes them (fields without a default, such as ``name``, are
    left out)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            value = f.default
        elif f.default_factory is not dataclasses.MISSING:
            value = f.default_factory()
        else:
            continue
        out[f.name] = _plain(
            dataclasses.asdict(value) if dataclasses.is_dataclass(value) else value
        )
    return out


def legacy_hyperparameters(hyper: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`preset_to_dict` output (or :func:`preset_defaults`) as ``config.json`` held
    it before the residual section, while the retired fields existed (at their inert
    values): the form the checkpoints of such a run carry the digest of."""
    out = dict(hyper)
    section = out.get("residual")
    fields = preset_defaults(ResidualPreset) if section is None else dict(section)
    out["residual"] = None if section is None else fields["law"]
    out.update({key: fields[name] for key, name in LEGACY_RESIDUAL_FIELDS.items()})
    out.update(RETIRED_HYPERPARAMETERS)
    return out


def _section(cls: type[Any], name: str, value: Any) -> Any:
    """The nested section ``name`` (``normalize``, ``residual``) of a saved preset."""
    if not isinstance(value, Mapping):
        raise ValueError(f"hyperparameter {name!r} must be an object, got {value!r}")
    valid = [f.name for f in dataclasses.fields(cls)]
    bad = sorted(set(value) - set(valid))
    if bad:
        raise ValueError(f"unknown {name} field(s) {', '.join(bad)}; valid: {', '.join(valid)}")
    try:
        return cls(**value)
    except TypeError as exc:  # a missing field
        raise ValueError(f"{name}: {exc}") from exc


def preset_from_dict(algo: str, values: Mapping[str, Any]) -> Preset:
    """Rebuild a preset from :func:`preset_to_dict` output (as saved in ``config.json``,
    also in the form before the residual section: :func:`roadenv.rundir.residual_hyperparameters`).

    Raises:
        ValueError: unknown algorithm, unknown or missing field, or a bad value.
    """
    classes: dict[str, type[PPOPreset] | type[SACPreset]] = {
        "ppo": PPOPreset,
        "sac": SACPreset,
        "tqc": TQCPreset,
        "crossq": CrossQPreset,
    }
    if algo not in classes:
        raise ValueError(f"algo must be one of {', '.join(classes)}, got {algo!r}")
    cls = classes[algo]
    kw = residual_hyperparameters(values)
    for key, inert in RETIRED_HYPERPARAMETERS.items():
        if key in kw and kw.pop(key) != inert:
            raise ValueError(
                f"hyperparameter {key} = {values[key]!r}: the field left the presets with the "
                f"trials that used it (experiments/sac_drift_knobs/); only {key} = {inert!r}, "
                "which had no effect, still reads"
            )
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(kw) - names)
    if unknown:
        raise ValueError(f"unknown {algo} hyperparameter(s) {', '.join(unknown)}")
    if "net_arch" in kw:
        kw["net_arch"] = tuple(int(x) for x in kw["net_arch"])
    if "env" in kw and not isinstance(kw["env"], dict):
        raise ValueError(
            f"hyperparameter 'env' must be an object of RoadRide-v0 options, got {kw['env']!r}"
        )
    if "normalize" in kw:
        kw["normalize"] = _section(NormalizePreset, "normalize", kw["normalize"])
    if kw.get("residual") is not None:
        kw["residual"] = _section(ResidualPreset, "residual", kw["residual"])
    try:
        return cls(**kw)
    except TypeError as exc:
        raise ValueError(str(exc)) from exc


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v
