//! The project's one neural network: a small multilayer perceptron on nalgebra and its training
//! (backpropagation, Adam, seeded mini-batches). Its versioned JSON file is
//! [`crate::model_file`].
//!
//! The bound surrogate and the parameter predictor both use it. A network maps an input vector
//! x ∈ ℝ^d to an output y ∈ ℝ^K:
//!
//! ```text
//! a₀ = (x − mean) / std                    (input normalisation, stored with the weights)
//! a_l = ReLU(W_l a_{l−1} + b_l)            l = 1 … L−1   (hidden "ramp" units)
//! y  = W_L a_{L−1} + b_L                   (identity output), or
//! y  = softmax(W_L a_{L−1} + b_L)          (softmax output: a probability vector)
//! ```
//!
//! Losses, averaged with per-sample weights w_i (all 1 when none are given):
//!
//! ```text
//! MSE:           L = Σ_i w_i · (1/K) Σ_k (y_ik − t_ik)²  /  Σ_i w_i
//! cross-entropy: L = −Σ_i w_i Σ_k t_ik ln y_ik           /  Σ_i w_i     (t_i a distribution)
//! ```
//!
//! Single queries go through [`Mlp::forward_into`] with a preallocated [`Workspace`] (no heap
//! allocation per query); batches through [`Mlp::forward_batch`] (one matrix product per layer).

use nalgebra::{DMatrix, DVector};
use rand::seq::SliceRandom;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{check, Error, Result};
use crate::rng::rng;

/// The activation of the output layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputActivation {
    /// y = z: regression (trained with MSE).
    Identity,
    /// y = softmax(z): a probability vector (trained with cross-entropy).
    Softmax,
}

impl OutputActivation {
    /// The loss a network with this output is trained with.
    pub fn loss_name(self) -> &'static str {
        match self {
            OutputActivation::Identity => "mse",
            OutputActivation::Softmax => "cross_entropy",
        }
    }
}

/// The shape of a network: input width, hidden widths (ReLU), output width and activation.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Architecture {
    /// Number of inputs d ≥ 1.
    pub inputs: usize,
    /// Widths of the hidden ReLU layers (may be empty: a linear / softmax-regression model).
    pub hidden: Vec<usize>,
    /// Number of outputs K ≥ 1 (≥ 2 for softmax).
    pub outputs: usize,
    /// Output activation.
    pub output: OutputActivation,
}

/// Largest width of any layer: keeps a corrupt file from allocating gigabytes.
pub const MAX_WIDTH: usize = 4096;

impl Architecture {
    /// Validates the shape.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a zero or too large width, or a softmax with one output.
    pub fn validate(&self) -> Result<()> {
        check::int_in("inputs", self.inputs, 1, MAX_WIDTH)?;
        for &h in &self.hidden {
            check::int_in("hidden", h, 1, MAX_WIDTH)?;
        }
        check::int_in("hidden layers", self.hidden.len(), 0, 16)?;
        let min_out = if self.output == OutputActivation::Softmax {
            2
        } else {
            1
        };
        check::int_in("outputs", self.outputs, min_out, MAX_WIDTH)?;
        Ok(())
    }

    /// Widths of every layer, inputs first: `[d, h₁, …, K]`.
    pub fn widths(&self) -> Vec<usize> {
        let mut w = Vec::with_capacity(self.hidden.len() + 2);
        w.push(self.inputs);
        w.extend_from_slice(&self.hidden);
        w.push(self.outputs);
        w
    }
}

/// Input standardisation a₀ = (x − mean) / std, part of the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Per-input mean.
    pub mean: Vec<f64>,
    /// Per-input standard deviation (> 0).
    pub std: Vec<f64>,
}

/// Smallest standard deviation a normalisation uses (a constant input would divide by 0).
const MIN_STD: f64 = 1e-12;

impl Normalisation {
    /// The identity normalisation for `inputs` inputs.
    pub fn identity(inputs: usize) -> Self {
        Normalisation {
            mean: vec![0.0; inputs],
            std: vec![1.0; inputs],
        }
    }

    /// Mean and standard deviation of each input column of `data` (a constant column gets std 1).
    pub fn fit(data: &TrainingSet) -> Self {
        let d = data.n_inputs;
        let n = data.len() as f64;
        let mut mean = vec![0.0; d];
        let mut var = vec![0.0; d];
        for row in data.inputs.chunks_exact(d) {
            for (m, x) in mean.iter_mut().zip(row) {
                *m += x / n;
            }
        }
        for row in data.inputs.chunks_exact(d) {
            for ((v, m), x) in var.iter_mut().zip(&mean).zip(row) {
                *v += (x - m) * (x - m) / n;
            }
        }
        let std = var
            .into_iter()
            .map(|v| if v.sqrt() > MIN_STD { v.sqrt() } else { 1.0 })
            .collect();
        Normalisation { mean, std }
    }

