//! Binding of the network profiles (`crate::network::profile`): the one place that turns a
//! scenario's network description and the conditions of a moment into an exact delay model.

use pyo3::prelude::*;

use super::cellular::PyCellularV2V;
use super::control::network_profile;
use super::convert::count;
use super::hybrid::PyHybrid;
use super::mmwave::PyMmWaveChain;
use crate::network::{Conditions, NetworkModel, NetworkProfile};

/// The exact delay model of `network` under the given conditions: a `CellularV2V`,
/// `MmWaveChain` or `Hybrid`.
///
/// `network` is what `Idc(network=...)` takes: a kind name ("cellular", "mmwave", "hybrid") or a
/// model object whose parameters are the template (its vehicle count, load and SNR are replaced
/// by the conditions). The profile decides what the template leaves open, as it does for IDC's
/// bound: an mmWave template without `hops` is the one-hop predecessor → follower link.
#[pyfunction]
#[pyo3(signature = (network, *, snr_db, arrival_rate, n_vehicles))]
fn network_model(
    py: Python<'_>,
    network: &Bound<'_, PyAny>,
    snr_db: f64,
    arrival_rate: f64,
    n_vehicles: &Bound<'_, PyAny>,
) -> PyResult<Py<PyAny>> {
    let n = count("n_vehicles", n_vehicles, "an integer >= 1")?;
    let c = Conditions::new(snr_db, arrival_rate, n)?;
    let profile = network_profile(Some(network))?;
    Ok(match (profile.build(&c)?, &profile) {
        (NetworkModel::Cellular(inner), _) => Py::new(py, PyCellularV2V { inner })?.into_any(),
        (NetworkModel::MmWave(inner), _) => Py::new(py, PyMmWaveChain { inner })?.into_any(),
        (
            NetworkModel::Hybrid(inner),
            NetworkProfile::Hybrid {
                mmwave_share,
                combine,
                ..
            },
        ) => Py::new(
            py,
            PyHybrid {
                inner: *inner,
                share: *mmwave_share,
                combine: *combine,
            },
        )?
        .into_any(),
        (NetworkModel::Hybrid(_), _) => unreachable!("only a hybrid profile builds a hybrid"),
    })
}

/// Adds the profile functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(network_model, m)?)
}
