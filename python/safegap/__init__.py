"""safegap: guaranteed-delay safe-distance control for connected vehicle platoons.

The numerical core (delay bounds, simulators, surrogate, predictor, controllers) is Rust, in
:mod:`safegap._core`; this package re-exports it and adds the SUMO driver, experiments and plots.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from safegap import _core
from safegap._core import (
    CellularV2V,
    ConditionPredictors,
    Controller,
    Decision,
    Hybrid,
    Idc,
    MarkovPredictor,
    MmWaveChain,
    PointMassPlatoon,
    Scdc,
    Surrogate,
    Vcdc,
    model_file_info,
    safe_distance,
)
from safegap.errors import InvalidParameterError, ModelFileError, SafegapError, UnstableError

if TYPE_CHECKING:
    from safegap import traces

__version__: str = _core.__version__

__all__ = [
    "CellularV2V",
    "ConditionPredictors",
    "Controller",
    "Decision",
    "Hybrid",
    "Idc",
    "InvalidParameterError",
    "MarkovPredictor",
    "MmWaveChain",
    "ModelFileError",
    "PointMassPlatoon",
    "SafegapError",
    "Scdc",
    "Surrogate",
    "UnstableError",
    "Vcdc",
    "__version__",
    "model_file_info",
    "safe_distance",
    "traces",
]


def __getattr__(name: str) -> Any:
    # `safegap.traces` needs pandas: it loads on first use, so `import safegap` stays light.
    if name == "traces":
        import importlib

        return importlib.import_module("safegap.traces")
    raise AttributeError(f"module 'safegap' has no attribute {name!r}")
