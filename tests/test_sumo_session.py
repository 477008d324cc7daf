"""The SUMO loop around the Rust session: the recorded physics, the leader's rule, the delay
draws, and the session's handling of SUMO's subscription results."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from safegap import _core
from safegap.errors import InvalidParameterError
from safegap.sumo import PlatoonRun
from safegap.sumo.runner import SUBSCRIBED

DT = 0.1


def _grid(table: pd.DataFrame, column: str, n: int) -> np.ndarray:
    return table[column].to_numpy().reshape(-1, n)


@pytest.mark.parametrize("controller", ["idc", "scdc"])
def test_loop_applies_every_command_and_records_sumo_physics(controller: str) -> None:
    with PlatoonRun("straight", controller=controller, overrides={"duration_s": 20.0}) as run:
        result = run.run()
    assert result.summary["completed"]
    t = result.table
    x, v, a = (_grid(t, c, 6) for c in ("position_m", "speed_mps", "acceleration"))
    cmd = _grid(t, "commanded_speed_mps", 6)
    # Speed mode 32: every vehicle takes the speed commanded the step before, exactly, also
    # where the command did not change from one step to the next.
    np.testing.assert_array_equal(v[1:], cmd[:-1])
    # SUMO's Euler update and its acceleration report.
    np.testing.assert_allclose(x[1:] - x[:-1], v[1:] * DT, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a[1:], (v[1:] - v[:-1]) / DT, rtol=0, atol=1e-9)
    # Gap and closing speed to the predecessor (5 m vehicles), NaN for the leader.
    np.testing.assert_allclose(_grid(t, "gap", 6)[:, 1:], x[:, :-1] - 5.0 - x[:, 1:], atol=1e-9)
    np.testing.assert_allclose(_grid(t, "closing_speed_mps", 6)[:, 1:], v[:, 1:] - v[:, :-1])
    assert np.isnan(_grid(t, "gap", 6)[:, 0]).all()
    # The leader holds its 7.5 m/s profile; the load rises at SUMO time 5 s (table step 50,
    # the state SUMO stamps 5.0 s: one clock).
    assert (cmd[:, 0] == 7.5).all()
    rate = _grid(t, "arrival_rate", 6)[:, 0]
    assert (t["time_s"].to_numpy().reshape(-1, 6)[50] == 5.0).all()
    before, after = run.scenario.conditions.schedule
    assert (rate[:50] == before.arrival_rate).all()
    assert (rate[50:] == after.arrival_rate).all()
    assert after.arrival_rate > before.arrival_rate


@pytest.mark.parametrize("routing", ["follower", "broadcast"])
def test_urgent_brake_leader_rule_and_emergency_reaction(routing: str) -> None:
    overrides = {"duration_s": 20.0, "communication.emergency": routing}
    with PlatoonRun("urgent-brake", controller="idc", overrides=overrides) as run:
        result = run.run()
    t = result.table
    v, cmd = _grid(t, "speed_mps", 6), _grid(t, "commanded_speed_mps", 6)
    # The state of step k is SUMO's time k dt (one clock): the brake at 15 s starts at step 150.
    assert (cmd[:150, 0] == 15.0).all()
    np.testing.assert_allclose(cmd[150:, 0], np.maximum(0.0, v[150:, 0] - 6.0 * DT), atol=1e-12)
    assert v[-1, 0] == 0.0
    # The emergency message reaches the last follower within a second (sensor-only chains take
    # seconds), and never in the step of the leader's decision: a reaction takes a step.
    braking = _grid(t, "emergency_braking", 6)
    assert not braking[:151].any()
    first = [int(np.argmax(braking[:, i])) for i in range(1, 6)]
    assert braking[:, 1:].any(axis=0).all()
    assert max(first) <= 149 + 10
    if routing == "follower":
        # Passed on by each follower at its own decision: one after the other.
        assert first == sorted(set(first))
    assert result.summary["collisions"] == 0


def test_delay_draws_repeat_per_seed_and_change_with_it() -> None:
    # A heavy load: delays longer than a step make the beacons the followers use differ.
    heavy = {
        "duration_s": 15.0,
        "conditions.schedule": [
            {"time_s": 0.0, "snr_db": 20.0, "arrival_rate": 9.0, "n_vehicles": 6}
        ],
    }
    tables = {}
    for key, seed in (("a", 1), ("b", 1), ("c", 2)):
        with PlatoonRun(
            "straight", controller="idc-no-prediction", seed=seed, overrides=heavy
        ) as run:
            tables[key] = run.run().table
    pd.testing.assert_frame_equal(tables["a"], tables["b"])
    assert not tables["a"]["safe_distance"].equals(tables["c"]["safe_distance"])


def _session(**kw: object) -> _core.PlatoonSession:
    args: dict[str, object] = {
        "vehicles": ["a", "b"],
        "variables": SUBSCRIBED,
        "lengths": np.array([5.0, 5.0]),
        "dt_s": DT,
        "capacity_steps": 4,
        "leader_profile": [(0.0, 7.5)],
        "brake_events": [],
        "condition_times": np.array([0.0]),
        "snr_db": np.array([20.0]),
        "arrival_rate": np.array([2.0]),
        "n_vehicles": [6],
    }
    args.update(kw)
    return _core.PlatoonSession(**args)  # type: ignore[arg-type]


def _results(*ids: str) -> dict[str, dict[int, float]]:
    pos, speed, acc, fuel = SUBSCRIBED
    return {v: {pos: 100.0 - 15.0 * i, speed: 7.5, acc: 0.0, fuel: 1.0} for i, v in enumerate(ids)}


def test_session_reads_subscription_results_and_signals_a_missing_vehicle() -> None:
    session = _session()
    assert session.step(_results("a", "b"), 1.0) == [("a", 7.5)]
    # The leader's command did not change: nothing to resend.
    assert session.step(_results("a", "b"), 1.1) == []
    assert session.leader_command_mps == 7.5
    # A vehicle gone from the results: None, and nothing recorded.
    assert session.step(_results("a"), 1.2) is None
    rec = session.record()
    assert rec["gap"].shape == (2, 2)
    assert rec["gap"][0, 1] == pytest.approx(10.0)
    assert rec["commanded_speed_mps"][0, 0] == 7.5
    assert np.isnan(rec["commanded_speed_mps"][0, 1])
    assert session.leader_braking_mps2 is None


def test_session_rejects_bad_input_naming_the_parameter() -> None:
    session = _session()
    broken = _results("a", "b")
    del broken["b"][SUBSCRIBED[1]]
    with pytest.raises(InvalidParameterError) as err:
        session.step(broken, 1.0)
    assert err.value.parameter == "results"
    with pytest.raises(InvalidParameterError) as err:
        _session(vehicles=["a"])
    assert err.value.parameter == "vehicles"
    with pytest.raises(InvalidParameterError) as err:
        _session(lengths=np.array([5.0, -1.0]))
    assert err.value.parameter == "lengths"
    with pytest.raises(InvalidParameterError) as err:
        _session(delay_pools=[np.array([0.1])], piece_pools=[3])
    assert err.value.parameter == "piece_pools"
    with pytest.raises(InvalidParameterError) as err:
        _session(delay_pools=[np.array([0.1])])
    assert err.value.parameter == "piece_pools"
    with pytest.raises(InvalidParameterError) as err:
        _session(brake_events=[(15.0, 0.0, True)])
    assert err.value.parameter == "brake_events decel_mps2"
