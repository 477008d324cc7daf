//! Shared stochastic-network-calculus machinery: the [`DelayModel`] trait, the Chernoff θ
//! optimiser, the stable-θ search, bound inversion and tail integration.
//!
//! Every model's bound has the Chernoff form
//!
//! ```text
//! ε(d) = inf_{0 < θ < θ_max}  K(θ, d),        K(θ, d) = exp(−a(θ)·d) · k(θ, d)
//! ```
//!
//! where θ_max is the edge of the stability region (the bound is infinite beyond it). `ln K` is
//! unimodal in θ on (0, θ_max) and diverges at both ends, so a golden-section search finds the
//! infimum. When `k` does not depend on `d` and `a(θ) = θ` (cellular), the bound inverts in closed
//! form per θ: `ε(d) ≤ ε  ⇔  d ≥ inf_θ (ln k(θ) − ln ε)/θ` ([`chernoff_delay_bound`]).

use crate::error::{check, Error, Result};
use crate::prec::{DELAY_REL_TOL, MAX_ITER, THETA_EDGE, THETA_REL_TOL};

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

    /// Upper bound on the mean delay, ∫₀^∞ min(1, ε(d)) dd, in seconds (E[D] = ∫ P(D > d) dd).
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

impl<T: DelayModel + ?Sized> DelayModel for &T {
    fn violation_probability(&self, delay_s: f64) -> Result<f64> {
        (**self).violation_probability(delay_s)
    }
    fn delay_scale_s(&self) -> f64 {
        (**self).delay_scale_s()
    }
    fn resolution_s(&self) -> Option<f64> {
        (**self).resolution_s()
    }
    fn delay_bound(&self, epsilon: f64) -> Result<f64> {
        (**self).delay_bound(epsilon)
    }
    fn mean_delay_bound_s(&self) -> Result<f64> {
        (**self).mean_delay_bound_s()
    }
}

impl<T: DelayModel + ?Sized> DelayModel for Box<T> {
    fn violation_probability(&self, delay_s: f64) -> Result<f64> {
        (**self).violation_probability(delay_s)
    }
    fn delay_scale_s(&self) -> f64 {
        (**self).delay_scale_s()
    }
    fn resolution_s(&self) -> Option<f64> {
        (**self).resolution_s()
    }
    fn delay_bound(&self, epsilon: f64) -> Result<f64> {
        (**self).delay_bound(epsilon)
    }
    fn mean_delay_bound_s(&self) -> Result<f64> {
        (**self).mean_delay_bound_s()
    }
}

/// Checks a delay argument: finite and ≥ 0.
///
/// # Errors
/// [`Error::InvalidParameter`] naming `delay_s`.
pub fn check_delay(delay_s: f64) -> Result<f64> {
    check::non_negative("delay_s", delay_s)
}

/// Golden-section minimisation of a unimodal `f` on `(lo, hi)`; returns `(x*, f(x*))`.
///
/// `f` may return `+∞` (outside the region where the bound is finite); the search treats it as a
/// large value. Stops when the bracket is narrower than `THETA_REL_TOL·(hi − lo)`.
pub fn minimize_unimodal(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
    const INV_PHI: f64 = 0.618_033_988_749_894_9;
    let tol = THETA_REL_TOL * (hi - lo);
    let (mut a, mut b) = (lo, hi);
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..MAX_ITER {
        if (b - a) <= tol {
            break;
        }
        // NaN compares false: treat it like +∞ by keeping the other side.
        if fc < fd || fd.is_nan() {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d);
        }
    }
    if fc < fd {
        (c, fc)
    } else {
        (d, fd)
    }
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
    for _ in 0..MAX_ITER {
        let mid = 0.5 * (lo + hi);
        if is_stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= THETA_REL_TOL * lo {
            break;
        }
    }
    Ok(lo)
}

/// The θ search interval strictly inside (0, θ_max), kept `THETA_EDGE·θ_max` from each edge.
pub fn theta_interval(theta_max: f64) -> (f64, f64) {
    (theta_max * THETA_EDGE, theta_max * (1.0 - THETA_EDGE))
}

/// ε(d) = min(1, inf_θ exp(ln_k(θ))) over the stable interval (0, θ_max): the Chernoff bound for
/// a given `ln_k(θ) = ln K(θ, d)` at fixed d.
pub fn chernoff_violation(ln_k: impl Fn(f64) -> f64, theta_max: f64) -> f64 {
    let (lo, hi) = theta_interval(theta_max);
    let (_, v) = minimize_unimodal(ln_k, lo, hi);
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
    let ln_eps = epsilon.ln();
    let (lo, hi) = theta_interval(theta_max);
    let (_, d) = minimize_unimodal(|t| (ln_k(t) - ln_eps) / t, lo, hi);
    d.max(0.0)
}

