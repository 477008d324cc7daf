"""``safegap bench``: the performance figures of DESIGN §12 as ratios measured in one run.

Three parts, each a ratio of two measurements taken by this command on this machine:

(a) the controlled SUMO loop (IDC, :meth:`PlatoonRun.run`) against a bare SUMO run of the same
    scenario with the same vehicles under SUMO's own car-following (:meth:`PlatoonRun.run_bare`),
    for the 6-vehicle ``straight`` scenario and a 100-vehicle variant of it;
(b) the shipped surrogate of each network kind against its exact bound through the Python API
    (single queries and a numpy batch), and the exact per-query times of the models of the
    criterion benches;
(c) batch throughput (``batch.open_executor("local")``) with 2 workers against 1 worker on the
    same set of runs, on warmed pools and from a cold start;
(d) the SUMO plugin (:class:`safegap.sumo.PlatoonControl`) on 1,000 controlled vehicles among
    1,000 human drivers against the same scenario without it
    (:func:`safegap.sumo.plugin_bench.bench_plugin`).

Writes JSON (``--out``) and prints a table. ``--quick`` shortens every part (for tests: the
structure of the output, not its figures).
"""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from typing import Any

__all__ = ["batch_scaling", "bound_queries", "plugin_overhead", "run_bench", "sumo_overhead"]

#: Targets of DESIGN §12 used by this command.
TARGET_SUMO_RATIO = 1.5
TARGET_SURROGATE_SPEEDUP = 100.0
TARGET_BATCH_SPEEDUP = 1.7

#: At least the initial gap (6.5 m in ``straight``) plus the length (5 m) of the bundled
#: ``platoon`` vType, for the leader position (10 m gaps when it was set).
_VEHICLE_PITCH_M = 5.0 + 10.0


def platoon_overrides(n_vehicles: int, duration_s: float) -> dict[str, Any]:
    """Overrides of the ``straight`` scenario for an ``n_vehicles`` platoon over ``duration_s``.

    The leader starts far enough down the 6 km road for every vehicle to be inserted at the
    scenario's gap behind its predecessor, with at least 200 m to spare behind the last one.
    """
    if n_vehicles < 2:
        raise ValueError(f"n_vehicles = {n_vehicles} is invalid: expected an integer >= 2")
    return {
        "duration_s": float(duration_s),
        "platoon.vehicles": [f"p{i}" for i in range(n_vehicles)],
        "platoon.leader_position_m": 200.0 + n_vehicles * _VEHICLE_PITCH_M,
    }


def sumo_overhead(
    n_vehicles: int,
    duration_s: float,
    *,
    repeats: int = 1,
    controller: str = "idc",
    step_length_s: float = 0.1,
    scenario: str = "straight",
) -> dict[str, Any]:
    """The controlled loop against the bare loop, same scenario, vehicles and steps (of
    ``step_length_s``: the 0.01 s case is the step of the 6G scenarios; ``scenario`` =
    ``"straight-6g"`` runs IDC on its mmWave network).

    Each repeat runs bare then controlled, each in its own libsumo session (session start
    excluded from both). Two ratios, each of the fastest repeat (the least disturbed by other
    load on the machine):

    - ``step_ratio``: mean wall time of one loop step, controlled over bare. The controlled
      step is timed between the first and the last ``progress`` callback of
      :meth:`PlatoonRun.run` (steps 2..N), so it excludes the run's set-up (controller and
      predictor fit, delay pools, first departures) and its table and summary;
    - ``run_ratio``: the whole :meth:`PlatoonRun.run` call over the whole bare run, set-up and
      post-processing included.
    """
    from safegap.sumo import PlatoonRun

    overrides = {**platoon_overrides(n_vehicles, duration_s), "step_length_s": step_length_s}
    bare_run: list[float] = []
    bare_step: list[float] = []
    run_s: list[float] = []
    step_s: list[float] = []
    steps = 0
    completed = True
    bare_present = n_vehicles
    for _ in range(repeats):
        with PlatoonRun(scenario, controller=controller, overrides=overrides) as run:
            b = run.run_bare()
        bare_run.append(b["wall_time_s"])
        bare_step.append(b["step_time_s"])
        bare_present = min(bare_present, b["vehicles_at_end"])
        steps = b["steps"]
        if steps < 2:
            raise ValueError(f"duration_s = {duration_s} is too short: expected >= 2 steps")
        stamps: list[float] = []

        def stamp(step: int, total: int, stamps: list[float] = stamps) -> None:
            stamps.append(time.perf_counter())

        with PlatoonRun(scenario, controller=controller, overrides=overrides) as run:
            t0 = time.perf_counter()
            result = run.run(progress=stamp)
            run_s.append(time.perf_counter() - t0)
        step_s.append((stamps[-1] - stamps[0]) / (len(stamps) - 1))
        completed = completed and result.summary["completed"] and len(stamps) == steps
    return {
        "scenario": scenario,
        "vehicles": n_vehicles,
        "controller": controller,
        "step_length_s": step_length_s,
        "steps": steps,
        "repeats": repeats,
        "bare_step_us": min(bare_step) * 1e6,
        "controlled_step_us": min(step_s) * 1e6,
        "step_ratio": min(step_s) / min(bare_step),
        "bare_run_s": min(bare_run),
        "controlled_run_s": min(run_s),
        "run_ratio": min(run_s) / min(bare_run),
        "target_ratio": TARGET_SUMO_RATIO,
        "controlled_completed": bool(completed),
        "bare_vehicles_at_end": bare_present,
    }


