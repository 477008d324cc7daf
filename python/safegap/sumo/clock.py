"""The one clock of every SUMO coupling: SUMO's own time of the states it reports."""

from __future__ import annotations

from typing import Any

__all__ = ["state_time"]


def state_time(traci: Any, dt: float) -> float:
    """SUMO's time of the vehicle states ``traci`` (libsumo or TraCI) reports now, s: the time
    its outputs (FCD and the others) stamp them with. After a ``simulationStep()``,
    ``simulation.getTime()`` is already the *next* step's time, one step length ``dt`` after
    the step whose states are reported. Rounded to the microsecond (SUMO counts time in integer
    milliseconds)."""
    return round(traci.simulation.getTime() - dt, 6)
