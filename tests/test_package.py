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
        [sys.executable, "-m", "safegap.cli", *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )


def test_cli_version() -> None:
    out = _cli("--version")
    assert out.returncode == 0
    assert out.stdout.strip() == f"safegap {safegap.__version__}"


def test_cli_help_lists_subcommands() -> None:
    from safegap.cli import build_parser

    parser = build_parser()
    names = set()
    for action in parser._subparsers._group_actions if parser._subparsers else []:
        names |= set(getattr(action, "choices", {}) or {})
    out = _cli("--help")
    assert out.returncode == 0
    assert "usage: safegap" in out.stdout
    for name in names:
        assert name in out.stdout


@pytest.mark.parametrize("bad", [["--no-such-flag"], ["no-such-command"]])
def test_cli_rejects_unknown_arguments(bad: list[str]) -> None:
    out = _cli(*bad)
    assert out.returncode == 2
    assert "error" in out.stderr
