"""Capacity where traffic engineers measure it: the discharge flow of an on-ramp merge against
the share of connected vehicles (DESIGN §18).

The bundled ``merge`` scenario (``scenarios/merge/``) is a two-lane freeway whose on-ramp joins
a 326 m acceleration lane that then ends. The mainline demand (20,000 veh/h) is inserted anywhere
along its first kilometre (``departPos="random_free"``) so that supply is not limited by SUMO's
insertion at one point; with the ramp's 1,500 veh/h it is above what the merge passes, a queue
forms upstream and the induction loops (E1) downstream of the lane drop count the merge's
discharge (``queued`` in the summary says whether it did). Each run draws every departing
vehicle's vType from a distribution written for the run: a human driver (SUMO's Krauss model)
with probability 1 − p, a connected vehicle with probability p. The connected vehicles are
driven by safegap's controllers through :class:`safegap.sumo.PlatoonControl` (IDC on cellular
or 6G mmWave, SCDC, VCDC; with the vType's acceleration and, for IDC, its deceleration,
:func:`controller_params`, and the road's speed limits, as SUMO's models) or by SUMO's own
CACC and ACC car-following models (no plugin).

:func:`detector_flow` turns an E1 output file into flow per lane and mean speed, the warm-up
cut; :func:`run` is one run; :func:`plan` and :func:`analyse` the experiment of
``safegap reproduce --only bottleneck``.
"""

from __future__ import annotations

import json
import math
import shutil
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from safegap._io import atomic_write_text
from safegap.batch import RunSpec, finished_summaries, run_dir
from safegap.errors import InvalidParameterError, check_seed
from safegap.experiments import claim
from safegap.registry import CORE_CONTROLLERS, controller_spec
from safegap.scenario import MAX_DELAY_SAMPLES

__all__ = [
    "BOTTLENECK_CONTROLLERS",
    "LANE_LOOPS",
    "BottleneckConfig",
    "BottleneckController",
    "BottleneckSweep",
    "DetectorFlow",
    "analyse",
    "controller_params",
    "detector_flow",
    "lane_column",
    "lane_flows",
    "mix_routes",
    "per_seed_ratios",
    "plan",
    "queue_state",
    "run",
    "vtype_accel",
    "vtype_decel",
    "vtype_value",
]

SCENARIO = Path(__file__).parent / "scenarios" / "merge"
SUMOCFG = SCENARIO / "merge.sumocfg"
VTYPES = SCENARIO / "merge.vtypes.xml"
DEMAND = SCENARIO / "merge.rou.xml"
DETECTORS = SCENARIO / "merge.det.xml"
#: The E1 output file named in merge.det.xml (relative to the detector file).
DETECTOR_OUTPUT = "merge.e1.xml"
#: The vType distribution the demand's flows draw from.
TRAFFIC_DISTRIBUTION = "traffic"

#: Induction loops downstream of the lane drop: one per lane of the two-lane freeway.
DOWNSTREAM = ("down_0", "down_1")
#: Induction loops upstream of the merge, mainline only (the queue's tell-tale).
UPSTREAM = ("up_0", "up_1")
#: The induction loop near the start of the on-ramp.
RAMP = ("ramp_0",)
#: The time gap SUMO uses for a cav once inserted (vType "cav" is inserted at 0.25 s so that the
#: supply is not capped by SUMO's insertion gap): insertion aside, SUMO uses it only where it
#: drives a cav itself (no leader in the plugin's sensor range, lane-change safety checks).
CAV_TAU_S = 0.6
#: The vType of the connected vehicles safegap's controllers drive (merge.vtypes.xml).
CAV_VTYPE = "cav"
#: The flows of merge.rou.xml: mainline (inserted along the entry edge) and on-ramp.
MAINLINE_FLOW = "main"
RAMP_FLOW = "ramp"
#: The aggregation interval of every loop (``freq`` in merge.det.xml), s.
AGGREGATION_S = 60.0
#: The mainline's speed limit, m/s.
FREE_SPEED_MPS = 33.33
#: The on-ramp's speed limit, m/s.
RAMP_FREE_SPEED_MPS = 22.22
#: An approach's mean speed below this share of its free speed after the warm-up: the merge's
#: queue reaches that approach's loops. With a queue on the mainline and vehicles still
#: waiting to be inserted, demand is above what the merge passes and the downstream flow is its
#: discharge rate; otherwise the flow is what arrived (a lower bound), see :func:`queue_state`.
QUEUE_SPEED_SHARE = 0.6


