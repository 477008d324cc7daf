"""Message delays in the SUMO loop, drawn from the Monte Carlo simulator."""

from __future__ import annotations

import numpy as np

from safegap.scenario import Scenario

__all__ = ["DelaySampler"]


class DelaySampler:
    """Draws message delays for the current network conditions."""

    def __init__(self, scenario: Scenario, *, rng: np.random.Generator, seed: int = 0) -> None:
        self.scenario = scenario
        self.rng = rng
        self.seed = seed

    def draw(self, n: int, snr_db: float, arrival_rate: float, n_vehicles: int) -> np.ndarray:
        raise NotImplementedError("Monte Carlo delay sampling is not wired in yet")
