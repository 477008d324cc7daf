//! The mmWave chain bound against its fluid-tandem simulator (DESIGN §5) and its invariants.

use _core::error::Error;
use _core::montecarlo::{self, compare_tail, tail_quantile};
use _core::network::mmwave::{ChainKernel, HopCombination};
use _core::network::{DelayModel, MmWaveChain, MmWaveParams};

/// Parameters with the worst hop loaded to `util` of its mean capacity.
fn at_utilisation(mut p: MmWaveParams, util: f64) -> MmWaveParams {
    p.arrival_rate = 1.0;
    let u1 = MmWaveChain::new(p.clone()).unwrap().utilisation();
    p.arrival_rate = util / u1;
    p
}

fn grid_point(hops: usize, cross: bool, shadowing: f64, util: f64) -> MmWaveParams {
    let mut p = MmWaveParams::new(hops + 1, 1.0);
    p.cross_traffic = cross;
    p.shadowing_db = shadowing;
    if shadowing > 8.0 {
        // The NLOS 28 GHz fit goes with the larger shadowing.
        p.path_loss_exponent = 2.92;
    }
    at_utilisation(p, util)
}

/// Largest delay_bound(ε) / simulated ε-quantile of the product-series bound (ε = 1e-2, 1e-3)
/// where the simulated quantile is at least one slot: docs/performance.md documents 1.0–3.4 on
/// this grid (the union bound over the hand-over times of 9 hops with cross traffic is the
/// loosest); the claim tested is "within a factor 4", as for the saturated cellular bound.
const MMWAVE_TIGHTNESS_CEILING: f64 = 4.0;

/// delay_bound(ε) / simulated ε-quantile, or `None` where the quantile is below one slot (the
/// bound is never below one slot, so the ratio says nothing there) or not resolved.
pub fn tightness(model: &dyn DelayModel, sample: &[f64], epsilon: f64, slot_s: f64) -> Option<f64> {
    let q = tail_quantile(sample, epsilon)?;
    (q >= slot_s * (1.0 - 1e-9)).then(|| model.delay_bound(epsilon).unwrap() / q)
}

#[test]
fn bound_is_above_the_simulated_tail_on_the_grid() {
    let mut compared = 0;
    let mut report = Vec::new();
    let grid: &[(usize, bool, f64, f64)] = &[
        (1, false, 5.8, 0.8),
        (1, false, 8.7, 0.5),
        (2, true, 5.8, 0.8),
        (2, false, 8.7, 0.8),
        (4, true, 5.8, 0.5),
        (4, true, 8.7, 0.8),
        (4, false, 5.8, 0.8),
        (4, false, 8.7, 0.3),
        (9, true, 5.8, 0.8),
        (9, true, 8.7, 0.5),
        (9, false, 5.8, 0.8),
        (9, false, 8.7, 0.8),
    ];
    for (i, &(hops, cross, shadowing, util)) in grid.iter().enumerate() {
        let p = grid_point(hops, cross, shadowing, util);
        for combination in [HopCombination::Product, HopCombination::WorstHop] {
            let mut p = p.clone();
            p.combination = Some(combination);
            let chain = MmWaveChain::new(p).unwrap();
            let sample = montecarlo::mmwave::simulate(&chain, 200_000, 11 + i as u64).unwrap();
            let tail = compare_tail(&chain, &sample, 25).unwrap();
            assert!(!tail.is_empty(), "point {i}: no comparable delay");
            for t in &tail {
                assert!(
                    t.is_sound(),
                    "point {i} {combination:?} (hops {hops}, cross {cross}, v {shadowing}, util {util}): \
                     bound {} < simulated {} at d = {} s",
                    t.bound,
                    t.empirical,
                    t.delay_s
                );
            }
            if combination == HopCombination::Product {
                for eps in [1e-2, 1e-3] {
                    let Some(ratio) = tightness(&chain, &sample, eps, chain.params().slot_s) else {
                        continue;
                    };
                    compared += 1;
                    assert!(
                        (1.0..=MMWAVE_TIGHTNESS_CEILING).contains(&ratio),
                        "point {i} (hops {hops}, cross {cross}, v {shadowing}, util {util}): \
                         delay_bound({eps}) / simulated quantile = {ratio:.3}, outside \
                         [1, {MMWAVE_TIGHTNESS_CEILING}]"
                    );
                }
                let q2 = tail_quantile(&sample, 1e-2);
                let b2 = chain.delay_bound(1e-2).unwrap();
                let q3 = tail_quantile(&sample, 1e-3);
                let b3 = chain.delay_bound(1e-3).unwrap();
                report.push(format!(
                    "hops {hops} cross {cross} v {shadowing} util {util}: d(1e-2) = {:.3} ms \
                     (sim {:?}), d(1e-3) = {:.3} ms (sim {:?})",
                    b2 * 1e3,
                    q2.map(|q| q * 1e3),
                    b3 * 1e3,
                    q3.map(|q| q * 1e3)
                ));
            }
        }
    }
    // Most points resolve both quantiles (docs/performance.md: all but one at 1e-2).
    assert!(compared >= 20, "only {compared} tightness ratios resolved");
    for line in report {
        eprintln!("{line}");
    }
}