@dataclass(frozen=True)
class BottleneckController:
    """Who drives the connected vehicles: safegap's ``controller`` on ``network`` through the
    plugin (``vtype = "cav"``), or SUMO's own model of ``vtype`` (``controller = None``)."""

    name: str
    label: str
    vtype: str
    controller: str | None = None
    network: str = "cellular"

    def __post_init__(self) -> None:
        # safegap's drivers are the registry's, so the names cannot drift apart.
        if self.controller is not None and self.controller not in CORE_CONTROLLERS:
            raise ValueError(
                f"bottleneck driver {self.name!r}: controller {self.controller!r} is not one of "
                f"safegap's controllers ({', '.join(sorted(CORE_CONTROLLERS))})"
            )


#: The drivers of the connected share, by name; ``human`` is the 0 % reference.
BOTTLENECK_CONTROLLERS: dict[str, BottleneckController] = {
    c.name: c
    for c in (
        BottleneckController("human", "human only", "human"),
        BottleneckController("idc-6g", "IDC (6G mmWave)", "cav", "idc", "mmwave"),
        BottleneckController("idc-cellular", "IDC (cellular)", "cav", "idc", "cellular"),
        BottleneckController("scdc", "SCDC", "cav", "scdc"),
        BottleneckController("vcdc", "VCDC", "cav", "vcdc"),
        BottleneckController("sumo-cacc", "SUMO CACC", "cav_cacc"),
        BottleneckController("sumo-acc", "SUMO ACC", "cav_acc"),
    )
}


@dataclass(frozen=True)
class BottleneckConfig:
    """One bottleneck run. ``penetration``: the share p of connected vehicles in [0, 1];
    ``warmup_s`` is cut from the flow (a multiple of the loops' aggregation interval);
    ``delay_samples``: the plugin's Monte Carlo delays per condition; ``yield_to_merging``:
    safegap's controlled vehicles open a gap for vehicles on the acceleration lane
    (:class:`~safegap.sumo.PlatoonControl`), as SUMO's own drivers do; ``sumo_headway``: their
    SUMO tau follows their controller's headway D + 2·dt instead of :data:`CAV_TAU_S`, so
    that SUMO's lane changes in front of them ask for the gap the controller keeps."""

    controller: str
    penetration: float
    seed: int = 0
    duration_s: float = 1200.0
    warmup_s: float = 600.0
    delay_samples: int = 2000
    yield_to_merging: bool = True
    sumo_headway: bool = True

    def __post_init__(self) -> None:
        if self.controller not in BOTTLENECK_CONTROLLERS:
            valid = ", ".join(BOTTLENECK_CONTROLLERS)
            raise InvalidParameterError(
                f"controller = {self.controller!r} is invalid: expected one of {valid}",
                "controller",
                repr(self.controller),
                valid,
            )
        p = self.penetration
        if isinstance(p, bool) or not (isinstance(p, int | float) and 0.0 <= p <= 1.0):
            raise InvalidParameterError(
                f"penetration = {p!r} is invalid: expected a share in [0, 1]",
                "penetration",
                repr(p),
                "[0, 1]",
            )
        if self.controller == "human" and p != 0.0:
            raise InvalidParameterError(
                f"penetration = {p!r} with controller 'human': human-only traffic has p = 0",
                "penetration",
                repr(p),
                "0",
            )
        check_seed(self.seed)
        for name in ("duration_s", "warmup_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InvalidParameterError(
                    f"{name} = {value!r} is invalid: expected a number of seconds",
                    name,
                    repr(value),
                    "a number",
                )
        for name in ("yield_to_merging", "sumo_headway"):
            value = getattr(self, name)
            if not isinstance(value, bool):
                raise InvalidParameterError(
                    f"{name} = {value!r} is invalid: expected True or False",
                    name,
                    repr(value),
                    "True or False",
                )
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise InvalidParameterError(
                f"duration_s = {self.duration_s!r} is invalid: expected a number > 0",
                "duration_s",
                repr(self.duration_s),
                "> 0",
            )
        w = self.warmup_s
        intervals = w / AGGREGATION_S
        if not (0 <= w < self.duration_s and abs(intervals - round(intervals)) < 1e-9):
            raise InvalidParameterError(
                f"warmup_s = {w!r} is invalid: expected a multiple of the {AGGREGATION_S:g} s "
                f"aggregation interval in [0, duration_s = {self.duration_s:g})",
                "warmup_s",
                repr(w),
                f"a multiple of {AGGREGATION_S:g} in [0, {self.duration_s:g})",
            )
        n = self.delay_samples
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_DELAY_SAMPLES:
            raise InvalidParameterError(
                f"delay_samples = {n!r} is invalid: expected an integer in "
                f"[1, {MAX_DELAY_SAMPLES}]",
                "delay_samples",
                repr(n),
                f"[1, {MAX_DELAY_SAMPLES}]",
            )

    @property
    def driver(self) -> BottleneckController:
        return BOTTLENECK_CONTROLLERS[self.controller]


