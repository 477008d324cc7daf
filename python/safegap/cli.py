"""The ``safegap`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from safegap import (
    __version__,
    bench,
    bounds,
    experiments,
    figures,
    run_cli,
    surrogate_cli,
    traces,
)

# Each subcommand module exposes `add_parser(subparsers)`, which adds its parser and sets
# `handler` (a function of the parsed arguments returning the exit code) as a default.
Registrar = Callable[["argparse._SubParsersAction[argparse.ArgumentParser]"], None]
COMMANDS: list[Registrar] = [
    bench.add_parser,
    bounds.add_parser,
    experiments.add_parser,
    figures.add_parser,
    run_cli.add_parser,
    surrogate_cli.add_parser,
    traces.add_parser,
]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``safegap`` command, with one sub-parser per subcommand."""
    parser = argparse.ArgumentParser(
        prog="safegap",
        description=(
            "Delay bounds for V2V links and safe-distance platoon control in SUMO. "
            "Run 'safegap COMMAND --help' for a command's options."
        ),
    )
    parser.add_argument("--version", action="version", version=f"safegap {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for register in COMMANDS:
        register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return 0
    return int(handler(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
