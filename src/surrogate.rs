//! The neural surrogate of the exact delay bounds (DESIGN §6): one small MLP per network kind
//! (`cellular`, `mmwave`, `hybrid`) trained on the exact SNC bounds of that kind's default
//! [`NetworkProfile`], made conservative by a calibration margin, answering in about a
//! microsecond.
//!
//! Inputs and output of the network of each kind (a kind's file has only the inputs the kind
//! uses; the cellular contention model has no SNR and no mmWave share, the mmWave chain no share):
//!
//! ```text
//! cellular: x = (ln ε, ln λ, n)                  mmwave: x = (ln ε, ln λ, n, snr_db)
//! hybrid:   x = (ln ε, ln λ, n, snr_db, φ)       output: y ≈ ln D(ε) (D in seconds)
//! surrogate bound  D̂ = exp(y + m),   m = max over the calibration set of (ln D − y) + SAFETY
//! slotted models (mmwave; slot r, exact bound D = k·r, k whole slots):
//!   target   y ≈ ln(1 + d*),  d* = (k − 1) + (ln ε(k − 1) − ln ε) / (ln ε(k − 1) − ln ε(k))
//!   answer   D̂ = max(1, ⌈exp(y + m) − 1⌉)·r
//!   margin   m = max over the calibration points with k ≥ 2 of (ln k − y) + SAFETY
//! ```
//!
//! d* ∈ (k − 1, k] is where ln ε(d), interpolated linearly between the whole slots k − 1 and k,
//! crosses ln ε: a continuous function of the inputs whose ceiling is k, so the network fits a
//! smooth surface instead of the staircase k (jumps of ln 2 at one and two slots), and the answer
//! is at least k exactly when exp(y + m) − 1 > k − 1, i.e. y + m > ln k.
//!
//! Logarithms of ε and λ make the map smooth (the Chernoff bound is affine in ln ε, and λ spans
//! orders of magnitude for mmWave). The domain is a box; its arrival-rate ceiling is the rate at
//! which the worst corner of the box (most vehicles, lowest SNR, all traffic on the weaker link)
//! reaches utilisation [`MAX_UTILISATION`], so every point of the box is stable. Points of the
//! generated data without a finite bound are labelled unstable, counted in the file's metrics
//! and left out of the regression; the smallest rate at which one occurred is stored, and every
//! query at or above it goes to the exact model (which raises [`Error::Unstable`] there), so an
//! unstable point never gets a finite number.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;

use rand::Rng;
use rayon::prelude::*;

use crate::control::{BoundProvider, Conditions};
use crate::error::{check, Error, Result};
use crate::model_file::{InputDomain, ModelFile, Provenance};
use crate::network::cellular::{CellularParams, CellularV2V};
use crate::network::hybrid::Combine;
use crate::network::{DelayModel, MmWaveChain, NetworkProfile};
use crate::nn::{
    Architecture, Mlp, Normalisation, OutputActivation, TrainConfig, TrainingSet, Workspace,
};
use crate::rng::{child_seed, rng};

/// The `kind` of a surrogate model file.
pub const FILE_KIND: &str = "surrogate";

/// The network kinds a surrogate exists for.
pub const KINDS: [&str; 3] = ["cellular", "mmwave", "hybrid"];

/// Utilisation of the worst corner of the domain at the arrival-rate ceiling.
pub const MAX_UTILISATION: f64 = 0.9;

/// `state.slot_target` of a slotted model file: the network output is ln(1 + d*) with d* the
/// fractional crossing slot (module docs). Files without it (safegap 0.1.0 learned the middle of
/// each step instead) are refused.
pub const SLOT_TARGET: &str = "ln1p_crossing_slots";

/// Relative widening of the training box on each side of its continuous axes (in network units,
/// i.e. of ln ε, ln λ, SNR, φ; φ stays in [0, 1]; the arrival-rate ceiling only by half of it):
/// a network fits worst at the edge of its data, and the edge of the query box is then inside.
pub const TRAIN_PADDING: f64 = 0.02;

/// Largest mmWave share of the hybrid domain. The split bound jumps where the cellular share
/// 1 − φ falls to ε (above it the mmWave link alone meets ε): a discontinuity of a factor ~100 no
/// smooth network fits. With φ ≤ 0.8 and ε ≤ 0.1, ε/(1 − φ) ≤ 0.5 stays clear of it; larger
/// shares go to the exact model.
pub const MAX_MMWAVE_SHARE: f64 = 0.8;

/// Added to the largest calibration need (log units, +0.5 % on the bound). With N exchangeable
/// held-out points a fresh point's need exceeds their maximum with probability ≤ 1/(N + 1)
/// (split-conformal argument; 1e-5 for the default N = 100,000); this also covers fresh points
/// just beyond that maximum.
pub const SAFETY_MARGIN: f64 = 0.005;

/// Smallest calibration (held-out) set, as the issue requires.
pub const MIN_CALIBRATION_POINTS: usize = 2000;

/// One query of the surrogate or the exact bound. `snr_db` and `mmwave_share` are ignored by the
/// kinds that do not use them (`None` is then fine); the hybrid's `mmwave_share` defaults to the
/// profile's 0.5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Query {
    /// Violation probability ε ∈ (0, 1).
    pub epsilon: f64,
    /// Packets/s per vehicle, > 0.
    pub arrival_rate: f64,
    /// Vehicles, ≥ 2.
    pub n_vehicles: usize,
    /// Mean SNR at the reference distance, dB (mmwave, hybrid).
    pub snr_db: Option<f64>,
    /// mmWave share φ ∈ [0, 1] of the traffic (hybrid).
    pub mmwave_share: Option<f64>,
}

/// The valid input box of a surrogate, in natural units (the file stores it in network units).
#[derive(Debug, Clone, PartialEq)]
pub struct Domain {
    /// The network kind.
    pub kind: String,
    /// ε range.
    pub epsilon: (f64, f64),
    /// Arrival-rate range, packets/s.
    pub arrival_rate: (f64, f64),
    /// Vehicle-count range.
    pub n_vehicles: (usize, usize),
    /// SNR range, dB (mmwave, hybrid).
    pub snr_db: Option<(f64, f64)>,
    /// mmWave-share range (hybrid).
    pub mmwave_share: Option<(f64, f64)>,
}

fn check_kind(kind: &str) -> Result<&'static str> {
    KINDS.iter().copied().find(|k| *k == kind).ok_or_else(|| {
        Error::invalid(
            "kind",
            format!("{kind:?}"),
            "\"cellular\", \"mmwave\" or \"hybrid\"",
        )
    })
}

/// Number of network inputs of a kind: 3, 4 or 5.
fn n_inputs(kind: &str) -> usize {
    match kind {
        "cellular" => 3,
        "mmwave" => 4,
        _ => 5,
    }
}

/// The profile of a kind with the query's mmWave share (hybrid).
fn profile(kind: &str, share: Option<f64>) -> Result<NetworkProfile> {
    let mut p = NetworkProfile::from_kind(kind)?;
    if let (NetworkProfile::Hybrid { mmwave_share, .. }, Some(s)) = (&mut p, share) {
        *mmwave_share = check::in_closed("mmwave_share", s, 0.0, 1.0)?;
    }
    Ok(p)
}

