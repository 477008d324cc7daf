//! The load-aware cellular bound (DESIGN §15, docs/model.md "Load-aware contention"): a
//! Markov-modulated martingale bound whose modulating chain is the number of backlogged other
//! stations.
//!
//! While the tagged station is backlogged, B ∈ {0, …, n−1} other stations are backlogged too.
//! B is a birth–death chain: an idle station becomes busy at its arrival rate λ', a busy one
//! empties at μ_b − λ' (μ_b = 1/E\[δ_b\], the M/G/1 busy-period rate), both slowed by the factor
//! κ_b of the residual busy period (a station found busy during a long wait is in a long busy
//! period — the inspection paradox), which leaves the stationary law π unchanged:
//!
//! ```text
//! birth_b = (n−1−b) λ' / κ_{b+1},   death_b = b (μ_b − λ')⁺ / κ_b
//! κ_b = max(1, E[δ_b²] / (2 E[δ_b]² (1 − λ' E[δ_b])))       (E[R_BP] = κ_b E[BP], M/G/1)
//! ```
//!
//! In state b the tagged packet is served as in a (b + 1)-station saturated system (φ_b, the
//! MGF of DESIGN §2 at that fixed point; b = 0: no contender). Work arrives as a compound
//! Poisson stream (rate λ', size δ_B at arrival) and drains at rate 1. With
//!
//! ```text
//! Q(θ) = G + diag(λ'(φ_b(θ) − 1) − θ),   η(θ) its Perron root,   Q h = η h, h > 0
//! ```
//!
//! h(B_t) e^{θ(A_t − t)} is a supermartingale for every θ ∈ (0, θ*], η(θ*) = 0, and optional
//! stopping gives P(W > x | B = b) ≤ (h_b / min h) e^{−θx} for the work W found (B is reversible,
//! so the past seen backwards is the same chain). With the packet's own δ and the access residual
//! ≤ r_max:
//!
//! ```text
//! ε(d) = inf_{0<θ≤θ*} e^{−θ(d − r_max)} Σ_b π_b h_b φ_b(θ) / min_b h_b
//! ```
//!
//! The chain is an approximation of the real contention (a mean-field count, exponential
//! holding times), not a theorem about the protocol; docs/model.md gives its measured margin.

use crate::error::{Error, Result};
use crate::network::cellular::{CellularParams, CellularV2V};
use crate::numerics::{bisect, illinois, log_sum_exp};
use crate::prec::{ROOT_TOL, THETA_REL_TOL};

/// ln φ above which a state's MGF is treated as infinite (e^700 is near f64's limit).
const LN_PHI_CAP: f64 = 700.0;

/// The chain of busy other stations and the per-state services of the tagged station.
#[derive(Debug, Clone)]
pub struct BusyChain {
    /// The tagged station's service in each state kept (all b = 0 … n−1, or the closed top
    /// state alone when a busy station cannot empty).
    states: Vec<CellularV2V>,
    /// Rates between consecutive states, per slot: up[i] from state i to i+1, down[i] from
    /// i+1 to i; `exit[i]` the total rate out of state i, `coupling[i] = up[i]·down[i]` (the
    /// squared off-diagonal of the symmetrised Q).
    up: Vec<f64>,
    down: Vec<f64>,
    exit: Vec<f64>,
    coupling: Vec<f64>,
    /// ln π of each state.
    ln_pi: Vec<f64>,
    /// λ' (per slot) and the longest medium slot r_max.
    lam: f64,
    r_max: f64,
    /// θ* (per slot), where η(θ*) = 0; `None` when no θ > 0 has η < 0 (unstable).
    theta_star: Option<f64>,
}

