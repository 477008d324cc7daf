//! The Intelligent Distance Control (IDC) of the paper's Algorithm 2, with a safety guard whose
//! no-contact guarantee assumes nothing about message delays.
//!
//! Each step, for every follower i (leader first, DESIGN §8, §16):
//!
//! 1. Perception. The follower knows its own state and its predecessor's latest delivered beacon
//!    (sent τ seconds ago), dead-reckoned forward: x̂ = x_b + v_b τ + a τ²/2 with a = min(a_b, 0)
//!    and the speed held at 0 once reached. Decelerations are extrapolated, accelerations are not
//!    (a vehicle can stop accelerating at any moment). d̂ = x̂ − len_p − x_f is the perceived gap.
//!    On the first step after a reset the current states count as delivered (the platoon was
//!    formed with states exchanged). The perception feeds the band only, never the guard.
//! 2. Delay bound. D = the bound at the violation probability p for the worst of the current
//!    conditions and the forecast's worst conditions over `horizon_s`. D sets the distance the
//!    band plans with; p is the share of beacons later than D, hence of steps in which the guard
//!    may have to act.
//! 3. Safe distance. S = safe_distance(v_f, v̂_p, D + 2·dt, b, b, s0): the reaction time is the
//!    delay plus one step for the discrete delivery (a message is seen at the first step after
//!    its delay) and one step because a decision holds for a whole step.
//! 4. Mapping (paper's eq. distMap): a = A_a if d̂ > k2 S; 0 if k1 S ≤ d̂ ≤ k2 S; A_d if
//!    d̂ < k1 S. Optionally (`project_relative_speed`) on the gap projected to zero relative
//!    speed, d_proj = d̂ + Δv·|Δv|/(2A), Δv = v̂_p − v_f, A = A_a if Δv > 0 else −A_d. Off by
//!    default: S already contains (v_f² − v_p²)/(2b), which damps the three-level law, and the
//!    projection measured no better (docs/model.md).
//! 5. Emergency. A follower that has seen an emergency-brake message within the last
//!    `emergency_hold_s` brakes at `max_brake`. How the message travels is the network's
//!    ([`EmergencyRouting`]): broadcast or relayed by the radio, it reaches every vehicle behind
//!    on its own; in the predecessor-following chain the braking follower passes it on.
//! 6. Guard ([`Guard`]). The command is kept only if, after holding it for one step and then
//!    braking at `max_brake`, the follower stays ≥ `guard_margin_m` behind the predecessor's
//!    worst case. Otherwise the next weaker of (0, A_d) that passes is used, else `max_brake`
//!    with the emergency flag (and a relay); [`Decision::guard_active`] reports the override.
//!    Braking is by commanded speeds, so the last braking step stops at v/dt < b: the check
//!    subtracts the b·dt²/8 this can add to the stopping distance. The worst case
//!    ([`Guard::MessageAge`], the default) is the latest delivered beacon braking at `max_brake`
//!    for its whole age τ = now − sent (the worst is braking right after sending):
//!
//!    ```text
//!    (x̌_p, v̌_p) = ballistic(x_b, v_b, −b, τ)     (speed floored at 0)
//!    ```
//!
//! # The guarantee
//!
//! Assumed: every vehicle can brake at `max_brake` = b and no predecessor ever decelerates harder
//! than b (the leader included); the states at formation (the first step after a reset) are
//! known to every follower; the commands are executed as speeds, one per step, with the
//! ballistic update (SUMO's, and [`super::PointMassPlatoon`]'s). Not assumed: anything about the
//! network — messages may be late by any amount, lost, reordered, or absent for any outage; D
//! may be wrong.
//!
//! Given: follower i at formation keeps a gap g0 ≥ 0 to its predecessor's max-braking
//! trajectory when it brakes at b itself (at equal speeds: g0 = the formation gap).
//! Then its bumper-to-bumper gap never falls below min(g0, m + b·dt²/8) − b·dt²/8, m =
//! `guard_margin_m`: at least m − b·dt²/8, and at least m when the formation passes the
//! guard's own check. No contact as long as m > b·dt²/8 (0.0075 m at 0.1 s steps for b = 6).
//!
//! Why. Any trajectory that decelerates at most at b from the beacon state (x_b, v_b) stays at
//! or ahead of ballistic(x_b, v_b, −b, ·) at every later time, in position and in speed. So the
//! worst case is a lower bound of the predecessor now and of its whole future braking at b,
//! whatever happened since the beacon was sent. The check therefore holds an induction: if it
//! passed at one step, braking at the maximum at the next continues the checked manoeuvre, and a
//! newer beacon only moves the worst case forward (its state is at or above the old lower
//! bound). The only slack is the stop step of speed commands (≤ b·dt²/8, once per stop).
//!
//! [`Guard::TrustWindow`], the guard of before, assumed instead that braking which started more
//! than D + dt ago would show in a beacon (every delay ≤ D): the beacon is dead-reckoned up to
//! then. It is kept to show that assumption failing (an outage drives it into the predecessor,
//! `tests/idc_safety.rs`). [`Guard::None`] is the paper's Algorithm 2 as published (band and
//! emergency messages only), the baseline for what the guard adds.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};

