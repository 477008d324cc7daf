"""Type stubs of the compiled core, checked with ``python -m mypy.stubtest safegap._core``."""

__all__ = ["__version__"]

__version__: str

from collections.abc import Sequence
from os import PathLike
from typing import Any, Literal, final

import numpy as np
import numpy.typing as npt

__all__ += [
    "ConditionPredictors",
    "MarkovPredictor",
    "check_trace_columns",
    "default_trace_params",
    "generate_trace",
    "model_file_info",
]

_Direction = Literal["high_is_worse", "low_is_worse"]
_Source = Literal["persistence", "frequency_table", "smoothed_table", "neural", "predictor"]
_Floats = npt.ArrayLike

# nn.rs
def model_file_info(path: str | PathLike[str]) -> dict[str, Any]: ...

# trace.rs
def default_trace_params() -> dict[str, Any]: ...
def generate_trace(
    n_steps: int, *, seed: int = 0, params: dict[str, Any] | None = None
) -> dict[str, Any]: ...
def check_trace_columns(
    time_s: _Floats, snr_db: _Floats, arrival_rate: _Floats, n_vehicles: _Floats
) -> tuple[str, int, str, str] | None: ...

# predict.rs
@final
class MarkovPredictor:
    def __new__(
        cls,
        *,
        low: float,
        high: float,
        order: int = 2,
        levels: int = 8,
        zeta: float = ...,  # -0.5 (pyo3 renders negative defaults as ...)
        hidden: Sequence[int] = ...,
        seed: int = 0,
        epochs: int = 400,
        batch_size: int = 16,
        learning_rate: float = 3e-3,
    ) -> MarkovPredictor: ...
    def fit(self, values: _Floats) -> None: ...
    def observe(self, value: float) -> None: ...
    def train_network(self) -> None: ...
    def level_of(self, value: float) -> int: ...
    def level_value(self, level: int) -> float: ...
    def level_worst_value(
        self, level: int, *, direction: _Direction = "high_is_worse"
    ) -> float: ...
    def history_count(self, history_levels: Sequence[int]) -> int: ...
    def confidence(self, history_levels: Sequence[int]) -> float: ...
    def frequency_row(self, history_levels: Sequence[int]) -> npt.NDArray[np.float64] | None: ...
    def smoothed_row(self, history_levels: Sequence[int]) -> npt.NDArray[np.float64] | None: ...
    def neural_row(self, history_levels: Sequence[int]) -> npt.NDArray[np.float64]: ...
    def transition_row(self, history_levels: Sequence[int]) -> npt.NDArray[np.float64]: ...
    def predict_next(self, history_values: _Floats) -> npt.NDArray[np.float64]: ...
    def horizon_exceedance(
        self,
        history_levels: Sequence[int],
        *,
        horizon_steps: int,
        direction: _Direction = "high_is_worse",
    ) -> npt.NDArray[np.float64]: ...
    def worst_case(
        self,
        history_values: _Floats,
        *,
        horizon_steps: int,
        threshold: float = 0.05,
        direction: _Direction = "high_is_worse",
    ) -> float: ...
    def evaluate(self, values: _Floats, *, source: _Source = "predictor") -> dict[str, float]: ...
    def save(self, path: str | PathLike[str], *, command: str | None = None) -> None: ...
    @staticmethod
    def load(path: str | PathLike[str]) -> MarkovPredictor: ...
    @property
    def order(self) -> int: ...
    @property
    def levels(self) -> int: ...
    @property
    def low(self) -> float: ...
    @property
    def high(self) -> float: ...
    @property
    def zeta(self) -> float: ...
    @property
    def hidden(self) -> list[int]: ...
    @property
    def seed(self) -> int: ...
    @property
    def clipped(self) -> int: ...
    @property
    def transitions(self) -> int: ...
    @property
    def seen_histories(self) -> int: ...
    @property
    def is_trained(self) -> bool: ...
    @property
    def recent_levels(self) -> list[int]: ...
    @property
    def metrics(self) -> dict[str, float]: ...

@final
class ConditionPredictors:
    def __new__(
        cls,
        *,
        snr_db: tuple[float, float] = ...,  # (5.0, 30.0) dB
        arrival_rate: tuple[float, float] = ...,  # (0.0, 80.0) packets/s
        n_vehicles: tuple[float, float] = ...,  # (0.0, 24.0)
        order: int = 2,
        levels: int = 8,
        zeta: float = ...,  # -0.5
        hidden: Sequence[int] = ...,
        seed: int = 0,
        epochs: int = 400,
    ) -> ConditionPredictors: ...
    def fit(self, *, snr_db: _Floats, arrival_rate: _Floats, n_vehicles: _Floats) -> None: ...
    def observe(self, snr_db: float, arrival_rate: float, n_vehicles: float) -> None: ...
    def worst_conditions(
        self,
        snr_db: _Floats,
        arrival_rate: _Floats,
        n_vehicles: _Floats,
        *,
        horizon_steps: int,
        threshold: float = 0.05,
    ) -> tuple[float, float, int]: ...
    def worst_conditions_recent(
        self, *, horizon_steps: int, threshold: float = 0.05
    ) -> tuple[float, float, int]: ...
