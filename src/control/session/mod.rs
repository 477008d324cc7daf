//! The per-step work of one controlled platoon run, without the simulator.
//!
//! A [`PlatoonSession`] owns everything a coupled simulation does each step besides moving the
//! vehicles: the network conditions in force, the message delays drawn for them, the leader's
//! command (its speed profile, or an urgent brake), the controller call for the followers and
//! the per-step record. The caller (the SUMO runner) reads the platoon's states, hands them to
//! [`PlatoonSession::step`] and applies the speeds it returns; that is all it does per step.
//!
//! The leader's command at simulation time t, with step length dt:
//!
//! ```text
//! before the first urgent brake:  v_cmd = profile(t + dt)          (piecewise linear)
//! from a brake event at t_b ≤ t:  v_cmd = max(0, v_0 − b·dt)      (b: the event's deceleration)
//! ```
//!
//! and, while it brakes and still moves (v_0 > 0), the leader broadcasts an emergency-brake
//! message every step if the event says so. An event counts from t ≥ t_b − 10⁻⁹ s (simulation
//! times are sums of steps and carry rounding).
//!
//! Message delays: every step each vehicle's beacon and its emergency message get one delay
//! each, drawn uniformly from the pool of simulated delays of the condition piece in force
//! (beacons of vehicles 0..n first, then the emergency messages, then — for a broadcast
//! routing — each vehicle's reception of a broadcast), by the session's own seeded generator.
//! Without pools every delay is zero (instant delivery). Then the losses: the Gilbert–Elliott
//! channel ([`LossChannel`], advanced one step) loses beacons and emergency transmissions (for
//! a broadcast: receptions), and every outage in force loses all messages its vehicles send
//! ([`Outage`]). A lost message has the delay +inf and never arrives.
//!
//! Emergency messages travel as `emergency_routing` says ([`EmergencyRouting`]): the network
//! kind decides it (cellular V2V broadcasts, the mmWave chain relays hop by hop inside the
//! step). A message that arrives within a step is acted upon at the next decision, so a
//! follower's reaction is at least one step.
//!
//! Layout: the schedule inputs (speed profile, brake events, condition series, delay pools) are
//! in `schedule.rs`, the per-step [`Record`] in `record.rs`, the session here.

mod record;
mod schedule;

pub use record::{Record, VehicleColumns};
pub use schedule::{BrakeEvent, ConditionSeries, DelayPools, SpeedProfile, TIME_TOLERANCE_S};

use super::loss::{LossChannel, Outage};
use super::{Controller, EmergencyRouting, StepInput};
use crate::error::{check, Error, Result};

/// What a session is built from.
pub struct SessionSetup {
    /// Vehicle lengths, m, leader first (one per platoon vehicle, each > 0).
    pub lengths: Vec<f64>,
    /// Step length, s, > 0.
    pub dt_s: f64,
    /// Steps to reserve room in the record for (it grows beyond if needed).
    pub capacity_steps: usize,
    /// The leader's speed profile.
    pub leader_profile: SpeedProfile,
    /// Urgent brakes of the leader (taken in time order).
    pub brake_events: Vec<BrakeEvent>,
    /// The network conditions over the run.
    pub conditions: ConditionSeries,
    /// The delay pools of the conditions; `None`: every message is delivered at once.
    pub delays: Option<DelayPools>,
    /// The followers' controller; `None`: the followers drive themselves (SUMO's own models)
    /// and only the leader is commanded.
    pub controller: Option<Box<dyn Controller>>,
    /// A Gilbert–Elliott loss channel on top of the drawn delays; `None`: no random loss.
    pub loss: Option<LossChannel>,
    /// Outages: the named vehicles' messages are lost in each window.
    pub outages: Vec<Outage>,
    /// How emergency messages travel (the network kind decides).
    pub emergency_routing: EmergencyRouting,
}

/// The platoon's states as read from the simulator in one step, leader first.
#[derive(Debug, Clone, Copy)]
pub struct PlatoonState<'a> {
    /// Front-bumper positions along the route, m.
    pub positions: &'a [f64],
    /// Speeds, m/s.
    pub speeds: &'a [f64],
    /// Accelerations, m/s².
    pub accelerations: &'a [f64],
    /// Fuel consumption, mg/s.
    pub fuel_mg_per_s: &'a [f64],
}

/// The speeds one step commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Commands<'a> {
    /// The speeds to command, m/s, leader first: every vehicle with a controller, the leader
    /// alone without.
    pub speeds: &'a [f64],
    /// The indices of `speeds` that differ from what the previous step returned for the same
    /// vehicle (all of them at the first step), in increasing order. A simulator whose speed
    /// commands stay in force until replaced (SUMO's `vehicle.setSpeed`) needs only these.
    pub changed: &'a [usize],
}

/// One controlled run's per-step work: conditions, delays, the leader's command, the controller
/// call and the record (module docs).
pub struct PlatoonSession {
    lengths: Vec<f64>,
    dt_s: f64,
    profile: SpeedProfile,
    brakes: Vec<BrakeEvent>,
    next_brake: usize,
    braking: Option<f64>,
    emergency_message: bool,
    conditions: ConditionSeries,
    delays: Option<DelayPools>,
    controller: Option<Box<dyn Controller>>,
    record: Record,
    loss: Option<LossChannel>,
    outages: Vec<Outage>,
    routing: EmergencyRouting,
    beacon_delays: Vec<f64>,
    emergency_delays: Vec<f64>,
    receive_delays: Vec<f64>,
    emergency: Vec<bool>,
    commands: Vec<f64>,
    /// The commands the previous step returned (NaN: none yet).
    in_force: Vec<f64>,
    changed: Vec<usize>,
}

