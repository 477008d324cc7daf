//! Binding of the per-step session of a SUMO run (`crate::control::session`).
//!
//! Conversions only: the SUMO subscription results (a dict of vehicle id → dict of variable
//! code → value) are read into the session's state arrays, and the commanded speeds come back
//! as a list of floats for `libsumo.vehicle.setSpeed`.

use std::sync::{Mutex, MutexGuard};

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use super::conditions::condition_series;
use super::control::PyController;
use super::convert::{self, count, f64_vec};
use crate::control::{
    BrakeEvent, DelayPools, EmergencyRouting, GilbertElliott, LossChannel, Outage, PlatoonSession,
    PlatoonState, SessionSetup, SpeedProfile, VehicleColumns,
};
use crate::rng::child_seed;
use crate::Error;

/// The record's per-vehicle columns (arrays of shape (steps, vehicles)), in order: the
/// measurements and decisions both records share, the beacon delays, the flags.
fn vehicle_columns() -> Vec<&'static str> {
    VehicleColumns::FLOAT_NAMES
        .into_iter()
        .chain(["beacon_delay_s"])
        .chain(VehicleColumns::FLAG_NAMES)
        .collect()
}

/// An outage as Python passes it: (start_s, duration_s, vehicle indices or None for all).
type OutageArgs = (f64, f64, Option<Vec<usize>>);

/// The child stream of the session's seed that the loss channel draws from (`rng::child_seed`).
const LOSS_STREAM: u64 = 0x1055_c4a7;

/// The conditions in force, in order: the record's per-step columns (arrays of shape (steps,)),
/// and the traffic record's per-row ones.
pub(super) const CONDITION_COLUMNS: [&str; 3] = ["snr_db", "arrival_rate", "n_vehicles"];

/// One SUMO run's per-step work: conditions, delays, the leader's command, the controller and
/// the record.
#[pyclass(module = "safegap._core", name = "PlatoonSession", frozen)]
pub struct PyPlatoonSession {
    /// Locked per call: pyo3 needs a `Sync` class and the controller is only `Send`.
    inner: Mutex<Stepper>,
    vehicles: Vec<Py<PyString>>,
    /// Subscription codes of position, speed, acceleration and fuel consumption, in that order.
    variables: [Py<PyAny>; 4],
}

struct Stepper {
    session: PlatoonSession,
    /// The state read from the last results, one array per variable.
    state: [Vec<f64>; 4],
}

impl PyPlatoonSession {
    fn lock(&self) -> MutexGuard<'_, Stepper> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[pymethods]
impl PyPlatoonSession {
    #[new]
    #[pyo3(signature = (*, vehicles, variables, lengths, dt_s, capacity_steps, leader_profile,
        brake_events, condition_times, snr_db, arrival_rate, n_vehicles, controller = None,
        delay_pools = None, piece_pools = None, seed = None, loss = None, outages = None,
        emergency_routing = "follower"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        vehicles: Vec<Bound<'_, PyString>>,
        variables: [Bound<'_, PyAny>; 4],
        lengths: &Bound<'_, PyAny>,
        dt_s: f64,
        capacity_steps: &Bound<'_, PyAny>,
        leader_profile: Vec<(f64, f64)>,
        brake_events: Vec<(f64, f64, bool)>,
        condition_times: &Bound<'_, PyAny>,
        snr_db: &Bound<'_, PyAny>,
        arrival_rate: &Bound<'_, PyAny>,
        n_vehicles: Vec<Bound<'_, PyAny>>,
        controller: Option<PyRef<'_, PyController>>,
        delay_pools: Option<Vec<Bound<'_, PyAny>>>,
        piece_pools: Option<Vec<Option<Bound<'_, PyAny>>>>,
        seed: Option<&Bound<'_, PyAny>>,
        loss: Option<(f64, f64, f64, f64)>,
        outages: Option<Vec<OutageArgs>>,
        emergency_routing: &str,
    ) -> PyResult<Self> {
        let seed = seed.map(convert::seed).transpose()?.unwrap_or(0);
        let lengths = f64_vec(lengths)?;
        if vehicles.len() != lengths.len() {
            return Err(Error::invalid(
                "vehicles",
                format!("{} ids", vehicles.len()),
                format!("{} ids, one per entry of lengths", lengths.len()),
            )
            .into());
        }
        let series = condition_series(condition_times, snr_db, arrival_rate, &n_vehicles)?;
        let delays = match (delay_pools, piece_pools) {
            (None, None) => None,
            (Some(pools), Some(pieces)) => {
                let pools = pools.iter().map(f64_vec).collect::<PyResult<Vec<_>>>()?;
                let pieces = pieces
                    .into_iter()
                    .map(|p| {
                        p.map(|p| count("piece_pools", &p, "a pool index >= 0 or None"))
                            .transpose()
                    })
                    .collect::<crate::Result<Vec<_>>>()?;
                Some(DelayPools::new(pools, pieces, seed)?)
            }
            (pools, _) => {
                return Err(Error::invalid(
                    if pools.is_some() {
                        "piece_pools"
                    } else {
                        "delay_pools"
                    },
                    "None",
                    "delay_pools and piece_pools both given, or neither",
                )
                .into())
            }
        };
        let setup = SessionSetup {
            lengths,
            dt_s,
            capacity_steps: count("capacity_steps", capacity_steps, "an integer >= 0")?,
            leader_profile: SpeedProfile::new(leader_profile)?,
            brake_events: brake_events
                .into_iter()
                .map(|(time_s, decel_mps2, emergency_message)| BrakeEvent {
                    time_s,
                    decel_mps2,
                    emergency_message,
                })
                .collect(),
            conditions: series,
            delays,
            controller: controller.map(|c| c.shared()),
            loss: loss
                .map(|(gb, bg, lg, lb)| GilbertElliott::new(gb, bg, lg, lb))
                .transpose()?
                .map(|m| LossChannel::new(m, child_seed(seed, LOSS_STREAM))),
            outages: outages
                .unwrap_or_default()
                .into_iter()
                .map(|(start_s, duration_s, vehicles)| Outage {
                    start_s,
                    duration_s,
                    vehicles,
                })
                .collect(),
            emergency_routing: emergency_routing.parse::<EmergencyRouting>()?,
        };
        let session = PlatoonSession::new(setup)?;
        let n = session.vehicles();
        Ok(PyPlatoonSession {
            inner: Mutex::new(Stepper {
                session,
                state: std::array::from_fn(|_| vec![0.0; n]),
            }),
            vehicles: vehicles.into_iter().map(Bound::unbind).collect(),
            variables: variables.map(Bound::unbind),
        })
    }