/// The share a hybrid query uses (the profile's default when none is given).
fn share_of(q: &Query) -> f64 {
    q.mmwave_share.unwrap_or(0.5)
}

impl Query {
    /// Checks the fields a kind uses.
    fn validate(&self, kind: &str) -> Result<()> {
        check::open_probability("epsilon", self.epsilon)?;
        check::positive("arrival_rate", self.arrival_rate)?;
        check::at_least("n_vehicles", self.n_vehicles, 2)?;
        if kind != "cellular" {
            let snr = self.snr_db.ok_or_else(|| {
                Error::invalid(
                    "snr_db",
                    "None",
                    format!("a finite SNR in dB (the {kind} model uses it)"),
                )
            })?;
            check::finite("snr_db", snr)?;
        }
        if kind == "hybrid" {
            check::in_closed("mmwave_share", share_of(self), 0.0, 1.0)?;
        }
        Ok(())
    }
}

/// Names of the natural network inputs of a kind (module docs).
fn input_names(kind: &str) -> &'static [&'static str] {
    &[
        "ln_epsilon",
        "ln_arrival_rate",
        "n_vehicles",
        "snr_db",
        "mmwave_share",
    ][..n_inputs(kind)]
}

/// Name of the derived load input of the cellular link (see [`Features`]).
const LOAD_INPUT: &str = "cellular_load";

/// Most network inputs of any kind (5 natural + the load).
const MAX_INPUTS: usize = 6;

/// How a query becomes the network's input vector: the kind's natural inputs (module docs) and,
/// for the kinds with a cellular link (cellular, hybrid), its load
///
/// ```text
/// ℓ = −ln(1 − λ_c / λ_sat(n)),   λ_c = λ (cellular) or (1 − φ)·λ (hybrid),
/// ```
///
/// λ_sat(n) the arrival rate at which n vehicles saturate the cellular link (utilisation 1). The
/// bound grows like 1/(1 − ρ) towards saturation, steepest at the box's corner of most vehicles
/// and highest rate, where a network of the natural inputs fitted worst; ℓ carries that growth.
#[derive(Debug, Clone, PartialEq)]
struct Features {
    kind: &'static str,
    /// (n_min, λ_sat(n) for n = n_min, n_min + 1, …), when the load is an input.
    saturation: Option<(usize, Vec<f64>)>,
}

impl Features {
    /// The features of a kind over a domain: the load input for cellular and hybrid.
    ///
    /// # Errors
    /// Those of the cellular model.
    fn for_domain(kind: &'static str, domain: &Domain) -> Result<Self> {
        let saturation = if kind == "mmwave" {
            None
        } else {
            let (lo, hi) = domain.n_vehicles;
            let rates = (lo..=hi)
                .map(|n| rate_at_utilisation("cellular", n, 0.0, 1.0))
                .collect::<Result<Vec<_>>>()?;
            Some((lo, rates))
        };
        Ok(Features { kind, saturation })
    }

    /// Number of network inputs.
    fn len(&self) -> usize {
        n_inputs(self.kind) + usize::from(self.saturation.is_some())
    }

    /// The input vector of a query, in `out`; returns its length.
    fn compute(&self, q: &Query, out: &mut [f64; MAX_INPUTS]) -> usize {
        out[0] = q.epsilon.ln();
        out[1] = q.arrival_rate.ln();
        out[2] = q.n_vehicles as f64;
        out[3] = q.snr_db.unwrap_or(0.0);
        out[4] = share_of(q);
        let k = n_inputs(self.kind);
        if let Some((n_min, rates)) = &self.saturation {
            let cellular_rate = if self.kind == "hybrid" {
                (1.0 - share_of(q)) * q.arrival_rate
            } else {
                q.arrival_rate
            };
            let sat = rates
                .get(q.n_vehicles.saturating_sub(*n_min))
                .copied()
                .unwrap_or(f64::INFINITY);
            out[k] = -(-(cellular_rate / sat).min(1.0 - 1e-9)).ln_1p();
            return k + 1;
        }
        k
    }

    /// The state entry of the saturation table (`null` without one).
    fn to_state(&self) -> serde_json::Value {
        match &self.saturation {
            Some((n_min, rates)) => serde_json::json!({ "n_min": n_min, "rates": rates }),
            None => serde_json::Value::Null,
        }
    }

    /// The features of a file: with the load when its inputs end with it (then the state's
    /// table must be valid).
    fn from_file(
        kind: &'static str,
        names: &[&str],
        state: &serde_json::Value,
        path: &str,
    ) -> Result<Self> {
        let base = input_names(kind);
        let with_load = names.len() == base.len() + 1 && names.last() == Some(&LOAD_INPUT);
        if names[..names.len().min(base.len())] != *base
            || !(names.len() == base.len() || with_load)
        {
            let mut expected = base.to_vec();
            expected.push(LOAD_INPUT);
            return Err(Error::model_file(
                path,
                format!(
                    "a {kind} surrogate has inputs {base:?} or {expected:?}, the file {names:?}"
                ),
            ));
        }
        if !with_load {
            return Ok(Features {
                kind,
                saturation: None,
            });
        }
        let table = state.get("cellular_saturation_rate");
        let n_min = table.and_then(|t| t.get("n_min")).and_then(|v| v.as_u64());
        let rates: Option<Vec<f64>> = table
            .and_then(|t| t.get("rates"))
            .and_then(|v| v.as_array())
            .and_then(|a| a.iter().map(|x| x.as_f64()).collect());
        match (n_min, rates) {
            (Some(n_min), Some(rates))
                if !rates.is_empty() && rates.iter().all(|r| r.is_finite() && *r > 0.0) =>
            {
                Ok(Features {
                    kind,
                    saturation: Some((n_min as usize, rates)),
                })
            }
            _ => Err(Error::model_file(
                path,
                "state.cellular_saturation_rate is not {\"n_min\": integer, \"rates\": \
                 [positive numbers]} (the load input needs it)",
            )),
        }
    }
}

/// The exact delay bound, s, of a kind's default profile (hybrid: with the query's share).
///
/// ```text
/// D = inf { d : ε(d) ≤ ε } of NetworkProfile::from_kind(kind).model(λ, n, snr)
/// ```
///
/// # Errors
/// [`Error::InvalidParameter`] for an invalid query; [`Error::Unstable`] without a finite bound.
pub fn exact_delay_bound(kind: &str, q: &Query) -> Result<f64> {
    exact_model(kind, q)?.delay_bound(q.epsilon)
}

/// The exact delay model of a kind's default profile under a query's conditions.
fn exact_model(kind: &str, q: &Query) -> Result<Box<dyn DelayModel>> {
    let kind = check_kind(kind)?;
    q.validate(kind)?;
    let c = Conditions::new(q.snr_db.unwrap_or(0.0), q.arrival_rate, q.n_vehicles)?;
    profile(kind, Some(share_of(q)))?.model(&c)
}

