//! The MLP: gradients against finite differences, learning a known smooth map, determinism, and
//! the model file (round trip, rejection of bad files).

use std::collections::BTreeMap;
use std::path::PathBuf;

use _core::model_file::{model_file_info, InputDomain, ModelFile, Provenance};
use _core::nn::{Architecture, Mlp, Normalisation, OutputActivation, TrainConfig, TrainingSet};
use _core::rng::rng;
use _core::Error;
use rand::Rng as _;

/// Counts heap allocations per thread, to check that a single forward pass allocates nothing.
mod counting {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    thread_local! {
        pub static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    }

    pub struct Counting;

    // SAFETY: forwards every call to the system allocator unchanged; only counts.
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
            // SAFETY: same contract as the caller's.
            unsafe { System.alloc(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: same contract as the caller's.
            unsafe { System.dealloc(ptr, layout) }
        }
    }

    #[global_allocator]
    static GLOBAL: Counting = Counting;

    pub fn count() -> usize {
        ALLOCATIONS.with(Cell::get)
    }
}

#[test]
fn single_forward_does_not_allocate() {
    for output in [OutputActivation::Identity, OutputActivation::Softmax] {
        let arch = Architecture {
            inputs: 6,
            hidden: vec![64, 64, 64],
            outputs: 4,
            output,
        };
        let net = Mlp::new(arch, Normalisation::identity(6), 3).unwrap();
        let mut ws = net.workspace();
        let x = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6];
        net.forward_into(&x, &mut ws).unwrap();
        let before = counting::count();
        let mut sum = 0.0;
        for _ in 0..100 {
            sum += net.forward_into(&x, &mut ws).unwrap()[0];
        }
        assert_eq!(
            counting::count() - before,
            0,
            "{output:?}: allocations in 100 forwards"
        );
        assert!(sum.is_finite());
    }
}

fn temp_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("safegap-nn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn random_set(n: usize, d: usize, k: usize, softmax: bool, seed: u64) -> TrainingSet {
    let mut g = rng(seed);
    let x: Vec<f64> = (0..n * d).map(|_| g.random_range(-2.0..2.0)).collect();
    let mut t = Vec::new();
    for _ in 0..n {
        let row: Vec<f64> = (0..k).map(|_| g.random_range(0.0..1.0)).collect();
        if softmax {
            let s: f64 = row.iter().sum();
            t.extend(row.iter().map(|v| v / s));
        } else {
            t.extend(row);
        }
    }
    let w: Vec<f64> = (0..n).map(|_| g.random_range(0.1..2.0)).collect();
    TrainingSet::new(x, d, t, k, Some(w)).unwrap()
}

fn check_gradient(output: OutputActivation) {
    let arch = Architecture {
        inputs: 3,
        hidden: vec![6, 5, 4],
        outputs: 4,
        output,
    };
    let norm = Normalisation {
        mean: vec![0.1, -0.2, 0.3],
        std: vec![1.5, 0.7, 1.0],
    };
    let mut net = Mlp::new(arch, norm, 11).unwrap();
    // Non-zero biases so every layer's bias gradient is exercised off the initial point.
    let mut p = net.parameters();
    let mut g = rng(5);
    for v in p.iter_mut() {
        *v += g.random_range(-0.1..0.1);
    }
    net.set_parameters(&p).unwrap();
    let data = random_set(9, 3, 4, output == OutputActivation::Softmax, 3);
    let (_, grad) = net.loss_and_gradient(&data).unwrap();
    let analytic = grad.flatten();
    assert_eq!(analytic.len(), p.len());
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for i in 0..p.len() {
        let mut plus = p.clone();
        plus[i] += h;
        let mut minus = p.clone();
        minus[i] -= h;
        net.set_parameters(&plus).unwrap();
        let lp = net.loss(&data).unwrap();
        net.set_parameters(&minus).unwrap();
        let lm = net.loss(&data).unwrap();
        let numeric = (lp - lm) / (2.0 * h);
        let err = (numeric - analytic[i]).abs() / analytic[i].abs().max(1e-3);
        worst = worst.max(err);
    }
    assert!(
        worst < 1e-5,
        "{output:?}: worst relative gradient error {worst:e}"
    );
}

