//! Diagnosis of the grid points where the load-aware cellular bound is beaten (docs/model.md,
//! "Load-aware contention", diagnosis): how busy the *other* stations are while a packet waits,
//! by how long it waits, against the model's ρ_o.
//!
//! ```text
//! cargo run --release --example cellular_metastable [packets per point, default 2000000]
//! ```
//!
//! An instrumented copy of the unsaturated simulator's event loop (`src/montecarlo/cellular.rs`:
//! same protocol, every station Poisson, every station's delivered packets recorded; the warm-up
//! is the first 10⁶ slots) that also records, for each delivered packet, the time-average
//! fraction of the n − 1 other stations that are backlogged during its sojourn. Printed per delay
//! bucket (quantiles of the simulated delay), for the points of `examples/cellular_load_aware.rs`
//! (same λ, same seeds).

use std::collections::VecDeque;

use _core::network::cellular::{contention_windows, CellularParams, CellularV2V, Contention};
use rand::Rng as _;
use rand_distr::Exp1;

const IDLE: u32 = u32::MAX;

/// (delay in slots, mean fraction of the others backlogged during the sojourn) per packet.
fn run(p: &CellularParams, packets: usize, seed: u64) -> Vec<(f64, f64)> {
    let n = p.n_vehicles;
    let windows: Vec<u32> = contention_windows(p).iter().map(|&w| w as u32).collect();
    let lam = n as f64 * p.arrival_rate_per_slot();
    let mut rng = _core::rng::rng(seed);
    let (mut counter, mut stage) = (vec![IDLE; n], vec![0usize; n]);
    // Each queued packet keeps its arrival time and the busy-station area ∫#backlogged dt then.
    let mut queue: Vec<VecDeque<(f64, f64)>> = vec![VecDeque::new(); n];
    let (mut t, mut area) = (0.0f64, 0.0f64);
    let mut next = rng.sample::<f64, _>(Exp1) / lam;
    let mut out = Vec::with_capacity(packets);
    let mut tx = Vec::with_capacity(n);
    while out.len() < packets {
        let busy = counter.iter().filter(|&&c| c != IDLE).count() as f64;
        let c_min = counter.iter().copied().min().unwrap_or(IDLE);
        if c_min > 0 {
            let until = ((next - t) / p.idle_slots).floor() + 1.0;
            let k = if c_min == IDLE {
                until
            } else {
                until.min(f64::from(c_min))
            };
            for c in counter.iter_mut().filter(|c| **c != IDLE) {
                *c -= k as u32;
            }
            t += k * p.idle_slots;
            area += k * p.idle_slots * busy;
        } else {
            tx.clear();
            for (i, c) in counter.iter_mut().enumerate() {
                if *c == 0 {
                    tx.push(i);
                } else if *c != IDLE {
                    *c -= 1;
                }
            }
            let ok = tx.len() == 1;
            let dt = if ok {
                p.success_slots
            } else {
                p.collision_slots
            };
            t += dt;
            area += dt * busy;
            for &i in &tx {
                let done = if ok {
                    let (at, a0) = queue[i][0];
                    if t > 1e6 {
                        let others = ((area - a0) / (t - at) - 1.0) / (n as f64 - 1.0);
                        out.push((t - at, others));
                    }
                    true
                } else if stage[i] == p.last_stage {
                    true
                } else {
                    stage[i] += 1;
                    counter[i] = rng.random_range(0..=windows[stage[i]]);
                    false
                };
                if done {
                    queue[i].pop_front();
                    if queue[i].is_empty() {
                        counter[i] = IDLE;
                    } else {
                        stage[i] = 0;
                        counter[i] = rng.random_range(0..=windows[0]);
                    }
                }
            }
        }
        while next < t {
            let i = rng.random_range(0..n);
            let at = next;
            next += rng.sample::<f64, _>(Exp1) / lam;
            if queue[i].len() < p.buffer {
                queue[i].push_back((at, area));
                if queue[i].len() == 1 {
                    stage[i] = 0;
                    counter[i] = rng.random_range(0..=windows[0]);
                }
            }
        }
    }
    out
}

fn main() -> Result<(), _core::Error> {
    let packets: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2_000_000);
    let buckets = [0.5, 1e-1, 1e-2, 1e-3, 1e-4];
    println!(
        "| n | ρ | ρ_o | others busy while D in [q(0.5), q(1e-1), q(1e-2), q(1e-3), q(1e-4), ∞) |"
    );
    println!("|---|---|---|---|");
    // The five beaten points and sound neighbours (index i: ρ = 0.05 + 0.1 i, seed as the grid).
    for &(n, i) in &[
        (10usize, 5u32),
        (15, 4),
        (15, 5),
        (15, 7),
        (15, 8),
        (30, 7),
        (30, 8),
    ] {
        let rho = 0.05 + 0.1 * f64::from(i);
        let model = CellularV2V::new(CellularParams::for_vehicles(n, 1.0, Contention::LoadAware))?
            .with_utilisation(rho)?;
        let sample = run(model.params(), packets, 1000 + n as u64 * 17 + u64::from(i));
        let mut sorted: Vec<f64> = sample.iter().map(|s| s.0).collect();
        sorted.sort_by(f64::total_cmp);
        let q = |e: f64| sorted[((1.0 - e) * sorted.len() as f64) as usize];
        let mut edges = vec![q(buckets[0])];
        edges.extend(buckets[1..].iter().map(|&e| q(e)));
        edges.push(f64::INFINITY);
        let cells: Vec<String> = edges
            .windows(2)
            .map(|w| {
                let sel: Vec<f64> = sample
                    .iter()
                    .filter(|s| s.0 >= w[0] && s.0 < w[1])
                    .map(|s| s.1)
                    .collect();
                format!("{:.3}", sel.iter().sum::<f64>() / sel.len().max(1) as f64)
            })
            .collect();
        println!(
            "| {n} | {rho:.2} | {:.3} | {} |",
            model.others_busy_probability(),
            cells.join(" / ")
        );
    }
    Ok(())
}
