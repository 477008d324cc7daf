"""Type stubs of the compiled core, checked with ``python -m mypy.stubtest safegap._core``."""

from collections.abc import Callable, Mapping, Sequence
from os import PathLike
from typing import Any, ClassVar, Literal, final, overload

import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike, NDArray
from typing_extensions import disjoint_base

__all__ = [
    "HANDOVER_MARGIN_M",
    "CellularV2V",
    "ConditionSeries",
    "Controller",
    "Decision",
    "Hybrid",
    "Idc",
    "MmWaveChain",
    "PlatoonSession",
    "PointMassPlatoon",
    "Scdc",
    "Surrogate",
    "TrafficSession",
    "Vcdc",
    "__version__",
    "handover_reach",
    "network_model",
    "safe_distance",
    "train_surrogate",
    "zipper_caps",
]

__version__: str

_BoundMethod = Literal["mgf", "hoeffding"]

@final
class CellularV2V:
    """Cellular V2V random access with exponential back-off (DESIGN §2).

    ``arrival_rate`` is in packets/s per vehicle, durations are in slots of ``slot_s`` seconds,
    ``max_doublings`` is the paper's m and ``last_stage`` its M. ``contention``: ``"load-aware"``
    (default; the others busy with the probability of the joint fixed point, DESIGN §15) or
    ``"saturated"`` (the others always backlogged: the worst case, the paper's model).
    """

    def __new__(
        cls,
        *,
        n_vehicles: int,
        arrival_rate: float,
        slot_s: float = 1e-3,
        cw_min: int | None = None,
        max_doublings: int | None = None,
        last_stage: int | None = None,
        idle_slots: float = 1.0,
        success_slots: float = 10.0,
        collision_slots: float = 5.0,
        buffer: int | None = None,
        collision_model: Literal["exact", "poisson"] = "exact",
        contention: Literal["load-aware", "saturated"] | None = None,
    ) -> CellularV2V: ...
    def with_arrival_rate(self, arrival_rate: float) -> CellularV2V: ...
    def with_utilisation(self, utilisation: float) -> CellularV2V: ...
    def fixed_point(self) -> tuple[float, float]: ...
    @property
    def others_busy_probability(self) -> float: ...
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
    @property
    def contention(self) -> str: ...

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
    def simulate(self, *, slots: int, seed: int | None = None) -> npt.NDArray[np.float64]: ...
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
    def simulate(self, *, slots: int, seed: int | None = None) -> npt.NDArray[np.float64]: ...
    @property
    def combine(self) -> str: ...
    @property
    def mmwave_share(self) -> float: ...
    @property
    def resolution_s(self) -> float | None: ...

_FloatArray = NDArray[np.float64]
_BoolArray = NDArray[np.bool_]

def network_model(
    network: str | CellularV2V | MmWaveChain | Hybrid,
    *,
    snr_db: float,
    arrival_rate: float,
    n_vehicles: int,
) -> CellularV2V | MmWaveChain | Hybrid:
    """The exact delay model of ``network`` (a kind name or a template object) under the given
    conditions, built by the core's network profile (the one IDC's bound uses); an mmWave
    template without ``hops`` is the one-hop predecessor → follower link."""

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
    @property
    def guard_active(self) -> _BoolArray: ...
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
    """The Intelligent Distance Control (paper's Algorithm 2 with a safety guard).

    ``bound="auto"`` (the default): the shipped surrogate when ``network`` is a kind name or a
    default-parameter object, else the exact model; also ``"surrogate"``, ``"exact"``,
    ``"fixed"`` (with ``delay_bound_s``). An omitted keyword takes ``Idc.defaults()[name]``.
    ``guard``: "message-age" (no contact under any delays), "trust-window" (the guard of
    before, sound only within the bound) or "none" (the paper's algorithm as published).
    """

    def __new__(
        cls,
        *,
        violation_probability: float | None = None,
        k1: float | None = None,
        k2: float | None = None,
        accel: float | None = None,
        decel: float | None = None,
        max_brake: float | None = None,
        v_max: float | None = None,
        horizon_s: float | None = None,
        standstill_m: float | None = None,
        emergency_hold_s: float | None = None,
        guard_margin_m: float | None = None,
        project_relative_speed: bool | None = None,
        bound: str | None = None,
        network: str | CellularV2V | MmWaveChain | Hybrid | None = None,
        delay_bound_s: float | None = None,
        predictor: ConditionPredictors | None = None,
        prediction_threshold: float | None = None,
        guard: str | None = None,
    ) -> Idc: ...
    @staticmethod
    def defaults() -> dict[str, float | bool | str]: ...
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
    @property
    def guard(self) -> str: ...
    @property
    def standstill_m(self) -> float: ...

