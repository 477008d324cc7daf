//! Python wrappers of the controllers, the safe distance and the point-mass platoon.
//! Conversions only: every decision is made in `crate::control`.

use std::sync::{Arc, Mutex};

use numpy::ndarray::{ArrayD, Zip};
use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyReadonlyArray1};
use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::control::{
    self, BoundChoice, BoundProvider, ConditionForecast, Conditions, EmergencyRouting, Guard, Idc,
    IdcParams, NoForecast, PredictorForecast, Scdc, ScdcParams, SensorParams, StepInput, Vcdc,
    VcdcParams,
};
use crate::network::hybrid::{Combine, HybridNetwork};
use crate::network::NetworkProfile;
use crate::predict::DEFAULT_THRESHOLD;
use crate::python::cellular::PyCellularV2V;
use crate::python::convert;
use crate::python::hybrid::PyHybrid;
use crate::python::mmwave::PyMmWaveChain;
use crate::python::predict::PyConditionPredictors;
use crate::python::surrogate::data_dir;
use crate::surrogate::{shipped_file_name, Surrogate};
use crate::Error;

/// `safe_distance(v_follower, v_predecessor, delay_s, *, b_follower, b_predecessor,
/// standstill_m=2.0)`, numpy broadcasting over the first three arguments.
#[pyfunction]
#[pyo3(signature = (v_follower, v_predecessor, delay_s, *, b_follower, b_predecessor, standstill_m = 2.0))]
fn safe_distance<'py>(
    py: Python<'py>,
    v_follower: &Bound<'py, PyAny>,
    v_predecessor: &Bound<'py, PyAny>,
    delay_s: &Bound<'py, PyAny>,
    b_follower: f64,
    b_predecessor: f64,
    standstill_m: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let as_f64 = |x: &Bound<'py, PyAny>| np.call_method1("asarray", (x, "float64"));
    let arrays = np.call_method1(
        "broadcast_arrays",
        (
            as_f64(v_follower)?,
            as_f64(v_predecessor)?,
            as_f64(delay_s)?,
        ),
    )?;
    let vf: PyReadonlyArrayDyn<'py, f64> = arrays.get_item(0)?.extract()?;
    let vp: PyReadonlyArrayDyn<'py, f64> = arrays.get_item(1)?.extract()?;
    let d: PyReadonlyArrayDyn<'py, f64> = arrays.get_item(2)?.extract()?;
    let scalar = vf.ndim() == 0;
    let (vf, vp, d) = (
        vf.as_array().to_owned(),
        vp.as_array().to_owned(),
        d.as_array().to_owned(),
    );
    let out =
        py.detach(|| -> crate::Result<ArrayD<f64>> {
            let mut first_error = None;
            let out = Zip::from(&vf).and(&vp).and(&d).map_collect(|&a, &b, &c| {
                match control::safe_distance(a, b, c, b_follower, b_predecessor, standstill_m) {
                    Ok(s) => s,
                    Err(e) => {
                        first_error.get_or_insert(e);
                        f64::NAN
                    }
                }
            });
            match first_error {
                Some(e) => Err(e),
                None => Ok(out),
            }
        })?;
    if scalar {
        let value = out.iter().next().copied().unwrap_or(f64::NAN);
        return Ok(value.into_pyobject(py)?.into_any());
    }
    let array: Bound<'py, PyArrayDyn<f64>> = out.into_pyarray(py);
    Ok(array.into_any())
}

/// One step's decision; every attribute is a numpy array with one entry per vehicle.
#[pyclass(module = "safegap._core", name = "Decision", frozen)]
pub struct PyDecision {
    inner: control::Decision,
}

#[pymethods]
impl PyDecision {
    #[getter]
    fn speed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.speed)
    }
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.acceleration)
    }
    #[getter]
    fn gap<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.gap)
    }
    #[getter]
    fn safe_distance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.safe_distance)
    }
    #[getter]
    fn delay_bound<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.delay_bound)
    }
    #[getter]
    fn emergency_braking<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, &self.inner.emergency_braking)
    }
    #[getter]
    fn guard_active<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, &self.inner.guard_active)
    }
    fn __len__(&self) -> usize {
        self.inner.speed.len()
    }
    fn __repr__(&self) -> String {
        format!("Decision(n_vehicles={})", self.inner.speed.len())
    }
}

