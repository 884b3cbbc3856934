"""``train.py --preset mpc-student``: the DAgger recipe of :mod:`roadenv.training.imitation`
from the command line, with ``--seed`` / ``--seeds``, ``--run-dir``, ``--resume``,
``--workers`` and the final evaluation on the test roads."""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import time
from pathlib import Path
from typing import Any

from roadenv.training.imitation import (
    IMITATION_JSON,
    IMITATION_PRESETS,
    ImitationPreset,
    run_imitation,
)

PROG = "train.py"
DEFAULT_RUNS = Path("runs")
#: The options of train.py an imitation preset does not take (they are PPO/SAC's).
_NOT_HERE = ("algo", "timesteps", "n_envs", "road_class", "speed_kmh", "obs_mode")


def _check_args(args: argparse.Namespace) -> None:
    given = [n for n in _NOT_HERE if getattr(args, n, None) is not None]
    if getattr(args, "env_kwarg", None):
        given.append("env_kwarg")
    if given:
        raise ValueError(
            f"an imitation preset sets its own recipe: --{', --'.join(g.replace('_', '-') for g in given)} "
            "does not apply (the preset's fields are in roadenv/training/imitation.py)"
        )


def main_imitation(args: argparse.Namespace, argv: list[str], seeds: list[int] | None) -> int:
    """Run, resume or extend over seeds (``--seeds``, parsed) an imitation preset; evaluate
    each run."""
    _check_args(args)
    if args.resume is not None:
        run_dir = Path(args.resume)
        doc = json.loads((run_dir / IMITATION_JSON).read_text())
        preset = ImitationPreset.from_dict(doc["preset"])
        runs = [(run_dir, int(doc["seed"]), True)]
    else:
        preset = IMITATION_PRESETS[args.preset]
        if seeds is not None:
            if args.seed is not None:
                raise ValueError("--seeds trains one run per seed: do not give --seed as well")
            parent = Path(args.run_dir) if args.run_dir else DEFAULT_RUNS / f"{preset.name}-seeds"
            runs = [(parent / f"seed{s}", s, (parent / f"seed{s}" / IMITATION_JSON).is_file())
                    for s in seeds]  # fmt: skip
        else:
            seed = 0 if args.seed is None else int(args.seed)
            run_dir = (
                Path(args.run_dir) if args.run_dir else DEFAULT_RUNS / f"{preset.name}-seed{seed}"
            )
            runs = [(run_dir, seed, False)]
    for run_dir, seed, resume in runs:
        if args.overwrite and run_dir.exists() and not resume:
            shutil.rmtree(run_dir)
        elif (run_dir / IMITATION_JSON).is_file() and args.seeds is None and not resume:
            raise ValueError(
                f"{run_dir} holds a run already: --resume {run_dir} continues it, --overwrite "
                "replaces it"
            )
        print(f"{preset.name}, seed {seed}: {run_dir}")
        t0 = time.perf_counter()
        run_imitation(
            preset,
            run_dir,
            seed=seed,
            resume=resume,
            workers=args.workers,
            address=args.ray_address,
        )
        seconds = time.perf_counter() - t0
        _record(run_dir, argv, seconds)
        print(f"trained in {seconds:.0f} s this session; model: {run_dir}")
        episodes = 50 if args.eval_episodes is None else int(args.eval_episodes)
        if episodes:
            evaluate_student(run_dir, episodes, 0 if args.eval_seed is None else args.eval_seed)
    return 0


def _record(run_dir: Path, argv: list[str], seconds: float) -> None:
    from roadenv._io import atomic_path

    doc_path = run_dir / "training.json"
    doc: dict[str, Any] = json.loads(doc_path.read_text()) if doc_path.is_file() else {}
    sessions = doc.get("sessions", [])
    sessions.append({"seconds": seconds, "command": shlex.join(["python", PROG, *argv])})
    doc["sessions"] = sessions
    doc["total_seconds"] = sum(s["seconds"] for s in sessions)
    with atomic_path(doc_path) as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
    with atomic_path(run_dir / "command.txt") as tmp:
        tmp.write_text(shlex.join(["python", PROG, *argv]) + "\n")


def evaluate_student(run_dir: Path, episodes: int, seed: int) -> None:
    """The student against passive and ``preview_lqr_kf`` (its information, a law) on the
    test roads at C 70 km/h; tables printed, files in ``run_dir/eval``."""
    from agents import load_policy, make_agent
    from roadenv.envs.config import make_config
    from roadenv.evaluation import evaluate, save, to_markdown

    student = load_policy(run_dir, name="student")
    law = make_agent("preview_lqr_kf", make_config(**(student.env_options or {})))
    res = evaluate(
        {"preview_lqr_kf": law, "student": student}, episodes=episodes, seed=seed, psd=False
    )
    save(res, run_dir / "eval", plots=False)
    print(to_markdown(res))
