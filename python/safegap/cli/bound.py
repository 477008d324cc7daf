"""``safegap bound MODEL``: the delay bound of one V2V link model, from the command line.

Each model is one sub-subcommand registered by a function in :data:`MODELS`. A registrar adds
its parser to the ``bound`` sub-parsers and sets ``handler`` to a function of the parsed
arguments returning ``(model_name, report)``, where ``report`` is a flat dict of numbers; the
shared code here prints it as text or JSON and turns safegap errors into exit code 2.

    safegap bound cellular --n-vehicles 10 --arrival-rate 4 --epsilon 1e-3 [--json]
    safegap bound mmwave --n-vehicles 10 --arrival-rate 20000 --epsilon 1e-3
    safegap bound hybrid --n-vehicles 10 --arrival-rate 8 --mmwave-share 0.5 --combine split
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
from collections.abc import Callable, Iterator
from typing import Any

from safegap import CellularV2V, Hybrid, MmWaveChain
from safegap._io import jsonable
from safegap.cli._command import Handler, Subparsers, add_command
from safegap.errors import InvalidParameterError

__all__ = ["MODELS", "add_parser"]

Report = dict[str, Any]
ModelRegistrar = Callable[[Subparsers], None]


def _common_options(parser: argparse.ArgumentParser, *, method: bool = False) -> None:
    """Options every model shares: the violation probability and the output format (and, with
    ``method``, the cellular bound's method between them)."""
    parser.add_argument(
        "--epsilon",
        type=float,
        default=1e-3,
        help="violation probability ε in (0, 1) of the delay bound (default 1e-3)",
    )
    if method:
        parser.add_argument(
            "--method",
            choices=["mgf", "hoeffding"],
            default="mgf",
            help="bound: 'mgf' (Chernoff, default) or 'hoeffding'",
        )
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _n_vehicles(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n-vehicles", type=int, default=10, help="vehicles n ≥ 2 (10)")


def _report(kind: str, model: Any, args: argparse.Namespace, method: str, **fields: Any) -> Report:
    """A report's head (the model, its parameters, ε and the method), then ``fields``."""
    head = {"model": kind, "parameters": repr(model), "epsilon": args.epsilon, "method": method}
    return {**head, **fields}


def _bounds(model: MmWaveChain | Hybrid, epsilon: float) -> Report:
    """The delay bound at ``epsilon`` and the mean-delay bound of a mmWave or hybrid model."""
    return {
        "delay_bound_s": model.delay_bound(epsilon),
        "mean_delay_bound_s": model.mean_delay_bound_s,
    }


def _cellular_report(args: argparse.Namespace) -> Report:
    """``safegap bound cellular``: random access with exponential back-off (cellular V2V).

    Delay bound, Pollaczek-Khinchin mean, loss probability and utilisation of the cellular V2V
    link (durations in slots of --slot-s seconds).
    """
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
        contention=args.contention,
    )
    p_collision, p_attempt = model.fixed_point()
    report = _report(
        "cellular",
        model,
        args,
        args.method,
        utilisation=model.utilisation,
        p_collision=p_collision,
        p_attempt=p_attempt,
        contention=model.contention,
        others_busy_probability=model.others_busy_probability,
        loss_probability=model.loss_probability,
        service_time_mean_s=model.service_time_mean_s,
        service_time_var_s2=model.service_time_var_s2,
    )
    # The bound and the means need a stable queue; UnstableError propagates to the caller.
    report["delay_bound_s"] = model.delay_bound(args.epsilon, method=args.method)
    report["mean_delay_s"] = model.mean_delay_s
    report["mean_delay_bound_s"] = model.mean_delay_bound(method=args.method)
    return report


def _contention_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--contention",
        choices=["load-aware", "saturated"],
        default=None,
        help="the others busy with the load-aware probability ('load-aware', default, DESIGN "
        "§15) or always backlogged ('saturated': the worst case, the paper's model)",
    )


