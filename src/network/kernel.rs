//! Shared stochastic-network-calculus machinery: the [`DelayModel`] trait, the Chernoff θ
//! optimiser, the stable-θ search and the tandem kernels. The generic numerics they use
//! (Brent minimisation, bracketing inversion, tail integration, quadrature) are in
//! [`crate::numerics`].
//!
//! Every model's bound has the Chernoff form
//!
//! ```text
//! ε(d) = inf_{0 < θ < θ_max}  K(θ, d),        K(θ, d) = exp(−a(θ)·d) · k(θ, d)
//! ```
//!
//! where θ_max is the edge of the stability region (the bound is infinite beyond it). `ln K` is
//! unimodal in θ on (0, θ_max) and diverges at both ends, so a Brent search finds the
//! infimum. When `k` does not depend on `d` and `a(θ) = θ` (cellular), the bound inverts in closed
//! form per θ: `ε(d) ≤ ε  ⇔  d ≥ inf_θ (ln k(θ) − ln ε)/θ` ([`chernoff_delay_bound`]).

use crate::error::{check, Error, Result};
use crate::numerics::{
    bisect, integrate_tail, invert_decreasing, invert_decreasing_steps, log_sum_exp,
    minimize_unimodal_to, sum_tail_steps,
};
use crate::prec::{THETA_EDGE, THETA_REL_TOL};

/// A stochastic delay bound for one tagged flow.
///
/// Implementors provide [`violation_probability`](DelayModel::violation_probability) and a
/// characteristic delay; inversion and the mean bound come from the shared routines unless the
/// model has something faster.
pub trait DelayModel: Send + Sync {
    /// Upper bound ε(d) on P(D > d) for a delay `delay_s` in seconds; in [0, 1], non-increasing.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a negative or NaN delay; [`Error::Unstable`] when the load
    /// has no finite bound.
    fn violation_probability(&self, delay_s: f64) -> Result<f64>;

    /// A characteristic delay in seconds (e.g. the mean service time): where searches start.
    fn delay_scale_s(&self) -> f64;

    /// The time step of a slotted bound (seconds), whose ε(d) is a step function of whole slots;
    /// `None` for a bound continuous in d.
    fn resolution_s(&self) -> Option<f64> {
        None
    }

    /// The smallest delay d ≥ 0 in seconds with ε(d) ≤ `epsilon`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless 0 < ε < 1; [`Error::Unstable`] as above.
    fn delay_bound(&self, epsilon: f64) -> Result<f64> {
        check::open_probability("epsilon", epsilon)?;
        let f = |d: f64| self.violation_probability(d);
        match self.resolution_s() {
            Some(step) => invert_decreasing_steps(f, epsilon, step, self.delay_scale_s()),
            None => invert_decreasing(f, epsilon, self.delay_scale_s()),
        }
    }

    /// Upper bound on the mean delay, ∫₀^∞ min(1, ε(d)) dd, in seconds (E\[D\] = ∫ P(D > d) dd).
    ///
    /// # Errors
    /// [`Error::Unstable`] as above.
    fn mean_delay_bound_s(&self) -> Result<f64> {
        let f = |d: f64| self.violation_probability(d);
        match self.resolution_s() {
            Some(step) => sum_tail_steps(f, step),
            None => integrate_tail(f, self.delay_scale_s()),
        }
    }
}

/// Checks a delay argument: finite and ≥ 0.
///
/// # Errors
/// [`Error::InvalidParameter`] naming `delay_s`.
pub fn check_delay(delay_s: f64) -> Result<f64> {
    check::non_negative("delay_s", delay_s)
}

/// The supremum θ_max of the stable θ interval (0, θ_max) on which `is_stable(θ)` holds, found by
/// exponential search from `start` and bisection. `is_stable` must be true on (0, θ_max) and false
/// above it. A model stable for every θ up to `cap` returns `cap`.
///
/// # Errors
/// [`Error::Unstable`] when no θ down to `start·2⁻⁶⁰` is stable (the load exceeds the capacity).
pub fn stable_theta_limit(is_stable: impl Fn(f64) -> bool, start: f64, cap: f64) -> Result<f64> {
    let mut lo = start;
    let mut tries = 0;
    while !is_stable(lo) {
        lo *= 0.5;
        tries += 1;
        if tries > 60 {
            return Err(Error::unstable(
                f64::NAN,
                "no Chernoff parameter θ > 0 gives a finite bound (load at or above capacity)",
            ));
        }
    }
    let mut hi = lo * 2.0;
    while is_stable(hi) {
        lo = hi;
        hi *= 2.0;
        if hi >= cap {
            return Ok(cap);
        }
    }
    let (lo, _) = bisect(is_stable, lo, hi, |lo, hi| hi - lo <= THETA_REL_TOL * lo);
    Ok(lo)
}

