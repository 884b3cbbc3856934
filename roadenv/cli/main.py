"""Entry point of the ``roadenv`` console script.

Each subcommand lives in its own module of :mod:`roadenv.cli` exposing
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
taking the parsed namespace and returning an exit code. A ``ValueError`` or
``FileNotFoundError`` raised by a command (or an ``ImportError`` naming a missing
optional package) becomes a one-line message on stderr and exit code 2, never a
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

#: Subcommand modules, in the order ``roadenv --help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "roadenv.cli.road",
    "roadenv.cli.plot_road",
    "roadenv.cli.simulate",
    "roadenv.cli.table2",
    "roadenv.cli.plot_vehicle",
    "roadenv.cli.evaluate",
    "roadenv.cli.tune",
    "roadenv.cli.sweep",
    "roadenv.cli.export",
    "roadenv.cli.compile",
)


class OneLineErrorParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line on stderr (exit code 2).

    argparse's default prints the whole usage block before the error; here an unknown
    choice, a value that is not a number or a missing option is one line, like the
    ``ValueError`` messages of the commands. Subparsers inherit the class.
    """

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
        prog="roadenv",
        description="Four-wheel ISO 8608 roads, a 7-DOF ride model and the RoadRide-v0 benchmark.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (
        ValueError,
        FileNotFoundError,
        IsADirectoryError,
        PermissionError,
        ImportError,
    ) as exc:
        print(f"roadenv {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"roadenv {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
