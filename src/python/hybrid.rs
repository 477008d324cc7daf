//! `safegap.Hybrid`: forwarding to [`crate::network::hybrid::HybridNetwork`].

use numpy::PyArray1;
use pyo3::prelude::*;

use crate::error::Error;
use crate::montecarlo;
use crate::network::hybrid::{Combine, HybridNetwork};
use crate::network::DelayModel;
use crate::python::cellular::PyCellularV2V;
use crate::python::convert;
use crate::python::mmwave::PyMmWaveChain;

/// The hybrid cellular + mmWave network (see the Rust `HybridNetwork`).
#[pyclass(frozen, name = "Hybrid", module = "safegap._core")]
pub struct PyHybrid {
    pub(crate) inner: HybridNetwork,
    pub(crate) share: f64,
    pub(crate) combine: Combine,
}

#[pymethods]
impl PyHybrid {
    #[new]
    #[pyo3(signature = (*, cellular, mmwave, mmwave_share = 0.5, combine = "split"))]
    fn new(
        cellular: PyRef<'_, PyCellularV2V>,
        mmwave: PyRef<'_, PyMmWaveChain>,
        mmwave_share: f64,
        combine: &str,
    ) -> PyResult<Self> {
        let combine = match combine {
            "split" => Combine::Split,
            "parallel" => Combine::Parallel,
            other => {
                return Err(Error::invalid("combine", other, "\"split\" or \"parallel\"").into())
            }
        };
        Ok(PyHybrid {
            inner: HybridNetwork::new(&cellular.inner, &mmwave.inner, mmwave_share, combine)?,
            share: mmwave_share,
            combine,
        })
    }

    /// ε(d) ≥ P(D > d) for a delay in seconds (float or numpy array).
    fn violation_probability<'py>(
        &self,
        py: Python<'py>,
        delay_s: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        convert::violation_probability(py, &self.inner, delay_s)
    }

    /// The smallest delay (s) whose violation probability is at most `epsilon`.
    fn delay_bound(&self, py: Python<'_>, epsilon: f64) -> PyResult<f64> {
        convert::delay_bound(py, &self.inner, epsilon)
    }

    /// Upper bound on the mean delay (s).
    #[getter]
    fn mean_delay_bound_s(&self, py: Python<'_>) -> PyResult<f64> {
        convert::mean_delay_bound_s(py, &self.inner)
    }

    /// Simulated delays (s): `slots` mmWave slots (split) or common steps (parallel).
    #[pyo3(signature = (*, slots, seed = None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        slots: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let inner = &self.inner;
        convert::simulate_slots(py, slots, seed, |slots, seed| {
            montecarlo::hybrid::simulate(inner, slots, seed)
        })
    }

    /// "split" or "parallel".
    #[getter]
    fn combine(&self) -> &'static str {
        match self.combine {
            Combine::Split => "split",
            Combine::Parallel => "parallel",
        }
    }

    /// The mmWave share φ (used by "split").
    #[getter]
    fn mmwave_share(&self) -> f64 {
        self.share
    }

    /// Seconds per step of a slotted bound ("parallel"), else None.
    #[getter]
    fn resolution_s(&self) -> Option<f64> {
        self.inner.resolution_s()
    }

    fn __repr__(&self) -> String {
        format!(
            "Hybrid(mmwave_share={}, combine={:?})",
            self.share,
            self.combine()
        )
    }
}

/// Adds the hybrid class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyHybrid>()
}