/// The θ search interval strictly inside (0, θ_max), kept `THETA_EDGE·θ_max` from each edge.
pub fn theta_interval(theta_max: f64) -> (f64, f64) {
    (theta_max * THETA_EDGE, theta_max * (1.0 - THETA_EDGE))
}

/// ε(d) = min(1, inf_θ exp(ln_k(θ))) over the stable interval (0, θ_max): the Chernoff bound for
/// a given `ln_k(θ) = ln K(θ, d)` at fixed d.
pub fn chernoff_violation(ln_k: impl Fn(f64) -> f64, theta_max: f64) -> f64 {
    chernoff_violation_to(ln_k, theta_max, THETA_REL_TOL)
}

/// [`chernoff_violation`] with the θ search stopped at `rel_tol` of the interval: every θ gives
/// a valid bound, so a coarser search only loses tightness at the flat optimum.
pub fn chernoff_violation_to(ln_k: impl Fn(f64) -> f64, theta_max: f64, rel_tol: f64) -> f64 {
    let (lo, hi) = theta_interval(theta_max);
    let (_, v) = minimize_unimodal_to(ln_k, lo, hi, rel_tol);
    if v.is_nan() {
        1.0
    } else {
        v.exp().min(1.0)
    }
}

/// The delay bound of a bound of the form ε(d) = inf_θ e^{−θ d} k(θ):
///
/// ```text
/// d(ε) = max(0, inf_{0<θ<θ_max} (ln k(θ) − ln ε) / θ)
/// ```
///
/// in the units of `d` the kernel uses (e.g. slots).
pub fn chernoff_delay_bound(ln_k: impl Fn(f64) -> f64, theta_max: f64, epsilon: f64) -> f64 {
    chernoff_delay_bound_to(ln_k, theta_max, epsilon, THETA_REL_TOL)
}

/// [`chernoff_delay_bound`] with the θ search stopped at `rel_tol` of the interval (as
/// [`chernoff_violation_to`]).
pub fn chernoff_delay_bound_to(
    ln_k: impl Fn(f64) -> f64,
    theta_max: f64,
    epsilon: f64,
    rel_tol: f64,
) -> f64 {
    let ln_eps = epsilon.ln();
    let (lo, hi) = theta_interval(theta_max);
    let (_, d) = minimize_unimodal_to(|t| (ln_k(t) - ln_eps) / t, lo, hi, rel_tol);
    d.max(0.0)
}

/// The tail of the negative-binomial series, the delay kernel of `n + 1` identical hops:
///
/// ```text
/// T_n(τ; x) = Σ_{j≥τ} C(j+n, n) x^j = I_x(τ, n+1) / (1 − x)^(n+1)     (0 ≤ x < 1)
/// T_n(0; x) = (1 − x)^−(n+1)
/// ```
///
/// with `I_x` the regularised incomplete beta function. Returns `ln T_n(τ; x)` (the value itself
/// spans hundreds of decades). `I_x(τ, n+1)` is also `P(Bin(τ+n, x) ≥ τ)`, a finite sum of `n+1`
/// positive terms; that form is used when statrs' continued fraction does not converge (very
/// large τ).
pub fn ln_chain_tail(n: usize, tau: u64, x: f64) -> f64 {
    debug_assert!((0.0..1.0).contains(&x));
    let lead = -((n + 1) as f64) * (-x).ln_1p();
    if tau == 0 {
        return lead;
    }
    if x == 0.0 {
        return f64::NEG_INFINITY;
    }
    // statrs' continued fraction stops after 140 terms without reporting non-convergence; it needs
    // O(√τ) terms, so it is trusted up to τ = 5000 and while the result is representable.
    if tau <= 5000 {
        if let Ok(i) = statrs::function::beta::checked_beta_reg(tau as f64, (n + 1) as f64, x) {
            if i > 1e-300 && i.is_finite() {
                return i.ln() + lead;
            }
        }
    }
    ln_binomial_upper_tail(tau, n, x) + lead
}

