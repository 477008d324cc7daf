//! Markov-chain prediction of network parameters with the confidence factor and a neural fit of
//! the transition probabilities (the paper's Algorithm 1, corrected; DESIGN §7).
//!
//! A parameter (SNR, arrival rate, number of vehicles) is discretised into K equal levels on
//! `[low, high]` (values outside are clipped into the end levels and counted). For an n-order
//! chain with history h = (x_{t−n}, …, x_{t−1}):
//!
//! ```text
//! counts      C(h, x) = number of times x followed h;   C(h) = Σ_x C(h, x)
//! frequency   P̂(x | h) = C(h, x) / C(h)
//! confidence  F(h) = 1 − exp(ζ · C(h)),   ζ < 0
//! smoothing   Z(h) = #{x : C(h, x) = 0}; if Z > 0:
//!             P_u(x | h) = F · P̂(x | h)         for seen x,
//!             P_u(x | h) = (1 − F) / Z           for unseen x;     (Σ_x P_u = 1 exactly)
//!             if Z = 0:  P_u = P̂
//! network     softmax MLP, inputs the n history levels, trained on (h, P_u(·|h)) with weight
//!             F(h), cross-entropy loss
//! prediction  seen h: P_u(· | h);  unseen h: the network's row
//! ```
//!
//! The paper subtracts F/Z from every seen frequency and gives F/Z to each unseen one: the row
//! then sums to 1 − (S − Z)·F/Z for S seen states, can go negative, and puts *more* mass on
//! unseen states the more data there is. The form above moves the doubt 1 − F (small when the
//! history was seen often) to the unseen states and keeps the seen ones in proportion, so every
//! row sums to 1, ζ → −∞ gives the raw frequencies and ζ → 0 gives the unseen states all the mass.
//!
//! Over a horizon of H steps the chain is rolled forward on (history tuple, worst level so far);
//! [`MarkovPredictor::worst_case`] reports the most severe level whose probability of being
//! reached within the horizon exceeds a threshold.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{check, Error, Result};
use crate::model_file::{InputDomain, ModelFile, Provenance};
use crate::network::Conditions;
use crate::nn::{
    Architecture, Mlp, Normalisation, OutputActivation, TrainConfig, TrainReport, TrainingSet,
};
use crate::trace::Trace;

/// The model-file `kind` of a predictor.
pub const PREDICTOR_KIND: &str = "predictor";

/// Largest K^(n+1) (histories × levels) a predictor may have: the transition table is kept dense
/// (8 MiB at the limit) so a roll-out step is a few array passes.
pub const MAX_TABLE: usize = 1 << 20;

/// Which end of a parameter's scale means a larger delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Larger values are worse (arrival rate, number of vehicles).
    HighIsWorse,
    /// Smaller values are worse (SNR).
    LowIsWorse,
}

impl Direction {
    /// Parses `high_is_worse` / `low_is_worse`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "high_is_worse" => Ok(Direction::HighIsWorse),
            "low_is_worse" => Ok(Direction::LowIsWorse),
            _ => Err(Error::invalid(
                "direction",
                s,
                "\"high_is_worse\" or \"low_is_worse\"",
            )),
        }
    }
}

/// The default probability threshold of the worst-case forecasts
/// ([`MarkovPredictor::worst_case`], [`ConditionPredictors::worst_conditions`], IDC's
/// `PredictorForecast`): the most severe level whose probability of being reached exceeds it.
pub const DEFAULT_THRESHOLD: f64 = 0.05;

/// Valid range of [`PredictorConfig::order`].
pub const ORDER_RANGE: (usize, usize) = (1, 8);

/// Valid range of [`PredictorConfig::levels`] (further limited by [`MAX_TABLE`]).
pub const LEVELS_RANGE: (usize, usize) = (2, 256);

/// Valid range of `horizon_steps` of the exceedance and worst-case queries.
pub const HORIZON_STEPS_RANGE: (usize, usize) = (1, 100_000);

/// A predictor's discretisation, smoothing and network settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredictorConfig {
    /// Chain order n (history length), 1 ..= 8.
    pub order: usize,
    /// Number of levels K, 2 ..= 256.
    pub levels: usize,
    /// Lower end of the discretised range (values below fall in level 0).
    pub low: f64,
    /// Upper end (values above fall in level K − 1); > low.
    pub high: f64,
    /// Confidence exponent ζ < 0.
    pub zeta: f64,
    /// Hidden ReLU widths of the network (the paper's 4 layers: three hidden + output).
    pub hidden: Vec<usize>,
    /// Seed of the network's initial weights and of its mini-batches.
    pub seed: u64,
    /// Network training settings (`train.seed` is ignored: `seed` is used).
    pub train: TrainConfig,
}

impl PredictorConfig {
    /// The defaults (order 2, 8 levels, ζ = −0.5, hidden 32-32-32) on `[low, high]`.
    pub fn new(low: f64, high: f64) -> Self {
        PredictorConfig {
            order: 2,
            levels: 8,
            low,
            high,
            zeta: -0.5,
            hidden: vec![32, 32, 32],
            seed: 0,
            train: TrainConfig {
                epochs: 400,
                batch_size: 16,
                learning_rate: 3e-3,
                ..TrainConfig::default()
            },
        }
    }

