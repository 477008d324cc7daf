"""Scenario folders: SUMO files plus a validated ``scenario.toml``.

A scenario folder holds the SUMO network, routes and ``.sumocfg`` and a ``scenario.toml`` that
says what the platoon is, how its leader drives, how the network conditions evolve, which timed
events happen, and the controller defaults. :func:`load_scenario` reads and validates it; every
error names the file, the key and the problem.

Overrides use dotted keys for nested tables, e.g. ``{"duration_s": 40, "controllers.idc.k2": 1.2}``,
and are validated exactly like the file.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from safegap.errors import SafegapError
from safegap.registry import CONTROLLERS, PARAMETER_TABLES, controller_spec

__all__ = [
    "Communication",
    "ConditionPoint",
    "Conditions",
    "Event",
    "Leader",
    "Loss",
    "Network",
    "Platoon",
    "Scenario",
    "ScenarioError",
    "bundled_scenarios",
    "load_scenario",
    "scenario_dir",
]

#: Controllers the runner knows, by name. The last two are SUMO's own models, set through vTypes.

_BUNDLED = Path(__file__).resolve().parent / "scenarios"


#: Most Monte Carlo delays per distinct network condition (``delay_samples``, of a scenario, the
#: plugin or a bottleneck run): a pool is kept per condition (tens of them in traffic), 8 bytes
#: per delay, and simulating it takes about a second per 10⁶ at the defaults.
MAX_DELAY_SAMPLES = 1_000_000


class ScenarioError(SafegapError, ValueError):
    """A scenario file or override is invalid; the message names the file, key and problem."""

    def __init__(self, file: str, key: str, problem: str) -> None:
        super().__init__(f"{file}: {key}: {problem}")
        self.file = file
        self.key = key
        self.problem = problem


@dataclass(frozen=True)
class Platoon:
    """The platoon: vehicle ids (leader first), where and how it starts, and its physical limits.

    The runner inserts the vehicles itself on ``route`` (a route id of the scenario's route file),
    the leader's front bumper at ``leader_position_m`` and each follower ``initial_gap_m``
    behind its predecessor's rear bumper, all at ``initial_speed_mps``."""

    vehicles: tuple[str, ...]
    vtype: str = "platoon"
    route: str = "main"
    leader_position_m: float = 200.0
    initial_speed_mps: float = 7.5
    initial_gap_m: float = 10.0
    max_accel_mps2: float = 1.0
    max_decel_mps2: float = 2.0
    max_brake_mps2: float = 6.0
    v_max_mps: float = 36.0


@dataclass(frozen=True)
class Leader:
    """The leader's speed profile: piecewise linear through ``(time_s, speed_mps)`` points."""

    profile: tuple[tuple[float, float], ...] = ((0.0, 7.5),)

    def speed_at(self, time_s: float) -> float:
        """The profile's speed at ``time_s`` (held constant outside the given points)."""
        pts = self.profile
        if time_s <= pts[0][0]:
            return pts[0][1]
        for (t0, v0), (t1, v1) in itertools.pairwise(pts):
            if time_s <= t1:
                return v0 + (v1 - v0) * (time_s - t0) / (t1 - t0)
        return pts[-1][1]


#: The SNR a run's conditions may have, dB (a schedule point's, a trace row's).
SNR_RANGE_DB = (-30.0, 60.0)
#: The fewest vehicles a run's conditions may count (a platoon link has two); the arrival
#: rate must be > 0 (every network model needs traffic).
MIN_VEHICLES = 2


@dataclass(frozen=True)
class ConditionPoint:
    """Network conditions from ``time_s`` on (until the next point)."""

    time_s: float
    snr_db: float
    arrival_rate: float
    n_vehicles: int


@dataclass(frozen=True)
class Conditions:
    """How the network conditions evolve.

    ``source`` is ``"schedule"`` (piecewise constant through ``schedule``), ``"trace"`` (a CSV file
    with columns ``time_s, snr_db, arrival_rate, n_vehicles``, relative to the scenario folder) or
    ``"generator"`` (the seeded Markov-modulated weather/load generator, with ``generator``
    settings).
    """

    source: str = "schedule"
    schedule: tuple[ConditionPoint, ...] = (ConditionPoint(0.0, 20.0, 10.0, 10),)
    trace: str | None = None
    generator: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Network:
    """The V2V network the platoon uses: ``kind`` and the model's fixed keyword parameters."""

    kind: str = "cellular"
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Loss:
    """A two-state Gilbert–Elliott loss channel on top of the drawn delays, one chain per
    vehicle advanced once per step (docs/model.md): per-step transition probabilities between
    the good and the bad state and the loss probability of a message in each state."""

    p_good_to_bad: float
    p_bad_to_good: float
    loss_good: float = 0.0
    loss_bad: float = 1.0

    @property
    def stationary_loss(self) -> float:
        """The long-run share of lost messages."""
        total = self.p_good_to_bad + self.p_bad_to_good
        bad = self.p_good_to_bad / total if total > 0 else 0.0
        return (1 - bad) * self.loss_good + bad * self.loss_bad


#: How emergency-brake messages travel, by name; ``"auto"`` lets the network kind decide.
EMERGENCY_ROUTINGS = ("auto", "broadcast", "relay", "follower")

#: The routing ``"auto"`` stands for, per network kind: one cellular transmission reaches every
#: platoon member; the mmWave chain relays hop by hop; a hybrid broadcasts on its cellular part.
AUTO_ROUTING = {"cellular": "broadcast", "mmwave": "relay", "hybrid": "broadcast"}


@dataclass(frozen=True)
class Communication:
    """Messaging: every vehicle broadcasts its state once per simulation step; how the message
    delays are drawn.

    ``delays``: ``"simulated"`` (drawn from the Monte Carlo simulator for the current conditions),
    ``"within_bound"`` (the same, redrawn until at or below the delay bound: the bound's premise
    made true), or ``"none"`` (instant delivery). ``saturated``: simulate the cellular channel
    with the other stations always backlogged (the worst case, which the saturated bound assumes;
    pair it with ``network.params.contention = "saturated"``). ``loss``: a
    Gilbert–Elliott loss channel (``None``: no random loss). ``emergency``: how emergency-brake
    messages travel (:data:`EMERGENCY_ROUTINGS`; ``"auto"``: :data:`AUTO_ROUTING` of the
    network kind).
    """

    delays: str = "simulated"
    delay_samples: int = 20000
    saturated: bool = False
    loss: Loss | None = None
    emergency: str = "auto"

    def routing(self, network_kind: str) -> str:
        """The emergency routing in force on a network of ``network_kind``."""
        return AUTO_ROUTING[network_kind] if self.emergency == "auto" else self.emergency


@dataclass(frozen=True)
class Event:
    """A timed event. ``kind = "urgent_brake"``: the leader brakes at ``decel_mps2`` from
    ``time_s`` to a stop and, if ``emergency_message``, broadcasts an emergency-brake message.
    ``kind = "outage"``: from ``time_s`` for ``duration_s`` every message sent by ``vehicles``
    (platoon indices, leader 0; ``None``: all) is lost."""

    time_s: float
    kind: str
    decel_mps2: float = 6.0
    emergency_message: bool = True
    duration_s: float = 0.0
    vehicles: tuple[int, ...] | None = None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: the SUMO files, the platoon, leader, conditions and events."""

    name: str
    folder: Path
    sumocfg: str
    routes: str
    platoon: Platoon
    description: str = ""
    step_length_s: float = 0.1
    duration_s: float = 60.0
    leader: Leader = Leader()
    network: Network = Network()
    conditions: Conditions = Conditions()
    communication: Communication = Communication()
    events: tuple[Event, ...] = ()
    controllers: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def routes_path(self) -> Path:
        """Absolute path of the route file with the vTypes and the route (no vehicles)."""
        return self.folder / self.routes

    @property
    def sumocfg_path(self) -> Path:
        """Absolute path of the ``.sumocfg`` file."""
        return self.folder / self.sumocfg

    def controller_params(self, controller: str) -> dict[str, Any]:
        """The scenario's parameters for ``controller`` (IDC variants share ``idc``'s table)."""
        return dict(self.controllers.get(controller_spec(controller).params, {}))


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.name for p in _BUNDLED.iterdir() if (p / "scenario.toml").is_file())


def scenario_dir(scenario: str | Path) -> Path:
    """The folder of ``scenario``: a bundled name or a path to a folder with ``scenario.toml``."""
    path = Path(scenario)
    if (path / "scenario.toml").is_file():
        return path.resolve()
    if isinstance(scenario, str) and (_BUNDLED / scenario / "scenario.toml").is_file():
        return _BUNDLED / scenario
    raise ScenarioError(
        str(scenario),
        "scenario",
        f"no scenario.toml there and no bundled scenario of that name "
        f"(bundled: {', '.join(bundled_scenarios())})",
    )


def load_scenario(scenario: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Reads and validates a scenario folder, applying dotted-key ``overrides``.

    Raises :class:`ScenarioError` naming the file, key and problem.
    """
    folder = scenario_dir(scenario)
    file = folder / "scenario.toml"
    try:
        raw = tomllib.loads(file.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(file), "(syntax)", str(exc)) from exc
    raw = apply_overrides(raw, overrides or {}, str(file))
    return _build(raw, folder, str(file))


