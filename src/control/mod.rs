//! Platoon controllers: the safe distance of the paper's Algorithm 2, the Intelligent Distance
//! Control (IDC) built on it, the sensor-only baselines SCDC and VCDC, the message channel the
//! cooperative controller listens to, and a ballistic point-mass platoon to test them on.
//!
//! Every controller implements [`Controller`]: one call per simulation step for the whole
//! platoon, in order, leader first. The caller (the SUMO runner, or [`pointmass`]) owns the
//! vehicles and applies the commanded speeds; the leader's speed is the caller's (a profile), so
//! controllers return it unchanged.
//!
//! Units: metres, seconds, m/s, m/s² throughout. Positions are front-bumper positions along the
//! route; the bumper-to-bumper gap of follower i is `x[i−1] − len[i−1] − x[i]`.

pub mod bound;
pub mod comm;
pub mod idc;
pub mod loss;
pub mod merge;
pub mod pointmass;
pub mod safe_distance;
pub mod scdc;
mod sensor;
pub mod session;
pub mod traffic;
pub mod vcdc;

use std::sync::{Arc, Mutex};

use crate::error::{check, Error, Result};
pub use crate::network::Conditions;

pub use bound::{
    is_default_profile, BoundChoice, BoundProvider, ExactBound, FixedBound, FnBound,
    SurrogateBound, BOUND_CACHE_ENTRIES, BOUND_CHOICES,
};
pub use comm::{Channel, EmergencyRouting};
pub use idc::{ConditionForecast, Guard, Idc, IdcParams, NoForecast, PredictorForecast};
pub use loss::{GilbertElliott, LossChannel, Outage};
pub use merge::{zipper_caps, MergeVehicle, ZipperCaps, MERGE_RESERVE_M};
pub use pointmass::PointMassPlatoon;
pub use safe_distance::{safe_distance, BrakingPair};
pub use scdc::{Scdc, ScdcParams};
pub use sensor::{SensorCommand, SensorController, SensorLaw, SensorParams};
pub use session::{
    BrakeEvent, ConditionSeries, DelayPools, PlatoonSession, PlatoonState, Record, SessionSetup,
    SpeedProfile, VehicleColumns,
};
pub use traffic::{
    handover_reach, AtLane, Handover, Leader, Mode, RoadAhead, TrafficCommands, TrafficConditions,
    TrafficDelays, TrafficRecord, TrafficSession, TrafficSetup, TrafficState, HANDOVER_MARGIN_M,
};
pub use vcdc::{Vcdc, VcdcParams};

/// Everything a controller receives in one simulation step. Every slice has one entry per
/// platoon vehicle, leader first.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    /// Front-bumper positions along the route, m, non-increasing from the leader backwards.
    pub positions: &'a [f64],
    /// Speeds, m/s, ≥ 0.
    pub speeds: &'a [f64],
    /// Current accelerations, m/s² (what each vehicle's beacon reports).
    pub accelerations: &'a [f64],
    /// Vehicle lengths, m, > 0.
    pub lengths: &'a [f64],
    /// Simulation time of this step, s.
    pub time_s: f64,
    /// Step length, s, > 0: the commanded speed is the speed one step from now.
    pub dt_s: f64,
    /// The current network conditions.
    pub conditions: Conditions,
    /// Delay of the state beacon each vehicle broadcasts this step, s, ≥ 0 (drawn by the caller
    /// from the Monte Carlo simulator), or `f64::INFINITY` for a lost beacon: it is never
    /// delivered (a loss channel, an outage). Any finite delay is delivered, however late. Empty
    /// means all zero.
    pub beacon_delays_s: &'a [f64],
    /// Whether each vehicle broadcasts an emergency-brake message this step. Empty means none.
    pub emergency: &'a [bool],
    /// Delay of the emergency message each vehicle would broadcast this step, s, ≥ 0, or
    /// `f64::INFINITY` for a lost message; also the delay of a message a controller relays for
    /// that vehicle; the first hop of a relay. Empty means all zero.
    pub emergency_delays_s: &'a [f64],
    /// How emergency messages travel ([`EmergencyRouting`]): to the follower, broadcast to
    /// every vehicle behind, or relayed hop by hop.
    pub emergency_routing: EmergencyRouting,
    /// [`EmergencyRouting::Broadcast`] only: the delay after which each vehicle receives a
    /// broadcast emergency message sent this step, s, ≥ 0, or `f64::INFINITY` for a lost
    /// reception. Empty means all zero.
    pub emergency_receive_delays_s: &'a [f64],
}