/// Owned copies of the per-step arrays, so the step runs without the GIL.
struct OwnedStep {
    positions: Vec<f64>,
    speeds: Vec<f64>,
    accelerations: Vec<f64>,
    lengths: Vec<f64>,
    beacon_delays_s: Vec<f64>,
    emergency: Vec<bool>,
    emergency_delays_s: Vec<f64>,
}

fn to_vec(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

fn opt_vec(a: Option<PyReadonlyArray1<'_, f64>>) -> Vec<f64> {
    a.map(|a| to_vec(&a)).unwrap_or_default()
}

fn conditions(
    snr_db: f64,
    arrival_rate: f64,
    n_vehicles: &Bound<'_, PyAny>,
) -> crate::Result<Conditions> {
    convert::to_usize("n_vehicles", n_vehicles, |_, n| {
        Conditions::new(snr_db, arrival_rate, n)
    })
}

/// The base class of every controller: `step` and `reset` live here once.
///
/// The controller is shared (`Arc`) so that a `PlatoonSession` can drive the same object.
#[pyclass(module = "safegap._core", name = "Controller", subclass, frozen)]
pub struct PyController {
    inner: Arc<Mutex<Box<dyn control::Controller>>>,
}

impl PyController {
    fn new(inner: Box<dyn control::Controller>) -> Self {
        PyController {
            inner: Arc::new(Mutex::new(inner)),
        }
    }

    /// The base part of a controller subclass (Idc, Scdc, Vcdc) stepping `ctrl`.
    fn base(ctrl: impl control::Controller + 'static) -> PyClassInitializer<Self> {
        PyClassInitializer::from(PyController::new(Box::new(ctrl)))
    }

    /// A handle on this controller for a session: its steps are this object's steps.
    pub(crate) fn shared(&self) -> Box<dyn control::Controller> {
        Box::new(Arc::clone(&self.inner))
    }

    fn run(
        &self,
        owned: &OwnedStep,
        time_s: f64,
        dt_s: f64,
        c: Conditions,
    ) -> crate::Result<control::Decision> {
        let input = StepInput {
            positions: &owned.positions,
            speeds: &owned.speeds,
            accelerations: &owned.accelerations,
            lengths: &owned.lengths,
            time_s,
            dt_s,
            conditions: c,
            beacon_delays_s: &owned.beacon_delays_s,
            emergency: &owned.emergency,
            emergency_delays_s: &owned.emergency_delays_s,
            emergency_routing: EmergencyRouting::Follower,
            emergency_receive_delays_s: &[],
        };
        let mut ctrl = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        ctrl.step(&input)
    }
}

#[pymethods]
impl PyController {
    #[pyo3(signature = (positions, speeds, accelerations, lengths, *, time_s, dt_s, snr_db,
        arrival_rate, n_vehicles, beacon_delays_s = None, emergency = None,
        emergency_delays_s = None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        py: Python<'_>,
        positions: PyReadonlyArray1<'_, f64>,
        speeds: PyReadonlyArray1<'_, f64>,
        accelerations: PyReadonlyArray1<'_, f64>,
        lengths: PyReadonlyArray1<'_, f64>,
        time_s: f64,
        dt_s: f64,
        snr_db: f64,
        arrival_rate: f64,
        n_vehicles: &Bound<'_, PyAny>,
        beacon_delays_s: Option<PyReadonlyArray1<'_, f64>>,
        emergency: Option<PyReadonlyArray1<'_, bool>>,
        emergency_delays_s: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<PyDecision> {
        let owned = OwnedStep {
            positions: to_vec(&positions),
            speeds: to_vec(&speeds),
            accelerations: to_vec(&accelerations),
            lengths: to_vec(&lengths),
            beacon_delays_s: opt_vec(beacon_delays_s),
            emergency: emergency
                .map(|a| a.as_array().iter().copied().collect())
                .unwrap_or_default(),
            emergency_delays_s: opt_vec(emergency_delays_s),
        };
        let c = conditions(snr_db, arrival_rate, n_vehicles)?;
        let inner = py.detach(|| self.run(&owned, time_s, dt_s, c))?;
        Ok(PyDecision { inner })
    }

    fn reset(&self) {
        self.inner.lock().unwrap_or_else(|e| e.into_inner()).reset();
    }
}

/// The network profile from IDC's `network=` argument: a kind name (`None` = `"cellular"`), or
/// a `CellularV2V` / `MmWaveChain` / split `Hybrid` object whose parameters become the template
/// (vehicle count, load and SNR are replaced by each step's conditions).
pub(crate) fn network_profile(network: Option<&Bound<'_, PyAny>>) -> PyResult<NetworkProfile> {
    let Some(network) = network else {
        return Ok(NetworkProfile::from_kind("cellular")?);
    };
    if let Ok(kind) = network.extract::<String>() {
        return Ok(NetworkProfile::from_kind(&kind)?);
    }
    if let Ok(model) = network.cast::<PyCellularV2V>() {
        return Ok(NetworkProfile::Cellular(model.get().inner.params().clone()));
    }
    if let Ok(model) = network.cast::<PyMmWaveChain>() {
        return Ok(NetworkProfile::MmWave(model.get().inner.params().clone()));
    }
    if let Ok(model) = network.cast::<PyHybrid>() {
        if let HybridNetwork::Split(split) = &model.get().inner {
            let NetworkProfile::Hybrid {
                cellular, mmwave, ..
            } = NetworkProfile::from_kind("hybrid")?
            else {
                unreachable!("from_kind(\"hybrid\") is a hybrid profile")
            };
            // A component with no traffic (φ = 0 or 1) was not built: its defaults stand in.
            return Ok(NetworkProfile::Hybrid {
                cellular: split.cellular().map_or(cellular, |c| c.params().clone()),
                mmwave: split.mmwave().map_or(mmwave, |m| m.params().clone()),
                mmwave_share: split.share(),
                combine: Combine::Split,
            });
        }
    }
    Err(Error::invalid(
        "network",
        network.repr().map(|r| r.to_string()).unwrap_or_default(),
        "\"cellular\", \"mmwave\", \"hybrid\", a CellularV2V, a MmWaveChain or a split Hybrid \
         (a parallel Hybrid does not keep its cellular parameters)",
    )
    .into())
}

/// Builds the bound provider IDC uses from the Python `bound=` / `network=` arguments; the
/// choice (`auto`: the surrogate only for a default profile) is the core's
/// [`BoundChoice::provider`]. The shipped surrogate is read from `safegap/data/`.
fn bound_provider(
    py: Python<'_>,
    bound: Option<&str>,
    network: Option<&Bound<'_, PyAny>>,
    delay_bound_s: Option<f64>,
) -> PyResult<Arc<dyn BoundProvider>> {
    let choice = BoundChoice::from_name(bound.unwrap_or("auto"), delay_bound_s)?;
    let profile = network_profile(network)?;
    let dir = match choice.resolve(&profile) {
        BoundChoice::Surrogate => data_dir(py)?,
        _ => Default::default(),
    };
    Ok(choice.provider(profile, |kind| {
        Surrogate::load(&dir.join(shipped_file_name(kind)?))
    })?)
}

/// The Intelligent Distance Control (paper's Algorithm 2) with a safety guard.
///
/// `bound="auto"` (the default) uses the shipped neural surrogate of `network`'s kind when
/// `network` is a kind name or a default-parameter object, and the exact model otherwise;
/// `bound="surrogate"` insists on the surrogate ("cellular", "mmwave" or "hybrid"; exact
/// fallback outside its domain); `bound="exact"` the exact SNC model of `network`;
/// `bound="fixed"` a prescribed `delay_bound_s`. Omitted parameters take `Idc.defaults()`.
/// The bound sets the distance IDC plans with. `guard="message-age"` (the default): no contact
/// under any message delays, losses or outages (docs/model.md); `"trust-window"`: the guard of
/// before, sound only while every delay is within the bound; `"none"`: the paper's algorithm as
/// published.
#[pyclass(module = "safegap._core", name = "Idc", extends = PyController, frozen)]
pub struct PyIdc {
    params: IdcParams,
}

#[pymethods]
impl PyIdc {
    #[new]
    #[pyo3(signature = (*, violation_probability = None, k1 = None, k2 = None, accel = None,
        decel = None, max_brake = None, v_max = None, horizon_s = None, standstill_m = None,
        emergency_hold_s = None, guard_margin_m = None, project_relative_speed = None,
        bound = None, network = None, delay_bound_s = None, predictor = None,
        prediction_threshold = None, guard = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        violation_probability: Option<f64>,
        k1: Option<f64>,
        k2: Option<f64>,
        accel: Option<f64>,
        decel: Option<f64>,
        max_brake: Option<f64>,
        v_max: Option<f64>,
        horizon_s: Option<f64>,
        standstill_m: Option<f64>,
        emergency_hold_s: Option<f64>,
        guard_margin_m: Option<f64>,
        project_relative_speed: Option<bool>,
        bound: Option<&str>,
        network: Option<&Bound<'_, PyAny>>,
        delay_bound_s: Option<f64>,
        predictor: Option<&Bound<'_, PyAny>>,
        prediction_threshold: Option<f64>,
        guard: Option<&str>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let d = IdcParams::default();
        let params = IdcParams {
            violation_probability: violation_probability.unwrap_or(d.violation_probability),
            k1: k1.unwrap_or(d.k1),
            k2: k2.unwrap_or(d.k2),
            accel: accel.unwrap_or(d.accel),
            decel: decel.unwrap_or(d.decel),
            max_brake: max_brake.unwrap_or(d.max_brake),
            v_max: v_max.unwrap_or(d.v_max),
            horizon_s: horizon_s.unwrap_or(d.horizon_s),
            standstill_m: standstill_m.unwrap_or(d.standstill_m),
            emergency_hold_s: emergency_hold_s.unwrap_or(d.emergency_hold_s),
            guard_margin_m: guard_margin_m.unwrap_or(d.guard_margin_m),
            project_relative_speed: project_relative_speed.unwrap_or(d.project_relative_speed),
            guard: guard
                .map(str::parse::<Guard>)
                .transpose()?
                .unwrap_or(d.guard),
        };
        let prediction_threshold = prediction_threshold.unwrap_or(DEFAULT_THRESHOLD);
        params.validate()?;
        let forecast: Box<dyn ConditionForecast> = match predictor {
            None => Box::new(NoForecast),
            Some(obj) => match obj.cast::<PyConditionPredictors>() {
                Ok(p) => Box::new(PredictorForecast::new(
                    p.borrow().inner.clone(),
                    prediction_threshold,
                )?),
                Err(_) => {
                    return Err(Error::invalid(
                        "predictor",
                        obj.repr().map(|r| r.to_string()).unwrap_or_default(),
                        "None or a ConditionPredictors (a snapshot is taken: train it first)",
                    )
                    .into())
                }
            },
        };
        let provider = bound_provider(py, bound, network, delay_bound_s)?;
        let idc = Idc::new(params, provider, forecast)?;
        Ok(PyController::base(idc).add_subclass(PyIdc { params }))
    }

    /// The value every omitted keyword takes (the core's `IdcParams::default()`, the default
    /// bound choice and the predictor's threshold).
    #[staticmethod]
    fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = IdcParams::default();
        let out = PyDict::new(py);
        out.set_item("violation_probability", d.violation_probability)?;
        out.set_item("k1", d.k1)?;
        out.set_item("k2", d.k2)?;
        out.set_item("accel", d.accel)?;
        out.set_item("decel", d.decel)?;
        out.set_item("max_brake", d.max_brake)?;
        out.set_item("v_max", d.v_max)?;
        out.set_item("horizon_s", d.horizon_s)?;
        out.set_item("standstill_m", d.standstill_m)?;
        out.set_item("emergency_hold_s", d.emergency_hold_s)?;
        out.set_item("guard_margin_m", d.guard_margin_m)?;
        out.set_item("project_relative_speed", d.project_relative_speed)?;
        out.set_item("bound", BoundChoice::default().name())?;
        out.set_item("prediction_threshold", DEFAULT_THRESHOLD)?;
        out.set_item("guard", d.guard.name())?;
        Ok(out)
    }

    #[getter]
    fn violation_probability(&self) -> f64 {
        self.params.violation_probability
    }
    #[getter]
    fn k1(&self) -> f64 {
        self.params.k1
    }
    #[getter]
    fn k2(&self) -> f64 {
        self.params.k2
    }
    #[getter]
    fn accel(&self) -> f64 {
        self.params.accel
    }
    #[getter]
    fn decel(&self) -> f64 {
        self.params.decel
    }
    #[getter]
    fn max_brake(&self) -> f64 {
        self.params.max_brake
    }
    #[getter]
    fn v_max(&self) -> f64 {
        self.params.v_max
    }
    #[getter]
    fn horizon_s(&self) -> f64 {
        self.params.horizon_s
    }
    #[getter]
    fn guard(&self) -> &'static str {
        self.params.guard.name()
    }
    #[getter]
    fn standstill_m(&self) -> f64 {
        self.params.standstill_m
    }
}

