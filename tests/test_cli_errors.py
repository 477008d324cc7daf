"""A user's mistake on the command line is one line on stderr naming the option or parameter
and exit code 2, never a traceback; an output path that cannot be written is refused before
any work is done; what the commands print as JSON is strict JSON (no NaN)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from safegap.cli import TRACEBACK_ENV, main
from safegap.cli._command import key_values
from safegap.errors import InvalidParameterError


def _fails(argv: list[str], capsys: pytest.CaptureFixture[str], *words: str) -> str:
    """Runs ``safegap argv``: exit code 2 and one line ``safegap CMD: error: ...`` containing
    every one of ``words``."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"safegap {argv[0]}: error: "), err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)
    return err


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["run", "nosuch"], ["nosuch", "bundled"]),
        (["run", "straight", "--seed", "-1"], ["seed"]),
        (["run", "straight", "--set", "foo=1"], ["foo"]),
        (["generate-trace", "--n-steps", "0", "--out", "{tmp}/t.csv"], ["n_steps"]),
        (["reproduce", "--workers", "0", "--out", "{tmp}/r"], ["workers"]),
        (["reproduce", "--seeds", "0", "--out", "{tmp}/r"], ["--seeds", "[1, 1000]"]),
        (["reproduce", "--scheduler", "tcp://localhost:1", "--out", "{tmp}/r"], ["scheduler"]),
        (["attach", "/nonexistent/my.sumocfg", "--vtype", "cav", "--out", "{tmp}/a"], []),
        (
            [
                "run",
                "straight",
                "--set",
                "network.params.foo=1",
                "--no-progress",
                "--out",
                "{tmp}/n",
            ],
            ["network.params", "foo"],
        ),
        (
            [
                "bound",
                "hybrid",
                "--n-vehicles",
                "5",
                "--arrival-rate",
                "8",
                "--cellular-slot-s",
                "0",
            ],
            ["--cellular-slot-s = 0"],
        ),
        (
            ["bound", "hybrid", "--n-vehicles", "5", "--arrival-rate", "8", "--mmwave-slot-s", "0"],
            ["--mmwave-slot-s = 0"],
        ),
    ],
)
def test_a_bad_input_is_one_line_and_exit_code_2(
    argv: list[str], words: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _fails([a.replace("{tmp}", str(tmp_path)) for a in argv], capsys, *words)


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "soon"])
def test_a_duration_must_be_seconds(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    # argparse's own error: the option named, exit code 2, no traceback.
    with pytest.raises(SystemExit) as e:
        main(["run", "straight", "--duration", value])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--duration" in err
    assert "is not a number of seconds > 0" in err


def test_the_traceback_is_there_on_request(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(TRACEBACK_ENV, "1")
    with pytest.raises(ValueError, match="nosuch"):
        main(["run", "nosuch"])


def test_an_output_path_that_cannot_be_written_is_refused_first(
    highway_mixed: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "a-file"
    a_file.write_text("mine")
    # Folders expected: a file is refused (and left as it was).
    _fails(["run", "straight", "--out", str(a_file)], capsys, "--out", "is a file")
    _fails(
        ["attach", str(highway_mixed), "--vtype", "cav", "--out", str(a_file)],
        capsys,
        "--out",
        "is a file",
    )
    _fails(["figures", "delay", "--quick", "--out", str(a_file)], capsys, "--out")
    assert a_file.read_text() == "mine"
    # Files expected: a folder is refused before training or benchmarking starts.
    _fails(
        ["train-surrogate", "--kind", "cellular", "--out", str(tmp_path)],
        capsys,
        "--out",
        "is a folder",
    )
    _fails(["bench", "--quick", "--out", str(tmp_path)], capsys, "--out", "is a folder")
    _fails(
        ["generate-trace", "--n-steps", "10", "--out", str(tmp_path)],
        capsys,
        "--out",
        "is a folder",
    )
    # A folder below a file cannot be made.
    _fails(["run", "straight", "--out", str(a_file / "sub")], capsys, "--out")


def test_gui_without_a_display_is_refused(
    highway_mixed: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    for argv in (
        ["attach", str(highway_mixed), "--vtype", "cav", "--gui", "--out", str(tmp_path)],
        ["run", "straight", "--gui", "--out", str(tmp_path)],
    ):
        _fails(argv, capsys, "--gui", "DISPLAY")


def test_json_values_must_be_json() -> None:
    for bad in ("step_s=NaN", "step_s=Infinity", "step_s=-Infinity"):
        with pytest.raises(InvalidParameterError, match="not JSON") as e:
            key_values([bad], "--set")
        assert e.value.parameter == "step_s"


def test_the_printed_summary_is_strict_json(
    highway_mixed: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Two simulated seconds: one controlled vehicle, free, so no gap was measured (the
    # summary's min_gap_m is NaN), printed as null.
    argv = ["attach", str(highway_mixed), "--vtype", "cav", "--duration", "2"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    first = capsys.readouterr().out.splitlines()[0]

    def refuse(name: str) -> None:
        raise AssertionError(f"{name} in the printed JSON")

    printed = json.loads(first, parse_constant=refuse)
    assert printed["min_gap_m"] is None
