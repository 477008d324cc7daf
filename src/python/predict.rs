//! Binding of the Markov-chain parameter predictor (`safegap.MarkovPredictor`).

use std::path::PathBuf;

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{at_least, f64_vec, in_range, seed, to_usize, usize_vec};
use crate::network::Conditions;
use crate::nn::MAX_WIDTH;
use crate::predict::{
    ConditionPredictors, Direction, MarkovPredictor, PredictorConfig, Source, DEFAULT_THRESHOLD,
    HORIZON_STEPS_RANGE, LEVELS_RANGE, ORDER_RANGE,
};
use crate::Error;

/// An n-order Markov-chain predictor of one discretised network parameter, with the confidence
/// factor and a neural fit of the transition rows.
#[pyclass(name = "MarkovPredictor", module = "safegap._core")]
pub struct PyMarkovPredictor {
    inner: MarkovPredictor,
}

/// A history of levels of `p`, each in [0, levels − 1].
fn levels_arg(p: &MarkovPredictor, history_levels: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    usize_vec(
        "history_levels",
        history_levels,
        in_range((0, p.config().levels - 1)),
    )
}

/// The settings both predictor classes take, over the core's defaults (`PredictorConfig::new`).
#[allow(clippy::too_many_arguments)]
fn config_over_defaults(
    low: f64,
    high: f64,
    order: Option<&Bound<'_, PyAny>>,
    levels: Option<&Bound<'_, PyAny>>,
    zeta: Option<f64>,
    hidden: Option<&Bound<'_, PyAny>>,
    seed_arg: Option<&Bound<'_, PyAny>>,
    epochs: Option<&Bound<'_, PyAny>>,
) -> PyResult<PredictorConfig> {
    let mut c = PredictorConfig::new(low, high);
    if let Some(v) = order {
        c.order = to_usize("order", v, in_range(ORDER_RANGE))?;
    }
    if let Some(v) = levels {
        c.levels = to_usize("levels", v, in_range(LEVELS_RANGE))?;
    }
    c.zeta = zeta.unwrap_or(c.zeta);
    if let Some(v) = hidden {
        c.hidden = usize_vec("hidden", v, in_range((1, MAX_WIDTH)))?;
    }
    if let Some(v) = seed_arg {
        c.seed = seed(v)?;
    }
    if let Some(v) = epochs {
        c.train.epochs = to_usize("epochs", v, at_least(1))?;
    }
    Ok(c)
}

/// The core's predictor defaults as a dict (`PredictorConfig::new`, [`DEFAULT_THRESHOLD`]).
fn predictor_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let c = PredictorConfig::new(0.0, 1.0);
    let out = PyDict::new(py);
    out.set_item("order", c.order)?;
    out.set_item("levels", c.levels)?;
    out.set_item("zeta", c.zeta)?;
    out.set_item("hidden", c.hidden)?;
    out.set_item("seed", c.seed)?;
    out.set_item("epochs", c.train.epochs)?;
    out.set_item("batch_size", c.train.batch_size)?;
    out.set_item("learning_rate", c.train.learning_rate)?;
    out.set_item("threshold", DEFAULT_THRESHOLD)?;
    Ok(out)
}

fn array<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    v.into_pyarray(py)
}

fn source(name: &str) -> crate::Result<Source> {
    Ok(match name {
        "persistence" => Source::Persistence,
        "frequency_table" => Source::FrequencyTable,
        "smoothed_table" => Source::SmoothedTable,
        "neural" => Source::Neural,
        "predictor" => Source::Predictor,
        _ => {
            return Err(Error::invalid(
                "source",
                name,
                "one of \"persistence\", \"frequency_table\", \"smoothed_table\", \"neural\", \
                 \"predictor\"",
            ))
        }
    })
}

impl PyMarkovPredictor {
    /// A transition row of the predictor (`row` of `history_levels`) as numpy: a row, or an
    /// optional one (`None` for a history never seen).
    fn row_of<'py, R: IntoRow<'py>>(
        &self,
        py: Python<'py>,
        history_levels: &Bound<'_, PyAny>,
        row: impl FnOnce(&MarkovPredictor, &[usize]) -> crate::Result<R>,
    ) -> PyResult<R::Py> {
        Ok(row(&self.inner, &levels_arg(&self.inner, history_levels)?)?.into_row(py))
    }
}

/// A row the predictor returns, as Python gets it.
trait IntoRow<'py> {
    type Py;
    fn into_row(self, py: Python<'py>) -> Self::Py;
}