    pub(crate) fn validate(&self, inputs: usize) -> Result<()> {
        if self.mean.len() != inputs || self.std.len() != inputs {
            return Err(Error::invalid(
                "normalisation",
                format!("{} means, {} stds", self.mean.len(), self.std.len()),
                format!("{inputs} of each (one per input)"),
            ));
        }
        for &m in &self.mean {
            check::finite("normalisation mean", m)?;
        }
        for &s in &self.std {
            check::positive("normalisation std", s)?;
        }
        Ok(())
    }
}

/// A training set: `n` samples of `n_inputs` inputs and `n_outputs` targets, row-major, with
/// optional per-sample weights.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingSet {
    inputs: Vec<f64>,
    targets: Vec<f64>,
    weights: Vec<f64>,
    n_inputs: usize,
    n_outputs: usize,
}

impl TrainingSet {
    /// A training set from row-major `inputs` (n × d) and `targets` (n × K); `weights` (n, each
    /// finite and ≥ 0, not all 0) or all 1 when `None`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for inconsistent lengths, an empty set, non-finite values or
    /// invalid weights.
    pub fn new(
        inputs: Vec<f64>,
        n_inputs: usize,
        targets: Vec<f64>,
        n_outputs: usize,
        weights: Option<Vec<f64>>,
    ) -> Result<Self> {
        check::at_least("n_inputs", n_inputs, 1)?;
        check::at_least("n_outputs", n_outputs, 1)?;
        if inputs.is_empty() || !inputs.len().is_multiple_of(n_inputs) {
            return Err(Error::invalid(
                "inputs",
                format!("{} values", inputs.len()),
                format!("a non-empty multiple of n_inputs = {n_inputs}"),
            ));
        }
        let n = inputs.len() / n_inputs;
        if targets.len() != n * n_outputs {
            return Err(Error::invalid(
                "targets",
                format!("{} values", targets.len()),
                format!("{n} samples × {n_outputs} outputs = {}", n * n_outputs),
            ));
        }
        for &x in inputs.iter().chain(&targets) {
            check::finite("training value", x)?;
        }
        let weights = match weights {
            None => vec![1.0; n],
            Some(w) => {
                if w.len() != n {
                    return Err(Error::invalid(
                        "weights",
                        format!("{} values", w.len()),
                        format!("one per sample ({n})"),
                    ));
                }
                for &x in &w {
                    check::non_negative("weights", x)?;
                }
                if w.iter().sum::<f64>() <= 0.0 {
                    return Err(Error::invalid(
                        "weights",
                        "all 0",
                        "at least one weight > 0",
                    ));
                }
                w
            }
        };
        Ok(TrainingSet {
            inputs,
            targets,
            weights,
            n_inputs,
            n_outputs,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// True when there are no samples (never, for a constructed set).
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// Number of inputs per sample.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// Number of targets per sample.
    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }

    /// The inputs of sample `i`.
    pub fn input(&self, i: usize) -> &[f64] {
        &self.inputs[i * self.n_inputs..(i + 1) * self.n_inputs]
    }

    /// The targets of sample `i`.
    pub fn target(&self, i: usize) -> &[f64] {
        &self.targets[i * self.n_outputs..(i + 1) * self.n_outputs]
    }

    /// The weight of sample `i`.
    pub fn weight(&self, i: usize) -> f64 {
        self.weights[i]
    }

    /// The samples `idx` as column matrices (d × B inputs, K × B targets) and their weights.
    fn gather(&self, idx: &[usize]) -> (DMatrix<f64>, DMatrix<f64>, Vec<f64>) {
        let x = DMatrix::from_fn(self.n_inputs, idx.len(), |r, c| self.input(idx[c])[r]);
        let t = DMatrix::from_fn(self.n_outputs, idx.len(), |r, c| self.target(idx[c])[r]);
        let w = idx.iter().map(|&i| self.weights[i]).collect();
        (x, t, w)
    }
}

/// Adam hyper-parameters and the mini-batch schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Number of passes over the training set (≥ 1).
    pub epochs: usize,
    /// Samples per mini-batch (≥ 1; the last batch of an epoch may be smaller).
    pub batch_size: usize,
    /// Adam step size (> 0).
    pub learning_rate: f64,
    /// Adam first-moment decay β₁ in [0, 1).
    pub beta1: f64,
    /// Adam second-moment decay β₂ in [0, 1).
    pub beta2: f64,
    /// Adam denominator guard (> 0).
    pub adam_epsilon: f64,
    /// Seed of the mini-batch shuffling.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 200,
            batch_size: 32,
            learning_rate: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            adam_epsilon: 1e-8,
            seed: 0,
        }
    }
}

