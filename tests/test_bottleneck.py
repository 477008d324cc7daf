"""The merge bottleneck: detector arithmetic on a synthetic E1 file, configuration checks, the
bundled scenario and its loops, and a tiny sweep end to end (summary, aggregate, no contact)."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

from safegap import bottleneck
from safegap.batch import RunSpec, run_batch, run_dir
from safegap.errors import InvalidParameterError


def _e1(path: Path, rows: list[tuple[str, float, float, int, float]]) -> Path:
    """An E1 output file with ``(id, begin, end, nVehContrib, speed)`` intervals."""
    body = "\n".join(
        f'  <interval begin="{b:.2f}" end="{e:.2f}" id="{d}" nVehContrib="{n}" '
        f'flow="{n * 3600 / (e - b):.2f}" occupancy="0" speed="{s:.2f}" harmonicMeanSpeed="{s}" '
        f'length="5" nVehEntered="{n}"/>'
        for d, b, e, n, s in rows
    )
    path.write_text(f'<?xml version="1.0"?>\n<detector>\n{body}\n</detector>\n')
    return path


def test_detector_flow_counts_per_lane_after_the_warm_up(tmp_path: Path) -> None:
    rows = [
        # warm-up intervals: large counts that must not count
        ("a", 0, 60, 500, 5.0),
        ("b", 0, 60, 500, 5.0),
        ("a", 60, 120, 40, 20.0),
        ("b", 60, 120, 60, 30.0),
        ("a", 120, 180, 50, 25.0),
        ("b", 120, 180, 0, -1.0),  # nobody passed: E1 reports speed -1
        ("other", 60, 120, 999, 1.0),  # another detector
    ]
    path = _e1(tmp_path / "e1.xml", rows)
    f = bottleneck.detector_flow(path, ["a", "b"], warmup_s=60.0)
    assert f.vehicles == 150
    assert f.lanes == 2
    assert f.hours_per_lane == pytest.approx(120 / 3600)
    # 150 vehicles over 2 lanes × 120 s.
    assert f.flow_veh_per_h_per_lane == pytest.approx(150 / 2 / 120 * 3600)
    assert f.mean_speed_mps == pytest.approx((40 * 20 + 60 * 30 + 50 * 25) / 150)
    none = bottleneck.detector_flow(path, ["a", "b"], warmup_s=0.0)
    assert none.vehicles == 1150


def test_detector_flow_rejects_a_detector_without_intervals_after_the_warm_up(
    tmp_path: Path,
) -> None:
    path = _e1(tmp_path / "e1.xml", [("a", 0, 60, 5, 20.0), ("b", 0, 60, 5, 20.0)])
    with pytest.raises(ValueError, match="no aggregation interval"):
        bottleneck.detector_flow(path, ["a", "b"], warmup_s=60.0)


def test_lane_flows_are_each_loop_alone_and_average_to_the_set(tmp_path: Path) -> None:
    counts = {"down_0": (30, 12.0), "down_1": (90, 33.0), "up_0": (6, 3.0), "up_1": (88, 35.0)}
    rows = [(d, 0, 60, 999, 1.0) for d in counts]  # warm-up: ignored
    rows += [(d, 60, 120, n, v) for d, (n, v) in counts.items()]
    rows += [(d, 120, 180, n // 2, v) for d, (n, v) in counts.items()]
    path = _e1(tmp_path / "e1.xml", rows)
    lanes = bottleneck.lane_flows(path, warmup_s=60.0)
    for d, (n, v) in counts.items():
        assert lanes[bottleneck.lane_column(d, "flow")] == pytest.approx((n + n // 2) / 120 * 3600)
        assert lanes[bottleneck.lane_column(d, "speed")] == pytest.approx(v)
    down = bottleneck.detector_flow(path, bottleneck.DOWNSTREAM, warmup_s=60.0)
    per_lane = [lanes[bottleneck.lane_column(d, "flow")] for d in bottleneck.DOWNSTREAM]
    assert sum(per_lane) / len(per_lane) == pytest.approx(down.flow_veh_per_h_per_lane)


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"controller": "idc", "penetration": 0.5}, "controller"),
        ({"controller": "idc-6g", "penetration": 1.5}, "penetration"),
        ({"controller": "human", "penetration": 0.5}, "penetration"),
        ({"controller": "scdc", "penetration": 0.5, "warmup_s": 90.0}, "warmup_s"),
        ({"controller": "scdc", "penetration": 0.5, "warmup_s": 1200.0}, "warmup_s"),
        ({"controller": "scdc", "penetration": 0.5, "duration_s": -1.0}, "duration_s"),
    ],
)
def test_config_is_validated_before_the_run(kwargs: dict[str, object], parameter: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        bottleneck.BottleneckConfig(**kwargs)  # type: ignore[arg-type]
    assert info.value.parameter == parameter


def _flow(speed: float, vehicles: int = 10) -> bottleneck.DetectorFlow:
    return bottleneck.DetectorFlow(100.0, speed, vehicles, 0.1, 1)


@pytest.mark.parametrize(
    ("up", "ramp", "backlog", "ramp_backlog", "expected"),
    [
        # Free mainline and ramp: the merge passes everything that arrives.
        (30.0, 21.0, 50, 0, (False, False, False)),
        # Mainline queue with vehicles waiting: the merge is the active bottleneck.
        (12.0, 21.0, 50, 0, (True, False, True)),
        # A ramp queue alone (slow: 13.3 m/s is 60 % of its 22.22 m/s; its queue at its start;
        # nobody passed its loop, speed NaN) leaves the mainline free: a lower bound only.
        (30.0, 13.0, 50, 0, (False, True, False)),
        (30.0, 21.0, 50, 5, (False, True, False)),
        (30.0, math.nan, 50, 0, (False, True, False)),
        (12.0, math.nan, 50, 0, (True, True, True)),
        # A slow mainline but every vehicle inserted: demand did not exceed what the road took.
        (12.0, 13.0, 0, 0, (True, True, False)),
    ],
)
def test_queue_state_needs_a_mainline_queue_and_waiting_vehicles(
    up: float, ramp: float, backlog: int, ramp_backlog: int, expected: tuple[bool, ...]
) -> None:
    assert bottleneck.queue_state(_flow(up), _flow(ramp), backlog, ramp_backlog) == expected


def test_vtype_accel_reads_the_cav_vtype_and_names_the_file(tmp_path: Path) -> None:
    # Every vType of the bundled scenario accelerates at 2.6 m/s² (SUMO's Krauss default).
    root = ET.parse(bottleneck.VTYPES).getroot()
    assert {float(v.get("accel", "2.6")) for v in root.iter("vType")} == {2.6}
    assert bottleneck.vtype_accel() == 2.6
    other = tmp_path / "v.xml"
    other.write_text('<routes><vType id="cav" accel="1.5"/><vType id="x"/></routes>')
    assert bottleneck.vtype_accel(path=other) == 1.5
    with pytest.raises(ValueError, match=r"v\.xml: vType 'x' has no accel"):
        bottleneck.vtype_accel("x", other)
    with pytest.raises(ValueError, match="no vType 'truck'"):
        bottleneck.vtype_accel("truck", other)


def test_the_controllers_drive_and_brake_the_cav_vtype() -> None:
    # Every vType of the bundled scenario plans its braking at 4.5 m/s² (SUMO's default).
    root = ET.parse(bottleneck.VTYPES).getroot()
    assert {float(v.get("decel", "4.5")) for v in root.iter("vType")} == {4.5}
    assert bottleneck.vtype_decel() == 4.5
    # IDC plans its band with the vType's deceleration; SCDC and VCDC have no such parameter.
    assert bottleneck.controller_params("idc") == {"accel": 2.6, "decel": -4.5}
    assert bottleneck.controller_params("scdc") == {"accel": 2.6}
    assert bottleneck.controller_params("vcdc") == {"accel": 2.6}


def test_mix_routes_draws_the_connected_share() -> None:
    def dist(p: float, vtype: str) -> dict[str, float]:
        d = ET.fromstring(bottleneck.mix_routes(p, vtype)).find("vTypeDistribution")
        assert d is not None
        assert d.get("id") == bottleneck.TRAFFIC_DISTRIBUTION
        types = d.get("vTypes", "").split()
        probs = [float(x) for x in d.get("probabilities", "").split()]
        return dict(zip(types, probs, strict=True))

    assert dist(0.0, "cav") == {"human": 1.0}
    assert dist(0.25, "cav_cacc") == {"human": 0.75, "cav_cacc": 0.25}
    assert dist(1.0, "cav") == {"cav": 1.0}


def test_merge_scenario_loads_and_every_loop_writes(tmp_path: Path) -> None:
    cfg = bottleneck.BottleneckConfig("human", 0.0, seed=3, duration_s=180.0, warmup_s=60.0)
    s = bottleneck.run(cfg, tmp_path)
    root = ET.parse(tmp_path / bottleneck.DETECTOR_OUTPUT).getroot()
    ids = {iv.get("id") for iv in root.iter("interval")}
    assert ids == {*bottleneck.DOWNSTREAM, *bottleneck.UPSTREAM, "ramp_0"}
    for det in ids:
        ends = sorted(
            float(iv.get("end", "0")) for iv in root.iter("interval") if iv.get("id") == det
        )
        assert ends == [60.0, 120.0, 180.0]
    # Traffic reached the downstream loops within 3 minutes, and only humans were loaded.
    assert s["downstream_vehicles"] > 0
    assert s["flow_veh_per_h_per_lane"] > 0
    assert set(s["vehicles_by_vtype"]) == {"human"}
    assert s["contacts"] == 0


def test_tiny_sweep_writes_summary_and_aggregate_without_contact(tmp_path: Path) -> None:
    sweep = bottleneck.BottleneckSweep(
        penetrations=(0.0, 1.0), controllers=("idc-6g",), seeds=1, duration_s=240.0, warmup_s=120.0
    )
    specs = bottleneck.plan(sweep)
    assert [(s.controller, dict(s.overrides)["penetration"]) for s in specs] == [
        ("idc-6g", 1.0),
        ("human", 0.0),
    ]
    result = run_batch(specs, tmp_path)
    assert result.failures == []
    claims = bottleneck.analyse(tmp_path, specs)
    summary = pd.read_csv(tmp_path / "bottleneck" / "summary.csv")
    agg = pd.read_csv(tmp_path / "bottleneck" / "aggregate.csv")
    assert len(summary) == 2
    for col in ("controller", "penetration", "flow_veh_per_h_per_lane", "mean_speed_mps"):
        assert summary[col].notna().all(), col
    assert (summary["contacts"] == 0).all()
    cav = summary[summary["controller"] == "idc-6g"].iloc[0]
    assert cav["controlled_vehicles"] > 50
    assert list(agg["penetration"]) == [0.0, 1.0]
    assert set(agg["controller"]) == {"idc-6g"}
    for col in ("flow_veh_per_h_per_lane", "flow_std", "flow_min", "flow_max", "contacts"):
        assert col in agg.columns
    # Lane by lane: the downstream lanes' mean is the per-lane flow of the run.
    lanes = [bottleneck.lane_column(d, "flow") for d in bottleneck.DOWNSTREAM]
    assert summary[lanes].mean(axis=1).to_numpy() == pytest.approx(
        summary["flow_veh_per_h_per_lane"].to_numpy()
    )
    assert agg[lanes].notna().all().all()
    # Supply above capacity: vehicles still wait to be inserted in both runs, and the human-only
    # run has its queue upstream of the merge within 4 minutes (the discharge is measured).
    assert (summary["insertion_backlog"] > 0).all()
    assert bool(summary[summary["controller"] == "human"]["queued"].iloc[0])
    # The 0 % point is the human-only run itself.
    human = summary[summary["controller"] == "human"]["flow_veh_per_h_per_lane"].iloc[0]
    assert agg.loc[0, "flow_veh_per_h_per_lane"] == pytest.approx(human)
    assert (tmp_path / "bottleneck" / "bottleneck.png").stat().st_size > 0
    assert any(c["claim"].startswith("No contact") and c["verdict"] == "confirmed" for c in claims)


def test_vcdc_at_full_share_has_no_contact_in_the_ramp_queue(tmp_path: Path) -> None:
    # Before VCDC's braking constraint its ramp vehicles ran at 30-36 m/s into the queue at the
    # acceleration lane's end: 9 contact pairs in the first 90 s of this run (from 59.7 s on).
    cfg = bottleneck.BottleneckConfig("vcdc", 1.0, seed=0, duration_s=90.0, warmup_s=60.0)
    s = bottleneck.run(cfg, tmp_path)
    assert s["controlled_vehicles"] > 100
    assert s["control_errors"] == 0
    assert s["contacts"] == 0, s["contact_pairs"]


def test_consecutive_controlled_runs_in_one_process(tmp_path: Path) -> None:
    # A batch worker runs one task after another in the same process: the first run's step
    # listener must not be called by the second (libsumo keeps listeners over close()).
    for i in range(2):
        cfg = bottleneck.BottleneckConfig("scdc", 0.5, seed=i, duration_s=60.0, warmup_s=0.0)
        s = bottleneck.run(cfg, tmp_path / str(i))
        assert s["controlled_vehicles"] > 0
        assert s["control_errors"] == 0


def test_a_bottleneck_spec_with_another_runner_keeps_distinct_ids() -> None:
    a = RunSpec("x", "merge", "scdc", 0, (("penetration", 0.5),), "l", runner="bottleneck")
    b = RunSpec("x", "merge", "scdc", 0, (("penetration", 0.5),), "l")
    assert a.run_id != b.run_id
    with pytest.raises(ValueError, match="runner"):
        RunSpec("x", "merge", "scdc", 0, runner="nope")


def _write_summaries(
    out: Path,
    specs: list[RunSpec],
    flow: Callable[[RunSpec], float],
    queued: Callable[[RunSpec], bool],
) -> None:
    """Run summaries written by hand (no SUMO), with the given flow and queue state per run."""
    for s in specs:
        folder = run_dir(out, s)
        folder.mkdir(parents=True, exist_ok=True)
        row = {
            "controller": s.controller,
            "penetration": dict(s.overrides)["penetration"],
            "seed": s.seed,
            "flow_veh_per_h_per_lane": flow(s),
            "mean_speed_mps": 25.0,
            "queued": queued(s),
            "contacts": 0,
            "run_id": s.run_id,
        }
        (folder / f"{s.run_id}.summary.json").write_text(json.dumps(row))


def test_analyse_judges_with_the_flows_and_names_the_runs_without_a_queue(tmp_path: Path) -> None:
    # Summaries written by hand (no SUMO): the claim rows are computed from these flows, and a
    # run without a queue on an approach is named as a lower bound.
    sweep = bottleneck.BottleneckSweep(
        penetrations=(0.0, 1.0), controllers=("idc-6g", "scdc"), seeds=1
    )
    specs = bottleneck.plan(sweep)
    flows = {"human": 2000.0, "idc-6g": 4400.0, "scdc": 3000.0}
    _write_summaries(
        tmp_path, specs, lambda s: flows[s.controller], lambda s: s.controller != "scdc"
    )
    claims = {c["claim"]: c for c in bottleneck.analyse(tmp_path, specs)}
    three, ten, target, contact = claims.values()
    assert f"{4400 / 2000:.2f}×" in three["measured"]
    assert three["verdict"] == "not confirmed"  # 2.2× < about 3×
    assert f"{(4400 / 3000 - 1) * 100:+.0f} %" in ten["measured"]
    assert ten["verdict"] == "confirmed"
    assert "scdc 100% seed 0" in ten["measured"]
    assert "idc-6g 100%" not in ten["measured"]
    assert target["verdict"] == "confirmed"  # 2.2× and above SCDC
    # ... against a peer whose run had no queue: named as a lower bound in this row too.
    assert "scdc 100% seed 0" in target["measured"]
    assert contact["verdict"] == "confirmed"
    agg = pd.read_csv(tmp_path / "bottleneck" / "aggregate.csv")
    top = agg[agg["penetration"] == 1.0].set_index("controller")
    assert top.loc["idc-6g", "ratio_to_human_only"] == pytest.approx(4400 / 2000)
    assert not top.loc["scdc", "queued_in_every_run"]


def test_the_target_needs_every_seed_at_twice_its_own_human_only_flow(tmp_path: Path) -> None:
    # Two seeds: the mean is 2.05x the human-only flow, but seed 1 reaches only 1.9x of its
    # own human-only run, so the target is not confirmed; the row gives the per-seed range.
    sweep = bottleneck.BottleneckSweep(
        penetrations=(0.0, 1.0), controllers=("idc-6g", "scdc"), seeds=2
    )
    specs = bottleneck.plan(sweep)
    flows = {
        ("human", 0): 2000.0,
        ("human", 1): 2000.0,
        ("idc-6g", 0): 4400.0,
        ("idc-6g", 1): 3800.0,
        ("scdc", 0): 2500.0,
        ("scdc", 1): 2500.0,
    }
    _write_summaries(tmp_path, specs, lambda s: flows[(s.controller, s.seed)], lambda s: True)
    summary = bottleneck.summaries(tmp_path, specs)
    assert sorted(bottleneck.per_seed_ratios(summary, "idc-6g", 1.0)) == [1.9, 2.2]
    target = {c["claim"]: c for c in bottleneck.analyse(tmp_path, specs)}[
        "Bottleneck target: IDC on 6G at 100 % ≥ 2× human-only and above every peer"
    ]
    assert "= 2.05× human-only, per seed 1.90–2.20×" in target["measured"]
    assert target["verdict"] == "not confirmed"


def test_the_report_header_describes_the_bottleneck_sweep_that_ran(tmp_path: Path) -> None:
    # The bottleneck has its own seeds and run length (quick: 1 seed, 420 s, 180 s warm-up),
    # not the paper experiments' (quick: 2 seeds, 30 s runs).
    from safegap.experiments import ReproduceConfig, configuration_lines

    cfg = ReproduceConfig.make(tmp_path, quick=True, seeds=None)
    sweep = bottleneck.BottleneckSweep.for_reproduction(quick=True)
    (line,) = configuration_lines(cfg, ["bottleneck"])
    assert f"{sweep.seeds} seed per point" in line
    assert f"{sweep.duration_s:g} s runs with the first {sweep.warmup_s:g} s cut" in line
    assert "0/25/50/75/100 %" in line
    assert "IDC (6G mmWave)" in line
    assert "SUMO ACC" in line
    assert f"{cfg.duration_s:g} s runs" not in line
    assert f"{cfg.seeds} seeds" not in line
    paper, own = configuration_lines(cfg, ["stability", "bottleneck"])
    assert "stability" in paper
    assert f"{cfg.seeds} seeds per configuration" in paper
    assert own == line
    full = ReproduceConfig.make(tmp_path, quick=False, seeds=None)
    (line,) = configuration_lines(full, ["bottleneck"])
    assert "3 seeds per point, 1200 s runs with the first 600 s cut" in line


def test_seeds_given_on_the_command_line_reach_the_bottleneck_sweep(tmp_path: Path) -> None:
    """``--seeds N`` sets the bottleneck sweep's seed count too (it was silently ignored: the
    full sweep always ran 3), quick or full; without it each keeps its own default."""
    from safegap.experiments import ReproduceConfig, selected_plan

    for quick, default in ((True, 1), (False, 3)):
        for seeds, expected in ((None, default), (2, 2)):
            cfg = ReproduceConfig.make(tmp_path, quick=quick, seeds=seeds)
            specs = selected_plan(cfg, ["bottleneck"])["bottleneck"]
            assert {s.seed for s in specs} == set(range(expected)), (quick, seeds)
