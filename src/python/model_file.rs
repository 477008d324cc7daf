//! Binding of the model-file inspection (`safegap.model_file_info`).

use std::path::PathBuf;

use pyo3::prelude::*;

use super::convert::json_to_py;

/// The header, kind, version, architecture, domain, metrics, profile and provenance of a model
/// file, as a dict.
#[pyfunction]
fn model_file_info(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let info = py.detach(|| crate::model_file::model_file_info(&path))?;
    json_to_py(py, &info)
}

/// Adds the functions to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(model_file_info, m)?)?;
    Ok(())
}
