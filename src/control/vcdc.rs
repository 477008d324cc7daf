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
//! e = d̃ − (r + h v),   v_ref = min(clip(v + Δṽ + k_v e, 0, v_max), v_safe)
//! u = clip((v_ref − v)/τ_v, −b, A_a)  (u = −b when v > v_safe),
//! a ← a + (u − a)·min(1, dt/τ),   v' = clip(v + a dt, 0, v_max)
//! v_safe = −bτ + √(b²τ² + (v + Δṽ)² + 2b(d̃ − r))
//! ```
//!
//! The braking constraint v_safe ([`VcdcParams::safe_speed`], Gipps' safe speed with the lag τ
//! as reaction time) is the speed from which the follower still stops r behind a predecessor
//! that brakes at b. The linear law alone does not brake for a spacing *surplus*: a follower
//! 65 m behind a predecessor at 35.6 m/s (e = +27 m) still accelerates when the predecessor
//! starts braking at b, and one at 36 m/s that finds a stopped vehicle 112 m ahead (the end of
//! an acceleration lane) does not brake before 110 m, too late for b = 6 m/s² — contacts in
//! the merge bottleneck before the constraint. In steady following (gap r + h v, h ≥ τ)
//! v_safe > v, so the constraint leaves the linear loop below unchanged.
//!
//! Linearised (no saturation), from the predecessor's position to the follower's:
//!
//! ```text
//! Γ(s) = (s + k_v) / (τ τ_v s³ + τ_v s² + (1 + k_v h) s + k_v)
//! ```
//!
//! Low frequencies need 2h + k_v h² ≥ 2 τ_v; the constructor rejects gains with ‖Γ‖∞ > 1.

use super::sensor::{
    check_sensor_limits, check_string_stable, SensorCommand, SensorController, SensorLaw,
};
use super::string_stability_gain;
use crate::error::{check, Result};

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

    /// The braking constraint v_safe = −bτ + √(b²τ² + v_p² + 2b(d̃ − r)) (0 when the root is
    /// not real or negative): the highest speed from which the follower, reacting after the lag
    /// τ and then braking at b, stops r behind a predecessor at measured speed v_p = v + Δṽ that
    /// brakes at b too (Gipps' safe speed). At equal speeds it exceeds v once the gap is above
    /// r + τ·v, so it never binds in steady following at h ≥ τ.
    pub fn safe_speed(&self, gap: f64, v_pred: f64) -> f64 {
        let (b, tau) = (self.max_brake, self.lag_s);
        let vp = v_pred.max(0.0);
        let root = b * b * tau * tau + vp * vp + 2.0 * b * (gap - self.standstill_m);
        if root > 0.0 {
            (root.sqrt() - b * tau).max(0.0)
        } else {
            0.0
        }
    }

    /// Checks every field, and string stability.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] naming the field out of range, or `kv` when the gains are not
    /// string stable.
    pub fn validate(&self) -> Result<()> {
        check::positive("headway_s", self.headway_s)?;
        check::non_negative("standstill_m", self.standstill_m)?;
        check::positive("kv", self.kv)?;
        check::positive("tracking_s", self.tracking_s)?;
        check_sensor_limits(self.accel, self.max_brake, self.sensing())?;
        check_string_stable(
            self.string_stability_gain(),
            "kv",
            self.kv,
            format!(
                "kv = {}, tracking_s = {}, headway_s = {}, lag_s = {}",
                self.kv, self.tracking_s, self.headway_s, self.lag_s
            ),
            "",
        )
    }
}

impl SensorLaw for VcdcParams {
    fn validate(&self) -> Result<()> {
        VcdcParams::validate(self)
    }

    /// Tracks the velocity reference (saturated to [0, min(v_max, v_safe)]) with limited
    /// acceleration, and brakes at b when faster than v_safe (module formula).
    fn command(&self, v: f64, gap: f64, dv: f64) -> SensorCommand {
        let desired = self.standstill_m + self.headway_s * v;
        let v_safe = self.safe_speed(gap, v + dv);
        let v_ref = (v + dv + self.kv * (gap - desired))
            .clamp(0.0, self.v_max)
            .min(v_safe);
        let constrained = v > v_safe;
        let accel = if constrained {
            -self.max_brake
        } else {
            ((v_ref - v) / self.tracking_s).clamp(-self.max_brake, self.accel)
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

/// The VCDC reconstruction (see the module documentation): [`SensorController::new`] takes
/// validated, string-stable [`VcdcParams`].
pub type Vcdc = SensorController<VcdcParams>;

#[cfg(test)]
mod tests {
    use super::super::sensor::assert_string_stability_checked;
    use super::*;

    #[test]
    fn default_gains_are_string_stable() {
        // A slow tracker with a short headway is not (2h + k h² < 2 τ_v).
        let slow = VcdcParams {
            headway_s: 0.3,
            tracking_s: 2.0,
            ..VcdcParams::default()
        };
        assert_string_stability_checked(slow, VcdcParams::string_stability_gain);
    }
}
