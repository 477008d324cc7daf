//! Closed-loop tests of the controllers on the point-mass platoon.

mod common;

use std::sync::Arc;

use _core::control::{
    safe_distance, Conditions, Controller, FnBound, Guard, Idc, IdcParams, NoForecast,
    PointMassPlatoon, Scdc, ScdcParams, SensorParams, Vcdc, VcdcParams,
};
use common::{conditions, idc, run_profile, step_input, Profile, LENGTH};
use proptest::prelude::*;
use rand::Rng as _;

const DT: f64 = 0.1;

struct Outcome {
    /// Smallest bumper-to-bumper gap over the run and all followers, m.
    min_gap: f64,
    /// Steps in which some follower braked at its maximum.
    emergency_steps: usize,
}

/// Runs IDC on a point-mass platoon ([`run_profile`] in steps of [`DT`]): every beacon and
/// emergency delay is drawn uniformly from `[lo, hi]` per vehicle and step.
fn run_idc(
    ctrl: &mut Idc,
    platoon: &mut PointMassPlatoon,
    profile: &Profile,
    (lo, hi): (f64, f64),
    leader_warns: bool,
    seed: u64,
) -> Outcome {
    let mut out = Outcome {
        min_gap: f64::INFINITY,
        emergency_steps: 0,
    };
    let delay = |r: &mut _core::rng::Rng, _: usize, _: f64| r.random_range(lo..=hi);
    run_profile(
        ctrl,
        platoon,
        profile,
        DT,
        leader_warns,
        seed,
        delay,
        |d, platoon| {
            if d.emergency_braking.iter().any(|&b| b) {
                out.emergency_steps += 1;
            }
            for g in platoon.gaps() {
                out.min_gap = out.min_gap.min(g);
            }
        },
    );
    out
}

fn profile_strategy() -> impl Strategy<Value = Profile> {
    // Decelerations down to the maximum braking (6 m/s²), accelerations up to 2 m/s².
    prop::collection::vec((-6.0f64..2.0, 0.5f64..6.0), 2..8)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// With every message delay at most the bound D, no follower ever comes closer than the
    /// guard margin: the guarantee holds for any leader braking at most at max_brake, whether or
    /// not it warns its follower with emergency messages.
    #[test]
    fn idc_never_collides_when_delays_stay_within_the_bound(
        n in 2usize..7,
        speed in 0.0f64..30.0,
        bound_s in 0.0f64..0.6,
        gap_factors in prop::collection::vec(0.0f64..2.5, 6),
        profile in profile_strategy(),
        leader_warns in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let params = IdcParams::default();
        let s = safe_distance(speed, speed, bound_s + 2.0 * DT, 6.0, 6.0, params.standstill_m)
            .unwrap();
        // Any start the guard can hold: at equal speeds, braking at once keeps the gap, so every
        // gap above the guard margin (plus the last-step allowance b·dt²/8) will do — many start
        // well inside S, where only the guard, not the band, stands between them and a crash.
        let floor = params.guard_margin_m + params.max_brake * DT * DT / 8.0 + 1e-6;
        let gaps: Vec<f64> = gap_factors[..n - 1].iter().map(|k| (k * s).max(floor)).collect();
        let mut platoon = PointMassPlatoon::new(n, speed, &gaps, LENGTH).unwrap();
        let mut ctrl = idc(params, bound_s);
        let out = run_idc(&mut ctrl, &mut platoon, &profile, (0.0, bound_s), leader_warns, seed);
        prop_assert!(
            out.min_gap >= params.guard_margin_m - 1e-9,
            "min gap {} below the guard margin", out.min_gap
        );
    }

    /// Whatever the state, IDC, SCDC and VCDC command speeds in [0, v_max].
    #[test]
    fn commanded_speeds_stay_within_limits(
        speeds in prop::collection::vec(0.0f64..40.0, 4),
        gaps in prop::collection::vec(0.0f64..80.0, 3),
        accels in prop::collection::vec(-6.0f64..3.0, 4),
        seed in any::<u64>(),
    ) {
        let mut positions = vec![0.0; 4];
        for i in 1..4 {
            positions[i] = positions[i - 1] - LENGTH - gaps[i - 1];
        }
        let lengths = [LENGTH; 4];
        let input = step_input(&positions, &speeds, &accels, &lengths, DT);
        let sensor = SensorParams {
            seed,
            ..SensorParams::default()
        };
        let mut controllers: Vec<Box<dyn Controller>> = vec![
            Box::new(idc(IdcParams::default(), 0.1)),
            Box::new(Scdc::new(ScdcParams { sensor, ..ScdcParams::default() }).unwrap()),
            Box::new(Vcdc::new(VcdcParams { sensor, ..VcdcParams::default() }).unwrap()),
        ];
        for c in &mut controllers {
            let d = c.step(&input).unwrap();
            prop_assert_eq!(d.speed[0], speeds[0]);
            for &v in &d.speed[1..] {
                prop_assert!((0.0..=36.0).contains(&v), "commanded speed {}", v);
            }
        }
    }
}

