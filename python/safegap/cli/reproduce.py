"""``safegap reproduce``: the paper's evaluation as batch SUMO runs, figures and a report."""

from __future__ import annotations

import argparse
from pathlib import Path

from safegap.cli._command import Subparsers, add_command, output_folder
from safegap.errors import InvalidParameterError
from safegap.experiments import EXPERIMENTS, ReproduceConfig, reproduce, selected_plan


def add_parser(subparsers: Subparsers) -> None:
    """Adds ``safegap reproduce`` (its help: :func:`_reproduce`)."""
    p = add_command(subparsers, "reproduce", _reproduce)
    p.add_argument("--quick", action="store_true", help="short runs, 2 seeds (< 10 min)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    p.add_argument("--seeds", type=int, default=None, help="seeds per configuration")
    p.add_argument("--workers", type=int, default=2, help="parallel runs")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:port)")
    p.add_argument(
        "--only",
        nargs="+",
        choices=list(EXPERIMENTS),
        default=None,
        help="run only these experiments (e.g. --only bottleneck)",
    )


#: Most seeds per configuration the command takes (a full sweep at 3 seeds is ≈ 20 min on two
#: cores; 1,000 would be a week).
MAX_SEEDS = 1000


def _reproduce(args: argparse.Namespace) -> int:
    """``safegap reproduce``: reproduce the paper's evaluation: batch SUMO runs, figures and a
    report.

    Run every experiment of the paper's evaluation (delay figures, stability, prediction,
    distances, urgent brake, capacity, safety, and the merge bottleneck's discharge flow against
    the connected share: bottleneck) as independent SUMO runs, aggregate them over seeds and
    write figures, CSVs and DIR/report.md. Restarted with the same arguments it skips the runs
    already written.
    """
    from tqdm import tqdm

    from safegap.batch import open_executor

    if args.seeds is not None and not 1 <= args.seeds <= MAX_SEEDS:
        raise InvalidParameterError(
            f"--seeds = {args.seeds} is invalid: expected an integer in [1, {MAX_SEEDS}]",
            "--seeds",
            str(args.seeds),
            f"[1, {MAX_SEEDS}]",
        )
    output_folder(args.out)
    cfg = ReproduceConfig.make(args.out, quick=args.quick, seeds=args.seeds)
    experiments = tuple(args.only or EXPERIMENTS)
    n = sum(len(v) for v in selected_plan(cfg, experiments).values())
    with (
        open_executor(args.executor, workers=args.workers, scheduler=args.scheduler) as ex,
        tqdm(total=n, unit="run", desc="reproduce") as bar,
    ):
        res = reproduce(cfg, executor=ex, progress=bar, experiments=experiments, log=tqdm.write)
    for c in res["claims"]:
        print(f"[{c['verdict']}] {c['claim']}: {c['measured']}")
    print(f"report: {Path(args.out) / 'report.md'}")
    return 0 if not res["failures"] else 1
