"""``safegap bench`` part for the SUMO plugin: per-step cost of :class:`PlatoonControl` on a
scenario with many controlled vehicles among other traffic, against the same scenario without
the plugin (DESIGN §17: a small fraction of SUMO's own step).

The scenario is generated in a temporary folder: a three-lane, three-edge highway long enough
for ``controlled`` cavs and ``humans`` human drivers inserted at t = 0, spread over the lanes
at 45 m spacing per lane, all at 15 m/s.
"""

from __future__ import annotations

import random
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["bench_plugin"]

#: Spacing of the inserted vehicles on each lane, m (room for SUMO's insertion at 15 m/s).
SPACING_M = 45.0


def _scenario(folder: Path, controlled: int, humans: int) -> Path:
    import sumo

    total = controlled + humans
    per_lane = -(-total // 3)
    length = per_lane * SPACING_M + 4000.0
    third = length / 3
    (folder / "b.nod.xml").write_text(
        "<nodes>"
        + "".join(f'<node id="n{k}" x="{k * third:.1f}" y="0"/>' for k in range(4))
        + "</nodes>"
    )
    (folder / "b.edg.xml").write_text(
        "<edges>"
        + "".join(
            f'<edge id="e{k}" from="n{k}" to="n{k + 1}" numLanes="3" speed="30"/>' for k in range(3)
        )
        + "</edges>"
    )
    subprocess.run(
        [
            str(Path(sumo.SUMO_HOME) / "bin" / "netconvert"),
            "-n",
            "b.nod.xml",
            "-e",
            "b.edg.xml",
            "-o",
            "b.net.xml",
            "--no-turnarounds",
            "true",
        ],
        cwd=folder,
        check=True,
        capture_output=True,
    )
    rows = []
    # Cavs and humans mixed in a fixed pseudo-random order (platoons of a few cavs each).
    kinds = ["cav"] * controlled + ["human"] * humans
    random.Random(7).shuffle(kinds)
    for slot, i in enumerate(range(total)):
        lane, k = slot % 3, slot // 3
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
    cfg = folder / "b.sumocfg"
    cfg.write_text(
        '<configuration><input><net-file value="b.net.xml"/><route-files value="b.rou.xml"/>'
        '</input><time><step-length value="0.1"/></time></configuration>'
    )
    return cfg


def _time_steps(cfg: Path, steps: int, plugin: bool, controller: str = "idc") -> dict[str, Any]:
    import libsumo

    from safegap.sumo.plugin import PlatoonControl, sumo_command

    libsumo.start(sumo_command(cfg, extra=["--no-warnings", "true"]))
    try:
        libsumo.simulationStep()
        control = None
        if plugin:
            control = PlatoonControl(
                libsumo, vtypes=["cav"], controller=controller, record=False, delay_samples=2000
            )
            libsumo.addStepListener(control)
            libsumo.simulationStep()  # pools of the first conditions built outside the timing
        t0 = time.perf_counter()
        for _ in range(steps):
            libsumo.simulationStep()
        wall = time.perf_counter() - t0
        vehicles = libsumo.vehicle.getIDCount()
        controlled = len(control.session) if control else 0
    finally:
        libsumo.close()
    return {"step_s": wall / steps, "vehicles": vehicles, "controlled": controlled}


def bench_plugin(
    controlled: int = 1000, humans: int = 1000, steps: int = 200, controller: str = "idc"
) -> dict[str, Any]:
    """Mean wall time of one ``simulationStep()`` with and without the plugin, and the ratio
    (target ≤ 1.3)."""
    with tempfile.TemporaryDirectory(prefix="safegap-bench-plugin-") as tmp:
        cfg = _scenario(Path(tmp), controlled, humans)
        bare = _time_steps(cfg, steps, plugin=False)
        with_plugin = _time_steps(cfg, steps, plugin=True, controller=controller)
    return {
        "controller": controller,
        "controlled": with_plugin["controlled"],
        "vehicles": with_plugin["vehicles"],
        "steps": steps,
        "sumo_step_s": bare["step_s"],
        "plugin_step_s": with_plugin["step_s"],
        "ratio": with_plugin["step_s"] / bare["step_s"],
    }
