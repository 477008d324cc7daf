//! Where IDC's delay bound comes from: the [`BoundProvider`] trait and its implementations —
//! a prescribed bound ([`FixedBound`], [`FnBound`]), the exact SNC model of a network profile
//! ([`ExactBound`]) and the shipped neural surrogate ([`SurrogateBound`]).

use std::collections::HashMap;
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

/// Entries a bound memo ([`ExactBound`], [`SurrogateBound`]) holds before it starts afresh:
/// conditions repeat step after step, and in traffic (the SUMO plugin) every platoon asks for
/// its own n, so a few dozen distinct conditions are live at once (a small FIFO thrashed on
/// them). Bounded so that a trace with ever-new SNR values cannot grow it without end.
pub const BOUND_CACHE_ENTRIES: usize = 4096;

/// The answers of a provider by (conditions, ε), exact bit patterns as the key: a hit returns
/// exactly what recomputing would (the providers are pure functions of the query). Errors
/// (an unstable load, an invalid query) are not kept.
#[derive(Default)]
struct BoundMemo(Mutex<HashMap<[u64; 4], f64>>);

impl BoundMemo {
    fn get_or(&self, c: &Conditions, epsilon: f64, f: impl FnOnce() -> Result<f64>) -> Result<f64> {
        let key = [
            c.snr_db.to_bits(),
            c.arrival_rate.to_bits(),
            c.n_vehicles as u64,
            epsilon.to_bits(),
        ];
        if let Some(&d) = self.0.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
            return Ok(d);
        }
        let d = f()?;
        let mut memo = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if memo.len() >= BOUND_CACHE_ENTRIES {
            memo.clear();
        }
        memo.insert(key, d);
        Ok(d)
    }
}

/// The exact SNC bound of a network profile, with a memo of the queries seen.
///
/// The model is built for each new (conditions, ε) from a `Fn(&Conditions) -> Result<model>`
/// factory (normally a network profile's `model`), and the bound is remembered
/// ([`BOUND_CACHE_ENTRIES`]); a query seen before costs one hash lookup.
pub struct ExactBound {
    build: Box<BuildModel>,
    cache: BoundMemo,
}

type BuildModel = dyn Fn(&Conditions) -> Result<Box<dyn DelayModel>> + Send + Sync + 'static;

impl ExactBound {
    /// An exact provider from a model factory.
    pub fn new(
        build: impl Fn(&Conditions) -> Result<Box<dyn DelayModel>> + Send + Sync + 'static,
    ) -> Self {
        ExactBound {
            build: Box::new(build),
            cache: BoundMemo::default(),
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

/// The surrogate as IDC's bound provider: conditions → query (hybrid: the given mmWave share).
///
/// Answers are remembered by (conditions, ε) ([`BOUND_CACHE_ENTRIES`]): outside the
/// surrogate's domain (e.g. n above the trained range, common in dense traffic) the answer is
/// the exact bound, ≈ 10–100 µs a query, and every platoon of the SUMO plugin asks each step.
pub struct SurrogateBound {
    surrogate: Surrogate,
    mmwave_share: f64,
    memo: BoundMemo,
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
            memo: BoundMemo::default(),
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
        self.memo.get_or(c, epsilon, || {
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
    /// `delay_bound_s`, which the others refuse.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for another name (`bound`), `"fixed"` without a delay, or a
    /// delay with another choice (`delay_bound_s`).
    pub fn from_name(name: &str, delay_bound_s: Option<f64>) -> Result<Self> {
        if let (false, Some(d)) = (name == "fixed", delay_bound_s) {
            // Never taken and silently ignored: a prescribed delay is bound="fixed"'s only.
            return Err(Error::invalid(
                "delay_bound_s",
                d,
                format!("None with bound={name:?} (a prescribed delay needs bound=\"fixed\")"),
            ));
        }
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
        // More distinct conditions than the old 16-entry FIFO held (every platoon's own n in
        // traffic): each is built once, however they interleave.
        calls.store(0, Ordering::SeqCst);
        for _ in 0..3 {
            for n in 2..30 {
                let c = Conditions::new(20.0, 2.0, n).unwrap();
                provider.delay_bound(&c, 0.01).unwrap();
            }
        }
        assert_eq!(calls.load(Ordering::SeqCst), 28);
    }

    /// The memo gives exactly what the surrogate (and its exact fallback outside the domain,
    /// n > 12 for the shipped cellular model) answers without it; an unstable load stays an
    /// error every time.
    #[test]
    fn surrogate_bound_memo_equals_recomputing() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("python/safegap/data/surrogate_cellular.json");
        let bare = Surrogate::load(&path).unwrap();
        let provider = SurrogateBound::new(Surrogate::load(&path).unwrap(), 0.5).unwrap();
        let mut outside = 0;
        for round in 0..2 {
            for n in 2..60 {
                for (snr, rate) in [(20.0, 2.0), (5.0, 0.5), (20.0, 4.0)] {
                    let c = Conditions::new(snr, rate, n).unwrap();
                    let q = Query {
                        epsilon: 1e-3,
                        arrival_rate: rate,
                        n_vehicles: n,
                        snr_db: Some(snr),
                        mmwave_share: Some(0.5),
                    };
                    let direct = bare.delay_bound("cellular", &q);
                    let memo = provider.delay_bound(&c, 1e-3);
                    match (direct, memo) {
                        (Ok(a), Ok(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{c:?} {round}"),
                        (Err(_), Err(_)) => {}
                        (a, b) => panic!("{c:?}: {a:?} without the memo, {b:?} with it"),
                    }
                    if round == 0 && !bare.domain().contains(&q) {
                        outside += 1;
                    }
                }
            }
        }
        assert!(outside > 0, "the test must reach the exact fallback");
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
        // The saturated model is another channel than the shipped (load-aware) surrogate's.
        let mut saturated = default.clone();
        if let NetworkProfile::Cellular(p) = &mut saturated {
            p.contention = crate::network::cellular::Contention::Saturated;
        }
        assert_eq!(BoundChoice::Auto.resolve(&saturated), BoundChoice::Exact);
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
            let delay = (name == "fixed").then_some(0.1);
            let c = BoundChoice::from_name(name, delay).unwrap();
            assert_eq!(c.name(), name);
            if name != "fixed" {
                // A delay the choice would ignore is refused, naming it.
                let e = BoundChoice::from_name(name, Some(0.1)).unwrap_err();
                assert!(e.to_string().contains("delay_bound_s"), "{e}");
            }
        }
        assert_eq!(
            BoundChoice::from_name("fixed", Some(0.2)).unwrap(),
            BoundChoice::Fixed(0.2)
        );
        assert!(BoundChoice::from_name("fixed", None).is_err());
        assert!(BoundChoice::from_name("guess", None).is_err());
    }
}
