//! Conversions shared by every wrapper: scalar-or-array arguments and numpy results.

use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArrayDyn};
use pyo3::prelude::*;

use crate::Result;

/// Applies `f` to a float, or elementwise to a numpy array (any shape), returning a float or an
/// array of the same shape. The GIL is released while an array is processed.
pub fn map_scalar_or_array<'py>(
    py: Python<'py>,
    value: &Bound<'py, PyAny>,
    f: impl Fn(f64) -> Result<f64> + Send + Sync,
) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(x) = value.extract::<f64>() {
        return Ok(f(x)?.into_pyobject(py)?.into_any());
    }
    let array: PyReadonlyArrayDyn<'py, f64> = value.extract()?;
    let input = array.as_array().to_owned();
    let output = py.detach(|| -> Result<_> {
        let mut out = input;
        for v in out.iter_mut() {
            *v = f(*v)?;
        }
        Ok(out)
    })?;
    let result: Bound<'py, PyArrayDyn<f64>> = output.into_pyarray(py);
    Ok(result.into_any())
}

/// A float sequence from a 1-D numpy float array (fast path) or any sequence of numbers.
pub fn f64_vec(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(array) = value.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
        return Ok(array.as_array().to_vec());
    }
    value.extract::<Vec<f64>>()
}

/// A Python integer argument as a count, or [`crate::Error::InvalidParameter`] naming it with
/// the `expected` range (so a negative count gets the same error as any other bad value).
pub fn count(name: &str, value: i64, expected: &str) -> crate::Result<usize> {
    usize::try_from(value).map_err(|_| crate::Error::invalid(name, value, expected))
}

/// A non-negative Python integer as `usize` (see [`count`]).
pub fn to_usize(name: &str, value: i64) -> crate::Result<usize> {
    count(name, value, "an integer >= 0 in range")
}

/// A JSON value as the equivalent Python object (dict, list, str, float, int, bool, None).
pub fn json_to_py<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?
        .call_method1("loads", (value.to_string(),))
}

/// A Python object (dict, list, …) as a JSON value, through the `json` module.
pub fn py_to_json(value: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let text: String = value
        .py()
        .import("json")?
        .call_method1("dumps", (value,))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| {
        crate::Error::invalid("params", e.to_string(), "a JSON-serialisable mapping").into()
    })
}
