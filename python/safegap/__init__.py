"""safegap: guaranteed-delay safe-distance control for connected vehicle platoons.

The numerical core (delay bounds, simulators, surrogate, predictor, controllers) is Rust, in
:mod:`safegap._core`; this package re-exports it and adds the SUMO driver, experiments and plots.
"""

from __future__ import annotations

from safegap import _core
from safegap._core import (
    CellularV2V,
    Controller,
    Decision,
    Hybrid,
    Idc,
    MmWaveChain,
    PointMassPlatoon,
    Scdc,
    Vcdc,
    safe_distance,
)
from safegap.errors import InvalidParameterError, ModelFileError, SafegapError, UnstableError

__version__: str = _core.__version__

__all__ = [
    "CellularV2V",
    "Controller",
    "Decision",
    "Hybrid",
    "Idc",
    "InvalidParameterError",
    "MmWaveChain",
    "ModelFileError",
    "PointMassPlatoon",
    "SafegapError",
    "Scdc",
    "UnstableError",
    "Vcdc",
    "__version__",
    "safe_distance",
]