def _per_call_s(f: Callable[[], object], min_time_s: float) -> float:
    """Median seconds per call of ``f`` over 5 rounds of at least ``min_time_s`` / 5 each."""
    f()  # warm-up (first call may build caches)
    rounds: list[float] = []
    for _ in range(5):
        calls = 0
        t0 = time.perf_counter()
        while True:
            f()
            calls += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= min_time_s / 5:
                break
        rounds.append(elapsed / calls)
    return statistics.median(rounds)


def bound_queries(min_time_s: float = 1.0, *, batch_points: int = 1_000_000) -> dict[str, Any]:
    """Per-query time of the exact bounds through the Python API, and the surrogate against the
    exact bound of each kind (:func:`surrogate_queries`).

    The models are those of the criterion benches (``benches/bounds.rs``,
    ``benches/mmwave_hybrid.rs``): cellular n = 10, λ = 4 /s with the default (load-aware)
    contention (criterion's ``cellular/load_aware_*``; ``cellular/delay_bound`` is the saturated
    model); mmWave n = 10, λ = 20 000 /s; hybrid split of cellular λ = 8 /s and mmWave λ = 8 /s.
    """
    import safegap

    cell = safegap.CellularV2V(n_vehicles=10, arrival_rate=4.0)
    mm = safegap.MmWaveChain(n_vehicles=10, arrival_rate=20_000.0)
    hyb = safegap.Hybrid(
        cellular=safegap.CellularV2V(n_vehicles=10, arrival_rate=8.0),
        mmwave=safegap.MmWaveChain(n_vehicles=10, arrival_rate=8.0),
    )
    exact = {
        "cellular_us": _per_call_s(lambda: cell.delay_bound(1e-3), min_time_s) * 1e6,
        "mmwave_us": _per_call_s(lambda: mm.delay_bound(1e-3), min_time_s) * 1e6,
        "hybrid_split_us": _per_call_s(lambda: hyb.delay_bound(1e-3), min_time_s) * 1e6,
    }
    surrogate = {
        kind: surrogate_queries(kind, min_time_s, batch=batch_points) for kind in SURROGATE_KINDS
    }
    return {"exact": exact, "surrogate": surrogate, "target_speedup": TARGET_SURROGATE_SPEEDUP}


#: Network kinds with a shipped surrogate.
SURROGATE_KINDS = ("cellular", "mmwave", "hybrid")

#: Throughput target of the surrogate's numpy batch (issue 5), queries per second.
TARGET_SURROGATE_BATCH_QPS = 1e6


