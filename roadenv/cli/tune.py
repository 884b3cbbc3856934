"""``roadenv tune``: tune the classical laws' gains on the training roads (seeds 1000+).

Writes ``agents/tuned_gains.json`` (loaded by ``agents.make_agent`` by default). The
search and the objective are documented in :mod:`roadenv.evaluation.gain_search`.
"""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``tune`` subcommand."""
    from roadenv.evaluation.gain_search import add_arguments, run

    p = subparsers.add_parser(
        "tune",
        help="tune the classical laws' gains on training roads (seeds 1000+)",
        description=(
            "Grid then coordinate search of each law's gains for the env's default reward "
            "(mean reward per step) on training roads seeded 1000..1031; writes "
            "agents/tuned_gains.json."
        ),
    )
    add_arguments(p)
    p.set_defaults(func=run)
