"""Cooperative merging of the SUMO plugin (``yield_to_merging``) on an on-ramp this test writes
itself: a one-lane mainline of densely spaced cavs under IDC, a one-lane ramp of cavs onto an
acceleration lane that ends, one lane downstream. Without yielding the mainline cavs hold their
tight gaps and the ramp vehicles (SUMO's lane change asks for about the new follower's
headway) wait at the lane's end, some past the end of the run; with it they merge sooner, with
no contact."""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

import pytest

from safegap.sumo.netgen import build_net, write_config

DT = 0.1
DURATION_S = 120.0
#: After departure the cavs get this SUMO headway: what SUMO's lane-change check asks of them
#: as a new follower (the bottleneck's CAV_TAU_S); IDC keeps shorter gaps.
CAV_TAU_S = 0.6
RAMP_VEHICLES = 12


def _write_scenario(folder: Path) -> Path:

    # The acceleration lane acc_0 has no successor: its vehicles must change to acc_1.
    (folder / "m.con.xml").write_text(
        '<connections><connection from="main" to="acc" fromLane="0" toLane="1"/>'
        '<connection from="ramp" to="acc" fromLane="0" toLane="0"/>'
        '<connection from="acc" to="down" fromLane="1" toLane="0"/></connections>'
    )
    build_net(
        folder,
        "m",
        connections=True,
        nodes={"a": (0, 0), "b": (600, 0), "r": (300, -150), "c": (900, 0), "d": (1500, 0)},
        edges=[
            ("main", "a", "b", 1, 30),
            ("ramp", "r", "b", 1, 20),
            ("acc", "b", "c", 2, 30),
            ("down", "c", "d", 1, 30),
        ],
    )
    (folder / "m.rou.xml").write_text(
        f"""<routes>
  <vType id="human" length="5" minGap="2.5" accel="2.6" decel="4.5" emergencyDecel="6"
         sigma="0"/>
  <vType id="cav" length="5" minGap="2" accel="2.6" decel="4.5" emergencyDecel="6" sigma="0"
         tau="0.25"/>
  <route id="mainline" edges="main acc down"/>
  <route id="onramp" edges="ramp acc down"/>
  <flow id="cav" type="cav" route="mainline" begin="0" end="80" vehsPerHour="6500"
        departSpeed="max" departLane="0"/>
  <flow id="ramp" type="cav" route="onramp" begin="5" number="{RAMP_VEHICLES}"
        period="4" departSpeed="max"/>
</routes>
"""
    )
    return write_config(folder, "m", DT)


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_scenario(tmp_path_factory.mktemp("merge"))


def _run(cfg: Path, yield_to_merging: bool, sumo_headway: bool = False) -> dict[str, Any]:
    import libsumo

    from safegap.sumo import PlatoonControl
    from safegap.sumo.plugin import sumo_command

    libsumo.start(sumo_command(cfg, extra=["--no-warnings", "true", "--time-to-teleport", "-1"]))
    listener = None
    try:
        control = PlatoonControl(
            libsumo,
            vtypes=["cav"],
            controller="idc",
            # The vehicles' own acceleration (vType accel), as at the bottleneck: at IDC's
            # comfort default of 1 m/s² a ramp vehicle cannot reach the mainline's speed on
            # the acceleration lane.
            params={"accel": 2.6},
            network="mmwave",
            delay_samples=2000,
            yield_to_merging=yield_to_merging,
            sumo_headway=sumo_headway,
        )
        listener = libsumo.addStepListener(control)
        contacts: set[tuple[str, str]] = set()
        # Per ramp vehicle: when it reached the acceleration lane, and when it left it.
        entered: dict[str, float] = {}
        merged: dict[str, float] = {}
        # Per ramp vehicle: its speed and position on the acceleration lane in its last step
        # there (the lane change happens in the step after).
        last_on_lane: dict[str, tuple[float, float]] = {}
        merge_speeds: dict[str, float] = {}
        while libsumo.simulation.getTime() < DURATION_S:
            libsumo.simulationStep()
            now = libsumo.simulation.getTime()
            for v in libsumo.simulation.getDepartedIDList():
                if libsumo.vehicle.getTypeID(v) == "cav" and not sumo_headway:
                    libsumo.vehicle.setTau(v, CAV_TAU_S)
            for v in libsumo.vehicle.getIDList():
                if v.startswith("ramp.") and v not in merged:
                    lane = libsumo.vehicle.getLaneID(v)
                    if lane == "acc_0":
                        entered.setdefault(v, now)
                        last_on_lane[v] = (
                            libsumo.vehicle.getSpeed(v),
                            libsumo.vehicle.getLanePosition(v),
                        )
                    elif v in entered and lane != "acc_0":
                        merged[v] = now
                        merge_speeds[v] = last_on_lane[v][0]
            contacts.update((c.collider, c.victim) for c in libsumo.simulation.getCollisions())
        result = control.result()
        taus = {v: libsumo.vehicle.getTau(v) for v in libsumo.vehicle.getIDList()}
    finally:
        if listener is not None:
            libsumo.removeStepListener(listener)
        libsumo.close()
    waits = {v: merged.get(v, DURATION_S) - t for v, t in entered.items()}
    return {
        "result": result,
        "contacts": contacts,
        "entered": entered,
        "merged": set(merged),
        "waits": waits,
        "taus": taus,
        "merge_speeds": merge_speeds,
    }


