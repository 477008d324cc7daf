"""The SUMO plugin (PlatoonControl) in mixed traffic on a scenario this test writes itself:
two lanes, three edges, human drivers and cavs, a forced cut-in into a platoon, vehicles that
enter (some right behind another), one removed mid-run, all leaving at the end."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from safegap.errors import InvalidParameterError
from safegap.sumo.netgen import build_net, write_config

DT = 0.1
REMOVE_AT_S = 8.0
DURATION_S = 40.0
#: The cut-in: h_cut drives beside the gap between platoon members p1 and p2.
PLATOON = ("p0", "p1", "p2", "p3")
PLATOON_FRONTS_M = (120.0, 105.0, 90.0, 75.0)
#: SUMO's own default seed (the random departure lanes of the human flow depend on it).
SUMO_SEED = 23423


def _write_scenario(folder: Path) -> Path:

    build_net(
        folder,
        "n",
        nodes={"a": (0, 0), "b": (250, 0), "c": (500, 0), "d": (750, 0)},
        edges=[("e0", "a", "b", 2, 20), ("e1", "b", "c", 2, 20), ("e2", "c", "d", 2, 20)],
    )
    platoon = "\n".join(
        f'<vehicle id="{v}" type="cav" route="r" depart="0" departLane="0" '
        f'departPos="{x}" departSpeed="20" insertionChecks="none"/>'
        for v, x in zip(PLATOON, PLATOON_FRONTS_M, strict=True)
    )
    (folder / "n.rou.xml").write_text(
        f"""<routes>
  <vType id="human" length="5" minGap="2.5" accel="2" decel="4.5" emergencyDecel="6" sigma="0"
         maxSpeed="30" speedFactor="1"/>
  <vType id="human_lane1" length="5" minGap="2.5" accel="2" decel="4.5" emergencyDecel="6"
         sigma="0" maxSpeed="30" speedFactor="1.3" lcKeepRight="0" lcSpeedGain="0"
         lcCooperative="0"/>
  <vType id="cav" length="5" minGap="2" accel="1" decel="2" emergencyDecel="6" sigma="0"
         maxSpeed="36"/>
  <route id="r" edges="e0 e1 e2"/>
  {platoon}
  <vehicle id="h_cut" type="human_lane1" route="r" depart="0" departLane="1" departPos="40"
           departSpeed="20" insertionChecks="none"/>
  <flow id="cavflow" type="cav" route="r" begin="1" end="20" vehsPerHour="1800" departLane="0"
        departSpeed="max"/>
  <flow id="humflow" type="human" route="r" begin="0" end="20" vehsPerHour="900"
        departLane="random" departSpeed="max"/>
