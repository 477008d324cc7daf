//! `safegap.MmWaveChain`: forwarding to [`crate::network::MmWaveChain`].

use numpy::PyArray1;
use pyo3::prelude::*;

use crate::error::Error;
use crate::montecarlo;
use crate::network::mmwave::{ChainKernel, HopCombination, N_VEHICLES_RANGE};
use crate::network::{MmWaveChain, MmWaveParams};
use crate::python::convert::{self, in_range, to_usize};

/// The multi-hop full-duplex mmWave chain bound (see the Rust `MmWaveChain`).
#[pyclass(frozen, name = "MmWaveChain", module = "safegap._core")]
pub struct PyMmWaveChain {
    pub(crate) inner: MmWaveChain,
}

#[pymethods]
impl PyMmWaveChain {
    #[new]
    #[pyo3(signature = (
        *, n_vehicles, arrival_rate, packet_bits = 2400.0, slot_s = 0.125e-3,
        symbols_per_slot = 12_500.0, snr_db = 20.0, reference_m = 5.0, link_m = 5.0,
        path_loss_exponent = 2.0, shadowing_db = 5.8, self_interference = 0.01, hops = None,
        cross_traffic = true, kernel = "exact", heterogeneous = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n_vehicles: &Bound<'_, PyAny>,
        arrival_rate: f64,
        packet_bits: f64,
        slot_s: f64,
        symbols_per_slot: f64,
        snr_db: f64,
        reference_m: f64,
        link_m: f64,
        path_loss_exponent: f64,
        shadowing_db: f64,
        self_interference: f64,
        hops: Option<&Bound<'_, PyAny>>,
        cross_traffic: bool,
        kernel: &str,
        heterogeneous: Option<&str>,
    ) -> PyResult<Self> {
        let kernel = match kernel {
            "exact" => ChainKernel::Exact,
            "yang" => ChainKernel::Yang,
            other => return Err(Error::invalid("kernel", other, "\"exact\" or \"yang\"").into()),
        };
        let combination = match heterogeneous {
            None => None,
            Some("product") => Some(HopCombination::Product),
            Some("worst") => Some(HopCombination::WorstHop),
            Some(other) => {
                return Err(Error::invalid(
                    "heterogeneous",
                    other,
                    "\"product\", \"worst\" or None",
                )
                .into())
            }
        };
        let n_vehicles = to_usize("n_vehicles", n_vehicles, in_range(N_VEHICLES_RANGE))?;
        let params = MmWaveParams {
            n_vehicles,
            arrival_rate,
            packet_bits,
            slot_s,
            symbols_per_slot,
            snr_db,
            reference_m,
            link_m,
            path_loss_exponent,
            shadowing_db,
            self_interference,
            hops: hops
                .map(|h| to_usize("hops", h, in_range((1, n_vehicles - 1))))
                .transpose()?,
            cross_traffic,
            kernel,
            combination,
        };
        Ok(PyMmWaveChain {
            inner: MmWaveChain::new(params)?,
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

    /// Simulated virtual delays (s) at every slot boundary of `slots` slots.
    #[pyo3(signature = (*, slots, seed = None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        slots: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let inner = &self.inner;
        convert::simulate_slots(py, slots, seed, |slots, seed| {
            montecarlo::mmwave::simulate(inner, slots, seed)
        })
    }

    /// q̂(θ) = E[e^{−θC}] of a relay hop, θ in 1/bit.
    fn qhat(&self, theta: f64) -> PyResult<f64> {
        Ok(self.inner.qhat(theta)?)
    }

    /// Hops of the tagged path.
    #[getter]
    fn hops(&self) -> usize {
        self.inner.hops().len()
    }

    /// Vehicles in the platoon.
    #[getter]
    fn n_vehicles(&self) -> usize {
        self.inner.params().n_vehicles
    }

    /// Packets per second per vehicle.
    #[getter]
    fn arrival_rate(&self) -> f64 {
        self.inner.params().arrival_rate
    }

    /// Seconds per slot.
    #[getter]
    fn slot_s(&self) -> f64 {
        self.inner.params().slot_s
    }

    /// The largest hop utilisation (offered bits / mean capacity).
    #[getter]
    fn utilisation(&self) -> f64 {
        self.inner.utilisation()
    }

    fn __repr__(&self) -> String {
        let p = self.inner.params();
        format!(
            "MmWaveChain(n_vehicles={}, arrival_rate={}, hops={}, snr_db={}, shadowing_db={}, \
             cross_traffic={}, kernel={:?}, heterogeneous={:?})",
            p.n_vehicles,
            p.arrival_rate,
            self.inner.hops().len(),
            p.snr_db,
            p.shadowing_db,
            if p.cross_traffic { "True" } else { "False" },
            match p.kernel {
                ChainKernel::Exact => "exact",
                ChainKernel::Yang => "yang",
            },
            match self.inner.combination() {
                HopCombination::Product => "product",
                HopCombination::WorstHop => "worst",
            },
        )
    }
}

/// Adds the mmWave class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMmWaveChain>()
}