@pytest.fixture(scope="module")
def runs(scenario: Path) -> dict[bool, dict[str, Any]]:
    return {y: _run(scenario, y) for y in (False, True)}


def test_the_merge_lane_is_found(runs: dict[bool, dict[str, Any]]) -> None:
    assert runs[True]["result"].summary["merge_lanes"] == ["acc_0"]
    assert runs[False]["result"].summary["merge_lanes"] == []


def test_yielding_lets_the_ramp_in_sooner_and_every_ramp_vehicle_merges(
    runs: dict[bool, dict[str, Any]],
) -> None:
    held, yielding = runs[False], runs[True]
    assert len(yielding["waits"]) == RAMP_VEHICLES
    # With yielding every ramp vehicle that reached the acceleration lane a minute before the
    # end has merged; without, some of them still wait.
    early = {v for v, t in yielding["entered"].items() if t < DURATION_S - 60.0}
    assert len(early) >= RAMP_VEHICLES // 2
    assert early <= yielding["merged"]
    assert max(yielding["waits"].values()) < 60.0, yielding["waits"]
    assert max(held["waits"].values()) > 60.0, held["waits"]
    # The typical wait is far shorter (measured: median 12 s against 63 s).
    assert statistics.median(yielding["waits"].values()) < 0.5 * statistics.median(
        held["waits"].values()
    )
    assert yielding["result"].summary["merge_yield_steps"] > 0
    assert held["result"].summary["merge_yield_steps"] == 0


def test_the_zipper_merges_every_ramp_vehicle_and_at_speed(
    runs: dict[bool, dict[str, Any]],
) -> None:
    held, zipper = runs[False], runs[True]
    # Every ramp vehicle that reached the acceleration lane left it by changing lanes.
    assert zipper["merged"] == set(zipper["entered"])
    # At speed rather than from a stop at the lane's end (measured: median 15.0 m/s with the
    # zipper; 8.9 m/s before controlled vehicles kept to the speed limit, when they left the
    # 20 m/s ramp at up to IDC's 36 m/s, and 1.3 m/s with the earlier yielder for the first
    # vehicle in line only).
    speeds = zipper["merge_speeds"]
    assert statistics.median(speeds.values()) > 5.0, speeds
    # Without yielding most never merge within the run (measured: 3 of 12; the few that find
    # a gap take it at speed).
    assert len(held["merged"]) < len(held["entered"]) / 2, held["merge_speeds"]


def test_yielding_has_no_contact(runs: dict[bool, dict[str, Any]]) -> None:
    for run in runs.values():
        assert run["contacts"] == set()
        assert run["result"].summary["collisions"] == 0
        assert run["result"].summary["error_count"] == 0, run["result"].summary["errors"]
        t = run["result"].table
        commanded = t[t["mode"] != "free"]
        gaps = commanded["gap"].to_numpy(dtype=float)
        assert (gaps[gaps == gaps] > 0).all()


