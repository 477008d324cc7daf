"""Summary metrics of a platoon run, computed from its tidy per-step table.

The table has one row per (time step, vehicle), leader first, with the columns listed in
:data:`safegap.sumo.COLUMNS`. Every function here takes that table (a pandas DataFrame) and
returns plain numbers, so the same metrics serve single runs and batch aggregation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "HARD_BRAKE_MPS2",
    "MANUAL_DRIVING_GAP_M",
    "beacons_late_share",
    "beacons_lost_share",
    "capacity_veh_per_km",
    "convergence_time_s",
    "guard_interventions_per_vehicle_hour",
    "reaction_time_s",
    "speed_changes",
    "summarise",
    "time_below_standstill_s",
    "time_to_collision_min_s",
]

#: A vehicle brakes hard (for the reaction time) when it decelerates beyond this (m/s²): half
#: the bundled urgent brake's 6 m/s², beyond the 2 m/s² comfortable deceleration a controller's
#: band uses while it follows (IDC's A_d), which must not count as a reaction.
HARD_BRAKE_MPS2 = 3.0

#: The manual-driving rule the paper compares capacity against (China: keep at least 30 m).
MANUAL_DRIVING_GAP_M = 30.0

#: An acceleration whose magnitude exceeds this counts as a speed change (m/s²).
SPEED_CHANGE_THRESHOLD_MPS2 = 0.05


def _followers(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["index"] > 0]


def speed_changes(table: pd.DataFrame) -> dict[str, Any]:
    """Speed changes: per time slot (number of vehicles changing speed) and per vehicle (count
    of steps in which it changed speed). A vehicle changes speed in a step when the magnitude
    of its acceleration exceeds :data:`SPEED_CHANGE_THRESHOLD_MPS2`."""
    per_slot = table.groupby("time_s")["speed_change"].sum()
    per_vehicle = table.groupby("vehicle", sort=False)["speed_change"].sum()
    return {
        "total": int(per_vehicle.sum()),
        "per_vehicle": {str(k): int(v) for k, v in per_vehicle.items()},
        "max_per_slot": int(per_slot.max()) if len(per_slot) else 0,
        "mean_per_slot": float(per_slot.mean()) if len(per_slot) else 0.0,
    }


def convergence_time_s(
    table: pd.DataFrame,
    *,
    band: tuple[float, float] | None = None,
    tolerance_m: float = 0.5,
    speed_tolerance_mps: float = 0.2,
) -> float:
    """The first time from which the platoon stays settled until the end: every follower's gap
    inside its band and its speed within ``speed_tolerance_mps`` of the leader's.

    The band of a vehicle at a step is ``[lo·S, hi·S]`` for its safe (or desired) distance S when
    ``band = (lo, hi)`` is given (IDC: ``(k1, k2)``), widened by ``tolerance_m`` on each side;
    without ``band`` it is ``S ± tolerance_m``. The speed condition keeps a platoon that is still
    opening its gaps (where S, which depends on the relative speed, is momentarily small) from
    counting as settled. NaN when the platoon never settles.
    """
    f = _followers(table)
    if f.empty:
        return math.nan
    s = f["safe_distance"].to_numpy()
    gap = f["gap"].to_numpy()
    lo_k, hi_k = band if band is not None else (1.0, 1.0)
    leader = table[table["index"] == 0].set_index("time_s")["speed_mps"]
    lead_speed = leader.reindex(f["time_s"]).to_numpy()
    inside = (
        (gap >= lo_k * s - tolerance_m)
        & (gap <= hi_k * s + tolerance_m)
        & (np.abs(f["speed_mps"].to_numpy() - lead_speed) <= speed_tolerance_mps)
    )
    ok = pd.Series(inside, index=f.index).groupby(f["time_s"]).all()
    if ok.empty or not bool(ok.iloc[-1]):
        return math.nan
    bad_times = ok.index[~ok.to_numpy()]
    if len(bad_times) == 0:
        return float(ok.index[0])
    later = ok.index[ok.index > bad_times.max()]
    return float(later[0]) if len(later) else math.nan


def time_to_collision_min_s(table: pd.DataFrame) -> float:
    """Minimum time-to-collision over the run: gap ÷ closing speed, over steps where the
    follower is faster than its predecessor; infinity when it never closes in."""
    f = _followers(table)
    closing = f["closing_speed_mps"].to_numpy()
    gap = f["gap"].to_numpy()
    mask = closing > 1e-6
    if not mask.any():
        return math.inf
    return float(np.min(np.maximum(gap[mask], 0.0) / closing[mask]))


def capacity_veh_per_km(mean_gap_m: float, length_m: float) -> float:
    """Road capacity in vehicles per km per lane for a settled bumper-to-bumper gap."""
    return 1000.0 / (mean_gap_m + length_m)


def _first_hard_brake(table: pd.DataFrame, index: int, from_s: float) -> float:
    rows = table[(table["index"] == index) & (table["time_s"] >= from_s - 1e-9)]
    hard = rows[rows["acceleration"] < -HARD_BRAKE_MPS2]
    return float(hard["time_s"].iloc[0]) if len(hard) else math.nan


def reaction_time_s(table: pd.DataFrame, brake_time_s: float) -> float:
    """Simulated time from the leader's first hard braking (deceleration beyond
    :data:`HARD_BRAKE_MPS2`) at or after the urgent brake's ``brake_time_s`` to the last
    vehicle's first: both read from the table, on its one clock (SUMO's state times, so a
    command given at t shows as an acceleration at t + dt for every vehicle alike). NaN if
    either never brakes hard."""
    last = int(table["index"].max())
    lead = _first_hard_brake(table, 0, brake_time_s)
    if math.isnan(lead):
        return math.nan
    return _first_hard_brake(table, last, brake_time_s) - lead


def _grid(table: pd.DataFrame, column: str) -> np.ndarray:
    """``column`` as a (steps, vehicles) array, vehicles in platoon order."""
    t = table.sort_values(["step", "index"], kind="stable")
    n = int(t["index"].max()) + 1
    return t[column].to_numpy().reshape(-1, n)


def time_below_standstill_s(table: pd.DataFrame, standstill_m: float) -> float:
    """Simulated time during which at least one follower's bumper-to-bumper gap is below the
    standstill margin s0 = ``standstill_m`` (steps × step length)."""
    f = _followers(table)
    if f.empty:
        return 0.0
    below = f[f["gap"] < standstill_m]["step"].nunique()
    return float(below * _dt(table))


def guard_interventions_per_vehicle_hour(table: pd.DataFrame) -> float:
    """How often IDC's guard took over, per follower-hour: an intervention is a run of
    consecutive steps with ``guard_active`` (its onset counts once). NaN without followers or
    time."""
    if "guard_active" not in table or table["index"].max() < 1:
        return math.nan
    g = _grid(table, "guard_active")[:, 1:].astype(bool)
    onsets = int(g[0].sum() + (g[1:] & ~g[:-1]).sum())
    hours = g.shape[0] * g.shape[1] * _dt(table) / 3600.0
    return onsets / hours if hours > 0 else math.nan


def beacons_late_share(table: pd.DataFrame) -> float:
    """The share of delivered beacons (finite delay) later than the bound D their receiver
    planned with (the follower's ``delay_bound_s`` at the sending step): what the violation
    probability p stands for. Beacons without a listener (the last vehicle's) and the
    formation step are left out. NaN without a planned D (sensor-only controllers)."""
    if "beacon_delay_s" not in table or table["index"].max() < 1:
        return math.nan
    delay = _grid(table, "beacon_delay_s")[1:, :-1]
    bound = _grid(table, "delay_bound_s")[1:, 1:]
    delivered = np.isfinite(delay) & np.isfinite(bound)
    if not delivered.any():
        return math.nan
    return float((delay[delivered] > bound[delivered]).mean())


def beacons_lost_share(table: pd.DataFrame) -> float:
    """The share of beacons with a listener that were lost (delay +inf), formation step out."""
    if "beacon_delay_s" not in table or table["index"].max() < 1:
        return math.nan
    delay = _grid(table, "beacon_delay_s")[1:, :-1]
    sent = ~np.isnan(delay)
    return float(np.isinf(delay[sent]).mean()) if sent.any() else math.nan


def summarise(
    table: pd.DataFrame,
    *,
    settle_from_s: float | None = None,
    band: tuple[float, float] | None = None,
    brake_time_s: float | None = None,
    length_m: float,
    standstill_m: float,
) -> dict[str, Any]:
    """Summary metrics of one run: convergence time, speed changes, gaps, time-to-collision,
    time below the standstill margin ``standstill_m``, guard interventions, late and lost
    beacons, energy, capacity and (with ``brake_time_s``) the last vehicle's reaction time."""
    f = _followers(table)
    settled = f if settle_from_s is None else f[f["time_s"] >= settle_from_s]
    mean_gap = float(settled["gap"].mean()) if len(settled) else math.nan
    out: dict[str, Any] = {
        "steps": int(table["step"].nunique()) if len(table) else 0,
        "convergence_time_s": convergence_time_s(table, band=band),
        "speed_changes": speed_changes(table),
        "mean_gap_m": float(f["gap"].mean()) if len(f) else math.nan,
        "settled_mean_gap_m": mean_gap,
        "min_gap_m": float(f["gap"].min()) if len(f) else math.nan,
        "min_time_to_collision_s": time_to_collision_min_s(table),
        "standstill_m": standstill_m,
        "time_below_standstill_s": time_below_standstill_s(table, standstill_m),
        "guard_interventions_per_vehicle_hour": guard_interventions_per_vehicle_hour(table),
        "beacons_late_share": beacons_late_share(table),
        "beacons_lost_share": beacons_lost_share(table),
        "fuel_g": float(table["fuel_mg_per_s"].sum() * _dt(table) / 1000.0),
        "capacity_veh_per_km_lane": capacity_veh_per_km(mean_gap, length_m),
        "manual_capacity_veh_per_km_lane": capacity_veh_per_km(MANUAL_DRIVING_GAP_M, length_m),
    }
    if brake_time_s is not None:
        out["last_vehicle_reaction_s"] = reaction_time_s(table, brake_time_s)
    return out


def _dt(table: pd.DataFrame) -> float:
    times = np.unique(table["time_s"].to_numpy())
    return float(times[1] - times[0]) if len(times) > 1 else 0.0
