"""scenario.toml loading and validation: errors name the file, the key and the problem."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from safegap import CellularV2V
from safegap.scenario import (
    ConditionPoint,
    Scenario,
    ScenarioError,
    bundled_scenarios,
    load_scenario,
)


def test_bundled_scenarios_load() -> None:
    names = bundled_scenarios()
    assert "straight" in names
    for name in names:
        sc = load_scenario(name)
        assert sc.name == name
        assert sc.sumocfg_path.is_file()
        assert sc.routes_path.is_file()
        assert len(sc.platoon.vehicles) >= 2


def _idc_distance(sc: Scenario, point: ConditionPoint) -> float:
    """IDC's safe distance S = (D + 2 dt)·v + s0 at the platoon's speed, D the scenario's
    cellular bound under the point's conditions (docs/model.md)."""
    idc = sc.controllers["idc"]
    model = CellularV2V(
        n_vehicles=point.n_vehicles, arrival_rate=point.arrival_rate, **sc.network.params
    )
    d = model.delay_bound(idc["violation_probability"])
    return (d + 2 * sc.step_length_s) * sc.platoon.initial_speed_mps + idc["standstill_m"]


def test_straight_is_the_papers_stability_case() -> None:
    sc = load_scenario("straight")
    assert len(sc.platoon.vehicles) == 6
    assert sc.platoon.initial_speed_mps == 7.5
    before, after = sc.conditions.schedule
    s_before, s_after = _idc_distance(sc, before), _idc_distance(sc, after)
    # The initial gaps are in IDC's band [k1 S, k2 S], and the worse channel raises S by about
    # 15 %, as in the paper (9.76 -> 11.5 m there).
    k1, k2 = sc.controllers["idc"]["k1"], sc.controllers["idc"]["k2"]
    assert k1 * s_before <= sc.platoon.initial_gap_m <= k2 * s_before
    assert 1.10 <= s_after / s_before <= 1.20


def test_dotted_overrides_are_applied_and_validated() -> None:
    sc = load_scenario("straight", {"duration_s": 40, "platoon.initial_gap_m": 12.5})
    assert sc.duration_s == 40.0
    assert sc.platoon.initial_gap_m == 12.5
    with pytest.raises(ScenarioError, match=r"duration_s: must be > 0.0, got -1.0"):
        load_scenario("straight", {"duration_s": -1})
    with pytest.raises(ScenarioError, match=r"platoon.initial_gap_m: must be a number"):
        load_scenario("straight", {"platoon.initial_gap_m": "ten"})
    with pytest.raises(ScenarioError, match=r"platoon.wheels: is not a known key"):
        load_scenario("straight", {"platoon.wheels": 4})


def _copy(scenarios_dir: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "sc"
    shutil.copytree(scenarios_dir / "straight", dst)
    return dst


def test_broken_toml_names_file_and_problem(scenarios_dir: Path, tmp_path: Path) -> None:
    folder = _copy(scenarios_dir, tmp_path)
    (folder / "scenario.toml").write_text("name = 'x'\nsumocfg = [unclosed\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(folder)
    assert str(folder / "scenario.toml") in str(info.value)
    assert info.value.key == "(syntax)"


@pytest.mark.parametrize(
    ("patch", "key", "problem"),
    [
        ({"sumocfg": "missing.sumocfg"}, "sumocfg", "not found"),
        ({"platoon.vehicles": ["only-one"]}, "platoon.vehicles", "at least two"),
        ({"platoon.vehicles": ["a", "a", "b"]}, "platoon.vehicles", "twice"),
        ({"leader.profile": [[0, 7.5], [0, 8.0]]}, "leader.profile[1]", "strictly increasing"),
        ({"network.kind": "wifi"}, "network.kind", "must be one of"),
        ({"communication.delays": "magic"}, "communication.delays", "must be one of"),
        ({"step_length_s": 0}, "step_length_s", "must be > 0.0"),
        ({"platoon.initial_gap_m": 0}, "platoon.initial_gap_m", "must be > 0.0"),
        ({"platoon.initial_speed_mps": 40}, "platoon.initial_speed_mps", "<= v_max_mps"),
        ({"leader.profile": [[0, 7.5], [5, 100.0]]}, "leader.profile", "<= platoon.v_max_mps"),
        ({"controllers.sumo-cacc.tau": -1}, "controllers.sumo-cacc", "its vType"),
        ({"controllers.idc.network": "mmwave"}, "controllers.idc.network", "network.kind"),
        ({"communication.delay_samples": 10**9}, "communication.delay_samples", "in [100,"),
    ],
)
def test_invalid_values_name_the_key(
    scenarios_dir: Path, tmp_path: Path, patch: dict[str, object], key: str, problem: str
) -> None:
    folder = _copy(scenarios_dir, tmp_path)
    with pytest.raises(ScenarioError) as info:
        load_scenario(folder, patch)
    assert info.value.key == key
    assert problem in info.value.problem
    assert info.value.file == str(folder / "scenario.toml")


def test_unknown_scenario_lists_the_bundled_ones() -> None:
    with pytest.raises(ScenarioError, match=r"bundled: .*straight"):
        load_scenario("no-such-scenario")


def test_saturated_delays_within_a_bound_need_the_saturated_bound() -> None:
    """Delays of a saturated channel kept within the bound of the load-aware one (the default)
    would be mostly thrown away: the combination is refused, naming both keys."""
    from safegap.errors import InvalidParameterError
    from safegap.sumo.delays import DelayPools

    over = {"communication.saturated": True, "communication.delays": "within_bound"}
    with pytest.raises(InvalidParameterError) as info:
        DelayPools(load_scenario("straight", over))
    assert info.value.parameter == "communication.saturated"
    assert "network.params.contention" in str(info.value)
    same = load_scenario("straight", {**over, "network.params.contention": "saturated"})
    pool = DelayPools(same).pool(20.0, 1.8, 6)
    bound = CellularV2V(n_vehicles=6, arrival_rate=1.8, contention="saturated", slot_s=1e-3)
    assert pool.size > 0
    assert pool.max() <= bound.delay_bound(0.01)