# -- detectors ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DetectorFlow:
    """What a set of loops counted after the warm-up: flow per lane (veh/h/lane), the mean
    speed of the vehicles that passed (m/s, NaN if none), vehicles and measured hours per lane."""

    flow_veh_per_h_per_lane: float
    mean_speed_mps: float
    vehicles: int
    hours_per_lane: float
    lanes: int


def detector_flow(
    path: str | Path | ET.Element, detectors: Sequence[str], warmup_s: float
) -> DetectorFlow:
    """Flow and mean speed at ``detectors`` from SUMO's E1 output ``path`` (or its parsed root,
    to read one file once for several sets of loops), counting only the aggregation intervals
    that begin at or after ``warmup_s``.

    flow per lane = Σ nVehContrib / Σ (end − begin) over those intervals of every detector (the
    mean over lanes), × 3600; mean speed = Σ speed · nVehContrib / Σ nVehContrib (E1's speed is
    the mean over the interval's vehicles; -1 when none passed). Raises ``ValueError`` if a
    detector has no interval after the warm-up.
    """
    root = path if isinstance(path, ET.Element) else ET.parse(path).getroot()
    wanted = set(detectors)
    counts = dict.fromkeys(wanted, 0)
    seconds = dict.fromkeys(wanted, 0.0)
    speed_sum = 0.0
    for iv in root.iter("interval"):
        det = iv.get("id")
        if det not in wanted or float(iv.get("begin", "nan")) < warmup_s - 1e-9:
            continue
        n = int(iv.get("nVehContrib", "0"))
        counts[det] += n
        seconds[det] += float(iv.get("end", "nan")) - float(iv.get("begin", "nan"))
        if n > 0:
            speed_sum += float(iv.get("speed", "nan")) * n
    empty = sorted(d for d in wanted if seconds[d] <= 0)
    if empty:
        where = "" if isinstance(path, ET.Element) else f"{path}: "
        raise ValueError(f"{where}no aggregation interval after {warmup_s:g} s for {empty}")
    total = sum(counts.values())
    total_s = sum(seconds.values())
    return DetectorFlow(
        flow_veh_per_h_per_lane=total / total_s * 3600.0,
        mean_speed_mps=speed_sum / total if total else math.nan,
        vehicles=total,
        hours_per_lane=total_s / len(wanted) / 3600.0,
        lanes=len(wanted),
    )


# -- one run --------------------------------------------------------------------------------------


def mix_routes(penetration: float, cav_vtype: str) -> str:
    """The route file of the traffic mix: the ``traffic`` distribution, ``human`` with
    probability 1 − p and ``cav_vtype`` with probability p (one vType alone at p = 0 or 1)."""
    shares = [("human", 1.0 - penetration), (cav_vtype, penetration)]
    shares = [(v, s) for v, s in shares if s > 0]
    types = " ".join(v for v, _ in shares)
    probs = " ".join(f"{s:.6g}" for _, s in shares)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f"<!-- written by safegap.bottleneck: share {penetration:g} of {cav_vtype} -->\n"
        "<routes>\n"
        f'    <vTypeDistribution id="{TRAFFIC_DISTRIBUTION}" vTypes="{types}" '
        f'probabilities="{probs}"/>\n'
        "</routes>\n"
    )


def sumo_command(cfg: BottleneckConfig, folder: Path) -> list[str]:
    """SUMO's command line for a run whose per-run files are in ``folder``: the bundled net and
    demand, the run's mix and a copy of the detector file (its output lands in ``folder``);
    contact-only collisions counted; no teleports (a stuck vehicle stays and holds the queue,
    as it would on a road, instead of jumping ahead and inflating the flow)."""
    from safegap.sumo.plugin import sumo_command as plugin_command

    routes = ",".join(str(p) for p in (VTYPES, folder / "mix.rou.xml", DEMAND))
    extra = [
        "--route-files",
        routes,
        "--additional-files",
        str(folder / DETECTORS.name),
        "--end",
        f"{cfg.duration_s:g}",
        "--time-to-teleport",
        "-1",
        "--no-warnings",
        "true",
    ]
    return plugin_command(SUMOCFG, seed=cfg.seed, extra=extra)


