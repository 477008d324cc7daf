"""The cellular V2V model from Python: API, validation, simulator and the ``bound`` command."""

from __future__ import annotations

import json
import math
from typing import Literal

import numpy as np
import pytest

import safegap
from safegap import CellularV2V, InvalidParameterError, UnstableError
from safegap.cli import main


@pytest.fixture
def model() -> CellularV2V:
    # The paper's table, with its model of the others (always backlogged).
    return CellularV2V(n_vehicles=10, arrival_rate=4.0, contention="saturated")


def test_reference_fixed_point_and_derived_quantities(model: CellularV2V) -> None:
    p_c, p_a = model.fixed_point()
    assert p_c == pytest.approx(0.698, abs=5e-4)
    assert p_a == pytest.approx(0.1246, abs=5e-5)
    assert model.loss_probability == pytest.approx(p_c**6, rel=1e-12)
    assert model.utilisation == pytest.approx(4.0 * model.service_time_mean_s, rel=1e-12)
    assert 0.0 < model.utilisation < 1.0
    # P-K: W = E[S] + λ E[S²] / (2 (1 − ρ)).
    es, var, lam = model.service_time_mean_s, model.service_time_var_s2, 4.0
    pk = es + lam * (var + es * es) / (2.0 * (1.0 - model.utilisation))
    assert model.mean_delay_s == pytest.approx(pk, rel=1e-12)
    assert model.mean_delay_bound_s >= model.mean_delay_s
    assert model.mean_delay_bound("hoeffding") >= model.mean_delay_s
    # The public name is the compiled binding re-exported, not a Python stand-in.
    assert CellularV2V is safegap._core.CellularV2V
    assert "CellularV2V" in safegap.__all__


def test_repr_names_every_parameter(model: CellularV2V) -> None:
    text = repr(model)
    for name in ("n_vehicles=10", "arrival_rate=4.0", "cw_min=4", "collision_model='exact'"):
        assert name in text
    assert model.n_vehicles == 10
    assert model.buffer == 100
    assert model.collision_model == "exact"


def test_poisson_form_changes_the_fixed_point() -> None:
    # The paper's form, with the paper's (saturated) model: fewer collisions than the exact form.
    kw = {"n_vehicles": 10, "arrival_rate": 4.0, "contention": "saturated"}
    exact = CellularV2V(**kw)  # type: ignore[arg-type]
    poisson = CellularV2V(**kw, collision_model="poisson")  # type: ignore[arg-type]
    assert poisson.fixed_point()[0] < exact.fixed_point()[0]
    # Refused with the load-aware default, where the undercount makes the bound optimistic.
    with pytest.raises(InvalidParameterError) as info:
        CellularV2V(n_vehicles=10, arrival_rate=4.0, collision_model="poisson")
    assert info.value.parameter == "collision_model"
    assert "saturated" in str(info.value)


def test_violation_probability_accepts_floats_and_arrays(model: CellularV2V) -> None:
    delays = np.linspace(0.0, 2.0, 41)
    for method in ("mgf", "hoeffding"):
        eps = model.violation_probability(delays, method=method)
        assert isinstance(eps, np.ndarray)
        assert eps.shape == delays.shape
        scalars = [model.violation_probability(float(d), method=method) for d in delays]
        np.testing.assert_array_equal(eps, scalars)
        assert np.all((eps >= 0.0) & (eps <= 1.0))
        assert np.all(np.diff(eps) <= 1e-12)
    grid = model.violation_probability(np.full((2, 3), 0.3))
    assert grid.shape == (2, 3)


@pytest.mark.parametrize("method", ["mgf", "hoeffding"])
@pytest.mark.parametrize("epsilon", [1e-1, 1e-3, 1e-6])
def test_delay_bound_inverts_the_violation_probability(
    model: CellularV2V, method: Literal["mgf", "hoeffding"], epsilon: float
) -> None:
    d = model.delay_bound(epsilon, method=method)
    assert d > 0.0
    assert model.violation_probability(d, method=method) <= epsilon * (1 + 1e-4)
    assert model.violation_probability(0.98 * d, method=method) > epsilon


def test_with_arrival_rate_keeps_the_fixed_point(model: CellularV2V) -> None:
    other = model.with_arrival_rate(6.0)
    assert other.fixed_point() == model.fixed_point()
    assert other.arrival_rate == 6.0
    assert other.delay_bound(1e-3) > model.delay_bound(1e-3)