/// The sensor keywords Scdc and Vcdc share, each omitted one from the core's
/// `SensorParams::default()`: `[headway_s, standstill_m, accel, max_brake]`,
/// `[v_max, lag_s, sigma_gap_m, sigma_speed_ms]` and `seed`.
fn sensor_params(
    [headway_s, standstill_m, accel, max_brake]: [Option<f64>; 4],
    [v_max, lag_s, sigma_gap_m, sigma_speed_ms]: [Option<f64>; 4],
    seed: Option<&Bound<'_, PyAny>>,
) -> PyResult<SensorParams> {
    let d = SensorParams::default();
    Ok(SensorParams {
        headway_s: headway_s.unwrap_or(d.headway_s),
        standstill_m: standstill_m.unwrap_or(d.standstill_m),
        accel: accel.unwrap_or(d.accel),
        max_brake: max_brake.unwrap_or(d.max_brake),
        v_max: v_max.unwrap_or(d.v_max),
        lag_s: lag_s.unwrap_or(d.lag_s),
        sigma_gap_m: sigma_gap_m.unwrap_or(d.sigma_gap_m),
        sigma_speed_ms: sigma_speed_ms.unwrap_or(d.sigma_speed_ms),
        seed: seed.map(convert::seed).transpose()?.unwrap_or(d.seed),
    })
}

