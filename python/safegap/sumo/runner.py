"""The SUMO driver: one libsumo session per run, platoon speeds overridden by a Rust controller.

:class:`PlatoonRun` owns one libsumo session (libsumo allows one simulation per process). Each
step it reads the platoon's states by subscription and hands them to the Rust core's
:class:`safegap._core.PlatoonSession`, which records the step, draws the message delays, makes
the one controller call for the whole platoon and returns the speed commands that changed; the
runner applies them with ``vehicle.setSpeed`` (which stays in force until replaced) under speed
mode 32 (SUMO's safety checks off: the controller owns safety, and collisions are detected and
counted, never hidden).

SUMO's own peers (``sumo-cacc``, ``plexe-ploeg``) drive themselves through their vType's
car-following model; the runner then only sets the leader's speed profile.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import libsumo
import numpy as np
import pandas as pd

from safegap import _core, metrics
from safegap._io import atomic_write, jsonable
from safegap.conditions import ConditionSource
from safegap.errors import check_seed
from safegap.registry import controller_spec
from safegap.scenario import Scenario, ScenarioError, load_scenario
from safegap.sumo import peers
from safegap.sumo.clock import state_time
from safegap.sumo.controllers import make_controller
from safegap.sumo.delays import DelayPools

__all__ = ["COLUMNS", "PlatoonRun", "RunResult"]

tc = libsumo.constants

#: SUMO variables subscribed for every platoon vehicle.
SUBSCRIBED = (
    tc.VAR_LANEPOSITION,
    tc.VAR_SPEED,
    tc.VAR_ACCELERATION,
    tc.VAR_FUELCONSUMPTION,
)

#: The session record's columns: one value per vehicle and step, and one per step.
_VEHICLE_COLUMNS, _STEP_COLUMNS = _core.PlatoonSession.RECORD_COLUMNS

#: Columns of the per-step table, in order: the keys of a row, the record's columns, and the
#: flag derived from them.
COLUMNS = ("step", "time_s", "vehicle", "index", *_VEHICLE_COLUMNS, *_STEP_COLUMNS, "speed_change")


@dataclass
class RunResult:
    """A finished (or cleanly ended) run: the per-step table, the summary and the config."""

    table: pd.DataFrame
    summary: dict[str, Any]
    scenario: Scenario
    controller: str
    seed: int
    config: dict[str, Any] = field(default_factory=dict)

    def write(self, out_dir: str | Path, stem: str = "run") -> dict[str, Path]:
        """Writes ``<stem>.parquet``, ``<stem>.summary.json`` and ``<stem>.scenario.json``
        atomically (each file appears complete or not at all); returns their paths."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {
            "table": out / f"{stem}.parquet",
            "summary": out / f"{stem}.summary.json",
            "scenario": out / f"{stem}.scenario.json",
        }
        atomic_write(paths["table"], lambda p: self.table.to_parquet(p, index=False))
        atomic_write(paths["scenario"], lambda p: p.write_text(json.dumps(self.config, indent=2)))
        atomic_write(
            paths["summary"],
            lambda p: p.write_text(json.dumps(jsonable(self.summary), indent=2)),
        )
        return paths


def _vtype_lengths(routes: Path, vtypes: set[str]) -> dict[str, float]:
    """Lengths of ``vtypes`` as the route file defines them: the one source of the platoon's
    vehicle lengths (its insertion positions, its gaps and its capacity figures). Each platoon
    vType must set ``length`` (SUMO's default depends on the vClass, so it is not guessed)."""
    import xml.etree.ElementTree as ET

    found = {el.get("id"): el.get("length") for el in ET.parse(routes).getroot().iter("vType")}
    missing = sorted(vtypes - set(found))
    if missing:
        raise ScenarioError(str(routes), "vType", f"vType(s) {missing} are not defined")
    unset = sorted(vt for vt in vtypes if found[vt] is None)
    if unset:
        raise ScenarioError(
            str(routes), "vType", f"vType(s) {unset} must set length (the platoon is placed by it)"
        )
    return {vt: float(found[vt]) for vt in vtypes}


