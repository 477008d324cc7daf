//! IDC's safety guarantee under arbitrary delays (issue 16, DESIGN §16): with the message-age
//! guard no follower comes closer than the guard margin (less the stop-step allowance b·dt²/8),
//! whatever the network does — heavy-tailed delays, lost messages, outages, reordering. The
//! trust-window guard of before and the paper's unguarded algorithm are run beside it to show
//! what the guarantee rests on.

mod common;

use _core::control::{
    safe_distance, Controller, Guard, Idc, IdcParams, PointMassPlatoon, StepInput,
};
use _core::rng::rng;
use common::{conditions, run_profile, step_input, Profile, LENGTH};
use proptest::prelude::*;
use rand::Rng;

/// Absolute tolerance on gaps, m: round-off of positions of a few km over a few thousand steps.
const GAP_TOL_M: f64 = 1e-9;

/// IDC with the given guard and otherwise default parameters on a fixed bound.
fn idc(guard: Guard, delay_bound_s: f64) -> Idc {
    let params = IdcParams {
        guard,
        ..IdcParams::default()
    };
    common::idc(params, delay_bound_s)
}

/// An interval in which some vehicles' messages are lost or held back.
#[derive(Debug, Clone)]
struct Outage {
    start_s: f64,
    duration_s: f64,
    /// Bit i set: vehicle i's messages are affected.
    vehicles: u8,
    /// Lost (never delivered) or delivered after the outage ends.
    lost: bool,
}

/// The message delays of a run, drawn per message: a heavy-tailed delay (Lomax, i.e. Pareto
/// type II: P(δ > x) = (1 + x/scale)^(−α); α ≤ 2 has infinite variance), independent losses,
/// and outages. Independent draws per message reorder them: a later beacon with a shorter delay
/// overtakes an earlier one.
#[derive(Debug, Clone)]
struct Network {
    scale_s: f64,
    alpha: f64,
    loss: f64,
    outages: Vec<Outage>,
}

impl Network {
    fn delay(&self, r: &mut impl Rng, vehicle: usize, t: f64) -> f64 {
        let u: f64 = r.random();
        let heavy = self.scale_s * ((1.0 - u).powf(-1.0 / self.alpha) - 1.0);
        for o in &self.outages {
            let hit = vehicle < 8 && o.vehicles & (1 << vehicle) != 0;
            if hit && t >= o.start_s && t < o.start_s + o.duration_s {
                return if o.lost {
                    f64::INFINITY
                } else {
                    o.start_s + o.duration_s - t + heavy
                };
            }
        }
        if r.random::<f64>() < self.loss {
            f64::INFINITY
        } else {
            heavy
        }
    }
}

fn network_strategy() -> impl Strategy<Value = Network> {
    let outage = (0.0f64..30.0, 0.5f64..5.0, any::<u8>(), any::<bool>()).prop_map(
        |(start_s, duration_s, vehicles, lost)| Outage {
            start_s,
            duration_s,
            vehicles,
            lost,
        },
    );
    (
        0.001f64..0.3,
        1.1f64..3.0,
        prop_oneof![Just(0.0), 0.0f64..0.5],
        prop::collection::vec(outage, 0..4),
    )
        .prop_map(|(scale_s, alpha, loss, outages)| Network {
            scale_s,
            alpha,
            loss,
            outages,
        })
}

/// Leader profiles with decelerations down to the maximum braking (often exactly it: emergency
/// stops) and accelerations up to 2 m/s².
fn profile_strategy() -> impl Strategy<Value = Profile> {
    let accel = prop_oneof![3 => -6.0f64..2.0, 1 => Just(-6.0)];
    prop::collection::vec((accel, 0.5f64..6.0), 2..7)
}

struct Outcome {
    /// Smallest bumper-to-bumper gap of each follower over the run, m.
    min_gap: Vec<f64>,
    /// Vehicle-steps in which the guard overrode the band.
    interventions: usize,
}

