//! Soundness and tightness of the load-aware cellular bound (DESIGN §15) against the
//! unsaturated simulator (every station Poisson), on n ∈ {2, 3, 4, 6, 10, 15, 20, 30, 50} ×
//! ρ ∈ {0.05, 0.15, …, 0.95}, ρ the model's utilisation λ·E[δ] (`with_utilisation`).
//!
//! ```text
//! cargo run --release --example cellular_load_aware [packets per point, default 2000000] [fresh]
//! ```
//!
//! One Markdown row per point: λ, the simulated utilisation (λ × the simulated mean service
//! time), ρ_o, p_c, delay_bound(ε) ÷ simulated ε-quantile at ε = 1e-2, 1e-3, 1e-4, and the
//! smallest ε(d)/P̂(D > d) over the compared d (≥ 100 samples beyond d; < 1 would be a
//! violation). Then the median and worst ratio per ε, and the number of unsound points.

use _core::montecarlo::cellular::simulate;
use _core::montecarlo::{compare_tail, tail_quantile};
use _core::network::cellular::{CellularParams, CellularV2V, Contention};
use _core::network::DelayModel;

const EPSILONS: [f64; 3] = [1e-2, 1e-3, 1e-4];

fn main() -> Result<(), _core::Error> {
    let packets: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2_000_000);
    // `fresh`: points off the grid (other n, ρ and seeds), as a check on cases not tuned for.
    let fresh = std::env::args().nth(2).as_deref() == Some("fresh");
    let (ns, rhos, seed0): (&[usize], Vec<f64>, u64) = if fresh {
        (&[5, 8, 12, 25, 40], vec![0.1, 0.3, 0.6, 0.9], 90_000)
    } else {
        (
            &[2, 3, 4, 6, 10, 15, 20, 30, 50],
            (0u32..10).map(|i| 0.05 + 0.1 * f64::from(i)).collect(),
            1000,
        )
    };
    println!("| n | ρ | λ (/s) | simulated ρ | ρ_o | p_c | 1e-2 | 1e-3 | 1e-4 | min ε(d)/P̂ |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut ratios: [Vec<f64>; 3] = Default::default();
    let mut unsound = 0;
    for &n in ns {
        for (i, &rho) in rhos.iter().enumerate() {
            let model =
                CellularV2V::new(CellularParams::for_vehicles(n, 1.0, Contention::LoadAware))?
                    .with_utilisation(rho)?;
            let p = model.params();
            let sample = simulate(p, packets, seed0 + n as u64 * 17 + i as u64, false)?;
            let served = sample.service_s.iter().sum::<f64>() / sample.service_s.len() as f64;
            let mut cells = Vec::new();
            for (k, &eps) in EPSILONS.iter().enumerate() {
                match tail_quantile(&sample.delays_s, eps) {
                    Some(q) => {
                        let r = model.delay_bound(eps)? / q;
                        ratios[k].push(r);
                        cells.push(format!("{r:.2}"));
                    }
                    None => cells.push("–".into()),
                }
            }
            let worst = compare_tail(&model as &dyn DelayModel, &sample.delays_s, 400)?
                .iter()
                .filter(|t| t.bound < 1.0)
                .map(|t| t.bound / t.empirical)
                .fold(f64::INFINITY, f64::min);
            if worst < 1.0 {
                unsound += 1;
            }
            println!(
                "| {n} | {rho:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {worst:.2} |",
                p.arrival_rate,
                p.arrival_rate * served,
                model.others_busy_probability(),
                model.fixed_point().0,
                cells.join(" | "),
            );
        }
    }
    println!();
    println!("| ε | points | median | worst (largest) | smallest |");
    println!("|---|---|---|---|---|");
    for (k, &eps) in EPSILONS.iter().enumerate() {
        let v = &mut ratios[k];
        v.sort_by(f64::total_cmp);
        let median = if v.len() % 2 == 1 {
            v[v.len() / 2]
        } else {
            0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
        };
        println!(
            "| {eps:e} | {} | {median:.2} | {:.2} | {:.2} |",
            v.len(),
            v[v.len() - 1],
            v[0]
        );
    }
    println!();
    println!("points where the simulation beats the bound: {unsound}");
    Ok(())
}