impl TrainConfig {
    /// Validates every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check::at_least("epochs", self.epochs, 1)?;
        check::at_least("batch_size", self.batch_size, 1)?;
        check::positive("learning_rate", self.learning_rate)?;
        for (name, beta) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(beta.is_finite() && (0.0..1.0).contains(&beta)) {
                return Err(Error::invalid(name, beta, "a number in [0, 1)"));
            }
        }
        check::positive("adam_epsilon", self.adam_epsilon)?;
        Ok(())
    }
}

/// What a training run achieved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Epochs run.
    pub epochs: usize,
    /// Loss on the whole training set before training.
    pub initial_loss: f64,
    /// Loss on the whole training set after training.
    pub final_loss: f64,
    /// The loss name (`mse` or `cross_entropy`).
    pub loss: String,
}

/// Weights and biases layer by layer, each layer's weights column-major then its biases: the
/// one parameter order of [`Mlp::parameters`] and [`Gradients::flatten`].
fn flatten_layers(weights: &[DMatrix<f64>], biases: &[DVector<f64>]) -> Vec<f64> {
    let mut out = Vec::new();
    for (w, b) in weights.iter().zip(biases) {
        out.extend(w.iter());
        out.extend(b.iter());
    }
    out
}

/// The gradient of the loss with respect to every weight and bias.
#[derive(Debug, Clone, PartialEq)]
pub struct Gradients {
    /// ∂L/∂W_l, same shapes as the weights.
    pub weights: Vec<DMatrix<f64>>,
    /// ∂L/∂b_l.
    pub biases: Vec<DVector<f64>>,
}

impl Gradients {
    /// All entries flattened in the order of [`Mlp::parameters`].
    pub fn flatten(&self) -> Vec<f64> {
        flatten_layers(&self.weights, &self.biases)
    }
}

/// Preallocated buffers for single forward passes ([`Mlp::forward_into`]).
#[derive(Debug, Clone)]
pub struct Workspace {
    activations: Vec<DVector<f64>>,
}

/// The layers of one forward pass over `acts` (`acts[0]` the normalised input, `acts[l + 1]`
/// layer l's output): z = W a + b, ReLU on every layer but the last.
///
/// Each product is one axpy per input, z += W[:, i]·a_i, over the contiguous columns of the
/// column-major W. Layers of 1, 8, 12 or 16 outputs use a kernel of that fixed width, whose
/// accumulators the compiler keeps in registers with the loop unrolled (wider ones would not fit
/// in the 16 SSE registers); other widths the general loop, which skips zero inputs. Every path adds the same products in the same order (no fused multiply-add), so all give
/// identical bits.
fn dense_layers(weights: &[DMatrix<f64>], biases: &[DVector<f64>], acts: &mut [DVector<f64>]) {
    let last = weights.len() - 1;
    for l in 0..=last {
        let (done, rest) = acts.split_at_mut(l + 1);
        let (w, b) = (weights[l].as_slice(), biases[l].as_slice());
        let (input, out) = (done[l].as_slice(), rest[0].as_mut_slice());
        let relu = l < last;
        match out.len() {
            1 => affine_fixed::<1>(w, b, input, out, relu),
            8 => affine_fixed::<8>(w, b, input, out, relu),
            12 => affine_fixed::<12>(w, b, input, out, relu),
            16 => affine_fixed::<16>(w, b, input, out, relu),
            _ => {
                affine(w, b, input, out);
                if relu {
                    for o in out.iter_mut() {
                        *o = o.max(0.0);
                    }
                }
            }
        }
    }
}

/// out = b + Σ_i W[:, i]·x_i for a column-major W with `out.len()` rows.
fn affine(w: &[f64], b: &[f64], x: &[f64], out: &mut [f64]) {
    out.copy_from_slice(b);
    for (col, &a) in w.chunks_exact(out.len()).zip(x) {
        // A zero input (common after a ReLU) adds nothing: skipping it halves the work of a
        // wide layer.
        if a != 0.0 {
            for (o, &wi) in out.iter_mut().zip(col) {
                *o += wi * a;
            }
        }
    }
}

