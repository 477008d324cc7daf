//! Cellular V2V model under saturated contention (DESIGN §2, `Contention::Saturated`): fixed
//! point, service-time moments, soundness of both bounds against the simulator on the DESIGN §5
//! grid, and the monotonicity invariants. The load-aware default: `tests/cellular_load_aware.rs`.

use _core::montecarlo::cellular::simulate;
use _core::montecarlo::{compare_tail, tail_quantile};
use _core::network::cellular::{
    BoundMethod, CellularParams, CellularV2V, CollisionModel, Contention,
};
use _core::network::DelayModel;
use _core::rng::rng;
use _core::Error;
use proptest::prelude::*;
use rand::Rng as _;

fn params(n: usize, lambda: f64) -> CellularParams {
    CellularParams::for_vehicles(n, lambda, Contention::Saturated)
}

/// Independent solution for W = 4, m = 3, M = 5: bisection on p_a of p_a = τ(F(p_a)), with τ
/// and F written out here.
fn reference_fixed_point(n: usize, poisson: bool) -> (f64, f64) {
    let windows: Vec<f64> = (0..=5).map(|k: u32| f64::from(4u32 << k.min(3))).collect();
    let tau = |p_c: f64| {
        let num: f64 = (0..=5).map(|k| p_c.powi(k)).sum();
        let den: f64 = (0..=5)
            .map(|k| (1.0 + windows[k as usize] / 2.0) * p_c.powi(k))
            .sum();
        num / den
    };
    let coll = |p_a: f64| {
        if poisson {
            1.0 - (-(n as f64 - 1.0) * p_a).exp()
        } else {
            1.0 - (1.0 - p_a).powi(n as i32 - 1)
        }
    };
    // h(p_a) = τ(F(p_a)) − p_a is decreasing in p_a.
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if tau(coll(mid)) > mid {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (coll(lo), lo)
}

#[test]
fn fixed_point_matches_an_independent_solution_and_the_reference() {
    for &n in &[2usize, 4, 6, 10, 20, 50] {
        for (form, poisson) in [
            (CollisionModel::Exact, false),
            (CollisionModel::Poisson, true),
        ] {
            let m = CellularV2V::new(CellularParams {
                collision_model: form,
                ..params(n, 1.0)
            })
            .unwrap();
            let (p_c, p_a) = m.fixed_point();
            let (r_c, r_a) = reference_fixed_point(n, poisson);
            assert!((p_c - r_c).abs() < 1e-10, "n={n} {form:?}: {p_c} vs {r_c}");
            assert!((p_a - r_a).abs() < 1e-10, "n={n} {form:?}: {p_a} vs {r_a}");
        }
    }
    let (p_c, p_a) = CellularV2V::new(params(10, 1.0)).unwrap().fixed_point();
    assert!((p_c - 0.698).abs() < 5e-4 && (p_a - 0.1246).abs() < 5e-5);
}

#[test]
fn poisson_form_collides_less_and_converges_to_exact_as_n_grows() {
    // For the same p_a, (1 − p_a)^(n−1) ≤ e^{−(n−1)p_a}: the exact form collides more, so its
    // fixed point has the larger p_c and the smaller p_a. As n grows p_a falls and the two forms
    // approach each other.
    let mut last_gap = f64::INFINITY;
    for &n in &[3usize, 5, 10, 20, 40, 80] {
        let e = CellularV2V::new(params(n, 1.0)).unwrap();
        let p = CellularV2V::new(CellularParams {
            collision_model: CollisionModel::Poisson,
            ..params(n, 1.0)
        })
        .unwrap();
        let (ec, ea) = e.fixed_point();
        let (pc, pa) = p.fixed_point();
        assert!(
            ec > pc && ea < pa,
            "n={n}: exact ({ec}, {ea}) poisson ({pc}, {pa})"
        );
        let gap = ec - pc;
        assert!(
            gap < last_gap,
            "n={n}: gap {gap} did not shrink from {last_gap}"
        );
        last_gap = gap;
    }
}

/// The model's own stochastic description (i.i.d. decrements, independent collisions with
/// probability p_c), sampled directly: checks the closed-form moments and loss probability.
#[test]
fn service_moments_match_a_sample_of_the_model_description() {
    for &n in &[4usize, 10, 20] {
        let m = CellularV2V::new(params(n, 1.0)).unwrap();
        let p = m.params().clone();
        let (p_c, _) = m.fixed_point();
        let mix = m.slot_mix();
        let mut r = rng(11);
        let samples = 200_000;
        let mut drops = 0usize;
        let mut xs = Vec::with_capacity(samples);
        for _ in 0..samples {
            let mut delta = 0.0;
            let mut stage = 0;
            loop {
                let cw = p.contention_window(stage) as u32;
                for _ in 0..r.random_range(0..=cw) {
                    let u: f64 = r.random();
                    delta += if u < mix.idle {
                        p.idle_slots
                    } else if u < mix.idle + mix.success {
                        p.success_slots
                    } else {
                        p.collision_slots
                    };
                }
                if r.random::<f64>() < p_c {
                    delta += p.collision_slots;
                    if stage == p.last_stage {
                        drops += 1;
                        break;
                    }
                    stage += 1;
                } else {
                    delta += p.success_slots;
                    break;
                }
            }
            xs.push(delta * p.slot_s);
        }
        let k = samples as f64;
        let mean = xs.iter().sum::<f64>() / k;
        let s2: f64 = xs.iter().map(|x| (x - mean).powi(2)).sum();
        let s4: f64 = xs.iter().map(|x| (x - mean).powi(4)).sum();
        let var = s2 / (k - 1.0);
        let se_mean = (var / k).sqrt();
        let se_var = ((s4 / k - var * var) / k).sqrt();
        assert!(
            (mean - m.service_time_mean_s()).abs() < 4.0 * se_mean,
            "n={n}: mean {mean} vs model {} (se {se_mean})",
            m.service_time_mean_s()
        );
        assert!(
            (var - m.service_time_var_s2()).abs() < 4.0 * se_var,
            "n={n}: var {var} vs model {} (se {se_var})",
            m.service_time_var_s2()
        );
        let loss = drops as f64 / k;
        let se_loss = (loss * (1.0 - loss) / k).sqrt();
        assert!((loss - m.loss_probability()).abs() < 4.0 * se_loss + 1e-9);
    }
}

/// The system simulator with every station saturated (the tagged one by an arrival rate far
/// above its capacity) against the fixed-point model. The model rests on the decoupling
/// approximation (attempts of different stations independent, p_c the same at every stage), so
/// it is not exact: the deviations measured with 10⁵ packets (docs/model.md) are ≤ 1.3 % on the
/// mean and ≤ 15 % on the variance for n ≥ 4. The test allows 2 % (+ 3 standard errors) and
/// 20 %: it catches a simulator or a formula that is wrong, not the approximation.
#[test]
fn service_moments_match_the_saturated_system_simulator() {
    for &n in &[4usize, 10, 20] {
        let m = CellularV2V::new(params(n, 1e4)).unwrap();
        let s = simulate(m.params(), 60_000, 5, true).unwrap();
        let k = s.service_s.len() as f64;
        let mean = s.service_s.iter().sum::<f64>() / k;
        let var = s.service_s.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1.0);
        let se = (var / k).sqrt();
        let rel_mean = (mean / m.service_time_mean_s() - 1.0).abs();
        let rel_var = (var / m.service_time_var_s2() - 1.0).abs();
        assert!(
            rel_mean < 0.02 + 3.0 * se / mean,
            "n={n}: simulated mean {mean} vs model {}",
            m.service_time_mean_s()
        );
        assert!(
            rel_var < 0.2,
            "n={n}: simulated variance {var} vs model {}",
            m.service_time_var_s2()
        );
    }
}