use super::comm::{Beacon, Channel, EmergencyRouting};
use super::safe_distance::BrakingPair;
use super::{
    ballistic, check_limits, BoundProvider, Conditions, Controller, Decision, StepClock, StepInput,
};
use crate::error::{check, Error, Result};
use crate::predict::ConditionPredictors;

/// Predicted network conditions: IDC asks for the worst over its horizon. The Markov-chain
/// predictor implements it; [`NoForecast`] is the "no prediction" case.
pub trait ConditionForecast: Send {
    /// The worst conditions (for the delay) expected within `horizon_s` seconds, given the
    /// history of conditions seen so far, oldest first, one entry per step of `dt_s` seconds
    /// (the last entry is the current step).
    ///
    /// # Errors
    /// Whatever the forecaster cannot handle (e.g. an empty history or values outside its
    /// trained levels), as [`Error::InvalidParameter`].
    fn worst(&self, history: &[Conditions], dt_s: f64, horizon_s: f64) -> Result<Conditions>;

    /// A copy of this forecaster for another controller (`Idc::fresh`).
    fn boxed_clone(&self) -> Box<dyn ConditionForecast>;
}

/// No prediction: the worst over the horizon is the current conditions.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoForecast;

impl ConditionForecast for NoForecast {
    fn worst(&self, history: &[Conditions], _dt_s: f64, _horizon_s: f64) -> Result<Conditions> {
        history
            .last()
            .copied()
            .ok_or_else(|| Error::invalid("history", "empty", "at least the current conditions"))
    }

    fn boxed_clone(&self) -> Box<dyn ConditionForecast> {
        Box::new(NoForecast)
    }
}

/// The Markov-chain predictors (DESIGN §7) as IDC's forecaster: the worst conditions whose
/// probability of being reached within the horizon exceeds `threshold`, combined field by field
/// with the current conditions (so a prediction never makes D shorter than the present).
///
/// Until the history holds `order` steps the forecast is the current conditions.
///
/// The forecast is a pure function of the last `order` conditions and the horizon, and in a
/// run those stay the same for many steps (the roll-out over a 2 s horizon at 0.1 s steps
/// costs ≈ 150 µs for the three predictors, the controller step without it ≈ 3 µs;
/// docs/performance.md): answers are remembered by those inputs (exact bit patterns, at most
/// [`FORECAST_MEMO_ENTRIES`]), in a memo shared by every copy ([`Clone`],
/// [`ConditionForecast::boxed_clone`]: the per-platoon controllers of the SUMO plugin, which
/// see the same few histories, and a platoon formed anew keeps the answers of before).
#[derive(Debug, Clone)]
pub struct PredictorForecast {
    /// Shared by every copy: read only, and a copy per platoon formation (the SUMO plugin)
    /// cloned the trained tables each time.
    predictors: Arc<ConditionPredictors>,
    threshold: f64,
    memo: Arc<ForecastMemo>,
}

