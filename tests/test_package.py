"""The package shell: version, exception hierarchy, command line."""

from __future__ import annotations

import subprocess
import sys
import tomllib

import pytest

import safegap
from conftest import REPO


def test_version_equals_crate_version() -> None:
    cargo = tomllib.loads((REPO / "Cargo.toml").read_text())
    assert safegap.__version__ == cargo["package"]["version"]


def test_exception_hierarchy() -> None:
    assert issubclass(safegap.InvalidParameterError, safegap.SafegapError)
    assert issubclass(safegap.InvalidParameterError, ValueError)
    assert issubclass(safegap.UnstableError, safegap.SafegapError)
    assert issubclass(safegap.UnstableError, ValueError)
    assert issubclass(safegap.ModelFileError, safegap.SafegapError)
    assert not issubclass(safegap.ModelFileError, ValueError)


def test_typing_marker_and_stub_ship() -> None:
    from importlib.resources import files

    pkg = files("safegap")
    assert pkg.joinpath("py.typed").is_file()
    assert pkg.joinpath("_core.pyi").is_file()


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "safegap", *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )


def test_cli_version() -> None:
    out = _cli("--version")
    assert out.returncode == 0
    assert out.stdout.strip() == f"safegap {safegap.__version__}"


#: The subcommands DESIGN §1 and the README promise, one module each under safegap/cli/.
SUBCOMMANDS = (
    "bench",
    "bound",
    "figures",
    "generate-trace",
    "reproduce",
    "run",
    "train-surrogate",
)


def test_cli_help_lists_subcommands() -> None:
    out = _cli("--help")
    assert out.returncode == 0
    assert "usage: safegap" in out.stdout
    listed = out.stdout.split("positional arguments:")[1].split("options:")[0]
    for name in SUBCOMMANDS:
        assert f"    {name}" in listed, name
        sub = _cli(name, "--help")
        assert sub.returncode == 0, (name, sub.stderr)
        assert f"usage: safegap {name}" in sub.stdout


def test_import_safegap_loads_neither_pandas_nor_libsumo() -> None:
    code = (
        "import sys, safegap, safegap.sumo, safegap.registry; "
        "print(sorted(m for m in ('pandas', 'libsumo', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("bad", [["--no-such-flag"], ["no-such-command"]])
def test_cli_rejects_unknown_arguments(bad: list[str]) -> None:
    out = _cli(*bad)
    assert out.returncode == 2
    assert "error" in out.stderr


def test_add_command_takes_help_and_description_from_the_docstring() -> None:
    import argparse

    from safegap.cli._command import add_command

    def handler(args: argparse.Namespace) -> int:
        """``safegap demo``: show a demo: twice.

        First paragraph of the
        description.

        Second paragraph.
        """
        return 0

    def bare(args: argparse.Namespace) -> int:
        return 0

    parser = argparse.ArgumentParser(prog="safegap")
    sub = parser.add_subparsers(dest="command")
    demo = add_command(sub, "demo", handler)
    add_command(sub, "bare", bare)
    assert demo.description == "First paragraph of the description. Second paragraph."
    listing = parser.format_help()
    assert "show a demo: twice" in listing
    assert "twice." not in listing, "the summary's full stop is dropped"
    assert "``" not in listing, "the ``safegap demo`` prefix is dropped"
    assert parser.parse_args(["demo"]).handler is handler
    assert parser.parse_args(["bare"]).handler is bare
    assert sub.choices["bare"].description is None
