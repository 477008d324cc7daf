//! Two candidate closures for the load-aware cellular bound's beaten points (docs/model.md,
//! "Diagnosis of the beaten points"), measured against the unsaturated simulator; neither is
//! used by the library, both are kept so that the negative results there can be reproduced.
//!
//! - **Markov-modulated (MMAP) martingale bound.** B = number of backlogged other stations is a
//!   birth–death chain (birth (n−1−b)λ', death b(μ_b − λ')⁺, μ_b = 1/E[δ] of b + 1 saturated
//!   stations); in state b the tagged packet's service is that of b + 1 saturated stations, φ_b.
//!   With Q(θ) = G + diag(λ'(φ_b(θ) − 1) − θ), η(θ) its Perron root and h its right Perron
//!   vector, h(B_t) e^{θ(A_t − t)} is a supermartingale for θ ≤ θ* (η(θ*) = 0), so
//!   ε(d) = inf_θ e^{−θ(d − r_max)} Σ_b π_b h_b φ_b(θ) / min h.
//! - **Tilted floor.** The load-aware model with ρ_o ≥ the busy fraction of the chain under the
//!   twisted law u_b² (u the Perron vector of the symmetrised Q(θ*)).
//!
//! ```text
//! cargo run --release --example cellular_markov_modulated [packets, default 2000000] [grid]
//! ```
use _core::montecarlo::cellular::simulate;
use _core::montecarlo::{compare_tail, tail_quantile};
use _core::network::cellular::{CellularParams, CellularV2V, Contention};
use _core::network::DelayModel;
use _core::Result;
use nalgebra::{DMatrix, SymmetricEigen};

struct Mmap {
    states: Vec<CellularV2V>,
    birth: Vec<f64>,
    death: Vec<f64>,
    pi: Vec<f64>,
    lam: f64,
    r: f64,
    slot: f64,
    theta_star: f64,
}

impl Mmap {
    fn new(params: &CellularParams) -> Result<Self> {
        let n = params.n_vehicles;
        let lam = params.arrival_rate_per_slot();
        let states: Vec<_> = (0..n)
            .map(|b| CellularV2V::busy_state(params, b))
            .collect::<Result<_>>()?;
        let birth: Vec<f64> = (0..n).map(|b| (n - 1 - b) as f64 * lam).collect();
        let death: Vec<f64> = (0..n)
            .map(|b| b as f64 * (1.0 / states[b].service_time_mean_slots() - lam).max(0.0))
            .collect();
        let mut w = vec![1.0f64];
        for b in 1..n {
            w.push(if death[b] > 0.0 {
                w[b - 1] * birth[b - 1] / death[b]
            } else {
                f64::INFINITY
            });
        }
        // A state the chain cannot leave downwards (μ_b ≤ λ') makes the top closed: all mass there.
        let pi: Vec<f64> = if w.iter().all(|x| x.is_finite()) {
            let s: f64 = w.iter().sum();
            w.iter().map(|x| x / s).collect()
        } else {
            (0..n).map(|b| if b == n - 1 { 1.0 } else { 0.0 }).collect()
        };
        let mut m = Mmap {
            states,
            birth,
            death,
            pi,
            lam,
            r: params.longest_slot(),
            slot: params.slot_s,
            theta_star: 0.0,
        };
        // θ*: η(θ*) = 0
        let mut hi = 1e-3;
        while m.eta(hi).0 < 0.0 {
            hi *= 2.0;
        }
        let mut lo = 0.0;
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if m.eta(mid).0 < 0.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        m.theta_star = lo;
        Ok(m)
    }
    /// Perron root and ln Σ π_b h_b φ_b(θ) − ln h_min.
    fn eta(&self, theta: f64) -> (f64, f64) {
        let n = self.states.len();
        let mut s = DMatrix::<f64>::zeros(n, n);
        let mut lnphi = vec![0.0; n];
        for b in 0..n {
            lnphi[b] = self.states[b].ln_service_mgf(theta);
            s[(b, b)] = -self.birth[b] - self.death[b] + self.lam * lnphi[b].exp_m1() - theta;
            if b + 1 < n {
                let o = (self.birth[b] * self.death[b + 1]).sqrt();
                s[(b, b + 1)] = o;
                s[(b + 1, b)] = o;
            }
        }
        let e = SymmetricEigen::new(s);
        let (k, &eta) = e
            .eigenvalues
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        let u = e.eigenvectors.column(k);
        let mut hmin = f64::INFINITY;
        let mut acc = 0.0;
        for b in 0..n {
            if self.pi[b] <= 0.0 {
                continue;
            }
            let h = u[b].abs() / self.pi[b].sqrt();
            hmin = hmin.min(h);
            acc += self.pi[b] * h * lnphi[b].exp();
        }
        (eta, acc.ln() - hmin.ln())
    }
    fn tilted_busy(&self) -> f64 {
        let n = self.states.len();
        let theta = self.theta_star;
        let mut s = DMatrix::<f64>::zeros(n, n);
        for b in 0..n {
            s[(b, b)] = -self.birth[b] - self.death[b]
                + self.lam * self.states[b].ln_service_mgf(theta).exp_m1()
                - theta;
            if b + 1 < n {
                let o = (self.birth[b] * self.death[b + 1]).sqrt();
                s[(b, b + 1)] = o;
                s[(b + 1, b)] = o;
            }
        }
        let e = SymmetricEigen::new(s);
        let (k, _) = e
            .eigenvalues
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        let u = e.eigenvectors.column(k);
        let tot: f64 = u.iter().map(|x| x * x).sum();
        u.iter()
            .enumerate()
            .map(|(b, x)| b as f64 * x * x)
            .sum::<f64>()
            / tot
            / (n - 1) as f64
    }
    fn ln_kernel(&self, theta: f64) -> f64 {
        if theta <= 0.0 || theta > self.theta_star {
            return f64::INFINITY;
        }
        self.eta(theta).1 + theta * self.r
    }
    fn golden(&self, f: impl Fn(f64) -> f64) -> f64 {
        let (mut a, mut b) = (self.theta_star * 1e-6, self.theta_star);
        let g = 0.618_033_988_749_895;
        let mut best = f(b).min(f(a));
        for _ in 0..80 {
            let c = b - g * (b - a);
            let d = a + g * (b - a);
            let (fc, fd) = (f(c), f(d));
            best = best.min(fc).min(fd);
            if fc < fd {
                b = d
            } else {
                a = c
            }
        }
        best
    }
}