impl StepInput<'_> {
    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True for an empty platoon.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Beacon delay of vehicle `i` (0 when none was given).
    pub fn beacon_delay(&self, i: usize) -> f64 {
        self.beacon_delays_s.get(i).copied().unwrap_or(0.0)
    }

    /// Emergency-message delay of vehicle `i` (0 when none was given).
    pub fn emergency_delay(&self, i: usize) -> f64 {
        self.emergency_delays_s.get(i).copied().unwrap_or(0.0)
    }

    /// Whether vehicle `i` broadcasts an emergency message this step.
    pub fn emergency_flag(&self, i: usize) -> bool {
        self.emergency.get(i).copied().unwrap_or(false)
    }

    /// Checks lengths and values of every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field: a slice of the wrong length,
    /// a non-finite position, a negative speed, a non-positive vehicle length or step, a NaN or
    /// negative delay (+inf is a lost message and valid), or invalid conditions.
    pub fn validate(&self) -> Result<()> {
        let n = self.positions.len();
        check::at_least("positions (number of vehicles)", n, 1)?;
        let same = |name: &str, len: usize, optional: bool| -> Result<()> {
            if len == n || (optional && len == 0) {
                Ok(())
            } else {
                Err(Error::invalid(
                    name,
                    format!("an array of length {len}"),
                    format!("an array of length {n} (one entry per vehicle, like positions)"),
                ))
            }
        };
        same("speeds", self.speeds.len(), false)?;
        same("accelerations", self.accelerations.len(), false)?;
        same("lengths", self.lengths.len(), false)?;
        same("beacon_delays_s", self.beacon_delays_s.len(), true)?;
        same("emergency", self.emergency.len(), true)?;
        same("emergency_delays_s", self.emergency_delays_s.len(), true)?;
        same(
            "emergency_receive_delays_s",
            self.emergency_receive_delays_s.len(),
            true,
        )?;
        for i in 0..n {
            check::finite("positions", self.positions[i])?;
            check::non_negative("speeds", self.speeds[i])?;
            check::finite("accelerations", self.accelerations[i])?;
            check::positive("lengths", self.lengths[i])?;
        }
        for &d in self.beacon_delays_s {
            check_delay("beacon_delays_s", d)?;
        }
        for &d in self.emergency_delays_s {
            check_delay("emergency_delays_s", d)?;
        }
        for &d in self.emergency_receive_delays_s {
            check_delay("emergency_receive_delays_s", d)?;
        }
        check::finite("time_s", self.time_s)?;
        check::positive("dt_s", self.dt_s)?;
        self.conditions.validate()
    }

    /// The true bumper-to-bumper gap of follower `i ≥ 1` to its predecessor.
    pub fn true_gap(&self, i: usize) -> f64 {
        self.positions[i - 1] - self.lengths[i - 1] - self.positions[i]
    }
}

/// A message delay: ≥ 0 s, or +inf for a lost message (NaN and negative values are errors).
fn check_delay(name: &str, delay_s: f64) -> Result<()> {
    if delay_s >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            delay_s,
            "a delay >= 0 s, or +inf for a lost message",
        ))
    }
}

