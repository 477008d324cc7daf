//! The per-step records: of a platoon session ([`Record`]) and, sharing its per-vehicle
//! columns ([`VehicleColumns`]), of a traffic session
//! ([`TrafficRecord`](crate::control::TrafficRecord)).

/// What both records keep per vehicle and step, one entry per row, all columns of one length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VehicleColumns {
    /// Position (front bumper; the odometer in traffic), m.
    pub position_m: Vec<f64>,
    /// Speed, m/s.
    pub speed_mps: Vec<f64>,
    /// Acceleration, m/s².
    pub acceleration: Vec<f64>,
    /// Fuel consumption, mg/s.
    pub fuel_mg_per_s: Vec<f64>,
    /// Bumper-to-bumper gap to the predecessor, `x[i−1] − len[i−1] − x[i]`, m (NaN: none, as
    /// for a platoon leader or a vehicle with no leader within range).
    pub gap: Vec<f64>,
    /// Own speed − predecessor's, `v[i] − v[i−1]`, m/s, > 0 when closing in (NaN: none).
    pub closing_speed_mps: Vec<f64>,
    /// The controller's safe distance or desired spacing, m (NaN: leader, free, or no
    /// controller).
    pub safe_distance: Vec<f64>,
    /// The delay IDC used in its safe distance, s (NaN where none).
    pub delay_bound_s: Vec<f64>,
    /// The commanded speed, m/s (NaN for a vehicle not commanded: left to the simulator).
    pub commanded_speed_mps: Vec<f64>,
    /// Whether the controller braked the vehicle at its maximum for an emergency.
    pub emergency_braking: Vec<bool>,
    /// Whether IDC's safety guard overrode the band's command ([`Decision::guard_active`]).
    ///
    /// [`Decision::guard_active`]: crate::control::Decision::guard_active
    pub guard_active: Vec<bool>,
}

impl VehicleColumns {
    /// Names of the number columns, in the order of [`VehicleColumns::floats`].
    pub const FLOAT_NAMES: [&'static str; 9] = [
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

    /// Names of the flag columns, in the order of [`VehicleColumns::flags`].
    pub const FLAG_NAMES: [&'static str; 2] = ["emergency_braking", "guard_active"];

    /// Columns with room for `cells` rows.
    pub fn with_capacity(cells: usize) -> VehicleColumns {
        let column = || Vec::with_capacity(cells);
        VehicleColumns {
            position_m: column(),
            speed_mps: column(),
            acceleration: column(),
            fuel_mg_per_s: column(),
            gap: column(),
            closing_speed_mps: column(),
            safe_distance: column(),
            delay_bound_s: column(),
            commanded_speed_mps: column(),
            emergency_braking: Vec::with_capacity(cells),
            guard_active: Vec::with_capacity(cells),
        }
    }

    /// The number columns, named by [`VehicleColumns::FLOAT_NAMES`].
    pub fn floats(&self) -> [&[f64]; 9] {
        [
            &self.position_m,
            &self.speed_mps,
            &self.acceleration,
            &self.fuel_mg_per_s,
            &self.gap,
            &self.closing_speed_mps,
            &self.safe_distance,
            &self.delay_bound_s,
            &self.commanded_speed_mps,
        ]
    }

    /// The flag columns, named by [`VehicleColumns::FLAG_NAMES`].
    pub fn flags(&self) -> [&[bool]; 2] {
        [&self.emergency_braking, &self.guard_active]
    }
}

/// The per-step record of a run: one row per step, one column per vehicle (leader first), all
/// stored row-major (entry `step · vehicles + i`); the conditions once per step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// Number of platoon vehicles (columns).
    pub vehicles: usize,
    /// Number of steps recorded (rows).
    pub steps: usize,
    /// The measurements and decisions per vehicle and step (the gap and closing speed NaN for
    /// the leader; the commands NaN but the leader's without a controller).
    pub vehicle: VehicleColumns,
    /// The delay of the beacon the vehicle sent this step, s, after losses (+inf: lost; 0
    /// without delay pools; NaN without a controller, when no beacon is sent).
    pub beacon_delay_s: Vec<f64>,
    /// Mean SNR in force, dB (one per step).
    pub snr_db: Vec<f64>,
    /// Packets/s per vehicle in force (one per step).
    pub arrival_rate: Vec<f64>,
    /// Vehicles sharing the channel in force (one per step).
    pub n_vehicles: Vec<usize>,
}

impl Record {
    pub(super) fn with_capacity(vehicles: usize, steps: usize) -> Record {
        let cells = vehicles.saturating_mul(steps);
        Record {
            vehicles,
            steps: 0,
            vehicle: VehicleColumns::with_capacity(cells),
            beacon_delay_s: Vec::with_capacity(cells),
            snr_db: Vec::with_capacity(steps),
            arrival_rate: Vec::with_capacity(steps),
            n_vehicles: Vec::with_capacity(steps),
        }
    }
}