#: The loops reported lane by lane: downstream (where the merged traffic is counted) and
#: upstream (where a queue shows first). A merge loads the lane next to it: the lanes' flows
#: tell a merge that works (both near the same flow) from one that holds its lane back.
LANE_LOOPS = (*DOWNSTREAM, *UPSTREAM)


def lane_column(loop: str, what: str) -> str:
    """The summary column of one loop's ``what`` ("flow": veh/h, "speed": m/s)."""
    return f"{what}_{loop}_veh_per_h" if what == "flow" else f"{what}_{loop}_mps"


def lane_flows(path: str | Path | ET.Element, warmup_s: float) -> dict[str, float]:
    """Flow (veh/h) and mean speed (m/s) at each loop of :data:`LANE_LOOPS` after the
    warm-up, as :func:`detector_flow` computes them for a set of one loop."""
    out: dict[str, float] = {}
    for loop in LANE_LOOPS:
        f = detector_flow(path, [loop], warmup_s)
        out[lane_column(loop, "flow")] = f.flow_veh_per_h_per_lane
        out[lane_column(loop, "speed")] = f.mean_speed_mps
    return out


def queue_state(
    up: DetectorFlow, ramp: DetectorFlow, backlog: int, ramp_backlog: int
) -> tuple[bool, bool, bool]:
    """``(mainline_queued, ramp_queued, queued)`` of a run after its warm-up.

    The mainline is queued when its upstream loops' mean speed is below
    :data:`QUEUE_SPEED_SHARE` of the free speed; the ramp when its loop is that slow, nobody
    passed it, or its queue reaches back to where its vehicles enter (``ramp_backlog`` of them
    still wait to be inserted). ``queued``: a queue on the mainline while vehicles still wait to
    be inserted (``backlog`` > 0, demand above what the road took) — the merge then holds back
    the mainline and the downstream flow is its discharge rate. A queue on the ramp alone is not
    enough: with the ramp starved and the mainline free (IDC on 6G at 100 %), the mainline
    passes whatever SUMO supplies, and its flow changed with the supply (6,022 veh/h/lane in
    the quick sweep, 7,710 in a probe with another demand and insertion gap), so it is a lower
    bound on the capacity.
    """
    mainline = bool(up.mean_speed_mps < QUEUE_SPEED_SHARE * FREE_SPEED_MPS)
    on_ramp = bool(
        ramp_backlog > 0 or not ramp.mean_speed_mps >= QUEUE_SPEED_SHARE * RAMP_FREE_SPEED_MPS
    )
    return mainline, on_ramp, bool(backlog > 0 and mainline)


def vtype_value(attr: str, vtype: str = CAV_VTYPE, path: str | Path = VTYPES) -> float:
    """The number ``attr`` of ``vtype`` in the vType file ``path``. Raises :class:`ValueError`
    naming the file when the vType or the attribute is missing."""
    for node in ET.parse(path).getroot().iter("vType"):
        if node.get("id") == vtype:
            value = node.get(attr)
            if value is None:
                raise ValueError(f"{path}: vType {vtype!r} has no {attr}")
            return float(value)
    raise ValueError(f"{path}: no vType {vtype!r}")


def vtype_accel(vtype: str = CAV_VTYPE, path: str | Path = VTYPES) -> float:
    """The ``accel`` (m/s²) of ``vtype`` in the vType file ``path``: the acceleration safegap's
    controllers are given at the bottleneck, so that they drive the vehicle SUMO's own models
    (its CACC and ACC vTypes, its human drivers) drive, 2.6 m/s², rather than their own
    comfort default (A_a = 1 m/s², the paper's). Raises :class:`ValueError` naming the file
    when the vType or its ``accel`` is missing."""
    return vtype_value("accel", vtype, path)


def vtype_decel(vtype: str = CAV_VTYPE, path: str | Path = VTYPES) -> float:
    """The ``decel`` (m/s², > 0) of ``vtype`` in the vType file ``path``: the deceleration SUMO's
    models plan their normal braking with (4.5 m/s² for every vType here), which IDC is given
    as its band's deceleration A_d = −decel instead of its comfort default (−2 m/s², the
    paper's). Raises :class:`ValueError` naming the file when it is missing."""
    return vtype_value("decel", vtype, path)


def controller_params(controller: str) -> dict[str, float]:
    """The keyword parameters safegap's ``controller`` gets at the bottleneck: the ``cav``
    vType's acceleration for every one, and for IDC (which plans its band with a deceleration)
    its deceleration too, so that every driver of the comparison drives and brakes the same
    vehicle. SCDC and VCDC have no such parameter."""
    params = {"accel": vtype_accel()}
    if controller_spec(controller).params == "idc":
        params["decel"] = -vtype_decel()
    return params