/// A controller's decision for one step, one entry per vehicle (leader first).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Decision {
    /// Commanded speed for the next step, m/s, in [0, v_max] (the leader: its current speed).
    pub speed: Vec<f64>,
    /// Commanded acceleration, m/s²: (speed − current speed)/dt after clipping.
    pub acceleration: Vec<f64>,
    /// The gap to the predecessor as the vehicle perceives it, m (NaN for the leader).
    pub gap: Vec<f64>,
    /// IDC: the safe distance S; SCDC/VCDC: the desired spacing r + h·v (NaN for the leader).
    pub safe_distance: Vec<f64>,
    /// IDC: the delay used in S (bound plus reaction allowance), s; NaN for sensor-only
    /// controllers and the leader.
    pub delay_bound: Vec<f64>,
    /// True where the vehicle brakes at its maximum because of an emergency (message received,
    /// or a safety override).
    pub emergency_braking: Vec<bool>,
    /// IDC: true where the safety guard overrode the band's command this step (a weaker command
    /// or braking at the maximum); false for the leader, for braking on a received emergency
    /// message, with the guard off and for the sensor-only controllers. Its rate per
    /// vehicle-hour is how often the network was later than the bound D planned with.
    pub guard_active: Vec<bool>,
}

impl Decision {
    /// A decision for `n` vehicles with the leader's entries filled in from `input`.
    pub(crate) fn with_leader(input: &StepInput<'_>) -> Decision {
        let n = input.len();
        let mut d = Decision {
            speed: vec![0.0; n],
            acceleration: vec![0.0; n],
            gap: vec![f64::NAN; n],
            safe_distance: vec![f64::NAN; n],
            delay_bound: vec![f64::NAN; n],
            emergency_braking: vec![false; n],
            guard_active: vec![false; n],
        };
        d.speed[0] = input.speeds[0];
        d.acceleration[0] = input.accelerations[0];
        d
    }

    /// Sets vehicle `i`'s command from an acceleration: speed = clip(v + a·dt, 0, v_max) and the
    /// acceleration actually commanded after clipping.
    pub(crate) fn command(&mut self, i: usize, v: f64, accel: f64, dt: f64, v_max: f64) {
        let speed = (v + accel * dt).clamp(0.0, v_max);
        self.speed[i] = speed;
        self.acceleration[i] = (speed - v) / dt;
    }
}

/// A platoon controller: one call per simulation step for the whole platoon.
///
/// Object-safe and `Send`, so the Python binding and the SUMO runner hold a
/// `Box<dyn Controller>` and never need to know which controller it is.
pub trait Controller: Send {
    /// The decision for this step.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid input (see [`StepInput::validate`]), a change
    /// of platoon size without [`reset`](Controller::reset), or a time that goes backwards;
    /// errors of the delay-bound provider (IDC).
    fn step(&mut self, input: &StepInput<'_>) -> Result<Decision>;

    /// Forgets all state (messages in flight, histories, filters, noise generator position).
    fn reset(&mut self);

    /// A new controller with the same parameters and no state, for another platoon (a
    /// [`traffic::TrafficSession`] runs one per platoon it forms); `stream` labels it, so that
    /// a seeded controller gives each platoon its own noise stream. `None` (the default): this
    /// controller cannot be duplicated.
    fn fresh(&self, stream: u64) -> Option<Box<dyn Controller>> {
        let _ = stream;
        None
    }
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn step(&mut self, input: &StepInput<'_>) -> Result<Decision> {
        (**self).step(input)
    }

    fn reset(&mut self) {
        (**self).reset();
    }

    fn fresh(&self, stream: u64) -> Option<Box<dyn Controller>> {
        (**self).fresh(stream)
    }
}

/// A controller shared by several owners (the Python object and a [`PlatoonSession`] that
/// drives it): each call locks it; a poisoned lock is taken over, as the binding does.
impl<C: Controller + ?Sized> Controller for Arc<Mutex<C>> {
    fn step(&mut self, input: &StepInput<'_>) -> Result<Decision> {
        self.lock().unwrap_or_else(|e| e.into_inner()).step(input)
    }

    fn reset(&mut self) {
        self.lock().unwrap_or_else(|e| e.into_inner()).reset();
    }

