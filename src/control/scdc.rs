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

use super::sensor::{SensorCommand, SensorController, SensorLaw, SensorParams};
use super::string_stability_gain;
use crate::error::{check, Result};

/// Parameters of SCDC: the gains of its law over the sensing loop it shares with VCDC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScdcParams {
    /// Spacing policy (h, r), limits (A_a, b, v_max), lag τ and radar.
    pub sensor: SensorParams,
    /// Spacing-error gain k_p, s⁻², > 0.
    pub kp: f64,
    /// Relative-speed gain k_d, s⁻¹, ≥ 0.
    pub kd: f64,
    /// Largest spacing error below the desired spacing before braking at the maximum, m, > 0.
    pub max_spacing_error_m: f64,
}

impl Default for ScdcParams {
    /// The [`SensorParams`] defaults (h = 1.0 s, r = 2 m, A_a = 1 m/s², b = 6 m/s²,
    /// v_max = 36 m/s, τ = 0.2 s, radar noise 0.1 m and 0.1 m/s, seed 0), k_p = 0.2 s⁻²,
    /// k_d = 1.0 s⁻¹, e_max = 5 m.
    fn default() -> Self {
        ScdcParams {
            sensor: SensorParams::default(),
            kp: 0.2,
            kd: 1.0,
            max_spacing_error_m: 5.0,
        }
    }
}

impl ScdcParams {
    /// The linearised string-stability gain ‖Γ‖∞ of these gains (module formula).
    pub fn string_stability_gain(&self) -> f64 {
        let (h, kp, kd, tau) = (self.sensor.headway_s, self.kp, self.kd, self.sensor.lag_s);
        string_stability_gain(&[kp, kd], &[kp, kd + kp * h, 1.0, tau])
    }
}

impl SensorLaw for ScdcParams {
    /// Checks every field ([`SensorParams::validate_around`] these gains), and string
    /// stability.
    fn validate(&self) -> Result<()> {
        self.sensor.validate_around(|| {
            check::positive("kp", self.kp)?;
            check::non_negative("kd", self.kd)?;
            check::positive("max_spacing_error_m", self.max_spacing_error_m)?;
            Ok(())
        })?;
        self.sensor.check_string_stable(
            self.string_stability_gain(),
            &[("kp", self.kp), ("kd", self.kd)],
            "; low frequencies need 2·kd·h + kp·h² >= 2",
        )
    }

    /// The consensus (PD) law on the spacing error, or the maximum brake below −e_max.
    fn command(&self, _v: f64, e: f64, dv: f64) -> SensorCommand {
        let constrained = e < -self.max_spacing_error_m;
        let b = self.sensor.max_brake;
        let accel = if constrained {
            -b
        } else {
            (self.kp * e + self.kd * dv).clamp(-b, self.sensor.accel)
        };
        SensorCommand { accel, constrained }
    }

    fn sensor(&self) -> &SensorParams {
        &self.sensor
    }

    fn with_sensor(self, sensor: SensorParams) -> Self {
        Self { sensor, ..self }
    }
}

/// The SCDC reconstruction (see the module documentation): [`SensorController::new`] takes
/// validated, string-stable [`ScdcParams`].
pub type Scdc = SensorController<ScdcParams>;
