"""How a subcommand is added to the ``safegap`` parser: :func:`add_command`, with its help text
taken from one docstring."""

from __future__ import annotations

import argparse
import inspect
import json
from collections.abc import Callable, Iterable
from typing import Any, TypeAlias

#: The sub-parsers a module's ``add_parser`` adds its command to (a string: argparse's class is
#: generic only to type checkers).
Subparsers: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"
#: What a command runs: a function of the parsed arguments returning the exit code.
Handler: TypeAlias = Callable[[argparse.Namespace], int]


def add_command(
    subparsers: Subparsers,
    name: str,
    handler: Handler | None = None,
    *,
    doc: str | None = None,
) -> argparse.ArgumentParser:
    """Adds the command ``name`` to ``subparsers``, running ``handler`` (``None``: a group whose
    sub-commands set their own), and returns its parser for the options.

    The help is ``doc``, by default the handler's docstring, written as
    ``"``safegap NAME``: HELP.\\n\\nDESCRIPTION"``: HELP (without the full stop) is the line
    ``safegap --help`` shows, the other paragraphs the text of ``safegap NAME --help``. Without
    a docstring (``python -OO``) the command is listed without help text.
    """
    text = doc if doc is not None else getattr(handler, "__doc__", None)
    summary = description = None
    if text:
        head, _, body = inspect.cleandoc(text).partition("\n\n")
        prefix, sep, rest = head.partition(": ")
        summary = " ".join((rest if sep and prefix.startswith("``") else head).split())
        summary = summary.removesuffix(".")
        description = " ".join(body.split()) or None
    parser = subparsers.add_parser(name, help=summary, description=description)
    if handler is not None:
        parser.set_defaults(handler=handler)
    return parser


def add_seed_and_duration(parser: argparse.ArgumentParser) -> None:
    """``--seed`` and ``--duration``, the options of every command that runs SUMO once."""
    parser.add_argument("--seed", type=int, default=0, help="seed of SUMO and of every random draw")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds")


def key_values(items: Iterable[str], flag: str) -> dict[str, Any]:
    """``KEY=JSON`` command-line items (``flag``'s, e.g. ``--set``) as a dict. Raises
    :class:`~safegap.errors.InvalidParameterError` naming ``flag`` for an item without ``=``
    or a key, and naming the key for a value that is not JSON."""
    from safegap.errors import InvalidParameterError

    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InvalidParameterError(
                f"{flag} {item!r} is invalid: expected KEY=JSON", flag, item, "KEY=JSON"
            )
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            raise InvalidParameterError(
                f"{flag} {item!r} is invalid: the value is not JSON", key, value, "a JSON value"
            ) from None
    return out