/// The `defaults()` of a sensor-only controller: `headway_s`, `standstill_m`, the law's `gains`,
/// then the other `SensorParams::default()` fields, in the order of the keywords.
fn sensor_defaults<'py>(py: Python<'py>, gains: &[(&str, f64)]) -> PyResult<Bound<'py, PyDict>> {
    let d = SensorParams::default();
    let out = PyDict::new(py);
    out.set_item("headway_s", d.headway_s)?;
    out.set_item("standstill_m", d.standstill_m)?;
    for (name, value) in gains {
        out.set_item(*name, *value)?;
    }
    out.set_item("accel", d.accel)?;
    out.set_item("max_brake", d.max_brake)?;
    out.set_item("v_max", d.v_max)?;
    out.set_item("lag_s", d.lag_s)?;
    out.set_item("sigma_gap_m", d.sigma_gap_m)?;
    out.set_item("sigma_speed_ms", d.sigma_speed_ms)?;
    out.set_item("seed", d.seed)?;
    Ok(out)
}

/// SCDC, String Constrained Distributed Control — a reconstruction, not the cited controller.
///
/// Rebuilt from the descriptions in Zegers et al. (IEEE TCST 26(5), 2018) and the work it
/// extends, whose equations are not available here (docs/model.md). Sensor only: radar gap and
/// relative speed with seeded Gaussian noise, PD consensus on the constant-time-headway spacing
/// error, saturated, through a first-order lag; gains must be string stable.
#[pyclass(module = "safegap._core", name = "Scdc", extends = PyController, frozen)]
pub struct PyScdc {
    params: ScdcParams,
}

