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
    /// The desired spacing, m (recorded as the decision's safe distance).
    pub desired_m: f64,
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

    /// One step: for every follower i, `law(v_i, measured gap, measured v_{i−1} − v_i)`, lagged
    /// by `lag_s`, commanded within [0, `v_max`].
    ///
    /// # Errors
    /// As [`StepClock::check`].
    pub(crate) fn step(
        &mut self,
        input: &StepInput<'_>,
        lag_s: f64,
        v_max: f64,
        mut law: impl FnMut(f64, f64, f64) -> SensorCommand,
    ) -> Result<Decision> {
        self.clock.check(input)?;
        let mut out = Decision::with_leader(input);
        for i in 1..input.len() {
            let v = input.speeds[i];
            let (gap, dv) = self
                .radar
                .measure(input.true_gap(i), input.speeds[i - 1] - v);
            let c = law(v, gap, dv);
            let a = self.actuators.apply(input, i, c.accel, lag_s);
            out.command(i, v, a, input.dt_s, v_max);
            out.gap[i] = gap;
            out.safe_distance[i] = c.desired_m;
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

/// A sensor-only control law (SCDC, VCDC): validated parameters that turn one follower's radar
/// measurement into a command, run by [`SensorController`].
pub trait SensorLaw: Copy + Send + 'static {
    /// Checks every field, and string stability.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field out of range.
    fn validate(&self) -> Result<()>;

    /// The command for a follower at speed `v` that measures `gap` and `dv` (predecessor speed
    /// minus own speed).
    fn command(&self, v: f64, gap: f64, dv: f64) -> SensorCommand;

    /// (actuation lag τ, s; speed limit, m/s; radar gap noise, m; radar speed noise, m/s; radar
    /// seed).
    fn sensing(&self) -> (f64, f64, f64, f64, u64);

    /// The same law with the radar noise seeded `seed`.
    fn with_seed(self, seed: u64) -> Self;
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
        let (_, _, sigma_gap_m, sigma_speed_ms, seed) = params.sensing();
        Ok(SensorController {
            params,
            chain: SensorChain::new(sigma_gap_m, sigma_speed_ms, seed)?,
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
        let (lag_s, v_max, ..) = p.sensing();
        self.chain
            .step(input, lag_s, v_max, |v, gap, dv| p.command(v, gap, dv))
    }

    fn reset(&mut self) {
        self.chain.reset();
    }

    /// The same law with the radar noise seeded `child_seed(seed, stream)`.
    fn fresh(&self, stream: u64) -> Option<Box<dyn Controller>> {
        let seed = self.params.sensing().4;
        let params = self.params.with_seed(crate::rng::child_seed(seed, stream));
        SensorController::new(params)
            .ok()
            .map(|c| Box::new(c) as Box<dyn Controller>)
    }
}

/// Checks the limits every sensor-only law has besides its spacing and gains, in this order:
/// `accel`, `max_brake`, `v_max` > 0, then `lag_s`, `sigma_gap_m`, `sigma_speed_ms` ≥ 0 (the
/// last from [`SensorLaw::sensing`]).
pub(crate) fn check_sensor_limits(
    accel: f64,
    max_brake: f64,
    (lag_s, v_max, sigma_gap_m, sigma_speed_ms, _): (f64, f64, f64, f64, u64),
) -> Result<()> {
    check::positive("accel", accel)?;
    check::positive("max_brake", max_brake)?;
    check::positive("v_max", v_max)?;
    check::non_negative("lag_s", lag_s)?;
    check::non_negative("sigma_gap_m", sigma_gap_m)?;
    check::non_negative("sigma_speed_ms", sigma_speed_ms)?;
    Ok(())
}

/// Rejects gains whose string-stability gain exceeds 1 (within [`STRING_GAIN_TOL`]): the error
/// names the gain `name` = `value` and says which `gains` give `gain`, then `hint`.
pub(crate) fn check_string_stable(
    gain: f64,
    name: &str,
    value: f64,
    gains: String,
    hint: &str,
) -> Result<()> {
    if gain > 1.0 + STRING_GAIN_TOL {
        return Err(Error::invalid(
            name,
            value,
            format!("gains with string-stability gain <= 1 ({gains} give {gain:.4}{hint})"),
        ));
    }
    Ok(())
}

/// The test both sensor-only laws pass: their `default` gains are string stable, the `unstable`
/// ones are not (‖Γ‖∞ > 1.01, by `gain`) and the controller rejects them.
#[cfg(test)]
pub(crate) fn assert_string_stability_checked<P: SensorLaw + Default>(
    unstable: P,
    gain: impl Fn(&P) -> f64,
) {
    assert!(gain(&P::default()) <= 1.0 + STRING_GAIN_TOL);
    assert!(gain(&unstable) > 1.01);
    assert!(SensorController::new(unstable).is_err());
}
