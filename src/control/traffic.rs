//! Platoons formed from the traffic: the per-step work of controlling a *changing* set of
//! vehicles inside someone else's simulation (DESIGN §17).
//!
//! The caller (the SUMO plugin) reads, each step, every controlled vehicle's state and its
//! leader on its lane as the simulator sees it (for SUMO: `vehicle.getLeader`, across edges and
//! junctions, the gap bumper to bumper). [`TrafficSession::step`] turns those into platoons,
//! makes one controller call per platoon and returns the speed commands that changed and the
//! vehicles to hand back to the simulator. Everything here is pure Rust.
//!
//! # Platoons
//!
//! ```text
//! link(i → j)  ⇔  leader(i) = controlled j,  gap ≤ sensor_range_m,  i the closest such follower
//! platoon      =  a maximal chain head ← f1 ← f2 ← …  of links
//! mode(head)   =  sensor       if its leader is within sensor_range_m (a human driver, a cut-in,
//!                              a controlled vehicle that already has a closer follower)
//!              =  free         otherwise (no leader in range): left to the simulator
//! mode(f_k)    =  cooperative
//! mode(i)      =  junction, stop or lane_end, whatever the above, where the caller hands i
//!                 to the simulator (`TrafficState::simulator_drives`: SUMO at a junction where
//!                 i may have to stop or yield, at a stop of i's route, or near the end of a
//!                 lane that does not lead where i goes); i stays in its platoon, uncommanded
//! ```
//!
//! A cycle of links (a ring road full of controlled vehicles) is broken at its largest gap, whose
//! follower becomes a sensor-mode head.
//!
//! Each platoon is one [`Controller`] call with the vehicles in order: a sensor-mode head is
//! preceded by its sensed leader, an entry whose beacon is always delivered at once (delay 0:
//! the sensed state; gap and speed only, acceleration 0), so that IDC's guard treats it as
//! possibly braking at `max_brake` from the state sensed now. A free head is entry 0 like a
//! platoon leader; its own command is not used. Positions are in a frame anchored at the first
//! controlled vehicle's odometer and laid out backwards by the simulator's gaps, so that they are
//! consistent over time while the chain stays the same (beacons keep their meaning).
//!
//! Platoon ids: a platoon keeps its id while its head stays head; a new head gets the next id
//! (a split's rear part, a vehicle that enters). A platoon's controller is kept while its chain
//! (sensed leader and members, in order) is unchanged; any change forms the platoon anew with a
//! fresh controller ([`Controller::fresh`]), whose first step knows the current states, as at a
//! formation. The number of formations is [`TrafficSession::formations`].
//!
//! # Conditions
//!
//! [`TrafficConditions::Traffic`]: for each vehicle, n = the connected (controlled) vehicles
//! within `comm_range_m` of it (itself included, at least 2: the channel models need a peer),
//! λ = the beacon rate; a platoon plans with the largest n among its members (the worst channel
//! any of its links sees). [`TrafficConditions::Series`]: the same schedule or trace for every
//! platoon, by time.
//!
//! # Delays
//!
//! Every controlled vehicle's beacon and emergency message get one delay each per step, drawn
//! uniformly from a pool of delays simulated by the network's Monte Carlo simulator for the
//! platoon's conditions ([`TrafficDelays`]), built on first use of each distinct condition.

use rand::Rng as _;
use rustc_hash::{FxHashMap, FxHashSet};

use super::session::{check_lengths, ConditionSeries, VehicleColumns, TIME_TOLERANCE_S};
use super::{Conditions, Controller, EmergencyRouting, StepInput};
use crate::error::{check, Error, Result};
use crate::montecarlo;
use crate::network::profile::{NetworkModel, NetworkProfile};
use crate::rng::{child_seed, rng, Rng};

/// Length given to a sensed leader's entry, m: only its rear bumper matters (the gap is sensed),
/// any positive length does.
const SENSED_LENGTH_M: f64 = 1.0;

/// Stream label of the delay draws (the pools' Monte Carlo runs use `seed + k`).
const DRAW_STREAM: u64 = 0x7472_6166_6669_6321;

/// A controlled vehicle's leader on its lane this step, as the simulator reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Leader {
    /// No vehicle ahead within the look-ahead.
    None,
    /// A controlled vehicle: `index` into this step's arrays; `gap_m` bumper to bumper.
    Controlled {
        /// Index of the leader in this step's [`TrafficState`] arrays.
        index: usize,
        /// Bumper-to-bumper gap, m.
        gap_m: f64,
    },
    /// Another vehicle (a human driver): sensed gap and speed only.
    Sensed {
        /// A stable key of that vehicle (its identity, for platoon formation).
        key: u64,
        /// Bumper-to-bumper gap, m.
        gap_m: f64,
        /// Its speed, m/s (0 when the simulator did not report it: a standing obstacle).
        speed_mps: f64,
    },
}

/// How a controlled vehicle is driven this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Mode {
    /// No leader within range: left to the simulator's own model.
    Free = 0,
    /// Head of its platoon behind a sensed vehicle: gap and relative speed only.
    Sensor = 1,
    /// Follows a controlled predecessor: beacons with drawn delays, emergency messages.
    Cooperative = 2,
    /// At a junction where it may have to stop or yield (a traffic light, a minor road, a
    /// zipper), as the caller says (`TrafficState::simulator_drives`): left to the simulator's
    /// own model, which keeps the junction's rules, whatever its platoon.
    Junction = 3,
    /// Approaching or at a stop of its route (a bus stop, a parking place), as the caller says:
    /// left to the simulator's own model, which stops it there.
    Stop = 4,
    /// Near the end of a lane that does not lead where its route goes (a lane drop, the wrong
    /// lane before a diverge), as the caller says: left to the simulator's own model, which
    /// changes lanes or stops it at the lane's end.
    LaneEnd = 5,
}

/// Why the simulator drives a controlled vehicle this step whatever its platoon
/// (`TrafficState::simulator_drives`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Handover {
    /// A junction where it may have to stop or yield: [`Mode::Junction`].
    Junction,
    /// A stop of its route: [`Mode::Stop`].
    Stop,
    /// The end of a lane that does not lead where its route goes: [`Mode::LaneEnd`].
    LaneEnd,
}

impl Handover {
    /// Every reason, in the order of their modes.
    pub const ALL: [Handover; 3] = [Handover::Junction, Handover::Stop, Handover::LaneEnd];

    /// The reason whose mode is called `name` (`"junction"`, `"stop"`, `"lane_end"`).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`handed_over`) for any other name.
    pub fn from_name(name: &str) -> Result<Self> {
        Handover::ALL
            .into_iter()
            .find(|h| h.mode().name() == name)
            .ok_or_else(|| {
                Error::invalid(
                    "handed_over",
                    format!("{name:?}"),
                    "\"junction\", \"stop\" or \"lane_end\"",
                )
            })
    }

    /// The mode of a vehicle handed over for this reason.
    pub fn mode(self) -> Mode {
        match self {
            Handover::Junction => Mode::Junction,
            Handover::Stop => Mode::Stop,
            Handover::LaneEnd => Mode::LaneEnd,
        }
    }
}

/// Room beyond a controlled vehicle's braking distance at which the road ahead (a stop line, a
/// stop, a lane end) hands it to the simulator, m.
pub const HANDOVER_MARGIN_M: f64 = 10.0;

/// How far ahead of a vehicle at `speed` (m/s) with the vType deceleration `decel` (m/s²) the
/// road hands it to the simulator, m: its braking distance, a step of reaction and one of the
/// command in force, and room, so that the simulator can still stop it at its own deceleration:
///
/// ```text
/// reach = v²/(2b) + 2·v·dt + HANDOVER_MARGIN_M
/// ```
pub fn handover_reach(speed: f64, decel: f64, dt_s: f64) -> f64 {
    speed * speed / (2.0 * decel) + 2.0 * speed * dt_s + HANDOVER_MARGIN_M
}

