"""Issue 16 in SUMO: losses and outages, broadcast and relayed emergencies, short steps, and
what the safety metrics count (contact, time below the standstill margin, guard interventions,
late beacons)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from safegap import _core, metrics
from safegap.scenario import ScenarioError, load_scenario
from safegap.sumo import PlatoonRun

# -- scenario validation ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"communication.loss": {"p_good_to_bad": 1.5, "p_bad_to_good": 0.1}}, "p_good_to_bad"),
        ({"communication.loss": {"p_good_to_bad": 0.1, "p_bad_to_good": -0.1}}, "p_bad_to_good"),
        (
            {"communication.loss": {"p_good_to_bad": 0.1, "p_bad_to_good": 0.1, "loss_bad": 2}},
            "loss_bad",
        ),
        ({"communication.loss": {"p_good_to_bad": 0.1}}, "p_bad_to_good"),
        (
            {"communication.loss": {"p_good_to_bad": 0.1, "p_bad_to_good": 0.1, "burst": 1}},
            "burst",
        ),
        ({"communication.emergency": "bus"}, "communication.emergency"),
        ({"events": [{"time_s": 1.0, "kind": "outage", "vehicles": "all"}]}, "duration_s"),
        (
            {"events": [{"time_s": 1.0, "kind": "outage", "duration_s": 1.0, "vehicles": [6]}]},
            "events[0].vehicles",
        ),
        (
            {"events": [{"time_s": 1.0, "kind": "outage", "duration_s": 1.0, "vehicles": []}]},
            "events[0].vehicles",
        ),
        (
            {"events": [{"time_s": 1.0, "kind": "outage", "duration_s": 0.0, "vehicles": "all"}]},
            "events[0].duration_s",
        ),
    ],
)
def test_bad_loss_and_outage_settings_name_their_key(overrides: dict, key: str) -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario("straight", overrides)
    assert key in err.value.key


def test_loss_outage_and_routing_are_read() -> None:
    sc = load_scenario(
        "straight",
        {
            "communication.loss": {"p_good_to_bad": 0.01, "p_bad_to_good": 0.1, "loss_bad": 0.5},
            "events": [
                {"time_s": 2.0, "kind": "outage", "duration_s": 1.5, "vehicles": [3, 0]},
                {"time_s": 1.0, "kind": "outage", "duration_s": 1.0, "vehicles": "all"},
            ],
        },
    )
    loss = sc.communication.loss
    assert loss is not None
    assert loss.loss_good == 0.0
    assert loss.stationary_loss == pytest.approx(0.5 / 11)
    assert [(e.time_s, e.vehicles) for e in sc.events] == [(1.0, None), (2.0, (0, 3))]
    assert sc.communication.routing("cellular") == "broadcast"
    assert sc.communication.routing("mmwave") == "relay"
    assert load_scenario("straight-6g").communication.routing("mmwave") == "relay"


# -- metrics on synthetic tables ------------------------------------------------------------------


def _table(gaps: np.ndarray, dt: float = 0.1, **columns: np.ndarray) -> pd.DataFrame:
    """A table of steps × vehicles with the leader's gap NaN and the given follower gaps."""
    steps, followers = gaps.shape
    n = followers + 1
    full = np.column_stack([np.full(steps, np.nan), gaps])
    data = {
        "step": np.repeat(np.arange(steps), n),
        "time_s": np.repeat(np.round(np.arange(steps) * dt, 6), n),
        "index": np.tile(np.arange(n), steps),
        "gap": full.reshape(-1),
    }
    for name, grid in columns.items():
        data[name] = grid.reshape(-1)
    return pd.DataFrame(data)


def test_time_below_standstill_counts_steps_with_any_follower_below_s0() -> None:
    gaps = np.array([[3.0, 3.0], [1.9, 3.0], [1.0, 1.5], [2.5, 1.99], [2.0, 2.0], [5.0, 5.0]])
    # Steps 1, 2 and 3 have a follower below 2 m (step 4 sits exactly at s0): 3 × 0.1 s.
    assert metrics.time_below_standstill_s(_table(gaps), 2.0) == pytest.approx(0.3)
    assert metrics.time_below_standstill_s(_table(gaps, dt=0.01), 2.0) == pytest.approx(0.03)
    assert metrics.time_below_standstill_s(_table(gaps), 0.5) == 0.0


def test_guard_interventions_count_onsets_per_follower_hour() -> None:
    guard = np.zeros((10, 3), dtype=bool)
    guard[2:5, 1] = True  # one intervention of three steps
    guard[7, 1] = True  # a second
    guard[0, 2] = True  # a third, at the first step
    table = _table(np.full((10, 2), 10.0), guard_active=guard)
    # 3 onsets over 2 followers × 10 steps × 0.1 s = 2 s = 1/1800 h.
    assert metrics.guard_interventions_per_vehicle_hour(table) == pytest.approx(3 * 1800.0)


def test_beacons_late_share_compares_each_beacon_with_its_receivers_bound() -> None:
    inf = math.inf
    delay = np.array(
        [
            [0.0, 0.0, 0.0],  # formation step: left out
            [0.2, 0.05, 9.0],  # the last vehicle's beacon has no listener
            [inf, 0.3, 0.0],  # a lost beacon is not a delivered one
        ]
    )
    bound = np.array([[np.nan, 0.1, 0.1], [np.nan, 0.1, 0.25], [np.nan, 0.1, 0.25]])
    table = _table(np.full((3, 2), 10.0), beacon_delay_s=delay, delay_bound_s=bound)
    # Delivered: 0.2 vs 0.1 (late), 0.05 vs 0.25, 0.3 vs 0.25 (late): 2 of 3.
    assert metrics.beacons_late_share(table) == pytest.approx(2 / 3)
    assert metrics.beacons_lost_share(table) == pytest.approx(1 / 4)