#[test]
fn the_yang_kernel_is_sound_and_above_the_exact_one() {
    let mut p = grid_point(4, true, 5.8, 0.8);
    let exact = MmWaveChain::new(p.clone()).unwrap();
    p.kernel = ChainKernel::Yang;
    let yang = MmWaveChain::new(p).unwrap();
    let sample = montecarlo::mmwave::simulate(&yang, 200_000, 5).unwrap();
    let tail = compare_tail(&yang, &sample, 20).unwrap();
    assert!(!tail.is_empty());
    assert!(tail.iter().all(|t| t.is_sound()));
    for eps in [1e-2, 1e-5] {
        assert!(yang.delay_bound(eps).unwrap() >= exact.delay_bound(eps).unwrap());
    }
}

#[test]
fn bound_is_monotone_in_epsilon_delay_rate_and_hops() {
    let base = MmWaveParams::new(10, 20_000.0);
    let chain = MmWaveChain::new(base.clone()).unwrap();
    let mut last = 0.0;
    for eps in [1e-1, 1e-2, 1e-3, 1e-5, 1e-8] {
        let d = chain.delay_bound(eps).unwrap();
        assert!(d >= last, "ε {eps}: {d} < {last}");
        last = d;
    }
    let mut prev = 1.0;
    for w in 0..40 {
        let e = chain.violation_probability(w as f64 * base.slot_s).unwrap();
        assert!((0.0..=1.0).contains(&e));
        assert!(e <= prev, "w = {w}: {e} > {prev}");
        prev = e;
    }
    let bound_at = |f: &dyn Fn(&mut MmWaveParams)| {
        let mut p = base.clone();
        f(&mut p);
        MmWaveChain::new(p).unwrap().delay_bound(1e-4).unwrap()
    };
    let mut last = 0.0;
    for rate in [1_000.0, 5_000.0, 10_000.0, 20_000.0, 25_000.0] {
        let d = bound_at(&|p| p.arrival_rate = rate);
        assert!(d >= last, "rate {rate}: {d} < {last}");
        last = d;
    }
    let mut last = 0.0;
    for hops in [1, 2, 4, 6, 9] {
        let d = bound_at(&|p| p.hops = Some(hops));
        assert!(d >= last, "hops {hops}: {d} < {last}");
        last = d;
    }
}

#[test]
fn errors_name_the_parameter() {
    let mut p = MmWaveParams::new(5, 1000.0);
    p.hops = Some(7);
    match MmWaveChain::new(p) {
        Err(Error::InvalidParameter { name, expected, .. }) => {
            assert_eq!(name, "hops");
            assert!(expected.contains("[1, 4]"), "{expected}");
        }
        other => panic!("{other:?}"),
    }
    let heavy = MmWaveChain::new(MmWaveParams::new(10, 1e6)).unwrap();
    assert!(matches!(
        heavy.delay_bound(1e-3),
        Err(Error::Unstable { .. })
    ));
    assert!(matches!(
        montecarlo::mmwave::simulate(&heavy, 10, 1),
        Err(Error::Unstable { .. })
    ));
}