#[pymethods]
impl PyScdc {
    #[new]
    #[pyo3(signature = (*, headway_s = None, standstill_m = None, kp = None, kd = None,
        max_spacing_error_m = None, accel = None, max_brake = None, v_max = None, lag_s = None,
        sigma_gap_m = None, sigma_speed_ms = None, seed = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        headway_s: Option<f64>,
        standstill_m: Option<f64>,
        kp: Option<f64>,
        kd: Option<f64>,
        max_spacing_error_m: Option<f64>,
        accel: Option<f64>,
        max_brake: Option<f64>,
        v_max: Option<f64>,
        lag_s: Option<f64>,
        sigma_gap_m: Option<f64>,
        sigma_speed_ms: Option<f64>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let d = ScdcParams::default();
        let params = ScdcParams {
            sensor: sensor_params(
                [headway_s, standstill_m, accel, max_brake],
                [v_max, lag_s, sigma_gap_m, sigma_speed_ms],
                seed,
            )?,
            kp: kp.unwrap_or(d.kp),
            kd: kd.unwrap_or(d.kd),
            max_spacing_error_m: max_spacing_error_m.unwrap_or(d.max_spacing_error_m),
        };
        Ok(PyController::base(Scdc::new(params)?).add_subclass(PyScdc { params }))
    }

    /// The value every omitted keyword takes (the core's `ScdcParams::default()`).
    #[staticmethod]
    fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = ScdcParams::default();
        let gains = [
            ("kp", d.kp),
            ("kd", d.kd),
            ("max_spacing_error_m", d.max_spacing_error_m),
        ];
        sensor_defaults(py, &gains)
    }

    /// The linearised string-stability gain ‖Γ‖∞ of the gains (≤ 1).
    #[getter]
    fn string_stability_gain(&self) -> f64 {
        self.params.string_stability_gain()
    }
    #[getter]
    fn headway_s(&self) -> f64 {
        self.params.sensor.headway_s
    }
    #[getter]
    fn v_max(&self) -> f64 {
        self.params.sensor.v_max
    }
}

