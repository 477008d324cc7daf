//! The query side of a surrogate: the [`Surrogate`] loaded from (or packed into) its model file,
//! answering one query, a caller-held-workspace query or a parallel batch, with the exact
//! fallback outside its domain.

use std::path::Path;
use std::sync::Mutex;

use rayon::prelude::*;

use super::{
    exact_delay_bound, finish, share_of, Domain, Features, Query, FILE_KIND, KINDS, MAX_INPUTS,
    SLOT_TARGET,
};
use crate::error::{Error, Result};
use crate::model_file::ModelFile;
use crate::network::NetworkProfile;
use crate::nn::{FixedMlp, Mlp, OutputActivation, Workspace};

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

/// The neural surrogate of one network kind.
#[derive(Debug)]
pub struct Surrogate {
    kind: &'static str,
    /// The position of `kind` in [`KINDS`].
    kind_index: usize,
    mlp: Mlp,
    /// `mlp` in fixed-size arrays, for the 4-12-12-1 shape of the cellular model (4 features).
    fixed: Option<FixedMlp<4, 12, 12>>,
    features: Features,
    margin: f64,
    domain: Domain,
    /// The domain lies inside the valid queries of the kind ([`Query::validate`]): a query in it
    /// whose optional fields are valid needs no further check ([`Surrogate::delay_bound_with`]).
    domain_is_valid: bool,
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

/// Whether every query in `domain` with valid optional fields passes [`Query::validate`] for
/// `kind`: ε in (0, 1), λ finite and > 0, n ≥ 2, and the SNR (mmwave, hybrid; the domain of
/// those has its range) finite and φ (hybrid) in [0, 1].
fn domain_is_valid(kind: &str, domain: &Domain) -> bool {
    let (eps, rate) = (domain.epsilon, domain.arrival_rate);
    let finite = |(lo, hi): (f64, f64)| lo.is_finite() && hi.is_finite();
    eps.0 > 0.0
        && eps.1 < 1.0
        && rate.0 > 0.0
        && rate.1.is_finite()
        && domain.n_vehicles.0 >= 2
        && (kind == "cellular" || domain.snr_db.is_some_and(finite))
        && (kind != "hybrid"
            || domain
                .mmwave_share
                .is_some_and(|r| r.0 >= 0.0 && r.1 <= 1.0))
}

impl Clone for Surrogate {
    fn clone(&self) -> Self {
        Surrogate {
            kind: self.kind,
            kind_index: self.kind_index,
            mlp: self.mlp.clone(),
            fixed: self.fixed.clone(),
            features: self.features.clone(),
            margin: self.margin,
            domain: self.domain.clone(),
            domain_is_valid: self.domain_is_valid,
            unstable_from_rate: self.unstable_from_rate,
            resolution_s: self.resolution_s,
            on_out_of_domain: self.on_out_of_domain,
            file: self.file.clone(),
            spare: Mutex::new(None),
        }
    }
}

impl Surrogate {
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
        let (kind_index, kind) = network
            .and_then(|n| KINDS.iter().copied().enumerate().find(|(_, k)| *k == n))
            .ok_or_else(|| {
                Error::model_file(
                    path,
                    format!("profile.network is {network:?}, expected a network kind"),
                )
            })?;
        // The exact bounds a file was trained on are those of its kind's default profile at the
        // time; a file whose recorded profile is not today's (e.g. trained before the
        // load-aware default) would answer for another channel.
        if let Some(template) = file.profile.get("template").and_then(|v| v.as_str()) {
            let current = format!("{:?}", NetworkProfile::from_kind(kind)?);
            if template != current {
                return Err(Error::model_file(
                    path,
                    format!(
                        "trained on the profile {template}, not on today's default {current}: \
                         retrain it (safegap train-surrogate)"
                    ),
                ));
            }
        }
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
        let domain_is_valid = domain_is_valid(kind, &domain);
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
        let mlp = file.network();
        let fixed = mlp.fixed().filter(|_| features.len() == 4);
        Ok(Surrogate {
            kind,
            kind_index,
            mlp,
            fixed,
            features,
            margin: file.calibration_margin,
            domain,
            domain_is_valid,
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
        if !self.is_own_kind(kind) {
            return Err(Error::invalid(
                "kind",
                format!("{kind:?}"),
                format!("{:?}, the network kind of this surrogate model", self.kind),
            ));
        }
        // The features before the checks (they are not used unless the query passes): their
        // logarithms start the longest dependency chain of a query, which then overlaps the
        // checks instead of following them.
        let mut x = [0.0; MAX_INPUTS];
        let d = self.features.compute(q, &mut x);
        // In a domain inside the valid queries, a query in the domain is valid once the optional
        // fields validate checks wherever given are: the common case takes one pass of checks.
        let valid_in_domain =
            self.domain_is_valid && self.domain.contains(q) && q.check_given().is_ok();
        if !valid_in_domain {
            q.validate(self.kind)?;
            if !self.domain.contains(q) {
                return match self.on_out_of_domain {
                    OutOfDomain::Exact => exact_delay_bound(self.kind, q),
                    OutOfDomain::Raise => Err(self.out_of_domain_error(q)),
                };
            }
        }
        if self.unstable_from_rate.is_some_and(|r| q.arrival_rate >= r) {
            return exact_delay_bound(self.kind, q);
        }
        let y = match &self.fixed {
            // The features of a valid query are finite: only the workspace can be wrong.
            Some(net) if d == 4 => {
                self.mlp.check_workspace(ws)?;
                net.forward(&[x[0], x[1], x[2], x[3]])
            }
            _ => self.mlp.forward_into(&x[..d], ws)?[0],
        };
        Ok(finish(y, self.margin, self.resolution_s))
    }

    /// `kind == self.kind`, compared with the constant name (inline, no call to memcmp).
    fn is_own_kind(&self, kind: &str) -> bool {
        match self.kind_index {
            0 => kind == KINDS[0],
            1 => kind == KINDS[1],
            _ => kind == KINDS[2],
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng;

    /// The answer as computed before the fast paths: validate, domain, then `forward_into`.
    fn reference(s: &Surrogate, q: &Query) -> Result<f64> {
        q.validate(s.kind)?;
        if !s.domain.contains(q) || s.unstable_from_rate.is_some_and(|r| q.arrival_rate >= r) {
            return exact_delay_bound(s.kind, q);
        }
        let mut x = [0.0; MAX_INPUTS];
        let d = s.features.compute(q, &mut x);
        let y = s.mlp.forward_into(&x[..d], &mut s.workspace())?[0];
        Ok(finish(y, s.margin, s.resolution_s))
    }

    fn shipped(kind: &str) -> Surrogate {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("python/safegap/data")
            .join(format!("surrogate_{kind}.json"));
        Surrogate::load(&path).unwrap()
    }

    #[test]
    fn fast_paths_give_the_bits_and_errors_of_the_reference() {
        use rand::Rng;
        let mut g = rng(5);
        for kind in KINDS {
            let s = shipped(kind);
            assert!(s.domain_is_valid, "{kind}");
            assert_eq!(s.fixed.is_some(), kind == "cellular");
            let mut ws = s.workspace();
            let d = s.domain.clone();
            for i in 0..3000 {
                let mut q = d.sample(&mut g);
                match i % 10 {
                    // The box's edges and just outside them.
                    0 => q.epsilon = [d.epsilon.0, d.epsilon.1, d.epsilon.1 * 1.5][i % 3],
                    1 => q.arrival_rate = [d.arrival_rate.0, d.arrival_rate.1][i % 2],
                    2 => q.n_vehicles = [1, d.n_vehicles.0, d.n_vehicles.1, 40][i % 4],
                    // Invalid fields, used or not by the kind.
                    3 => q.snr_db = [None, Some(f64::NAN), Some(f64::INFINITY)][i % 3],
                    4 => q.mmwave_share = [None, Some(-0.1), Some(1.5), Some(f64::NAN)][i % 4],
                    5 => q.epsilon = [0.0, 1.0, f64::NAN, -1.0][i % 4],
                    6 => q.arrival_rate = [0.0, f64::INFINITY, f64::NAN][i % 3],
                    _ => {}
                }
                if g.random::<f64>() < 0.1 {
                    q.mmwave_share = None;
                }
                let got = s.delay_bound_with(kind, &q, &mut ws);
                match (reference(&s, &q), got) {
                    (Ok(a), Ok(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{kind} {q:?}"),
                    (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{kind} {q:?}"),
                    (a, b) => panic!("{kind} {q:?}: {a:?} vs {b:?}"),
                }
            }
            // A workspace of another architecture is still refused.
            let other = shipped(if kind == "cellular" {
                "mmwave"
            } else {
                "cellular"
            });
            let q = d.sample(&mut g);
            match s.delay_bound_with(kind, &q, &mut other.workspace()) {
                Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "workspace"),
                r => panic!("{kind}: {r:?}"),
            }
        }
    }
}