/// The fractional crossing slot d* ∈ (k − 1, k] of a slotted bound D = k·r at ε (module docs):
///
/// ```text
/// d* = (k − 1) + (ln ε(k − 1) − ln ε) / (ln ε(k − 1) − ln ε(k))     (k ≥ 1; d* = 0 for k = 0)
/// ```
///
/// # Errors
/// Those of the model's violation probability.
fn crossing_slots(model: &dyn DelayModel, epsilon: f64, bound_s: f64, slot_s: f64) -> Result<f64> {
    let k = (bound_s / slot_s).round();
    if k < 1.0 {
        return Ok(0.0);
    }
    let above = model.violation_probability((k - 1.0) * slot_s)?.ln(); // > ln ε
    let below = model.violation_probability(k * slot_s)?.ln(); // ≤ ln ε
    let t = (above - epsilon.ln()) / (above - below);
    // ε(k) = 0 gives t = 0 (d* = k − 1, the limit); a flat step (0/0) the top of the step.
    Ok(k - 1.0 + if t.is_nan() { 1.0 } else { t.clamp(0.0, 1.0) })
}

/// Utilisation of the worst corner (n, λ, snr) of a kind: the larger of the links' utilisations
/// with all the traffic on each (hybrid: φ = 0 loads the cellular link, φ = 1 the mmWave one).
fn worst_utilisation(kind: &str, rate: f64, n: usize, snr_db: f64) -> Result<f64> {
    let cellular = || -> Result<f64> {
        let NetworkProfile::Cellular(t) = NetworkProfile::from_kind("cellular")? else {
            unreachable!("the cellular profile")
        };
        Ok(CellularV2V::new(CellularParams {
            n_vehicles: n,
            arrival_rate: rate,
            ..t
        })?
        .utilisation())
    };
    let mmwave = || -> Result<f64> {
        let NetworkProfile::MmWave(mut t) = NetworkProfile::from_kind("mmwave")? else {
            unreachable!("the mmwave profile")
        };
        t.n_vehicles = n;
        t.arrival_rate = rate;
        t.snr_db = snr_db;
        Ok(MmWaveChain::new(t)?.utilisation())
    };
    Ok(match kind {
        "cellular" => cellular()?,
        "mmwave" => mmwave()?,
        _ => cellular()?.max(mmwave()?),
    })
}

/// The largest arrival rate (relative precision 1e-6) at which the worst utilisation of a kind
/// (n vehicles, SNR) stays below `target`: geometric bisection on [1e-3, 1e7] /s, utilisation
/// growing with the rate.
///
/// # Errors
/// Those of the models.
fn rate_at_utilisation(kind: &str, n: usize, snr_db: f64, target: f64) -> Result<f64> {
    let (mut lo, mut hi) = (1e-3_f64, 1e7_f64);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if worst_utilisation(kind, mid, n, snr_db)? < target {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi / lo < 1.0 + 1e-6 {
            break;
        }
    }
    Ok(lo)
}

impl Domain {
    /// The default domain of a kind: ε ∈ [1e-5, 0.1], n ∈ [2, 12], SNR ∈ [0, 30] dB, φ ∈ [0, 0.8],
    /// λ ∈ [λ_max/100, λ_max] with λ_max the rate at which the worst corner reaches
    /// [`MAX_UTILISATION`] (bisection on the rate; utilisation grows with the rate).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an unknown kind.
    pub fn default_for(kind: &str) -> Result<Self> {
        let kind = check_kind(kind)?;
        let (n_lo, n_hi) = (2, 12);
        let snr_lo = 0.0;
        let rate_max = rate_at_utilisation(kind, n_hi, snr_lo, MAX_UTILISATION)?;
        Ok(Domain {
            kind: kind.to_string(),
            epsilon: (1e-5, 0.1),
            arrival_rate: (rate_max / 100.0, rate_max),
            n_vehicles: (n_lo, n_hi),
            snr_db: (kind != "cellular").then_some((snr_lo, 30.0)),
            mmwave_share: (kind == "hybrid").then_some((0.0, MAX_MMWAVE_SHARE)),
        })
    }

    /// Whether a query lies in the box (unused inputs are not checked).
    pub fn contains(&self, q: &Query) -> bool {
        let within = |v: f64, (lo, hi): (f64, f64)| v >= lo && v <= hi;
        within(q.epsilon, self.epsilon)
            && within(q.arrival_rate, self.arrival_rate)
            && q.n_vehicles >= self.n_vehicles.0
            && q.n_vehicles <= self.n_vehicles.1
            && self
                .snr_db
                .is_none_or(|r| q.snr_db.is_some_and(|s| within(s, r)))
            && self.mmwave_share.is_none_or(|r| within(share_of(q), r))
    }

    /// The box in network-input units, as stored in the file, with the range `load` of the
    /// derived load input when the features have it.
    fn to_file(&self, load: Option<(f64, f64)>) -> Vec<InputDomain> {
        let d = |name: &str, (min, max): (f64, f64)| InputDomain {
            name: name.to_string(),
            min,
            max,
        };
        let mut v = vec![
            d("ln_epsilon", (self.epsilon.0.ln(), self.epsilon.1.ln())),
            d(
                "ln_arrival_rate",
                (self.arrival_rate.0.ln(), self.arrival_rate.1.ln()),
            ),
            d(
                "n_vehicles",
                (self.n_vehicles.0 as f64, self.n_vehicles.1 as f64),
            ),
        ];
        if let Some(r) = self.snr_db {
            v.push(d("snr_db", r));
        }
        if let Some(r) = self.mmwave_share {
            v.push(d("mmwave_share", r));
        }
        if let Some(r) = load {
            v.push(d(LOAD_INPUT, r));
        }
        v
    }

    /// The box from a file's domain (network units; the inputs are checked by
    /// [`Features::from_file`]).
    fn from_file(kind: &str, d: &[InputDomain]) -> Self {
        let n = (d[2].min.ceil().max(2.0) as usize, d[2].max.floor() as usize);
        let natural = |name: &str| d.iter().find(|x| x.name == name).map(|x| (x.min, x.max));
        Domain {
            kind: kind.to_string(),
            epsilon: (d[0].min.exp(), d[0].max.exp().min(1.0 - 1e-12)),
            arrival_rate: (d[1].min.exp(), d[1].max.exp()),
            n_vehicles: n,
            snr_db: natural("snr_db"),
            mmwave_share: natural("mmwave_share"),
        }
    }

    /// The box widened by `frac` of each continuous axis's width (network units) on both sides,
    /// the arrival-rate ceiling by `frac / 2`, φ kept in [0, 1]: the training box.
    fn padded(&self, frac: f64) -> Domain {
        let log_pad = |(lo, hi): (f64, f64), up: f64| {
            let w = hi.ln() - lo.ln();
            ((lo.ln() - frac * w).exp(), (hi.ln() + up * w).exp())
        };
        let lin_pad = |(lo, hi): (f64, f64)| (lo - frac * (hi - lo), hi + frac * (hi - lo));
        Domain {
            kind: self.kind.clone(),
            epsilon: {
                let (lo, hi) = log_pad(self.epsilon, frac);
                (lo, hi.min(0.5))
            },
            arrival_rate: log_pad(self.arrival_rate, frac / 2.0),
            n_vehicles: self.n_vehicles,
            snr_db: self.snr_db.map(lin_pad),
            mmwave_share: self.mmwave_share.map(|r| {
                let (lo, hi) = lin_pad(r);
                (lo.max(0.0), hi.min(1.0))
            }),
        }
    }

