"""``safegap bench --quick``: the structure and consistency of its output (not its timings)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import libsumo
import pytest

from safegap import cli
from safegap.bench import platoon_overrides
from safegap.sumo import PlatoonRun


def _positive(x: object) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0.0


def test_bench_quick_writes_consistent_json_and_prints_a_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sub" / "bench.json"
    assert cli.main(["bench", "--quick", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    report = json.loads(out.read_text())
    assert report["quick"] is True

    assert [c["vehicles"] for c in report["sumo"]] == [6, 100]
    for case in report["sumo"]:
        for key in ("bare_step_us", "controlled_step_us", "bare_run_s", "controlled_run_s"):
            assert _positive(case[key]), (key, case[key])
        assert case["step_ratio"] == pytest.approx(
            case["controlled_step_us"] / case["bare_step_us"]
        )
        assert case["run_ratio"] == pytest.approx(case["controlled_run_s"] / case["bare_run_s"])
        assert case["controlled_completed"] is True
        # The bare run kept every vehicle in the network: both loops stepped the same platoon.
        assert case["bare_vehicles_at_end"] == case["vehicles"]
        assert case["steps"] >= 2
        assert f"SUMO step, {case['vehicles']} vehicles" in printed

    exact = report["bounds"]["exact"]
    assert set(exact) == {"cellular_us", "mmwave_us", "hybrid_split_us"}
    assert all(_positive(v) for v in exact.values())
    surrogate = report["bounds"]["surrogate"]
    assert set(surrogate) == {"cellular", "mmwave", "hybrid"}
    for kind, q in surrogate.items():
        for key in ("surrogate_us", "exact_us", "batch_qps"):
            assert _positive(q[key]), (kind, key, q[key])
        assert q["speedup"] == pytest.approx(q["exact_us"] / q["surrogate_us"])
        assert q["batch_speedup"] == pytest.approx(q["exact_us"] * 1e-6 * q["batch_qps"])
        assert q["batch_points"] == 10_000
        assert f"{kind} surrogate vs exact" in printed

    batch = report["batch"]
    assert batch["executed"] == [batch["runs"], batch["runs"]]
    assert batch["speedup"] == pytest.approx(batch["one_worker_s"] / batch["two_workers_s"])
    assert "2 workers / 1 worker" in printed
    assert f"wrote {out}" in printed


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
