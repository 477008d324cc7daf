//! Training a surrogate: data from the exact bounds, Adam in learning-rate stages, and the
//! calibration margin that makes the answer conservative on a held-out set.

use std::collections::BTreeMap;

use super::dataset::exact_model;
use super::{check_kind, label, MAX_UTILISATION};
use super::{
    finish, Dataset, Domain, Features, Query, Surrogate, FILE_KIND, MAX_INPUTS, SLOT_TARGET,
};
use crate::error::{check, Error, Result};
use crate::model_file::{ModelFile, Provenance};
use crate::network::NetworkProfile;
use crate::nn::{Architecture, Mlp, Normalisation, OutputActivation, TrainConfig, TrainingSet};
use crate::rng::{child_seed, rng};

/// Relative widening of the training box on each side of its continuous axes (in network units,
/// i.e. of ln ε, ln λ, SNR, φ; φ stays in [0, 1]; the arrival-rate ceiling only by half of it):
/// a network fits worst at the edge of its data, and the edge of the query box is then inside.
pub const TRAIN_PADDING: f64 = 0.02;

/// Added to the largest calibration need (log units, +0.5 % on the bound). With N exchangeable
/// held-out points a fresh point's need exceeds their maximum with probability ≤ 1/(N + 1)
/// (split-conformal argument; 1e-5 for the default N = 100,000); this also covers fresh points
/// just beyond that maximum.
pub const SAFETY_MARGIN: f64 = 0.005;

/// Smallest calibration (held-out) set, as the issue requires.
pub const MIN_CALIBRATION_POINTS: usize = 2000;

/// Random training points of a run when the caller names none (`safegap train-surrogate`).
pub const DEFAULT_POINTS: usize = 20_000;

/// Most random training points (and calibration or test points) of a run: 10⁷.
///
/// A point costs roughly 250–300 bytes at the peak of a run (its query, 56 bytes; its labels
/// while they are collected and kept, 64; its features and target as they grow, up to about
/// 110; the training set's copy), so 10⁷ points take about 3 GB, well within a 24 GiB machine,
/// while 10¹¹ would ask for terabytes (and abort the process). Each point also costs one exact bound and every epoch of
/// training, so 10⁷ points are already hours of work; the shipped models use 20 000.
pub const MAX_POINTS: usize = 10_000_000;

/// Settings of a training run.
#[derive(Debug, Clone)]
pub struct TrainSettings {
    /// Random training points (besides the grid).
    pub points: usize,
    /// Levels per continuous axis of the grid.
    pub grid_per_axis: usize,
    /// Held-out calibration points (≥ [`MIN_CALIBRATION_POINTS`]).
    pub calibration_points: usize,
    /// Fresh test points after calibration (reported, not used).
    pub test_points: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Epochs per learning-rate stage.
    pub epochs_per_stage: usize,
    /// Learning rates of the stages (Adam restarts at each).
    pub learning_rates: Vec<f64>,
    /// Mini-batch size.
    pub batch_size: usize,
    /// Seed of points, initial weights and batches.
    pub seed: u64,
}

impl TrainSettings {
    /// The shipped settings of a kind: [`TrainSettings::new`] with 12-12 hidden units for
    /// cellular (its exact bound takes ≈ 11 µs, so the surrogate must answer in ≈ 0.1 µs to be
    /// 100× faster; with the load input 12-12 fits to a median overestimate of ≈ 1.8 %, 16-16
    /// to 1.5 % at ≈ 1.5× the cost) and 32-32 for mmwave and hybrid.
    pub fn for_kind(kind: &str, points: usize, seed: u64) -> Self {
        let mut s = Self::new(points, seed);
        if kind == "cellular" {
            s.hidden = vec![12, 12];
        }
        s
    }

    /// Defaults for `points` random points and a seed: 32-32 hidden units, 4 stages, 100,000
    /// calibration points.
    pub fn new(points: usize, seed: u64) -> Self {
        TrainSettings {
            points,
            grid_per_axis: 6,
            calibration_points: 100_000,
            test_points: 2000,
            hidden: vec![32, 32],
            epochs_per_stage: 120,
            learning_rates: vec![3e-3, 1e-3, 3e-4, 1e-4],
            batch_size: 64,
            seed,
        }
    }
}

