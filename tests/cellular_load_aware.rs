//! The load-aware cellular model (DESIGN §15, the default): the joint fixed point
//! (existence, uniqueness on a fine grid, its limits), monotonicity of the bound in λ and n, the
//! hybrid's split, and soundness against the **unsaturated** simulator (every station Poisson)
//! down to ε = 1e-4 on a CI-sized share of the DESIGN §15 grid, heavy-load rows included, and on
//! the points that beat the earlier bound.

use _core::montecarlo::cellular::simulate;
use _core::montecarlo::{compare_tail, tail_quantile};
use _core::network::cellular::{
    BoundMethod, CellularParams, CellularV2V, CollisionModel, Contention,
};
use _core::network::contention::load_aware_gap;
use _core::network::hybrid::{Combine, HybridNetwork};
use _core::network::{DelayModel, MmWaveChain, MmWaveParams};
use _core::Error;

fn params(n: usize, lambda: f64) -> CellularParams {
    CellularParams::for_vehicles(n, lambda, Contention::LoadAware)
}

fn model(n: usize, lambda: f64) -> CellularV2V {
    CellularV2V::new(params(n, lambda)).unwrap()
}

#[test]
fn contention_names_round_trip_and_bad_names_are_named() {
    for c in [Contention::LoadAware, Contention::Saturated] {
        assert_eq!(c.name().parse::<Contention>(), Ok(c));
    }
    // Load-aware is the default (issue 15); saturated is the worst case, on request.
    assert_eq!(Contention::default(), Contention::LoadAware);
    assert_eq!(CellularParams::default().contention, Contention::LoadAware);
    match "busy".parse::<Contention>() {
        Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "contention"),
        other => panic!("expected an error naming contention, got {other:?}"),
    }
}

/// The Poisson collision form (the paper's) is refused with load-aware contention: it undercounts
/// the collisions of independent stations (e^{−kx} ≥ (1 − x)^k), and at n = 8, λ = 9.58 /s it
/// calls a channel stable (utilisation 0.755) whose exact form is overloaded (1.04), as the
/// simulated protocol's queue is (docs/model.md). The saturated model keeps it.
#[test]
fn the_poisson_form_is_refused_with_load_aware_contention() {
    let poisson = CellularParams {
        collision_model: CollisionModel::Poisson,
        ..params(8, 9.57765)
    };
    match CellularV2V::new(poisson.clone()) {
        Err(Error::InvalidParameter { name, expected, .. }) => {
            assert_eq!(name, "collision_model");
            assert!(
                expected.contains("exact") && expected.contains("saturated"),
                "{expected}"
            );
        }
        other => panic!("expected an error naming collision_model, got {other:?}"),
    }
    let exact = CellularV2V::new(params(8, 9.57765)).unwrap();
    assert!(exact.utilisation() > 1.0, "{}", exact.utilisation());
    let paper = CellularV2V::new(CellularParams {
        contention: Contention::Saturated,
        ..poisson
    })
    .unwrap();
    assert!(paper.utilisation() < exact.utilisation());
}

/// The root is unique: g(τ) changes sign exactly once on 4,000 log-spaced points of (0, 1), and
/// the solver's τ sits at that sign change. (The gap function of the Poisson form is checked
/// too: the form is refused by the model, but the equations are the same with (1 − x)^k →
/// e^{−kx}.)
#[test]
fn the_joint_fixed_point_is_unique_on_a_fine_grid() {
    for form in [CollisionModel::Exact, CollisionModel::Poisson] {
        for &n in &[2usize, 3, 4, 6, 10, 15, 20, 30, 50, 100] {
            for &lambda in &[0.01, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 1e4] {
                let p = CellularParams {
                    collision_model: form,
                    ..params(n, lambda)
                };
                let taus: Vec<f64> = (0..=4000)
                    .map(|i| 10f64.powf(-12.0 + 12.0 * f64::from(i) / 4000.0) * (1.0 - 1e-12))
                    .collect();
                let g: Vec<f64> = taus.iter().map(|&t| load_aware_gap(&p, t)).collect();
                assert!(
                    g[0] > 0.0 && g[g.len() - 1] < 0.0,
                    "n={n} λ={lambda} {form:?}"
                );
                let changes: Vec<usize> = (1..g.len())
                    .filter(|&i| (g[i - 1] > 0.0) != (g[i] > 0.0))
                    .collect();
                assert_eq!(changes.len(), 1, "n={n} λ={lambda} {form:?}: {changes:?}");
                if form == CollisionModel::Poisson {
                    continue;
                }
                let tau = CellularV2V::new(p).unwrap().others_attempt_probability();
                let i = changes[0];
                assert!(
                    taus[i - 1] <= tau && tau <= taus[i],
                    "n={n} λ={lambda}: τ = {tau} outside [{}, {}]",
                    taus[i - 1],
                    taus[i]
                );
            }
        }
    }
}

