"""How fast each driver of the bottleneck experiment discharges a standing queue.

A one-lane road (the bottleneck's 33.33 m/s), a leader of the driver's own vType stopped at
1,000 m with ``--vehicles`` vehicles standing behind it at 7.5 m spacing (front to front). The
leader is released at 10 s and drives off as SUMO drives it; the followers are driven as in the
bottleneck (``safegap.bottleneck``): the vType ``cav`` by :class:`safegap.sumo.PlatoonControl`
with IDC (6G mmWave or cellular, the vType's accel and decel, ``sumo_headway``), ``cav_cacc`` and
``cav_acc`` by SUMO's CACC and ACC, ``human`` by Krauss — the vTypes of the bundled merge
scenario. Printed per driver: the departure headways at a point 300 m ahead of the leader's
start (the first five followers left out: the start-up wave), their median and mean, the
discharge flow 3600 / mean headway, and contacts.

    PYTHONPATH=python python3 examples/queue_discharge.py            # every driver
    PYTHONPATH=python python3 examples/queue_discharge.py idc-6g human
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import tempfile
from pathlib import Path

import libsumo

from safegap import bottleneck
from safegap.sumo import PlatoonControl
from safegap.sumo.netgen import build_net, write_config
from safegap.sumo.plugin import sumo_command

#: Driver name: (vType of the merge scenario, safegap network or None for SUMO's own model).
DRIVERS = {
    "idc-6g": ("cav", "mmwave"),
    "idc-cellular": ("cav", "cellular"),
    "sumo-cacc": ("cav_cacc", None),
    "sumo-acc": ("cav_acc", None),
    "human": ("human", None),
}
RELEASE_S = 10.0
STOP_AT_M = 1000.0
SPACING_M = 7.5
MEASURE_AT_M = STOP_AT_M + 300.0
SKIPPED = 5


def discharge(driver: str, vehicles: int, duration_s: float = 300.0) -> dict[str, float]:
    """Departure headways (s) of ``vehicles`` standing vehicles of ``driver`` released at once."""
    vtype, network = DRIVERS[driver]
    folder = Path(tempfile.mkdtemp(prefix="safegap-discharge-"))
    build_net(folder, "q", nodes={"a": (0, 0), "b": (3000, 0)}, edges=[("e", "a", "b", 1, 33.33)])
    types = Path(bottleneck.VTYPES).read_text().split("<routes>")[1].split("</routes>")[0]
    rows = [
        f'<vehicle id="lead" type="{vtype}" depart="0" departPos="{STOP_AT_M}" '
        'departSpeed="0" route="r"/>'
    ]
    rows += [
        f'<vehicle id="v{i:03d}" type="{vtype}" depart="0" '
        f'departPos="{STOP_AT_M - SPACING_M * (i + 1):.1f}" departSpeed="0" route="r"/>'
        for i in range(vehicles)
    ]
    (folder / "q.rou.xml").write_text(
        f'<routes>{types}<route id="r" edges="e"/>{"".join(rows)}</routes>'
    )
    libsumo.start(sumo_command(write_config(folder, "q", 0.1), extra=["--no-warnings", "true"]))
    listener = None
    try:
        libsumo.simulationStep()
        if network is not None:
            control = PlatoonControl(
                libsumo,
                vtypes=[vtype],
                controller="idc",
                params=bottleneck.controller_params("idc"),
                network=network,
                record=False,
                sumo_headway=True,
            )
            listener = libsumo.addStepListener(control)
        vehicle = libsumo.vehicle
        vehicle.setSpeedMode("lead", 0)
        vehicle.setSpeed("lead", 0)
        passed: dict[str, float] = {}
        contacts = 0
        released = False
        while libsumo.simulation.getTime() < duration_s and len(passed) < vehicles + 1:
            if not released and libsumo.simulation.getTime() >= RELEASE_S - 1e-9:
                vehicle.setSpeed("lead", -1)
                vehicle.setSpeedMode("lead", 31)
                released = True
            libsumo.simulationStep()
            contacts += len(libsumo.simulation.getCollisions())
            now = libsumo.simulation.getTime()
            for v in vehicle.getIDList():
                if v not in passed and vehicle.getLanePosition(v) >= MEASURE_AT_M:
                    passed[v] = now
    finally:
        if listener is not None:
            libsumo.removeStepListener(listener)
        libsumo.close()
    times = [passed[f"v{i:03d}"] for i in range(vehicles) if f"v{i:03d}" in passed]
    if len(times) < SKIPPED + 3:
        raise RuntimeError(f"{driver}: only {len(times)} of {vehicles} passed in {duration_s} s")
    headways = [b - a for a, b in itertools.pairwise(times)][SKIPPED:]
    mean = statistics.mean(headways)
    return {
        "passed": len(times),
        "median_s": statistics.median(headways),
        "mean_s": mean,
        "flow_veh_per_h": 3600.0 / mean,
        "contacts": contacts,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("drivers", nargs="*", help=f"any of {', '.join(DRIVERS)} (default: all)")
    parser.add_argument("--vehicles", type=int, default=30, help="standing followers (>= 10)")
    args = parser.parse_args()
    unknown = [d for d in args.drivers if d not in DRIVERS]
    if unknown:
        parser.error(f"drivers {unknown}: expected any of {', '.join(DRIVERS)}")
    if args.vehicles < 10:
        parser.error(f"--vehicles = {args.vehicles}: expected an integer >= 10")
    print(
        "| driver | passed | median headway (s) | mean headway (s) | discharge (veh/h) | contacts |"
    )
    print("|---|---|---|---|---|---|")
    for d in args.drivers or DRIVERS:
        r = discharge(d, args.vehicles)
        print(
            f"| {d} | {r['passed']} | {r['median_s']:.2f} | {r['mean_s']:.2f} | "
            f"{r['flow_veh_per_h']:,.0f} | {r['contacts']} |"
        )


if __name__ == "__main__":
    main()