/// Smallest `d ≥ 0` with `f(d) ≤ target` for a non-increasing `f`, by exponential search from
/// `scale` and bisection to relative tolerance `DELAY_REL_TOL`. Returns the upper end of the
/// final bracket, so `f(result) ≤ target` always holds.
///
/// # Errors
/// Propagates errors of `f`; [`Error::Numerical`] if `f` never falls to `target`.
pub fn invert_decreasing(f: impl Fn(f64) -> Result<f64>, target: f64, scale: f64) -> Result<f64> {
    if f(0.0)? <= target {
        return Ok(0.0);
    }
    let scale = if scale.is_finite() && scale > 0.0 {
        scale
    } else {
        1.0
    };
    let (mut lo, mut hi) = (0.0, scale);
    let mut tries = 0;
    while f(hi)? > target {
        lo = hi;
        hi *= 2.0;
        tries += 1;
        if tries > 200 {
            return Err(Error::Numerical {
                routine: "invert_decreasing",
                detail: format!("bound stays above {target} up to d = {hi:e}"),
            });
        }
    }
    for _ in 0..MAX_ITER {
        if hi - lo <= DELAY_REL_TOL * hi {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if f(mid)? <= target {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi)
}

/// Smallest multiple `w·step` (w = 0, 1, 2, …) with `f(w·step) ≤ target` for a non-increasing
/// step function `f`, by exponential search from `scale` and integer bisection.
///
/// # Errors
/// As [`invert_decreasing`].
pub fn invert_decreasing_steps(
    f: impl Fn(f64) -> Result<f64>,
    target: f64,
    step: f64,
    scale: f64,
) -> Result<f64> {
    let at = |w: u64| f(w as f64 * step);
    if at(0)? <= target {
        return Ok(0.0);
    }
    let mut lo: u64 = 0; // f(lo) > target
    let mut hi: u64 = ((scale / step).ceil() as u64).max(1);
    let mut tries = 0;
    while at(hi)? > target {
        lo = hi;
        hi = hi.saturating_mul(2);
        tries += 1;
        if tries > 62 {
            return Err(Error::Numerical {
                routine: "invert_decreasing_steps",
                detail: format!("bound stays above {target} up to {hi} steps"),
            });
        }
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if at(mid)? <= target {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi as f64 * step)
}

/// ∫₀^∞ min(1, f(d)) dd for a non-increasing `f` with an exponentially decaying tail: 16-point
/// Gauss–Legendre on panels of width `scale` past the point where `f` drops below 1, doubling the
/// panel width, until a panel adds less than 1e-10 of the total.
///
/// # Errors
/// Propagates errors of `f`.
pub fn integrate_tail(f: impl Fn(f64) -> Result<f64>, scale: f64) -> Result<f64> {
    let g = |d: f64| f(d).map(|v| v.min(1.0));
    // The region where the bound is ≥ 1 contributes its length exactly.
    let d1 = invert_decreasing(&f, 1.0 - 1e-12, scale)?;
    let mut total = d1;
    let mut a = d1;
    let mut width = if scale > 0.0 { scale } else { 1.0 };
    for _ in 0..MAX_ITER {
        let panel = gauss_legendre_16(&g, a, a + width)?;
        total += panel;
        a += width;
        if panel <= 1e-10 * total {
            return Ok(total);
        }
        if g(a)? < 0.5 {
            width *= 2.0;
        }
    }
    Err(Error::Numerical {
        routine: "integrate_tail",
        detail: "tail did not decay".into(),
    })
}

/// Σ_{w≥0} min(1, f(w·step))·step: the mean of a delay that takes whole steps, bounded through
/// E[D] = step · Σ_{w≥0} P(D > w·step). Stops when a block of terms adds < 1e-10 of the total.
///
/// # Errors
/// Propagates errors of `f`.
pub fn sum_tail_steps(f: impl Fn(f64) -> Result<f64>, step: f64) -> Result<f64> {
    let mut total = 0.0;
    let mut w: u64 = 0;
    let mut block: u64 = 1;
    for _ in 0..MAX_ITER {
        let mut part = 0.0;
        for i in w..w + block {
            part += f(i as f64 * step)?.min(1.0);
        }
        total += part;
        w += block;
        if part <= 1e-10 * total.max(1e-300) || part == 0.0 {
            return Ok(total * step);
        }
        // Sum terms at ≥ 1 one by one, then grow the block through the decaying tail.
        if f(w as f64 * step)? < 0.5 {
            block = (block * 2).min(1 << 16);
        }
    }
    Err(Error::Numerical {
        routine: "sum_tail_steps",
        detail: "tail did not decay".into(),
    })
}

fn gauss_legendre_16(g: &impl Fn(f64) -> Result<f64>, a: f64, b: f64) -> Result<f64> {
    const X: [f64; 8] = [
        0.095_012_509_837_637_44,
        0.281_603_550_779_258_9,
        0.458_016_777_657_227_4,
        0.617_876_244_402_643_8,
        0.755_404_408_355_003,
        0.865_631_202_387_831_7,
        0.944_575_023_073_232_6,
        0.989_400_934_991_649_9,
    ];
    const W: [f64; 8] = [
        0.189_450_610_455_068_5,
        0.182_603_415_044_923_6,
        0.169_156_519_395_002_5,
        0.149_595_988_816_576_7,
        0.124_628_971_255_533_9,
        0.095_158_511_682_492_8,
        0.062_253_523_938_647_9,
        0.027_152_459_411_754_1,
    ];
    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
    let mut s = 0.0;
    for i in 0..8 {
        s += W[i] * (g(m - h * X[i])? + g(m + h * X[i])?);
    }
    Ok(s * h)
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
    fn golden_section_finds_the_minimum_of_a_convex_function() {
        let (x, fx) = minimize_unimodal(|x| (x - 0.3).powi(2) + 1.0, 0.0, 2.0);
        assert_relative_eq!(x, 0.3, epsilon = 1e-6);
        assert_relative_eq!(fx, 1.0, epsilon = 1e-12);
        // Infinite near one edge, as bounds are near θ_max.
        let (x, _) = minimize_unimodal(|x| if x > 0.9 { f64::INFINITY } else { -x }, 0.0, 1.0);
        assert!(x <= 0.9 && x > 0.899);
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
}