impl PlatoonSession {
    /// A session for the platoon of `setup.lengths`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for no vehicle or a length that is not a finite number > 0
    /// (`lengths`), a step that is not a finite number > 0 (`dt_s`), an invalid brake event, or
    /// delay pools that do not name one entry per condition piece (`piece_pools`), or an
    /// invalid outage (`outage …`).
    ///
    /// # Examples
    /// ```
    /// use _core::control::{
    ///     ConditionSeries, Conditions, PlatoonSession, PlatoonState, SessionSetup, SpeedProfile,
    /// };
    ///
    /// let mut session = PlatoonSession::new(SessionSetup {
    ///     lengths: vec![5.0, 5.0],
    ///     dt_s: 0.1,
    ///     capacity_steps: 10,
    ///     leader_profile: SpeedProfile::new(vec![(0.0, 7.5), (10.0, 10.0)])?,
    ///     brake_events: vec![],
    ///     conditions: ConditionSeries::constant(Conditions::new(20.0, 2.0, 6)?)?,
    ///     delays: None,
    ///     controller: None,
    ///     loss: None,
    ///     outages: vec![],
    ///     emergency_routing: Default::default(),
    /// })?;
    /// let state = PlatoonState {
    ///     positions: &[100.0, 85.0],
    ///     speeds: &[7.5, 7.5],
    ///     accelerations: &[0.0, 0.0],
    ///     fuel_mg_per_s: &[1.0, 1.0],
    /// };
    /// // Without a controller only the leader is commanded: its profile one step ahead.
    /// let commands = session.step(4.9, &state)?;
    /// assert_eq!(commands.speeds, &[7.5 + 2.5 * 5.0 / 10.0]);
    /// assert_eq!(commands.changed, &[0]);
    /// assert_eq!(session.record().vehicle.gap[1], 10.0);
    /// # Ok::<(), _core::Error>(())
    /// ```
    pub fn new(setup: SessionSetup) -> Result<Self> {
        let n = check::at_least("lengths (number of vehicles)", setup.lengths.len(), 1)?;
        for &l in &setup.lengths {
            check::positive("lengths", l)?;
        }
        check::positive("dt_s", setup.dt_s)?;
        for ev in &setup.brake_events {
            ev.validate()?;
        }
        let mut brakes = setup.brake_events;
        brakes.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        if let Some(delays) = &setup.delays {
            if delays.piece_pool.len() != setup.conditions.len() {
                return Err(Error::invalid(
                    "piece_pools",
                    format!("{} entries", delays.piece_pool.len()),
                    format!(
                        "{} entries, one per condition piece",
                        setup.conditions.len()
                    ),
                ));
            }
            for (k, p) in delays.piece_pool.iter().enumerate() {
                if let Some(p) = *p {
                    if delays.pools[p].is_empty() {
                        let c = setup.conditions.conditions(k);
                        return Err(Error::invalid(
                            "delay_pools",
                            format!(
                                "an empty pool for condition piece {k} (snr_db = {}, \
                                 arrival_rate = {}, n_vehicles = {})",
                                c.snr_db, c.arrival_rate, c.n_vehicles
                            ),
                            "at least one delay (within the bound) for every condition a \
                             step can fall in",
                        ));
                    }
                }
            }
        }
        for o in &setup.outages {
            o.validate(n)?;
        }
        let lossy = setup.loss.is_some() || !setup.outages.is_empty();
        let draws = if setup.delays.is_some() || lossy {
            n
        } else {
            0
        };
        let receives = if setup.emergency_routing == EmergencyRouting::Broadcast {
            draws
        } else {
            0
        };
        Ok(PlatoonSession {
            record: Record::with_capacity(n, setup.capacity_steps),
            lengths: setup.lengths,
            dt_s: setup.dt_s,
            profile: setup.leader_profile,
            brakes,
            next_brake: 0,
            braking: None,
            emergency_message: false,
            conditions: setup.conditions,
            delays: setup.delays,
            controller: setup.controller,
            loss: setup.loss,
            outages: setup.outages,
            routing: setup.emergency_routing,
            beacon_delays: vec![0.0; draws],
            emergency_delays: vec![0.0; draws],
            receive_delays: vec![0.0; receives],
            emergency: vec![false; n],
            commands: Vec::with_capacity(n),
            in_force: vec![f64::NAN; n],
            changed: Vec::with_capacity(n),
        })
    }

    /// Number of platoon vehicles.
    pub fn vehicles(&self) -> usize {
        self.lengths.len()
    }

    /// Whether a controller commands the followers.
    pub fn has_controller(&self) -> bool {
        self.controller.is_some()
    }

    /// The leader's command of the last step, m/s (`None` before the first step).
    pub fn leader_command(&self) -> Option<f64> {
        self.commands.first().copied()
    }

    /// The leader's deceleration while an urgent brake is in force, m/s² (> 0), else `None`.
    pub fn leader_braking(&self) -> Option<f64> {
        self.braking
    }

