"""The network a scenario describes: one core profile for IDC's bound and the loop's delays."""

from __future__ import annotations

import numpy as np
import pytest

import safegap
from safegap.scenario import load_scenario
from safegap.sumo.controllers import make_controller
from safegap.sumo.network import network_model, network_template


def test_mmwave_scenario_without_hops_plans_and_draws_for_the_same_one_hop_link() -> None:
    # Regression: the delay pools used to be drawn from an (n − 1)-hop leader-to-tail chain
    # while IDC planned with a one-hop bound.
    sc = load_scenario(
        "straight",
        {"network.kind": "mmwave", "network.params": {}, "controllers.idc.bound": "exact"},
    )
    model = network_model(sc.network, snr_db=15.0, arrival_rate=20.0, n_vehicles=6)
    assert isinstance(model, safegap.MmWaveChain)
    assert model.hops == 1
    eps = 0.01
    template = network_template(sc.network, snr_db=20.0, arrival_rate=2.0, n_vehicles=6)
    planned = safegap.Idc(network=template, bound="exact")
    decision = planned.step(
        np.array([40.0, 30.0]),
        np.array([10.0, 10.0]),
        np.zeros(2),
        np.array([5.0, 5.0]),
        time_s=0.0,
        dt_s=0.1,
        snr_db=15.0,
        arrival_rate=20.0,
        n_vehicles=6,
    )
    assert decision.delay_bound[1] == pytest.approx(model.delay_bound(eps), rel=1e-12)
    # An explicit hop count is kept for both.
    sc5 = load_scenario("straight", {"network.kind": "mmwave", "network.params": {"hops": 5}})
    assert network_model(sc5.network, snr_db=15.0, arrival_rate=20.0, n_vehicles=6).hops == 5
    assert make_controller("idc-no-prediction", sc) is not None


def test_network_model_rejects_bad_conditions_naming_them() -> None:
    with pytest.raises(safegap.InvalidParameterError, match="n_vehicles"):
        safegap._core.network_model("cellular", snr_db=20.0, arrival_rate=2.0, n_vehicles=-1)
    with pytest.raises(safegap.InvalidParameterError, match="network"):
        safegap._core.network_model("satellite", snr_db=20.0, arrival_rate=2.0, n_vehicles=5)