def run(cfg: BottleneckConfig, folder: str | Path) -> dict[str, Any]:
    """Runs ``cfg`` with its per-run files in ``folder`` (the mix, the detector file and its
    output, ``config.json`` with SUMO's command line) and returns its summary."""
    import libsumo

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    driver = cfg.driver
    atomic_write_text(folder / "mix.rou.xml", mix_routes(cfg.penetration, driver.vtype))
    shutil.copyfile(DETECTORS, folder / DETECTORS.name)
    output = folder / DETECTOR_OUTPUT
    output.unlink(missing_ok=True)
    command = sumo_command(cfg, folder)
    atomic_write_text(
        folder / "config.json", json.dumps({**asdict(cfg), "command": command}, indent=2)
    )
    wall0 = time.perf_counter()
    contacts: set[tuple[str, str]] = set()
    contact_steps = 0
    teleports = 0
    control = None
    listener = None
    libsumo.start(command)
    try:
        if driver.controller is not None and cfg.penetration > 0:
            from safegap.sumo import PlatoonControl

            control = PlatoonControl(
                libsumo,
                vtypes=[CAV_VTYPE],
                controller=driver.controller,
                params=controller_params(driver.controller),
                network=driver.network,
                delay_samples=cfg.delay_samples,
                record=False,
                seed=cfg.seed,
                yield_to_merging=cfg.yield_to_merging,
                sumo_headway=cfg.sumo_headway,
            )
            listener = libsumo.addStepListener(control)
        sim = libsumo.simulation
        while sim.getTime() < cfg.duration_s - 1e-9:
            libsumo.simulationStep()
            for v in sim.getDepartedIDList():
                # With sumo_headway the plugin sets a controlled cav's tau itself (and restores
                # the vType's where SUMO drives it).
                if libsumo.vehicle.getTypeID(v) == CAV_VTYPE and not (control and cfg.sumo_headway):
                    libsumo.vehicle.setTau(v, CAV_TAU_S)
            for c in sim.getCollisions():
                contacts.add((c.collider, c.victim))
                contact_steps += 1
            teleports += sim.getStartingTeleportNumber()
        pending = sim.getPendingVehicles()
        backlog = len(pending)
        ramp_backlog = sum(1 for v in pending if v.startswith(f"{RAMP_FLOW}."))
        vtype_counts = _vtype_counts(libsumo)
    finally:
        # A libsumo listener outlives close(): a worker's next run would call it too.
        if listener is not None:
            libsumo.removeStepListener(listener)
        libsumo.close()
    # The E1 output read once for every set of loops; an error names the file.
    loops = ET.parse(output).getroot()
    try:
        down = detector_flow(loops, DOWNSTREAM, cfg.warmup_s)
        up = detector_flow(loops, UPSTREAM, cfg.warmup_s)
        ramp = detector_flow(loops, RAMP, cfg.warmup_s)
        lanes = lane_flows(loops, cfg.warmup_s)
    except ValueError as exc:
        raise ValueError(f"{output}: {exc}") from exc
    mainline_queued, ramp_queued, queued = queue_state(up, ramp, backlog, ramp_backlog)
    summary: dict[str, Any] = {
        **asdict(cfg),
        "label": driver.label,
        "network": driver.network if driver.controller else None,
        "vtype": driver.vtype,
        "flow_veh_per_h_per_lane": down.flow_veh_per_h_per_lane,
        "mean_speed_mps": down.mean_speed_mps,
        "downstream_vehicles": down.vehicles,
        "measured_h": down.hours_per_lane,
        "upstream_flow_veh_per_h_per_lane": up.flow_veh_per_h_per_lane,
        "upstream_speed_mps": up.mean_speed_mps,
        "ramp_flow_veh_per_h": ramp.flow_veh_per_h_per_lane,
        "ramp_speed_mps": ramp.mean_speed_mps,
        "insertion_backlog": backlog,
        "ramp_backlog": ramp_backlog,
        "mainline_queued": mainline_queued,
        "ramp_queued": ramp_queued,
        "queued": queued,
        "contacts": len(contacts),
        "contact_steps": contact_steps,
        "contact_pairs": sorted(f"{a}->{b}" for a, b in contacts)[:50],
        "teleports": teleports,
        "vehicles_by_vtype": vtype_counts,
        **lanes,
    }
    if control is not None:
        summary.update(
            controlled_vehicles=len(control.controlled_ids),
            formations=int(control.session.formations),
            uncontrolled_platoon_steps=int(control.session.failures[0]),
            control_errors=len(control.errors),
        )
    summary["wall_time_s"] = time.perf_counter() - wall0
    return summary


