//! SCDC, String Constrained Distributed Control: a sensor-only baseline.
//!
//! **A reconstruction.** The paper compares against SCDC and VCDC (Zegers et al., "Consensus
//! control for vehicular platooning with velocity constraints", IEEE TCST 26(5), 2018, and the
//! work it extends) without giving their equations, and those texts are not available here. This
//! is a documented reconstruction from their descriptions (DESIGN §9), not their code.
//!
//! Each follower measures the gap d̃ and the relative speed Δṽ to its predecessor with an
//! onboard radar (Gaussian noise, seeded), and applies a consensus (PD) law on the
//! constant-time-headway spacing error, saturated, through a first-order actuation lag τ:
//!
//! ```text
//! e = d̃ − (r + h v),   u = clip(k_p e + k_d Δṽ, −b, A_a),   a ← a + (u − a)·min(1, dt/τ)
//! ```
//!
//! The string constraint: if e < −e_max the follower brakes at b (flagged as an emergency
//! brake). The linearised loop from the predecessor's position to the follower's is
//!
//! ```text
//! Γ(s) = (k_d s + k_p) / (τ s³ + s² + (k_d + k_p h) s + k_p)
//! ```
//!
//! and the constructor rejects gains with ‖Γ‖∞ > 1 (spacing errors would grow down the
//! platoon). Low frequencies need 2 k_d h + k_p h² ≥ 2: with Ploeg's k_p = 0.2 s⁻², k_d = 0.7 s⁻¹
//! a sensor-only loop needs h ≥ 1.3 s, so the defaults use k_d = 1.0 s⁻¹ with h = 1.0 s.

use super::sensor::{SensorChain, SensorCommand};
use super::{string_stability_gain, Controller, Decision, StepInput};
use crate::error::{check, Error, Result};
use crate::prec::STRING_GAIN_TOL;

/// Parameters of SCDC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScdcParams {
    /// Time headway h, s, > 0.
    pub headway_s: f64,
    /// Standstill spacing r, m, ≥ 0.
    pub standstill_m: f64,
    /// Spacing-error gain k_p, s⁻², > 0.
    pub kp: f64,
    /// Relative-speed gain k_d, s⁻¹, ≥ 0.
    pub kd: f64,
    /// Largest spacing error below the desired spacing before braking at the maximum, m, > 0.
    pub max_spacing_error_m: f64,
    /// Acceleration limit A_a, m/s², > 0.
    pub accel: f64,
    /// Maximum braking deceleration b, m/s², > 0.
    pub max_brake: f64,
    /// Speed limit, m/s, > 0.
    pub v_max: f64,
    /// Time constant τ of the sensor/actuation lag, s, ≥ 0.
    pub lag_s: f64,
    /// Radar gap noise (standard deviation), m.
    pub sigma_gap_m: f64,
    /// Radar relative-speed noise (standard deviation), m/s.
    pub sigma_speed_ms: f64,
    /// Seed of the radar noise.
    pub seed: u64,
}

impl Default for ScdcParams {
    /// h = 1.0 s, r = 2 m, k_p = 0.2 s⁻², k_d = 1.0 s⁻¹, e_max = 5 m, A_a = 1 m/s², b = 6 m/s²,
    /// v_max = 36 m/s, τ = 0.2 s, radar noise 0.1 m and 0.1 m/s, seed 0.
    fn default() -> Self {
        ScdcParams {
            headway_s: 1.0,
            standstill_m: 2.0,
            kp: 0.2,
            kd: 1.0,
            max_spacing_error_m: 5.0,
            accel: 1.0,
            max_brake: 6.0,
            v_max: 36.0,
            lag_s: 0.2,
            sigma_gap_m: 0.1,
            sigma_speed_ms: 0.1,
            seed: 0,
        }
    }
}

impl ScdcParams {
    /// The linearised string-stability gain ‖Γ‖∞ of these gains (module formula).
    pub fn string_stability_gain(&self) -> f64 {
        let (h, kp, kd, tau) = (self.headway_s, self.kp, self.kd, self.lag_s);
        string_stability_gain(&[kp, kd], &[kp, kd + kp * h, 1.0, tau])
    }

    /// Checks every field, and string stability.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field out of range, or `kp` when the gains are not
    /// string stable (‖Γ‖∞ > 1).
    pub fn validate(&self) -> Result<()> {
        check::positive("headway_s", self.headway_s)?;
        check::non_negative("standstill_m", self.standstill_m)?;
        check::positive("kp", self.kp)?;
        check::non_negative("kd", self.kd)?;
        check::positive("max_spacing_error_m", self.max_spacing_error_m)?;
        check::positive("accel", self.accel)?;
        check::positive("max_brake", self.max_brake)?;
        check::positive("v_max", self.v_max)?;
        check::non_negative("lag_s", self.lag_s)?;
        check::non_negative("sigma_gap_m", self.sigma_gap_m)?;
        check::non_negative("sigma_speed_ms", self.sigma_speed_ms)?;
        let gain = self.string_stability_gain();
        if gain > 1.0 + STRING_GAIN_TOL {
            return Err(Error::invalid(
                "kp",
                self.kp,
                format!(
                    "gains with string-stability gain <= 1 (kp = {}, kd = {}, headway_s = {}, \
                     lag_s = {} give {gain:.4}; low frequencies need 2·kd·h + kp·h² >= 2)",
                    self.kp, self.kd, self.headway_s, self.lag_s
                ),
            ));
        }
        Ok(())
    }
}

/// The SCDC reconstruction (see the module documentation).
pub struct Scdc {
    params: ScdcParams,
    chain: SensorChain,
}

impl Scdc {
    /// SCDC with validated, string-stable parameters.
    ///
    /// # Errors
    /// As [`ScdcParams::validate`].
    pub fn new(params: ScdcParams) -> Result<Self> {
        params.validate()?;
        Ok(Scdc {
            params,
            chain: SensorChain::new(params.sigma_gap_m, params.sigma_speed_ms, params.seed)?,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ScdcParams {
        &self.params
    }
}

impl Controller for Scdc {
    fn step(&mut self, input: &StepInput<'_>) -> Result<Decision> {
        let p = self.params;
        self.chain.step(input, p.lag_s, p.v_max, |v, gap, dv| {
            let desired = p.standstill_m + p.headway_s * v;
            let e = gap - desired;
            let constrained = e < -p.max_spacing_error_m;
            let accel = if constrained {
                -p.max_brake
            } else {
                (p.kp * e + p.kd * dv).clamp(-p.max_brake, p.accel)
            };
            SensorCommand {
                accel,
                desired_m: desired,
                constrained,
            }
        })
    }

    fn reset(&mut self) {
        self.chain.reset();
    }

    /// The same parameters with the radar noise seeded `child_seed(seed, stream)`.
    fn fresh(&self, stream: u64) -> Option<Box<dyn Controller>> {
        let params = ScdcParams {
            seed: crate::rng::child_seed(self.params.seed, stream),
            ..self.params
        };
        Scdc::new(params)
            .ok()
            .map(|c| Box::new(c) as Box<dyn Controller>)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_gains_are_string_stable_and_ploegs_short_headway_is_not() {
        let p = ScdcParams::default();
        assert!(p.string_stability_gain() <= 1.0 + STRING_GAIN_TOL);
        let ploeg = ScdcParams {
            kd: 0.7,
            headway_s: 0.8,
            ..p
        };
        assert!(ploeg.string_stability_gain() > 1.01);
        assert!(Scdc::new(ploeg).is_err());
    }
}
