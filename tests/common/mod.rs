//! What the closed-loop controller tests (`control.rs`, `idc_safety.rs`) share: the network
//! conditions and vehicle length they run with, IDC on a fixed delay bound, a step input, and
//! the point-mass loop that drives a platoon through a leader profile.

// Each test crate that includes this module uses only part of it.
#![allow(dead_code)]

use std::sync::Arc;

use _core::control::{
    Conditions, Decision, EmergencyRouting, FixedBound, Idc, IdcParams, NoForecast,
    PointMassPlatoon, StepInput,
};
use _core::rng::{rng, Rng};

/// Vehicle length, m.
pub const LENGTH: f64 = 4.5;

/// The conditions every step runs with: 20 dB, 10 packets/s, 6 vehicles.
pub fn conditions() -> Conditions {
    Conditions::new(20.0, 10.0, 6).unwrap()
}

/// IDC with `params` on a fixed delay bound `delay_bound_s`, without forecast.
pub fn idc(params: IdcParams, delay_bound_s: f64) -> Idc {
    Idc::new(
        params,
        Arc::new(FixedBound::new(delay_bound_s).unwrap()),
        Box::new(NoForecast),
    )
    .unwrap()
}

/// One step's input at time 0 with step `dt_s` and [`conditions`]: no delays, no emergency
/// messages, emergency routing to the follower.
pub fn step_input<'a>(
    positions: &'a [f64],
    speeds: &'a [f64],
    accelerations: &'a [f64],
    lengths: &'a [f64],
    dt_s: f64,
) -> StepInput<'a> {
    StepInput {
        positions,
        speeds,
        accelerations,
        lengths,
        time_s: 0.0,
        dt_s,
        conditions: conditions(),
        beacon_delays_s: &[],
        emergency: &[],
        emergency_delays_s: &[],
        emergency_routing: EmergencyRouting::Follower,
        emergency_receive_delays_s: &[],
    }
}

/// A leader profile: piecewise-constant accelerations (m/s², s).
pub type Profile = Vec<(f64, f64)>;

/// Runs `ctrl` on `platoon` in steps of `dt`: the leader follows `profile` (speed clipped to
/// [0, v_max]) and, if `leader_warns`, broadcasts an emergency message whenever it brakes harder
/// than the comfortable deceleration. Every step draws the beacon delays, then the emergency
/// delays, of vehicles 0..n as `delay(rng, vehicle, time_s)` from one generator seeded `seed`,
/// and shows the decision and the platoon after the step to `observe`.
#[allow(clippy::too_many_arguments)]
pub fn run_profile(
    ctrl: &mut Idc,
    platoon: &mut PointMassPlatoon,
    profile: &Profile,
    dt: f64,
    leader_warns: bool,
    seed: u64,
    mut delay: impl FnMut(&mut Rng, usize, f64) -> f64,
    mut observe: impl FnMut(&Decision, &PointMassPlatoon),
) {
    let p = *ctrl.params();
    let n = platoon.len();
    let mut r = rng(seed);
    for &(accel, duration) in profile {
        for _ in 0..(duration / dt).round() as usize {
            let t = platoon.time_s;
            let v0 = platoon.speeds[0];
            let leader_speed = (v0 + accel * dt).clamp(0.0, p.v_max);
            let mut emergency = vec![false; n];
            emergency[0] = leader_warns && (leader_speed - v0) / dt < p.decel;
            let beacons: Vec<f64> = (0..n).map(|i| delay(&mut r, i, t)).collect();
            let urgent: Vec<f64> = (0..n).map(|i| delay(&mut r, i, t)).collect();
            let d = platoon
                .step(
                    ctrl,
                    dt,
                    conditions(),
                    leader_speed,
                    &beacons,
                    &emergency,
                    &urgent,
                )
                .unwrap();
            observe(&d, platoon);
        }
    }
}
