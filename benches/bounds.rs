//! Query cost of the delay bounds and throughput of their simulators.
//!
//! ```text
//! cargo bench --bench bounds                 # everything
//! cargo bench --bench bounds -- cellular     # the cellular groups only
//! ```
//!
//! One criterion group per model (`cellular`, later `mmwave`, `hybrid`); simulators report
//! simulated slots per second as throughput (`<model>_simulate`).

use std::hint::black_box;

use _core::montecarlo::cellular::simulate;
use _core::network::cellular::{BoundMethod, CellularParams, CellularV2V, Contention};
use _core::network::DelayModel;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn cellular(c: &mut Criterion) {
    let mut group = c.benchmark_group("cellular");
    // n = 10, λ = 4 /s: the paper's setting, saturated as in the paper.
    let params = CellularParams {
        contention: Contention::Saturated,
        ..CellularParams::default()
    };
    let model = CellularV2V::new(params.clone()).unwrap();
    group.bench_function("new", |b| {
        b.iter(|| CellularV2V::new(black_box(params.clone())).unwrap())
    });
    group.bench_function("delay_bound", |b| {
        b.iter(|| model.delay_bound(black_box(1e-3)).unwrap())
    });
    group.bench_function("violation_probability", |b| {
        b.iter(|| model.violation_probability(black_box(0.5)).unwrap())
    });
    // The load-aware model (DESIGN §15, the default): the joint fixed point solved in every
    // query, the busy-station chain and its bound. The busy states' services come from the
    // per-protocol table after the first query.
    let load_aware = CellularParams {
        contention: Contention::LoadAware,
        ..CellularParams::default()
    };
    group.bench_function("load_aware_new_and_delay_bound", |b| {
        b.iter(|| {
            CellularV2V::new(black_box(load_aware.clone()))
                .unwrap()
                .delay_bound(black_box(1e-3))
                .unwrap()
        })
    });
    // The same with a different λ in every query (16 rates, 1–6 /s, cycled): the fixed
    // point, the chain and θ* are new each time; only the per-protocol table of the busy
    // states' services is shared, as in any run of one protocol.
    let rates: Vec<CellularParams> = (0..16)
        .map(|i| CellularParams {
            arrival_rate: 1.0 + 5.0 * f64::from(i) / 15.0,
            ..load_aware.clone()
        })
        .collect();
    let mut next = 0usize;
    group.bench_function("load_aware_new_and_delay_bound_varying_rate", |b| {
        b.iter(|| {
            next = (next + 1) % rates.len();
            CellularV2V::new(black_box(rates[next].clone()))
                .unwrap()
                .delay_bound(black_box(1e-3))
                .unwrap()
        })
    });
    group.bench_function("load_aware_fixed_point", |b| {
        b.iter(|| CellularV2V::new(black_box(load_aware.clone())).unwrap())
    });
    group.bench_function("delay_bound_hoeffding", |b| {
        b.iter(|| {
            model
                .delay_bound_with(BoundMethod::Hoeffding, black_box(1e-3))
                .unwrap()
        })
    });
    group.finish();
}

fn cellular_simulate(c: &mut Criterion) {
    let mut group = c.benchmark_group("cellular_simulate");
    group.sample_size(10);
    for &(n, saturated) in &[(10usize, false), (10, true)] {
        // The saturated model's rate for ρ = 0.5 at the tagged station (the rows of
        // docs/performance.md were measured so).
        let base = CellularV2V::new(CellularParams {
            n_vehicles: n,
            contention: Contention::Saturated,
            ..CellularParams::default()
        })
        .unwrap();
        let model = base
            .with_arrival_rate(0.5 / base.service_time_mean_s())
            .unwrap();
        let packets = 20_000;
        let slots = simulate(model.params(), packets, 1, saturated)
            .unwrap()
            .simulated_slots;
        group.throughput(Throughput::Elements(slots as u64));
        let name = format!(
            "n{n}_rho0.5_{}",
            if saturated { "saturated" } else { "free" }
        );
        group.bench_function(name, |b| {
            b.iter(|| simulate(model.params(), black_box(packets), 1, saturated).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, cellular, cellular_simulate);
criterion_main!(benches);
