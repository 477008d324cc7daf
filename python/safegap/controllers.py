"""Controllers by name, built from a scenario's parameters.

``idc`` and ``idc-no-prediction`` are the Intelligent Distance Control with and without the
Markov-chain parameter predictor; ``scdc`` and ``vcdc`` the sensor-only baselines. Each is built
with the platoon's physical limits and the scenario's ``[controllers.<name>]`` table, whose keys
are the controller's keyword arguments (``[controllers.idc]`` serves both IDC variants).
"""

from __future__ import annotations

from typing import Any

from safegap import _core
from safegap.network import network_model
from safegap.scenario import Scenario, ScenarioError

__all__ = ["CONTROLLED", "make_controller"]

#: Controllers whose decisions come from safegap's Rust core (the others are SUMO's own).
CONTROLLED = frozenset({"idc", "idc-no-prediction", "scdc", "vcdc"})


def make_controller(name: str, scenario: Scenario, *, seed: int = 0) -> Any:
    """The Rust controller ``name`` with the scenario's platoon limits and parameters."""
    p = scenario.platoon
    params = scenario.controller_params(name)
    limits = {"accel": p.max_accel_mps2, "max_brake": p.max_brake_mps2, "v_max": p.v_max_mps}
    try:
        if name in ("idc", "idc-no-prediction"):
            return _idc(name, scenario, params, limits)
        if name == "scdc":
            return _core.Scdc(**{**limits, "seed": seed, **params})
        if name == "vcdc":
            return _core.Vcdc(**{**limits, "seed": seed, **params})
    except TypeError as exc:
        raise ScenarioError(
            str(scenario.folder / "scenario.toml"), f"controllers.{name}", str(exc)
        ) from exc
    raise ScenarioError("(arguments)", "controller", f"{name!r} is not a safegap controller")


def _idc(name: str, scenario: Scenario, params: dict[str, Any], limits: dict[str, float]) -> Any:
    first = scenario.conditions.schedule[0]
    template = network_model(
        scenario.network,
        snr_db=first.snr_db,
        arrival_rate=first.arrival_rate,
        n_vehicles=first.n_vehicles,
    )
    kwargs: dict[str, Any] = {
        **limits,
        "decel": -scenario.platoon.max_decel_mps2,
        "bound": "exact",
        "network": template,
        **params,
    }
    if name == "idc-no-prediction":
        kwargs["predictor"] = None
    return _core.Idc(**kwargs)