    /// Validates every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check::int_in("order", self.order, ORDER_RANGE.0, ORDER_RANGE.1)?;
        check::int_in("levels", self.levels, LEVELS_RANGE.0, LEVELS_RANGE.1)?;
        check::finite("low", self.low)?;
        check::finite("high", self.high)?;
        if self.high <= self.low {
            return Err(Error::invalid(
                "high",
                self.high,
                format!("a number > low = {}", self.low),
            ));
        }
        if !(self.zeta.is_finite() || self.zeta == f64::NEG_INFINITY) || self.zeta >= 0.0 {
            return Err(Error::invalid("zeta", self.zeta, "a number < 0 (or -inf)"));
        }
        let table = (self.levels as f64).powi(self.order as i32 + 1);
        if table > MAX_TABLE as f64 {
            return Err(Error::invalid(
                "levels",
                self.levels,
                format!(
                    "levels^(order+1) <= {MAX_TABLE} (order = {}: levels <= {})",
                    self.order,
                    ((MAX_TABLE as f64).powf(1.0 / (self.order + 1) as f64) + 1e-9).floor()
                ),
            ));
        }
        Architecture {
            inputs: self.order,
            hidden: self.hidden.clone(),
            outputs: self.levels,
            output: OutputActivation::Softmax,
        }
        .validate()?;
        self.train.validate()
    }
}

/// Where a next-level distribution comes from, for [`MarkovPredictor::evaluate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// Last value: the current level w.p. 1 − α, the others share α, α = the fitted data's
    /// fraction of level changes.
    Persistence,
    /// Raw frequencies P̂ for seen histories, uniform for unseen ones.
    FrequencyTable,
    /// Smoothed frequencies P_u for seen histories, uniform for unseen ones.
    SmoothedTable,
    /// The network for every history.
    Neural,
    /// The predictor: P_u for seen histories, the network for unseen ones.
    Predictor,
}

/// Accuracy of next-level predictions over a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Mean −ln P(actual next level); +∞ when some actual level had probability 0.
    pub log_loss: f64,
    /// Fraction of steps where the most probable level was the actual one (ties: lowest level).
    pub top1: f64,
    /// Number of predictions.
    pub samples: usize,
    /// Number of predictions that gave the actual level probability 0.
    pub zero_probability: usize,
}

