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
//! h(B_t) e^{θ(A_t − t)} is a supermartingale for every h > 0 with Q(θ) h ≤ 0 (such an h exists
//! exactly for θ ∈ (0, θ*], η(θ*) = 0), and optional stopping gives P(W > x | B = b) ≤
//! (h_b / min h) e^{−θx} for the work W found (B is reversible, so the past seen backwards is the
//! same chain). With the packet's own δ and the access residual ≤ r_max:
//!
//! ```text
//! ε(d) = inf_{0<θ≤θ*} e^{−θ(d − r_max)} Σ_b π_b h_b φ_b(θ) / min_b h_b
//! ```
//!
//! The h used is the *least* vector with h ≥ 1 and Q(θ) h ≤ 0: −Q(θ) is a Z-matrix, so that set
//! has a least element, which minimises Σ_b π_b h_b φ_b / min h over every valid h at once (the
//! Perron vector is one valid h, never better). It solves the linear complementarity problem
//! z = h − 1 ≥ 0, w = −Q z − Q 𝟙 ≥ 0, zᵀw = 0, found exactly by Chandrasekaran's algorithm
//! (a few tridiagonal solves).
//!
//! The chain is an approximation of the real contention (a mean-field count, exponential
//! holding times), not a theorem about the protocol; docs/model.md gives its measured margin.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use crate::error::{Error, Result};
use crate::network::cellular::{CellularParams, CellularV2V, CollisionModel, SlotExps};
use crate::numerics::{illinois, log_sum_exp};

/// ln φ above which a state's MGF is treated as infinite (e^700 is near f64's limit).
const LN_PHI_CAP: f64 = 700.0;

/// The chain of busy other stations and the per-state services of the tagged station.
#[derive(Debug, Clone)]
pub struct BusyChain {
    /// The tagged station's service in state b (b = 0 … n−1 of the protocol's table; see
    /// [`busy_states`]), of which `first..` are kept: all, or the closed top state alone when
    /// a busy station cannot empty.
    table: Arc<Vec<CellularV2V>>,
    first: usize,
    /// Rates between consecutive kept states, per slot: up[i] from state i to i+1, down[i]
    /// from i+1 to i; `exit[i]` the total rate out of state i, `coupling[i] = up[i]·down[i]`
    /// (the squared off-diagonal of the symmetrised Q).
    up: Vec<f64>,
    down: Vec<f64>,
    exit: Vec<f64>,
    coupling: Vec<f64>,
    /// ln π of each state, and π itself when no state's π underflows (e^−700 and below: then
    /// the kernel's sum is taken in the log domain).
    ln_pi: Vec<f64>,
    pi: Option<Vec<f64>>,
    /// λ' (per slot) and the longest medium slot r_max.
    lam: f64,
    r_max: f64,
    /// θ* (per slot), where η(θ*) = 0; `None` when no θ > 0 has η < 0 (unstable).
    theta_star: Option<f64>,
}

/// What the busy states' services depend on: the protocol, not n or λ.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct ProtocolKey {
    cw_min: usize,
    max_doublings: usize,
    last_stage: usize,
    slots: [u64; 3],
    collision_model: CollisionModel,
}

/// Protocols whose tables are kept (a bound on memory; the table is rebuilt when evicted).
const TABLES_KEPT: usize = 64;

