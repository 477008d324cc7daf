//! The shipped surrogates against the exact bounds on fresh random points, save/load, the
//! out-of-domain policies and the exact fallback for unstable loads.

use std::path::PathBuf;

use _core::control::{BoundProvider, Conditions, SurrogateBound};
use _core::rng::{rng, Rng};
use _core::surrogate::{exact_delay_bound, OutOfDomain, Query, Surrogate, KINDS};
use _core::Error;

fn shipped(kind: &str) -> Surrogate {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("python/safegap/data")
        .join(format!("surrogate_{kind}.json"));
    Surrogate::load(&path).unwrap()
}

/// A uniform point of the surrogate's domain, from the test's own seed.
fn sample(s: &Surrogate, g: &mut Rng) -> Query {
    s.domain().sample(g)
}

#[test]
fn shipped_surrogates_never_underestimate_on_fresh_points() {
    // A seed no training run used; 2,000 points per kind.
    let mut g = rng(0x5eed_7e57);
    for kind in KINDS {
        let s = shipped(kind);
        let mut ratios = Vec::new();
        for _ in 0..2000 {
            let q = sample(&s, &mut g);
            let exact = exact_delay_bound(kind, &q).unwrap();
            let sur = s.delay_bound(kind, &q).unwrap();
            assert!(
                sur >= exact,
                "{kind}: surrogate {sur} below exact {exact} at {q:?}"
            );
            ratios.push(sur / exact - 1.0);
        }
        ratios.sort_by(f64::total_cmp);
        // The median overestimate is reported (docs/model.md), not asserted: a target of the
        // fit, not a property of the calibration.
        let median = ratios[ratios.len() / 2];
        eprintln!(
            "{kind}: median overestimate {median:.4}, max {:.4}",
            ratios[ratios.len() - 1]
        );
    }
}

