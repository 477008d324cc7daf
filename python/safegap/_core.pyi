"""Type stubs of the compiled core, checked with ``python -m mypy.stubtest safegap._core``."""

from typing import Literal, final, overload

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
