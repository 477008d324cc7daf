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

use super::sensor::{
    check_sensor_limits, check_string_stable, SensorCommand, SensorController, SensorLaw,
};
use super::string_stability_gain;
use crate::error::{check, Result};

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
    /// [`crate::Error::InvalidParameter`] naming the field out of range, or `kp` when the gains are not
    /// string stable (‖Γ‖∞ > 1).
    pub fn validate(&self) -> Result<()> {
        check::positive("headway_s", self.headway_s)?;
        check::non_negative("standstill_m", self.standstill_m)?;
        check::positive("kp", self.kp)?;
        check::non_negative("kd", self.kd)?;
        check::positive("max_spacing_error_m", self.max_spacing_error_m)?;
        check_sensor_limits(self.accel, self.max_brake, self.sensing())?;
        check_string_stable(
            self.string_stability_gain(),
            "kp",
            self.kp,
            format!(
                "kp = {}, kd = {}, headway_s = {}, lag_s = {}",
                self.kp, self.kd, self.headway_s, self.lag_s
            ),
            "; low frequencies need 2·kd·h + kp·h² >= 2",
        )
    }
}

impl SensorLaw for ScdcParams {
    fn validate(&self) -> Result<()> {
        ScdcParams::validate(self)
    }

    /// The consensus (PD) law on the spacing error, or the maximum brake below −e_max.
    fn command(&self, v: f64, gap: f64, dv: f64) -> SensorCommand {
        let desired = self.standstill_m + self.headway_s * v;
        let e = gap - desired;
        let constrained = e < -self.max_spacing_error_m;
        let accel = if constrained {
            -self.max_brake
        } else {
            (self.kp * e + self.kd * dv).clamp(-self.max_brake, self.accel)
        };
        SensorCommand {
            accel,
            desired_m: desired,
            constrained,
        }
    }

    fn sensing(&self) -> (f64, f64, f64, f64, u64) {
        (
            self.lag_s,
            self.v_max,
            self.sigma_gap_m,
            self.sigma_speed_ms,
            self.seed,
        )
    }

    fn with_seed(self, seed: u64) -> Self {
        Self { seed, ..self }
    }
}

/// The SCDC reconstruction (see the module documentation): [`SensorController::new`] takes
/// validated, string-stable [`ScdcParams`].
pub type Scdc = SensorController<ScdcParams>;

#[cfg(test)]
mod tests {
    use super::super::sensor::assert_string_stability_checked;
    use super::*;

    #[test]
    fn default_gains_are_string_stable_and_ploegs_short_headway_is_not() {
        let ploeg = ScdcParams {
            kd: 0.7,
            headway_s: 0.8,
            ..ScdcParams::default()
        };
        assert_string_stability_checked(ploeg, ScdcParams::string_stability_gain);
    }
}
