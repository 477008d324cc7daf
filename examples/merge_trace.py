"""What happens at the bottleneck's merge: one run of ``safegap.bottleneck``'s scenario with IDC
on 6G mmWave driving every vehicle (penetration 100 %, the experiment's settings), traced.

Printed, counted from ``--from`` seconds on: the merges from the acceleration lane (``merge_0``)
and their median speed, how many merging vehicles stood (below 1 m/s) on it before merging,
the share of steps in which some vehicle of the lane they merge into (``merge_1``) stood, and
the lane changes per hour on each edge of the mainline, by (from lane, to lane).

    PYTHONPATH=python python3 examples/merge_trace.py --seed 0 --duration 700
"""

from __future__ import annotations

import argparse
import collections
import shutil
import statistics
import tempfile
from pathlib import Path

import libsumo

from safegap import bottleneck
from safegap.sumo import PlatoonControl

MERGE_LANE, TARGET_LANE = "merge_0", "merge_1"
STANDING_MPS = 1.0


def trace(seed: int, duration_s: float, from_s: float) -> dict[str, object]:
    cfg = bottleneck.BottleneckConfig("idc-6g", 1.0, seed, duration_s, 0.0)
    folder = Path(tempfile.mkdtemp(prefix="safegap-merge-trace-"))
    (folder / "mix.rou.xml").write_text(bottleneck.mix_routes(1.0, bottleneck.CAV_VTYPE))
    shutil.copyfile(bottleneck.DETECTORS, folder / bottleneck.DETECTORS.name)
    libsumo.start(bottleneck.sumo_command(cfg, folder))
    control = PlatoonControl(
        libsumo,
        vtypes=[bottleneck.CAV_VTYPE],
        controller="idc",
        params=bottleneck.controller_params("idc"),
        network="mmwave",
        delay_samples=cfg.delay_samples,
        record=False,
        seed=seed,
        yield_to_merging=cfg.yield_to_merging,
        sumo_headway=cfg.sumo_headway,
    )
    listener = libsumo.addStepListener(control)
    vehicle, lane = libsumo.vehicle, libsumo.lane
    edges = {e: libsumo.edge.getLaneNumber(e) for e in ("up", "merge", "down")}
    on_merge_lane: dict[str, float] = {}
    merge_speeds: list[float] = []
    stood: set[str] = set()
    standing_steps = steps = 0
    where: dict[str, tuple[str, int]] = {}
    changes: collections.Counter[tuple[str, int, int]] = collections.Counter()
    try:
        while libsumo.simulation.getTime() < duration_s - 1e-9:
            libsumo.simulationStep()
            counting = libsumo.simulation.getTime() > from_s
            ramp = set(lane.getLastStepVehicleIDs(MERGE_LANE))
            for v in ramp:
                on_merge_lane[v] = vehicle.getSpeed(v)
                if counting and on_merge_lane[v] < STANDING_MPS:
                    stood.add(v)
            for v in [v for v in on_merge_lane if v not in ramp]:
                speed = on_merge_lane.pop(v)
                if counting:
                    merge_speeds.append(speed)
            now: dict[str, tuple[str, int]] = {}
            for e, lanes in edges.items():
                for k in range(lanes):
                    for v in lane.getLastStepVehicleIDs(f"{e}_{k}"):
                        now[v] = (e, k)
            if counting:
                steps += 1
                target = lane.getLastStepVehicleIDs(TARGET_LANE)
                standing_steps += any(vehicle.getSpeed(m) < STANDING_MPS for m in target)
                for v, (e, k) in now.items():
                    if v in where and where[v][0] == e and where[v][1] != k:
                        changes[(e, where[v][1], k)] += 1
            where = now
    finally:
        libsumo.removeStepListener(listener)
        libsumo.close()
    hours = (duration_s - from_s) / 3600.0
    return {
        "merges": len(merge_speeds),
        "median_merge_speed_mps": statistics.median(merge_speeds) if merge_speeds else None,
        "merging_vehicles_that_stood": len(stood),
        "share_of_steps_target_lane_standing": standing_steps / max(steps, 1),
        "lane_changes_per_h": {
            f"{e} {a}->{b}": round(n / hours) for (e, a, b), n in sorted(changes.items())
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=700.0, help="s, > --from")
    parser.add_argument("--from", dest="from_s", type=float, default=200.0, help="s, >= 0")
    args = parser.parse_args()
    if not 0 <= args.from_s < args.duration:
        parser.error(f"--from = {args.from_s}: expected a time in [0, --duration)")
    for key, value in trace(args.seed, args.duration, args.from_s).items():
        print(f"{key}: {value}")


if __name__ == "__main__":
    main()