/// DESIGN §5 soundness on n ∈ {4, 6, 10, 20} × ρ ∈ {0.2, 0.5, 0.8} × saturated ∈ {no, yes}, both
/// methods: ε(d) ≥ the simulated P(D > d) at every d with ≥ 100 samples beyond it.
#[test]
fn both_bounds_are_sound_on_the_grid() {
    let packets = 100_000;
    for &n in &[4usize, 6, 10, 20] {
        for &rho in &[0.2, 0.5, 0.8] {
            let base = CellularV2V::new(params(n, 1.0)).unwrap();
            let model = base
                .with_arrival_rate(rho / base.service_time_mean_s())
                .unwrap();
            assert!((model.utilisation() - rho).abs() < 1e-9);
            let hoeffding = model.hoeffding();
            for &saturated in &[false, true] {
                let sample = simulate(model.params(), packets, 7 + n as u64, saturated).unwrap();
                for (name, bound) in [
                    ("mgf", &model as &dyn DelayModel),
                    ("hoeffding", &hoeffding as &dyn DelayModel),
                ] {
                    let points = compare_tail(bound, &sample.delays_s, 200).unwrap();
                    assert!(points.len() > 100, "too few comparison points");
                    if let Some(bad) = points.iter().find(|p| !p.is_sound()) {
                        panic!("{name} bound beaten: n={n} ρ={rho} saturated={saturated}: {bad:?}");
                    }
                }
                // Not vacuous: under saturation (the case the fixed point describes) the bound's
                // 1e-2 quantile is close to the simulated one; measured 1.6–2.6× (docs/model.md).
                // Without saturation the others rarely contend and the bound is much looser.
                if saturated {
                    let q = tail_quantile(&sample.delays_s, 1e-2).unwrap();
                    let ratio = model.delay_bound(1e-2).unwrap() / q;
                    assert!(
                        (1.0..4.0).contains(&ratio),
                        "n={n} ρ={rho}: bound / simulated 1e-2 quantile = {ratio}"
                    );
                }
                // The simulated mean is below the mean-delay bound.
                let mean = sample.delays_s.iter().sum::<f64>() / packets as f64;
                assert!(mean <= model.mean_delay_bound_s().unwrap());
            }
        }
    }
}