impl BusyChain {
    /// The chain of `params` (its n, λ and protocol). `theta_hint` (per slot), when given, is
    /// where the search for θ* starts (e.g. the stationary model's θ_max: θ* is usually within
    /// a few factors of 2 of it); it does not change the result.
    ///
    /// # Errors
    /// Propagates a failed per-state fixed point (never expected for valid params).
    pub fn new(params: &CellularParams, theta_hint: Option<f64>) -> Result<Self> {
        let n = params.n_vehicles;
        let lam = params.arrival_rate_per_slot();
        let all: Vec<CellularV2V> = (0..n)
            .map(|b| CellularV2V::busy_state(params, b))
            .collect::<Result<_>>()?;
        // Emptying rate and slowing factor of one busy station in each state (b ≥ 1).
        let mut death = vec![0.0; n];
        let mut kappa = vec![1.0; n];
        for b in 1..n {
            let m = all[b].service_time_mean_slots();
            let m2 = all[b].service_time_var_slots2() + m * m;
            let rho = lam * m;
            if rho < 1.0 {
                kappa[b] = (m2 / (2.0 * m * m * (1.0 - rho))).max(1.0);
                death[b] = b as f64 * (1.0 / m - lam) / kappa[b];
            }
        }
        // Busy-period rates fall with b; once a busy station cannot empty, every state above
        // drifts to the top, which is closed: it alone carries the stationary mass.
        let first = if (1..n).all(|b| death[b] > 0.0) {
            0
        } else {
            n - 1
        };
        let up: Vec<f64> = (first..n - 1)
            .map(|b| (n - 1 - b) as f64 * lam / kappa[b + 1])
            .collect();
        let down: Vec<f64> = (first + 1..n).map(|b| death[b]).collect();
        let mut ln_pi = vec![0.0];
        for i in 0..up.len() {
            ln_pi.push(ln_pi[i] + up[i].ln() - down[i].ln());
        }
        let norm = log_sum_exp(&ln_pi);
        ln_pi.iter_mut().for_each(|x| *x -= norm);
        let k = n - first;
        let exit = (0..k)
            .map(|i| up.get(i).copied().unwrap_or(0.0) + if i > 0 { down[i - 1] } else { 0.0 })
            .collect();
        let coupling = up.iter().zip(&down).map(|(u, d)| u * d).collect();
        let mut chain = BusyChain {
            states: all.into_iter().skip(first).collect(),
            up,
            down,
            exit,
            coupling,
            ln_pi,
            lam,
            r_max: params.longest_slot(),
            theta_star: None,
        };
        chain.theta_star = chain.solve_theta_star(theta_hint);
        Ok(chain)
    }

    /// θ* per slot, when the load is stable under the chain.
    pub fn theta_star(&self) -> Option<f64> {
        self.theta_star
    }

    /// ln φ_b(θ) of every state, or `None` when one exceeds [`LN_PHI_CAP`].
    fn ln_phis(&self, theta: f64) -> Option<Vec<f64>> {
        let v: Vec<f64> = self
            .states
            .iter()
            .map(|s| s.ln_service_mgf(theta))
            .collect();
        v.iter().all(|x| *x < LN_PHI_CAP).then_some(v)
    }

    /// The diagonal of Q(θ): −(rates out) + λ'(φ_b − 1) − θ.
    fn diagonal(&self, theta: f64, ln_phi: &[f64]) -> Vec<f64> {
        (0..self.states.len())
            .map(|i| -self.exit[i] + self.lam * ln_phi[i].exp_m1() - theta)
            .collect()
    }

    /// The Perron root η(θ) of Q(θ) (+∞ where an MGF overflows).
    pub fn perron_root(&self, theta: f64) -> f64 {
        match self.ln_phis(theta) {
            Some(ln_phi) => self.root_of(&self.diagonal(theta, &ln_phi)),
            None => f64::INFINITY,
        }
    }

    /// Largest eigenvalue of Q (diagonal `a`, off-diagonals up/down), from its symmetric form
    /// (off-diagonal √(up_i down_i), similar to Q by detailed balance) by Sturm bisection.
    fn root_of(&self, a: &[f64]) -> f64 {
        let c2 = &self.coupling;
        let k = a.len();
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for i in 0..k {
            let left = if i > 0 { c2[i - 1].sqrt() } else { 0.0 };
            let right = if i + 1 < k { c2[i].sqrt() } else { 0.0 };
            lo = lo.max(a[i]);
            hi = hi.max(a[i] + left + right);
        }
        // Every eigenvalue is ≤ hi (Gershgorin) and the largest is ≥ max a_i.
        let above = |x: f64| {
            // Number of eigenvalues > x: the sign changes of the LDLᵀ pivots of (S − x).
            let mut count = 0;
            let mut d = 1.0;
            for i in 0..k {
                let prev = if i > 0 { c2[i - 1] / d } else { 0.0 };
                d = a[i] - x - prev;
                if d == 0.0 {
                    d = -f64::MIN_POSITIVE;
                }
                if d > 0.0 {
                    count += 1;
                }
            }
            count
        };
        let (_, hi) = bisect(
            |x| above(x) > 0,
            lo,
            hi,
            |lo, hi| hi - lo <= ROOT_TOL * (hi.abs() + lo.abs()).max(f64::MIN_POSITIVE),
        );
        hi
    }

