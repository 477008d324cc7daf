"""Network conditions over a run: a scenario's schedule, trace file or seeded generator,
resolved once into a time series and looked up per step."""

from __future__ import annotations

import numpy as np

from safegap import _core
from safegap.scenario import Scenario

__all__ = ["ConditionSource"]


class ConditionSource:
    """The network conditions ``(snr_db, arrival_rate, n_vehicles)`` at any time of a run.

    The scenario's source is resolved once into a piecewise-constant series (times, values);
    :meth:`at` returns the values in force at a time. The SUMO loop hands the series to the
    Rust session, which looks the pieces up by the same rule (the last point at or before
    t + 10⁻⁹ s).
    """

    def __init__(self, scenario: Scenario, *, seed: int = 0) -> None:
        cond = scenario.conditions
        if cond.source == "schedule":
            times = np.array([p.time_s for p in cond.schedule])
            values = np.array([(p.snr_db, p.arrival_rate, p.n_vehicles) for p in cond.schedule])
        elif cond.source == "trace":
            from safegap import traces

            assert cond.trace is not None  # validated with the scenario
            path = scenario.folder / cond.trace
            frame = traces.read_trace_csv(path)
            traces.check_run_trace(frame, path)
            times = frame["time_s"].to_numpy(dtype=float)
            values = frame[["snr_db", "arrival_rate", "n_vehicles"]].to_numpy(dtype=float)
        else:
            from safegap import traces

            frame = traces.generate(
                duration_s=scenario.duration_s, seed=seed, **dict(cond.generator)
            )
            # The generator's settings may let a row fall below what a run needs (e.g.
            # min_vehicles = 1): named as the trace it would write.
            traces.check_run_trace(
                frame, f"{scenario.folder / 'scenario.toml'} [conditions.generator]"
            )
            times = frame["time_s"].to_numpy(dtype=float)
            values = frame[["snr_db", "arrival_rate", "n_vehicles"]].to_numpy(dtype=float)
        self.times = times
        self.values = values
        #: The vehicle count of each piece as the whole number it is.
        self.n_vehicles = [round(n) for n in values[:, 2]]
        # The look-up rule (the last piece at or before t + 10⁻⁹ s) is the core's, the one the
        # SUMO session applies.
        self._series = _core.ConditionSeries(
            times=times,
            snr_db=values[:, 0],
            arrival_rate=values[:, 1],
            n_vehicles=self.n_vehicles,
        )

    def pieces(self, times_s: np.ndarray) -> np.ndarray:
        """The piece in force at each of ``times_s``: the index of the last point at or before
        it (the first point before the series starts)."""
        return self._series.pieces(np.asarray(times_s, dtype=float))

    def series(self, times_s: np.ndarray) -> np.ndarray:
        """The conditions at each of ``times_s``: an array of shape (len, 3) whose columns are
        snr_db, arrival_rate and n_vehicles."""
        return self.values[self.pieces(times_s)]

    def at(self, time_s: float) -> tuple[float, float, int]:
        """The conditions in force at ``time_s``: the last point at or before it."""
        return self._series.at(float(time_s))