/// Runs IDC on a point-mass platoon ([`run_profile`]): every beacon and emergency delay is
/// drawn from `network`.
fn run(
    ctrl: &mut Idc,
    platoon: &mut PointMassPlatoon,
    profile: &Profile,
    dt: f64,
    network: &Network,
    leader_warns: bool,
    seed: u64,
) -> Outcome {
    let mut out = Outcome {
        min_gap: platoon.gaps(),
        interventions: 0,
    };
    let delay = |r: &mut _core::rng::Rng, i: usize, t: f64| network.delay(r, i, t);
    run_profile(
        ctrl,
        platoon,
        profile,
        dt,
        leader_warns,
        seed,
        delay,
        |d, platoon| {
            out.interventions += d.guard_active.iter().filter(|&&g| g).count();
            for (m, g) in out.min_gap.iter_mut().zip(platoon.gaps()) {
                *m = m.min(g);
            }
        },
    );
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// The guarantee (idc.rs module doc, docs/model.md): for any delays, a follower formed at a
    /// gap g0 ≥ guard margin behind a predecessor at the same speed never comes closer than
    /// min(g0, margin + b·dt²/8) − b·dt²/8 — so at least margin − b·dt²/8, and at least the
    /// margin once the formation gap passes the guard's own check. Nothing is assumed about the
    /// network; the predecessor brakes at most at max_brake.
    #[test]
    fn message_age_guard_keeps_the_margin_under_any_delays(
        n in 2usize..6,
        dt in prop::sample::select(vec![0.01, 0.02, 0.05, 0.1, 0.2]),
        speed in 0.0f64..36.0,
        bound_s in 0.0f64..0.5,
        gap_factors in prop::collection::vec(0.0f64..2.5, 5),
        profile in profile_strategy(),
        network in network_strategy(),
        leader_warns in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let params = IdcParams::default();
        let allowance = params.max_brake * dt * dt / 8.0;
        let s = safe_distance(speed, speed, bound_s + 2.0 * dt, 6.0, 6.0, params.standstill_m)
            .unwrap();
        // Many formation gaps sit at the margin, far inside S: only the guard protects them.
        let gaps: Vec<f64> = gap_factors[..n - 1]
            .iter()
            .map(|k| (k * s).max(params.guard_margin_m))
            .collect();
        let mut platoon = PointMassPlatoon::new(n, speed, &gaps, LENGTH).unwrap();
        let mut ctrl = idc(Guard::MessageAge, bound_s);
        let out = run(&mut ctrl, &mut platoon, &profile, dt, &network, leader_warns, seed);
        for (i, (&g0, &m)) in gaps.iter().zip(&out.min_gap).enumerate() {
            let floor = g0.min(params.guard_margin_m + allowance) - allowance;
            prop_assert!(
                m >= floor - GAP_TOL_M,
                "follower {}: min gap {} below {} (formation gap {}, dt {})",
                i + 1, m, floor, g0, dt
            );
        }
    }
}

/// The delay generator of the property test produces what it claims — heavy tails, losses,
/// outages and reordering — so the property is tested against them (a generator that quietly
/// delivered everything on time would make the property trivially true).
#[test]
fn delay_generator_covers_losses_outages_heavy_tails_and_reordering() {
    let net = Network {
        scale_s: 0.05,
        alpha: 1.5,
        loss: 0.05,
        outages: vec![Outage {
            start_s: 10.0,
            duration_s: 2.0,
            vehicles: 0b1,
            lost: false,
        }],
    };
    let dt = 0.01;
    let mut r = rng(7);
    let delays: Vec<f64> = (0..4000)
        .map(|k| net.delay(&mut r, 0, k as f64 * dt))
        .collect();
    let lost = delays.iter().filter(|d| d.is_infinite()).count();
    // Losses about 5 % outside the outage (3800 draws): far from 0 and from all.
    assert!((100..400).contains(&lost), "{lost} lost");
    // Heavy tail: some delays exceed 20× the scale (P = 21^−1.5 ≈ 1 %).
    assert!(delays.iter().any(|&d| d.is_finite() && d > 1.0));
    // Outage: a beacon sent inside it arrives no earlier than its end.
    for (k, &d) in delays.iter().enumerate().take(1200).skip(1000) {
        let t = k as f64 * dt;
        assert!(t + d >= 12.0 - 1e-9, "sent {t}, delay {d}");
    }
    // Reordering: some beacon sent later arrives strictly earlier than the one before it.
    let reordered = (1..delays.len())
        .filter(|&k| {
            let a = (k - 1) as f64 * dt + delays[k - 1];
            let b = k as f64 * dt + delays[k];
            b.is_finite() && b < a
        })
        .count();
    assert!(reordered > 100, "{reordered} reordered");
}

