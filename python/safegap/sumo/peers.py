"""SUMO's own controllers run beside safegap's: SUMO's ``CACC`` car-following model and Plexe's
controllers (``carFollowModel="CC"``), set up through vType attributes and parameters.

A peer drives itself: the runner only sets its leader's speed (CACC: a plain vehicle under
``setSpeed``; Plexe: the CC model's desired speed or fixed deceleration).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from safegap.registry import ControllerSpec

__all__ = ["PLEXE_ACC", "PLEXE_PLOEG", "configure", "drive_leader", "vtypes"]

#: Plexe's active-controller codes (parameter ``carFollowModel.ccac`` of the CC model).
PLEXE_ACC = "1"
PLEXE_PLOEG = "4"

#: Speed mode 32: all of SUMO's speed checks off except the right-of-way at junctions.
SPEED_MODE_UNCHECKED = 32


def vtypes(spec: ControllerSpec, platoon_vtype: str, n: int) -> list[str]:
    """Each platoon vehicle's vType under ``spec``, leader first: a peer's followers take the
    peer's vType, its leader the peer's leader vType (or the platoon's)."""
    if spec.vtype is None:
        return [platoon_vtype] * n
    return [spec.leader_vtype or platoon_vtype] + [spec.vtype] * (n - 1)


def is_plexe(spec: ControllerSpec) -> bool:
    """Whether the peer is one of Plexe's CC-model controllers."""
    return spec.name.startswith("plexe-")


def configure(traci: Any, spec: ControllerSpec, ids: Sequence[str]) -> None:
    """Speed modes and, for Plexe, the controllers and their automatic data feed.

    safegap's controllers and the CACC peer's leader run under speed mode 32 (the commanded
    speed is applied as it is); Plexe's vehicles under speed mode 0, the leader cruising (ACC)
    and each follower running PLOEG on its leader's and predecessor's data.
    """
    if not is_plexe(spec):
        targets = ids if spec.decides == "safegap" else ids[:1]
        for v in targets:
            traci.vehicle.setSpeedMode(v, SPEED_MODE_UNCHECKED)
        return
    for i, v in enumerate(ids):
        traci.vehicle.setSpeedMode(v, 0)
        traci.vehicle.setParameter(v, "carFollowModel.ccac", PLEXE_ACC if i == 0 else PLEXE_PLOEG)
        if i > 0:
            traci.vehicle.setParameter(v, "carFollowModel.ccaf", f"1:{ids[0]}:{ids[i - 1]}")


def drive_leader(
    traci: Any,
    spec: ControllerSpec,
    leader: str,
    speed: float | None,
    braking: float | None,
    commands: Sequence[tuple[str, float]],
) -> None:
    """Applies the leader's command of a step: Plexe's leader takes a fixed deceleration while
    braking, else a desired speed; any other vehicle its changed ``setSpeed`` commands."""
    if is_plexe(spec):
        if braking is not None:
            traci.vehicle.setParameter(leader, "carFollowModel.ccfa", f"1:{-float(braking)}")
        elif speed is not None:
            traci.vehicle.setParameter(leader, "carFollowModel.ccds", str(float(speed)))
        return
    # libsumo has no batch setter: one call per command that changed (a speed set stays in
    # force until replaced, so resending it would change nothing).
    set_speed = traci.vehicle.setSpeed
    for v, s in commands:
        set_speed(v, s)