    /// A uniform random point of the box (ε and λ log-uniform; n, SNR and φ uniform).
    pub fn sample<R: Rng + ?Sized>(&self, g: &mut R) -> Query {
        let log_uniform = |g: &mut R, (lo, hi): (f64, f64)| {
            (lo.ln() + (hi.ln() - lo.ln()) * g.random::<f64>()).exp()
        };
        Query {
            epsilon: log_uniform(g, self.epsilon),
            arrival_rate: log_uniform(g, self.arrival_rate),
            n_vehicles: g.random_range(self.n_vehicles.0..=self.n_vehicles.1),
            snr_db: self
                .snr_db
                .map(|(lo, hi)| lo + (hi - lo) * g.random::<f64>()),
            mmwave_share: self
                .mmwave_share
                .map(|(lo, hi)| lo + (hi - lo) * g.random::<f64>()),
        }
    }

    /// A grid with `per_axis` levels on every continuous input (log-spaced for ε and λ) and
    /// about `per_axis` vehicle counts.
    fn grid(&self, per_axis: usize) -> Vec<Query> {
        let k = per_axis.max(2);
        let lin = |(lo, hi): (f64, f64)| -> Vec<f64> {
            (0..k)
                .map(|i| lo + (hi - lo) * i as f64 / (k - 1) as f64)
                .collect()
        };
        let logs = |r: (f64, f64)| -> Vec<f64> {
            lin((r.0.ln(), r.1.ln()))
                .into_iter()
                .map(f64::exp)
                .collect()
        };
        let mut ns: Vec<usize> = lin((self.n_vehicles.0 as f64, self.n_vehicles.1 as f64))
            .into_iter()
            .map(|x| x.round() as usize)
            .collect();
        ns.dedup();
        let snrs = self
            .snr_db
            .map_or(vec![None], |r| lin(r).into_iter().map(Some).collect());
        let shares = self
            .mmwave_share
            .map_or(vec![None], |r| lin(r).into_iter().map(Some).collect());
        let mut out = Vec::new();
        for &epsilon in &logs(self.epsilon) {
            for &arrival_rate in &logs(self.arrival_rate) {
                for &n_vehicles in &ns {
                    for &snr_db in &snrs {
                        for &mmwave_share in &shares {
                            out.push(Query {
                                epsilon,
                                arrival_rate,
                                n_vehicles,
                                snr_db,
                                mmwave_share,
                            });
                        }
                    }
                }
            }
        }
        out
    }
}

/// Labelled data: the queries and ln D for each (`None`: no finite bound, unstable).
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The queries.
    pub queries: Vec<Query>,
    /// ln of the exact bound, or `None` when the point is unstable.
    pub ln_bound: Vec<Option<f64>>,
    /// A slotted model's fractional crossing slot d* (module docs); `None` for a continuous
    /// model or an unstable point.
    pub crossing_slots: Vec<Option<f64>>,
}

impl Dataset {
    /// Number of unstable points.
    pub fn unstable(&self) -> usize {
        self.ln_bound.iter().filter(|l| l.is_none()).count()
    }

    /// The stable points as (query, ln D, regression target): the target is ln D, or
    /// ln(1 + d*) for a slotted model (module docs).
    pub fn stable(&self) -> impl Iterator<Item = (&Query, f64, f64)> + '_ {
        self.queries
            .iter()
            .zip(&self.ln_bound)
            .zip(&self.crossing_slots)
            .filter_map(|((q, l), c)| l.map(|l| (q, l, c.map_or(l, f64::ln_1p))))
    }
}

/// Labels `queries` with the exact bound of `kind` (and, for a slotted model, the crossing slot
/// d*), in parallel (rayon); `progress(k)` is called after each block with the number done in it.
///
/// # Errors
/// Any error of the exact model other than [`Error::Unstable`] (which becomes a `None` label).
pub fn label(
    kind: &str,
    queries: Vec<Query>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Dataset> {
    let one = |q: &Query| -> Result<(Option<f64>, Option<f64>)> {
        let bound = exact_model(kind, q).and_then(|m| {
            let d = m.delay_bound(q.epsilon)?;
            let crossing = match m.resolution_s() {
                Some(r) => Some(crossing_slots(&*m, q.epsilon, d, r)?),
                None => None,
            };
            Ok((d, crossing))
        });
        match bound {
            Ok((d, crossing)) => Ok((Some(d.ln()), crossing)),
            Err(Error::Unstable { .. }) => Ok((None, None)),
            Err(e) => Err(e),
        }
    };
    let (ln_bound, crossing_slots) = queries
        .par_chunks(64)
        .map(|chunk| {
            let r = chunk.iter().map(one).collect::<Result<Vec<_>>>();
            progress(chunk.len());
            r
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .unzip();
    Ok(Dataset {
        queries,
        ln_bound,
        crossing_slots,
    })
}

/// What to do with a query outside the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutOfDomain {
    /// Compute the exact bound (the default).
    Exact,
    /// Return [`Error::InvalidParameter`].
    Raise,
}

impl OutOfDomain {
    /// From the Python spelling `"exact"` / `"fallback"` or `"raise"`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for another name.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "exact" | "fallback" => Ok(OutOfDomain::Exact),
            "raise" => Ok(OutOfDomain::Raise),
            other => Err(Error::invalid(
                "on_out_of_domain",
                format!("{other:?}"),
                "\"exact\" (fall back to the exact bound) or \"raise\"",
            )),
        }
    }
}

/// Settings of a training run.
#[derive(Debug, Clone)]
pub struct TrainSettings {
    /// Random training points (besides the grid).
    pub points: usize,
    /// Levels per continuous axis of the grid.
    pub grid_per_axis: usize,
    /// Held-out calibration points (≥ [`MIN_CALIBRATION_POINTS`]).
    pub calibration_points: usize,
    /// Fresh test points after calibration (reported, not used).
    pub test_points: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Epochs per learning-rate stage.
    pub epochs_per_stage: usize,
    /// Learning rates of the stages (Adam restarts at each).
    pub learning_rates: Vec<f64>,
    /// Mini-batch size.
    pub batch_size: usize,
    /// Seed of points, initial weights and batches.
    pub seed: u64,
}

impl TrainSettings {
    /// The shipped settings of a kind: [`TrainSettings::new`] with 12-12 hidden units for
    /// cellular (its exact bound takes ≈ 11 µs, so the surrogate must answer in ≈ 0.1 µs to be
    /// 100× faster; with the load input 12-12 fits to a median overestimate of ≈ 1.8 %, 16-16
    /// to 1.5 % at ≈ 1.5× the cost) and 32-32 for mmwave and hybrid.
    pub fn for_kind(kind: &str, points: usize, seed: u64) -> Self {
        let mut s = Self::new(points, seed);
        if kind == "cellular" {
            s.hidden = vec![12, 12];
        }
        s
    }

