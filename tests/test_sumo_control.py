"""The SUMO loop under safegap's own controllers: IDC, IDC without prediction, SCDC, VCDC."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from safegap import CellularV2V, Surrogate, registry
from safegap.sumo import COLUMNS, PlatoonRun

CONTROLLERS = list(registry.CONTROLLERS)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_controller_runs_straight(controller: str) -> None:
    with PlatoonRun("straight", controller=controller, overrides={"duration_s": 20.0}) as run:
        result = run.run()
    s = result.summary
    assert s["completed"], s["end_reason"]
    assert s["collisions"] == 0
    assert list(result.table.columns) == list(COLUMNS)
    assert len(result.table) == 200 * 6
    assert s["min_gap_m"] > 1.0
    if controller in registry.CORE_CONTROLLERS:
        followers = result.table[result.table["index"] > 0]
        assert np.isfinite(followers["safe_distance"]).all()
        assert np.isfinite(followers["commanded_speed_mps"]).all()


@pytest.mark.parametrize("controller", ["idc", "idc-no-prediction"])
def test_idc_within_its_bound_keeps_every_gap_in_its_band(controller: str) -> None:
    overrides = {"duration_s": 40.0, "communication.delays": "within_bound"}
    with PlatoonRun("straight", controller=controller, seed=2, overrides=overrides) as run:
        result = run.run()
    s = result.summary
    assert s["completed"]
    assert s["collisions"] == 0
    f = result.table[result.table["index"] > 0]
    # The paper's stability case: after the degradation IDC's required distance is about 7.2 m
    # (the scenario's comment; 11.5 m in the paper, with its saturated bound). IDC's default
    # bound is the shipped surrogate, conservative by its calibration margin: S is
    # (D̂ + 2 dt)·v + s0 with D̂ the surrogate's bound at the late conditions, never below the
    # exact bound's, and above it by no more than the largest overestimate of its calibration.
    late = f[f["time_s"] >= 30.0]
    query = {"kind": "cellular", "epsilon": 0.01, "arrival_rate": 4.25, "n_vehicles": 6}
    surrogate = Surrogate.default("cellular")
    d_hat, d_exact = surrogate.delay_bound(**query), surrogate.exact_delay_bound(**query)
    worst = 1.0 + surrogate.metrics["overestimate_max_calibration"]
    assert d_exact < d_hat <= d_exact * worst
    # The default bound is the load-aware one (issue 15): well below the saturated model's.
    saturated = CellularV2V(n_vehicles=6, arrival_rate=4.25, contention="saturated")
    assert d_exact == pytest.approx(CellularV2V(n_vehicles=6, arrival_rate=4.25).delay_bound(0.01))
    assert d_hat < 0.5 * saturated.delay_bound(0.01)
    v = late["speed_mps"].to_numpy()
    assert late["safe_distance"].to_numpy() == pytest.approx((d_hat + 0.2) * v + 2.0, abs=0.05)
    assert (late["safe_distance"] >= (d_exact + 0.2) * v + 2.0 - 0.05).all()
    assert late["safe_distance"].to_numpy() == pytest.approx(7.2, abs=0.25)
    # The platoon settles, and from then on every gap stays inside [k1 S, k2 S] (0.5 m slack).
    settle = s["convergence_time_s"]
    assert np.isfinite(settle)
    assert settle <= 25.0
    after = f[f["time_s"] >= settle]
    assert (after["gap"] >= 1.0 * after["safe_distance"] - 0.5).all()
    assert (after["gap"] <= 1.1 * after["safe_distance"] + 0.5).all()
    # Whatever the transient, no follower came closer than the standstill margin.
    assert f["gap"].min() >= 2.0


def test_urgent_brake_cooperative_reaction_beats_the_sensor_chain() -> None:
    reaction = {}
    for controller in ("idc", "scdc"):
        with PlatoonRun("urgent-brake", controller=controller) as run:
            result = run.run()
        s = result.summary
        assert s["completed"]
        reaction[controller] = s["last_vehicle_reaction_s"]
        if controller == "idc":
            assert s["collisions"] == 0
            # The leader's brake and its emergency message are in the table.
            leader = result.table[result.table["index"] == 0]
            assert leader[leader["time_s"] >= 16.0]["acceleration"].min() < -5.0
            assert result.table["emergency_braking"].any()
    assert np.isfinite(reaction["idc"])
    assert np.isfinite(reaction["scdc"])
    assert reaction["idc"] < reaction["scdc"]


def test_safegap_run_writes_table_summary_and_config(tmp_path: Path) -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "safegap",
            "run",
            "straight",
            "--controller",
            "idc",
            "--duration",
            "5",
            "--seed",
            "4",
            "--out",
            str(tmp_path),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["end_reason"] == "completed"
    stem = tmp_path / "straight-idc-seed4"
    import pandas as pd

    table = pd.read_parquet(f"{stem}.parquet")
    assert list(table.columns) == list(COLUMNS)
    summary = json.loads(Path(f"{stem}.summary.json").read_text())
    assert summary["seed"] == 4
    config = json.loads(Path(f"{stem}.scenario.json").read_text())
    assert config["scenario"]["duration_s"] == 5


def test_generated_and_csv_trace_conditions_drive_the_run(tmp_path: Path) -> None:
    import shutil

    from safegap import traces

    generator = {
        "load_rate_pps": [1.8, 3.0],
        "min_vehicles": 5,
        "max_vehicles": 7,
        "vehicle_arrival_per_s": 0.05,
        "vehicle_departure_per_s": 0.05,
        "step_s": 1.0,
    }
    overrides = {
        "duration_s": 20.0,
        "conditions.source": "generator",
        "conditions.generator": generator,
    }
    with PlatoonRun("straight", controller="idc-no-prediction", overrides=overrides) as run:
        generated = run.run()
    assert generated.summary["completed"]
    assert generated.summary["collisions"] == 0
    cond = generated.table[["time_s", "snr_db", "arrival_rate", "n_vehicles"]]
    assert cond["arrival_rate"].nunique() > 5  # the load process moves
    # The same conditions written as a CSV trace and read back give the same run.
    folder = tmp_path / "sc"
    shutil.copytree(Path(__file__).resolve().parents[1] / "sumo_scenarios" / "straight", folder)
    trace = traces.generate(duration_s=20.0, seed=0, **generator)
    traces.write_trace_csv(trace, folder / "trace.csv")
    replay = {"duration_s": 20.0, "conditions.source": "trace", "conditions.trace": "trace.csv"}
    with PlatoonRun(folder, controller="idc-no-prediction", overrides=replay) as run:
        replayed = run.run()
    np.testing.assert_allclose(
        replayed.table["arrival_rate"].to_numpy(), cond["arrival_rate"].to_numpy(), rtol=1e-9
    )
    np.testing.assert_allclose(replayed.table["gap"], generated.table["gap"], rtol=1e-9)


@pytest.mark.parametrize(
    ("overrides", "bound"),
    [
        ({}, "surrogate"),
        ({"network.params.slot_s": 2e-3}, "exact"),
        ({"network.params.contention": "saturated"}, "exact"),
    ],
)
def test_scenario_idc_uses_the_surrogate_unless_the_network_is_custom(
    overrides: dict[str, float], bound: str
) -> None:
    from safegap.scenario import load_scenario
    from safegap.sumo.controllers import make_controller
    from safegap.sumo.network import network_model

    sc = load_scenario("straight", overrides=overrides)
    ctrl = make_controller("idc-no-prediction", sc)
    n, length = 6, 4.5
    state = (-np.arange(n) * 12.0, np.full(n, 7.5), np.zeros(n), np.full(n, length))
    cond = {"snr_db": 20.0, "arrival_rate": 3.25, "n_vehicles": n}
    got = ctrl.step(*state, time_s=0.0, dt_s=0.1, **cond).delay_bound[1:]
    model = network_model(sc.network, snr_db=20.0, arrival_rate=3.25, n_vehicles=n)
    exact = model.delay_bound(0.01)
    if bound == "exact":
        assert got == pytest.approx(exact, rel=1e-12)
    else:
        query = {"kind": "cellular", "epsilon": 0.01, "arrival_rate": 3.25, "n_vehicles": n}
        assert got == pytest.approx(Surrogate.default("cellular").delay_bound(**query))
        assert (got > exact).all()
