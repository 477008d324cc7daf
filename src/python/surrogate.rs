//! Python wrapper of the neural surrogate (`safegap.Surrogate`, `train_surrogate`).
//! Conversions only: every decision is made in `crate::surrogate`.

use std::path::PathBuf;

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{self, at_least, in_range, json_to_py, to_usize};
use crate::surrogate::{
    OutOfDomain, Progress, Query, Surrogate, TrainSettings, DEFAULT_POINTS, MAX_POINTS,
};
use crate::Error;

/// The directory of the shipped models, `safegap/data/`.
pub fn data_dir(py: Python<'_>) -> PyResult<PathBuf> {
    let file: String = py.import("safegap")?.getattr("__file__")?.extract()?;
    Ok(PathBuf::from(file)
        .parent()
        .map(|p| p.join("data"))
        .unwrap_or_default())
}

/// The shipped model of a network kind: `safegap/data/surrogate_<kind>.json`.
pub fn default_path(py: Python<'_>, kind: &str) -> PyResult<PathBuf> {
    let name = crate::surrogate::shipped_file_name(kind)?;
    Ok(data_dir(py)?.join(name))
}

fn query(
    epsilon: f64,
    arrival_rate: f64,
    n_vehicles: &Bound<'_, PyAny>,
    snr_db: Option<f64>,
    mmwave_share: Option<f64>,
) -> crate::Result<Query> {
    Ok(Query {
        epsilon,
        arrival_rate,
        n_vehicles: to_usize("n_vehicles", n_vehicles, at_least(2))?,
        snr_db,
        mmwave_share,
    })
}

/// The neural surrogate of the delay bound of one network kind (a conservative MLP; exact
/// fallback or an error outside its domain).
#[pyclass(module = "safegap._core", name = "Surrogate", frozen)]
pub struct PySurrogate {
    pub(crate) inner: Surrogate,
}

#[pymethods]
impl PySurrogate {
    /// The model shipped with safegap for `kind`.
    #[staticmethod]
    #[pyo3(signature = (kind = "cellular", *, on_out_of_domain = "exact"))]
    fn default(py: Python<'_>, kind: &str, on_out_of_domain: &str) -> PyResult<Self> {
        let path = default_path(py, kind)?;
        Self::load(py, path, on_out_of_domain)
    }

    /// A surrogate model file.
    #[staticmethod]
    #[pyo3(signature = (path, *, on_out_of_domain = "exact"))]
    fn load(py: Python<'_>, path: PathBuf, on_out_of_domain: &str) -> PyResult<Self> {
        let policy = OutOfDomain::from_name(on_out_of_domain)?;
        let inner = py.detach(|| Surrogate::load(&path))?;
        Ok(PySurrogate {
            inner: inner.with_out_of_domain(policy),
        })
    }

