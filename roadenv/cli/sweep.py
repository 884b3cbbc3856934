"""``roadenv sweep``: many ``train.py`` runs on Ray Tune, from one machine to a cluster.

    roadenv sweep SPEC.toml --out DIR [--address HOST:PORT] [--resume] [--max-concurrent N]

The spec (TOML) is checked whole before Ray starts: a bad one is one line on stderr
and exit code 2. Exit codes: 0 when every trial finished ``ok`` or ``stopped``, 1
when some trial failed (``error``; the others still ran), 130 when interrupted
(continue with ``--resume``). See ``docs/sweep.md``.
"""

from __future__ import annotations

import argparse
import sys


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` subcommand."""
    p = subparsers.add_parser(
        "sweep",
        help="train many runs (seeds, reward weights, hyperparameters) on Ray Tune",
        description=(
            "Run every trial of a TOML sweep spec (seeds x grid or sampled configurations) "
            "as one train.py run each, on a local Ray instance or a Ray cluster; write "
            "DIR/results.csv, results.json, summary.md and front.png."
        ),
    )
    p.add_argument("spec", help="the sweep spec (TOML; see docs/sweep.md)")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="sweep directory (trials/, results, summary)"
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="HOST:PORT",
        help="join this running Ray cluster (default: start a local instance with this "
        "machine's cores); DIR must then be on a file system every node sees",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep in DIR: finished trials are kept, interrupted ones go on "
        "from their last checkpoint",
    )
    p.add_argument(
        "--max-concurrent",
        type=int,
        default=None,
        metavar="N",
        help="at most N trials at once (default: one per CPU)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from roadenv.sweep import SpecError, SweepError, load_spec, run_sweep

    try:
        load_spec(args.spec)
        if args.max_concurrent is not None and args.max_concurrent < 1:
            raise SweepError(f"--max-concurrent must be >= 1, got {args.max_concurrent}")
    except (SpecError, SweepError) as exc:
        print(f"roadenv sweep: error: {exc}", file=sys.stderr)
        return 2
    res = run_sweep(
        args.spec,
        args.out,
        address=args.address,
        resume=args.resume,
        max_concurrent=args.max_concurrent,
        progress=not args.quiet,
    )
    if not res.complete:
        return 130
    return 1 if res.count("error") else 0
