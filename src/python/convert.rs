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
