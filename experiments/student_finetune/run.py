"""DAgger plus RL: fine-tune the DAgger student ``models/mpc-student`` with PPO.

    python -m experiments.student_finetune.run [--timesteps 300000] [--out runs/student-finetune]

(from the repository root; ``-m`` imports this checkout's ``roadenv``, also from a git
worktree). A trial, not a recipe: does PPO improve on a policy cloned from the preview
MPC?

1. **Env.** The student's own layout: road class C at 70 km/h (its recipe's
   ``train_env``), its ``env_kwargs`` (the ``sensors`` channels, a 10-point 3 m preview
   and the rear road), 3 frames stacked, no observation normalisation (the student's
   input scaling is folded into its first layer); VecNormalize scales the rewards only.
   The env is ``roadenv.training.run``'s (``make_training_env``, ``with_frame_stack``)
   on the training roads of a run seeded ``--seed`` (``TRAIN_SEED_BASE + 1000 seed + i``).
2. **Model.** SB3 PPO with the student's network (actor 2 x 256 ReLU, critic 2 x 64
   ReLU); the actor's weights and ``log_std`` (-3) are the student's. The critic sees
   the observation standardised by fixed statistics taken from the student's first
   rollout (the raw channels span two orders of magnitude); the standardisation is
   folded into the critic's first layer when a policy is saved, so a saved policy is a
   plain SB3 PPO of the student's layout. ``log_std`` stays frozen at the student's -3.
3. **Critic warm-up.** ``--warmup-rollouts`` rollouts with the actor frozen
   (``requires_grad`` False), at ``--critic-lr``: PPO then fits the value alone.
4. **Fine-tune.** Actor and critic at ``--lr`` with clip range ``--clip-range``; every
   ``--eval-every`` steps the policy drives ``--val-episodes`` validation roads
   (``VALIDATION_SEED`` + i, ``roadenv.training.config``) and the best so far is kept
   (the student itself, validated at step 0, is the first best).
5. **Test.** The best and the final policy are written as run directories
   (``OUT/best``, ``OUT/final``: ``model.zip`` and the student's ``config.json``),
   loaded with ``agents.load_policy`` and evaluated with ``roadenv.evaluation.evaluate``
   beside the student on the test roads (seeds 0 ..), C 70 km/h. The gap closed is
   against this evaluation's passive dampers and the oracle of
   ``results/mpc-student/results.json`` (the same roads). Writes ``results.json`` and
   ``results.md`` here.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
STUDENT = ROOT / "models" / "mpc-student"
REFERENCE = ROOT / "results" / "mpc-student" / "results.json"


def _args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--timesteps", type=int, default=300_000, help="env steps in all")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "student-finetune")
    ap.add_argument("--student", type=Path, default=STUDENT)
    ap.add_argument("--reference", type=Path, default=REFERENCE, help="its oracle (C 70)")
    ap.add_argument("--seed", type=int, default=0, help="run seed: torch and training roads")
    ap.add_argument("--n-envs", type=int, default=16)
    ap.add_argument("--n-steps", type=int, default=256, help="rollout length per env")
    ap.add_argument("--batch-size", type=int, default=1024)
    ap.add_argument("--n-epochs", type=int, default=10)
    ap.add_argument("--lr", type=float, default=2e-5, help="fine-tune learning rate")
    ap.add_argument("--critic-lr", type=float, default=3e-4, help="warm-up learning rate")
    ap.add_argument("--warmup-rollouts", type=int, default=8)
    ap.add_argument("--clip-range", type=float, default=0.05)
    ap.add_argument("--gamma", type=float, default=0.99)
    ap.add_argument("--gae-lambda", type=float, default=0.95)
    ap.add_argument("--eval-every", type=int, default=20_480, help="steps between validations")
    ap.add_argument("--val-episodes", type=int, default=16)
    ap.add_argument("--episodes", type=int, default=50, help="test roads of the final evaluation")
    return ap.parse_args()


# ======================================================================================
# The training env and the model
# ======================================================================================
def student_config(student: Path) -> dict[str, Any]:
    return json.loads((student / "config.json").read_text())


def train_config(args: argparse.Namespace, doc: dict[str, Any]) -> Any:
    """The run's TrainConfig: a PPO preset of the student's layout on its roads."""
    from roadenv.training.config import make_train_config
    from roadenv.training.presets import NormalizePreset, PPOPreset

    hyper = doc["hyperparameters"]
    env = {**hyper["imitation"]["train_env"], **doc["env_kwargs"]}
    preset = PPOPreset(
        name="student-finetune",
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        learning_rate=args.lr,
        batch_size=args.batch_size,
        gamma=args.gamma,
        net_arch=tuple(hyper["net_arch"]),
        activation=hyper["activation"],
        log_std_init=-3.0,
        normalize=NormalizePreset(norm_obs=False, norm_reward=True),
        frame_stack=int(hyper["frame_stack"]),
        env=env,
        n_steps=args.n_steps,
        n_epochs=args.n_epochs,
        gae_lambda=args.gae_lambda,
        clip_range=args.clip_range,
    )
    return make_train_config(
        "ppo", preset, seed=args.seed, timesteps=args.timesteps, n_envs=args.n_envs
    )


def _critic_normalizer() -> type:
    """A features extractor that standardises the observation by fixed statistics
    (identity until they are set): the critic's input; the actor's stays the identity."""
    import torch
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class FixedStandardize(BaseFeaturesExtractor):
        def __init__(self, observation_space: Any) -> None:
            width = int(np.prod(observation_space.shape))
            super().__init__(observation_space, features_dim=width)
            self.register_buffer("mean", torch.zeros(width))
            self.register_buffer("inv_std", torch.ones(width))

        def forward(self, obs: Any) -> Any:
            return (obs.flatten(1) - self.mean) * self.inv_std

    return FixedStandardize


def _actor_modules(policy: Any) -> list[Any]:
    return [policy.mlp_extractor.policy_net, policy.action_net]


def make_model(config: Any, venv: Any, template: Any) -> Any:
    """PPO on ``venv`` whose actor and log_std are the template's (the student's)."""
    import torch
    from stable_baselines3 import PPO

    kwargs = config.preset.sb3_kwargs()
    pk = template.policy_kwargs
    kwargs["policy_kwargs"] = {
        "net_arch": pk["net_arch"],
        "activation_fn": pk["activation_fn"],
        "log_std_init": pk.get("log_std_init", -3.0),
        "share_features_extractor": False,
        "features_extractor_class": _critic_normalizer(),
    }
    model = PPO("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0, **kwargs)
    with torch.no_grad():
        for mine, theirs in zip(
            _actor_modules(model.policy), _actor_modules(template.policy), strict=True
        ):
            mine.load_state_dict(theirs.state_dict())
        model.policy.log_std.copy_(template.policy.log_std)
    return model


def set_critic_statistics(model: Any, obs: np.ndarray) -> None:
    import torch

    mean = obs.mean(axis=0)
    std = obs.std(axis=0)
    std = np.where(std > 1e-6, std, 1.0)
    ext = model.policy.vf_features_extractor
    with torch.no_grad():
        ext.mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        ext.inv_std.copy_(torch.as_tensor(1.0 / std, dtype=torch.float32))


def student_rollout_obs(model: Any, venv: Any, steps: int) -> np.ndarray:
    """Stacked observations of the student driving ``venv`` (deterministic) for ``steps``."""
    obs = venv.reset()
    seen = [obs]
    for _ in range(steps - 1):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, _, _ = venv.step(action)
        seen.append(obs)
    return np.concatenate(seen)


def freeze_actor(model: Any, frozen: bool) -> None:
    for module in _actor_modules(model.policy):
        for p in module.parameters():
            p.requires_grad_(not frozen)
    model.policy.log_std.requires_grad_(False)  # kept at the student's -3 throughout


def set_lr(model: Any, lr: float) -> None:
    model.learning_rate = lr
    model._setup_lr_schedule()


def export_run(model: Any, student: Path, out: Path) -> Path:
    """``out``: ``model.zip`` (the student's PPO with this actor and critic, the critic's
    input standardisation folded into its first layer) and the student's config.json."""
    import torch
    from stable_baselines3 import PPO

    from roadenv._io import atomic_path

    plain = PPO.load(str(student / "model.zip"), device="cpu")
    src, dst = model.policy, plain.policy
    with torch.no_grad():
        for mine, theirs in zip(_actor_modules(dst), _actor_modules(src), strict=True):
            mine.load_state_dict(theirs.state_dict())
        dst.log_std.copy_(src.log_std)
        dst.mlp_extractor.value_net.load_state_dict(src.mlp_extractor.value_net.state_dict())
        dst.value_net.load_state_dict(src.value_net.state_dict())
        first = next(m for m in dst.mlp_extractor.value_net if isinstance(m, torch.nn.Linear))
        ext = src.vf_features_extractor  # W (x - m) s + b = (W s) x + (b - (W s) m)
        w = first.weight * ext.inv_std[None, :]
        first.weight.copy_(w)
        first.bias.copy_(first.bias - w @ ext.mean)
        x = torch.randn(64, w.shape[1]) * 0.1
        assert torch.allclose(dst.predict_values(x), src.predict_values(x), atol=1e-4)
        assert torch.allclose(dst._predict(x, True), src._predict(x, True))
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "model.zip") as tmp:
        plain.save(str(tmp))
    shutil.copyfile(student / "config.json", out / "config.json")
    return out


