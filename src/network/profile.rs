//! Network conditions and network profiles: what changes step after step on the road (SNR, load,
//! number of vehicles) kept apart from the fixed parameters of a network kind.
//!
//! A [`Conditions`] value is what the controller sees each simulation step; a [`NetworkProfile`]
//! holds everything else about a network kind and turns conditions into the exact
//! [`DelayModel`] for them.

use super::cellular::{CellularParams, CellularV2V};
use super::hybrid::{Combine, HybridNetwork};
use super::mmwave::{MmWaveChain, MmWaveParams};
use super::DelayModel;
use crate::error::{check, Error, Result};

/// The network conditions of one simulation step.
///
/// `snr_db` is the mean received SNR on a link of the reference length (mmWave, DESIGN §3; the
/// cellular contention model does not use it), `arrival_rate` the packets/s each vehicle offers,
/// `n_vehicles` the number of vehicles sharing the channel (or forming the chain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conditions {
    /// Mean received SNR in dB on a reference-length link.
    pub snr_db: f64,
    /// Packets per second offered by every vehicle, ≥ 0.
    pub arrival_rate: f64,
    /// Vehicles sharing the channel, ≥ 1.
    pub n_vehicles: usize,
}

impl Conditions {
    /// Validated conditions.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for a non-finite `snr_db`, a negative or non-finite
    /// `arrival_rate`, or `n_vehicles` = 0.
    pub fn new(snr_db: f64, arrival_rate: f64, n_vehicles: usize) -> Result<Self> {
        let c = Conditions {
            snr_db,
            arrival_rate,
            n_vehicles,
        };
        c.validate()?;
        Ok(c)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// As [`Conditions::new`].
    pub fn validate(&self) -> Result<()> {
        check::finite("snr_db", self.snr_db)?;
        check::non_negative("arrival_rate", self.arrival_rate)?;
        check::at_least("n_vehicles", self.n_vehicles, 1)?;
        Ok(())
    }

    /// The worse of two conditions for the delay, field by field: lower SNR, higher load, more
    /// vehicles. Every model's bound is non-increasing in SNR and non-decreasing in load and n,
    /// so the bound at the result is at least the bound at either.
    pub fn worst(&self, other: &Conditions) -> Conditions {
        Conditions {
            snr_db: self.snr_db.min(other.snr_db),
            arrival_rate: self.arrival_rate.max(other.arrival_rate),
            n_vehicles: self.n_vehicles.max(other.n_vehicles),
        }
    }
}

/// The fixed parameters of a network kind; the per-step [`Conditions`] fill in the rest.
///
/// - `Cellular`: the template's protocol parameters with `n_vehicles` and `arrival_rate` from
///   the conditions. The contention model has no SNR, so `snr_db` does not enter its bound.
/// - `MmWave`: the template's radio and chain parameters with `snr_db`, `n_vehicles` and
///   `arrival_rate` from the conditions. A template without `hops` bounds one hop (predecessor
///   to follower), the link IDC's beacons cross; this is the one place that decides it, for
///   the bound a controller plans with and for the delays a simulation draws alike.
///
/// - `Hybrid`: both templates, filled in as above, combined with the mmWave share φ
///   (DESIGN §4; default: equal split).
#[derive(Debug, Clone, PartialEq)]
pub enum NetworkProfile {
    /// Contention-based cellular V2V (DESIGN §2).
    Cellular(CellularParams),
    /// Multi-hop full-duplex mmWave chain (DESIGN §3).
    MmWave(MmWaveParams),
    /// Cellular and mmWave together (DESIGN §4).
    Hybrid {
        /// The cellular template.
        cellular: CellularParams,
        /// The mmWave template.
        mmwave: MmWaveParams,
        /// The mmWave share φ ∈ [0, 1] of the traffic (`split`).
        mmwave_share: f64,
        /// How the links combine.
        combine: Combine,
    },
}

impl NetworkProfile {
    /// The default profile of a network kind: `"cellular"` (the paper's table, load-aware
    /// contention), `"mmwave"` (one
    /// hop, the model's
    /// documented radio defaults) or `"hybrid"` (both, equal split).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for any other name.
    pub fn from_kind(kind: &str) -> Result<Self> {
        let cellular = CellularParams::default();
        match kind {
            "cellular" => Ok(NetworkProfile::Cellular(cellular)),
            "mmwave" => Ok(NetworkProfile::MmWave(Self::one_hop_mmwave())),
            "hybrid" => Ok(NetworkProfile::Hybrid {
                cellular,
                mmwave: Self::one_hop_mmwave(),
                mmwave_share: 0.5,
                combine: Combine::Split,
            }),
            other => Err(Error::invalid(
                "network",
                format!("{other:?}"),
                "\"cellular\", \"mmwave\" or \"hybrid\"",
            )),
        }
    }

    fn one_hop_mmwave() -> MmWaveParams {
        let mut p = MmWaveParams::new(2, 10.0);
        p.hops = Some(1);
        p
    }

    /// The hop count of the model an mmWave template builds: its own `hops`, or one hop (the
    /// predecessor → follower link IDC's beacons cross) when it sets none.
    pub fn template_hops(template: &MmWaveParams) -> usize {
        template.hops.unwrap_or(1)
    }

    /// The kind's name.
    pub fn kind(&self) -> &'static str {
        match self {
            NetworkProfile::Cellular(_) => "cellular",
            NetworkProfile::MmWave(_) => "mmwave",
            NetworkProfile::Hybrid { .. } => "hybrid",
        }
    }

