"""``safegap bench`` part for the SUMO plugin: per-step cost of :class:`PlatoonControl` on a
scenario with many controlled vehicles among other traffic, against the same scenario without
the plugin (DESIGN §17: a small fraction of SUMO's own step).

The scenario is generated in a temporary folder: a four-lane, three-edge highway long enough
for ``controlled`` cavs and ``humans`` human drivers inserted at t = 0 in a fixed shuffled
order, spread over the lanes at :data:`SPACING_M` per lane, all at 15 m/s. The spacing leaves
every follower its safe insertion gap (a cav, decel 2 m/s², behind a human needs ≈ 46 m at
15 m/s: at 45 m SUMO refused some insertions, and a refused insertion blocks the rest of its
edge, so only 1,114 of 2,000 got in). Steps are timed only after :data:`WARMUP_STEPS` steps and
only once every vehicle is in (checked, not assumed).
"""

from __future__ import annotations

import random
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from safegap.sumo.netgen import build_net, write_config

__all__ = ["LANES", "SPACING_M", "TARGET_PLUGIN_RATIO", "WARMUP_STEPS", "bench_plugin"]

#: Target of DESIGN §17 / issue 17: plugin step over bare step.
TARGET_PLUGIN_RATIO = 1.3

#: Lanes of the generated highway.
LANES = 4

#: Spacing of the inserted vehicles on each lane, m (room for SUMO's insertion at 15 m/s).
SPACING_M = 70.0

#: Steps run before the timing starts (insertion, first pools and bounds, chains settling).
WARMUP_STEPS = 50


