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

use super::sensor::{SensorCommand, SensorController, SensorLaw, SensorParams};
use super::string_stability_gain;
use crate::error::{check, Result};

/// Parameters of VCDC: the gains of its law over the sensing loop it shares with SCDC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VcdcParams {
    /// Spacing policy (h, r), limits (A_a, b, v_max), lag τ and radar.
    pub sensor: SensorParams,
    /// Spacing-error gain k_v of the velocity reference, s⁻¹, > 0.
    pub kv: f64,
    /// Time constant τ_v of the velocity tracking, s, > 0.
    pub tracking_s: f64,
}

impl Default for VcdcParams {
    /// The [`SensorParams`] defaults (h = 1.0 s, r = 2 m, A_a = 1 m/s², b = 6 m/s²,
    /// v_max = 36 m/s, τ = 0.2 s, radar noise 0.1 m and 0.1 m/s, seed 0), k_v = 0.5 s⁻¹,
    /// τ_v = 0.5 s.
    fn default() -> Self {
        VcdcParams {
            sensor: SensorParams::default(),
            kv: 0.5,
            tracking_s: 0.5,
        }
    }
}

impl VcdcParams {
    /// The linearised string-stability gain ‖Γ‖∞ (module formula).
    pub fn string_stability_gain(&self) -> f64 {
        let (h, tau) = (self.sensor.headway_s, self.sensor.lag_s);
        let (k, tv) = (self.kv, self.tracking_s);
        string_stability_gain(&[k, 1.0], &[k, 1.0 + k * h, tv, tau * tv])
    }

    /// The braking constraint v_safe = −bτ + √(b²τ² + v_p² + 2b(d̃ − r)) (0 when the root is
    /// not real or negative): the highest speed from which the follower, reacting after the lag
    /// τ and then braking at b, stops r behind a predecessor at measured speed v_p = v + Δṽ that
    /// brakes at b too (Gipps' safe speed). At equal speeds it exceeds v once the gap is above
    /// r + τ·v, so it never binds in steady following at h ≥ τ.
    pub fn safe_speed(&self, gap: f64, v_pred: f64) -> f64 {
        let (b, tau) = (self.sensor.max_brake, self.sensor.lag_s);
        let vp = v_pred.max(0.0);
        let root = b * b * tau * tau + vp * vp + 2.0 * b * (gap - self.sensor.standstill_m);
        if root > 0.0 {
            (root.sqrt() - b * tau).max(0.0)
        } else {
            0.0
        }
    }
}

impl SensorLaw for VcdcParams {
    /// Checks every field ([`SensorParams::validate_around`] these gains), and string
    /// stability.
    fn validate(&self) -> Result<()> {
        self.sensor.validate_around(|| {
            check::positive("kv", self.kv)?;
            check::positive("tracking_s", self.tracking_s)?;
            Ok(())
        })?;
        self.sensor.check_string_stable(
            self.string_stability_gain(),
            &[("kv", self.kv), ("tracking_s", self.tracking_s)],
            "",
        )
    }

    /// Tracks the velocity reference (saturated to [0, min(v_max, v_safe)]) with limited
    /// acceleration, and brakes at b when faster than v_safe (module formula).
    fn command(&self, v: f64, e: f64, dv: f64) -> SensorCommand {
        let s = &self.sensor;
        let gap = e + s.standstill_m + s.headway_s * v;
        let v_safe = self.safe_speed(gap, v + dv);
        let v_ref = (v + dv + self.kv * e).clamp(0.0, s.v_max).min(v_safe);
        let constrained = v > v_safe;
        let accel = if constrained {
            -s.max_brake
        } else {
            ((v_ref - v) / self.tracking_s).clamp(-s.max_brake, s.accel)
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

/// The VCDC reconstruction (see the module documentation): [`SensorController::new`] takes
/// validated, string-stable [`VcdcParams`].
pub type Vcdc = SensorController<VcdcParams>;