    /// Defaults for `points` random points and a seed: 32-32 hidden units, 4 stages, 100,000
    /// calibration points.
    pub fn new(points: usize, seed: u64) -> Self {
        TrainSettings {
            points,
            grid_per_axis: 6,
            calibration_points: 100_000,
            test_points: 2000,
            hidden: vec![32, 32],
            epochs_per_stage: 120,
            learning_rates: vec![3e-3, 1e-3, 3e-4, 1e-4],
            batch_size: 64,
            seed,
        }
    }
}

/// Progress callbacks of a training run: (phase name, total units) at the start of a phase, then
/// the units done.
pub trait Progress: Sync {
    /// A phase begins.
    fn start(&self, phase: &str, total: usize);
    /// `k` more units of the phase are done.
    fn advance(&self, k: usize);
}

/// A progress sink that reports nothing.
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _: &str, _: usize) {}
    fn advance(&self, _: usize) {}
}

/// The neural surrogate of one network kind.
#[derive(Debug)]
pub struct Surrogate {
    kind: &'static str,
    mlp: Mlp,
    features: Features,
    margin: f64,
    domain: Domain,
    /// Smallest arrival rate at which the data had an unstable point; queries at or above it go
    /// to the exact model.
    unstable_from_rate: Option<f64>,
    /// The slot of a slotted model: answers are rounded up to whole slots.
    resolution_s: Option<f64>,
    on_out_of_domain: OutOfDomain,
    file: ModelFile,
    /// The workspace of [`Surrogate::delay_bound`], reused while no other thread holds it.
    spare: Mutex<Option<Workspace>>,
}

impl Clone for Surrogate {
    fn clone(&self) -> Self {
        Surrogate {
            kind: self.kind,
            mlp: self.mlp.clone(),
            features: self.features.clone(),
            margin: self.margin,
            domain: self.domain.clone(),
            unstable_from_rate: self.unstable_from_rate,
            resolution_s: self.resolution_s,
            on_out_of_domain: self.on_out_of_domain,
            file: self.file.clone(),
            spare: Mutex::new(None),
        }
    }
}

/// The surrogate's answer from the network output y (module docs): exp(y + m), or for a slotted
/// model max(1, ⌈exp(y + m) − 1⌉) whole slots.
fn finish(y: f64, margin: f64, resolution_s: Option<f64>) -> f64 {
    let d = (y + margin).exp();
    match resolution_s {
        Some(r) => (d - 1.0).ceil().max(1.0) * r,
        None => d,
    }
}

fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

