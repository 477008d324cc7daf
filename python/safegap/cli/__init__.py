"""The ``safegap`` command line: one module per subcommand, each exposing
``add_parser(subparsers)``, which adds its parser and sets ``handler`` (a function of the parsed
arguments returning the exit code). The modules only parse and print; the work is done by the
library functions they call, which a script can call the same way."""

from __future__ import annotations

import argparse
import os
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
from safegap.errors import SafegapError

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


#: Set (to anything) to get the traceback of an error instead of its one-line message.
TRACEBACK_ENV = "SAFEGAP_TRACEBACK"


def user_error(err: BaseException) -> bool:
    """Whether ``err`` is a mistake of the command's input or environment (a bad parameter, a
    scenario or file that cannot be used, SUMO refusing its input), reported in one line,
    rather than a defect of safegap, whose traceback is shown."""
    if isinstance(err, SafegapError | ValueError | OSError):
        return True
    # libsumo's and traci's own errors (their modules are imported only by the commands).
    return type(err).__name__ in ("TraCIException", "FatalTraCIError")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code: 0 done, 2 a bad
    input (one line on stderr, ``safegap COMMAND: error: ...``; set :data:`TRACEBACK_ENV` for
    the traceback), 130 interrupted."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return 0
    try:
        return int(handler(args) or 0)
    except KeyboardInterrupt:
        print(f"safegap {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as err:
        if not user_error(err) or os.environ.get(TRACEBACK_ENV):
            raise
        print(f"safegap {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