/// With delays far above the bound, a hard brake of the leader causes a collision under the
/// trust-window guard (it trusts every delay to be ≤ D); the default message-age guard, which
/// trusts no delay, keeps the margin.
#[test]
fn idc_collides_when_delays_exceed_the_bound() {
    let params = IdcParams::default();
    let (bound_s, speed) = (0.05, 25.0);
    let s = safe_distance(speed, speed, bound_s + 2.0 * DT, 6.0, 6.0, 2.0).unwrap();
    let profile: Profile = vec![(0.0, 3.0), (-6.0, 5.0)];

    // IDC with `params` on a two-vehicle platoon formed at S, every delay drawn from `delays`.
    let run = |params: IdcParams, delays: (f64, f64)| {
        let mut platoon = PointMassPlatoon::new(2, speed, &[s], LENGTH).unwrap();
        let mut ctrl = idc(params, bound_s);
        run_idc(&mut ctrl, &mut platoon, &profile, delays, true, 1)
    };

    // Within the bound: safe.
    let out = run(params, (0.0, bound_s));
    assert!(out.min_gap >= params.guard_margin_m, "{}", out.min_gap);
    assert!(
        out.emergency_steps > 0,
        "the follower must have braked at its maximum"
    );

    // Every message takes 1.5 s, thirty times the bound: the follower learns of the brake late.
    let trusting = IdcParams {
        guard: Guard::TrustWindow,
        ..params
    };
    let out = run(trusting, (1.5, 1.5));
    assert!(
        out.min_gap < 0.0,
        "expected a collision, min gap {}",
        out.min_gap
    );
    let out = run(params, (1.5, 1.5));
    assert!(out.min_gap >= params.guard_margin_m, "{}", out.min_gap);
}

/// An emergency message makes the follower brake at its maximum in the first step after the
/// message's delay, and the follower relays it.
#[test]
fn emergency_message_triggers_max_braking_after_its_delay() {
    let params = IdcParams::default();
    let speed = 20.0;
    let s = safe_distance(speed, speed, 0.3 + 2.0 * DT, 6.0, 6.0, 2.0).unwrap();
    let mut platoon = PointMassPlatoon::new(3, speed, &[1.5 * s, 1.5 * s], LENGTH).unwrap();
    let mut ctrl = idc(params, 0.3);
    let none = [false; 3];
    // Beacons slow (0.3 s), the emergency fast (0.05 s): the follower learns from the message.
    let beacons = [0.3; 3];
    let urgent = [0.05; 3];
    let emergency = [true, false, false];
    // Step 0: the leader starts braking and sends the message.
    let d0 = platoon
        .step(
            &mut ctrl,
            DT,
            conditions(),
            speed - 0.6,
            &beacons,
            &emergency,
            &urgent,
        )
        .unwrap();
    assert!(!d0.emergency_braking[1]);
    // Step 1 (t = 0.1 ≥ 0.05): follower 1 brakes at the maximum; its relay reaches follower 2 a
    // step later.
    let v1 = platoon.speeds[1];
    let d1 = platoon
        .step(
            &mut ctrl,
            DT,
            conditions(),
            speed - 1.2,
            &beacons,
            &emergency,
            &urgent,
        )
        .unwrap();
    assert!(d1.emergency_braking[1]);
    assert!((d1.acceleration[1] + params.max_brake).abs() < 1e-9);
    assert!((d1.speed[1] - (v1 - params.max_brake * DT)).abs() < 1e-9);
    let d2 = platoon
        .step(
            &mut ctrl,
            DT,
            conditions(),
            speed - 1.8,
            &beacons,
            &none,
            &urgent,
        )
        .unwrap();
    assert!(d2.emergency_braking[2]);
}