def apply_overrides(
    raw: Mapping[str, Any], overrides: Mapping[str, Any], file: str
) -> dict[str, Any]:
    """A copy of ``raw`` with each dotted key of ``overrides`` set (tables created as needed)."""
    out = copy.deepcopy(dict(raw))
    for key, value in overrides.items():
        parts = key.split(".")
        node: dict[str, Any] = out
        for i, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError(
                    file, ".".join(parts[: i + 1]), "is not a table; cannot set a key inside it"
                )
            node = child
        node[parts[-1]] = value
    return out


class _Reader:
    """Typed access to one TOML table, with errors naming file and dotted key."""

    def __init__(self, table: Mapping[str, Any], file: str, prefix: str = "") -> None:
        if not isinstance(table, Mapping):
            raise ScenarioError(file, prefix.rstrip(".") or "(root)", "must be a table")
        self.table = table
        self.file = file
        self.prefix = prefix
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}{name}"

    def fail(self, name: str, problem: str) -> ScenarioError:
        return ScenarioError(self.file, self.key(name), problem)

    def get(self, name: str, default: Any = dataclasses.MISSING) -> Any:
        self.used.add(name)
        if name in self.table:
            return self.table[name]
        if default is dataclasses.MISSING:
            raise self.fail(name, "is required but missing")
        return default

    def number(
        self,
        name: str,
        default: Any = dataclasses.MISSING,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
    ) -> float:
        value = self.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(name, f"must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(name, f"must be finite, got {value}")
        if lo is not None and (value < lo or (lo_open and value == lo)):
            raise self.fail(name, f"must be {'>' if lo_open else '>='} {lo}, got {value}")
        if hi is not None and value > hi:
            raise self.fail(name, f"must be <= {hi}, got {value}")
        return value

    def integer(
        self, name: str, default: Any = dataclasses.MISSING, *, lo: int = 0, hi: int | None = None
    ) -> int:
        value = self.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(name, f"must be an integer, got {value!r}")
        if value < lo or (hi is not None and value > hi):
            valid = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
            raise self.fail(name, f"must be {valid}, got {value}")
        return value

    def string(
        self, name: str, default: Any = dataclasses.MISSING, *, choices: tuple[str, ...] = ()
    ) -> str:
        value = self.get(name, default)
        if not isinstance(value, str):
            raise self.fail(name, f"must be a string, got {value!r}")
        if choices and value not in choices:
            raise self.fail(name, f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def boolean(self, name: str, default: Any = dataclasses.MISSING) -> bool:
        value = self.get(name, default)
        if not isinstance(value, bool):
            raise self.fail(name, f"must be true or false, got {value!r}")
        return value

    def table_of(self, name: str) -> _Reader:
        return _Reader(self.get(name, {}), self.file, f"{self.key(name)}.")

    def finish(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise self.fail(unknown[0], "is not a known key")


def _build(raw: Mapping[str, Any], folder: Path, file: str) -> Scenario:
    r = _Reader(raw, file)
    name = r.string("name")
    description = r.string("description", "")
    sumocfg = r.string("sumocfg")
    if not (folder / sumocfg).is_file():
        raise r.fail("sumocfg", f"file {sumocfg!r} not found in {folder}")
    routes = r.string("routes")
    if not (folder / routes).is_file():
        raise r.fail("routes", f"file {routes!r} not found in {folder}")
    step = r.number("step_length_s", 0.1, lo=0.0, lo_open=True, hi=1.0)
    duration = r.number("duration_s", 60.0, lo=0.0, lo_open=True)
    if duration < step:
        raise r.fail("duration_s", f"must be at least one step ({step} s), got {duration}")
    platoon = _platoon(r.table_of("platoon"))
    # The sections are read in this order (the first error met is the one raised).
    scenario = Scenario(
        name=name,
        folder=folder,
        sumocfg=sumocfg,
        routes=routes,
        description=description,
        step_length_s=step,
        duration_s=duration,
        platoon=platoon,
        leader=_leader(r.table_of("leader"), platoon),
        network=_network(r.table_of("network")),
        conditions=_conditions(r.table_of("conditions"), folder),
        communication=_communication(r.table_of("communication")),
        events=_events(r, file, len(platoon.vehicles)),
        controllers=_controllers(r),
        raw=raw,
    )
    r.finish()
    return scenario


def _platoon(p: _Reader) -> Platoon:
    vehicles = p.get("vehicles")
    if (
        not isinstance(vehicles, list)
        or len(vehicles) < 2
        or not all(isinstance(v, str) for v in vehicles)
    ):
        raise p.fail("vehicles", "must be a list of at least two vehicle ids (leader first)")
    if len(set(vehicles)) != len(vehicles):
        raise p.fail("vehicles", "contains a vehicle id twice")
    platoon = Platoon(
        vehicles=tuple(vehicles),
        vtype=p.string("vtype", "platoon"),
        route=p.string("route", "main"),
        leader_position_m=p.number("leader_position_m", 200.0, lo=0.0),
        initial_speed_mps=p.number("initial_speed_mps", 7.5, lo=0.0),
        initial_gap_m=p.number("initial_gap_m", 10.0, lo=0.0, lo_open=True),
        max_accel_mps2=p.number("max_accel_mps2", 1.0, lo=0.0, lo_open=True),
        max_decel_mps2=p.number("max_decel_mps2", 2.0, lo=0.0, lo_open=True),
        max_brake_mps2=p.number("max_brake_mps2", 6.0, lo=0.0, lo_open=True),
        v_max_mps=p.number("v_max_mps", 36.0, lo=0.0, lo_open=True),
    )
    if platoon.initial_speed_mps > platoon.v_max_mps:
        raise p.fail(
            "initial_speed_mps",
            f"must be <= v_max_mps ({platoon.v_max_mps:g}), got {platoon.initial_speed_mps:g}",
        )
    p.finish()
    return platoon


def _leader(lr: _Reader, platoon: Platoon) -> Leader:
    profile_raw = lr.get("profile", [[0.0, platoon.initial_speed_mps]])
    leader = Leader(profile=_points(lr, "profile", profile_raw))
    fast = [v for _, v in leader.profile if v > platoon.v_max_mps]
    if fast:
        raise lr.fail(
            "profile",
            f"speeds must be <= platoon.v_max_mps ({platoon.v_max_mps:g}: the followers could "
            f"not follow), got {max(fast):g}",
        )
    lr.finish()
    return leader


def _network(nr: _Reader) -> Network:
    params = nr.get("params", {})
    if not isinstance(params, Mapping):
        raise nr.fail("params", "must be a table of the network model's keyword parameters")
    network = Network(
        kind=nr.string("kind", "cellular", choices=("cellular", "mmwave", "hybrid")),
        params=dict(params),
    )
    nr.finish()
    return network


def _communication(cr: _Reader) -> Communication:
    loss = None
    if "loss" in cr.table:
        lr = cr.table_of("loss")
        loss = Loss(
            p_good_to_bad=lr.number("p_good_to_bad", lo=0.0, hi=1.0),
            p_bad_to_good=lr.number("p_bad_to_good", lo=0.0, hi=1.0),
            loss_good=lr.number("loss_good", 0.0, lo=0.0, hi=1.0),
            loss_bad=lr.number("loss_bad", 1.0, lo=0.0, hi=1.0),
        )
        lr.finish()
    communication = Communication(
        delays=cr.string("delays", "simulated", choices=("simulated", "within_bound", "none")),
        delay_samples=cr.integer("delay_samples", 20000, lo=100, hi=MAX_DELAY_SAMPLES),
        saturated=cr.boolean("saturated", False),
        loss=loss,
        emergency=cr.string("emergency", "auto", choices=EMERGENCY_ROUTINGS),
    )
    cr.finish()
    return communication


def _events(r: _Reader, file: str, n_vehicles: int) -> tuple[Event, ...]:
    events_raw = r.get("events", [])
    if not isinstance(events_raw, list):
        raise r.fail("events", "must be an array of tables ([[events]])")
    events = []
    for i, ev in enumerate(events_raw):
        er = _Reader(ev, file, f"events[{i}].")
        time_s = er.number("time_s", lo=0.0)
        kind = er.string("kind", choices=("urgent_brake", "outage"))
        if kind == "urgent_brake":
            event = Event(
                time_s=time_s,
                kind=kind,
                decel_mps2=er.number("decel_mps2", 6.0, lo=0.0, lo_open=True),
                emergency_message=er.boolean("emergency_message", True),
            )
        else:
            event = Event(
                time_s=time_s,
                kind=kind,
                duration_s=er.number("duration_s", lo=0.0, lo_open=True),
                vehicles=_outage_vehicles(er, n_vehicles),
            )
        events.append(event)
        er.finish()
    return tuple(sorted(events, key=lambda e: e.time_s))


def _controllers(r: _Reader) -> dict[str, dict[str, Any]]:
    ctl = r.get("controllers", {})
    if not isinstance(ctl, Mapping) or not all(isinstance(v, Mapping) for v in ctl.values()):
        raise r.fail("controllers", "must be a table of tables, one per controller")
    for cname, table in ctl.items():
        if cname not in PARAMETER_TABLES:
            raise r.fail(
                f"controllers.{cname}",
                f"is not a known controller table (one of {', '.join(PARAMETER_TABLES)})",
            )
        spec = controller_spec(cname) if cname in CONTROLLERS else None
        if spec is not None and spec.decides == "sumo" and table:
            # Nothing would read it: SUMO's own model takes its parameters from its vType.
            raise r.fail(
                f"controllers.{cname}",
                f"{spec.label} is SUMO's own model and takes its parameters from its vType "
                f"({spec.vtype!r} in the scenario's routes file), not from this table; got "
                f"{', '.join(sorted(table))}",
            )
        if "network" in table:
            raise r.fail(
                f"controllers.{cname}.network",
                "is the scenario's [network] (the channel the delays are drawn from), not a "
                "controller parameter: set network.kind instead",
            )
    return {k: dict(v) for k, v in ctl.items()}


def _outage_vehicles(r: _Reader, n: int) -> tuple[int, ...] | None:
    """An outage's ``vehicles``: ``"all"`` (None) or a non-empty list of platoon indices in
    [0, n)."""
    value = r.get("vehicles")
    if value == "all":
        return None
    ok = (
        isinstance(value, list)
        and value
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    )
    if not ok:
        raise r.fail(
            "vehicles", f'must be "all" or a non-empty list of platoon indices, got {value!r}'
        )
    bad = [v for v in value if not 0 <= v < n]
    if bad:
        raise r.fail("vehicles", f"indices must be in [0, {n}) (0 is the leader), got {bad}")
    return tuple(sorted(set(value)))


def _points(r: _Reader, name: str, value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list) or not value:
        raise r.fail(name, "must be a non-empty list of [time_s, speed_mps] pairs")
    out = []
    for i, pt in enumerate(value):
        ok = (
            isinstance(pt, list)
            and len(pt) == 2
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in pt)
        )
        if not ok or not all(math.isfinite(x) for x in pt):
            raise r.fail(f"{name}[{i}]", f"must be a [time_s, speed_mps] pair, got {pt!r}")
        if pt[1] < 0:
            raise r.fail(f"{name}[{i}]", f"speed must be >= 0, got {pt[1]}")
        if out and pt[0] <= out[-1][0]:
            raise r.fail(f"{name}[{i}]", "times must be strictly increasing")
        out.append((float(pt[0]), float(pt[1])))
    return tuple(out)


def _conditions(r: _Reader, folder: Path) -> Conditions:
    source = r.string("source", "schedule", choices=("schedule", "trace", "generator"))
    schedule_raw = r.get("schedule", [])
    if not isinstance(schedule_raw, list):
        raise r.fail("schedule", "must be an array of tables")
    schedule = []
    for i, pt in enumerate(schedule_raw):
        pr = _Reader(pt, r.file, f"{r.prefix}schedule[{i}].")
        point = ConditionPoint(
            time_s=pr.number("time_s", lo=0.0),
            snr_db=pr.number("snr_db", lo=SNR_RANGE_DB[0], hi=SNR_RANGE_DB[1]),
            arrival_rate=pr.number("arrival_rate", lo=0.0, lo_open=True),
            n_vehicles=pr.integer("n_vehicles", lo=MIN_VEHICLES),
        )
        pr.finish()
        if schedule and point.time_s <= schedule[-1].time_s:
            raise pr.fail("time_s", "schedule times must be strictly increasing")
        schedule.append(point)
    trace = r.get("trace", None)
    generator = r.get("generator", {})
    if source == "schedule":
        if not schedule:
            raise r.fail("schedule", "is required when source = 'schedule'")
        if schedule[0].time_s != 0.0:
            raise r.fail("schedule[0].time_s", "the first point must be at time 0")
    if source == "trace":
        if not isinstance(trace, str):
            raise r.fail("trace", "must name a CSV file when source = 'trace'")
        if not (folder / trace).is_file():
            raise r.fail("trace", f"file {trace!r} not found in {folder}")
    if not isinstance(generator, Mapping):
        raise r.fail("generator", "must be a table")
    r.finish()
    return Conditions(
        source=source,
        schedule=tuple(schedule) or Conditions().schedule,
        trace=trace,
        generator=dict(generator),
    )