def test_simulate_is_seeded_and_returns_delays(model: CellularV2V) -> None:
    a = model.simulate(packets=3000, seed=1)
    b = model.simulate(packets=3000, seed=1)
    c = model.simulate(packets=3000, seed=2)
    assert isinstance(a, np.ndarray)
    assert a.dtype == np.float64
    assert a.shape == (3000,)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all(np.isfinite(a))
    assert np.all(a >= model.success_slots * model.slot_s * 0.999)


def test_the_default_is_load_aware_and_above_the_unsaturated_simulation() -> None:
    model = CellularV2V(n_vehicles=6, arrival_rate=3.0)
    assert model.contention == "load-aware"
    assert model.others_busy_probability < 1.0
    delays = np.sort(model.simulate(packets=30_000, seed=9))
    points = delays[: delays.size - 100 : 50]
    empirical = 1.0 - np.searchsorted(delays, points, side="right") / delays.size
    for method in ("mgf", "hoeffding"):
        assert np.all(model.violation_probability(points, method=method) >= empirical), method
    # Below the saturated bound, which assumes the others always busy.
    saturated = CellularV2V(n_vehicles=6, arrival_rate=3.0, contention="saturated")
    assert model.delay_bound(1e-2) < 0.5 * saturated.delay_bound(1e-2)


def test_saturated_simulation_stays_under_the_bound() -> None:
    # The saturated bound against the simulation with the others always backlogged.
    model = CellularV2V(n_vehicles=6, arrival_rate=3.0, contention="saturated")
    delays = np.sort(model.simulate(packets=30_000, seed=9, saturated=True))
    # Every d with at least 100 samples beyond it.
    points = delays[: delays.size - 100 : 50]
    empirical = 1.0 - np.searchsorted(delays, points, side="right") / delays.size
    for method in ("mgf", "hoeffding"):
        bound = model.violation_probability(points, method=method)
        assert np.all(bound >= empirical), method
    # The saturated case is where the bound is informative: its 1e-2 quantile is within 4x.
    q = float(np.quantile(delays, 0.99))
    assert 1.0 <= model.delay_bound(1e-2) / q < 4.0


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"arrival_rate": math.nan}, "arrival_rate"),
        ({"arrival_rate": -1.0}, "arrival_rate"),
        ({"arrival_rate": 0.0}, "arrival_rate"),
        ({"n_vehicles": 1}, "n_vehicles"),
        ({"n_vehicles": -5}, "n_vehicles"),
        ({"last_stage": 2, "max_doublings": 3}, "last_stage"),
        ({"cw_min": 0}, "cw_min"),
        ({"slot_s": -1e-3}, "slot_s"),
        ({"success_slots": math.inf}, "success_slots"),
        ({"collision_slots": 0.0}, "collision_slots"),
        ({"buffer": 0}, "buffer"),
        ({"collision_model": "bogus"}, "collision_model"),
    ],
)
def test_bad_constructor_arguments_name_the_parameter(
    kwargs: dict[str, object], parameter: str
) -> None:
    arguments: dict[str, object] = {"n_vehicles": 10, "arrival_rate": 4.0, **kwargs}
    with pytest.raises(InvalidParameterError) as info:
        CellularV2V(**arguments)  # type: ignore[arg-type]
    assert info.value.parameter == parameter
    assert parameter in str(info.value)
    assert "expected" in str(info.value)


def test_arguments_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        CellularV2V(10, 4.0)  # type: ignore[misc]


@pytest.mark.parametrize("epsilon", [0.0, 1.0, 1.5, -0.1, math.nan])
def test_epsilon_outside_the_open_unit_interval_is_rejected(
    model: CellularV2V, epsilon: float
) -> None:
    with pytest.raises(InvalidParameterError, match=r"epsilon .*\(0, 1\)"):
        model.delay_bound(epsilon)


def test_bad_delays_methods_and_simulation_arguments(model: CellularV2V) -> None:
    with pytest.raises(InvalidParameterError, match="delay_s"):
        model.violation_probability(-1.0)
    with pytest.raises(InvalidParameterError, match="delay_s"):
        model.violation_probability(np.array([0.1, math.nan]))
    with pytest.raises(InvalidParameterError, match="method"):
        model.delay_bound(1e-3, method="chernoff")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="packets"):
        model.simulate(packets=0, seed=1)
    with pytest.raises(InvalidParameterError, match="packets"):
        model.simulate(packets=-3, seed=1)
    with pytest.raises(InvalidParameterError, match="seed"):
        model.simulate(packets=10, seed=-1)
    with pytest.raises(InvalidParameterError, match="arrival_rate"):
        model.with_arrival_rate(math.nan)