    /// The exact delay model of this network under conditions `c`.
    ///
    /// # Errors
    /// As [`NetworkProfile::build`].
    pub fn model(&self, c: &Conditions) -> Result<Box<dyn DelayModel>> {
        Ok(match self.build(c)? {
            NetworkModel::Cellular(m) => Box::new(m),
            NetworkModel::MmWave(m) => Box::new(m),
            NetworkModel::Hybrid(m) => m,
        })
    }

    /// The exact delay model of this network under conditions `c`, as its concrete type.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for conditions outside the model's domain (e.g. fewer than
    /// two vehicles, zero load); the model constructor's errors.
    pub fn build(&self, c: &Conditions) -> Result<NetworkModel> {
        c.validate()?;
        let cellular = |template: &CellularParams| {
            CellularV2V::new(CellularParams {
                n_vehicles: c.n_vehicles,
                arrival_rate: c.arrival_rate,
                ..template.clone()
            })
        };
        let mmwave = |template: &MmWaveParams| {
            MmWaveChain::new(MmWaveParams {
                n_vehicles: c.n_vehicles,
                arrival_rate: c.arrival_rate,
                snr_db: c.snr_db,
                hops: Some(Self::template_hops(template)),
                ..template.clone()
            })
        };
        Ok(match self {
            NetworkProfile::Cellular(t) => NetworkModel::Cellular(cellular(t)?),
            NetworkProfile::MmWave(t) => NetworkModel::MmWave(mmwave(t)?),
            NetworkProfile::Hybrid {
                cellular: tc,
                mmwave: tm,
                mmwave_share,
                combine,
            } => NetworkModel::Hybrid(Box::new(HybridNetwork::new(
                &cellular(tc)?,
                &mmwave(tm)?,
                *mmwave_share,
                *combine,
            )?)),
        })
    }
}

/// The exact delay model a [`NetworkProfile`] builds for given conditions.
#[derive(Debug, Clone)]
pub enum NetworkModel {
    /// Contention-based cellular V2V.
    Cellular(CellularV2V),
    /// Multi-hop mmWave chain.
    MmWave(MmWaveChain),
    /// Both together.
    Hybrid(Box<HybridNetwork>),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_build_models_that_follow_the_conditions() {
        let cell = NetworkProfile::from_kind("cellular").unwrap();
        let light = cell.model(&Conditions::new(20.0, 5.0, 6).unwrap()).unwrap();
        let heavy = cell
            .model(&Conditions::new(20.0, 5.0, 12).unwrap())
            .unwrap();
        let (dl, dh) = (
            light.delay_bound(0.01).unwrap(),
            heavy.delay_bound(0.01).unwrap(),
        );
        assert!(
            dl > 0.0 && dh > dl,
            "more vehicles, longer bound: {dl} vs {dh}"
        );
        let mm = NetworkProfile::from_kind("mmwave").unwrap();
        let good = mm.model(&Conditions::new(25.0, 10.0, 6).unwrap()).unwrap();
        let bad = mm.model(&Conditions::new(5.0, 10.0, 6).unwrap()).unwrap();
        let (dg, db) = (
            good.delay_bound(0.01).unwrap(),
            bad.delay_bound(0.01).unwrap(),
        );
        assert!(
            dg > 0.0 && db >= dg,
            "lower SNR, longer bound: {dg} vs {db}"
        );
        let hybrid = NetworkProfile::from_kind("hybrid").unwrap();
        let c = Conditions::new(20.0, 5.0, 6).unwrap();
        let dh = hybrid.model(&c).unwrap().delay_bound(0.01).unwrap();
        // Half the traffic on each link: the split bound lies between the link bounds at the
        // full load (it is a mixture of lighter-loaded links), so at most the cellular one.
        assert!(dh > 0.0 && dh <= dl, "hybrid {dh} vs cellular {dl}");
        assert!(NetworkProfile::from_kind("satellite").is_err());
        assert!(cell.model(&Conditions::new(20.0, 5.0, 1).unwrap()).is_err());
    }

    #[test]
    fn an_mmwave_template_without_hops_bounds_one_hop() {
        let c = Conditions::new(20.0, 10.0, 6).unwrap();
        let mut chain = MmWaveParams::new(6, 10.0);
        chain.hops = None;
        let NetworkModel::MmWave(m) = NetworkProfile::MmWave(chain.clone()).build(&c).unwrap()
        else {
            panic!("an mmWave profile builds an mmWave model")
        };
        assert_eq!(m.params().hops, Some(1));
        chain.hops = Some(5);
        let NetworkModel::MmWave(m) = NetworkProfile::MmWave(chain).build(&c).unwrap() else {
            panic!("an mmWave profile builds an mmWave model")
        };
        assert_eq!(m.params().hops, Some(5), "an explicit hop count is kept");
    }

    #[test]
    fn conditions_are_validated_and_worst_is_fieldwise() {
        assert!(Conditions::new(f64::NAN, 1.0, 2).is_err());
        assert!(Conditions::new(10.0, -1.0, 2).is_err());
        assert!(Conditions::new(10.0, 1.0, 0).is_err());
        let a = Conditions::new(20.0, 5.0, 6).unwrap();
        let b = Conditions::new(10.0, 8.0, 4).unwrap();
        assert_eq!(a.worst(&b), Conditions::new(10.0, 8.0, 6).unwrap());
    }
}