def surrogate_queries(kind: str, min_time_s: float = 1.0, *, batch: int = 1_000_000) -> dict:
    """The shipped surrogate of ``kind`` against its exact bound through the Python API.

    Single queries use the inputs of the criterion bench (``benches/surrogate.rs``): ε = 1e-3,
    λ the geometric middle of the domain, n = 8, SNR = 15 dB, φ = 0.5. ``speedup`` is the
    exact per-query time over the surrogate's (both including the Python call);
    ``batch_qps`` is the throughput of ``delay_bound_batch`` over ``batch`` random points of
    the domain (numpy in and out, GIL released) and ``batch_speedup`` the exact per-query time
    over the batch's.
    """
    import numpy as np

    import safegap

    s = safegap.Surrogate.default(kind)
    d = s.domain
    lam = float(np.sqrt(d["arrival_rate"][0] * d["arrival_rate"][1]))
    # Literal keywords, not **kwargs: unpacking a dict per call would add ≈ 0.3 µs of harness.
    sur = _per_call_s(
        lambda: s.delay_bound(
            kind=kind, epsilon=1e-3, arrival_rate=lam, n_vehicles=8, snr_db=15.0, mmwave_share=0.5
        ),
        min_time_s,
    )
    exact = _per_call_s(
        lambda: s.exact_delay_bound(
            kind=kind, epsilon=1e-3, arrival_rate=lam, n_vehicles=8, snr_db=15.0, mmwave_share=0.5
        ),
        min_time_s,
    )
    g = np.random.default_rng(0)

    def log_uniform(r: tuple[float, float]) -> np.ndarray:
        return np.exp(g.uniform(np.log(r[0]), np.log(r[1]), batch))

    points: dict[str, Any] = {
        "epsilon": log_uniform(d["epsilon"]),
        "arrival_rate": log_uniform(d["arrival_rate"]),
        "n_vehicles": g.integers(d["n_vehicles"][0], d["n_vehicles"][1] + 1, batch),
    }
    for key in ("snr_db", "mmwave_share"):
        if key in d:
            points[key] = g.uniform(*d[key], batch)
    rounds = []
    for _ in range(3):
        t0 = time.perf_counter()
        s.delay_bound_batch(kind=kind, **points)
        rounds.append(time.perf_counter() - t0)
    per_query = min(rounds) / batch
    return {
        "surrogate_us": sur * 1e6,
        "exact_us": exact * 1e6,
        "speedup": exact / sur,
        "batch_points": batch,
        "batch_qps": 1.0 / per_query,
        "batch_speedup": exact / per_query,
        "target_speedup": TARGET_SURROGATE_SPEEDUP,
        "target_batch_qps": TARGET_SURROGATE_BATCH_QPS,
    }


def _warm_worker() -> int:
    """A pool task that imports what a run needs, then holds its worker briefly (so the pool's
    other workers take the other warm-up tasks); returns the worker's pid."""
    import safegap.sumo  # noqa: F401

    time.sleep(0.3)
    return os.getpid()


def batch_scaling(runs: int, duration_s: float, *, repeats: int = 1) -> dict[str, Any]:
    """``runs`` IDC runs through ``open_executor("local")`` with 1 and with 2 workers.

    Each round opens the pool and warms every worker (one task per worker that imports
    pandas, libsumo and the extension: ``startup_s``), then times the batch itself
    (``one_worker_s``, ``two_workers_s``) and the pool's shutdown (``shutdown_s``). The speed-up
    is t(1 worker) / t(2 workers) of the batch on warm pools, each the fastest of ``repeats``
    alternating rounds (1, 2, 1, 2, ...); ``whole_speedup`` is the same ratio with start-up and
    shutdown included, the cost of a batch of this size from a cold start.
    """
    from safegap.batch import RunSpec, open_executor, run_batch

    specs = [
        RunSpec("bench", "straight", "idc", seed, (("duration_s", float(duration_s)),))
        for seed in range(runs)
    ]
    times: dict[int, list[float]] = {1: [], 2: []}
    whole: dict[int, list[float]] = {1: [], 2: []}
    startup: dict[int, list[float]] = {1: [], 2: []}
    executed: dict[int, int] = {}
    for _ in range(repeats):
        for workers in (1, 2):
            with tempfile.TemporaryDirectory(prefix="safegap-bench-") as out:
                t0 = time.perf_counter()
                with open_executor("local", workers=workers) as pool:
                    for f in [pool.submit(_warm_worker) for _ in range(workers)]:
                        f.result()
                    t1 = time.perf_counter()
                    result = run_batch(specs, out, executor=pool)
                    t2 = time.perf_counter()
                t3 = time.perf_counter()
                times[workers].append(t2 - t1)
                whole[workers].append(t3 - t0)
                startup[workers].append(t1 - t0)
                if result.failures:
                    raise RuntimeError(f"batch runs failed: {result.failures}")
                executed[workers] = result.executed
    return {
        "runs": runs,
        "duration_s": duration_s,
        "repeats": repeats,
        "one_worker_s": min(times[1]),
        "two_workers_s": min(times[2]),
        "one_worker_all_s": times[1],
        "two_workers_all_s": times[2],
        "startup_s": {str(w): min(v) for w, v in startup.items()},
        "whole_one_worker_s": min(whole[1]),
        "whole_two_workers_s": min(whole[2]),
        "whole_speedup": min(whole[1]) / min(whole[2]),
        "executed": [executed[1], executed[2]],
        "speedup": min(times[1]) / min(times[2]),
        "target_speedup": TARGET_BATCH_SPEEDUP,
        "cpu_count": os.cpu_count(),
    }


