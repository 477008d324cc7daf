//! The versioned JSON model file shared by every network the crate ships (the bound surrogate,
//! the parameter predictor): a header (`format`, `version`), the `kind`, the architecture,
//! input normalisation, valid input domain, weights, calibration margin, training metrics,
//! provenance and kind-specific state.
//!
//! Each user checks its own `kind` and `state` when it loads a file; this module checks the
//! envelope (header, shapes, finiteness) and writes files atomically
//! ([`crate::io::write_atomic`]).

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::nn::{Architecture, Mlp, Normalisation};

/// The `format` header of every safegap model file.
pub const MODEL_FORMAT: &str = "safegap-model";

/// The model-file version this build reads and writes. Bump it on any incompatible change.
pub const MODEL_VERSION: u32 = 1;

/// The valid range of one input; outside it a user of the model must not trust the network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputDomain {
    /// The input's name (e.g. `snr_db`).
    pub name: String,
    /// Smallest valid value.
    pub min: f64,
    /// Largest valid value.
    pub max: f64,
}

/// One dense layer as stored: `weights[o][i]` from input i to output o, and the biases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerFile {
    /// One row per output unit, one column per input.
    pub weights: Vec<Vec<f64>>,
    /// One bias per output unit.
    pub bias: Vec<f64>,
}

/// What produced a model file: the command line and seed, for reproduction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The command that produced the file.
    pub command: String,
    /// The seed of the run.
    pub seed: u64,
    /// The safegap version that wrote the file.
    pub safegap_version: String,
}

/// A versioned JSON model file: one network with everything needed to use it safely.
///
/// ```text
/// { "format": "safegap-model", "version": 1, "kind": "predictor" | "surrogate" | …,
///   "architecture": {inputs, hidden, outputs, output}, "normalisation": {mean, std},
///   "domain": [{name, min, max}, …], "layers": [{weights, bias}, …],
///   "calibration_margin": f64, "profile": {…}, "metrics": {name: f64}, "provenance": {…},
///   "state": {…} }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// The format version ([`MODEL_VERSION`] when written by this build).
    pub version: u32,
    /// What the model is for: `predictor`, `surrogate`, … (checked by the loader of each kind).
    pub kind: String,
    /// The network's shape.
    pub architecture: Architecture,
    /// Input normalisation.
    pub normalisation: Normalisation,
    /// Valid range of each input, in input order.
    pub domain: Vec<InputDomain>,
    /// The layers, input side first.
    pub layers: Vec<LayerFile>,
    /// A margin added to the output to make it conservative (surrogate: in log-delay units);
    /// 0 when the kind has none.
    pub calibration_margin: f64,
    /// The network profile / parameters the training data came from (free form).
    pub profile: serde_json::Value,
    /// Training metrics (losses, accuracies, overestimates), by name.
    pub metrics: BTreeMap<String, f64>,
    /// The command and seed that produced the file.
    pub provenance: Provenance,
    /// Kind-specific state beyond the network (the predictor's discretisation and counts).
    pub state: serde_json::Value,
}