/// The lanes of a network where the road ahead hands a controlled vehicle to the simulator
/// ([`Handover::Junction`], [`Handover::LaneEnd`]; the SUMO plugin builds them from the network):
///
/// - `inside`: the internal lanes of the controlled junctions (a traffic light, a minor road, a
///   stop, a zipper, a pedestrian crossing): a vehicle on one is in the junction;
/// - `to_stop_line`: lane → (its length, the distance from its end to the next controlled
///   junction's stop line): a vehicle within [`handover_reach`] of that line;
/// - `lane_ends`: lane → (its length, the edges it leads to): a vehicle within reach of the end
///   of such a lane whose next route edge is not among them (a lane drop, the wrong lane before
///   a diverge).
#[derive(Debug, Clone, Default)]
pub struct RoadAhead {
    inside: FxHashSet<String>,
    to_stop_line: FxHashMap<String, (f64, f64)>,
    lane_ends: FxHashMap<String, (f64, FxHashSet<String>)>,
}

/// What the road ahead says of a vehicle ([`RoadAhead::at`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AtLane<'a> {
    /// Nothing: the controller drives.
    Free,
    /// In or within reach of a controlled junction.
    Junction,
    /// Within reach of the end of its lane: handed over unless its next route edge is one of
    /// these (the edges the lane leads to).
    LaneEndUnless(&'a FxHashSet<String>),
}

impl RoadAhead {
    /// The road ahead of these lanes (see [`RoadAhead`]).
    pub fn new(
        inside: impl IntoIterator<Item = String>,
        to_stop_line: impl IntoIterator<Item = (String, (f64, f64))>,
        lane_ends: impl IntoIterator<Item = (String, (f64, FxHashSet<String>))>,
    ) -> Self {
        RoadAhead {
            inside: inside.into_iter().collect(),
            to_stop_line: to_stop_line.into_iter().collect(),
            lane_ends: lane_ends.into_iter().collect(),
        }
    }

    /// Whether no lane is watched (then no vehicle is ever handed over by the road).
    pub fn is_empty(&self) -> bool {
        self.inside.is_empty() && self.to_stop_line.is_empty() && self.lane_ends.is_empty()
    }

    /// What the road says of a vehicle on `lane` at `pos_m` from its start, at `speed` with the
    /// deceleration `decel` (the reach of [`handover_reach`]): in a junction or within reach of
    /// its stop line, else within reach of a lane end, else free.
    pub fn at(&self, lane: &str, pos_m: f64, speed: f64, decel: f64, dt_s: f64) -> AtLane<'_> {
        if self.inside.contains(lane) {
            return AtLane::Junction;
        }
        let (line, end) = (self.to_stop_line.get(lane), self.lane_ends.get(lane));
        if line.is_none() && end.is_none() {
            return AtLane::Free;
        }
        let reach = handover_reach(speed, decel, dt_s);
        if let Some(&(length, beyond)) = line {
            if length - pos_m + beyond <= reach {
                return AtLane::Junction;
            }
        }
        match end {
            Some((length, edges)) if length - pos_m <= reach => AtLane::LaneEndUnless(edges),
            _ => AtLane::Free,
        }
    }
}

impl Mode {
    /// Every mode, by its code.
    pub const ALL: [Mode; 6] = [
        Mode::Free,
        Mode::Sensor,
        Mode::Cooperative,
        Mode::Junction,
        Mode::Stop,
        Mode::LaneEnd,
    ];

    /// `"free"`, `"sensor"`, `"cooperative"`, `"junction"`, `"stop"` or `"lane_end"`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Free => "free",
            Mode::Sensor => "sensor",
            Mode::Cooperative => "cooperative",
            Mode::Junction => "junction",
            Mode::Stop => "stop",
            Mode::LaneEnd => "lane_end",
        }
    }
}

/// Where the network conditions come from.
#[derive(Debug, Clone, PartialEq)]
pub enum TrafficConditions {
    /// From the traffic: n = connected vehicles within `comm_range_m`, λ = `beacon_rate_hz`.
    Traffic {
        /// Mean SNR, dB.
        snr_db: f64,
        /// Beacons per second each vehicle sends (the arrival rate λ).
        beacon_rate_hz: f64,
        /// Communication range, m, > 0.
        comm_range_m: f64,
    },
    /// A schedule or trace, the same for every platoon.
    Series(ConditionSeries),
}

/// The message delays: pools simulated on demand per distinct condition.
#[derive(Debug, Clone)]
pub struct TrafficDelays {
    /// The network whose Monte Carlo simulator draws the pools.
    pub profile: NetworkProfile,
    /// Delays per pool (packets for cellular, slots otherwise), ≥ 1.
    pub samples: usize,
    /// Cellular: the other stations always backlogged.
    pub saturated: bool,
    /// Seed of the k-th pool built: `seed + k`; of the draws: a child stream of `seed`.
    pub seed: u64,
}

/// What a traffic session is built from.
pub struct TrafficSetup {
    /// Step length, s, > 0.
    pub dt_s: f64,
    /// Leaders further than this are not followed (the head is left to the simulator), m, > 0.
    pub sensor_range_m: f64,
    /// The network conditions.
    pub conditions: TrafficConditions,
    /// The delays; `None`: every message is delivered at once.
    pub delays: Option<TrafficDelays>,
    /// The controller every platoon gets a fresh copy of ([`Controller::fresh`]).
    pub controller: Box<dyn Controller>,
    /// Whether to keep the per-vehicle, per-step record.
    pub record: bool,
}

/// The controlled vehicles' states this step (one entry per vehicle, any order).
#[derive(Debug, Clone, Copy)]
pub struct TrafficState<'a> {
    /// Stable keys, one per vehicle, distinct.
    pub keys: &'a [u64],
    /// Distance driven, m (SUMO's odometer).
    pub odometer_m: &'a [f64],
    /// Speeds, m/s.
    pub speeds: &'a [f64],
    /// Accelerations, m/s².
    pub accelerations: &'a [f64],
    /// Vehicle lengths, m.
    pub lengths: &'a [f64],
    /// Positions in the plane, m (for the communication range).
    pub x: &'a [f64],
    /// Positions in the plane, m.
    pub y: &'a [f64],
    /// Fuel consumption, mg/s (recorded only).
    pub fuel_mg_per_s: &'a [f64],
    /// Each vehicle's leader.
    pub leaders: &'a [Leader],
    /// Upper limits of the commanded speeds, m/s (`+∞`: none), one per vehicle, or empty for
    /// none at all: a vehicle's command is min(its controller's, its cap). The SUMO plugin caps
    /// the vehicle that opens a gap for a merging one. A cap only lowers a command; a vehicle
    /// left to the simulator stays so.
    pub speed_caps: &'a [f64],
    /// The road's speed limit for each vehicle, m/s (for SUMO its allowed speed: the lane's
    /// limit times the vehicle's speed factor; NaN or `+∞`: none), one per vehicle, or empty for
    /// none at all. A command above it is lowered to max(limit, v − b·dt), b the vehicle's
    /// entry of `decels_mps2`: a vehicle keeps to the road's limit as the simulator's own
    /// drivers do, and comes down to a lower one at its deceleration, never in one step.
    pub speed_limits: &'a [f64],
    /// Each vehicle's deceleration for coming down to a lower limit, m/s² (> 0; for SUMO its
    /// vType's decel), one per vehicle; empty when `speed_limits` is.
    pub decels_mps2: &'a [f64],
    /// Vehicles the simulator drives this step whatever their platoon (`Some(why)`), one entry
    /// per vehicle, or empty for none: for SUMO those approaching or inside a junction where
    /// they may have to stop or yield, whose rules (signals, right of way, foes inside the
    /// junction) only SUMO's own model keeps, those approaching or at a stop of their route,
    /// and those near the end of a lane that does not lead where they go. Their mode is [`Handover::mode`], they get no command (one in force is released)
    /// and stay members of their platoon: their followers keep following them by beacons and
    /// sensing.
    pub simulator_drives: &'a [Option<Handover>],
}