/// [`affine`] for M rows, with the accumulators in a fixed-size array, followed by the ReLU when
/// `relu` (applied before the store: reading back the just-stored row stalls on store forwarding).
fn affine_fixed<const M: usize>(w: &[f64], b: &[f64], x: &[f64], out: &mut [f64], relu: bool) {
    let (Ok(b), Ok(out)) = (<&[f64; M]>::try_from(b), <&mut [f64; M]>::try_from(out)) else {
        unreachable!("M rows")
    };
    let mut acc = *b;
    accumulate(&mut acc, w.as_chunks::<M>().0, x);
    if relu {
        relu_in_place(&mut acc);
    }
    *out = acc;
}

/// acc += Σ_i W[:, i]·x_i over the columns of W, in input order: the one accumulation of the
/// fixed-width layers ([`affine_fixed`], [`FixedMlp`]), so both add the same products in the
/// same order and give the same bits.
#[inline]
fn accumulate<const M: usize>(acc: &mut [f64; M], columns: &[[f64; M]], x: &[f64]) {
    for (col, &a) in columns.iter().zip(x) {
        for k in 0..M {
            acc[k] += col[k] * a;
        }
    }
}

/// max(v, 0) for every entry.
#[inline]
fn relu_in_place<const M: usize>(acc: &mut [f64; M]) {
    for v in acc {
        *v = v.max(0.0);
    }
}

/// The output widths [`dense_layers`] runs through [`affine_fixed`].
const FIXED_WIDTHS: [usize; 4] = [1, 8, 12, 16];

/// An [`Mlp`] of `D` inputs, two ReLU layers of `H1` and `H2` units (widths of
/// [`FIXED_WIDTHS`]) and one identity output, its parameters in fixed-size arrays
/// ([`Mlp::fixed`]): the forward pass of [`Mlp::forward_into`] with every loop bound known at
/// compile time (unrolled, no bounds checks, no workspace). Each layer adds the same products in
/// the same order as [`affine_fixed`], so the output has the same bits.
#[derive(Debug, Clone, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct FixedMlp<const D: usize, const H1: usize, const H2: usize> {
    mean: [f64; D],
    std: [f64; D],
    /// Column i of W₁ (the weights of input i).
    w1: [[f64; H1]; D],
    b1: [f64; H1],
    /// Column i of W₂.
    w2: [[f64; H2]; H1],
    b2: [f64; H2],
    /// The one row of W₃.
    w3: [f64; H2],
    b3: f64,
}

impl<const D: usize, const H1: usize, const H2: usize> FixedMlp<D, H1, H2> {
    /// The output for a finite input `x` (the caller checks it: no error here).
    #[inline]
    pub(crate) fn forward(&self, x: &[f64; D]) -> f64 {
        let mut a0 = [0.0; D];
        for i in 0..D {
            a0[i] = (x[i] - self.mean[i]) / self.std[i];
        }
        let a1 = affine_relu(&self.w1, &self.b1, &a0);
        let a2 = affine_relu(&self.w2, &self.b2, &a1);
        let mut y = self.b3;
        for (&w, &a) in self.w3.iter().zip(&a2) {
            y += w * a;
        }
        y
    }
}

/// ReLU(b + Σ_i W[:, i]·x_i) over the columns `w` of W: [`affine_fixed`] with N inputs.
#[inline]
fn affine_relu<const N: usize, const M: usize>(
    w: &[[f64; M]; N],
    b: &[f64; M],
    x: &[f64; N],
) -> [f64; M] {
    let mut acc = *b;
    accumulate(&mut acc, w, x);
    relu_in_place(&mut acc);
    acc
}

/// The columns of a column-major matrix with M rows and N columns as fixed-size arrays.
fn columns<const M: usize, const N: usize>(w: &DMatrix<f64>) -> [[f64; M]; N] {
    let cols = w.as_slice().as_chunks::<M>().0;
    std::array::from_fn(|i| cols[i])
}

/// A multilayer perceptron: ReLU hidden layers, identity or softmax output, input normalisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    architecture: Architecture,
    normalisation: Normalisation,
    weights: Vec<DMatrix<f64>>,
    biases: Vec<DVector<f64>>,
}

