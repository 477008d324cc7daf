"""The SUMO plugin: safegap's controllers on the connected vehicles of any SUMO scenario.

:class:`PlatoonControl` is a TraCI step listener (DESIGN §17), added to the user's own loop
with ``libsumo.addStepListener`` (batch speed) or ``traci.addStepListener`` (sumo-gui, remote
SUMO)::

    import libsumo as traci                      # or: import traci
    from safegap.sumo import PlatoonControl
    traci.start(["sumo", "-c", "my.sumocfg"])
    control = PlatoonControl(traci, vtypes=["cav"], controller="idc")
    traci.addStepListener(control)
    while traci.simulation.getMinExpectedNumber() > 0:
        traci.simulationStep()
    control.result().write("out")

After each SUMO step it registers the vehicles that departed (controlled: of the given vTypes
or accepted by ``select``), and hands every controlled vehicle's state (by subscription) to the
Rust core's :class:`safegap._core.TrafficSession` in one call, which reads the leaders (asked
for with ``vehicle.getLeader`` under libsumo, by subscription over TraCI), forms the platoons,
draws the delays, calls the controllers and returns the speed commands that changed. What
remains here are the libsumo/TraCI calls: ``setSpeed`` for changed commands, speed mode 32
while a vehicle is commanded (SUMO's own mode restored when it is handed back).
"""

from __future__ import annotations

import contextlib
import math
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from traci.step import StepListener

from safegap import _core
from safegap.errors import InvalidParameterError, check_seed
from safegap.registry import controller_spec
from safegap.scenario import (
    MAX_DELAY_SAMPLES,
    Communication,
    ConditionPoint,
    Conditions,
    Network,
    Platoon,
    Scenario,
)
from safegap.sumo.clock import state_time

__all__ = ["PLUGIN_COLUMNS", "PlatoonControl"]

#: Speed mode while safegap commands a vehicle: SUMO's safety checks off (the controller owns
#: safety; contact is detected and counted, never hidden).
CONTROLLED_SPEED_MODE = 32

#: Lane-change mode with ``keep_lane``: no lane change of SUMO's own.
KEEP_LANE_MODE = 0

#: Colours (RGBA) by mode when ``colour_by_mode``: one for each of the core's modes
#: (``_core.TrafficSession.MODES``).
MODE_COLOURS = {
    "free": (160, 160, 160, 255),
    "sensor": (255, 140, 0, 255),
    "cooperative": (0, 150, 255, 255),
    "junction": (170, 0, 200, 255),
    "stop": (220, 0, 0, 255),
    "lane_end": (255, 220, 0, 255),
}

#: The modes in which safegap's controller commands the vehicle (in the others SUMO drives it).
COMMANDED_MODES = ("sensor", "cooperative")

#: SUMO's link states at which a vehicle may have to stop or yield without a signal: minor
#: ('m'), equal ('='), stop ('s'), all-way stop ('w'), zipper ('Z'). A lane with such a link, or
#: one controlled by a traffic light, leads into a *controlled junction*.
YIELD_LINK_STATES = frozenset("m=swZ")

#: Room added to a controlled vehicle's braking distance when it approaches a controlled
#: junction, a lane end or a stop of its route, m: from this far plus v²/(2b) + 2·v·dt before
#: the stop line, the end or the stop, SUMO drives it (the core's, `_core.handover_reach`).
HANDOVER_MARGIN_M: float = _core.HANDOVER_MARGIN_M

#: Steps over which every controlled vehicle is asked once for stops added to its route after
#: it departed (by the user's loop; stops of its route file are seen at departure): a share
#: 1/STOP_CHECK_STEPS of them each step, so that the asking costs little at thousands of
#: vehicles. A stop added less than this many steps before the vehicle reaches it may be seen
#: too late for SUMO to stop it there.
STOP_CHECK_STEPS = 100

#: Vehicle parameters set with ``colour_by_mode`` (sumo-gui shows them in a vehicle's parameter
#: dialog): the safe distance S and the delay bound D the controller planned with, and the mode.
GUI_PARAMETERS = ("safegap.safe_distance_m", "safegap.delay_bound_s", "safegap.mode")

#: Columns of the plugin's per-step table, in order: the step, the session record's own
#: columns, and the flag derived from them.
PLUGIN_COLUMNS = ("step", *_core.TrafficSession.RECORD_COLUMNS, "speed_change")


