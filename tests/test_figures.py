"""``safegap figures delay``: files written, tables consistent with the models, figures drawn."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib as mpl
import numpy as np
import pandas as pd

from safegap.cli import main
from safegap.figures import DelayFigureConfig, delay_figures

#: Samples beyond d needed before the simulated tail at d is compared with the bound.
SOLID = 100


def test_delay_figures_write_csv_and_png(tmp_path: Path) -> None:
    before = dict(mpl.rcParams)
    # The quick figures, with the mmWave chain loaded enough (and simulated long enough) for its
    # simulated tail to have points with SOLID samples beyond them, so mmWave is compared too.
    cfg = dataclasses.replace(
        DelayFigureConfig.quick(seed=3), mmwave_rate=20_000.0, mmwave_slots=50_000
    )
    paths = delay_figures(tmp_path, cfg)
    names = {p.name for p in paths}
    for stem in ("delay_a_cellular", "delay_b_mmwave", "delay_c_hybrid", "delay_d_mean"):
        assert f"{stem}.csv" in names
        assert f"{stem}.png" in names
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000
    assert dict(mpl.rcParams) == before  # no global matplotlib state changed

    a = pd.read_csv(tmp_path / "delay_a_cellular.csv")
    assert a["series"].nunique() == 2 * len(cfg.cellular_rates)  # saturated and load-aware
    b = pd.read_csv(tmp_path / "delay_b_mmwave.csv")
    assert b["series"].nunique() == len(cfg.mmwave_vehicles)
    c = pd.read_csv(tmp_path / "delay_c_hybrid.csv")
    assert c["series"].nunique() == len(cfg.hybrid_vehicles) + 2

    informative = 0
    for name, table in (("delay_a_cellular", a), ("delay_b_mmwave", b), ("delay_c_hybrid", c)):
        solid_in_figure = 0
        for series, t in table.groupby("series", sort=False):
            where = (name, series)
            d = t["delay_s"].to_numpy()
            bound = t["bound"].to_numpy()
            simulated = t["simulated"].to_numpy()
            beyond = t["samples_beyond"].to_numpy()
            assert d[0] == 0.0, where
            assert np.all(np.diff(d) > 0.0), where
            # The bound is a probability, non-increasing in d.
            assert np.all((bound >= 0.0) & (bound <= 1.0)), where
            assert np.all(np.diff(bound) <= 1e-12), where
            # The simulated CCDF: a probability, non-increasing, NaN exactly where no sample
            # lies beyond d; the sample counts behind it are non-increasing too.
            assert np.all(np.diff(beyond) <= 0), where
            assert beyond.min() >= 0, where
            np.testing.assert_array_equal(np.isnan(simulated), beyond == 0, err_msg=str(where))
            tail = simulated[beyond > 0]
            assert np.all((tail > 0.0) & (tail <= 1.0)), where
            assert np.all(np.diff(tail) <= 0.0), where
            # Soundness against the independent simulation: the bound stays above the simulated
            # tail wherever at least SOLID samples lie beyond d, for every network.
            solid = beyond >= SOLID
            assert np.all(bound[solid] >= simulated[solid]), (where, d[solid])
            solid_in_figure += int(solid.sum())
            informative += int(np.sum(solid & (bound < 1.0)))
        assert solid_in_figure > 0, name  # every figure compares at some d
    # Some comparisons are not the trivial bound = 1.
    assert informative > 0

    # The figures' d axes reach the largest d(1e-6) of the series that set them (all of (a) and
    # (b), the hybrids of (c)), so there each of those bounds is down to 1e-6.
    hybrids = c[c["series"].str.startswith("hybrid")]
    for table in (a, b, hybrids):
        last = table.groupby("series")["bound"].last()
        assert (last <= 1e-6 * (1 + 1e-4)).all(), last

    d = pd.read_csv(tmp_path / "delay_d_mean.csv")
    assert set(d["network"]) == {"cellular", "mmWave", "hybrid split", "hybrid parallel"}
    # A row is unstable in both columns or in neither.
    np.testing.assert_array_equal(d["mean_bound_s"].isna(), d["mean_simulated_s"].isna())
    stable = d.dropna()
    assert len(stable) > 0
    assert (stable["mean_bound_s"] >= stable["mean_simulated_s"]).all()


def test_cli_writes_into_the_directory(tmp_path: Path) -> None:
    out = tmp_path / "figs"
    assert main(["figures", "delay", "--out", str(out), "--quick"]) == 0
    assert (out / "delay_summary.csv").exists()