    /// The right Perron vector h of Q (normalised to max 1) for eigenvalue `eta`, by two steps
    /// of inverse iteration: σI − Q (σ just above η) is a nonsingular M-matrix, so the
    /// tridiagonal (Thomas) solve without pivoting is stable.
    fn perron_vector(&self, a: &[f64], eta: f64) -> Vec<f64> {
        let k = a.len();
        let sigma = eta + 1e-9 * (eta.abs() + a.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        let mut h = vec![1.0; k];
        for _ in 0..2 {
            // Row i: (σ − a_i) x_i − down_{i−1} x_{i−1} − up_i x_{i+1} = h_i.
            let mut cp = vec![0.0; k];
            let mut dp = vec![0.0; k];
            for i in 0..k {
                let lower = if i > 0 { -self.down[i - 1] } else { 0.0 };
                let upper = if i + 1 < k { -self.up[i] } else { 0.0 };
                let den = (sigma - a[i]) - if i > 0 { lower * cp[i - 1] } else { 0.0 };
                cp[i] = upper / den;
                dp[i] = (h[i] - if i > 0 { lower * dp[i - 1] } else { 0.0 }) / den;
            }
            for i in (0..k).rev() {
                h[i] = dp[i] - if i + 1 < k { cp[i] * h[i + 1] } else { 0.0 };
            }
            let top = h.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            h.iter_mut().for_each(|x| *x = x.abs() / top);
        }
        h
    }

    /// θ* per slot: the root of η(θ) on (0, ∞); η is convex with η(0) = 0, so it is the one
    /// sign change from − to +, found by [`illinois`], whose lower end keeps η(lo) < 0 (or is an
    /// exact zero): the θ* returned never exceeds the root. `None` when η ≥ 0 just above 0
    /// (the chain's load ≥ 1).
    fn solve_theta_star(&self, hint: Option<f64>) -> Option<f64> {
        let scale = 1.0 / self.states.last()?.service_time_mean_slots();
        let mut lo = scale * 1e-9;
        let mut f_lo = self.perron_root(lo);
        if f_lo >= 0.0 {
            return None;
        }
        // A bracket within a factor 2 (doubling or halving from the scale), then Illinois.
        let mut hi = hint.filter(|h| h.is_finite() && *h > lo).unwrap_or(scale);
        let mut f_hi = self.perron_root(hi);
        if f_hi < 0.0 {
            while f_hi < 0.0 {
                (lo, f_lo) = (hi, f_hi);
                hi *= 2.0;
                f_hi = self.perron_root(hi);
            }
        } else {
            loop {
                let mid = 0.5 * hi;
                let f_mid = self.perron_root(mid);
                if f_mid < 0.0 {
                    (lo, f_lo) = (mid, f_mid);
                    break;
                }
                (hi, f_hi) = (mid, f_mid);
            }
        }
        let (lo, _) = illinois(
            |t| self.perron_root(t),
            (lo, f_lo),
            (hi, f_hi),
            |lo, hi| hi - lo <= THETA_REL_TOL * hi,
        );
        Some(lo)
    }

    /// θ*, or [`Error::Unstable`].
    ///
    /// # Errors
    /// [`Error::Unstable`] when no θ > 0 has η(θ) < 0.
    pub fn stable_theta(&self) -> Result<f64> {
        self.theta_star.ok_or_else(|| {
            Error::unstable(
                f64::NAN,
                "the busy-station chain's load is at or above capacity: no θ > 0 gives a \
                 finite load-aware bound",
            )
        })
    }

    /// ln k(θ) of the bound, ε(d) = inf_θ e^{−θ d} k(θ) (d, θ in slots):
    ///
    /// ```text
    /// k(θ) = e^{θ r_max} Σ_b π_b h_b(θ) φ_b(θ) / min_b h_b(θ)
    /// ```
    ///
    /// +∞ outside (0, θ*].
    pub fn ln_kernel(&self, theta: f64) -> f64 {
        let star = match self.theta_star {
            Some(t) => t,
            None => return f64::INFINITY,
        };
        if !(theta > 0.0 && theta <= star) {
            return f64::INFINITY;
        }
        let Some(ln_phi) = self.ln_phis(theta) else {
            return f64::INFINITY;
        };
        let a = self.diagonal(theta, &ln_phi);
        let eta = self.root_of(&a);
        let h = self.perron_vector(&a, eta);
        let ln_h_min = h.iter().fold(f64::INFINITY, |m, x| m.min(*x)).ln();
        let terms: Vec<f64> = (0..h.len())
            .map(|i| self.ln_pi[i] + h[i].ln() + ln_phi[i])
            .collect();
        theta * self.r_max + log_sum_exp(&terms) - ln_h_min
    }
}
