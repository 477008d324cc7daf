//! Binding of the traffic session (`crate::control::traffic`), the SUMO plugin's per-step call.
//!
//! Conversions only: SUMO's subscription results (vehicle id → variable code → value, the
//! leader as `(id, distance)`, or the leader asked for by a callable such as libsumo's
//! `vehicle.getLeader`) become the session's state arrays and leaders; the commands come back
//! as lists of `(vehicle id, value)`.

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::sync::{Mutex, MutexGuard};

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyString, PyTuple};
use rustc_hash::{FxHashMap, FxHashSet};

use super::control::{network_profile, PyController};
use super::convert::{count, f64_vec};
use super::session::CONDITION_COLUMNS;
use crate::control::{
    zipper_caps as zipper, AtLane, ConditionSeries, Conditions, Handover, Leader, MergeVehicle,
    Mode, RoadAhead, TrafficConditions, TrafficDelays, TrafficSession, TrafficSetup, TrafficState,
    VehicleColumns,
};
use crate::Error;

/// The top bit marks keys of vehicles that are not controlled (hashed from their ids).
const SENSED_BIT: u64 = 1 << 63;

/// One controlled vehicle as registered.
struct Vehicle {
    id: Py<PyString>,
    key: u64,
    length_m: f64,
    min_gap_m: f64,
    decel_mps2: f64,
}

struct Inner {
    session: TrafficSession,
    vehicles: Vec<Vehicle>,
    by_id: FxHashMap<String, usize>,
    next_key: u64,
    /// Every id a key stood for (for the record).
    names: FxHashMap<u64, String>,
    /// The lanes where the road hands a vehicle to SUMO ([`PyTrafficSession::watch_road`]) and
    /// the codes of the lane and lane-position variables it reads them by.
    road: Option<(RoadAhead, Py<PyAny>, Py<PyAny>)>,
    /// Vehicle-steps handed to SUMO, by reason ([`Handover::ALL`] order).
    handover_steps: [u64; 3],
}

/// Platoons formed from the traffic: one call per step for every controlled vehicle.
#[pyclass(module = "safegap._core", name = "TrafficSession", frozen)]
pub struct PyTrafficSession {
    inner: Mutex<Inner>,
    /// Codes of odometer, speed, acceleration, position (x, y), fuel, allowed speed and leader,
    /// in order.
    variables: [Py<PyAny>; 7],
    /// How far ahead a leader is asked for, m (the sensor range).
    lookahead_m: f64,
    /// The step, s (the reach of the road's hand-over).
    dt_s: f64,
}

impl PyTrafficSession {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }
}

fn sensed_key(id: &str) -> u64 {
    let mut h = DefaultHasher::new();
    id.hash(&mut h);
    h.finish() | SENSED_BIT
}

/// The hand-over the road gives a vehicle with subscription `values` (its lane, lane position
/// and speed, by the codes `vars`) and `(decel, dt)`: `None` when free, off the watched lanes,
/// or at a lane end whose vehicle's next route edge (`next_edge()`, a call to Python; `None`,
/// no next edge or a failed call: not handed over) is one the lane leads to.
fn at_road<'py>(
    road: &RoadAhead,
    values: &Bound<'py, PyDict>,
    (lane_c, pos_c, speed_c): (&Bound<'py, PyAny>, &Bound<'py, PyAny>, &Bound<'py, PyAny>),
    (decel, dt_s): (f64, f64),
    next_edge: impl FnOnce() -> Option<PyResult<Bound<'py, PyAny>>>,
) -> PyResult<Option<Handover>> {
    let Some(lane) = values.get_item(lane_c)? else {
        return Ok(None);
    };
    let lane = lane.cast_into::<PyString>()?;
    let at = road.at(
        lane.to_str()?,
        number(values, pos_c)?,
        number(values, speed_c)?,
        decel,
        dt_s,
    );
    Ok(match at {
        AtLane::Free => None,
        AtLane::Junction => Some(Handover::Junction),
        AtLane::LaneEndUnless(edges) => match next_edge() {
            Some(Ok(next)) if !next.is_none() => (!edges
                .contains(next.cast_into::<PyString>()?.to_str()?))
            .then_some(Handover::LaneEnd),
            _ => None,
        },
    })
}