#[test]
fn mean_delay_bound_exceeds_the_pollaczek_khinchin_mean() {
    for &n in &[4usize, 10, 20] {
        let base = CellularV2V::new(params(n, 1.0)).unwrap();
        for &rho in &[0.1, 0.5, 0.9] {
            let m = base
                .with_arrival_rate(rho / base.service_time_mean_s())
                .unwrap();
            let pk = m.mean_delay_s().unwrap();
            let bound = m.mean_delay_bound_s().unwrap();
            assert!(bound >= pk, "n={n} ρ={rho}: {bound} < {pk}");
            assert!(pk > m.service_time_mean_s());
            let h = m.mean_delay_bound_with(BoundMethod::Hoeffding).unwrap();
            assert!(h >= pk);
        }
    }
}

#[test]
fn the_soundness_check_can_fail() {
    // A bound built for 2 vehicles is beaten by the 20-vehicle saturated simulation.
    let wrong = CellularV2V::new(params(2, 0.5)).unwrap();
    let sample = simulate(&params(20, 0.5), 20_000, 3, true).unwrap();
    let points = compare_tail(&wrong, &sample.delays_s, 100).unwrap();
    assert!(points.iter().any(|p| !p.is_sound()));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn violation_probability_is_a_non_increasing_probability(
        n in 2usize..30, rho in 0.05f64..0.95, d1 in 0.0f64..5.0, d2 in 0.0f64..5.0,
    ) {
        let base = CellularV2V::new(params(n, 1.0)).unwrap();
        let m = base.with_arrival_rate(rho / base.service_time_mean_s()).unwrap();
        let (lo, hi) = if d1 <= d2 { (d1, d2) } else { (d2, d1) };
        for method in [BoundMethod::Mgf, BoundMethod::Hoeffding] {
            let a = m.violation_probability_with(method, lo).unwrap();
            let b = m.violation_probability_with(method, hi).unwrap();
            prop_assert!((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b));
            prop_assert!(b <= a * (1.0 + 1e-9), "{:?}: ε({}) = {} > ε({}) = {}", method, hi, b, lo, a);
        }
    }

    #[test]
    fn delay_bound_is_monotone_in_epsilon_rate_and_vehicles(
        n in 2usize..25, lambda in 0.1f64..4.0, e1 in -8.0f64..-0.1, e2 in -8.0f64..-0.1,
    ) {
        let m = CellularV2V::new(params(n, lambda)).unwrap();
        prop_assume!(m.utilisation() < 0.97);
        let (small, large) = if e1 <= e2 { (e1.exp(), e2.exp()) } else { (e2.exp(), e1.exp()) };
        for method in [BoundMethod::Mgf, BoundMethod::Hoeffding] {
            let d_small = m.delay_bound_with(method, small).unwrap();
            let d_large = m.delay_bound_with(method, large).unwrap();
            prop_assert!(d_small >= d_large * (1.0 - 1e-6));
            prop_assert!(d_large >= 0.0);
            // More traffic or more vehicles: a bound at least as large (∞ when unstable; any
            // other error fails the test).
            let bound_or_inf = |p: CellularParams| {
                let model = CellularV2V::new(p).unwrap();
                match model.delay_bound_with(method, large) {
                    Ok(d) => d,
                    Err(Error::Unstable { .. }) => f64::INFINITY,
                    Err(e) => panic!("n {n}, λ {lambda}, {method:?}: {e}"),
                }
            };
            let more_traffic = bound_or_inf(params(n, lambda * 1.2));
            let more_vehicles = bound_or_inf(params(n + 1, lambda));
            prop_assert!(more_traffic >= d_large * (1.0 - 1e-6));
            prop_assert!(more_vehicles >= d_large * (1.0 - 1e-6));
        }
    }
}
