"""``safegap bench --quick``: the structure and consistency of its output (not its timings)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import libsumo
import pytest

from safegap import bench, cli
from safegap.bench import platoon_overrides
from safegap.scenario import load_scenario
from safegap.sumo import PlatoonRun
from safegap.sumo.plugin_bench import TARGET_PLUGIN_RATIO


def _positive(x: object) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0.0


def _table_row(printed: str, label: str) -> str:
    """The one line of the printed table that starts with ``label``."""
    rows = [line for line in printed.splitlines() if line.startswith(label)]
    assert len(rows) == 1, (label, rows)
    return rows[0].rstrip()


SUMO_KEYS = {
    "vehicles",
    "controller",
    "steps",
    "repeats",
    "bare_step_us",
    "controlled_step_us",
    "step_ratio",
    "bare_run_s",
    "controlled_run_s",
    "run_ratio",
    "target_ratio",
    "controlled_completed",
    "bare_vehicles_at_end",
}


def test_bench_quick_writes_consistent_json_and_prints_a_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sub" / "bench.json"
    assert cli.main(["bench", "--quick", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    report = json.loads(out.read_text())
    assert report["quick"] is True
    assert set(report) == {"quick", "machine", "sumo", "bounds", "batch", "plugin"}

    assert [c["vehicles"] for c in report["sumo"]] == [6, 100]
    for case in report["sumo"]:
        assert set(case) == SUMO_KEYS
        assert case["controller"] == "idc"
        for key in (
            "bare_step_us",
            "controlled_step_us",
            "bare_run_s",
            "controlled_run_s",
            "step_ratio",
            "run_ratio",
        ):
            assert _positive(case[key]), (key, case[key])
        # A whole run contains its loop: the bare run all its steps, the controlled run the
        # steps between its first and last progress callbacks (us against s: units agree).
        assert case["bare_run_s"] >= case["bare_step_us"] * 1e-6 * case["steps"]
        assert case["controlled_run_s"] >= case["controlled_step_us"] * 1e-6 * (case["steps"] - 1)
        # The controlled run completed and called back once per step of the bare run.
        assert case["controlled_completed"] is True
        # The bare run kept every vehicle in the network: both loops stepped the same platoon.
        assert case["bare_vehicles_at_end"] == case["vehicles"]
        assert case["steps"] >= 2
        assert case["target_ratio"] == bench.TARGET_SUMO_RATIO
        row = _table_row(printed, f"SUMO step, {case['vehicles']} vehicles")
        assert row.endswith(f"<= {bench.TARGET_SUMO_RATIO}x")
        row = _table_row(printed, f"SUMO whole run, {case['vehicles']} vehicles")
        assert f"{case['steps']} steps" in row

    exact = report["bounds"]["exact"]
    assert set(exact) == {"cellular_us", "mmwave_us", "hybrid_split_us"}
    assert all(_positive(v) for v in exact.values())
    assert report["bounds"]["target_speedup"] == bench.TARGET_SURROGATE_SPEEDUP
    surrogate = report["bounds"]["surrogate"]
    assert set(surrogate) == set(bench.SURROGATE_KINDS)
    for kind, q in surrogate.items():
        for key in ("surrogate_us", "exact_us", "batch_qps", "speedup", "batch_speedup"):
            assert _positive(q[key]), (kind, key, q[key])
        assert q["batch_points"] == 10_000
        assert q["target_speedup"] == bench.TARGET_SURROGATE_SPEEDUP
        assert q["target_batch_qps"] == bench.TARGET_SURROGATE_BATCH_QPS
        row = _table_row(printed, f"{kind} surrogate vs exact")
        assert row.endswith(f">= {bench.TARGET_SURROGATE_SPEEDUP:.0f}x")
        row = _table_row(printed, f"{kind} surrogate batch of 10,000")
        assert row.endswith(f">= {bench.TARGET_SURROGATE_BATCH_QPS / 1e6:.0f} M/s")

    batch = report["batch"]
    assert batch["runs"] >= 2
    assert batch["executed"] == [batch["runs"], batch["runs"]]
    for workers, key in ((1, "one_worker_s"), (2, "two_workers_s")):
        assert _positive(batch[key]), key
        # The batch is timed inside the round that also starts and shuts down the pool.
        whole = batch[f"whole_{key}"]
        assert whole >= batch[key] + batch["startup_s"][str(workers)]
    assert _positive(batch["speedup"])
    assert _positive(batch["whole_speedup"])
    assert batch["target_speedup"] == bench.TARGET_BATCH_SPEEDUP
    row = _table_row(printed, f"batch, {batch['runs']} runs, 2 workers / 1 worker")
    assert row.endswith(f">= {bench.TARGET_BATCH_SPEEDUP}x")
    plugin = report["plugin"]
    # Every vehicle was in before the timing, every cav under control.
    assert (plugin["controlled"], plugin["vehicles"]) == (100, 200)
    for key in ("sumo_step_s", "plugin_step_s", "ratio", "cpu_ratio"):
        assert _positive(plugin[key]), (key, plugin[key])
    assert plugin["ratio"] == pytest.approx(plugin["plugin_step_s"] / plugin["sumo_step_s"])
    assert plugin["target_ratio"] == TARGET_PLUGIN_RATIO
    row = _table_row(printed, "SUMO plugin step, 100 controlled of 200 vehicles")
    assert row.endswith(f"<= {TARGET_PLUGIN_RATIO}x")
    assert f"wrote {out}" in printed


def test_sumo_overhead_steps_the_scenario_s_whole_duration() -> None:
    """Both loops run duration / step length steps of the scenario the bench overrides."""
    duration = 2.0
    scenario = load_scenario("straight", platoon_overrides(4, duration))
    case = bench.sumo_overhead(4, duration)
    assert case["steps"] == round(duration / scenario.step_length_s)
    assert case["controlled_completed"] is True
    assert case["bare_vehicles_at_end"] == 4


def test_bare_run_leaves_the_platoon_to_sumo() -> None:
    """No speed is set in the bare run: the leader, under Krauss, speeds up from its 7.5 m/s
    initial speed towards the road's limit, which the controlled leader never does."""
    with PlatoonRun("straight", controller="idc", overrides=platoon_overrides(6, 3.0)) as run:
        bare = run.run_bare()
        leader_speed = libsumo.vehicle.getSpeed("p0")
    assert bare["steps"] == 30
    assert bare["vehicles_at_end"] == 6
    assert leader_speed > 7.5 + 1.0


def test_platoon_overrides_rejects_a_single_vehicle() -> None:
    with pytest.raises(ValueError, match="n_vehicles = 1 is invalid"):
        platoon_overrides(1, 5.0)
