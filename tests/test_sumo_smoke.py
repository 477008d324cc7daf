"""SUMO through libsumo: the bundled straight scenario starts and its platoon moves."""

from __future__ import annotations

import tomllib
from pathlib import Path

import libsumo


def test_straight_scenario_platoon_moves(scenarios_dir: Path) -> None:
    folder = scenarios_dir / "straight"
    scenario = tomllib.loads((folder / "scenario.toml").read_text())
    vehicles = scenario["platoon"]["vehicles"]
    assert len(vehicles) == 6
    cmd = ["sumo", "-c", str(folder / scenario["sumocfg"]), "--seed", "1"]
    cmd += ["--step-length", str(scenario["step_length_s"]), "--no-step-log", "true"]
    libsumo.start(cmd)
    try:
        libsumo.simulationStep()
        start = {v: libsumo.vehicle.getLanePosition(v) for v in vehicles}
        assert set(libsumo.vehicle.getIDList()) == set(vehicles)
        for _ in range(99):
            libsumo.simulationStep()
        end = {v: libsumo.vehicle.getLanePosition(v) for v in vehicles}
        # 100 steps of 0.1 s at about 7.5 m/s: every vehicle advances by several metres.
        for v in vehicles:
            assert end[v] - start[v] > 5.0, v
        # Leader first, in order, and the road is at least 5 km long.
        order = [end[v] for v in vehicles]
        assert order == sorted(order, reverse=True)
        assert libsumo.lane.getLength("road_0") >= 5000.0
        assert libsumo.simulation.getCollidingVehiclesNumber() == 0
    finally:
        libsumo.close()
