"""Figures from tidy result tables.

Every function takes a :class:`pandas.DataFrame` (as written to CSV by
:mod:`safegap.figures`) and returns a :class:`matplotlib.figure.Figure` built without pyplot, so
no global matplotlib state (rcParams, current figure) is touched. Save with :func:`save`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["ccdf_figure", "mean_delay_figure", "save"]


def _new_axes(title: str) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    return fig, ax


def _simulated(
    ax: Axes, x: np.ndarray, sim: np.ndarray, label: str, color: str, **style: Any
) -> None:
    """Simulated values ``sim`` at ``x`` as circle markers, only where finite and positive (the
    y axis is logarithmic)."""
    keep = np.isfinite(sim) & (sim > 0)
    ax.plot(x[keep], sim[keep], marker="o", color=color, label=label, **style)


def _log_axes(ax: Axes, xlabel: str, ylabel: str) -> None:
    """A logarithmic y axis, the axis labels and the legend of a delay figure."""
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize="small", loc="upper right")


def ccdf_figure(
    table: pd.DataFrame, title: str, *, time_unit: str = "ms", floor: float = 1e-7
) -> Figure:
    """Bound ε(d) (solid) and simulated P(D > d) (markers) per ``series`` on a log scale,
    drawn down to ``floor``.

    ``table`` columns: ``series``, ``delay_s``, ``bound``, ``simulated`` (NaN where the
    simulation has no sample beyond d).
    """
    scale = {"s": 1.0, "ms": 1e3}[time_unit]
    fig, ax = _new_axes(title)
    for i, (series, group) in enumerate(table.groupby("series", sort=False)):
        color = f"C{i}"
        d = group["delay_s"].to_numpy() * scale
        ax.step(d, group["bound"], where="post", color=color, label=f"{series}: bound")
        sim = group["simulated"].to_numpy(dtype=float)
        _simulated(ax, d, sim, f"{series}: simulated", color, linestyle="none", markersize=3)
    _log_axes(ax, f"delay d ({time_unit})", "P(D > d)")
    ax.set_ylim(floor, 2.0)
    return fig


def mean_delay_figure(table: pd.DataFrame, title: str) -> Figure:
    """Mean-delay bound (solid) and simulated mean (markers) against the arrival rate.

    ``table`` columns: ``network``, ``arrival_rate``, ``mean_bound_s``, ``mean_simulated_s``.
    """
    fig, ax = _new_axes(title)
    for i, (network, group) in enumerate(table.groupby("network", sort=False)):
        color = f"C{i}"
        lam = group["arrival_rate"].to_numpy()
        ax.plot(
            lam, group["mean_bound_s"] * 1e3, color=color, marker="s", label=f"{network}: bound"
        )
        sim = group["mean_simulated_s"].to_numpy(dtype=float) * 1e3
        _simulated(ax, lam, sim, f"{network}: simulated", color, linestyle="--")
    _log_axes(ax, "arrival rate λ (packets/s per vehicle)", "mean delay (ms)")
    return fig


def save(fig: Figure, path: Path) -> Path:
    """Writes ``fig`` as PNG to ``path`` and returns the path."""
    fig.savefig(path, dpi=150)
    return path


def run_figure(table: pd.DataFrame, title: str) -> Figure:
    """One run over time: each follower's gap with its safe (or desired) distance, and every
    vehicle's speed, from a runner's per-step table."""
    fig = Figure(figsize=(7.2, 6.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax_gap, ax_speed = fig.subplots(2, 1, sharex=True)
    fig.suptitle(title)
    for index, rows in table.groupby("index"):
        label = str(rows["vehicle"].iloc[0])
        t = rows["time_s"].to_numpy()
        if index > 0:
            (line,) = ax_gap.plot(t, rows["gap"].to_numpy(), label=label)
            if rows["safe_distance"].notna().any():
                ax_gap.plot(
                    t, rows["safe_distance"].to_numpy(), ls=":", color=line.get_color(), lw=1
                )
        ax_speed.plot(t, rows["speed_mps"].to_numpy(), label=label)
    ax_gap.set_ylabel("gap to predecessor (m)\n(dotted: required distance)")
    ax_gap.grid(True, alpha=0.3)
    ax_gap.legend(fontsize="small", ncol=3)
    ax_speed.set_xlabel("time (s)")
    ax_speed.set_ylabel("speed (m/s)")
    ax_speed.grid(True, alpha=0.3)
    ax_speed.legend(fontsize="small", ncol=3)
    return fig
