//! Soundness and tightness of the cellular V2V bounds against the simulator, on the grid of
//! DESIGN §5: n ∈ {4, 6, 10, 20} × utilisation ∈ {0.2, 0.5, 0.8} × saturated ∈ {no, yes}.
//!
//! ```text
//! cargo run --release --example cellular_tightness [packets per point, default 200000]
//! ```
//!
//! Prints one Markdown row per point: the worst ratio bound ÷ empirical tail over the compared
//! points where the bound is below 1 (≥ 1 means sound; ∞ when it is 1 at every point) and
//! delay_bound(ε) ÷ simulated ε-quantile at ε = 1e-2 and 1e-3. A second table compares the
//! mean delays (P-K, simulated, mean-delay bound), a third the service-time moments of the
//! fully saturated simulator with the fixed-point model.

use _core::montecarlo::cellular::simulate;
use _core::montecarlo::{compare_tail, tail_quantile};
use _core::network::cellular::{BoundMethod, CellularParams, CellularV2V, Contention};
use _core::network::DelayModel;

fn main() -> Result<(), _core::Error> {
    let packets: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200_000);
    println!(
        "| n | ρ | saturated | packets | points | min ε(d)/P̂ (mgf) | min (hoeffding) | \
         bound/quantile 1e-2 | 1e-3 | hoeffding 1e-2 | 1e-3 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut means = Vec::new();
    for &n in &[4usize, 6, 10, 20] {
        for &rho in &[0.2, 0.5, 0.8] {
            for &saturated in &[false, true] {
                // The saturated model (DESIGN §2, §5): its bound against both simulators.
                let base = CellularV2V::new(CellularParams {
                    n_vehicles: n,
                    contention: Contention::Saturated,
                    ..CellularParams::default()
                })?;
                let model = base.with_arrival_rate(rho / base.service_time_mean_s())?;
                let sample = simulate(model.params(), packets, 42 + n as u64, saturated)?;
                let hoeffding = model.hoeffding();
                let worst = |m: &dyn DelayModel| -> Result<(usize, f64), _core::Error> {
                    let pts = compare_tail(m, &sample.delays_s, 400)?;
                    // Where ε(d) = 1 the comparison is trivially sound; the margin that matters is
                    // at the points where the bound is informative.
                    let w = pts
                        .iter()
                        .filter(|p| p.bound < 1.0)
                        .map(|p| p.bound / p.empirical)
                        .fold(f64::INFINITY, f64::min);
                    Ok((pts.len(), w))
                };
                let (points, w_mgf) = worst(&model)?;
                let (_, w_h) = worst(&hoeffding)?;
                let ratio = |method: BoundMethod, eps: f64| -> String {
                    match tail_quantile(&sample.delays_s, eps) {
                        Some(q) => match model.delay_bound_with(method, eps) {
                            Ok(d) => format!("{:.2}", d / q),
                            Err(e) => format!("{e}"),
                        },
                        None => "–".into(),
                    }
                };
                let sim_mean = sample.delays_s.iter().sum::<f64>() / sample.delays_s.len() as f64;
                means.push(format!(
                    "| {n} | {rho} | {} | {:.4} | {sim_mean:.4} | {:.4} |",
                    if saturated { "yes" } else { "no" },
                    model.mean_delay_s()?,
                    model.mean_delay_bound_s()?,
                ));
                println!(
                    "| {n} | {rho} | {} | {packets} | {points} | {w_mgf:.3} | {w_h:.3} | {} | {} | {} | {} |",
                    if saturated { "yes" } else { "no" },
                    ratio(BoundMethod::Mgf, 1e-2),
                    ratio(BoundMethod::Mgf, 1e-3),
                    ratio(BoundMethod::Hoeffding, 1e-2),
                    ratio(BoundMethod::Hoeffding, 1e-3),
                );
            }
        }
    }
    println!();
    println!("| n | ρ | saturated | P-K mean (s) | simulated mean (s) | mean-delay bound (s) |");
    println!("|---|---|---|---|---|---|");
    for row in &means {
        println!("{row}");
    }
    // The decoupling approximation: every station saturated (the tagged one by an arrival rate
    // far above its capacity), simulated service-time moments against the fixed-point model.
    println!();
    println!("| n | E[δ] model (s) | simulated | Var δ model (s²) | simulated | loss model | simulated |");
    println!("|---|---|---|---|---|---|---|");
    for &n in &[2usize, 4, 6, 10, 20] {
        let m = CellularV2V::new(CellularParams {
            n_vehicles: n,
            arrival_rate: 1e4,
            contention: Contention::Saturated,
            ..CellularParams::default()
        })?;
        let s = simulate(m.params(), packets, 1, true)?;
        let k = s.service_s.len() as f64;
        let mean = s.service_s.iter().sum::<f64>() / k;
        let var = s.service_s.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1.0);
        println!(
            "| {n} | {:.5} | {mean:.5} ± {:.5} | {:.3e} | {var:.3e} | {:.4} | {:.4} |",
            m.service_time_mean_s(),
            (var / k).sqrt(),
            m.service_time_var_s2(),
            m.loss_probability(),
            s.retry_drops as f64 / k,
        );
    }
    Ok(())
}
