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
    "MANUAL_DRIVING_GAP_M",
    "capacity_veh_per_km",
    "convergence_time_s",
    "reaction_time_s",
    "speed_changes",
    "summarise",
    "time_to_collision_min_s",
]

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


def reaction_time_s(table: pd.DataFrame, brake_time_s: float) -> float:
    """Time from the leader's urgent brake until the last vehicle starts to brake hard
    (deceleration beyond 1 m/s²). NaN if it never does."""
    last = table[table["index"] == table["index"].max()]
    after = last[(last["time_s"] >= brake_time_s) & (last["acceleration"] < -1.0)]
    if after.empty:
        return math.nan
    return float(after["time_s"].iloc[0] - brake_time_s)


def summarise(
    table: pd.DataFrame,
    *,
    settle_from_s: float | None = None,
    band: tuple[float, float] | None = None,
    brake_time_s: float | None = None,
    length_m: float,
) -> dict[str, Any]:
    """Summary metrics of one run: convergence time, speed changes, gaps, time-to-collision,
    energy, capacity and (with ``brake_time_s``) the last vehicle's reaction time."""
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
