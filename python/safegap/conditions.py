"""Network conditions over a run: a scenario's schedule, trace file or seeded generator,
resolved once into a time series and looked up per step."""

from __future__ import annotations

import math

import numpy as np

from safegap.scenario import Scenario

__all__ = ["ConditionSource"]


class ConditionSource:
    """The network conditions ``(snr_db, arrival_rate, n_vehicles)`` at any time of a run.

    The scenario's source is resolved once into a piecewise-constant series (times, values);
    :meth:`at` returns the values in force at a time.
    """

    def __init__(self, scenario: Scenario, *, seed: int = 0) -> None:
        cond = scenario.conditions
        if cond.source == "schedule":
            times = np.array([p.time_s for p in cond.schedule])
            values = np.array([(p.snr_db, p.arrival_rate, p.n_vehicles) for p in cond.schedule])
        elif cond.source == "trace":
            from safegap import traces

            assert cond.trace is not None  # validated with the scenario
            frame = traces.read_csv(scenario.folder / cond.trace)
            times = frame["time_s"].to_numpy(dtype=float)
            values = frame[["snr_db", "arrival_rate", "n_vehicles"]].to_numpy(dtype=float)
        else:
            from safegap import traces

            frame = traces.generate(
                duration_s=scenario.duration_s, seed=seed, **dict(cond.generator)
            )
            times = frame["time_s"].to_numpy(dtype=float)
            values = frame[["snr_db", "arrival_rate", "n_vehicles"]].to_numpy(dtype=float)
        self.times = times
        self.values = values
        # at() is called once per SUMO step with times that mostly stay in the same piece: the
        # last piece found, as (lower edge, upper edge, values), answers those without a search.
        self._piece: tuple[float, float, tuple[float, float, int]] | None = None

    def series(self, times_s: np.ndarray) -> np.ndarray:
        """The conditions at each of ``times_s``: an array of shape (len, 3) whose columns are
        snr_db, arrival_rate and n_vehicles."""
        idx = np.searchsorted(self.times, np.asarray(times_s) + 1e-9, side="right") - 1
        return self.values[np.maximum(idx, 0)]

    def at(self, time_s: float) -> tuple[float, float, int]:
        """The conditions in force at ``time_s``: the last point at or before it."""
        x = time_s + 1e-9
        piece = self._piece
        if piece is not None and piece[0] <= x < piece[1]:
            return piece[2]
        i = int(np.searchsorted(self.times, x, side="right")) - 1
        snr, lam, n = self.values[max(i, 0)]
        found = (float(snr), float(lam), round(n))
        # The piece holds for times[i] <= x < times[i + 1] (x < times[0] when i = -1).
        lo = float(self.times[i]) if i >= 0 else -math.inf
        hi = float(self.times[i + 1]) if i + 1 < len(self.times) else math.inf
        self._piece = (lo, hi, found)
        return found