def test_reaction_runs_from_the_leaders_first_hard_brake_to_the_last_vehicles() -> None:
    acc = np.zeros((6, 3))
    acc[1, 2] = -2.0  # comfortable braking before the brake: not a reaction
    acc[3:, 0] = -6.0
    acc[5:, 2] = -6.0
    table = _table(np.full((6, 2), 10.0), acceleration=acc)
    assert metrics.reaction_time_s(table, 0.25) == pytest.approx(0.2)
    assert math.isnan(metrics.reaction_time_s(table, 0.55))


# -- SUMO runs ------------------------------------------------------------------------------------

#: Urgent brake at 3 s with a short run.
BRAKE_AT = 3.0
SHORT_BRAKE = {
    "duration_s": 8.0,
    "events": [{"time_s": BRAKE_AT, "kind": "urgent_brake", "decel_mps2": 6.0}],
}


def _run(scenario: str, controller: str, overrides: dict) -> dict:
    with PlatoonRun(scenario, controller=controller, overrides=overrides) as run:
        result = run.run()
    assert result.summary["completed"], result.summary["end_reason"]
    return {"summary": result.summary, "table": result.table}


def test_six_g_at_hundredth_second_steps_reacts_in_one_step() -> None:
    r = _run("urgent-brake-6g", "idc", SHORT_BRAKE)
    s, t = r["summary"], r["table"]
    assert s["steps"] == 800
    assert np.allclose(np.diff(np.unique(t["time_s"])), 0.01)
    # The relay's hops (one-hop mmWave delays, ≤ a few 0.125 ms slots) all fit in the step:
    # the last of six brakes one step after the leader.
    assert s["last_vehicle_reaction_s"] == pytest.approx(0.01, abs=1e-9)
    assert s["collisions"] == 0
    assert s["guard_interventions_per_vehicle_hour"] >= 0.0
    assert t["guard_active"].dtype == bool


def test_cellular_broadcast_reaches_receivers_with_their_own_delays() -> None:
    # Saturated contenders: delays of tens to hundreds of milliseconds, many steps of 0.01 s.
    over = {
        **SHORT_BRAKE,
        "step_length_s": 0.01,
        "conditions.schedule": _HEAVY,
        "communication.saturated": True,
        # The bound of the same channel (the default, load-aware, does not model it).
        "network.params.contention": "saturated",
    }
    firsts = {}
    for routing in ("broadcast", "follower"):
        t = _run("urgent-brake", "idc", {**over, "communication.emergency": routing})["table"]
        b = t["emergency_braking"].to_numpy().reshape(-1, 6)
        firsts[routing] = [int(np.argmax(b[:, i])) for i in range(1, 6)]
    # Each receiver of the broadcast has its own delay: their first emergency steps differ, and
    # none waits for the one ahead of it as the chain does (every chain receiver is later
    # than the one ahead; the broadcast's last receiver is no later than the chain's).
    chain, broadcast = firsts["follower"], firsts["broadcast"]
    assert chain == sorted(set(chain))
    assert len(set(broadcast)) > 1
    assert max(broadcast) < max(chain)


_HEAVY = [{"time_s": 0.0, "snr_db": 20.0, "arrival_rate": 9.0, "n_vehicles": 6}]

#: The leader's transmitter fails half a second before its brake and stays silent for 3 s:
#: its emergency message (sent while it brakes, 2.5 s) never arrives, and its beacons stop.
LEADER_OUTAGE = {
    **SHORT_BRAKE,
    "communication.delays": "none",
    "events": [
        *SHORT_BRAKE["events"],
        {"time_s": BRAKE_AT - 0.5, "kind": "outage", "duration_s": 3.0, "vehicles": [0]},
    ],
}


def test_outage_idc_keeps_clear_and_the_papers_algorithm_does_not() -> None:
    idc = _run("urgent-brake", "idc", LEADER_OUTAGE)
    paper = _run("urgent-brake", "idc-paper", LEADER_OUTAGE)
    # The leader's beacons are lost exactly in the window; the others' all arrive.
    t = idc["table"]
    d = t["beacon_delay_s"].to_numpy().reshape(-1, 6)
    times = t["time_s"].to_numpy().reshape(-1, 6)[:, 0]
    window = (times >= BRAKE_AT - 0.5 - 1e-9) & (times < BRAKE_AT + 2.5 - 1e-9)
    assert np.isinf(d[window, 0]).all()
    assert np.isfinite(d[~window, 0]).all()
    assert np.isfinite(d[:, 1:]).all()
    # IDC's guard brakes on the age of the last beacon: no contact.
    assert idc["summary"]["collisions"] == 0
    assert idc["summary"]["min_gap_m"] > 0.0
    assert idc["summary"]["guard_interventions_per_vehicle_hour"] > 0.0
    # The paper's Algorithm 2 dead-reckons the last beacon (cruising) and drives into the leader.
    assert paper["summary"]["collisions"] >= 1
    assert paper["summary"]["min_gap_m"] <= 0.0
    assert paper["summary"]["time_below_standstill_s"] > 0.0


def test_standstill_margin_is_the_controllers() -> None:
    s = _run("urgent-brake", "idc", {**SHORT_BRAKE, "controllers.idc.standstill_m": 3.0})
    assert s["summary"]["standstill_m"] == 3.0
    default = _core.Idc.defaults()["standstill_m"]
    sc = _run("urgent-brake", "scdc", {**SHORT_BRAKE, "controllers": {}})
    assert sc["summary"]["standstill_m"] == default