@final
class Scdc(Controller):
    """SCDC rebuilt from the cited works' descriptions (their equations are not available).

    Sensor only: noisy radar gap and relative speed, PD consensus on the constant-time-headway
    spacing error through a first-order lag; the gains must be string stable.
    """

    def __new__(
        cls,
        *,
        headway_s: float | None = None,
        standstill_m: float | None = None,
        kp: float | None = None,
        kd: float | None = None,
        max_spacing_error_m: float | None = None,
        accel: float | None = None,
        max_brake: float | None = None,
        v_max: float | None = None,
        lag_s: float | None = None,
        sigma_gap_m: float | None = None,
        sigma_speed_ms: float | None = None,
        seed: int | None = None,
    ) -> Scdc: ...
    @staticmethod
    def defaults() -> dict[str, float | int]: ...
    @property
    def string_stability_gain(self) -> float: ...
    @property
    def headway_s(self) -> float: ...
    @property
    def v_max(self) -> float: ...

@final
class Vcdc(Controller):
    """VCDC rebuilt from the cited work's description (its equations are not available).

    Sensor only: a velocity reference saturated to [0, v_max] and to the safe speed from which
    the follower still stops behind a predecessor braking at max_brake (braking at max_brake
    above it), tracked with limited acceleration through a first-order lag; the gains must be
    string stable.
    """

    def __new__(
        cls,
        *,
        headway_s: float | None = None,
        standstill_m: float | None = None,
        kv: float | None = None,
        tracking_s: float | None = None,
        accel: float | None = None,
        max_brake: float | None = None,
        v_max: float | None = None,
        lag_s: float | None = None,
        sigma_gap_m: float | None = None,
        sigma_speed_ms: float | None = None,
        seed: int | None = None,
    ) -> Vcdc: ...
    @staticmethod
    def defaults() -> dict[str, float | int]: ...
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

@final
class ConditionSeries:
    """Piecewise-constant network conditions over a run: piece k is in force from ``times[k]``
    until the next piece (the first also before its time); a time t falls in the last piece
    whose time is at or before t + 1e-9 s."""

    def __new__(
        cls,
        *,
        times: _FloatArray | Sequence[float],
        snr_db: _FloatArray | Sequence[float],
        arrival_rate: _FloatArray | Sequence[float],
        n_vehicles: Sequence[int],
    ) -> ConditionSeries: ...
    def __len__(self) -> int: ...
    def pieces(self, times_s: _FloatArray | Sequence[float]) -> NDArray[np.int64]: ...
    def at(self, time_s: float) -> tuple[float, float, int]: ...