/// VCDC, Velocity Constrained Distributed Control — a reconstruction, not the cited controller.
///
/// Rebuilt from the description in Zegers et al. (IEEE TCST 26(5), 2018), whose equations are
/// not available here (docs/model.md). Sensor only: a velocity reference from the measured
/// predecessor speed and spacing error, saturated to [0, v_max] and to the safe speed from which
/// the follower still stops behind a predecessor braking at max_brake (braking at max_brake
/// above it), tracked with limited acceleration through a first-order lag; gains must be
/// string stable.
#[pyclass(module = "safegap._core", name = "Vcdc", extends = PyController, frozen)]
pub struct PyVcdc {
    params: VcdcParams,
}

#[pymethods]
impl PyVcdc {
    #[new]
    #[pyo3(signature = (*, headway_s = None, standstill_m = None, kv = None, tracking_s = None,
        accel = None, max_brake = None, v_max = None, lag_s = None, sigma_gap_m = None,
        sigma_speed_ms = None, seed = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        headway_s: Option<f64>,
        standstill_m: Option<f64>,
        kv: Option<f64>,
        tracking_s: Option<f64>,
        accel: Option<f64>,
        max_brake: Option<f64>,
        v_max: Option<f64>,
        lag_s: Option<f64>,
        sigma_gap_m: Option<f64>,
        sigma_speed_ms: Option<f64>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let d = VcdcParams::default();
        let params = VcdcParams {
            sensor: sensor_params(
                [headway_s, standstill_m, accel, max_brake],
                [v_max, lag_s, sigma_gap_m, sigma_speed_ms],
                seed,
            )?,
            kv: kv.unwrap_or(d.kv),
            tracking_s: tracking_s.unwrap_or(d.tracking_s),
        };
        Ok(PyController::base(Vcdc::new(params)?).add_subclass(PyVcdc { params }))
    }

    /// The value every omitted keyword takes (the core's `VcdcParams::default()`).
    #[staticmethod]
    fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = VcdcParams::default();
        sensor_defaults(py, &[("kv", d.kv), ("tracking_s", d.tracking_s)])
    }

    /// The linearised string-stability gain ‖Γ‖∞ of the gains (≤ 1).
    #[getter]
    fn string_stability_gain(&self) -> f64 {
        self.params.string_stability_gain()
    }
    #[getter]
    fn headway_s(&self) -> f64 {
        self.params.sensor.headway_s
    }
    #[getter]
    fn v_max(&self) -> f64 {
        self.params.sensor.v_max
    }
}

