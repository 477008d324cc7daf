"""Message delays in the SUMO loop, drawn from the Monte Carlo simulator of the network."""

from __future__ import annotations

import numpy as np

from safegap.network import network_model, simulate_delays
from safegap.scenario import Scenario

__all__ = ["DelaySampler"]


class DelaySampler:
    """Draws message delays for the current network conditions.

    For each distinct condition (SNR rounded to 0.1 dB, arrival rate to 3 significant digits)
    the network's Monte Carlo simulator is run once for ``communication.delay_samples`` delays;
    each draw picks from that sample uniformly at random. ``communication.delays``:

    - ``"simulated"``: the simulated delays as they are;
    - ``"within_bound"``: only delays at or below the exact bound at the controller's violation
      probability (the condition under which IDC's guarantee holds);
    - ``"none"``: every delay is zero.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        rng: np.random.Generator,
        seed: int = 0,
        epsilon: float = 0.01,
    ) -> None:
        self.scenario = scenario
        self.rng = rng
        self.seed = seed
        self.epsilon = epsilon
        self._pools: dict[tuple[float, float, int], np.ndarray] = {}
        # The pool of the last exact (snr_db, arrival_rate, n_vehicles) asked for: draw() is
        # called twice per SUMO step with conditions that rarely change, and building the
        # rounded key (string formatting) costs more than the draw itself.
        self._last: tuple[tuple[float, float, int], np.ndarray] | None = None

    def pool(self, snr_db: float, arrival_rate: float, n_vehicles: int) -> np.ndarray:
        """The simulated delays (s) for these conditions (computed once, then cached)."""
        key = (round(snr_db, 1), float(f"{arrival_rate:.3g}"), int(n_vehicles))
        pool = self._pools.get(key)
        if pool is None:
            com = self.scenario.communication
            model = network_model(
                self.scenario.network, snr_db=key[0], arrival_rate=key[1], n_vehicles=key[2]
            )
            pool = np.asarray(
                simulate_delays(
                    model,
                    com.delay_samples,
                    self.seed + len(self._pools),
                    saturated=com.saturated,
                ),
                dtype=float,
            )
            if com.delays == "within_bound":
                pool = pool[pool <= model.delay_bound(self.epsilon)]
            if pool.size == 0:
                pool = np.zeros(1)
            self._pools[key] = pool
        return pool

    def draw(self, n: int, snr_db: float, arrival_rate: float, n_vehicles: int) -> np.ndarray:
        """``n`` delays (s) for the given conditions."""
        if self.scenario.communication.delays == "none":
            return np.zeros(n)
        args = (snr_db, arrival_rate, n_vehicles)
        last = self._last
        if last is not None and last[0] == args:
            pool = last[1]
        else:
            pool = self.pool(snr_db, arrival_rate, n_vehicles)
            self._last = (args, pool)
        return pool[self.rng.integers(0, pool.size, size=n)]
