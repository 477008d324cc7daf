"""The Python face of the mmWave chain: arguments, arrays, errors, soundness against simulation."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

import safegap
from safegap.cli import main


@pytest.fixture(scope="module")
def chain() -> safegap.MmWaveChain:
    return safegap.MmWaveChain(n_vehicles=10, arrival_rate=20_000.0)


def test_scalar_and_array_arguments_agree(chain: safegap.MmWaveChain) -> None:
    d = np.array([[0.0, 0.5e-3], [1e-3, 2e-3]])
    eps = chain.violation_probability(d)
    assert isinstance(eps, np.ndarray)
    assert eps.shape == d.shape
    assert chain.violation_probability(1e-3) == pytest.approx(eps[1, 0], rel=1e-12)
    assert np.all(np.diff(eps.ravel()) <= 0.0)
    assert np.all((eps >= 0.0) & (eps <= 1.0))


def test_delay_bound_is_a_multiple_of_the_slot_and_monotone(chain: safegap.MmWaveChain) -> None:
    bounds = [chain.delay_bound(e) for e in (1e-1, 1e-3, 1e-6)]
    assert bounds == sorted(bounds)
    for b in bounds:
        assert b / chain.slot_s == pytest.approx(round(b / chain.slot_s), abs=1e-9)
        assert chain.violation_probability(b) <= 1e-1
    assert 0.0 < chain.mean_delay_bound_s < bounds[1]


def test_bound_is_above_the_simulated_tail() -> None:
    m = safegap.MmWaveChain(n_vehicles=5, arrival_rate=40_000.0, shadowing_db=8.7)
    sample = m.simulate(slots=100_000, seed=3)
    assert sample.shape == (100_000,)
    xs = np.unique(sample)
    checked = 0
    for d in xs:
        beyond = int(np.count_nonzero(sample > d))
        if beyond < 100:
            break
        assert m.violation_probability(float(d)) >= beyond / sample.size
        checked += 1
    assert checked >= 3
    # The simulated mean stays below the mean-delay bound.
    assert sample.mean() <= m.mean_delay_bound_s


def test_qhat_is_a_decreasing_transform(chain: safegap.MmWaveChain) -> None:
    q = [chain.qhat(t) for t in (0.0, 1e-5, 1e-4, 1e-3)]
    assert q[0] == pytest.approx(1.0)
    assert all(a > b for a, b in itertools.pairwise(q))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_vehicles": 1}, "n_vehicles"),
        ({"n_vehicles": -3}, "n_vehicles"),
        ({"arrival_rate": float("nan")}, "arrival_rate"),
        ({"hops": 10}, "hops"),
        ({"self_interference": 2.0}, "self_interference"),
        ({"kernel": "paper"}, "kernel"),
        ({"kernel": "yang", "heterogeneous": "product"}, "heterogeneous"),
    ],
)
def test_invalid_arguments_name_the_parameter(kwargs: dict[str, object], name: str) -> None:
    args: dict[str, object] = {"n_vehicles": 10, "arrival_rate": 1000.0, **kwargs}
    with pytest.raises(safegap.InvalidParameterError) as info:
        safegap.MmWaveChain(**args)  # type: ignore[arg-type]
    assert info.value.parameter == name
    assert name in str(info.value)


def test_overload_is_unstable_and_bad_queries_are_rejected(chain: safegap.MmWaveChain) -> None:
    heavy = safegap.MmWaveChain(n_vehicles=10, arrival_rate=1e6)
    assert heavy.utilisation > 1.0
    with pytest.raises(safegap.UnstableError):
        heavy.delay_bound(1e-3)
    with pytest.raises(safegap.UnstableError):
        heavy.simulate(slots=10)
    with pytest.raises(safegap.InvalidParameterError):
        chain.delay_bound(0.0)
    with pytest.raises(safegap.InvalidParameterError):
        chain.violation_probability(np.array([1e-3, -1.0]))
    with pytest.raises(safegap.InvalidParameterError):
        chain.simulate(slots=0)


def test_cli_prints_bounds(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["bound", "mmwave", "--arrival-rate", "20000", "--epsilon", "1e-3", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "mmwave"
    assert out["hops"] == 9
    chain = safegap.MmWaveChain(n_vehicles=10, arrival_rate=20_000.0)
    assert out["delay_bound_s"] == chain.delay_bound(1e-3)
    assert main(["bound", "mmwave", "--arrival-rate", "1e7"]) == 2