/// `ln P(Bin(τ+n, x) ≥ τ) = ln Σ_{i=0}^{n} C(τ+n, τ+i) x^(τ+i) (1−x)^(n−i)`, summed in log space.
fn ln_binomial_upper_tail(tau: u64, n: usize, x: f64) -> f64 {
    use statrs::function::factorial::ln_binomial;
    let total = tau + n as u64;
    let (lx, l1x) = (x.ln(), (-x).ln_1p());
    let terms: Vec<f64> = (0..=n as u64)
        .map(|i| ln_binomial(total, tau + i) + (tau + i) as f64 * lx + (n as u64 - i) as f64 * l1x)
        .collect();
    log_sum_exp(&terms)
}

/// Yang et al.'s closed-form upper bound on [`ln_chain_tail`] (the paper's 𝒢):
///
/// ```text
/// G_{τ,n}(x) = min{G1, G2},
/// G1 = min(1, x^τ C(n+τ, n)) / (1 − x)^(n+1),
/// G2 = 1/(1 − x)^(n+1) − C(n+τ, n+1) x^(τ−1)
/// ```
///
/// Both are ≥ T_n(τ; x): G1 because C(τ+i+n, n) ≤ C(τ+n, n)·C(i+n, n), G2 because the dropped head
/// Σ_{j<τ} C(j+n, n) x^j ≥ x^(τ−1) Σ_{j<τ} C(j+n, n) = x^(τ−1) C(n+τ, n+1). Returns `ln G`.
pub fn ln_yang_g(n: usize, tau: u64, x: f64) -> f64 {
    use statrs::function::factorial::ln_binomial;
    debug_assert!((0.0..1.0).contains(&x));
    let lead = -((n + 1) as f64) * (-x).ln_1p();
    if tau == 0 {
        return lead;
    }
    let n64 = n as u64;
    let ln_g1 = (tau as f64 * x.ln() + ln_binomial(n64 + tau, n64)).min(0.0) + lead;
    let head = ln_binomial(n64 + tau, n64 + 1) + (tau - 1) as f64 * x.ln();
    // G2 = e^lead − e^head, positive because the head is part of the full sum e^lead.
    let ln_g2 = if head < lead {
        lead + (-(head - lead).exp()).ln_1p()
    } else {
        f64::INFINITY
    };
    ln_g1.min(ln_g2)
}

/// The tail of the product of geometric series, the delay kernel of hops with different
/// per-slot factors `x_k` (all in [0, 1)):
///
/// ```text
/// R(τ) = Σ_{j≥τ} c_j,     Σ_j c_j z^j = Π_k 1/(1 − x_k z)
/// ```
///
/// (c_j sums Π_k x_k^{l_k} over the compositions l_1 + … + l_N = j). Evaluated exactly, without
/// cancellation, by the recursion over hops
///
/// ```text
/// R^(k)(τ) = (R^(k−1)(τ) + x_k c^(k)_{τ−1}) / (1 − x_k),   c^(k)_i = c^(k−1)_i + x_k c^(k)_{i−1}
/// ```
///
/// whose terms are all positive. [`ProductSeriesTail::advance`] moves τ by one in O(N), so a scan
/// over τ costs O(N) per step. With all `x_k = x` it equals T_{N−1}(τ; x).
#[derive(Debug, Clone)]
pub struct ProductSeriesTail {
    xs: Vec<f64>,
    /// c^(k)_{τ−1} for k = 1..N (unused at τ = 0).
    c: Vec<f64>,
    tau: u64,
}

impl ProductSeriesTail {
    /// The series of the factors `xs` (each in [0, 1)), positioned at τ = 0.
    pub fn new(xs: &[f64]) -> Self {
        debug_assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        ProductSeriesTail {
            xs: xs.to_vec(),
            c: vec![0.0; xs.len()],
            tau: 0,
        }
    }

    /// The current τ.
    pub fn tau(&self) -> u64 {
        self.tau
    }

    /// R(τ) at the current τ.
    pub fn tail(&self) -> f64 {
        if self.tau == 0 {
            return self.xs.iter().map(|x| 1.0 / (1.0 - x)).product();
        }
        let mut r = 0.0;
        for (x, c) in self.xs.iter().zip(&self.c) {
            r = (r + x * c) / (1.0 - x);
        }
        r
    }

