"""The command line of ``train.py``: parse, train (or resume), evaluate, print the table.

``python train.py`` with no arguments trains PPO (preset ``ppo-default``) at the
default condition (ISO class C, 70 km/h), then evaluates it against nominal
passive dampers and the best classical law on the held-out test roads 0..49.
Every error (a bad option, an existing run directory, a mismatched or corrupted
checkpoint) is one line on stderr and exit code 2; SIGINT/SIGTERM during training
write a checkpoint and exit with 130/143.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from roadenv.rundir import ALGOS
from roadenv.training.imitation import IMITATION_JSON, IMITATION_PRESETS
from roadenv.training.presets import DEFAULT_PRESET, PRESETS, Preset, get_preset

if TYPE_CHECKING:
    from roadenv.training.config import RunOptions, TrainConfig

# Only the parser's names are imported above: ``--help`` needs no more. The config
# (and the env), the trainer, torch and SB3 are imported where they are used.

PROG = "train.py"
DEFAULT_RUNS = Path("runs")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser; every default is None so explicit values can be told apart."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Train PPO, SAC, TQC or CrossQ on RoadRide-v0 (native SB3 VecEnv, VecNormalize), then evaluate "
            "the policy against nominal passive dampers and the best classical law on held-out "
            "roads. With no arguments: PPO, preset ppo-default, class C at 70 km/h."
        ),
        formatter_class=argparse.HelpFormatter,
    )
    g = p.add_argument_group(
        "what to train (must match the saved run on --resume, except --timesteps)"
    )
    g.add_argument(
        "--algo", choices=ALGOS, default=None, help="algorithm (default: the preset's, else ppo)"
    )
    g.add_argument(
        "--preset",
        default=None,
        metavar="NAME",
        help=f"hyperparameter preset: {', '.join([*PRESETS, *IMITATION_PRESETS])}, or one of "
        "--preset-file's (default: the algorithm's, ppo-default for ppo); mpc-student and "
        "mpc-student-general learn the preview MPC by DAgger (docs/training.md)",
    )
    g.add_argument(
        "--preset-file",
        default=None,
        metavar="FILE",
        help="a TOML file of more presets for this command, each a variant of a shipped one "
        "(docs/training.md, 'Preset files'); --preset names one of them",
    )
    g.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="training budget in the policy's steps (default: the preset's): env steps, or decisions of action_repeat env steps each (ppo-default acts every 2); with --resume, a new budget continues the run to it (constant learning rate only)",
    )
    g.add_argument(
        "--n-envs", type=int, default=None, help="parallel training envs (default: the preset's)"
    )
    g.add_argument(
        "--seed",
        type=int,
        default=None,
        help="run seed (default 0); training roads 1,000,000 + 1,000 * seed + i",
    )
    g.add_argument(
        "--seeds",
        default=None,
        metavar="S0,S1,...",
        help="train one run per seed, each in RUN_DIR/seed<S> (default RUN_DIR "
        "runs/PRESET-seeds); the same command again resumes the unfinished ones",
    )
    g.add_argument(
        "--road-class",
        default=None,
        help="ISO 8608 class, or a comma-separated set to draw from (B,C,D)",
    )
    g.add_argument("--speed-kmh", default=None, help="speed [km/h], or LO,HI to draw from")
    g.add_argument("--obs-mode", choices=("sensors", "full"), default=None, help="observation mode")
    g.add_argument(
        "--env-kwarg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="any RoadRide-v0 option, typed by the option (repeatable), e.g. damper_lag=0.02, "
        "sensor_noise=0.1, payload_kg=0,300, vehicle.c_max=4000",
    )
    r = p.add_argument_group("run directory")
    r.add_argument(
        "--run-dir",
        default=None,
        help="run directory (default runs/PRESET-seedSEED; with --seeds, their parent)",
    )
    r.add_argument(
        "--resume",
        default=None,
        metavar="RUN_DIR",
        help="continue the run in RUN_DIR from its last checkpoint",
    )
    r.add_argument("--overwrite", action="store_true", help="replace an existing run in --run-dir")
    r.add_argument(
        "--workers",
        choices=("local", "ray"),
        default="local",
        help="where an imitation preset labels its data: local processes (one per core) or "
        "Ray tasks (the sweep extra)",
    )
    r.add_argument(
        "--ray-address",
        default=None,
        help="a Ray cluster's address for --workers ray (default: a local Ray on 127.0.0.1)",
    )
    o = p.add_argument_group("checkpoints, evaluation and logging (may change on --resume)")
    o.add_argument(
        "--checkpoint-freq",
        type=int,
        default=None,
        help="policy steps between checkpoints, as --timesteps counts them (default 100000; 0: only at the end)",
    )
    o.add_argument(
        "--eval-freq",
        type=int,
        default=None,
        help="policy steps between validation evaluations, as --timesteps counts them (default 0: none)",
    )
    o.add_argument(
        "--eval-val-episodes",
        type=int,
        default=None,
        help="validation roads per periodic evaluation (default 16)",
    )
    o.add_argument(
        "--eval-episodes",
        type=int,
        default=None,
        help="test roads of the final evaluation (default 50; 0: skip)",
    )
    o.add_argument(
        "--eval-seed",
        type=int,
        default=None,
        help="road seed of the first test episode (default 0)",
    )
    o.add_argument(
        "--baselines",
        default=None,
        help="comma-separated classical laws of the final table besides passive; 'auto' = the best by mean reward (default)",
    )
    o.add_argument(
        "--tensorboard",
        action="store_true",
        default=None,
        help="TensorBoard logs in RUN_DIR/tensorboard",
    )
    o.add_argument("--no-progress", action="store_true", help="no progress bars")
    o.add_argument("--verbose", type=int, choices=(0, 1), default=None, help="SB3 verbosity")
    return p


def env_kwargs_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Env options of ``--road-class``, ``--speed-kmh``, ``--obs-mode`` and ``--env-kwarg``."""
    from roadenv.training.config import parse_env_kwargs, parse_env_value

    kw = parse_env_kwargs(list(args.env_kwarg))
    for key, raw in (
        ("road_class", args.road_class),
        ("speed_kmh", args.speed_kmh),
        ("obs_mode", args.obs_mode),
    ):
        if raw is not None:
            if key in kw:
                raise ValueError(
                    f"{key} is given both as --{key.replace('_', '-')} and as --env-kwarg"
                )
            kw[key] = parse_env_value(key, str(raw))
    return kw