impl Mlp {
    /// A network with He-initialised weights (N(0, 2/fan_in), zero biases) drawn from `seed`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid architecture or a normalisation of the wrong
    /// length.
    pub fn new(
        architecture: Architecture,
        normalisation: Normalisation,
        seed: u64,
    ) -> Result<Self> {
        architecture.validate()?;
        normalisation.validate(architecture.inputs)?;
        let mut g = rng(seed);
        let widths = architecture.widths();
        let mut weights = Vec::with_capacity(widths.len() - 1);
        let mut biases = Vec::with_capacity(widths.len() - 1);
        for pair in widths.windows(2) {
            let (fan_in, fan_out) = (pair[0], pair[1]);
            let scale = (2.0 / fan_in as f64).sqrt();
            weights.push(DMatrix::from_fn(fan_out, fan_in, |_, _| {
                let z: f64 = StandardNormal.sample(&mut g);
                scale * z
            }));
            biases.push(DVector::zeros(fan_out));
        }
        Ok(Mlp {
            architecture,
            normalisation,
            weights,
            biases,
        })
    }

    /// The network's shape.
    pub fn architecture(&self) -> &Architecture {
        &self.architecture
    }

    /// The input normalisation.
    pub fn normalisation(&self) -> &Normalisation {
        &self.normalisation
    }

    /// The weight matrices and bias vectors, input side first (for the model file).
    pub(crate) fn layers(&self) -> (&[DMatrix<f64>], &[DVector<f64>]) {
        (&self.weights, &self.biases)
    }

    /// A network from stored layers whose shapes the caller has checked against `architecture`.
    pub(crate) fn from_layers(
        architecture: Architecture,
        normalisation: Normalisation,
        weights: Vec<DMatrix<f64>>,
        biases: Vec<DVector<f64>>,
    ) -> Self {
        Mlp {
            architecture,
            normalisation,
            weights,
            biases,
        }
    }

    /// Buffers for [`Mlp::forward_into`]; make one per thread and reuse it.
    pub fn workspace(&self) -> Workspace {
        Workspace {
            activations: self
                .architecture
                .widths()
                .into_iter()
                .map(DVector::zeros)
                .collect(),
        }
    }

    /// Checks that `ws` was made for this network's architecture.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`workspace`) when it was not.
    pub(crate) fn check_workspace(&self, ws: &Workspace) -> Result<()> {
        // Compared layer by layer without building the widths vector: no allocation per query.
        let widths_match = ws.activations.len() == self.weights.len() + 1
            && ws.activations[0].len() == self.architecture.inputs
            && ws.activations[1..]
                .iter()
                .zip(&self.weights)
                .all(|(a, w)| a.len() == w.nrows());
        if widths_match {
            Ok(())
        } else {
            Err(Error::invalid(
                "workspace",
                "buffers of another architecture",
                "a workspace from this network's workspace()",
            ))
        }
    }

    /// The network in fixed-size arrays when it has `D` inputs, two hidden layers of `H1` and
    /// `H2` units and one identity output (see [`FixedMlp`]); `None` for another shape.
    pub(crate) fn fixed<const D: usize, const H1: usize, const H2: usize>(
        &self,
    ) -> Option<FixedMlp<D, H1, H2>> {
        let a = &self.architecture;
        if a.inputs != D
            || a.hidden != [H1, H2]
            || a.outputs != 1
            || a.output != OutputActivation::Identity
            || ![H1, H2].iter().all(|h| FIXED_WIDTHS.contains(h))
        {
            return None;
        }
        let array = |v: &[f64]| -> [f64; D] { std::array::from_fn(|i| v[i]) };
        Some(FixedMlp {
            mean: array(&self.normalisation.mean),
            std: array(&self.normalisation.std),
            // Column-major W: its contiguous columns are the arrays.
            w1: columns(&self.weights[0]),
            b1: std::array::from_fn(|i| self.biases[0][i]),
            w2: columns(&self.weights[1]),
            b2: std::array::from_fn(|i| self.biases[1][i]),
            w3: std::array::from_fn(|i| self.weights[2][i]),
            b3: self.biases[2][0],
        })
    }