/// The mapping bands: below k1·S decelerate at A_d, inside [k1·S, k2·S] hold, above k2·S
/// accelerate at A_a (equal speeds, so the projected gap is the gap).
#[test]
fn mapping_bands() {
    let params = IdcParams {
        k1: 1.2,
        k2: 1.5,
        ..IdcParams::default()
    };
    let (v, bound_s) = (15.0, 0.2);
    let s = safe_distance(v, v, bound_s + 2.0 * DT, 6.0, 6.0, params.standstill_m).unwrap();
    for (factor, expected) in [
        (1.19, params.decel),
        (1.2, 0.0),
        (1.35, 0.0),
        (1.5, 0.0),
        (1.51, params.accel),
    ] {
        let gap = factor * s;
        let (positions, speeds) = ([0.0, -LENGTH - gap], [v, v]);
        let input = step_input(&positions, &speeds, &[0.0, 0.0], &[LENGTH, LENGTH], DT);
        let d = idc(params, bound_s).step(&input).unwrap();
        assert!((d.safe_distance[1] - s).abs() < 1e-9);
        assert!((d.gap[1] - gap).abs() < 1e-9);
        assert!(
            (d.acceleration[1] - expected).abs() < 1e-9,
            "gap {factor}·S: acceleration {} expected {expected}",
            d.acceleration[1]
        );
        assert!(d.gap[0].is_nan() && d.safe_distance[0].is_nan() && d.delay_bound[0].is_nan());
        assert_eq!(d.speed[0], v);
    }
}

/// The paper's stability case: 6 vehicles, 10 m gaps at 7.5 m/s; at t = 2 s the channel worsens
/// and the safe distance rises to 11.5 m. Every gap settles inside its band [k1·S, k2·S].
#[test]
fn paper_stability_scenario_settles_inside_the_band() {
    let v = 7.5;
    // D + 2·dt such that S = s0 + D_r·v: 10 m before, 11.5 m after.
    let good = 8.0 / v - 2.0 * DT;
    let bad = 9.5 / v - 2.0 * DT;
    let bound = FnBound(move |c: &Conditions| Ok(if c.snr_db >= 15.0 { good } else { bad }));
    // The paper's mapping (default) and the optional projection on zero relative speed.
    let mut settled = Vec::new();
    for (k2, project) in [1.05, 1.1, 1.2]
        .into_iter()
        .flat_map(|k| [(k, false), (k, true)])
    {
        let params = IdcParams {
            k2,
            project_relative_speed: project,
            ..IdcParams::default()
        };
        let mut ctrl = Idc::new(params, Arc::new(bound.clone()), Box::new(NoForecast)).unwrap();
        let mut platoon = PointMassPlatoon::new(6, v, &[10.0; 5], LENGTH).unwrap();
        let steps = (60.0 / DT) as usize;
        let mut last_outside = 0.0;
        let mut last = None;
        for k in 0..steps {
            let t = k as f64 * DT;
            let c = Conditions::new(if t < 2.0 { 20.0 } else { 10.0 }, 10.0, 6).unwrap();
            let d = platoon.step(&mut ctrl, DT, c, v, &[], &[], &[]).unwrap();
            assert!(
                !d.emergency_braking.iter().any(|&b| b),
                "no emergency braking at t={t}"
            );
            let gaps = platoon.gaps();
            let inside = (1..6).all(|i| {
                let s = d.safe_distance[i];
                gaps[i - 1] >= params.k1 * s && gaps[i - 1] <= params.k2 * s
            });
            if !inside {
                last_outside = t;
            }
            last = Some(d);
        }
        let last = last.unwrap();
        // Settled (speeds back to v), every follower's safe distance is the formula's with the
        // case's inputs: S = v²/(2b) + D·v − v²/(2b) + s0 = s0 + D·v, D = bound + 2·dt.
        let expected_s = params.standstill_m + (bad + 2.0 * DT) * v;
        for i in 1..6 {
            assert!(
                (last.safe_distance[i] - expected_s).abs() < 0.05,
                "k2 = {k2}, projection {project}: follower {i} has S = {} m, the formula {expected_s} m",
                last.safe_distance[i]
            );
        }
        // The paper's claim (docs/model.md): for k2 ≤ 1.1 every gap is inside its band within
        // 20 s; a lower k2 settles faster (checked across k2 below).
        assert!(
            k2 > 1.1 || last_outside <= 20.0,
            "k2 = {k2}, projection {project}: a gap was outside its band at t = {last_outside} s"
        );
        assert!(
            last_outside < 40.0,
            "k2 = {k2}, projection {project}: not settled by t = {last_outside} s"
        );
        settled.push((k2, project, last_outside));
        eprintln!(
            "k2 = {k2}, projection {project}: every gap inside its band from t = {last_outside:.1} s on"
        );
    }
    for project in [false, true] {
        let times: Vec<f64> = settled
            .iter()
            .filter(|r| r.1 == project)
            .map(|r| r.2)
            .collect();
        assert!(
            times.windows(2).all(|w| w[0] < w[1]),
            "projection {project}: a lower k2 does not settle faster: {times:?}"
        );
    }
}

