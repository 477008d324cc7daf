//! The neural surrogate of the exact delay bounds (DESIGN §6): one small MLP per network kind
//! (`cellular`, `mmwave`, `hybrid`) trained on the exact SNC bounds of that kind's default
//! [`NetworkProfile`](crate::network::NetworkProfile), made conservative by a calibration margin,
//! answering in about a microsecond.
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
//!
//! Layout: `dataset.rs` generates and labels the data over a kind's [`Domain`]; `training.rs`
//! fits and calibrates the network ([`Surrogate::train`]); `query.rs` is the [`Surrogate`]
//! itself and its model file. IDC's adapter is [`crate::control::SurrogateBound`].

mod dataset;
mod query;
mod training;

pub use dataset::{exact_delay_bound, label, Dataset, Domain, MAX_MMWAVE_SHARE, MAX_UTILISATION};
pub use query::{OutOfDomain, Surrogate};
pub use training::{
    Progress, Silent, TrainSettings, DEFAULT_POINTS, MAX_POINTS, MIN_CALIBRATION_POINTS,
    SAFETY_MARGIN, TRAIN_PADDING,
};

use crate::error::{check, Error, Result};
use dataset::rate_at_utilisation;

/// The `kind` of a surrogate model file.
pub const FILE_KIND: &str = "surrogate";

/// The network kinds a surrogate exists for.
pub const KINDS: [&str; 3] = ["cellular", "mmwave", "hybrid"];

/// `state.slot_target` of a slotted model file: the network output is ln(1 + d*) with d* the
/// fractional crossing slot (module docs). Files without it (safegap 0.1.0 learned the middle of
/// each step instead) are refused.
pub const SLOT_TARGET: &str = "ln1p_crossing_slots";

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

/// The file name of the shipped surrogate of a kind, `surrogate_<kind>.json` (in the Python
/// package's `safegap/data/`).
///
/// # Errors
/// [`Error::InvalidParameter`] for an unknown kind.
pub fn shipped_file_name(kind: &str) -> Result<String> {
    Ok(format!("surrogate_{}.json", check_kind(kind)?))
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

/// The share a hybrid query uses (the profile's default when none is given).
fn share_of(q: &Query) -> f64 {
    q.mmwave_share.unwrap_or(0.5)
}

impl Query {
    /// Checks the optional fields that are given, whether or not the kind uses them (a value
    /// given is never silently taken).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite `snr_db` or an `mmwave_share` outside [0, 1].
    #[inline]
    fn check_given(&self) -> Result<()> {
        if let Some(snr) = self.snr_db {
            check::finite("snr_db", snr)?;
        }
        if let Some(share) = self.mmwave_share {
            check::in_closed("mmwave_share", share, 0.0, 1.0)?;
        }
        Ok(())
    }

    /// Checks the fields a kind uses.
    fn validate(&self, kind: &str) -> Result<()> {
        check::open_probability("epsilon", self.epsilon)?;
        check::positive("arrival_rate", self.arrival_rate)?;
        check::at_least("n_vehicles", self.n_vehicles, 2)?;
        self.check_given()?;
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
    #[inline]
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

/// The surrogate's answer from the network output y (module docs): exp(y + m), or for a slotted
/// model max(1, ⌈exp(y + m) − 1⌉) whole slots.
fn finish(y: f64, margin: f64, resolution_s: Option<f64>) -> f64 {
    let d = (y + margin).exp();
    match resolution_s {
        Some(r) => (d - 1.0).ceil().max(1.0) * r,
        None => d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
