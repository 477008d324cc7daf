//! The Markov predictor: smoothing limits, rows summing to 1, held-out accuracy against
//! persistence, the neural fit's distance to the table, the horizon roll-out against a Monte
//! Carlo simulation of the same chain, monotone worst cases, save/load, invalid arguments.

use std::path::PathBuf;

use _core::model_file::ModelFile;
use _core::predict::{ConditionPredictors, Direction, MarkovPredictor, PredictorConfig, Source};
use _core::rng::rng;
use _core::trace::{generate, Trace, TraceParams};
use _core::Error;
use rand::Rng as _;

fn trace() -> Trace {
    generate(&TraceParams::default(), 20_000, 1).unwrap()
}

fn snr_config() -> PredictorConfig {
    PredictorConfig::new(5.0, 30.0)
}

fn fitted_snr(values: &[f64]) -> MarkovPredictor {
    let mut p = MarkovPredictor::new(snr_config()).unwrap();
    p.fit(values).unwrap();
    p
}

fn all_histories(order: usize, levels: usize) -> Vec<Vec<usize>> {
    let mut out = vec![vec![]];
    for _ in 0..order {
        out = out
            .into_iter()
            .flat_map(|h| {
                (0..levels).map(move |l| {
                    let mut h = h.clone();
                    h.push(l);
                    h
                })
            })
            .collect();
    }
    out
}