/// Spacing errors of the true gaps against r + h·v for each follower (deterministic radar).
fn spacing_error_energy(ctrl: &mut dyn Controller, headway: f64, r: f64) -> Vec<f64> {
    let (n, v) = (6, 20.0);
    let gap = r + headway * v;
    let mut platoon = PointMassPlatoon::new(n, v, &vec![gap; n - 1], LENGTH).unwrap();
    let mut energy = vec![0.0; n - 1];
    // Leader: −0.5 m/s² for 4 s, back up at +0.5 m/s² for 4 s, then cruise.
    let profile = [(0.0, 1.0), (-0.5, 4.0), (0.5, 4.0), (0.0, 40.0)];
    for (a, dur) in profile {
        for _ in 0..(dur / DT).round() as usize {
            let lead = platoon.speeds[0] + a * DT;
            platoon
                .step(ctrl, DT, conditions(), lead, &[], &[], &[])
                .unwrap();
            let gaps = platoon.gaps();
            for i in 1..n {
                let e = gaps[i - 1] - (r + headway * platoon.speeds[i]);
                energy[i - 1] += e * e * DT;
            }
        }
    }
    energy
}

/// The linearised ‖Γ‖∞ ≤ 1 of the chosen gains shows in simulation: the energy of the spacing
/// error does not grow down the platoon.
#[test]
fn scdc_and_vcdc_are_string_stable_in_simulation() {
    let sensor = SensorParams {
        sigma_gap_m: 0.0,
        sigma_speed_ms: 0.0,
        ..SensorParams::default()
    };
    let scdc = ScdcParams {
        sensor,
        ..ScdcParams::default()
    };
    let vcdc = VcdcParams {
        sensor,
        ..VcdcParams::default()
    };
    let cases: Vec<(&str, Box<dyn Controller>, f64, f64)> = vec![
        (
            "SCDC",
            Box::new(Scdc::new(scdc).unwrap()),
            scdc.sensor.headway_s,
            scdc.sensor.standstill_m,
        ),
        (
            "VCDC",
            Box::new(Vcdc::new(vcdc).unwrap()),
            vcdc.sensor.headway_s,
            vcdc.sensor.standstill_m,
        ),
    ];
    for (name, mut ctrl, h, r) in cases {
        let energy = spacing_error_energy(ctrl.as_mut(), h, r);
        eprintln!("{name}: spacing-error energy per follower {energy:?}");
        assert!(
            energy[0] > 1e-3,
            "{name}: the perturbation must reach the first follower"
        );
        for w in energy.windows(2) {
            assert!(
                w[1] <= w[0],
                "{name}: spacing-error energy grows: {energy:?}"
            );
        }
    }
}