def run_bench(*, quick: bool = False) -> dict[str, Any]:
    """All three parts; ``quick`` shortens every run (figures then say little)."""
    if quick:
        sumo_cases = [(6, 3.0, 0.1, "straight"), (100, 1.0, 0.1, "straight")]
        sumo_cases += [(6, 0.5, 0.01, "straight"), (6, 0.5, 0.01, "straight-6g")]
        repeats, query_time, batch_runs, batch_s, batch_repeats = 1, 0.05, 2, 1.0, 1
    else:
        sumo_cases = [(6, 60.0, 0.1, "straight"), (100, 20.0, 0.1, "straight")]
        sumo_cases += [(6, 30.0, 0.01, "straight"), (6, 30.0, 0.01, "straight-6g")]
        repeats, query_time, batch_runs, batch_s, batch_repeats = 3, 2.0, 24, 60.0, 2
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "quick": quick,
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "load_average_at_start": load,
        },
        "sumo": [
            sumo_overhead(n, d, repeats=repeats, step_length_s=dt, scenario=sc)
            for n, d, dt, sc in sumo_cases
        ],
        "bounds": bound_queries(query_time, batch_points=10_000 if quick else 1_000_000),
        "batch": batch_scaling(batch_runs, batch_s, repeats=batch_repeats),
        "plugin": plugin_overhead(quick=quick),
    }


def plugin_overhead(*, quick: bool = False) -> dict[str, Any]:
    """Part (d): the plugin's step against the bare step (``bench_plugin``); ``quick``: 100
    controlled among 100 humans, 20 steps, one repeat."""
    from safegap.sumo.plugin_bench import bench_plugin

    if quick:
        return bench_plugin(controlled=100, humans=100, steps=20, repeats=1)
    return bench_plugin(controlled=1000, humans=1000, steps=200, repeats=3)


def format_table(report: dict[str, Any]) -> str:
    """The report as a plain-text table: one line per figure with its target."""
    rows = [("benchmark", "measured", "target")]
    for case in report["sumo"]:
        rows.append(
            (
                f"SUMO step, {case['scenario']}, {case['vehicles']} vehicles, "
                f"{case['step_length_s']:g} s steps, {case['controller']} / bare",
                f"{case['step_ratio']:.2f}x ({case['controlled_step_us']:.0f} us / "
                f"{case['bare_step_us']:.0f} us)",
                f"<= {case['target_ratio']}x",
            )
        )
        rows.append(
            (
                f"SUMO whole run, {case['scenario']}, {case['vehicles']} vehicles, "
                f"{case['step_length_s']:g} s steps, {case['steps']} steps",
                f"{case['run_ratio']:.2f}x ({case['controlled_run_s']:.3f} s / "
                f"{case['bare_run_s']:.3f} s)",
                "-",
            )
        )
    exact = report["bounds"]["exact"]
    rows.append(("cellular delay_bound (Python)", f"{exact['cellular_us']:.1f} us", "<= 20 us"))
    rows.append(("mmWave delay_bound (Python)", f"{exact['mmwave_us']:.1f} us", "<= 200 us"))
    rows.append(("hybrid delay_bound (Python)", f"{exact['hybrid_split_us']:.1f} us", "<= 200 us"))
    for kind, q in report["bounds"]["surrogate"].items():
        rows.append(
            (
                f"{kind} surrogate vs exact, single query (Python)",
                f"{q['speedup']:.0f}x ({q['surrogate_us']:.2f} us / {q['exact_us']:.1f} us)",
                f">= {q['target_speedup']:.0f}x",
            )
        )
        rows.append(
            (
                f"{kind} surrogate batch of {q['batch_points']:,} (numpy)",
                f"{q['batch_qps'] / 1e6:.1f} M queries/s ({q['batch_speedup']:.0f}x exact)",
                f">= {q['target_batch_qps'] / 1e6:.0f} M/s",
            )
        )
    b = report["batch"]
    rows.append(
        (
            f"batch, {b['runs']} runs, 2 workers / 1 worker (warm pools)",
            f"{b['speedup']:.2f}x ({b['one_worker_s']:.2f} s / {b['two_workers_s']:.2f} s)",
            f">= {b['target_speedup']}x",
        )
    )
    rows.append(
        (
            "  same, pool start-up and shutdown included",
            f"{b['whole_speedup']:.2f}x ({b['whole_one_worker_s']:.2f} s / "
            f"{b['whole_two_workers_s']:.2f} s)",
            "-",
        )
    )
    plugin = report.get("plugin")
    if plugin is not None:
        rows.append(
            (
                f"SUMO plugin step, {plugin['controlled']} controlled of {plugin['vehicles']} "
                "vehicles / bare",
                f"{plugin['ratio']:.2f}x ({plugin['plugin_step_s'] * 1e3:.2f} ms / "
                f"{plugin['sumo_step_s'] * 1e3:.2f} ms; CPU {plugin['cpu_ratio']:.2f}x)",
                f"<= {plugin['target_ratio']}x",
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(3)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
