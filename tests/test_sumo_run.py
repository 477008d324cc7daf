"""The SUMO runner: sessions, peers driven by SUMO's own models, outputs and failures."""

from __future__ import annotations

import json
from pathlib import Path

import libsumo
import numpy as np
import pandas as pd
import pytest

from safegap import InvalidParameterError
from safegap.sumo import COLUMNS, PlatoonRun

SHORT = {"duration_s": 20.0, "leader.profile": [[0.0, 7.5], [8.0, 7.5], [14.0, 10.0]]}


@pytest.mark.parametrize("controller", ["sumo-cacc", "plexe-ploeg"])
def test_sumo_peers_follow_the_leader(controller: str, tmp_path: Path) -> None:
    with PlatoonRun("straight", controller=controller, seed=3, overrides=SHORT) as run:
        result = run.run()
    s = result.summary
    assert s["end_reason"] == "completed"
    assert s["collisions"] == 0
    table = result.table
    assert list(table.columns) == list(COLUMNS)
    assert len(table) == 200 * 6
    last = table[table["step"] == table["step"].max()]
    # The leader reached the profile's 10 m/s and the followers keep up with it.
    assert last["speed_mps"].iloc[0] == pytest.approx(10.0, abs=0.05)
    assert np.all(np.abs(last["speed_mps"].to_numpy() - 10.0) < 1.5)
    assert np.all(last["gap"].to_numpy()[1:] > 2.0)
    # SUMO decides the followers' speeds: the runner commands only the leader.
    assert table[table["index"] > 0]["commanded_speed_mps"].isna().all()

    paths = result.write(tmp_path, "r")
    back = pd.read_parquet(paths["table"])
    assert list(back.columns) == list(COLUMNS)
    assert len(back) == len(table)
    summary = json.loads(paths["summary"].read_text())
    assert summary["controller"] == controller
    config = json.loads(paths["scenario"].read_text())
    assert config["scenario"]["duration_s"] == 20.0
    assert "--seed" in config["command"]


def test_same_seed_same_table() -> None:
    tables = []
    for _ in range(2):
        with PlatoonRun("straight", controller="sumo-cacc", seed=5, overrides=SHORT) as run:
            tables.append(run.run().table)
    pd.testing.assert_frame_equal(tables[0], tables[1])


def test_close_is_idempotent_and_one_session_per_process() -> None:
    run = PlatoonRun("straight", controller="sumo-cacc", overrides={"duration_s": 1.0})
    run.open()
    other = PlatoonRun("straight", controller="sumo-cacc", overrides={"duration_s": 1.0})
    with pytest.raises(RuntimeError, match="one simulation per process"):
        other.open()
    run.close()
    run.close()
    with other:
        assert other.run().summary["completed"]


def test_command_is_explicit() -> None:
    run = PlatoonRun("straight", controller="sumo-cacc", seed=11)
    cmd = run.command()
    assert cmd[0] == "sumo"
    assert cmd[cmd.index("--seed") + 1] == "11"
    assert cmd[cmd.index("--step-length") + 1] == "0.1"
    assert cmd[cmd.index("--collision.action") + 1] == "warn"


def test_vehicle_removed_mid_run_ends_cleanly_with_partial_table() -> None:
    def remove_at_step_50(step: int, total: int) -> None:
        if step == 50:
            libsumo.vehicle.remove("p3")

    with PlatoonRun("straight", controller="sumo-cacc", overrides=SHORT) as run:
        result = run.run(progress=remove_at_step_50)
    assert not result.summary["completed"]
    assert "p3" in result.summary["end_reason"]
    assert result.table["step"].max() == 49
    assert result.summary["simulated_s"] == pytest.approx(5.0)


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"controller": "autopilot"}, "controller"),
        ({"controller": None}, "controller"),
        ({"controller": "sumo-cacc", "seed": -1}, "seed"),
        ({"controller": "sumo-cacc", "seed": 2**40}, "seed"),
        ({"controller": "sumo-cacc", "seed": 1.5}, "seed"),
    ],
)
def test_unknown_controller_and_bad_seed_are_rejected(kwargs: dict, parameter: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        PlatoonRun("straight", **kwargs)
    assert info.value.parameter == parameter
    assert f"{parameter} = " in str(info.value)