/// The DESIGN §16 case, deterministic: two vehicles at 25 m/s at the safe distance S for
/// D = 0.05 s; from t = 4 s every message (beacon and emergency) is 3 s late; the leader brakes
/// at 6 m/s² from t = 4.5 s to a stop and sends emergency messages (late as well).
fn design16_case(guard: Guard) -> Outcome {
    let (dt, d_bound, speed) = (0.1, 0.05, 25.0);
    let params = IdcParams {
        guard,
        ..IdcParams::default()
    };
    let s = safe_distance(
        speed,
        speed,
        d_bound + 2.0 * dt,
        params.max_brake,
        params.max_brake,
        params.standstill_m,
    )
    .unwrap();
    let mut platoon = PointMassPlatoon::new(2, speed, &[s], LENGTH).unwrap();
    let mut ctrl = idc(guard, d_bound);
    let mut min_gap = platoon.gaps();
    let mut interventions = 0;
    for k in 0..150 {
        let t = k as f64 * dt;
        // Within the bound before the outage, 3 s late from t = 4 s on.
        let delay = if t >= 4.0 - 1e-9 { 3.0 } else { d_bound };
        let v0 = platoon.speeds[0];
        let braking = t >= 4.5 - 1e-9;
        let leader_speed = if braking {
            (v0 - params.max_brake * dt).max(0.0)
        } else {
            v0
        };
        let warn = braking && leader_speed < v0;
        let d = platoon
            .step(
                &mut ctrl,
                dt,
                conditions(),
                leader_speed,
                &[delay; 2],
                &[warn, false],
                &[delay; 2],
            )
            .unwrap();
        interventions += d.guard_active.iter().filter(|&&g| g).count();
        min_gap[0] = min_gap[0].min(platoon.gaps()[0]);
    }
    Outcome {
        min_gap,
        interventions,
    }
}

/// DESIGN §16: the trust-window guard (every beacon within D + dt assumed) drives into the
/// leader under the outage; the message-age guard stops behind it, at no less than the margin.
#[test]
fn design16_outage_trust_window_collides_message_age_does_not() {
    let params = IdcParams::default();
    let allowance = params.max_brake * 0.1 * 0.1 / 8.0;
    let trust = design16_case(Guard::TrustWindow);
    let age = design16_case(Guard::MessageAge);
    eprintln!(
        "DESIGN §16 case: min gap trust-window {:.2} m, message-age {:.2} m \
         (message-age guard interventions: {})",
        trust.min_gap[0], age.min_gap[0], age.interventions
    );
    assert!(
        trust.min_gap[0] < 0.0,
        "trust window: expected contact, min gap {}",
        trust.min_gap[0]
    );
    assert!(
        age.min_gap[0] >= params.guard_margin_m - GAP_TOL_M,
        "message age: min gap {} below the margin",
        age.min_gap[0]
    );
    assert!(age.min_gap[0] >= params.guard_margin_m - allowance - GAP_TOL_M);
    assert!(
        age.interventions > 0,
        "the message-age guard must have acted"
    );
}

/// The paper's Algorithm 2 as published (guard "none") has only the band and the emergency
/// message: under the same outage the message arrives 3 s after the brake and the follower hits.
#[test]
fn design16_outage_unguarded_paper_algorithm_collides() {
    let none = design16_case(Guard::None);
    eprintln!(
        "DESIGN §16 case: min gap none (idc-paper) {:.2} m",
        none.min_gap[0]
    );
    assert!(
        none.min_gap[0] < 0.0,
        "expected contact without a guard, min gap {}",
        none.min_gap[0]
    );
    assert_eq!(none.interventions, 0, "no guard, no interventions");
}

/// D only sets the distance IDC plans with: in a cruise with every delay within D the band keeps
/// the gap and the message-age guard never has to act.
#[test]
fn guard_does_not_act_while_delays_stay_within_the_bound() {
    let (dt, d_bound, speed) = (0.1, 0.2, 20.0);
    let params = IdcParams::default();
    let s = safe_distance(speed, speed, d_bound + 2.0 * dt, 6.0, 6.0, 2.0).unwrap();
    let mut platoon = PointMassPlatoon::new(4, speed, &[1.05 * s; 3], LENGTH).unwrap();
    let mut ctrl = idc(Guard::MessageAge, d_bound);
    let mut r = rng(3);
    let mut steps_braking = 0;
    for k in 0..600 {
        // The leader weaves gently, ±0.5 m/s² in 4 s halves; delays uniform in [0, D].
        let a = if (k / 40) % 2 == 0 { -0.5 } else { 0.5 };
        let lead = platoon.speeds[0] + a * dt;
        let delays: Vec<f64> = (0..4).map(|_| r.random_range(0.0..=d_bound)).collect();
        let d = platoon
            .step(&mut ctrl, dt, conditions(), lead, &delays, &[], &delays)
            .unwrap();
        assert!(
            !d.guard_active.iter().any(|&g| g),
            "guard acted at step {k}: gaps {:?}",
            platoon.gaps()
        );
        steps_braking += d.acceleration[1..].iter().filter(|&&a| a < 0.0).count();
    }
    // The band did the work (the followers did follow the weave).
    assert!(steps_braking > 0);
    assert_eq!(
        params.guard,
        Guard::MessageAge,
        "message age is the default"
    );
}

