//! safegap: stochastic-network-calculus delay bounds for vehicle-to-vehicle links, their Monte
//! Carlo validators, and the safe-distance controllers that use them.
//!
//! The crate is a pure Rust core. The Python binding lives in `src/python/` behind the `python`
//! feature and only converts arguments and results; every decision is made here.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod control;
pub mod error;
pub mod io;
pub mod model_file;
pub mod montecarlo;
pub mod network;
pub mod nn;
pub mod numerics;
pub mod prec;
pub mod predict;
pub mod rng;
pub mod surrogate;
pub mod trace;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};

/// The crate version, as `safegap.__version__` reports it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
