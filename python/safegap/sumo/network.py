"""A scenario's network description turned into the core's delay-model objects.

The scenario's ``[network]`` table gives a *template* (the kind and its fixed parameters); the
core's network profile fills in each moment's conditions and decides whatever the template
leaves open (an mmWave template without ``hops`` is the one-hop predecessor → follower link).
The same profile gives IDC's planned bound (``Idc(network=template)``) and the delay pools
drawn in the loop (:func:`network_model`), so the two always describe the same link.
"""

from __future__ import annotations

from typing import Any

from safegap import _core
from safegap.scenario import Network

__all__ = ["network_model", "network_template", "simulate_delays"]


def network_template(
    network: Network, *, snr_db: float, arrival_rate: float, n_vehicles: int
) -> Any:
    """The template of ``network``: a model object carrying the scenario's parameters, built at
    the given conditions (which the profile replaces with each moment's; they only have to be
    valid for the parameters, e.g. enough vehicles for an explicit hop count).

    ``cellular``: :class:`safegap.CellularV2V` with ``network.params``. ``mmwave``:
    :class:`safegap.MmWaveChain`. ``hybrid``: :class:`safegap.Hybrid` of the two, with
    ``params.cellular`` and ``params.mmwave`` tables for the components and the rest
    (``mmwave_share``, ``combine``) for the hybrid.
    """
    params = dict(network.params)
    common = {"n_vehicles": int(n_vehicles), "arrival_rate": float(arrival_rate)}
    try:
        if network.kind == "cellular":
            return _core.CellularV2V(**common, **params)
        if network.kind == "mmwave":
            return _core.MmWaveChain(**common, snr_db=float(snr_db), **params)
        cellular = _core.CellularV2V(**common, **dict(params.pop("cellular", {})))
        mmwave = _core.MmWaveChain(**common, snr_db=float(snr_db), **dict(params.pop("mmwave", {})))
        return _core.Hybrid(cellular=cellular, mmwave=mmwave, **params)
    except TypeError as exc:
        # An unknown or misspelt key of [network.params]: the scenario's, not a controller's.
        from safegap.scenario import ScenarioError

        raise ScenarioError(
            "scenario.toml", "network.params", f"{exc} (network.kind = {network.kind!r})"
        ) from exc


def network_model(network: Network, *, snr_db: float, arrival_rate: float, n_vehicles: int) -> Any:
    """The exact delay model of ``network`` under the given conditions, built by the core's
    network profile from :func:`network_template`."""
    conditions = {"snr_db": snr_db, "arrival_rate": arrival_rate, "n_vehicles": n_vehicles}
    return _core.network_model(network_template(network, **conditions), **conditions)


def simulate_delays(model: Any, samples: int, seed: int, *, saturated: bool = False) -> Any:
    """``samples`` message delays (s) from the model's Monte Carlo simulator: delivered packets
    for cellular (``saturated``: the other stations always backlogged), virtual delays at slot
    boundaries for mmWave and hybrid."""
    if isinstance(model, _core.CellularV2V):
        return model.simulate(packets=samples, seed=seed, saturated=saturated)
    return model.simulate(slots=samples, seed=seed)