    /// τ → τ + 1.
    pub fn advance(&mut self) {
        if self.tau == 0 {
            self.c.iter_mut().for_each(|c| *c = 1.0);
        } else {
            let mut carry = 0.0;
            for (x, c) in self.xs.iter().zip(self.c.iter_mut()) {
                *c = carry + x * *c;
                carry = *c;
            }
        }
        self.tau += 1;
    }

    /// `ln R(τ)` for the factors `xs`: by the scan in O(N·τ), or for large τ in O(N³ log τ) by
    /// powering the step matrix. One step maps c^(·)_{i−1} to c^(·)_i linearly,
    ///
    /// ```text
    /// c_i = M c_{i−1},   M = L·diag(x),   L lower-triangular of ones   (c^(k)_i = Σ_{l≤k} x_l c^(l)_{i−1})
    /// ```
    ///
    /// so c_{τ−1} = M^{τ−1}·1. All entries are non-negative (no cancellation); the powers are
    /// renormalised as they are formed and the scale is carried in logs, so deep tails stay
    /// finite.
    pub fn ln_tail_at(xs: &[f64], tau: u64) -> f64 {
        let n = xs.len();
        let n2 = (n * n) as f64;
        if tau < 2 || (tau as f64) < 4.0 * n2 * (tau as f64).log2() {
            let mut s = ProductSeriesTail::new(xs);
            for _ in 0..tau {
                s.advance();
            }
            return s.tail().ln();
        }
        let (c, ln_scale) = Self::powered_state(xs, tau - 1);
        let mut r = 0.0;
        for (x, c) in xs.iter().zip(&c) {
            r = (r + x * c) / (1.0 - x);
        }
        r.ln() + ln_scale
    }

    /// (v, s) with M^p·1 = e^s·v, max(v) = 1.
    fn powered_state(xs: &[f64], mut p: u64) -> (Vec<f64>, f64) {
        let n = xs.len();
        // base = L·diag(x): base[k][l] = x_l for l ≤ k.
        let mut base: Vec<f64> = (0..n * n)
            .map(|i| if i % n <= i / n { xs[i % n] } else { 0.0 })
            .collect();
        let mut ln_base = 0.0;
        let mut v = vec![1.0; n];
        let mut ln_v = 0.0;
        let renorm = |a: &mut [f64]| -> f64 {
            let m = a.iter().copied().fold(0.0, f64::max);
            if m > 0.0 {
                a.iter_mut().for_each(|e| *e /= m);
                m.ln()
            } else {
                f64::NEG_INFINITY
            }
        };
        while p > 0 {
            if p & 1 == 1 {
                let w: Vec<f64> = (0..n)
                    .map(|k| (0..=k).map(|l| base[k * n + l] * v[l]).sum())
                    .collect();
                v = w;
                ln_v += ln_base + renorm(&mut v);
            }
            p >>= 1;
            if p > 0 {
                // Lower-triangular product: (B²)[k][l] = Σ_{l ≤ m ≤ k} B[k][m] B[m][l].
                let mut sq = vec![0.0; n * n];
                for k in 0..n {
                    for l in 0..=k {
                        sq[k * n + l] = (l..=k).map(|m| base[k * n + m] * base[m * n + l]).sum();
                    }
                }
                base = sq;
                ln_base = 2.0 * ln_base + renorm(&mut base);
            }
        }
        (v, ln_v)
    }
}

/// The kernel R of a tandem bound ε(w) = inf_θ e^{−θρ(θ) w} R(w; x_1(θ), …, x_N(θ)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TandemKernel {
    /// The exact product series of differing hops ([`ProductSeriesTail`]).
    Product,
    /// T_{N−1}(w; max_k x_k) ([`ln_chain_tail`]): every hop as bad as the worst, closed form.
    WorstHopExact,
    /// Yang's G_{w,N−1}(max_k x_k) ([`ln_yang_g`]) ≥ T_{N−1}.
    WorstHopYang,
}

/// Relative θ bracket at which the tandem inversion's Brent search stops: the delay is
/// an integer number of steps and every θ gives a valid bound, so more precision only costs.
pub const TANDEM_INVERSION_THETA_TOL: f64 = 1e-4;

/// Largest delay (steps) the tandem inversion searches.
pub const TANDEM_MAX_STEPS: u64 = 100_000_000;

