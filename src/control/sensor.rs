//! The sensing and actuation loop the sensor-only controllers (SCDC, VCDC) share: an onboard
//! radar with seeded Gaussian noise, a first-order actuation lag, and the step that turns a
//! control law's command into a [`Decision`].

use rand_distr::{Distribution, Normal};

use super::{Controller, Decision, StepClock, StepInput};
use crate::error::{check, Error, Result};
use crate::prec::STRING_GAIN_TOL;
use crate::rng::{rng, Rng};

/// An onboard radar: gap and relative speed with independent Gaussian noise.
#[derive(Debug, Clone)]
pub(crate) struct Radar {
    seed: u64,
    rng: Rng,
    gap: Normal<f64>,
    speed: Normal<f64>,
}

impl Radar {
    pub(crate) fn new(sigma_gap_m: f64, sigma_speed_ms: f64, seed: u64) -> Result<Self> {
        check::non_negative("sigma_gap_m", sigma_gap_m)?;
        check::non_negative("sigma_speed_ms", sigma_speed_ms)?;
        let normal = |s: f64, name: &str| {
            Normal::new(0.0, s).map_err(|_| Error::invalid(name, s, "a finite number >= 0"))
        };
        Ok(Radar {
            seed,
            rng: rng(seed),
            gap: normal(sigma_gap_m, "sigma_gap_m")?,
            speed: normal(sigma_speed_ms, "sigma_speed_ms")?,
        })
    }

    /// (measured gap, measured predecessor speed − own speed).
    pub(crate) fn measure(&mut self, gap: f64, rel_speed: f64) -> (f64, f64) {
        (
            gap + self.gap.sample(&mut self.rng),
            rel_speed + self.speed.sample(&mut self.rng),
        )
    }

    pub(crate) fn reset(&mut self) {
        self.rng = rng(self.seed);
    }
}

/// The first-order actuation lag shared by the sensor-only controllers: the applied
/// acceleration follows the command with time constant `lag_s` (sensor processing plus
/// actuation, ≈ 0.2 s).
#[derive(Debug, Clone, Default)]
pub(crate) struct Actuators {
    applied: Vec<f64>,
}

impl Actuators {
    pub(crate) fn apply(
        &mut self,
        input: &StepInput<'_>,
        i: usize,
        command: f64,
        lag_s: f64,
    ) -> f64 {
        if self.applied.len() != input.len() {
            self.applied = input.accelerations.to_vec();
        }
        let gain = if lag_s > 0.0 {
            (input.dt_s / lag_s).min(1.0)
        } else {
            1.0
        };
        self.applied[i] += (command - self.applied[i]) * gain;
        self.applied[i]
    }

    pub(crate) fn reset(&mut self) {
        self.applied.clear();
    }
}

/// What a sensor-only control law decides for one follower from its radar measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorCommand {
    /// Commanded acceleration, m/s², before the actuation lag.
    pub accel: f64,
    /// Whether the law brakes at its maximum because of a constraint.
    pub constrained: bool,
}

/// The loop the sensor-only controllers (SCDC, VCDC) share: the step clock, one radar
/// measurement per follower, the control law, the first-order actuation lag and the decision.
#[derive(Debug, Clone)]
pub(crate) struct SensorChain {
    radar: Radar,
    actuators: Actuators,
    clock: StepClock,
}

impl SensorChain {
    pub(crate) fn new(sigma_gap_m: f64, sigma_speed_ms: f64, seed: u64) -> Result<Self> {
        Ok(SensorChain {
            radar: Radar::new(sigma_gap_m, sigma_speed_ms, seed)?,
            actuators: Actuators::default(),
            clock: StepClock::default(),
        })
    }

