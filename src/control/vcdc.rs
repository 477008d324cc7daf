//! VCDC, Velocity Constrained Distributed Control: a sensor-only baseline.
//!
//! **A reconstruction** (see [`super::scdc`]): Zegers et al. (IEEE TCST 26(5), 2018) describe a
//! consensus controller whose command is a velocity reference that respects the vehicle's speed
//! limits; their equations are not available here, so this follows DESIGN §9.
//!
//! Each follower measures the gap d̃ and relative speed Δṽ (radar, seeded Gaussian noise), forms
//! a velocity reference from the predecessor's measured speed and the constant-time-headway
//! spacing error, saturated to [0, v_max] (the velocity constraint), and tracks it with limited
//! acceleration through a first-order actuation lag τ:
//!
//! ```text
//! e = d̃ − (r + h v),   v_ref = clip(v + Δṽ + k_v e, 0, v_max)
//! u = clip((v_ref − v)/τ_v, −b, A_a),   a ← a + (u − a)·min(1, dt/τ),   v' = clip(v + a dt, 0, v_max)
//! ```
//!
//! Linearised (no saturation), from the predecessor's position to the follower's:
//!
//! ```text
//! Γ(s) = (s + k_v) / (τ τ_v s³ + τ_v s² + (1 + k_v h) s + k_v)
//! ```
//!
//! Low frequencies need 2h + k_v h² ≥ 2 τ_v; the constructor rejects gains with ‖Γ‖∞ > 1.

use super::sensor::{SensorChain, SensorCommand};
use super::{string_stability_gain, Controller, Decision, StepInput};
use crate::error::{check, Error, Result};
use crate::prec::STRING_GAIN_TOL;

/// Parameters of VCDC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VcdcParams {
    /// Time headway h, s, > 0.
    pub headway_s: f64,
    /// Standstill spacing r, m, ≥ 0.
    pub standstill_m: f64,
    /// Spacing-error gain k_v of the velocity reference, s⁻¹, > 0.
    pub kv: f64,
    /// Time constant τ_v of the velocity tracking, s, > 0.
    pub tracking_s: f64,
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

impl Default for VcdcParams {
    /// h = 1.0 s, r = 2 m, k_v = 0.5 s⁻¹, τ_v = 0.5 s, A_a = 1 m/s², b = 6 m/s², v_max = 36 m/s,
    /// τ = 0.2 s, radar noise 0.1 m and 0.1 m/s, seed 0.
    fn default() -> Self {
        VcdcParams {
            headway_s: 1.0,
            standstill_m: 2.0,
            kv: 0.5,
            tracking_s: 0.5,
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

impl VcdcParams {
    /// The linearised string-stability gain ‖Γ‖∞ (module formula).
    pub fn string_stability_gain(&self) -> f64 {
        let (h, k, tv, tau) = (self.headway_s, self.kv, self.tracking_s, self.lag_s);
        string_stability_gain(&[k, 1.0], &[k, 1.0 + k * h, tv, tau * tv])
    }

    /// Checks every field, and string stability.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field out of range, or `kv` when the gains are not
    /// string stable.
    pub fn validate(&self) -> Result<()> {
        check::positive("headway_s", self.headway_s)?;
        check::non_negative("standstill_m", self.standstill_m)?;
        check::positive("kv", self.kv)?;
        check::positive("tracking_s", self.tracking_s)?;
        check::positive("accel", self.accel)?;
        check::positive("max_brake", self.max_brake)?;
        check::positive("v_max", self.v_max)?;
        check::non_negative("lag_s", self.lag_s)?;
        check::non_negative("sigma_gap_m", self.sigma_gap_m)?;
        check::non_negative("sigma_speed_ms", self.sigma_speed_ms)?;
        let gain = self.string_stability_gain();
        if gain > 1.0 + STRING_GAIN_TOL {
            return Err(Error::invalid(
                "kv",
                self.kv,
                format!(
                    "gains with string-stability gain <= 1 (kv = {}, tracking_s = {}, \
                     headway_s = {}, lag_s = {} give {gain:.4})",
                    self.kv, self.tracking_s, self.headway_s, self.lag_s
                ),
            ));
        }
        Ok(())
    }
}

/// The VCDC reconstruction (see the module documentation).
pub struct Vcdc {
    params: VcdcParams,
    chain: SensorChain,
}

impl Vcdc {
    /// VCDC with validated, string-stable parameters.
    ///
    /// # Errors
    /// As [`VcdcParams::validate`].
    pub fn new(params: VcdcParams) -> Result<Self> {
        params.validate()?;
        Ok(Vcdc {
            params,
            chain: SensorChain::new(params.sigma_gap_m, params.sigma_speed_ms, params.seed)?,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &VcdcParams {
        &self.params
    }
}

impl Controller for Vcdc {
    fn step(&mut self, input: &StepInput<'_>) -> Result<Decision> {
        let p = self.params;
        self.chain.step(input, p.lag_s, p.v_max, |v, gap, dv| {
            let desired = p.standstill_m + p.headway_s * v;
            let v_ref = (v + dv + p.kv * (gap - desired)).clamp(0.0, p.v_max);
            SensorCommand {
                accel: ((v_ref - v) / p.tracking_s).clamp(-p.max_brake, p.accel),
                desired_m: desired,
                constrained: false,
            }
        })
    }

    fn reset(&mut self) {
        self.chain.reset();
    }

    /// The same parameters with the radar noise seeded `child_seed(seed, stream)`.
    fn fresh(&self, stream: u64) -> Option<Box<dyn Controller>> {
        let params = VcdcParams {
            seed: crate::rng::child_seed(self.params.seed, stream),
            ..self.params
        };
        Vcdc::new(params)
            .ok()
            .map(|c| Box::new(c) as Box<dyn Controller>)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_gains_are_string_stable() {
        let p = VcdcParams::default();
        assert!(p.string_stability_gain() <= 1.0 + STRING_GAIN_TOL);
        // A slow tracker with a short headway is not (2h + k h² < 2 τ_v).
        let slow = VcdcParams {
            headway_s: 0.3,
            tracking_s: 2.0,
            ..p
        };
        assert!(slow.string_stability_gain() > 1.01);
        assert!(Vcdc::new(slow).is_err());
    }
}