/// The ballistic point-mass platoon, for quick studies.
#[pyclass(module = "safegap._core", name = "PointMassPlatoon")]
pub struct PyPointMassPlatoon {
    inner: control::PointMassPlatoon,
}

#[pymethods]
impl PyPointMassPlatoon {
    #[new]
    #[pyo3(signature = (n_vehicles, speed, gaps, length_m = 4.5))]
    fn new(
        n_vehicles: &Bound<'_, PyAny>,
        speed: f64,
        gaps: PyReadonlyArray1<'_, f64>,
        length_m: f64,
    ) -> PyResult<Self> {
        let n_vehicles = convert::to_usize("n_vehicles", n_vehicles, convert::at_least(1))?;
        Ok(PyPointMassPlatoon {
            inner: control::PointMassPlatoon::new(n_vehicles, speed, &to_vec(&gaps), length_m)?,
        })
    }

    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.positions)
    }
    #[getter]
    fn speeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.speeds)
    }
    #[getter]
    fn accelerations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.accelerations)
    }
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.lengths)
    }
    #[getter]
    fn time_s(&self) -> f64 {
        self.inner.time_s
    }
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Bumper-to-bumper gaps of the followers (negative: a collision).
    fn gaps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.gaps().into_pyarray(py)
    }

    /// Moves every vehicle one step at its commanded speed.
    fn advance(&mut self, speeds: PyReadonlyArray1<'_, f64>, dt_s: f64) -> PyResult<()> {
        Ok(self.inner.advance(&to_vec(&speeds), dt_s)?)
    }

    /// One closed-loop step with `controller`; the leader takes `leader_speed`.
    #[pyo3(signature = (controller, leader_speed, *, dt_s, snr_db, arrival_rate, n_vehicles,
        beacon_delays_s = None, emergency = None, emergency_delays_s = None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        controller: PyRef<'_, PyController>,
        leader_speed: f64,
        dt_s: f64,
        snr_db: f64,
        arrival_rate: f64,
        n_vehicles: &Bound<'_, PyAny>,
        beacon_delays_s: Option<PyReadonlyArray1<'_, f64>>,
        emergency: Option<PyReadonlyArray1<'_, bool>>,
        emergency_delays_s: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<PyDecision> {
        let c = conditions(snr_db, arrival_rate, n_vehicles)?;
        let beacons = opt_vec(beacon_delays_s);
        let flags: Vec<bool> = emergency
            .map(|a| a.as_array().iter().copied().collect())
            .unwrap_or_default();
        let urgent = opt_vec(emergency_delays_s);
        let ctrl = &*controller;
        let platoon = &mut self.inner;
        let inner = py.detach(|| {
            let mut guard = ctrl.inner.lock().unwrap_or_else(|e| e.into_inner());
            platoon.step(
                guard.as_mut(),
                dt_s,
                c,
                leader_speed,
                &beacons,
                &flags,
                &urgent,
            )
        })?;
        Ok(PyDecision { inner })
    }
}

/// Adds the control classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(safe_distance, m)?)?;
    m.add_class::<PyDecision>()?;
    m.add_class::<PyController>()?;
    m.add_class::<PyIdc>()?;
    m.add_class::<PyScdc>()?;
    m.add_class::<PyVcdc>()?;
    m.add_class::<PyPointMassPlatoon>()?;
    Ok(())
}
