"""``safegap figures delay --out DIR``: the paper's delay figures, bound against simulation.

Writes, for each figure, a tidy CSV with the numbers and a PNG drawn from that CSV
(:mod:`safegap.plots`), plus ``delay_summary.csv`` with the figures quoted in
``docs/experiments.md``:

* ``delay_a_cellular``: CCDF of the delay, pure cellular V2V, n = 10, two arrival rates, the
  saturated and the load-aware bound against one simulation of the protocol;
* ``delay_b_mmwave``: pure mmWave chain (leader → tail) for n = 3, 5, 9, 17 at one rate;
* ``delay_c_hybrid``: hybrid with equal split (φ = 0.5) beside the two pure networks;
* ``delay_d_mean``: mean delay (bound and simulated) against the arrival rate.

Arrival rates are packets/s per vehicle (the paper gives none; DESIGN errata 12).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt
import pandas as pd

from safegap import CellularV2V, Hybrid, MmWaveChain, plots
from safegap.errors import SafegapError

__all__ = ["DelayFigureConfig", "delay_figures"]

FloatArray = npt.NDArray[np.float64]


class _Model(Protocol):
    def violation_probability(self, delay_s: FloatArray) -> FloatArray: ...


@dataclass(frozen=True)
class DelayFigureConfig:
    """What the delay figures simulate; ``quick()`` is a cheap version for tests."""

    cellular_rates: tuple[float, ...] = (2.0, 5.0)
    mmwave_vehicles: tuple[int, ...] = (3, 5, 9, 17)
    mmwave_rate: float = 5000.0
    hybrid_rate: float = 6.0
    hybrid_vehicles: tuple[int, ...] = (5, 10)
    mean_rates: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)
    cellular_packets: int = 200_000
    mmwave_slots: int = 1_000_000
    mean_cellular_packets: int = 50_000
    mean_mmwave_slots: int = 200_000
    seed: int = 1

    @classmethod
    def quick(cls, seed: int = 1) -> DelayFigureConfig:
        return cls(
            mmwave_vehicles=(3, 5, 9),
            mean_rates=(2.0, 5.0),
            cellular_packets=5_000,
            mmwave_slots=20_000,
            mean_cellular_packets=3_000,
            mean_mmwave_slots=20_000,
            seed=seed,
        )


def _ccdf_rows(series: str, model: _Model, sample: FloatArray, grid: FloatArray) -> pd.DataFrame:
    """Bound and empirical tail P(D > d) on ``grid`` (NaN where no sample lies beyond d)."""
    ordered = np.sort(sample)
    beyond = ordered.size - np.searchsorted(ordered, grid, side="right")
    simulated = np.where(beyond > 0, beyond / max(ordered.size, 1), np.nan)
    return pd.DataFrame(
        {
            "series": series,
            "delay_s": grid,
            "bound": model.violation_probability(grid),
            "simulated": simulated,
            "samples_beyond": beyond,
        }
    )


def _grid(hi: float, step: float | None, points: int = 120) -> FloatArray:
    if step is not None:
        return np.arange(0, int(np.ceil(hi / step)) + 1, dtype=float) * step
    return np.linspace(0.0, hi, points)


def _cellular(n: int, rate: float, contention: str | None = None) -> CellularV2V:
    return CellularV2V(n_vehicles=n, arrival_rate=rate, contention=contention)


def _mmwave(n: int, rate: float) -> MmWaveChain:
    return MmWaveChain(n_vehicles=n, arrival_rate=rate)


def _figure_a(cfg: DelayFigureConfig) -> pd.DataFrame:
    parts = []
    # Both contention models against one simulation of the protocol (every station Poisson):
    # the saturated bound's looseness and the load-aware model's fix in one picture.
    contentions = ("saturated", "load-aware")
    models = {(lam, c): _cellular(10, lam, c) for lam in cfg.cellular_rates for c in contentions}
    grid = _grid(max(m.delay_bound(1e-6) for m in models.values()), None)
    for i, lam in enumerate(cfg.cellular_rates):
        sample = _cellular(10, lam).simulate(packets=cfg.cellular_packets, seed=cfg.seed + i)
        for c in contentions:
            parts.append(_ccdf_rows(f"n=10, λ={lam:g}/s, {c}", models[(lam, c)], sample, grid))
    return pd.concat(parts, ignore_index=True)


def _figure_b(cfg: DelayFigureConfig) -> pd.DataFrame:
    parts = []
    models = [(n, _mmwave(n, cfg.mmwave_rate)) for n in cfg.mmwave_vehicles]
    hi = max(m.delay_bound(1e-6) for _, m in models)
    for i, (n, m) in enumerate(models):
        sample = m.simulate(slots=cfg.mmwave_slots, seed=cfg.seed + i)
        label = f"n={n} ({m.hops} hops), λ={cfg.mmwave_rate:g}/s"
        parts.append(_ccdf_rows(label, m, sample, _grid(hi, m.slot_s)))
    return pd.concat(parts, ignore_index=True)


def _figure_c(cfg: DelayFigureConfig) -> pd.DataFrame:
    lam = cfg.hybrid_rate
    entries: list[tuple[str, Any, Callable[[int], FloatArray]]] = []
    for n in cfg.hybrid_vehicles:
        h = Hybrid(cellular=_cellular(n, lam), mmwave=_mmwave(n, lam), mmwave_share=0.5)
        entries.append(
            (
                f"hybrid φ=0.5, n={n}",
                h,
                lambda s, h=h: h.simulate(slots=8 * cfg.mmwave_slots, seed=s),
            )
        )
    n = max(cfg.hybrid_vehicles)
    c = _cellular(n, lam)
    entries.append(
        (f"cellular only, n={n}", c, lambda s: c.simulate(packets=cfg.cellular_packets, seed=s))
    )
    m = _mmwave(n, lam)
    entries.append((f"mmWave only, n={n}", m, lambda s: m.simulate(slots=cfg.mmwave_slots, seed=s)))
    # The hybrids' tails (the plot's subject), not the far slower pure cellular one.
    hi = max(e[1].delay_bound(1e-6) for e in entries[:-2])
    parts = []
    for i, (label, model, simulate) in enumerate(entries):
        sample = simulate(cfg.seed + 10 + i)
        parts.append(_ccdf_rows(f"{label}, λ={lam:g}/s", model, sample, _grid(hi, None)))
    return pd.concat(parts, ignore_index=True)


def _figure_d(cfg: DelayFigureConfig) -> pd.DataFrame:
    rows = []
    n = 10
    for j, lam in enumerate(cfg.mean_rates):
        c = _cellular(n, lam)
        m = _mmwave(n, lam)
        networks: list[tuple[str, Any, Callable[[int], FloatArray]]] = [
            ("cellular", c, lambda s, c=c: c.simulate(packets=cfg.mean_cellular_packets, seed=s)),
            ("mmWave", m, lambda s, m=m: m.simulate(slots=cfg.mean_mmwave_slots, seed=s)),
        ]
        for combine in ("split", "parallel"):
            h = Hybrid(cellular=c, mmwave=m, mmwave_share=0.5, combine=combine)
            slots = cfg.mean_mmwave_slots * (8 if combine == "split" else 1)
            networks.append(
                (f"hybrid {combine}", h, lambda s, h=h, k=slots: h.simulate(slots=k, seed=s))
            )
        for k, (name, model, simulate) in enumerate(networks):
            try:
                bound = model.mean_delay_bound_s
                simulated = float(np.mean(simulate(cfg.seed + 100 * j + k)))
            except SafegapError:
                # Unstable at this rate: no finite bound, and the queue does not drain.
                bound, simulated = float("nan"), float("nan")
            rows.append(
                {
                    "network": name,
                    "n_vehicles": n,
                    "arrival_rate": lam,
                    "mean_bound_s": bound,
                    "mean_simulated_s": simulated,
                }
            )
    return pd.DataFrame(rows)


def _summary(cfg: DelayFigureConfig) -> pd.DataFrame:
    """The numbers docs/experiments.md quotes (bounds only: deterministic)."""
    rows: list[dict[str, Any]] = []
    for rate in (cfg.mmwave_rate, 4.0 * cfg.mmwave_rate):
        for n in (3, 5, 9, 17):
            m = _mmwave(n, rate)
            try:
                d3 = m.delay_bound(1e-3)
                mean = m.mean_delay_bound_s
            except SafegapError:
                d3 = mean = float("nan")
            rows.append(
                {
                    "network": "mmWave",
                    "n_vehicles": n,
                    "arrival_rate": rate,
                    "utilisation": m.utilisation,
                    "delay_bound_1e-3_s": d3,
                    "mean_bound_s": mean,
                }
            )
    return pd.DataFrame(rows)


def delay_figures(out: Path, cfg: DelayFigureConfig | None = None) -> list[Path]:
    """Computes figures (a)-(d) and the summary, writes CSV + PNG into ``out``."""
    cfg = cfg or DelayFigureConfig()
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    tables = {
        "delay_a_cellular": (_figure_a(cfg), "(a) cellular V2V, bound vs simulation"),
        "delay_b_mmwave": (_figure_b(cfg), "(b) mmWave chain, leader → tail"),
        "delay_c_hybrid": (_figure_c(cfg), "(c) hybrid, equal split"),
    }
    for name, (table, title) in tables.items():
        csv = out / f"{name}.csv"
        table.to_csv(csv, index=False)
        unit = "ms" if name != "delay_a_cellular" else "s"
        written += [
            csv,
            plots.save(plots.ccdf_figure(table, title, time_unit=unit), out / f"{name}.png"),
        ]
    mean = _figure_d(cfg)
    csv = out / "delay_d_mean.csv"
    mean.to_csv(csv, index=False)
    title = "(d) mean delay vs arrival rate, n = 10"
    written += [csv, plots.save(plots.mean_delay_figure(mean, title), out / "delay_d_mean.png")]
    summary = out / "delay_summary.csv"
    _summary(cfg).to_csv(summary, index=False)
    written.append(summary)
    return written