/// A [`PredictorForecast`]'s answers by their inputs.
type ForecastMemo = Mutex<HashMap<ForecastKey, Conditions>>;

/// Entries of a [`PredictorForecast`]'s memo before it starts afresh.
pub const FORECAST_MEMO_ENTRIES: usize = 4096;

/// The inputs of a roll-out: the bits of the last `order` SNR values, then arrival rates, then
/// vehicle counts, and the steps of the horizon.
type ForecastKey = (Vec<u64>, usize);

impl PredictorForecast {
    /// A forecaster from trained (or empty) predictors and a probability threshold in (0, 1).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless 0 < `threshold` < 1.
    pub fn new(predictors: ConditionPredictors, threshold: f64) -> Result<Self> {
        check::open_probability("prediction_threshold", threshold)?;
        Ok(PredictorForecast {
            predictors: Arc::new(predictors),
            threshold,
            memo: Arc::default(),
        })
    }
}

impl ConditionForecast for PredictorForecast {
    fn worst(&self, history: &[Conditions], dt_s: f64, horizon_s: f64) -> Result<Conditions> {
        let now = NoForecast.worst(history, dt_s, horizon_s)?;
        let p = &self.predictors;
        let order = [&p.snr_db, &p.arrival_rate, &p.n_vehicles]
            .iter()
            .map(|m| m.config().order)
            .max()
            .unwrap_or(1);
        if history.len() < order {
            return Ok(now);
        }
        let recent = &history[history.len() - order..];
        let steps = ((horizon_s / dt_s).ceil() as usize).clamp(1, 100_000);
        let bits: Vec<u64> = recent
            .iter()
            .map(|c| c.snr_db.to_bits())
            .chain(recent.iter().map(|c| c.arrival_rate.to_bits()))
            .chain(recent.iter().map(|c| c.n_vehicles as u64))
            .collect();
        let key = (bits, steps);
        fn memo(m: &ForecastMemo) -> std::sync::MutexGuard<'_, HashMap<ForecastKey, Conditions>> {
            m.lock().unwrap_or_else(|e| e.into_inner())
        }
        // Exact equality of the inputs: the same roll-out, the same answer.
        if let Some(answer) = memo(&self.memo).get(&key) {
            return Ok(answer.worst(&now));
        }
        let snr: Vec<f64> = recent.iter().map(|c| c.snr_db).collect();
        let rate: Vec<f64> = recent.iter().map(|c| c.arrival_rate).collect();
        let n: Vec<f64> = recent.iter().map(|c| c.n_vehicles as f64).collect();
        let w = p.worst_conditions(&snr, &rate, &n, steps, self.threshold)?;
        let predicted = w;
        let mut m = memo(&self.memo);
        if m.len() >= FORECAST_MEMO_ENTRIES {
            m.clear();
        }
        m.insert(key, predicted);
        Ok(predicted.worst(&now))
    }

    fn boxed_clone(&self) -> Box<dyn ConditionForecast> {
        Box::new(self.clone())
    }
}

/// IDC's safety guard: whose worst case of the predecessor the command is checked against
/// (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Guard {
    /// The latest delivered beacon braking at `max_brake` for its whole age: no assumption on
    /// delays (`"message-age"`, the default).
    #[default]
    MessageAge,
    /// The latest beacon dead-reckoned up to D + dt ago, then braking at `max_brake`: sound only
    /// while every delay is ≤ D (`"trust-window"`, the guard of before; for comparison).
    TrustWindow,
    /// No guard: the paper's Algorithm 2 as published, band mapping and emergency messages only
    /// (`"none"`, the `idc-paper` controller).
    None,
}

crate::named_choices!(Guard, "guard", {
    MessageAge => "message-age",
    TrustWindow => "trust-window",
    None => "none",
});

impl std::fmt::Display for Guard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Steps of condition history IDC keeps for its forecaster.
pub const HISTORY_STEPS: usize = 4096;