#[test]
fn save_and_load_give_identical_outputs() {
    let mut g = rng(3);
    let dir = std::env::temp_dir().join(format!("safegap-surrogate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for kind in KINDS {
        let s = shipped(kind);
        let path = dir.join(format!("{kind}.json"));
        s.save(&path).unwrap();
        let again = Surrogate::load(&path).unwrap();
        let qs: Vec<Query> = (0..200).map(|_| sample(&s, &mut g)).collect();
        let a = s.delay_bound_batch(kind, &qs).unwrap();
        let b = again.delay_bound_batch(kind, &qs).unwrap();
        assert_eq!(a, b, "{kind}");
        let single: Vec<f64> = qs.iter().map(|q| s.delay_bound(kind, q).unwrap()).collect();
        assert_eq!(a, single, "{kind}: batch and single queries agree");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn out_of_domain_falls_back_to_exact_or_raises() {
    let s = shipped("mmwave");
    let d = s.domain().clone();
    let q = Query {
        epsilon: 1e-3,
        arrival_rate: d.arrival_rate.1 * 0.5,
        n_vehicles: 6,
        snr_db: Some(d.snr_db.unwrap().1 + 5.0),
        mmwave_share: None,
    };
    let fallback = s.delay_bound("mmwave", &q).unwrap();
    assert_eq!(fallback, exact_delay_bound("mmwave", &q).unwrap());
    let strict = s.clone().with_out_of_domain(OutOfDomain::Raise);
    match strict.delay_bound("mmwave", &q) {
        Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "snr_db"),
        other => panic!("expected InvalidParameter(snr_db), got {other:?}"),
    }
    // ε outside the domain is named too.
    let q_eps = Query {
        epsilon: 0.5,
        snr_db: Some(10.0),
        ..q
    };
    match strict.delay_bound("mmwave", &q_eps) {
        Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "epsilon"),
        other => panic!("expected InvalidParameter(epsilon), got {other:?}"),
    }
    // A wrong kind, a missing SNR and an invalid ε are errors under either policy.
    assert!(s.delay_bound("cellular", &q).is_err());
    assert!(s
        .delay_bound("mmwave", &Query { snr_db: None, ..q })
        .is_err());
    assert!(s
        .delay_bound("mmwave", &Query { epsilon: 0.0, ..q })
        .is_err());
}

#[test]
fn unstable_loads_get_no_finite_number() {
    for kind in KINDS {
        let s = shipped(kind);
        let q = Query {
            epsilon: 1e-3,
            arrival_rate: s.domain().arrival_rate.1 * 1e4,
            n_vehicles: 12,
            snr_db: Some(5.0),
            mmwave_share: Some(0.0),
        };
        match s.delay_bound(kind, &q) {
            Err(Error::Unstable { .. }) => {}
            other => panic!("{kind}: expected Unstable, got {other:?}"),
        }
        let strict = s.clone().with_out_of_domain(OutOfDomain::Raise);
        assert!(matches!(
            strict.delay_bound(kind, &q),
            Err(Error::InvalidParameter { .. })
        ));
    }
}

#[test]
fn surrogate_serves_as_bound_provider() {
    let s = shipped("cellular");
    let exact = _core::control::ExactBound::from(
        _core::network::NetworkProfile::from_kind("cellular").unwrap(),
    );
    let p = SurrogateBound::new(s, 0.5).unwrap();
    let c = Conditions::new(20.0, 2.0, 8).unwrap();
    let (ds, de) = (
        p.delay_bound(&c, 0.01).unwrap(),
        exact.delay_bound(&c, 0.01).unwrap(),
    );
    assert!(ds >= de && ds <= de * 1.1, "surrogate {ds} vs exact {de}");
}

#[test]
fn the_surrogate_provider_cache_returns_exactly_the_uncached_answers() {
    // Far more distinct queries than the cache holds, each asked twice in a row and again
    // after the others: every answer equals the surrogate's own, uncached.
    for kind in ["cellular", "mmwave"] {
        let p = SurrogateBound::new(shipped(kind), 0.5).unwrap();
        let direct = shipped(kind);
        let queries: Vec<(Conditions, f64)> = (0..40)
            .map(|i| {
                let c = Conditions::new(
                    10.0 + f64::from(i % 7),
                    1.0 + f64::from(i % 5),
                    3 + (i % 6) as usize,
                )
                .unwrap();
                (c, [1e-2, 1e-3][i as usize % 2])
            })
            .collect();
        for round in 0..2 {
            for (c, eps) in &queries {
                let q = _core::surrogate::Query {
                    epsilon: *eps,
                    arrival_rate: c.arrival_rate,
                    n_vehicles: c.n_vehicles,
                    snr_db: Some(c.snr_db),
                    mmwave_share: Some(0.5),
                };
                let want = direct.delay_bound(kind, &q).unwrap();
                for _ in 0..2 {
                    let got = p.delay_bound(c, *eps).unwrap();
                    assert_eq!(
                        got.to_bits(),
                        want.to_bits(),
                        "{kind} round {round} {c:?} {eps}"
                    );
                }
            }
        }
    }
}

#[test]
fn model_files_with_a_bad_slot_target_or_load_table_are_refused() {
    use _core::model_file::ModelFile;
    let path = |kind: &str| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("python/safegap/data")
            .join(format!("surrogate_{kind}.json"))
    };
    let edited = |kind: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        let text = std::fs::read_to_string(path(kind)).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        edit(&mut v);
        let file = ModelFile::from_json(&v.to_string(), "edited.json").unwrap();
        Surrogate::from_model_file(file, "edited.json")
    };
    // A slotted model of the older output (no slot_target) would be read with the wrong rule.
    match edited("mmwave", &|v| {
        v["state"].as_object_mut().unwrap().remove("slot_target");
    }) {
        Err(Error::ModelFile { reason, .. }) => assert!(reason.contains("slot_target"), "{reason}"),
        other => panic!("expected ModelFile, got {other:?}"),
    }
    // The load input needs its saturation table.
    for kind in ["cellular", "hybrid"] {
        match edited(kind, &|v| {
            v["state"]["cellular_saturation_rate"]["rates"] = serde_json::json!([-1.0]);
        }) {
            Err(Error::ModelFile { reason, .. }) => {
                assert!(reason.contains("cellular_saturation_rate"), "{reason}")
            }
            other => panic!("{kind}: expected ModelFile, got {other:?}"),
        }
    }
    // Inputs that are not the kind's are named.
    match edited("cellular", &|v| {
        v["domain"][1]["name"] = serde_json::json!("snr_db");
    }) {
        Err(Error::ModelFile { reason, .. }) => assert!(reason.contains("inputs"), "{reason}"),
        other => panic!("expected ModelFile, got {other:?}"),
    }
    // A file trained on another profile (here: the saturated channel the default was before)
    // would answer for another channel: refused, asking for a retraining.
    for kind in ["cellular", "hybrid"] {
        match edited(kind, &|v| {
            let t = v["profile"]["template"].as_str().unwrap().to_string();
            assert!(t.contains("contention: LoadAware"), "{t}");
            v["profile"]["template"] =
                serde_json::json!(t.replace("contention: LoadAware", "contention: Saturated"));
        }) {
            Err(Error::ModelFile { reason, .. }) => assert!(reason.contains("retrain"), "{reason}"),
            other => panic!("{kind}: expected ModelFile, got {other:?}"),
        }
    }
}

#[test]
fn mmwave_step_edge_found_by_an_earlier_probe_is_covered() {
    // safegap 0.1.0 answered 1 slot here where the exact bound is 2 (a numpy probe, seed 1).
    let s = shipped("mmwave");
    let q = Query {
        epsilon: 1.2e-5,
        arrival_rate: 23_152.0,
        n_vehicles: 9,
        snr_db: Some(21.7),
        mmwave_share: None,
    };
    let exact = exact_delay_bound("mmwave", &q).unwrap();
    assert!(
        s.delay_bound("mmwave", &q).unwrap() >= exact,
        "exact {exact}"
    );
}