impl<'py> IntoRow<'py> for Vec<f64> {
    type Py = Bound<'py, PyArray1<f64>>;
    fn into_row(self, py: Python<'py>) -> Self::Py {
        array(py, self)
    }
}

impl<'py> IntoRow<'py> for Option<Vec<f64>> {
    type Py = Option<Bound<'py, PyArray1<f64>>>;
    fn into_row(self, py: Python<'py>) -> Self::Py {
        self.map(|r| array(py, r))
    }
}

#[pymethods]
impl PyMarkovPredictor {
    #[new]
    #[pyo3(signature = (
        *, low, high, order = None, levels = None, zeta = None, hidden = None, seed = None,
        epochs = None, batch_size = None, learning_rate = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        low: f64,
        high: f64,
        order: Option<&Bound<'_, PyAny>>,
        levels: Option<&Bound<'_, PyAny>>,
        zeta: Option<f64>,
        hidden: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        epochs: Option<&Bound<'_, PyAny>>,
        batch_size: Option<&Bound<'_, PyAny>>,
        learning_rate: Option<f64>,
    ) -> PyResult<Self> {
        let mut config =
            config_over_defaults(low, high, order, levels, zeta, hidden, seed, epochs)?;
        if let Some(v) = batch_size {
            config.train.batch_size = to_usize("batch_size", v, at_least(1))?;
        }
        config.train.learning_rate = learning_rate.unwrap_or(config.train.learning_rate);
        Ok(PyMarkovPredictor {
            inner: MarkovPredictor::new(config)?,
        })
    }

    /// The value every omitted keyword takes (the core's defaults), and the default
    /// `threshold` of `worst_case`.
    #[staticmethod]
    fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        predictor_defaults(py)
    }

    /// Counts the transitions of `values` (replacing earlier counts) and trains the network.
    fn fit(&mut self, py: Python<'_>, values: &Bound<'_, PyAny>) -> PyResult<()> {
        let values = f64_vec(values)?;
        let inner = &mut self.inner;
        py.detach(|| inner.fit(&values))?;
        Ok(())
    }

    /// Counts one new value online (the network is not retrained).
    fn observe(&mut self, value: f64) -> PyResult<()> {
        Ok(self.inner.observe(value)?)
    }

    /// Retrains the network on the current counts.
    fn train_network(&mut self, py: Python<'_>) -> PyResult<()> {
        let inner = &mut self.inner;
        py.detach(|| inner.train_network())?;
        Ok(())
    }

    fn level_of(&self, value: f64) -> PyResult<usize> {
        Ok(self.inner.level_of(value)?)
    }

    fn level_value(&self, level: &Bound<'_, PyAny>) -> PyResult<f64> {
        Ok(to_usize("level", level, |_, l| self.inner.level_value(l))?)
    }

    #[pyo3(signature = (level, *, direction = "high_is_worse"))]
    fn level_worst_value(&self, level: &Bound<'_, PyAny>, direction: &str) -> PyResult<f64> {
        let d = Direction::parse(direction)?;
        Ok(to_usize("level", level, |_, l| {
            self.inner.level_worst_value(l, d)
        })?)
    }

    fn history_count(&self, history_levels: &Bound<'_, PyAny>) -> PyResult<u64> {
        Ok(self
            .inner
            .history_count(&levels_arg(&self.inner, history_levels)?)?)
    }

    fn confidence(&self, history_levels: &Bound<'_, PyAny>) -> PyResult<f64> {
        Ok(self
            .inner
            .confidence(&levels_arg(&self.inner, history_levels)?)?)
    }

    fn frequency_row<'py>(
        &self,
        py: Python<'py>,
        history_levels: &Bound<'_, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.row_of(py, history_levels, MarkovPredictor::frequency_row)
    }

    fn smoothed_row<'py>(
        &self,
        py: Python<'py>,
        history_levels: &Bound<'_, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.row_of(py, history_levels, MarkovPredictor::smoothed_row)
    }

    fn neural_row<'py>(
        &self,
        py: Python<'py>,
        history_levels: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.row_of(py, history_levels, MarkovPredictor::neural_row)
    }

    fn transition_row<'py>(
        &self,
        py: Python<'py>,
        history_levels: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.row_of(py, history_levels, MarkovPredictor::transition_row)
    }

    fn predict_next<'py>(
        &self,
        py: Python<'py>,
        history_values: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let h = f64_vec(history_values)?;
        Ok(array(py, self.inner.predict_next(&h)?))
    }

    #[pyo3(signature = (history_levels, *, horizon_steps, direction = "high_is_worse"))]
    fn horizon_exceedance<'py>(
        &self,
        py: Python<'py>,
        history_levels: &Bound<'_, PyAny>,
        horizon_steps: &Bound<'_, PyAny>,
        direction: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let h = levels_arg(&self.inner, history_levels)?;
        let horizon = to_usize(
            "horizon_steps",
            horizon_steps,
            in_range(HORIZON_STEPS_RANGE),
        )?;
        let d = Direction::parse(direction)?;
        let inner = &self.inner;
        let e = py.detach(|| inner.horizon_exceedance(&h, horizon, d))?;
        Ok(array(py, e))
    }

    #[pyo3(signature = (history_values, *, horizon_steps, threshold = None, direction = "high_is_worse"))]
    fn worst_case(
        &self,
        py: Python<'_>,
        history_values: &Bound<'_, PyAny>,
        horizon_steps: &Bound<'_, PyAny>,
        threshold: Option<f64>,
        direction: &str,
    ) -> PyResult<f64> {
        let h = f64_vec(history_values)?;
        let (horizon, threshold) = horizon_threshold(horizon_steps, threshold)?;
        let d = Direction::parse(direction)?;
        let inner = &self.inner;
        Ok(py.detach(|| inner.worst_case(&h, horizon, threshold, d))?)
    }

    /// Log-loss and top-1 accuracy of `source` on held-out `values`.
    #[pyo3(signature = (values, *, source = "predictor"))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        values: &Bound<'py, PyAny>,
        source: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let v = f64_vec(values)?;
        let s = self::source(source)?;
        let inner = &self.inner;
        let e = py.detach(|| inner.evaluate(&v, s))?;
        let out = PyDict::new(py);
        out.set_item("log_loss", e.log_loss)?;
        out.set_item("top1", e.top1)?;
        out.set_item("samples", e.samples)?;
        out.set_item("zero_probability", e.zero_probability)?;
        Ok(out)
    }

    /// Writes the fitted predictor as a model file of kind "predictor".
    #[pyo3(signature = (path, *, command = None))]
    fn save(&self, path: PathBuf, command: Option<String>) -> PyResult<()> {
        let command = command.unwrap_or_else(|| self.inner.describe());
        Ok(self.inner.save(&path, &command)?)
    }

    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py.detach(|| MarkovPredictor::load(&path))?;
        Ok(PyMarkovPredictor { inner })
    }

    #[getter]
    fn order(&self) -> usize {
        self.inner.config().order
    }

    #[getter]
    fn levels(&self) -> usize {
        self.inner.config().levels
    }

    #[getter]
    fn low(&self) -> f64 {
        self.inner.config().low
    }

    #[getter]
    fn high(&self) -> f64 {
        self.inner.config().high
    }

    #[getter]
    fn zeta(&self) -> f64 {
        self.inner.config().zeta
    }

    #[getter]
    fn hidden(&self) -> Vec<usize> {
        self.inner.config().hidden.clone()
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.inner.config().seed
    }

    #[getter]
    fn clipped(&self) -> u64 {
        self.inner.clipped()
    }

    #[getter]
    fn transitions(&self) -> u64 {
        self.inner.transitions()
    }

    #[getter]
    fn seen_histories(&self) -> usize {
        self.inner.seen_histories()
    }

    #[getter]
    fn is_trained(&self) -> bool {
        self.inner.is_trained()
    }

    #[getter]
    fn recent_levels(&self) -> Vec<usize> {
        self.inner.recent_levels()
    }

    #[getter]
    fn metrics(&self) -> std::collections::BTreeMap<String, f64> {
        self.inner.metrics().clone()
    }

    fn __repr__(&self) -> String {
        self.inner.describe()
    }
}

