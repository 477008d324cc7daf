"""A scenario's network description turned into the core's delay-model objects."""

from __future__ import annotations

from typing import Any

from safegap import _core
from safegap.scenario import Network

__all__ = ["network_model", "simulate_delays"]


def network_model(network: Network, *, snr_db: float, arrival_rate: float, n_vehicles: int) -> Any:
    """The exact delay model of ``network`` under the given conditions.

    ``cellular``: :class:`safegap.CellularV2V` with ``network.params`` (its contention model
    has no SNR). ``mmwave``: :class:`safegap.MmWaveChain`. ``hybrid``: :class:`safegap.Hybrid`
    of the two, with ``params.cellular`` and ``params.mmwave`` tables for the components and
    the rest (``mmwave_share``, ``combine``) for the hybrid. The components carry the vehicle's
    total arrival rate; the hybrid applies the split.
    """
    params = dict(network.params)
    common = {"n_vehicles": int(n_vehicles), "arrival_rate": float(arrival_rate)}
    if network.kind == "cellular":
        return _core.CellularV2V(**common, **params)
    if network.kind == "mmwave":
        return _core.MmWaveChain(**common, snr_db=float(snr_db), **params)
    cellular = _core.CellularV2V(**common, **dict(params.pop("cellular", {})))
    mmwave = _core.MmWaveChain(**common, snr_db=float(snr_db), **dict(params.pop("mmwave", {})))
    return _core.Hybrid(cellular=cellular, mmwave=mmwave, **params)


def simulate_delays(model: Any, samples: int, seed: int, *, saturated: bool = False) -> Any:
    """``samples`` message delays (s) from the model's Monte Carlo simulator: delivered packets
    for cellular (``saturated``: the other stations always backlogged), virtual delays at slot
    boundaries for mmWave and hybrid."""
    if isinstance(model, _core.CellularV2V):
        return model.simulate(packets=samples, seed=seed, saturated=saturated)
    return model.simulate(slots=samples, seed=seed)
