"""``roadenv table2``: the seed paper's Table 2 over N road seeds, beside the paper's figures.

Thin wrapper over :mod:`roadenv.vehicle.table2`: prints the Markdown table and
optionally writes the JSON (atomically). Progress over the seeds goes to stderr.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from roadenv._io import atomic_write_text
from roadenv.vehicle.table2 import Table2Config, run_table2


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``table2`` subcommand."""
    d = Table2Config()
    p = subparsers.add_parser(
        "table2",
        help="reproduce the paper's Table 2 (class C, 70 km/h) without / with compensation",
        description=(
            "Drive the passive Table 1 car over class C roads at 70 km/h built without and "
            "with the frequency compensation (eq. 20), on the same seeds for both columns; "
            "print mean and 95 %% CI per row beside the paper's Table 2 and the "
            "infinite-seed value from the spectra."
        ),
    )
    p.add_argument("--seeds", type=int, default=d.seeds, help=f"road seeds ({d.seeds})")
    p.add_argument("--first-seed", type=int, default=d.first_seed, help="first seed (0)")
    p.add_argument(
        "--duration", type=float, default=d.duration, help=f"seconds per road ({d.duration:g})"
    )
    p.add_argument("--skip", type=float, default=d.skip, help=f"transient skipped [s] ({d.skip:g})")
    p.add_argument("--fs", type=float, default=d.fs, help=f"road sampling [Hz] ({d.fs:g})")
    p.add_argument("--json", default=None, help="write the table and per-seed values here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate, run the experiment, print the table, write the JSON."""
    if args.json is not None and Path(args.json).suffix.lower() != ".json":
        raise ValueError(f"--json must end in .json, got {args.json!r}")
    cfg = Table2Config(
        seeds=args.seeds,
        first_seed=args.first_seed,
        duration=args.duration,
        skip=args.skip,
        fs=args.fs,
    )
    result = run_table2(cfg, progress=not args.no_progress)
    print(result.to_markdown())
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(result.to_dict(), indent=2) + "\n")
        print(f"\nwrote {args.json}")
    return 0
