"""Everything that talks to SUMO.

- :mod:`safegap.sumo.runner`: :class:`PlatoonRun`, one bundled-scenario run under one
  controller, and its :class:`RunResult` (the tidy per-step table, :data:`COLUMNS`, and the
  summary);
- :mod:`safegap.sumo.controllers`: safegap's controllers built from a scenario;
- :mod:`safegap.sumo.delays` and :mod:`safegap.sumo.network`: the message delays of a run,
  drawn from the network's Monte Carlo simulator;
- :mod:`safegap.sumo.peers`: SUMO's CACC and Plexe's controllers, run beside safegap's;
- :mod:`safegap.sumo.plugin`: :class:`PlatoonControl`, the step listener that puts safegap's
  controllers on the connected vehicles of any SUMO scenario (the user's own loop).

The runner's names load on first use, so that importing a submodule (or ``safegap`` itself)
does not start libsumo or pandas.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from safegap.sumo.plugin import PlatoonControl
    from safegap.sumo.runner import COLUMNS, PlatoonRun, RunResult

__all__ = ["COLUMNS", "PlatoonControl", "PlatoonRun", "RunResult"]

_LAZY = {
    "COLUMNS": "runner",
    "PlatoonControl": "plugin",
    "PlatoonRun": "runner",
    "RunResult": "runner",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'safegap.sumo' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"safegap.sumo.{module}"), name)
    globals()[name] = value
    return value