</routes>
"""
    )
    return write_config(folder, "n", DT)


def _command(cfg: Path) -> list[str]:
    """The plugin's own SUMO command (contact-only collisions, counted), without warnings, with
    the seed the cut-in timing was laid out for."""
    from safegap.sumo.plugin import sumo_command

    return sumo_command(cfg, seed=SUMO_SEED, extra=["--no-warnings", "true"])


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_scenario(tmp_path_factory.mktemp("plugin"))


def _gap_beside(api: Any) -> str | None:
    """The platoon member behind a gap (lane 0) that h_cut (lane 1) is beside, with >= 0.5 m
    on either side, or None."""
    v = api.vehicle
    present = set(v.getIDList())
    if "h_cut" not in present:
        return None
    front = v.getLanePosition("h_cut")
    rear = front - v.getLength("h_cut")
    for a, b in itertools.pairwise(PLATOON):
        if not {a, b} <= present or not v.getRoadID("h_cut") == v.getRoadID(a) == v.getRoadID(b):
            continue
        if front <= v.getLanePosition(a) - v.getLength(a) - 0.5 and rear >= (
            v.getLanePosition(b) + 0.5
        ):
            return b
    return None


def _run(
    api: Any, cfg: Path, *, user_subscribes: tuple[int, ...] = (), **control_options: Any
) -> dict[str, Any]:
    """The scenario under IDC in the user's loop with ``api`` (libsumo or traci): h_cut overtakes
    the platoon on lane 1 and is forced into the first gap it is beside, p3 is removed at
    REMOVE_AT_S; SUMO's collisions are counted every step. ``user_subscribes``: variables the
    user's own loop subscribes every other vehicle to as it departs (for its own use)."""
    from safegap.sumo import PlatoonControl

    api.start(_command(cfg))
    listener_id = None
    try:
        api.simulationStep()  # the platoon departs at t = 0
        control = PlatoonControl(
            api,
            vtypes=["cav"],
            controller="idc",
            delay_samples=2000,
            keep_lane=True,
            **control_options,
        )
        listener = api.addStepListener(control)
        contacts: list[tuple[str, str]] = []
        cut_at = 0.0
        removed = False
        cut: str | None = None
        mine: set[str] = set()
        # Overtakes the platoon from behind on lane 1, 4-5 m/s faster than the platoon (whose
        # gaps are IDC's, a few vehicle lengths at 20 m/s).
        api.vehicle.setSpeed("h_cut", 25.0)
        while api.simulation.getMinExpectedNumber() > 0 and api.simulation.getTime() < DURATION_S:
            now = api.simulation.getTime()
            behind = None if cut else _gap_beside(api)
            if behind is not None:
                # Forced: no regard for the platoon's gap (lane-change mode 0).
                api.vehicle.setSpeed("h_cut", -1)
                api.vehicle.setLaneChangeMode("h_cut", 0)
                api.vehicle.changeLane("h_cut", 0, 5.0)
                cut = behind
                cut_at = now
            if not removed and now >= REMOVE_AT_S and "p3" in api.vehicle.getIDList():
                control.remove_vehicle("p3")
                removed = True
            api.simulationStep()
            contacts.extend((c.collider, c.victim) for c in api.simulation.getCollisions())
            if user_subscribes:
                for v in api.vehicle.getIDList():
                    if v not in mine and api.vehicle.getTypeID(v) != "cav":
                        api.vehicle.subscribe(v, user_subscribes)
                        mine.add(v)
        result = control.result()
        # libsumo keeps step listeners across sessions: another run would call this one.
        api.removeStepListener(listener)
    finally:
        if listener_id is not None:
            api.removeStepListener(listener_id)
        api.close()
    return {
        "result": result,
        "contacts": contacts,
        "removed": removed,
        "cut": cut,
        "cut_at": cut_at if cut else None,
    }


@pytest.fixture(scope="module")
def local(scenario: Path) -> dict[str, Any]:
    import libsumo

    return _run(libsumo, scenario)


def _check_run(run: dict[str, Any]) -> pd.DataFrame:
    result = run["result"]
    t = result.table
    s = result.summary
    assert run["removed"]
    assert run["cut"]
    assert "p3" in s["vanished"]
    # Zero contact (gap <= 0) anywhere, controlled or not.
    assert run["contacts"] == []
    assert s["collisions"] == 0
    assert s["error_count"] == 0, s["errors"]
    # Vehicles entered during the run and were taken under control.
    flow = {v for v in t["vehicle"].unique() if str(v).startswith("cavflow")}
    assert len(flow) >= 5
    assert s["controlled_vehicles"] == len(set(t["vehicle"].unique()))
    # The controlled gaps stayed positive.
    commanded = t[t["mode"] != "free"]
    assert (commanded["gap"].dropna() > 0).all()
    return t


def test_local_run_has_no_contact_and_takes_in_entering_vehicles(local: dict[str, Any]) -> None:
    _check_run(local)


def test_every_controlled_vehicle_drives_the_commanded_speed(local: dict[str, Any]) -> None:
    t = local["result"].table.sort_values(["vehicle", "step"])
    commanded = t["mode"] != "free"
    assert commanded.mean() > 0.3
    assert np.isfinite(t.loc[commanded, "commanded_speed_mps"]).all()
    assert t.loc[~commanded, "commanded_speed_mps"].isna().all()
    # SUMO's speed one step later is the command (speed mode 32: nothing of SUMO's own).
    nxt = t.groupby("vehicle", observed=True)[["step", "speed_mps"]].shift(-1)
    follows = commanded & (nxt["step"] == t["step"] + 1)
    assert follows.sum() > 1000
    err = (nxt.loc[follows, "speed_mps"] - t.loc[follows, "commanded_speed_mps"]).abs()
    assert err.max() < 1e-6, err.max()