/// Progress callbacks of a training run: (phase name, total units) at the start of a phase, then
/// the units done.
pub trait Progress: Sync {
    /// A phase begins.
    fn start(&self, phase: &str, total: usize);
    /// `k` more units of the phase are done.
    fn advance(&self, k: usize);
}

/// A progress sink that reports nothing.
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _: &str, _: usize) {}
    fn advance(&self, _: usize) {}
}

fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

impl Surrogate {
    /// Generates data, trains, calibrates and packs a surrogate of `kind`. `command` is recorded
    /// in the file's provenance.
    ///
    /// ```text
    /// training set  = grid(grid_per_axis) ∪ `points` random points (stable ones only)
    /// margin m      = max_{calibration} (ln D − y) + SAFETY_MARGIN  (slotted: see module docs)
    /// training box  = the domain padded by TRAIN_PADDING; calibration and test: the domain
    /// overestimate  = D̂/D − 1 on the calibration and on a fresh test set
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for more than [`MAX_POINTS`] training (`points`),
    /// calibration or test points, fewer than [`MIN_CALIBRATION_POINTS`] calibration points, no
    /// stable training point, or invalid settings; [`Error::Numerical`] on divergence.
    pub fn train(
        kind: &str,
        settings: &TrainSettings,
        command: &str,
        progress: &dyn Progress,
    ) -> Result<(Surrogate, BTreeMap<String, f64>)> {
        let kind = check_kind(kind)?;
        // Before anything is allocated: the point sets are built first.
        check::int_in("points", settings.points, 0, MAX_POINTS)?;
        check::int_in(
            "calibration_points",
            settings.calibration_points,
            MIN_CALIBRATION_POINTS,
            MAX_POINTS,
        )?;
        check::int_in("test_points", settings.test_points, 0, MAX_POINTS)?;
        check::at_least("epochs_per_stage", settings.epochs_per_stage, 1)?;
        let domain = Domain::default_for(kind)?;
        let mut g = rng(settings.seed);
        let train_box = domain.padded(TRAIN_PADDING);
        let mut train_q = train_box.grid(settings.grid_per_axis);
        train_q.extend((0..settings.points).map(|_| train_box.sample(&mut g)));
        let calib_q: Vec<Query> = (0..settings.calibration_points)
            .map(|_| domain.sample(&mut g))
            .collect();
        let test_q: Vec<Query> = (0..settings.test_points)
            .map(|_| domain.sample(&mut g))
            .collect();
        let total = train_q.len() + calib_q.len() + test_q.len();
        progress.start("exact bounds", total);
        let adv = |k| progress.advance(k);
        let train = label(kind, train_q, &adv)?;
        let calib = label(kind, calib_q, &adv)?;
        let test = label(kind, test_q, &adv)?;

        let features = Features::for_domain(kind, &domain)?;
        let d = features.len();
        // The exact bounds of slotted models (mmWave) are whole slots: a staircase in every
        // input. The network learns the continuous crossing slot, ln(1 + d*), instead (module
        // docs). Tried before (safegap 0.1.0): learning the middle of each step, ln((k − ½)·r),
        // needed a margin ≥ 0.9·ln 2 and still left 1 underestimate in 3,000 fresh points.
        let resolution_s = {
            let mid = domain.sample(&mut g);
            exact_model(kind, &mid)?.resolution_s()
        };
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        let mut buf = [0.0; MAX_INPUTS];
        for (q, _, target) in train.stable() {
            features.compute(q, &mut buf);
            xs.extend_from_slice(&buf[..d]);
            ys.push(target);
        }
        if ys.is_empty() {
            return Err(Error::invalid(
                "points",
                settings.points,
                "a training set with at least one stable point",
            ));
        }
        let set = TrainingSet::new(xs, d, ys, 1, None)?;
        let arch = Architecture {
            inputs: d,
            hidden: settings.hidden.clone(),
            outputs: 1,
            output: OutputActivation::Identity,
        };
        let mut mlp = Mlp::new(arch, Normalisation::fit(&set), settings.seed)?;
        let mut metrics = BTreeMap::new();
        metrics.insert("train_loss_initial".into(), mlp.loss(&set)?);
        progress.start(
            "training epochs",
            settings.epochs_per_stage * settings.learning_rates.len(),
        );
        for (stage, &lr) in settings.learning_rates.iter().enumerate() {
            // Small chunks of epochs so the progress bar moves; Adam restarts at each stage.
            let chunk = settings.epochs_per_stage.div_ceil(4);
            let mut done = 0;
            while done < settings.epochs_per_stage {
                let epochs = chunk.min(settings.epochs_per_stage - done);
                let config = TrainConfig {
                    epochs,
                    batch_size: settings.batch_size,
                    learning_rate: lr,
                    seed: child_seed(settings.seed, ((stage as u64) << 32) ^ done as u64),
                    ..TrainConfig::default()
                };
                mlp.train(&set, &config)?;
                done += epochs;
                progress.advance(epochs);
            }
        }
        metrics.insert("train_loss_final".into(), mlp.loss(&set)?);

        // (exact bound, regression target, network output) of every stable point of a set.
        let outputs = |data: &Dataset, mlp: &Mlp| -> Result<Vec<(f64, f64, f64)>> {
            let mut ws = mlp.workspace();
            let mut buf = [0.0; MAX_INPUTS];
            let mut out = Vec::new();
            for (q, l, target) in data.stable() {
                features.compute(q, &mut buf);
                // Slotted bounds are k·r exactly: snap exp(ln D) back to the grid so that
                // round-off is not counted as an over- or underestimate.
                let exact = match resolution_s {
                    Some(r) => (l.exp() / r).round() * r,
                    None => l.exp(),
                };
                let y = mlp.forward_into(&buf[..d], &mut ws)?[0];
                out.push((exact, target, y));
            }
            Ok(out)
        };
        let calib_out = outputs(&calib, &mlp)?;
        if calib_out.len() < MIN_CALIBRATION_POINTS {
            return Err(Error::invalid(
                "calibration_points",
                calib_out.len(),
                format!("at least {MIN_CALIBRATION_POINTS} stable calibration points"),
            ));
        }
        // The margin each point needs: ln D − y (continuous), or for a slotted bound of k ≥ 2
        // slots ln k − y, so that exp(y + m) − 1 > k − 1 rounds up to k (one slot is the
        // smallest answer, so k ≤ 1 needs nothing).
        let needed = |&(exact, _, y): &(f64, f64, f64)| match resolution_s {
            Some(r) if exact > r * (1.0 + 1e-9) => (exact / r).round().ln() - y,
            Some(_) => f64::NEG_INFINITY,
            None => exact.ln() - y,
        };
        let worst = calib_out
            .iter()
            .map(needed)
            .fold(f64::NEG_INFINITY, f64::max);
        let margin = worst.max(0.0) + SAFETY_MARGIN;
        let over = |points: &[(f64, f64, f64)]| -> Vec<f64> {
            let mut v: Vec<f64> = points
                .iter()
                .map(|&(exact, _, y)| finish(y, margin, resolution_s) / exact - 1.0)
                .collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let oc = over(&calib_out);
        let test_out = outputs(&test, &mlp)?;
        let ot = over(&test_out);
        let rms = |p: &[(f64, f64, f64)]| {
            (p.iter().map(|&(_, t, y)| (t - y).powi(2)).sum::<f64>() / p.len().max(1) as f64).sqrt()
        };
        // Only points of the query box count: the padded training box reaches past it (e.g. SNR
        // below the box's floor), where instability says nothing about the box.
        let unstable_from_rate = [&train, &calib, &test]
            .iter()
            .flat_map(|ds| ds.queries.iter().zip(&ds.ln_bound))
            .filter(|(q, l)| l.is_none() && domain.contains(q))
            .map(|(q, _)| q.arrival_rate)
            .reduce(f64::min);
        for (name, v) in [
            ("points_train", train.queries.len() as f64),
            ("points_train_unstable", train.unstable() as f64),
            ("points_calibration", calib.queries.len() as f64),
            ("points_calibration_unstable", calib.unstable() as f64),
            ("points_test", test.queries.len() as f64),
            ("points_test_unstable", test.unstable() as f64),
            ("rms_ln_error_calibration", rms(&calib_out)),
            ("calibration_margin_ln", margin),
            ("overestimate_median_calibration", quantile(&oc, 0.5)),
            ("overestimate_p99_calibration", quantile(&oc, 0.99)),
            ("overestimate_max_calibration", quantile(&oc, 1.0)),
            ("overestimate_median_test", quantile(&ot, 0.5)),
            (
                "overestimate_mean_test",
                ot.iter().sum::<f64>() / ot.len().max(1) as f64,
            ),
            ("overestimate_p99_test", quantile(&ot, 0.99)),
            (
                "underestimates_test",
                ot.iter().filter(|&&o| o < 0.0).count() as f64,
            ),
            ("max_utilisation", MAX_UTILISATION),
        ] {
            metrics.insert(name.to_string(), v);
        }
        let state = serde_json::json!({
            "unstable_from_rate": unstable_from_rate,
            "resolution_s": resolution_s,
            "slot_target": resolution_s.map(|_| SLOT_TARGET),
            "cellular_saturation_rate": features.to_state(),
        });
        // The load input's range over the calibration points (informational: the box is the
        // natural inputs').
        let load_range = features.saturation.as_ref().map(|_| {
            let mut buf = [0.0; MAX_INPUTS];
            calib
                .queries
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                    features.compute(q, &mut buf);
                    (lo.min(buf[d - 1]), hi.max(buf[d - 1]))
                })
        });
        let profile_json = serde_json::json!({
            "network": kind,
            "template": format!("{:?}", NetworkProfile::from_kind(kind)?),
        });
        let file = ModelFile::new(
            FILE_KIND,
            &mlp,
            domain.to_file(load_range),
            margin,
            profile_json,
            metrics.clone(),
            Provenance {
                command: command.to_string(),
                seed: settings.seed,
                safegap_version: crate::VERSION.to_string(),
            },
            state,
        )?;
        Ok((Surrogate::from_model_file(file, "<trained>")?, metrics))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_many_points_are_rejected_before_anything_is_allocated() {
        for points in [99_999_999_999, MAX_POINTS + 1] {
            let s = TrainSettings::for_kind("mmwave", points, 0);
            match Surrogate::train("mmwave", &s, "test", &Silent) {
                Err(Error::InvalidParameter { name, expected, .. }) => {
                    assert_eq!(name, "points");
                    assert_eq!(expected, "an integer in [0, 10000000]");
                }
                other => panic!("points = {points}: {other:?}"),
            }
        }
        let mut s = TrainSettings::new(10, 0);
        s.calibration_points = MAX_POINTS + 1;
        assert!(matches!(
            Surrogate::train("cellular", &s, "test", &Silent),
            Err(Error::InvalidParameter { name, .. }) if name == "calibration_points"
        ));
    }

    #[test]
    fn small_training_run_is_conservative_on_its_calibration_set() {
        let mut s = TrainSettings::new(300, 7);
        s.calibration_points = MIN_CALIBRATION_POINTS;
        s.test_points = 200;
        s.grid_per_axis = 3;
        s.hidden = vec![8];
        s.epochs_per_stage = 3;
        let (sur, m) = Surrogate::train("cellular", &s, "test", &Silent).unwrap();
        assert!(m["overestimate_max_calibration"] >= 0.0);
        assert!(m["overestimate_median_calibration"] >= 0.0);
        assert!(sur.margin() > 0.0);
        let file = ModelFile::from_json(&sur.model_file().to_json(), "mem").unwrap();
        let again = Surrogate::from_model_file(file, "mem").unwrap();
        let q = Query {
            epsilon: 1e-3,
            arrival_rate: sur.domain().arrival_rate.1 / 2.0,
            n_vehicles: 10,
            snr_db: None,
            mmwave_share: None,
        };
        assert_eq!(
            sur.delay_bound("cellular", &q).unwrap(),
            again.delay_bound("cellular", &q).unwrap()
        );
        assert!(sur.delay_bound("mmwave", &q).is_err());
    }
}