    /// One step: for every follower i, `law(v_i, e_i, measured v_{i−1} − v_i)` with the spacing
    /// error e_i = measured gap − (r + h·v_i) of `sensor`'s policy, lagged by its `lag_s`,
    /// commanded within [0, its `v_max`]; the desired spacing r + h·v_i is the decision's safe
    /// distance.
    ///
    /// # Errors
    /// As [`StepClock::check`].
    pub(crate) fn step(
        &mut self,
        input: &StepInput<'_>,
        sensor: &SensorParams,
        mut law: impl FnMut(f64, f64, f64) -> SensorCommand,
    ) -> Result<Decision> {
        self.clock.check(input)?;
        let mut out = Decision::with_leader(input);
        for i in 1..input.len() {
            let v = input.speeds[i];
            let (gap, dv) = self
                .radar
                .measure(input.true_gap(i), input.speeds[i - 1] - v);
            let desired = sensor.desired_spacing_m(v);
            let c = law(v, gap - desired, dv);
            let a = self.actuators.apply(input, i, c.accel, sensor.lag_s);
            out.command(i, v, a, input.dt_s, sensor.v_max);
            out.gap[i] = gap;
            out.safe_distance[i] = desired;
            out.emergency_braking[i] = c.constrained;
        }
        Ok(out)
    }

    pub(crate) fn reset(&mut self) {
        self.radar.reset();
        self.actuators.reset();
        self.clock = StepClock::default();
    }
}

/// What the sensor-only controllers (SCDC, VCDC) share besides their law's gains: the
/// constant-time-headway spacing policy r + h·v, the limits, the actuation lag and the radar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    /// Time headway h, s, > 0.
    pub headway_s: f64,
    /// Standstill spacing r, m, ≥ 0.
    pub standstill_m: f64,
    /// Acceleration limit A_a, m/s², > 0.
    pub accel: f64,
    /// Maximum braking deceleration b, m/s², > 0.
    pub max_brake: f64,
    /// Speed limit, m/s, > 0.
    pub v_max: f64,
    /// Time constant τ of the sensor/actuation lag, s, ≥ 0.
    pub lag_s: f64,
    /// Radar gap noise (standard deviation), m, ≥ 0.
    pub sigma_gap_m: f64,
    /// Radar relative-speed noise (standard deviation), m/s, ≥ 0.
    pub sigma_speed_ms: f64,
    /// Seed of the radar noise.
    pub seed: u64,
}