#[test]
fn rows_sum_to_one_for_seen_and_unseen_histories() {
    let t = trace();
    let p = fitted_snr(&t.snr_db[..16_000]);
    let (mut seen, mut unseen) = (0, 0);
    for h in all_histories(2, 8) {
        let row = p.transition_row(&h).unwrap();
        assert_eq!(row.len(), 8);
        assert!(
            row.iter().all(|&x| (0.0..=1.0).contains(&x)),
            "{h:?}: {row:?}"
        );
        assert!(
            (row.iter().sum::<f64>() - 1.0).abs() < 1e-12,
            "{h:?}: {row:?}"
        );
        let neural = p.neural_row(&h).unwrap();
        assert!((neural.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        if p.history_count(&h).unwrap() > 0 {
            seen += 1;
            let s = p.smoothed_row(&h).unwrap().unwrap();
            assert!((s.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        } else {
            unseen += 1;
            assert!(p.smoothed_row(&h).unwrap().is_none());
            assert_eq!(row, neural, "an unseen history is predicted by the network");
        }
    }
    assert!(seen > 10 && unseen > 10, "seen {seen}, unseen {unseen}");
}

#[test]
fn confidence_limits_of_the_smoothing() {
    let t = trace();
    let values = &t.snr_db[..4_000];
    let mut hard = snr_config();
    hard.zeta = f64::NEG_INFINITY;
    hard.train.epochs = 1;
    let mut hard = MarkovPredictor::new(hard).unwrap();
    hard.fit(values).unwrap();
    let mut soft = snr_config();
    soft.zeta = -1e-4;
    soft.train.epochs = 1;
    let mut soft = MarkovPredictor::new(soft).unwrap();
    soft.fit(values).unwrap();
    let mut checked = 0;
    for h in all_histories(2, 8) {
        let Some(raw) = hard.frequency_row(&h).unwrap() else {
            continue;
        };
        // ζ → −∞: F = 1, the smoothed row is the frequency row exactly.
        assert_eq!(hard.smoothed_row(&h).unwrap().unwrap(), raw);
        assert_eq!(hard.confidence(&h).unwrap(), 1.0);
        // |ζ| small: F ≈ ζC ≈ 0, almost all mass on the unseen successors (when there are any).
        let s = soft.smoothed_row(&h).unwrap().unwrap();
        let unseen_mass: f64 = s
            .iter()
            .zip(&raw)
            .filter(|(_, r)| **r == 0.0)
            .map(|(v, _)| v)
            .sum();
        let c = soft.history_count(&h).unwrap() as f64;
        if raw.contains(&0.0) {
            let expected = (-1e-4 * c).exp();
            assert!(
                (unseen_mass - expected).abs() < 1e-12,
                "{unseen_mass} vs {expected}"
            );
            assert!(unseen_mass > 0.5, "{h:?}: C = {c}");
            checked += 1;
        }
    }
    assert!(checked >= 5);
}

/// Held-out last 20 % of a 20,000-step trace (default TraceParams, seed 1). Claims that held on
/// all five seeds checked (docs/model.md): on the SNR the predictor beats persistence in
/// log-loss and top-1; on the SNR and the arrival rate the network alone beats persistence in
/// log-loss; the neural fit stays within a count-weighted mean total-variation distance of 0.05
/// (max 0.25) of the smoothed table on seen histories.
#[test]
fn beats_persistence_on_held_out_data_and_the_network_fits_the_table() {
    let t = trace();
    let cases: [(&str, &[f64], f64, f64); 2] = [
        ("snr_db", &t.snr_db, 5.0, 30.0),
        ("arrival_rate", &t.arrival_rate, 0.0, 80.0),
    ];
    for (name, values, low, high) in cases {
        let mut p = MarkovPredictor::new(PredictorConfig::new(low, high)).unwrap();
        p.fit(&values[..16_000]).unwrap();
        let held = &values[16_000..];
        let persistence = p.evaluate(held, Source::Persistence).unwrap();
        let predictor = p.evaluate(held, Source::Predictor).unwrap();
        let neural = p.evaluate(held, Source::Neural).unwrap();
        assert!(
            neural.log_loss < persistence.log_loss,
            "{name}: neural {neural:?} persistence {persistence:?}"
        );
        if name == "snr_db" {
            assert!(
                predictor.log_loss < persistence.log_loss && predictor.top1 > persistence.top1,
                "{name}: predictor {predictor:?} persistence {persistence:?}"
            );
        }
        let (mean_tv, max_tv) = p.neural_table_distance().unwrap();
        assert!(
            mean_tv < 0.05 && max_tv < 0.25,
            "{name}: TV mean {mean_tv}, max {max_tv}"
        );
    }
}

/// The roll-out's exceedance probabilities against 20,000 simulated paths of the same chain
/// (rows drawn from `transition_row`): within 4.5 standard errors at every level.
#[test]
fn horizon_exceedance_matches_a_simulation_of_the_chain() {
    let t = trace();
    let p = fitted_snr(&t.snr_db[..16_000]);
    let horizon = 12;
    for (history, direction) in [
        (vec![5usize, 5], Direction::LowIsWorse),
        (vec![2, 3], Direction::HighIsWorse),
    ] {
        let exact = p.horizon_exceedance(&history, horizon, direction).unwrap();
        let mut g = rng(17);
        let paths = 20_000;
        let mut hits = [0usize; 8];
        for _ in 0..paths {
            let mut h = history.clone();
            let mut worst: Option<usize> = None;
            for _ in 0..horizon {
                let row = p.transition_row(&h).unwrap();
                let u: f64 = g.random();
                let mut acc = 0.0;
                let mut x = 7;
                for (l, q) in row.iter().enumerate() {
                    acc += q;
                    if u < acc {
                        x = l;
                        break;
                    }
                }
                let sev = match direction {
                    Direction::HighIsWorse => x,
                    Direction::LowIsWorse => 7 - x,
                };
                worst = Some(worst.map_or(sev, |w| w.max(sev)));
                h = vec![h[1], x];
            }
            let w = worst.unwrap();
            for (l, hit) in hits.iter_mut().enumerate() {
                let sev = match direction {
                    Direction::HighIsWorse => l,
                    Direction::LowIsWorse => 7 - l,
                };
                if w >= sev {
                    *hit += 1;
                }
            }
        }
        for l in 0..8 {
            let sim = hits[l] as f64 / paths as f64;
            let se = (exact[l] * (1.0 - exact[l]) / paths as f64)
                .sqrt()
                .max(1e-4);
            assert!(
                (sim - exact[l]).abs() < 4.5 * se,
                "{history:?} level {l}: roll-out {} vs simulated {sim}",
                exact[l]
            );
        }
    }
}

#[test]
fn worst_case_is_never_less_severe_over_a_longer_horizon() {
    let t = trace();
    let p = fitted_snr(&t.snr_db[..16_000]);
    let mut rate = MarkovPredictor::new(PredictorConfig::new(0.0, 80.0)).unwrap();
    rate.fit(&t.arrival_rate[..16_000]).unwrap();
    for start in (16_000..19_900).step_by(450) {
        let snr_hist = &t.snr_db[start - 5..start];
        let rate_hist = &t.arrival_rate[start - 5..start];
        let mut prev_snr = f64::INFINITY;
        let mut prev_rate = f64::NEG_INFINITY;
        for horizon in [1, 2, 3, 5, 8, 13, 21, 34] {
            let s = p
                .worst_case(snr_hist, horizon, 0.05, Direction::LowIsWorse)
                .unwrap();
            let r = rate
                .worst_case(rate_hist, horizon, 0.05, Direction::HighIsWorse)
                .unwrap();
            assert!(
                s <= prev_snr,
                "SNR worst case rose from {prev_snr} to {s} at H = {horizon}"
            );
            assert!(
                r >= prev_rate,
                "rate worst case fell from {prev_rate} to {r} at H = {horizon}"
            );
            prev_snr = s;
            prev_rate = r;
        }
        // A lower threshold is never less severe either.
        let loose = p
            .worst_case(snr_hist, 10, 0.2, Direction::LowIsWorse)
            .unwrap();
        let strict = p
            .worst_case(snr_hist, 10, 0.01, Direction::LowIsWorse)
            .unwrap();
        assert!(strict <= loose);
    }
}

#[test]
fn observe_counts_online_and_condition_predictors_answer_for_a_controller() {
    let t = trace();
    let mut p = fitted_snr(&t.snr_db[..2_000]);
    let h = p.recent_levels();
    let before = p.history_count(&h).unwrap();
    let transitions = p.transitions();
    p.observe(t.snr_db[2_000]).unwrap();
    assert_eq!(p.history_count(&h).unwrap(), before + 1);
    assert_eq!(p.transitions(), transitions + 1);
    assert_eq!(p.recent_levels()[0], h[1]);

    let mut c = ConditionPredictors::new(
        PredictorConfig::new(5.0, 30.0),
        PredictorConfig::new(0.0, 80.0),
        PredictorConfig::new(0.0, 24.0),
    )
    .unwrap();
    let train = Trace {
        time_s: t.time_s[..10_000].to_vec(),
        snr_db: t.snr_db[..10_000].to_vec(),
        arrival_rate: t.arrival_rate[..10_000].to_vec(),
        n_vehicles: t.n_vehicles[..10_000].to_vec(),
        weather: Vec::new(),
    };
    c.fit(&train).unwrap();
    let short = c.worst_conditions_recent(1, 0.05).unwrap();
    let long = c.worst_conditions_recent(30, 0.05).unwrap();
    assert!(long.snr_db <= short.snr_db);
    assert!(long.arrival_rate >= short.arrival_rate);
    assert!(long.n_vehicles >= short.n_vehicles);
    assert!(
        long.n_vehicles >= 1,
        "a whole count of at least one vehicle"
    );
    let n: Vec<f64> = t.n_vehicles[9_990..10_000]
        .iter()
        .map(|&v| f64::from(v))
        .collect();
    let explicit = c
        .worst_conditions(
            &t.snr_db[9_990..10_000],
            &t.arrival_rate[9_990..10_000],
            &n,
            30,
            0.05,
        )
        .unwrap();
    assert_eq!(explicit, long);
}

#[test]
fn condition_series_are_checked_whole_and_fitted_all_or_nothing() {
    let small = |low: f64, high: f64, order: usize| {
        let mut c = PredictorConfig::new(low, high);
        c.order = order;
        c.levels = 4;
        c.hidden = vec![4];
        c.train.epochs = 2;
        c
    };
    // The vehicle-count predictor needs longer series (order 3) than the others (order 1).
    let mut c = ConditionPredictors::new(
        small(5.0, 30.0, 1),
        small(0.0, 80.0, 1),
        small(0.0, 24.0, 3),
    )
    .unwrap();
    let snr: Vec<f64> = (0..10).map(|i| 5.0 + 2.0 * f64::from(i)).collect();
    let rate: Vec<f64> = (0..10).map(|i| 8.0 * f64::from(i)).collect();
    let n: Vec<f64> = (0..10).map(|i| f64::from(1 + i % 5)).collect();
    c.fit_series(&snr, &rate, &n).unwrap();
    let before = c.clone();
    let expect = |r: Result<(), Error>, name: &str, expected: &str| match r {
        Err(Error::InvalidParameter {
            name: got,
            expected: e,
            ..
        }) => {
            assert_eq!(got, name);
            assert!(e.contains(expected), "{e}");
        }
        other => panic!("{name}: {other:?}"),
    };
    // Different lengths.
    expect(
        c.fit_series(&snr, &rate[..5], &n),
        "arrival_rate",
        "as long as snr_db (10",
    );
    expect(
        c.fit_series(&snr, &rate, &n[..9]),
        "n_vehicles",
        "as long as snr_db (10",
    );
    // Values observe() rejects.
    let mut bad = n.clone();
    bad[3] = 3.5;
    expect(
        c.fit_series(&snr, &rate, &bad),
        "n_vehicles[3]",
        "a whole number >= 1",
    );
    bad[3] = 0.0;
    expect(
        c.fit_series(&snr, &rate, &bad),
        "n_vehicles[3]",
        "a whole number >= 1",
    );
    let mut bad = rate.clone();
    bad[7] = -5.0;
    expect(c.fit_series(&snr, &bad, &n), "arrival_rate[7]", ">= 0");
    let mut bad = snr.clone();
    bad[0] = f64::NAN;
    expect(c.fit_series(&bad, &rate, &n), "snr_db[0]", "finite");
    // Valid rows, but too short for the order-3 predictor: the other two are not refitted.
    expect(
        c.fit_series(&[10.0, 20.0, 30.0], &[1.0, 2.0, 3.0], &[2.0, 2.0, 2.0]),
        "values",
        "order + 1 = 4",
    );
    assert_eq!(c, before, "a failed fit changed a predictor");
}

fn temp_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("safegap-predict-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn save_and_load_round_trip_and_reject_bad_files() {
    let t = trace();
    let mut p = fitted_snr(&t.snr_db[..8_000]);
    p.set_profile(serde_json::to_value(TraceParams::default()).unwrap());
    let path = temp_path("predictor.json");
    p.save(&path, "cargo test --test predict").unwrap();
    let q = MarkovPredictor::load(&path).unwrap();
    assert_eq!(p, q);
    for h in all_histories(2, 8) {
        assert_eq!(p.transition_row(&h).unwrap(), q.transition_row(&h).unwrap());
    }
    let hist = &t.snr_db[7_990..8_000];
    assert_eq!(
        p.worst_case(hist, 20, 0.05, Direction::LowIsWorse).unwrap(),
        q.worst_case(hist, 20, 0.05, Direction::LowIsWorse).unwrap()
    );

    let text = std::fs::read_to_string(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["kind"] = "surrogate".into();
    let file = ModelFile::from_json(&v.to_string(), "x.json").unwrap();
    assert!(matches!(
        MarkovPredictor::from_model_file(&file, "x.json"),
        Err(Error::ModelFile { ref reason, .. }) if reason.contains("kind")
    ));
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["state"]["counts"][0]["counts"] = serde_json::json!([1, 2]);
    let file = ModelFile::from_json(&v.to_string(), "x.json").unwrap();
    assert!(matches!(
        MarkovPredictor::from_model_file(&file, "x.json"),
        Err(Error::ModelFile { ref reason, .. }) if reason.contains("inconsistent")
    ));
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["state"]["config"]["levels"] = 9.into();
    let file = ModelFile::from_json(&v.to_string(), "x.json").unwrap();
    assert!(MarkovPredictor::from_model_file(&file, "x.json").is_err());
    std::fs::write(&path, &text[..text.len() - 10]).unwrap();
    assert!(matches!(
        MarkovPredictor::load(&path),
        Err(Error::ModelFile { .. })
    ));
    // An untrained predictor has nothing to save.
    let empty = MarkovPredictor::new(snr_config()).unwrap();
    assert!(matches!(
        empty.save(&path, "x"),
        Err(Error::InvalidParameter { .. })
    ));
}

fn invalid_name(r: Result<impl std::fmt::Debug, Error>) -> String {
    match r {
        Err(Error::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn invalid_arguments_are_named() {
    let with = |f: &dyn Fn(&mut PredictorConfig)| {
        let mut c = snr_config();
        f(&mut c);
        MarkovPredictor::new(c)
    };
    assert_eq!(invalid_name(with(&|c| c.order = 0)), "order");
    assert_eq!(invalid_name(with(&|c| c.levels = 1)), "levels");
    assert_eq!(invalid_name(with(&|c| c.zeta = 0.0)), "zeta");
    assert_eq!(invalid_name(with(&|c| c.zeta = f64::NAN)), "zeta");
    assert_eq!(invalid_name(with(&|c| c.high = 5.0)), "high");
    assert_eq!(invalid_name(with(&|c| c.low = f64::INFINITY)), "low");
    assert_eq!(
        invalid_name(with(&|c| {
            c.order = 8;
            c.levels = 64
        })),
        "levels"
    );
    let t = trace();
    let p = fitted_snr(&t.snr_db[..3_000]);
    let h = &t.snr_db[..5];
    assert_eq!(
        invalid_name(p.worst_case(h, 0, 0.05, Direction::LowIsWorse)),
        "horizon_steps"
    );
    assert_eq!(
        invalid_name(p.worst_case(h, 5, 0.0, Direction::LowIsWorse)),
        "threshold"
    );
    assert_eq!(
        invalid_name(p.worst_case(h, 5, 1.0, Direction::LowIsWorse)),
        "threshold"
    );
    assert_eq!(
        invalid_name(p.worst_case(&h[..1], 5, 0.05, Direction::LowIsWorse)),
        "history_values"
    );
    assert_eq!(invalid_name(p.predict_next(&[1.0, f64::NAN])), "value");
    assert_eq!(invalid_name(p.transition_row(&[1, 8])), "history_levels");
    assert_eq!(invalid_name(p.transition_row(&[1])), "history_levels");
    assert_eq!(invalid_name(p.level_value(8)), "level");
    assert_eq!(invalid_name(Direction::parse("up")), "direction");
    let mut q = MarkovPredictor::new(snr_config()).unwrap();
    assert_eq!(invalid_name(q.fit(&[1.0, 2.0])), "values");
    assert_eq!(
        invalid_name(q.evaluate(&t.snr_db[..10], Source::Neural)),
        "predictor"
    );
}

mod invariants {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// For any data and settings: every row (seen or unseen history) is a distribution, the
        /// exceedance is 1 at the least severe level, non-increasing in severity and
        /// non-decreasing in the horizon.
        #[test]
        fn rows_are_distributions_and_exceedance_is_monotone(
            values in prop::collection::vec(0.0f64..10.0, 3..150),
            order in 1usize..3,
            levels in 2usize..6,
            zeta in -3.0f64..-0.01,
            seed in 0u64..1000,
        ) {
            let mut c = PredictorConfig::new(0.0, 10.0);
            c.order = order;
            c.levels = levels;
            c.zeta = zeta;
            c.hidden = vec![4];
            c.train.epochs = 3;
            c.seed = seed;
            let mut p = MarkovPredictor::new(c).unwrap();
            p.fit(&values).unwrap();
            for h in all_histories(order, levels) {
                let row = p.transition_row(&h).unwrap();
                prop_assert!(row.iter().all(|&x| (0.0..=1.0).contains(&x)));
                prop_assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                for d in [Direction::HighIsWorse, Direction::LowIsWorse] {
                    let e1 = p.horizon_exceedance(&h, 1, d).unwrap();
                    let e4 = p.horizon_exceedance(&h, 4, d).unwrap();
                    let by_severity: Vec<usize> = match d {
                        Direction::HighIsWorse => (0..levels).collect(),
                        Direction::LowIsWorse => (0..levels).rev().collect(),
                    };
                    prop_assert!((e1[by_severity[0]] - 1.0).abs() < 1e-12);
                    for w in by_severity.windows(2) {
                        prop_assert!(e4[w[1]] <= e4[w[0]] + 1e-12);
                    }
                    for l in 0..levels {
                        prop_assert!(e4[l] >= e1[l] - 1e-12, "{h:?} {d:?} level {l}");
                    }
                }
            }
        }
    }
}