def _add_cellular(subparsers: Subparsers) -> None:
    parser = add_command(subparsers, "cellular", _run(_cellular_report))
    _n_vehicles(parser)
    parser.add_argument("--arrival-rate", type=float, default=4.0, help="packets/s per vehicle (4)")
    parser.add_argument("--slot-s", type=float, default=1e-3, help="seconds per slot (1e-3)")
    # Omitted protocol parameters take the core's defaults (the paper's table: W = 4, m = 3,
    # M = 5, L = 100).
    parser.add_argument("--cw-min", type=int, default=None, help="minimum contention window W")
    parser.add_argument(
        "--max-doublings", type=int, default=None, help="window doublings m, ≤ last stage"
    )
    parser.add_argument("--last-stage", type=int, default=None, help="last back-off stage M")
    parser.add_argument("--idle-slots", type=float, default=1.0, help="idle slot σ (1)")
    parser.add_argument(
        "--success-slots", type=float, default=10.0, help="success duration t_s (10)"
    )
    parser.add_argument(
        "--collision-slots", type=float, default=5.0, help="collision duration t_c (5)"
    )
    parser.add_argument("--buffer", type=int, default=None, help="buffer L in packets")
    _contention_option(parser)
    parser.add_argument(
        "--collision-model",
        choices=["exact", "poisson"],
        default="exact",
        help="p_c = 1-(1-p_a)^(n-1) ('exact', default) or 1-exp(-(n-1)p_a) ('poisson', the "
        "paper's form; with --contention saturated only: it undercounts collisions)",
    )
    _common_options(parser, method=True)


def _mmwave_options(parser: argparse.ArgumentParser) -> None:
    """The mmWave chain's parameters (defaults: 5G NR FR2 numerology, 28 GHz LOS channel)."""
    parser.add_argument("--snr-db", type=float, default=20.0, help="mean SNR at 5 m, dB (20)")
    parser.add_argument(
        "--shadowing-db", type=float, default=5.8, help="shadowing std dev, dB (5.8 LOS, 8.7 NLOS)"
    )
    parser.add_argument(
        "--path-loss-exponent", type=float, default=2.0, help="β (2.0 LOS, 2.92 NLOS)"
    )
    parser.add_argument(
        "--self-interference", type=float, default=0.01, help="full-duplex coupling μ (0.01)"
    )
    parser.add_argument("--link-m", type=float, default=5.0, help="link length, m (5)")
    parser.add_argument(
        "--hops", type=int, default=None, help="hops from the leader (default n-1: to the tail)"
    )
    parser.add_argument(
        "--no-cross-traffic", action="store_true", help="relays inject no traffic of their own"
    )
    parser.add_argument(
        "--kernel", choices=["exact", "yang"], default="exact", help="chain kernel (exact)"
    )
    parser.add_argument(
        "--heterogeneous",
        choices=["product", "worst"],
        default=None,
        help="differing hops: exact product series or worst hop (default per kernel)",
    )
    parser.add_argument("--packet-bits", type=float, default=2400.0, help="bits/packet (2400)")
    parser.add_argument(
        "--mmwave-slot-s", type=float, default=0.125e-3, help="mmWave slot, s (0.125e-3)"
    )
    parser.add_argument(
        "--symbols-per-slot", type=float, default=12500.0, help="bandwidth × slot (12500)"
    )


def _mmwave_model(args: argparse.Namespace) -> MmWaveChain:
    return MmWaveChain(
        n_vehicles=args.n_vehicles,
        arrival_rate=args.arrival_rate,
        packet_bits=args.packet_bits,
        slot_s=args.mmwave_slot_s,
        symbols_per_slot=args.symbols_per_slot,
        snr_db=args.snr_db,
        link_m=args.link_m,
        path_loss_exponent=args.path_loss_exponent,
        shadowing_db=args.shadowing_db,
        self_interference=args.self_interference,
        hops=args.hops,
        cross_traffic=not args.no_cross_traffic,
        kernel=args.kernel,
        heterogeneous=args.heterogeneous,
    )


def _mmwave_report(args: argparse.Namespace) -> Report:
    """``safegap bound mmwave``: multi-hop full-duplex mmWave chain (6G).

    Delay bound of the leader's flow over the mmWave chain (DESIGN §3).
    """
    model = _mmwave_model(args)
    extra = {"hops": model.hops, "utilisation": model.utilisation}
    return _report("mmwave", model, args, args.kernel, **extra, **_bounds(model, args.epsilon))


