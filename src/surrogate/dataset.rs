//! The data of a surrogate: a kind's valid input box ([`Domain`]), the exact bound of its default
//! profile ([`exact_delay_bound`]) and the labelling of queries with it ([`label`], in parallel).

use rand::Rng;
use rayon::prelude::*;

use super::{check_kind, share_of, Query, LOAD_INPUT};
use crate::control::Conditions;
use crate::error::{check, Error, Result};
use crate::model_file::InputDomain;
use crate::network::cellular::{CellularParams, CellularV2V};
use crate::network::{DelayModel, MmWaveChain, NetworkProfile};

/// Utilisation of the worst corner of the domain at the arrival-rate ceiling.
pub const MAX_UTILISATION: f64 = 0.9;

/// Largest mmWave share of the hybrid domain. The split bound jumps where the cellular share
/// 1 − φ falls to ε (above it the mmWave link alone meets ε): a discontinuity of a factor ~100 no
/// smooth network fits. With φ ≤ 0.8 and ε ≤ 0.1, ε/(1 − φ) ≤ 0.5 stays clear of it; larger
/// shares go to the exact model.
pub const MAX_MMWAVE_SHARE: f64 = 0.8;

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

/// The profile of a kind with the query's mmWave share (hybrid).
fn profile(kind: &str, share: Option<f64>) -> Result<NetworkProfile> {
    let mut p = NetworkProfile::from_kind(kind)?;
    if let (NetworkProfile::Hybrid { mmwave_share, .. }, Some(s)) = (&mut p, share) {
        *mmwave_share = check::in_closed("mmwave_share", s, 0.0, 1.0)?;
    }
    Ok(p)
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
pub(super) fn exact_model(kind: &str, q: &Query) -> Result<Box<dyn DelayModel>> {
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
pub(super) fn rate_at_utilisation(kind: &str, n: usize, snr_db: f64, target: f64) -> Result<f64> {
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
    pub(super) fn to_file(&self, load: Option<(f64, f64)>) -> Vec<InputDomain> {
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
    pub(super) fn from_file(kind: &str, d: &[InputDomain]) -> Self {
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
    pub(super) fn padded(&self, frac: f64) -> Domain {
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
    pub(super) fn grid(&self, per_axis: usize) -> Vec<Query> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surrogate::KINDS;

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
}
