"""``roadenv export`` (a policy as ONNX) and ``roadenv dataset`` (labels as a Minari dataset)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export`` and ``dataset`` subcommands."""
    p = subparsers.add_parser(
        "export",
        help="write a trained PPO policy (e.g. models/mpc-student) as ONNX",
        description=(
            "Write the deterministic actor of a PPO run directory as one ONNX graph: input "
            "'observation' (batch, width) float32, the frame stack of the run's observation; "
            "output 'action' (batch, 4), the commands in [-1, 1]. Needs the onnx extra."
        ),
    )
    p.add_argument("run", help="run directory (train.py) or its model.zip")
    p.add_argument("--out", required=True, help="the .onnx file to write")
    p.set_defaults(func=run_export)
    d = subparsers.add_parser(
        "dataset",
        help="write an imitation run's labelled episodes as a Minari dataset",
        description=(
            "Write the episodes of an imitation run's labelling rounds (train.py --preset "
            "mpc-student) as a Minari dataset: observations, the commands applied (the "
            "teacher's in round 0), rewards, terminations, truncations; the teacher's command "
            "and the road seed in infos. Needs the offline extra."
        ),
    )
    d.add_argument("run", help="the imitation run directory")
    d.add_argument("--out", required=True, help="Minari datasets root to write into")
    d.add_argument("--dataset-id", default="roadenv/mpc-teacher-v0", help="the dataset's id")
    d.add_argument(
        "--rounds", default="0", help="labelling rounds, comma-separated (0: the teacher drove)"
    )
    d.set_defaults(func=run_dataset)


def run_export(args: argparse.Namespace) -> int:
    from roadenv.training.export import export_onnx

    print(f"wrote {export_onnx(args.run, args.out)}")
    return 0


def run_dataset(args: argparse.Namespace) -> int:
    from roadenv.training.export import export_minari

    try:
        rounds = tuple(int(r) for r in str(args.rounds).split(",") if r.strip())
    except ValueError as exc:
        raise ValueError(
            f"--rounds must be integers separated by commas, got {args.rounds!r}"
        ) from exc
    if not rounds or min(rounds) < 0:
        raise ValueError(f"--rounds must name rounds >= 0, got {args.rounds!r}")
    print(f"wrote {export_minari(args.run, args.out, args.dataset_id, rounds)}")
    return 0
