"""Batch experiments: aggregation on synthetic inputs, a tiny reproduction, restart, Dask."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from safegap.batch import RunSpec, open_executor, run_batch
from safegap.experiments import (
    EXPERIMENTS,
    ReproduceConfig,
    aggregate_series,
    reproduce,
    selected_plan,
    speed_changing_vehicles,
)


def _table(changes: list[list[bool]], dt: float = 0.5) -> pd.DataFrame:
    rows = []
    for step, per_vehicle in enumerate(changes):
        for i, changed in enumerate([False, *per_vehicle]):
            rows.append(
                {"time_s": step * dt, "vehicle": f"v{i}", "index": i, "speed_change": changed}
            )
    return pd.DataFrame(rows)


def test_speed_changing_vehicles_counts_each_vehicle_once_per_slot() -> None:
    # Two followers, 0.5 s steps, 1 s slots: slot 0 = steps 0-1, slot 1 = steps 2-3.
    table = _table([[True, False], [True, True], [False, False], [False, True]])
    counts = speed_changing_vehicles(table, slot_s=1.0)
    assert counts["time_s"].tolist() == [0.0, 1.0]
    assert counts["value"].tolist() == [2.0, 1.0]


def test_aggregate_series_mean_and_spread() -> None:
    a = pd.DataFrame({"time_s": [0.0, 1.0], "value": [1.0, 3.0]})
    b = pd.DataFrame({"time_s": [0.0, 1.0], "value": [3.0, 7.0]})
    c = pd.DataFrame({"time_s": [0.0], "value": [10.0]})
    agg = aggregate_series([("x", a), ("x", b), ("y", c)])
    x = agg[agg["label"] == "x"].set_index("time_s")
    assert x.loc[1.0, "mean"] == 5.0
    assert x.loc[1.0, "min"] == 3.0
    assert x.loc[1.0, "max"] == 7.0
    assert x.loc[1.0, "std"] == pytest.approx(np.std([3.0, 7.0], ddof=1))
    assert x.loc[0.0, "runs"] == 2
    y = agg[agg["label"] == "y"]
    assert y["std"].tolist() == [0.0]
    assert y["runs"].tolist() == [1]


TINY = dict(
    quick=True,
    seeds=1,
    safety_seeds=1,
    duration_s=8.0,
    violation_probabilities=(0.01,),
    outage_patterns=("none", "leader-outage"),
)
#: The paper's experiments; the bottleneck sweep (minutes even when quick) has its own tiny
#: end-to-end test in test_bottleneck.py.
PAPER = tuple(e for e in EXPERIMENTS if e != "bottleneck")


def test_tiny_reproduction_writes_every_file_and_claim(tmp_path: Path) -> None:
    cfg = ReproduceConfig(out=tmp_path, **TINY)
    res = reproduce(cfg, log=lambda _: None, experiments=PAPER)
    assert res["failures"] == []
    assert res["skipped"] == 0
    assert res["executed"] == sum(len(v) for v in selected_plan(cfg, PAPER).values())
    for name in ("stability", "prediction", "distances", "urgent_brake", "safety", "capacity"):
        folder = tmp_path / name
        assert (folder / "aggregate.csv").is_file(), name
        assert (folder / f"{name}.png").is_file(), name
    for name in ("stability", "prediction", "distances", "urgent_brake", "safety"):
        runs = list((tmp_path / name / "runs").glob("*.parquet"))
        assert len(runs) == len(selected_plan(cfg, PAPER)[name])
        assert len(pd.read_csv(tmp_path / name / "summary.csv")) == len(runs)
    assert len(list((tmp_path / "delay").glob("*.png"))) == 4
    report = (tmp_path / "report.md").read_text()
    claims = [c["claim"] for c in res["claims"]]
    # delay 3, stability 2, prediction 1; distances, urgent brake and capacity 2 per network
    # (cellular and 6G); safety 3.
    assert len(claims) == 3 + 2 + 1 + 4 + 4 + 4 + 3
    for claim in claims:
        assert claim in report
    assert report.count("| confirmed |") + report.count("| not confirmed |") == len(claims)

    # A restart with the same arguments skips every run already written.
    again = reproduce(cfg, log=lambda _: None, experiments=PAPER)
    assert again["executed"] == 0
    assert again["skipped"] == res["executed"]


def test_restart_skips_only_finished_runs(tmp_path: Path) -> None:
    specs = [
        RunSpec("t", "straight", "sumo-cacc", seed, (("duration_s", 3.0),)) for seed in range(3)
    ]
    first = run_batch(specs[:2], tmp_path)
    assert (first.executed, first.skipped) == (2, 0)
    second = run_batch(specs, tmp_path)
    assert (second.executed, second.skipped) == (1, 2)
    assert [s["seed"] for s in second.summaries] == [0, 1, 2]
    # Results are written atomically: no temporary file is left behind.
    assert not list((tmp_path / "t" / "runs").glob(".*tmp"))


def _comparable(summary: dict[str, object]) -> str:
    keep = {k: v for k, v in summary.items() if k not in ("wall_time_s",)}
    return json.dumps(keep, sort_keys=True, default=str)


def test_dask_gives_the_same_summaries_as_the_local_path(tmp_path: Path) -> None:
    specs = [
        RunSpec("d", "straight", controller, 7, (("duration_s", 4.0),))
        for controller in ("idc", "scdc")
    ]
    local = run_batch(specs, tmp_path / "local")
    with open_executor("dask", workers=1) as executor:
        dask = run_batch(specs, tmp_path / "dask", executor=executor)
    assert dask.failures == []
    assert [_comparable(s) for s in dask.summaries] == [_comparable(s) for s in local.summaries]


def test_dask_gives_the_same_bottleneck_summaries_as_the_local_path(tmp_path: Path) -> None:
    # The bottleneck runner (plain SUMO scenario, plugin on a share of the traffic) through
    # Dask: same flows, counts and contacts as in this process.
    ov = (("duration_s", 120.0), ("warmup_s", 60.0))
    specs = [
        RunSpec("b", "merge", c, 5, (("penetration", p), *ov), runner="bottleneck")
        for c, p in (("human", 0.0), ("scdc", 0.5))
    ]
    local = run_batch(specs, tmp_path / "local")
    with open_executor("dask", workers=1) as executor:
        dask = run_batch(specs, tmp_path / "dask", executor=executor)
    assert local.failures == []
    assert dask.failures == []
    assert all(s["downstream_vehicles"] > 0 for s in local.summaries)
    assert [_comparable(s) for s in dask.summaries] == [_comparable(s) for s in local.summaries]


def test_reused_workers_give_the_same_summaries_as_fresh_ones(tmp_path: Path) -> None:
    # A local worker runs several tasks, each in its own libsumo session; a fresh process per
    # task must give the same results.
    specs = [
        RunSpec("w", "straight", controller, seed, (("duration_s", 4.0),))
        for controller in ("idc", "vcdc")
        for seed in (1, 2)
    ]
    with open_executor("local", workers=1) as executor:
        reused = run_batch(specs, tmp_path / "reused", executor=executor)
    with open_executor("local", workers=2, fresh_process_per_task=True) as executor:
        fresh = run_batch(specs, tmp_path / "fresh", executor=executor)
    assert reused.failures == []
    assert fresh.failures == []
    assert [_comparable(s) for s in reused.summaries] == [_comparable(s) for s in fresh.summaries]


def test_open_executor_rejects_a_bad_worker_count() -> None:
    with pytest.raises(ValueError, match="workers"), open_executor("local", workers=0):
        pass
