//! The hybrid network's bounds against its simulators (DESIGN §4, §5) and their invariants.

use _core::error::Error;
use _core::montecarlo::{self, compare_tail, tail_quantile};
use _core::network::cellular::{CellularParams, CellularV2V};
use _core::network::hybrid::{Combine, HybridNetwork};
use _core::network::{DelayModel, MmWaveChain, MmWaveParams};

fn components(n: usize, rate: f64) -> (CellularV2V, MmWaveChain) {
    let cell = CellularV2V::new(CellularParams {
        n_vehicles: n,
        arrival_rate: rate,
        ..CellularParams::default()
    })
    .unwrap();
    let mm = MmWaveChain::new(MmWaveParams::new(n, rate)).unwrap();
    (cell, mm)
}

/// Largest delay_bound(ε)/simulated ε-quantile of the split bound: its tail is the cellular
/// share's, whose load-aware bound (the default) is up to 11.6× the simulated 1e-2 quantile on
/// the DESIGN §15 grid, loosest at light load (docs/model.md); the split's mixture with the
/// mmWave share's near-zero delays moves the quantile down further (7–14× measured here at
/// cellular utilisations 0.02–0.37), so the claim tested is "within 20×". (The saturated bound,
/// the default before, was 13–43× on the cellular grid and the claim was 50×.)
const SPLIT_TIGHTNESS_CEILING: f64 = 20.0;

/// The parallel bound is the mmWave tandem kernel with more service per slot: the same claim as
/// the mmWave chain's (docs/performance.md, 1.0–3.4), "within a factor 4".
const PARALLEL_TIGHTNESS_CEILING: f64 = 4.0;

/// Soundness at every comparable delay, and tightness 1 ≤ delay_bound(ε)/simulated quantile ≤
/// `ceiling` at ε = 1e-2 and 1e-3 wherever the quantile is resolved and at least one step of a
/// slotted bound. Returns the number of tightness ratios checked.
fn check_sound(model: &HybridNetwork, slots: u64, seed: u64, label: &str, ceiling: f64) -> usize {
    let sample = montecarlo::hybrid::simulate(model, slots, seed).unwrap();
    let tail = compare_tail(model, &sample, 25).unwrap();
    assert!(!tail.is_empty(), "{label}: no comparable delay");
    for t in &tail {
        assert!(
            t.is_sound(),
            "{label}: bound {} < simulated {} at d = {} s",
            t.bound,
            t.empirical,
            t.delay_s
        );
    }
    let step = model.resolution_s().unwrap_or(0.0);
    let mut ratios = 0;
    for eps in [1e-2, 1e-3] {
        let Some(q) = tail_quantile(&sample, eps).filter(|&q| q > 0.0 && q >= step * (1.0 - 1e-9))
        else {
            continue;
        };
        let ratio = model.delay_bound(eps).unwrap() / q;
        eprintln!("{label}: delay_bound({eps}) / simulated quantile = {ratio:.3}");
        assert!(
            (1.0..=ceiling).contains(&ratio),
            "{label}: delay_bound({eps}) / simulated quantile = {ratio:.3}, outside [1, {ceiling}]"
        );
        ratios += 1;
    }
    ratios
}

#[test]
fn split_bound_is_above_the_simulated_tail() {
    // Total rates where the cellular share runs at light to moderate utilisation (0.02–0.37
    // under the load-aware default).
    let (mut points, mut ratios) = (0, 0);
    for &(n, rate) in &[(10usize, 6.0), (10, 10.0), (6, 12.0)] {
        for &share in &[0.2, 0.5, 0.8] {
            let (cell, mm) = components(n, rate);
            let cell_util = cell
                .with_arrival_rate((1.0 - share) * rate)
                .unwrap()
                .utilisation();
            if cell_util >= 0.9 {
                continue;
            }
            let model = HybridNetwork::new(&cell, &mm, share, Combine::Split).unwrap();
            let label = format!("split n {n} λ {rate} φ {share} (cellular ρ {cell_util:.2})");
            ratios += check_sound(
                &model,
                1_500_000,
                7 + points as u64,
                &label,
                SPLIT_TIGHTNESS_CEILING,
            );
            points += 1;
        }
    }
    // Points whose cellular share would run at ρ ≥ 0.9 are skipped (one of the nine).
    assert!(points >= 6, "only {points} split points");
    // 1.5 M slots resolve the 1e-2 quantile of every point (the 1e-3 one of none).
    assert!(ratios >= points, "only {ratios} tightness ratios resolved");
}

