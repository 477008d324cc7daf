"""safegap.MarkovPredictor and safegap.model_file_info from Python."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import safegap
from safegap import InvalidParameterError, MarkovPredictor, ModelFileError, traces


@pytest.fixture(scope="module")
def snr() -> np.ndarray:
    return traces.generate_trace(20_000, seed=1)["snr_db"].to_numpy()


@pytest.fixture(scope="module")
def fitted(snr: np.ndarray) -> MarkovPredictor:
    p = MarkovPredictor(low=5.0, high=30.0)
    p.fit(snr[:16_000])
    return p


def test_rows_are_distributions_for_seen_and_unseen_histories(fitted: MarkovPredictor) -> None:
    kinds = set()
    for a in range(8):
        for b in range(8):
            row = fitted.transition_row([a, b])
            assert row.shape == (8,)
            assert row.sum() == pytest.approx(1.0, abs=1e-12)
            assert (row >= 0).all()
            kinds.add(fitted.smoothed_row([a, b]) is None)
    assert kinds == {True, False}


def test_zeta_limits(snr: np.ndarray) -> None:
    hard = MarkovPredictor(low=5.0, high=30.0, zeta=float("-inf"), epochs=1)
    hard.fit(snr[:4_000])
    soft = MarkovPredictor(low=5.0, high=30.0, zeta=-1e-4, epochs=1)
    soft.fit(snr[:4_000])
    h = hard.recent_levels
    raw = hard.frequency_row(h)
    assert raw is not None
    np.testing.assert_array_equal(hard.smoothed_row(h), raw)
    smoothed = soft.smoothed_row(h)
    assert smoothed is not None
    # In the fitted data this history was never followed by some levels (frequency row: 0);
    # with zeta close to 0 the smoothed row puts most of its mass there.
    unseen = raw == 0
    assert unseen.any()
    assert smoothed[unseen].sum() > 0.5


def test_predictor_beats_persistence_on_held_out_data(
    fitted: MarkovPredictor, snr: np.ndarray
) -> None:
    held = snr[16_000:]
    persistence = fitted.evaluate(held, source="persistence")
    predictor = fitted.evaluate(held, source="predictor")
    assert predictor["samples"] == len(held) - 2
    assert predictor["log_loss"] < persistence["log_loss"]
    assert predictor["top1"] >= persistence["top1"]
    assert fitted.metrics["tv_distance_mean_seen"] < 0.05


def test_worst_case_and_prediction(fitted: MarkovPredictor, snr: np.ndarray) -> None:
    history = snr[16_000:16_010]
    nxt = fitted.predict_next(history)
    assert nxt.sum() == pytest.approx(1.0)
    np.testing.assert_array_equal(nxt, fitted.predict_next(list(history)))
    values = [
        fitted.worst_case(history, horizon_steps=h, direction="low_is_worse")
        for h in (1, 5, 20, 60)
    ]
    assert values == sorted(values, reverse=True)
    # The worst value is the lower edge of a level for "low is worse".
    level = fitted.level_of(values[-1])
    assert values[-1] == pytest.approx(fitted.level_worst_value(level, direction="low_is_worse"))
    assert fitted.level_value(level) > values[-1]
    high = fitted.worst_case(history, horizon_steps=60, direction="high_is_worse")
    assert high > values[-1]


def test_observe_updates_counts(fitted: MarkovPredictor, snr: np.ndarray) -> None:
    p = MarkovPredictor(low=5.0, high=30.0, epochs=5)
    p.fit(snr[:1_000])
    h = p.recent_levels
    before = p.history_count(h)
    p.observe(float(snr[1_000]))
    assert p.history_count(h) == before + 1
    assert p.transitions == 999


def test_save_load_and_model_file_info(fitted: MarkovPredictor, tmp_path: Path) -> None:
    path = tmp_path / "predictor.json"
    fitted.save(path)
    loaded = MarkovPredictor.load(path)
    for h in ([0, 0], [3, 4], [7, 7]):
        np.testing.assert_array_equal(loaded.transition_row(h), fitted.transition_row(h))
    info = safegap.model_file_info(path)
    assert info["format"] == "safegap-model"
    assert info["version"] == 1
    assert info["kind"] == "predictor"
    assert info["architecture"]["hidden"] == [32, 32, 32]
    assert info["architecture"]["output"] == "softmax"
    assert "tv_distance_mean_seen" in info["metrics"]
    assert info["provenance"]["command"].startswith("MarkovPredictor(order=2")

    text = path.read_text()
    bad = tmp_path / "bad.json"
    bad.write_text(text[: len(text) // 3])
    with pytest.raises(ModelFileError, match="not valid JSON"):
        safegap.model_file_info(bad)
    with pytest.raises(ModelFileError):
        MarkovPredictor.load(bad)
    doc = json.loads(text)
    doc["version"] = 99
    bad.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match="version"):
        MarkovPredictor.load(bad)
    with pytest.raises(ModelFileError, match="cannot read"):
        safegap.model_file_info(tmp_path / "missing.json")


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"order": 0}, "order"),
        ({"order": -1}, "order"),
        ({"levels": 1}, "levels"),
        ({"zeta": 0.5}, "zeta"),
        ({"low": 30.0}, "high"),
        ({"hidden": (0,)}, "hidden"),
        ({"learning_rate": -1.0}, "learning_rate"),
    ],
)
def test_invalid_constructor_arguments(kwargs: dict[str, float], name: str) -> None:
    args: dict = {"low": 5.0, "high": 30.0, **kwargs}
    with pytest.raises(InvalidParameterError) as info:
        MarkovPredictor(**args)
    assert info.value.parameter == name


def test_invalid_call_arguments(fitted: MarkovPredictor) -> None:
    with pytest.raises(InvalidParameterError, match="horizon_steps"):
        fitted.worst_case([10.0, 11.0], horizon_steps=0)
    with pytest.raises(InvalidParameterError, match="threshold"):
        fitted.worst_case([10.0, 11.0], horizon_steps=3, threshold=1.5)
    with pytest.raises(InvalidParameterError, match="direction"):
        fitted.worst_case([10.0, 11.0], horizon_steps=3, direction="up")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="history_values"):
        fitted.predict_next([10.0])
    with pytest.raises(InvalidParameterError, match="history_levels"):
        fitted.transition_row([0, 8])
    with pytest.raises(InvalidParameterError, match="level"):
        fitted.level_value(-1)
    with pytest.raises(InvalidParameterError, match="value"):
        fitted.level_of(float("nan"))
    with pytest.raises(InvalidParameterError, match="source"):
        fitted.evaluate([1.0, 2.0, 3.0], source="oracle")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="predictor"):
        MarkovPredictor(low=0.0, high=1.0).save("never.json")


def test_condition_predictors_give_the_worst_conditions_over_a_horizon() -> None:
    trace = traces.generate_trace(6_000, seed=2)
    c = safegap.ConditionPredictors(epochs=50)
    c.fit(
        snr_db=trace["snr_db"].to_numpy(),
        arrival_rate=trace["arrival_rate"].to_numpy(),
        n_vehicles=trace["n_vehicles"].to_numpy(dtype=float),
    )
    short = c.worst_conditions_recent(horizon_steps=1)
    long = c.worst_conditions_recent(horizon_steps=50)
    assert long[0] <= short[0]  # SNR: low is worse
    assert long[1] >= short[1]  # arrival rate: high is worse
    assert long[2] >= short[2]  # vehicles: high is worse
    assert isinstance(long[2], int)
    tail = trace.iloc[-10:]
    explicit = c.worst_conditions(
        tail["snr_db"], tail["arrival_rate"], tail["n_vehicles"].astype(float), horizon_steps=50
    )
    assert explicit == long
    c.observe(3.0, 70.0, 20)
    assert c.worst_conditions_recent(horizon_steps=1)[0] <= short[0]
    with pytest.raises(InvalidParameterError, match=r"snr_db\.high"):
        safegap.ConditionPredictors(snr_db=(10.0, 5.0))
