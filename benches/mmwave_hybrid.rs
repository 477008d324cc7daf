//! Query cost of the mmWave and hybrid delay bounds and throughput of the fluid-tandem
//! simulator (DESIGN §12: ≤ 200 µs per mmWave/hybrid query, ≥ 10⁷ slots/s per core).
//!
//! ```text
//! cargo bench --bench mmwave_hybrid
//! ```

use std::hint::black_box;

use _core::montecarlo;
use _core::network::cellular::{CellularParams, CellularV2V};
use _core::network::hybrid::{Combine, HybridNetwork};
use _core::network::mmwave::{ChainKernel, HopCombination};
use _core::network::{DelayModel, MmWaveChain, MmWaveParams};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn mmwave(c: &mut Criterion) {
    let mut group = c.benchmark_group("mmwave");
    // n = 10 (9 hops, cross traffic), worst hop at 67 % of its mean capacity.
    let base = MmWaveParams::new(10, 20_000.0);
    for (name, kernel, comb) in [
        ("product", ChainKernel::Exact, HopCombination::Product),
        ("worst", ChainKernel::Exact, HopCombination::WorstHop),
        ("yang", ChainKernel::Yang, HopCombination::WorstHop),
    ] {
        let mut p = base.clone();
        p.kernel = kernel;
        p.combination = Some(comb);
        let model = MmWaveChain::new(p).unwrap();
        group.bench_function(format!("delay_bound_{name}"), |b| {
            b.iter(|| model.delay_bound(black_box(1e-3)).unwrap())
        });
    }
    let model = MmWaveChain::new(base.clone()).unwrap();
    group.bench_function("violation_probability", |b| {
        b.iter(|| model.violation_probability(black_box(1e-3)).unwrap())
    });
    group.bench_function("new", |b| {
        b.iter(|| MmWaveChain::new(black_box(base.clone())).unwrap())
    });
    group.finish();
}

/// The two hybrid networks both hybrid groups measure: the split at 8 packets/s and the
/// parallel chain at 20,000 packets/s, φ = 0.5, over the default cellular link and a 10-hop chain.
fn hybrid_networks() -> (HybridNetwork, HybridNetwork) {
    let cell = CellularV2V::new(CellularParams {
        arrival_rate: 8.0,
        ..CellularParams::default()
    })
    .unwrap();
    let mm = MmWaveChain::new(MmWaveParams::new(10, 8.0)).unwrap();
    let split = HybridNetwork::new(&cell, &mm, 0.5, Combine::Split).unwrap();
    let cell = cell.with_arrival_rate(20_000.0).unwrap();
    let mm = mm.with_arrival_rate(20_000.0).unwrap();
    let parallel = HybridNetwork::new(&cell, &mm, 0.5, Combine::Parallel).unwrap();
    (split, parallel)
}

fn hybrid(c: &mut Criterion) {
    let mut group = c.benchmark_group("hybrid");
    let (split, parallel) = hybrid_networks();
    group.bench_function("delay_bound_split", |b| {
        b.iter(|| split.delay_bound(black_box(1e-3)).unwrap())
    });
    group.bench_function("delay_bound_parallel", |b| {
        b.iter(|| parallel.delay_bound(black_box(1e-3)).unwrap())
    });
    group.finish();
}

fn mmwave_simulate(c: &mut Criterion) {
    let mut group = c.benchmark_group("mmwave_simulate");
    group.sample_size(10);
    let model = MmWaveChain::new(MmWaveParams::new(10, 20_000.0)).unwrap();
    let slots = 200_000u64;
    // Throughput in hop-slots: one fading draw, one cross-traffic draw and the fluid update.
    group.throughput(Throughput::Elements(slots * 9));
    group.bench_function("n10_hop_slots", |b| {
        b.iter(|| montecarlo::mmwave::simulate(&model, black_box(slots), 1).unwrap())
    });
    group.finish();
}

fn hybrid_simulate(c: &mut Criterion) {
    let mut group = c.benchmark_group("hybrid_simulate");
    group.sample_size(10);
    let slots = 200_000u64;
    // Throughput in simulated slots of time (mmWave slots of 0.125 ms for the split, common
    // steps of the shared queue for the parallel chain), as `montecarlo::hybrid::simulate`
    // counts them. The split runs both component simulators over that duration.
    let (split, parallel) = hybrid_networks();
    group.throughput(Throughput::Elements(slots));
    group.bench_function("split_slots", |b| {
        b.iter(|| montecarlo::hybrid::simulate(&split, black_box(slots), 1).unwrap())
    });
    group.bench_function("parallel_steps", |b| {
        b.iter(|| montecarlo::hybrid::simulate(&parallel, black_box(slots), 1).unwrap())
    });
    group.finish();
}

criterion_group!(benches, mmwave, hybrid, mmwave_simulate, hybrid_simulate);
criterion_main!(benches);