/// What one step commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrafficCommands<'a> {
    /// `(index, speed)`: speeds that differ from the command in force for that vehicle (or that
    /// it had none), m/s.
    pub set: &'a [(usize, f64)],
    /// Indices of vehicles in `set` that had no command in force (taken from the simulator:
    /// the caller switches its own safety checks off for them).
    pub taken: &'a [usize],
    /// Indices of vehicles that had a command in force and are now left to the simulator.
    pub release: &'a [usize],
    /// `(index, mode)` for vehicles whose mode differs from the previous step's (every vehicle
    /// at its first step).
    pub modes: &'a [(usize, Mode)],
    /// `(index, h)`: the headway h = D + 2·dt (s; D the delay bound its controller planned
    /// with) of commanded vehicles whose h moved by more than [`HEADWAY_REL_CHANGE`] from the
    /// one last reported (or that had none): the time gap of its safe distance
    /// S ≈ (D + 2·dt)·v + s0, for a simulator that judges gaps in front of the vehicle by a
    /// headway of its own (SUMO's lane change: the new follower's vType `tau`).
    pub headways: &'a [(usize, f64)],
}

/// Relative change of a vehicle's headway (D + 2·dt) below which it is not reported again.
pub const HEADWAY_REL_CHANGE: f64 = 0.05;

/// The per-step record: one row per controlled vehicle and step (columns of equal length).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrafficRecord {
    /// The step's time, s.
    pub time_s: Vec<f64>,
    /// The vehicle's key.
    pub key: Vec<u64>,
    /// Its platoon's id.
    pub platoon: Vec<u64>,
    /// Its position in the platoon (0: the head).
    pub index: Vec<u32>,
    /// The predecessor's key: the controlled predecessor or the sensed leader (`u64::MAX`: none).
    pub predecessor: Vec<u64>,
    /// The mode code ([`Mode`]).
    pub mode: Vec<u8>,
    /// The measurements (position: the odometer; gap and closing speed to the predecessor, NaN
    /// with none within range) and the decisions (NaN and false where free).
    pub vehicle: VehicleColumns,
    /// Conditions the platoon planned with: mean SNR, dB.
    pub snr_db: Vec<f64>,
    /// Packets/s per vehicle.
    pub arrival_rate: Vec<f64>,
    /// Vehicles sharing the channel.
    pub n_vehicles: Vec<u32>,
}

impl TrafficRecord {
    /// The rows of the last recorded step: the trailing rows that share the latest `time_s`
    /// (empty before the first step, or when nothing is recorded).
    pub fn last_step(&self) -> std::ops::Range<usize> {
        let n = self.time_s.len();
        match self.time_s.last() {
            None => 0..0,
            Some(&t) => {
                let start = self
                    .time_s
                    .iter()
                    .rposition(|&x| x != t)
                    .map_or(0, |i| i + 1);
                start..n
            }
        }
    }
}

/// A platoon kept from one step to the next.
struct Platoon {
    id: u64,
    /// Sensed leader key (or `u64::MAX`) then member keys: the chain its controller knows.
    chain: Vec<u64>,
    /// `None` for a lone free vehicle (nothing to control).
    controller: Option<Box<dyn Controller>>,
}

/// Platoons formed from the traffic (module docs).
pub struct TrafficSession {
    dt_s: f64,
    sensor_range_m: f64,
    conditions: TrafficConditions,
    delays: Option<TrafficDelays>,
    pools: FxHashMap<(i64, u64, usize), Vec<f64>>,
    draws: Rng,
    template: Box<dyn Controller>,
    keep_record: bool,
    record: TrafficRecord,
    /// Platoons by head key.
    platoons: FxHashMap<u64, Platoon>,
    next_id: u64,
    formations: u64,
    failures: u64,
    last_failure: Option<String>,
    last_time: Option<f64>,
    in_force: FxHashMap<u64, f64>,
    last_mode: FxHashMap<u64, Mode>,
    /// The headway last reported per vehicle.
    headway_sent: FxHashMap<u64, f64>,
    set: Vec<(usize, f64)>,
    taken: Vec<usize>,
    release: Vec<usize>,
    modes: Vec<(usize, Mode)>,
    headways: Vec<(usize, f64)>,
    scratch: Scratch,
}

/// A platoon's controller input, kept between platoons and steps (no allocation per platoon).
#[derive(Default)]
struct Scratch {
    positions: Vec<f64>,
    speeds: Vec<f64>,
    accelerations: Vec<f64>,
    lengths: Vec<f64>,
    beacons: Vec<f64>,
    urgent: Vec<f64>,
}

impl TrafficSession {
    /// A session (module docs).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a `dt_s`, `sensor_range_m` or `comm_range_m` that is not
    /// a finite number > 0, invalid traffic conditions (`snr_db`, `beacon_rate_hz`),
    /// `samples` = 0, or a controller that cannot be duplicated (`controller`).
    pub fn new(setup: TrafficSetup) -> Result<Self> {
        check::positive("dt_s", setup.dt_s)?;
        check::positive("sensor_range_m", setup.sensor_range_m)?;
        if let TrafficConditions::Traffic {
            snr_db,
            beacon_rate_hz,
            comm_range_m,
        } = setup.conditions
        {
            check::finite("snr_db", snr_db)?;
            check::positive("beacon_rate_hz", beacon_rate_hz)?;
            check::positive("comm_range_m", comm_range_m)?;
        }
        if let Some(d) = &setup.delays {
            check::at_least("delay_samples", d.samples, 1)?;
        }
        if setup.controller.fresh(0).is_none() {
            return Err(Error::invalid(
                "controller",
                "a controller without fresh()",
                "a controller that can be duplicated for every platoon (IDC, SCDC, VCDC)",
            ));
        }
        let seed = setup.delays.as_ref().map_or(0, |d| d.seed);
        Ok(TrafficSession {
            dt_s: setup.dt_s,
            sensor_range_m: setup.sensor_range_m,
            conditions: setup.conditions,
            delays: setup.delays,
            pools: FxHashMap::default(),
            draws: rng(child_seed(seed, DRAW_STREAM)),
            template: setup.controller,
            keep_record: setup.record,
            record: TrafficRecord::default(),
            platoons: FxHashMap::default(),
            next_id: 0,
            formations: 0,
            failures: 0,
            last_failure: None,
            last_time: None,
            in_force: FxHashMap::default(),
            last_mode: FxHashMap::default(),
            headway_sent: FxHashMap::default(),
            set: Vec::new(),
            taken: Vec::new(),
            release: Vec::new(),
            modes: Vec::new(),
            headways: Vec::new(),
            scratch: Scratch::default(),
        })
    }

    /// Platoon formations so far (a new platoon, or a changed chain).
    pub fn formations(&self) -> u64 {
        self.formations
    }

    /// Platoon steps that could not be controlled (handed back to the simulator), and the
    /// last reason.
    pub fn failures(&self) -> (u64, Option<&str>) {
        (self.failures, self.last_failure.as_deref())
    }

    /// Platoons in force after the last step.
    pub fn platoons(&self) -> usize {
        self.platoons.len()
    }

    /// Distinct delay pools built so far.
    pub fn delay_pools(&self) -> usize {
        self.pools.len()
    }

    /// The record so far.
    pub fn record(&self) -> &TrafficRecord {
        &self.record
    }

    /// Forgets the command in force and mode of vehicle `key` (it left the simulation).
    pub fn forget(&mut self, key: u64) {
        self.in_force.remove(&key);
        self.last_mode.remove(&key);
        self.headway_sent.remove(&key);
    }