def test_sumo_headway_gives_each_commanded_vehicle_the_headway_of_its_safe_distance(
    scenario: Path,
) -> None:
    run = _run(scenario, True, sumo_headway=True)
    t = run["result"].table
    last = t[t["time_s"] == t["time_s"].max()]
    commanded = last[last["mode"] != "free"]
    assert len(commanded) >= 5
    for v, d in zip(commanded["vehicle"], commanded["delay_bound_s"], strict=True):
        # Reported when it moves by more than 5 %: within that of D + 2 dt.
        assert run["taus"][v] == pytest.approx(d + 2 * DT, rel=0.06), v
    # The ramp still gets in, with no contact.
    assert run["contacts"] == set()
    assert len(run["merged"]) >= RAMP_VEHICLES // 2


def test_no_lane_change_while_the_rear_is_behind_the_merge_lane_start() -> None:
    """The hold of ``yield_to_merging`` on a stand-in for TraCI: a controlled vehicle whose
    front is less than its length into the merge lane gets lane-change mode 0, and its own mode
    back once it is wholly on the lane or gone from it; a human driver is never touched."""
    from types import SimpleNamespace

    from safegap.sumo.plugin import KEEP_LANE_MODE, PlatoonControl

    modes = {"cav.0": 1621, "cav.1": 512, "human.0": 1621}
    calls: list[tuple[str, int]] = []

    def set_mode(v: str, mode: int) -> None:
        calls.append((v, mode))
        modes[v] = mode

    control = object.__new__(PlatoonControl)
    on_lanes: dict[str, list[str]] = {}
    positions = {"cav.2": 95.0, "cav.3": 60.0}
    control.traci = SimpleNamespace(
        vehicle=SimpleNamespace(
            getLaneChangeMode=modes.__getitem__,
            setLaneChangeMode=set_mode,
            getLanePosition=positions.__getitem__,
            getSpeed=lambda v: 20.0,
        ),
        lane=SimpleNamespace(getLastStepVehicleIDs=lambda ln: on_lanes.get(ln, [])),
        TraCIException=RuntimeError,
    )
    control.session = {"cav.0", "cav.1"}
    control._lc_held = {}
    control._merge_feeders = {}
    # (front, speed, length, minGap, tau, decel): cav.0 3 m in, cav.1 40 m in, human 1 m in.
    rows = [(3.0, 2.0, 5.0, 2.0, 0.3, 4.5), (40.0, 9.0, 5.0, 2.0, 0.3, 4.5)]
    rows.append((1.0, 1.0, 5.0, 2.5, 1.0, 4.5))
    holding: set[str] = set()
    control._hold_lane_changes("acc_0", ["cav.0", "cav.1", "human.0"], rows, holding)
    control._release_lane_changes(holding)
    assert calls == [("cav.0", KEEP_LANE_MODE)]
    # Held again next step: nothing new is sent.
    holding = set()
    control._hold_lane_changes("acc_0", ["cav.0"], rows[:1], holding)
    control._release_lane_changes(holding)
    assert calls == [("cav.0", KEEP_LANE_MODE)]
    # Wholly on the lane: its own mode again.
    holding = set()
    control._hold_lane_changes("acc_0", ["cav.0"], [(6.0, *rows[0][1:])], holding)
    control._release_lane_changes(holding)
    assert calls[-1] == ("cav.0", 1621)
    assert modes == {"cav.0": 1621, "cav.1": 512, "human.0": 1621}
    # Held, then gone from the lane (changed or arrived): given back, once.
    holding = set()
    control._hold_lane_changes("acc_0", ["cav.1"], [(2.0, *rows[1][1:])], holding)
    control._release_lane_changes(set())
    assert calls[-2:] == [("cav.1", KEEP_LANE_MODE), ("cav.1", 512)]
    assert control._lc_held == {}
    # About to enter: on the junction lane into it, or within one step of the end of the lane
    # that leads to it (100 m long, junction lane 3 m: 5 m away at 20 m/s and dt 0.1 s is
    # within 2 + 3 m; 40 m away is not).
    control.dt = 0.1
    control._merge_feeders = {"acc_0": [("ramp_0", 100.0, ":j_0", 3.0)]}
    control.session = {"cav.0", "cav.1", "cav.2", "cav.3"}
    modes.update({"cav.2": 1621, "cav.3": 1621})
    on_lanes.update({":j_0": ["cav.0", "human.0"], "ramp_0": ["cav.2", "cav.3"]})
    holding = set()
    control._hold_lane_changes("acc_0", [], [], holding)
    assert holding == {"cav.0", "cav.2"}
    assert modes["cav.0"] == modes["cav.2"] == KEEP_LANE_MODE
    assert modes["cav.3"] == 1621
