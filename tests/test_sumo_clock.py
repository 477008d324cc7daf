"""One clock: the table's ``time_s`` is SUMO's own time of the state in that row."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from safegap.sumo import PlatoonRun


@pytest.mark.parametrize("scenario", ["straight", "urgent-brake"])
def test_table_rows_match_sumo_fcd_output_at_their_time(tmp_path: Path, scenario: str) -> None:
    fcd = tmp_path / "fcd.xml"
    overrides = {"duration_s": 3.0, "communication.delays": "none"}
    with PlatoonRun(
        scenario,
        controller="idc-no-prediction",
        overrides=overrides,
        sumo_args=["--fcd-output", str(fcd), "--precision", "8"],
    ) as run:
        table = run.run().table
    states = {}
    for step in ET.parse(fcd).getroot().iter("timestep"):
        t = round(float(step.get("time")), 6)
        for v in step.iter("vehicle"):
            states[(t, v.get("id"))] = (float(v.get("pos")), float(v.get("speed")))
    assert len(table) > 0
    missing = 0
    for row in table.itertuples():
        key = (round(row.time_s, 6), row.vehicle)
        if key not in states:
            missing += 1
            continue
        pos, speed = states[key]
        assert row.position_m == pytest.approx(pos, abs=1e-6), key
        assert row.speed_mps == pytest.approx(speed, abs=1e-6), key
    assert missing == 0
    # The first row is the departures at t = 0, as SUMO stamps them.
    dt = run.scenario.step_length_s
    assert table["time_s"].iloc[0] == 0.0
    assert np.allclose(np.diff(table["time_s"].unique()), dt)