#[test]
fn mse_gradient_matches_finite_differences() {
    check_gradient(OutputActivation::Identity);
}

#[test]
fn softmax_cross_entropy_gradient_matches_finite_differences() {
    check_gradient(OutputActivation::Softmax);
}

fn smooth_map(x: f64, y: f64) -> f64 {
    (std::f64::consts::PI * x).sin() * (std::f64::consts::PI * y / 2.0).cos() + 0.5 * x * y
}

fn map_set(n: usize, seed: u64) -> TrainingSet {
    let mut g = rng(seed);
    let mut x = Vec::with_capacity(2 * n);
    let mut t = Vec::with_capacity(n);
    for _ in 0..n {
        let (a, b) = (g.random_range(-1.0..1.0), g.random_range(-1.0..1.0));
        x.extend([a, b]);
        t.push(smooth_map(a, b));
    }
    TrainingSet::new(x, 2, t, 1, None).unwrap()
}

fn trained_map_network(seed: u64) -> Mlp {
    let data = map_set(2000, 1);
    let arch = Architecture {
        inputs: 2,
        hidden: vec![32, 32],
        outputs: 1,
        output: OutputActivation::Identity,
    };
    let mut net = Mlp::new(arch, Normalisation::fit(&data), seed).unwrap();
    let config = TrainConfig {
        epochs: 300,
        batch_size: 32,
        learning_rate: 3e-3,
        seed,
        ..TrainConfig::default()
    };
    let report = net.train(&data, &config).unwrap();
    assert!(report.final_loss < report.initial_loss / 20.0, "{report:?}");
    net
}

/// The map sin(πx)·cos(πy/2) + xy/2 on [−1, 1]² (range ≈ [−1.5, 1.5]) is learnt to an RMSE below
/// 0.03 and a maximum error below 0.2 on 1,000 fresh points.
#[test]
fn learns_a_smooth_two_dimensional_map() {
    let net = trained_map_network(2);
    let test = map_set(1000, 99);
    let mut ws = net.workspace();
    let (mut se, mut max) = (0.0, 0.0f64);
    for i in 0..test.len() {
        let y = net.forward_into(test.input(i), &mut ws).unwrap()[0];
        let e = y - test.target(i)[0];
        se += e * e;
        max = max.max(e.abs());
    }
    let rmse = (se / test.len() as f64).sqrt();
    eprintln!("smooth 2-D map: held-out RMSE {rmse:.4}, max error {max:.4}");
    assert!(rmse < 0.03, "held-out RMSE {rmse}");
    assert!(max < 0.2, "held-out max error {max}");
}

#[test]
fn training_is_deterministic_given_the_seed() {
    let data = map_set(200, 4);
    let arch = Architecture {
        inputs: 2,
        hidden: vec![8],
        outputs: 1,
        output: OutputActivation::Identity,
    };
    let config = TrainConfig {
        epochs: 20,
        seed: 9,
        ..TrainConfig::default()
    };
    let run = |seed: u64| {
        let mut n = Mlp::new(arch.clone(), Normalisation::fit(&data), seed).unwrap();
        n.train(
            &data,
            &TrainConfig {
                seed,
                ..config.clone()
            },
        )
        .unwrap();
        n.parameters()
    };
    assert_eq!(run(9), run(9));
    assert_ne!(run(9), run(10));
}

fn sample_file(net: &Mlp) -> ModelFile {
    ModelFile::new(
        "surrogate",
        net,
        vec![
            InputDomain {
                name: "x".into(),
                min: -1.0,
                max: 1.0,
            },
            InputDomain {
                name: "y".into(),
                min: -1.0,
                max: 1.0,
            },
        ],
        0.25,
        serde_json::json!({"map": "sin(pi x) cos(pi y / 2) + x y / 2"}),
        BTreeMap::from([("rmse".to_string(), 0.01)]),
        Provenance {
            command: "cargo test --test nn".into(),
            seed: 2,
            safegap_version: "test".into(),
        },
        serde_json::Value::Null,
    )
    .unwrap()
}

