"""The paper's evaluation as batch experiments: plan, run, aggregate, plot and report.

``safegap reproduce`` plans independent SUMO runs (:class:`safegap.batch.RunSpec`), executes them
through a local process pool or a Dask cluster, aggregates the per-run tables over seeds (mean
and spread), draws one figure per experiment and writes ``report.md``: each claim of the paper,
our measured value, and whether it is confirmed. Results land under ``DIR/<experiment>/``.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from safegap.batch import RunSpec, finished_summaries, replicate, run_dir
from safegap.registry import CONTROLLERS

__all__ = [
    "EXPERIMENTS",
    "ReproduceConfig",
    "aggregate_series",
    "claim",
    "configuration_lines",
    "plan",
    "reproduce",
    "speed_changing_vehicles",
]


#: The runs of the selected experiments, by experiment name.
Plan = Mapping[str, list[RunSpec]]
#: An analysis's verdicts: rows of ``claim``, ``measured``, ``verdict``.
Claims = list[dict[str, Any]]

#: A noisy channel after the degradation: the load alternates between two levels every 3 s (the
#: worse one is `straight`'s degraded load; the other 11 % lower, as 2.9 to 3.25 were before the
#: load-aware default). IDC without prediction follows each change; with prediction it keeps
#: the worst level.
FLUCTUATING = [
    {"time_s": 0.0, "snr_db": 20.0, "arrival_rate": 1.8, "n_vehicles": 6},
    *[
        {
            "time_s": 5.0 + 3.0 * i,
            "snr_db": 20.0,
            "arrival_rate": 4.25 if i % 2 == 0 else 3.8,
            "n_vehicles": 6,
        }
        for i in range(40)
    ],
]


@dataclass(frozen=True)
class ReproduceConfig:
    """What ``safegap reproduce`` runs: ``quick`` shortens runs and cuts seeds for a smoke run."""

    out: Path = Path("results")
    quick: bool = False
    seeds: int = 5
    safety_seeds: int = 10
    duration_s: float = 60.0
    violation_probabilities: tuple[float, ...] = (0.001, 0.01, 0.1, 0.3)
    outage_patterns: tuple[str, ...] = ("none", "leader-outage", "repeated-outages", "bursts")
    #: Seeds of the bottleneck sweep when given explicitly (``--seeds``); ``None``: its own
    #: default (:meth:`safegap.bottleneck.BottleneckSweep.for_reproduction`).
    bottleneck_seeds: int | None = None

    @classmethod
    def make(cls, out: Path, *, quick: bool, seeds: int | None) -> ReproduceConfig:
        if quick:
            return cls(
                out=out,
                quick=True,
                seeds=seeds or 2,
                safety_seeds=1,
                duration_s=30.0,
                bottleneck_seeds=seeds,
            )
        return cls(
            out=out,
            seeds=seeds or 5,
            safety_seeds=max(2 * (seeds or 5), 10),
            bottleneck_seeds=seeds,
        )


def _plan_stability(cfg: ReproduceConfig) -> list[RunSpec]:
    dur = {"duration_s": cfg.duration_s}
    idc = [("idc", f"IDC k2={k2}", {**dur, "controllers.idc.k2": k2}) for k2 in (1.1, 1.2, 1.3)]
    return replicate(
        "stability", "straight", [*idc, ("scdc", "SCDC", dur), ("vcdc", "VCDC", dur)], cfg.seeds
    )


def _plan_prediction(cfg: ReproduceConfig) -> list[RunSpec]:
    fluct = {"duration_s": cfg.duration_s, "conditions.schedule": FLUCTUATING}
    return replicate(
        "prediction",
        "straight",
        [("idc", "IDC with prediction", fluct), ("idc-no-prediction", "IDC without", fluct)],
        cfg.seeds,
    )


#: The controllers compared in the distances and urgent-brake experiments.
COMPARED = ("idc", "scdc", "vcdc", "sumo-cacc", "plexe-ploeg")


#: The networks of the distances and urgent-brake experiments: the label suffix and the bundled
#: scenarios (cellular V2V at 0.1 s steps; the 6G mmWave link at 0.01 s steps).
NETWORKS = {"": ("straight", "urgent-brake"), " (6G)": ("straight-6g", "urgent-brake-6g")}


def _plan_compared(
    cfg: ReproduceConfig, experiment: str, which: int, overrides: dict[str, Any]
) -> list[RunSpec]:
    """Every :data:`COMPARED` controller on both :data:`NETWORKS` (``which``: 0 the straight
    scenario, 1 the urgent-brake one), × seeds."""
    return [
        spec
        for suffix, scenarios in NETWORKS.items()
        for spec in replicate(
            experiment,
            scenarios[which],
            [(c, CONTROLLERS[c].label + suffix, overrides) for c in COMPARED],
            cfg.seeds,
        )
    ]


def _plan_distances(cfg: ReproduceConfig) -> list[RunSpec]:
    return _plan_compared(cfg, "distances", 0, {"duration_s": cfg.duration_s})


def _plan_urgent_brake(cfg: ReproduceConfig) -> list[RunSpec]:
    return _plan_compared(cfg, "urgent_brake", 1, {})


#: The urgent brake of the safety runs (the bundled ``urgent-brake`` scenario's).
SAFETY_BRAKE_S = 15.0

#: Outage patterns of the safety experiment, as scenario overrides on ``urgent-brake``.
OUTAGE_PATTERNS: dict[str, dict[str, Any]] = {
    "none": {},
    # The leader (vehicle 1's predecessor) silent for 1 s from 0.5 s before its brake: its last
    # beacons and the first half second of its emergency messages are lost.
    "leader-outage": {
        "events": [
            {"time_s": SAFETY_BRAKE_S, "kind": "urgent_brake", "decel_mps2": 6.0},
            {"time_s": SAFETY_BRAKE_S - 0.5, "kind": "outage", "duration_s": 1.0, "vehicles": [0]},
        ]
    },
    # Every radio silent for 3 s out of every 6 s from t = 3 s; the brake falls in one.
    "repeated-outages": {
        "events": [
            {"time_s": SAFETY_BRAKE_S, "kind": "urgent_brake", "decel_mps2": 6.0},
            *[
                {"time_s": t0, "kind": "outage", "duration_s": 3.0, "vehicles": "all"}
                for t0 in (3.0, 9.0, 15.0, 21.0, 27.0)
            ],
        ]
    },
    # Gilbert–Elliott bursts: bad 20 % of the steps in bursts of 0.5 s on average (p_bg = 0.2
    # per 0.1 s step), 90 % lost when bad and 1 % when good: 18.8 % lost in the long run.
    "bursts": {
        "communication.loss": {
            "p_good_to_bad": 0.05,
            "p_bad_to_good": 0.2,
            "loss_good": 0.01,
            "loss_bad": 0.9,
        }
    },
}

#: The controllers of the safety experiment: IDC and the paper's Algorithm 2 without a guard.
SAFETY_CONTROLLERS = ("idc", "idc-paper")


def _plan_safety(cfg: ReproduceConfig) -> list[RunSpec]:
    runs = [
        (
            c,
            f"{c}|{pattern}|p={p:g}",
            {
                "controllers.idc.violation_probability": p,
                # The worst case, in the delays drawn and in the bound IDC plans with alike:
                # every other station always backlogged (the default bound, load-aware, does
                # not bound a saturated channel's delays, so p would mean nothing).
                "communication.saturated": True,
                "network.params.contention": "saturated",
                # The gap the saturated bound's S fits at p = 0.01 (20.3 m at 15 m/s), as the
                # scenario had before its gaps were set from the load-aware default (12 m).
                "platoon.initial_gap_m": 21.0,
                **OUTAGE_PATTERNS[pattern],
            },
        )
        for c in SAFETY_CONTROLLERS
        for pattern in cfg.outage_patterns
        for p in cfg.violation_probabilities
    ]
    return replicate("safety", "urgent-brake", runs, cfg.safety_seeds)


def _no_runs(cfg: ReproduceConfig) -> list[RunSpec]:
    return []


def plan(cfg: ReproduceConfig) -> dict[str, list[RunSpec]]:
    """The SUMO runs of every experiment that has runs of its own."""
    return {name: runs for name, e in EXPERIMENTS.items() if (runs := e.plan(cfg))}


def selected_plan(cfg: ReproduceConfig, experiments: Sequence[str]) -> dict[str, list[RunSpec]]:
    """The runs the chosen experiments need, their own and those they read (``capacity``
    reads the ``distances`` runs)."""
    wanted = set(experiments)
    wanted |= {n for e in experiments if e in EXPERIMENTS for n in EXPERIMENTS[e].reads}
    return {
        name: runs for name, e in EXPERIMENTS.items() if name in wanted and (runs := e.plan(cfg))
    }


# -- aggregation (pure functions of tables, tested on synthetic inputs) --------------------------


def speed_changing_vehicles(table: pd.DataFrame, slot_s: float = 1.0) -> pd.DataFrame:
    """Per time slot of ``slot_s`` seconds, how many followers changed speed in it (a vehicle
    counts once per slot however many of its steps changed speed)."""
    f = table[table["index"] > 0]
    slot = np.floor(f["time_s"].to_numpy() / slot_s + 1e-9) * slot_s
    changed = f.assign(slot_s=slot).groupby(["slot_s", "vehicle"])["speed_change"].any()
    counts = changed.groupby(level="slot_s").sum().astype(float)
    return counts.rename("value").reset_index().rename(columns={"slot_s": "time_s"})


def follower_mean_gap(table: pd.DataFrame) -> pd.DataFrame:
    """The mean bumper-to-bumper gap of the followers at every step."""
    f = table[table["index"] > 0]
    return f.groupby("time_s")["gap"].mean().rename("value").reset_index()


def last_vehicle_speed(table: pd.DataFrame) -> pd.DataFrame:
    """The speed of the last platoon vehicle at every step."""
    last = table[table["index"] == table["index"].max()]
    return last[["time_s", "speed_mps"]].rename(columns={"speed_mps": "value"})


def aggregate_series(series: Sequence[tuple[str, pd.DataFrame]]) -> pd.DataFrame:
    """Mean, standard deviation, minimum and maximum over runs of each label's time series.

    ``series`` holds ``(label, frame)`` pairs, one per run, each frame with columns
    ``time_s, value``. Returns columns ``label, time_s, mean, std, min, max, runs``.
    """
    if not series:
        return pd.DataFrame(columns=["label", "time_s", "mean", "std", "min", "max", "runs"])
    frames = [f.assign(label=label) for label, f in series]
    data = pd.concat(frames, ignore_index=True)
    g = data.groupby(["label", "time_s"], sort=True)["value"]
    out = g.agg(["mean", "std", "min", "max", "count"]).reset_index()
    out["std"] = out["std"].fillna(0.0)
    return out.rename(columns={"count": "runs"})


def _tables(out: Path, specs: Sequence[RunSpec]) -> list[tuple[RunSpec, pd.DataFrame]]:
    return [
        (s, pd.read_parquet(run_dir(out, s) / f"{s.run_id}.parquet"))
        for s in specs
        if (run_dir(out, s) / f"{s.run_id}.parquet").is_file()
    ]


# -- figures ----------------------------------------------------------------------------------


def _series_figure(agg: pd.DataFrame, title: str, ylabel: str, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label, rows in agg.groupby("label", sort=False):
        t = rows["time_s"].to_numpy()
        (line,) = ax.plot(t, rows["mean"].to_numpy(), label=f"{label} (n={rows['runs'].max()})")
        ax.fill_between(
            t, rows["min"].to_numpy(), rows["max"].to_numpy(), color=line.get_color(), alpha=0.2
        )
    ax.set_title(title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", title="mean over seeds; band: min–max")
    fig.savefig(path, dpi=150)
    return path


def _bar_figure(
    labels: list[str], values: list[float], errs: list[float], title: str, ylabel: str, path: Path
) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.bar(labels, values, yerr=errs, capsize=4, color="tab:blue", alpha=0.8)
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)
    ax.tick_params(axis="x", labelrotation=20)
    fig.savefig(path, dpi=150)
    return path


# -- the experiments ------------------------------------------------------------------------------


def _summaries(out: Path, specs: Sequence[RunSpec]) -> pd.DataFrame:
    rows = []
    for s, d in finished_summaries(out, specs):
        rows.append(
            {
                **s.config(),
                "completed": d.get("completed"),
                "end_reason": d.get("end_reason"),
                "collisions": d.get("collisions"),
                "convergence_time_s": _num(d.get("convergence_time_s")),
                "speed_changes": d.get("speed_changes", {}).get("total"),
                "mean_gap_m": _num(d.get("mean_gap_m")),
                "settled_mean_gap_m": _num(d.get("settled_mean_gap_m")),
                "min_gap_m": _num(d.get("min_gap_m")),
                "min_time_to_collision_s": _num(d.get("min_time_to_collision_s")),
                "time_below_standstill_s": _num(d.get("time_below_standstill_s")),
                "guard_interventions_per_vehicle_hour": _num(
                    d.get("guard_interventions_per_vehicle_hour")
                ),
                "beacons_late_share": _num(d.get("beacons_late_share")),
                "beacons_lost_share": _num(d.get("beacons_lost_share")),
                "fuel_g": _num(d.get("fuel_g")),
                "capacity_veh_per_km_lane": _num(d.get("capacity_veh_per_km_lane")),
                "last_vehicle_reaction_s": _num(d.get("last_vehicle_reaction_s")),
                "vehicle_length_m": _num(d.get("vehicle_length_m")),
            }
        )
    return pd.DataFrame(rows)


def _num(v: Any) -> float:
    if v is None:
        return math.nan
    if v == "inf":
        return math.inf
    return float(v)


def _write_series(
    out: Path,
    name: str,
    specs: Sequence[RunSpec],
    metric: Callable[[pd.DataFrame], pd.DataFrame],
    title: str,
    ylabel: str,
) -> pd.DataFrame:
    folder = out / name
    agg = aggregate_series([(s.label, metric(t)) for s, t in _tables(out, specs)])
    agg.to_csv(folder / "aggregate.csv", index=False)
    _series_figure(agg, title, ylabel, folder / f"{name}.png")
    return agg


def _analyse_delay(
    out: Path, cfg: ReproduceConfig, specs: Mapping[str, list[RunSpec]]
) -> list[dict[str, Any]]:
    from safegap import figures

    quick = cfg.quick

    folder = out / "delay"
    folder.mkdir(parents=True, exist_ok=True)
    cfg = figures.DelayFigureConfig.quick() if quick else figures.DelayFigureConfig()
    figures.delay_figures(folder, cfg)
    claims = []
    # Tightness: the bound's ε-quantile over the simulated one, n = 10, λ = 2 /s, ε = 1e-2. The
    # default (load-aware) bound against the protocol with every station Poisson, the system it
    # models; the saturated bound (the paper's) against the same and against its own system,
    # the contenders saturated.
    from safegap import _core

    load_aware = _core.CellularV2V(n_vehicles=10, arrival_rate=2.0)
    saturated = _core.CellularV2V(n_vehicles=10, arrival_rate=2.0, contention="saturated")
    packets = 20_000 if quick else 200_000
    poisson_q, saturated_q = (
        float(np.quantile(load_aware.simulate(packets=packets, seed=cfg.seed, saturated=s), 0.99))
        for s in (False, True)
    )
    own = load_aware.delay_bound(1e-2) / poisson_q
    claims.append(
        claim(
            "Cellular V2V bound is very tight (Fig. DSRC)",
            f"bound ÷ simulated 99 % quantile, n = 10, λ = 2/s: load-aware {own:.1f}× "
            f"(every station Poisson, the figure's simulation); saturated "
            f"{saturated.delay_bound(1e-2) / poisson_q:.1f}× on the same, "
            f"{saturated.delay_bound(1e-2) / saturated_q:.1f}× with the contenders saturated",
            own <= 1.5,
        )
    )
    summary = pd.read_csv(folder / "delay_summary.csv")
    factors = []
    for rate, mm in summary[summary["network"] == "mmWave"].groupby("arrival_rate"):
        by_n = dict(zip(mm["n_vehicles"], mm["mean_bound_s"], strict=True))
        for n, m in by_n.items():
            n2 = 2 * n - 1  # doubling the hop count n − 1 (leader to tail)
            if n2 in by_n and np.isfinite(by_n[n2]) and m > 0:
                factors.append((rate, n, n2, by_n[n2] / m))
    text = "; ".join(f"λ = {r:g}/s, n = {a} → {b}: {f:.2f}×" for r, a, b, f in factors)
    claims.append(
        claim(
            "Twice the vehicles: mmWave delay about 4× (Fig. mmWave)",
            "mean-delay bound when the hop count doubles: " + (text or "no pair"),
            bool(factors) and all(3.0 <= f <= 5.0 for *_, f in factors),
        )
    )
    d = pd.read_csv(folder / "delay_d_mean.csv")
    top = d[d["arrival_rate"] == d["arrival_rate"].max()].set_index("network")["mean_bound_s"]
    hyb = float(top.get("hybrid split", math.nan))
    best_pure = float(min(top.get("cellular", math.inf), top.get("mmWave", math.inf)))
    claims.append(
        claim(
            "Hybrid beats both pure networks at high load (Fig. average)",
            f"mean-delay bound at λ = {d['arrival_rate'].max():g}/s: hybrid {hyb * 1e3:.3g} ms, "
            f"best pure network {best_pure * 1e3:.3g} ms",
            hyb < best_pure,
        )
    )
    return claims


def claim(claim: str, measured: str, confirmed: bool) -> dict[str, Any]:
    """One row of an experiment's verdicts (:data:`Claims`): the paper's ``claim``, what was
    ``measured``, and ``confirmed`` as the verdict."""
    return {
        "claim": claim,
        "measured": measured,
        "verdict": "confirmed" if confirmed else "not confirmed",
    }


def _analyse_stability(
    out: Path, cfg: ReproduceConfig, specs: Mapping[str, list[RunSpec]]
) -> list[dict[str, Any]]:
    claims: list[dict[str, Any]] = []
    _write_series(
        out,
        "stability",
        specs["stability"],
        speed_changing_vehicles,
        "Stability: followers changing speed per 1 s slot (straight, channel degrades at 5 s)",
        "vehicles changing speed",
    )
    s = _summaries(out, specs["stability"])
    conv = s.groupby("label")["convergence_time_s"].max()
    idc = conv[[c for c in conv.index if c.startswith("IDC")]]
    claims.append(
        claim(
            "IDC platoon stable within 20 s (Fig. stability)",
            "slowest convergence over seeds: "
            + ", ".join(f"{k} {v:.1f} s" for k, v in idc.items()),
            bool(len(idc)) and bool((idc <= 20.0).all()),
        )
    )
    order = [idc.get(f"IDC k2={k}", math.nan) for k in (1.1, 1.2, 1.3)]
    claims.append(
        claim(
            "Lower f2 (k2) settles faster (Fig. stability)",
            "convergence for k2 = 1.1, 1.2, 1.3: " + ", ".join(f"{v:.1f} s" for v in order),
            all(a <= b for a, b in itertools.pairwise(order)),
        )
    )
    return claims


def _analyse_prediction(
    out: Path, cfg: ReproduceConfig, specs: Mapping[str, list[RunSpec]]
) -> list[dict[str, Any]]:
    claims: list[dict[str, Any]] = []
    _write_series(
        out,
        "prediction",
        specs["prediction"],
        speed_changing_vehicles,
        "Prediction: followers changing speed per 1 s slot (load fluctuates after 5 s)",
        "vehicles changing speed",
    )
    stable_from = cfg.duration_s / 3
    counts = {}
    for spec, table in _tables(out, specs["prediction"]):
        c = speed_changing_vehicles(table)
        counts.setdefault(spec.label, []).append(
            float(c[c["time_s"] >= stable_from]["value"].sum())
        )
    w = float(np.mean(counts.get("IDC with prediction", [math.nan])))
    wo = float(np.mean(counts.get("IDC without", [math.nan])))
    claims.append(
        claim(
            "Prediction: far fewer speed changes in the stable period (Fig. prediction)",
            f"vehicle-slots with a speed change after {stable_from:g} s: with {w:.1f}, "
            f"without {wo:.1f} (mean over seeds)",
            w < 0.5 * wo,
        )
    )
    return claims


def _analyse_distances(
    out: Path, cfg: ReproduceConfig, specs: Mapping[str, list[RunSpec]]
) -> list[dict[str, Any]]:
    claims: list[dict[str, Any]] = []
    _write_series(
        out,
        "distances",
        specs["distances"],
        follower_mean_gap,
        "Mean inter-vehicle gap over time (straight, k2 = 1.1 for IDC)",
        "mean gap (m)",
    )
    s = _summaries(out, specs["distances"])
    conv = s.groupby("label")["convergence_time_s"].mean()
    for suffix, (scenario, _) in NETWORKS.items():
        net = "6G mmWave, 0.01 s steps" if suffix else "cellular V2V, 0.1 s steps"
        idc = f"IDC{suffix}"
        here = s[s["scenario"] == scenario]
        gap = here.groupby("label")["settled_mean_gap_m"].mean()
        claims.append(
            claim(
                f"IDC converges within about 10 s (Fig. distances; {net})",
                f"{idc} convergence, mean over seeds: {conv.get(idc, math.nan):.1f} s",
                conv.get(idc, math.inf) <= 10.0,
            )
        )
        claims.append(
            claim(
                f"IDC keeps the shortest gap of all controllers at 7.5 m/s (Fig. distances; {net})",
                "settled mean gap: " + ", ".join(f"{k} {v:.2f} m" for k, v in gap.items()),
                bool(len(gap)) and gap.idxmin() == idc,
            )
        )
    return claims


def _analyse_capacity(
    out: Path, cfg: ReproduceConfig, specs: Mapping[str, list[RunSpec]]
) -> list[dict[str, Any]]:
    from safegap.metrics import MANUAL_DRIVING_GAP_M, capacity_veh_per_km

    claims: list[dict[str, Any]] = []
    s = _summaries(out, specs["distances"])
    lengths = s["vehicle_length_m"].dropna().unique()
    if len(lengths) != 1:
        raise ValueError(f"capacity needs one vehicle length over the runs, found {lengths}")
    length = float(lengths[0])
    cap = s.groupby("label")["settled_mean_gap_m"].agg(["mean", "std"]).fillna(0.0)
    labels = [*cap.index, "manual 30 m rule"]
    caps = [capacity_veh_per_km(g, length) for g in cap["mean"]]
    errs = [
        abs(capacity_veh_per_km(g, length) - capacity_veh_per_km(g + sd, length))
        for g, sd in zip(cap["mean"], cap["std"], strict=True)
    ]
    manual = capacity_veh_per_km(MANUAL_DRIVING_GAP_M, length)
    folder = out / "capacity"
    folder.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(
        {"label": labels, "capacity_veh_per_km_lane": [*caps, manual], "spread": [*errs, 0.0]}
    ).to_csv(folder / "aggregate.csv", index=False)
    _bar_figure(
        labels,
        [*caps, manual],
        [*errs, 0.0],
        "Road capacity at the settled gap (5 m vehicles)",
        "vehicles per km per lane",
        folder / "capacity.png",
    )
    by = dict(zip(cap.index, caps, strict=True))
    for suffix in NETWORKS:
        net = "6G mmWave" if suffix else "cellular V2V"
        idc_cap = by.get(f"IDC{suffix}", math.nan)
        claims.append(
            claim(
                f"About 3× the road capacity of the 30 m manual-driving rule ({net})",
                f"IDC{suffix} {idc_cap:.1f} vs manual {manual:.1f} vehicles/km/lane: "
                f"{idc_cap / manual:.2f}×",
                idc_cap / manual >= 2.7,
            )
        )
        sensor = max(by.get(f"SCDC{suffix}", math.nan), by.get(f"VCDC{suffix}", math.nan))
        claims.append(
            claim(
                f"About 10 % more capacity than sensor-only control (SCDC/VCDC; {net})",
                f"IDC{suffix} {idc_cap:.1f} vs best sensor-only {sensor:.1f} vehicles/km/lane: "
                f"{(idc_cap / sensor - 1) * 100:+.0f} %",
                idc_cap >= 1.05 * sensor,
            )
        )
    return claims


def _analyse_urgent_brake(
    out: Path, cfg: ReproduceConfig, specs: Mapping[str, list[RunSpec]]
) -> list[dict[str, Any]]:
    claims: list[dict[str, Any]] = []
    _write_series(
        out,
        "urgent_brake",
        specs["urgent_brake"],
        last_vehicle_speed,
        "Urgent brake: speed of the last vehicle (leader brakes at 6 m/s² at 15 s)",
        "speed (m/s)",
    )
    s = _summaries(out, specs["urgent_brake"])
    react = s.groupby("label")["last_vehicle_reaction_s"].agg(["mean", "max"])
    collided = s.groupby("label")["collisions"].sum()
    for suffix in NETWORKS:
        idc = f"IDC{suffix}"
        coop = react["mean"].get(idc, math.nan)
        worst = react["max"].get(idc, math.nan)
        sensor = min(
            react["mean"].get(f"SCDC{suffix}", math.inf),
            react["mean"].get(f"VCDC{suffix}", math.inf),
        )
        how = (
            "emergency message relayed hop by hop by the mmWave chain inside the 0.01 s step"
            if suffix
            else "one cellular broadcast, each receiver with its own drawn delay, 0.1 s steps"
        )
        claims.append(
            claim(
                f"Cooperative urgent-brake reaction far faster than a sensor chain{suffix}",
                f"last vehicle starts braking after: {idc} {coop:.2f} s, fastest sensor-only "
                f"{sensor:.2f} s",
                coop < sensor,
            )
        )
        claims.append(
            claim(
                f"Cooperative reaction within milliseconds (≤ 25 ms, 3GPP TS 22.186){suffix}",
                f"{idc} last-vehicle reaction {coop * 1e3:.0f} ms mean, {worst * 1e3:.0f} ms "
                f"worst, leader's first hard braking to the last of six ({how}); contacts "
                "over the runs: "
                + ", ".join(
                    f"{k} {int(v)}"
                    for k, v in collided.items()
                    if k.endswith(" (6G)") == bool(suffix)
                ),
                worst <= 0.025,
            )
        )
    return claims


def _analyse_safety(
    out: Path, cfg: ReproduceConfig, specs: Mapping[str, list[RunSpec]]
) -> list[dict[str, Any]]:
    claims: list[dict[str, Any]] = []
    s = _summaries(out, specs["safety"])
    agg = safety_aggregate(s)
    folder = out / "safety"
    agg.to_csv(folder / "aggregate.csv", index=False)
    _safety_figure(agg, folder / "safety.png")
    for c in SAFETY_CONTROLLERS:
        rows = agg[agg["controller"] == c]
        claims.append(
            claim(
                f"No contact in urgent-brake runs at any p and outage pattern ({c})",
                f"{int(rows['contacts'].sum())} contacts in {int(rows['runs'].sum())} runs; "
                + "; ".join(
                    f"{pat}: {int(g['contacts'].sum())}/{int(g['runs'].sum())}, min gap "
                    f"{g['min_gap_m'].min():.2f} m, {g['time_below_standstill_s'].mean():.1f} s "
                    "below s0"
                    for pat, g in rows.groupby("pattern", sort=False)
                ),
                int(rows["contacts"].sum()) == 0,
            )
        )
    idc = agg[(agg["controller"] == "idc") & (agg["pattern"] == "none")]
    claims.append(
        claim(
            "p is the share of beacons later than D; the guard acts more often as p grows (idc)",
            "; ".join(
                f"p={r.p:g}: late {r.beacons_late_share:.4f}, "
                f"{r.guard_interventions_per_vehicle_hour:.0f} guard interventions/vehicle-h"
                for r in idc.itertuples()
            )
            + " (cellular, saturated contenders in the delays and the bound, no outage)",
            bool(len(idc))
            and bool((idc["beacons_late_share"] <= idc["p"] + 1e-12).all())
            and bool(idc["guard_interventions_per_vehicle_hour"].is_monotonic_increasing),
        )
    )
    return claims


def safety_aggregate(summaries: pd.DataFrame) -> pd.DataFrame:
    """Per controller, outage pattern and p (from the safety runs' ``label``
    ``controller|pattern|p=…``): runs, runs with contact, the smallest gap, and the means of
    time below the standstill margin, guard interventions per vehicle-hour and late beacons."""
    cols = ["controller", "pattern", "p"]
    if summaries.empty:
        return pd.DataFrame(columns=[*cols, "runs", "contacts", "min_gap_m"])
    s = summaries.copy()
    parts = s["label"].str.split("|", expand=True)
    s["pattern"] = parts[1]
    s["p"] = parts[2].str.removeprefix("p=").astype(float)
    s["contact"] = s["collisions"].fillna(0) > 0
    g = s.groupby(cols, sort=False)
    out = g.agg(
        runs=("contact", "size"),
        contacts=("contact", "sum"),
        min_gap_m=("min_gap_m", "min"),
        time_below_standstill_s=("time_below_standstill_s", "mean"),
        guard_interventions_per_vehicle_hour=("guard_interventions_per_vehicle_hour", "mean"),
        beacons_late_share=("beacons_late_share", "mean"),
        beacons_lost_share=("beacons_lost_share", "mean"),
    )
    return out.reset_index().sort_values(cols, kind="stable").reset_index(drop=True)


def _plan_bottleneck(cfg: ReproduceConfig) -> list[RunSpec]:
    from safegap import bottleneck

    sweep = bottleneck.BottleneckSweep.for_reproduction(quick=cfg.quick, seeds=cfg.bottleneck_seeds)
    return bottleneck.plan(sweep)


def _analyse_bottleneck(
    out: Path, cfg: ReproduceConfig, specs: Mapping[str, list[RunSpec]]
) -> list[dict[str, Any]]:
    from safegap import bottleneck

    # The settled-gap estimate of the capacity experiment, when it ran, quoted beside the flows.
    settled = ""
    path = out / "capacity" / "aggregate.csv"
    if path.is_file():
        cap = pd.read_csv(path).set_index("label")["capacity_veh_per_km_lane"]
        settled = ", ".join(f"{k} {v:.0f} veh/km/lane" for k, v in cap.items())
    return bottleneck.analyse(out, specs["bottleneck"], settled=settled)


@dataclass(frozen=True)
class Experiment:
    """One experiment of the reproduction: the SUMO runs it plans, the experiments whose runs
    it reads besides its own, and its analysis (aggregates, figure, claims)."""

    name: str
    plan: Callable[[ReproduceConfig], list[RunSpec]]
    analyse: Callable[[Path, ReproduceConfig, Plan], Claims]
    reads: tuple[str, ...] = ()


#: Every experiment, by name, in the order of the report.
EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment("delay", _no_runs, _analyse_delay),
        Experiment("stability", _plan_stability, _analyse_stability),
        Experiment("prediction", _plan_prediction, _analyse_prediction),
        Experiment("distances", _plan_distances, _analyse_distances),
        Experiment("urgent_brake", _plan_urgent_brake, _analyse_urgent_brake),
        Experiment("capacity", _no_runs, _analyse_capacity, reads=("distances",)),
        Experiment("safety", _plan_safety, _analyse_safety),
        Experiment("bottleneck", _plan_bottleneck, _analyse_bottleneck),
    )
}


def reproduce(
    cfg: ReproduceConfig,
    *,
    executor: Any = None,
    progress: Any = None,
    experiments: Sequence[str] = tuple(EXPERIMENTS),
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Runs every experiment, writes results, figures and ``report.md``; returns the claims and
    the counts of executed and skipped runs."""
    from safegap.batch import run_batch

    unknown = [e for e in experiments if e not in EXPERIMENTS]
    if unknown:
        raise ValueError(f"unknown experiment(s) {unknown}; choose from {', '.join(EXPERIMENTS)}")
    selected = [e for e in EXPERIMENTS if e in experiments]
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    specs = selected_plan(cfg, selected)
    flat = [s for group in specs.values() for s in group]
    result = run_batch(flat, out, executor=executor, progress=progress)
    log(f"runs: {result.executed} executed, {result.skipped} skipped (already written)")
    for failure in result.failures:
        log(f"run failed: {failure['run_id']}: {failure['error']}")
    claims: list[dict[str, Any]] = []

    for name, group in specs.items():
        folder = out / name
        folder.mkdir(parents=True, exist_ok=True)
        _summaries(out, group).to_csv(folder / "summary.csv", index=False)

    for name in selected:
        claims += EXPERIMENTS[name].analyse(out, cfg, specs)

    elapsed = time.perf_counter() - t0
    _report(out, claims, cfg, selected, result.executed, result.skipped, elapsed)
    return {
        "claims": claims,
        "executed": result.executed,
        "skipped": result.skipped,
        "failures": result.failures,
        "elapsed_s": elapsed,
    }


