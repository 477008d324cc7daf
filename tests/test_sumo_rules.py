"""Controlled vehicles keep SUMO's rules at junctions and stops, on a scenario this test writes
itself: an east-west road through a signalised crossing ``C`` (a north-south road crosses it)
and then a priority junction ``P`` where a minor road joins from the south; human drivers and
cavs on every road, every cav under IDC. SUMO's junction model (signals, right of way, foes
inside the junction) drives a controlled vehicle near and inside such a junction (mode
``junction``), IDC everywhere else: zero contact, junctions included, no cav enters the crossing
on red, and IDC still commands the cavs between the junctions. Without the hand-over (a
``PlatoonControl`` that never sees the junctions) the same scenario has red-light entries or
contact (checked, so the test has power). Two cavs have a stop: one in its route, one added by
the loop after it departed; SUMO stops each at its stop (mode ``stop``). Once through libsumo
and once through TraCI with ``sumo``. A second scenario has a lane drop (three lanes to two)
and then an exit that only the right lane leads to: a cav near the end of a lane that does not
lead where its route goes is SUMO's to change lanes or stop (mode ``lane_end``), so none runs
into the lane's end at speed, where SUMO stops it at once and its follower hits it (measured:
six contact pairs without the hand-over, checked below)."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import pytest

from safegap.sumo.netgen import build_net, write_config

DT = 0.1
DURATION_S = 240.0
#: (vehicle, edge, end position of its stop, m): "bus" has it in the route file, "late" gets it
#: from the loop at LATE_STOP_AT_S.
STOPS = (("bus", "CP", 150.0), ("late", "PE", 400.0))
LATE_STOP_AT_S = 5.0


def _write_scenario(folder: Path) -> Path:
    build_net(
        folder,
        "j",
        nodes={
            "W": (-600, 0),
            "C": (0, 0),
            "P": (300, 0),
            "E": (900, 0),
            "S": (0, -500),
            "N": (0, 500),
            "Q": (300, -400),
        },
        node_types={"C": "traffic_light", "P": "priority"},
        edges=[
            ("WC", "W", "C", 1, 16.0),
            ("CP", "C", "P", 1, 16.0),
            ("PE", "P", "E", 1, 16.0),
            ("SC", "S", "C", 1, 16.0),
            ("CN", "C", "N", 1, 16.0),
            ("QP", "Q", "P", 1, 13.0),
        ],
    )
    (folder / "j.rou.xml").write_text(
        """<routes>
  <vType id="human" length="5" minGap="2.5" decel="4.5" emergencyDecel="6" sigma="0.5"/>
  <vType id="cav" length="5" minGap="2" accel="2.6" decel="4.5" emergencyDecel="6" sigma="0"/>
  <vTypeDistribution id="mix" vTypes="human cav" probabilities="0.4 0.6"/>
  <route id="east" edges="WC CP PE"/>
  <route id="north" edges="SC CN"/>
  <route id="minor" edges="QP PE"/>
  <flow id="e" type="mix" route="east" begin="0" end="200" vehsPerHour="900"
        departSpeed="max"/>
  <flow id="n" type="mix" route="north" begin="0" end="200" vehsPerHour="700"
        departSpeed="max"/>
  <flow id="m" type="mix" route="minor" begin="0" end="200" vehsPerHour="500"
        departSpeed="max"/>
  <vehicle id="late" type="cav" route="east" depart="0" departSpeed="max"/>
  <vehicle id="bus" type="cav" route="east" depart="20" departSpeed="max">
    <stop lane="CP_0" endPos="150" duration="10"/>
  </vehicle>