def test_platoon_ids_and_predecessors_are_consistent(local: dict[str, Any]) -> None:
    t = local["result"].table
    for (_, _pid), g in t.groupby(["step", "platoon"], observed=True):
        idx = np.sort(g["index"].to_numpy())
        assert (idx == np.arange(len(g))).all()
        by_index = g.set_index("index")
        for k in range(1, len(g)):
            assert by_index.loc[k, "predecessor"] == by_index.loc[k - 1, "vehicle"]
            assert by_index.loc[k, "mode"] == "cooperative"
    # A platoon id belongs to one head for as long as it exists.
    heads = t[t["index"] == 0].groupby("platoon", observed=True)["vehicle"].nunique()
    assert (heads == 1).all()
    # The platoon p0..p3 starts as one platoon.
    first = t[t["step"] == 0].set_index("vehicle")
    assert first.loc[list(PLATOON), "platoon"].nunique() == 1
    assert list(first.loc[list(PLATOON), "index"]) == [0, 1, 2, 3]


def _check_cut_in(run: dict[str, Any]) -> None:
    t = run["result"].table
    victim, cut_at = run["cut"], run["cut_at"]
    rows = t[t["vehicle"] == victim].set_index("time_s")
    ahead = PLATOON[PLATOON.index(victim) - 1]
    before = rows.loc[rows.index < cut_at]
    assert (before["mode"] == "cooperative").all()
    assert (before["predecessor"] == ahead).all()
    behind = rows[rows["predecessor"] == "h_cut"]
    assert len(behind) > 10
    assert (behind["mode"] == "sensor").all()
    assert (behind["index"] == 0).all()
    # It left the platoon it was in: it heads another one.
    assert not set(behind["platoon"]) & set(before["platoon"])


def test_the_vehicle_behind_the_cut_in_follows_by_sensor(local: dict[str, Any]) -> None:
    _check_cut_in(local)


def test_remote_traci_path_has_the_same_guarantees(scenario: Path) -> None:
    import traci

    run = _run(traci, scenario)
    _check_run(run)
    _check_cut_in(run)


def test_unknown_vtype_is_a_clear_error(scenario: Path) -> None:
    import libsumo

    from safegap.sumo import PlatoonControl

    libsumo.start(_command(scenario))
    try:
        with pytest.raises(InvalidParameterError, match="no_such_type") as info:
            PlatoonControl(libsumo, vtypes=["cav", "no_such_type"])
        assert info.value.parameter == "vtypes"
        with pytest.raises(InvalidParameterError, match="controller"):
            PlatoonControl(libsumo, vtypes=["cav"], controller="sumo-cacc")
        # Wrong types are named, never taken for something else ("no" is truthy, a string is
        # a sequence of letters, 3.7 vehicles would be rounded).
        bad = {
            "yield_to_merging": "no",
            "keep_lane": 1,
            "select": 5,
            "vtypes": "cav",
            "delay_samples": 10**12,
            "beacon_rate_hz": 0.0,
            "conditions": [(0.0, 20.0, 2.0)],
        }
        for name, value in bad.items():
            kwargs: dict[str, Any] = {"vtypes": ["cav"], name: value}
            with pytest.raises(InvalidParameterError) as info:
                PlatoonControl(libsumo, **kwargs)
            assert info.value.parameter == name, (name, info.value)
        with pytest.raises(InvalidParameterError, match="whole number") as info:
            PlatoonControl(libsumo, vtypes=["cav"], conditions=[(0.0, 20.0, 2.0, 3.7)])
        assert info.value.parameter == "conditions"
    finally:
        libsumo.close()