/// Adds the class to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMarkovPredictor>()?;
    m.add_class::<PyConditionPredictors>()?;
    Ok(())
}

/// One predictor per network condition with fixed severity directions (SNR low is worse,
/// arrival rate and vehicle count high are worse): the worst conditions over a horizon.
#[pyclass(name = "ConditionPredictors", module = "safegap._core")]
pub struct PyConditionPredictors {
    pub(crate) inner: ConditionPredictors,
}

/// The three condition series (snr_db, arrival_rate, n_vehicles) as float vectors.
fn series(
    snr_db: &Bound<'_, PyAny>,
    arrival_rate: &Bound<'_, PyAny>,
    n_vehicles: &Bound<'_, PyAny>,
) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    Ok((
        f64_vec(snr_db)?,
        f64_vec(arrival_rate)?,
        f64_vec(n_vehicles)?,
    ))
}

/// `horizon_steps` as a count and `threshold`, [`DEFAULT_THRESHOLD`] when omitted.
fn horizon_threshold(
    horizon_steps: &Bound<'_, PyAny>,
    threshold: Option<f64>,
) -> PyResult<(usize, f64)> {
    Ok((
        to_usize(
            "horizon_steps",
            horizon_steps,
            in_range(HORIZON_STEPS_RANGE),
        )?,
        threshold.unwrap_or(DEFAULT_THRESHOLD),
    ))
}

