"""Python surface of the controllers: safe_distance, Idc, Scdc, Vcdc, PointMassPlatoon."""

from __future__ import annotations

import numpy as np
import pytest

import safegap
from safegap import Idc, InvalidParameterError, PointMassPlatoon, Scdc, Vcdc, safe_distance

DT = 0.1
LENGTH = 4.5
# The paper's load: 4 packets/s per vehicle (cellular at n = 6 is then far from saturation).
CONDITIONS = {"snr_db": 20.0, "arrival_rate": 4.0, "n_vehicles": 6}


def platoon_state(n: int, speed: float, gap: float) -> tuple[np.ndarray, ...]:
    positions = -np.arange(n) * (LENGTH + gap)
    return (
        positions.astype(np.float64),
        np.full(n, speed),
        np.zeros(n),
        np.full(n, LENGTH),
    )


def test_safe_distance_hand_computed_and_broadcast() -> None:
    # 20²/12 + 0.5·20 − 10²/16 + 2
    s = safe_distance(20.0, 10.0, 0.5, b_follower=6.0, b_predecessor=8.0)
    assert isinstance(s, float)
    assert s == pytest.approx(400 / 12 + 10 - 6.25 + 2, rel=1e-12)
    v = np.array([[0.0], [10.0], [20.0]])
    d = np.array([0.1, 0.5])
    out = safe_distance(v, v, d, b_follower=6.0, b_predecessor=6.0, standstill_m=3.0)
    assert out.shape == (3, 2)
    np.testing.assert_allclose(out, v * d + 3.0, rtol=1e-12)
    # Never below the standstill margin, even for a much faster predecessor.
    assert safe_distance(5.0, 30.0, 0.1, b_follower=6.0, b_predecessor=6.0) == 2.0


def test_safe_distance_is_monotone() -> None:
    v = np.linspace(0.0, 40.0, 81)
    s_follower = safe_distance(v, 10.0, 0.2, b_follower=6.0, b_predecessor=6.0)
    s_predecessor = safe_distance(20.0, v, 0.2, b_follower=6.0, b_predecessor=6.0)
    s_delay = safe_distance(20.0, 10.0, v / 40.0, b_follower=6.0, b_predecessor=6.0)
    assert np.all(np.diff(s_follower) >= 0.0)
    assert np.all(np.diff(s_predecessor) <= 0.0)
    assert np.all(np.diff(s_delay) > 0.0)


