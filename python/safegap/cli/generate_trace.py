"""``safegap generate-trace``: a generated network-condition trace written as CSV."""

from __future__ import annotations

import argparse
from pathlib import Path

from safegap.cli._command import Subparsers, add_command, key_values, output_file


def add_parser(subparsers: Subparsers) -> None:
    """Adds ``safegap generate-trace`` (register it in :data:`safegap.cli.COMMANDS`; its help:
    :func:`_generate_command`)."""
    p = add_command(subparsers, "generate-trace", _generate_command)
    p.add_argument("--n-steps", type=int, required=True, help="number of samples")
    p.add_argument("--seed", type=int, default=0, help="seed of the generator")
    p.add_argument("--out", type=Path, required=True, help="CSV file to write")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=JSON",
        help="override a generator parameter, e.g. step_s=0.1 or load_rate_pps=[5,20]; repeatable",
    )


def _generate_command(args: argparse.Namespace) -> int:
    """``safegap generate-trace``: write a generated network-condition trace as CSV.

    Generate a seeded Markov-modulated trace (weather-driven SNR, arrival rate, vehicles in
    range) and write it as CSV with columns time_s, snr_db, arrival_rate, n_vehicles, weather.
    """
    from safegap.traces import generate_trace, write_trace_csv

    params = key_values(args.set, "--set")
    frame = generate_trace(args.n_steps, seed=args.seed, params=params or None)
    write_trace_csv(frame, output_file(args.out))
    print(f"wrote {len(frame)} samples to {args.out}")
    return 0
