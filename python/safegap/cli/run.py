"""``safegap run``: one SUMO platoon run, written as Parquet + JSON."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from safegap._io import jsonable
from safegap.cli._command import (
    Subparsers,
    add_command,
    add_seed_and_duration,
    gui_display,
    output_folder,
)
from safegap.registry import CONTROLLERS


def add_parser(subparsers: Subparsers) -> None:
    """Adds ``safegap run`` (its help: :func:`_run`)."""
    p = add_command(subparsers, "run", _run)
    p.add_argument("scenario", help="bundled scenario name or scenario folder")
    p.add_argument("--controller", default="idc", choices=list(CONTROLLERS))
    add_seed_and_duration(p)
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario.toml key (dotted path; VALUE is parsed as TOML), repeatable",
    )
    p.add_argument("--out", type=Path, default=Path("results/run"), help="output folder")
    p.add_argument("--gui", action="store_true", help="open sumo-gui (needs a display)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--plot", action="store_true", help="also write a PNG of gaps and speeds")


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings as a dict, each VALUE parsed as a TOML value (bare words as
    strings)."""
    import tomllib

    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"safegap: --set expects KEY=VALUE, got {item!r}")
        try:
            out[key] = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = raw
    return out


def _run(args: argparse.Namespace) -> int:
    """``safegap run``: run one SUMO platoon scenario under one controller.

    Run a scenario (a bundled name or a folder with scenario.toml) in SUMO with the platoon's
    speeds decided by the chosen controller. Writes the per-step table (Parquet), the summary
    (JSON) and the resolved scenario beside them.
    """
    from tqdm import tqdm

    from safegap.sumo import PlatoonRun

    overrides = parse_overrides(args.set)
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    gui_display(args.gui)
    output_folder(args.out)
    run = PlatoonRun(
        args.scenario,
        controller=args.controller,
        seed=args.seed,
        overrides=overrides,
        gui=args.gui,
    )
    # The bar appears with the first step, so that an error of the run's set-up (a bad trace,
    # a vehicle that cannot be inserted) is the only line printed.
    bars: list[Any] = []

    def progress(step: int, total: int) -> None:
        if args.no_progress:
            return
        if not bars:
            bars.append(tqdm(total=total, unit="step", desc=run.scenario.name))
        bars[0].update(step - bars[0].n)

    try:
        with run:
            result = run.run(progress=progress)
    finally:
        for bar in bars:
            bar.close()
    stem = f"{run.scenario.name}-{args.controller}-seed{args.seed}"
    paths = result.write(args.out, stem)
    if args.plot:
        from safegap import plots

        title = f"{run.scenario.name}: {args.controller}, seed {args.seed}"
        paths["figure"] = plots.save(
            plots.run_figure(result.table, title), Path(args.out) / f"{stem}.png"
        )
    s = result.summary
    print(
        json.dumps(
            jsonable(
                {
                    "end_reason": s["end_reason"],
                    "collisions": s["collisions"],
                    "mean_gap_m": s["mean_gap_m"],
                    "min_gap_m": s["min_gap_m"],
                    "convergence_time_s": s["convergence_time_s"],
                    "files": {k: str(v) for k, v in paths.items()},
                }
            ),
            indent=2,
            default=str,
        )
    )
    return 0 if s["completed"] else 1