@pytest.mark.parametrize(
    ("args", "kwargs", "name"),
    [
        ((-1.0, 1.0, 0.1), {}, "v_follower"),
        ((1.0, np.array([1.0, -2.0]), 0.1), {}, "v_predecessor"),
        ((1.0, 1.0, -0.1), {}, "delay_s"),
        ((1.0, 1.0, 0.1), {"b_follower": 0.0}, "b_follower"),
        ((1.0, 1.0, 0.1), {"b_predecessor": -6.0}, "b_predecessor"),
    ],
)
def test_safe_distance_errors_name_the_parameter(
    args: tuple[object, ...], kwargs: dict[str, float], name: str
) -> None:
    full = {"b_follower": 6.0, "b_predecessor": 6.0, **kwargs}
    with pytest.raises(InvalidParameterError) as info:
        safe_distance(*args, **full)
    assert info.value.parameter == name


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        # k1 < k2 is a condition on k2 (its message names the k1 it must exceed).
        ({"k1": 1.2, "k2": 1.2}, "k2"),
        ({"k1": 1.3, "k2": 1.1}, "k2"),
        ({"k1": 0.9}, "k1"),
        ({"accel": 0.0}, "accel"),
        ({"decel": 0.0}, "decel"),
        ({"decel": 0.5}, "decel"),
        ({"violation_probability": 0.0}, "violation_probability"),
        ({"violation_probability": 1.0}, "violation_probability"),
        ({"violation_probability": 1.5}, "violation_probability"),
    ],
)
def test_idc_rejects_invalid_parameters(kwargs: dict[str, float], parameter: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        Idc(bound="fixed", delay_bound_s=0.1, **kwargs)
    assert info.value.parameter == parameter
    assert f"{parameter} = " in str(info.value)


def test_bound_argument_errors() -> None:
    with pytest.raises(InvalidParameterError, match="bound"):
        Idc(bound="magic")
    with pytest.raises(InvalidParameterError, match="delay_bound_s"):
        Idc(bound="fixed")
    # A prescribed delay with a choice that would ignore it is refused.
    for bound in (None, "auto", "exact", "surrogate"):
        with pytest.raises(InvalidParameterError, match="delay_bound_s"):
            Idc(bound=bound, delay_bound_s=0.5)
    with pytest.raises(InvalidParameterError, match="network"):
        Idc(bound="exact", network="satellite")


@pytest.mark.parametrize("network", ["cellular", "mmwave"])
def test_idc_exact_bound_step(network: str) -> None:
    ctrl = Idc(bound="exact", network=network)
    n, v = 6, 15.0
    positions, speeds, accelerations, lengths = platoon_state(n, v, 25.0)
    d = ctrl.step(positions, speeds, accelerations, lengths, time_s=0.0, dt_s=DT, **CONDITIONS)
    for name in ("speed", "acceleration", "gap", "safe_distance", "delay_bound"):
        a = getattr(d, name)
        assert a.dtype == np.float64
        assert a.shape == (n,)
    assert d.emergency_braking.dtype == np.bool_
    assert d.speed[0] == v
    assert np.isnan(d.gap[0])
    assert np.isnan(d.safe_distance[0])
    assert np.isnan(d.delay_bound[0])
    bound = d.delay_bound[1:]
    assert np.all(bound > 0.0)
    assert np.all(np.isfinite(bound))
    assert np.all(bound == bound[0])
    # S is the safe distance at the bound plus the two-step reaction allowance.
    expected = safe_distance(v, v, bound[0] + 2 * DT, b_follower=6.0, b_predecessor=6.0)
    np.testing.assert_allclose(d.safe_distance[1:], expected, rtol=1e-12)
    np.testing.assert_allclose(d.gap[1:], 25.0, rtol=1e-12)
    assert np.all((d.speed >= 0.0) & (d.speed <= ctrl.v_max))
    # A worse channel (lower SNR, more vehicles) never shortens the bound.
    worse = ctrl.step(
        positions + v * DT,
        speeds,
        accelerations,
        lengths,
        time_s=DT,
        dt_s=DT,
        snr_db=10.0,
        arrival_rate=4.0,
        n_vehicles=8,
    )
    assert worse.delay_bound[1] >= bound[0]


def test_step_input_errors() -> None:
    ctrl = Idc(bound="fixed", delay_bound_s=0.1)
    positions, speeds, accelerations, lengths = platoon_state(4, 10.0, 20.0)
    with pytest.raises(InvalidParameterError) as info:
        ctrl.step(positions, speeds[:3], accelerations, lengths, time_s=0.0, dt_s=DT, **CONDITIONS)
    assert info.value.parameter == "speeds"
    with pytest.raises(InvalidParameterError) as info:
        ctrl.step(positions, -speeds, accelerations, lengths, time_s=0.0, dt_s=DT, **CONDITIONS)
    assert info.value.parameter == "speeds"
    with pytest.raises(InvalidParameterError) as info:
        ctrl.step(positions, speeds, accelerations, lengths, time_s=0.0, dt_s=0.0, **CONDITIONS)
    assert info.value.parameter == "dt_s"


def run_stability(k2: float) -> float:
    """The paper's case in the point-mass model; the time after which every gap is in band."""
    v = 7.5
    ctrl = Idc(k2=k2, bound="fixed", delay_bound_s=9.5 / v - 2 * DT)
    platoon = PointMassPlatoon(6, v, np.full(5, 10.0), LENGTH)
    last_outside = 0.0
    for k in range(int(60 / DT)):
        d = platoon.step(ctrl, v, dt_s=DT, **CONDITIONS)
        s = d.safe_distance[1:]
        gaps = platoon.gaps()
        if not np.all((gaps >= s) & (gaps <= k2 * s)):
            last_outside = k * DT
    return last_outside


def test_paper_stability_case_settles_inside_the_band() -> None:
    # docs/model.md: "all stable within 20 s" for k2 <= 1.1.
    settled = run_stability(1.1)
    assert settled <= 20.0


def test_controllers_share_one_step_signature_and_respect_limits() -> None:
    rng = np.random.default_rng(7)
    controllers: list[safegap.Controller] = [
        Idc(bound="fixed", delay_bound_s=0.2),
        Scdc(seed=3),
        Vcdc(seed=3),
    ]
    for ctrl in controllers:
        for step in range(50):
            positions = -np.cumsum(rng.uniform(LENGTH, LENGTH + 60.0, 5))
            speeds = rng.uniform(0.0, 40.0, 5)
            accelerations = rng.uniform(-6.0, 2.0, 5)
            d = ctrl.step(
                positions,
                speeds,
                accelerations,
                np.full(5, LENGTH),
                time_s=step * DT,
                dt_s=DT,
                beacon_delays_s=rng.uniform(0.0, 0.2, 5),
                emergency=rng.uniform(size=5) < 0.1,
                emergency_delays_s=rng.uniform(0.0, 0.2, 5),
                **CONDITIONS,
            )
            assert d.speed[0] == speeds[0]
            assert np.all((d.speed[1:] >= 0.0) & (d.speed[1:] <= 36.0))
        ctrl.reset()


def test_sensor_controllers_are_string_stable_and_reproducible() -> None:
    assert Scdc().string_stability_gain <= 1.0 + 1e-9
    assert Vcdc().string_stability_gain <= 1.0 + 1e-9
    with pytest.raises(InvalidParameterError, match="string-stability"):
        Scdc(kd=0.7, headway_s=0.6)
    ctrl = Scdc(seed=11)
    state = platoon_state(4, 20.0, 22.0)
    first = ctrl.step(*state, time_s=0.0, dt_s=DT, **CONDITIONS).gap
    ctrl.reset()
    again = ctrl.step(*state, time_s=0.0, dt_s=DT, **CONDITIONS).gap
    np.testing.assert_array_equal(first, again)
    # The radar is noisy, around the true gap of 22 m.
    assert np.all(np.abs(first[1:] - 22.0) < 1.0)
    assert np.any(first[1:] != 22.0)


def test_message_age_guard_keeps_the_margin_where_the_trust_window_collides() -> None:
    # Delays of 1.5 s, 30x the bound IDC plans with: the old trust-window guard (which assumed
    # every beacon within D) drives into the braking predecessor; the default guard, which
    # takes the worst case since each beacon's send time, keeps its margin.
    v, bound = 25.0, 0.05
    gap = safe_distance(v, v, bound + 2 * DT, b_follower=6.0, b_predecessor=6.0)
    margin = 0.5

    def run(delay: float, guard: str = "message-age") -> float:
        ctrl = Idc(bound="fixed", delay_bound_s=bound, guard=guard, guard_margin_m=margin)
        platoon = PointMassPlatoon(2, v, np.array([gap]), LENGTH)
        min_gap = np.inf
        for k in range(80):
            braking = k >= 30
            lead = max(0.0, platoon.speeds[0] - 6.0 * DT) if braking else v
            platoon.step(
                ctrl,
                lead,
                dt_s=DT,
                beacon_delays_s=np.full(2, delay),
                emergency=np.array([braking, False]),
                emergency_delays_s=np.full(2, delay),
                **CONDITIONS,
            )
            min_gap = min(min_gap, float(platoon.gaps().min()))
        return min_gap

    allowance = 6.0 * DT * DT / 8.0
    assert run(bound) >= margin - allowance
    assert run(1.5) >= margin - allowance
    assert run(bound, "trust-window") >= margin - allowance
    assert run(1.5, "trust-window") < 0.0
    assert run(1.5, "none") < 0.0


def test_network_objects_serve_as_profile_templates() -> None:
    positions, speeds, accelerations, lengths = platoon_state(4, 15.0, 25.0)

    def bound(ctrl: Idc) -> float:
        d = ctrl.step(positions, speeds, accelerations, lengths, time_s=0.0, dt_s=DT, **CONDITIONS)
        return float(d.delay_bound[1])

    default = bound(Idc(bound="exact", network="cellular"))
    # The same protocol as a template: the step's conditions replace n and λ, so the bound is
    # the default one; a longer success duration lengthens it.
    same = safegap.CellularV2V(n_vehicles=10, arrival_rate=1.0)
    slower = safegap.CellularV2V(n_vehicles=10, arrival_rate=1.0, success_slots=15.0)
    assert bound(Idc(bound="exact", network=same)) == pytest.approx(default, rel=1e-12)
    assert bound(Idc(bound="exact", network=slower)) > default
    mm = safegap.MmWaveChain(n_vehicles=2, arrival_rate=1.0, hops=1)
    assert bound(Idc(bound="exact", network=mm)) > 0.0
    hybrid = bound(Idc(bound="exact", network="hybrid"))
    assert 0.0 < hybrid <= default
    # A split Hybrid of the default components is the "hybrid" profile.
    template = safegap.Hybrid(
        cellular=safegap.CellularV2V(n_vehicles=10, arrival_rate=4.0),
        mmwave=safegap.MmWaveChain(n_vehicles=10, arrival_rate=4.0, hops=1),
    )
    assert bound(Idc(bound="exact", network=template)) == pytest.approx(hybrid, rel=1e-12)
    with pytest.raises(InvalidParameterError, match="network"):
        Idc(network=3.0)  # type: ignore[arg-type]


def test_predictor_makes_the_bound_anticipate_learnt_surges() -> None:
    # The vehicle count surges from 5 to 8 for 10 steps in every 50: the predictor learns it,
    # and the cellular bound (which grows with n) is lengthened ahead of a surge.
    k = np.arange(1000)
    n = np.where(k % 50 < 40, 5.0, 8.0)
    predictors = safegap.ConditionPredictors(
        snr_db=(0.0, 30.0),
        arrival_rate=(0.0, 20.0),
        n_vehicles=(1.0, 9.0),
        order=1,
        levels=4,
        hidden=[8],
        epochs=30,
    )
    predictors.fit(snr_db=np.full(1000, 20.0), arrival_rate=np.full(1000, 4.0), n_vehicles=n)
    with_p = Idc(bound="exact", network="cellular", predictor=predictors, horizon_s=1.0)
    without = Idc(bound="exact", network="cellular", horizon_s=1.0)
    positions, speeds, accelerations, lengths = platoon_state(3, 15.0, 30.0)
    cond = {"snr_db": 20.0, "arrival_rate": 4.0, "n_vehicles": 5}
    dw = with_p.step(positions, speeds, accelerations, lengths, time_s=0.0, dt_s=DT, **cond)
    dn = without.step(positions, speeds, accelerations, lengths, time_s=0.0, dt_s=DT, **cond)
    assert dw.delay_bound[1] > dn.delay_bound[1]
    surge = Idc(bound="exact", network="cellular", horizon_s=1.0)
    ds = surge.step(
        positions, speeds, accelerations, lengths, time_s=0.0, dt_s=DT, **{**cond, "n_vehicles": 8}
    )
    # The anticipated bound is the bound at the surge (level edges: 8 lies in the top level).
    assert dn.delay_bound[1] < dw.delay_bound[1]
    assert dw.delay_bound[1] >= ds.delay_bound[1]
    with pytest.raises(InvalidParameterError, match="predictor"):
        Idc(predictor="markov")  # type: ignore[arg-type]
