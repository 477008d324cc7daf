//! Monte Carlo simulators of the same systems the delay models bound, and the soundness check
//! that compares a bound with a simulated delay sample.
//!
//! Every simulator is seeded ([`crate::rng::rng`]) and reproducible: the same parameters and
//! seed give the same sample on every platform.

pub mod cellular;
pub mod hybrid;
pub mod mmwave;

use crate::network::DelayModel;
use crate::Result;

/// Minimum number of samples beyond `d` for a comparison of the bound with the empirical tail at
/// `d` (DESIGN §5).
pub const MIN_TAIL_SAMPLES: usize = 100;

/// One point where a bound was compared with the empirical tail of a simulated sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TailPoint {
    /// The delay d in seconds.
    pub delay_s: f64,
    /// The empirical P(D > d): the fraction of samples strictly greater than d.
    pub empirical: f64,
    /// Number of samples strictly greater than d.
    pub beyond: usize,
    /// The bound ε(d).
    pub bound: f64,
}

impl TailPoint {
    /// True when the bound is at or above the empirical tail.
    pub fn is_sound(&self) -> bool {
        self.bound >= self.empirical
    }
}

/// The empirical tail of `samples` (seconds) compared with `model`'s ε(d) at up to `max_points`
/// distinct sample values d that have at least [`MIN_TAIL_SAMPLES`] samples strictly beyond them.
///
/// # Errors
/// Propagates the model's errors.
pub fn compare_tail(
    model: &dyn DelayModel,
    samples: &[f64],
    max_points: usize,
) -> Result<Vec<TailPoint>> {
    let mut sorted: Vec<f64> = samples.iter().copied().filter(|x| x.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n <= MIN_TAIL_SAMPLES {
        return Ok(Vec::new());
    }
    // Distinct values d with #(> d) >= MIN_TAIL_SAMPLES; index i is the last copy of its value.
    let mut candidates = Vec::new();
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && sorted[j + 1] == sorted[i] {
            j += 1;
        }
        let beyond = n - 1 - j;
        if beyond < MIN_TAIL_SAMPLES {
            break;
        }
        candidates.push((sorted[i], beyond));
        i = j + 1;
    }
    let stride = candidates.len().div_ceil(max_points.max(1)).max(1);
    let mut points = Vec::new();
    for (k, &(d, beyond)) in candidates.iter().enumerate() {
        // Keep every stride-th point and always the deepest one.
        if k % stride != 0 && k + 1 != candidates.len() {
            continue;
        }
        points.push(TailPoint {
            delay_s: d,
            empirical: beyond as f64 / n as f64,
            beyond,
            bound: model.violation_probability(d)?,
        });
    }
    Ok(points)
}

/// The empirical `1 − ε` quantile of `samples` (the smallest sample value x with at most a
/// fraction ε of the samples above it), or `None` when fewer than [`MIN_TAIL_SAMPLES`] samples
/// lie beyond it.
pub fn tail_quantile(samples: &[f64], epsilon: f64) -> Option<f64> {
    let mut sorted: Vec<f64> = samples.iter().copied().filter(|x| x.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let allowed = (epsilon * n as f64).floor() as usize;
    if allowed < MIN_TAIL_SAMPLES || allowed >= n {
        return None;
    }
    Some(sorted[n - 1 - allowed])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::kernel::check_delay;
    use crate::rng::rng;

    struct Exp(f64);
    impl DelayModel for Exp {
        fn violation_probability(&self, d: f64) -> Result<f64> {
            check_delay(d)?;
            Ok((-d / self.0).exp())
        }
        fn delay_scale_s(&self) -> f64 {
            self.0
        }
    }

    #[test]
    fn exponential_sample_is_under_its_own_tail_and_over_a_smaller_one() {
        use rand::Rng as _;
        let mut r = rng(7);
        let xs: Vec<f64> = (0..200_000)
            .map(|_| -(1.0 - r.random::<f64>()).ln())
            .collect();
        // A bound 20 % above the true tail is sound; the true tail of a mean-0.5 law is not.
        let wide = compare_tail(&Exp(1.2), &xs, 200).unwrap();
        assert!(wide.len() > 50);
        assert!(wide.iter().all(TailPoint::is_sound));
        let narrow = compare_tail(&Exp(0.5), &xs, 200).unwrap();
        assert!(narrow.iter().any(|p| !p.is_sound()));
        let q = tail_quantile(&xs, 1e-2).unwrap();
        assert!((q - 100f64.ln()).abs() < 0.1, "q = {q}");
        assert!(tail_quantile(&xs, 1e-4).is_none());
    }
}
