"""The Python face of the hybrid network: construction from the two models, both combinations."""

from __future__ import annotations

import json

import numpy as np
import pytest

import safegap
from safegap.cli import main


def _parts(n: int, rate: float) -> tuple[safegap.CellularV2V, safegap.MmWaveChain]:
    return (
        safegap.CellularV2V(n_vehicles=n, arrival_rate=rate),
        safegap.MmWaveChain(n_vehicles=n, arrival_rate=rate),
    )


def test_split_is_the_mixture_of_the_shares() -> None:
    cell, mm = _parts(10, 6.0)
    h = safegap.Hybrid(cellular=cell, mmwave=mm, mmwave_share=0.2)
    assert h.combine == "split"
    assert h.mmwave_share == 0.2
    assert h.resolution_s is None
    d = np.array([0.0, 0.05, 0.5, 2.0])
    c = cell.with_arrival_rate(0.8 * 6.0).violation_probability(d)
    m = mm_at(mm, 0.2 * 6.0).violation_probability(d)
    mix = 0.8 * c + 0.2 * m
    got = h.violation_probability(d)
    assert np.all(got >= mix)
    assert np.allclose(got, mix, rtol=1e-6, atol=0.0)
    assert h.mean_delay_bound_s == pytest.approx(
        0.8 * cell.with_arrival_rate(4.8).mean_delay_bound_s
        + 0.2 * mm_at(mm, 1.2).mean_delay_bound_s,
        rel=1e-9,
    )


def mm_at(mm: safegap.MmWaveChain, rate: float) -> safegap.MmWaveChain:
    return safegap.MmWaveChain(n_vehicles=mm.n_vehicles, arrival_rate=rate)


@pytest.mark.parametrize("share", [0.2, 0.5, 0.8])
def test_split_bound_is_above_the_simulated_tail(share: float) -> None:
    cell, mm = _parts(10, 6.0)
    h = safegap.Hybrid(cellular=cell, mmwave=mm, mmwave_share=share)
    sample = h.simulate(slots=800_000, seed=5)
    checked = _check_tail(h, sample)
    assert checked >= 2


def test_parallel_bound_is_above_the_simulated_tail_and_below_mmwave_alone() -> None:
    cell, mm = _parts(5, 60_000.0)
    h = safegap.Hybrid(cellular=cell, mmwave=mm, combine="parallel")
    assert h.resolution_s == mm.slot_s
    sample = h.simulate(slots=100_000, seed=2)
    assert _check_tail(h, sample) >= 2
    for eps in (1e-2, 1e-4):
        assert h.delay_bound(eps) <= mm.delay_bound(eps)


def _check_tail(model: safegap.Hybrid, sample: np.ndarray) -> int:
    checked = 0
    for d in np.unique(sample):
        beyond = int(np.count_nonzero(sample > d))
        if beyond < 100:
            break
        assert model.violation_probability(float(d)) >= beyond / sample.size, d
        checked += 1
    return checked


def test_invalid_and_unstable_hybrids() -> None:
    cell, mm = _parts(10, 6.0)
    with pytest.raises(safegap.InvalidParameterError) as info:
        safegap.Hybrid(cellular=cell, mmwave=mm, mmwave_share=1.5)
    assert info.value.parameter == "mmwave_share"
    with pytest.raises(safegap.InvalidParameterError) as info:
        safegap.Hybrid(cellular=cell, mmwave=mm, combine="stack")  # type: ignore[arg-type]
    assert info.value.parameter == "combine"
    with pytest.raises(safegap.InvalidParameterError) as info:
        safegap.Hybrid(cellular=cell, mmwave=mm_at(mm, 7.0))
    assert info.value.parameter == "arrival_rate"
    heavy_cell, heavy_mm = _parts(10, 20.0)
    with pytest.raises(safegap.UnstableError):
        safegap.Hybrid(cellular=heavy_cell, mmwave=heavy_mm, mmwave_share=0.1)
    with pytest.raises(TypeError):
        safegap.Hybrid(cellular=mm, mmwave=mm)  # type: ignore[arg-type]


def test_cli_hybrid(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["bound", "hybrid", "--arrival-rate", "6", "--mmwave-share", "0.5", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    cell, mm = _parts(10, 6.0)
    assert out["delay_bound_s"] == safegap.Hybrid(cellular=cell, mmwave=mm).delay_bound(1e-3)
    # --contention chooses the cellular half's model: the saturated one is the worst case.
    assert main([*args, "--contention", "saturated"]) == 0
    worst = json.loads(capsys.readouterr().out)
    saturated = safegap.CellularV2V(n_vehicles=10, arrival_rate=6.0, contention="saturated")
    hybrid = safegap.Hybrid(cellular=saturated, mmwave=mm)
    assert worst["delay_bound_s"] == hybrid.delay_bound(1e-3) > out["delay_bound_s"]