# ======================================================================================
# The trial
# ======================================================================================
def _train_stats(model: Any) -> dict[str, float]:
    names = (
        "explained_variance",
        "value_loss",
        "approx_kl",
        "clip_fraction",
        "policy_gradient_loss",
    )
    logger = getattr(model, "_logger", None)  # none before the first learn
    values = logger.name_to_value if logger is not None else {}
    return {k: float(values[f"train/{k}"]) for k in names if f"train/{k}" in values}


def train(args: argparse.Namespace) -> dict[str, Any]:
    from stable_baselines3 import PPO

    from roadenv.training.config import VALIDATION_SEED
    from roadenv.training.run import (
        _validation_evaluator,
        make_training_env,
        setup_torch,
        with_frame_stack,
    )

    doc = student_config(args.student)
    config = train_config(args, doc)
    setup_torch(config.seed)
    template = PPO.load(str(args.student / "model.zip"), device="cpu")
    norm_venv = make_training_env(config)
    venv = with_frame_stack(norm_venv, config)
    model = make_model(config, venv, template)
    rollout = config.n_envs * config.preset.n_steps
    probe = np.random.default_rng(0).standard_normal((256, venv.observation_space.shape[0]))
    same = np.abs(
        model.predict(probe.astype(np.float32), deterministic=True)[0]
        - template.predict(probe.astype(np.float32), deterministic=True)[0]
    ).max()
    assert same < 1e-6, f"the actor is not the student's (max difference {same})"
    set_critic_statistics(model, student_rollout_obs(model, venv, config.preset.n_steps))
    validate = _validation_evaluator(config, norm_venv, args.val_episodes)

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    history: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    best: dict[str, Any] = {}

    def check(phase: str) -> None:
        v = validate(model)
        row = {
            "steps": int(model.num_timesteps),
            "phase": phase,
            "seconds": time.perf_counter() - t0,
            **v,
            **_train_stats(model),
        }
        improved = not best or v["mean_reward"] > best["mean_reward"]
        row["best"] = improved
        history.append(row)
        if improved:
            best.update(row)
            export_run(model, args.student, out / "best")
        ev = row.get("explained_variance", float("nan"))
        print(
            f"{row['steps']:>8,} steps {row['seconds']:6.0f} s  {phase:8s} validation "
            f"{v['mean_reward']:.4f}/step (comfort {v['comfort_pct']:+.1f} %, tyre "
            f"{v['tyre_pct']:+.1f} %)  expl. var {ev:.3f}  kl "
            f"{row.get('approx_kl', float('nan')):.2e}  clip "
            f"{row.get('clip_fraction', float('nan')):.3f}" + ("  * best" if improved else ""),
            flush=True,
        )

    check("student")
    warmup = min(
        args.warmup_rollouts * rollout, max(rollout, args.timesteps // 2 // rollout * rollout)
    )
    freeze_actor(model, True)
    set_lr(model, args.critic_lr)
    while model.num_timesteps < warmup:  # one rollout at a time, to show the critic's fit
        model.learn(total_timesteps=rollout, reset_num_timesteps=False)
        st = _train_stats(model)
        print(
            f"{model.num_timesteps:>8,} steps {time.perf_counter() - t0:6.0f} s  warm-up  "
            f"critic: explained variance {st['explained_variance']:.3f}, value loss "
            f"{st['value_loss']:.4f}",
            flush=True,
        )
    freeze_actor(model, False)
    set_lr(model, args.lr)
    while model.num_timesteps < args.timesteps:
        chunk = min(args.eval_every, args.timesteps - model.num_timesteps)
        model.learn(total_timesteps=chunk, reset_num_timesteps=False)
        check("finetune")
    seconds = time.perf_counter() - t0
    export_run(model, args.student, out / "final")
    hyper = {
        **config.to_dict(),
        "critic_net_arch": template.policy_kwargs["net_arch"],
        "critic_input": "standardised by the student's first rollout (fixed)",
        "log_std": "frozen at the student's",
        "warmup_steps": int(warmup),
        "critic_lr": args.critic_lr,
        "eval_every": args.eval_every,
        "val_episodes": args.val_episodes,
        "validation_seeds": [VALIDATION_SEED, VALIDATION_SEED + args.val_episodes - 1],
        "train_env_seeds": [config.env_seed, config.env_seed + config.n_envs - 1],
    }
    return {
        "hyperparameters": hyper,
        "steps": int(model.num_timesteps),
        "train_seconds": seconds,
        "best_steps": int(best["steps"]),
        "best_validation": float(best["mean_reward"]),
        "history": history,
    }


def evaluate_runs(args: argparse.Namespace) -> dict[str, Any]:
    from agents import load_policy
    from roadenv.evaluation import evaluate
    from roadenv.evaluation.stats import gap_closed, mean_ci95, paired_p_value

    ref = json.loads(args.reference.read_text())["conditions"][0]
    assert ref["road_class"] == "C" and ref["speed_kmh"] == 70.0
    oracle = float(np.mean(ref["oracle"]["mean_reward"][: args.episodes]))
    agents = {
        "mpc-student": load_policy(args.student),
        "finetune-best": load_policy(args.out / "best"),
        "finetune-final": load_policy(args.out / "final"),
    }
    t = time.perf_counter()
    res = evaluate(agents, episodes=args.episodes, seed=0, psd=False)
    seconds = time.perf_counter() - t
    c = res.condition("C", 70.0)
    passive = float(np.mean(c.per_episode["passive"]["mean_reward"]))
    student = c.per_episode["mpc-student"]["mean_reward"]
    rows = {}
    for name in agents:
        r = c.per_episode[name]["mean_reward"]
        diff, ci = mean_ci95(r - student)
        rows[name] = {
            "reward": float(np.mean(r)),
            "gap_closed": gap_closed(float(np.mean(r)), passive, oracle),
            "vs_student": diff,
            "vs_student_ci95": list(ci),
            "vs_student_p": None if name == "mpc-student" else paired_p_value(r, student),
            "comfort_pct": float(c.stats[name]["body_acc_weighted_rms"].vs_passive_pct),
            "tyre_pct": float(c.stats[name]["tire_force_rms"].vs_passive_pct),
        }
    return {
        "episodes": args.episodes,
        "passive": passive,
        "oracle": oracle,
        "seconds": seconds,
        "agents": rows,
    }


def write_results(doc: dict[str, Any]) -> None:
    from roadenv._io import atomic_write_text

    atomic_write_text(HERE / "results.json", json.dumps(doc, indent=2) + "\n")
    test = doc["test"]
    hp = doc["hyperparameters"]
    lines = [
        "# DAgger plus RL: PPO fine-tune of models/mpc-student",
        "",
        f"C 70 km/h, {test['episodes']} test roads (seeds 0 ..); passive "
        f"{test['passive']:.4f}, oracle {test['oracle']:.4f} per step.",
        f"{doc['steps']:,} env steps ({hp['warmup_steps']:,} of critic warm-up), "
        f"{doc['train_seconds']:.0f} s of training; evaluation {test['seconds']:.0f} s; "
        f"{doc['wall_seconds']:.0f} s in all.",
        "",
        "| policy | reward/step | gap closed | vs the student [reward/step, 95 %] "
        "| comfort vs passive | tyre vs passive |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    names = {
        "mpc-student": "mpc-student (the start)",
        "finetune-best": f"fine-tuned, validation-best (at {doc['best_steps']:,} steps)",
        "finetune-final": f"fine-tuned, final ({doc['steps']:,} steps)",
    }
    for name, row in test["agents"].items():
        lo, hi = row["vs_student_ci95"]
        vs = (
            "-"
            if name == "mpc-student"
            else f"{row['vs_student']:+.5f} [{lo:+.5f}, {hi:+.5f}] (p {row['vs_student_p']:.2g})"
        )
        lines.append(
            f"| {names[name]} | {row['reward']:.4f} | {row['gap_closed']:.3f} | {vs} | "
            f"{row['comfort_pct']:+.1f} % | {row['tyre_pct']:+.1f} % |"
        )
    lines += [
        "",
        f"Validation ({hp['val_episodes']} roads, seeds {hp['validation_seeds'][0]} .. "
        f"{hp['validation_seeds'][1]}):",
        "",
        "| steps | phase | reward/step | comfort | tyre | explained variance | approx KL |",
        "|---:|---|---:|---:|---:|---:|---:|",
    ]
    for h in doc["history"]:
        lines.append(
            f"| {h['steps']:,} | {h['phase']}{' *' if h['best'] else ''} | "
            f"{h['mean_reward']:.5f} | {h['comfort_pct']:+.1f} % | {h['tyre_pct']:+.1f} % | "
            f"{h.get('explained_variance', float('nan')):.3f} | "
            f"{h.get('approx_kl', float('nan')):.2e} |"
        )
    atomic_write_text(HERE / "results.md", "\n".join(lines) + "\n")


def main() -> None:
    args = _args()
    t0 = time.perf_counter()
    doc = train(args)
    doc["test"] = evaluate_runs(args)
    doc["wall_seconds"] = time.perf_counter() - t0
    doc["arguments"] = {
        k: (str(v.resolve().relative_to(ROOT)) if isinstance(v, Path) else v)
        for k, v in vars(args).items()
    }
    write_results(doc)
    for name, row in doc["test"]["agents"].items():
        print(f"{name}: {row['reward']:.4f}/step, gap closed {row['gap_closed']:.3f}", flush=True)


if __name__ == "__main__":
    main()
