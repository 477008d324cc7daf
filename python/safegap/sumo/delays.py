"""Message delays in the SUMO loop: pools drawn from the Monte Carlo simulator of the network.

The pools are built here, once per distinct condition of a run; the per-step draws from them
are made by the Rust session (:class:`safegap._core.PlatoonSession`) with its own seeded
generator.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from safegap.errors import InvalidParameterError
from safegap.scenario import Scenario
from safegap.sumo.network import network_model, simulate_delays

__all__ = ["DelayPools"]


class DelayPools:
    """The pools of simulated message delays of a run, one per distinct network condition.

    For each distinct condition (SNR rounded to 0.1 dB, arrival rate to 3 significant digits)
    the network's Monte Carlo simulator is run once for ``communication.delay_samples`` delays,
    seeded ``seed + k`` for the k-th distinct condition met. ``communication.delays``:

    - ``"simulated"``: the simulated delays as they are;
    - ``"within_bound"``: only delays at or below the exact bound at the controller's violation
      probability (the condition under which IDC's guarantee holds);
    - ``"none"``: no pool is needed (every delay is zero; the runner passes none).
    """

    def __init__(self, scenario: Scenario, *, seed: int = 0, epsilon: float = 0.01) -> None:
        com, net = scenario.communication, scenario.network
        if com.saturated and com.delays == "within_bound" and net.kind in ("cellular", "hybrid"):
            params = net.params if net.kind == "cellular" else net.params.get("cellular", {})
            contention = params.get("contention", "load-aware")
            if contention != "saturated":
                # Delays of a saturated channel kept below the bound of a lightly loaded one:
                # most would be thrown away and the rest would not be that channel's.
                key = "network.params" + ("" if net.kind == "cellular" else ".cellular")
                raise InvalidParameterError(
                    "communication.saturated = true with communication.delays = "
                    f"'within_bound' needs the bound of the same channel: {key}.contention = "
                    f"'saturated' (got {contention!r})",
                    "communication.saturated",
                    "true",
                    f"false, or {key}.contention = 'saturated'",
                )
        self.scenario = scenario
        self.seed = seed
        self.epsilon = epsilon
        self._pools: dict[tuple[float, float, int], np.ndarray] = {}

    @staticmethod
    def key(snr_db: float, arrival_rate: float, n_vehicles: int) -> tuple[float, float, int]:
        """The rounded condition a pool stands for."""
        return (round(snr_db, 1), float(f"{arrival_rate:.3g}"), int(n_vehicles))

    def pool(self, snr_db: float, arrival_rate: float, n_vehicles: int) -> np.ndarray:
        """The simulated delays (s) for these conditions (computed once, then cached)."""
        key = self.key(snr_db, arrival_rate, n_vehicles)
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
                bound = model.delay_bound(self.epsilon)
                pool = pool[pool <= bound]
                if pool.size == 0:
                    raise InvalidParameterError(
                        f"communication.delays = 'within_bound': none of the "
                        f"{com.delay_samples} simulated delays is within the bound {bound:.6g} s "
                        f"at snr_db = {key[0]}, arrival_rate = {key[1]}, n_vehicles = {key[2]}; "
                        "raise communication.delay_samples or use 'simulated'",
                        "communication.delays",
                        "within_bound",
                        "a condition with at least one simulated delay within the bound",
                    )
            self._pools[key] = pool
        return pool

    def for_pieces(
        self, values: np.ndarray, visited: Iterable[int]
    ) -> tuple[list[np.ndarray], list[int | None]]:
        """The pools of a piecewise-constant condition series, for the session.

        ``values`` has one row ``(snr_db, arrival_rate, n_vehicles)`` per piece; ``visited``
        lists the pieces the run's steps fall in, in step order (repeats allowed). Returns the
        distinct pools in the order first met and, per piece, the index of its pool (``None``
        for a piece no step falls in, which gets no pool).
        """
        pools: list[np.ndarray] = []
        index: dict[tuple[float, float, int], int] = {}
        piece_pools: list[int | None] = [None] * len(values)
        for k in visited:
            if piece_pools[k] is not None:
                continue
            snr, lam, n = values[k]
            key = self.key(float(snr), float(lam), round(n))
            if key not in index:
                index[key] = len(pools)
                pools.append(self.pool(*key))
            piece_pools[k] = index[key]
        return pools, piece_pools