    /// One step at simulation time `time_s` with the platoon's `state`: records the step and
    /// returns the speeds to command, leader first — every vehicle with a controller, the leader
    /// alone without — and which of them changed since the previous step.
    ///
    /// The followers' speeds are the controller's decision; the leader's is its own rule
    /// (module docs). Nothing is recorded when an error is returned.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a state slice whose length is not the number of vehicles
    /// (naming it), a non-finite `time_s`, a time in a condition piece without a delay pool, or
    /// the controller's errors (an invalid state value, time going backwards, …).
    pub fn step(&mut self, time_s: f64, state: &PlatoonState<'_>) -> Result<Commands<'_>> {
        let n = self.lengths.len();
        check_lengths(
            &[
                ("positions", state.positions.len()),
                ("speeds", state.speeds.len()),
                ("accelerations", state.accelerations.len()),
                ("fuel_mg_per_s", state.fuel_mg_per_s.len()),
            ],
            n,
            "one entry per platoon vehicle",
        )?;
        check::finite("time_s", time_s)?;
        check::non_negative("speeds", state.speeds[0])?;
        let piece = self.conditions.piece_at(time_s);
        let conditions = self.conditions.conditions(piece);

        while let Some(ev) = self.brakes.get(self.next_brake) {
            if time_s < ev.time_s - TIME_TOLERANCE_S {
                break;
            }
            self.braking = Some(ev.decel_mps2);
            self.emergency_message = ev.emergency_message;
            self.next_brake += 1;
        }
        let v0 = state.speeds[0];
        let leader_command = match self.braking {
            Some(b) => {
                let v = v0 - b * self.dt_s;
                if v > 0.0 {
                    v
                } else {
                    0.0
                }
            }
            None => self.profile.speed_at(time_s + self.dt_s),
        };

        self.commands.clear();
        if self.controller.is_some() {
            self.draw_delays(piece, time_s)?;
        }
        let decision = match self.controller.as_mut() {
            Some(controller) => {
                self.emergency[0] = self.emergency_message && self.braking.is_some() && v0 > 0.0;
                let input = StepInput {
                    positions: state.positions,
                    speeds: state.speeds,
                    accelerations: state.accelerations,
                    lengths: &self.lengths,
                    time_s,
                    dt_s: self.dt_s,
                    conditions,
                    beacon_delays_s: &self.beacon_delays,
                    emergency: &self.emergency,
                    emergency_delays_s: &self.emergency_delays,
                    emergency_routing: self.routing,
                    emergency_receive_delays_s: &self.receive_delays,
                };
                let decision = controller.step(&input)?;
                let lengths = [
                    decision.speed.len(),
                    decision.safe_distance.len(),
                    decision.delay_bound.len(),
                    decision.emergency_braking.len(),
                    decision.guard_active.len(),
                ];
                if lengths.iter().any(|&l| l != n) {
                    return Err(Error::Numerical {
                        routine: "PlatoonSession::step",
                        detail: format!(
                            "the controller's decision has entries {lengths:?} for {n} vehicles"
                        ),
                    });
                }
                self.commands.extend_from_slice(&decision.speed);
                self.commands[0] = leader_command;
                Some(decision)
            }
            None => {
                self.commands.push(leader_command);
                None
            }
        };

        let r = &mut self.record;
        let c = &mut r.vehicle;
        c.position_m.extend_from_slice(state.positions);
        c.speed_mps.extend_from_slice(state.speeds);
        c.acceleration.extend_from_slice(state.accelerations);
        c.fuel_mg_per_s.extend_from_slice(state.fuel_mg_per_s);
        c.gap.push(f64::NAN);
        c.closing_speed_mps.push(f64::NAN);
        for i in 1..n {
            let rear = state.positions[i - 1] - self.lengths[i - 1];
            c.gap.push(rear - state.positions[i]);
            c.closing_speed_mps
                .push(state.speeds[i] - state.speeds[i - 1]);
        }
        match &decision {
            Some(d) => {
                c.safe_distance.extend_from_slice(&d.safe_distance);
                c.delay_bound_s.extend_from_slice(&d.delay_bound);
                c.emergency_braking.extend_from_slice(&d.emergency_braking);
                c.guard_active.extend_from_slice(&d.guard_active);
                c.commanded_speed_mps.extend_from_slice(&self.commands);
                if self.beacon_delays.is_empty() {
                    r.beacon_delay_s.extend(std::iter::repeat_n(0.0, n));
                } else {
                    r.beacon_delay_s.extend_from_slice(&self.beacon_delays);
                }
            }
            None => {
                let nan = std::iter::repeat_n(f64::NAN, n);
                c.safe_distance.extend(nan.clone());
                c.delay_bound_s.extend(nan.clone());
                c.emergency_braking.extend(std::iter::repeat_n(false, n));
                c.guard_active.extend(std::iter::repeat_n(false, n));
                r.beacon_delay_s.extend(nan.clone());
                c.commanded_speed_mps.push(leader_command);
                c.commanded_speed_mps.extend(nan.skip(1));
            }
        }
        r.snr_db.push(conditions.snr_db);
        r.arrival_rate.push(conditions.arrival_rate);
        r.n_vehicles.push(conditions.n_vehicles);
        r.steps += 1;

        self.changed.clear();
        for (i, (&cmd, held)) in self
            .commands
            .iter()
            .zip(self.in_force.iter_mut())
            .enumerate()
        {
            // Exact comparison: an unchanged command is the same float the controller returned.
            if cmd.to_bits() != held.to_bits() {
                self.changed.push(i);
                *held = cmd;
            }
        }
        Ok(Commands {
            speeds: &self.commands,
            changed: &self.changed,
        })
    }

    /// The step's message delays: drawn from the pool of `piece` (zero without pools), then
    /// the losses of the loss channel and of the outages in force at `time_s` (module docs).
    fn draw_delays(&mut self, piece: usize, time_s: f64) -> Result<()> {
        if self.beacon_delays.is_empty() {
            return Ok(());
        }
        match self.delays.as_mut() {
            Some(delays) => {
                delays.draw(piece, time_s, &mut self.beacon_delays)?;
                delays.draw(piece, time_s, &mut self.emergency_delays)?;
                if !self.receive_delays.is_empty() {
                    delays.draw(piece, time_s, &mut self.receive_delays)?;
                }
            }
            None => {
                self.beacon_delays.fill(0.0);
                self.emergency_delays.fill(0.0);
                self.receive_delays.fill(0.0);
            }
        }
        if let Some(loss) = self.loss.as_mut() {
            loss.advance(self.lengths.len());
            loss.drop_lost(&mut self.beacon_delays);
            if self.routing == EmergencyRouting::Broadcast {
                loss.drop_lost(&mut self.receive_delays);
            } else {
                loss.drop_lost(&mut self.emergency_delays);
            }
        }
        for o in &self.outages {
            o.apply(time_s, &mut self.beacon_delays);
            o.apply(time_s, &mut self.emergency_delays);
        }
        Ok(())
    }

    /// The record of the steps so far.
    pub fn record(&self) -> &Record {
        &self.record
    }

    /// Ends the session and hands back its record.
    pub fn into_record(self) -> Record {
        self.record
    }
}

/// Checks that every `(name, length)` is `n` long (`each`: what an entry stands for).
///
/// # Errors
/// [`Error::InvalidParameter`] naming the first array whose length is not `n`.
pub(crate) fn check_lengths(arrays: &[(&'static str, usize)], n: usize, each: &str) -> Result<()> {
    match arrays.iter().find(|&&(_, len)| len != n) {
        Some(&(name, len)) => Err(Error::invalid(
            name,
            format!("an array of length {len}"),
            format!("an array of length {n} ({each})"),
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use std::sync::{Arc, Mutex};

    use super::*;
    use crate::control::{Conditions, Decision};

    /// What a controller saw in one step.
    #[derive(Debug, Clone, PartialEq)]
    struct Seen {
        time_s: f64,
        conditions: Conditions,
        beacon_delays: Vec<f64>,
        emergency: Vec<bool>,
        emergency_delays: Vec<f64>,
        receive_delays: Vec<f64>,
    }

    /// A controller that commands every follower its speed + 1 and reports i as the safe
    /// distance, 10·i as the delay bound, odd vehicles as emergency braking and vehicle 2 as
    /// guarded; it keeps what it
    /// was given.
    #[derive(Default)]
    struct Probe {
        seen: Vec<Seen>,
    }

    impl Controller for Probe {
        fn step(&mut self, input: &StepInput<'_>) -> Result<Decision> {
            input.validate()?;
            self.seen.push(Seen {
                time_s: input.time_s,
                conditions: input.conditions,
                beacon_delays: input.beacon_delays_s.to_vec(),
                emergency: input.emergency.to_vec(),
                emergency_delays: input.emergency_delays_s.to_vec(),
                receive_delays: input.emergency_receive_delays_s.to_vec(),
            });
            let n = input.len();
            Ok(Decision {
                speed: input.speeds.iter().map(|v| v + 1.0).collect(),
                acceleration: vec![0.0; n],
                gap: vec![f64::NAN; n],
                safe_distance: (0..n).map(|i| i as f64).collect(),
                delay_bound: (0..n).map(|i| 10.0 * i as f64).collect(),
                emergency_braking: (0..n).map(|i| i % 2 == 1).collect(),
                guard_active: (0..n).map(|i| i == 2).collect(),
            })
        }
        fn reset(&mut self) {
            self.seen.clear();
        }
    }

    const DT: f64 = 0.1;

    fn cond(lambda: f64) -> Conditions {
        Conditions::new(20.0, lambda, 6).unwrap()
    }

    fn setup(n: usize) -> SessionSetup {
        SessionSetup {
            lengths: vec![5.0; n],
            dt_s: DT,
            capacity_steps: 4,
            leader_profile: SpeedProfile::constant(7.5).unwrap(),
            brake_events: vec![],
            conditions: ConditionSeries::constant(cond(2.0)).unwrap(),
            delays: None,
            controller: None,
            loss: None,
            outages: vec![],
            emergency_routing: EmergencyRouting::Follower,
        }
    }

    /// A platoon of `n` at 15 m pitch (10 m gaps), the leader at `v0`, the others at 7.5 m/s.
    struct States {
        positions: Vec<f64>,
        speeds: Vec<f64>,
        accelerations: Vec<f64>,
        fuel: Vec<f64>,
    }

    impl States {
        fn new(n: usize, v0: f64) -> States {
            let mut speeds = vec![7.5; n];
            speeds[0] = v0;
            States {
                positions: (0..n).map(|i| 500.0 - 15.0 * i as f64).collect(),
                speeds,
                accelerations: (0..n).map(|i| -(i as f64) / 10.0).collect(),
                fuel: (0..n).map(|i| 1000.0 + i as f64).collect(),
            }
        }
        fn view(&self) -> PlatoonState<'_> {
            PlatoonState {
                positions: &self.positions,
                speeds: &self.speeds,
                accelerations: &self.accelerations,
                fuel_mg_per_s: &self.fuel,
            }
        }
    }

    fn shared_probe() -> (Arc<Mutex<Probe>>, Box<dyn Controller>) {
        let probe = Arc::new(Mutex::new(Probe::default()));
        let boxed: Box<dyn Controller> = Box::new(Arc::clone(&probe));
        (probe, boxed)
    }

    /// The parameter an `Err` names (None for `Ok`).
    fn name<T>(r: Result<T>) -> Option<String> {
        r.err().map(invalid_name)
    }

    fn invalid_name(e: Error) -> String {
        match e {
            Error::InvalidParameter { name, .. } => name,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn leader_follows_its_profile_one_step_ahead_without_a_controller() {
        let mut s = setup(3);
        s.leader_profile = SpeedProfile::new(vec![(0.0, 5.0), (10.0, 10.0)]).unwrap();
        let mut session = PlatoonSession::new(s).unwrap();
        let st = States::new(3, 5.0);
        assert_eq!(
            session.step(1.0, &st.view()).unwrap().speeds,
            &[5.0 + 5.0 * 1.1 / 10.0]
        );
        assert_eq!(session.step(20.0, &st.view()).unwrap().speeds, &[10.0]);
        assert!(!session.has_controller());
        assert_eq!(session.leader_braking(), None);
        assert_eq!(session.leader_command(), Some(10.0));
    }

    #[test]
    fn urgent_brake_commands_the_leader_to_a_stop_and_flags_it_while_moving() {
        let (probe, controller) = shared_probe();
        let mut s = setup(3);
        s.brake_events = vec![BrakeEvent {
            time_s: 2.0,
            decel_mps2: 6.0,
            emergency_message: true,
        }];
        s.controller = Some(controller);
        let mut session = PlatoonSession::new(s).unwrap();
        // Before the event: the profile, no emergency.
        let cmd = session
            .step(1.9, &States::new(3, 7.5).view())
            .unwrap()
            .speeds
            .to_vec();
        assert_eq!(cmd, vec![7.5, 8.5, 8.5]);
        assert_eq!(session.leader_braking(), None);
        // Within the tolerance before the event time, the brake is in force.
        let cmd = session
            .step(2.0 - 1e-10, &States::new(3, 7.5).view())
            .unwrap()
            .speeds[0];
        assert_eq!(cmd, 7.5 - 6.0 * DT);
        assert_eq!(session.leader_braking(), Some(6.0));
        // The rule uses the leader's current speed; it never commands a negative speed.
        let cmd = session
            .step(2.1, &States::new(3, 0.3).view())
            .unwrap()
            .speeds[0];
        assert_eq!(cmd, 0.0);
        // Stopped: still braking, but no more emergency message.
        let cmd = session
            .step(2.2, &States::new(3, 0.0).view())
            .unwrap()
            .speeds[0];
        assert_eq!(cmd, 0.0);
        let seen = probe.lock().unwrap().seen.clone();
        let flags: Vec<bool> = seen.iter().map(|s| s.emergency[0]).collect();
        assert_eq!(flags, vec![false, true, true, false]);
        // Followers never broadcast one.
        assert!(seen.iter().all(|s| !s.emergency[1..].iter().any(|&f| f)));
        // The record holds the leader's command, not the controller's.
        let r = session.record();
        assert_eq!(r.vehicle.commanded_speed_mps[3], 7.5 - 6.0 * DT);
    }

    #[test]
    fn brake_without_message_and_events_in_any_order() {
        let (probe, controller) = shared_probe();
        let mut s = setup(2);
        s.brake_events = vec![
            BrakeEvent {
                time_s: 5.0,
                decel_mps2: 2.0,
                emergency_message: true,
            },
            BrakeEvent {
                time_s: 1.0,
                decel_mps2: 4.0,
                emergency_message: false,
            },
        ];
        s.controller = Some(controller);
        let mut session = PlatoonSession::new(s).unwrap();
        let st = States::new(2, 10.0);
        assert_eq!(
            session.step(1.0, &st.view()).unwrap().speeds[0],
            10.0 - 4.0 * DT
        );
        assert_eq!(
            session.step(5.0, &st.view()).unwrap().speeds[0],
            10.0 - 2.0 * DT
        );
        let flags: Vec<bool> = probe
            .lock()
            .unwrap()
            .seen
            .iter()
            .map(|s| s.emergency[0])
            .collect();
        assert_eq!(flags, vec![false, true]);
    }

    #[test]
    fn record_holds_states_gaps_decisions_and_conditions() {
        let (_probe, controller) = shared_probe();
        let mut s = setup(3);
        s.lengths = vec![4.0, 5.0, 6.0];
        s.conditions = ConditionSeries::new(vec![0.0, 1.0], vec![cond(1.8), cond(3.25)]).unwrap();
        s.controller = Some(controller);
        let mut session = PlatoonSession::new(s).unwrap();
        let mut st = States::new(3, 8.0);
        session.step(0.5, &st.view()).unwrap();
        st.positions = vec![510.0, 496.0, 480.0];
        session.step(1.0 - 1e-10, &st.view()).unwrap();
        let r = session.into_record();
        assert_eq!((r.vehicles, r.steps), (3, 2));
        assert_eq!(&r.vehicle.position_m[3..], &[510.0, 496.0, 480.0]);
        assert_eq!(&r.vehicle.speed_mps[..3], &[8.0, 7.5, 7.5]);
        assert_eq!(&r.vehicle.acceleration[..3], &[-0.0, -0.1, -0.2]);
        assert_eq!(&r.vehicle.fuel_mg_per_s[..3], &[1000.0, 1001.0, 1002.0]);
        // gap = x[i−1] − len[i−1] − x[i]; closing speed = v[i] − v[i−1].
        assert!(r.vehicle.gap[0].is_nan() && r.vehicle.gap[3].is_nan());
        assert_eq!(
            &r.vehicle.gap[1..3],
            &[500.0 - 4.0 - 485.0, 485.0 - 5.0 - 470.0]
        );
        assert_eq!(
            &r.vehicle.gap[4..6],
            &[510.0 - 4.0 - 496.0, 496.0 - 5.0 - 480.0]
        );
        assert!(r.vehicle.closing_speed_mps[0].is_nan());
        assert_eq!(&r.vehicle.closing_speed_mps[1..3], &[-0.5, 0.0]);
        assert_eq!(&r.vehicle.safe_distance[..3], &[0.0, 1.0, 2.0]);
        assert_eq!(&r.vehicle.delay_bound_s[..3], &[0.0, 10.0, 20.0]);
        assert_eq!(&r.vehicle.emergency_braking[..3], &[false, true, false]);
        assert_eq!(&r.vehicle.guard_active[3..6], &[false, false, true]);
        // No pools: every beacon is delivered at once.
        assert_eq!(r.beacon_delay_s, vec![0.0; 6]);
        assert_eq!(&r.vehicle.commanded_speed_mps[..3], &[7.5, 8.5, 8.5]);
        // The second step is within the tolerance of the second piece.
        assert_eq!(r.arrival_rate, vec![1.8, 3.25]);
        assert_eq!(r.snr_db, vec![20.0, 20.0]);
        assert_eq!(r.n_vehicles, vec![6, 6]);
    }

    #[test]
    fn changed_lists_the_commands_that_differ_from_the_previous_step() {
        let (_probe, controller) = shared_probe();
        let mut s = setup(3);
        s.controller = Some(controller);
        let mut session = PlatoonSession::new(s).unwrap();
        let mut st = States::new(3, 7.5);
        // The first step commands everything.
        let c = session.step(0.1, &st.view()).unwrap();
        assert_eq!(
            (c.speeds, c.changed),
            (&[7.5, 8.5, 8.5][..], &[0, 1, 2][..])
        );
        // Same state, same commands: nothing to resend.
        assert!(session.step(0.2, &st.view()).unwrap().changed.is_empty());
        // One follower's command moves.
        st.speeds[2] = 8.0;
        let c = session.step(0.3, &st.view()).unwrap();
        assert_eq!((c.speeds, c.changed), (&[7.5, 8.5, 9.0][..], &[2][..]));
        // A failed step returns nothing, so the commands in force stay those of the last step.
        st.speeds[1] = -1.0;
        assert!(session.step(0.4, &st.view()).is_err());
        st.speeds[1] = 7.5;
        assert!(session.step(0.5, &st.view()).unwrap().changed.is_empty());
        // The record keeps every command, changed or not.
        assert_eq!(session.record().vehicle.commanded_speed_mps.len(), 4 * 3);
    }

    #[test]
    fn without_a_controller_only_the_leader_is_commanded_and_recorded() {
        let mut session = PlatoonSession::new(setup(3)).unwrap();
        session.step(0.1, &States::new(3, 7.5).view()).unwrap();
        let r = session.record();
        assert_eq!(r.vehicle.commanded_speed_mps[0], 7.5);
        assert!(r.vehicle.commanded_speed_mps[1..]
            .iter()
            .all(|v| v.is_nan()));
        assert!(r.vehicle.safe_distance.iter().all(|v| v.is_nan()));
        assert!(r.vehicle.delay_bound_s.iter().all(|v| v.is_nan()));
        assert_eq!(r.vehicle.emergency_braking, vec![false; 3]);
        assert_eq!(r.vehicle.guard_active, vec![false; 3]);
        assert!(r.beacon_delay_s.iter().all(|d| d.is_nan()));
        assert_eq!(r.vehicle.gap[1], 10.0);
    }

    #[test]
    fn delays_come_from_the_pool_of_the_piece_in_force() {
        let (probe, controller) = shared_probe();
        let mut s = setup(4);
        s.conditions =
            ConditionSeries::new(vec![0.0, 1.0, 2.0], vec![cond(1.0), cond(2.0), cond(1.0)])
                .unwrap();
        let low = vec![0.01, 0.02, 0.03];
        let high = vec![0.5, 0.7];
        // Pieces 0 and 2 have the same conditions and share a pool.
        s.delays = Some(
            DelayPools::new(
                vec![low.clone(), high.clone()],
                vec![Some(0), Some(1), Some(0)],
                7,
            )
            .unwrap(),
        );
        s.controller = Some(controller);
        let mut session = PlatoonSession::new(s).unwrap();
        let st = States::new(4, 7.5);
        let times: Vec<f64> = (0..30).map(|k| 0.1 * k as f64).collect();
        for &t in &times {
            session.step(t, &st.view()).unwrap();
        }
        let seen = probe.lock().unwrap().seen.clone();
        for s in &seen {
            let pool = if s.conditions.arrival_rate == 2.0 {
                &high
            } else {
                &low
            };
            assert_eq!(s.beacon_delays.len(), 4);
            assert_eq!(s.emergency_delays.len(), 4);
            for d in s.beacon_delays.iter().chain(&s.emergency_delays) {
                assert!(pool.contains(d), "{d} not in {pool:?} at t = {}", s.time_s);
            }
        }
        assert!(seen.iter().any(|s| s.conditions.arrival_rate == 2.0));
    }

    #[test]
    fn draws_cover_the_pool_uniformly_and_repeat_per_seed() {
        let run = |seed: u64| -> Vec<Seen> {
            let (probe, controller) = shared_probe();
            let mut s = setup(5);
            s.delays =
                Some(DelayPools::new(vec![vec![1.0, 2.0, 3.0]], vec![Some(0)], seed).unwrap());
            s.controller = Some(controller);
            let mut session = PlatoonSession::new(s).unwrap();
            let st = States::new(5, 7.5);
            for k in 0..600 {
                session.step(0.1 * k as f64, &st.view()).unwrap();
            }
            let seen = probe.lock().unwrap().seen.clone();
            seen
        };
        let a = run(3);
        assert_eq!(a, run(3));
        assert_ne!(a, run(4));
        // 600 steps × 5 vehicles × 2 messages = 6000 draws from three values.
        let draws: Vec<f64> = a
            .iter()
            .flat_map(|s| s.beacon_delays.iter().chain(&s.emergency_delays))
            .copied()
            .collect();
        assert_eq!(draws.len(), 6000);
        for v in [1.0, 2.0, 3.0] {
            let share = draws.iter().filter(|&&d| d == v).count() as f64 / 6000.0;
            assert!((share - 1.0 / 3.0).abs() < 0.03, "{v}: {share}");
        }
        // Beacons and emergency messages get different draws.
        assert!(a.iter().any(|s| s.beacon_delays != s.emergency_delays));
    }

    #[test]
    fn an_outage_loses_exactly_its_vehicles_messages_in_its_window() {
        let (probe, controller) = shared_probe();
        let mut s = setup(4);
        s.delays = Some(DelayPools::new(vec![vec![0.05, 0.07]], vec![Some(0)], 1).unwrap());
        s.outages = vec![Outage {
            start_s: 1.0,
            duration_s: 0.5,
            vehicles: Some(vec![0, 2]),
        }];
        s.controller = Some(controller);
        let mut session = PlatoonSession::new(s).unwrap();
        let st = States::new(4, 7.5);
        for k in 0..25 {
            session.step(0.1 * k as f64, &st.view()).unwrap();
        }
        let seen = probe.lock().unwrap().seen.clone();
        let mut silenced_steps = 0;
        for s in &seen {
            let inside = s.time_s >= 1.0 - 1e-9 && s.time_s < 1.5 - 1e-9;
            silenced_steps += usize::from(inside);
            for i in 0..4 {
                let lost = inside && (i == 0 || i == 2);
                for d in [s.beacon_delays[i], s.emergency_delays[i]] {
                    assert_eq!(d.is_infinite(), lost, "t = {}, vehicle {i}: {d}", s.time_s);
                }
            }
        }
        assert_eq!(silenced_steps, 5);
        // The record shows the lost beacons (and the delivered ones' delays).
        let r = session.record();
        let lost: usize = r.beacon_delay_s.iter().filter(|d| d.is_infinite()).count();
        assert_eq!(lost, 2 * 5);
        // An outage naming a vehicle the platoon does not have is refused, naming the key.
        let mut bad = setup(2);
        bad.outages = vec![Outage {
            start_s: 0.0,
            duration_s: 1.0,
            vehicles: Some(vec![2]),
        }];
        assert_eq!(
            name(PlatoonSession::new(bad)).as_deref(),
            Some("outage vehicles")
        );
    }

    #[test]
    fn the_loss_channel_loses_beacons_and_broadcast_receptions_without_pools() {
        let run = |routing: EmergencyRouting, seed: u64| {
            let (probe, controller) = shared_probe();
            let mut s = setup(3);
            s.loss = Some(LossChannel::new(
                crate::control::GilbertElliott::new(0.1, 0.3, 0.0, 1.0).unwrap(),
                seed,
            ));
            s.emergency_routing = routing;
            s.controller = Some(controller);
            let mut session = PlatoonSession::new(s).unwrap();
            for k in 0..2000 {
                session
                    .step(0.1 * k as f64, &States::new(3, 7.5).view())
                    .unwrap();
            }
            let seen = probe.lock().unwrap().seen.clone();
            seen
        };
        let seen = run(EmergencyRouting::Broadcast, 5);
        assert_eq!(seen, run(EmergencyRouting::Broadcast, 5));
        let beacons: Vec<f64> = seen.iter().flat_map(|s| s.beacon_delays.clone()).collect();
        // Every delay is 0 (no pools) or lost; the loss share is π_B = 0.25, within five
        // standard deviations of a correlated chain (loss.rs), here ≈ 0.02.
        assert!(beacons.iter().all(|&d| d == 0.0 || d.is_infinite()));
        let share = beacons.iter().filter(|d| d.is_infinite()).count() as f64 / 6000.0;
        assert!((share - 0.25).abs() < 0.05, "{share}");
        // Broadcast: the receptions are lost, the transmissions are not; otherwise the reverse.
        assert!(seen
            .iter()
            .all(|s| s.emergency_delays.iter().all(|&d| d == 0.0)));
        assert!(seen
            .iter()
            .any(|s| s.receive_delays.iter().any(|d| d.is_infinite())));
        let relay = run(EmergencyRouting::Relay, 5);
        assert!(relay.iter().all(|s| s.receive_delays.is_empty()));
        assert!(relay
            .iter()
            .any(|s| s.emergency_delays.iter().any(|d| d.is_infinite())));
    }

    /// The step times at which each follower of a real IDC platoon first brakes for an
    /// emergency after the leader brakes at t = 1 s, every message taking `delay` (one-value
    /// pools), with far gaps so that only the message makes anyone brake.
    fn first_emergency_brakes(routing: EmergencyRouting, delay: f64, dt: f64) -> Vec<f64> {
        use crate::control::{FixedBound, Idc, IdcParams, NoForecast};
        let n = 6;
        let idc = Idc::new(
            IdcParams::default(),
            Arc::new(FixedBound::new(0.1).unwrap()),
            Box::new(NoForecast),
        )
        .unwrap();
        let mut s = setup(n);
        s.dt_s = dt;
        s.delays = Some(DelayPools::new(vec![vec![delay]], vec![Some(0)], 0).unwrap());
        s.brake_events = vec![BrakeEvent {
            time_s: 1.0,
            decel_mps2: 6.0,
            emergency_message: true,
        }];
        s.emergency_routing = routing;
        s.controller = Some(Box::new(idc));
        let mut session = PlatoonSession::new(s).unwrap();
        let mut st = States::new(n, 10.0);
        st.speeds = vec![10.0; n];
        st.accelerations = vec![0.0; n];
        st.positions = (0..n).map(|i| 5000.0 - 200.0 * i as f64).collect();
        let steps = (3.0 / dt).round() as usize;
        for k in 0..steps {
            session.step(k as f64 * dt, &st.view()).unwrap();
        }
        let r = session.record();
        (1..n)
            .map(|i| {
                (0..r.steps)
                    .find(|&k| r.vehicle.emergency_braking[k * n + i])
                    .map_or(f64::NAN, |k| k as f64 * dt)
            })
            .collect()
    }

    #[test]
    fn broadcast_relay_and_chain_reach_the_platoon_at_their_own_times() {
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
        // Cellular broadcast: every receiver sees it after its own delay (0.25 s), at the first
        // step at or after 1.25 s.
        let b = first_emergency_brakes(EmergencyRouting::Broadcast, 0.25, 0.1);
        assert!(close(&b, &[1.3; 5]), "{b:?}");
        // mmWave relay: hop by hop inside the step, follower k after k hops.
        let r = first_emergency_brakes(EmergencyRouting::Relay, 0.25, 0.1);
        assert!(close(&r, &[1.3, 1.5, 1.8, 2.0, 2.3]), "{r:?}");
        // The predecessor-following chain waits for each follower's decision.
        let c = first_emergency_brakes(EmergencyRouting::Follower, 0.25, 0.1);
        assert!(close(&c, &[1.3, 1.6, 1.9, 2.2, 2.5]), "{c:?}");
        // At 0.01 s steps with 1 ms hops the whole chain knows at the next step: one step.
        let fast = first_emergency_brakes(EmergencyRouting::Relay, 0.001, 0.01);
        assert!(close(&fast, &[1.01; 5]), "{fast:?}");
    }

    #[test]
    fn without_pools_every_delay_is_zero() {
        let (probe, controller) = shared_probe();
        let mut s = setup(3);
        s.controller = Some(controller);
        let mut session = PlatoonSession::new(s).unwrap();
        session.step(0.0, &States::new(3, 7.5).view()).unwrap();
        let seen = probe.lock().unwrap().seen[0].clone();
        // Empty means zero for every vehicle (StepInput).
        assert!(seen.beacon_delays.is_empty() && seen.emergency_delays.is_empty());
    }

    #[test]
    fn bad_setup_is_rejected_naming_the_parameter() {
        let with = |f: fn(&mut SessionSetup)| {
            let mut s = setup(3);
            f(&mut s);
            PlatoonSession::new(s).err().map(invalid_name)
        };
        assert_eq!(
            with(|s| s.lengths.clear()).as_deref(),
            Some("lengths (number of vehicles)")
        );
        assert_eq!(with(|s| s.lengths[1] = 0.0).as_deref(), Some("lengths"));
        assert_eq!(with(|s| s.dt_s = f64::NAN).as_deref(), Some("dt_s"));
        assert_eq!(
            with(|s| s.brake_events.push(BrakeEvent {
                time_s: 1.0,
                decel_mps2: -6.0,
                emergency_message: true
            }))
            .as_deref(),
            Some("brake_events decel_mps2")
        );
        assert_eq!(
            with(|s| s.delays =
                Some(DelayPools::new(vec![vec![0.1]], vec![Some(0), None], 0).unwrap()))
            .as_deref(),
            Some("piece_pools")
        );
        // An empty pool: refused by the session, naming the condition of the piece using it.
        match PlatoonSession::new(SessionSetup {
            delays: Some(DelayPools::new(vec![vec![]], vec![Some(0)], 0).unwrap()),
            ..setup(3)
        }) {
            Err(Error::InvalidParameter { name, value, .. }) => {
                assert_eq!(name, "delay_pools");
                assert!(
                    value.contains("piece 0") && value.contains("n_vehicles = 6"),
                    "{value}"
                );
            }
            Err(e) => panic!("expected InvalidParameter(delay_pools), got {e}"),
            Ok(_) => panic!("an empty pool was accepted"),
        }
        assert_eq!(
            name(DelayPools::new(vec![vec![-0.1]], vec![Some(0)], 0)).as_deref(),
            Some("delay_pools")
        );
        assert_eq!(
            name(DelayPools::new(vec![vec![0.1]], vec![Some(1)], 0)).as_deref(),
            Some("piece_pools")
        );
        assert_eq!(
            name(SpeedProfile::new(vec![(1.0, 5.0), (1.0, 6.0)])).as_deref(),
            Some("leader_profile time_s")
        );
        assert_eq!(
            name(SpeedProfile::new(vec![(0.0, -1.0)])).as_deref(),
            Some("leader_profile speed_mps")
        );
        assert_eq!(
            name(SpeedProfile::new(vec![])).as_deref(),
            Some("leader_profile (number of points)")
        );
        assert_eq!(
            name(ConditionSeries::new(
                vec![1.0, 0.0],
                vec![cond(1.0), cond(1.0)]
            ))
            .as_deref(),
            Some("condition_times")
        );
        assert_eq!(
            name(ConditionSeries::new(vec![0.0], vec![])).as_deref(),
            Some("conditions")
        );
        let bad = Conditions {
            snr_db: 20.0,
            arrival_rate: 1.0,
            n_vehicles: 0,
        };
        assert_eq!(
            name(ConditionSeries::new(vec![0.0], vec![bad])).as_deref(),
            Some("n_vehicles")
        );
    }

    #[test]
    fn bad_steps_are_rejected_and_leave_the_record_alone() {
        let (_probe, controller) = shared_probe();
        let mut s = setup(3);
        s.conditions = ConditionSeries::new(vec![0.0, 5.0], vec![cond(1.0), cond(2.0)]).unwrap();
        s.delays = Some(DelayPools::new(vec![vec![0.1]], vec![Some(0), None], 0).unwrap());
        s.controller = Some(controller);
        let mut session = PlatoonSession::new(s).unwrap();
        let st = States::new(3, 7.5);
        let short = PlatoonState {
            speeds: &st.speeds[..2],
            ..st.view()
        };
        assert_eq!(
            invalid_name(session.step(0.0, &short).unwrap_err()),
            "speeds"
        );
        assert_eq!(
            invalid_name(session.step(f64::NAN, &st.view()).unwrap_err()),
            "time_s"
        );
        // The second piece has no pool: its steps cannot draw delays.
        let e = session.step(6.0, &st.view()).unwrap_err();
        assert_eq!(invalid_name(e.clone()), "time_s");
        assert!(e.to_string().contains("piece 1"), "{e}");
        // The controller's own checks come through.
        let mut negative = States::new(3, 7.5);
        negative.speeds[2] = -1.0;
        assert_eq!(
            invalid_name(session.step(1.0, &negative.view()).unwrap_err()),
            "speeds"
        );
        assert_eq!(session.record().steps, 0);
        assert!(session.record().vehicle.position_m.is_empty());
        session.step(1.0, &st.view()).unwrap();
        assert_eq!(session.record().steps, 1);
        assert_eq!(session.record().vehicle.gap.len(), 3);
    }
}