    /// Writes the model file.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.inner.save(&path))?;
        Ok(())
    }

    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }

    #[getter]
    fn calibration_margin(&self) -> f64 {
        self.inner.margin()
    }

    #[getter]
    fn on_out_of_domain(&self) -> &'static str {
        match self.inner.on_out_of_domain() {
            OutOfDomain::Exact => "exact",
            OutOfDomain::Raise => "raise",
        }
    }

    /// The valid ranges: {name: (min, max)} for each input the kind uses.
    #[getter]
    fn domain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = self.inner.domain();
        let out = PyDict::new(py);
        out.set_item("epsilon", d.epsilon)?;
        out.set_item("arrival_rate", d.arrival_rate)?;
        out.set_item("n_vehicles", d.n_vehicles)?;
        if let Some(r) = d.snr_db {
            out.set_item("snr_db", r)?;
        }
        if let Some(r) = d.mmwave_share {
            out.set_item("mmwave_share", r)?;
        }
        Ok(out)
    }

    /// Training metrics stored in the file.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (k, v) in &self.inner.model_file().metrics {
            out.set_item(k, v)?;
        }
        Ok(out)
    }

    /// The command and seed that produced the file.
    #[getter]
    fn provenance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let p = &self.inner.model_file().provenance;
        json_to_py(
            py,
            &serde_json::json!({"command": p.command, "seed": p.seed,
                "safegap_version": p.safegap_version}),
        )
    }

    /// The surrogate bound in seconds.
    #[pyo3(signature = (*, kind, epsilon, arrival_rate, n_vehicles, snr_db = None,
        mmwave_share = None))]
    fn delay_bound(
        &self,
        kind: &str,
        epsilon: f64,
        arrival_rate: f64,
        n_vehicles: &Bound<'_, PyAny>,
        snr_db: Option<f64>,
        mmwave_share: Option<f64>,
    ) -> PyResult<f64> {
        let q = query(epsilon, arrival_rate, n_vehicles, snr_db, mmwave_share)?;
        Ok(self.inner.delay_bound(kind, &q)?)
    }

    /// The exact bound of the model's own network profile, same arguments.
    #[pyo3(signature = (*, kind, epsilon, arrival_rate, n_vehicles, snr_db = None,
        mmwave_share = None))]
    #[allow(clippy::too_many_arguments)]
    fn exact_delay_bound(
        &self,
        py: Python<'_>,
        kind: &str,
        epsilon: f64,
        arrival_rate: f64,
        n_vehicles: &Bound<'_, PyAny>,
        snr_db: Option<f64>,
        mmwave_share: Option<f64>,
    ) -> PyResult<f64> {
        let q = query(epsilon, arrival_rate, n_vehicles, snr_db, mmwave_share)?;
        Ok(py.detach(|| self.inner.exact_delay_bound(kind, &q))?)
    }

    /// Surrogate bounds for numpy arrays (broadcast together); an array of the broadcast shape.
    #[pyo3(signature = (*, kind, epsilon, arrival_rate, n_vehicles, snr_db = None,
        mmwave_share = None))]
    #[allow(clippy::too_many_arguments)]
    fn delay_bound_batch<'py>(
        &self,
        py: Python<'py>,
        kind: &str,
        epsilon: &Bound<'py, PyAny>,
        arrival_rate: &Bound<'py, PyAny>,
        n_vehicles: &Bound<'py, PyAny>,
        snr_db: Option<&Bound<'py, PyAny>>,
        mmwave_share: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let np = py.import("numpy")?;
        let as_f64 = |x: &Bound<'py, PyAny>| np.call_method1("asarray", (x, "float64"));
        let nan = np.getattr("nan")?;
        let arrays = np.call_method1(
            "broadcast_arrays",
            (
                as_f64(epsilon)?,
                as_f64(arrival_rate)?,
                as_f64(n_vehicles)?,
                as_f64(snr_db.unwrap_or(&nan))?,
                as_f64(mmwave_share.unwrap_or(&nan))?,
            ),
        )?;
        let get = |i: usize| -> PyResult<ArrayD<f64>> {
            let a: PyReadonlyArrayDyn<'py, f64> = arrays.get_item(i)?.extract()?;
            Ok(a.as_array().to_owned())
        };
        let (e, r, n, s, f) = (get(0)?, get(1)?, get(2)?, get(3)?, get(4)?);
        let shape = e.shape().to_vec();
        let (has_snr, has_share) = (snr_db.is_some(), mmwave_share.is_some());
        let inner = &self.inner;
        let out = py.detach(|| -> crate::Result<Vec<f64>> {
            let mut queries = Vec::with_capacity(e.len());
            for ((((&e, &r), &n), &s), &f) in e.iter().zip(&r).zip(&n).zip(&s).zip(&f) {
                if !(n.is_finite() && n >= 0.0 && n.fract() == 0.0) {
                    return Err(Error::invalid("n_vehicles", n, "whole numbers >= 2"));
                }
                queries.push(Query {
                    epsilon: e,
                    arrival_rate: r,
                    n_vehicles: n as usize,
                    snr_db: has_snr.then_some(s),
                    mmwave_share: has_share.then_some(f),
                });
            }
            inner.delay_bound_batch(kind, &queries)
        })?;
        let array = ArrayD::from_shape_vec(IxDyn(&shape), out).map_err(|e| Error::Numerical {
            routine: "delay_bound_batch",
            detail: format!("batch shape: {e}"),
        })?;
        Ok(array.into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!(
            "Surrogate(kind={:?}, margin={:.4}, on_out_of_domain={:?})",
            self.inner.kind(),
            self.inner.margin(),
            self.on_out_of_domain()
        )
    }
}

/// Forwards training progress to a Python object with `start(phase, total)` and `advance(k)`.
struct PyProgress(Option<Py<PyAny>>);

impl Progress for PyProgress {
    fn start(&self, phase: &str, total: usize) {
        if let Some(p) = &self.0 {
            // A failing progress display must not abort training: its error is dropped.
            Python::attach(|py| {
                let _ = p.call_method1(py, "start", (phase, total));
            });
        }
    }
    fn advance(&self, k: usize) {
        if let Some(p) = &self.0 {
            Python::attach(|py| {
                let _ = p.call_method1(py, "advance", (k,));
            });
        }
    }
}

/// Generates data, trains, calibrates and writes a surrogate of `kind` to `out`; returns the
/// metrics. `progress` (optional) has `start(phase, total)` and `advance(k)`.
#[pyfunction]
#[pyo3(signature = (kind, out, *, points = None, seed = None, command = "", progress = None))]
fn train_surrogate<'py>(
    py: Python<'py>,
    kind: &str,
    out: PathBuf,
    points: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    command: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let seed = seed.map(convert::seed).transpose()?.unwrap_or(0);
    let settings = TrainSettings::for_kind(
        kind,
        points
            .map(|p| to_usize("points", p, in_range((0, MAX_POINTS))))
            .transpose()?
            .unwrap_or(DEFAULT_POINTS),
        seed,
    );
    let progress = PyProgress(progress);
    let metrics = py.detach(|| -> crate::Result<_> {
        let (s, m) = Surrogate::train(kind, &settings, command, &progress)?;
        s.save(&out)?;
        Ok(m)
    })?;
    let d = PyDict::new(py);
    for (k, v) in metrics {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// Adds the class and function to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySurrogate>()?;
    m.add_function(wrap_pyfunction!(train_surrogate, m)?)?;
    Ok(())
}
