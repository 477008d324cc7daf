//! Criterion benchmarks of the neural surrogate against the exact bound (same inputs, one run).
//!
//! ```text
//! cargo bench --bench surrogate -- --warm-up-time 1 --measurement-time 3
//! ```

use std::hint::black_box;
use std::path::PathBuf;

use _core::surrogate::{exact_delay_bound, Query, Surrogate};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn shipped(kind: &str) -> Surrogate {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("python/safegap/data")
        .join(format!("surrogate_{kind}.json"));
    Surrogate::load(&path).expect("shipped model")
}

fn single(c: &mut Criterion) {
    let mut g = c.benchmark_group("surrogate");
    for kind in ["cellular", "mmwave", "hybrid"] {
        let s = shipped(kind);
        let d = s.domain().clone();
        let q = Query {
            epsilon: 1e-3,
            arrival_rate: (d.arrival_rate.0 * d.arrival_rate.1).sqrt(),
            n_vehicles: 8,
            snr_db: Some(15.0),
            mmwave_share: Some(0.5),
        };
        let mut ws = s.workspace();
        g.bench_function(format!("{kind}/surrogate_single"), |b| {
            b.iter(|| {
                s.delay_bound_with(kind, black_box(&q), &mut ws)
                    .expect("bound")
            })
        });
        g.bench_function(format!("{kind}/exact_single"), |b| {
            b.iter(|| exact_delay_bound(kind, black_box(&q)).expect("bound"))
        });
        // Batch throughput over the domain (rayon over the machine's cores).
        let n = 100_000;
        let qs: Vec<Query> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                Query {
                    epsilon: (d.epsilon.0.ln() + t * (d.epsilon.1.ln() - d.epsilon.0.ln())).exp(),
                    arrival_rate: d.arrival_rate.0
                        + (1.0 - t) * (d.arrival_rate.1 - d.arrival_rate.0),
                    n_vehicles: 2 + i % 11,
                    snr_db: Some(30.0 * t),
                    mmwave_share: Some(0.8 * (1.0 - t)), // the domain is φ ≤ 0.8
                }
            })
            .collect();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("{kind}/surrogate_batch_100k"), |b| {
            b.iter(|| s.delay_bound_batch(kind, black_box(&qs)).expect("batch"))
        });
        g.throughput(Throughput::Elements(1));
    }
    g.finish();
}

criterion_group!(benches, single);
criterion_main!(benches);
