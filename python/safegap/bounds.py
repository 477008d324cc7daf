"""``safegap bound MODEL``: the delay bound of one V2V link model, from the command line.

Each model is one sub-subcommand registered by a function in :data:`MODELS`. A registrar adds
its parser to the ``bound`` sub-parsers and sets ``handler`` to a function of the parsed
arguments returning ``(model_name, report)``, where ``report`` is a flat dict of numbers; the
shared code here prints it as text or JSON and turns safegap errors into exit code 2.

    safegap bound cellular --n-vehicles 10 --arrival-rate 4 --epsilon 1e-3 [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

from safegap import CellularV2V
from safegap.errors import SafegapError

__all__ = ["MODELS", "add_parser"]

Report = dict[str, Any]
ModelRegistrar = Callable[["argparse._SubParsersAction[argparse.ArgumentParser]"], None]


def _common_options(parser: argparse.ArgumentParser) -> None:
    """Options every model shares: the violation probability and the output format."""
    parser.add_argument(
        "--epsilon",
        type=float,
        default=1e-3,
        help="violation probability ε in (0, 1) of the delay bound (default 1e-3)",
    )
    parser.add_argument(
        "--method",
        choices=["mgf", "hoeffding"],
        default="mgf",
        help="bound: 'mgf' (Chernoff, default) or 'hoeffding'",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _cellular_report(args: argparse.Namespace) -> Report:
    model = CellularV2V(
        n_vehicles=args.n_vehicles,
        arrival_rate=args.arrival_rate,
        slot_s=args.slot_s,
        cw_min=args.cw_min,
        max_doublings=args.max_doublings,
        last_stage=args.last_stage,
        idle_slots=args.idle_slots,
        success_slots=args.success_slots,
        collision_slots=args.collision_slots,
        buffer=args.buffer,
        collision_model=args.collision_model,
    )
    p_collision, p_attempt = model.fixed_point()
    report: Report = {
        "model": "cellular",
        "parameters": repr(model),
        "epsilon": args.epsilon,
        "method": args.method,
        "utilisation": model.utilisation,
        "p_collision": p_collision,
        "p_attempt": p_attempt,
        "loss_probability": model.loss_probability,
        "service_time_mean_s": model.service_time_mean_s,
        "service_time_var_s2": model.service_time_var_s2,
    }
    # The bound and the means need a stable queue; UnstableError propagates to the caller.
    report["delay_bound_s"] = model.delay_bound(args.epsilon, method=args.method)
    report["mean_delay_s"] = model.mean_delay_s
    report["mean_delay_bound_s"] = model.mean_delay_bound(method=args.method)
    return report


def _add_cellular(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "cellular",
        help="random access with exponential back-off (cellular V2V)",
        description=(
            "Delay bound, Pollaczek-Khinchin mean, loss probability and utilisation of the "
            "cellular V2V link (durations in slots of --slot-s seconds)."
        ),
    )
    parser.add_argument("--n-vehicles", type=int, default=10, help="vehicles n ≥ 2 (10)")
    parser.add_argument("--arrival-rate", type=float, default=4.0, help="packets/s per vehicle (4)")
    parser.add_argument("--slot-s", type=float, default=1e-3, help="seconds per slot (1e-3)")
    parser.add_argument("--cw-min", type=int, default=4, help="minimum contention window W (4)")
    parser.add_argument(
        "--max-doublings", type=int, default=3, help="window doublings m, ≤ last stage (3)"
    )
    parser.add_argument(
        "--last-stage", type=int, default=5, help="last back-off stage M; then drop (5)"
    )
    parser.add_argument("--idle-slots", type=float, default=1.0, help="idle slot σ (1)")
    parser.add_argument(
        "--success-slots", type=float, default=10.0, help="success duration t_s (10)"
    )
    parser.add_argument(
        "--collision-slots", type=float, default=5.0, help="collision duration t_c (5)"
    )
    parser.add_argument("--buffer", type=int, default=100, help="buffer L in packets (100)")
    parser.add_argument(
        "--collision-model",
        choices=["exact", "poisson"],
        default="exact",
        help="p_c = 1-(1-p_a)^(n-1) ('exact', default) or 1-exp(-(n-1)p_a) ('poisson')",
    )
    _common_options(parser)
    parser.set_defaults(handler=_run(_cellular_report))


MODELS: list[ModelRegistrar] = [_add_cellular]


def _run(report: Callable[[argparse.Namespace], Report]) -> Callable[[argparse.Namespace], int]:
    def handler(args: argparse.Namespace) -> int:
        try:
            result = report(args)
        except SafegapError as err:
            print(f"safegap bound: error: {err}", file=sys.stderr)
            return 2
        if args.json:
            print(json.dumps(result, indent=2))
        else:
            _print_text(result)
        return 0

    return handler


def _print_text(report: Report) -> None:
    labels = {
        "delay_bound_s": ("delay bound", "s"),
        "mean_delay_s": ("mean delay (Pollaczek-Khinchin)", "s"),
        "mean_delay_bound_s": ("mean delay bound", "s"),
        "loss_probability": ("loss probability", ""),
        "utilisation": ("utilisation", ""),
        "p_collision": ("collision probability p_c", ""),
        "p_attempt": ("attempt probability p_a", ""),
        "service_time_mean_s": ("service time mean", "s"),
        "service_time_var_s2": ("service time variance", "s^2"),
    }
    print(report["parameters"])
    print(f"epsilon = {report['epsilon']:g}, method = {report['method']}")
    for key, (label, unit) in labels.items():
        if key in report:
            print(f"  {label:<34} {report[key]:.6g} {unit}".rstrip())


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Adds ``safegap bound`` with one sub-subcommand per registered model."""
    parser = subparsers.add_parser(
        "bound",
        help="delay bound of a V2V link model",
        description="Stochastic delay bound of one link model. 'safegap bound MODEL --help'.",
    )
    models = parser.add_subparsers(dest="model", metavar="MODEL", required=True)
    for register in MODELS:
        register(models)