/// The bound of a tandem of N hops fed by one flow (DESIGN §3): for per-θ hop factors
/// x_k(θ) = e^{θρ(θ)} E[e^{−θ S_k}] (S_k the hop's leftover service per step) and the flow's
/// log-MGF per step θρ(θ),
///
/// ```text
/// ln K(θ, w) = −θρ(θ) w + ln R(w; x(θ))
/// ```
///
/// `ln_x` holds ln x_k; +∞ unless every x_k < 1.
pub fn tandem_ln_bound(kernel: TandemKernel, ln_x: &[f64], theta_rho: f64, w: u64) -> f64 {
    if ln_x.is_empty() || ln_x.iter().any(|&v| v >= 0.0 || v.is_nan()) {
        return f64::INFINITY;
    }
    let n = ln_x.len() - 1;
    let worst = ln_x.iter().copied().fold(f64::NEG_INFINITY, f64::max).exp();
    let ln_r = match kernel {
        TandemKernel::WorstHopYang => ln_yang_g(n, w, worst),
        TandemKernel::WorstHopExact => ln_chain_tail(n, w, worst),
        TandemKernel::Product => {
            let xs: Vec<f64> = ln_x.iter().map(|v| v.exp()).collect();
            ProductSeriesTail::ln_tail_at(&xs, w)
        }
    };
    -theta_rho * w as f64 + ln_r
}

/// ε(w) = min(1, inf_θ K(θ, w)) of [`tandem_ln_bound`], over the stable interval (0, θ_max);
/// `factors(θ)` returns (ln x_k(θ) for every hop, θρ(θ)).
pub fn tandem_violation(
    kernel: TandemKernel,
    factors: impl Fn(f64) -> (Vec<f64>, f64),
    theta_max: f64,
    w: u64,
) -> f64 {
    chernoff_violation(
        |t| {
            let (lx, tr) = factors(t);
            tandem_ln_bound(kernel, &lx, tr, w)
        },
        theta_max,
    )
}