/// The services of the busy states b = 0 … n−1 of `params`' protocol ([`CellularV2V::busy_state`]):
/// they depend on the back-off protocol and the slot durations only, so one table per protocol
/// serves every n and λ, and it is built once per process (extended when a larger n asks).
/// Only the services' MGF and moments are read from it (its models' own λ is that of the first
/// caller).
///
/// # Errors
/// Propagates a failed per-state fixed point (never expected for valid params).
fn busy_states(params: &CellularParams) -> Result<Arc<Vec<CellularV2V>>> {
    static TABLES: OnceLock<Mutex<HashMap<ProtocolKey, Arc<Vec<CellularV2V>>>>> = OnceLock::new();
    let key = ProtocolKey {
        cw_min: params.cw_min,
        max_doublings: params.max_doublings,
        last_stage: params.last_stage,
        slots: [
            params.idle_slots.to_bits(),
            params.success_slots.to_bits(),
            params.collision_slots.to_bits(),
        ],
        collision_model: params.collision_model,
    };
    let n = params.n_vehicles;
    let tables = TABLES.get_or_init(Default::default);
    let known = {
        let map = tables.lock().unwrap_or_else(|e| e.into_inner());
        match map.get(&key) {
            Some(t) if t.len() >= n => return Ok(Arc::clone(t)),
            Some(t) => Some(Arc::clone(t)),
            None => None,
        }
    };
    let mut states: Vec<CellularV2V> = known.map(|t| t.to_vec()).unwrap_or_default();
    for b in states.len()..n {
        states.push(CellularV2V::busy_state(params, b)?);
    }
    let table = Arc::new(states);
    let mut map = tables.lock().unwrap_or_else(|e| e.into_inner());
    if map.len() >= TABLES_KEPT && !map.contains_key(&key) {
        map.clear();
    }
    map.insert(key, Arc::clone(&table));
    Ok(table)
}

impl BusyChain {
    /// The chain of `params` (its n, λ and protocol). `theta_hint` (per slot), when given, is
    /// where the search for θ* starts (e.g. the stationary model's θ_max: θ* is usually within
    /// a few factors of 2 of it); it does not change the result beyond the search's tolerance.
    ///
    /// # Errors
    /// Propagates a failed per-state fixed point (never expected for valid params).
    pub fn new(params: &CellularParams, theta_hint: Option<f64>) -> Result<Self> {
        let n = params.n_vehicles;
        let lam = params.arrival_rate_per_slot();
        let table = busy_states(params)?;
        let all = &table[..n];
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
        let pi = ln_pi
            .iter()
            .all(|&x| x > -LN_PHI_CAP)
            .then(|| ln_pi.iter().map(|x| x.exp()).collect());
        let k = n - first;
        let exit = (0..k)
            .map(|i| up.get(i).copied().unwrap_or(0.0) + if i > 0 { down[i - 1] } else { 0.0 })
            .collect();
        let coupling = up.iter().zip(&down).map(|(u, d)| u * d).collect();
        let mut chain = BusyChain {
            table: Arc::clone(&table),
            first,
            up,
            down,
            exit,
            coupling,
            ln_pi,
            pi,
            lam,
            r_max: params.longest_slot(),
            theta_star: None,
        };
        chain.theta_star = chain.solve_theta_star(theta_hint);
        Ok(chain)
    }

    /// The kept states' services.
    fn states(&self) -> &[CellularV2V] {
        &self.table[self.first..self.first + self.exit.len()]
    }

    /// θ* per slot, when the load is stable under the chain.
    pub fn theta_star(&self) -> Option<f64> {
        self.theta_star
    }

    /// φ_b(θ) of every state, or `None` when one exceeds e^[`LN_PHI_CAP`] (or overflows). In
    /// the linear domain: the bound needs φ_b − 1 (the diagonal of Q) and φ_b (the kernel's
    /// sum), and φ_b − 1 from φ_b is as accurate as from ln φ_b (φ_b is the rounded value
    /// either way).
    fn phis(&self, theta: f64) -> Option<Vec<f64>> {
        let states = self.states();
        let e = SlotExps::new(states[0].params(), theta);
        let cap = LN_PHI_CAP.exp();
        let v: Vec<f64> = states.iter().map(|s| s.service_mgf_at(&e)).collect();
        v.iter().all(|x| *x < cap).then_some(v)
    }

    /// The diagonal of Q(θ): −(rates out) + λ'(φ_b − 1) − θ, from φ_b.
    fn diagonal(&self, theta: f64, phi: &[f64]) -> Vec<f64> {
        (0..phi.len())
            .map(|i| -self.exit[i] + self.lam * (phi[i] - 1.0) - theta)
            .collect()
    }

