"""Controlled vehicles keep to the road's speed limit, as SUMO's own drivers do, on a scenario
this test writes itself: one lane, a 30 m/s edge then a 15 m/s one, a fast human driver ahead
(its speed factor 1.3) and three cavs behind it that IDC (v_max 36 m/s) would take to its
speed. A command never exceeds a cav's allowed speed (the lane's limit times its speed
factor); when the last cav's speed factor is halved at 10 s its command comes down at no more
than its decel per step and then keeps to the new limit, and on the slow edge every commanded
cav keeps to 15 m/s."""

from __future__ import annotations

from pathlib import Path

import pytest

from safegap.sumo.netgen import build_net, write_config

DT = 0.1
DECEL = 2.0
FAST, SLOW = 30.0, 15.0
CAVS = ("c0", "c1", "c2")
#: When the last cav's speed factor is halved (its allowed speed 30 -> 15 m/s at once).
DROP_AT_S = 10.0


def _write_scenario(folder: Path) -> Path:
    build_net(
        folder,
        "s",
        nodes={"a": (0, 0), "b": (1500, 0), "c": (2600, 0)},
        edges=[("fast", "a", "b", 1, FAST), ("slow", "b", "c", 1, SLOW)],
    )
    cavs = "\n".join(
        f'<vehicle id="{v}" type="cav" route="r" depart="0" departPos="{x}" departSpeed="25" '
        'insertionChecks="none"/>'
        for v, x in zip(CAVS, (120.0, 95.0, 70.0), strict=True)
    )
    (folder / "s.rou.xml").write_text(
        f"""<routes>
  <vType id="human" length="5" minGap="2.5" accel="3" decel="4.5" sigma="0" maxSpeed="50"
         speedFactor="1.3" speedDev="0"/>
  <vType id="cav" length="5" minGap="2" accel="2" decel="{DECEL}" emergencyDecel="6"
         sigma="0" maxSpeed="50" speedFactor="1" speedDev="0"/>
  <route id="r" edges="fast slow"/>
  <vehicle id="h" type="human" route="r" depart="0" departPos="200" departSpeed="25"
           insertionChecks="none"/>
  {cavs}
</routes>
"""
    )
    return write_config(folder, "s", DT)


@pytest.fixture(scope="module", params=["libsumo", "traci"])
def trace(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> list[tuple[float, str, str, float, float]]:
    """(time, cav, edge, speed, allowed speed) of every commanded cav at every step, with
    libsumo (the plugin asks for the allowed speed) and over TraCI (it subscribes to it)."""
    import importlib

    from safegap.sumo import PlatoonControl
    from safegap.sumo.plugin import sumo_command

    libsumo = importlib.import_module(request.param)
    cfg = _write_scenario(tmp_path_factory.mktemp("limit"))
    libsumo.start(sumo_command(cfg, extra=["--no-warnings", "true"]))
    rows: list[tuple[float, str, str, float, float]] = []
    listener = None
    try:
        control = PlatoonControl(
            libsumo, vtypes=["cav"], controller="idc", network="mmwave", delays="none"
        )
        listener = libsumo.addStepListener(control)
        vehicle = libsumo.vehicle
        while libsumo.simulation.getTime() < 120.0 - 1e-9:
            libsumo.simulationStep()
            t = libsumo.simulation.getTime()
            if abs(t - DROP_AT_S) < DT / 2:
                vehicle.setSpeedFactor("c2", 0.5)
            for v in CAVS:
                if v in control._commanded and v in vehicle.getIDList():
                    rows.append(
                        (
                            t,
                            v,
                            vehicle.getRoadID(v),
                            vehicle.getSpeed(v),
                            vehicle.getAllowedSpeed(v),
                        )
                    )
        assert not control.collisions
    finally:
        if listener is not None:
            libsumo.removeStepListener(listener)
        libsumo.close()
    return rows


def test_commands_keep_to_the_allowed_speed(trace) -> None:
    steady = [r for r in trace if r[1] != "c2" or r[0] < DROP_AT_S]
    assert {r[1] for r in steady if r[2] == "fast"} == set(CAVS), "all commanded on the fast edge"
    excess = max(speed - allowed for _, _, _, speed, allowed in steady)
    assert excess <= 1e-6, f"a command {excess:.3f} m/s above the allowed speed"
    # The limit binds: the human pulls away at 39 m/s, IDC would follow up to 36 m/s.
    assert max(r[3] for r in steady if r[2] == "fast") >= FAST - 1e-6
    # On the slow edge c1 keeps to 15 m/s behind c0 (c0 is left to SUMO once the human is
    # beyond the sensor range, c2 once it has dropped back beyond it).
    slow = [r for r in trace if r[2] == "slow" and r[1] == "c1"]
    assert slow, "c1 is commanded on the slow edge"
    assert max(r[3] - r[4] for r in slow) <= 1e-6
    assert all(r[4] == pytest.approx(SLOW) for r in slow)


def test_a_lower_limit_is_reached_at_the_deceleration_then_kept(trace) -> None:
    rows = [r for r in trace if r[1] == "c2"]
    drop = next(i for i, r in enumerate(rows) if r[0] >= DROP_AT_S + DT / 2)
    assert rows[drop][4] == pytest.approx(FAST / 2)
    assert rows[drop - 1][3] > FAST / 2 + 10.0, "well above its new limit when it drops"
    for before, after in zip(rows[drop - 1 :], rows[drop:], strict=False):
        # Never more than one step of decel at once (a step's command, not a jump).
        assert before[3] - after[3] <= DECEL * DT + 1e-6, (before, after)
    settle = DROP_AT_S + (FAST - FAST / 2) / DECEL + 1.0
    late = [r for r in rows if r[0] >= settle]
    assert late, "c2 stays commanded"
    assert max(r[3] - r[4] for r in late) <= 1e-6


def test_a_vehicle_whose_limit_cannot_be_asked_is_no_longer_controlled(tmp_path: Path) -> None:
    # libsumo raises for a vehicle it does not know any more (gone mid-step): the vehicle is
    # dropped from control as when its leader cannot be asked, never commanded without a limit.
    import libsumo

    from safegap.sumo import PlatoonControl
    from safegap.sumo.plugin import sumo_command

    libsumo.start(sumo_command(_write_scenario(tmp_path), extra=["--no-warnings", "true"]))
    listener = None
    try:
        control = PlatoonControl(
            libsumo, vtypes=["cav"], controller="idc", network="mmwave", delays="none"
        )
        listener = libsumo.addStepListener(control)
        for _ in range(20):
            libsumo.simulationStep()
        assert "c1" in control._commanded
        ask = control._limit_of

        def failing(v: str) -> float:
            if v == "c1":
                raise libsumo.TraCIException(f"Vehicle '{v}' is not known")
            return ask(v)

        control._limit_of = failing
        libsumo.simulationStep()
        assert "c1" in control.vanished
        assert "c1" not in control.session
        assert "c2" in control.session
    finally:
        if listener is not None:
            libsumo.removeStepListener(listener)
        libsumo.close()