#[test]
fn parallel_bound_is_above_the_simulated_tail() {
    let (mut points, mut ratios) = (0, 0);
    // Loads set by the parallel queue's utilisation; the mmWave chain alone may be overloaded.
    for &(n, util, cross) in &[
        (2usize, 0.8, false),
        (2, 0.95, false),
        (5, 0.8, true),
        (5, 0.9, false),
        (10, 0.8, true),
        (10, 0.9, false),
    ] {
        let build = |rate: f64| {
            let cell = CellularV2V::new(CellularParams {
                n_vehicles: n,
                arrival_rate: rate,
                ..CellularParams::default()
            })
            .unwrap();
            let mut p = MmWaveParams::new(n, rate);
            p.cross_traffic = cross;
            let mm = MmWaveChain::new(p).unwrap();
            (cell, mm)
        };
        let (cell, mm) = build(1.0);
        let u1 = match HybridNetwork::new(&cell, &mm, 0.5, Combine::Parallel).unwrap() {
            HybridNetwork::Parallel(p) => p.utilisation(),
            HybridNetwork::Split(_) => unreachable!(),
        };
        let (cell, mm) = build(util / u1);
        let model = HybridNetwork::new(&cell, &mm, 0.5, Combine::Parallel).unwrap();
        let label = format!("parallel n {n} util {util} cross {cross}");
        ratios += check_sound(
            &model,
            100_000,
            31 + points,
            &label,
            PARALLEL_TIGHTNESS_CEILING,
        );
        points += 1;
    }
    assert!(ratios >= 6, "only {ratios} tightness ratios resolved");
}

#[test]
fn split_is_the_mixture_and_bounds_are_monotone() {
    let (cell, mm) = components(10, 8.0);
    let model = HybridNetwork::new(&cell, &mm, 0.5, Combine::Split).unwrap();
    let c = cell.with_arrival_rate(4.0).unwrap();
    let m = mm.with_arrival_rate(4.0).unwrap();
    for d in [0.0, 0.01, 0.05, 0.2] {
        let mix =
            0.5 * c.violation_probability(d).unwrap() + 0.5 * m.violation_probability(d).unwrap();
        // Exact up to the documented 1e-6 relative floor of a negligible mmWave term, never below.
        let v = model.violation_probability(d).unwrap();
        assert!(
            v >= mix.min(1.0) && v <= mix.min(1.0) * (1.0 + 1e-6),
            "{v} vs {mix}"
        );
    }
    let mut last = 0.0;
    for eps in [1e-1, 1e-2, 1e-3, 1e-5] {
        let d = model.delay_bound(eps).unwrap();
        assert!(d >= last && model.violation_probability(d).unwrap() <= eps);
        last = d;
    }
    // More traffic, later bound.
    let mut last = 0.0;
    for rate in [2.0, 6.0, 10.0, 14.0] {
        let (cell, mm) = components(10, rate);
        let d = HybridNetwork::new(&cell, &mm, 0.5, Combine::Split)
            .unwrap()
            .delay_bound(1e-3)
            .unwrap();
        assert!(d >= last, "rate {rate}: {d} < {last}");
        last = d;
    }
    // The parallel bound never exceeds the pure mmWave chain's at the same load: the cellular
    // link only adds service.
    let (cell, mm) = components(5, 40_000.0);
    let par = HybridNetwork::new(&cell, &mm, 0.5, Combine::Parallel).unwrap();
    for eps in [1e-2, 1e-4] {
        assert!(par.delay_bound(eps).unwrap() <= mm.delay_bound(eps).unwrap());
    }
}

#[test]
fn invalid_and_unstable_hybrids_are_rejected() {
    let (cell, mm) = components(10, 8.0);
    for share in [-0.1, 1.1, f64::NAN] {
        assert!(matches!(
            HybridNetwork::new(&cell, &mm, share, Combine::Split),
            Err(Error::InvalidParameter { .. })
        ));
    }
    let other = mm.with_arrival_rate(9.0).unwrap();
    assert!(matches!(
        HybridNetwork::new(&cell, &other, 0.5, Combine::Split),
        Err(Error::InvalidParameter { .. })
    ));
    // Components for platoons of different sizes (same arrival rate).
    let (small_cell, _) = components(5, 8.0);
    for combine in [Combine::Split, Combine::Parallel] {
        match HybridNetwork::new(&small_cell, &mm, 0.5, combine) {
            Err(Error::InvalidParameter { name, value, .. }) => {
                assert_eq!(name, "n_vehicles");
                assert_eq!(value, "cellular 5, mmWave 10");
            }
            other => panic!("{combine:?}: {other:?}"),
        }
    }
    // Everything on cellular at a rate it cannot carry.
    let (cell, mm) = components(10, 40.0);
    assert!(matches!(
        HybridNetwork::new(&cell, &mm, 0.0, Combine::Split),
        Err(Error::Unstable { .. })
    ));
    // All on one link: exactly that link's bound.
    let (cell, mm) = components(10, 4.0);
    let all_cell = HybridNetwork::new(&cell, &mm, 0.0, Combine::Split).unwrap();
    let all_mm = HybridNetwork::new(&cell, &mm, 1.0, Combine::Split).unwrap();
    assert_eq!(
        all_cell.delay_bound(1e-3).unwrap(),
        cell.delay_bound(1e-3).unwrap()
    );
    assert_eq!(
        all_mm.delay_bound(1e-3).unwrap(),
        mm.delay_bound(1e-3).unwrap()
    );
    let (cell, mm) = components(10, 40.0);
    // The same traffic mostly on mmWave is fine.
    assert!(HybridNetwork::new(&cell, &mm, 0.9, Combine::Split).is_ok());
}
