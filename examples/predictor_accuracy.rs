//! Accuracy of the Markov predictor (smoothed table, neural fit, both) against persistence and
//! the raw frequency table on generated network-condition traces.
//!
//! ```text
//! cargo run --release --example predictor_accuracy -- [n_steps] [seed]
//! ```
//!
//! The first 80 % of each trace fits the predictor, the last 20 % is held out.

use std::time::Instant;

use _core::predict::{MarkovPredictor, PredictorConfig, Source};
use _core::trace::{generate, TraceParams};

fn main() -> _core::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let n_steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let params = TraceParams::default();
    let trace = generate(&params, n_steps, seed)?;
    let split = n_steps * 4 / 5;
    println!(
        "trace: default TraceParams, {n_steps} steps of {} s, seed {seed}; fit on {split}, \
         held out {}",
        params.step_s,
        n_steps - split
    );
    let columns: [(&str, Vec<f64>, f64, f64); 3] = [
        ("snr_db", trace.snr_db.clone(), 5.0, 30.0),
        ("arrival_rate", trace.arrival_rate.clone(), 0.0, 80.0),
        ("n_vehicles", trace.n_vehicles_f64(), 0.0, 24.0),
    ];
    println!();
    println!("| parameter | [low, high], K, n | source | log-loss | top-1 | p=0 events |");
    println!("|---|---|---|---|---|---|");
    for (name, values, low, high) in columns {
        let mut config = PredictorConfig::new(low, high);
        config.seed = seed;
        let mut p = MarkovPredictor::new(config)?;
        let t0 = Instant::now();
        p.fit(&values[..split])?;
        let fit_s = t0.elapsed().as_secs_f64();
        let held = &values[split..];
        for (label, source) in [
            ("persistence", Source::Persistence),
            ("frequency table", Source::FrequencyTable),
            ("smoothed table", Source::SmoothedTable),
            ("neural", Source::Neural),
            ("predictor (table + neural)", Source::Predictor),
        ] {
            let e = p.evaluate(held, source)?;
            println!(
                "| {name} | [{low}, {high}], {}, {} | {label} | {:.4} | {:.4} | {} |",
                p.config().levels,
                p.config().order,
                e.log_loss,
                e.top1,
                e.zero_probability
            );
        }
        let m = p.metrics();
        eprintln!(
            "{name}: fit {fit_s:.2} s, {} histories seen, clipped {}, neural-table TV mean {:.4} max {:.4}",
            p.seen_histories(),
            p.clipped(),
            m["tv_distance_mean_seen"],
            m["tv_distance_max_seen"]
        );
    }
    Ok(())
}
