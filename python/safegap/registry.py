"""The controllers safegap can run, by name: the one list that the scenario checks, the SUMO
runner, the command line and the experiments read.

Each entry says who decides the platoon's speeds (``decides``): ``"safegap"`` for the Rust
core's controllers (the runner overrides every follower's speed each step), ``"sumo"`` for
SUMO's own car-following models (the runner only drives the leader). ``params`` names the
scenario's ``[controllers.<params>]`` table the controller reads (IDC variants share ``idc``).
``vtype`` is the vType of a SUMO peer's vehicles (``leader_vtype``: its leader's, ``None`` for
the scenario's platoon vType).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = [
    "CONTROLLERS",
    "CORE_CONTROLLERS",
    "PARAMETER_TABLES",
    "ControllerSpec",
    "controller_spec",
]


@dataclass(frozen=True)
class ControllerSpec:
    """One controller: its name, the label of figures and reports, and how it is run."""

    name: str
    label: str
    decides: Literal["safegap", "sumo"]
    params: str
    description: str
    vtype: str | None = None
    leader_vtype: str | None = None


_SPECS = (
    ControllerSpec(
        "idc",
        "IDC",
        "safegap",
        "idc",
        "Intelligent Distance Control with the Markov-chain condition predictor",
    ),
    ControllerSpec(
        "idc-no-prediction",
        "IDC without prediction",
        "safegap",
        "idc",
        "Intelligent Distance Control on the current conditions only",
    ),
    ControllerSpec(
        "idc-paper",
        "IDC as published",
        "safegap",
        "idc",
        "the paper's Algorithm 2 as published: band mapping and emergency messages, no guard",
    ),
    ControllerSpec("scdc", "SCDC", "safegap", "scdc", "sensor-only string-constrained control"),
    ControllerSpec("vcdc", "VCDC", "safegap", "vcdc", "sensor-only velocity-constrained control"),
    ControllerSpec(
        "sumo-cacc",
        "SUMO CACC",
        "sumo",
        "sumo-cacc",
        "SUMO's own carFollowModel CACC",
        vtype="platoon_cacc",
    ),
    ControllerSpec(
        "plexe-ploeg",
        "Plexe PLOEG",
        "sumo",
        "plexe-ploeg",
        "Plexe's PLOEG controller (SUMO carFollowModel CC)",
        vtype="platoon_ploeg",
        leader_vtype="platoon_ploeg",
    ),
)

#: Every controller by name, in the order the command line and the reports list them.
CONTROLLERS: dict[str, ControllerSpec] = {s.name: s for s in _SPECS}

#: The controllers whose decisions come from safegap's Rust core.
CORE_CONTROLLERS = frozenset(s.name for s in _SPECS if s.decides == "safegap")

#: The scenario's ``[controllers.<table>]`` names.
PARAMETER_TABLES = tuple(dict.fromkeys(s.params for s in _SPECS))


def controller_spec(name: object) -> ControllerSpec:
    """The registry entry of ``name``.

    Raises :class:`safegap.InvalidParameterError` (parameter ``controller``) for any other
    value, listing the valid names.
    """
    spec = CONTROLLERS.get(name) if isinstance(name, str) else None
    if spec is None:
        from safegap.errors import InvalidParameterError

        valid = ", ".join(CONTROLLERS)
        raise InvalidParameterError(
            f"controller = {name!r} is invalid: expected one of {valid}",
            "controller",
            repr(name),
            valid,
        )
    return spec
