"""The ``safegap`` command line: one module per subcommand, each exposing
``add_parser(subparsers)``, which adds its parser and sets ``handler`` (a function of the parsed
arguments returning the exit code). The modules only parse and print; the work is done by the
library functions they call, which a script can call the same way."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from safegap import __version__
from safegap.cli import (
    attach,
    bench,
    bound,
    figures,
    generate_trace,
    reproduce,
    run,
    train_surrogate,
)
from safegap.cli._command import Subparsers

Registrar = Callable[[Subparsers], None]
COMMANDS: list[Registrar] = [
    attach.add_parser,
    bench.add_parser,
    bound.add_parser,
    reproduce.add_parser,
    figures.add_parser,
    run.add_parser,
    train_surrogate.add_parser,
    generate_trace.add_parser,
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