/// An n-order Markov-chain predictor of one discretised parameter.
///
/// # Examples
///
/// ```
/// use _core::predict::{Direction, MarkovPredictor, PredictorConfig};
/// use _core::trace::{generate, TraceParams};
///
/// let trace = generate(&TraceParams::default(), 3_000, 7)?;
/// let mut config = PredictorConfig::new(5.0, 30.0); // SNR levels on [5, 30] dB
/// config.train.epochs = 50;
/// let mut snr = MarkovPredictor::new(config)?;
/// snr.fit(&trace.snr_db)?;
/// let next = snr.predict_next(&trace.snr_db[2_990..])?;
/// assert!((next.iter().sum::<f64>() - 1.0).abs() < 1e-12);
/// // The lowest SNR reached with probability > 5 % within 10 steps, never above the 1-step one.
/// let h = &trace.snr_db[2_990..];
/// let low10 = snr.worst_case(h, 10, 0.05, Direction::LowIsWorse)?;
/// assert!(low10 <= snr.worst_case(h, 1, 0.05, Direction::LowIsWorse)?);
/// # Ok::<(), _core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MarkovPredictor {
    config: PredictorConfig,
    counts: BTreeMap<Vec<u16>, Vec<u64>>,
    clipped: u64,
    recent: VecDeque<u16>,
    network: Option<Mlp>,
    metrics: BTreeMap<String, f64>,
    profile: serde_json::Value,
    /// The predictor's row of every history, K^n × K, derived from the counts and the network
    /// (history index Σ_i l_i K^(n−1−i), oldest level most significant).
    rows: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CountRow {
    history: Vec<u16>,
    counts: Vec<u64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PredictorState {
    config: PredictorConfig,
    counts: Vec<CountRow>,
    clipped: u64,
    recent: Vec<u16>,
}

impl MarkovPredictor {
    /// The order n, if `values` holds at least one transition of it (n + 1 values): what
    /// [`MarkovPredictor::fit`] and [`MarkovPredictor::evaluate`] need.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `values` otherwise.
    fn check_series_length(&self, values: &[f64]) -> Result<usize> {
        let n = self.config.order;
        if values.len() < n + 1 {
            return Err(Error::invalid(
                "values",
                format!("{} values", values.len()),
                format!("at least order + 1 = {} values", n + 1),
            ));
        }
        Ok(n)
    }

    /// An empty predictor.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid config.
    pub fn new(config: PredictorConfig) -> Result<Self> {
        config.validate()?;
        let k = config.levels;
        let table = k.pow(config.order as u32 + 1);
        Ok(MarkovPredictor {
            config,
            counts: BTreeMap::new(),
            clipped: 0,
            recent: VecDeque::new(),
            network: None,
            metrics: BTreeMap::new(),
            profile: serde_json::Value::Null,
            rows: vec![1.0 / k as f64; table],
        })
    }

    fn histories(&self) -> usize {
        self.config.levels.pow(self.config.order as u32)
    }

    fn index_of(&self, h: &[u16]) -> usize {
        h.iter()
            .fold(0, |i, &l| i * self.config.levels + l as usize)
    }

    fn history_at(&self, mut index: usize) -> Vec<u16> {
        let k = self.config.levels;
        let mut h = vec![0u16; self.config.order];
        for slot in h.iter_mut().rev() {
            *slot = (index % k) as u16;
            index /= k;
        }
        h
    }

    /// Recomputes the stored row of one history from its counts (or the network / uniform).
    fn refresh_row(&mut self, h: &[u16]) -> Result<()> {
        let k = self.config.levels;
        let row = match self.counts.get(h) {
            Some(c) => self.smooth(c),
            None if self.network.is_some() => self.net_row(h)?,
            None => vec![1.0 / k as f64; k],
        };
        let i = self.index_of(h);
        self.rows[i * k..(i + 1) * k].copy_from_slice(&row);
        Ok(())
    }

    fn refresh_all_rows(&mut self) -> Result<()> {
        let k = self.config.levels;
        let uniform = vec![1.0 / k as f64; k];
        let mut rows = vec![0.0; self.histories() * k];
        let mut ws = self.network.as_ref().map(Mlp::workspace);
        let mut x = vec![0.0; self.config.order];
        for i in 0..self.histories() {
            let h = self.history_at(i);
            let out = &mut rows[i * k..(i + 1) * k];
            match (self.counts.get(&h), &self.network, ws.as_mut()) {
                (Some(c), _, _) => out.copy_from_slice(&self.smooth(c)),
                (None, Some(net), Some(ws)) => {
                    for (xi, &l) in x.iter_mut().zip(&h) {
                        *xi = f64::from(l);
                    }
                    out.copy_from_slice(net.forward_into(&x, ws)?);
                }
                _ => out.copy_from_slice(&uniform),
            }
        }
        self.rows = rows;
        Ok(())
    }

    /// The settings.
    pub fn config(&self) -> &PredictorConfig {
        &self.config
    }

    /// Number of values seen by `fit`/`observe` that fell outside `[low, high]` and were clipped.
    pub fn clipped(&self) -> u64 {
        self.clipped
    }

    /// Number of counted transitions.
    pub fn transitions(&self) -> u64 {
        self.counts.values().flatten().sum()
    }

    /// Number of distinct histories seen.
    pub fn seen_histories(&self) -> usize {
        self.counts.len()
    }

    /// True once the network has been trained.
    pub fn is_trained(&self) -> bool {
        self.network.is_some()
    }

    /// Training metrics of the last network fit (loss, table distance), by name.
    pub fn metrics(&self) -> &BTreeMap<String, f64> {
        &self.metrics
    }

    /// Sets the free-form profile saved with the model (e.g. the trace parameters).
    pub fn set_profile(&mut self, profile: serde_json::Value) {
        self.profile = profile;
    }

    fn width(&self) -> f64 {
        (self.config.high - self.config.low) / self.config.levels as f64
    }

    /// The level of `value`: ⌊(v − low)/w⌋ with w = (high − low)/K, clipped to 0 ..= K − 1.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite value.
    pub fn level_of(&self, value: f64) -> Result<usize> {
        check::finite("value", value)?;
        let k = self.config.levels;
        let x = ((value - self.config.low) / self.width()).floor();
        Ok(if x < 0.0 { 0 } else { (x as usize).min(k - 1) })
    }

    fn is_outside(&self, value: f64) -> bool {
        value < self.config.low || value > self.config.high
    }

    /// The centre of `level`: low + (level + ½) w.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless 0 ≤ level < K.
    pub fn level_value(&self, level: usize) -> Result<f64> {
        check::int_in("level", level, 0, self.config.levels - 1)?;
        Ok(self.config.low + (level as f64 + 0.5) * self.width())
    }

    /// The worst end of `level` in `direction`: its upper edge when high is worse, its lower
    /// edge when low is worse (every value in the level is no worse than it).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless 0 ≤ level < K.
    pub fn level_worst_value(&self, level: usize, direction: Direction) -> Result<f64> {
        check::int_in("level", level, 0, self.config.levels - 1)?;
        let edge = match direction {
            Direction::HighIsWorse => level + 1,
            Direction::LowIsWorse => level,
        };
        Ok(self.config.low + edge as f64 * self.width())
    }

    fn levels_of(&self, values: &[f64]) -> Result<Vec<u16>> {
        values
            .iter()
            .map(|&v| self.level_of(v).map(|l| l as u16))
            .collect()
    }

    fn check_history(&self, history: &[usize]) -> Result<Vec<u16>> {
        if history.len() != self.config.order {
            return Err(Error::invalid(
                "history_levels",
                format!("{} levels", history.len()),
                format!("exactly order = {} levels", self.config.order),
            ));
        }
        history
            .iter()
            .map(|&l| {
                check::int_in("history_levels", l, 0, self.config.levels - 1).map(|l| l as u16)
            })
            .collect()
    }

    /// The last `order` levels of `values` (at least `order` values).
    fn history_of_values(&self, values: &[f64]) -> Result<Vec<u16>> {
        let n = self.config.order;
        if values.len() < n {
            return Err(Error::invalid(
                "history_values",
                format!("{} values", values.len()),
                format!("at least order = {n} values"),
            ));
        }
        self.levels_of(&values[values.len() - n..])
    }

    /// Replaces the counts by those of `values` (every window of order + 1 values), then trains
    /// the network ([`MarkovPredictor::train_network`]). The last `order` values become the
    /// history that [`MarkovPredictor::observe`] continues.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for fewer than order + 1 values or a non-finite value;
    /// training errors.
    pub fn fit(&mut self, values: &[f64]) -> Result<TrainReport> {
        let n = self.check_series_length(values)?;
        let levels = self.levels_of(values)?;
        self.counts.clear();
        self.recent.clear();
        self.clipped = values.iter().filter(|&&v| self.is_outside(v)).count() as u64;
        for w in levels.windows(n + 1) {
            self.count(&w[..n], w[n]);
        }
        self.recent.extend(&levels[levels.len() - n..]);
        self.train_network()
    }

    fn count(&mut self, history: &[u16], next: u16) {
        let k = self.config.levels;
        self.counts
            .entry(history.to_vec())
            .or_insert_with(|| vec![0; k])[next as usize] += 1;
    }

    /// Adds one observation online: counts the transition from the last `order` values to it.
    /// The network is not retrained (call [`MarkovPredictor::train_network`]); the table is
    /// updated at once.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite value.
    pub fn observe(&mut self, value: f64) -> Result<()> {
        let level = self.level_of(value)? as u16;
        if self.is_outside(value) {
            self.clipped += 1;
        }
        if self.recent.len() == self.config.order {
            let history: Vec<u16> = self.recent.iter().copied().collect();
            self.count(&history, level);
            self.refresh_row(&history)?;
            self.recent.pop_front();
        }
        self.recent.push_back(level);
        Ok(())
    }

    /// The last `order` levels seen by `fit`/`observe` (fewer before that many were seen).
    pub fn recent_levels(&self) -> Vec<usize> {
        self.recent.iter().map(|&l| l as usize).collect()
    }

    fn normalisation(&self) -> Normalisation {
        // Levels are uniform on 0..K−1 a priori: standardise with that mean and deviation, so the
        // normalisation does not depend on which histories happened to be seen.
        let k = self.config.levels as f64;
        Normalisation {
            mean: vec![(k - 1.0) / 2.0; self.config.order],
            std: vec![((k * k - 1.0) / 12.0).sqrt(); self.config.order],
        }
    }

    /// Trains the network on every seen history's smoothed row with weight F(h), from fresh
    /// weights drawn from `seed` (deterministic). Records the loss and the distance to the table.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when no history has been seen; training errors.
    pub fn train_network(&mut self) -> Result<TrainReport> {
        if self.counts.is_empty() {
            return Err(Error::invalid(
                "values",
                "no transitions",
                "at least one counted transition (call fit)",
            ));
        }
        let n = self.config.order;
        let k = self.config.levels;
        let mut inputs = Vec::with_capacity(self.counts.len() * n);
        let mut targets = Vec::with_capacity(self.counts.len() * k);
        let mut weights = Vec::with_capacity(self.counts.len());
        for (h, c) in &self.counts {
            inputs.extend(h.iter().map(|&l| f64::from(l)));
            targets.extend(self.smooth(c));
            weights.push(self.confidence_of(c.iter().sum()));
        }
        // ζ so small that F underflows to 0 everywhere: train unweighted rather than not at all.
        let weights = (weights.iter().sum::<f64>() > 0.0).then_some(weights);
        let data = TrainingSet::new(inputs, n, targets, k, weights)?;
        let arch = Architecture {
            inputs: n,
            hidden: self.config.hidden.clone(),
            outputs: k,
            output: OutputActivation::Softmax,
        };
        let mut net = Mlp::new(arch, self.normalisation(), self.config.seed)?;
        let train = TrainConfig {
            seed: self.config.seed,
            ..self.config.train.clone()
        };
        let report = net.train(&data, &train)?;
        self.network = Some(net);
        self.refresh_all_rows()?;
        let (tv_mean, tv_max) = self.neural_table_distance()?;
        self.metrics = BTreeMap::from([
            ("train_loss_initial".to_string(), report.initial_loss),
            ("train_loss_final".to_string(), report.final_loss),
            ("seen_histories".to_string(), self.counts.len() as f64),
            ("transitions".to_string(), self.transitions() as f64),
            ("tv_distance_mean_seen".to_string(), tv_mean),
            ("tv_distance_max_seen".to_string(), tv_max),
        ]);
        Ok(report)
    }

    /// Total-variation distance ½ Σ_x |P_net(x|h) − P_u(x|h)| between the network and the
    /// smoothed table over seen histories: (mean weighted by C(h), maximum).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] before the network is trained.
    pub fn neural_table_distance(&self) -> Result<(f64, f64)> {
        let net = self.trained_network()?;
        let mut ws = net.workspace();
        let (mut sum, mut total, mut max) = (0.0, 0.0, 0.0f64);
        for (h, c) in &self.counts {
            let x: Vec<f64> = h.iter().map(|&l| f64::from(l)).collect();
            let p = net.forward_into(&x, &mut ws)?;
            let tv = 0.5
                * p.iter()
                    .zip(self.smooth(c))
                    .map(|(a, b)| (a - b).abs())
                    .sum::<f64>();
            let w = c.iter().sum::<u64>() as f64;
            sum += w * tv;
            total += w;
            max = max.max(tv);
        }
        Ok((sum / total, max))
    }

    fn trained_network(&self) -> Result<&Mlp> {
        self.network.as_ref().ok_or_else(|| {
            Error::invalid(
                "predictor",
                "untrained",
                "a fitted predictor (call fit first)",
            )
        })
    }

    /// F = 1 − e^{ζC}; 1 for ζ = −∞ and C > 0.
    fn confidence_of(&self, count: u64) -> f64 {
        if count == 0 {
            0.0
        } else {
            -(self.config.zeta * count as f64).exp_m1()
        }
    }

    /// The smoothed row of a seen history's counts (module docs).
    fn smooth(&self, counts: &[u64]) -> Vec<f64> {
        let total: u64 = counts.iter().sum();
        let f = self.confidence_of(total);
        // The doubt 1 − F = e^{ζC}, computed directly: 1 − F would round to 0 for large C.
        let doubt = (self.config.zeta * total as f64).exp();
        let unseen = counts.iter().filter(|&&c| c == 0).count();
        counts
            .iter()
            .map(|&c| {
                let p = c as f64 / total as f64;
                match (unseen, c) {
                    (0, _) => p,
                    (_, 0) => doubt / unseen as f64,
                    _ => f * p,
                }
            })
            .collect()
    }

    /// C(h): how often `history_levels` (oldest first, `order` levels) was followed by a value.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a history of the wrong length or a level out of range.
    pub fn history_count(&self, history_levels: &[usize]) -> Result<u64> {
        let h = self.check_history(history_levels)?;
        Ok(self.counts.get(&h).map_or(0, |c| c.iter().sum()))
    }

    /// F(h) = 1 − e^{ζ C(h)}.
    ///
    /// # Errors
    /// As [`MarkovPredictor::history_count`].
    pub fn confidence(&self, history_levels: &[usize]) -> Result<f64> {
        Ok(self.confidence_of(self.history_count(history_levels)?))
    }

    /// The raw frequencies P̂(· | h), or `None` for an unseen history.
    ///
    /// # Errors
    /// As [`MarkovPredictor::history_count`].
    pub fn frequency_row(&self, history_levels: &[usize]) -> Result<Option<Vec<f64>>> {
        let h = self.check_history(history_levels)?;
        Ok(self.counts.get(&h).map(|c| {
            let total = c.iter().sum::<u64>() as f64;
            c.iter().map(|&x| x as f64 / total).collect()
        }))
    }

    /// The smoothed row P_u(· | h), or `None` for an unseen history.
    ///
    /// # Errors
    /// As [`MarkovPredictor::history_count`].
    pub fn smoothed_row(&self, history_levels: &[usize]) -> Result<Option<Vec<f64>>> {
        let h = self.check_history(history_levels)?;
        Ok(self.counts.get(&h).map(|c| self.smooth(c)))
    }

    /// The network's row for `history_levels`.
    ///
    /// # Errors
    /// As [`MarkovPredictor::history_count`]; [`Error::InvalidParameter`] before training.
    pub fn neural_row(&self, history_levels: &[usize]) -> Result<Vec<f64>> {
        let h = self.check_history(history_levels)?;
        self.net_row(&h)
    }

    fn net_row(&self, h: &[u16]) -> Result<Vec<f64>> {
        let x: Vec<f64> = h.iter().map(|&l| f64::from(l)).collect();
        self.trained_network()?.predict(&x)
    }

    fn row(&self, h: &[u16]) -> Result<Vec<f64>> {
        Ok(self.row_slice(self.index_of(h)).to_vec())
    }

    fn row_slice(&self, index: usize) -> &[f64] {
        let k = self.config.levels;
        &self.rows[index * k..(index + 1) * k]
    }

    /// The predictor's distribution of the next level after `history_levels`: the smoothed row
    /// for a seen history, the network's for an unseen one (uniform before training). Sums to 1.
    ///
    /// # Errors
    /// As [`MarkovPredictor::history_count`].
    pub fn transition_row(&self, history_levels: &[usize]) -> Result<Vec<f64>> {
        let h = self.check_history(history_levels)?;
        self.row(&h)
    }

    /// The distribution over levels of the value following `history_values` (its last `order`
    /// values are used).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for fewer than `order` values or a non-finite one.
    pub fn predict_next(&self, history_values: &[f64]) -> Result<Vec<f64>> {
        let h = self.history_of_values(history_values)?;
        self.row(&h)
    }

    /// For each level ℓ, the probability that within the next `horizon_steps` steps the chain
    /// reaches a level at least as bad as ℓ (in `direction`), starting from `history_levels`:
    ///
    /// ```text
    /// E_H(ℓ) = P( max_{1≤t≤H} sev(X_t) ≥ sev(ℓ) | h ),   sev(ℓ) = ℓ or K−1−ℓ
    /// ```
    ///
    /// computed exactly by rolling the chain forward on (history, worst so far): O(H·K^(n+2))
    /// operations on dense arrays. E_H is non-decreasing in H and non-increasing in severity.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a bad history or `horizon_steps` outside 1 ..= 100 000.
    pub fn horizon_exceedance(
        &self,
        history_levels: &[usize],
        horizon_steps: usize,
        direction: Direction,
    ) -> Result<Vec<f64>> {
        let h = self.check_history(history_levels)?;
        self.exceedance(&h, horizon_steps, direction)
    }

    fn exceedance(&self, h: &[u16], horizon: usize, direction: Direction) -> Result<Vec<f64>> {
        let (lo, hi) = HORIZON_STEPS_RANGE;
        check::int_in("horizon_steps", horizon, lo, hi)?;
        let k = self.config.levels;
        let histories = self.histories();
        let severity = |l: usize| match direction {
            Direction::HighIsWorse => l,
            Direction::LowIsWorse => k - 1 - l,
        };
        // Dense distribution over (history index, worst severity so far): p[i·K + w].
        let mut p = vec![0.0; histories * k];
        let mut next = vec![0.0; histories * k];
        let tail = histories / k; // K^(n−1): drop the oldest level by i mod tail
        let start = self.index_of(h);
        for (x, &q) in self.row_slice(start).iter().enumerate() {
            p[((start % tail) * k + x) * k + severity(x)] += q;
        }
        for _ in 1..horizon {
            next.iter_mut().for_each(|v| *v = 0.0);
            for i in 0..histories {
                let base = (i % tail) * k;
                let row = self.row_slice(i);
                for w in 0..k {
                    let mass = p[i * k + w];
                    if mass == 0.0 {
                        continue;
                    }
                    for (x, &q) in row.iter().enumerate() {
                        next[(base + x) * k + w.max(severity(x))] += mass * q;
                    }
                }
            }
            std::mem::swap(&mut p, &mut next);
        }
        let mut by_severity = vec![0.0; k];
        for (j, &mass) in p.iter().enumerate() {
            by_severity[j % k] += mass;
        }
        let mut at_least = vec![0.0; k];
        let mut acc = 0.0;
        for s in (0..k).rev() {
            acc += by_severity[s];
            at_least[s] = acc.min(1.0);
        }
        Ok((0..k).map(|l| at_least[severity(l)]).collect())
    }

    fn worst_level(
        &self,
        h: &[u16],
        horizon: usize,
        threshold: f64,
        d: Direction,
    ) -> Result<usize> {
        check::open_probability("threshold", threshold)?;
        let e = self.exceedance(h, horizon, d)?;
        let k = self.config.levels;
        let by_severity: Vec<usize> = match d {
            Direction::HighIsWorse => (0..k).rev().collect(),
            Direction::LowIsWorse => (0..k).collect(),
        };
        // The least severe level has E = 1 > threshold, so a level is always found.
        Ok(by_severity
            .into_iter()
            .find(|&l| e[l] > threshold)
            .unwrap_or(by_severity_last(d, k)))
    }

    /// The worst value (the worst edge of the most severe level) whose probability of being
    /// reached within the next `horizon_steps` steps after `history_values` exceeds `threshold`:
    ///
    /// ```text
    /// ℓ* = most severe ℓ with E_H(ℓ) > threshold;   value = worst edge of ℓ*
    /// ```
    ///
    /// (the current value is not included: combine with it if it is to count). Never less
    /// severe for a longer horizon.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for fewer than `order` values, a non-finite value, a threshold
    /// outside (0, 1) or a horizon outside 1 ..= 100 000.
    pub fn worst_case(
        &self,
        history_values: &[f64],
        horizon_steps: usize,
        threshold: f64,
        direction: Direction,
    ) -> Result<f64> {
        let h = self.history_of_values(history_values)?;
        let l = self.worst_level(&h, horizon_steps, threshold, direction)?;
        self.level_worst_value(l, direction)
    }

    /// [`MarkovPredictor::worst_case`] from the history recorded by `fit`/`observe`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] before `order` values were seen; as `worst_case`.
    pub fn worst_case_recent(
        &self,
        horizon_steps: usize,
        threshold: f64,
        direction: Direction,
    ) -> Result<f64> {
        if self.recent.len() < self.config.order {
            return Err(Error::invalid(
                "history",
                format!("{} observed values", self.recent.len()),
                format!(
                    "at least order = {} (call fit or observe)",
                    self.config.order
                ),
            ));
        }
        let h: Vec<u16> = self.recent.iter().copied().collect();
        let l = self.worst_level(&h, horizon_steps, threshold, direction)?;
        self.level_worst_value(l, direction)
    }

    /// Fraction of counted transitions that changed level (persistence's miss rate).
    fn change_rate(&self) -> f64 {
        let (mut changed, mut total) = (0u64, 0u64);
        for (h, c) in &self.counts {
            let last = *h.last().expect("order >= 1") as usize;
            total += c.iter().sum::<u64>();
            changed += c
                .iter()
                .enumerate()
                .filter(|(x, _)| *x != last)
                .map(|(_, n)| n)
                .sum::<u64>();
        }
        if total == 0 {
            0.5
        } else {
            changed as f64 / total as f64
        }
    }

    /// Log-loss and top-1 accuracy of the next-level predictions of `source` over every window
    /// of `values` (not counted into the table: pass held-out data).
    ///
    /// ```text
    /// log-loss = −(1/N) Σ_t ln P(x_t | x_{t−n..t−1}),   top-1 = (1/N) Σ_t 1[argmax P = x_t]
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for fewer than order + 1 values, a non-finite value, or the
    /// network sources before training.
    pub fn evaluate(&self, values: &[f64], source: Source) -> Result<Evaluation> {
        let n = self.check_series_length(values)?;
        let k = self.config.levels;
        if matches!(source, Source::Neural | Source::Predictor) {
            self.trained_network()?;
        }
        let levels = self.levels_of(values)?;
        let alpha = self.change_rate().clamp(1e-6, 1.0 - 1e-6);
        let uniform = vec![1.0 / k as f64; k];
        let mut cache: HashMap<Vec<u16>, Vec<f64>> = HashMap::new();
        let (mut loss, mut hits, mut zero) = (0.0, 0usize, 0usize);
        let samples = levels.len() - n;
        for w in levels.windows(n + 1) {
            let (h, x) = (&w[..n], w[n] as usize);
            let row: Vec<f64> = match source {
                Source::Persistence => {
                    let last = h[n - 1] as usize;
                    (0..k)
                        .map(|l| {
                            if l == last {
                                1.0 - alpha
                            } else {
                                alpha / (k - 1) as f64
                            }
                        })
                        .collect()
                }
                _ => {
                    if let Some(r) = cache.get(h) {
                        r.clone()
                    } else {
                        let r = match (source, self.counts.get(h)) {
                            (Source::FrequencyTable, Some(c)) => {
                                let t = c.iter().sum::<u64>() as f64;
                                c.iter().map(|&v| v as f64 / t).collect()
                            }
                            (Source::SmoothedTable, Some(c)) => self.smooth(c),
                            (Source::FrequencyTable | Source::SmoothedTable, None) => {
                                uniform.clone()
                            }
                            (Source::Neural, _) => self.net_row(h)?,
                            _ => self.row(h)?,
                        };
                        cache.insert(h.to_vec(), r.clone());
                        r
                    }
                }
            };
            let p = row[x];
            if p <= 0.0 {
                zero += 1;
                loss = f64::INFINITY;
            } else {
                loss -= p.ln();
            }
            let best = (0..k).fold(0, |b, l| if row[l] > row[b] { l } else { b });
            if best == x {
                hits += 1;
            }
        }
        Ok(Evaluation {
            log_loss: loss / samples as f64,
            top1: hits as f64 / samples as f64,
            samples,
            zero_probability: zero,
        })
    }

    /// The predictor as a model file of kind `predictor` (network, discretisation, counts).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] before the network is trained.
    pub fn to_model_file(&self, command: &str) -> Result<ModelFile> {
        let net = self.trained_network()?;
        let state = PredictorState {
            config: self.config.clone(),
            counts: self
                .counts
                .iter()
                .map(|(h, c)| CountRow {
                    history: h.clone(),
                    counts: c.clone(),
                })
                .collect(),
            clipped: self.clipped,
            recent: self.recent.iter().copied().collect(),
        };
        let domain = (0..self.config.order)
            .map(|i| InputDomain {
                name: format!("level[t-{}]", self.config.order - i),
                min: 0.0,
                max: (self.config.levels - 1) as f64,
            })
            .collect();
        ModelFile::new(
            PREDICTOR_KIND,
            net,
            domain,
            0.0,
            self.profile.clone(),
            self.metrics.clone(),
            Provenance {
                command: command.to_string(),
                seed: self.config.seed,
                safegap_version: crate::VERSION.to_string(),
            },
            serde_json::to_value(state).expect("the state always serialises"),
        )
    }

    /// A predictor from a model file of kind `predictor`; `path` names it in errors.
    ///
    /// # Errors
    /// [`Error::ModelFile`] for another kind or an inconsistent state (counts, config, network
    /// shape).
    pub fn from_model_file(file: &ModelFile, path: &str) -> Result<Self> {
        let fail = |reason: String| Error::model_file(path, reason);
        if file.kind != PREDICTOR_KIND {
            return Err(fail(format!(
                "kind is {:?}, expected {PREDICTOR_KIND:?}",
                file.kind
            )));
        }
        let state: PredictorState = serde_json::from_value(file.state.clone())
            .map_err(|e| fail(format!("invalid predictor state: {e}")))?;
        state
            .config
            .validate()
            .map_err(|e| fail(format!("invalid predictor config: {e}")))?;
        let config = state.config;
        let expected = Architecture {
            inputs: config.order,
            hidden: config.hidden.clone(),
            outputs: config.levels,
            output: OutputActivation::Softmax,
        };
        if file.architecture != expected {
            return Err(fail(format!(
                "network architecture {:?} does not match the predictor config {expected:?}",
                file.architecture
            )));
        }
        let mut counts = BTreeMap::new();
        for row in state.counts {
            let ok = row.history.len() == config.order
                && row.history.iter().all(|&l| (l as usize) < config.levels)
                && row.counts.len() == config.levels
                && row.counts.iter().any(|&c| c > 0);
            if !ok {
                return Err(fail(format!(
                    "count row for history {:?} is inconsistent with order {} and {} levels",
                    row.history, config.order, config.levels
                )));
            }
            if counts.insert(row.history.clone(), row.counts).is_some() {
                return Err(fail(format!("history {:?} appears twice", row.history)));
            }
        }
        if state.recent.len() > config.order
            || state.recent.iter().any(|&l| l as usize >= config.levels)
        {
            return Err(fail(
                "recent history inconsistent with the config".to_string(),
            ));
        }
        let mut p = MarkovPredictor::new(config)
            .map_err(|e| fail(format!("invalid predictor config: {e}")))?;
        p.counts = counts;
        p.clipped = state.clipped;
        p.recent = state.recent.into_iter().collect();
        p.network = Some(file.network());
        p.metrics = file.metrics.clone();
        p.profile = file.profile.clone();
        p.refresh_all_rows()?;
        Ok(p)
    }

    /// A one-line description of the settings, recorded as the provenance command by default.
    pub fn describe(&self) -> String {
        let c = &self.config;
        format!(
            "MarkovPredictor(order={}, levels={}, low={}, high={}, zeta={}, hidden={:?}, seed={}, \
             epochs={}).fit({} transitions)",
            c.order,
            c.levels,
            c.low,
            c.high,
            c.zeta,
            c.hidden,
            c.seed,
            c.train.epochs,
            self.transitions()
        )
    }

    /// Saves as a model file (atomic write).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] before training; [`Error::ModelFile`] on a write failure.
    pub fn save(&self, path: &Path, command: &str) -> Result<()> {
        self.to_model_file(command)?.write(path)
    }

    /// Loads a model file of kind `predictor`.
    ///
    /// # Errors
    /// [`Error::ModelFile`] for a missing, corrupt, truncated, wrong-version or wrong-kind file.
    pub fn load(path: &Path) -> Result<Self> {
        let file = ModelFile::read(path)?;
        Self::from_model_file(&file, &path.display().to_string())
    }
}

fn by_severity_last(d: Direction, k: usize) -> usize {
    match d {
        Direction::HighIsWorse => 0,
        Direction::LowIsWorse => k - 1,
    }
}

/// One predictor per condition, with the severity direction of each fixed: SNR low is worse,
/// arrival rate and vehicle count high are worse. This is what a controller asks for "the worst
/// conditions over the next H steps".
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionPredictors {
    /// Predictor of the SNR (dB), low is worse.
    pub snr_db: MarkovPredictor,
    /// Predictor of the arrival rate (packets/s), high is worse.
    pub arrival_rate: MarkovPredictor,
    /// Predictor of the number of vehicles, high is worse.
    pub n_vehicles: MarkovPredictor,
}

/// The checks of [`ConditionPredictors::fit_series`]: equal lengths, and every row valid
/// [`Conditions`] with a whole vehicle count.
fn check_condition_series(snr_db: &[f64], arrival_rate: &[f64], n_vehicles: &[f64]) -> Result<()> {
    let len = snr_db.len();
    for (name, series) in [("arrival_rate", arrival_rate), ("n_vehicles", n_vehicles)] {
        if series.len() != len {
            return Err(Error::invalid(
                name,
                format!("a series of {} values", series.len()),
                format!("a series as long as snr_db ({len} values)"),
            ));
        }
    }
    let indexed = |i: usize| {
        move |e: Error| match e {
            Error::InvalidParameter {
                name,
                value,
                expected,
            } => Error::invalid(format!("{name}[{i}]"), value, expected),
            other => other,
        }
    };
    for (i, ((&snr, &rate), &n)) in snr_db.iter().zip(arrival_rate).zip(n_vehicles).enumerate() {
        Conditions::new(snr, rate, 1).map_err(indexed(i))?;
        if !(n.is_finite() && n >= 1.0 && n.fract() == 0.0) {
            return Err(Error::invalid(
                format!("n_vehicles[{i}]"),
                n,
                "a whole number >= 1",
            ));
        }
    }
    Ok(())
}

impl ConditionPredictors {
    /// Three empty predictors.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid config.
    pub fn new(
        snr_db: PredictorConfig,
        arrival_rate: PredictorConfig,
        n_vehicles: PredictorConfig,
    ) -> Result<Self> {
        Ok(ConditionPredictors {
            snr_db: MarkovPredictor::new(snr_db)?,
            arrival_rate: MarkovPredictor::new(arrival_rate)?,
            n_vehicles: MarkovPredictor::new(n_vehicles)?,
        })
    }

    /// Fits each predictor to its column of `trace`.
    ///
    /// # Errors
    /// As [`ConditionPredictors::fit_series`] (a trace may record 0 vehicles, which
    /// [`ConditionPredictors::observe`] rejects too).
    pub fn fit(&mut self, trace: &Trace) -> Result<()> {
        self.fit_series(&trace.snr_db, &trace.arrival_rate, &trace.n_vehicles_f64())
    }

    /// Fits each predictor to its series: row i of the three series is one observation, so the
    /// series must be equally long, and every row must be valid [`Conditions`] (the checks of
    /// [`ConditionPredictors::observe`]). All of it is checked before anything is fitted, and
    /// the predictors are replaced only when all three fits succeed: on an error none changes.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `arrival_rate` or `n_vehicles` when its length differs
    /// from that of `snr_db`, or the first invalid element with its index (`snr_db[i]` not
    /// finite, `arrival_rate[i]` negative or not finite, `n_vehicles[i]` not a whole number
    /// >= 1); otherwise as [`MarkovPredictor::fit`].
    pub fn fit_series(
        &mut self,
        snr_db: &[f64],
        arrival_rate: &[f64],
        n_vehicles: &[f64],
    ) -> Result<()> {
        check_condition_series(snr_db, arrival_rate, n_vehicles)?;
        let mut fitted = self.clone();
        fitted.snr_db.fit(snr_db)?;
        fitted.arrival_rate.fit(arrival_rate)?;
        fitted.n_vehicles.fit(n_vehicles)?;
        *self = fitted;
        Ok(())
    }

    /// Counts one new observation of every condition.
    ///
    /// # Errors
    /// As [`MarkovPredictor::observe`].
    pub fn observe(&mut self, now: Conditions) -> Result<()> {
        self.snr_db.observe(now.snr_db)?;
        self.arrival_rate.observe(now.arrival_rate)?;
        self.n_vehicles.observe(now.n_vehicles as f64)?;
        Ok(())
    }

    /// The predicted worst levels as conditions: a vehicle count is whole, so its worst edge is
    /// rounded up (more vehicles is worse) and is at least 1; an arrival rate is at least 0.
    fn combine(snr: f64, rate: f64, n: f64) -> Conditions {
        Conditions {
            snr_db: snr,
            arrival_rate: rate.max(0.0),
            // A float-to-integer cast saturates: a huge or infinite level cannot wrap around.
            n_vehicles: n.ceil().max(1.0) as usize,
        }
    }

    /// The worst conditions within `horizon_steps` given the recent values of each condition
    /// (each slice at least its predictor's order long): the lowest SNR, highest arrival rate and
    /// highest vehicle count whose probability of being reached exceeds `threshold`.
    ///
    /// # Errors
    /// As [`MarkovPredictor::worst_case`].
    pub fn worst_conditions(
        &self,
        snr_db: &[f64],
        arrival_rate: &[f64],
        n_vehicles: &[f64],
        horizon_steps: usize,
        threshold: f64,
    ) -> Result<Conditions> {
        Ok(Self::combine(
            self.snr_db
                .worst_case(snr_db, horizon_steps, threshold, Direction::LowIsWorse)?,
            self.arrival_rate.worst_case(
                arrival_rate,
                horizon_steps,
                threshold,
                Direction::HighIsWorse,
            )?,
            self.n_vehicles.worst_case(
                n_vehicles,
                horizon_steps,
                threshold,
                Direction::HighIsWorse,
            )?,
        ))
    }

    /// [`ConditionPredictors::worst_conditions`] from the histories recorded by `fit`/`observe`.
    ///
    /// # Errors
    /// As [`MarkovPredictor::worst_case_recent`].
    pub fn worst_conditions_recent(
        &self,
        horizon_steps: usize,
        threshold: f64,
    ) -> Result<Conditions> {
        Ok(Self::combine(
            self.snr_db
                .worst_case_recent(horizon_steps, threshold, Direction::LowIsWorse)?,
            self.arrival_rate.worst_case_recent(
                horizon_steps,
                threshold,
                Direction::HighIsWorse,
            )?,
            self.n_vehicles
                .worst_case_recent(horizon_steps, threshold, Direction::HighIsWorse)?,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(zeta: f64) -> MarkovPredictor {
        let mut c = PredictorConfig::new(0.0, 4.0);
        c.order = 1;
        c.levels = 4;
        c.zeta = zeta;
        c.hidden = vec![8];
        c.train.epochs = 50;
        MarkovPredictor::new(c).unwrap()
    }

    #[test]
    fn smoothing_keeps_rows_summing_to_one_and_has_the_right_limits() {
        let values = [0.5, 1.5, 0.5, 1.5, 0.5, 0.5, 1.5];
        let mut p = small(-0.5);
        p.fit(&values).unwrap();
        let raw = p.frequency_row(&[0]).unwrap().unwrap();
        let s = p.smoothed_row(&[0]).unwrap().unwrap();
        assert!((s.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(s[2] > 0.0 && s[3] > 0.0 && raw[2] == 0.0);
        let mut hard = small(f64::NEG_INFINITY);
        hard.fit(&values).unwrap();
        assert_eq!(hard.smoothed_row(&[0]).unwrap().unwrap(), raw);
        let mut soft = small(-1e-6);
        soft.fit(&values).unwrap();
        let s = soft.smoothed_row(&[0]).unwrap().unwrap();
        assert!(s[2] + s[3] > 0.999, "{s:?}");
        assert!(p.smoothed_row(&[3]).unwrap().is_none());
        let t = p.transition_row(&[3]).unwrap();
        assert!((t.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn level_edges_and_clipping() {
        let p = small(-0.5);
        assert_eq!(p.level_of(-3.0).unwrap(), 0);
        assert_eq!(p.level_of(4.0).unwrap(), 3);
        assert_eq!(p.level_of(1.0).unwrap(), 1);
        assert_eq!(p.level_value(1).unwrap(), 1.5);
        assert_eq!(p.level_worst_value(1, Direction::HighIsWorse).unwrap(), 2.0);
        assert_eq!(p.level_worst_value(1, Direction::LowIsWorse).unwrap(), 1.0);
        assert!(p.level_value(4).is_err());
        assert!(p.level_of(f64::NAN).is_err());
    }
}