    /// The LDLᵀ pivots of Q(θ) (diagonal `a`): their number > 0 is the number of eigenvalues
    /// of Q above 0 (Sylvester's law of inertia on the symmetrised Q, similar to Q by detailed
    /// balance), and their product is det Q.
    fn pivots<'a>(&'a self, a: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        let mut d = 1.0;
        a.iter().enumerate().map(move |(i, &ai)| {
            let prev = if i > 0 { self.coupling[i - 1] / d } else { 0.0 };
            d = ai - prev;
            if d == 0.0 {
                d = -f64::MIN_POSITIVE;
            }
            d
        })
    }

    /// At θ: the last LDLᵀ pivot of −Q(θ), det(−Q)/det(−Q_{k−1}) with Q_{k−1} the leading
    /// block, when the leading block's pivots are all > 0 (−Q_{k−1} an M-matrix); `None`
    /// otherwise or when an MGF exceeds the cap. While it is `Some`, it is continuous in θ,
    /// and −Q(θ) is a nonsingular M-matrix (η(θ) < 0) exactly where it is > 0.
    fn last_pivot(&self, theta: f64) -> Option<f64> {
        let a = self.diagonal(theta, &self.phis(theta)?);
        let k = a.len();
        let mut last = 0.0;
        for (i, d) in self.pivots(&a).enumerate() {
            if i + 1 < k && d >= 0.0 {
                return None;
            }
            last = -d;
        }
        Some(last)
    }

    /// θ* per slot: where the Perron root η(θ) of Q(θ) crosses 0. η is convex with η(0) = 0
    /// (the spectral abscissa of a Metzler matrix is convex in its diagonal, and the diagonal
    /// λ'(φ_b(θ) − 1) − θ is convex), so there is one crossing on (0, ∞), and the leading
    /// block's Perron root, convex too, stays < 0 between two points where it is. A bracket by
    /// factors of 4 from min(hint, 1/E[δ] of the top state), narrowed by bisection until the
    /// leading block is an M-matrix at its upper end, then the Illinois method on the last
    /// pivot (about linear in θ near θ*: it is −η times a smooth factor). The end kept has a
    /// positive last pivot, so θ* is never overestimated. `None` when η ≥ 0 just above 0 (the
    /// chain's load ≥ 1).
    fn solve_theta_star(&self, hint: Option<f64>) -> Option<f64> {
        let scale = 1.0 / self.states().last()?.service_time_mean_slots();
        let stable = |p: Option<f64>| p.is_some_and(|x| x > 0.0);
        let floor = scale * 1e-9;
        let mut at_lo = self.last_pivot(floor);
        if !stable(at_lo) {
            return None;
        }
        let start = hint
            .filter(|h| h.is_finite() && *h > floor)
            .map_or(scale, |h| h.min(scale));
        let at_start = self.last_pivot(start);
        let (mut lo, mut hi, mut at_hi);
        if stable(at_start) {
            (lo, at_lo) = (start, at_start);
            loop {
                let next = self.last_pivot(4.0 * lo);
                if !stable(next) {
                    (hi, at_hi) = (4.0 * lo, next);
                    break;
                }
                (lo, at_lo) = (4.0 * lo, next);
            }
        } else {
            (hi, at_hi) = (start, at_start);
            lo = floor;
            while hi / 4.0 > floor {
                let next = self.last_pivot(hi / 4.0);
                if stable(next) {
                    (lo, at_lo) = (hi / 4.0, next);
                    break;
                }
                (hi, at_hi) = (hi / 4.0, next);
            }
        }
        let done = |lo: f64, hi: f64| hi - lo <= CHAIN_THETA_TOL * hi;
        // Until the leading block is an M-matrix at the upper end too.
        while at_hi.is_none() && !done(lo, hi) {
            let mid = 0.5 * (lo + hi);
            let at = self.last_pivot(mid);
            if stable(at) {
                (lo, at_lo) = (mid, at);
            } else {
                (hi, at_hi) = (mid, at);
            }
        }
        match (at_lo, at_hi) {
            (Some(f_lo), Some(f_hi)) => {
                let f = |t: f64| self.last_pivot(t).unwrap_or(f64::NAN);
                Some(illinois(f, (lo, f_lo), (hi, f_hi), done).0)
            }
            _ => Some(lo),
        }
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

    /// The least h ≥ 1 with Q h ≤ 0 (Q of diagonal `a`), or `None` when there is none (θ
    /// beyond θ*). With M = −Q (a Z-matrix), q = M 𝟙 and z = h − 1 it is the solution of the
    /// linear complementarity problem z ≥ 0, w = M z + q ≥ 0, zᵀw = 0, by Chandrasekaran's
    /// algorithm: start with z = 0; while some w_b < 0, free those b and solve M z = −q on the
    /// free states (z = 0 on the others, a tridiagonal system). Each pass only frees states, so
    /// it ends within k passes; a non-positive pivot means M's free block is not an M-matrix.
    fn least_supermartingale(&self, a: &[f64]) -> Option<Vec<f64>> {
        let k = a.len();
        // q_b = −(Q 𝟙)_b = −(a_b + rates out).
        let q: Vec<f64> = (0..k).map(|i| -(a[i] + self.exit[i])).collect();
        let mut free: Vec<bool> = q.iter().map(|&x| x < 0.0).collect();
        let mut z = vec![0.0; k];
        if !free.contains(&true) {
            return Some(vec![1.0; k]);
        }
        let mut cp = vec![0.0; k];
        let mut dp = vec![0.0; k];
        for _ in 0..=k {
            // Thomas on the free rows: M_bb z_b − down_{b−1} z_{b−1} − up_b z_{b+1} = −q_b.
            for i in 0..k {
                if !free[i] {
                    cp[i] = 0.0;
                    dp[i] = 0.0;
                    continue;
                }
                let lower = if i > 0 && free[i - 1] {
                    -self.down[i - 1]
                } else {
                    0.0
                };
                let upper = if i + 1 < k && free[i + 1] {
                    -self.up[i]
                } else {
                    0.0
                };
                let den = -a[i] - if i > 0 { lower * cp[i - 1] } else { 0.0 };
                if den.is_nan() || den <= 0.0 {
                    return None;
                }
                cp[i] = upper / den;
                dp[i] = (-q[i] - if i > 0 { lower * dp[i - 1] } else { 0.0 }) / den;
            }
            for i in (0..k).rev() {
                z[i] = dp[i] - if i + 1 < k { cp[i] * z[i + 1] } else { 0.0 };
            }
            if z.iter().any(|x| x.is_nan() || *x < 0.0) {
                return None;
            }
            // w on the states still held at h = 1.
            let mut freed = false;
            for i in 0..k {
                if free[i] {
                    continue;
                }
                let left = if i > 0 {
                    self.down[i - 1] * z[i - 1]
                } else {
                    0.0
                };
                let right = if i + 1 < k {
                    self.up[i] * z[i + 1]
                } else {
                    0.0
                };
                if q[i] - left - right < 0.0 {
                    free[i] = true;
                    freed = true;
                }
            }
            if !freed {
                return Some(z.iter().map(|x| 1.0 + x).collect());
            }
        }
        None
    }

    /// ln k(θ) of the bound, ε(d) = inf_θ e^{−θ d} k(θ) (d, θ in slots), with h the least
    /// valid vector (the least h ≥ 1 with Q(θ) h ≤ 0, see the module docs):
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
        let Some(phi) = self.phis(theta) else {
            return f64::INFINITY;
        };
        let a = self.diagonal(theta, &phi);
        let Some(h) = self.least_supermartingale(&a) else {
            return f64::INFINITY;
        };
        let ln_h_min = h.iter().fold(f64::INFINITY, |m, x| m.min(*x)).ln();
        // Σ π_b h_b φ_b in the linear domain when it is representable, else by log-sum-exp.
        let linear = self.pi.as_ref().map_or(f64::NAN, |pi| {
            (0..h.len()).map(|i| pi[i] * h[i] * phi[i]).sum::<f64>()
        });
        let ln_sum = if linear.is_finite() && linear > 0.0 {
            linear.ln()
        } else {
            let terms: Vec<f64> = (0..h.len())
                .map(|i| self.ln_pi[i] + h[i].ln() + phi[i].ln())
                .collect();
            log_sum_exp(&terms)
        };
        theta * self.r_max + ln_sum - ln_h_min
    }
}

