//! `safegap.CellularV2V`: the cellular V2V delay model and its simulator. Conversions only; the
//! model is [`crate::network::cellular`].

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;

use crate::error::{check, Result};
use crate::montecarlo::cellular::{simulate, MAX_PACKETS};
use crate::network::cellular::{
    check_count, BoundMethod, CellularParams, CellularV2V, CollisionModel, Contention,
};
use crate::network::DelayModel;

use super::convert::{self, checked_i64, count, map_scalar_or_array};

/// Random access with exponential back-off: delay bounds (MGF or Hoeffding) and a simulator.
///
/// `contention`: `"load-aware"` (default; the others busy with the probability of the joint
/// fixed point, DESIGN §15) or `"saturated"` (the others always backlogged: the worst case, the
/// paper's model).
#[pyclass(name = "CellularV2V", module = "safegap._core", frozen)]
pub struct PyCellularV2V {
    pub(crate) inner: CellularV2V,
}

fn method(name: &str) -> Result<BoundMethod> {
    name.parse()
}

#[pymethods]
impl PyCellularV2V {
    #[new]
    #[pyo3(signature = (
        *, n_vehicles, arrival_rate, slot_s = 1e-3, cw_min = None, max_doublings = None,
        last_stage = None, idle_slots = 1.0, success_slots = 10.0, collision_slots = 5.0,
        buffer = None, collision_model = "exact", contention = None
    ))]
    #[expect(
        clippy::too_many_arguments,
        reason = "mirrors the keyword-only Python signature"
    )]
    fn new(
        n_vehicles: &Bound<'_, PyAny>,
        arrival_rate: f64,
        slot_s: f64,
        cw_min: Option<&Bound<'_, PyAny>>,
        max_doublings: Option<&Bound<'_, PyAny>>,
        last_stage: Option<&Bound<'_, PyAny>>,
        idle_slots: f64,
        success_slots: f64,
        collision_slots: f64,
        buffer: Option<&Bound<'_, PyAny>>,
        collision_model: &str,
        contention: Option<&str>,
    ) -> PyResult<Self> {
        let d = CellularParams::default();
        let params = CellularParams {
            n_vehicles: checked_i64("n_vehicles", n_vehicles, check_count)?,
            arrival_rate,
            slot_s,
            cw_min: cw_min
                .map(|v| checked_i64("cw_min", v, check_count))
                .transpose()?
                .unwrap_or(d.cw_min),
            max_doublings: max_doublings
                .map(|v| checked_i64("max_doublings", v, check_count))
                .transpose()?
                .unwrap_or(d.max_doublings),
            last_stage: last_stage
                .map(|v| checked_i64("last_stage", v, check_count))
                .transpose()?
                .unwrap_or(d.last_stage),
            idle_slots,
            success_slots,
            collision_slots,
            buffer: buffer
                .map(|v| checked_i64("buffer", v, check_count))
                .transpose()?
                .unwrap_or(d.buffer),
            collision_model: collision_model.parse::<CollisionModel>()?,
            contention: contention
                .map(str::parse::<Contention>)
                .transpose()?
                .unwrap_or(d.contention),
        };
        Ok(PyCellularV2V {
            inner: CellularV2V::new(params)?,
        })
    }

    /// The same model at another arrival rate (packets/s per vehicle).
    fn with_arrival_rate(&self, arrival_rate: f64) -> PyResult<Self> {
        Ok(PyCellularV2V {
            inner: self.inner.with_arrival_rate(arrival_rate)?,
        })
    }

    /// `(p_collision, p_attempt)` of the back-off fixed point (load-aware: the joint point with
    /// `others_busy_probability`).
    fn fixed_point(&self) -> (f64, f64) {
        self.inner.fixed_point()
    }

    /// ρ_o: probability that another station is backlogged while this one is (1 when saturated).
    #[getter]
    fn others_busy_probability(&self) -> f64 {
        self.inner.others_busy_probability()
    }

    /// The same model at the arrival rate giving utilisation λ·E[δ] = `utilisation`.
    fn with_utilisation(&self, utilisation: f64) -> PyResult<Self> {
        Ok(PyCellularV2V {
            inner: self.inner.with_utilisation(utilisation)?,
        })
    }

    #[getter]
    fn service_time_mean_s(&self) -> f64 {
        self.inner.service_time_mean_s()
    }

    #[getter]
    fn service_time_var_s2(&self) -> f64 {
        self.inner.service_time_var_s2()
    }

    #[getter]
    fn loss_probability(&self) -> f64 {
        self.inner.loss_probability()
    }

    #[getter]
    fn utilisation(&self) -> f64 {
        self.inner.utilisation()
    }

    #[getter]
    fn slot_success_probability(&self) -> f64 {
        self.inner.slot_success_probability()
    }

    #[getter]
    fn mean_delay_s(&self) -> PyResult<f64> {
        Ok(self.inner.mean_delay_s()?)
    }

    #[getter]
    fn mean_delay_bound_s(&self) -> PyResult<f64> {
        Ok(self.inner.mean_delay_bound_s()?)
    }

    /// ∫ min(1, ε(d)) dd for the given method, seconds.
    #[pyo3(signature = (method = "mgf"))]
    fn mean_delay_bound(&self, py: Python<'_>, method: &str) -> PyResult<f64> {
        let m = self::method(method)?;
        Ok(py.detach(|| self.inner.mean_delay_bound_with(m))?)
    }

    /// ε(d) for a delay in seconds (float or numpy array).
    #[pyo3(signature = (delay_s, method = "mgf"))]
    fn violation_probability<'py>(
        &self,
        py: Python<'py>,
        delay_s: &Bound<'py, PyAny>,
        method: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self::method(method)?;
        let inner = &self.inner;
        map_scalar_or_array(py, delay_s, move |d| inner.violation_probability_with(m, d))
    }

    /// The smallest delay (seconds) whose violation probability is at most `epsilon`.
    #[pyo3(signature = (epsilon, method = "mgf"))]
    fn delay_bound(&self, epsilon: f64, method: &str) -> PyResult<f64> {
        Ok(self
            .inner
            .delay_bound_with(self::method(method)?, epsilon)?)
    }

    /// Per-packet delays (seconds) of delivered packets from the discrete-event simulator.
    ///
    /// `packets` delays are returned after a warm-up of `packets // 10` discarded deliveries.
    /// `saturated=False`: every station has Poisson arrivals and all stations' packets are
    /// recorded (they are exchangeable). `saturated=True`: the other n − 1 stations always have
    /// a packet (the worst case, which `contention="saturated"` assumes) and only the tagged
    /// station is recorded.
    #[pyo3(signature = (*, packets, seed, saturated = false))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        packets: &Bound<'py, PyAny>,
        seed: &Bound<'py, PyAny>,
        saturated: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let packets = count(
            "packets",
            packets,
            &format!("an integer in [1, {MAX_PACKETS}]"),
        )?;
        check::int_in("packets", packets, 1, MAX_PACKETS)?;
        let seed = convert::seed(seed)?;
        let params = self.inner.params().clone();
        let sample = py.detach(|| simulate(&params, packets, seed, saturated))?;
        Ok(sample.delays_s.into_pyarray(py))
    }

    #[getter]
    fn n_vehicles(&self) -> usize {
        self.inner.params().n_vehicles
    }

    #[getter]
    fn arrival_rate(&self) -> f64 {
        self.inner.params().arrival_rate
    }

    #[getter]
    fn slot_s(&self) -> f64 {
        self.inner.params().slot_s
    }

    #[getter]
    fn cw_min(&self) -> usize {
        self.inner.params().cw_min
    }

    #[getter]
    fn max_doublings(&self) -> usize {
        self.inner.params().max_doublings
    }

    #[getter]
    fn last_stage(&self) -> usize {
        self.inner.params().last_stage
    }

    #[getter]
    fn idle_slots(&self) -> f64 {
        self.inner.params().idle_slots
    }

    #[getter]
    fn success_slots(&self) -> f64 {
        self.inner.params().success_slots
    }

    #[getter]
    fn collision_slots(&self) -> f64 {
        self.inner.params().collision_slots
    }

    #[getter]
    fn buffer(&self) -> usize {
        self.inner.params().buffer
    }

    #[getter]
    fn collision_model(&self) -> &'static str {
        self.inner.params().collision_model.name()
    }

    #[getter]
    fn contention(&self) -> &'static str {
        self.inner.params().contention.name()
    }

    fn __repr__(&self) -> String {
        self.inner.params().to_string()
    }
}

/// Adds the cellular classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCellularV2V>()
}
