//! Conversions shared by every wrapper: scalar-or-array arguments and numpy results.

use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyReadonlyArrayDyn};
use pyo3::prelude::*;

use crate::network::DelayModel;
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

/// `violation_probability(delay_s)` of a delay-model class: ε(d) ≥ P(D > d) of `model` for a
/// delay in seconds (float or numpy array, as [`map_scalar_or_array`]).
pub fn violation_probability<'py>(
    py: Python<'py>,
    model: &dyn DelayModel,
    delay_s: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    map_scalar_or_array(py, delay_s, |d| model.violation_probability(d))
}

/// `delay_bound(epsilon)` of a delay-model class, without the GIL: the smallest delay (s) whose
/// violation probability is at most `epsilon` ([`DelayModel::delay_bound`]).
pub fn delay_bound(py: Python<'_>, model: &dyn DelayModel, epsilon: f64) -> PyResult<f64> {
    Ok(py.detach(|| model.delay_bound(epsilon))?)
}

/// `mean_delay_bound_s` of a delay-model class, without the GIL
/// ([`DelayModel::mean_delay_bound_s`]).
pub fn mean_delay_bound_s(py: Python<'_>, model: &dyn DelayModel) -> PyResult<f64> {
    Ok(py.detach(|| model.mean_delay_bound_s())?)
}

/// `simulate(slots=, seed=)` of a slotted delay-model class: `simulate(slots, seed)` without
/// the GIL, `slots` a count and `seed` a seed (0 when omitted), the delays as a numpy array.
pub fn simulate_slots<'py>(
    py: Python<'py>,
    slots: &Bound<'py, PyAny>,
    seed: Option<&Bound<'py, PyAny>>,
    simulate: impl FnOnce(u64, u64) -> Result<Vec<f64>> + Send,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let slots = count("slots", slots, "an integer in [1, 4294967296]")? as u64;
    let seed = seed.map(self::seed).transpose()?.unwrap_or(0);
    let sample = py.detach(|| simulate(slots, seed))?;
    Ok(sample.into_pyarray(py))
}

/// A float sequence from a 1-D numpy float array (fast path) or any sequence of numbers.
pub fn f64_vec(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(array) = value.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
        return Ok(array.as_array().to_vec());
    }
    value.extract::<Vec<f64>>()
}

/// A Python integer argument as `T` in `[lo, hi]`, or [`crate::Error::InvalidParameter`] naming
/// `name`, the value received and the range. Every way to miss — a negative count, an integer
/// too large for `T` (even for 128 bits), a float or another type — gets that one error, never
/// an `OverflowError` or a `TypeError`.
pub fn int_in<T>(name: &str, value: &Bound<'_, PyAny>, lo: T, hi: T) -> crate::Result<T>
where
    T: TryFrom<i128> + PartialOrd + Copy + std::fmt::Display,
{
    value
        .extract::<i128>()
        .ok()
        .and_then(|v| T::try_from(v).ok())
        .filter(|v| *v >= lo && *v <= hi)
        .ok_or_else(|| {
            crate::Error::invalid(name, repr(value), format!("an integer in [{lo}, {hi}]"))
        })
}

/// A Python integer as a count (`usize`), or [`crate::Error::InvalidParameter`] naming it with
/// the `expected` range in words (see [`int_in`] for what is caught).
pub fn count(name: &str, value: &Bound<'_, PyAny>, expected: &str) -> crate::Result<usize> {
    int_in(name, value, 0, usize::MAX)
        .map_err(|_| crate::Error::invalid(name, repr(value), expected))
}

/// A non-negative Python integer as `usize` (see [`int_in`]).
pub fn to_usize(name: &str, value: &Bound<'_, PyAny>) -> crate::Result<usize> {
    int_in(name, value, 0, usize::MAX)
}

/// A list of non-negative Python integers as `usize`s (see [`int_in`]).
pub fn usize_vec(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    let items: Vec<Bound<'_, PyAny>> = value.extract()?;
    Ok(items
        .iter()
        .map(|v| to_usize(name, v))
        .collect::<crate::Result<_>>()?)
}

/// A seed: any integer in [0, 2**64 − 1] (see [`int_in`]).
pub fn seed(value: &Bound<'_, PyAny>) -> crate::Result<u64> {
    int_in("seed", value, 0, u64::MAX)
}

/// A Python integer as `i64` for a core check that names its own range (`check(name, v)`); a
/// value beyond `i64` gets that check's message for `i64::MAX` with the value received.
pub fn checked_i64<T>(
    name: &str,
    value: &Bound<'_, PyAny>,
    check: impl Fn(&str, i64) -> crate::Result<T>,
) -> crate::Result<T> {
    match value
        .extract::<i128>()
        .ok()
        .and_then(|v| i64::try_from(v).ok())
    {
        Some(v) => check(name, v),
        None => match check(name, i64::MAX) {
            Err(crate::Error::InvalidParameter { name, expected, .. }) => {
                Err(crate::Error::invalid(name, repr(value), expected))
            }
            _ => Err(crate::Error::invalid(
                name,
                repr(value),
                "an integer in range",
            )),
        },
    }
}

/// `repr(value)`, for error messages.
pub fn repr(value: &Bound<'_, PyAny>) -> String {
    value.repr().map(|r| r.to_string()).unwrap_or_default()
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