def _training_args_given(args: argparse.Namespace) -> bool:
    names = ("algo", "preset", "timesteps", "n_envs", "seed", "road_class", "speed_kmh", "obs_mode")
    return any(getattr(args, n) is not None for n in names) or bool(args.env_kwarg)


def preset_from_args(args: argparse.Namespace) -> Preset | None:
    """The preset ``--preset`` names, among the shipped ones and ``--preset-file``'s
    (None without ``--preset``); ValueError listing the valid names otherwise."""
    if args.preset_file is None:
        return None if args.preset is None else get_preset(args.preset)
    from roadenv.training.preset_file import load_preset_file

    presets = load_preset_file(args.preset_file)
    if args.preset is None:
        raise ValueError(
            f"--preset-file {args.preset_file} needs --preset NAME, one of its presets: "
            f"{', '.join(presets)}"
        )
    return get_preset(args.preset, {**PRESETS, **presets})


def options_from_args(args: argparse.Namespace, base: RunOptions | None = None) -> RunOptions:
    """RunOptions: explicit arguments over ``base`` (the saved options on resume) over defaults."""
    import dataclasses

    from roadenv.training.config import RunOptions

    b = base or RunOptions()
    kw: dict[str, Any] = {}
    for name in (
        "checkpoint_freq",
        "eval_freq",
        "eval_val_episodes",
        "eval_episodes",
        "eval_seed",
        "verbose",
    ):
        v = getattr(args, name)
        if v is not None:
            kw[name] = v
    if args.baselines is not None:
        names = tuple(x.strip() for x in args.baselines.split(",") if x.strip())
        if not names:
            raise ValueError("--baselines must name at least one law or 'auto'")
        from agents import check_agent_name

        for n in names:
            if n != "auto":
                check_agent_name(n)
        kw["baselines"] = names
    if args.tensorboard:
        kw["tensorboard"] = True
    kw["progress_bar"] = not args.no_progress
    return dataclasses.replace(b, **kw)


def _saved_options(doc: dict[str, Any]) -> RunOptions:
    from roadenv.training.config import RunOptions

    saved = dict(doc.get("options") or {})
    fields = {f for f in RunOptions.__dataclass_fields__}
    kw = {k: v for k, v in saved.items() if k in fields}
    if "baselines" in kw:
        kw["baselines"] = tuple(kw["baselines"])
    try:
        return RunOptions(**kw)
    except (TypeError, ValueError):
        return RunOptions()


