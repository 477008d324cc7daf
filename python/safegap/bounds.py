"""``safegap bound MODEL ...``: delay bounds of one network from the command line.

Each model sub-command builds the model from its options and prints the delay bound at every
requested violation probability and the mean-delay bound (seconds), as text or JSON.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import Any, Protocol

from safegap import _core


class DelayModel(Protocol):
    """What the command needs of a model."""

    def delay_bound(self, epsilon: float) -> float: ...
    def mean_delay_bound_s(self) -> float: ...


ModelBuilder = Callable[[argparse.Namespace], DelayModel]


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--epsilon",
        type=float,
        nargs="+",
        default=[1e-2, 1e-3, 1e-5],
        help="violation probabilities at which to report the delay bound (default: 1e-2 1e-3 1e-5)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _add_mmwave_options(parser: argparse.ArgumentParser, prefix: str = "") -> None:
    p = prefix
    parser.add_argument(f"--{p}n-vehicles", type=int, default=10, help="vehicles (default 10)")
    parser.add_argument(
        f"--{p}snr-db", type=float, default=20.0, help="mean SNR at the reference length, dB"
    )
    parser.add_argument(
        f"--{p}shadowing-db", type=float, default=5.8, help="shadowing std dev, dB (5.8 LOS)"
    )
    parser.add_argument(
        f"--{p}path-loss-exponent", type=float, default=2.0, help="path-loss exponent (2.0 LOS)"
    )
    parser.add_argument(
        f"--{p}self-interference", type=float, default=0.01, help="full-duplex coupling mu"
    )
    parser.add_argument(f"--{p}link-m", type=float, default=5.0, help="link length, m")
    parser.add_argument(
        f"--{p}hops", type=int, default=None, help="hops from the leader (default n-1)"
    )
    parser.add_argument(
        f"--{p}no-cross-traffic", action="store_true", help="relays inject no traffic"
    )
    parser.add_argument(f"--{p}kernel", choices=["exact", "yang"], default="exact")
    parser.add_argument(f"--{p}heterogeneous", choices=["product", "worst"], default=None)
    parser.add_argument(f"--{p}packet-bits", type=float, default=2400.0, help="bits per packet")
    parser.add_argument(f"--{p}slot-s", type=float, default=0.125e-3, help="seconds per slot")
    parser.add_argument(
        f"--{p}symbols-per-slot", type=float, default=12500.0, help="bandwidth x slot"
    )


def _mmwave_from(args: argparse.Namespace, arrival_rate: float, prefix: str = "") -> Any:
    def get(name: str) -> Any:
        return getattr(args, prefix.replace("-", "_") + name)

    return _core.MmWaveChain(
        n_vehicles=get("n_vehicles"),
        arrival_rate=arrival_rate,
        packet_bits=get("packet_bits"),
        slot_s=get("slot_s"),
        symbols_per_slot=get("symbols_per_slot"),
        snr_db=get("snr_db"),
        link_m=get("link_m"),
        path_loss_exponent=get("path_loss_exponent"),
        shadowing_db=get("shadowing_db"),
        self_interference=get("self_interference"),
        hops=get("hops"),
        cross_traffic=not get("no_cross_traffic"),
        kernel=get("kernel"),
        heterogeneous=get("heterogeneous"),
    )


def _report(model: DelayModel, name: str, args: argparse.Namespace) -> int:
    bounds = {eps: model.delay_bound(eps) for eps in args.epsilon}
    mean = model.mean_delay_bound_s()
    if args.json:
        print(
            json.dumps(
                {
                    "model": name,
                    "delay_bound_s": {repr(e): d for e, d in bounds.items()},
                    "mean_delay_bound_s": mean,
                }
            )
        )
    else:
        print(repr(model))
        for eps, d in bounds.items():
            print(f"  delay bound at epsilon={eps:g}: {d * 1e3:.4f} ms")
        print(f"  mean delay bound: {mean * 1e3:.4f} ms")
    return 0


def _mmwave_handler(args: argparse.Namespace) -> int:
    return _report(_mmwave_from(args, args.arrival_rate), "mmwave", args)


def add_mmwave_parser(models: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """``safegap bound mmwave``."""
    parser = models.add_parser("mmwave", help="multi-hop full-duplex mmWave chain")
    parser.add_argument("--arrival-rate", type=float, required=True, help="packets/s per vehicle")
    _add_mmwave_options(parser)
    _add_common(parser)
    parser.set_defaults(handler=_mmwave_handler)


# Each entry adds one model's sub-command under ``safegap bound``.
MODELS: list[Callable[[argparse._SubParsersAction[argparse.ArgumentParser]], None]] = [
    add_mmwave_parser,
]


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Registers ``safegap bound``."""
    parser = subparsers.add_parser("bound", help="delay bounds of one network")
    models = parser.add_subparsers(dest="model", metavar="MODEL")
    for add in MODELS:
        add(models)
    parser.set_defaults(handler=lambda _args: (parser.print_help(), 0)[1])