#[test]
fn the_platoon_size_is_bounded_so_the_largest_chain_answers_quickly() {
    use _core::network::mmwave::N_VEHICLES_RANGE;
    assert_eq!(N_VEHICLES_RANGE, (2, 1000));
    for n in [0, 1, 1001, 10_000, 100_000_000_000] {
        match MmWaveChain::new(MmWaveParams::new(n, 0.01)) {
            Err(Error::InvalidParameter { name, expected, .. }) => {
                assert_eq!(name, "n_vehicles");
                assert_eq!(expected, "an integer in [2, 1000]");
            }
            other => panic!("n = {n}: {other:?}"),
        }
    }
    // The largest allowed chain (999 hops, cross traffic) answers: ~0.06 s in release mode.
    let chain = MmWaveChain::new(MmWaveParams::new(1000, 0.01)).unwrap();
    let start = std::time::Instant::now();
    assert!(chain.delay_bound(1e-3).unwrap() > 0.0);
    let took = start.elapsed().as_secs_f64();
    assert!(took < 10.0, "delay_bound took {took} s");
    let mut p = MmWaveParams::new(1000, 0.01);
    p.hops = Some(1000);
    match MmWaveChain::new(p) {
        Err(Error::InvalidParameter { name, expected, .. }) => {
            assert_eq!(name, "hops");
            assert_eq!(expected, "an integer in [1, 999]");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_soundness_check_catches_a_bound_that_ignores_cross_traffic() {
    // Negative control: the bound of the chain without cross traffic is beaten by the simulated
    // chain that carries it, so the grid test above can fail.
    let with_cross = grid_point(9, true, 5.8, 0.8);
    let mut without = with_cross.clone();
    without.cross_traffic = false;
    let sample =
        montecarlo::mmwave::simulate(&MmWaveChain::new(with_cross).unwrap(), 200_000, 3).unwrap();
    let wrong = MmWaveChain::new(without).unwrap();
    let tail = compare_tail(&wrong, &sample, 25).unwrap();
    assert!(tail.iter().any(|t| !t.is_sound()));
}

#[test]
fn bound_also_covers_relayed_cross_traffic_on_these_points() {
    // The physical chain: upstream flows reach hop k as hop k−1's departures, not as fresh
    // Poisson traffic. The bound is proven only for the latter; this is an empirical check of
    // the former (largest sim/bound 0.96, at utilisation 0.9, when written), not a proof.
    let points: &[(usize, f64, f64)] = &[
        (4, 5.8, 0.8),
        (9, 5.8, 0.8),
        (9, 8.7, 0.5),
        (4, 8.7, 0.8),
        (9, 5.8, 0.9),
    ];
    for (i, &(hops, shadowing, util)) in points.iter().enumerate() {
        let chain = MmWaveChain::new(grid_point(hops, true, shadowing, util)).unwrap();
        let mut spec = montecarlo::mmwave::TandemSpec::of_chain(&chain);
        spec.relayed_cross = true;
        let sample = montecarlo::mmwave::simulate_tandem(&spec, 200_000, 50 + i as u64).unwrap();
        let tail = compare_tail(&chain, &sample, 25).unwrap();
        assert!(!tail.is_empty());
        let worst = tail
            .iter()
            .map(|t| t.empirical / t.bound)
            .fold(0.0, f64::max);
        eprintln!(
            "relayed hops {hops} v {shadowing} util {util}: {} points, max sim/bound {worst:.3}",
            tail.len()
        );
        assert!(
            tail.iter().all(|t| t.is_sound()),
            "hops {hops} v {shadowing} util {util}"
        );
    }
}