@pytest.mark.parametrize("contention", ["load-aware", "saturated"])
def test_overload_is_an_unstable_error_not_nan(contention: str) -> None:
    model = CellularV2V(n_vehicles=10, arrival_rate=50.0, contention=contention)
    assert model.utilisation > 1.0
    with pytest.raises(UnstableError) as info:
        model.delay_bound(1e-3)
    assert info.value.utilisation == pytest.approx(model.utilisation)
    with pytest.raises(UnstableError):
        _ = model.mean_delay_s
    with pytest.raises(UnstableError):
        model.violation_probability(np.array([0.1, 0.2]))
    with pytest.raises(UnstableError):
        model.delay_bound(1e-3, method="hoeffding")
    # An overloaded finite buffer can still be simulated.
    assert model.simulate(packets=200, seed=3).size == 200


def test_bound_command_prints_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["bound", "cellular", "--n-vehicles", "10", "--arrival-rate", "4", "--epsilon", "1e-3"]
    assert main([*argv, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    model = CellularV2V(n_vehicles=10, arrival_rate=4.0)
    assert report["delay_bound_s"] == pytest.approx(model.delay_bound(1e-3), rel=1e-12)
    assert report["mean_delay_s"] == pytest.approx(model.mean_delay_s, rel=1e-12)
    assert report["loss_probability"] == pytest.approx(model.loss_probability, rel=1e-12)
    assert report["utilisation"] == pytest.approx(model.utilisation, rel=1e-12)
    assert main(argv) == 0
    text = capsys.readouterr().out
    for label in ("delay bound", "Pollaczek-Khinchin", "loss probability", "utilisation"):
        assert label in text
    # The contention model is chosen on the command line and reported; load-aware is the default.
    assert main([*argv, "--contention", "saturated", "--json"]) == 0
    worst = json.loads(capsys.readouterr().out)
    assert worst["contention"] == "saturated"
    assert report["contention"] == "load-aware"
    assert 0.0 < report["others_busy_probability"] < worst["others_busy_probability"] == 1.0
    assert report["delay_bound_s"] < worst["delay_bound_s"]
    saturated = CellularV2V(n_vehicles=10, arrival_rate=4.0, contention="saturated")
    assert worst["delay_bound_s"] == pytest.approx(saturated.delay_bound(1e-3), rel=1e-12)


def test_bound_command_reports_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bound", "cellular", "--n-vehicles", "1"]) == 2
    assert "n_vehicles" in capsys.readouterr().err
    assert main(["bound", "cellular", "--arrival-rate", "100"]) == 2
    assert "unstable" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["bound"])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"n_vehicles": 2, "arrival_rate": 1e-9},
        {"n_vehicles": 1000, "arrival_rate": 1e-3},
        {"n_vehicles": 5, "arrival_rate": 3.0, "cw_min": 1, "max_doublings": 0, "last_stage": 0},
        {"n_vehicles": 5, "arrival_rate": 3.0, "collision_slots": 1e-3, "success_slots": 0.5},
        {"n_vehicles": 5, "arrival_rate": 3.0, "buffer": 1},
        {
            "n_vehicles": 30,
            "arrival_rate": 0.1,
            "cw_min": 1024,
            "max_doublings": 16,
            "last_stage": 64,
        },
        # Near capacity at n = 10: utilisation 0.986 saturated (0.876 load-aware), and 0.994
        # load-aware at 7.3 /s (that case runs load-aware under both marks).
        {"n_vehicles": 10, "arrival_rate": 7.2},
        {"n_vehicles": 10, "arrival_rate": 7.3, "contention": "load-aware"},
    ],
)
@pytest.mark.parametrize("contention", ["load-aware", "saturated"])
def test_extreme_parameters_give_finite_non_negative_results(
    kwargs: dict[str, float], contention: str
) -> None:
    model = CellularV2V(**{"contention": contention, **kwargs})  # type: ignore[arg-type]
    values = [
        model.delay_bound(1e-3),
        model.delay_bound(1e-9),
        model.delay_bound(1e-3, method="hoeffding"),
        model.mean_delay_s,
        model.mean_delay_bound_s,
        *model.fixed_point(),
        *model.violation_probability(np.array([0.0, 1e-3, 1.0, 1e3])),
    ]
    assert all(math.isfinite(v) and v >= 0.0 for v in values), values
    assert model.mean_delay_bound_s >= model.mean_delay_s
