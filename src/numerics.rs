//! Generic numerics, independent of network calculus: Brent minimisation of a unimodal
//! function, bracketing inversion of a non-increasing function (continuous and on a grid of
//! steps), integration and summation of a decaying tail, Gauss–Hermite and Gauss–Legendre
//! quadrature, and log-sum-exp.
//!
//! The SNC kernels in [`crate::network::kernel`] are built on these; tolerances come from
//! [`crate::prec`].

use crate::error::{Error, Result};
use crate::prec::{DELAY_REL_TOL, MAX_ITER, THETA_REL_TOL};

/// Illinois (modified regula falsi) on a bracket [a, b] whose ends `fa = f(a)`, `fb = f(b)` have
/// opposite signs: the secant point (bisection where the secant leaves the open bracket or is
/// not finite) replaces the end of its sign, and the value kept at the other end is halved when
/// the same end moves twice running. Stops when `done(a, b)`, at an exact zero (returned as
/// (c, c)) or after [`MAX_ITER`] steps; returns the final bracket, whose ends keep the signs of
/// `fa` and `fb`.
pub fn illinois(
    f: impl Fn(f64) -> f64,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    done: impl Fn(f64, f64) -> bool,
) -> (f64, f64) {
    let mut side = 0i8;
    for _ in 0..MAX_ITER {
        if done(a, b) {
            break;
        }
        let c = (a * fb - b * fa) / (fb - fa);
        let c = if c > a && c < b { c } else { 0.5 * (a + b) };
        let fc = f(c);
        if fc == 0.0 {
            return (c, c);
        }
        if fc.signum() == fa.signum() {
            (a, fa) = (c, fc);
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            (b, fb) = (c, fc);
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
    }
    (a, b)
}

/// Bisection on a bracket [lo, hi] whose left part satisfies `is_left` (a monotone predicate):
/// halves the bracket until `done(lo, hi)` or [`MAX_ITER`] steps, and
/// returns the final (lo, hi), `is_left(lo)` and `!is_left(hi)` kept throughout.
pub fn bisect(
    is_left: impl Fn(f64) -> bool,
    mut lo: f64,
    mut hi: f64,
    done: impl Fn(f64, f64) -> bool,
) -> (f64, f64) {
    for _ in 0..MAX_ITER {
        let mid = 0.5 * (lo + hi);
        if is_left(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
        if done(lo, hi) {
            break;
        }
    }
    (lo, hi)
}

/// Minimisation of a unimodal `f` on `(lo, hi)` by Brent's method; returns `(x*, f(x*))`.
///
/// `f` may return `+∞` (e.g. outside the region where a bound is finite) or NaN; the search
/// treats both as a large value. Stops when the bracket is narrower than about
/// `THETA_REL_TOL·(hi − lo)`. `hi` itself is a candidate (first checked: where f(hi) is finite
/// and not above f just below it, the minimum is within the tolerance of `hi`).
pub fn minimize_unimodal(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
    minimize_unimodal_to(f, lo, hi, THETA_REL_TOL)
}

/// [`minimize_unimodal`] stopping when the bracket is narrower than about `rel_tol·(hi − lo)`:
/// for objectives that need less precision (an integer delay, where every θ gives a valid
/// bound).
///
/// Brent's method (Brent 1973, ch. 5): golden-section steps, replaced by the minimum of the
/// parabola through the three best points whenever that falls inside the bracket and shrinks
/// the step; for a smooth optimum it converges superlinearly, and it never takes more steps
/// than about twice the golden-section search. A parabola through a non-finite value is never
/// used.
pub fn minimize_unimodal_to(f: impl Fn(f64) -> f64, lo: f64, hi: f64, rel_tol: f64) -> (f64, f64) {
    const CGOLD: f64 = 0.381_966_011_250_105_1;
    let f = |x: f64| {
        let v = f(x);
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    let tol = 0.25 * rel_tol * (hi - lo);
    // The optimum of a Chernoff bound is often at the upper edge (heavy load): two values
    // there settle it, since f unimodal and f(hi) ≤ f(hi − 4 tol) put the minimum in between.
    let f_hi = f(hi);
    if f_hi.is_finite() && f_hi <= f(hi - 4.0 * tol) {
        return (hi, f_hi);
    }
    let (mut a, mut b) = (lo, hi);
    let mut x = a + CGOLD * (b - a);
    let mut fx = f(x);
    let (mut w, mut fw, mut v, mut fv) = (x, fx, x, fx);
    // d: the last step; e: the step before it (a parabolic step must be below half of it).
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..MAX_ITER {
        let xm = 0.5 * (a + b);
        if (x - xm).abs() <= 2.0 * tol - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol {
            let r = (x - w) * (fx - fv);
            let q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            let mut q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let last = e;
            if p.is_finite()
                && q.is_finite()
                && q > 0.0
                && p.abs() < (0.5 * q * last).abs()
                && p > q * (a - x)
                && p < q * (b - x)
            {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < 2.0 * tol || b - u < 2.0 * tol {
                    d = tol.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol {
            x + d
        } else {
            x + tol.copysign(d)
        };
        let fu = f(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx)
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
/// E\[D\] = step · Σ_{w≥0} P(D > w·step). Stops when a block of terms adds < 1e-10 of the total.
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

/// `ln Σ exp(v_i)` without overflow; `−∞` for an empty slice or all `−∞`, `+∞` if any term is
/// `+∞` (NaN terms are ignored by the maximum and make the sum NaN).
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let m = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + values.iter().map(|v| (v - m).exp()).sum::<f64>().ln()
}

/// Nodes and weights of n-point Gauss–Hermite quadrature, ∫ e^{−t²} f(t) dt ≈ Σ w_i f(t_i),
/// nodes in decreasing order. Computed by Newton's method on the orthonormal Hermite recurrence
/// with the classical asymptotic starting guesses (Numerical Recipes `gauher`).
///
/// ```text
/// h_0 = π^{−1/4},  h_1 = √2 t h_0,  h_{j+1} = √(2/(j+1)) t h_j − √(j/(j+1)) h_{j−1}
/// w_i = 2 / h_n'(t_i)²,   h_n' = √(2n) h_{n−1}
/// ```
pub fn gauss_hermite(n: usize) -> (Vec<f64>, Vec<f64>) {
    let pim4 = std::f64::consts::PI.powf(-0.25);
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    let m = n.div_ceil(2);
    let nf = n as f64;
    let mut z = 0.0;
    for i in 0..m {
        z = match i {
            0 => (2.0 * nf + 1.0).sqrt() - 1.85575 * (2.0 * nf + 1.0).powf(-1.0 / 6.0),
            1 => z - 1.14 * nf.powf(0.426) / z,
            2 => 1.86 * z - 0.86 * x[0],
            3 => 1.91 * z - 0.91 * x[1],
            _ => 2.0 * z - x[i - 2],
        };
        let mut pp = 0.0;
        for _ in 0..100 {
            let mut p1 = pim4;
            let mut p2 = 0.0;
            for j in 0..n {
                let p3 = p2;
                p2 = p1;
                let jf = j as f64;
                p1 = z * (2.0 / (jf + 1.0)).sqrt() * p2 - (jf / (jf + 1.0)).sqrt() * p3;
            }
            pp = (2.0 * nf).sqrt() * p2;
            let z1 = z;
            z = z1 - p1 / pp;
            if (z - z1).abs() <= 1e-15 * z.abs().max(1.0) {
                break;
            }
        }
        x[i] = z;
        x[n - 1 - i] = -z;
        w[i] = 2.0 / (pp * pp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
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

    #[test]
    fn brent_finds_the_minimum_of_a_unimodal_function() {
        let (x, fx) = minimize_unimodal(|x| (x - 0.3).powi(2) + 1.0, 0.0, 2.0);
        assert_relative_eq!(x, 0.3, epsilon = 1e-6);
        assert_relative_eq!(fx, 1.0, epsilon = 1e-12);
        // Infinite near one edge, as bounds are near θ_max.
        let (x, _) = minimize_unimodal(|x| if x > 0.9 { f64::INFINITY } else { -x }, 0.0, 1.0);
        assert!(x <= 0.9 && x > 0.899, "{x}");
        // NaN is treated like +∞.
        let (x, _) = minimize_unimodal(|x| if x < 0.2 { f64::NAN } else { x }, 0.0, 1.0);
        assert!((0.2..0.2001).contains(&x), "{x}");
        // A kink (no parabola fits it) and a minimum at either edge.
        let (x, _) = minimize_unimodal(|x| (x - 0.7).abs(), 0.0, 1.0);
        assert_relative_eq!(x, 0.7, epsilon = 1e-6);
        let (x, fx) = minimize_unimodal(|x| -x, 0.0, 1.0);
        assert_eq!((x, fx), (1.0, -1.0));
        let (x, _) = minimize_unimodal(|x| x, 0.0, 1.0);
        assert!(x < 1e-6, "{x}");
    }

    #[test]
    fn brent_needs_few_steps_at_a_smooth_optimum() {
        use std::cell::Cell;
        let calls = Cell::new(0);
        let f = |x: f64| {
            calls.set(calls.get() + 1);
            // A Chernoff-like objective: convex, steep near the upper edge.
            (x.exp() - 1.0 + 2.0 * (1.0 - x).recip()) - 3.0 * x
        };
        let (x, _) = minimize_unimodal_to(f, 1e-9, 1.0 - 1e-9, 1e-6);
        // The derivative e^x + 2/(1 − x)² − 3 vanishes there.
        assert!(
            (x.exp() + 2.0 / (1.0 - x).powi(2) - 3.0).abs() < 1e-4,
            "{x}"
        );
        // Golden section needs ln(1e-6)/ln(0.618) ≈ 29 steps.
        assert!(calls.get() <= 20, "{} evaluations", calls.get());
    }

    #[test]
    fn gauss_hermite_integrates_polynomials_and_matches_golub_welsch() {
        let (t, w) = gauss_hermite(64);
        assert_relative_eq!(
            w.iter().sum::<f64>(),
            std::f64::consts::PI.sqrt(),
            max_relative = 1e-13
        );
        // ∫ e^{−t²} t^{2k} dt = Γ(k + 1/2), exact for degree < 128.
        for k in 0..20 {
            let q: f64 = t.iter().zip(&w).map(|(t, w)| w * t.powi(2 * k)).sum();
            let exact = statrs::function::gamma::gamma(k as f64 + 0.5);
            assert_relative_eq!(q, exact, max_relative = 1e-10);
        }
        // Golub–Welsch: nodes are the eigenvalues of the Jacobi matrix with off-diagonal √(j/2).
        let n = 64;
        let jac = nalgebra::DMatrix::from_fn(n, n, |i, j| {
            if i + 1 == j || j + 1 == i {
                ((i.max(j)) as f64 / 2.0).sqrt()
            } else {
                0.0
            }
        });
        let eig = nalgebra::SymmetricEigen::new(jac);
        let mut nodes: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let v0 = eig.eigenvectors[(0, i)];
                (eig.eigenvalues[i], std::f64::consts::PI.sqrt() * v0 * v0)
            })
            .collect();
        nodes.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (i, (x, wi)) in nodes.iter().enumerate() {
            assert!((x - t[i]).abs() < 1e-10, "node {i}: {x} vs {}", t[i]);
            // Eigenvector components carry an absolute error near 1e-16, so the tiny extreme
            // weights (down to 1e-34) are compared absolutely.
            assert!(
                (wi - w[i]).abs() <= 1e-6 * w[i] + 1e-14,
                "weight {i}: {wi} vs {}",
                w[i]
            );
        }
    }
}