def _vtype_counts(traci: Any) -> dict[str, int]:
    """Vehicles in the network at the end, by vType (the realised mix)."""
    counts: dict[str, int] = {}
    for v in traci.vehicle.getIDList():
        t = traci.vehicle.getTypeID(v)
        counts[t] = counts.get(t, 0) + 1
    return dict(sorted(counts.items()))


def execute_spec(spec: RunSpec, out: str | Path) -> dict[str, Any]:
    """The batch runner of ``RunSpec(runner="bottleneck")``: validates the configuration, runs
    it in ``runs/<run_id>/`` and writes the summary and the configuration beside it."""
    ov = dict(spec.overrides)
    cfg = BottleneckConfig(controller=spec.controller, seed=spec.seed, **ov)
    base = run_dir(Path(out), spec)
    summary = run(cfg, base / spec.run_id)
    result = {**summary, **spec.config()}
    atomic_write_text(
        base / f"{spec.run_id}.summary.json", json.dumps(result, indent=2, default=str)
    )
    return result


# -- the experiment -------------------------------------------------------------------------------


@dataclass(frozen=True)
class BottleneckSweep:
    """The runs of the experiment: every ``controllers`` entry at every non-zero penetration,
    plus the human-only reference (p = 0, shared by every controller's curve), × seeds."""

    penetrations: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
    controllers: tuple[str, ...] = (
        "idc-6g",
        "idc-cellular",
        "scdc",
        "vcdc",
        "sumo-cacc",
        "sumo-acc",
    )
    seeds: int = 3
    duration_s: float = 1200.0
    warmup_s: float = 600.0

    @classmethod
    def for_reproduction(cls, *, quick: bool, seeds: int | None = None) -> BottleneckSweep:
        """Full: 1200 s runs, 600 s warm-up, 3 seeds (25 configurations × 20 min of traffic
        each); quick: 420 s runs, 180 s warm-up, 1 seed; ``seeds`` (``--seeds``) replaces the
        seed count of either. Both at every penetration (0, 25, 50,
        75, 100 %): the quick sweep took 2 min 31 s on 2 idle cores, 4 min 28 s on 2 cores
        shared with other jobs (its longest runs, at 100 %, about 1 min each)."""
        if quick:
            return cls(seeds=seeds or 1, duration_s=420.0, warmup_s=180.0)
        return cls(seeds=seeds or 3)

    def describe(self) -> str:
        """The sweep's configuration in one line (the report's header)."""
        shares = "/".join(f"{p * 100:g}" for p in self.penetrations)
        labels = ", ".join(BOTTLENECK_CONTROLLERS[c].label for c in self.controllers)
        seeds = f"{self.seeds} seed{'s' if self.seeds != 1 else ''}"
        return (
            f"{seeds} per point, {self.duration_s:g} s runs with the first {self.warmup_s:g} s "
            f"cut as warm-up, connected shares {shares} % of {labels} (human-only at 0 %)"
        )


def plan(sweep: BottleneckSweep, experiment: str = "bottleneck") -> list[RunSpec]:
    """The sweep's runs (validated here, before anything runs), the highest connected share
    first: those are the slowest runs (57–80 s each of a quick sweep's 4 min 28 s on shared
    cores), and started first they overlap the many short ones instead of trailing alone."""
    shares = sorted((p for p in sweep.penetrations if p > 0), reverse=True)
    runs = [(c, p) for p in shares for c in sweep.controllers]
    runs.append(("human", 0.0))
    specs = []
    for controller, p in runs:
        for seed in range(sweep.seeds):
            ov = {"penetration": p, "duration_s": sweep.duration_s, "warmup_s": sweep.warmup_s}
            BottleneckConfig(controller=controller, seed=seed, **ov)  # type: ignore[arg-type]
            label = f"{controller}-p{round(p * 100):d}"
            specs.append(
                RunSpec(
                    experiment,
                    "merge",
                    controller,
                    seed,
                    tuple(sorted(ov.items())),
                    label,
                    runner="bottleneck",
                )
            )
    return specs


#: Columns of ``bottleneck/summary.csv``.
SUMMARY_COLUMNS = (
    "controller",
    "label",
    "network",
    "penetration",
    "seed",
    "flow_veh_per_h_per_lane",
    "mean_speed_mps",
    "upstream_flow_veh_per_h_per_lane",
    "upstream_speed_mps",
    "ramp_flow_veh_per_h",
    "ramp_speed_mps",
    *(lane_column(loop, what) for loop in LANE_LOOPS for what in ("flow", "speed")),
    "insertion_backlog",
    "ramp_backlog",
    "mainline_queued",
    "ramp_queued",
    "queued",
    "contacts",
    "teleports",
    "controlled_vehicles",
    "uncontrolled_platoon_steps",
    "duration_s",
    "warmup_s",
    "wall_time_s",
    "run_id",
)