def _safety_figure(agg: pd.DataFrame, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12.0, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    styles = {"idc": "-", "idc-paper": ":"}
    for (c, pattern), rows in agg.groupby(["controller", "pattern"], sort=False):
        p = rows["p"].to_numpy()
        label = f"{c}, {pattern}"
        axes[0].plot(p, rows["contacts"] / rows["runs"], "o" + styles.get(c, "-"), label=label)
        axes[1].plot(p, rows["min_gap_m"], "o" + styles.get(c, "-"), label=label)
        if c == "idc":
            axes[2].plot(p, rows["guard_interventions_per_vehicle_hour"], "o-", label=pattern)
    axes[1].axhline(0.0, color="k", lw=0.8)
    titles = (
        ("share of runs with contact", "runs with contact"),
        ("smallest gap over the runs", "min gap (m)"),
        ("idc: guard interventions", "per vehicle-hour"),
    )
    for ax, (title, ylabel) in zip(axes, titles, strict=True):
        ax.set_xscale("log")
        ax.set_title(title)
        ax.set_xlabel("violation probability p")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize="x-small")
    axes[2].legend(fontsize="x-small")
    fig.suptitle("Safety: urgent brake at 15 s on cellular V2V (saturated), outage patterns")
    fig.savefig(path, dpi=150)
    return path


