"""The condition series: the core's look-up rule, seen from Python."""

from __future__ import annotations

import numpy as np
import pytest

from safegap import InvalidParameterError, _core


def _series() -> _core.ConditionSeries:
    return _core.ConditionSeries(
        times=np.array([0.0, 5.0, 7.5]),
        snr_db=np.array([20.0, 10.0, 15.0]),
        arrival_rate=np.array([2.0, 4.0, 3.0]),
        n_vehicles=[6, 8, 7],
    )


def test_pieces_follow_the_last_point_at_or_before_each_time() -> None:
    s = _series()
    assert len(s) == 3
    got = s.pieces(np.array([-1.0, 0.0, 4.999, 5.0 - 1e-10, 5.0, 7.4, 7.5, 100.0]))
    np.testing.assert_array_equal(got, [0, 0, 0, 1, 1, 1, 2, 2])
    assert s.at(6.0) == (10.0, 4.0, 8)
    assert s.at(-3.0) == (20.0, 2.0, 6)


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"times": [0.0, -1.0]}, "condition_times"),
        ({"n_vehicles": [6, 0, 7]}, "n_vehicles"),
        ({"n_vehicles": [6, 2**70, 7]}, "n_vehicles"),
        ({"snr_db": [20.0, 10.0]}, "snr_db, arrival_rate, n_vehicles"),
        ({"arrival_rate": [2.0, -4.0, 3.0]}, "arrival_rate"),
    ],
)
def test_bad_series_name_the_parameter(kwargs: dict, parameter: str) -> None:
    base = {
        "times": [0.0, 5.0, 7.5],
        "snr_db": [20.0, 10.0, 15.0],
        "arrival_rate": [2.0, 4.0, 3.0],
        "n_vehicles": [6, 8, 7],
    }
    if "times" in kwargs:
        base = {k: v[:2] for k, v in base.items()}
    with pytest.raises(InvalidParameterError) as info:
        _core.ConditionSeries(**{**base, **kwargs})
    assert info.value.parameter == parameter