</routes>
"""
    )
    return write_config(folder, "j", DT)


def _run(module: str, folder: Path, junctions: bool) -> dict[str, Any]:
    """One run: the control's summary, the contacts SUMO reports (any pair, at junctions too),
    the cavs that entered the crossing ``C`` while their signal was red and, per vehicle of
    :data:`STOPS`, the (edge, position) at which it stood at a stop."""
    from safegap.sumo import PlatoonControl
    from safegap.sumo.plugin import sumo_command

    traci = importlib.import_module(module)
    traci.start(sumo_command(_write_scenario(folder), seed=3, extra=["--no-warnings", "true"]))
    listener = None
    contacts: set[tuple[str, str]] = set()
    red_entries: list[tuple[float, str]] = []
    stood: dict[str, set[tuple[str, float]]] = {v: set() for v, _, _ in STOPS}
    try:
        # Coloured by mode (sumo-gui's view, here without one): every mode has its colour.
        control = PlatoonControl(
            traci, vtypes=["cav"], controller="idc", network="mmwave", colour_by_mode=True
        )
        if not junctions:
            # As before the hand-over: no lane leads into a controlled junction (the core's
            # step finds the junctions ahead from the lanes it watches).
            control._to_stop_line, control._junction_inside = {}, set()
            tc = traci.constants
            control.session.watch_road(
                inside=[],
                to_stop_line={},
                lane_ends=control._lane_ends,
                lane=tc.VAR_LANE_ID,
                lane_position=tc.VAR_LANEPOSITION,
            )
        listener = traci.addStepListener(control)
        vehicle = traci.vehicle
        signal: dict[str, str] = {}
        while traci.simulation.getTime() < DURATION_S - 1e-9:
            traci.simulationStep()
            now = traci.simulation.getTime()
            if abs(now - LATE_STOP_AT_S) < DT / 2:
                vehicle.setStop("late", "PE", pos=400.0, duration=5.0)
            for v in stood:
                if v in vehicle.getIDList() and vehicle.isStopped(v):
                    stood[v].add((vehicle.getRoadID(v), round(vehicle.getLanePosition(v), 1)))
            contacts.update((c.collider, c.victim) for c in traci.simulation.getCollisions())
            for v in vehicle.getIDList():
                if vehicle.getTypeID(v) != "cav":
                    continue
                lane = vehicle.getLaneID(v)
                if lane.startswith(":C_") and signal.get(v) == "r":
                    red_entries.append((now, v))
                nxt = vehicle.getNextTLS(v)
                signal[v] = "" if lane.startswith(":") or not nxt else nxt[0][3].lower()
        summary = control.summary()
    finally:
        if listener is not None:
            traci.removeStepListener(listener)
        traci.close()
    return {
        "summary": summary,
        "contacts": contacts,
        "red_entries": red_entries,
        "stood": stood,
    }


@pytest.fixture(scope="module", params=["libsumo", "traci"])
def handed_over(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    return _run(request.param, tmp_path_factory.mktemp("junction"), junctions=True)


def test_controlled_vehicles_keep_the_junctions_rules(handed_over) -> None:
    s = handed_over["summary"]
    # The crossing's two approaches (signalised) and the minor road into P; not the major
    # road into P.
    assert s["junction_lanes"] == 3
    assert not handed_over["contacts"], handed_over["contacts"]
    assert s["collisions"] == 0
    assert not handed_over["red_entries"], handed_over["red_entries"]
    assert s["error_count"] == 0, s["errors"]


def test_idc_still_drives_between_the_junctions(handed_over) -> None:
    shares = handed_over["summary"]["mode_share"]
    assert shares.get("junction", 0.0) > 0.05, shares
    assert shares.get("sensor", 0.0) + shares.get("cooperative", 0.0) > 0.2, shares


def test_without_the_hand_over_cavs_run_red_lights(tmp_path: Path) -> None:
    # The same scenario with the junctions hidden from the control: the speed commands
    # override SUMO's junction model, so the test above has power.
    bare = _run("libsumo", tmp_path, junctions=False)
    assert bare["red_entries"] or bare["contacts"], "no violation without the hand-over"


def test_controlled_vehicles_stop_at_their_stops(handed_over) -> None:
    for v, edge, pos in STOPS:
        stood = handed_over["stood"][v]
        assert stood, f"{v} never stood at a stop"
        assert {e for e, _ in stood} == {edge}, stood
        assert all(abs(x - pos) < 1.0 for _, x in stood), stood
    assert handed_over["summary"]["handover_steps"]["stop"] > 0


def test_the_command_counts_contact_in_junctions_and_leaves_options_to_the_user() -> None:
    from safegap.sumo.plugin import sumo_command

    default = sumo_command("x.sumocfg", seed=4)
    assert default[default.index("--collision.check-junctions") + 1] == "true"
    assert default[default.index("--seed") + 1] == "4"
    # An option the caller gives is the caller's (SUMO refuses one set twice).
    mine = sumo_command(
        "x.sumocfg", seed=4, gui=True, extra=["--collision.check-junctions", "false", "--start"]
    )
    assert mine.count("--collision.check-junctions") == 1
    assert mine[mine.index("--collision.check-junctions") + 1] == "false"
    assert mine.count("--start") == 1
    assert "--quit-on-end" in mine
    assert mine[:3] == ["sumo-gui", "-c", "x.sumocfg"]
    # SUMO's other names of the same options count too.
    other = sumo_command("x.sumocfg", gui=True, extra=["--srand", "3", "-Q", "--no-duration-log"])
    assert "--seed" not in other
    assert "--quit-on-end" not in other
    assert "--duration-log.disable" not in other


def _run_lanes(folder: Path, lane_ends: bool) -> dict[str, Any]:
    """The lane-drop and diverge scenario: contacts, arrivals by route, vehicles left."""
    import libsumo

    folder.mkdir(parents=True)
    from safegap.sumo import PlatoonControl
    from safegap.sumo.plugin import sumo_command

    build_net(
        folder,
        "d",
        nodes={"a": (0, 0), "b": (1500, 0), "c": (2500, 0), "d": (4000, 0), "x": (3000, -300)},
        edges=[
            ("e1", "a", "b", 3, 30.0),
            ("e2", "b", "c", 2, 30.0),
            ("e3", "c", "d", 2, 30.0),
            ("ex", "c", "x", 1, 20.0),
        ],
    )
    (folder / "d.rou.xml").write_text(
        """<routes>
  <vType id="human" length="5" minGap="2.5" decel="4.5" emergencyDecel="6" sigma="0.5"/>
  <vType id="cav" length="5" minGap="2" accel="2.6" decel="4.5" emergencyDecel="6" sigma="0"/>
  <vTypeDistribution id="mix" vTypes="human cav" probabilities="0.3 0.7"/>
  <route id="main" edges="e1 e2 e3"/>
  <route id="exit" edges="e1 e2 ex"/>
  <flow id="m" type="mix" route="main" begin="0" end="300" vehsPerHour="2500"
        departLane="random" departSpeed="max"/>
  <flow id="x" type="mix" route="exit" begin="0" end="300" vehsPerHour="1200"
        departLane="random" departSpeed="max"/>