    /// One step at `time_s` from SUMO's subscription `results`: the `(vehicle, speed)` commands
    /// that changed since the previous step (every commanded vehicle at the first step; SUMO's
    /// setSpeed stays in force until replaced), or `None` when a platoon vehicle is missing from
    /// `results` (it left the simulation; nothing is recorded).
    fn step<'py>(
        &self,
        py: Python<'py>,
        results: &Bound<'py, PyDict>,
        time_s: f64,
    ) -> PyResult<Option<Bound<'py, PyList>>> {
        let mut guard = self.lock();
        let Stepper { session, state } = &mut *guard;
        for (i, id) in self.vehicles.iter().enumerate() {
            let Some(values) = results.get_item(id.bind(py))? else {
                return Ok(None);
            };
            let values = values.cast_into::<PyDict>()?;
            for (code, column) in self.variables.iter().zip(state.iter_mut()) {
                let value = values.get_item(code.bind(py))?.ok_or_else(|| {
                    Error::invalid(
                        "results",
                        format!("no variable {} for vehicle {}", code.bind(py), id.bind(py)),
                        "the subscription results of every platoon vehicle, with each of \
                         `variables`",
                    )
                })?;
                column[i] = value.extract::<f64>()?;
            }
        }
        let [positions, speeds, accelerations, fuel] = &*state;
        let state = PlatoonState {
            positions,
            speeds,
            accelerations,
            fuel_mg_per_s: fuel,
        };
        // The GIL stays held: a step costs microseconds, less than releasing it would.
        let commands = session.step(time_s, &state)?;
        let pairs = PyList::empty(py);
        for &i in commands.changed {
            pairs.append((self.vehicles[i].bind(py), commands.speeds[i]))?;
        }
        Ok(Some(pairs))
    }

    /// The leader's command of the last step (m/s), None before the first.
    #[getter]
    fn leader_command_mps(&self) -> Option<f64> {
        self.lock().session.leader_command()
    }

    /// The leader's deceleration while an urgent brake is in force (m/s²), else None.
    #[getter]
    fn leader_braking_mps2(&self) -> Option<f64> {
        self.lock().session.leader_braking()
    }

    /// The names of the record's columns, per vehicle and per step, in the order of
    /// :meth:`record`.
    #[classattr]
    #[allow(non_snake_case)]
    fn RECORD_COLUMNS() -> (Vec<&'static str>, Vec<&'static str>) {
        (vehicle_columns(), CONDITION_COLUMNS.to_vec())
    }

    /// The record so far: a dict of numpy arrays, shape (steps, vehicles) per vehicle column and
    /// (steps,) for the conditions.
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let guard = self.lock();
        let r = guard.session.record();
        let shape = (r.steps, r.vehicles);
        let out = PyDict::new(py);
        let grid = |v: &[f64]| {
            Array2::from_shape_vec(shape, v.to_vec()).expect("the record is steps × vehicles")
        };
        for (name, column) in VehicleColumns::FLOAT_NAMES.iter().zip(r.vehicle.floats()) {
            out.set_item(name, grid(column).into_pyarray(py))?;
        }
        out.set_item("beacon_delay_s", grid(&r.beacon_delay_s).into_pyarray(py))?;
        for (name, column) in VehicleColumns::FLAG_NAMES.iter().zip(r.vehicle.flags()) {
            let flags = Array2::from_shape_vec(shape, column.to_vec())
                .expect("the record is steps × vehicles");
            out.set_item(name, flags.into_pyarray(py))?;
        }
        let n: Vec<f64> = r.n_vehicles.iter().map(|&n| n as f64).collect();
        for (name, column) in CONDITION_COLUMNS
            .iter()
            .zip([&r.snr_db, &r.arrival_rate, &n])
        {
            out.set_item(name, PyArray1::from_slice(py, column))?;
        }
        Ok(out)
    }
}

/// Adds the session class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPlatoonSession>()
}