/// A lost message (delay +inf) is accepted and never delivered: with every beacon of the
/// leader lost after formation the follower only knows the formation state, so the message-age
/// guard brakes it to a stop behind the point where the leader would stop braking at once.
#[test]
fn lost_beacons_are_never_delivered_and_the_follower_stops_short() {
    let (dt, speed) = (0.05, 30.0);
    let params = IdcParams::default();
    let mut platoon = PointMassPlatoon::new(2, speed, &[40.0], LENGTH).unwrap();
    let mut ctrl = idc(Guard::MessageAge, 0.05);
    let stop_point = platoon.positions[0] + speed * speed / (2.0 * params.max_brake) - LENGTH;
    for k in 0..400 {
        let delays = if k == 0 { [0.0; 2] } else { [f64::INFINITY; 2] };
        let d = platoon
            .step(&mut ctrl, dt, conditions(), speed, &delays, &[], &delays)
            .unwrap();
        // The perceived gap never moves on from the formation beacon's dead reckoning.
        assert!(d.gap[1].is_finite());
    }
    // The leader cruised on; the follower stopped behind the leader's worst-case stop point.
    assert_eq!(platoon.speeds[1], 0.0);
    assert!(platoon.positions[1] <= stop_point - params.guard_margin_m + 1e-9);
    // Far below the leader: it has driven away.
    assert!(platoon.gaps()[0] > 100.0);
}

/// Delays: +inf is a lost message; NaN and negative values are errors naming the field.
#[test]
fn step_input_accepts_lost_messages_and_rejects_nan_and_negative_delays() {
    let input = |beacon: &'static [f64], urgent: &'static [f64]| StepInput {
        beacon_delays_s: beacon,
        emergency_delays_s: urgent,
        ..step_input(
            &[0.0, -20.0],
            &[10.0, 10.0],
            &[0.0, 0.0],
            &[LENGTH, LENGTH],
            0.1,
        )
    };
    assert!(input(&[f64::INFINITY, 0.1], &[0.0, f64::INFINITY])
        .validate()
        .is_ok());
    for (beacon, urgent, name) in [
        (&[f64::NAN, 0.0][..], &[0.0, 0.0][..], "beacon_delays_s"),
        (&[-0.1, 0.0][..], &[0.0, 0.0][..], "beacon_delays_s"),
        (&[0.0, 0.0][..], &[f64::NAN, 0.0][..], "emergency_delays_s"),
        (
            &[0.0, 0.0][..],
            &[f64::NEG_INFINITY, 0.0][..],
            "emergency_delays_s",
        ),
    ] {
        let err = input(beacon, urgent).validate().unwrap_err().to_string();
        assert!(err.contains(name), "{err}");
        assert!(err.contains("inf"), "the valid range names +inf: {err}");
    }
    // A controller steps through a lost message.
    let mut ctrl = idc(Guard::MessageAge, 0.1);
    assert!(ctrl.step(&input(&[0.0, 0.0], &[])).is_ok());
    let lost = StepInput {
        time_s: 0.1,
        ..input(&[f64::INFINITY, f64::INFINITY], &[])
    };
    assert!(ctrl.step(&lost).is_ok());
}

/// The guard's names parse and print back; a bad name is an error naming `guard` and the valid
/// values.
#[test]
fn guard_names_round_trip_and_bad_names_are_rejected() {
    for g in [Guard::MessageAge, Guard::TrustWindow, Guard::None] {
        assert_eq!(g.name().parse::<Guard>().unwrap(), g);
        assert_eq!(g.to_string(), g.name());
    }
    assert_eq!("message-age".parse::<Guard>().unwrap(), Guard::MessageAge);
    assert_eq!("trust-window".parse::<Guard>().unwrap(), Guard::TrustWindow);
    assert_eq!("none".parse::<Guard>().unwrap(), Guard::None);
    let err = "messageage".parse::<Guard>().unwrap_err().to_string();
    for part in ["guard", "message-age", "trust-window", "none"] {
        assert!(err.contains(part), "{err}");
    }
}
