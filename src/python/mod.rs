//! The Python binding (`safegap._core`): conversions and forwarding only, no logic.
//!
//! Each submodule wraps one part of the core and exposes a `register` function called from the
//! module initialiser below.

use pyo3::prelude::*;

mod cellular;
mod conditions;
mod control;
mod convert;
mod errors;
mod hybrid;
mod mmwave;
mod model_file;
mod predict;
mod profile;
mod session;
mod surrogate;
mod trace;
mod traffic;

/// The compiled core of the `safegap` Python package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", crate::VERSION)?;
    cellular::register(m)?;
    conditions::register(m)?;
    mmwave::register(m)?;
    hybrid::register(m)?;
    control::register(m)?;
    model_file::register(m)?;
    predict::register(m)?;
    profile::register(m)?;
    session::register(m)?;
    surrogate::register(m)?;
    trace::register(m)?;
    traffic::register(m)?;
    Ok(())
}