    /// One step at simulation time `time_s` (module docs).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for arrays of different lengths (naming the first), repeated
    /// keys, a controlled leader index out of range, a non-finite `time_s` or one before the
    /// previous step's; the delay simulator's errors. A vehicle whose state is not finite (or
    /// has a negative speed, a non-positive length) is left to the simulator this step, and a
    /// platoon whose controller fails (an overloaded channel has no bound) too, counted in
    /// [`TrafficSession::failures`]; neither is an error.
    pub fn step(&mut self, time_s: f64, state: &TrafficState<'_>) -> Result<TrafficCommands<'_>> {
        let n = state.keys.len();
        check_lengths(
            &[
                ("odometer_m", state.odometer_m.len()),
                ("speeds", state.speeds.len()),
                ("accelerations", state.accelerations.len()),
                ("lengths", state.lengths.len()),
                ("x", state.x.len()),
                ("y", state.y.len()),
                ("fuel_mg_per_s", state.fuel_mg_per_s.len()),
                ("leaders", state.leaders.len()),
            ],
            n,
            "one entry per controlled vehicle, like keys",
        )?;
        if !state.speed_caps.is_empty() {
            check_lengths(
                &[("speed_caps", state.speed_caps.len())],
                n,
                "one entry per controlled vehicle, like keys, or none",
            )?;
        }
        if !state.simulator_drives.is_empty() {
            check_lengths(
                &[("simulator_drives", state.simulator_drives.len())],
                n,
                "one entry per controlled vehicle, like keys, or none",
            )?;
        }
        if !state.speed_limits.is_empty() {
            check_lengths(
                &[
                    ("speed_limits", state.speed_limits.len()),
                    ("decels_mps2", state.decels_mps2.len()),
                ],
                n,
                "one entry per controlled vehicle, like keys, or none",
            )?;
            for &b in state.decels_mps2 {
                check::positive("decels_mps2", b)?;
            }
        }
        check::finite("time_s", time_s)?;
        if let Some(t) = self.last_time {
            if time_s < t - TIME_TOLERANCE_S {
                return Err(Error::invalid(
                    "time_s",
                    time_s,
                    format!("a time >= {t}, the previous step's"),
                ));
            }
        }
        let mut seen = FxHashMap::with_capacity_and_hasher(n, Default::default());
        for (i, &k) in state.keys.iter().enumerate() {
            if seen.insert(k, i).is_some() {
                return Err(Error::invalid("keys", k, "distinct keys, one per vehicle"));
            }
        }
        let valid: Vec<bool> = (0..n)
            .map(|i| {
                state.odometer_m[i].is_finite()
                    && state.speeds[i].is_finite()
                    && state.speeds[i] >= 0.0
                    && state.accelerations[i].is_finite()
                    && state.lengths[i].is_finite()
                    && state.lengths[i] > 0.0
                    && state.x[i].is_finite()
                    && state.y[i].is_finite()
            })
            .collect();

        // Links: each controlled leader keeps its closest follower.
        let range = self.sensor_range_m;
        let mut follower: Vec<Option<(usize, f64)>> = vec![None; n];
        for i in (0..n).filter(|&i| valid[i]) {
            if let Leader::Controlled { index: j, gap_m } = state.leaders[i] {
                if j >= n {
                    return Err(Error::invalid(
                        "leaders",
                        format!("leader index {j}"),
                        format!("an index < {n}, the number of vehicles"),
                    ));
                }
                if j == i || !valid[j] || !gap_m.is_finite() || gap_m > range {
                    continue;
                }
                match follower[j] {
                    Some((_, g)) if g <= gap_m => {}
                    _ => follower[j] = Some((i, gap_m)),
                }
            }
        }
        let mut linked = vec![false; n];
        for (i, _) in follower.iter().flatten() {
            linked[*i] = true;
        }
        // Chains from every head; what remains are cycles, broken at their largest gap.
        let mut placed = vec![false; n];
        let mut chains: Vec<Vec<usize>> = Vec::new();
        let walk = |head: usize, placed: &mut Vec<bool>, follower: &[Option<(usize, f64)>]| {
            let mut chain = vec![head];
            placed[head] = true;
            let mut at = head;
            while let Some((f, _)) = follower[at] {
                if placed[f] {
                    break;
                }
                placed[f] = true;
                chain.push(f);
                at = f;
            }
            chain
        };
        for i in (0..n).filter(|&i| valid[i] && !linked[i]) {
            chains.push(walk(i, &mut placed, &follower));
        }
        for i in 0..n {
            if !valid[i] || placed[i] {
                continue;
            }
            // i lies on a cycle: find the member with the largest gap to its leader.
            let mut best = (i, f64::NEG_INFINITY);
            let mut at = i;
            loop {
                if let Leader::Controlled { gap_m, .. } = state.leaders[at] {
                    if gap_m > best.1 {
                        best = (at, gap_m);
                    }
                }
                match follower[at] {
                    Some((f, _)) if f != i => at = f,
                    _ => break,
                }
            }
            linked[best.0] = false;
            chains.push(walk(best.0, &mut placed, &follower));
        }

        // Conditions per vehicle (traffic) or for everyone (series).
        let neighbours = match &self.conditions {
            TrafficConditions::Traffic { comm_range_m, .. } => {
                neighbour_counts(state.x, state.y, &valid, *comm_range_m)
            }
            TrafficConditions::Series(_) => Vec::new(),
        };

        self.set.clear();
        self.taken.clear();
        self.release.clear();
        self.modes.clear();
        self.headways.clear();
        let mut platoons = FxHashMap::with_capacity_and_hasher(chains.len(), Default::default());
        for chain in chains {
            let head = chain[0];
            let head_key = state.keys[head];
            let sensed = match state.leaders[head] {
                Leader::Sensed {
                    key,
                    gap_m,
                    speed_mps,
                } if gap_m.is_finite() && gap_m <= range => Some((key, gap_m, speed_mps.max(0.0))),
                Leader::Controlled { index, gap_m }
                    if valid[index] && gap_m.is_finite() && gap_m <= range =>
                {
                    // A controlled leader that keeps a closer follower, or a broken cycle.
                    Some((state.keys[index], gap_m, state.speeds[index]))
                }
                _ => None,
            };
            let mut chain_keys = Vec::with_capacity(chain.len() + 1);
            chain_keys.push(sensed.map_or(u64::MAX, |s| s.0));
            chain_keys.extend(chain.iter().map(|&i| state.keys[i]));
            let (id, controller) = match self.platoons.remove(&head_key) {
                Some(p) if p.chain == chain_keys => (p.id, p.controller),
                Some(p) => (p.id, None),
                None => {
                    self.next_id += 1;
                    (self.next_id - 1, None)
                }
            };
            let conditions = self.platoon_conditions(time_s, &chain, &neighbours)?;
            let head_mode = if sensed.is_some() {
                Mode::Sensor
            } else {
                Mode::Free
            };
            let mut kept = None;
            let mut failed = false;
            let decision_and_offset = if sensed.is_none() && chain.len() == 1 {
                None
            } else {
                let mut controller = match controller {
                    Some(c) => c,
                    None => {
                        self.formations += 1;
                        self.template.fresh(id).ok_or_else(|| Error::Numerical {
                            routine: "TrafficSession::step",
                            detail: "the controller could not be duplicated".into(),
                        })?
                    }
                };
                let offset = usize::from(sensed.is_some());
                let m = chain.len() + offset;
                let mut sc = std::mem::take(&mut self.scratch);
                let Scratch {
                    positions,
                    speeds,
                    accelerations,
                    lengths,
                    beacons,
                    urgent,
                } = &mut sc;
                for v in [
                    &mut *positions,
                    &mut *speeds,
                    &mut *accelerations,
                    &mut *lengths,
                ] {
                    v.clear();
                }
                let anchor = state.odometer_m[head];
                if let Some((_, gap, v)) = sensed {
                    positions.push(anchor + gap + SENSED_LENGTH_M);
                    speeds.push(v);
                    accelerations.push(0.0);
                    lengths.push(SENSED_LENGTH_M);
                }
                let mut x = anchor;
                for (k, &i) in chain.iter().enumerate() {
                    if k > 0 {
                        let gap = follower[chain[k - 1]].map_or(0.0, |(_, g)| g);
                        x -= state.lengths[chain[k - 1]] + gap;
                    }
                    positions.push(x);
                    speeds.push(state.speeds[i]);
                    accelerations.push(state.accelerations[i]);
                    lengths.push(state.lengths[i]);
                }
                beacons.clear();
                beacons.resize(m, 0.0);
                urgent.clear();
                urgent.resize(m, 0.0);
                if self.delays.is_some() {
                    self.draw_delays(&conditions, &mut beacons[offset..], &mut urgent[offset..])?;
                }
                let input = StepInput {
                    positions,
                    speeds,
                    accelerations,
                    lengths,
                    time_s,
                    dt_s: self.dt_s,
                    conditions,
                    beacon_delays_s: beacons,
                    emergency: &[],
                    emergency_delays_s: urgent,
                    // Emergencies in traffic platoons go follower to follower (the closed
                    // runner's broadcast and relay need a routing per network kind here too).
                    emergency_routing: EmergencyRouting::Follower,
                    emergency_receive_delays_s: &[],
                };
                let outcome = controller.step(&input);
                self.scratch = sc;
                match outcome {
                    Ok(decision)
                        if decision.speed.len() == m && decision.guard_active.len() == m =>
                    {
                        kept = Some(controller);
                        Some((decision, offset))
                    }
                    outcome => {
                        // The platoon cannot be controlled this step (an overloaded channel
                        // has no delay bound; a malformed decision): it is handed back to the
                        // simulator, counted, and formed anew at the next step.
                        self.failures += 1;
                        self.last_failure = Some(match outcome {
                            Err(e) => e.to_string(),
                            Ok(d) => format!(
                                "the controller's decision has {} entries for {m} vehicles",
                                d.speed.len()
                            ),
                        });
                        failed = true;
                        None
                    }
                }
            };
            // A lone free vehicle has nothing to control; the id stays with its head.
            platoons.insert(
                head_key,
                Platoon {
                    id,
                    chain: chain_keys,
                    controller: kept,
                },
            );
            for (k, &i) in chain.iter().enumerate() {
                let mode = if let Some(Some(why)) = state.simulator_drives.get(i) {
                    why.mode()
                } else if failed {
                    Mode::Free
                } else if k == 0 {
                    head_mode
                } else {
                    Mode::Cooperative
                };
                let entry = decision_and_offset.as_ref().map(|(d, off)| (d, k + off));
                let command = match (&entry, mode) {
                    (Some((d, e)), Mode::Sensor | Mode::Cooperative) => {
                        let mut cap = state.speed_caps.get(i).copied().unwrap_or(f64::INFINITY);
                        // The road's limit, reached at the vehicle's deceleration (NaN: none).
                        if let Some(&limit) = state.speed_limits.get(i) {
                            if limit >= 0.0 {
                                let floor = state.speeds[i] - state.decels_mps2[i] * self.dt_s;
                                // f64::min: a NaN cap gives way to the limit.
                                cap = cap.min(limit.max(floor));
                            }
                        }
                        // NaN-safe: a NaN cap is no cap.
                        Some(if cap < d.speed[*e] {
                            cap.max(0.0)
                        } else {
                            d.speed[*e]
                        })
                    }
                    _ => None,
                };
                let key = state.keys[i];
                match command {
                    Some(v) => {
                        let held = self.in_force.insert(key, v);
                        if held.map(f64::to_bits) != Some(v.to_bits()) {
                            self.set.push((i, v));
                        }
                        if held.is_none() {
                            self.taken.push(i);
                        }
                        if let Some((d, e)) = &entry {
                            let h = d.delay_bound[*e] + 2.0 * self.dt_s;
                            let moved = self.headway_sent.get(&key).is_none_or(|&old| {
                                (h - old).abs() > HEADWAY_REL_CHANGE * old.abs()
                            });
                            if h.is_finite() && h >= 0.0 && moved {
                                self.headway_sent.insert(key, h);
                                self.headways.push((i, h));
                            }
                        }
                    }
                    None => {
                        if self.in_force.remove(&key).is_some() {
                            self.release.push(i);
                        }
                        self.headway_sent.remove(&key);
                    }
                }
                if self.last_mode.insert(key, mode) != Some(mode) {
                    self.modes.push((i, mode));
                }
                if self.keep_record {
                    let (pred, gap, closing) = match (k, sensed) {
                        (0, Some((sk, g, v))) => (sk, g, state.speeds[i] - v),
                        (0, None) => (u64::MAX, f64::NAN, f64::NAN),
                        _ => {
                            let p = chain[k - 1];
                            let g = follower[p].map_or(f64::NAN, |(_, g)| g);
                            (state.keys[p], g, state.speeds[i] - state.speeds[p])
                        }
                    };
                    let nan = f64::NAN;
                    let (s, d, e, g) = match &entry {
                        Some((dec, e)) if command.is_some() => (
                            dec.safe_distance[*e],
                            dec.delay_bound[*e],
                            dec.emergency_braking[*e],
                            dec.guard_active[*e],
                        ),
                        _ => (nan, nan, false, false),
                    };
                    let r = &mut self.record;
                    r.time_s.push(time_s);
                    r.key.push(key);
                    r.platoon.push(id);
                    r.index.push(k as u32);
                    r.predecessor.push(pred);
                    r.mode.push(mode as u8);
                    let c = &mut r.vehicle;
                    c.position_m.push(state.odometer_m[i]);
                    c.speed_mps.push(state.speeds[i]);
                    c.acceleration.push(state.accelerations[i]);
                    c.fuel_mg_per_s.push(state.fuel_mg_per_s[i]);
                    c.gap.push(gap);
                    c.closing_speed_mps.push(closing);
                    c.safe_distance.push(s);
                    c.delay_bound_s.push(d);
                    c.commanded_speed_mps.push(command.unwrap_or(nan));
                    c.emergency_braking.push(e);
                    c.guard_active.push(g);
                    r.snr_db.push(conditions.snr_db);
                    r.arrival_rate.push(conditions.arrival_rate);
                    r.n_vehicles.push(conditions.n_vehicles as u32);
                }
            }
        }
        // Invalid vehicles are left to the simulator.
        for i in (0..n).filter(|&i| !valid[i]) {
            if self.in_force.remove(&state.keys[i]).is_some() {
                self.release.push(i);
            }
            self.headway_sent.remove(&state.keys[i]);
            if self.last_mode.insert(state.keys[i], Mode::Free) != Some(Mode::Free) {
                self.modes.push((i, Mode::Free));
            }
        }
        self.platoons = platoons;
        self.last_time = Some(time_s);
        Ok(TrafficCommands {
            set: &self.set,
            taken: &self.taken,
            release: &self.release,
            modes: &self.modes,
            headways: &self.headways,
        })
    }

    /// The conditions platoon `chain` plans with at `time_s`.
    fn platoon_conditions(
        &self,
        time_s: f64,
        chain: &[usize],
        neighbours: &[usize],
    ) -> Result<Conditions> {
        match &self.conditions {
            TrafficConditions::Traffic {
                snr_db,
                beacon_rate_hz,
                ..
            } => {
                let n = chain.iter().map(|&i| neighbours[i]).max().unwrap_or(1);
                Conditions::new(*snr_db, *beacon_rate_hz, n.max(2))
            }
            TrafficConditions::Series(series) => Ok(series.conditions(series.piece_at(time_s))),
        }
    }

    /// Fills `beacons`, then `urgent`, with delays drawn from the pool of `c` (built on first
    /// use).
    fn draw_delays(
        &mut self,
        c: &Conditions,
        beacons: &mut [f64],
        urgent: &mut [f64],
    ) -> Result<()> {
        let Some(delays) = &self.delays else {
            return Ok(());
        };
        let key = (
            (c.snr_db * 10.0).round() as i64,
            c.arrival_rate.to_bits(),
            c.n_vehicles,
        );
        if !self.pools.contains_key(&key) {
            let seed = delays.seed.wrapping_add(self.pools.len() as u64);
            let pool = simulate_pool(delays, c, seed)?;
            if pool.is_empty() {
                return Err(Error::Numerical {
                    routine: "TrafficSession::step",
                    detail: format!("the delay simulator returned no delay for {c:?}"),
                });
            }
            self.pools.insert(key, pool);
        }
        let pool = &self.pools[&key];
        for d in beacons.iter_mut().chain(urgent.iter_mut()) {
            *d = pool[self.draws.random_range(0..pool.len())];
        }
        Ok(())
    }
}

/// `samples` delays of `delays.profile` under `c` from its Monte Carlo simulator.
fn simulate_pool(delays: &TrafficDelays, c: &Conditions, seed: u64) -> Result<Vec<f64>> {
    Ok(match delays.profile.build(c)? {
        NetworkModel::Cellular(m) => {
            montecarlo::cellular::simulate(m.params(), delays.samples, seed, delays.saturated)?
                .delays_s
        }
        NetworkModel::MmWave(m) => montecarlo::mmwave::simulate(&m, delays.samples as u64, seed)?,
        NetworkModel::Hybrid(m) => montecarlo::hybrid::simulate(&m, delays.samples as u64, seed)?,
    })
}

/// For each valid vehicle, the valid vehicles within `range` of it in the plane, itself
/// included (a grid of `range`-sized cells: each vehicle looks at its 3 × 3 neighbourhood,
/// gathered once per occupied cell rather than looked up per vehicle).
fn neighbour_counts(x: &[f64], y: &[f64], valid: &[bool], range: f64) -> Vec<usize> {
    let cell = |v: f64| (v / range).floor() as i64;
    let mut grid: FxHashMap<(i64, i64), Vec<usize>> = FxHashMap::default();
    for i in (0..x.len()).filter(|&i| valid[i]) {
        grid.entry((cell(x[i]), cell(y[i]))).or_default().push(i);
    }
    let r2 = range * range;
    let mut counts = vec![0; x.len()];
    let mut around: Vec<&[usize]> = Vec::with_capacity(9);
    for (&(cx, cy), members) in &grid {
        around.clear();
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(m) = grid.get(&(cx + dx, cy + dy)) {
                    around.push(m);
                }
            }
        }
        for &i in members {
            counts[i] = around
                .iter()
                .flat_map(|m| m.iter())
                .filter(|&&j| {
                    let (ex, ey) = (x[j] - x[i], y[j] - y[i]);
                    ex * ex + ey * ey <= r2
                })
                .count();
        }
    }
    counts
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use std::collections::HashMap;

    use super::*;
    use crate::control::{FixedBound, Idc, IdcParams, NoForecast};

    #[test]
    fn the_road_ahead_hands_over_within_reach_of_a_stop_line_or_a_lane_end() {
        let edges: FxHashSet<String> = ["right".to_string()].into_iter().collect();
        let road = RoadAhead::new(
            [":j_0".to_string()],
            [("in_0".to_string(), (100.0, 5.0))],
            [("drop_0".to_string(), (300.0, edges))],
        );
        assert!(!road.is_empty() && RoadAhead::default().is_empty());
        let (b, dt) = (4.5, 0.1);
        // 20 m/s: reach = 400/9 + 4 + 10 ≈ 58.4 m.
        let reach = handover_reach(20.0, b, dt);
        assert!((reach - (400.0 / 9.0 + 14.0)).abs() < 1e-12);
        assert_eq!(road.at(":j_0", 0.0, 0.0, b, dt), AtLane::Junction);
        assert_eq!(road.at("other", 0.0, 20.0, b, dt), AtLane::Free);
        // The stop line is 105 − pos ahead: handed over once that is within reach.
        assert_eq!(
            road.at("in_0", 105.0 - reach - 0.1, 20.0, b, dt),
            AtLane::Free
        );
        assert_eq!(
            road.at("in_0", 105.0 - reach + 0.1, 20.0, b, dt),
            AtLane::Junction
        );
        // A lane end 300 − pos ahead: handed over unless the route goes where the lane leads.
        assert_eq!(
            road.at("drop_0", 300.0 - reach - 0.1, 20.0, b, dt),
            AtLane::Free
        );
        match road.at("drop_0", 300.0 - reach + 0.1, 20.0, b, dt) {
            AtLane::LaneEndUnless(e) => assert!(e.contains("right") && e.len() == 1),
            other => panic!("expected a lane end, got {other:?}"),
        }
    }

    #[test]
    fn last_step_is_the_rows_of_the_latest_time() {
        let mut r = TrafficRecord::default();
        assert_eq!(r.last_step(), 0..0);
        r.time_s = vec![0.0, 0.0, 0.1, 0.1, 0.1];
        assert_eq!(r.last_step(), 2..5);
        r.time_s = vec![0.2];
        assert_eq!(r.last_step(), 0..1);
    }

    fn idc() -> Box<dyn Controller> {
        let bound = Arc::new(FixedBound::new(0.05).unwrap());
        Box::new(Idc::new(IdcParams::default(), bound, Box::new(NoForecast)).unwrap())
    }

    fn session(conditions: TrafficConditions) -> TrafficSession {
        TrafficSession::new(TrafficSetup {
            dt_s: 0.1,
            sensor_range_m: 150.0,
            conditions,
            delays: None,
            controller: idc(),
            record: true,
        })
        .unwrap()
    }

    fn traffic() -> TrafficConditions {
        TrafficConditions::Traffic {
            snr_db: 20.0,
            beacon_rate_hz: 10.0,
            comm_range_m: 300.0,
        }
    }

    /// Vehicles on one lane along x, keys 10, 11, …; `leaders` as given.
    struct World {
        keys: Vec<u64>,
        odo: Vec<f64>,
        v: Vec<f64>,
        a: Vec<f64>,
        len: Vec<f64>,
        x: Vec<f64>,
        y: Vec<f64>,
        fuel: Vec<f64>,
        leaders: Vec<Leader>,
        caps: Vec<f64>,
        limits: Vec<f64>,
        decels: Vec<f64>,
        junction: Vec<Option<Handover>>,
    }

    impl World {
        fn new(x: &[f64], leaders: Vec<Leader>) -> World {
            let n = x.len();
            World {
                keys: (10..10 + n as u64).collect(),
                odo: x.to_vec(),
                v: vec![20.0; n],
                a: vec![0.0; n],
                len: vec![5.0; n],
                x: x.to_vec(),
                y: vec![0.0; n],
                fuel: vec![1.0; n],
                leaders,
                caps: Vec::new(),
                limits: Vec::new(),
                decels: Vec::new(),
                junction: Vec::new(),
            }
        }
        fn state(&self) -> TrafficState<'_> {
            TrafficState {
                keys: &self.keys,
                odometer_m: &self.odo,
                speeds: &self.v,
                accelerations: &self.a,
                lengths: &self.len,
                x: &self.x,
                y: &self.y,
                fuel_mg_per_s: &self.fuel,
                leaders: &self.leaders,
                speed_caps: &self.caps,
                speed_limits: &self.limits,
                decels_mps2: &self.decels,
                simulator_drives: &self.junction,
            }
        }
    }

    fn ctl(index: usize, gap_m: f64) -> Leader {
        Leader::Controlled { index, gap_m }
    }

    /// (mode, platoon, predecessor) of each vehicle in the last recorded step.
    fn last_rows(s: &TrafficSession, n: usize) -> HashMap<u64, (u8, u64, u64)> {
        let r = s.record();
        let from = r.key.len() - n;
        (from..r.key.len())
            .map(|k| (r.key[k], (r.mode[k], r.platoon[k], r.predecessor[k])))
            .collect()
    }

    #[test]
    fn a_chain_behind_a_human_is_one_platoon_with_a_sensor_head() {
        let mut s = session(traffic());
        // 0 ahead, 1 behind 0, 2 behind 1; 0 behind a human (key 99) 40 m ahead.
        let w = World::new(
            &[100.0, 75.0, 50.0],
            vec![
                Leader::Sensed {
                    key: 99,
                    gap_m: 40.0,
                    speed_mps: 20.0,
                },
                ctl(0, 20.0),
                ctl(1, 20.0),
            ],
        );
        let c = s.step(0.0, &w.state()).unwrap();
        let mut set: Vec<usize> = c.set.iter().map(|&(i, _)| i).collect();
        set.sort_unstable();
        assert_eq!(set, vec![0, 1, 2]);
        let mut taken = c.taken.to_vec();
        taken.sort_unstable();
        assert_eq!(taken, set);
        assert!(c.release.is_empty());
        let rows = last_rows(&s, 3);
        assert_eq!(rows[&10], (Mode::Sensor as u8, 0, 99));
        assert_eq!(rows[&11], (Mode::Cooperative as u8, 0, 10));
        assert_eq!(rows[&12], (Mode::Cooperative as u8, 0, 11));
        assert_eq!((s.platoons(), s.formations()), (1, 1));
        // The controller's gap is the simulator's gap.
        let r = s.record();
        assert_eq!(&r.vehicle.gap[..3], &[40.0, 20.0, 20.0]);
        // Same chain next step: same controller, no formation, nothing changed to resend.
        let c = s.step(0.1, &w.state()).unwrap();
        assert!(c.modes.is_empty() && c.taken.is_empty());
        assert_eq!(s.formations(), 1);
    }

    #[test]
    fn a_free_head_is_left_to_the_simulator_and_a_split_gets_a_new_id() {
        let mut s = session(traffic());
        let mut w = World::new(
            &[100.0, 75.0, 50.0],
            vec![Leader::None, ctl(0, 20.0), ctl(1, 20.0)],
        );
        let c = s.step(0.0, &w.state()).unwrap();
        let set: Vec<usize> = c.set.iter().map(|&(i, _)| i).collect();
        assert!(!set.contains(&0) && set.contains(&1) && set.contains(&2));
        assert_eq!(last_rows(&s, 3)[&10], (Mode::Free as u8, 0, u64::MAX));
        // Vehicle 2 now sees 1 beyond the range: it heads its own platoon, left to SUMO (it was
        // commanded, so it is released).
        w.leaders[2] = ctl(1, 200.0);
        let c = s.step(0.1, &w.state()).unwrap();
        assert_eq!(c.release, &[2]);
        let rows = last_rows(&s, 3);
        assert_eq!(rows[&10].1, 0);
        assert_eq!(rows[&11].1, 0);
        assert_eq!(rows[&12], (Mode::Free as u8, 1, u64::MAX));
        // A merge: 2 follows 1 again and joins platoon 0; its own id ends.
        w.leaders[2] = ctl(1, 20.0);
        let c = s.step(0.2, &w.state()).unwrap();
        // Taken from the simulator again.
        assert_eq!(c.taken, &[2]);
        assert_eq!(last_rows(&s, 3)[&12], (Mode::Cooperative as u8, 0, 11));
        assert_eq!(s.platoons(), 1);
    }

    #[test]
    fn two_followers_of_one_leader_and_a_ring_are_resolved() {
        let mut s = session(traffic());
        // 1 and 2 both report 0 as leader (two lanes merging): the closer one links.
        let w = World::new(
            &[100.0, 80.0, 70.0],
            vec![Leader::None, ctl(0, 15.0), ctl(0, 9.0)],
        );
        s.step(0.0, &w.state()).unwrap();
        let rows = last_rows(&s, 3);
        assert_eq!(rows[&12].0, Mode::Cooperative as u8);
        assert_eq!(rows[&11], (Mode::Sensor as u8, rows[&11].1, 10));
        assert_ne!(rows[&11].1, rows[&12].1);
        // A ring: 0 ← 1 ← 2 ← 0; broken at the largest gap (2 → 0's link, 30 m).
        let mut s = session(traffic());
        let w = World::new(
            &[100.0, 80.0, 60.0],
            vec![ctl(2, 30.0), ctl(0, 15.0), ctl(1, 15.0)],
        );
        s.step(0.0, &w.state()).unwrap();
        let rows = last_rows(&s, 3);
        assert_eq!(rows[&10], (Mode::Sensor as u8, 0, 12));
        assert_eq!(rows[&11].0, Mode::Cooperative as u8);
        assert_eq!(rows[&12].0, Mode::Cooperative as u8);
        assert_eq!(s.platoons(), 1);
    }

    /// A human driver 30 m ahead at 20 m/s.
    fn human_ahead() -> Leader {
        Leader::Sensed {
            key: 99,
            gap_m: 30.0,
            speed_mps: 20.0,
        }
    }

    #[test]
    fn a_speed_cap_only_lowers_a_command() {
        // A sensor head behind a human and its cooperative follower.
        let human = human_ahead();
        let w = World::new(&[100.0, 75.0], vec![human, ctl(0, 20.0)]);
        let free_run: Vec<(usize, f64)> = {
            let mut s = session(traffic());
            s.step(0.0, &w.state()).unwrap().set.to_vec()
        };
        assert_eq!(free_run.len(), 2);
        let mut s = session(traffic());
        let mut capped = w;
        // The follower capped at 5 m/s (below its command), the head above its command.
        capped.caps = vec![1e3, 5.0];
        let c = s.step(0.0, &capped.state()).unwrap();
        let set: FxHashMap<usize, f64> = c.set.iter().copied().collect();
        assert_eq!(set[&0], free_run.iter().find(|p| p.0 == 0).unwrap().1);
        assert_eq!(set[&1], 5.0);
        assert!(free_run.iter().find(|p| p.0 == 1).unwrap().1 > 5.0);
        // The record carries the command sent.
        assert_eq!(*s.record().vehicle.commanded_speed_mps.last().unwrap(), 5.0);
        // One cap per vehicle or none.
        capped.caps = vec![5.0];
        let e = s.step(0.1, &capped.state()).unwrap_err();
        assert!(e.to_string().contains("speed_caps"), "{e}");
    }

    #[test]
    fn a_command_keeps_to_the_road_limit_and_comes_down_to_it_at_the_deceleration() {
        // A sensor head behind a human far ahead and its follower, both at 20 m/s: without a
        // limit both are commanded faster (the head closes on the human 60 m ahead).
        let far = Leader::Sensed {
            key: 99,
            gap_m: 60.0,
            speed_mps: 30.0,
        };
        let w = World::new(&[100.0, 80.0], vec![far, ctl(0, 15.0)]);
        // The commands of a fresh session's first step.
        let first_step = |w: &World| -> FxHashMap<usize, f64> {
            let mut s = session(traffic());
            s.step(0.0, &w.state())
                .unwrap()
                .set
                .iter()
                .copied()
                .collect()
        };
        let free = first_step(&w);
        assert!(free[&0] > 20.0 && free[&1] > 20.0, "{free:?}");
        // Limit 20.05 m/s on the head (just above its speed, below its command), none (NaN) on
        // the follower: the head is held at the limit, the follower is not.
        let mut limited = w;
        limited.limits = vec![20.05, f64::NAN];
        limited.decels = vec![2.0, 2.0];
        let set = first_step(&limited);
        assert_eq!(set[&0], 20.05);
        assert_eq!(set[&1], free[&1]);
        // A limit far below the speed (a slower lane entered): one step of the deceleration,
        // 20 − 2·0.1 m/s, not the limit at once; a cap below that still wins.
        limited.limits = vec![10.0, 10.0];
        limited.caps = vec![f64::INFINITY, 15.0];
        let set = first_step(&limited);
        assert!((set[&0] - 19.8).abs() < 1e-12, "{set:?}");
        assert_eq!(set[&1], 15.0);
        // One limit and one deceleration per vehicle or none; decelerations positive.
        let mut s = session(traffic());
        limited.decels = vec![2.0];
        let e = s.step(0.1, &limited.state()).unwrap_err();
        assert!(e.to_string().contains("decels_mps2"), "{e}");
        limited.decels = vec![2.0, 0.0];
        let e = s.step(0.1, &limited.state()).unwrap_err();
        assert!(e.to_string().contains("decels_mps2"), "{e}");
    }

    #[test]
    fn a_vehicle_at_a_junction_is_left_to_the_simulator_and_stays_in_its_platoon() {
        // A sensor head and two followers, all commanded at the first step.
        let human = human_ahead();
        let mut w = World::new(
            &[100.0, 75.0, 50.0],
            vec![human, ctl(0, 20.0), ctl(1, 20.0)],
        );
        let mut s = session(traffic());
        let c = s.step(0.0, &w.state()).unwrap();
        assert_eq!(c.set.len(), 3);
        assert!(c.release.is_empty());
        // The middle one reaches a junction where it may have to stop: released, mode junction;
        // the head and the last one stay commanded, the last one still in the same platoon
        // behind it (cooperative, its predecessor the middle one).
        w.junction = vec![None, Some(Handover::Junction), None];
        let c = s.step(0.1, &w.state()).unwrap();
        assert_eq!(c.release, &[1]);
        assert!(c.set.iter().all(|&(i, _)| i != 1), "{:?}", c.set);
        assert!(c.modes.contains(&(1, Mode::Junction)), "{:?}", c.modes);
        let rows = last_rows(&s, 3);
        assert_eq!(rows[&11].0, Mode::Junction as u8);
        assert_eq!(rows[&12], (Mode::Cooperative as u8, rows[&10].1, 11));
        assert_eq!(rows[&11].1, rows[&10].1);
        let rec = s.record();
        let last = rec.key.iter().rposition(|&k| k == 11).unwrap();
        assert!(rec.vehicle.commanded_speed_mps[last].is_nan());
        // Past the junction: taken again (a new command, reported as taken).
        w.junction = Vec::new();
        let c = s.step(0.2, &w.state()).unwrap();
        assert!(c.taken.contains(&1), "{:?}", c.taken);
        assert!(c.modes.contains(&(1, Mode::Cooperative)), "{:?}", c.modes);
        // The head reaches a stop of its route: released, mode stop; its follower still
        // cooperative behind it.
        w.junction = vec![Some(Handover::Stop), None, None];
        let c = s.step(0.25, &w.state()).unwrap();
        assert_eq!(c.release, &[0]);
        let rows = last_rows(&s, 3);
        assert_eq!(rows[&10].0, Mode::Stop as u8);
        assert_eq!(rows[&11].0, Mode::Cooperative as u8);
        // Reasons by their modes' names.
        for h in Handover::ALL {
            assert_eq!(Handover::from_name(h.mode().name()).unwrap(), h);
        }
        assert!(Handover::from_name("free").is_err());
        // One entry per vehicle or none.
        w.junction = vec![Some(Handover::Stop)];
        let e = s.step(0.3, &w.state()).unwrap_err();
        assert!(e.to_string().contains("simulator_drives"), "{e}");
    }

    #[test]
    fn headways_are_reported_once_and_again_after_a_change() {
        let human = human_ahead();
        let w = World::new(&[100.0, 75.0], vec![human, ctl(0, 20.0)]);
        let mut s = session(traffic());
        let first: Vec<(usize, f64)> = s.step(0.0, &w.state()).unwrap().headways.to_vec();
        // Both commanded vehicles, h = D + 2 dt (the fixed bound 0.05 s, dt = 0.1 s).
        assert_eq!(first.len(), 2);
        for &(_, h) in &first {
            assert!((h - (0.05 + 0.2)).abs() < 1e-12, "{h}");
        }
        // The same bound next step: nothing new to report.
        assert!(s.step(0.1, &w.state()).unwrap().headways.is_empty());
        // Released (a teleport) and taken again: reported again.
        let mut gone = World::new(&[100.0, 75.0], vec![human, ctl(0, 20.0)]);
        gone.odo[1] = f64::NAN;
        s.step(0.2, &gone.state()).unwrap();
        let again = s.step(0.3, &w.state()).unwrap().headways.to_vec();
        assert_eq!(again.iter().map(|p| p.0).collect::<Vec<_>>(), vec![1]);
    }

    #[test]
    fn an_invalid_state_is_released_and_a_bad_array_is_an_error() {
        let mut s = session(traffic());
        let mut w = World::new(&[100.0, 75.0], vec![Leader::None, ctl(0, 20.0)]);
        s.step(0.0, &w.state()).unwrap();
        // A teleporting vehicle: SUMO reports an invalid position.
        w.odo[1] = f64::NAN;
        let c = s.step(0.1, &w.state()).unwrap();
        assert_eq!(c.release, &[1]);
        assert!(c.set.is_empty());
        let short = TrafficState {
            speeds: &w.v[..1],
            ..w.state()
        };
        let e = s.step(0.2, &short).unwrap_err();
        assert!(e.to_string().contains("speeds"), "{e}");
        let back = s.step(0.05, &w.state()).unwrap_err();
        assert!(back.to_string().contains("time_s"), "{back}");
    }

    /// The grid counts exactly what comparing every pair counts (vehicles on cell borders,
    /// negative coordinates, invalid vehicles excluded).
    #[test]
    fn neighbour_counts_equal_the_pairwise_count() {
        let mut r = rng(5);
        let n = 400;
        let x: Vec<f64> = (0..n).map(|_| r.random_range(-2000.0..2000.0)).collect();
        let mut y: Vec<f64> = (0..n).map(|_| r.random_range(-700.0..700.0)).collect();
        y[0] = 300.0;
        y[1] = 0.0;
        let valid: Vec<bool> = (0..n).map(|i| i % 7 != 3).collect();
        let range = 300.0;
        let pairwise: Vec<usize> = (0..n)
            .map(|i| {
                if !valid[i] {
                    return 0;
                }
                (0..n)
                    .filter(|&j| {
                        let (ex, ey) = (x[j] - x[i], y[j] - y[i]);
                        valid[j] && ex * ex + ey * ey <= range * range
                    })
                    .count()
            })
            .collect();
        assert_eq!(neighbour_counts(&x, &y, &valid, range), pairwise);
        assert!(pairwise.iter().any(|&c| c > 3));
    }

    #[test]
    fn traffic_conditions_count_connected_vehicles_in_range() {
        let x = [0.0, 100.0, 250.0, 900.0];
        let valid = [true; 4];
        assert_eq!(
            neighbour_counts(&x, &[0.0; 4], &valid, 300.0),
            vec![3, 3, 3, 1]
        );
        let mut s = session(traffic());
        let w = World::new(
            &x,
            vec![Leader::None, ctl(0, 95.0), ctl(1, 145.0), Leader::None],
        );
        s.step(0.0, &w.state()).unwrap();
        let r = s.record();
        let n: HashMap<u64, u32> = r
            .key
            .iter()
            .copied()
            .zip(r.n_vehicles.iter().copied())
            .collect();
        assert_eq!((n[&10], n[&11], n[&12]), (3, 3, 3));
        // A lone vehicle plans with two (the channel models need a peer).
        assert_eq!(n[&13], 2);
    }

    #[test]
    fn delays_are_drawn_from_pools_simulated_per_condition() {
        let mut s = TrafficSession::new(TrafficSetup {
            dt_s: 0.1,
            sensor_range_m: 150.0,
            conditions: traffic(),
            delays: Some(TrafficDelays {
                profile: NetworkProfile::from_kind("cellular").unwrap(),
                samples: 500,
                saturated: false,
                seed: 3,
            }),
            controller: idc(),
            record: false,
        })
        .unwrap();
        let mut w = World::new(&[100.0, 75.0], vec![Leader::None, ctl(0, 20.0)]);
        s.step(0.0, &w.state()).unwrap();
        assert_eq!(s.delay_pools(), 1);
        // A third vehicle in range changes n: a second pool.
        w = World::new(
            &[100.0, 75.0, 50.0],
            vec![Leader::None, ctl(0, 20.0), ctl(1, 20.0)],
        );
        s.step(0.1, &w.state()).unwrap();
        assert_eq!(s.delay_pools(), 2);
        assert!(s.record().key.is_empty());
    }
}