/// Two vehicles under VCDC (noise off): the predecessor starts at `v_pred`, `gap` ahead of the
/// follower at `v`, and after `brake_at_s` brakes at `brake` to a stop; returns the smallest
/// bumper-to-bumper gap over `horizon_s`.
fn vcdc_min_gap(v: f64, v_pred: f64, gap: f64, brake_at_s: f64, brake: f64, horizon_s: f64) -> f64 {
    let params = VcdcParams {
        sensor: SensorParams {
            sigma_gap_m: 0.0,
            sigma_speed_ms: 0.0,
            ..SensorParams::default()
        },
        ..VcdcParams::default()
    };
    let mut ctrl = Vcdc::new(params).unwrap();
    let mut platoon = PointMassPlatoon::new(2, v, &[gap], LENGTH).unwrap();
    platoon.speeds[0] = v_pred;
    let mut min_gap = gap;
    for k in 0..(horizon_s / DT).round() as usize {
        let t = k as f64 * DT;
        let lead = platoon.speeds[0];
        let lead = if t >= brake_at_s {
            (lead - brake * DT).max(0.0)
        } else {
            lead
        };
        platoon
            .step(&mut ctrl, DT, conditions(), lead, &[], &[], &[])
            .unwrap();
        min_gap = min_gap.min(platoon.gaps()[0]);
    }
    min_gap
}

/// The two situations of VCDC's contacts in the merge bottleneck: a stopped queue at the end of
/// the acceleration lane found 112 m ahead at 36 m/s (the linear law starts braking only at
/// 110 m), and a predecessor 65 m ahead at 35.6 m/s that brakes at b to a stop (the linear law
/// first accelerates on the spacing surplus). The braking constraint stops the follower short.
#[test]
fn vcdc_stops_behind_a_stopped_or_hard_braking_predecessor() {
    let stopped = vcdc_min_gap(36.0, 0.0, 112.0, 0.0, 0.0, 30.0);
    let braking = vcdc_min_gap(35.6, 35.6, 65.0, 0.0, 6.0, 30.0);
    eprintln!("VCDC min gap: stopped queue {stopped:.2} m, hard brake {braking:.2} m");
    assert!(stopped > 0.0, "contact behind a stopped queue: {stopped} m");
    assert!(braking > 0.0, "contact behind a hard brake: {braking} m");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// From any start at or below VCDC's safe speed, whatever the predecessor brakes (at most b,
    /// from any moment, down to a stop), the follower never touches it.
    #[test]
    fn vcdc_never_collides_from_a_safe_start(
        v_pred in 0.0f64..36.0,
        v_share in 0.0f64..=1.0,
        gap in 0.5f64..150.0,
        brake_at_s in 0.0f64..10.0,
        brake in 0.5f64..=6.0,
    ) {
        let params = VcdcParams::default();
        let v = (v_share * params.safe_speed(gap, v_pred)).min(params.sensor.v_max);
        let min_gap = vcdc_min_gap(v, v_pred, gap, brake_at_s, brake, 60.0);
        prop_assert!(min_gap > 0.0, "contact: min gap {} from v = {}", min_gap, v);
    }
}

/// Small condition predictors of Markov `order` (4 levels, 8 hidden units, 30 epochs; SNR in
/// [0, 30] dB, load in [0, 20], vehicles in [1, 9]) fitted on these series.
fn fitted_predictors(
    order: usize,
    snr: &[f64],
    rate: &[f64],
    n: &[f64],
) -> _core::predict::ConditionPredictors {
    use _core::predict::{ConditionPredictors, PredictorConfig};

    let small = |low: f64, high: f64| {
        let mut c = PredictorConfig::new(low, high);
        c.order = order;
        c.levels = 4;
        c.hidden = vec![8];
        c.train.epochs = 30;
        c
    };
    let mut predictors =
        ConditionPredictors::new(small(0.0, 30.0), small(0.0, 20.0), small(1.0, 9.0)).unwrap();
    predictors.fit_series(snr, rate, n).unwrap();
    predictors
}

