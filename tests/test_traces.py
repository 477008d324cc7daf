"""safegap.traces: generation, CSV round trip and CSV validation naming file, line and column."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from safegap import InvalidParameterError, traces


def test_generated_trace_has_the_named_columns_and_is_reproducible() -> None:
    a = traces.generate_trace(5_000, seed=3)
    b = traces.generate_trace(5_000, seed=3)
    assert list(a.columns) == [*traces.TRACE_COLUMNS, "weather"]
    pd.testing.assert_frame_equal(a, b)
    assert not a["snr_db"].equals(traces.generate_trace(5_000, seed=4)["snr_db"])
    assert np.all(np.diff(a["time_s"]) == 1.0)
    assert a["n_vehicles"].dtype == np.int64
    assert (a["arrival_rate"] > 0).all()
    # Rain lowers the mean SNR below clear weather (default means 12 dB vs 24 dB).
    by_weather = a.groupby("weather", observed=True)["snr_db"].mean()
    assert by_weather["rain"] < by_weather["clear"] - 5


def test_parameters_override_the_defaults_and_are_validated() -> None:
    params = traces.default_trace_params()
    assert params["step_s"] == 1.0
    fast = traces.generate_trace(100, params={"step_s": 0.1})
    assert fast["time_s"].iloc[-1] == pytest.approx(9.9)
    with pytest.raises(InvalidParameterError, match="snr_corr_s"):
        traces.generate_trace(100, params={"snr_corr_s": -1.0})
    with pytest.raises(InvalidParameterError, match="unknown field"):
        traces.generate_trace(100, params={"no_such_field": 1})
    with pytest.raises(InvalidParameterError, match="n_steps"):
        traces.generate_trace(-5)


def test_csv_round_trip_is_exact(tmp_path: Path) -> None:
    trace = traces.generate_trace(2_000, seed=5)
    path = tmp_path / "trace.csv"
    traces.write_trace_csv(trace, path)
    assert path.read_text().splitlines()[0] == "time_s,snr_db,arrival_rate,n_vehicles,weather"
    back = traces.read_trace_csv(path)
    pd.testing.assert_frame_equal(back, trace)
    # Only the four required columns also work.
    traces.write_trace_csv(trace[list(traces.TRACE_COLUMNS)], path)
    pd.testing.assert_frame_equal(traces.read_trace_csv(path), trace[list(traces.TRACE_COLUMNS)])


@pytest.mark.parametrize(
    ("body", "line", "column"),
    [
        ("time_s,snr_db,arrival_rate\n0,1,2\n", 1, "n_vehicles"),
        ("time_s,snr_db,arrival_rate,n_vehicles,extra\n0,1,2,3,4\n", 1, "extra"),
        ("time_s,snr_db,arrival_rate,n_vehicles\n0,1,2,3\n1,abc,2,3\n", 3, "snr_db"),
        ("time_s,snr_db,arrival_rate,n_vehicles\n0,1,2,3\n1,nan,2,3\n", 3, "snr_db"),
        ("time_s,snr_db,arrival_rate,n_vehicles\n0,1,2,3\n0,1,2,3\n", 3, "time_s"),
        ("time_s,snr_db,arrival_rate,n_vehicles\n0,1,-2,3\n", 2, "arrival_rate"),
        ("time_s,snr_db,arrival_rate,n_vehicles\n0,1,2,3\n1,1,2,3\n2,1,2,3.5\n", 4, "n_vehicles"),
        ("time_s,snr_db,arrival_rate,n_vehicles\n0,1,2\n", 2, "row"),
        ("time_s,snr_db,arrival_rate,n_vehicles,weather\n0,1,2,3,snow\n", 2, "weather"),
        ("time_s,snr_db,arrival_rate,n_vehicles\n", 2, "time_s"),
        ("", 1, "header"),
    ],
)
def test_bad_csv_errors_name_file_line_and_column(
    tmp_path: Path, body: str, line: int, column: str
) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(InvalidParameterError) as info:
        traces.read_trace_csv(path)
    message = str(info.value)
    assert str(path) in message
    assert f"line {line}," in message
    assert f"column {column}:" in message
    assert info.value.parameter == column


def test_writing_an_invalid_trace_is_refused(tmp_path: Path) -> None:
    trace = traces.generate_trace(10, seed=1)
    trace.loc[4, "arrival_rate"] = -1.0
    with pytest.raises(InvalidParameterError, match="line 6, column arrival_rate"):
        traces.write_trace_csv(trace, tmp_path / "t.csv")
    assert not (tmp_path / "t.csv").exists()


def test_generate_by_duration_for_the_scenario_runner() -> None:
    frame = traces.generate(duration_s=10.0, seed=2, step_s=0.5)
    assert len(frame) == 21
    assert frame["time_s"].iloc[-1] == pytest.approx(10.0)
    pd.testing.assert_frame_equal(frame, traces.generate_trace(21, seed=2, params={"step_s": 0.5}))
    with pytest.raises(InvalidParameterError, match="duration_s"):
        traces.generate(duration_s=-1.0)
    with pytest.raises(InvalidParameterError, match="step_s"):
        traces.generate(duration_s=1.0, step_s=0.0)


def test_generate_trace_command_writes_a_readable_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import argparse

    from safegap.cli import generate_trace

    parser = argparse.ArgumentParser()
    generate_trace.add_parser(parser.add_subparsers())
    out = tmp_path / "t.csv"
    argv = ["generate-trace", "--n-steps", "50", "--seed", "4", "--out", str(out)]
    args = parser.parse_args([*argv, "--set", "step_s=0.5", "--set", "load_rate_pps=[5, 20]"])
    assert args.handler(args) == 0
    assert "wrote 50 samples" in capsys.readouterr().out
    written = traces.read_trace_csv(out)
    params = {"step_s": 0.5, "load_rate_pps": [5, 20]}
    pd.testing.assert_frame_equal(written, traces.generate_trace(50, seed=4, params=params))
    bad = parser.parse_args(["generate-trace", "--n-steps", "5", "--out", str(out), "--set", "x"])
    with pytest.raises(InvalidParameterError, match="KEY=JSON"):
        bad.handler(bad)


@pytest.mark.parametrize(
    ("row", "column"),
    [
        ("5,20,0,6", "arrival_rate"),
        ("5,20,1.5,1", "n_vehicles"),
        ("5,75,1.5,6", "snr_db"),
    ],
)
def test_a_run_refuses_a_trace_row_its_network_cannot_use(
    scenarios_dir: Path, tmp_path: Path, row: str, column: str
) -> None:
    """The trace format allows a zero load; a run's bound does not: the error names the file,
    the line and the column before the run starts, like a bad schedule point."""
    import shutil

    from safegap.conditions import ConditionSource
    from safegap.scenario import load_scenario

    folder = tmp_path / "sc"
    shutil.copytree(scenarios_dir / "straight", folder)
    trace = folder / "trace.csv"
    trace.write_text(f"time_s,snr_db,arrival_rate,n_vehicles\n0,20,1.8,6\n{row}\n")
    scenario = load_scenario(
        folder, {"conditions.source": "trace", "conditions.trace": "trace.csv"}
    )
    with pytest.raises(InvalidParameterError) as info:
        ConditionSource(scenario)
    assert info.value.parameter == column
    assert f"{trace}, line 3, column {column}" in str(info.value)
    # The same file with the row fixed runs.
    trace.write_text("time_s,snr_db,arrival_rate,n_vehicles\n0,20,1.8,6\n5,20,3,6\n")
    assert ConditionSource(scenario).at(6.0) == (20.0, 3.0, 6)


def test_errors_name_the_file_line_after_blank_lines_and_the_first_bad_row(
    tmp_path: Path,
) -> None:
    """Blank lines are skipped but counted: the line named is the file's; of two bad cells the
    first row's is named, whatever its column."""
    path = tmp_path / "t.csv"
    path.write_text("time_s,snr_db,arrival_rate,n_vehicles\n0,20,1.8,6\n\n\n5,20,2,1\n6,20,0,6\n")
    frame = traces.read_trace_csv(path)
    with pytest.raises(InvalidParameterError) as info:
        traces.check_run_trace(frame, path)
    assert info.value.parameter == "n_vehicles"
    assert f"{path}, line 5, column n_vehicles" in str(info.value)
    path.write_text("time_s,snr_db,arrival_rate,n_vehicles\n0,20,1.8,6\n\n3,20,1.8,6\n2,20,1,6\n")
    # The decreasing time is on line 5 (line 3 is blank): the core's trace rules, same lines.
    with pytest.raises(InvalidParameterError, match=r"line 5, column time_s"):
        traces.read_trace_csv(path)
