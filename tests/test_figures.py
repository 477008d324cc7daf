"""``safegap figures delay``: files written, tables consistent with the models, figures drawn."""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import numpy as np
import pandas as pd

import safegap
from safegap.cli import main
from safegap.figures import DelayFigureConfig, delay_figures


def test_delay_figures_write_csv_and_png(tmp_path: Path) -> None:
    before = dict(mpl.rcParams)
    cfg = DelayFigureConfig.quick(seed=3)
    paths = delay_figures(tmp_path, cfg)
    names = {p.name for p in paths}
    for stem in ("delay_a_cellular", "delay_b_mmwave", "delay_c_hybrid", "delay_d_mean"):
        assert f"{stem}.csv" in names
        assert f"{stem}.png" in names
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000
    assert dict(mpl.rcParams) == before  # no global matplotlib state changed

    a = pd.read_csv(tmp_path / "delay_a_cellular.csv")
    assert a["series"].nunique() == 2
    # The table holds the model's own bound, and the bound stays above the simulated tail
    # wherever at least 100 samples lie beyond d.
    model = safegap.CellularV2V(n_vehicles=10, arrival_rate=cfg.cellular_rates[0])
    first = a[a["series"] == a["series"].iloc[0]]
    np.testing.assert_allclose(
        first["bound"], model.violation_probability(first["delay_s"].to_numpy()), rtol=1e-12
    )
    for name in ("delay_a_cellular", "delay_b_mmwave", "delay_c_hybrid"):
        t = pd.read_csv(tmp_path / f"{name}.csv")
        solid = t[t["samples_beyond"] >= 100]
        # At 5000 packets/s the quick mmWave sample rarely waits a slot; the others must compare.
        assert len(solid) > 0 or name == "delay_b_mmwave"
        assert (solid["bound"] >= solid["simulated"]).all(), name

    d = pd.read_csv(tmp_path / "delay_d_mean.csv")
    assert set(d["network"]) == {"cellular", "mmWave", "hybrid split", "hybrid parallel"}
    stable = d.dropna()
    assert (stable["mean_bound_s"] >= stable["mean_simulated_s"]).all()


def test_cli_writes_into_the_directory(tmp_path: Path) -> None:
    out = tmp_path / "figs"
    assert main(["figures", "delay", "--out", str(out), "--quick"]) == 0
    assert (out / "delay_summary.csv").exists()