impl DelayModel for Mmap {
    fn violation_probability(&self, delay_s: f64) -> Result<f64> {
        let d = delay_s / self.slot;
        Ok(self.golden(|t| -t * d + self.ln_kernel(t)).exp().min(1.0))
    }
    fn delay_scale_s(&self) -> f64 {
        self.slot / self.theta_star
    }
    fn delay_bound(&self, eps: f64) -> Result<f64> {
        Ok(self.golden(|t| (self.ln_kernel(t) - eps.ln()) / t) * self.slot)
    }
}

fn main() -> Result<()> {
    let packets: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2_000_000);
    let pts: Vec<(usize, u32)> = match std::env::args().nth(2).as_deref() {
        Some("grid") => [2usize, 3, 4, 6, 10, 15, 20, 30, 50]
            .iter()
            .flat_map(|&n| (0..10).map(move |i| (n, i)))
            .collect(),
        _ => vec![
            (15, 4),
            (15, 5),
            (15, 8),
            (30, 7),
            (30, 8),
            (2, 3),
            (2, 9),
            (6, 9),
            (10, 5),
            (50, 0),
            (50, 9),
            (4, 1),
            (20, 6),
            (10, 8),
            (3, 9),
        ],
    };
    println!("| n | ρ | ρ_o | tilted ρ_o | θ*/θ_max | 1e-2 | 1e-3 | 1e-4 | min ε(d)/P̂ |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut unsound = 0;
    let mut ratios: [Vec<f64>; 3] = Default::default();
    for (n, i) in pts {
        let rho = 0.05 + 0.1 * f64::from(i);
        let la = CellularV2V::new(CellularParams {
            n_vehicles: n,
            contention: Contention::LoadAware,
            ..CellularParams::default()
        })?
        .with_utilisation(rho)?;
        let p = la.params().clone();
        let mmap = Mmap::new(&p)?;
        let floor = mmap.tilted_busy();
        let tilted = CellularV2V::new_with_busy_floor(p.clone(), floor)?;
        let sample = simulate(&p, packets, 1000 + n as u64 * 17 + u64::from(i), false)?;
        let mut cells = Vec::new();
        for (k, eps) in [1e-2, 1e-3, 1e-4].into_iter().enumerate() {
            match tail_quantile(&sample.delays_s, eps) {
                Some(q) => {
                    let r = mmap.delay_bound(eps)? / q;
                    ratios[k].push(r);
                    cells.push(format!(
                        "{:.2}/{r:.2}/{:.2}",
                        la.delay_bound(eps)? / q,
                        tilted.delay_bound(eps)? / q
                    ))
                }
                None => cells.push("-".into()),
            }
        }
        let worst = |m: &dyn DelayModel| -> Result<f64> {
            Ok(compare_tail(m, &sample.delays_s, 200)?
                .iter()
                .filter(|t| t.bound < 1.0)
                .map(|t| t.bound / t.empirical)
                .fold(f64::INFINITY, f64::min))
        };
        let (w_la, w_mm, w_t) = (worst(&la)?, worst(&mmap)?, worst(&tilted)?);
        if w_mm < 1.0 {
            unsound += 1;
        }
        println!(
            "| {n} | {rho:.2} | {:.3} | {floor:.3} | {:.3} | {} | {w_la:.2}/{w_mm:.2}/{w_t:.2} |",
            la.others_busy_probability(),
            mmap.theta_star / la.theta_max()?,
            cells.join(" | ")
        );
    }
    for (k, r) in ratios.iter_mut().enumerate() {
        r.sort_by(f64::total_cmp);
        if !r.is_empty() {
            println!(
                "MMAP at eps 1e-{}: median {:.2} worst {:.2}",
                k + 2,
                r[r.len() / 2],
                r[r.len() - 1]
            );
        }
    }
    println!("points where the simulation beats the MMAP bound: {unsound}");
    Ok(())
}