/// For one θ: the smallest w ≤ `cap` with K(θ, w) ≤ ε, and a continuous version of it
/// (log-linear interpolation between w−1 and w) for the θ search to minimise.
fn tandem_steps_at_theta(
    kernel: TandemKernel,
    ln_x: &[f64],
    theta_rho: f64,
    ln_eps: f64,
    cap: u64,
) -> Option<(u64, f64)> {
    if ln_x.is_empty() || ln_x.iter().any(|&v| v >= 0.0 || v.is_nan()) {
        return None;
    }
    let interpolate = |w: u64, prev: f64, cur: f64| {
        let frac = if cur < prev {
            ((prev - ln_eps) / (prev - cur)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        (w, (w - 1) as f64 + frac)
    };
    match kernel {
        TandemKernel::Product => {
            let xs: Vec<f64> = ln_x.iter().map(|v| v.exp()).collect();
            let mut scan = ProductSeriesTail::new(&xs);
            let mut prev = scan.tail().ln();
            // R(0) ≥ 1 > ε: w = 0 never satisfies the bound.
            for w in 1..=cap {
                scan.advance();
                let cur = -theta_rho * w as f64 + scan.tail().ln();
                if cur <= ln_eps {
                    return Some(interpolate(w, prev, cur));
                }
                prev = cur;
            }
            None
        }
        TandemKernel::WorstHopExact | TandemKernel::WorstHopYang => {
            // Exponential search + integer bisection: the closed forms cost O(1) per w.
            let at = |w: u64| tandem_ln_bound(kernel, ln_x, theta_rho, w);
            let (mut lo, mut hi) = (0u64, 1u64);
            while at(hi) > ln_eps {
                lo = hi;
                hi = hi.saturating_mul(2);
                if lo >= cap {
                    return None;
                }
            }
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if at(mid) <= ln_eps {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            (hi <= cap).then(|| interpolate(hi, at(hi - 1), at(hi)))
        }
    }
}

/// The delay bound of a tandem in whole steps at violation probability ε:
///
/// ```text
/// w(ε) = min_θ min{w ∈ ℕ : K(θ, w) ≤ ε}
/// ```
///
/// by a Brent search over θ (the hop factors are computed once per θ, then the kernel is
/// scanned in w). Every θ gives a valid bound, so the smallest w seen over all evaluated θ is
/// returned; ε(w) ≤ ε holds for it by construction.
///
/// # Errors
/// [`Error::InvalidParameter`] unless 0 < ε < 1; [`Error::Numerical`] if no θ reaches ε within
/// [`TANDEM_MAX_STEPS`] steps.
pub fn tandem_delay_bound_steps(
    kernel: TandemKernel,
    factors: impl Fn(f64) -> (Vec<f64>, f64),
    theta_max: f64,
    epsilon: f64,
) -> Result<u64> {
    check::open_probability("epsilon", epsilon)?;
    let ln_eps = epsilon.ln();
    let best = std::cell::Cell::new(TANDEM_MAX_STEPS);
    let found = std::cell::Cell::new(false);
    let objective = |t: f64| {
        let (lx, tr) = factors(t);
        match tandem_steps_at_theta(kernel, &lx, tr, ln_eps, best.get()) {
            Some((w, cont)) => {
                if w <= best.get() {
                    best.set(w);
                    found.set(true);
                }
                cont
            }
            None => f64::INFINITY,
        }
    };
    let (lo, hi) = theta_interval(theta_max);
    let _ = minimize_unimodal_to(objective, lo, hi, TANDEM_INVERSION_THETA_TOL);
    if !found.get() {
        return Err(Error::Numerical {
            routine: "tandem_delay_bound_steps",
            detail: format!("no θ reaches ε = {epsilon} within {TANDEM_MAX_STEPS} steps"),
        });
    }
    Ok(best.get())
}
#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Exponential service, constant-rate: ε(d) = e^{−d}, bound at ε is −ln ε, mean 1.
    struct Exp;
    impl DelayModel for Exp {
        fn violation_probability(&self, d: f64) -> Result<f64> {
            check_delay(d)?;
            Ok((-d).exp())
        }
        fn delay_scale_s(&self) -> f64 {
            0.3
        }
    }

    #[test]
    fn stable_limit_is_found_by_bisection() {
        let t = stable_theta_limit(|t| t < 0.123, 1.0, 1e6).unwrap();
        assert_relative_eq!(t, 0.123, max_relative = 1e-6);
        assert_eq!(stable_theta_limit(|_| true, 1.0, 64.0).unwrap(), 64.0);
        assert!(matches!(
            stable_theta_limit(|_| false, 1.0, 1e6),
            Err(Error::Unstable { .. })
        ));
    }

    #[test]
    fn default_inversion_and_mean_match_closed_forms() {
        assert_relative_eq!(
            Exp.delay_bound(1e-3).unwrap(),
            -(1e-3f64).ln(),
            max_relative = 1e-5
        );
        assert_relative_eq!(Exp.mean_delay_bound_s().unwrap(), 1.0, max_relative = 1e-8);
        assert!(Exp.delay_bound(0.0).is_err());
        assert!(Exp.delay_bound(1.0).is_err());
    }

    #[test]
    fn chernoff_inversion_matches_direct_inversion() {
        // M/M/1-like kernel: k(θ) = μ/(μ−θ), θ_max = μ; the bound of e^{−θd}k(θ).
        let mu = 2.0;
        let ln_k = |t: f64| (mu / (mu - t)).ln();
        let eps = 1e-4;
        let d = chernoff_delay_bound(ln_k, mu, eps);
        let v = chernoff_violation(|t| -t * d + ln_k(t), mu);
        assert_relative_eq!(v, eps, max_relative = 1e-5);
    }

    #[test]
    fn step_inversion_and_sum() {
        // Geometric tail: P(D > w) = 0.5^w with step 1 ms.
        struct Geo;
        impl DelayModel for Geo {
            fn violation_probability(&self, d: f64) -> Result<f64> {
                Ok(0.5f64.powf((d / 1e-3).round()))
            }
            fn delay_scale_s(&self) -> f64 {
                1e-3
            }
            fn resolution_s(&self) -> Option<f64> {
                Some(1e-3)
            }
        }
        assert_relative_eq!(Geo.delay_bound(1e-3).unwrap(), 10e-3, max_relative = 1e-12);
        // Σ_{w≥0} 0.5^w = 2 steps.
        assert_relative_eq!(Geo.mean_delay_bound_s().unwrap(), 2e-3, max_relative = 1e-8);
    }

    /// Σ_{j≥τ} C(j+n, n) x^j summed directly until the terms are negligible.
    fn direct_chain_tail(n: usize, tau: u64, x: f64) -> f64 {
        use statrs::function::factorial::binomial;
        let mut s = 0.0;
        let mut j = tau;
        loop {
            let t = binomial(j + n as u64, n as u64) * x.powi(j as i32);
            s += t;
            if t < 1e-18 * s && j > tau + 10 {
                return s;
            }
            j += 1;
        }
    }

    #[test]
    fn chain_tail_matches_design_reference_values() {
        assert_relative_eq!(ln_chain_tail(2, 10, 0.7).exp(), 9.3635, max_relative = 1e-4);
        assert_relative_eq!(ln_yang_g(2, 10, 0.7).exp(), 28.16, max_relative = 1e-3);
        // τ = 0 is the whole series.
        assert_relative_eq!(ln_chain_tail(3, 0, 0.5).exp(), 16.0, max_relative = 1e-12);
    }

    #[test]
    fn chain_tail_matches_a_direct_sum_and_the_product_series() {
        for &n in &[0usize, 1, 2, 4, 8] {
            for &tau in &[0u64, 1, 3, 10, 50, 200] {
                for &x in &[0.05, 0.3, 0.7, 0.95] {
                    let direct = direct_chain_tail(n, tau, x);
                    let t = ln_chain_tail(n, tau, x).exp();
                    assert_relative_eq!(t, direct, max_relative = 1e-9);
                    let p = ProductSeriesTail::ln_tail_at(&vec![x; n + 1], tau).exp();
                    assert_relative_eq!(p, direct, max_relative = 1e-9);
                    // The binomial finite sum used beyond statrs' range agrees too.
                    if tau > 0 {
                        let b = ln_binomial_upper_tail(tau, n, x) - ((n + 1) as f64) * (-x).ln_1p();
                        assert_relative_eq!(b.exp(), direct, max_relative = 1e-9);
                    }
                }
            }
        }
        // Very deep tails stay finite and consistent between the two forms.
        let a = ln_chain_tail(4, 5000, 0.99);
        let b = ln_binomial_upper_tail(5000, 4, 0.99) - 5.0 * (-0.99f64).ln_1p();
        assert_relative_eq!(a, b, max_relative = 1e-9);
    }

    #[test]
    fn powered_product_series_matches_the_scan() {
        let xs = [0.91, 0.95, 0.97, 0.93, 0.99];
        for tau in [3u64, 17, 500, 4096, 10_001] {
            let mut scan = ProductSeriesTail::new(&xs);
            for _ in 0..tau {
                scan.advance();
            }
            let (c, s) = ProductSeriesTail::powered_state(&xs, tau - 1);
            let mut r = 0.0;
            for (x, c) in xs.iter().zip(&c) {
                r = (r + x * c) / (1.0 - x);
            }
            assert_relative_eq!(r.ln() + s, scan.tail().ln(), max_relative = 1e-10);
        }
        // Deep tails: finite in logs where the linear scan underflows.
        let deep = ProductSeriesTail::ln_tail_at(&[0.5, 0.6], 5000);
        let closed = 5000.0 * 0.6f64.ln(); // the slower factor dominates
        assert!(
            deep.is_finite() && (deep - closed).abs() < 5.0,
            "{deep} vs {closed}"
        );
    }

    #[test]
    fn product_series_matches_a_direct_convolution() {
        let xs = [0.2, 0.55, 0.7, 0.31];
        // c_j by explicit convolution of the geometric series, truncated far out.
        let len = 4000;
        let mut c = vec![0.0; len];
        c[0] = 1.0;
        for &x in &xs {
            for j in 1..len {
                c[j] += x * c[j - 1];
            }
        }
        let mut scan = ProductSeriesTail::new(&xs);
        for tau in 0..60u64 {
            let direct: f64 = c[tau as usize..].iter().sum();
            assert_relative_eq!(scan.tail(), direct, max_relative = 1e-10);
            assert_eq!(scan.tau(), tau);
            scan.advance();
        }
    }

    proptest::proptest! {
        #[test]
        fn yang_g_is_never_below_the_exact_tail(n in 0usize..12, tau in 0u64..400, x in 0.0f64..0.995) {
            let t = ln_chain_tail(n, tau, x);
            let g = ln_yang_g(n, tau, x);
            proptest::prop_assert!(g >= t - 1e-9 * t.abs().max(1.0), "G = {g}, T = {t}");
        }
    }
}
