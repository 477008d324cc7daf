//! Soundness and tightness of the load-aware cellular bound (DESIGN §15) against the
//! unsaturated simulator (every station Poisson), on n ∈ {2, 3, 4, 6, 10, 15, 20, 30, 50} ×
//! ρ ∈ {0.05, 0.15, …, 0.95}, ρ the model's utilisation λ·E[δ] (`with_utilisation`).
//!
//! ```text
//! cargo run --release --example cellular_load_aware [packets per point, default 2000000]
//!     [fresh | protocols | point N RHO SEED COUNT]
//! ```
//!
//! `fresh`: other n, ρ and seeds than the grid's; `protocols`: four other back-off protocols and
//! slot durations (W, m, M, t_s, t_c) at other n and ρ; `point`: one (n, ρ) of the paper's
//! protocol with COUNT seeds from SEED (long runs of a single point).
//!
//! One Markdown row per point: the protocol, n, ρ, the seed, λ, the simulated utilisation (λ × the simulated mean service
//! time), ρ_o, p_c, delay_bound(ε) ÷ simulated ε-quantile at ε = 1e-2, 1e-3, 1e-4, and the
//! smallest ε(d)/P̂(D > d) over the compared d (≥ 100 samples beyond d; < 1 would be a
//! violation). Then the median and worst ratio per ε, and the number of unsound points.

use _core::montecarlo::cellular::simulate;
use _core::montecarlo::{compare_tail, tail_quantile};
use _core::network::cellular::{CellularParams, CellularV2V, Contention};
use _core::network::DelayModel;

const EPSILONS: [f64; 3] = [1e-2, 1e-3, 1e-4];
/// Points whose model loss probability exceeds this are reported, not simulated: the simulator
/// keeps every dropped packet's service time, 1/(1 − loss) per delivered one.
const MAX_LOSS: f64 = 0.95;

