//! Where IDC's delay bound comes from: the [`BoundProvider`] trait and its implementations —
//! a prescribed bound ([`FixedBound`], [`FnBound`]), the exact SNC model of a network profile
//! ([`ExactBound`]) and the shipped neural surrogate ([`SurrogateBound`]).

use std::sync::{Arc, Mutex};

use super::Conditions;
use crate::error::{check, Error, Result};
use crate::network::cellular::CellularParams;
use crate::network::hybrid::Combine;
use crate::network::{DelayModel, MmWaveParams, NetworkProfile};
use crate::surrogate::{Query, Surrogate};

/// Where IDC gets the delay bound D at a violation probability for given conditions. The exact
/// model ([`ExactBound`]) and the neural surrogate implement it.
pub trait BoundProvider: Send + Sync {
    /// The delay bound in seconds at violation probability `epsilon` under conditions `c`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for ε outside (0, 1) or conditions outside the provider's
    /// domain; [`Error::Unstable`] for a load without a finite bound.
    fn delay_bound(&self, c: &Conditions, epsilon: f64) -> Result<f64>;
}

/// A delay bound that does not depend on the conditions: for tests and for studies with a
/// prescribed bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedBound {
    delay_s: f64,
}

impl FixedBound {
    /// A bound of `delay_s` seconds at every ε and every condition.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `delay_s` is finite and ≥ 0.
    pub fn new(delay_s: f64) -> Result<Self> {
        Ok(FixedBound {
            delay_s: check::non_negative("delay_s", delay_s)?,
        })
    }
}

impl BoundProvider for FixedBound {
    fn delay_bound(&self, c: &Conditions, epsilon: f64) -> Result<f64> {
        c.validate()?;
        check::open_probability("violation_probability", epsilon)?;
        Ok(self.delay_s)
    }
}

/// A bound given as a function of the conditions (e.g. tabulated from a study, or a bound that
/// jumps when the channel worsens). ε is validated, then ignored by the function.
#[derive(Clone)]
pub struct FnBound<F>(pub F);

impl<F: Fn(&Conditions) -> Result<f64> + Send + Sync> BoundProvider for FnBound<F> {
    fn delay_bound(&self, c: &Conditions, epsilon: f64) -> Result<f64> {
        c.validate()?;
        check::open_probability("violation_probability", epsilon)?;
        let d = (self.0)(c)?;
        check::non_negative("delay_bound", d)
    }
}

/// Number of recent queries [`ExactBound`] and [`SurrogateBound`] keep: conditions repeat step
/// after step and change among a few levels, so a handful of entries catches almost every
/// query.
pub const BOUND_CACHE_ENTRIES: usize = 16;

/// The last [`BOUND_CACHE_ENTRIES`] (conditions, ε) → bound answers of a provider. A hit returns
/// exactly the value computed before (the providers are deterministic functions of their
/// query), so caching changes the cost of a query, never its answer.
struct BoundCache(Mutex<Vec<(Conditions, f64, f64)>>);

impl BoundCache {
    fn new() -> Self {
        BoundCache(Mutex::new(Vec::with_capacity(BOUND_CACHE_ENTRIES)))
    }

    /// The cached bound of (c, ε), or `compute()` remembered (oldest entry out when full).
    fn get_or(
        &self,
        c: &Conditions,
        epsilon: f64,
        compute: impl FnOnce() -> Result<f64>,
    ) -> Result<f64> {
        {
            let cache = self.0.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(&(_, _, d)) = cache.iter().find(|(k, e, _)| k == c && *e == epsilon) {
                return Ok(d);
            }
        }
        let d = compute()?;
        let mut cache = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if cache.len() == BOUND_CACHE_ENTRIES {
            cache.remove(0);
        }
        cache.push((*c, epsilon, d));
        Ok(d)
    }
}

/// The exact SNC bound of a network profile, with a small cache of recent queries.
///
/// The model is built for each new (conditions, ε) from a `Fn(&Conditions) -> Result<model>`
/// factory (normally a network profile's `model`), and the bound is remembered; a query seen
/// before costs a short linear scan.
pub struct ExactBound {
    build: Box<BuildModel>,
    cache: BoundCache,
}

type BuildModel = dyn Fn(&Conditions) -> Result<Box<dyn DelayModel>> + Send + Sync + 'static;