@final
class PlatoonSession:
    """One SUMO run's per-step work: conditions, delays, the leader's command, the controller
    call and the per-step record (``safegap.sumo`` drives it)."""

    RECORD_COLUMNS: ClassVar[tuple[list[str], list[str]]]
    def __new__(
        cls,
        *,
        vehicles: Sequence[str],
        variables: tuple[int, int, int, int],
        lengths: _FloatArray | Sequence[float],
        dt_s: float,
        capacity_steps: int,
        leader_profile: Sequence[tuple[float, float]],
        brake_events: Sequence[tuple[float, float, bool]],
        condition_times: _FloatArray | Sequence[float],
        snr_db: _FloatArray | Sequence[float],
        arrival_rate: _FloatArray | Sequence[float],
        n_vehicles: Sequence[int],
        controller: Controller | None = None,
        delay_pools: Sequence[_FloatArray | Sequence[float]] | None = None,
        piece_pools: Sequence[int | None] | None = None,
        seed: int | None = None,
        loss: tuple[float, float, float, float] | None = None,
        outages: Sequence[tuple[float, float, Sequence[int] | None]] | None = None,
        emergency_routing: str = "follower",
    ) -> PlatoonSession: ...
    def step(
        self, results: dict[str, dict[int, Any]], time_s: float
    ) -> list[tuple[str, float]] | None: ...
    @property
    def leader_command_mps(self) -> float | None: ...
    @property
    def leader_braking_mps2(self) -> float | None: ...
    def record(self) -> dict[str, NDArray[Any]]: ...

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
    n_steps: int, *, seed: int | None = None, params: dict[str, Any] | None = None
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
        order: int | None = None,
        levels: int | None = None,
        zeta: float | None = None,
        hidden: Sequence[int] | None = None,
        seed: int | None = None,
        epochs: int | None = None,
        batch_size: int | None = None,
        learning_rate: float | None = None,
    ) -> MarkovPredictor: ...
    @staticmethod
    def defaults() -> dict[str, float | int | list[int]]: ...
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
        threshold: float | None = None,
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
        order: int | None = None,
        levels: int | None = None,
        zeta: float | None = None,
        hidden: Sequence[int] | None = None,
        seed: int | None = None,
        epochs: int | None = None,
    ) -> ConditionPredictors: ...
    @staticmethod
    def defaults() -> dict[str, float | int | list[int]]: ...
    def fit(self, *, snr_db: _Floats, arrival_rate: _Floats, n_vehicles: _Floats) -> None: ...
    def observe(self, snr_db: float, arrival_rate: float, n_vehicles: int) -> None: ...
    def worst_conditions(
        self,
        snr_db: _Floats,
        arrival_rate: _Floats,
        n_vehicles: _Floats,
        *,
        horizon_steps: int,
        threshold: float | None = None,
    ) -> tuple[float, float, int]: ...
    def worst_conditions_recent(
        self, *, horizon_steps: int, threshold: float | None = None
    ) -> tuple[float, float, int]: ...

# surrogate.rs
_Kind = Literal["cellular", "mmwave", "hybrid"]

class _TrainProgress:
    def start(self, phase: str, total: int) -> None: ...
    def advance(self, k: int) -> None: ...

@final
class Surrogate:
    """The neural surrogate of one network kind's delay bound (conservative; exact fallback or an
    error outside its domain)."""

    @staticmethod
    def default(kind: str = "cellular", *, on_out_of_domain: str = "exact") -> Surrogate: ...
    @staticmethod
    def load(path: str | PathLike[str], *, on_out_of_domain: str = "exact") -> Surrogate: ...
    def save(self, path: str | PathLike[str]) -> None: ...
    @property
    def kind(self) -> str: ...
    @property
    def calibration_margin(self) -> float: ...
    @property
    def on_out_of_domain(self) -> str: ...
    @property
    def domain(self) -> dict[str, tuple[float, float]]: ...
    @property
    def metrics(self) -> dict[str, float]: ...
    @property
    def provenance(self) -> dict[str, Any]: ...
    def delay_bound(
        self,
        *,
        kind: str,
        epsilon: float,
        arrival_rate: float,
        n_vehicles: int,
        snr_db: float | None = None,
        mmwave_share: float | None = None,
    ) -> float: ...
    def exact_delay_bound(
        self,
        *,
        kind: str,
        epsilon: float,
        arrival_rate: float,
        n_vehicles: int,
        snr_db: float | None = None,
        mmwave_share: float | None = None,
    ) -> float: ...
    def delay_bound_batch(
        self,
        *,
        kind: str,
        epsilon: ArrayLike,
        arrival_rate: ArrayLike,
        n_vehicles: ArrayLike,
        snr_db: ArrayLike | None = None,
        mmwave_share: ArrayLike | None = None,
    ) -> NDArray[np.float64]: ...