</routes>
"""
    )
    cfg = write_config(folder, "d", DT)
    libsumo.start(sumo_command(cfg, extra=["--no-warnings", "true", "--time-to-teleport", "-1"]))
    listener = None
    contacts: set[tuple[str, str]] = set()
    arrived = {"m": 0, "x": 0}
    try:
        control = PlatoonControl(
            libsumo, vtypes=["cav"], controller="idc", network="mmwave", colour_by_mode=True
        )
        if not lane_ends:
            # No lane end watched (the core's step finds them from the lanes it watches).
            control._lane_ends = {}
            tc = libsumo.constants
            control.session.watch_road(
                inside=sorted(control._junction_inside),
                to_stop_line=control._to_stop_line,
                lane_ends={},
                lane=tc.VAR_LANE_ID,
                lane_position=tc.VAR_LANEPOSITION,
            )
        listener = libsumo.addStepListener(control)
        while libsumo.simulation.getTime() < 480.0 - 1e-9:
            libsumo.simulationStep()
            contacts.update((c.collider, c.victim) for c in libsumo.simulation.getCollisions())
            for v in libsumo.simulation.getArrivedIDList():
                arrived[v.split(".")[0]] += 1
        left = len(libsumo.vehicle.getIDList())
        summary = control.summary()
    finally:
        if listener is not None:
            libsumo.removeStepListener(listener)
        libsumo.close()
    return {"summary": summary, "contacts": contacts, "arrived": arrived, "left": left}


def test_a_vehicle_on_a_lane_that_does_not_lead_its_way_is_sumos_near_its_end(
    tmp_path: Path,
) -> None:
    run = _run_lanes(tmp_path / "with", lane_ends=True)
    s = run["summary"]
    # The dropped lane of e1 and the lane of e2 that leads to e3 only.
    assert s["lane_end_lanes"] == 2
    assert s["handover_steps"]["lane_end"] > 0
    assert not run["contacts"], run["contacts"]
    assert run["left"] == 0, "every vehicle reached the end of its route"
    assert run["arrived"]["x"] > 50, run["arrived"]
    assert run["arrived"]["m"] > 100, run["arrived"]
    bare = _run_lanes(tmp_path / "without", lane_ends=False)
    assert bare["contacts"], "no contact without the hand-over: the test has no power"


def test_a_major_road_across_a_zebra_crossing_leads_into_a_controlled_junction(
    tmp_path: Path,
) -> None:
    # A priority crossing with sidewalks and zebra crossings: the east-west road has the
    # right of way over the side road (its links are major, "M"), but not over pedestrians on
    # the crossings, so its lanes lead into a controlled junction too; the walkways are none.
    import libsumo

    from safegap.sumo.plugin import junction_lanes

    net = build_net(
        tmp_path,
        "z",
        nodes={"W": (-300, 0), "C": (0, 0), "E": (300, 0), "S": (0, -300), "N": (0, 300)},
        node_types={"C": "priority"},
        edges=[
            ("WC", "W", "C", 1, 13.0),
            ("CE", "C", "E", 1, 13.0),
            ("SC", "S", "C", 1, 10.0),
            ("CN", "C", "N", 1, 10.0),
        ],
        options=["--sidewalks.guess", "true", "--crossings.guess", "true"],
    )
    libsumo.start(["sumo", "-n", str(net), "--no-step-log", "true", "--no-warnings", "true"])
    try:
        approach, inside = junction_lanes(libsumo)
        lanes = {f"WC_{k}" for k in range(libsumo.edge.getLaneNumber("WC"))}
        drive = {lane for lane in lanes if set(libsumo.lane.getAllowed(lane)) != {"pedestrian"}}
        major = [
            link[5]
            for lane in drive
            for link in libsumo.lane.getLinks(lane)
            if link[0].startswith("CE_")
        ]
        assert major, "the road goes on east"
        assert set(major) == {"M"}, major
        assert drive <= set(approach), (drive, approach)
        assert not (lanes - drive) & set(approach), "a walkway is never an approach"
        assert inside
    finally:
        libsumo.close()


def test_every_mode_has_a_colour() -> None:
    from safegap import _core
    from safegap.sumo.plugin import MODE_COLOURS

    assert set(MODE_COLOURS) == set(_core.TrafficSession.MODES)


def test_the_lanes_before_a_short_lane_into_a_junction_are_watched(tmp_path: Path) -> None:
    # A signal 15 m after a node (OSM networks split edges at every node): a vehicle must be
    # handed to SUMO on the lane before, within its braking distance of the stop line.
    import libsumo

    from safegap.sumo.plugin import STOP_LINE_LOOKBACK_M, junction_lanes, stop_line_distances

    net = build_net(
        tmp_path,
        "s",
        nodes={"A": (-600, 0), "B": (-15, 0), "C": (0, 0), "D": (400, 0), "S": (0, -300)},
        node_types={"B": "priority", "C": "traffic_light"},
        edges=[
            ("AB", "A", "B", 1, 14.0),
            ("BC", "B", "C", 1, 14.0),
            ("CD", "C", "D", 1, 14.0),
            ("SC", "S", "C", 1, 14.0),
        ],
    )
    libsumo.start(["sumo", "-n", str(net), "--no-step-log", "true", "--no-warnings", "true"])
    try:
        approach, _ = junction_lanes(libsumo)
        assert "BC_0" in approach
        assert "AB_0" not in approach, "AB leads into an uncontrolled node"
        distances = stop_line_distances(libsumo, approach)
        length, beyond = distances["AB_0"]
        assert length == pytest.approx(libsumo.lane.getLength("AB_0"))
        # Its end is the short lane (and the junction lane between) before the stop line.
        assert libsumo.lane.getLength("BC_0") <= beyond < 30.0
        assert distances["BC_0"][1] == 0.0
        # Nothing is watched beyond the look-back.
        assert all(b < STOP_LINE_LOOKBACK_M for _, b in distances.values())
    finally:
        libsumo.close()