impl ExactBound {
    /// An exact provider from a model factory.
    pub fn new(
        build: impl Fn(&Conditions) -> Result<Box<dyn DelayModel>> + Send + Sync + 'static,
    ) -> Self {
        ExactBound {
            build: Box::new(build),
            cache: BoundCache::new(),
        }
    }
}

impl From<NetworkProfile> for ExactBound {
    /// The exact bound of a network profile.
    fn from(profile: NetworkProfile) -> Self {
        ExactBound::new(move |c| profile.model(c))
    }
}

impl BoundProvider for ExactBound {
    fn delay_bound(&self, c: &Conditions, epsilon: f64) -> Result<f64> {
        c.validate()?;
        check::open_probability("violation_probability", epsilon)?;
        self.cache
            .get_or(c, epsilon, || (self.build)(c)?.delay_bound(epsilon))
    }
}

/// The surrogate as IDC's bound provider: conditions → query (hybrid: the given mmWave share),
/// with the same small cache of recent queries as [`ExactBound`] (a query outside the
/// surrogate's domain falls back to the exact model, which is worth not repeating every step).
pub struct SurrogateBound {
    surrogate: Surrogate,
    mmwave_share: f64,
    cache: BoundCache,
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
            cache: BoundCache::new(),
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
        self.cache.get_or(c, epsilon, || {
            self.surrogate.delay_bound(self.surrogate.kind(), &q)
        })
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
    fn mm(m: &MmWaveParams) -> MmWaveParams {
        MmWaveParams {
            n_vehicles: 2,
            arrival_rate: 1.0,
            snr_db: 0.0,
            hops: Some(NetworkProfile::template_hops(m)),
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

/// How IDC's bound provider is chosen (the binding's `bound=` argument); the default is
/// [`BoundChoice::Auto`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum BoundChoice {
    /// The shipped surrogate when the network profile is the default of its kind
    /// ([`is_default_profile`]), else the exact model: the surrogate only where it models the
    /// network asked for.
    #[default]
    Auto,
    /// The shipped surrogate; a profile other than the default of its kind is an error.
    Surrogate,
    /// The exact SNC model of the profile.
    Exact,
    /// A prescribed delay bound, s ([`FixedBound`]).
    Fixed(f64),
}

/// The names [`BoundChoice::from_name`] accepts, for messages and the binding.
pub const BOUND_CHOICES: [&str; 4] = ["auto", "surrogate", "exact", "fixed"];

impl BoundChoice {
    /// From its name (`"auto"`, `"surrogate"`, `"exact"`, `"fixed"`); `"fixed"` takes
    /// `delay_bound_s`, which the others ignore.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for another name (`bound`), or `"fixed"` without a delay
    /// (`delay_bound_s`).
    pub fn from_name(name: &str, delay_bound_s: Option<f64>) -> Result<Self> {
        match name {
            "auto" => Ok(BoundChoice::Auto),
            "surrogate" => Ok(BoundChoice::Surrogate),
            "exact" => Ok(BoundChoice::Exact),
            "fixed" => delay_bound_s.map(BoundChoice::Fixed).ok_or_else(|| {
                Error::invalid(
                    "delay_bound_s",
                    "None",
                    "a delay in seconds >= 0 with bound=\"fixed\"",
                )
            }),
            other => Err(Error::invalid(
                "bound",
                format!("{other:?}"),
                "\"auto\", \"surrogate\", \"exact\" or \"fixed\"",
            )),
        }
    }

    /// The name of the choice.
    pub fn name(self) -> &'static str {
        match self {
            BoundChoice::Auto => "auto",
            BoundChoice::Surrogate => "surrogate",
            BoundChoice::Exact => "exact",
            BoundChoice::Fixed(_) => "fixed",
        }
    }

    /// What the choice means for `profile`: [`BoundChoice::Auto`] becomes `Surrogate` for the
    /// default profile of its kind and `Exact` otherwise; the others stay.
    pub fn resolve(self, profile: &NetworkProfile) -> BoundChoice {
        match self {
            BoundChoice::Auto if is_default_profile(profile).is_some() => BoundChoice::Surrogate,
            BoundChoice::Auto => BoundChoice::Exact,
            other => other,
        }
    }

    /// The provider for `profile`. `load_surrogate(kind)` reads the shipped surrogate of a
    /// network kind; it is called only when the (resolved) choice is the surrogate.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for [`BoundChoice::Surrogate`] with a profile that is not
    /// the default of its kind (`network`) or a negative fixed delay; the errors of
    /// `load_surrogate`.
    pub fn provider(
        self,
        profile: NetworkProfile,
        load_surrogate: impl FnOnce(&str) -> Result<Surrogate>,
    ) -> Result<Arc<dyn BoundProvider>> {
        match self.resolve(&profile) {
            BoundChoice::Surrogate => {
                // The shipped models were trained on the default template of each kind; another
                // template would get a bound of a different network.
                let share = is_default_profile(&profile).ok_or_else(|| {
                    Error::invalid(
                        "network",
                        format!("a non-default {} template", profile.kind()),
                        "a network kind name (or a default-parameter object) with \
                         bound=\"surrogate\": the shipped surrogates model the default \
                         profiles; use bound=\"auto\" or \"exact\" for custom parameters",
                    )
                })?;
                let surrogate = load_surrogate(profile.kind())?;
                Ok(Arc::new(SurrogateBound::new(surrogate, share)?))
            }
            BoundChoice::Fixed(d) => Ok(Arc::new(FixedBound::new(d)?)),
            BoundChoice::Exact | BoundChoice::Auto => Ok(Arc::new(ExactBound::from(profile))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_bound_caches_and_validates() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        use std::sync::Arc;
        struct Exp;
        impl DelayModel for Exp {
            fn violation_probability(&self, d: f64) -> Result<f64> {
                Ok((-d).exp())
            }
            fn delay_scale_s(&self) -> f64 {
                1.0
            }
        }
        let calls = Arc::new(AtomicUsize::new(0));
        let counter = Arc::clone(&calls);
        let provider = ExactBound::new(move |_c| {
            counter.fetch_add(1, Ordering::SeqCst);
            Ok(Box::new(Exp))
        });
        let c = Conditions::new(20.0, 10.0, 6).unwrap();
        let d1 = provider.delay_bound(&c, 0.01).unwrap();
        let d2 = provider.delay_bound(&c, 0.01).unwrap();
        assert_eq!(d1, d2);
        assert!((d1 - 0.01f64.ln().abs()).abs() < 1e-5);
        assert_eq!(calls.load(Ordering::SeqCst), 1);
        assert!(provider.delay_bound(&c, 1.0).is_err());
        assert!(FixedBound::new(-1.0).is_err());
    }

    #[test]
    fn auto_takes_the_surrogate_only_for_a_default_profile() {
        let default = NetworkProfile::from_kind("cellular").unwrap();
        let mut custom = default.clone();
        if let NetworkProfile::Cellular(p) = &mut custom {
            p.cw_min = 8;
        }
        assert_eq!(BoundChoice::Auto.resolve(&default), BoundChoice::Surrogate);
        assert_eq!(BoundChoice::Auto.resolve(&custom), BoundChoice::Exact);
        assert_eq!(BoundChoice::Exact.resolve(&default), BoundChoice::Exact);
        // A custom profile never asks for the surrogate file under `auto`, and is an error
        // naming `network` under `surrogate`.
        let no_file = |_: &str| -> Result<Surrogate> { panic!("the surrogate was loaded") };
        assert!(BoundChoice::Auto.provider(custom.clone(), no_file).is_ok());
        match BoundChoice::Surrogate.provider(custom, no_file) {
            Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "network"),
            other => panic!("expected InvalidParameter(network), got {:?}", other.err()),
        }
        // The default profile under `auto` does load it.
        let missing = |kind: &str| -> Result<Surrogate> { Err(Error::model_file(kind, "absent")) };
        assert!(matches!(
            BoundChoice::Auto.provider(default, missing),
            Err(Error::ModelFile { .. })
        ));
    }

    #[test]
    fn bound_names_parse_and_fixed_needs_a_delay() {
        for name in BOUND_CHOICES {
            let c = BoundChoice::from_name(name, Some(0.1)).unwrap();
            assert_eq!(c.name(), name);
        }
        assert_eq!(
            BoundChoice::from_name("fixed", Some(0.2)).unwrap(),
            BoundChoice::Fixed(0.2)
        );
        assert!(BoundChoice::from_name("fixed", None).is_err());
        assert!(BoundChoice::from_name("guess", None).is_err());
    }
}
