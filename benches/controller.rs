//! One controller step for the whole platoon, 6 and 1,000 vehicles (DESIGN §12: ≤ 1 ms for
//! 1,000 vehicles).
//!
//! `cargo bench --bench controller`

use std::hint::black_box;
use std::sync::Arc;

use _core::control::{
    Conditions, Controller, EmergencyRouting, ExactBound, FixedBound, Idc, IdcParams, NoForecast,
    Scdc, ScdcParams, StepInput, Vcdc, VcdcParams,
};
use _core::network::NetworkProfile;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

const DT: f64 = 0.1;

struct Platoon {
    positions: Vec<f64>,
    speeds: Vec<f64>,
    accelerations: Vec<f64>,
    lengths: Vec<f64>,
    delays: Vec<f64>,
}

fn platoon(n: usize) -> Platoon {
    // Gaps around the safe distance so every branch of the mapping is taken somewhere.
    let positions = (0..n)
        .map(|i| -(i as f64) * (4.5 + 20.0 + (i % 7) as f64))
        .collect();
    Platoon {
        positions,
        speeds: (0..n).map(|i| 20.0 + (i % 5) as f64 * 0.3).collect(),
        accelerations: vec![0.0; n],
        lengths: vec![4.5; n],
        delays: (0..n).map(|i| (i % 4) as f64 * 0.01).collect(),
    }
}

fn bench_step(c: &mut Criterion, name: &str, make: &dyn Fn() -> Box<dyn Controller>) {
    bench_step_with(c, name, make, &[6, 1000], &|_| {
        Conditions::new(20.0, 10.0, 6).unwrap()
    });
}

fn bench_step_with(
    c: &mut Criterion,
    name: &str,
    make: &dyn Fn() -> Box<dyn Controller>,
    sizes: &[usize],
    conditions: &dyn Fn(u64) -> Conditions,
) {
    let mut group = c.benchmark_group("control");
    for &n in sizes {
        let p = platoon(n);
        let mut ctrl = make();
        let mut t = 0.0;
        let mut k = 0u64;
        group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
            b.iter(|| {
                t += DT;
                k += 1;
                let input = StepInput {
                    positions: &p.positions,
                    speeds: &p.speeds,
                    accelerations: &p.accelerations,
                    lengths: &p.lengths,
                    time_s: t,
                    dt_s: DT,
                    conditions: conditions(k),
                    beacon_delays_s: &p.delays,
                    emergency: &[],
                    emergency_delays_s: &p.delays,
                    emergency_routing: EmergencyRouting::Follower,
                    emergency_receive_delays_s: &[],
                };
                black_box(ctrl.step(black_box(&input)).unwrap())
            })
        });
    }
    group.finish();
}

fn control(c: &mut Criterion) {
    bench_step(c, "idc_fixed_bound", &|| {
        let bound = Arc::new(FixedBound::new(0.1).unwrap());
        Box::new(Idc::new(IdcParams::default(), bound, Box::new(NoForecast)).unwrap())
    });
    bench_step(c, "idc_exact_cellular_cached", &|| {
        let profile = NetworkProfile::from_kind("cellular").unwrap();
        let bound = Arc::new(ExactBound::from(profile));
        Box::new(Idc::new(IdcParams::default(), bound, Box::new(NoForecast)).unwrap())
    });
    // Every step a condition level the cache has not seen recently (32 levels > 16 entries):
    // the cost of one exact bound per step.
    for kind in ["cellular", "mmwave", "hybrid"] {
        bench_step_with(
            c,
            &format!("idc_exact_{kind}_cache_miss"),
            &|| {
                let profile = NetworkProfile::from_kind(kind).unwrap();
                let bound = Arc::new(ExactBound::from(profile));
                Box::new(Idc::new(IdcParams::default(), bound, Box::new(NoForecast)).unwrap())
            },
            &[1000],
            &|k| {
                Conditions::new(
                    20.0 - (k % 32) as f64 * 0.25,
                    2.0 + (k % 32) as f64 * 0.1,
                    6,
                )
                .unwrap()
            },
        );
    }
    bench_step(c, "scdc", &|| {
        Box::new(Scdc::new(ScdcParams::default()).unwrap())
    });
    bench_step(c, "vcdc", &|| {
        Box::new(Vcdc::new(VcdcParams::default()).unwrap())
    });
}

criterion_group!(benches, control);
criterion_main!(benches);
