//! Criterion benchmarks of the parameter predictor and the MLP.
//!
//! ```text
//! cargo bench --bench predictor
//! ```

use std::hint::black_box;

use _core::nn::{Architecture, Mlp, Normalisation, OutputActivation};
use _core::predict::{Direction, MarkovPredictor, PredictorConfig};
use _core::trace::{generate, TraceParams};
use criterion::{criterion_group, criterion_main, Criterion};

fn predictor(c: &mut Criterion) {
    let trace = generate(&TraceParams::default(), 20_000, 1).expect("default trace");
    let mut p = MarkovPredictor::new(PredictorConfig::new(5.0, 30.0)).expect("config");
    p.fit(&trace.snr_db[..16_000]).expect("fit");
    let history = &trace.snr_db[16_000..16_010];
    let mut g = c.benchmark_group("predictor");
    g.bench_function("predict_next", |b| {
        b.iter(|| p.predict_next(black_box(history)).expect("predict"))
    });
    for horizon in [10usize, 50] {
        g.bench_function(format!("worst_case_h{horizon}"), |b| {
            b.iter(|| {
                p.worst_case(black_box(history), horizon, 0.05, Direction::LowIsWorse)
                    .expect("worst case")
            })
        });
    }
    // One control step: count the new value, then the worst case over the next 10 steps.
    let mut online = p.clone();
    let mut i = 16_000;
    g.bench_function("step_observe_worst_case_h10", |b| {
        b.iter(|| {
            online.observe(trace.snr_db[i]).expect("observe");
            i = if i + 1 < trace.snr_db.len() {
                i + 1
            } else {
                16_000
            };
            online
                .worst_case_recent(10, 0.05, Direction::LowIsWorse)
                .expect("worst case")
        })
    });
    g.finish();

    let mut g = c.benchmark_group("mlp");
    let nets = [
        (
            "predictor_2-32-32-32-8_softmax",
            2,
            vec![32, 32, 32],
            8,
            OutputActivation::Softmax,
        ),
        (
            "surrogate_6-64-64-64-1",
            6,
            vec![64, 64, 64],
            1,
            OutputActivation::Identity,
        ),
    ];
    for (name, inputs, hidden, outputs, output) in nets {
        let arch = Architecture {
            inputs,
            hidden,
            outputs,
            output,
        };
        let net = Mlp::new(arch, Normalisation::identity(inputs), 1).expect("net");
        let x: Vec<f64> = (0..inputs).map(|i| 0.1 * i as f64).collect();
        let mut ws = net.workspace();
        g.bench_function(format!("single_forward_{name}"), |b| {
            b.iter(|| net.forward_into(black_box(&x), &mut ws).expect("forward")[0])
        });
        let batch: Vec<f64> = (0..1000 * inputs).map(|i| (i % 17) as f64 * 0.05).collect();
        g.bench_function(format!("batch_forward_1000_{name}"), |b| {
            b.iter(|| net.forward_batch(black_box(&batch)).expect("batch"))
        });
    }
    g.finish();
}

criterion_group!(benches, predictor);
criterion_main!(benches);