impl Surrogate {
    /// Generates data, trains, calibrates and packs a surrogate of `kind`. `command` is recorded
    /// in the file's provenance.
    ///
    /// ```text
    /// training set  = grid(grid_per_axis) ∪ `points` random points (stable ones only)
    /// margin m      = max_{calibration} (ln D − y) + SAFETY_MARGIN  (slotted: see module docs)
    /// training box  = the domain padded by TRAIN_PADDING; calibration and test: the domain
    /// overestimate  = D̂/D − 1 on the calibration and on a fresh test set
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for fewer than [`MIN_CALIBRATION_POINTS`] calibration points,
    /// no stable training point, or invalid settings; [`Error::Numerical`] on divergence.
    pub fn train(
        kind: &str,
        settings: &TrainSettings,
        command: &str,
        progress: &dyn Progress,
    ) -> Result<(Surrogate, BTreeMap<String, f64>)> {
        let kind = check_kind(kind)?;
        check::at_least(
            "calibration_points",
            settings.calibration_points,
            MIN_CALIBRATION_POINTS,
        )?;
        check::at_least("epochs_per_stage", settings.epochs_per_stage, 1)?;
        let domain = Domain::default_for(kind)?;
        let mut g = rng(settings.seed);
        let train_box = domain.padded(TRAIN_PADDING);
        let mut train_q = train_box.grid(settings.grid_per_axis);
        train_q.extend((0..settings.points).map(|_| train_box.sample(&mut g)));
        let calib_q: Vec<Query> = (0..settings.calibration_points)
            .map(|_| domain.sample(&mut g))
            .collect();
        let test_q: Vec<Query> = (0..settings.test_points)
            .map(|_| domain.sample(&mut g))
            .collect();
        let total = train_q.len() + calib_q.len() + test_q.len();
        progress.start("exact bounds", total);
        let adv = |k| progress.advance(k);
        let train = label(kind, train_q, &adv)?;
        let calib = label(kind, calib_q, &adv)?;
        let test = label(kind, test_q, &adv)?;

        let features = Features::for_domain(kind, &domain)?;
        let d = features.len();
        // The exact bounds of slotted models (mmWave) are whole slots: a staircase in every
        // input. The network learns the continuous crossing slot, ln(1 + d*), instead (module
        // docs). Tried before (safegap 0.1.0): learning the middle of each step, ln((k − ½)·r),
        // needed a margin ≥ 0.9·ln 2 and still left 1 underestimate in 3,000 fresh points.
        let resolution_s = {
            let mid = domain.sample(&mut g);
            exact_model(kind, &mid)?.resolution_s()
        };
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        let mut buf = [0.0; MAX_INPUTS];
        for (q, _, target) in train.stable() {
            features.compute(q, &mut buf);
            xs.extend_from_slice(&buf[..d]);
            ys.push(target);
        }
        if ys.is_empty() {
            return Err(Error::invalid(
                "points",
                settings.points,
                "a training set with at least one stable point",
            ));
        }
        let set = TrainingSet::new(xs, d, ys, 1, None)?;
        let arch = Architecture {
            inputs: d,
            hidden: settings.hidden.clone(),
            outputs: 1,
            output: OutputActivation::Identity,
        };
        let mut mlp = Mlp::new(arch, Normalisation::fit(&set), settings.seed)?;
        let mut metrics = BTreeMap::new();
        metrics.insert("train_loss_initial".into(), mlp.loss(&set)?);
        progress.start(
            "training epochs",
            settings.epochs_per_stage * settings.learning_rates.len(),
        );
        for (stage, &lr) in settings.learning_rates.iter().enumerate() {
            // Small chunks of epochs so the progress bar moves; Adam restarts at each stage.
            let chunk = settings.epochs_per_stage.div_ceil(4);
            let mut done = 0;
            while done < settings.epochs_per_stage {
                let epochs = chunk.min(settings.epochs_per_stage - done);
                let config = TrainConfig {
                    epochs,
                    batch_size: settings.batch_size,
                    learning_rate: lr,
                    seed: child_seed(settings.seed, ((stage as u64) << 32) ^ done as u64),
                    ..TrainConfig::default()
                };
                mlp.train(&set, &config)?;
                done += epochs;
                progress.advance(epochs);
            }
        }
        metrics.insert("train_loss_final".into(), mlp.loss(&set)?);

        // (exact bound, regression target, network output) of every stable point of a set.
        let outputs = |data: &Dataset, mlp: &Mlp| -> Result<Vec<(f64, f64, f64)>> {
            let mut ws = mlp.workspace();
            let mut buf = [0.0; MAX_INPUTS];
            let mut out = Vec::new();
            for (q, l, target) in data.stable() {
                features.compute(q, &mut buf);
                // Slotted bounds are k·r exactly: snap exp(ln D) back to the grid so that
                // round-off is not counted as an over- or underestimate.
                let exact = match resolution_s {
                    Some(r) => (l.exp() / r).round() * r,
                    None => l.exp(),
                };
                let y = mlp.forward_into(&buf[..d], &mut ws)?[0];
                out.push((exact, target, y));
            }
            Ok(out)
        };
        let calib_out = outputs(&calib, &mlp)?;
        if calib_out.len() < MIN_CALIBRATION_POINTS {
            return Err(Error::invalid(
                "calibration_points",
                calib_out.len(),
                format!("at least {MIN_CALIBRATION_POINTS} stable calibration points"),
            ));
        }
        // The margin each point needs: ln D − y (continuous), or for a slotted bound of k ≥ 2
        // slots ln k − y, so that exp(y + m) − 1 > k − 1 rounds up to k (one slot is the
        // smallest answer, so k ≤ 1 needs nothing).
        let needed = |&(exact, _, y): &(f64, f64, f64)| match resolution_s {
            Some(r) if exact > r * (1.0 + 1e-9) => (exact / r).round().ln() - y,
            Some(_) => f64::NEG_INFINITY,
            None => exact.ln() - y,
        };
        let worst = calib_out
            .iter()
            .map(needed)
            .fold(f64::NEG_INFINITY, f64::max);
        let margin = worst.max(0.0) + SAFETY_MARGIN;
        let over = |points: &[(f64, f64, f64)]| -> Vec<f64> {
            let mut v: Vec<f64> = points
                .iter()
                .map(|&(exact, _, y)| finish(y, margin, resolution_s) / exact - 1.0)
                .collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let oc = over(&calib_out);
        let test_out = outputs(&test, &mlp)?;
        let ot = over(&test_out);
        let rms = |p: &[(f64, f64, f64)]| {
            (p.iter().map(|&(_, t, y)| (t - y).powi(2)).sum::<f64>() / p.len().max(1) as f64).sqrt()
        };
        // Only points of the query box count: the padded training box reaches past it (e.g. SNR
        // below the box's floor), where instability says nothing about the box.
        let unstable_from_rate = [&train, &calib, &test]
            .iter()
            .flat_map(|ds| ds.queries.iter().zip(&ds.ln_bound))
            .filter(|(q, l)| l.is_none() && domain.contains(q))
            .map(|(q, _)| q.arrival_rate)
            .reduce(f64::min);
        for (name, v) in [
            ("points_train", train.queries.len() as f64),
            ("points_train_unstable", train.unstable() as f64),
            ("points_calibration", calib.queries.len() as f64),
            ("points_calibration_unstable", calib.unstable() as f64),
            ("points_test", test.queries.len() as f64),
            ("points_test_unstable", test.unstable() as f64),
            ("rms_ln_error_calibration", rms(&calib_out)),
            ("calibration_margin_ln", margin),
            ("overestimate_median_calibration", quantile(&oc, 0.5)),
            ("overestimate_p99_calibration", quantile(&oc, 0.99)),
            ("overestimate_max_calibration", quantile(&oc, 1.0)),
            ("overestimate_median_test", quantile(&ot, 0.5)),
            (
                "overestimate_mean_test",
                ot.iter().sum::<f64>() / ot.len().max(1) as f64,
            ),
            ("overestimate_p99_test", quantile(&ot, 0.99)),
            (
                "underestimates_test",
                ot.iter().filter(|&&o| o < 0.0).count() as f64,
            ),
            ("max_utilisation", MAX_UTILISATION),
        ] {
            metrics.insert(name.to_string(), v);
        }
        let state = serde_json::json!({
            "unstable_from_rate": unstable_from_rate,
            "resolution_s": resolution_s,
            "slot_target": resolution_s.map(|_| SLOT_TARGET),
            "cellular_saturation_rate": features.to_state(),
        });
        // The load input's range over the calibration points (informational: the box is the
        // natural inputs').
        let load_range = features.saturation.as_ref().map(|_| {
            let mut buf = [0.0; MAX_INPUTS];
            calib
                .queries
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                    features.compute(q, &mut buf);
                    (lo.min(buf[d - 1]), hi.max(buf[d - 1]))
                })
        });
        let profile_json = serde_json::json!({
            "network": kind,
            "template": format!("{:?}", NetworkProfile::from_kind(kind)?),
        });
        let file = ModelFile::new(
            FILE_KIND,
            &mlp,
            domain.to_file(load_range),
            margin,
            profile_json,
            metrics.clone(),
            Provenance {
                command: command.to_string(),
                seed: settings.seed,
                safegap_version: crate::VERSION.to_string(),
            },
            state,
        )?;
        Ok((Surrogate::from_model_file(file, "<trained>")?, metrics))
    }

    /// The surrogate in a validated model file.
    ///
    /// # Errors
    /// [`Error::ModelFile`] for another kind, an unknown network, inputs that do not match the
    /// network kind, or a bad state.
    pub fn from_model_file(file: ModelFile, path: &str) -> Result<Self> {
        if file.kind != FILE_KIND {
            return Err(Error::model_file(
                path,
                format!("kind is {:?}, expected {FILE_KIND:?}", file.kind),
            ));
        }
        let network = file.profile.get("network").and_then(|v| v.as_str());
        let kind = network
            .and_then(|n| KINDS.iter().copied().find(|k| *k == n))
            .ok_or_else(|| {
                Error::model_file(
                    path,
                    format!("profile.network is {network:?}, expected a network kind"),
                )
            })?;
        if file.architecture.outputs != 1 || file.architecture.output != OutputActivation::Identity
        {
            return Err(Error::model_file(
                path,
                "a surrogate has one identity output",
            ));
        }
        let names: Vec<&str> = file.domain.iter().map(|x| x.name.as_str()).collect();
        let features = Features::from_file(kind, &names, &file.state, path)?;
        let domain = Domain::from_file(kind, &file.domain);
        let unstable_from_rate = match file.state.get("unstable_from_rate") {
            None | Some(serde_json::Value::Null) => None,
            Some(v) => Some(v.as_f64().filter(|r| r.is_finite()).ok_or_else(|| {
                Error::model_file(path, "state.unstable_from_rate is not a number or null")
            })?),
        };
        let resolution_s = match file.state.get("resolution_s") {
            None | Some(serde_json::Value::Null) => None,
            Some(v) => Some(
                v.as_f64()
                    .filter(|r| r.is_finite() && *r > 0.0)
                    .ok_or_else(|| {
                        Error::model_file(
                            path,
                            "state.resolution_s is not a positive number or null",
                        )
                    })?,
            ),
        };
        if resolution_s.is_some()
            && file.state.get("slot_target").and_then(|v| v.as_str()) != Some(SLOT_TARGET)
        {
            return Err(Error::model_file(
                path,
                format!(
                    "state.slot_target is not {SLOT_TARGET:?}: a slotted surrogate from an older \
                     safegap (another output); retrain it with `safegap train-surrogate`"
                ),
            ));
        }
        Ok(Surrogate {
            kind,
            mlp: file.network(),
            features,
            margin: file.calibration_margin,
            domain,
            unstable_from_rate,
            resolution_s,
            on_out_of_domain: OutOfDomain::Exact,
            file,
            spare: Mutex::new(None),
        })
    }

    /// Reads a surrogate model file.
    ///
    /// # Errors
    /// [`Error::ModelFile`] for a missing, corrupt, truncated, wrong-version or wrong-kind file.
    pub fn load(path: &Path) -> Result<Self> {
        let file = ModelFile::read(path)?;
        Self::from_model_file(file, &path.display().to_string())
    }

    /// Writes the model file.
    ///
    /// # Errors
    /// [`Error::ModelFile`] when it cannot be written.
    pub fn save(&self, path: &Path) -> Result<()> {
        self.file.write(path)
    }

    /// The same surrogate with another out-of-domain policy.
    pub fn with_out_of_domain(mut self, policy: OutOfDomain) -> Self {
        self.on_out_of_domain = policy;
        self
    }

    /// The network kind.
    pub fn kind(&self) -> &'static str {
        self.kind
    }

    /// The valid input box.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// The calibration margin m (log units).
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// The out-of-domain policy.
    pub fn on_out_of_domain(&self) -> OutOfDomain {
        self.on_out_of_domain
    }

    /// The model file.
    pub fn model_file(&self) -> &ModelFile {
        &self.file
    }

    /// A workspace for [`Surrogate::delay_bound_with`].
    pub fn workspace(&self) -> Workspace {
        self.mlp.workspace()
    }

    /// The surrogate delay bound, s, with a caller-held workspace (no allocation in the domain).
    ///
    /// ```text
    /// in the domain (and below the smallest unstable rate seen): D̂ = exp(MLP(x) + m),
    ///     rounded up to whole slots r for a slotted model: D̂ = max(1, ⌈exp(MLP(x) + m)/r⌉)·r
    /// otherwise: the exact bound (default) or InvalidParameter (OutOfDomain::Raise)
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid query, a `kind` other than the model's, or a
    /// query outside the domain under [`OutOfDomain::Raise`]; [`Error::Unstable`] from the exact
    /// fallback.
    pub fn delay_bound_with(&self, kind: &str, q: &Query, ws: &mut Workspace) -> Result<f64> {
        if kind != self.kind {
            return Err(Error::invalid(
                "kind",
                format!("{kind:?}"),
                format!("{:?}, the network kind of this surrogate model", self.kind),
            ));
        }
        q.validate(self.kind)?;
        if !self.domain.contains(q) {
            return match self.on_out_of_domain {
                OutOfDomain::Exact => exact_delay_bound(self.kind, q),
                OutOfDomain::Raise => Err(self.out_of_domain_error(q)),
            };
        }
        if self.unstable_from_rate.is_some_and(|r| q.arrival_rate >= r) {
            return exact_delay_bound(self.kind, q);
        }
        let mut x = [0.0; MAX_INPUTS];
        let d = self.features.compute(q, &mut x);
        let y = self.mlp.forward_into(&x[..d], ws)?[0];
        Ok(finish(y, self.margin, self.resolution_s))
    }

    /// [`Surrogate::delay_bound_with`] with the surrogate's own workspace (kept between calls;
    /// a fresh one when another thread is using it), so a single query does not allocate.
    ///
    /// # Errors
    /// As [`Surrogate::delay_bound_with`].
    pub fn delay_bound(&self, kind: &str, q: &Query) -> Result<f64> {
        match self.spare.try_lock() {
            Ok(mut guard) => {
                let ws = guard.get_or_insert_with(|| self.workspace());
                self.delay_bound_with(kind, q, ws)
            }
            Err(_) => self.delay_bound_with(kind, q, &mut self.workspace()),
        }
    }

    /// Bounds for many queries, in parallel (rayon), one workspace per block.
    ///
    /// # Errors
    /// The first error of any query, as [`Surrogate::delay_bound_with`].
    pub fn delay_bound_batch(&self, kind: &str, queries: &[Query]) -> Result<Vec<f64>> {
        let blocks: Vec<Vec<f64>> = queries
            .par_chunks(1024)
            .map(|chunk| {
                let mut ws = self.workspace();
                chunk
                    .iter()
                    .map(|q| self.delay_bound_with(kind, q, &mut ws))
                    .collect::<Result<Vec<f64>>>()
            })
            .collect::<Result<_>>()?;
        Ok(blocks.into_iter().flatten().collect())
    }

    /// The exact bound of the model's own profile for the same query.
    ///
    /// # Errors
    /// As [`exact_delay_bound`]; a `kind` other than the model's.
    pub fn exact_delay_bound(&self, kind: &str, q: &Query) -> Result<f64> {
        if kind != self.kind {
            return Err(Error::invalid(
                "kind",
                format!("{kind:?}"),
                format!("{:?}, the network kind of this surrogate model", self.kind),
            ));
        }
        exact_delay_bound(self.kind, q)
    }

    fn out_of_domain_error(&self, q: &Query) -> Error {
        let d = &self.domain;
        let (name, value, range) = if !(q.epsilon >= d.epsilon.0 && q.epsilon <= d.epsilon.1) {
            ("epsilon", q.epsilon.to_string(), d.epsilon)
        } else if !(q.arrival_rate >= d.arrival_rate.0 && q.arrival_rate <= d.arrival_rate.1) {
            ("arrival_rate", q.arrival_rate.to_string(), d.arrival_rate)
        } else if q.n_vehicles < d.n_vehicles.0 || q.n_vehicles > d.n_vehicles.1 {
            (
                "n_vehicles",
                q.n_vehicles.to_string(),
                (d.n_vehicles.0 as f64, d.n_vehicles.1 as f64),
            )
        } else if let Some(r) = d
            .snr_db
            .filter(|r| q.snr_db.is_none_or(|s| !(s >= r.0 && s <= r.1)))
        {
            ("snr_db", format!("{:?}", q.snr_db), r)
        } else {
            (
                "mmwave_share",
                share_of(q).to_string(),
                d.mmwave_share.unwrap_or((0.0, 1.0)),
            )
        };
        Error::invalid(
            name,
            value,
            format!(
                "a value in [{}, {}], the surrogate's domain (on_out_of_domain=\"raise\"; the \
                 default falls back to the exact bound)",
                range.0, range.1
            ),
        )
    }
}