/// `d[code]` as a number (NaN: absent or not a number).
fn number(d: &Bound<'_, PyDict>, code: &Bound<'_, PyAny>) -> PyResult<f64> {
    Ok(match d.get_item(code)? {
        Some(value) => value.extract::<f64>().unwrap_or(f64::NAN),
        None => f64::NAN,
    })
}

/// A leader as SUMO reports it, `(id, distance)`, if there is one (`None`, an empty id or a
/// distance that is not finite: none).
fn leader_of_value<'py>(value: &Bound<'py, PyAny>) -> Option<(Bound<'py, PyString>, f64)> {
    let pair = value.cast::<PyTuple>().ok().filter(|t| t.len() == 2)?;
    let id = pair.get_item(0).ok()?.cast_into::<PyString>().ok()?;
    let distance = pair.get_item(1).ok()?.extract::<f64>().ok()?;
    let named = id.to_str().is_ok_and(|s| !s.is_empty());
    (named && distance.is_finite()).then_some((id, distance))
}

#[pymethods]
impl PyTrafficSession {
    #[new]
    #[pyo3(signature = (*, variables, dt_s, controller, sensor_range_m = 200.0,
        conditions = "traffic", snr_db = 20.0, beacon_rate_hz = 10.0, comm_range_m = 300.0,
        condition_times = None, condition_snr_db = None, condition_arrival_rate = None,
        condition_n_vehicles = None, network = None, delays = true, delay_samples,
        saturated = false, seed = None, record = true))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        variables: [Bound<'_, PyAny>; 7],
        dt_s: f64,
        controller: PyRef<'_, PyController>,
        sensor_range_m: f64,
        conditions: &str,
        snr_db: f64,
        beacon_rate_hz: f64,
        comm_range_m: f64,
        condition_times: Option<&Bound<'_, PyAny>>,
        condition_snr_db: Option<&Bound<'_, PyAny>>,
        condition_arrival_rate: Option<&Bound<'_, PyAny>>,
        condition_n_vehicles: Option<Vec<Bound<'_, PyAny>>>,
        network: Option<&Bound<'_, PyAny>>,
        delays: bool,
        delay_samples: &Bound<'_, PyAny>,
        saturated: bool,
        seed: Option<&Bound<'_, PyAny>>,
        record: bool,
    ) -> PyResult<Self> {
        let conditions = match conditions {
            "traffic" => TrafficConditions::Traffic {
                snr_db,
                beacon_rate_hz,
                comm_range_m,
            },
            "series" => {
                let (Some(t), Some(s), Some(r), Some(n)) = (
                    condition_times,
                    condition_snr_db,
                    condition_arrival_rate,
                    condition_n_vehicles,
                ) else {
                    return Err(Error::invalid(
                        "condition_times",
                        "None",
                        "condition_times, condition_snr_db, condition_arrival_rate and \
                         condition_n_vehicles with conditions=\"series\"",
                    )
                    .into());
                };
                let (t, s, r) = (f64_vec(t)?, f64_vec(s)?, f64_vec(r)?);
                if s.len() != t.len() || r.len() != t.len() || n.len() != t.len() {
                    return Err(Error::invalid(
                        "condition_snr_db, condition_arrival_rate, condition_n_vehicles",
                        format!("lengths {}, {}, {}", s.len(), r.len(), n.len()),
                        format!("{} entries each, like condition_times", t.len()),
                    )
                    .into());
                }
                let c = (0..t.len())
                    .map(|k| {
                        let n = count("condition_n_vehicles", &n[k], "an integer >= 1")?;
                        Conditions::new(s[k], r[k], n)
                    })
                    .collect::<crate::Result<Vec<_>>>()?;
                TrafficConditions::Series(ConditionSeries::new(t, c)?)
            }
            other => {
                return Err(Error::invalid(
                    "conditions",
                    format!("{other:?}"),
                    "\"traffic\" or \"series\"",
                )
                .into())
            }
        };
        let delays = if delays {
            Some(TrafficDelays {
                profile: network_profile(network)?,
                samples: count("delay_samples", delay_samples, "an integer >= 1")?,
                saturated,
                seed: seed.map(super::convert::seed).transpose()?.unwrap_or(0),
            })
        } else {
            None
        };
        let session = TrafficSession::new(TrafficSetup {
            dt_s,
            sensor_range_m,
            conditions,
            delays,
            controller: controller.shared(),
            record,
        })?;
        Ok(PyTrafficSession {
            inner: Mutex::new(Inner {
                session,
                vehicles: Vec::new(),
                by_id: FxHashMap::default(),
                next_key: 0,
                names: FxHashMap::default(),
                road: None,
                handover_steps: [0; 3],
            }),
            variables: variables.map(Bound::unbind),
            lookahead_m: sensor_range_m,
            dt_s,
        })
    }

    /// Registers a controlled vehicle: its length and minGap, m (SUMO's leader distance leaves
    /// the minGap out), and its deceleration, m/s² (SUMO's decel: how fast a command comes
    /// down to a lower speed limit). Registering an id again replaces its entry.
    fn add(
        &self,
        vehicle: Bound<'_, PyString>,
        length_m: f64,
        min_gap_m: f64,
        decel_mps2: f64,
    ) -> PyResult<()> {
        crate::error::check::positive("length_m", length_m)?;
        crate::error::check::non_negative("min_gap_m", min_gap_m)?;
        crate::error::check::positive("decel_mps2", decel_mps2)?;
        let mut g = self.lock();
        let id: String = vehicle.to_str()?.to_owned();
        if let Some(&slot) = g.by_id.get(&id) {
            g.vehicles[slot].length_m = length_m;
            g.vehicles[slot].min_gap_m = min_gap_m;
            g.vehicles[slot].decel_mps2 = decel_mps2;
            return Ok(());
        }
        let key = g.next_key;
        g.next_key += 1;
        g.names.insert(key, id.clone());
        let slot = g.vehicles.len();
        g.vehicles.push(Vehicle {
            id: vehicle.unbind(),
            key,
            length_m,
            min_gap_m,
            decel_mps2,
        });
        g.by_id.insert(id, slot);
        Ok(())
    }

    /// The lanes where the road hands a controlled vehicle to SUMO, found by each vehicle's
    /// `lane` and `lane_position` variables (codes; subscribed with the state) in every step
    /// (`crate::control::RoadAhead`): `inside`, the internal lanes of controlled junctions;
    /// `to_stop_line`, `{lane: (length, m from its end to the stop line)}`; `lane_ends`,
    /// `{lane: (length, edges it leads to)}` (handed over near its end unless the vehicle's next
    /// route edge, from `step`'s `next_edge`, is one of them).
    #[pyo3(signature = (*, inside, to_stop_line, lane_ends, lane, lane_position))]
    fn watch_road(
        &self,
        inside: Vec<String>,
        to_stop_line: FxHashMap<String, (f64, f64)>,
        lane_ends: FxHashMap<String, (f64, FxHashSet<String>)>,
        lane: Bound<'_, PyAny>,
        lane_position: Bound<'_, PyAny>,
    ) {
        let road = RoadAhead::new(inside, to_stop_line, lane_ends);
        self.lock().road =
            (!road.is_empty()).then(|| (road, lane.unbind(), lane_position.unbind()));
    }

    /// Vehicle-steps handed to SUMO so far, `{"junction": k, "stop": k, "lane_end": k}`.
    #[getter]
    fn handover_steps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let counts = self.lock().handover_steps;
        let out = PyDict::new(py);
        for (h, k) in Handover::ALL.into_iter().zip(counts) {
            out.set_item(h.mode().name(), k)?;
        }
        Ok(out)
    }

    /// Ends control of a vehicle (it left, or the caller took it back); unknown ids are ignored.
    /// Returns whether it was controlled.
    fn remove(&self, vehicle: &str) -> bool {
        let mut g = self.lock();
        let Some(slot) = g.by_id.remove(vehicle) else {
            return false;
        };
        let v = g.vehicles.swap_remove(slot);
        g.session.forget(v.key);
        if slot < g.vehicles.len() {
            let moved = g.names[&g.vehicles[slot].key].clone();
            g.by_id.insert(moved, slot);
        }
        true
    }

    /// Whether `vehicle` is controlled.
    fn __contains__(&self, vehicle: &str) -> bool {
        self.lock().by_id.contains_key(vehicle)
    }

    /// Number of controlled vehicles.
    fn __len__(&self) -> usize {
        self.lock().vehicles.len()
    }

    /// One step at `time_s` from SUMO's subscription `results` (every controlled vehicle with
    /// the first five `variables`, its state; the sixth, its allowed speed, the road's limit
    /// its command keeps to (none when absent), unless `limit_of` is given; and the seventh,
    /// its leader, unless `leader_of` is given; any
    /// other vehicle with at least the speed, or, with `speed_of`, a callable `speed_of(id)`
    /// asked for the speed of each sensed leader not in `results`). `leader_of(id,
    /// sensor_range_m)`: a callable returning a vehicle's leader as `(id, distance)` (`None` or
    /// `("", …)`: none), such as libsumo's `vehicle.getLeader`, so that libsumo users need not
    /// subscribe every controlled vehicle to its leader nor any other vehicle to its speed;
    /// `limit_of(id)` likewise its allowed speed (libsumo's `vehicle.getAllowedSpeed`).
    /// Returns `(ids, speeds, taken, release, modes, missing, headways)`: the commands that
    /// changed (the vehicles' ids and their speeds, m/s, two lists in the same order, ready for
    /// `map(setSpeed, ids, speeds)`), the ids among them that had no command in force (taken
    /// from SUMO), ids to hand back to SUMO, `(id, mode)` for vehicles whose mode changed, and
    /// the controlled ids missing from `results` or whose leader could not be asked for
    /// (skipped: they left the simulation), and `(id, h)` for commanded vehicles whose headway
    /// h = D + 2·dt (s) changed by more than 5 % (`TrafficCommands::headways`). `speed_caps`: `{id: m/s}`, upper limits of this
    /// step's commands (a vehicle opening a gap for a merging one); a cap only lowers a
    /// command. `handed_over`: `{id: "junction" | "stop" | "lane_end"}`, the vehicles SUMO
    /// drives this step whatever their platoon (the plugin's vehicles at a junction where they
    /// may have to stop or yield, at a stop of their route, near the end of a lane that does
    /// not lead where they go): no command, that mode
    /// (`TrafficState::simulator_drives`). The lanes of [`PyTrafficSession::watch_road`] add
    /// the junction and lane-end hand-overs themselves (a reason in `handed_over` wins), asking
    /// `next_edge(id)` for a vehicle's next route edge near a lane end.
    // Python's keyword arguments, one per optional input.
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    #[pyo3(signature = (results, time_s, speed_of=None, leader_of=None, speed_caps=None,
        limit_of=None, handed_over=None, next_edge=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        results: &Bound<'py, PyDict>,
        time_s: f64,
        speed_of: Option<&Bound<'py, PyAny>>,
        leader_of: Option<&Bound<'py, PyAny>>,
        speed_caps: Option<&Bound<'py, PyDict>>,
        limit_of: Option<&Bound<'py, PyAny>>,
        handed_over: Option<&Bound<'py, PyDict>>,
        next_edge: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(
        Bound<'py, PyList>,
        Bound<'py, PyList>,
        Bound<'py, PyList>,
        Bound<'py, PyList>,
        Bound<'py, PyList>,
        Bound<'py, PyList>,
        Bound<'py, PyList>,
    )> {
        let mut g = self.lock();
        let Inner {
            session,
            vehicles,
            names,
            by_id,
            road,
            handover_steps,
            ..
        } = &mut *g;
        let road = road.as_ref().map(|(r, l, p)| (r, l.bind(py), p.bind(py)));
        let [odo_c, speed_c, acc_c, pos_c, fuel_c, allowed_c, leader_c] =
            self.variables.each_ref().map(|c| c.bind(py));
        let n = vehicles.len();
        let mut columns: [Vec<f64>; 7] = std::array::from_fn(|_| Vec::with_capacity(n));
        let mut keys = Vec::with_capacity(n);
        let mut slots = Vec::with_capacity(n);
        let mut raw_leaders: Vec<Option<(Bound<'py, PyString>, f64)>> = Vec::with_capacity(n);
        let mut index_of_slot = vec![usize::MAX; n];
        let missing = PyList::empty(py);
        let lookahead = PyFloat::new(py, self.lookahead_m);
        let caps_given = speed_caps.filter(|c| !c.is_empty());
        let handed_over = handed_over.filter(|h| !h.is_empty());
        let mut handovers: Vec<Option<Handover>> = Vec::new();
        let mut caps: Vec<f64> = Vec::new();
        let mut limits: Vec<f64> = Vec::with_capacity(n);
        let mut decels: Vec<f64> = Vec::with_capacity(n);
        for (slot, veh) in vehicles.iter().enumerate() {
            let id = veh.id.bind(py);
            let Some(values) = results.get_item(id)? else {
                missing.append(id)?;
                continue;
            };
            let Ok(values) = values.cast_into::<PyDict>() else {
                continue;
            };
            let leader = match leader_of {
                Some(f) => match f.call1((id, &lookahead)) {
                    Ok(l) => l,
                    // SUMO does not know it any more: gone mid-step.
                    Err(_) => {
                        missing.append(id)?;
                        continue;
                    }
                },
                None => match values.get_item(leader_c)? {
                    Some(l) => l,
                    None => py.None().into_bound(py),
                },
            };
            // Not subscribed (or not a number): no limit; a vehicle SUMO cannot be asked about
            // any more is gone mid-step, as for its leader.
            let limit = match limit_of {
                Some(f) => match f.call1((id,)) {
                    Ok(v) => v.extract::<f64>()?,
                    Err(_) => {
                        missing.append(id)?;
                        continue;
                    }
                },
                None => number(&values, allowed_c)?,
            };
            raw_leaders.push(leader_of_value(&leader).map(|(id, d)| (id, d + veh.min_gap_m)));
            if let Some(c) = caps_given {
                caps.push(match c.get_item(id)? {
                    Some(v) => v.extract::<f64>()?,
                    None => f64::INFINITY,
                });
            }
            if handed_over.is_some() || road.is_some() {
                let given = match handed_over.map(|h| h.get_item(id)).transpose()?.flatten() {
                    Some(why) => Some(Handover::from_name(&why.extract::<String>()?)?),
                    None => None,
                };
                let why = match (given, &road) {
                    (Some(why), _) => Some(why),
                    (None, Some((road, lane_c, pos_c))) => at_road(
                        road,
                        &values,
                        (lane_c, pos_c, speed_c),
                        (veh.decel_mps2, self.dt_s),
                        || next_edge.map(|f| f.call1((id,))),
                    )?,
                    (None, None) => None,
                };
                if let Some(why) = why {
                    handover_steps[why as usize] += 1;
                }
                handovers.push(why);
            }
            limits.push(limit);
            decels.push(veh.decel_mps2);
            index_of_slot[slot] = keys.len();
            slots.push(slot);
            keys.push(veh.key);
            let (x, y) = match values.get_item(pos_c)? {
                Some(p) => p.extract::<(f64, f64)>().unwrap_or((f64::NAN, f64::NAN)),
                None => (f64::NAN, f64::NAN),
            };
            let row = [
                number(&values, odo_c)?,
                number(&values, speed_c)?,
                number(&values, acc_c)?,
                veh.length_m,
                x,
                y,
                number(&values, fuel_c)?,
            ];
            for (column, value) in columns.iter_mut().zip(row) {
                column.push(value);
            }
        }
        let mut leaders = Vec::with_capacity(keys.len());
        for raw in &raw_leaders {
            let Some((leader, gap_m)) = raw else {
                leaders.push(Leader::None);
                continue;
            };
            let id = leader.to_str()?;
            if let Some(index) = by_id.get(id).map(|&s| index_of_slot[s]) {
                if index != usize::MAX {
                    leaders.push(Leader::Controlled {
                        index,
                        gap_m: *gap_m,
                    });
                    continue;
                }
            }
            let key = sensed_key(id);
            names.entry(key).or_insert_with(|| id.to_owned());
            // Its subscribed speed when the results hold one (TraCI, or the user's own
            // subscription of it), else asked for; a vehicle that cannot be asked (gone):
            // unknown speed.
            let subscribed = match results.get_item(leader)? {
                Some(d) => match d.cast_into::<PyDict>() {
                    Ok(d) => number(&d, speed_c)?,
                    Err(_) => f64::NAN,
                },
                None => f64::NAN,
            };
            let speed_mps = match speed_of {
                Some(f) if !subscribed.is_finite() => f
                    .call1((leader,))
                    .and_then(|s| s.extract::<f64>())
                    .unwrap_or(f64::NAN),
                _ => subscribed,
            };
            leaders.push(Leader::Sensed {
                key,
                gap_m: *gap_m,
                // Unknown speed: a standing obstacle.
                speed_mps: if speed_mps.is_finite() {
                    speed_mps
                } else {
                    0.0
                },
            });
        }
        let [odo, v, a, len, x, y, fuel] = &columns;
        let state = TrafficState {
            keys: &keys,
            odometer_m: odo,
            speeds: v,
            accelerations: a,
            lengths: len,
            x,
            y,
            fuel_mg_per_s: fuel,
            leaders: &leaders,
            speed_caps: &caps,
            speed_limits: &limits,
            decels_mps2: &decels,
            simulator_drives: &handovers,
        };
        let commands = session.step(time_s, &state)?;
        let id = |i: usize| vehicles[slots[i]].id.bind(py);
        let ids = PyList::new(py, commands.set.iter().map(|&(i, _)| id(i)))?;
        let speeds = PyList::new(py, commands.set.iter().map(|&(_, speed)| speed))?;
        let taken = PyList::new(py, commands.taken.iter().map(|&i| id(i)))?;
        let release = PyList::new(py, commands.release.iter().map(|&i| id(i)))?;
        let modes = PyList::empty(py);
        for &(i, mode) in commands.modes {
            modes.append((id(i), mode.name()))?;
        }
        let headways = PyList::empty(py);
        for &(i, h) in commands.headways {
            headways.append((id(i), h))?;
        }
        Ok((ids, speeds, taken, release, modes, missing, headways))
    }

    /// Platoon formations so far.
    #[getter]
    fn formations(&self) -> u64 {
        self.lock().session.formations()
    }

    /// `(count, last message)` of platoon steps that could not be controlled and were handed
    /// back to SUMO (e.g. an overloaded channel, which has no delay bound).
    #[getter]
    fn failures(&self) -> (u64, Option<String>) {
        let g = self.lock();
        let (n, last) = g.session.failures();
        (n, last.map(str::to_owned))
    }

    /// Platoons in force after the last step.
    #[getter]
    fn platoons(&self) -> usize {
        self.lock().session.platoons()
    }

    /// Delay pools simulated so far (one per distinct condition met).
    #[getter]
    fn delay_pools(&self) -> usize {
        self.lock().session.delay_pools()
    }

    /// The mode names, by code.
    #[classattr]
    #[allow(non_snake_case)]
    fn MODES() -> Vec<&'static str> {
        Mode::ALL.iter().map(|m| m.name()).collect()
    }

    /// The record's columns in table order (keys of :meth:`record`).
    #[classattr]
    #[allow(non_snake_case)]
    fn RECORD_COLUMNS() -> Vec<&'static str> {
        KEY_COLUMNS
            .into_iter()
            .chain(VehicleColumns::FLOAT_NAMES)
            .chain(VehicleColumns::FLAG_NAMES)
            .chain(CONDITION_COLUMNS)
            .collect()
    }

    /// The last recorded step, for a display: (vehicle ids, safe distance S in m, delay bound
    /// D in s, mode codes (:attr:`MODES`)), one entry per controlled vehicle of that step (NaN
    /// where free); empty lists without a record.
    #[allow(clippy::type_complexity)]
    fn last_step(&self) -> (Vec<String>, Vec<f64>, Vec<f64>, Vec<u8>) {
        let g = self.lock();
        let r = g.session.record();
        let rows = r.last_step();
        let name = |k: &u64| g.names.get(k).cloned().unwrap_or_default();
        (
            r.key[rows.clone()].iter().map(name).collect(),
            r.vehicle.safe_distance[rows.clone()].to_vec(),
            r.vehicle.delay_bound_s[rows.clone()].to_vec(),
            r.mode[rows].to_vec(),
        )
    }

    /// The record so far: one row per controlled vehicle and step; `vehicle` and `predecessor`
    /// as lists of ids (`""`: no predecessor), `mode` as codes (:attr:`MODES`), the rest numpy
    /// arrays.
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = self.lock();
        let r = g.session.record();
        let out = PyDict::new(py);
        let name = |k: &u64| g.names.get(k).map_or("", String::as_str);
        out.set_item("vehicle", PyList::new(py, r.key.iter().map(name))?)?;
        out.set_item(
            "predecessor",
            PyList::new(py, r.predecessor.iter().map(name))?,
        )?;
        out.set_item("time_s", PyArray1::from_slice(py, &r.time_s))?;
        out.set_item("platoon", PyArray1::from_slice(py, &r.platoon))?;
        out.set_item("index", PyArray1::from_slice(py, &r.index))?;
        out.set_item("mode", PyArray1::from_slice(py, &r.mode))?;
        for (k, col) in VehicleColumns::FLOAT_NAMES.iter().zip(r.vehicle.floats()) {
            out.set_item(k, PyArray1::from_slice(py, col))?;
        }
        for (k, col) in VehicleColumns::FLAG_NAMES.iter().zip(r.vehicle.flags()) {
            out.set_item(k, PyArray1::from_slice(py, col))?;
        }
        let [snr, rate, n] = CONDITION_COLUMNS;
        out.set_item(snr, PyArray1::from_slice(py, &r.snr_db))?;
        out.set_item(rate, PyArray1::from_slice(py, &r.arrival_rate))?;
        out.set_item(n, PyArray1::from_slice(py, &r.n_vehicles))?;
        Ok(out)
    }
}

