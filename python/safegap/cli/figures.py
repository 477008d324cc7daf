"""``safegap figures``: the paper's figures (PNG + CSV)."""

from __future__ import annotations

import argparse
from pathlib import Path

from safegap.cli._command import Subparsers, add_command, output_folder


def _delay_handler(args: argparse.Namespace) -> int:
    """``safegap figures delay``: delay CCDFs and mean delays: bound vs simulation, figures
    (a)-(d)."""
    from safegap.figures import DelayFigureConfig, delay_figures

    cfg = DelayFigureConfig.quick(args.seed) if args.quick else DelayFigureConfig(seed=args.seed)
    paths = delay_figures(output_folder(Path(args.out)), cfg)
    for p in paths:
        print(p)
    return 0


def add_parser(subparsers: Subparsers) -> None:
    """Registers ``safegap figures`` (its help: the module docstring) and its kinds."""
    parser = add_command(subparsers, "figures", doc=__doc__)
    kinds = parser.add_subparsers(dest="kind", metavar="KIND", required=True)
    delay = add_command(kinds, "delay", _delay_handler)
    delay.add_argument("--out", required=True, help="output directory")
    delay.add_argument("--seed", type=int, default=1, help="simulation seed (1)")
    delay.add_argument(
        "--quick", action="store_true", help="small samples (seconds, for tests), not for reading"
    )