def _add_mmwave(subparsers: Subparsers) -> None:
    parser = add_command(subparsers, "mmwave", _run(_mmwave_report))
    _n_vehicles(parser)
    parser.add_argument("--arrival-rate", type=float, required=True, help="packets/s per vehicle")
    _mmwave_options(parser)
    _common_options(parser)


@contextlib.contextmanager
def _option_for(parameter: str, option: str) -> Iterator[None]:
    """Re-raises an :class:`InvalidParameterError` of ``parameter`` as one of the command-line
    ``option`` that set it (the same value and valid range)."""
    try:
        yield
    except InvalidParameterError as err:
        if err.parameter != parameter:
            raise
        raise InvalidParameterError(
            f"{option} = {err.value} is invalid: expected {err.expected}",
            option,
            err.value,
            err.expected,
        ) from err


def _hybrid_report(args: argparse.Namespace) -> Report:
    """``safegap bound hybrid``: cellular V2V and mmWave together (split or parallel).

    Delay bound of the hybrid network (DESIGN §4); the cellular link uses the paper's protocol
    defaults (see 'safegap bound cellular') and the contention model of ``--contention``.
    """
    # Both components have a slot_s: name the option that set the bad one.
    with _option_for("slot_s", "--cellular-slot-s"):
        cellular = CellularV2V(
            n_vehicles=args.n_vehicles,
            arrival_rate=args.arrival_rate,
            slot_s=args.cellular_slot_s,
            contention=args.contention,
        )
    with _option_for("slot_s", "--mmwave-slot-s"):
        mmwave = _mmwave_model(args)
    model = Hybrid(
        cellular=cellular,
        mmwave=mmwave,
        mmwave_share=args.mmwave_share,
        combine=args.combine,
    )
    return _report("hybrid", model, args, args.combine, **_bounds(model, args.epsilon))


def _add_hybrid(subparsers: Subparsers) -> None:
    parser = add_command(subparsers, "hybrid", _run(_hybrid_report))
    _n_vehicles(parser)
    parser.add_argument(
        "--arrival-rate", type=float, required=True, help="total packets/s per vehicle"
    )
    parser.add_argument(
        "--mmwave-share", type=float, default=0.5, help="share φ of packets on mmWave (0.5)"
    )
    parser.add_argument("--combine", choices=["split", "parallel"], default="split")
    parser.add_argument(
        "--cellular-slot-s", type=float, default=1e-3, help="cellular slot, s (1e-3)"
    )
    _contention_option(parser)
    _mmwave_options(parser)
    _common_options(parser)


MODELS: list[ModelRegistrar] = [_add_cellular, _add_mmwave, _add_hybrid]


def _run(report: Callable[[argparse.Namespace], Report]) -> Handler:
    """The handler of a model's command: prints ``report(args)`` as text or JSON (a bad
    parameter is exit code 2, :func:`safegap.cli.main`). Its docstring, the command's help, is
    the report's."""

    @functools.wraps(report)
    def handler(args: argparse.Namespace) -> int:
        result = report(args)
        if args.json:
            print(json.dumps(jsonable(result), indent=2))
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
        "hops": ("hops", ""),
        "simulated_mean_delay_s": ("simulated mean delay", "s"),
    }
    print(report["parameters"])
    print(f"epsilon = {report['epsilon']:g}, method = {report.get('method', '-')}")
    for key, (label, unit) in labels.items():
        if key in report:
            print(f"  {label:<34} {report[key]:.6g} {unit}".rstrip())


def add_parser(subparsers: Subparsers) -> None:
    """``safegap bound``: delay bound of a V2V link model.

    Stochastic delay bound of one link model. 'safegap bound MODEL --help'.
    """
    parser = add_command(subparsers, "bound", doc=add_parser.__doc__)
    models = parser.add_subparsers(dest="model", metavar="MODEL", required=True)
    for register in MODELS:
        register(models)