def test_asking_for_leaders_and_sensed_speeds_gives_the_table_of_subscribing_them(
    scenario: Path, local: dict[str, Any]
) -> None:
    """libsumo asks for every controlled vehicle's leader and a sensed leader's speed instead of
    subscribing them (leaders, and every other vehicle for speed): the same run, row for row,
    as with the subscriptions."""
    import libsumo

    subscribed = _run(libsumo, scenario, subscribe_others=True, subscribe_leaders=True)
    for option in ("subscribe_others", "subscribe_leaders"):
        assert subscribed["result"].config["plugin"][option] is True
        assert local["result"].config["plugin"][option] is False
    sensed = local["result"].table["mode"] == "sensor"
    assert sensed.any()
    pd.testing.assert_frame_equal(subscribed["result"].table, local["result"].table)


def test_a_users_own_subscription_of_other_vehicles_does_not_hide_their_speed(
    scenario: Path, local: dict[str, Any]
) -> None:
    """The user's loop subscribes the human drivers to their position only: the subscription
    results then hold those vehicles without a speed, and a sensed leader's speed is still
    SUMO's (asked for), not unknown (which would make it a standing obstacle): the same table."""
    import libsumo

    own = _run(libsumo, scenario, user_subscribes=(libsumo.constants.VAR_POSITION,))
    assert (local["result"].table["mode"] == "sensor").any()
    pd.testing.assert_frame_equal(own["result"].table, local["result"].table)


def test_send_speeds_sends_all_but_the_failing_and_names_them() -> None:
    """The plugin's setSpeed of the changed commands: a vehicle SUMO does not know (gone
    mid-step) is reported, every other one still gets its speed, the last value sent being
    its own."""
    from safegap.sumo.plugin import send_speeds

    sent: dict[str, float] = {}

    class Gone(Exception):
        pass

    def set_speed(v: str, speed: float) -> None:
        if v == "gone":
            raise Gone(f"Vehicle '{v}' is not known.")
        sent[v] = speed

    ids, speeds = ["a", "gone", "b", "c"], [1.0, 2.0, 3.0, 4.0]
    failed = send_speeds(set_speed, ids, speeds, Gone)
    assert [(v, str(e)) for v, e in failed] == [("gone", "Vehicle 'gone' is not known.")]
    assert sent == {"a": 1.0, "b": 3.0, "c": 4.0}
    sent.clear()
    assert send_speeds(set_speed, ["a", "b"], [5.0, 6.0], Gone) == []
    assert sent == {"a": 5.0, "b": 6.0}


def test_colour_by_mode_shows_s_and_d_of_each_vehicle_as_parameters(scenario: Path) -> None:
    """With ``colour_by_mode`` (sumo-gui) every controlled vehicle carries the safe distance S,
    the bound D and the mode of the last step as parameters, equal to the record's row."""
    import libsumo

    from safegap.sumo import PlatoonControl
    from safegap.sumo.plugin import GUI_PARAMETERS

    libsumo.start(_command(scenario))
    listener = None
    try:
        libsumo.simulationStep()
        control = PlatoonControl(
            libsumo, vtypes=["cav"], controller="idc", delay_samples=2000, colour_by_mode=True
        )
        listener = libsumo.addStepListener(control)
        for _ in range(30):
            libsumo.simulationStep()
        ids, safe, bound, modes = control.session.last_step()
        table = control.result().table
        last = table[table["time_s"] == table["time_s"].max()].set_index("vehicle")
        assert sorted(ids) == sorted(last.index)
        cooperative = [v for v, m in zip(ids, modes, strict=True) if m == 2]
        assert cooperative, "no cooperative vehicle after 3 s"
        assert len(safe) == len(bound) == len(ids)
        for v, s in zip(ids, safe, strict=True):
            got = [libsumo.vehicle.getParameter(v, key) for key in GUI_PARAMETERS]
            assert got[2] == last.loc[v, "mode"]
            if np.isnan(s):
                assert got[:2] == ["", ""]
            else:
                assert float(got[0]) == pytest.approx(last.loc[v, "safe_distance"], abs=1e-3)
                assert float(got[1]) == pytest.approx(last.loc[v, "delay_bound_s"], abs=1e-3)
        shown = [float(libsumo.vehicle.getParameter(v, GUI_PARAMETERS[0])) for v in cooperative]
        assert min(shown) > 0
    finally:
        if listener is not None:
            libsumo.removeStepListener(listener)
        libsumo.close()