    /// The output for one input `x`, computed in `ws` without allocating.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when `x` has the wrong length or a non-finite entry, or `ws`
    /// was made for another architecture.
    pub fn forward_into<'w>(&self, x: &[f64], ws: &'w mut Workspace) -> Result<&'w [f64]> {
        if x.len() != self.architecture.inputs {
            return Err(Error::invalid(
                "x",
                format!("{} inputs", x.len()),
                format!("{} inputs", self.architecture.inputs),
            ));
        }
        self.check_workspace(ws)?;
        for (i, &xi) in x.iter().enumerate() {
            check::finite("x", xi)?;
            ws.activations[0][i] = (xi - self.normalisation.mean[i]) / self.normalisation.std[i];
        }
        let last = self.weights.len() - 1;
        dense_layers(&self.weights, &self.biases, &mut ws.activations);
        let out = &mut ws.activations[last + 1];
        if self.architecture.output == OutputActivation::Softmax {
            softmax_in_place(out.as_mut_slice());
        }
        Ok(out.as_slice())
    }

    /// The output for one input `x` (allocates; see [`Mlp::forward_into`] for the fast path).
    ///
    /// # Errors
    /// As [`Mlp::forward_into`].
    pub fn predict(&self, x: &[f64]) -> Result<Vec<f64>> {
        let mut ws = self.workspace();
        Ok(self.forward_into(x, &mut ws)?.to_vec())
    }

    /// Outputs for a batch: `inputs` row-major n × d, result row-major n × K.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when the length is not a multiple of d or an entry is not
    /// finite.
    pub fn forward_batch(&self, inputs: &[f64]) -> Result<Vec<f64>> {
        let d = self.architecture.inputs;
        check_values("inputs", inputs, inputs.len().is_multiple_of(d), || {
            format!("a multiple of the {d} inputs")
        })?;
        // Row-major n × d is column-major d × n: one column per sample.
        let x = DMatrix::from_column_slice(d, inputs.len() / d, inputs);
        let (acts, _) = self.forward_matrix(&x);
        Ok(acts
            .last()
            .map(|a| a.as_slice().to_vec())
            .unwrap_or_default())
    }

    /// Forward pass over columns: every layer's activation (inputs normalised first) and every
    /// pre-activation.
    fn forward_matrix(&self, x: &DMatrix<f64>) -> (Vec<DMatrix<f64>>, Vec<DMatrix<f64>>) {
        let mut a0 = x.clone();
        for (r, mut row) in a0.row_iter_mut().enumerate() {
            let (m, s) = (self.normalisation.mean[r], self.normalisation.std[r]);
            row.apply(|v| *v = (*v - m) / s);
        }
        let last = self.weights.len() - 1;
        let mut acts = vec![a0];
        let mut pre = Vec::with_capacity(last + 1);
        for l in 0..=last {
            let mut z = &self.weights[l] * &acts[l];
            for mut col in z.column_iter_mut() {
                col += &self.biases[l];
            }
            let mut a = z.clone();
            if l < last {
                a.apply(|v| *v = v.max(0.0));
            } else if self.architecture.output == OutputActivation::Softmax {
                for mut col in a.column_iter_mut() {
                    softmax_in_place(col.as_mut_slice());
                }
            }
            pre.push(z);
            acts.push(a);
        }
        (acts, pre)
    }

    /// Weighted loss of the network's outputs against targets `t` (K × B) with weights `w`.
    fn batch_loss(&self, y: &DMatrix<f64>, t: &DMatrix<f64>, w: &[f64]) -> f64 {
        let total_w: f64 = w.iter().sum();
        let k = t.nrows() as f64;
        let mut loss = 0.0;
        for (i, (yc, tc)) in y.column_iter().zip(t.column_iter()).enumerate() {
            let per = match self.architecture.output {
                OutputActivation::Identity => {
                    yc.iter()
                        .zip(tc.iter())
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                        / k
                }
                OutputActivation::Softmax => -yc
                    .iter()
                    .zip(tc.iter())
                    .map(|(p, q)| {
                        if *q > 0.0 {
                            q * p.max(f64::MIN_POSITIVE).ln()
                        } else {
                            0.0
                        }
                    })
                    .sum::<f64>(),
            };
            loss += w[i] * per;
        }
        loss / total_w
    }

    /// The loss over a whole training set (MSE or cross-entropy by the output activation).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when the set's widths do not match the network.
    pub fn loss(&self, data: &TrainingSet) -> Result<f64> {
        self.check_set(data)?;
        let idx: Vec<usize> = (0..data.len()).collect();
        let (x, t, w) = data.gather(&idx);
        let (acts, _) = self.forward_matrix(&x);
        Ok(self.batch_loss(&acts[acts.len() - 1], &t, &w))
    }

    /// The loss over `data` and its gradient by backpropagation:
    ///
    /// ```text
    /// δ_L = ∂L/∂z_L:  MSE  (2/K)(y − t) w_i/Σw ;   softmax + CE  (y·Σ_k t_k − t) w_i/Σw
    /// ∂L/∂W_l = δ_l a_{l−1}ᵀ,   ∂L/∂b_l = Σ_i δ_l,   δ_{l−1} = (W_lᵀ δ_l) ⊙ 1[z_{l−1} > 0]
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when the set's widths do not match the network.
    pub fn loss_and_gradient(&self, data: &TrainingSet) -> Result<(f64, Gradients)> {
        self.check_set(data)?;
        let idx: Vec<usize> = (0..data.len()).collect();
        let (x, t, w) = data.gather(&idx);
        Ok(self.batch_gradient(&x, &t, &w))
    }

    fn batch_gradient(&self, x: &DMatrix<f64>, t: &DMatrix<f64>, w: &[f64]) -> (f64, Gradients) {
        let (acts, pre) = self.forward_matrix(x);
        let y = &acts[acts.len() - 1];
        let loss = self.batch_loss(y, t, w);
        let total_w: f64 = w.iter().sum();
        let k = t.nrows() as f64;
        let mut delta = DMatrix::zeros(y.nrows(), y.ncols());
        for i in 0..y.ncols() {
            let scale = w[i] / total_w;
            match self.architecture.output {
                OutputActivation::Identity => {
                    for r in 0..y.nrows() {
                        delta[(r, i)] = 2.0 / k * (y[(r, i)] - t[(r, i)]) * scale;
                    }
                }
                OutputActivation::Softmax => {
                    let mass: f64 = t.column(i).sum();
                    for r in 0..y.nrows() {
                        delta[(r, i)] = (y[(r, i)] * mass - t[(r, i)]) * scale;
                    }
                }
            }
        }
        let layers = self.weights.len();
        let mut gw = vec![DMatrix::zeros(0, 0); layers];
        let mut gb = vec![DVector::zeros(0); layers];
        for l in (0..layers).rev() {
            gw[l] = &delta * acts[l].transpose();
            gb[l] = DVector::from_iterator(delta.nrows(), delta.row_iter().map(|r| r.sum()));
            if l > 0 {
                let mut back = self.weights[l].transpose() * &delta;
                back.zip_apply(&pre[l - 1], |d, z| {
                    if z <= 0.0 {
                        *d = 0.0;
                    }
                });
                delta = back;
            }
        }
        (
            loss,
            Gradients {
                weights: gw,
                biases: gb,
            },
        )
    }

    fn check_set(&self, data: &TrainingSet) -> Result<()> {
        if data.n_inputs != self.architecture.inputs || data.n_outputs != self.architecture.outputs
        {
            return Err(Error::invalid(
                "training set",
                format!("{} inputs, {} outputs", data.n_inputs, data.n_outputs),
                format!(
                    "{} inputs, {} outputs (the network's)",
                    self.architecture.inputs, self.architecture.outputs
                ),
            ));
        }
        Ok(())
    }

    /// Trains with Adam on seeded mini-batches. Deterministic given the initial weights, `data`
    /// and `config.seed`.
    ///
    /// ```text
    /// m ← β₁ m + (1−β₁) g,   v ← β₂ v + (1−β₂) g²,
    /// θ ← θ − α · (m / (1−β₁ᵗ)) / (√(v / (1−β₂ᵗ)) + ε)
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid config or a set of the wrong widths;
    /// [`Error::Numerical`] if the loss becomes non-finite (divergence).
    pub fn train(&mut self, data: &TrainingSet, config: &TrainConfig) -> Result<TrainReport> {
        config.validate()?;
        self.check_set(data)?;
        let initial_loss = self.loss(data)?;
        let mut g = rng(config.seed);
        let mut order: Vec<usize> = (0..data.len()).collect();
        let mut m = self.parameters();
        m.iter_mut().for_each(|v| *v = 0.0);
        let mut v = m.clone();
        let mut step = 0i32;
        for _ in 0..config.epochs {
            order.shuffle(&mut g);
            for batch in order.chunks(config.batch_size) {
                let (x, t, w) = data.gather(batch);
                if w.iter().sum::<f64>() <= 0.0 {
                    continue;
                }
                let (_, grad) = self.batch_gradient(&x, &t, &w);
                step += 1;
                let bc1 = 1.0 - config.beta1.powi(step);
                let bc2 = 1.0 - config.beta2.powi(step);
                let params = self
                    .weights
                    .iter_mut()
                    .zip(self.biases.iter_mut())
                    .flat_map(|(w, b)| w.iter_mut().chain(b.iter_mut()));
                let grads = grad
                    .weights
                    .iter()
                    .zip(&grad.biases)
                    .flat_map(|(w, b)| w.iter().chain(b.iter()));
                for (k, (p, gi)) in params.zip(grads).enumerate() {
                    m[k] = config.beta1 * m[k] + (1.0 - config.beta1) * gi;
                    v[k] = config.beta2 * v[k] + (1.0 - config.beta2) * gi * gi;
                    *p -= config.learning_rate * (m[k] / bc1)
                        / ((v[k] / bc2).sqrt() + config.adam_epsilon);
                }
            }
        }
        let final_loss = self.loss(data)?;
        if !final_loss.is_finite() {
            return Err(Error::Numerical {
                routine: "Mlp::train",
                detail: format!("loss became {final_loss}; lower learning_rate"),
            });
        }
        Ok(TrainReport {
            epochs: config.epochs,
            initial_loss,
            final_loss,
            loss: self.architecture.output.loss_name().to_string(),
        })
    }

    /// Every weight and bias, layer by layer (weights column-major, then biases).
    pub fn parameters(&self) -> Vec<f64> {
        flatten_layers(&self.weights, &self.biases)
    }

    /// Replaces every weight and bias (same order as [`Mlp::parameters`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a wrong length or a non-finite value.
    pub fn set_parameters(&mut self, values: &[f64]) -> Result<()> {
        let n = self.parameters().len();
        check_values("parameters", values, values.len() == n, || {
            format!("{n} values")
        })?;
        let mut it = values.iter();
        for (w, b) in self.weights.iter_mut().zip(self.biases.iter_mut()) {
            for p in w.iter_mut().chain(b.iter_mut()) {
                *p = *it.next().expect("length checked above");
            }
        }
        Ok(())
    }
}