def summaries(out: Path, specs: Iterable[RunSpec]) -> pd.DataFrame:
    """One row per finished run (:data:`SUMMARY_COLUMNS`)."""
    rows = []
    for _, d in finished_summaries(out, specs):
        d["label"] = BOTTLENECK_CONTROLLERS[d["controller"]].label
        rows.append({c: d.get(c) for c in SUMMARY_COLUMNS})
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))


def aggregate(summary: pd.DataFrame, controllers: Sequence[str]) -> pd.DataFrame:
    """Mean, std, min and max over seeds of flow and speed per controller and penetration;
    contacts summed. The human-only runs are every controller's 0 % point."""
    human = summary[summary["controller"] == "human"]
    parts = [summary[summary["controller"] != "human"]]
    parts += [human.assign(controller=c) for c in controllers]
    data = pd.concat(parts, ignore_index=True)
    g = data.groupby(["controller", "penetration"], sort=False)
    flow = g["flow_veh_per_h_per_lane"].agg(["mean", "std", "min", "max", "count"])
    flow.columns = [
        "flow_veh_per_h_per_lane",
        "flow_std",
        "flow_min",
        "flow_max",
        "runs",
    ]
    speed = g["mean_speed_mps"].agg(["mean", "std"])
    speed.columns = ["mean_speed_mps", "speed_std"]
    # Lane by lane (runs written before the per-lane columns have none: NaN).
    per_lane = [lane_column(loop, "flow") for loop in LANE_LOOPS]
    lanes = data.reindex(columns=["controller", "penetration", *per_lane])
    lanes = lanes.groupby(["controller", "penetration"], sort=False)[per_lane].mean()
    out = pd.concat(
        [
            flow,
            speed,
            lanes,
            g["contacts"].sum().rename("contacts"),
            g["queued"].all().rename("queued_in_every_run"),
        ],
        axis=1,
    ).reset_index()
    out[["flow_std", "speed_std"]] = out[["flow_std", "speed_std"]].fillna(0.0)
    base = float(human["flow_veh_per_h_per_lane"].mean()) if len(human) else math.nan
    out["ratio_to_human_only"] = out["flow_veh_per_h_per_lane"] / base
    order = {c: i for i, c in enumerate(controllers)}
    out = out[out["controller"].isin(order)]
    out = out.sort_values(["controller", "penetration"], key=lambda s: s.map(order).fillna(s))
    out.insert(1, "label", out["controller"].map(lambda c: BOTTLENECK_CONTROLLERS[c].label))
    return out.reset_index(drop=True)