def configuration_lines(cfg: ReproduceConfig, experiments: Sequence[str]) -> list[str]:
    """The report's configuration, one line per kind of experiment that ran: the paper's
    experiments share ``cfg``'s seeds and run length; the bottleneck sweep has its own
    (:meth:`safegap.bottleneck.BottleneckSweep.for_reproduction`)."""
    kind = "quick" if cfg.quick else "full"
    lines = []
    paper = [e for e in experiments if e != "bottleneck"]
    if paper:
        lines.append(
            f"Configuration ({kind}) of {', '.join(paper)}: {cfg.seeds} seeds per configuration "
            f"({cfg.safety_seeds} for safety), {cfg.duration_s:g} s runs."
        )
    if "bottleneck" in experiments:
        from safegap import bottleneck

        sweep = bottleneck.BottleneckSweep.for_reproduction(
            quick=cfg.quick, seeds=cfg.bottleneck_seeds
        )
        lines.append(f"Configuration ({kind}) of bottleneck: {sweep.describe()}.")
    return lines


def _report(
    out: Path,
    claims: list[dict[str, Any]],
    cfg: ReproduceConfig,
    experiments: Sequence[str],
    executed: int,
    skipped: int,
    elapsed: float,
) -> Path:
    lines = [
        "# safegap — reproduction of the paper's evaluation",
        "",
        *configuration_lines(cfg, experiments),
        f"Runs executed: {executed}, skipped (already written): {skipped}; {elapsed:.0f} s.",
        "",
        "| paper's claim | our measurement | verdict |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {c['claim']} | {c['measured']} | {c['verdict']} |" for c in claims]
    lines += [
        "",
        "Figures and tables: `<experiment>/<experiment>.png`, `<experiment>/aggregate.csv` "
        "(mean and spread over seeds), `<experiment>/summary.csv` (one row per run), "
        "`<experiment>/runs/` (per-run Parquet and summary JSON); delay figures in `delay/`.",
        "SCDC and VCDC are reconstructions from the cited works' descriptions (docs/model.md).",
    ]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