/// Numerically stable softmax: subtract the maximum before exponentiating.
fn softmax_in_place(z: &mut [f64]) {
    let max = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut sum = 0.0;
    for v in z.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    for v in z.iter_mut() {
        *v /= sum;
    }
}

/// Checks a slice of values named `name`: its length (`length_ok`, else the error says the
/// `expected` length) and then that every entry is finite.
fn check_values(
    name: &str,
    values: &[f64],
    length_ok: bool,
    expected: impl FnOnce() -> String,
) -> Result<()> {
    if !length_ok {
        return Err(Error::invalid(
            name,
            format!("{} values", values.len()),
            expected(),
        ));
    }
    for &x in values {
        check::finite(name, x)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_is_a_distribution_even_for_large_logits() {
        let mut z = [1000.0, 999.0, -1000.0];
        softmax_in_place(&mut z);
        assert!((z.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(z[0] > z[1] && z[1] > z[2] && z[2] >= 0.0);
    }

    #[test]
    fn fixed_forward_has_the_bits_of_forward_into() {
        use rand::Rng;
        let arch = Architecture {
            inputs: 4,
            hidden: vec![12, 12],
            outputs: 1,
            output: OutputActivation::Identity,
        };
        let norm = Normalisation {
            mean: vec![-5.0, 1.5, 7.0, 0.3],
            std: vec![2.5, 0.7, 3.0, 0.9],
        };
        let mut g = rng(99);
        for seed in 0..20 {
            let mut mlp = Mlp::new(arch.clone(), norm.clone(), seed).unwrap();
            // Non-zero biases, some negative enough to switch units off.
            for b in &mut mlp.biases {
                b.apply(|v| *v = g.random_range(-1.5..1.0));
            }
            let fixed = mlp.fixed::<4, 12, 12>().expect("4-12-12-1");
            let mut ws = mlp.workspace();
            for _ in 0..500 {
                let scale = [1.0, 10.0, 1e3][g.random_range(0..3)];
                let x: [f64; 4] = std::array::from_fn(|_| scale * g.random_range(-3.0..3.0));
                let want = mlp.forward_into(&x, &mut ws).unwrap()[0];
                assert_eq!(fixed.forward(&x).to_bits(), want.to_bits(), "{x:?}");
            }
        }
        let other = Mlp::new(arch, norm, 0).unwrap();
        assert!(other.fixed::<4, 12, 8>().is_none() && other.fixed::<3, 12, 12>().is_none());
    }

    #[test]
    fn single_and_batch_forward_agree() {
        let arch = Architecture {
            inputs: 3,
            hidden: vec![5, 4],
            outputs: 2,
            output: OutputActivation::Softmax,
        };
        let net = Mlp::new(arch, Normalisation::identity(3), 7).unwrap();
        let xs = [0.1, -0.3, 2.0, 1.5, 0.0, -1.0];
        let batch = net.forward_batch(&xs).unwrap();
        let mut ws = net.workspace();
        for i in 0..2 {
            let single = net.forward_into(&xs[i * 3..i * 3 + 3], &mut ws).unwrap();
            for k in 0..2 {
                assert!((single[k] - batch[i * 2 + k]).abs() < 1e-14);
            }
        }
        assert!(net.forward_into(&[1.0, f64::NAN, 0.0], &mut ws).is_err());
        assert!(net.forward_into(&[1.0, 0.0], &mut ws).is_err());
    }
}