/// Parameters of IDC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdcParams {
    /// The road's violation probability p of the delay bound, in (0, 1).
    pub violation_probability: f64,
    /// Lower band factor k1 ≥ 1.
    pub k1: f64,
    /// Upper band factor k2 > k1 (the paper's f_2).
    pub k2: f64,
    /// A_a > 0, m/s²: acceleration when the gap is above the band.
    pub accel: f64,
    /// A_d < 0, m/s²: deceleration when the gap is below the band; −A_d ≤ max_brake.
    pub decel: f64,
    /// Maximum braking deceleration b of every vehicle (positive), m/s².
    pub max_brake: f64,
    /// Speed limit, m/s.
    pub v_max: f64,
    /// Prediction horizon T_n, s, ≥ 0.
    pub horizon_s: f64,
    /// Standstill margin s0 of the safe distance, m, ≥ 0.
    pub standstill_m: f64,
    /// How long a received emergency message keeps the follower braking, s, > 0.
    pub emergency_hold_s: f64,
    /// Smallest gap the guard keeps in its worst case, m, ≥ 0.
    pub guard_margin_m: f64,
    /// Map the gap projected to zero relative speed (true) or the gap itself (false, the paper's
    /// form and the default).
    pub project_relative_speed: bool,
    /// The safety guard (default [`Guard::MessageAge`]: no contact under any delays).
    pub guard: Guard,
}

impl Default for IdcParams {
    /// p = 0.01, k1 = 1, k2 = 1.1, A_a = 1 m/s², A_d = −2 m/s² (comfortable), b = 6 m/s² (dry road
    /// emergency braking), v_max = 36 m/s, T_n = 2 s, s0 = 2 m, emergency hold 0.5 s, guard margin
    /// 0.5 m, the paper's mapping (no projection), the message-age guard.
    fn default() -> Self {
        IdcParams {
            violation_probability: 0.01,
            k1: 1.0,
            k2: 1.1,
            accel: 1.0,
            decel: -2.0,
            max_brake: 6.0,
            v_max: 36.0,
            horizon_s: 2.0,
            standstill_m: 2.0,
            emergency_hold_s: 0.5,
            guard_margin_m: 0.5,
            project_relative_speed: false,
            guard: Guard::MessageAge,
        }
    }
}

impl IdcParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field: p outside (0, 1), k1 < 1, k2 ≤ k1, A_a ≤ 0,
    /// A_d ≥ 0 or below −max_brake, non-positive max_brake or v_max, negative horizon, margins
    /// or hold.
    pub fn validate(&self) -> Result<()> {
        check::open_probability("violation_probability", self.violation_probability)?;
        if !(self.k1.is_finite() && self.k1 >= 1.0) {
            return Err(Error::invalid("k1", self.k1, "a finite number >= 1"));
        }
        if !(self.k2.is_finite() && self.k2 > self.k1) {
            return Err(Error::invalid(
                "k2",
                self.k2,
                format!("a finite number > k1 = {}", self.k1),
            ));
        }
        check_limits(self.accel, self.decel, self.max_brake, self.v_max)?;
        check::non_negative("horizon_s", self.horizon_s)?;
        check::non_negative("standstill_m", self.standstill_m)?;
        check::positive("emergency_hold_s", self.emergency_hold_s)?;
        check::non_negative("guard_margin_m", self.guard_margin_m)?;
        Ok(())
    }
}

/// The Intelligent Distance Control for a whole platoon (see the module documentation).
pub struct Idc {
    params: IdcParams,
    bound: Arc<dyn BoundProvider>,
    forecast: Box<dyn ConditionForecast>,
    history: VecDeque<Conditions>,
    channel: Channel,
    clock: StepClock,
}

