"""Controllers by name, built from a scenario's parameters."""

from __future__ import annotations

from typing import Any

from safegap.scenario import Scenario

__all__ = ["CONTROLLED", "make_controller"]

#: Controllers whose decisions come from safegap's Rust core (the others are SUMO's own).
CONTROLLED = frozenset({"idc", "idc-no-prediction", "scdc", "vcdc"})


def make_controller(name: str, scenario: Scenario, *, seed: int = 0) -> Any:
    """The Rust controller ``name`` with the scenario's platoon limits and parameters."""
    raise NotImplementedError(f"controller {name!r}: the Rust controllers are not wired in yet")