impl Default for SensorParams {
    /// h = 1.0 s, r = 2 m, A_a = 1 m/s², b = 6 m/s², v_max = 36 m/s, τ = 0.2 s, radar noise
    /// 0.1 m and 0.1 m/s, seed 0.
    fn default() -> Self {
        SensorParams {
            headway_s: 1.0,
            standstill_m: 2.0,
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

impl SensorParams {
    /// The desired spacing r + h·v at speed `v`, m.
    pub fn desired_spacing_m(&self, v: f64) -> f64 {
        self.standstill_m + self.headway_s * v
    }

    /// Checks every field around a law's own checks `gains`, in this order: `headway_s` > 0,
    /// `standstill_m` ≥ 0, `gains`, then `accel`, `max_brake`, `v_max` > 0 and `lag_s`,
    /// `sigma_gap_m`, `sigma_speed_ms` ≥ 0.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first field out of range, or the error of `gains`.
    pub fn validate_around(&self, gains: impl FnOnce() -> Result<()>) -> Result<()> {
        check::positive("headway_s", self.headway_s)?;
        check::non_negative("standstill_m", self.standstill_m)?;
        gains()?;
        check::positive("accel", self.accel)?;
        check::positive("max_brake", self.max_brake)?;
        check::positive("v_max", self.v_max)?;
        check::non_negative("lag_s", self.lag_s)?;
        check::non_negative("sigma_gap_m", self.sigma_gap_m)?;
        check::non_negative("sigma_speed_ms", self.sigma_speed_ms)?;
        Ok(())
    }

    /// Rejects a law whose string-stability gain `gain` exceeds 1 (within [`STRING_GAIN_TOL`]):
    /// the error names the first of `gains` (name, value) and says which gains (all of
    /// `gains`, then `headway_s` and `lag_s`) give `gain`, then `hint`.
    pub(crate) fn check_string_stable(
        &self,
        gain: f64,
        gains: &[(&str, f64)],
        hint: &str,
    ) -> Result<()> {
        if gain <= 1.0 + STRING_GAIN_TOL {
            return Ok(());
        }
        let listed = gains
            .iter()
            .copied()
            .chain([("headway_s", self.headway_s), ("lag_s", self.lag_s)])
            .map(|(name, value)| format!("{name} = {value}"))
            .collect::<Vec<_>>()
            .join(", ");
        let (name, value) = gains
            .first()
            .copied()
            .unwrap_or(("headway_s", self.headway_s));
        Err(Error::invalid(
            name,
            value,
            format!("gains with string-stability gain <= 1 ({listed} give {gain:.4}{hint})"),
        ))
    }
}

/// A sensor-only control law (SCDC, VCDC): validated parameters that turn one follower's radar
/// measurement into a command, run by [`SensorController`].
pub trait SensorLaw: Copy + Send + 'static {
    /// Checks every field, and string stability.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field out of range.
    fn validate(&self) -> Result<()>;

    /// The command for a follower at speed `v` whose measurement gives the spacing error
    /// `spacing_error_m` (measured gap − [`SensorParams::desired_spacing_m`]) and `dv`
    /// (measured predecessor speed minus own speed).
    fn command(&self, v: f64, spacing_error_m: f64, dv: f64) -> SensorCommand;

    /// The spacing policy, limits, lag and radar the law runs with.
    fn sensor(&self) -> &SensorParams;

    /// The same law with `sensor` in place of its own.
    fn with_sensor(self, sensor: SensorParams) -> Self;
}

/// A sensor-only controller ([`super::Scdc`], [`super::Vcdc`]): the law `P` in the loop they
/// share (the step clock, one noisy radar measurement per follower, the law, the first-order
/// actuation lag, the decision).
pub struct SensorController<P> {
    params: P,
    chain: SensorChain,
}

impl<P: SensorLaw> SensorController<P> {
    /// The controller with validated, string-stable parameters.
    ///
    /// # Errors
    /// As [`SensorLaw::validate`].
    pub fn new(params: P) -> Result<Self> {
        params.validate()?;
        let s = params.sensor();
        Ok(SensorController {
            params,
            chain: SensorChain::new(s.sigma_gap_m, s.sigma_speed_ms, s.seed)?,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &P {
        &self.params
    }
}

impl<P: SensorLaw> Controller for SensorController<P> {
    fn step(&mut self, input: &StepInput<'_>) -> Result<Decision> {
        let p = self.params;
        self.chain
            .step(input, p.sensor(), |v, e, dv| p.command(v, e, dv))
    }

    fn reset(&mut self) {
        self.chain.reset();
    }

    /// The same law with the radar noise seeded `child_seed(seed, stream)`.
    fn fresh(&self, stream: u64) -> Option<Box<dyn Controller>> {
        let sensor = SensorParams {
            seed: crate::rng::child_seed(self.params.sensor().seed, stream),
            ..*self.params.sensor()
        };
        let params = self.params.with_sensor(sensor);
        SensorController::new(params)
            .ok()
            .map(|c| Box::new(c) as Box<dyn Controller>)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{ScdcParams, VcdcParams};
    use super::*;

    /// The test both sensor-only laws pass: their `default` gains are string stable, the
    /// `unstable` ones are not (‖Γ‖∞ > 1.01, by `gain`) and the controller rejects them with an
    /// error naming the gain `name` and the string-stability gain.
    fn assert_string_stability_checked<P: SensorLaw + Default>(
        unstable: P,
        gain: impl Fn(&P) -> f64,
        name: &str,
    ) {
        assert!(gain(&P::default()) <= 1.0 + STRING_GAIN_TOL);
        assert!(gain(&unstable) > 1.01);
        let err = SensorController::new(unstable).err().unwrap().to_string();
        assert!(err.starts_with(&format!("{name} = ")), "{err}");
        assert!(err.contains("string-stability gain"), "{err}");
    }

    #[test]
    fn default_gains_are_string_stable_and_short_headways_are_not() {
        let short = |headway_s| SensorParams {
            headway_s,
            ..SensorParams::default()
        };
        // SCDC with Ploeg's k_d = 0.7 s⁻¹ at h = 0.8 s (2 k_d h + k_p h² < 2).
        let ploeg = ScdcParams {
            kd: 0.7,
            sensor: short(0.8),
            ..ScdcParams::default()
        };
        assert_string_stability_checked(ploeg, ScdcParams::string_stability_gain, "kp");
        // VCDC with a slow tracker at a short headway (2h + k h² < 2 τ_v).
        let slow = VcdcParams {
            sensor: short(0.3),
            tracking_s: 2.0,
            ..VcdcParams::default()
        };
        assert_string_stability_checked(slow, VcdcParams::string_stability_gain, "kv");
    }
}
