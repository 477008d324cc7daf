"""Type stubs of the compiled core, checked with ``python -m mypy.stubtest safegap._core``."""

from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import disjoint_base

__all__ = [
    "Controller",
    "Decision",
    "Idc",
    "PointMassPlatoon",
    "Scdc",
    "Vcdc",
    "__version__",
    "safe_distance",
]

__version__: str

_FloatArray = NDArray[np.float64]
_BoolArray = NDArray[np.bool_]

def safe_distance(
    v_follower: ArrayLike,
    v_predecessor: ArrayLike,
    delay_s: ArrayLike,
    *,
    b_follower: float,
    b_predecessor: float,
    standstill_m: float = 2.0,
) -> Any:
    """S = max(s0, v_f²/(2 b_f) + D v_f − v_p²/(2 b_p) + s0), broadcasting; float for scalars."""

@final
class Decision:
    """One step's decision; one entry per vehicle, leader first."""

    @property
    def speed(self) -> _FloatArray: ...
    @property
    def acceleration(self) -> _FloatArray: ...
    @property
    def gap(self) -> _FloatArray: ...
    @property
    def safe_distance(self) -> _FloatArray: ...
    @property
    def delay_bound(self) -> _FloatArray: ...
    @property
    def emergency_braking(self) -> _BoolArray: ...
    def __len__(self) -> int: ...

@disjoint_base
class Controller:
    """Base class of every platoon controller: one ``step`` call per simulation step."""

    def step(
        self,
        positions: _FloatArray,
        speeds: _FloatArray,
        accelerations: _FloatArray,
        lengths: _FloatArray,
        *,
        time_s: float,
        dt_s: float,
        snr_db: float,
        arrival_rate: float,
        n_vehicles: int,
        beacon_delays_s: _FloatArray | None = None,
        emergency: _BoolArray | None = None,
        emergency_delays_s: _FloatArray | None = None,
    ) -> Decision: ...
    def reset(self) -> None: ...

@final
class Idc(Controller):
    """The Intelligent Distance Control (paper's Algorithm 2 with a delay-trusting guard)."""

    def __new__(
        cls,
        *,
        violation_probability: float = 0.01,
        k1: float = 1.0,
        k2: float = 1.1,
        accel: float = 1.0,
        decel: float = ...,  # -2.0 (pyo3 does not render negative defaults)
        max_brake: float = 6.0,
        v_max: float = 36.0,
        horizon_s: float = 2.0,
        standstill_m: float = 2.0,
        emergency_hold_s: float = 0.5,
        guard_margin_m: float = 0.5,
        project_relative_speed: bool = True,
        bound: str = "exact",
        network: str | None = None,
        delay_bound_s: float | None = None,
        predictor: object | None = None,
    ) -> Idc: ...
    @property
    def violation_probability(self) -> float: ...
    @property
    def k1(self) -> float: ...
    @property
    def k2(self) -> float: ...
    @property
    def accel(self) -> float: ...
    @property
    def decel(self) -> float: ...
    @property
    def max_brake(self) -> float: ...
    @property
    def v_max(self) -> float: ...
    @property
    def horizon_s(self) -> float: ...

@final
class Scdc(Controller):
    """SCDC rebuilt from the cited works' descriptions (their equations are not available).

    Sensor only: noisy radar gap and relative speed, PD consensus on the constant-time-headway
    spacing error through a first-order lag; the gains must be string stable.
    """

    def __new__(
        cls,
        *,
        headway_s: float = 1.0,
        standstill_m: float = 2.0,
        kp: float = 0.2,
        kd: float = 1.0,
        max_spacing_error_m: float = 5.0,
        accel: float = 1.0,
        max_brake: float = 6.0,
        v_max: float = 36.0,
        lag_s: float = 0.2,
        sigma_gap_m: float = 0.1,
        sigma_speed_ms: float = 0.1,
        seed: int = 0,
    ) -> Scdc: ...
    @property
    def string_stability_gain(self) -> float: ...
    @property
    def headway_s(self) -> float: ...
    @property
    def v_max(self) -> float: ...

@final
class Vcdc(Controller):
    """VCDC rebuilt from the cited work's description (its equations are not available).

    Sensor only: a velocity reference saturated to [0, v_max], tracked with limited acceleration
    through a first-order lag; the gains must be string stable.
    """

    def __new__(
        cls,
        *,
        headway_s: float = 1.0,
        standstill_m: float = 2.0,
        kv: float = 0.5,
        tracking_s: float = 0.5,
        accel: float = 1.0,
        max_brake: float = 6.0,
        v_max: float = 36.0,
        lag_s: float = 0.2,
        sigma_gap_m: float = 0.1,
        sigma_speed_ms: float = 0.1,
        seed: int = 0,
    ) -> Vcdc: ...
    @property
    def string_stability_gain(self) -> float: ...
    @property
    def headway_s(self) -> float: ...
    @property
    def v_max(self) -> float: ...

@final
class PointMassPlatoon:
    """A ballistic point-mass platoon, leader first, for quick studies."""

    def __new__(
        cls, n_vehicles: int, speed: float, gaps: _FloatArray, length_m: float = 4.5
    ) -> PointMassPlatoon: ...
    @property
    def positions(self) -> _FloatArray: ...
    @property
    def speeds(self) -> _FloatArray: ...
    @property
    def accelerations(self) -> _FloatArray: ...
    @property
    def lengths(self) -> _FloatArray: ...
    @property
    def time_s(self) -> float: ...
    def __len__(self) -> int: ...
    def gaps(self) -> _FloatArray: ...
    def advance(self, speeds: _FloatArray, dt_s: float) -> None: ...
    def step(
        self,
        controller: Controller,
        leader_speed: float,
        *,
        dt_s: float,
        snr_db: float,
        arrival_rate: float,
        n_vehicles: int,
        beacon_delays_s: _FloatArray | None = None,
        emergency: _BoolArray | None = None,
        emergency_delays_s: _FloatArray | None = None,
    ) -> Decision: ...
