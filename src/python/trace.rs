//! Binding of the trace generator and the column check (`safegap.traces` does the file I/O).

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{self, f64_vec, in_range, json_to_py, py_to_json, to_usize};
use crate::trace::{check_columns, generate, TraceParams, N_STEPS_RANGE};
use crate::Error;

/// The generator's default parameters, as a dict.
#[pyfunction]
fn default_trace_params(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    let value = serde_json::to_value(TraceParams::default()).expect("params serialise");
    json_to_py(py, &value)
}

/// A generated trace as a dict of numpy arrays (and the weather names as a list).
#[pyfunction]
#[pyo3(signature = (n_steps, *, seed = None, params = None))]
fn generate_trace<'py>(
    py: Python<'py>,
    n_steps: &Bound<'_, PyAny>,
    seed: Option<&Bound<'_, PyAny>>,
    params: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let n_steps = to_usize("n_steps", n_steps, in_range(N_STEPS_RANGE))?;
    let seed = seed.map(convert::seed).transpose()?.unwrap_or(0);
    let params: TraceParams = match params {
        None => TraceParams::default(),
        Some(p) => serde_json::from_value(py_to_json(p)?).map_err(|e| {
            Error::invalid(
                "params",
                e.to_string(),
                "fields of default_trace_params() with values of the same types",
            )
        })?,
    };
    let trace = py.detach(|| generate(&params, n_steps, seed))?;
    let out = PyDict::new(py);
    out.set_item("time_s", trace.time_s.into_pyarray(py))?;
    out.set_item("snr_db", trace.snr_db.into_pyarray(py))?;
    out.set_item("arrival_rate", trace.arrival_rate.into_pyarray(py))?;
    let n: Vec<i64> = trace.n_vehicles.iter().map(|&v| i64::from(v)).collect();
    let n: Bound<'py, PyArray1<i64>> = n.into_pyarray(py);
    out.set_item("n_vehicles", n)?;
    let weather: Vec<&str> = trace.weather.iter().map(|w| w.name()).collect();
    out.set_item("weather", weather)?;
    Ok(out)
}

/// The first defect of trace columns as (column, row, value, expected), or None when valid.
#[pyfunction]
fn check_trace_columns(
    time_s: &Bound<'_, PyAny>,
    snr_db: &Bound<'_, PyAny>,
    arrival_rate: &Bound<'_, PyAny>,
    n_vehicles: &Bound<'_, PyAny>,
) -> PyResult<Option<(String, usize, String, String)>> {
    let (t, s, r, n) = (
        f64_vec(time_s)?,
        f64_vec(snr_db)?,
        f64_vec(arrival_rate)?,
        f64_vec(n_vehicles)?,
    );
    Ok(check_columns(&t, &s, &r, &n).map(|d| (d.column.to_string(), d.row, d.value, d.expected)))
}

/// Adds the functions to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(default_trace_params, m)?)?;
    m.add_function(wrap_pyfunction!(generate_trace, m)?)?;
    m.add_function(wrap_pyfunction!(check_trace_columns, m)?)?;
    Ok(())
}
