"""Controllers by name, built from a scenario's parameters.

``idc`` and ``idc-no-prediction`` are the Intelligent Distance Control with and without the
Markov-chain parameter predictor, ``idc-paper`` the paper's Algorithm 2 as published (no safety
guard: ``guard = "none"``); ``scdc`` and ``vcdc`` the sensor-only baselines. Each is built
with the platoon's physical limits and the scenario's ``[controllers.<name>]`` table, whose keys
are the controller's keyword arguments (``[controllers.idc]`` serves both IDC variants).

IDC's delay bound is the core's ``bound = "auto"`` unless the scenario sets ``bound``: the
shipped neural surrogate of the network's kind for a default-parameter network, the exact bound
of the scenario's own template otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from safegap import _core
from safegap.conditions import ConditionSource
from safegap.scenario import Scenario, ScenarioError
from safegap.sumo.network import network_template

__all__ = ["fit_predictor", "make_controller"]


def make_controller(name: str, scenario: Scenario, *, seed: int = 0) -> Any:
    """The Rust controller ``name`` with the scenario's platoon limits and parameters."""
    p = scenario.platoon
    params = scenario.controller_params(name)
    limits = {"accel": p.max_accel_mps2, "max_brake": p.max_brake_mps2, "v_max": p.v_max_mps}
    try:
        if name in ("idc", "idc-no-prediction", "idc-paper"):
            return _idc(name, scenario, params, limits, seed)
        if name == "scdc":
            return _core.Scdc(**{**limits, "seed": seed, **params})
        if name == "vcdc":
            return _core.Vcdc(**{**limits, "seed": seed, **params})
    except TypeError as exc:
        raise ScenarioError(
            str(scenario.folder / "scenario.toml"), f"controllers.{name}", str(exc)
        ) from exc
    raise ScenarioError("(arguments)", "controller", f"{name!r} is not a safegap controller")


def _idc(
    name: str, scenario: Scenario, params: dict[str, Any], limits: dict[str, float], seed: int
) -> Any:
    snr, lam, n = ConditionSource(scenario, seed=0).at(0.0)
    template = network_template(scenario.network, snr_db=snr, arrival_rate=lam, n_vehicles=n)
    kwargs: dict[str, Any] = {
        **limits,
        "decel": -scenario.platoon.max_decel_mps2,
        "network": template,
        **params,
    }
    prediction = dict(kwargs.pop("prediction", {}))
    if name == "idc-paper":
        kwargs["guard"] = "none"
    if name == "idc-no-prediction":
        kwargs["predictor"] = None
    else:
        kwargs["predictor"] = fit_predictor(scenario, seed=seed, **prediction)
    # Without a scenario `bound`, the core's "auto": the shipped surrogate for a default network
    # template, the exact bound of the scenario's own template otherwise.
    return _core.Idc(**kwargs)


def fit_predictor(
    scenario: Scenario,
    *,
    seed: int = 0,
    training_duration_s: float | None = None,
    order: int | None = None,
    levels: int | None = None,
    zeta: float | None = None,
) -> Any:
    """Markov predictors of the three network conditions, fitted on an earlier drive.

    The training history is the scenario's own condition source sampled at the step length
    over ``training_duration_s`` (default: the scenario's duration), with another seed than the
    run's (for a generated source, a different drive on the same road). Each condition is
    discretised into ``levels`` bins spanning its training range.
    """
    dt = scenario.step_length_s
    duration = training_duration_s or scenario.duration_s
    source = ConditionSource(scenario, seed=seed + 1_000_003)
    history = source.series(np.arange(0.0, duration, dt))
    # Bins span the training range, widened on the benign side only: the worst-case value of a
    # level is its bin's edge on the severe side, so the severe edge stays at the worst value
    # actually seen (a widened edge would invent a worse condition, e.g. one vehicle more).
    ranges = {}
    for j, (key, low_is_worse) in enumerate(
        (("snr_db", True), ("arrival_rate", False), ("n_vehicles", False))
    ):
        lo, hi = float(history[:, j].min()), float(history[:, j].max())
        pad = max(0.05 * (hi - lo), 0.05 * max(abs(hi), 1.0))
        ranges[key] = (lo, hi + pad) if low_is_worse else (max(lo - pad, 0.0), hi)
    # Omitted settings take the core's defaults (ConditionPredictors.defaults()).
    predictors = _core.ConditionPredictors(
        **ranges, order=order, levels=levels, zeta=zeta, seed=seed
    )
    predictors.fit(snr_db=history[:, 0], arrival_rate=history[:, 1], n_vehicles=history[:, 2])
    return predictors
