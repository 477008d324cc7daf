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
//! slotted models (mmwave, hybrid; slot r, D = k r): target ln((k − ½) r), answer
//!   D̂ = max(1, ⌈exp(y + m)/r⌉)·r,  m = max over points with k ≥ 2 of (ln((k − 1) r) − y) + SAFETY
//! ```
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

use rand::{Rng as _, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

use crate::control::{BoundProvider, Conditions};
use crate::error::{check, Error, Result};
use crate::network::cellular::{CellularParams, CellularV2V};
use crate::network::hybrid::Combine;
use crate::network::{MmWaveChain, NetworkProfile};
use crate::nn::{
    Architecture, InputDomain, Mlp, ModelFile, Normalisation, OutputActivation, Provenance,
    TrainConfig, TrainingSet, Workspace,
};

/// The `kind` of a surrogate model file.
pub const FILE_KIND: &str = "surrogate";

/// The network kinds a surrogate exists for.
pub const KINDS: [&str; 3] = ["cellular", "mmwave", "hybrid"];

/// Utilisation of the worst corner of the domain at the arrival-rate ceiling.
pub const MAX_UTILISATION: f64 = 0.9;

/// Offset, in slots, below the top of each step that slotted models learn (see `train`).
pub const STEP_OFFSET: f64 = 0.5;

/// Smallest margin of a slotted model whose median bound is at most 4 slots (see `train`).
pub const SMALL_STEP_MARGIN: f64 = 0.9 * std::f64::consts::LN_2;

/// Largest mmWave share of the hybrid domain. The split bound jumps where the cellular share
/// 1 − φ falls to ε (above it the mmWave link alone meets ε): a discontinuity of a factor ~100 no
/// smooth network fits. With φ ≤ 0.8 and ε ≤ 0.1, ε/(1 − φ) ≤ 0.5 stays clear of it; larger
/// shares go to the exact model.
pub const MAX_MMWAVE_SHARE: f64 = 0.8;

/// Added to the largest calibration residual (log units, i.e. +2 % on the bound): a held-out set
/// bounds the residual only on its own points; this covers fresh points slightly beyond its max.
pub const SAFETY_MARGIN: f64 = 0.02;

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

    /// The network input vector of a kind (see the module docs); `out` has ≥ 5 entries.
    fn features_into(&self, kind: &str, out: &mut [f64; 5]) -> usize {
        out[0] = self.epsilon.ln();
        out[1] = self.arrival_rate.ln();
        out[2] = self.n_vehicles as f64;
        out[3] = self.snr_db.unwrap_or(0.0);
        out[4] = share_of(self);
        n_inputs(kind)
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
    let kind = check_kind(kind)?;
    q.validate(kind)?;
    let c = Conditions::new(q.snr_db.unwrap_or(0.0), q.arrival_rate, q.n_vehicles)?;
    profile(kind, Some(share_of(q)))?
        .model(&c)?
        .delay_bound(q.epsilon)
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
        let (mut lo, mut hi) = (1e-3_f64, 1e7_f64);
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if worst_utilisation(kind, mid, n_hi, snr_lo)? < MAX_UTILISATION {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi / lo < 1.0 + 1e-6 {
                break;
            }
        }
        let rate_max = lo;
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

    /// The box in network-input units, as stored in the file.
    fn to_file(&self) -> Vec<InputDomain> {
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
        v
    }

    /// The box from a file's domain (network units).
    fn from_file(kind: &str, d: &[InputDomain], path: &str) -> Result<Self> {
        let names: Vec<&str> = d.iter().map(|x| x.name.as_str()).collect();
        let expected: &[&str] = match kind {
            "cellular" => &["ln_epsilon", "ln_arrival_rate", "n_vehicles"],
            "mmwave" => &["ln_epsilon", "ln_arrival_rate", "n_vehicles", "snr_db"],
            _ => &[
                "ln_epsilon",
                "ln_arrival_rate",
                "n_vehicles",
                "snr_db",
                "mmwave_share",
            ],
        };
        if names != expected {
            return Err(Error::model_file(
                path,
                format!("a {kind} surrogate has inputs {expected:?}, the file {names:?}"),
            ));
        }
        let n = (d[2].min.ceil().max(2.0) as usize, d[2].max.floor() as usize);
        Ok(Domain {
            kind: kind.to_string(),
            epsilon: (d[0].min.exp(), d[0].max.exp().min(1.0 - 1e-12)),
            arrival_rate: (d[1].min.exp(), d[1].max.exp()),
            n_vehicles: n,
            snr_db: d.get(3).map(|x| (x.min, x.max)),
            mmwave_share: d.get(4).map(|x| (x.min, x.max)),
        })
    }

    /// A uniform random point of the box (ε and λ log-uniform).
    fn sample(&self, g: &mut Xoshiro256PlusPlus) -> Query {
        let log_uniform = |g: &mut Xoshiro256PlusPlus, (lo, hi): (f64, f64)| {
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
}

impl Dataset {
    /// Number of unstable points.
    pub fn unstable(&self) -> usize {
        self.ln_bound.iter().filter(|l| l.is_none()).count()
    }
}

/// Labels `queries` with the exact bound of `kind`, in parallel (rayon); `progress(k)` is called
/// after each block of points with the number done in it.
///
/// # Errors
/// Any error of the exact model other than [`Error::Unstable`] (which becomes a `None` label).
pub fn label(
    kind: &str,
    queries: Vec<Query>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Dataset> {
    let ln_bound = queries
        .par_chunks(64)
        .map(|chunk| {
            let r = chunk
                .iter()
                .map(|q| match exact_delay_bound(kind, q) {
                    Ok(d) => Ok(Some(d.ln())),
                    Err(Error::Unstable { .. }) => Ok(None),
                    Err(e) => Err(e),
                })
                .collect::<Result<Vec<_>>>();
            progress(chunk.len());
            r
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();
    Ok(Dataset { queries, ln_bound })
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
    /// Defaults for `points` random points and a seed: 32-32 hidden units, 4 stages.
    pub fn new(points: usize, seed: u64) -> Self {
        TrainSettings {
            points,
            grid_per_axis: 6,
            calibration_points: 20_000,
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
#[derive(Debug, Clone)]
pub struct Surrogate {
    kind: &'static str,
    mlp: Mlp,
    margin: f64,
    domain: Domain,
    /// Smallest arrival rate at which the data had an unstable point; queries at or above it go
    /// to the exact model.
    unstable_from_rate: Option<f64>,
    /// The slot of a slotted model: answers are rounded up to whole slots.
    resolution_s: Option<f64>,
    on_out_of_domain: OutOfDomain,
    file: ModelFile,
}

/// The surrogate's answer from the network output y: exp(y + m), rounded up to a whole slot
/// (at least one) for a slotted model.
fn finish(y: f64, margin: f64, resolution_s: Option<f64>) -> f64 {
    let d = (y + margin).exp();
    match resolution_s {
        Some(r) => (d / r).ceil().max(1.0) * r,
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
        let mut g = Xoshiro256PlusPlus::seed_from_u64(settings.seed);
        let mut train_q = domain.grid(settings.grid_per_axis);
        train_q.extend((0..settings.points).map(|_| domain.sample(&mut g)));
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

        let d = n_inputs(kind);
        // The exact bounds of slotted models (mmWave, hybrid) are whole slots: a staircase.
        // Answers are rounded up to a whole slot, so a prediction only has to stay above the
        // step below. The network learns the middle of each step, ln((k − ½)·r) for D = k·r
        // (STEP_OFFSET), and the margin, the largest need over 20,000 held-out points, lifts
        // the blur at step edges above k − 1. Tried: learning ln(k·r) or ln((k − ¼)·r) needs a
        // margin that makes nearly every 1-slot answer 2 slots (median overestimate 100 %);
        // ln((k − ½)·r) calibrated on only 4,000 points left 4 underestimates in 2,000 fresh.
        let resolution_s = {
            let mid = domain.sample(&mut g);
            let c = Conditions::new(mid.snr_db.unwrap_or(0.0), mid.arrival_rate, mid.n_vehicles)?;
            profile(kind, Some(share_of(&mid)))?
                .model(&c)?
                .resolution_s()
        };
        let target = |ln_d: f64| match resolution_s {
            Some(r) => (ln_d.exp() - STEP_OFFSET * r)
                .max((1.0 - STEP_OFFSET) * r)
                .ln(),
            None => ln_d,
        };
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        let mut buf = [0.0; 5];
        for (q, l) in train.queries.iter().zip(&train.ln_bound) {
            if let Some(l) = l {
                q.features_into(kind, &mut buf);
                xs.extend_from_slice(&buf[..d]);
                ys.push(target(*l));
            }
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
                    seed: settings.seed ^ ((stage as u64) << 32) ^ done as u64,
                    ..TrainConfig::default()
                };
                mlp.train(&set, &config)?;
                done += epochs;
                progress.advance(epochs);
            }
        }
        metrics.insert("train_loss_final".into(), mlp.loss(&set)?);

        // (exact bound, network output) of every stable point of a set.
        let outputs = |data: &Dataset, mlp: &Mlp| -> Result<Vec<(f64, f64)>> {
            let mut ws = mlp.workspace();
            let mut buf = [0.0; 5];
            let mut out = Vec::new();
            for (q, l) in data.queries.iter().zip(&data.ln_bound) {
                if let Some(l) = l {
                    q.features_into(kind, &mut buf);
                    // Slotted bounds are k·r exactly: snap exp(ln D) back to the grid so that
                    // round-off is not counted as an over- or underestimate.
                    let exact = match resolution_s {
                        Some(r) => (l.exp() / r).round() * r,
                        None => l.exp(),
                    };
                    out.push((exact, mlp.forward_into(&buf[..d], &mut ws)?[0]));
                }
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
        // The margin each point needs: ln D − y (continuous), or enough to pass the step below,
        // ln((k − 1)·r) − y, for a bound of k ≥ 2 slots (one slot is the smallest answer).
        let needed = |(exact, y): (f64, f64)| match resolution_s {
            Some(r) if exact > r * (1.0 + 1e-9) => (exact - r).ln() - y,
            Some(_) => f64::NEG_INFINITY,
            None => exact.ln() - y,
        };
        let worst = calib_out
            .iter()
            .map(|&p| needed(p))
            .fold(f64::NEG_INFINITY, f64::max);
        // A model of mostly one- and two-slot bounds (mmWave) needs a margin at step edges
        // that the held-out maximum underestimates: with the held-out margin of 0.43, 3 in
        // 20,000 fresh points were one slot short (needs up to 0.61). Its margin is therefore at
        // least SMALL_STEP_MARGIN = 0.9·ln 2, the largest that still answers one slot where the
        // network predicts the middle of the first step (½ slot).
        let mut slots: Vec<f64> = calib_out
            .iter()
            .filter_map(|&(exact, _)| resolution_s.map(|r| exact / r))
            .collect();
        slots.sort_by(f64::total_cmp);
        let few_slots = !slots.is_empty() && quantile(&slots, 0.5) <= 4.0;
        let mut margin = worst.max(0.0) + SAFETY_MARGIN;
        if few_slots {
            margin = margin.max(SMALL_STEP_MARGIN);
        }
        let over = |pairs: &[(f64, f64)]| -> Vec<f64> {
            let mut v: Vec<f64> = pairs
                .iter()
                .map(|&(exact, y)| finish(y, margin, resolution_s) / exact - 1.0)
                .collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let oc = over(&calib_out);
        let test_out = outputs(&test, &mlp)?;
        let ot = over(&test_out);
        let rms = |p: &[(f64, f64)]| {
            (p.iter()
                .map(|&(e, y)| (target(e.ln()) - y).powi(2))
                .sum::<f64>()
                / p.len().max(1) as f64)
                .sqrt()
        };
        let unstable_from_rate = [&train, &calib, &test]
            .iter()
            .flat_map(|ds| ds.queries.iter().zip(&ds.ln_bound))
            .filter(|(_, l)| l.is_none())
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
        });
        let profile_json = serde_json::json!({
            "network": kind,
            "template": format!("{:?}", NetworkProfile::from_kind(kind)?),
        });
        let file = ModelFile::new(
            FILE_KIND,
            &mlp,
            domain.to_file(),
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
        let domain = Domain::from_file(kind, &file.domain, path)?;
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
        Ok(Surrogate {
            kind,
            mlp: file.network(),
            margin: file.calibration_margin,
            domain,
            unstable_from_rate,
            resolution_s,
            on_out_of_domain: OutOfDomain::Exact,
            file,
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
        let mut x = [0.0; 5];
        let d = q.features_into(self.kind, &mut x);
        let y = self.mlp.forward_into(&x[..d], ws)?[0];
        Ok(finish(y, self.margin, self.resolution_s))
    }

    /// [`Surrogate::delay_bound_with`] with a fresh workspace.
    ///
    /// # Errors
    /// As [`Surrogate::delay_bound_with`].
    pub fn delay_bound(&self, kind: &str, q: &Query) -> Result<f64> {
        self.delay_bound_with(kind, q, &mut self.workspace())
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
