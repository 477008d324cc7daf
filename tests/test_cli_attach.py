"""``safegap attach`` on the bundled plain-SUMO scenario, with a controller keyword argument from
the command line (``--param NAME=JSON``), and the ``KEY=JSON`` parser it shares with
``safegap generate-trace --set``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from safegap.cli import TRACEBACK_ENV, main
from safegap.cli._command import key_values
from safegap.errors import InvalidParameterError


def test_key_values_parse_json_and_name_what_is_wrong() -> None:
    assert key_values(["accel=2.6", 'guard="none"', " k1 =1"], "--param") == {
        "accel": 2.6,
        "guard": "none",
        "k1": 1,
    }
    assert key_values([], "--param") == {}
    with pytest.raises(InvalidParameterError, match="--param 'accel' is invalid") as e:
        key_values(["accel"], "--param")
    assert e.value.parameter == "--param"
    with pytest.raises(InvalidParameterError, match="not JSON") as e:
        key_values(["accel=fast"], "--param")
    assert e.value.parameter == "accel"


def test_attach_passes_the_params_to_the_controller(
    highway_mixed: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    out = tmp_path / "attach"
    code = main(
        [
            "attach",
            str(highway_mixed),
            "--vtype",
            "cav",
            "--controller",
            "idc",
            "--duration",
            "20",
            "--param",
            "accel=2.6",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    configs = [json.loads(p.read_text()) for p in out.glob("*.json")]
    assert any(c.get("plugin", {}).get("params") == {"accel": 2.6} for c in configs), configs
    # The params reach the controller: an unknown keyword is its error, naming `params` and
    # the keyword; the command reports it in one line (exit 2), and a traceback on request.
    bad = [
        "attach",
        str(highway_mixed),
        "--vtype",
        "cav",
        "--duration",
        "1",
        "--param",
        "acceleration=2.6",
        "--out",
        str(tmp_path / "bad"),
    ]
    assert main(bad) == 2
    err = capsys.readouterr().err
    assert err.startswith("safegap attach: error: params = {'acceleration': 2.6} is invalid"), err
    assert "Traceback" not in err
    monkeypatch.setenv(TRACEBACK_ENV, "1")
    with pytest.raises(InvalidParameterError, match="acceleration") as e:
        main(bad)
    assert e.value.parameter == "params"