fn main() -> Result<(), _core::Error> {
    let args: Vec<String> = std::env::args().collect();
    let packets: usize = args
        .get(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2_000_000);
    // `fresh`: points off the grid (other n, ρ and seeds), as a check on cases not tuned for;
    // `protocols`: other back-off protocols and slot durations than the paper's (W, m, M, t_s,
    // t_c), at fresh n and ρ; `point N RHO SEED COUNT`: one point, COUNT seeds from SEED.
    let mode = args.get(2).cloned().unwrap_or_default();
    let arg = |i: usize, what: &str| -> f64 {
        args.get(i)
            .and_then(|a| a.parse().ok())
            .unwrap_or_else(|| panic!("point mode: argument {i} ({what}) missing or not a number"))
    };
    let paper = CellularParams::for_vehicles(2, 1.0, Contention::LoadAware);
    // (protocol, n, ρ, seed) of every point.
    let grid = |protocols: &[CellularParams], ns: &[usize], rhos: &[f64], seed0: u64| {
        let mut jobs = Vec::new();
        for (j, protocol) in protocols.iter().enumerate() {
            for &n in ns {
                for (i, &rho) in rhos.iter().enumerate() {
                    let seed = seed0 + 10_000 * j as u64 + n as u64 * 17 + i as u64;
                    jobs.push((protocol.clone(), n, rho, seed));
                }
            }
        }
        jobs
    };
    let jobs: Vec<(CellularParams, usize, f64, u64)> = match mode.as_str() {
        "fresh" => grid(&[paper], &[5, 8, 12, 25, 40], &[0.1, 0.3, 0.6, 0.9], 90_000),
        "protocols" => grid(
            &[
                (8, 3, 5, 10.0, 5.0),
                (16, 5, 7, 10.0, 5.0),
                (2, 2, 3, 10.0, 5.0),
                (4, 3, 5, 4.0, 3.0),
            ]
            .iter()
            .map(|&(w, m, big_m, t_s, t_c)| CellularParams {
                cw_min: w,
                max_doublings: m,
                last_stage: big_m,
                success_slots: t_s,
                collision_slots: t_c,
                ..paper.clone()
            })
            .collect::<Vec<_>>(),
            &[3, 7, 20, 45],
            &[0.2, 0.5, 0.8, 0.93],
            70_000,
        ),
        "point" => {
            let (n, rho, seed, count) =
                (arg(3, "N"), arg(4, "RHO"), arg(5, "SEED"), arg(6, "COUNT"));
            (0..count as u64)
                .map(|s| (paper.clone(), n as usize, rho, seed as u64 + s))
                .collect()
        }
        _ => grid(
            &[paper],
            &[2, 3, 4, 6, 10, 15, 20, 30, 50],
            &(0u32..10)
                .map(|i| 0.05 + 0.1 * f64::from(i))
                .collect::<Vec<_>>(),
            1000,
        ),
    };
    println!("| W, m, M, t_s, t_c | n | ρ | seed | λ (/s) | simulated ρ | ρ_o | p_c | 1e-2 | 1e-3 | 1e-4 | min ε(d)/P̂ |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut ratios: [Vec<f64>; 3] = Default::default();
    let mut unsound = 0;
    let mut unbounded = 0;
    let mut collapsed = 0;
    for (protocol, n, rho, seed) in jobs {
        let name = format!(
            "{}, {}, {}, {}, {}",
            protocol.cw_min,
            protocol.max_doublings,
            protocol.last_stage,
            protocol.success_slots,
            protocol.collision_slots
        );
        let model = CellularV2V::new(CellularParams {
            n_vehicles: n,
            ..protocol.clone()
        })?
        .with_utilisation(rho)?;
        let p = model.params();
        if model.loss_probability() > MAX_LOSS {
            // A collapsed channel: most packets are dropped, and the simulation would
            // need (and store) 1/(1 − loss) attempts per delivered packet.
            println!(
                "| {name} | {n} | {rho:.2} | {seed} | {:.3} | – | {:.3} | {:.3} | loss {:.3}: not simulated | | | |",
                p.arrival_rate,
                model.others_busy_probability(),
                model.fixed_point().0,
                model.loss_probability(),
            );
            collapsed += 1;
            continue;
        }
        let sample = simulate(p, packets, seed, false)?;
        let served = sample.service_s.iter().sum::<f64>() / sample.service_s.len() as f64;
        let mut cells = Vec::new();
        if model.delay_bound(0.5).is_err() {
            // No finite bound (the chain's top state cannot empty): the simulated
            // quantiles, in seconds, show whether the channel really congests there.
            for &eps in &EPSILONS {
                let q = tail_quantile(&sample.delays_s, eps);
                cells.push(q.map_or("–".into(), |q| format!("unbounded ({q:.3} s)")));
            }
            unbounded += 1;
            println!(
                "| {name} | {n} | {rho:.2} | {seed} | {:.3} | {:.3} | {:.3} | {:.3} | {} | – |",
                p.arrival_rate,
                p.arrival_rate * served,
                model.others_busy_probability(),
                model.fixed_point().0,
                cells.join(" | "),
            );
            continue;
        }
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
            "| {name} | {n} | {rho:.2} | {seed} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {worst:.2} |",
            p.arrival_rate,
            p.arrival_rate * served,
            model.others_busy_probability(),
            model.fixed_point().0,
            cells.join(" | "),
        );
    }
    println!();
    println!("| ε | points | median | worst (largest) | smallest |");
    println!("|---|---|---|---|---|");
    for (k, &eps) in EPSILONS.iter().enumerate() {
        let v = &mut ratios[k];
        if v.is_empty() {
            // Too few packets for this ε at every point.
            println!("| {eps:e} | 0 | – | – | – |");
            continue;
        }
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
    println!(
        "points without a finite bound (the busy chain's top state cannot empty): {unbounded}"
    );
    println!("points not simulated (model loss probability > {MAX_LOSS}): {collapsed}");
    Ok(())
}
