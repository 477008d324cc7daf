//! The per-step record of a platoon session.

/// The per-step record of a run: one row per step, one column per vehicle (leader first), all
/// stored row-major (entry `step · vehicles + i`); the conditions once per step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// Number of platoon vehicles (columns).
    pub vehicles: usize,
    /// Number of steps recorded (rows).
    pub steps: usize,
    /// Front-bumper positions, m.
    pub position_m: Vec<f64>,
    /// Speeds, m/s.
    pub speed_mps: Vec<f64>,
    /// Accelerations, m/s².
    pub acceleration: Vec<f64>,
    /// Fuel consumption, mg/s.
    pub fuel_mg_per_s: Vec<f64>,
    /// Bumper-to-bumper gap to the predecessor, `x[i−1] − len[i−1] − x[i]`, m (NaN: leader).
    pub gap: Vec<f64>,
    /// `v[i] − v[i−1]`, m/s, > 0 when closing in (NaN: leader).
    pub closing_speed_mps: Vec<f64>,
    /// The controller's safe distance or desired spacing, m (NaN: leader, or no controller).
    pub safe_distance: Vec<f64>,
    /// The delay IDC used in its safe distance, s (NaN where none).
    pub delay_bound_s: Vec<f64>,
    /// The commanded speed, m/s (NaN for a vehicle the session does not command).
    pub commanded_speed_mps: Vec<f64>,
    /// Whether the controller braked the vehicle at its maximum for an emergency.
    pub emergency_braking: Vec<bool>,
    /// Whether IDC's safety guard overrode the band's command ([`Decision::guard_active`]).
    ///
    /// [`Decision::guard_active`]: crate::control::Decision::guard_active
    pub guard_active: Vec<bool>,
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
        let column = || Vec::with_capacity(cells);
        Record {
            vehicles,
            steps: 0,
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
            beacon_delay_s: column(),
            snr_db: Vec::with_capacity(steps),
            arrival_rate: Vec::with_capacity(steps),
            n_vehicles: Vec::with_capacity(steps),
        }
    }
}