fn range_config(
    name: &str,
    range: (f64, f64),
    base: &PredictorConfig,
) -> crate::Result<PredictorConfig> {
    let mut c = base.clone();
    c.low = range.0;
    c.high = range.1;
    c.validate().map_err(|e| match e {
        Error::InvalidParameter {
            name: field,
            value,
            expected,
        } if field == "low" || field == "high" => {
            Error::invalid(format!("{name}.{field}"), value, expected)
        }
        other => other,
    })?;
    Ok(c)
}

#[pymethods]
impl PyConditionPredictors {
    #[new]
    #[pyo3(signature = (
        *, snr_db = (5.0, 30.0), arrival_rate = (0.0, 80.0), n_vehicles = (0.0, 24.0),
        order = None, levels = None, zeta = None, hidden = None, seed = None, epochs = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        snr_db: (f64, f64),
        arrival_rate: (f64, f64),
        n_vehicles: (f64, f64),
        order: Option<&Bound<'_, PyAny>>,
        levels: Option<&Bound<'_, PyAny>>,
        zeta: Option<f64>,
        hidden: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        epochs: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let base = config_over_defaults(0.0, 1.0, order, levels, zeta, hidden, seed, epochs)?;
        let inner = ConditionPredictors::new(
            range_config("snr_db", snr_db, &base)?,
            range_config("arrival_rate", arrival_rate, &base)?,
            range_config("n_vehicles", n_vehicles, &base)?,
        )?;
        Ok(PyConditionPredictors { inner })
    }

    /// The value every omitted keyword takes (the core's defaults), and the default
    /// `threshold` of `worst_conditions`.
    #[staticmethod]
    fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        predictor_defaults(py)
    }

    /// Fits each predictor to its series (replacing earlier counts) and trains the networks.
    #[pyo3(signature = (*, snr_db, arrival_rate, n_vehicles))]
    fn fit(
        &mut self,
        py: Python<'_>,
        snr_db: &Bound<'_, PyAny>,
        arrival_rate: &Bound<'_, PyAny>,
        n_vehicles: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let (s, r, n) = series(snr_db, arrival_rate, n_vehicles)?;
        let inner = &mut self.inner;
        py.detach(|| inner.fit_series(&s, &r, &n))?;
        Ok(())
    }

    /// Counts one new observation of every condition.
    fn observe(
        &mut self,
        snr_db: f64,
        arrival_rate: f64,
        n_vehicles: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let now = to_usize("n_vehicles", n_vehicles, |_, n| {
            Conditions::new(snr_db, arrival_rate, n)
        })?;
        Ok(self.inner.observe(now)?)
    }

    /// (snr_db, arrival_rate, n_vehicles): the worst conditions within the horizon given the
    /// recent values of each condition.
    #[pyo3(signature = (snr_db, arrival_rate, n_vehicles, *, horizon_steps, threshold = None))]
    fn worst_conditions(
        &self,
        py: Python<'_>,
        snr_db: &Bound<'_, PyAny>,
        arrival_rate: &Bound<'_, PyAny>,
        n_vehicles: &Bound<'_, PyAny>,
        horizon_steps: &Bound<'_, PyAny>,
        threshold: Option<f64>,
    ) -> PyResult<(f64, f64, usize)> {
        let (s, r, n) = series(snr_db, arrival_rate, n_vehicles)?;
        let (horizon, threshold) = horizon_threshold(horizon_steps, threshold)?;
        let inner = &self.inner;
        let c = py.detach(|| inner.worst_conditions(&s, &r, &n, horizon, threshold))?;
        Ok((c.snr_db, c.arrival_rate, c.n_vehicles))
    }

    /// As `worst_conditions`, from the histories recorded by `fit` / `observe`.
    #[pyo3(signature = (*, horizon_steps, threshold = None))]
    fn worst_conditions_recent(
        &self,
        horizon_steps: &Bound<'_, PyAny>,
        threshold: Option<f64>,
    ) -> PyResult<(f64, f64, usize)> {
        let (horizon, threshold) = horizon_threshold(horizon_steps, threshold)?;
        let c = self.inner.worst_conditions_recent(horizon, threshold)?;
        Ok((c.snr_db, c.arrival_rate, c.n_vehicles))
    }
}
