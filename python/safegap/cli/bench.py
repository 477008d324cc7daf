"""``safegap bench``: the SUMO loop, bound queries, batch scaling and the SUMO plugin, measured
as ratios."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from safegap._io import jsonable
from safegap.cli._command import Subparsers, add_command, output_file


def add_parser(subparsers: Subparsers) -> None:
    """Adds ``safegap bench`` (its help: :func:`_run`)."""
    p = add_command(subparsers, "bench", _run)
    p.add_argument("--out", type=Path, default=None, help="JSON file to write")
    p.add_argument("--quick", action="store_true", help="short runs (checks, not figures)")


def _run(args: argparse.Namespace) -> int:
    """``safegap bench``: measure the SUMO loop, bound queries, batch scaling and the plugin as
    ratios.

    Measure (a) the controlled SUMO loop against a bare SUMO run of the same scenario (6 and
    100 vehicles), (b) the surrogate against the exact bound, (c) batch throughput with 2
    workers against 1, (d) the SUMO plugin on 1,000 controlled vehicles among 1,000 others
    against the same scenario without it. Prints a table and writes JSON.
    """
    from safegap.bench import format_table, run_bench

    if args.out is not None:
        output_file(args.out)
    report = run_bench(quick=args.quick)
    print(format_table(report))
    if args.out is not None:
        out = Path(args.out)
        out.write_text(json.dumps(jsonable(report), indent=2) + "\n")
        print(f"wrote {out}")
    return 0