/// With the Markov predictor wired in, IDC's delay bound is never shorter than without it, and
/// it is longer ahead of the channel's regular dips (the predictor has learnt them).
#[test]
fn predictor_forecast_lengthens_the_bound_ahead_of_learnt_dips() {
    use _core::control::PredictorForecast;

    // SNR: 40 steps at 22 dB, then 10 steps at 7 dB, repeated; load and vehicle count constant.
    let snr_at = |k: usize| if k % 50 < 40 { 22.0 } else { 7.0 };
    let snr: Vec<f64> = (0..1000).map(snr_at).collect();
    let predictors = fitted_predictors(1, &snr, &[10.0; 1000], &[6.0; 1000]);
    let forecast = PredictorForecast::new(predictors, 0.05).unwrap();
    // The bound falls with the SNR: 0.1 s at 22 dB or more, 0.4 s below 15 dB.
    let bound = Arc::new(FnBound(|c: &Conditions| {
        Ok(if c.snr_db >= 15.0 { 0.1 } else { 0.4 })
    }));
    let params = IdcParams {
        horizon_s: 1.0,
        ..IdcParams::default()
    };
    let mut with = Idc::new(params, bound.clone(), Box::new(forecast)).unwrap();
    let mut without = Idc::new(params, bound, Box::new(NoForecast)).unwrap();
    let (mut a, mut b) = (
        PointMassPlatoon::new(2, 15.0, &[40.0], LENGTH).unwrap(),
        PointMassPlatoon::new(2, 15.0, &[40.0], LENGTH).unwrap(),
    );
    let mut longer = 0;
    for k in 0..200 {
        let c = Conditions::new(snr_at(k), 10.0, 6).unwrap();
        let dw = a.step(&mut with, DT, c, 15.0, &[], &[], &[]).unwrap();
        let dn = b.step(&mut without, DT, c, 15.0, &[], &[], &[]).unwrap();
        assert!(dw.delay_bound[1] >= dn.delay_bound[1], "step {k}");
        if dw.delay_bound[1] > dn.delay_bound[1] {
            longer += 1;
            // Only while the channel is still good, i.e. ahead of a dip.
            assert!(snr_at(k) > 15.0, "step {k}");
        }
    }
    assert!(longer > 0, "the forecast never anticipated a dip");
    eprintln!("forecast lengthened the bound in {longer} of 200 steps");
}

/// The forecaster remembers its roll-outs by their inputs, in a memo shared with its copies
/// (the per-platoon controllers of the SUMO plugin): on a history that holds, changes, returns
/// to earlier values and changes horizon, every answer of the forecaster and of a copy that
/// sees another, shifted history equals that of a fresh forecaster (which has nothing kept).
#[test]
fn predictor_forecast_kept_answer_equals_a_fresh_roll_out() {
    use _core::control::{ConditionForecast, PredictorForecast};

    let snr_at = |k: usize| if k % 50 < 40 { 22.0 } else { 7.0 };
    let rate_at = |k: usize| if k % 30 < 20 { 4.0 } else { 12.0 };
    let n_at = |k: usize| if k % 70 < 50 { 6.0 } else { 8.0 };
    let snr: Vec<f64> = (0..1000).map(snr_at).collect();
    let rate: Vec<f64> = (0..1000).map(rate_at).collect();
    let n: Vec<f64> = (0..1000).map(n_at).collect();
    let predictors = fitted_predictors(2, &snr, &rate, &n);
    let kept = PredictorForecast::new(predictors.clone(), 0.05).unwrap();
    let copy = kept.boxed_clone();
    let mut history = Vec::new();
    let mut shifted = Vec::new();
    let mut differing = 0;
    for k in 0..300 {
        history.push(Conditions::new(snr_at(k), rate_at(k), n_at(k) as usize).unwrap());
        shifted
            .push(Conditions::new(snr_at(k + 13), rate_at(k + 7), n_at(k + 3) as usize).unwrap());
        let horizon = if k % 97 < 60 { 1.0 } else { 2.5 };
        let fresh = PredictorForecast::new(predictors.clone(), 0.05).unwrap();
        let a = kept.worst(&history, DT, horizon).unwrap();
        let b = fresh.worst(&history, DT, horizon).unwrap();
        assert_eq!(a, b, "step {k}");
        let c = copy.worst(&shifted, DT, horizon).unwrap();
        let d = fresh.worst(&shifted, DT, horizon).unwrap();
        assert_eq!(c, d, "step {k}, the copy");
        if b != *history.last().unwrap() {
            differing += 1;
        }
    }
    // The forecast is not trivially the current conditions (the comparison has content).
    assert!(
        differing > 0,
        "the forecast never differed from the present"
    );
}
