//! Binding of the traffic session (`crate::control::traffic`), the SUMO plugin's per-step call.
//!
//! Conversions only: SUMO's subscription results (vehicle id → variable code → value, the
//! leader as `(id, distance)`) become the session's state arrays and leaders; the commands come
//! back as lists of `(vehicle id, value)`.

use std::collections::hash_map::DefaultHasher;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::sync::{Mutex, MutexGuard};

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use super::control::{network_profile, PyController};
use super::convert::{count, f64_vec};
use crate::control::{
    ConditionSeries, Conditions, Leader, Mode, TrafficConditions, TrafficDelays, TrafficSession,
    TrafficSetup, TrafficState,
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
}

struct Inner {
    session: TrafficSession,
    vehicles: Vec<Vehicle>,
    by_id: HashMap<String, usize>,
    next_key: u64,
    /// Every id a key stood for (for the record).
    names: HashMap<u64, String>,
}

/// Platoons formed from the traffic: one call per step for every controlled vehicle.
#[pyclass(module = "safegap._core", name = "TrafficSession", frozen)]
pub struct PyTrafficSession {
    inner: Mutex<Inner>,
    /// Codes of odometer, speed, acceleration, position (x, y), fuel and leader, in order.
    variables: [Py<PyAny>; 6],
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
        variables: [Bound<'_, PyAny>; 6],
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
                by_id: HashMap::new(),
                next_key: 0,
                names: HashMap::new(),
            }),
            variables: variables.map(Bound::unbind),
        })
    }

    /// Registers a controlled vehicle (its length and minGap, m: SUMO's leader distance leaves
    /// the minGap out). Registering an id again replaces its entry.
    fn add(&self, vehicle: Bound<'_, PyString>, length_m: f64, min_gap_m: f64) -> PyResult<()> {
        crate::error::check::positive("length_m", length_m)?;
        crate::error::check::non_negative("min_gap_m", min_gap_m)?;
        let mut g = self.lock();
        let id: String = vehicle.to_str()?.to_owned();
        if let Some(&slot) = g.by_id.get(&id) {
            g.vehicles[slot].length_m = length_m;
            g.vehicles[slot].min_gap_m = min_gap_m;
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
        });
        g.by_id.insert(id, slot);
        Ok(())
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
    /// the six `variables`; any other vehicle with at least the speed, or, with `speed_of`, a
    /// callable `speed_of(id)` asked for the speed of each sensed leader not in `results`, so
    /// that libsumo users need not subscribe every other vehicle). Returns `(set, release,
    /// modes, missing)`: `(id, speed)` commands that changed, ids to hand back to SUMO, `(id,
    /// mode)` for vehicles whose mode changed, and the controlled ids missing from `results`
    /// (skipped: they left the simulation).
    #[allow(clippy::type_complexity)]
    #[pyo3(signature = (results, time_s, speed_of=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        results: &Bound<'py, PyDict>,
        time_s: f64,
        speed_of: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(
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
            ..
        } = &mut *g;
        let [odo_c, speed_c, acc_c, pos_c, fuel_c, leader_c] =
            self.variables.each_ref().map(|c| c.bind(py));
        let n = vehicles.len();
        let (mut keys, mut odo, mut v, mut a, mut len, mut x, mut y, mut fuel) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let mut slots = Vec::with_capacity(n);
        let mut raw_leaders: Vec<Option<(String, f64)>> = Vec::with_capacity(n);
        let mut index_of_slot = vec![usize::MAX; n];
        let missing = PyList::empty(py);
        let get = |d: &Bound<'py, PyDict>, c: &Bound<'py, PyAny>| -> PyResult<f64> {
            Ok(match d.get_item(c)? {
                Some(value) => value.extract::<f64>().unwrap_or(f64::NAN),
                None => f64::NAN,
            })
        };
        for (slot, veh) in vehicles.iter().enumerate() {
            let Some(values) = results.get_item(veh.id.bind(py))? else {
                missing.append(veh.id.bind(py))?;
                continue;
            };
            let Ok(values) = values.cast_into::<PyDict>() else {
                continue;
            };
            index_of_slot[slot] = keys.len();
            slots.push(slot);
            keys.push(veh.key);
            odo.push(get(&values, odo_c)?);
            v.push(get(&values, speed_c)?);
            a.push(get(&values, acc_c)?);
            len.push(veh.length_m);
            let (px, py_) = match values.get_item(pos_c)? {
                Some(p) => p.extract::<(f64, f64)>().unwrap_or((f64::NAN, f64::NAN)),
                None => (f64::NAN, f64::NAN),
            };
            x.push(px);
            y.push(py_);
            fuel.push(get(&values, fuel_c)?);
            let leader = match values.get_item(leader_c)? {
                Some(l) => l
                    .extract::<(String, f64)>()
                    .ok()
                    .filter(|(id, d)| !id.is_empty() && d.is_finite()),
                None => None,
            };
            raw_leaders.push(leader.map(|(id, d)| (id, d + veh.min_gap_m)));
        }
        let mut leaders = Vec::with_capacity(keys.len());
        for raw in &raw_leaders {
            leaders.push(match raw {
                None => Leader::None,
                Some((id, gap_m)) => match by_id.get(id).map(|&s| index_of_slot[s]) {
                    Some(index) if index != usize::MAX => Leader::Controlled {
                        index,
                        gap_m: *gap_m,
                    },
                    _ => {
                        let key = sensed_key(id);
                        names.entry(key).or_insert_with(|| id.clone());
                        let speed_mps = match (results.get_item(id.as_str())?, speed_of) {
                            (Some(d), _) => match d.cast_into::<PyDict>() {
                                Ok(d) => get(&d, speed_c)?,
                                Err(_) => f64::NAN,
                            },
                            // A vehicle that cannot be asked (gone): unknown speed.
                            (None, Some(f)) => f
                                .call1((id.as_str(),))
                                .and_then(|s| s.extract::<f64>())
                                .unwrap_or(f64::NAN),
                            (None, None) => f64::NAN,
                        };
                        Leader::Sensed {
                            key,
                            gap_m: *gap_m,
                            // Unknown speed: a standing obstacle.
                            speed_mps: if speed_mps.is_finite() {
                                speed_mps
                            } else {
                                0.0
                            },
                        }
                    }
                },
            });
        }
        let state = TrafficState {
            keys: &keys,
            odometer_m: &odo,
            speeds: &v,
            accelerations: &a,
            lengths: &len,
            x: &x,
            y: &y,
            fuel_mg_per_s: &fuel,
            leaders: &leaders,
        };
        let commands = session.step(time_s, &state)?;
        let id = |i: usize| vehicles[slots[i]].id.bind(py);
        let set = PyList::empty(py);
        for &(i, speed) in commands.set {
            set.append((id(i), speed))?;
        }
        let release = PyList::empty(py);
        for &i in commands.release {
            release.append(id(i))?;
        }
        let modes = PyList::empty(py);
        for &(i, mode) in commands.modes {
            modes.append((id(i), mode.name()))?;
        }
        Ok((set, release, modes, missing))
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
            .iter()
            .chain(&VEHICLE_FLOAT_COLUMNS)
            .chain(&FLAG_COLUMNS)
            .chain(&CONDITION_COLUMNS)
            .copied()
            .collect()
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
        let vehicle_floats = [
            &r.position_m,
            &r.speed_mps,
            &r.acceleration,
            &r.fuel_mg_per_s,
            &r.gap,
            &r.closing_speed_mps,
            &r.safe_distance,
            &r.delay_bound_s,
            &r.commanded_speed_mps,
        ];
        for (k, col) in VEHICLE_FLOAT_COLUMNS.iter().zip(vehicle_floats) {
            out.set_item(k, PyArray1::from_slice(py, col))?;
        }
        let [braking, guard] = FLAG_COLUMNS;
        out.set_item(braking, PyArray1::from_slice(py, &r.emergency_braking))?;
        out.set_item(guard, PyArray1::from_slice(py, &r.guard_active))?;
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
/// The record's per-vehicle measurements and decisions.
const VEHICLE_FLOAT_COLUMNS: [&str; 9] = [
    "position_m",
    "speed_mps",
    "acceleration",
    "fuel_mg_per_s",
    "gap",
    "closing_speed_mps",
    "safe_distance",
    "delay_bound_s",
    "commanded_speed_mps",
];
/// The record's flags.
const FLAG_COLUMNS: [&str; 2] = ["emergency_braking", "guard_active"];
/// The conditions each platoon planned with.
const CONDITION_COLUMNS: [&str; 3] = ["snr_db", "arrival_rate", "n_vehicles"];

/// Adds the traffic session class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTrafficSession>()
}