def figure(agg: pd.DataFrame, path: Path) -> Path:
    """Discharge flow against the connected share, one line per controller (band: min–max)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label, rows in agg.groupby("label", sort=False):
        p = rows["penetration"].to_numpy() * 100
        (line,) = ax.plot(p, rows["flow_veh_per_h_per_lane"].to_numpy(), "o-", label=label)
        ax.fill_between(
            p,
            rows["flow_min"].to_numpy(),
            rows["flow_max"].to_numpy(),
            color=line.get_color(),
            alpha=0.15,
        )
    ax.set_title("Merge bottleneck: discharge flow downstream against the connected share")
    ax.set_xlabel("connected vehicles (%)")
    ax.set_ylabel("flow (veh/h/lane)")
    ax.grid(True, alpha=0.3)
    runs = int(agg["runs"].max()) if len(agg) else 0
    ax.legend(fontsize="small", title=f"mean over {runs} seed(s); band: min–max")
    fig.savefig(path, dpi=150)
    return path


def per_seed_ratios(s: pd.DataFrame, controller: str, penetration: float) -> list[float]:
    """``controller``'s flow at ``penetration`` over the human-only flow, one ratio per seed:
    each run against the human-only run of its own seed (the pooled human-only mean where that
    seed has none)."""
    human = s[s["controller"] == "human"].set_index("seed")["flow_veh_per_h_per_lane"]
    pooled = float(human.mean())
    rows = s[(s["controller"] == controller) & np.isclose(s["penetration"], penetration)]
    return [
        float(r.flow_veh_per_h_per_lane) / float(human.get(r.seed, pooled))
        for r in rows.itertuples()
    ]


def analyse(out: Path, specs: Sequence[RunSpec], *, settled: str = "") -> list[dict[str, Any]]:
    """Writes ``bottleneck/summary.csv``, ``aggregate.csv`` and ``bottleneck.png`` and returns
    the report's rows: the paper's two capacity claims judged with flows (``settled``: the
    settled-gap estimate to quote beside them), zero contact, IDC on 6G against every peer."""
    folder = Path(out) / "bottleneck"
    folder.mkdir(parents=True, exist_ok=True)
    s = summaries(Path(out), specs)
    s.to_csv(folder / "summary.csv", index=False)
    controllers = list(dict.fromkeys(c for c in s["controller"] if c != "human"))
    agg = aggregate(s, controllers)
    agg.to_csv(folder / "aggregate.csv", index=False)
    figure(agg, folder / "bottleneck.png")

    def at(controller: str, p: float) -> float:
        row = agg[(agg["controller"] == controller) & np.isclose(agg["penetration"], p)]
        return float(row["flow_veh_per_h_per_lane"].iloc[0]) if len(row) else math.nan

    def lanes_at(controller: str, p: float) -> str:
        row = agg[(agg["controller"] == controller) & np.isclose(agg["penetration"], p)]
        flows = [
            float(row[lane_column(d, "flow")].iloc[0]) if len(row) else math.nan for d in DOWNSTREAM
        ]
        return " / ".join(f"{f:.0f}" for f in flows)

    human = float(s.loc[s["controller"] == "human", "flow_veh_per_h_per_lane"].mean())
    top = max(float(p) for p in s["penetration"])
    idc6 = at("idc-6g", top)
    idcc = at("idc-cellular", top)
    sensor = max(at("scdc", top), at("vcdc", top))
    note = f" Settled-gap estimate: {settled}." if settled else ""
    unqueued = s.loc[~s["queued"].astype(bool)]
    caveat = (
        ""
        if unqueued.empty
        else " (no queue on the mainline, so a lower bound on the capacity, in: "
        + ", ".join(
            f"{r.controller} {r.penetration:.0%} seed {r.seed}" for r in unqueued.itertuples()
        )
        + ")"
    )
    claims = [
        claim(
            "About 3× the road capacity of manual driving, measured as bottleneck flow",
            f"merge discharge at {top:.0%} connected: IDC 6G {idc6:.0f}, IDC cellular "
            f"{idcc:.0f} veh/h/lane vs human-only {human:.0f}: {idc6 / human:.2f}× and "
            f"{idcc / human:.2f}×{caveat}.{note}",
            idc6 / human >= 2.7,
        ),
        claim(
            "About 10 % more capacity than sensor-only control, measured as bottleneck flow",
            f"at {top:.0%} connected: IDC 6G {idc6:.0f}, IDC cellular {idcc:.0f} vs best "
            f"sensor-only (SCDC/VCDC) {sensor:.0f} veh/h/lane: {(idc6 / sensor - 1) * 100:+.0f} % "
            f"and {(idcc / sensor - 1) * 100:+.0f} %{caveat}",
            idc6 >= 1.05 * sensor,
        ),
    ]
    peers = {c: at(c, top) for c in controllers if c != "idc-6g" and math.isfinite(at(c, top))}
    best_peer = max(peers, key=lambda c: peers[c]) if peers else None
    seed_ratios = per_seed_ratios(s, "idc-6g", top)
    spread = (
        f", per seed {min(seed_ratios):.2f}–{max(seed_ratios):.2f}× of its own human-only run"
        if len(seed_ratios) > 1
        else ""
    )
    claims.append(
        claim(
            "Bottleneck target: IDC on 6G at 100 % ≥ 2× human-only and above every peer",
            f"IDC 6G {idc6:.0f} veh/h/lane = {idc6 / human:.2f}× human-only{spread} (downstream "
            f"lanes {' / '.join(DOWNSTREAM)}: {lanes_at('idc-6g', top)} veh/h); best other "
            + (
                f"{BOTTLENECK_CONTROLLERS[best_peer].label} {peers[best_peer]:.0f}"
                if best_peer
                else "none"
            )
            + caveat
            + "; confirmed only if every seed reaches 2×",
            idc6 >= 2 * human
            and all(r >= 2.0 for r in seed_ratios)
            and all(idc6 > v for v in peers.values()),
        )
    )
    contacts = int(s["contacts"].fillna(0).sum())
    claims.append(
        claim(
            "No contact in any bottleneck run",
            f"{contacts} contact pair(s) over {len(s)} runs",
            contacts == 0,
        )
    )
    return claims