class PlatoonRun:
    """One SUMO run of a scenario under one controller.

    ``scenario`` is a bundled scenario name, a folder path, or a loaded :class:`Scenario`;
    ``overrides`` maps dotted ``scenario.toml`` keys to values and is validated like the file.
    ``sumo_args`` are appended to SUMO's command line (e.g. ``["--fcd-output", "fcd.xml"]``).
    Use it as a context manager (or call :meth:`close`, which is idempotent)::

        with PlatoonRun("straight", controller="idc", overrides={"duration_s": 30}) as run:
            result = run.run()
    """

    _active: PlatoonRun | None = None

    def __init__(
        self,
        scenario: str | Path | Scenario,
        *,
        controller: str = "idc",
        seed: int = 0,
        overrides: Mapping[str, Any] | None = None,
        gui: bool = False,
        sumo_args: Sequence[str] = (),
    ) -> None:
        if isinstance(scenario, Scenario):
            if overrides:
                scenario = load_scenario(scenario.folder, {**_flat(scenario.raw), **overrides})
            self.scenario = scenario
        else:
            self.scenario = load_scenario(scenario, overrides)
        self.spec = controller_spec(controller)
        self.controller_name = controller
        self.seed = check_seed(seed)
        self.gui = gui
        self.sumo_args = [str(a) for a in sumo_args]
        self._open = False
        # The generated platoon route file lives as long as this object.
        tmp = tempfile.mkdtemp(prefix="safegap-run-")
        self._cleanup = weakref.finalize(self, shutil.rmtree, tmp, True)
        self._platoon_routes = self._write_platoon_routes(Path(tmp))

    # -- session -------------------------------------------------------------------------------
    def command(self) -> list[str]:
        """The explicit SUMO command line of this run."""
        sc = self.scenario
        return [
            "sumo-gui" if self.gui else "sumo",
            "-c",
            str(sc.sumocfg_path),
            "--route-files",
            f"{sc.routes_path},{self._platoon_routes}",
            "--seed",
            str(self.seed),
            "--step-length",
            repr(sc.step_length_s),
            "--collision.action",
            "warn",
            # A collision is contact (gap <= 0), not a gap below the vType's minGap.
            "--collision.mingap-factor",
            "0",
            "--collision.check-junctions",
            "true",
            "--no-step-log",
            "true",
            "--duration-log.disable",
            "true",
            *self.sumo_args,
        ]

    def __enter__(self) -> PlatoonRun:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        """Starts the libsumo session (one per process)."""
        if self._open:
            return
        if PlatoonRun._active is not None:
            raise RuntimeError("libsumo runs one simulation per process; close the other run first")
        libsumo.start(self.command())
        PlatoonRun._active = self
        self._open = True

    def close(self) -> None:
        """Ends the libsumo session; safe to call more than once."""
        if not self._open:
            return
        try:
            libsumo.close()
        finally:
            self._open = False
            PlatoonRun._active = None

    # -- the loop ------------------------------------------------------------------------------
    def run(self, *, progress: Callable[[int, int], None] | None = None) -> RunResult:
        """Runs the scenario to its duration (or to a clean early end) and returns the result.

        ``progress(step, total)`` is called every step when given.
        """
        opened_here = not self._open
        self.open()
        try:
            return self._loop(progress)
        finally:
            if opened_here:
                self.close()

    def run_bare(self) -> dict[str, Any]:
        """The baseline of ``safegap bench``: the same session, vehicles and steps, no control.

        The platoon is inserted exactly as in :meth:`run` (same route files, positions, speeds
        and vTypes) and subscribed to the same variables, but nothing else happens: no speed
        mode, no ``setSpeed``, no controller, no recording. Each step is one
        ``simulationStep()`` plus one ``getAllSubscriptionResults()`` (the least a coupled
        driver must do to see the platoon), so every vehicle, the leader included, drives under
        its vType's own car-following model (Krauss for the bundled ``platoon`` vType). Returns
        ``steps``, ``wall_time_s`` (session start excluded, as in :meth:`run`'s
        ``wall_time_s``), ``step_time_s`` (mean wall time of one step of the loop) and
        ``vehicles_at_end`` (how many platoon vehicles were still in the network after the last
        step).
        """
        sc = self.scenario
        ids = list(sc.platoon.vehicles)
        total = round(sc.duration_s / sc.step_length_s)
        opened_here = not self._open
        self.open()
        try:
            wall0 = time.perf_counter()
            libsumo.simulationStep()  # departures at t = 0, as in run()
            for v in ids:
                libsumo.vehicle.subscribe(v, SUBSCRIBED)
            results: Mapping[str, Any] = {}
            loop0 = time.perf_counter()
            for _ in range(total):
                results = libsumo.vehicle.getAllSubscriptionResults()
                libsumo.simulationStep()
            end = time.perf_counter()
            wall = end - wall0
            present = len(set(ids) & set(libsumo.vehicle.getIDList()))
        finally:
            if opened_here:
                self.close()
        del results
        return {
            "steps": total,
            "wall_time_s": wall,
            "step_time_s": (end - loop0) / max(total, 1),
            "vehicles_at_end": present,
        }

    def _loop(self, progress: Callable[[int, int], None] | None) -> RunResult:
        sc = self.scenario
        ids = list(sc.platoon.vehicles)
        dt = sc.step_length_s
        total = round(sc.duration_s / dt)
        controlled = self.spec.decides == "safegap"
        controller = (
            make_controller(self.controller_name, sc, seed=self.seed) if controlled else None
        )
        reason = "completed"
        collisions: list[dict[str, Any]] = []
        teleports: list[str] = []
        steps_done = 0
        # SUMO's time of each step's state: the one clock of the controller, the events and
        # the table.
        times: list[float] = []
        wall0 = time.perf_counter()

        lengths = np.array([self._lengths[vt] for vt in self._vtypes()])
        libsumo.simulationStep()  # departures at t = 0
        present = set(libsumo.vehicle.getIDList())
        missing = [v for v in ids if v not in present]
        if missing:
            raise ScenarioError(
                str(sc.folder / "scenario.toml"),
                "platoon",
                f"vehicles {missing} could not be inserted at t = 0 (check route and positions)",
            )
        self._configure_vehicles(ids)
        session = self._session(ids, lengths, controller, state_time(libsumo, dt), total)

        # Per step: the subscription results go to the session whole (it reads them, records
        # the step and makes the one controller call); what remains here are the libsumo calls.
        get_results = libsumo.vehicle.getAllSubscriptionResults
        set_speed = libsumo.vehicle.setSpeed
        simulation_step = libsumo.simulationStep
        get_collisions = libsumo.simulation.getCollisions
        get_teleports = libsumo.simulation.getStartingTeleportIDList
        plexe = peers.is_plexe(self.spec)
        set_plexe_leader = peers.drive_leader
        try:
            for step in range(total):
                t = state_time(libsumo, dt)
                times.append(t)
                results = get_results()
                commands = session.step(results, t)
                if commands is None:
                    gone = [v for v in ids if v not in results]
                    reason = f"vehicle(s) {', '.join(gone)} left the simulation at t = {t:.2f} s"
                    break
                if plexe:
                    set_plexe_leader(
                        libsumo,
                        self.spec,
                        ids[0],
                        session.leader_command_mps,
                        session.leader_braking_mps2,
                        (),
                    )
                else:
                    # libsumo has no batch setter: one call per command that changed (a speed
                    # set stays in force until replaced, so resending it would change nothing).
                    for v, speed in commands:
                        set_speed(v, speed)
                simulation_step()
                steps_done = step + 1
                colliding = get_collisions()
                if colliding:
                    now = state_time(libsumo, dt)
                    collisions.extend(
                        {"time_s": now, "collider": c.collider, "victim": c.victim, "type": c.type}
                        for c in colliding
                    )
                teleports.extend(get_teleports())
                if progress is not None:
                    progress(step + 1, total)
        except libsumo.TraCIException as exc:
            reason = f"SUMO raised at t = {libsumo.simulation.getTime():.2f} s: {exc}"

        table = self._table(ids, session.record(), np.asarray(times[:steps_done]))
        band = (controller.k1, controller.k2) if isinstance(controller, _core.Idc) else None
        brakes = [e.time_s for e in sc.events if e.kind == "urgent_brake"]
        summary = metrics.summarise(
            table,
            band=band,
            brake_time_s=brakes[0] if brakes else None,
            length_m=float(np.mean(lengths)),
            settle_from_s=sc.duration_s / 2,
            standstill_m=self._standstill_m(controller),
        )
        summary.update(
            {
                "scenario": sc.name,
                "controller": self.controller_name,
                "seed": self.seed,
                "end_reason": reason,
                "completed": reason == "completed",
                # SUMO reports a collision every step the vehicles overlap: count pairs once.
                "collisions": len({(c["collider"], c["victim"]) for c in collisions}),
                "collision_steps": len(collisions),
                "collision_events": collisions[:100],
                "teleports": teleports,
                "wall_time_s": time.perf_counter() - wall0,
                "simulated_s": steps_done * dt,
                "vehicle_length_m": float(np.mean(lengths)),
            }
        )
        config = {
            "scenario": jsonable(dict(sc.raw)),
            "controller": self.controller_name,
            "seed": self.seed,
            "command": self.command(),
        }
        return RunResult(table, summary, sc, self.controller_name, self.seed, config)

    def _standstill_m(self, controller: Any) -> float:
        """The standstill margin s0 the time below it is measured against: IDC's own, else the
        s0 IDC would use in this scenario (its ``[controllers.idc]`` table, else the core's
        default), so every controller is measured against the same margin."""
        if isinstance(controller, _core.Idc):
            return float(controller.standstill_m)
        params = self.scenario.controller_params("idc")
        return float(params.get("standstill_m", _core.Idc.defaults()["standstill_m"]))

    def _vtypes(self) -> list[str]:
        """Each platoon vehicle's vType under this run's controller, leader first."""
        p = self.scenario.platoon
        return peers.vtypes(self.spec, p.vtype, len(p.vehicles))

    def _write_platoon_routes(self, folder: Path) -> Path:
        """Writes the platoon's vehicles (leader first, each ``initial_gap_m`` behind its
        predecessor, all at the initial speed) as a route file in ``folder``.

        SUMO's insertion checks are disabled for them (``insertionChecks="none"``): the scenario's
        initial gaps are set on purpose and the controller, not SUMO, owns safety.
        """
        sc = self.scenario
        p = sc.platoon
        vtypes = self._vtypes()
        lengths = self._lengths = _vtype_lengths(sc.routes_path, set(vtypes))
        front = p.leader_position_m
        lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<routes>"]
        for i, (v, vt) in enumerate(zip(p.vehicles, vtypes, strict=True)):
            if i > 0:
                front -= lengths[vtypes[i - 1]] + p.initial_gap_m
            if front < 0:
                raise ScenarioError(
                    str(sc.folder / "scenario.toml"),
                    "platoon.leader_position_m",
                    f"too small for {len(p.vehicles)} vehicles at {p.initial_gap_m} m gaps",
                )
            lines.append(
                f'    <vehicle id="{v}" type="{vt}" route="{p.route}" depart="0" '
                f'departLane="0" departPos="{front:.6f}" '
                f'departSpeed="{p.initial_speed_mps:.6f}" insertionChecks="none"/>'
            )
        lines.append("</routes>")
        path = folder / "platoon.rou.xml"
        path.write_text("\n".join(lines) + "\n")
        return path

    def _configure_vehicles(self, ids: list[str]) -> None:
        """Subscriptions, speed modes and the peers' own set-up."""
        for v in ids:
            libsumo.vehicle.subscribe(v, SUBSCRIBED)
        peers.configure(libsumo, self.spec, ids)

    def _session(
        self,
        ids: list[str],
        lengths: np.ndarray,
        controller: Any,
        first_time_s: float,
        total: int,
    ) -> _core.PlatoonSession:
        """The run's per-step session: conditions, delay pools, leader rule, controller, record.

        The delay pools are built here, before the loop, for the condition pieces the run's
        steps fall in (SUMO's times ``first_time_s + k dt``), in the order the steps meet them.
        """
        sc = self.scenario
        dt = sc.step_length_s
        source = ConditionSource(sc, seed=self.seed)
        pools: list[np.ndarray] | None = None
        piece_pools: list[int | None] | None = None
        com = sc.communication
        if controller is not None and com.delays != "none":
            # IDC's own p; for the other controllers the p IDC would plan with here (the
            # scenario's, else the core's default), so every controller meets the same pools.
            if isinstance(controller, _core.Idc):
                epsilon = controller.violation_probability
            else:
                epsilon = float(
                    sc.controller_params("idc").get(
                        "violation_probability", _core.Idc.defaults()["violation_probability"]
                    )
                )
            visited = source.pieces(first_time_s + dt * np.arange(total)).tolist()
            pools, piece_pools = DelayPools(sc, seed=self.seed, epsilon=epsilon).for_pieces(
                source.values, visited
            )
        return _core.PlatoonSession(
            vehicles=ids,
            variables=SUBSCRIBED,
            lengths=np.asarray(lengths, dtype=float),
            dt_s=dt,
            capacity_steps=total,
            leader_profile=list(sc.leader.profile),
            brake_events=[
                (e.time_s, e.decel_mps2, e.emergency_message)
                for e in sc.events
                if e.kind == "urgent_brake"
            ],
            condition_times=np.asarray(source.times, dtype=float),
            snr_db=np.asarray(source.values[:, 0], dtype=float),
            arrival_rate=np.asarray(source.values[:, 1], dtype=float),
            n_vehicles=source.n_vehicles,
            controller=controller,
            delay_pools=pools,
            piece_pools=piece_pools,
            seed=self.seed,
            loss=None
            if com.loss is None
            else (
                com.loss.p_good_to_bad,
                com.loss.p_bad_to_good,
                com.loss.loss_good,
                com.loss.loss_bad,
            ),
            outages=[
                (e.time_s, e.duration_s, None if e.vehicles is None else list(e.vehicles))
                for e in sc.events
                if e.kind == "outage"
            ],
            emergency_routing=com.routing(sc.network.kind),
        )

    def _table(
        self, ids: list[str], rec: Mapping[str, np.ndarray], times: np.ndarray
    ) -> pd.DataFrame:
        """The per-step table from the session's record (its first ``len(times)`` rows: a step
        whose SUMO step raised is recorded but not taken); ``times`` are SUMO's times of the
        recorded states."""
        steps = len(times)
        n = len(ids)
        step_idx = np.repeat(np.arange(steps), n)
        cols: dict[str, Any] = {
            "step": step_idx,
            "time_s": np.repeat(times, len(ids)),
            "vehicle": np.tile(np.array(ids, dtype=object), steps),
            "index": np.tile(np.arange(n), steps),
        }
        for name in _VEHICLE_COLUMNS:
            cols[name] = rec[name][:steps].reshape(-1)
        for name in _STEP_COLUMNS:
            cols[name] = np.repeat(rec[name][:steps], n)
        acc = cols["acceleration"]
        cols["speed_change"] = np.abs(acc) > metrics.SPEED_CHANGE_THRESHOLD_MPS2
        return pd.DataFrame(cols)[list(COLUMNS)]


def _flat(raw: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in raw.items():
        if isinstance(v, Mapping) and k not in ("params", "generator"):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out
