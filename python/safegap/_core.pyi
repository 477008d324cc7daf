"""Type stubs of the compiled core, checked with ``python -m mypy.stubtest safegap._core``."""

from collections.abc import Sequence
from os import PathLike
from typing import Any, Literal, final, overload

import numpy as np
import numpy.typing as npt

__all__ = ["CellularV2V", "Hybrid", "MmWaveChain", "__version__"]

__version__: str

_BoundMethod = Literal["mgf", "hoeffding"]

@final
class CellularV2V:
    """Cellular V2V random access with exponential back-off (DESIGN §2).

    ``arrival_rate`` is in packets/s per vehicle, durations are in slots of ``slot_s`` seconds,
    ``max_doublings`` is the paper's m and ``last_stage`` its M.
    """

    def __new__(
        cls,
        *,
        n_vehicles: int,
        arrival_rate: float,
        slot_s: float = 1e-3,
        cw_min: int = 4,
        max_doublings: int = 3,
        last_stage: int = 5,
        idle_slots: float = 1.0,
        success_slots: float = 10.0,
        collision_slots: float = 5.0,
        buffer: int = 100,
        collision_model: Literal["exact", "poisson"] = "exact",
    ) -> CellularV2V: ...
    def with_arrival_rate(self, arrival_rate: float) -> CellularV2V: ...
    def fixed_point(self) -> tuple[float, float]: ...
    @property
    def service_time_mean_s(self) -> float: ...
    @property
    def service_time_var_s2(self) -> float: ...
    @property
    def loss_probability(self) -> float: ...
    @property
    def utilisation(self) -> float: ...
    @property
    def slot_success_probability(self) -> float: ...
    @property
    def mean_delay_s(self) -> float: ...
    @property
    def mean_delay_bound_s(self) -> float: ...
    def mean_delay_bound(self, method: _BoundMethod = "mgf") -> float: ...
    @overload
    def violation_probability(self, delay_s: float, method: _BoundMethod = "mgf") -> float: ...
    @overload
    def violation_probability(
        self, delay_s: npt.NDArray[np.float64], method: _BoundMethod = "mgf"
    ) -> npt.NDArray[np.float64]: ...
    def delay_bound(self, epsilon: float, method: _BoundMethod = "mgf") -> float: ...
    def simulate(
        self, *, packets: int, seed: int, saturated: bool = False
    ) -> npt.NDArray[np.float64]:
        """Delays (s) of ``packets`` delivered packets after a warm-up of ``packets // 10``.

        ``saturated=False`` records every station's packets (all have Poisson arrivals);
        ``saturated=True`` keeps the other stations backlogged and records the tagged one only.
        """
    @property
    def n_vehicles(self) -> int: ...
    @property
    def arrival_rate(self) -> float: ...
    @property
    def slot_s(self) -> float: ...
    @property
    def cw_min(self) -> int: ...
    @property
    def max_doublings(self) -> int: ...
    @property
    def last_stage(self) -> int: ...
    @property
    def idle_slots(self) -> float: ...
    @property
    def success_slots(self) -> float: ...
    @property
    def collision_slots(self) -> float: ...
    @property
    def buffer(self) -> int: ...
    @property
    def collision_model(self) -> str: ...

@final
class MmWaveChain:
    """Multi-hop full-duplex mmWave chain: SNC delay bound and fluid-tandem simulator."""

    def __new__(
        cls,
        *,
        n_vehicles: int,
        arrival_rate: float,
        packet_bits: float = 2400.0,
        slot_s: float = 0.000125,
        symbols_per_slot: float = 12500.0,
        snr_db: float = 20.0,
        reference_m: float = 5.0,
        link_m: float = 5.0,
        path_loss_exponent: float = 2.0,
        shadowing_db: float = 5.8,
        self_interference: float = 0.01,
        hops: int | None = None,
        cross_traffic: bool = True,
        kernel: str = "exact",
        heterogeneous: str | None = None,
    ) -> MmWaveChain: ...
    @overload
    def violation_probability(self, delay_s: float) -> float: ...
    @overload
    def violation_probability(
        self, delay_s: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]: ...
    def delay_bound(self, epsilon: float) -> float: ...
    @property
    def mean_delay_bound_s(self) -> float: ...
    def simulate(self, *, slots: int, seed: int = 0) -> npt.NDArray[np.float64]: ...
    def qhat(self, theta: float) -> float: ...
    @property
    def hops(self) -> int: ...
    @property
    def n_vehicles(self) -> int: ...
    @property
    def arrival_rate(self) -> float: ...
    @property
    def slot_s(self) -> float: ...
    @property
    def utilisation(self) -> float: ...

@final
class Hybrid:
    """Cellular V2V and the mmWave chain together: "split" mixture or "parallel" shared queue."""

    def __new__(
        cls,
        *,
        cellular: CellularV2V,
        mmwave: MmWaveChain,
        mmwave_share: float = 0.5,
        combine: Literal["split", "parallel"] = "split",
    ) -> Hybrid: ...
    @overload
    def violation_probability(self, delay_s: float) -> float: ...
    @overload
    def violation_probability(
        self, delay_s: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]: ...
    def delay_bound(self, epsilon: float) -> float: ...
    @property
    def mean_delay_bound_s(self) -> float: ...
    def simulate(self, *, slots: int, seed: int = 0) -> npt.NDArray[np.float64]: ...
    @property
    def combine(self) -> str: ...
    @property
    def mmwave_share(self) -> float: ...
    @property
    def resolution_s(self) -> float | None: ...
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
