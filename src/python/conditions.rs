//! Binding of the network-condition series of a run (`crate::control::ConditionSeries`): the one
//! look-up rule of conditions over time, for the SUMO session and for Python alike.

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;

use super::convert::{count, f64_vec};
use crate::control::{ConditionSeries, Conditions};
use crate::Error;

/// A [`ConditionSeries`] from the Python arrays of its pieces (times, SNR, arrival rate, vehicle
/// counts), with errors naming the arrays.
pub fn condition_series(
    condition_times: &Bound<'_, PyAny>,
    snr_db: &Bound<'_, PyAny>,
    arrival_rate: &Bound<'_, PyAny>,
    n_vehicles: &[Bound<'_, PyAny>],
) -> PyResult<ConditionSeries> {
    let (times, snr, rate) = (
        f64_vec(condition_times)?,
        f64_vec(snr_db)?,
        f64_vec(arrival_rate)?,
    );
    if snr.len() != times.len() || rate.len() != times.len() || n_vehicles.len() != times.len() {
        return Err(Error::invalid(
            "snr_db, arrival_rate, n_vehicles",
            format!(
                "lengths {}, {}, {}",
                snr.len(),
                rate.len(),
                n_vehicles.len()
            ),
            format!(
                "{} entries each, one per entry of condition_times",
                times.len()
            ),
        )
        .into());
    }
    let conditions = (0..times.len())
        .map(|k| {
            let n = count("n_vehicles", &n_vehicles[k], "an integer >= 1")?;
            Conditions::new(snr[k], rate[k], n)
        })
        .collect::<crate::Result<Vec<_>>>()?;
    Ok(ConditionSeries::new(times, conditions)?)
}

/// Piecewise-constant network conditions over a run: piece k is in force from `times[k]` until
/// the next piece (the first piece also before its time); a time t falls in the last piece
/// whose time is at or before t + 10⁻⁹ s.
#[pyclass(module = "safegap._core", name = "ConditionSeries", frozen)]
pub struct PyConditionSeries {
    inner: ConditionSeries,
}

#[pymethods]
impl PyConditionSeries {
    #[new]
    #[pyo3(signature = (*, times, snr_db, arrival_rate, n_vehicles))]
    fn new(
        times: &Bound<'_, PyAny>,
        snr_db: &Bound<'_, PyAny>,
        arrival_rate: &Bound<'_, PyAny>,
        n_vehicles: Vec<Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(PyConditionSeries {
            inner: condition_series(times, snr_db, arrival_rate, &n_vehicles)?,
        })
    }

    /// The number of pieces.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The piece in force at each of `times_s` (a numpy array of indices).
    fn pieces<'py>(
        &self,
        py: Python<'py>,
        times_s: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let times = f64_vec(times_s)?;
        let pieces: Vec<i64> = times
            .iter()
            .map(|&t| i64::try_from(self.inner.piece_at(t)).unwrap_or(i64::MAX))
            .collect();
        Ok(pieces.into_pyarray(py))
    }

    /// `(snr_db, arrival_rate, n_vehicles)` in force at `time_s`.
    fn at(&self, time_s: f64) -> (f64, f64, usize) {
        let c = self.inner.conditions(self.inner.piece_at(time_s));
        (c.snr_db, c.arrival_rate, c.n_vehicles)
    }
}

/// Adds the condition-series class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyConditionSeries>()
}