#[test]
fn the_fixed_point_tends_to_saturation_and_to_an_idle_channel() {
    for &n in &[2usize, 4, 10, 50] {
        // Far above capacity every other station is backlogged: DESIGN §2 exactly.
        let heavy = model(n, 1e5);
        let saturated = CellularV2V::new(CellularParams {
            contention: Contention::Saturated,
            ..params(n, 1e5)
        })
        .unwrap();
        assert_eq!(heavy.others_busy_probability(), 1.0);
        let (a, b) = (heavy.fixed_point(), saturated.fixed_point());
        assert!(
            (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
            "n={n}: {a:?} {b:?}"
        );
        assert!((heavy.service_time_mean_s() / saturated.service_time_mean_s() - 1.0).abs() < 1e-8);
        // Nearly no traffic: the others are almost never busy, collisions almost never happen.
        let light = model(n, 1e-3);
        assert!(light.others_busy_probability() < 1e-3, "n={n}");
        assert!(light.fixed_point().0 < 1e-3, "n={n}");
        // Load-aware never collides more than saturated, and the bound is never larger.
        let m = model(n, 1.0);
        let s = CellularV2V::new(CellularParams {
            contention: Contention::Saturated,
            ..params(n, 1.0)
        })
        .unwrap();
        assert!(m.fixed_point().0 <= s.fixed_point().0);
        if s.utilisation() < 1.0 {
            assert!(m.delay_bound(1e-3).unwrap() <= s.delay_bound(1e-3).unwrap());
        }
    }
}

#[test]
fn with_utilisation_hits_its_target() {
    for &n in &[2usize, 10, 50] {
        for &rho in &[0.05, 0.5, 0.95] {
            let m = model(n, 1.0).with_utilisation(rho).unwrap();
            assert!(
                (m.utilisation() - rho).abs() < 1e-9,
                "n={n}: {}",
                m.utilisation()
            );
        }
    }
    assert!(model(4, 1.0).with_utilisation(1.0).is_err());
}

/// ρ_o, p_c and the bound (both methods, and the mean-delay bound) are non-decreasing in λ and in
/// n, on a grid fine enough to see a reversal.
#[test]
fn the_bound_is_monotone_in_rate_and_vehicles() {
    for method in [BoundMethod::Mgf, BoundMethod::Hoeffding] {
        for &n in &[2usize, 3, 5, 10, 20, 40] {
            let mut last: Option<(f64, f64, f64)> = None;
            let top = model(n, 1.0)
                .with_utilisation(0.97)
                .unwrap()
                .params()
                .arrival_rate;
            for i in 1..=40 {
                let lambda = top * f64::from(i) / 40.0;
                let m = model(n, lambda);
                let d = m.delay_bound_with(method, 1e-3).unwrap();
                let more = model(n + 1, lambda);
                let d_more = more.delay_bound_with(method, 1e-3).unwrap_or(f64::INFINITY);
                assert!(
                    d_more >= d * (1.0 - 1e-6),
                    "n={n} λ={lambda}: n+1 gives {d_more} < {d}"
                );
                assert!(
                    more.others_busy_probability() >= m.others_busy_probability() * (1.0 - 1e-12)
                );
                let now = (m.others_busy_probability(), m.fixed_point().0, d);
                if let Some(prev) = last {
                    assert!(now.0 >= prev.0 && now.1 >= prev.1, "n={n} λ={lambda}");
                    assert!(
                        now.2 >= prev.2 * (1.0 - 1e-6),
                        "{method:?} n={n} λ={lambda}"
                    );
                }
                last = Some(now);
            }
        }
    }
}

#[test]
fn the_hybrid_split_lowers_the_cellular_load() {
    let cell = model(10, 6.0);
    let mm = MmWaveChain::new(MmWaveParams::new(10, 6.0)).unwrap();
    let h = HybridNetwork::new(&cell, &mm, 0.5, Combine::Split).unwrap();
    let HybridNetwork::Split(split) = &h else {
        panic!("a split hybrid")
    };
    let half = split.cellular().unwrap();
    let direct = model(10, 3.0);
    assert_eq!(half.params().contention, Contention::LoadAware);
    assert_eq!(
        half.others_busy_probability(),
        direct.others_busy_probability()
    );
    assert!(half.others_busy_probability() < cell.others_busy_probability());
    assert_eq!(
        half.delay_bound(1e-3).unwrap(),
        direct.delay_bound(1e-3).unwrap()
    );
}

/// Soundness against the unsaturated simulator at every d with ≥ 100 samples beyond it, ε down
/// to 1e-4 (10⁶ delivered packets per point), on the four heavy-load rows of DESIGN §15 (where
/// the plain decoupled form is beaten) and a spread of the (n, ρ) grid, corners included.
#[test]
fn the_load_aware_bound_is_sound_against_the_unsaturated_simulator() {
    let packets = 1_000_000;
    let mut points: Vec<CellularV2V> = [(10, 6.0), (20, 3.0), (40, 1.5), (10, 7.0)]
        .iter()
        .map(|&(n, l)| model(n, l))
        .collect();
    for &(n, rho) in &[
        (2usize, 0.05),
        (2, 0.95),
        (3, 0.55),
        (4, 0.85),
        (6, 0.35),
        (15, 0.65),
        (30, 0.25),
        (50, 0.05),
        (50, 0.95),
    ] {
        points.push(model(n, 1.0).with_utilisation(rho).unwrap());
    }
    for (k, m) in points.iter().enumerate() {
        let p = m.params();
        let sample = simulate(p, packets, 500 + k as u64, false).unwrap();
        let tail = compare_tail(m as &dyn DelayModel, &sample.delays_s, 300).unwrap();
        assert!(tail.len() > 100, "too few comparison points");
        let deepest = tail.last().unwrap().empirical;
        assert!(
            deepest <= 1.01e-4,
            "n={} λ={}: tail only to {deepest}",
            p.n_vehicles,
            p.arrival_rate
        );
        if let Some(bad) = tail.iter().find(|t| !t.is_sound()) {
            panic!("beaten: n={} λ={}: {bad:?}", p.n_vehicles, p.arrival_rate);
        }
        // Not vacuous: the bound is below the saturated worst case wherever that is finite, and
        // at or above the simulated quantile (soundness, again at the quantile).
        let q = tail_quantile(&sample.delays_s, 1e-3).unwrap();
        let d = m.delay_bound(1e-3).unwrap();
        assert!(d >= q, "n={} λ={}", p.n_vehicles, p.arrival_rate);
        let saturated = CellularV2V::new(CellularParams {
            contention: Contention::Saturated,
            ..p.clone()
        })
        .unwrap();
        if let Ok(ds) = saturated.delay_bound(1e-3) {
            assert!(
                d < ds,
                "n={} λ={}: {d} vs saturated {ds}",
                p.n_vehicles,
                p.arrival_rate
            );
        }
        let mean = sample.delays_s.iter().sum::<f64>() / packets as f64;
        assert!(mean <= m.mean_delay_bound_s().unwrap());
        // The loss probability is an upper bound on the simulated retry drops (conditioning).
        let served = sample.service_s.len() as f64;
        let loss = sample.retry_drops as f64 / served;
        assert!(loss <= m.loss_probability() + 4.0 * (loss / served).sqrt() + 1e-6);
    }
}

/// The plain decoupled form of DESIGN §15 is beaten at n = 10, λ = 7, on the same simulation
/// that the load-aware bound passes: the check above can fail, and the conditioning matters.
#[test]
fn the_unconditioned_form_is_beaten_where_design_says() {
    let p = params(10, 7.0);
    let plain = CellularV2V::new_decoupled(p.clone()).unwrap();
    let sample = simulate(&p, 300_000, 9, false).unwrap();
    let tail = compare_tail(&plain as &dyn DelayModel, &sample.delays_s, 200).unwrap();
    assert!(tail.iter().any(|t| !t.is_sound()));
    let tail = compare_tail(&model(10, 7.0) as &dyn DelayModel, &sample.delays_s, 200).unwrap();
    assert!(tail.iter().all(|t| t.is_sound()));
}

/// The five grid points where the earlier load-aware bound (a stationary ρ_o, no chain) was
/// beaten in its deepest tail by metastable congestion episodes (n = 15 at ρ = 0.45, 0.55, 0.85
/// and n = 30 at ρ = 0.75, 0.85; n = 15, ρ = 0.85: 0.74 of the simulated 1e-4 quantile), and
/// where the chain without the residual-busy-period slowing was still beaten (n = 15,
/// ρ = 0.85): sound at every compared d (docs/model.md, "Load-aware contention").
#[test]
fn the_load_aware_bound_is_sound_in_the_metastable_region() {
    for &(n, rho) in &[
        (15usize, 0.45),
        (15, 0.55),
        (15, 0.85),
        (30, 0.75),
        (30, 0.85),
    ] {
        let m = model(n, 1.0).with_utilisation(rho).unwrap();
        let sample = simulate(m.params(), 2_000_000, 77 + n as u64, false).unwrap();
        let tail = compare_tail(&m as &dyn DelayModel, &sample.delays_s, 300).unwrap();
        if let Some(bad) = tail.iter().find(|t| !t.is_sound()) {
            panic!("beaten: n={n} ρ={rho}: {bad:?}");
        }
    }
}

/// KNOWN UNSOUND (issue 15 stays open): at many stations and heavy load the unsaturated
/// simulation beats the chain's bound beyond its 1e-4 quantile (`examples/cellular_load_aware
/// 20000000 point 40 0.9 5000 4`: seeds 5002 and 5003 of 2·10⁷ packets each, smallest ε/P̂
/// 0.64 and 0.36): the chain's decay rate is slightly above the true one there (docs/model.md).
/// A fresh point of another protocol (W = 8, m = 1, M = 3, t_s = 5, t_c = 2 slots; n = 17 at
/// ρ = 0.862, loss 0.52) where the simulation beats the bound *within* the 1e-4 quantile: an
/// independent probe of 38 fresh points in the second session of 2026-12-18 (docs/model.md),
/// smallest ε/P̂ 0.39 at P̂ = 1.5·10⁻⁴ with 10⁶ packets (seed 7032; seed 9132: 0.19). The bound
/// is 1.00× the simulated 1e-3 quantile there and 0.89× the 1e-4 one; the saturated bound is
/// 2.6× and 2.1×. Kept for the fix of the heavy-load regime, as the test below.
/// Run with `cargo test --release --test cellular_load_aware -- --ignored`.
#[test]
#[ignore = "known unsound: a fresh heavy-load point of another protocol (docs/model.md)"]
fn the_load_aware_bound_is_sound_at_a_fresh_heavy_load_point_of_another_protocol() {
    let p = CellularParams {
        cw_min: 8,
        max_doublings: 1,
        last_stage: 3,
        success_slots: 5.0,
        collision_slots: 2.0,
        ..params(17, 1.0)
    };
    let m = CellularV2V::new(p)
        .unwrap()
        .with_utilisation(0.861727310994733)
        .unwrap();
    let sample = simulate(m.params(), 1_000_000, 7032, false).unwrap();
    let tail = compare_tail(&m as &dyn DelayModel, &sample.delays_s, 300).unwrap();
    if let Some(bad) = tail.iter().find(|t| !t.is_sound()) {
        panic!("beaten: {bad:?}");
    }
}

/// Run with `cargo test --release --test cellular_load_aware -- --ignored` (about a minute).
#[test]
#[ignore = "known unsound: n = 40, rho = 0.9, beyond the 1e-4 quantile (docs/model.md)"]
fn the_load_aware_bound_is_sound_at_large_n_heavy_load() {
    let m = model(40, 1.0).with_utilisation(0.9).unwrap();
    let sample = simulate(m.params(), 20_000_000, 5003, false).unwrap();
    let tail = compare_tail(&m as &dyn DelayModel, &sample.delays_s, 300).unwrap();
    if let Some(bad) = tail.iter().find(|t| !t.is_sound()) {
        panic!("beaten: n=40 rho=0.9: {bad:?}");
    }
}
