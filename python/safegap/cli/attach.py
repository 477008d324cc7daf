"""``safegap attach``: safegap's controllers on the connected vehicles of any SUMO scenario."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from safegap._io import jsonable
from safegap.cli._command import (
    Subparsers,
    add_command,
    add_seed_and_duration,
    gui_display,
    key_values,
    output_folder,
)
from safegap.registry import CORE_CONTROLLERS


def add_parser(subparsers: Subparsers) -> None:
    """Adds ``safegap attach`` (its help: :func:`_attach`)."""
    p = add_command(subparsers, "attach", _attach)
    p.add_argument("sumocfg", type=Path, help="the scenario's .sumocfg file")
    p.add_argument(
        "--vtype", action="append", required=True, help="vType id to control (repeatable)"
    )
    p.add_argument("--controller", default="idc", choices=sorted(CORE_CONTROLLERS))
    p.add_argument("--network", default="cellular", choices=["cellular", "mmwave", "hybrid"])
    add_seed_and_duration(p)
    p.add_argument("--comm-range", type=float, default=300.0, help="communication range, m")
    p.add_argument("--keep-lane", action="store_true", help="controlled vehicles keep their lane")
    p.add_argument(
        "--yield-to-merging",
        action="store_true",
        help="cooperative merging, a zipper: controlled vehicles open gaps for merging ones",
    )
    p.add_argument(
        "--sumo-headway",
        action="store_true",
        help="set each controlled vehicle's SUMO tau to its safe distance's headway D + 2 dt",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=JSON",
        help="a keyword argument of the controller (repeatable), e.g. accel=2.6",
    )
    p.add_argument("--out", type=Path, default=Path("results/attach"), help="output folder")
    p.add_argument("--gui", action="store_true", help="open sumo-gui (starts without a click)")


def _attach(args: argparse.Namespace) -> int:
    """``safegap attach``: control the connected vehicles of your own SUMO scenario.

    Run a plain SUMO scenario (.sumocfg, no scenario.toml) with safegap controlling every
    vehicle of the given vType(s) in its traffic: platoons form from SUMO's leaders, other
    vehicles are left to SUMO. Writes the per-step table (Parquet), the summary and the
    configuration (JSON), as 'safegap run' does.
    """
    from safegap.sumo.plugin import attach

    gui_display(args.gui)
    output_folder(args.out)
    params = key_values(args.param, "--param")
    result = attach(
        args.sumocfg,
        gui=args.gui,
        duration_s=args.duration,
        seed=args.seed,
        vtypes=args.vtype,
        controller=args.controller,
        network=args.network,
        comm_range_m=args.comm_range,
        keep_lane=args.keep_lane,
        yield_to_merging=args.yield_to_merging,
        sumo_headway=args.sumo_headway,
        params=params,
    )
    paths = result.write(args.out)
    s = result.summary
    print(
        json.dumps(
            jsonable(
                {
                    k: s[k]
                    for k in (
                        "controlled_vehicles",
                        "platoons",
                        "collisions",
                        "min_gap_m",
                        "mode_share",
                        "uncontrolled_platoon_steps",
                        "handover_steps",
                    )
                }
            )
        )
    )
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0
