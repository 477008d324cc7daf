"""``safegap train-surrogate``: train, calibrate and write a neural surrogate of the delay bound."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path
from typing import Any

from tqdm import tqdm

from safegap import _core
from safegap.cli._command import Subparsers, add_command, output_file


class _Bar:
    """Progress sink for the Rust trainer: one tqdm bar per phase."""

    def __init__(self) -> None:
        self._bar: Any = None

    def start(self, phase: str, total: int) -> None:
        self.close()
        self._bar = tqdm(total=total, desc=phase, unit="pt" if "bound" in phase else "epoch")

    def advance(self, k: int) -> None:
        if self._bar is not None:
            self._bar.update(k)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _overestimates(split: str, stats: tuple[str, ...]) -> list[tuple[str, str, str]]:
    """The rows of the relative overestimates ``stats`` (median, mean, p99) on ``split``."""
    label = {"median": "median", "mean": "mean", "p99": "99th pct"}
    return [
        (f"{label[s]} overestimate, {split}", f"overestimate_{s}_{split}", "{:.2%}") for s in stats
    ]


#: What is printed after training: (label, metrics key, format).
_TABLE = [
    ("training points (grid + random)", "points_train", "{:.0f}"),
    ("  of which unstable (excluded)", "points_train_unstable", "{:.0f}"),
    ("calibration points (held out)", "points_calibration", "{:.0f}"),
    ("  of which unstable", "points_calibration_unstable", "{:.0f}"),
    ("RMS error of ln D (calibration)", "rms_ln_error_calibration", "{:.4f}"),
    ("calibration margin (ln units)", "calibration_margin_ln", "{:.4f}"),
    *_overestimates("calibration", ("median", "p99")),
    ("fresh test points", "points_test", "{:.0f}"),
    *_overestimates("test", ("median", "mean", "p99")),
    ("underestimates, test", "underestimates_test", "{:.0f}"),
]


#: The random training points of the shipped model files (their recorded commands): the hybrid's
#: load-aware bound needs 60,000 for a median overestimate under 3 % (docs/model.md).
SHIPPED_POINTS = {"cellular": 30_000, "mmwave": 30_000, "hybrid": 60_000}


def _handler(args: argparse.Namespace) -> int:
    """``safegap train-surrogate``: train the neural surrogate of a network kind's delay bound.

    Label grid and random points with the exact bound (parallel), train the MLP, calibrate its
    margin on >= 2000 held-out points and write the model file.
    """
    # The command as parsed (not sys.argv, which is another program's when main() is called
    # from Python): enough to reproduce the file.
    output_file(args.out)
    if args.points is None:
        args.points = SHIPPED_POINTS[args.kind]
    words = ["safegap", "train-surrogate", "--kind", args.kind, "--out", str(args.out)]
    command = shlex.join([*words, "--points", str(args.points), "--seed", str(args.seed)])
    bar = _Bar()
    try:
        metrics = _core.train_surrogate(
            args.kind,
            str(args.out),
            points=args.points,
            seed=args.seed,
            command=command,
            progress=bar,
        )
    finally:
        bar.close()
    width = max(len(name) for name, _, _ in _TABLE)
    print(f"surrogate ({args.kind}) written to {args.out}")
    for name, key, fmt in _TABLE:
        print(f"  {name:<{width}}  {fmt.format(metrics[key])}")
    return 0


def add_parser(subparsers: Subparsers) -> None:
    """Adds ``train-surrogate`` to the ``safegap`` command (its help: :func:`_handler`)."""
    p = add_command(subparsers, "train-surrogate", _handler)
    p.add_argument("--kind", choices=["cellular", "mmwave", "hybrid"], required=True)
    p.add_argument("--out", type=Path, required=True, help="model file to write (JSON)")
    p.add_argument(
        "--points",
        type=int,
        default=None,
        help="random training points (default: the shipped file's, "
        + ", ".join(f"{k} {v}" for k, v in SHIPPED_POINTS.items())
        + ")",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of points, weights and batches")