/// The record's row keys, in table order.
const KEY_COLUMNS: [&str; 6] = [
    "time_s",
    "vehicle",
    "platoon",
    "index",
    "predecessor",
    "mode",
];

/// One merge stream's vehicles as `(front_m, speed_mps, length_m, min_gap_m, headway_s,
/// decel_mps2)` tuples.
type StreamRow = (f64, f64, f64, f64, f64, f64);

/// `(merging_caps, target_caps, yielder)` of [`zipper_caps`].
type ZipperResult = (Vec<f64>, Vec<f64>, Vec<Option<usize>>);

fn stream(rows: Vec<StreamRow>) -> Vec<MergeVehicle> {
    rows.into_iter()
        .map(
            |(front_m, speed_mps, length_m, min_gap_m, headway_s, decel_mps2)| MergeVehicle {
                front_m,
                speed_mps,
                length_m,
                min_gap_m,
                headway_s,
                decel_mps2,
            },
        )
        .collect()
}

/// `zipper_caps(merging, target, kept, dt_s)` → `(merging_caps, target_caps, yielder)`: the
/// zipper of `crate::control::merge` for one merge lane and step. Each stream is a list of
/// `(front_m, speed_mps, length_m, min_gap_m, headway_s, decel_mps2)`; `kept[i]` last step's
/// yielder of merging vehicle i (an index into `target`, or None), or an empty list.
#[pyfunction]
fn zipper_caps(
    merging: Vec<StreamRow>,
    target: Vec<StreamRow>,
    kept: Vec<Option<usize>>,
    dt_s: f64,
) -> PyResult<ZipperResult> {
    let z = zipper(&stream(merging), &stream(target), &kept, dt_s)?;
    Ok((z.merging_caps, z.target_caps, z.yielder))
}

/// `handover_reach(speed_mps, decel_mps2, dt_s)`: how far ahead of a vehicle the road hands it
/// to SUMO, m, v²/(2b) + 2·v·dt + `HANDOVER_MARGIN_M` (`crate::control::handover_reach`).
#[pyfunction]
fn handover_reach(speed_mps: f64, decel_mps2: f64, dt_s: f64) -> f64 {
    crate::control::handover_reach(speed_mps, decel_mps2, dt_s)
}

/// Adds the traffic session class, the zipper and the hand-over reach to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTrafficSession>()?;
    m.add_function(wrap_pyfunction!(zipper_caps, m)?)?;
    m.add_function(wrap_pyfunction!(handover_reach, m)?)?;
    m.add("HANDOVER_MARGIN_M", crate::control::HANDOVER_MARGIN_M)
}