/// The surrogate as IDC's bound provider: conditions → query (hybrid: the given mmWave share).
pub struct SurrogateBound {
    surrogate: Surrogate,
    mmwave_share: f64,
}

impl SurrogateBound {
    /// A provider from a surrogate; `mmwave_share` is the hybrid's φ (ignored by other kinds).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless φ ∈ [0, 1].
    pub fn new(surrogate: Surrogate, mmwave_share: f64) -> Result<Self> {
        check::in_closed("mmwave_share", mmwave_share, 0.0, 1.0)?;
        Ok(SurrogateBound {
            surrogate,
            mmwave_share,
        })
    }
}

impl BoundProvider for SurrogateBound {
    fn delay_bound(&self, c: &Conditions, epsilon: f64) -> Result<f64> {
        c.validate()?;
        let q = Query {
            epsilon,
            arrival_rate: c.arrival_rate,
            n_vehicles: c.n_vehicles,
            snr_db: Some(c.snr_db),
            mmwave_share: Some(self.mmwave_share),
        };
        self.surrogate.delay_bound(self.surrogate.kind, &q)
    }
}

/// The hybrid share when a profile is the default of its kind up to the per-step fields
/// (vehicles, load, SNR, which every step's conditions replace; hybrid: any share, split
/// combination); `None` otherwise. Only these profiles are what a shipped surrogate models.
pub fn is_default_profile(p: &NetworkProfile) -> Option<f64> {
    fn cell(c: &CellularParams) -> CellularParams {
        CellularParams {
            n_vehicles: 2,
            arrival_rate: 1.0,
            ..c.clone()
        }
    }
    fn mm(m: &crate::network::MmWaveParams) -> crate::network::MmWaveParams {
        crate::network::MmWaveParams {
            n_vehicles: 2,
            arrival_rate: 1.0,
            snr_db: 0.0,
            ..m.clone()
        }
    }
    let default = NetworkProfile::from_kind(p.kind()).ok()?;
    match (p, &default) {
        (NetworkProfile::Cellular(a), NetworkProfile::Cellular(b)) => {
            (cell(a) == cell(b)).then_some(0.5)
        }
        (NetworkProfile::MmWave(a), NetworkProfile::MmWave(b)) => (mm(a) == mm(b)).then_some(0.5),
        (
            NetworkProfile::Hybrid {
                cellular,
                mmwave,
                mmwave_share,
                combine: Combine::Split,
            },
            NetworkProfile::Hybrid {
                cellular: c0,
                mmwave: m0,
                ..
            },
        ) => (cell(cellular) == cell(c0) && mm(mmwave) == mm(m0)).then_some(*mmwave_share),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domains_are_stable_at_the_worst_corner() {
        for kind in KINDS {
            let d = Domain::default_for(kind).unwrap();
            let q = Query {
                epsilon: d.epsilon.0,
                arrival_rate: d.arrival_rate.1,
                n_vehicles: d.n_vehicles.1,
                snr_db: d.snr_db.map(|r| r.0),
                mmwave_share: Some(0.0),
            };
            let b = exact_delay_bound(kind, &q).unwrap();
            assert!(b.is_finite() && b > 0.0, "{kind}: {b}");
            let u = worst_utilisation(kind, d.arrival_rate.1, d.n_vehicles.1, 0.0).unwrap();
            assert!(u <= MAX_UTILISATION + 1e-6 && u > 0.85, "{kind}: {u}");
        }
    }

    fn mmwave_query(epsilon: f64) -> Query {
        Query {
            epsilon,
            arrival_rate: 20_000.0,
            n_vehicles: 9,
            snr_db: Some(8.0),
            mmwave_share: None,
        }
    }

    #[test]
    fn crossing_slot_lies_in_the_step_of_the_bound_and_falls_with_epsilon() {
        let mut last = f64::INFINITY;
        let mut slots_seen = Vec::new();
        for i in 0..60 {
            let eps = 10f64.powf(-5.0 + 4.0 * f64::from(i) / 59.0);
            let q = mmwave_query(eps);
            let m = exact_model("mmwave", &q).unwrap();
            let r = m.resolution_s().unwrap();
            let d = m.delay_bound(eps).unwrap();
            let k = (d / r).round();
            let c = crossing_slots(&*m, eps, d, r).unwrap();
            assert!(
                c > k - 1.0 && c <= k,
                "ε {eps}: d* {c} outside ({}, {k}]",
                k - 1.0
            );
            assert_eq!(c.ceil(), k);
            assert!(c <= last + 1e-12, "d* rises with ε at {eps}: {c} > {last}");
            last = c;
            slots_seen.push(k);
        }
        slots_seen.dedup();
        assert!(
            slots_seen.len() >= 2,
            "the sweep crosses a step: {slots_seen:?}"
        );
    }

    #[test]
    fn slotted_answer_reaches_the_step_exactly_when_y_plus_m_exceeds_ln_k() {
        let r = 0.125e-3;
        for k in 1..40u32 {
            let k = f64::from(k);
            for dy in [-1e-3, -1e-9, 1e-9, 1e-3, 0.3] {
                let d = finish(k.ln() + dy, 0.0, Some(r)) / r;
                let rounded = d.round();
                assert!((d - rounded).abs() < 1e-9, "whole slots: {d}");
                if dy > 0.0 {
                    assert!(rounded >= k, "k {k}, dy {dy}: {rounded} slots");
                } else if k > 1.0 {
                    assert!(rounded <= k - 1.0, "k {k}, dy {dy}: {rounded} slots");
                }
            }
        }
    }

    #[test]
    fn load_input_grows_with_the_cellular_rate_and_is_finite_in_the_box() {
        for kind in ["cellular", "hybrid"] {
            let d = Domain::default_for(kind).unwrap();
            let f = Features::for_domain(check_kind(kind).unwrap(), &d).unwrap();
            let (n_min, rates) = f.saturation.clone().unwrap();
            assert_eq!(n_min, 2);
            assert!(rates.windows(2).all(|w| w[1] < w[0]), "{kind}: {rates:?}");
            // The box's ceiling is 0.9 utilisation at n = 12: below saturation.
            assert!(d.arrival_rate.1 < rates[rates.len() - 1]);
            let mut buf = [0.0; MAX_INPUTS];
            let mut prev = f64::NEG_INFINITY;
            for i in 0..20 {
                let t = f64::from(i) / 19.0;
                let q = Query {
                    epsilon: 1e-3,
                    arrival_rate: d.arrival_rate.0 + t * (d.arrival_rate.1 - d.arrival_rate.0),
                    n_vehicles: 12,
                    snr_db: Some(10.0),
                    mmwave_share: Some(0.0),
                };
                let len = f.compute(&q, &mut buf);
                assert_eq!(len, n_inputs(kind) + 1);
                let load = buf[len - 1];
                assert!(
                    load.is_finite() && load > prev,
                    "{kind}: {load} after {prev}"
                );
                prev = load;
            }
        }
        let d = Domain::default_for("mmwave").unwrap();
        assert!(Features::for_domain("mmwave", &d)
            .unwrap()
            .saturation
            .is_none());
    }

    #[test]
    fn small_training_run_is_conservative_on_its_calibration_set() {
        let mut s = TrainSettings::new(300, 7);
        s.calibration_points = MIN_CALIBRATION_POINTS;
        s.test_points = 200;
        s.grid_per_axis = 3;
        s.hidden = vec![8];
        s.epochs_per_stage = 3;
        let (sur, m) = Surrogate::train("cellular", &s, "test", &Silent).unwrap();
        assert!(m["overestimate_max_calibration"] >= 0.0);
        assert!(m["overestimate_median_calibration"] >= 0.0);
        assert!(sur.margin() > 0.0);
        let file = ModelFile::from_json(&sur.model_file().to_json(), "mem").unwrap();
        let again = Surrogate::from_model_file(file, "mem").unwrap();
        let q = Query {
            epsilon: 1e-3,
            arrival_rate: sur.domain().arrival_rate.1 / 2.0,
            n_vehicles: 10,
            snr_db: None,
            mmwave_share: None,
        };
        assert_eq!(
            sur.delay_bound("cellular", &q).unwrap(),
            again.delay_bound("cellular", &q).unwrap()
        );
        assert!(sur.delay_bound("mmwave", &q).is_err());
    }
}