impl Idc {
    /// IDC with validated parameters, a bound provider and a forecaster.
    ///
    /// # Errors
    /// As [`IdcParams::validate`].
    pub fn new(
        params: IdcParams,
        bound: Arc<dyn BoundProvider>,
        forecast: Box<dyn ConditionForecast>,
    ) -> Result<Self> {
        params.validate()?;
        Ok(Idc {
            params,
            bound,
            forecast,
            history: VecDeque::with_capacity(HISTORY_STEPS),
            channel: Channel::new(0),
            clock: StepClock::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &IdcParams {
        &self.params
    }

    /// The delay bound D for this step: the worse of the bound at the current conditions and at
    /// the forecast's worst conditions over the horizon.
    fn step_delay_bound(&mut self, input: &StepInput<'_>) -> Result<f64> {
        if self.history.len() == HISTORY_STEPS {
            self.history.pop_front();
        }
        self.history.push_back(input.conditions);
        let p = self.params.violation_probability;
        let now = self.bound.delay_bound(&input.conditions, p)?;
        if self.params.horizon_s == 0.0 {
            return Ok(now);
        }
        let worst = self.forecast.worst(
            self.history.make_contiguous(),
            input.dt_s,
            self.params.horizon_s,
        )?;
        if worst == input.conditions {
            return Ok(now);
        }
        Ok(now.max(self.bound.delay_bound(&worst, p)?))
    }
}

/// The predecessor as the follower perceives it: (position, speed) dead-reckoned from `b` to
/// `now`, decelerations extrapolated and accelerations not.
fn dead_reckon(b: &Beacon, now: f64) -> (f64, f64) {
    let tau = (now - b.sent_s).max(0.0);
    ballistic(b.position, b.speed, b.acceleration.min(0.0), tau)
}

/// The predecessor's worst-case present state with nothing assumed about delays: it braked at
/// `brake` from the moment beacon `b` was sent, ballistic(x_b, v_b, −brake, now − sent).
fn worst_case_since_sent(b: &Beacon, now: f64, brake: f64) -> (f64, f64) {
    let tau = (now - b.sent_s).max(0.0);
    ballistic(b.position, b.speed, -brake, tau)
}

/// The trust-window guard's worst case: the predecessor may have braked at `brake` for the last
/// `trusted_s` seconds and behaved as dead-reckoned before that (sound only if every beacon
/// arrives within `trusted_s`).
fn worst_case_trusting(b: &Beacon, now: f64, trusted_s: f64, brake: f64) -> (f64, f64) {
    let tau = (now - b.sent_s).max(0.0);
    let known = (tau - trusted_s).max(0.0);
    let (x1, v1) = ballistic(b.position, b.speed, b.acceleration.min(0.0), known);
    ballistic(x1, v1, -brake, tau - known)
}

/// The smallest gap over t ≥ 0 between a predecessor braking at `b_p` from (xp, vp) and a
/// follower that holds acceleration `a` for `hold_s` from (xf, vf) and then brakes at `b_f`;
/// `len_p` is the predecessor's length.
///
/// ```text
/// g(t) = x_p(t) − len_p − x_f(t),   min over t ∈ {breakpoints} ∪ {t : v_p(t) = v_f(t)}
/// ```
///
/// Both trajectories are piecewise quadratic (speeds held at zero once reached), so the minimum
/// is at a breakpoint (end of the hold, either stop) or where the speeds are equal.
#[allow(clippy::too_many_arguments)]
pub fn min_gap_braking(
    (xp, vp): (f64, f64),
    b_p: f64,
    len_p: f64,
    (xf, vf): (f64, f64),
    a: f64,
    hold_s: f64,
    b_f: f64,
) -> f64 {
    let (xf1, vf1) = ballistic(xf, vf, a, hold_s);
    let pred = |t: f64| ballistic(xp, vp, -b_p, t);
    let foll = |t: f64| {
        if t <= hold_s {
            ballistic(xf, vf, a, t)
        } else {
            ballistic(xf1, vf1, -b_f, t - hold_s)
        }
    };
    let t_pred_stop = vp / b_p;
    let t_foll_stop = hold_s + vf1 / b_f;
    let t_hold_stop = if a < 0.0 {
        (vf / -a).min(hold_s)
    } else {
        hold_s
    };
    let mut breaks = [0.0, t_hold_stop, hold_s, t_pred_stop, t_foll_stop];
    breaks.sort_by(f64::total_cmp);
    let gap = |t: f64| pred(t).0 - len_p - foll(t).0;
    let mut min = gap(0.0);
    for w in breaks.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if t1 <= t0 {
            continue;
        }
        min = min.min(gap(t1));
        // Accelerations inside the piece, from its midpoint.
        let tm = 0.5 * (t0 + t1);
        let ap = if pred(tm).1 > 0.0 { -b_p } else { 0.0 };
        let af = if tm <= hold_s {
            if foll(tm).1 > 0.0 || a > 0.0 {
                a
            } else {
                0.0
            }
        } else if foll(tm).1 > 0.0 {
            -b_f
        } else {
            0.0
        };
        let rel_a = ap - af;
        if rel_a != 0.0 {
            let rel_v0 = pred(t0).1 - foll(t0).1;
            let ts = t0 - rel_v0 / rel_a;
            if ts > t0 && ts < t1 {
                min = min.min(gap(ts));
            }
        }
    }
    // After the last breakpoint both stand still (or the follower falls back): the gap is final.
    let t_end = breaks[4] + 1.0;
    min.min(gap(t_end))
}

impl Controller for Idc {
    fn step(&mut self, input: &StepInput<'_>) -> Result<Decision> {
        let first = self.clock.n.is_none();
        self.clock.check(input)?;
        let n = input.len();
        if first {
            self.channel = Channel::new(n);
        }
        let now = input.time_s;
        let dt = input.dt_s;
        let p = self.params;
        for i in 0..n {
            let beacon = Beacon {
                sent_s: now,
                position: input.positions[i],
                speed: input.speeds[i],
                acceleration: input.accelerations[i],
            };
            // Formation: the first step's states are known to every follower.
            let delay = if first { 0.0 } else { input.beacon_delay(i) };
            self.channel.send_beacon(i, beacon, delay);
            if input.emergency_flag(i) {
                self.channel.send_emergency_routed(
                    i,
                    now,
                    input.emergency_routing,
                    input.emergency_delays_s,
                    input.emergency_receive_delays_s,
                );
            }
        }
        self.channel.deliver(now);
        let d_bound = self.step_delay_bound(input)?;
        let reaction = d_bound + 2.0 * dt;
        let trusted = d_bound + dt;
        let b = p.max_brake;
        // Braking by commanded speeds, v' = max(0, v − b·dt), stops within a step at v/dt < b:
        // the follower then runs up to b·dt²/8 further than braking at b would take it.
        let stop_step_allowance = b * dt * dt / 8.0;

        let mut out = Decision::with_leader(input);
        for i in 1..n {
            let (x_f, v_f) = (input.positions[i], input.speeds[i]);
            let len_p = input.lengths[i - 1];
            let beacon = self
                .channel
                .latest_beacon(i)
                .ok_or_else(|| Error::Numerical {
                    routine: "Idc::step",
                    detail: format!("no beacon from vehicle {} was ever delivered", i - 1),
                })?;
            let (x_p, v_p) = dead_reckon(&beacon, now);
            let gap = x_p - len_p - x_f;
            let s = BrakingPair {
                v_follower: v_f,
                v_predecessor: v_p,
                delay_s: reaction,
                b_follower: b,
                b_predecessor: b,
                standstill_m: p.standstill_m,
            }
            .safe_distance_unchecked();
            out.gap[i] = gap;
            out.safe_distance[i] = s;
            out.delay_bound[i] = d_bound;

            let emergency = self
                .channel
                .last_emergency_seen(i)
                .is_some_and(|t| now - t < p.emergency_hold_s);
            let mut accel = -b;
            let mut braking = true;
            if !emergency {
                let dv = v_p - v_f;
                let projected = if p.project_relative_speed {
                    let a_rel = if dv > 0.0 { p.accel } else { -p.decel };
                    gap + dv * dv.abs() / (2.0 * a_rel)
                } else {
                    gap
                };
                let band = if projected > p.k2 * s {
                    p.accel
                } else if projected >= p.k1 * s {
                    0.0
                } else {
                    p.decel
                };
                let worst_p = match p.guard {
                    Guard::MessageAge => Some(worst_case_since_sent(&beacon, now, b)),
                    Guard::TrustWindow => Some(worst_case_trusting(&beacon, now, trusted, b)),
                    Guard::None => None,
                };
                match worst_p {
                    None => {
                        accel = band;
                        braking = false;
                    }
                    Some(worst_p) => {
                        for cand in [band, 0.0, p.decel] {
                            if cand > band {
                                continue;
                            }
                            // The acceleration actually applied after the speed clip.
                            let applied = ((v_f + cand * dt).clamp(0.0, p.v_max) - v_f) / dt;
                            let min_gap =
                                min_gap_braking(worst_p, b, len_p, (x_f, v_f), applied, dt, b)
                                    - stop_step_allowance;
                            if min_gap >= p.guard_margin_m {
                                accel = cand;
                                braking = false;
                                break;
                            }
                        }
                        out.guard_active[i] = braking || accel != band;
                    }
                }
            }
            out.command(i, v_f, accel, dt, p.v_max);
            out.emergency_braking[i] = braking;
            // The vehicles behind one braking at its maximum must know at once. A received
            // message has already reached them when the network broadcasts or relays it; the
            // predecessor-following chain passes it on here, and so does a guard's own brake.
            let passes_on = !emergency || input.emergency_routing == EmergencyRouting::Follower;
            if braking && passes_on && !input.emergency_flag(i) {
                self.channel.send_emergency_routed(
                    i,
                    now,
                    input.emergency_routing,
                    input.emergency_delays_s,
                    input.emergency_receive_delays_s,
                );
            }
        }
        Ok(out)
    }

    fn reset(&mut self) {
        self.history.clear();
        self.channel.reset();
        self.clock = StepClock::default();
    }

    /// The same parameters, bound provider (shared, with its cache) and forecaster, no state.
    fn fresh(&self, _stream: u64) -> Option<Box<dyn Controller>> {
        let idc = Idc::new(
            self.params,
            Arc::clone(&self.bound),
            self.forecast.boxed_clone(),
        );
        idc.ok().map(|c| Box::new(c) as Box<dyn Controller>)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_gap_of_equal_braking_is_the_initial_gap() {
        // Same speed, same braking, no hold: the gap never changes.
        let g = min_gap_braking((20.0, 10.0), 6.0, 5.0, (0.0, 10.0), 0.0, 0.0, 6.0);
        assert!((g - 15.0).abs() < 1e-9);
        // Holding speed for 0.5 s at 10 m/s loses 5 m.
        let g = min_gap_braking((20.0, 10.0), 6.0, 5.0, (0.0, 10.0), 0.0, 0.5, 6.0);
        assert!((g - 10.0).abs() < 1e-9);
    }

    #[test]
    fn min_gap_finds_the_interior_minimum_of_a_harder_braking_follower() {
        // Follower brakes harder than the predecessor: the gap closes first, then opens.
        let (xp, vp, xf, vf) = (10.0, 10.0, 0.0, 14.0);
        let g = min_gap_braking((xp, vp), 2.0, 0.0, (xf, vf), 0.0, 0.0, 8.0);
        // Speeds equal at t = 4/6 s; gap = 10 + (10−14) t + (−2+8) t²/2.
        let t = 4.0 / 6.0;
        let expected = 10.0 - 4.0 * t + 3.0 * t * t;
        assert!((g - expected).abs() < 1e-9, "{g} vs {expected}");
        // The final gap is larger than the interior minimum.
        let final_gap = (xp + vp * vp / 4.0) - (xf + vf * vf / 16.0);
        assert!(final_gap > g + 1.0);
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        let ok = IdcParams::default();
        assert!(ok.validate().is_ok());
        for bad in [
            IdcParams { k1: 0.9, ..ok },
            IdcParams { k2: 1.0, ..ok },
            IdcParams { accel: 0.0, ..ok },
            IdcParams { decel: 0.0, ..ok },
            IdcParams { decel: -7.0, ..ok },
            IdcParams {
                guard_margin_m: -0.1,
                ..ok
            },
            IdcParams {
                violation_probability: 1.0,
                ..ok
            },
            IdcParams {
                violation_probability: 0.0,
                ..ok
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