def train_surrogate(
    kind: str,
    out: str | PathLike[str],
    *,
    points: int | None = None,
    seed: int | None = None,
    command: str = "",
    progress: _TrainProgress | None = None,
) -> dict[str, float]: ...

_StreamRow = tuple[float, float, float, float, float, float]

def zipper_caps(
    merging: Sequence[_StreamRow],
    target: Sequence[_StreamRow],
    kept: Sequence[int | None],
    dt_s: float,
) -> tuple[list[float], list[float], list[int | None]]:
    """The zipper at one merge lane for one step: each stream's vehicles as (front_m,
    speed_mps, length_m, min_gap_m, headway_s, decel_mps2); ``kept[i]`` last step's yielder of
    merging vehicle i (an index into ``target``) or None, or empty. Returns each merging
    vehicle's and each target-lane vehicle's speed cap (inf: none) and each merging vehicle's
    yielder. The formulas: ``src/control/merge.rs``."""

HANDOVER_MARGIN_M: float

def handover_reach(speed_mps: float, decel_mps2: float, dt_s: float) -> float:
    """How far ahead of a vehicle the road hands it to SUMO, m: v²/(2b) + 2·v·dt +
    ``HANDOVER_MARGIN_M`` (``src/control/traffic.rs``)."""

@final
class TrafficSession:
    """The per-step work of the SUMO plugin: platoons formed from the traffic, one call per
    step for every controlled vehicle (``safegap.sumo.PlatoonControl`` drives it)."""

    MODES: ClassVar[list[str]]
    RECORD_COLUMNS: ClassVar[list[str]]
    def __new__(
        cls,
        *,
        variables: tuple[Any, Any, Any, Any, Any, Any, Any] | Sequence[Any],
        dt_s: float,
        controller: Controller,
        sensor_range_m: float = 200.0,
        conditions: str = "traffic",
        snr_db: float = 20.0,
        beacon_rate_hz: float = 10.0,
        comm_range_m: float = 300.0,
        condition_times: ArrayLike | None = None,
        condition_snr_db: ArrayLike | None = None,
        condition_arrival_rate: ArrayLike | None = None,
        condition_n_vehicles: Sequence[int] | None = None,
        network: str | CellularV2V | MmWaveChain | Hybrid | None = None,
        delays: bool = True,
        delay_samples: int,
        saturated: bool = False,
        seed: int | None = None,
        record: bool = True,
    ) -> TrafficSession: ...
    def add(self, vehicle: str, length_m: float, min_gap_m: float, decel_mps2: float) -> None: ...
    def remove(self, vehicle: str) -> bool: ...
    def __contains__(self, vehicle: str, /) -> bool: ...
    def __len__(self) -> int: ...
    def step(
        self,
        results: Mapping[str, Mapping[int, Any]],
        time_s: float,
        speed_of: Callable[[str], float] | None = None,
        leader_of: Callable[[str, float], tuple[str, float] | None] | None = None,
        speed_caps: Mapping[str, float] | None = None,
        limit_of: Callable[[str], float] | None = None,
        handed_over: Mapping[str, str] | None = None,
        next_edge: Callable[[str], str | None] | None = None,
    ) -> tuple[
        list[str],
        list[float],
        list[str],
        list[str],
        list[tuple[str, str]],
        list[str],
        list[tuple[str, float]],
    ]: ...
    def watch_road(
        self,
        *,
        inside: Sequence[str],
        to_stop_line: Mapping[str, tuple[float, float]],
        lane_ends: Mapping[str, tuple[float, set[str] | frozenset[str]]],
        lane: Any,
        lane_position: Any,
    ) -> None: ...
    @property
    def handover_steps(self) -> dict[str, int]: ...
    @property
    def failures(self) -> tuple[int, str | None]: ...
    @property
    def formations(self) -> int: ...
    @property
    def platoons(self) -> int: ...
    @property
    def delay_pools(self) -> int: ...
    def last_step(self) -> tuple[list[str], list[float], list[float], list[int]]: ...
    def record(self) -> dict[str, Any]: ...