class PlatoonControl(StepListener):  # type: ignore[misc]
    """safegap's platoon control of the connected vehicles in a running SUMO simulation.

    ``traci_module`` is ``libsumo`` or ``traci`` after ``start()``. Controlled vehicles are
    those whose vType is in ``vtypes`` or for which ``select(vehicle_id, vtype_id)`` is true.
    ``controller`` is a safegap controller of the registry (``idc``, ``idc-no-prediction``,
    ``idc-paper``, ``scdc``, ``vcdc``) with ``params`` as its keyword arguments; ``network`` the
    V2V network kind (``cellular``, ``mmwave``, ``hybrid``). ``conditions="traffic"``: n =
    connected vehicles within ``comm_range_m`` of each vehicle, λ = ``beacon_rate_hz`` (default
    2 Hz: the default cellular channel stays stable up to ≈ 120 vehicles in range; at 10 Hz it
    saturates beyond 5, and a platoon on an overloaded channel is handed back to SUMO and
    counted in the summary), SNR ``snr_db``; or a sequence of ``(time_s, snr_db, arrival_rate,
    n_vehicles)`` points (a schedule, piecewise constant). ``delays="simulated"`` draws every
    message delay from the network's Monte Carlo simulator (``delay_samples`` per distinct
    condition), ``"none"`` delivers at once. A leader further than ``sensor_range_m`` is not
    followed (the vehicle is left to SUMO). ``keep_lane`` disables SUMO's lane changes of
    controlled vehicles; ``colour_by_mode`` colours them by mode and sets :data:`GUI_PARAMETERS`
    (S, D and the mode, from the record) on each (for sumo-gui).
    Commands keep to the road: a command above the vehicle's allowed speed (SUMO's lane limit
    times its speed factor, the speed SUMO's own drivers keep to) is lowered to it, and to a
    lower limit (a slower lane entered) it comes down at the vehicle's ``decel``, never in one
    step; the controller's own ``v_max`` applies on top.
    Junctions keep their rules: a controlled vehicle on a lane into a junction where it may have
    to stop or yield (a traffic light, a minor road, a stop, a zipper; :func:`junction_lanes`),
    within v²/(2b) + 2·v·dt + :data:`HANDOVER_MARGIN_M` of the stop line, or inside such a
    junction, is driven by SUMO (mode ``"junction"``; it stays in its platoon), so that signals,
    right of way and foes inside the junction hold for it as for SUMO's own drivers. Likewise a
    vehicle that approaches a stop of its route (a bus stop, a parking place) or stands at one
    (mode ``"stop"``; stops added later by the user's loop are seen within
    :data:`STOP_CHECK_STEPS` steps), and one near the end of a lane that does not lead where its
    route goes (a lane drop, the wrong lane before a diverge; mode ``"lane_end"``; with
    ``yield_to_merging`` the merge lanes are the zipper's).
    ``subscribe_others``: whether every other vehicle is subscribed to its speed (the sensed
    speed of a leader); by default not with libsumo (the speed of a sensed leader is asked for
    when needed: the same value, a fraction of the cost) and yes over TraCI (each call a round
    trip). ``subscribe_leaders``: whether every controlled vehicle is subscribed to its leader
    (``subscribeLeader`` within ``sensor_range_m``); by default not with libsumo (the core asks
    ``vehicle.getLeader`` with the same look-ahead after the step: the same leader and gap, at
    a third of the cost of the subscription) and yes over TraCI.
    ``yield_to_merging``: cooperative merging, a zipper. A *merge lane* is a lane that ends
    (no successor) on an edge whose other lanes go on, such as an on-ramp's acceleration lane.
    Each step the vehicles on a merge lane and on the lane they change to are taken in one
    order by front position; every merging vehicle, front first, gets a *yielder*: the first
    vehicle behind it on the target lane (behind the previous yielder) that can still stop
    behind it at its deceleration, keeping its minGap and headway, or that is beside it and not
    faster. The yielder's speed is capped so that it can; the merging vehicle's own speed is
    capped so that it stays behind the target-lane vehicle just ahead of it (the one that passes
    it). Every cap points to a vehicle further ahead, so no wait can go round in a circle, and
    no cap asks for more than one step of the vehicle's ``decel``. The gap SUMO's lane change
    asks of the new follower is then open when the merging vehicle reaches it, at speed
    (:func:`safegap._core.zipper_caps`; formulas in ``src/control/merge.rs``). A cap only lowers
    the controller's command; a controlled merging vehicle that SUMO drives (no leader within
    ``sensor_range_m``) gets SUMO's own speed capped instead, and a controlled vehicle does not
    change lanes while its rear is still behind the merge lane's start. Human drivers are never
    capped (they cooperate as SUMO's model makes them), though one can be a merging vehicle's
    yielder. Off by default: the control then never reacts to other lanes. (Controlled vehicles
    on a merge lane must change lanes themselves: with ``keep_lane`` they cannot.)
    ``sumo_headway``: each commanded vehicle's SUMO ``tau`` is set to the headway of its own
    safe distance, D + 2·dt (S ≈ (D + 2·dt)·v + s0, D the bound its controller planned with;
    sent when it moves by more than 5 %), and its own vType tau is restored when SUMO drives it
    again. SUMO accepts a lane change in front of a vehicle only where that vehicle's secure
    gap (≈ tau·v at equal speeds) is free; with the vType's tau a controlled vehicle that keeps
    a shorter gap than its tau implies blocks merges its controller would allow. Off by
    default: the vTypes' tau are the user's.
    """

    def __init__(
        self,
        traci_module: Any,
        *,
        vtypes: Iterable[str] | None = None,
        select: Callable[[str, str], bool] | None = None,
        controller: str = "idc",
        network: str = "cellular",
        conditions: str | Iterable[tuple[float, float, float, int]] = "traffic",
        comm_range_m: float = 300.0,
        sensor_range_m: float = 200.0,
        snr_db: float = 20.0,
        beacon_rate_hz: float = 2.0,
        delays: str = "simulated",
        delay_samples: int = 5000,
        params: Mapping[str, Any] | None = None,
        keep_lane: bool = False,
        colour_by_mode: bool = False,
        record: bool = True,
        seed: int = 0,
        subscribe_others: bool | None = None,
        subscribe_leaders: bool | None = None,
        yield_to_merging: bool = False,
        sumo_headway: bool = False,
    ) -> None:
        self.traci = traci_module
        self.tc = traci_module.constants
        self.seed = check_seed(seed)
        spec = controller_spec(controller)
        if spec.decides != "safegap":
            raise InvalidParameterError(
                f"controller = {controller!r} is SUMO's own model, not a safegap controller; "
                "give its vType to the vehicles instead",
                "controller",
                repr(controller),
                "idc, idc-no-prediction, idc-paper, scdc, vcdc",
            )
        if network not in ("cellular", "mmwave", "hybrid"):
            raise InvalidParameterError(
                f"network = {network!r} is invalid: expected cellular, mmwave or hybrid",
                "network",
                repr(network),
                "cellular, mmwave, hybrid",
            )
        if delays not in ("simulated", "none"):
            raise InvalidParameterError(
                f"delays = {delays!r} is invalid: expected 'simulated' or 'none'",
                "delays",
                repr(delays),
                "simulated, none",
            )
        flags = {
            "keep_lane": keep_lane,
            "colour_by_mode": colour_by_mode,
            "record": record,
            "yield_to_merging": yield_to_merging,
            "sumo_headway": sumo_headway,
        }
        for name, flag in flags.items():
            if not isinstance(flag, bool | np.bool_):
                raise InvalidParameterError(
                    f"{name} = {flag!r} is invalid: expected True or False",
                    name,
                    repr(flag),
                    "True or False",
                )
        if isinstance(vtypes, str):
            raise InvalidParameterError(
                f"vtypes = {vtypes!r} is invalid: expected a list of vType ids "
                f"(vtypes=[{vtypes!r}])",
                "vtypes",
                repr(vtypes),
                "a list of vType ids",
            )
        if select is not None and not callable(select):
            raise InvalidParameterError(
                f"select = {select!r} is invalid: expected a function select(vehicle_id, vtype_id)",
                "select",
                repr(select),
                "a callable or None",
            )
        if (
            isinstance(delay_samples, bool)
            or not isinstance(delay_samples, int | np.integer)
            or not 1 <= delay_samples <= MAX_DELAY_SAMPLES
        ):
            raise InvalidParameterError(
                f"delay_samples = {delay_samples!r} is invalid: expected an integer in "
                f"[1, {MAX_DELAY_SAMPLES}]",
                "delay_samples",
                repr(delay_samples),
                f"[1, {MAX_DELAY_SAMPLES}]",
            )
        try:
            rate = float(beacon_rate_hz)
        except (TypeError, ValueError):
            rate = math.nan
        if not (math.isfinite(rate) and rate > 0):
            raise InvalidParameterError(
                f"beacon_rate_hz = {beacon_rate_hz!r} is invalid: expected a rate > 0 (/s)",
                "beacon_rate_hz",
                repr(beacon_rate_hz),
                "> 0",
            )
        self.vtypes = frozenset(vtypes or ())
        if not self.vtypes and select is None:
            raise InvalidParameterError(
                "PlatoonControl needs vtypes or select: which vehicles should safegap control?",
                "vtypes",
                "None",
                "a list of vType ids, or a select(vehicle_id, vtype_id) predicate",
            )
        known = set(traci_module.vehicletype.getIDList())
        unknown = sorted(self.vtypes - known)
        if unknown:
            raise InvalidParameterError(
                f"vtypes: {unknown} not defined in the running scenario (defined: "
                f"{sorted(known)}); a vType must be loaded before the control starts",
                "vtypes",
                repr(unknown),
                f"vType ids of the scenario: {sorted(known)}",
            )
        self.select = select
        self.controller_name = controller
        self.keep_lane = keep_lane
        self.colour_by_mode = colour_by_mode
        self.dt = float(traci_module.simulation.getDeltaT())
        traffic = isinstance(conditions, str)
        if traffic and conditions != "traffic":
            raise InvalidParameterError(
                f"conditions = {conditions!r} is invalid: expected 'traffic' or a schedule",
                "conditions",
                repr(conditions),
                "'traffic' or (time_s, snr_db, arrival_rate, n_vehicles) points",
            )
        points = (
            [(0.0, snr_db, rate, 2)] if traffic else [tuple(p) for p in conditions]  # type: ignore[union-attr]
        )
        if not points:
            raise InvalidParameterError(
                "conditions: an empty schedule", "conditions", "[]", "at least one point"
            )
        for point in points:
            if len(point) != 4 or float(point[3]) != int(point[3]):
                raise InvalidParameterError(
                    f"conditions: point {point!r} is invalid: expected (time_s, snr_db, "
                    "arrival_rate, n_vehicles) with a whole number of vehicles",
                    "conditions",
                    repr(point),
                    "(time_s, snr_db, arrival_rate, n_vehicles) points",
                )
        self.scenario = Scenario(
            name="attach",
            folder=Path.cwd(),
            sumocfg="",
            routes="",
            platoon=Platoon(vehicles=()),
            step_length_s=self.dt,
            network=Network(kind=network),
            conditions=Conditions(
                schedule=tuple(
                    ConditionPoint(float(t), float(s), float(r), int(n)) for t, s, r, n in points
                )
            ),
            communication=Communication(delays=delays, delay_samples=delay_samples),
            controllers={spec.params: dict(params or {})},
        )
        from safegap.scenario import ScenarioError
        from safegap.sumo.controllers import make_controller

        try:
            self._controller = make_controller(controller, self.scenario, seed=self.seed)
        except ScenarioError as exc:
            # No scenario file here: the keyword arguments are the caller's own.
            raise InvalidParameterError(
                f"params = {dict(params or {})!r} is invalid for controller {controller!r}: "
                f"{exc.problem}",
                "params",
                repr(dict(params or {})),
                f"keyword arguments of safegap._core's {controller} controller",
            ) from exc
        tc = self.tc
        self._variables = (
            tc.VAR_DISTANCE,
            tc.VAR_SPEED,
            tc.VAR_ACCELERATION,
            tc.VAR_POSITION,
            tc.VAR_FUELCONSUMPTION,
            # The lane's limit times the vehicle's speed factor: commands keep to it.
            tc.VAR_ALLOWED_SPEED,
            tc.VAR_LEADER,
        )
        series: dict[str, Any] = {}
        if not traffic:
            arr = np.asarray(points, dtype=float)
            series = {
                "condition_times": arr[:, 0],
                "condition_snr_db": arr[:, 1],
                "condition_arrival_rate": arr[:, 2],
                "condition_n_vehicles": [round(n) for n in arr[:, 3]],
            }
        self.session = _core.TrafficSession(
            variables=self._variables,
            dt_s=self.dt,
            controller=self._controller,
            sensor_range_m=sensor_range_m,
            conditions="traffic" if traffic else "series",
            snr_db=snr_db,
            beacon_rate_hz=rate,
            comm_range_m=comm_range_m,
            network=network,
            delays=delays == "simulated",
            delay_samples=delay_samples,
            seed=self.seed,
            record=record,
            **series,
        )
        self.sensor_range_m = float(sensor_range_m)
        # libsumo: the speed of a sensed leader (a vehicle not controlled) is asked for when it
        # is one, a direct call; subscribing every other vehicle to its speed cost more than
        # the whole control (≈ 1,000 human drivers: +25 % on SUMO's step and the fetch). Over
        # TraCI each call is a round trip, so there every other vehicle is subscribed.
        remote = getattr(traci_module, "__name__", "").split(".")[0] != "libsumo"
        if subscribe_others is None:
            subscribe_others = remote
        if subscribe_leaders is None:
            subscribe_leaders = remote
        # libsumo's own compiled functions when it has them: the same calls without the frame
        # of their Python wrappers (≈ 2,000 calls a step at 1,000 cavs).
        compiled = getattr(traci_module, "_libsumo", None)
        get_speed = getattr(compiled, "vehicle_getSpeed", traci_module.vehicle.getSpeed)
        get_leader = getattr(compiled, "vehicle_getLeader", traci_module.vehicle.getLeader)
        get_limit = getattr(
            compiled, "vehicle_getAllowedSpeed", traci_module.vehicle.getAllowedSpeed
        )
        self._set_speed = getattr(compiled, "vehicle_setSpeed", traci_module.vehicle.setSpeed)
        self._speed_of = None if subscribe_others else get_speed
        self._leader_of = None if subscribe_leaders else get_leader
        # The allowed speed likewise: asked for with libsumo (a direct call costs less than a
        # subscribed variable), subscribed over TraCI.
        self._limit_of = None if remote else get_limit
        self._subscribed = tuple(
            c
            for c in self._variables[:-1]
            if not (c == tc.VAR_ALLOWED_SPEED and self._limit_of is not None)
        )
        self.config = {
            "vtypes": sorted(self.vtypes),
            "select": getattr(select, "__name__", None) if select else None,
            "controller": controller,
            "network": network,
            "conditions": "traffic" if traffic else [list(p) for p in points],
            "comm_range_m": comm_range_m,
            "sensor_range_m": sensor_range_m,
            "snr_db": snr_db,
            "beacon_rate_hz": rate,
            "delays": delays,
            "delay_samples": delay_samples,
            "params": dict(params or {}),
            "keep_lane": keep_lane,
            "subscribe_others": bool(subscribe_others),
            "subscribe_leaders": bool(subscribe_leaders),
            "yield_to_merging": bool(yield_to_merging),
            "sumo_headway": bool(sumo_headway),
            "seed": self.seed,
            "step_length_s": self.dt,
        }
        self._own_speed_mode: dict[str, int] = {}
        #: Each controlled vehicle's own vType tau, restored when it is released (sumo_headway).
        self._own_tau: dict[str, float] = {}
        self.sumo_headway = bool(sumo_headway)
        self._commanded: set[str] = set()
        #: The GUI_PARAMETERS values last set on each vehicle (only changes are sent).
        self._shown: dict[str, tuple[str, str, str]] = {}
        self._times: list[float] = []
        self.collisions: list[dict[str, Any]] = []
        self.teleports: list[str] = []
        self.errors: list[str] = []
        self.vanished: list[str] = []
        self.controlled_ids: set[str] = set()
        self.steps = 0
        self.step_wall_s = 0.0
        #: (merge lane, the lane its vehicles change to) of every merge lane
        #: (``yield_to_merging``).
        self._merge_lanes = merge_lanes(traci_module) if yield_to_merging else []
        #: Per merge lane, (lane, its length, the junction lane between, its length) of every
        #: lane that leads into it (the lane-change hold starts there).
        self._merge_feeders = merge_feeders(traci_module, [m for m, _ in self._merge_lanes])
        #: Per merge lane, {merging vehicle: the vehicle yielding to it} of the last step.
        self._yielding: dict[str, dict[str, str]] = {}
        #: Controlled vehicles SUMO drives whose speed the zipper capped in the last step.
        self._capped_free: set[str] = set()
        #: Controlled merging vehicles whose rear is still behind the merge lane's start, with
        #: their own lane-change mode (restored once they are wholly on the lane).
        self._lc_held: dict[str, int] = {}
        #: Vehicle-steps in which a controlled vehicle was given a merging vehicle to follow.
        self.yields = 0
        #: The lanes into controlled junctions ({lane: length}) and the junctions' internal
        #: lanes behind them: where SUMO drives the controlled vehicles (``junction`` mode).
        self._junction_approach, self._junction_inside = junction_lanes(traci_module)
        #: {lane: (its length, the distance from its end to the next controlled junction's
        #: stop line)}: the lanes into one (0) and, walking back, the lanes before a short one.
        self._to_stop_line = stop_line_distances(traci_module, self._junction_approach)
        #: The lanes that do not lead to every edge their edge leads to, {lane: (length, the
        #: edges it leads to)}, without the merge lanes the zipper looks after.
        merging = {m for m, _ in self._merge_lanes}
        self._lane_ends = {
            lane: ends for lane, ends in lane_ends(traci_module).items() if lane not in merging
        }
        #: Whether the network has such lanes: then the controlled vehicles' lane and lane
        #: position are subscribed too, so that finding the vehicles to hand over costs a look-up
        #: per controlled vehicle, whatever the network's size.
        self._watch_lanes = bool(self._to_stop_line or self._junction_inside or self._lane_ends)
        if self._watch_lanes:
            self._subscribed = (*self._subscribed, tc.VAR_LANE_ID, tc.VAR_LANEPOSITION)
            # The core's step finds the vehicles to hand over from these subscribed variables.
            self.session.watch_road(
                inside=sorted(self._junction_inside),
                to_stop_line=self._to_stop_line,
                lane_ends={
                    lane: (length, set(to)) for lane, (length, to) in self._lane_ends.items()
                },
                lane=tc.VAR_LANE_ID,
                lane_position=tc.VAR_LANEPOSITION,
            )
        #: Each controlled vehicle's vType decel (m/s²), for its braking distance there.
        self._decel: dict[str, float] = {}
        #: Controlled vehicles with a stop of their route still ahead (or being made).
        self._with_stops: set[str] = set()
        #: Controlled vehicles in registration order, and where the stop check goes on.
        self._stop_check: list[str] = []
        self._stop_check_at = 0
        self._register(traci_module.vehicle.getIDList())

    # -- the listener ---------------------------------------------------------------------------
    def step(self, t: float = 0) -> bool:
        """Called by TraCI after each SUMO step; returns True to stay active."""
        wall0 = time.perf_counter()
        traci = self.traci
        sim = traci.simulation
        for v in sim.getArrivedIDList():
            if self.session.remove(v):
                self._forget(v)
        self._register(sim.getDepartedIDList())
        self.teleports.extend(v for v in sim.getStartingTeleportIDList() if v in self.session)
        now = state_time(traci, self.dt)
        results = traci.vehicle.getAllSubscriptionResults()
        self._check_stops()
        # The junctions and lane ends ahead are the core's (watch_road), the stops these.
        handed_over = dict.fromkeys(self._at_stops(results), "stop") if self._with_stops else None
        caps = None
        if self._merge_lanes:
            try:
                caps = self._merging()
            except traci.TraCIException as exc:
                # A vehicle gone mid-step (removed by the user's loop): no caps this step.
                self.errors.append(f"t = {now:.2f} s: merging: {exc}")
        ids, speeds, taken, release, modes, missing, headways = self.session.step(
            results,
            now,
            self._speed_of,
            self._leader_of,
            caps,
            self._limit_of,
            handed_over,
            self._next_edge if self._lane_ends else None,
        )
        for v in missing:
            # Gone without arriving (removed by the user's loop): no longer controlled.
            self.session.remove(v)
            self._forget(v)
            self.vanished.append(v)
        vehicle = traci.vehicle
        error = traci.TraCIException
        commanded = self._commanded
        for v in taken:
            try:
                vehicle.setSpeedMode(v, CONTROLLED_SPEED_MODE)
                commanded.add(v)
            except error as exc:
                self.errors.append(f"t = {now:.2f} s: setSpeedMode({v}): {exc}")
        for v, exc in send_speeds(self._set_speed, ids, speeds, error):
            self.errors.append(f"t = {now:.2f} s: setSpeed({v}): {exc}")
        if self.sumo_headway:
            for v, h in headways:
                try:
                    vehicle.setTau(v, h)
                except error as exc:
                    self.errors.append(f"t = {now:.2f} s: setTau({v}): {exc}")
        for v in release:
            try:
                self._hand_back(v)
            except error as exc:
                self.errors.append(f"t = {now:.2f} s: release({v}): {exc}")
            commanded.discard(v)
        if caps is not None:
            self._cap_free(caps, now)
        if self.colour_by_mode:
            for v, mode in modes:
                try:
                    vehicle.setColor(v, MODE_COLOURS[mode])
                except error as exc:
                    self.errors.append(f"t = {now:.2f} s: setColor({v}): {exc}")
            self._show_parameters(now)
        for c in sim.getCollisions():
            if c.collider in self.session or c.victim in self.session:
                self.collisions.append(
                    {"time_s": now, "collider": c.collider, "victim": c.victim, "type": c.type}
                )
        self._times.append(now)
        self.steps += 1
        self.step_wall_s += time.perf_counter() - wall0
        return True

    @property
    def handover_steps(self) -> dict[str, int]:
        """Vehicle-steps handed to SUMO so far, by mode ("junction", "stop", "lane_end")."""
        return self.session.handover_steps

    def _next_edge(self, vehicle_id: str) -> str | None:
        """The edge after the current one on a controlled vehicle's route (None at its last
        edge), for the core's lane-end hand-over: a vehicle within reach of the end of a lane
        that does not lead to it is handed to SUMO, which changes its lane or stops it there."""
        route, at = (
            self.traci.vehicle.getRoute(vehicle_id),
            self.traci.vehicle.getRouteIndex(vehicle_id),
        )
        return route[at + 1] if 0 <= at < len(route) - 1 else None

    def _reach(self, speed: float, decel: float) -> float:
        """How far ahead of a vehicle at ``speed`` (m/s, its vType's ``decel``) a stop hands it
        to SUMO, m: the core's v²/(2b) + 2·v·dt + :data:`HANDOVER_MARGIN_M`."""
        return _core.handover_reach(speed, decel, self.dt)

    def _check_stops(self) -> None:
        """Asks the next 1/:data:`STOP_CHECK_STEPS` of the controlled vehicles whether their
        route has a stop ahead (one added by the user's loop since the last time)."""
        order = self._stop_check
        if self._stop_check_at >= len(order):
            # A round done: the vehicles no longer controlled leave the rotation.
            order[:] = [v for v in order if v in self._decel]
            self._stop_check_at = 0
        if not order:
            return
        count = -(-len(order) // STOP_CHECK_STEPS)
        get_stops = self.traci.vehicle.getStops
        start = self._stop_check_at
        for v in order[start : start + count]:
            if v not in self._decel:
                continue
            try:
                if get_stops(v, 1):
                    self._with_stops.add(v)
            except self.traci.TraCIException:
                continue  # gone mid-step
        self._stop_check_at = start + count

    def _at_stops(self, results: Mapping[str, Mapping[int, Any]]) -> set[str]:
        """The controlled vehicles SUMO drives this step because of a stop of their route: those
        within v²/(2b) + 2·v·dt + :data:`HANDOVER_MARGIN_M` of their next stop's end (along
        their route) or standing at it. A vehicle with no stop left is dropped from the set."""
        vehicle = self.traci.vehicle
        out: set[str] = set()
        for v in list(self._with_stops):
            try:
                stops = vehicle.getStops(v, 1)
                if not stops:
                    self._with_stops.discard(v)
                    continue
                if vehicle.isStopped(v):
                    out.add(v)
                    continue
                stop = stops[0]
                edge, index = stop.lane.rsplit("_", 1)
                distance = vehicle.getDrivingDistance(v, edge, stop.endPos, int(index))
            except self.traci.TraCIException:
                continue  # gone mid-step: among the missing of this step
            speed = results.get(v, {}).get(self.tc.VAR_SPEED)
            if speed is not None and 0.0 <= distance <= self._reach(speed, self._decel[v]):
                out.add(v)
        return out

    def _merging(self) -> dict[str, float]:
        """``{controlled vehicle: speed cap, m/s}`` for this step (``yield_to_merging``): the
        zipper (:func:`safegap._core.zipper_caps`) on every merge lane and the lane its
        vehicles change to, with lane positions on the edge that holds both (they share it by
        construction: a merge lane is a lane of an edge whose other lanes go on). Keeps each
        merging vehicle's yielder for the next step (it goes on yielding while it is behind)."""
        on_lane = self.traci.lane.getLastStepVehicleIDs
        session = self.session
        caps: dict[str, float] = {}
        holding: set[str] = set()
        for lane, target in self._merge_lanes:
            kept = self._yielding.pop(lane, {})
            ramp = on_lane(lane)
            ramp_rows = [self._merge_row(v) for v in ramp]
            self._hold_lane_changes(lane, ramp, ramp_rows, holding)
            if not ramp:
                continue
            main = on_lane(target)
            index = {m: k for k, m in enumerate(main)}
            ramp_caps, main_caps, yielders = _core.zipper_caps(
                ramp_rows,
                [self._merge_row(v) for v in main],
                [index.get(kept.get(r, "")) for r in ramp],
                self.dt,
            )
            pairs: dict[str, str] = {}
            for r, cap, y in zip(ramp, ramp_caps, yielders, strict=True):
                if y is not None:
                    pairs[r] = main[y]
                if cap < math.inf and r in session:
                    caps[r] = min(cap, caps.get(r, math.inf))
            for m, cap in zip(main, main_caps, strict=True):
                if cap < math.inf and m in session:
                    caps[m] = min(cap, caps.get(m, math.inf))
                    self.yields += 1
            self._yielding[lane] = pairs
        self._release_lane_changes(holding)
        return caps

    def _hold_lane_changes(
        self,
        lane: str,
        ramp: Sequence[str],
        rows: Sequence[tuple[float, ...]],
        holding: set[str],
    ) -> None:
        """No lane change for a controlled vehicle whose rear is not yet on merge lane
        ``lane``: SUMO moves a vehicle that changes lanes there to the target lane but leaves
        its rear on the junction lane it came through, where the next vehicle, whose leader
        SUMO no longer reports, runs into it (measured on ``merge``: two such contacts in 75
        runs). Held: the vehicles on the lane (``ramp``, their ``rows``) whose front position
        is below their length, and those about to enter it (SUMO changes lanes in the step it
        moves them): on the junction lane into it, or on a lane leading into it within a step
        of its end (distance ≤ v·dt + the junction lane's length). Lane-change mode
        :data:`KEEP_LANE_MODE` until then; the vehicles held are added to ``holding``
        (:meth:`_release_lane_changes` gives the others their own mode back)."""
        vehicle = self.traci.vehicle
        on_lane = self.traci.lane.getLastStepVehicleIDs
        session = self.session
        near = [v for v, row in zip(ramp, rows, strict=True) if row[0] < row[2]]
        for feeder, length, via, via_length in self._merge_feeders.get(lane, ()):
            if via:
                near.extend(on_lane(via))
            near.extend(
                v
                for v in on_lane(feeder)
                if v in session
                and length - vehicle.getLanePosition(v)
                <= vehicle.getSpeed(v) * self.dt + via_length
            )
        for v in near:
            if v not in session:
                continue
            holding.add(v)
            if v not in self._lc_held:
                self._lc_held[v] = vehicle.getLaneChangeMode(v)
                vehicle.setLaneChangeMode(v, KEEP_LANE_MODE)

    def _release_lane_changes(self, holding: set[str]) -> None:
        """Gives every vehicle held before and not in ``holding`` its own lane-change mode."""
        for v in [v for v in self._lc_held if v not in holding]:
            own = self._lc_held.pop(v)
            if v in self.session:
                # Still controlled but maybe gone mid-step: nothing to give back then.
                with contextlib.suppress(self.traci.TraCIException):
                    self.traci.vehicle.setLaneChangeMode(v, own)

    def _merge_row(self, v: str) -> tuple[float, float, float, float, float, float]:
        """(front position, speed, length, minGap, tau, decel) of vehicle ``v`` for the zipper,
        asked each step (``sumo_headway``, ``setType`` or the user's loop may change any)."""
        vehicle = self.traci.vehicle
        return (
            vehicle.getLanePosition(v),
            vehicle.getSpeed(v),
            vehicle.getLength(v),
            vehicle.getMinGap(v),
            vehicle.getTau(v),
            vehicle.getDecel(v),
        )

    def _cap_free(self, caps: dict[str, float], now: float) -> None:
        """The zipper's caps of controlled vehicles that SUMO drives this step (free: no leader
        within range): SUMO's own speed (``getSpeedWithoutTraCI``, its safety included) capped
        with ``setSpeed``; a vehicle capped last step and no longer is given back (``setSpeed``
        −1). Vehicles the core commands have their caps in their command already."""
        vehicle = self.traci.vehicle
        error = self.traci.TraCIException
        capped: set[str] = set()
        for v, cap in caps.items():
            if v in self._commanded:
                continue
            try:
                if cap < vehicle.getSpeedWithoutTraCI(v):
                    vehicle.setSpeed(v, cap)
                    capped.add(v)
            except error as exc:
                self.errors.append(f"t = {now:.2f} s: merge cap of {v}: {exc}")
        for v in self._capped_free - capped:
            if v in self._commanded or v not in self.session:
                continue
            try:
                vehicle.setSpeed(v, -1)
            except error as exc:
                self.errors.append(f"t = {now:.2f} s: merge cap of {v}: {exc}")
        self._capped_free = capped

    def _forget(self, v: str) -> None:
        """Drops what the listener keeps about vehicle ``v`` (it is no longer controlled)."""
        self._commanded.discard(v)
        self._capped_free.discard(v)
        self._lc_held.pop(v, None)
        self._own_speed_mode.pop(v, None)
        self._own_tau.pop(v, None)
        self._shown.pop(v, None)
        self._decel.pop(v, None)
        self._with_stops.discard(v)

    def _show_parameters(self, now: float) -> None:
        """Sets :data:`GUI_PARAMETERS` on every vehicle controlled in the last step (from the
        record; nothing without one): S and D as numbers with 3 decimals, "" where free. Only
        values that changed since the last step are sent (one TraCI call each)."""
        vehicle = self.traci.vehicle
        names = _core.TrafficSession.MODES
        for v, s, d, mode in zip(*self.session.last_step(), strict=True):
            values = ("" if s != s else f"{s:.3f}", "" if d != d else f"{d:.3f}", names[mode])
            before = self._shown.get(v, ("\0", "\0", "\0"))
            try:
                for key, value, old in zip(GUI_PARAMETERS, values, before, strict=True):
                    if value != old:
                        vehicle.setParameter(v, key, value)
                self._shown[v] = values
            except self.traci.TraCIException as exc:
                self.errors.append(f"t = {now:.2f} s: setParameter({v}): {exc}")

    def _register(self, ids: Iterable[str]) -> None:
        """Subscribes newly departed vehicles: the controlled ones to their state (and, over
        TraCI, their leader); over TraCI every other one to its speed (the sensed speed of a
        leader; libsumo asks for leaders and speeds when needed)."""
        vehicle = self.traci.vehicle
        tc = self.tc
        for v in ids:
            vtype = vehicle.getTypeID(v)
            chosen = vtype in self.vtypes or (self.select is not None and self.select(v, vtype))
            if not chosen:
                if self._speed_of is None:
                    vehicle.subscribe(v, (tc.VAR_SPEED,))
                continue
            vehicle.subscribe(v, self._subscribed)
            if self._leader_of is None:
                vehicle.subscribeLeader(v, self.sensor_range_m)
            decel = vehicle.getDecel(v)
            self.session.add(v, vehicle.getLength(v), vehicle.getMinGap(v), decel)
            self._decel[v] = decel
            self._stop_check.append(v)
            if vehicle.getStops(v, 1):
                self._with_stops.add(v)
            self._own_speed_mode[v] = vehicle.getSpeedMode(v)
            if self.sumo_headway:
                self._own_tau[v] = vehicle.getTau(v)
            if self.keep_lane:
                vehicle.setLaneChangeMode(v, KEEP_LANE_MODE)
            self.controlled_ids.add(v)

    def remove_vehicle(self, vehicle_id: str) -> None:
        """Removes a vehicle from the simulation, ending its control first. With libsumo use
        this rather than ``vehicle.remove``: libsumo 1.28 raises in the next
        ``simulationStep()`` for a removed vehicle that has any subscription (TraCI only logs
        it), and controlled vehicles are subscribed."""
        vehicle = self.traci.vehicle
        if self.session.remove(vehicle_id):
            self._forget(vehicle_id)
            self.vanished.append(vehicle_id)
        vehicle.unsubscribe(vehicle_id)
        vehicle.remove(vehicle_id)

    def release_all(self) -> None:
        """Hands every controlled vehicle back to SUMO (its own speed mode and, with
        ``sumo_headway``, its own tau; no speed set)."""
        for v in list(self._commanded):
            with contextlib.suppress(self.traci.TraCIException):
                self._hand_back(v)
        self._commanded.clear()

    def _hand_back(self, v: str) -> None:
        """Gives vehicle ``v`` back to SUMO: no speed set, its own speed mode and (when
        ``sumo_headway`` set it) its own tau."""
        vehicle = self.traci.vehicle
        vehicle.setSpeed(v, -1)
        vehicle.setSpeedMode(v, self._own_speed_mode.get(v, 31))
        if v in self._own_tau:
            vehicle.setTau(v, self._own_tau[v])

    # -- the result -----------------------------------------------------------------------------
    def table(self) -> pd.DataFrame:
        """The per-step table: one row per controlled vehicle and step (:data:`PLUGIN_COLUMNS`)."""
        from safegap import metrics

        rec = self.session.record()
        times = np.asarray(rec["time_s"])
        cols: dict[str, Any] = {
            "step": np.rint((times - (self._times[0] if self._times else 0.0)) / self.dt).astype(
                np.int64
            ),
            "vehicle": pd.Categorical(rec["vehicle"]),
            "predecessor": pd.Categorical(rec["predecessor"]),
            "mode": pd.Categorical.from_codes(
                np.asarray(rec["mode"], dtype=np.int8), categories=list(_core.TrafficSession.MODES)
            ),
        }
        for name in PLUGIN_COLUMNS:
            if name not in cols and name in rec:
                cols[name] = np.asarray(rec[name])
        cols["speed_change"] = np.abs(cols["acceleration"]) > metrics.SPEED_CHANGE_THRESHOLD_MPS2
        return pd.DataFrame(cols)[list(PLUGIN_COLUMNS)]

    def summary(self, table: pd.DataFrame | None = None) -> dict[str, Any]:
        """What the control did: vehicles, platoons, modes, contact, guard interventions."""
        t = self.table() if table is None else table
        commanded = t[t["mode"].isin(COMMANDED_MODES)]
        hours = len(commanded) * self.dt / 3600.0
        shares = t["mode"].value_counts(normalize=True) if len(t) else pd.Series(dtype=float)
        gaps = commanded["gap"].to_numpy(dtype=float)
        return {
            "controller": self.controller_name,
            "seed": self.seed,
            "steps": self.steps,
            "simulated_s": self.steps * self.dt,
            "controlled_vehicles": len(self.controlled_ids),
            "platoons": int(t["platoon"].nunique()) if len(t) else 0,
            "formations": int(self.session.formations),
            "delay_pools": int(self.session.delay_pools),
            "mode_share": {str(k): float(v) for k, v in shares.items()},
            "collisions": len({(c["collider"], c["victim"]) for c in self.collisions}),
            "collision_steps": len(self.collisions),
            "collision_events": self.collisions[:100],
            "min_gap_m": float(np.nanmin(gaps)) if np.isfinite(gaps).any() else math.nan,
            "guard_interventions_per_vehicle_hour": (
                float(commanded["guard_active"].sum()) / hours if hours > 0 else math.nan
            ),
            "teleports": self.teleports,
            "vanished": self.vanished,
            "errors": self.errors[:100],
            "error_count": len(self.errors),
            "uncontrolled_platoon_steps": int(self.session.failures[0]),
            "last_control_failure": self.session.failures[1],
            "plugin_step_wall_s": self.step_wall_s / max(self.steps, 1),
            "merge_lanes": [lane for lane, _ in self._merge_lanes],
            "merge_yield_steps": self.yields,
            "junction_lanes": len(self._junction_approach),
            "lane_end_lanes": len(self._lane_ends),
            "handover_steps": dict(self.handover_steps),
        }

    def result(self) -> Any:
        """The run so far as a :class:`safegap.sumo.RunResult` (table, summary, config)."""
        from safegap.sumo.runner import RunResult

        table = self.table()
        return RunResult(
            table,
            self.summary(table),
            self.scenario,
            self.controller_name,
            self.seed,
            {"plugin": self.config},
        )


def lane_ends(traci_module: Any) -> dict[str, tuple[float, frozenset[str]]]:
    """The lanes of the loaded network on which a vehicle can be on the wrong lane for its
    route, ``{lane: (length, the edges it leads to)}``: a normal lane that does not lead to
    every edge some lane of its edge leads to (a lane that ends while its neighbours go on, a
    lane before a diverge that leads to one branch only). Empty where every lane of an edge
    leads everywhere its edge does (the bundled scenarios, except their merge lanes)."""
    lane_api = traci_module.lane
    leads: dict[str, frozenset[str]] = {}
    for lane in lane_api.getIDList():
        if lane.startswith(":") or set(lane_api.getAllowed(lane)) == {"pedestrian"}:
            continue
        # Walking areas and crossings (internal) are no edge a route goes to.
        leads[lane] = frozenset(
            link[0].rsplit("_", 1)[0]
            for link in lane_api.getLinks(lane)
            if not link[0].startswith(":")
        )
    by_edge: dict[str, set[str]] = {}
    for lane, edges in leads.items():
        by_edge.setdefault(lane.rsplit("_", 1)[0], set()).update(edges)
    return {
        lane: (lane_api.getLength(lane), edges)
        for lane, edges in leads.items()
        if edges < by_edge[lane.rsplit("_", 1)[0]]
    }


#: How far back from a controlled junction's stop line lanes are watched, m: the reach of a
#: vehicle at 36 m/s braking at 3 m/s² (216 m) with the room of the core's hand-over reach.
STOP_LINE_LOOKBACK_M = 250.0


def stop_line_distances(
    traci_module: Any, approach: Mapping[str, float]
) -> dict[str, tuple[float, float]]:
    """``{lane: (its length, the distance from its end to the stop line ahead)}`` for the lanes
    into controlled junctions (``approach``: ``{lane: length}``, distance 0) and, walking back
    along the links, for every lane within :data:`STOP_LINE_LOOKBACK_M` of such a stop line
    (a lane before a short lane into one: an OSM network splits its edges at every node), the
    shortest distance if several lead there. A vehicle on one of them may have its stop line
    nearer than its braking distance although its own lane leads into no controlled
    junction."""
    lane_api = traci_module.lane
    into: dict[str, list[tuple[str, float]]] = {}
    for lane in lane_api.getIDList():
        if lane.startswith(":"):
            continue
        for link in lane_api.getLinks(lane):
            to, via = link[0], link[4]
            if to.startswith(":"):
                continue
            through = lane_api.getLength(via) if via else 0.0
            into.setdefault(to, []).append((lane, through))
    out = {lane: (length, 0.0) for lane, length in approach.items()}
    todo = list(approach)
    while todo:
        lane = todo.pop()
        length, beyond = out[lane]
        ahead = length + beyond
        for before, through in into.get(lane, ()):
            distance = through + ahead
            if distance >= STOP_LINE_LOOKBACK_M:
                continue
            if before not in out or distance < out[before][1]:
                out[before] = (lane_api.getLength(before), distance)
                todo.append(before)
    return out


def junction_lanes(traci_module: Any) -> tuple[dict[str, float], set[str]]:
    """The lanes into the loaded network's controlled junctions, ``{lane: length}``, and those
    junctions' internal lanes: a lane leads into a controlled junction when a traffic light
    controls it, one of its links has a state of :data:`YIELD_LINK_STATES` (its vehicles may
    have to stop or yield there), or one of its links crosses a pedestrian crossing (a major
    link too: pedestrians on a zebra crossing have the right of way). Internal lanes: every
    junction lane reached from such a lane before the next normal lane. Both empty on a network
    without (a freeway, the bundled scenarios): nothing is asked per step then."""
    lane_api = traci_module.lane
    signalled: set[str] = set()
    for tls in traci_module.trafficlight.getIDList():
        signalled.update(traci_module.trafficlight.getControlledLanes(tls))

    def walkway(lane: str) -> bool:
        return set(lane_api.getAllowed(lane)) == {"pedestrian"}

    def crosses_a_walkway(links: Sequence[Any]) -> bool:
        return any(
            walkway(foe) for link in links if link[4] for foe in lane_api.getInternalFoes(link[4])
        )

    approach: dict[str, float] = {}
    inside: set[str] = set()
    for lane in lane_api.getIDList():
        if lane.startswith(":") or walkway(lane):
            continue
        links = lane_api.getLinks(lane)
        controlled = (
            lane in signalled
            or any(link[5] in YIELD_LINK_STATES for link in links)
            or crosses_a_walkway(links)
        )
        if not controlled:
            continue
        approach[lane] = lane_api.getLength(lane)
        todo = [x for link in links for x in (link[4], link[0]) if x.startswith(":")]
        while todo:
            internal = todo.pop()
            if internal in inside:
                continue
            inside.add(internal)
            todo.extend(
                x
                for link in lane_api.getLinks(internal)
                for x in (link[4], link[0])
                if x.startswith(":")
            )
    return approach, inside


def merge_lanes(traci_module: Any) -> list[tuple[str, str]]:
    """The merge lanes of the loaded network, each with the lane its vehicles change to: a
    merge lane is a lane with no successor on an edge (not internal) some of whose other lanes
    have one, such as an on-ramp's acceleration lane; its vehicles change towards the nearest
    lane that goes on, first to the neighbouring lane on that side (the target)."""
    edge, lane = traci_module.edge, traci_module.lane
    out = []
    for e in edge.getIDList():
        if e.startswith(":"):
            continue
        lanes = [f"{e}_{i}" for i in range(edge.getLaneNumber(e))]
        going_on = [i for i, ln in enumerate(lanes) if lane.getLinks(ln)]
        if not going_on:
            continue
        for i, ln in enumerate(lanes):
            if i not in going_on:
                nearest = min(going_on, key=lambda j, i=i: abs(j - i))
                out.append((ln, lanes[i + 1 if nearest > i else i - 1]))
    return out


def merge_feeders(
    traci_module: Any, merge: Sequence[str]
) -> dict[str, list[tuple[str, float, str, float]]]:
    """For each lane of ``merge``, (lane, its length, the junction lane between, its length) of
    every lane (not internal) with a link into it; the junction lane is "" when there is none."""
    lane = traci_module.lane
    wanted = set(merge)
    out: dict[str, list[tuple[str, float, str, float]]] = {m: [] for m in merge}
    if not wanted:
        return out
    for ln in lane.getIDList():
        if ln.startswith(":"):
            continue
        for link in lane.getLinks(ln):
            to, via = link[0], link[4]
            if to in wanted:
                out[to].append((ln, lane.getLength(ln), via, lane.getLength(via) if via else 0.0))
    return out


def send_speeds(
    set_speed: Callable[[str, float], Any],
    ids: list[str],
    speeds: list[float],
    error: type[Exception],
) -> list[tuple[str, Exception]]:
    """Calls ``set_speed(id, speed)`` for every pair, in order, and returns the ``(id,
    exception)`` of those that raised ``error`` (the others are all sent). One ``map`` at C
    speed, no Python loop per vehicle; after a failure every pair again, one by one (setting a
    speed twice is setting it once), to know which failed."""
    try:
        deque(map(set_speed, ids, speeds), maxlen=0)
        return []
    except error:
        pass
    failed = []
    for v, speed in zip(ids, speeds, strict=True):
        try:
            set_speed(v, speed)
        except error as exc:
            failed.append((v, exc))
    return failed


#: SUMO's other spellings of the options :func:`sumo_command` sets (SUMO refuses an option set
#: twice under any of its names).
SUMO_SYNONYMS = {
    "--srand": "--seed",
    "--no-duration-log": "--duration-log.disable",
    "-S": "--start",
    "-Q": "--quit-on-end",
}


def sumo_command(
    sumocfg: str | Path, *, gui: bool = False, seed: int = 0, extra: Iterable[str] = ()
) -> list[str]:
    """The SUMO command line of :func:`attach`: contact-only collisions (gap ≤ 0), inside
    junctions too, counted and kept (``warn``), and with ``gui`` a sumo-gui that starts and
    closes by itself. ``extra`` is appended; an option of these defaults that ``extra`` also
    gives is left to ``extra`` (SUMO refuses an option set twice)."""
    extra = [str(a) for a in extra]
    given = {a.split("=", 1)[0] for a in extra if a.startswith("-")}
    given |= {SUMO_SYNONYMS[a] for a in given if a in SUMO_SYNONYMS}
    defaults = [
        ("--seed", str(seed)),
        ("--collision.action", "warn"),
        ("--collision.mingap-factor", "0"),
        # Contact inside junctions too (SUMO checks only lanes by default).
        ("--collision.check-junctions", "true"),
        ("--no-step-log", "true"),
        ("--duration-log.disable", "true"),
    ]
    cmd = ["sumo-gui" if gui else "sumo", "-c", str(sumocfg)]
    for option, value in defaults:
        if option not in given:
            cmd += [option, value]
    if gui:
        cmd += [o for o in ("--start", "--quit-on-end") if o not in given]
    return cmd + extra


def attach(
    sumocfg: str | Path,
    *,
    gui: bool = False,
    duration_s: float | None = None,
    seed: int = 0,
    sumo_args: Iterable[str] = (),
    **control: Any,
) -> Any:
    """Runs ``sumocfg`` to its end (or for ``duration_s`` simulated seconds) with a
    :class:`PlatoonControl` (``control`` its keyword arguments) and returns its result.
    libsumo without ``gui``; TraCI with sumo-gui (colours by mode) with it."""
    path = Path(sumocfg)
    if not path.is_file():
        raise InvalidParameterError(
            f"sumocfg = {str(sumocfg)!r}: no such file", "sumocfg", str(sumocfg), "a .sumocfg file"
        )
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise InvalidParameterError(
            f"duration_s = {duration_s!r} is invalid: expected a number > 0",
            "duration_s",
            repr(duration_s),
            "a number > 0",
        )
    if gui:
        import traci as sumo_api

        control.setdefault("colour_by_mode", True)
    else:
        import libsumo as sumo_api
    sumo_api.start(sumo_command(path, gui=gui, seed=seed, extra=sumo_args))
    listener_id = None
    try:
        listener = PlatoonControl(sumo_api, seed=seed, **control)
        listener_id = sumo_api.addStepListener(listener)
        end = math.inf if duration_s is None else sumo_api.simulation.getTime() + duration_s
        while (
            sumo_api.simulation.getMinExpectedNumber() > 0
            and sumo_api.simulation.getTime() < end - 1e-9
        ):
            sumo_api.simulationStep()
        result = listener.result()
        result.config["command"] = sumo_command(path, gui=gui, seed=seed, extra=sumo_args)
        result.config["sumocfg"] = str(path.resolve())
        return result
    finally:
        if listener_id is not None:
            # libsumo keeps step listeners across sessions: a second attach() in this process
            # would otherwise call this one too.
            sumo_api.removeStepListener(listener_id)
        sumo_api.close()
