"""How a subcommand is added to the ``safegap`` parser: :func:`add_command`, with its help text
taken from one docstring."""

from __future__ import annotations

import argparse
import inspect
import json
import math
import os
from collections.abc import Callable, Iterable
from pathlib import Path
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
    parser.add_argument(
        "--duration", type=seconds, default=None, help="simulated seconds (a number > 0)"
    )


def seconds(text: str) -> float:
    """An option's value as a finite number of seconds > 0 (argparse names the option and exits
    with code 2 otherwise)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds > 0")
    return value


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
            out[key.strip()] = json.loads(value, parse_constant=_no_constant)
        except (json.JSONDecodeError, ValueError):
            raise InvalidParameterError(
                f"{flag} {item!r} is invalid: the value is not JSON (NaN and Infinity are not "
                "JSON either)",
                key,
                value,
                "a JSON value",
            ) from None
    return out


def _no_constant(name: str) -> Any:
    """``json.loads``' hook for ``NaN``, ``Infinity`` and ``-Infinity``: not JSON, refused."""
    raise ValueError(name)


def gui_display(gui: bool) -> None:
    """Raises :class:`~safegap.errors.InvalidParameterError` naming ``--gui`` when ``gui`` is
    asked for and there is no display to open sumo-gui on (neither ``DISPLAY`` nor
    ``WAYLAND_DISPLAY`` set): sumo-gui would retry for ever instead of failing."""
    from safegap.errors import InvalidParameterError

    if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InvalidParameterError(
            "--gui needs a display: neither DISPLAY nor WAYLAND_DISPLAY is set",
            "--gui",
            "True",
            "a desktop session, or no --gui",
        )


def output_folder(path: Path, flag: str = "--out") -> Path:
    """``path``, made if missing, checked before any work is done: a folder that can be
    written to. Raises :class:`~safegap.errors.InvalidParameterError` naming ``flag`` when it
    is a file or cannot be written, so that nothing is computed only to be lost."""
    from safegap.errors import InvalidParameterError

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InvalidParameterError(
            f"{flag} = {str(path)!r} is a file: expected a folder (made if missing)",
            flag,
            str(path),
            "a folder",
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InvalidParameterError(
            f"{flag} = {str(path)!r}: the folder cannot be made ({err.strerror})",
            flag,
            str(path),
            "a folder that can be made",
        ) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InvalidParameterError(
            f"{flag} = {str(path)!r}: the folder cannot be written to",
            flag,
            str(path),
            "a writable folder",
        )
    return path


def output_file(path: Path, flag: str = "--out") -> Path:
    """``path`` checked before any work is done: not a folder, in a folder that exists or can
    be made and can be written to (:func:`output_folder`). Raises
    :class:`~safegap.errors.InvalidParameterError` naming ``flag``."""
    from safegap.errors import InvalidParameterError

    path = Path(path)
    if path.is_dir():
        raise InvalidParameterError(
            f"{flag} = {str(path)!r} is a folder: expected a file to write",
            flag,
            str(path),
            "a file path",
        )
    output_folder(path.parent if str(path.parent) else Path("."), flag)
    return path
