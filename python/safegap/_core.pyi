"""Type stubs of the compiled core, checked with ``python -m mypy.stubtest safegap._core``."""

from typing import final, overload

import numpy as np
from numpy.typing import NDArray

__all__ = ["MmWaveChain", "__version__"]

__version__: str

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
    def violation_probability(self, delay_s: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def delay_bound(self, epsilon: float) -> float: ...
    def mean_delay_bound_s(self) -> float: ...
    def simulate(self, *, slots: int, seed: int = 0) -> NDArray[np.float64]: ...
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