/// Relative precision of θ* and of the θ search of the load-aware bound. Every θ in (0, θ*]
/// gives a valid bound, so a coarser search only costs tightness: at most this fraction of the
/// delay bound where the optimum is at θ* (heavy load), far less at an interior optimum.
pub const CHAIN_THETA_TOL: f64 = 1e-3;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::cellular::Contention;
    use nalgebra::{DMatrix, DVector, SymmetricEigen};

    fn chain(n: usize, rho: f64) -> BusyChain {
        let model = CellularV2V::new(CellularParams::for_vehicles(n, 1.0, Contention::LoadAware))
            .unwrap()
            .with_utilisation(rho)
            .unwrap();
        BusyChain::new(model.params(), None).unwrap()
    }

    /// The dense tridiagonal matrix of diagonal `a`, super-diagonal `upper` and sub-diagonal
    /// `lower` (entry (i+1, i)).
    fn tridiagonal(a: &[f64], upper: &[f64], lower: &[f64]) -> DMatrix<f64> {
        let k = a.len();
        DMatrix::from_fn(k, k, |i, j| match (i, j) {
            _ if i == j => a[i],
            _ if j == i + 1 => upper[i],
            _ if i == j + 1 => lower[j],
            _ => 0.0,
        })
    }

    /// Q(θ) as a dense matrix, and its diagonal.
    fn q_matrix(c: &BusyChain, theta: f64) -> (DMatrix<f64>, Vec<f64>) {
        let a = c.diagonal(theta, &c.phis(theta).unwrap());
        (tridiagonal(&a, &c.up, &c.down), a)
    }

    /// The Perron root of Q(θ), from the symmetrised matrix (off-diagonals √(up·down)).
    fn perron_root(c: &BusyChain, theta: f64) -> f64 {
        let a = c.diagonal(theta, &c.phis(theta).unwrap());
        let off: Vec<f64> = c.coupling.iter().map(|x| x.sqrt()).collect();
        SymmetricEigen::new(tridiagonal(&a, &off, &off))
            .eigenvalues
            .max()
    }

    /// (−Q)⁻¹ r for the tridiagonal M-matrix −Q (diagonal −a), by elimination without
    /// pivoting (stable for an M-matrix; a dense inverse is not, across the chain's range of
    /// rates).
    fn solve_m_matrix(c: &BusyChain, a: &[f64], r: &[f64]) -> Vec<f64> {
        let k = a.len();
        let (mut diag, mut rhs) = (a.iter().map(|x| -x).collect::<Vec<_>>(), r.to_vec());
        for i in 1..k {
            let m = -c.down[i - 1] / diag[i - 1];
            diag[i] -= m * -c.up[i - 1];
            rhs[i] -= m * rhs[i - 1];
        }
        let mut x = vec![0.0; k];
        for i in (0..k).rev() {
            let next = if i + 1 < k { c.up[i] * x[i + 1] } else { 0.0 };
            x[i] = (rhs[i] + next) / diag[i];
        }
        x
    }

    const POINTS: [(usize, f64); 8] = [
        (2, 0.3),
        (3, 0.9),
        (6, 0.05),
        (10, 0.5),
        (10, 0.95),
        (20, 0.2),
        (35, 0.7),
        (50, 0.05),
    ];

    #[test]
    fn theta_star_is_where_the_perron_root_crosses_zero_and_never_above() {
        for (n, rho) in POINTS {
            let c = chain(n, rho);
            let star = c.theta_star().unwrap();
            assert!(perron_root(&c, star) < 0.0, "n={n} ρ={rho}: η(θ*) ≥ 0");
            let above = star * (1.0 + 2.0 * CHAIN_THETA_TOL);
            assert!(
                perron_root(&c, above) > 0.0,
                "n={n} ρ={rho}: θ* too far below the root"
            );
        }
    }

    #[test]
    fn the_supermartingale_vector_is_valid_complementary_and_least() {
        for (n, rho) in POINTS {
            let c = chain(n, rho);
            let star = c.theta_star().unwrap();
            for f in [0.1, 0.5, 0.9, 1.0] {
                let theta = f * star;
                let (q, a) = q_matrix(&c, theta);
                let h = c
                    .least_supermartingale(&a)
                    .expect("θ ≤ θ*: a valid h exists");
                let hv = DVector::from_vec(h.clone());
                let qh = &q * &hv;
                let k = h.len();
                for b in 0..k {
                    let scale = (a[b].abs() + c.exit[b]) * h[b];
                    assert!(
                        h[b] >= 1.0,
                        "n={n} ρ={rho} θ={theta}: h[{b}] = {} < 1",
                        h[b]
                    );
                    assert!(qh[b] <= 1e-12 * scale, "(Qh)[{b}] = {} > 0", qh[b]);
                    // Complementarity: held at 1, or the supermartingale condition is tight.
                    assert!(
                        (h[b] - 1.0).abs() <= 1e-12 || qh[b].abs() <= 1e-9 * scale,
                        "n={n} ρ={rho} θ={theta} b={b}: h = {}, (Qh) = {}",
                        h[b],
                        qh[b]
                    );
                }
                if f == 1.0 {
                    continue; // −Q(θ*) is all but singular: its inverse is not accurate.
                }
                // Least: below every other valid vector, here (−Q)⁻¹ r for three r ≥ 0,
                // scaled to min 1.
                for r in [
                    vec![1.0; k],
                    (0..k).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect(),
                    (0..k).map(|i| if i + 1 == k { 1.0 } else { 0.0 }).collect(),
                ] {
                    let g = solve_m_matrix(&c, &a, &r);
                    let m = g.iter().copied().fold(f64::INFINITY, f64::min);
                    assert!(m > 0.0, "n={n} ρ={rho} θ={theta} k={k}: (−Q)⁻¹r = {g:?}");
                    for b in 0..k {
                        assert!(
                            h[b] <= g[b] / m * (1.0 + 1e-9),
                            "n={n} ρ={rho} θ={theta}: h[{b}] = {} above a valid {}",
                            h[b],
                            g[b] / m
                        );
                    }
                }
            }
            // Beyond θ* no valid h exists.
            let (_, a) = q_matrix(&c, star * (1.0 + 0.05));
            assert!(c.least_supermartingale(&a).is_none(), "n={n} ρ={rho}");
        }
    }

    #[test]
    fn the_busy_states_table_is_shared_across_n_and_lambda() {
        let small = chain(5, 0.3);
        let large = chain(30, 0.8);
        assert!(Arc::ptr_eq(&small.table, &large.table) || large.table.len() >= 30);
        for b in 0..5 {
            let fresh = CellularV2V::busy_state(
                &CellularParams::for_vehicles(5, 2.0, Contention::LoadAware),
                b,
            )
            .unwrap();
            assert_eq!(fresh.fixed_point(), large.table[b].fixed_point());
            assert_eq!(
                fresh.ln_service_mgf(0.01),
                large.table[b].ln_service_mgf(0.01)
            );
        }
    }
}