    fn fresh(&self, stream: u64) -> Option<Box<dyn Controller>> {
        self.lock().unwrap_or_else(|e| e.into_inner()).fresh(stream)
    }
}

/// Position and speed after `t` seconds at constant acceleration `a` from (`x`, `v`), with the
/// speed held at zero once reached (a braking vehicle stops; it does not reverse).
///
/// ```text
/// t_stop = v/(−a) if a < 0 and v > 0;   for t ≤ t_stop: x + v t + a t²/2,  v + a t
///                                        for t > t_stop: x + v²/(2(−a)),    0
/// ```
pub fn ballistic(x: f64, v: f64, a: f64, t: f64) -> (f64, f64) {
    if a < 0.0 {
        let t_stop = v / -a;
        if t >= t_stop {
            return (x + v * t_stop * 0.5, 0.0);
        }
    } else if v <= 0.0 && a == 0.0 {
        return (x, 0.0);
    }
    (x + v * t + 0.5 * a * t * t, v + a * t)
}

/// Checks the shared kinematic limits of a controller.
pub(crate) fn check_limits(accel: f64, decel: f64, max_brake: f64, v_max: f64) -> Result<()> {
    check::positive("accel", accel)?;
    if !(decel.is_finite() && decel < 0.0) {
        return Err(Error::invalid(
            "decel",
            decel,
            "a finite number < 0 (the comfortable deceleration A_d, negative)",
        ));
    }
    check::positive("max_brake", max_brake)?;
    if -decel > max_brake {
        return Err(Error::invalid(
            "decel",
            decel,
            format!("a number in [-max_brake, 0) = [{}, 0)", -max_brake),
        ));
    }
    check::positive("v_max", v_max)?;
    Ok(())
}

/// sup over ω > 0 of |Γ(jω)| for the rational transfer function Γ(s) = N(s)/D(s), coefficients
/// in ascending powers of s: the linearised string-stability gain of a controller (spacing
/// errors do not grow down the platoon iff it is ≤ 1). Evaluated on a logarithmic grid of
/// 4,000 points over [1e-4, 1e2] rad/s.
///
/// ```text
/// ‖Γ‖∞ = sup_ω |N(jω)| / |D(jω)|
/// ```
pub fn string_stability_gain(num: &[f64], den: &[f64]) -> f64 {
    let eval = |c: &[f64], w: f64| {
        // Horner in the complex variable jω.
        let (mut re, mut im) = (0.0, 0.0);
        for &k in c.iter().rev() {
            let (r, i) = (re * 0.0 - im * w, re * w + im * 0.0);
            re = r + k;
            im = i;
        }
        (re * re + im * im).sqrt()
    };
    let points = 4000;
    let (lo, hi) = (1e-4f64.ln(), 1e2f64.ln());
    (0..points)
        .map(|k| (lo + (hi - lo) * k as f64 / (points - 1) as f64).exp())
        .map(|w| eval(num, w) / eval(den, w))
        .fold(0.0, f64::max)
}

/// Tracks the platoon size and the step times a stateful controller has seen.
#[derive(Debug, Clone, Default)]
pub(crate) struct StepClock {
    pub(crate) n: Option<usize>,
    pub(crate) last_time: Option<f64>,
}

impl StepClock {
    /// Validates the input and that the platoon size is unchanged and time does not go back.
    pub(crate) fn check(&mut self, input: &StepInput<'_>) -> Result<()> {
        input.validate()?;
        if let Some(n) = self.n {
            if n != input.len() {
                return Err(Error::invalid(
                    "positions (number of vehicles)",
                    input.len(),
                    format!("{n} vehicles, as in the previous steps (call reset() first)"),
                ));
            }
        }
        if let Some(t) = self.last_time {
            if input.time_s < t {
                return Err(Error::invalid(
                    "time_s",
                    input.time_s,
                    format!("a time >= {t}, the previous step's (call reset() first)"),
                ));
            }
        }
        self.n = Some(input.len());
        self.last_time = Some(input.time_s);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ballistic_stops_instead_of_reversing() {
        let (x, v) = ballistic(0.0, 10.0, -5.0, 1.0);
        assert!((x - 7.5).abs() < 1e-12 && (v - 5.0).abs() < 1e-12);
        let (x, v) = ballistic(0.0, 10.0, -5.0, 3.0);
        assert!((x - 10.0).abs() < 1e-12 && v == 0.0);
        let (x, v) = ballistic(1.0, 2.0, 1.0, 2.0);
        assert!((x - 7.0).abs() < 1e-12 && (v - 4.0).abs() < 1e-12);
    }
}
