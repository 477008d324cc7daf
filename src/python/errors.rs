//! The one mapping of [`crate::Error`] onto Python exceptions.
//!
//! The exception classes are defined in Python (`safegap.errors`), where multiple inheritance
//! (`InvalidParameterError(SafegapError, ValueError)`) is natural; they are imported here.

use pyo3::PyErr;

use crate::Error;

pyo3::import_exception!(safegap.errors, SafegapError);
pyo3::import_exception!(safegap.errors, InvalidParameterError);
pyo3::import_exception!(safegap.errors, UnstableError);
pyo3::import_exception!(safegap.errors, ModelFileError);

impl From<Error> for PyErr {
    fn from(err: Error) -> PyErr {
        let message = err.to_string();
        match err {
            Error::InvalidParameter {
                name,
                value,
                expected,
            } => InvalidParameterError::new_err((message, name, value, expected)),
            Error::Unstable { utilisation, .. } => UnstableError::new_err((message, utilisation)),
            Error::ModelFile { path, .. } => ModelFileError::new_err((message, path)),
            Error::Numerical { .. } => SafegapError::new_err(message),
        }
    }
}