#[test]
fn save_and_load_give_identical_outputs() {
    let net = trained_map_network(3);
    let file = sample_file(&net);
    let path = temp_path("roundtrip.json");
    file.write(&path).unwrap();
    let loaded = ModelFile::read(&path).unwrap();
    assert_eq!(loaded, file);
    let net2 = loaded.network();
    let xs: Vec<f64> = map_set(300, 7).input(0).to_vec().repeat(1);
    let batch: Vec<f64> = (0..300)
        .flat_map(|i| map_set(300, 7).input(i).to_vec())
        .collect();
    assert_eq!(
        net.forward_batch(&batch).unwrap(),
        net2.forward_batch(&batch).unwrap()
    );
    assert_eq!(net.predict(&xs).unwrap(), net2.predict(&xs).unwrap());
    let info = model_file_info(&path).unwrap();
    assert_eq!(info["kind"], "surrogate");
    assert_eq!(info["version"], 1);
    assert_eq!(info["architecture"]["hidden"], serde_json::json!([32, 32]));
    assert_eq!(info["metrics"]["rmse"], 0.01);
    assert!(info.get("layers").is_none());
}

#[test]
fn a_failed_save_says_save_and_a_failed_load_says_load() {
    let file = sample_file(&trained_map_network(3));
    // A directory cannot be replaced by the file.
    let dir = temp_path("save-into-a-directory");
    std::fs::create_dir_all(dir.join("inner")).unwrap();
    let e = file.write(&dir).unwrap_err();
    assert!(matches!(e, Error::ModelFile { saving: true, .. }), "{e:?}");
    let message = e.to_string();
    assert!(
        message.starts_with(&format!("cannot save model file {}: ", dir.display())),
        "{message}"
    );
    assert!(!message.contains("load"), "{message}");
    let e = ModelFile::read(&temp_path("never-written.json")).unwrap_err();
    assert!(e.to_string().starts_with("cannot load model file "), "{e}");
}

fn expect_model_error(text: &str, needle: &str) {
    match ModelFile::from_json(text, "bad.json") {
        Err(Error::ModelFile {
            path,
            reason,
            saving: false,
        }) => {
            assert_eq!(path, "bad.json");
            assert!(
                reason.contains(needle),
                "reason {reason:?} lacks {needle:?}"
            );
        }
        other => panic!("expected a ModelFile error containing {needle:?}, got {other:?}"),
    }
}

#[test]
fn corrupt_truncated_and_wrong_version_files_are_rejected() {
    let arch = Architecture {
        inputs: 2,
        hidden: vec![4],
        outputs: 1,
        output: OutputActivation::Identity,
    };
    let net = Mlp::new(arch, Normalisation::identity(2), 1).unwrap();
    let good = sample_file(&net).to_json();
    assert!(ModelFile::from_json(&good, "good.json").is_ok());

    expect_model_error(&good[..good.len() / 2], "not valid JSON");
    expect_model_error("", "not valid JSON");
    expect_model_error("[1, 2]", "format");
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
        f(&mut v);
        v.to_string()
    };
    expect_model_error(&edit(&|v| v["version"] = 2.into()), "version");
    expect_model_error(&edit(&|v| v["format"] = "other".into()), "format");
    expect_model_error(
        &edit(&|v| {
            v.as_object_mut().unwrap().remove("layers");
        }),
        "layers",
    );
    expect_model_error(
        &edit(&|v| {
            v["layers"][0]["weights"].as_array_mut().unwrap().pop();
        }),
        "layer 0",
    );
    expect_model_error(
        &edit(&|v| v["layers"][1]["bias"] = serde_json::json!([1.0, 2.0])),
        "layer 1",
    );
    expect_model_error(&edit(&|v| v["normalisation"]["std"][0] = 0.0.into()), "std");
    expect_model_error(
        &edit(&|v| v["architecture"]["hidden"] = serde_json::json!([5])),
        "layer",
    );
    expect_model_error(&edit(&|v| v["domain"][0]["min"] = 3.0.into()), "domain");
    expect_model_error(&edit(&|v| v["weights_extra"] = 1.into()), "unknown field");

    let missing = temp_path("does-not-exist.json");
    match ModelFile::read(&missing) {
        Err(Error::ModelFile { reason, .. }) => assert!(reason.contains("cannot read"), "{reason}"),
        other => panic!("{other:?}"),
    }
}
