"""``safegap train-surrogate``: train, calibrate and write a neural surrogate of the delay bound."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path
from typing import Any

from tqdm import tqdm

from safegap import _core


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


_TABLE = [
    ("training points (grid + random)", "points_train", "{:.0f}"),
    ("  of which unstable (excluded)", "points_train_unstable", "{:.0f}"),
    ("calibration points (held out)", "points_calibration", "{:.0f}"),
    ("  of which unstable", "points_calibration_unstable", "{:.0f}"),
    ("RMS error of ln D (calibration)", "rms_ln_error_calibration", "{:.4f}"),
    ("calibration margin (ln units)", "calibration_margin_ln", "{:.4f}"),
    ("median overestimate, calibration", "overestimate_median_calibration", "{:.2%}"),
    ("99th pct overestimate, calibration", "overestimate_p99_calibration", "{:.2%}"),
    ("fresh test points", "points_test", "{:.0f}"),
    ("median overestimate, test", "overestimate_median_test", "{:.2%}"),
    ("mean overestimate, test", "overestimate_mean_test", "{:.2%}"),
    ("99th pct overestimate, test", "overestimate_p99_test", "{:.2%}"),
    ("underestimates, test", "underestimates_test", "{:.0f}"),
]


def _handler(args: argparse.Namespace) -> int:
    # The command as parsed (not sys.argv, which is another program's when main() is called
    # from Python): enough to reproduce the file.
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


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Adds ``train-surrogate`` to the ``safegap`` command."""
    p = subparsers.add_parser(
        "train-surrogate",
        help="train the neural surrogate of a network kind's delay bound",
        description=(
            "Label grid and random points with the exact bound (parallel), train the MLP, "
            "calibrate its margin on >= 2000 held-out points and write the model file."
        ),
    )
    p.add_argument("--kind", choices=["cellular", "mmwave", "hybrid"], required=True)
    p.add_argument("--out", type=Path, required=True, help="model file to write (JSON)")
    p.add_argument("--points", type=int, default=20000, help="random training points")
    p.add_argument("--seed", type=int, default=0, help="seed of points, weights and batches")
    p.set_defaults(handler=_handler)
