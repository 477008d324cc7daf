//! Network conditions and network profiles: what changes step after step on the road (SNR, load,
//! number of vehicles) kept apart from the fixed parameters of a network kind.
//!
//! A [`Conditions`] value is what the controller sees each simulation step; a network profile
//! (added with the models it builds) turns it into an exact [`DelayModel`](super::DelayModel).

use crate::error::{check, Result};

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

#[cfg(test)]
mod tests {
    use super::*;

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