def resolve(args: argparse.Namespace) -> tuple[TrainConfig, RunOptions, Path, bool]:
    """(config, options, run directory, resume?) from the parsed arguments."""
    from roadenv.training.config import TrainConfig, make_train_config
    from roadenv.training.run import check_resume_config, read_saved_config

    if args.resume is not None:
        run_dir = Path(args.resume)
        if args.run_dir is not None and Path(args.run_dir).resolve() != run_dir.resolve():
            raise ValueError("give the run directory once: --resume RUN_DIR (without --run-dir)")
        if args.overwrite:
            raise ValueError("--overwrite and --resume exclude each other")
        saved, doc = read_saved_config(run_dir)
        wanted = None
        chosen = preset_from_args(args)
        if _training_args_given(args):
            algo = args.algo or saved.algo
            if chosen is not None:
                preset = chosen
            elif algo != saved.algo:
                # Another algorithm with its default preset: the mismatch names the algo.
                preset = get_preset(DEFAULT_PRESET[algo])
            else:
                preset = saved.preset
            wanted = TrainConfig(
                algo=algo,
                preset=preset,
                env_kwargs={**saved.env_kwargs, **env_kwargs_from_args(args)},
                seed=args.seed if args.seed is not None else saved.seed,
                timesteps=args.timesteps if args.timesteps is not None else saved.timesteps,
                n_envs=args.n_envs if args.n_envs is not None else saved.n_envs,
            )
        config = check_resume_config(run_dir, saved, wanted)
        return config, options_from_args(args, _saved_options(doc)), run_dir, True
    config = make_train_config(
        args.algo,
        preset_from_args(args),
        env_kwargs=env_kwargs_from_args(args),
        seed=args.seed if args.seed is not None else 0,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
    )
    run_dir = (
        Path(args.run_dir)
        if args.run_dir is not None
        else DEFAULT_RUNS / f"{config.preset.name}-seed{config.seed}"
    )
    return config, options_from_args(args), run_dir, False


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``train.py``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    from roadenv.training.checkpoint import CheckpointError

    try:
        return _main(args, argv)
    except (ValueError, TypeError, FileNotFoundError, CheckpointError, PermissionError) as exc:
        msg = " ".join(str(exc).split())
        print(f"{PROG}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` -> [0, 1, 2]: distinct integers in [0, MAX_SEED) (ValueError otherwise)."""
    from roadenv.training.config import MAX_SEED

    seeds: list[int] = []
    for part in str(text).split(","):
        item = part.strip()
        if not item:
            continue
        try:
            seed = int(item)
        except ValueError as exc:
            raise ValueError(f"--seeds must be integers separated by commas, got {item!r}") from exc
        if not 0 <= seed < MAX_SEED:
            raise ValueError(f"--seeds: each seed must be in [0, {MAX_SEED}), got {seed}")
        if seed in seeds:
            raise ValueError(f"--seeds: seed {seed} is given twice")
        seeds.append(seed)
    if not seeds:
        raise ValueError("--seeds must name at least one seed")
    return seeds


def seed_run_dir(parent: Path, seed: int) -> Path:
    """The run directory of ``seed`` in a multi-seed study."""
    return parent / f"seed{seed}"


def _main(args: argparse.Namespace, argv: list[str]) -> int:
    resumed = Path(args.resume) if args.resume is not None else None
    if args.preset in IMITATION_PRESETS or (
        resumed is not None and (resumed / IMITATION_JSON).is_file()
    ):
        from roadenv.training.imitation_cli import main_imitation

        seeds = parse_seeds(args.seeds) if args.seeds is not None else None
        return main_imitation(args, argv, seeds)
    if args.seeds is not None:
        return _main_seeds(args, argv)
    config, options, run_dir, resume = resolve(args)
    return _run(config, options, run_dir, resume, overwrite=args.overwrite, argv=argv)


def _main_seeds(args: argparse.Namespace, argv: list[str]) -> int:
    """One ordinary run per seed, in order; a seed whose run exists is resumed."""
    import dataclasses

    if args.seed is not None or args.resume is not None:
        raise ValueError(
            "--seeds trains (or resumes) one run per seed: give neither --seed nor --resume"
        )
    seeds = parse_seeds(args.seeds)
    base, options, _, _ = resolve(argparse.Namespace(**{**vars(args), "seeds": None}))
    parent = (
        Path(args.run_dir)
        if args.run_dir is not None
        else DEFAULT_RUNS / f"{base.preset.name}-seeds"
    )
    configs = [dataclasses.replace(base, seed=s) for s in seeds]
    for config in configs:  # every seed's directory is checked before any training
        run_dir = seed_run_dir(parent, config.seed)
        if (run_dir / "config.json").is_file() and not args.overwrite:
            from roadenv.training.run import check_resume_config, read_saved_config

            check_resume_config(run_dir, read_saved_config(run_dir)[0], config)
    for i, config in enumerate(configs):
        run_dir = seed_run_dir(parent, config.seed)
        resume = (run_dir / "config.json").is_file() and not args.overwrite
        print(f"seed {config.seed} ({i + 1} of {len(configs)}): {run_dir}")
        code = _run(config, options, run_dir, resume, overwrite=args.overwrite, argv=argv)
        if code != 0:
            return code
    return 0


def _run(
    config: TrainConfig,
    options: RunOptions,
    run_dir: Path,
    resume: bool,
    *,
    overwrite: bool,
    argv: list[str],
) -> int:
    """Train one run, then evaluate it (:func:`~roadenv.training.train_and_evaluate`);
    the exit code."""
    from roadenv.training.train_and_evaluate import train_and_evaluate

    command = shlex.join(["python", PROG, *argv])
    report = train_and_evaluate(
        config, options, run_dir, resume=resume, overwrite=overwrite, command=command
    )
    if not report.training.completed:
        return 128 + int(report.training.interrupted or 0)
    return 0