def _scenario(folder: Path, controlled: int, humans: int) -> Path:

    total = controlled + humans
    per_lane = -(-total // LANES)
    length = per_lane * SPACING_M + 4000.0
    third = length / 3
    build_net(
        folder,
        "b",
        nodes={f"n{k}": (k * third, 0.0) for k in range(4)},
        edges=[(f"e{k}", f"n{k}", f"n{k + 1}", LANES, 30.0) for k in range(3)],
    )
    rows = []
    # Cavs and humans mixed in a fixed pseudo-random order (platoons of a few cavs each).
    kinds = ["cav"] * controlled + ["human"] * humans
    random.Random(7).shuffle(kinds)
    for i in range(total):
        lane, k = i % LANES, i // LANES
        pos = 3000.0 + (per_lane - k) * SPACING_M
        edge = min(int(pos // third), 2)
        rows.append(
            f'<vehicle id="v{i}" type="{kinds[i]}" depart="0" departLane="{lane}" '
            f'departPos="{pos - edge * third:.1f}" departSpeed="15" route="r{edge}"/>'
        )
    routes = "".join(
        f'<route id="r{e}" edges="{" ".join(f"e{k}" for k in range(e, 3))}"/>' for e in range(3)
    )
    (folder / "b.rou.xml").write_text(
        '<routes><vType id="human" length="5" minGap="2.5" decel="4.5" emergencyDecel="6" '
        'sigma="0.5"/><vType id="cav" length="5" minGap="2" decel="2" emergencyDecel="6" '
        f'sigma="0"/>{routes}' + "".join(rows) + "</routes>"
    )
    return write_config(folder, "b", 0.1)


def _time_steps(
    cfg: Path,
    steps: int,
    plugin: bool,
    total: int,
    controller: str = "idc",
    observe: bool = True,
) -> dict[str, Any]:
    """One libsumo session: :data:`WARMUP_STEPS` untimed steps, then ``steps`` timed ones.

    Bare (``plugin`` false): every cav is subscribed to the state variables the plugin reads
    (odometer, speed, acceleration, position, fuel) and each step is one ``simulationStep()``
    plus one ``getAllSubscriptionResults()``: the least a coupled driver must do to see the
    controlled vehicles, as :meth:`PlatoonRun.run_bare`. With the plugin: the same scenario
    with a :class:`PlatoonControl` step listener on the cavs (the same state subscriptions and
    fetch, then one Rust step that asks libsumo for every cav's leader and each sensed
    leader's speed, then the ``setSpeed`` calls). Bare without ``observe``: SUMO alone, one
    ``simulationStep()`` per step and nothing read (the strictest reference)."""
    import libsumo

    from safegap.sumo.plugin import PlatoonControl, sumo_command

    libsumo.start(sumo_command(cfg, extra=["--no-warnings", "true"]))
    try:
        tc = libsumo.constants
        libsumo.simulationStep()
        control = None
        listener = None
        if plugin:
            control = PlatoonControl(
                libsumo, vtypes=["cav"], controller=controller, record=False, delay_samples=2000
            )
            listener = libsumo.addStepListener(control)
        elif observe:
            state = (
                tc.VAR_DISTANCE,
                tc.VAR_SPEED,
                tc.VAR_ACCELERATION,
                tc.VAR_POSITION,
                tc.VAR_FUELCONSUMPTION,
            )
            for v in libsumo.vehicle.getIDList():
                if libsumo.vehicle.getTypeID(v) == "cav":
                    libsumo.vehicle.subscribe(v, state)
        for _ in range(WARMUP_STEPS):
            libsumo.simulationStep()
            if not plugin and observe:
                libsumo.vehicle.getAllSubscriptionResults()
        vehicles = libsumo.vehicle.getIDCount()
        if vehicles != total:
            raise RuntimeError(
                f"only {vehicles} of {total} vehicles are in after the warm-up: the bench "
                "scenario must insert them all before the timing"
            )
        get = libsumo.vehicle.getAllSubscriptionResults
        step = libsumo.simulationStep
        formed = control.session.formations if control else 0
        t0, c0 = time.perf_counter(), time.process_time()
        if plugin or not observe:
            for _ in range(steps):
                step()
        else:
            for _ in range(steps):
                step()
                get()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        out: dict[str, Any] = {
            "step_s": wall / steps,
            "cpu_step_s": cpu / steps,
            "vehicles": vehicles,
        }
        if control is not None:
            out["controlled"] = len(control.session)
            out["platoons"] = control.session.platoons
            out["formations_per_step"] = (control.session.formations - formed) / steps
            out["delay_pools"] = int(control.session.delay_pools)
            out["uncontrolled_platoon_steps"] = int(control.session.failures[0])
    finally:
        if listener is not None:
            # libsumo keeps its step listeners across sessions.
            libsumo.removeStepListener(listener)
        libsumo.close()
    return out


def bench_plugin(
    controlled: int = 1000,
    humans: int = 1000,
    steps: int = 200,
    controller: str = "idc",
    repeats: int = 3,
) -> dict[str, Any]:
    """Mean wall time of one ``simulationStep()`` with and without the plugin, alternating
    SUMO-alone, bare and plugin sessions ``repeats`` times in this process (in reverse order
    every other repeat); ``ratio`` is the fastest plugin step over the fastest bare step (the
    least disturbed by other load), ``ratios`` each repeat's own ratio and ``median_ratio``
    their median (target ≤ :data:`TARGET_PLUGIN_RATIO`); ``median_ratio_to_pure`` the median
    of the plugin step over SUMO alone (nothing read), for reference."""
    total = controlled + humans
    pure_s: list[float] = []
    bare_s: list[float] = []
    plugin_s: list[float] = []
    bare_cpu: list[float] = []
    plugin_cpu: list[float] = []
    last: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="safegap-bench-plugin-") as tmp:
        cfg = _scenario(Path(tmp), controlled, humans)
        for k in range(repeats):
            # Sessions later in a process run slower (≈ 5-10 % after a few, bare and plugin
            # alike): every other repeat reverses the order, so that the drift does not
            # always fall on the same side.
            for kind in ("pure", "bare", "plugin")[:: 1 if k % 2 == 0 else -1]:
                if kind == "pure":
                    pure_s.append(_time_steps(cfg, steps, False, total, observe=False)["step_s"])
                elif kind == "bare":
                    bare = _time_steps(cfg, steps, False, total)
                    bare_s.append(bare["step_s"])
                    bare_cpu.append(bare["cpu_step_s"])
                else:
                    last = _time_steps(cfg, steps, True, total, controller=controller)
                    plugin_s.append(last["step_s"])
                    plugin_cpu.append(last["cpu_step_s"])
    return {
        "controller": controller,
        "controlled": last["controlled"],
        "vehicles": last["vehicles"],
        "platoons": last["platoons"],
        "formations_per_step": last["formations_per_step"],
        "delay_pools": last["delay_pools"],
        "uncontrolled_platoon_steps": last["uncontrolled_platoon_steps"],
        "steps": steps,
        "warmup_steps": WARMUP_STEPS,
        "repeats": repeats,
        "sumo_step_s": min(bare_s),
        "plugin_step_s": min(plugin_s),
        "ratio": min(plugin_s) / min(bare_s),
        "cpu_ratio": min(plugin_cpu) / min(bare_cpu),
        "sumo_cpu_step_s": min(bare_cpu),
        "plugin_cpu_step_s": min(plugin_cpu),
        "ratios": [p / b for p, b in zip(plugin_s, bare_s, strict=True)],
        "median_ratio": statistics.median(p / b for p, b in zip(plugin_s, bare_s, strict=True)),
        "pure_sumo_step_s": min(pure_s),
        "median_ratio_to_pure": statistics.median(
            p / b for p, b in zip(plugin_s, pure_s, strict=True)
        ),
        "target_ratio": TARGET_PLUGIN_RATIO,
    }