impl ModelFile {
    /// A model file for `network`, with the given kind, domain (one per input), margin, profile,
    /// metrics, provenance and state.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a domain of the wrong length or with min > max, a
    /// non-finite margin or metric.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        kind: &str,
        network: &Mlp,
        domain: Vec<InputDomain>,
        calibration_margin: f64,
        profile: serde_json::Value,
        metrics: BTreeMap<String, f64>,
        provenance: Provenance,
        state: serde_json::Value,
    ) -> Result<Self> {
        let (weights, biases) = network.layers();
        let layers = weights
            .iter()
            .zip(biases)
            .map(|(w, b)| LayerFile {
                weights: w.row_iter().map(|r| r.iter().copied().collect()).collect(),
                bias: b.iter().copied().collect(),
            })
            .collect();
        let file = ModelFile {
            format: MODEL_FORMAT.to_string(),
            version: MODEL_VERSION,
            kind: kind.to_string(),
            architecture: network.architecture().clone(),
            normalisation: network.normalisation().clone(),
            domain,
            layers,
            calibration_margin,
            profile,
            metrics,
            provenance,
            state,
        };
        file.validate()
            .map_err(|reason| Error::invalid("model", reason, "a consistent model"))?;
        Ok(file)
    }

    /// Checks every invariant; the reason in words on failure.
    fn validate(&self) -> std::result::Result<(), String> {
        if self.format != MODEL_FORMAT {
            return Err(format!(
                "format is {:?}, expected {MODEL_FORMAT:?}",
                self.format
            ));
        }
        if self.version != MODEL_VERSION {
            return Err(format!(
                "format version {} is not supported (this safegap reads version {MODEL_VERSION})",
                self.version
            ));
        }
        self.architecture
            .validate()
            .map_err(|e| format!("architecture: {e}"))?;
        self.normalisation
            .validate(self.architecture.inputs)
            .map_err(|e| format!("normalisation: {e}"))?;
        if self.domain.len() != self.architecture.inputs {
            return Err(format!(
                "domain has {} entries, the network has {} inputs",
                self.domain.len(),
                self.architecture.inputs
            ));
        }
        for d in &self.domain {
            if !(d.min.is_finite() && d.max.is_finite() && d.min <= d.max) {
                return Err(format!(
                    "domain of {} is [{}, {}], expected finite min <= max",
                    d.name, d.min, d.max
                ));
            }
        }
        let widths = self.architecture.widths();
        if self.layers.len() != widths.len() - 1 {
            return Err(format!(
                "{} layers stored, the architecture has {}",
                self.layers.len(),
                widths.len() - 1
            ));
        }
        for (l, (layer, pair)) in self.layers.iter().zip(widths.windows(2)).enumerate() {
            let (fan_in, fan_out) = (pair[0], pair[1]);
            if layer.weights.len() != fan_out
                || layer.weights.iter().any(|r| r.len() != fan_in)
                || layer.bias.len() != fan_out
            {
                return Err(format!(
                    "layer {l} has a shape other than {fan_out} × {fan_in} with {fan_out} biases"
                ));
            }
            let all_finite = layer
                .weights
                .iter()
                .flatten()
                .chain(&layer.bias)
                .all(|v| v.is_finite());
            if !all_finite {
                return Err(format!("layer {l} has a non-finite weight or bias"));
            }
        }
        if !self.calibration_margin.is_finite() {
            return Err(format!(
                "calibration_margin is {}, expected a finite number",
                self.calibration_margin
            ));
        }
        Ok(())
    }

    /// The network stored in the file.
    pub fn network(&self) -> Mlp {
        let weights = self
            .layers
            .iter()
            .map(|l| DMatrix::from_fn(l.weights.len(), l.weights[0].len(), |r, c| l.weights[r][c]))
            .collect();
        let biases = self
            .layers
            .iter()
            .map(|l| DVector::from_column_slice(&l.bias))
            .collect();
        // `validate` checked the shapes against the architecture.
        Mlp::from_layers(
            self.architecture.clone(),
            self.normalisation.clone(),
            weights,
            biases,
        )
    }

    /// The file as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a model file always serialises")
    }

    /// Parses and validates JSON text; `path` only names the source in errors.
    ///
    /// # Errors
    /// [`Error::ModelFile`] for invalid JSON, a missing header, another format or version, a
    /// missing or mistyped field, or inconsistent shapes.
    pub fn from_json(text: &str, path: &str) -> Result<Self> {
        let fail = |reason: String| Error::model_file(path, reason);
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| fail(format!("not valid JSON (truncated or corrupt?): {e}")))?;
        // The header first, so an old or foreign file gets a version message, not a field error.
        let format = value.get("format").and_then(|f| f.as_str());
        if format != Some(MODEL_FORMAT) {
            return Err(fail(format!(
                "no \"format\": \"{MODEL_FORMAT}\" header (found {:?})",
                value.get("format")
            )));
        }
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == u64::from(MODEL_VERSION) => {}
            other => {
                return Err(fail(format!(
                    "format version {other:?} is not supported (this safegap reads version \
                     {MODEL_VERSION})"
                )))
            }
        }
        let file: ModelFile =
            serde_json::from_value(value).map_err(|e| fail(format!("invalid content: {e}")))?;
        file.validate().map_err(fail)?;
        Ok(file)
    }

    /// Reads and validates a model file.
    ///
    /// # Errors
    /// [`Error::ModelFile`] when the file cannot be read or fails [`ModelFile::from_json`].
    pub fn read(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::model_file(&name, format!("cannot read: {e}")))?;
        Self::from_json(&text, &name)
    }

    /// Writes the file atomically ([`crate::io::write_atomic`]: a uniquely named temporary
    /// file beside it, then a rename), so concurrent writers never collide.
    ///
    /// # Errors
    /// [`Error::ModelFile`] when the file cannot be written.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::io::write_atomic(path, self.to_json().as_bytes()).map_err(|e| {
            Error::model_file_save(path.display().to_string(), format!("cannot write: {e}"))
        })
    }

    /// A summary for users inspecting a file: header, kind, architecture, domain, calibration
    /// margin, metrics, profile and provenance (everything but the weights and the state).
    pub fn info(&self) -> serde_json::Value {
        serde_json::json!({
            "format": self.format,
            "version": self.version,
            "kind": self.kind,
            "architecture": self.architecture,
            "parameters": self.network().parameters().len(),
            "domain": self.domain,
            "calibration_margin": self.calibration_margin,
            "metrics": self.metrics,
            "profile": self.profile,
            "provenance": self.provenance,
        })
    }
}

/// [`ModelFile::info`] of the file at `path`.
///
/// # Errors
/// [`Error::ModelFile`] for a missing, corrupt, truncated or wrong-version file.
pub fn model_file_info(path: &Path) -> Result<serde_json::Value> {
    Ok(ModelFile::read(path)?.info())
}
