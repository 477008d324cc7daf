//! The hybrid network (DESIGN §4): each vehicle has a cellular V2V link and an mmWave chain.
//!
//! Both component models are given at the vehicle's total arrival rate λ; the hybrid applies the
//! split itself.
//!
//! * [`Combine::Split`]: each packet takes one link, mmWave with probability φ (independent
//!   thinning keeps both sub-flows Poisson):
//!
//!   ```text
//!   ε(d) = (1−φ) ε_cell(d; (1−φ)λ) + φ ε_mm(d; φλ)
//!   ```
//!
//! * [`Combine::Parallel`]: one queue per hop served by both links at once. Time runs in the
//!   mmWave slot T = slot_mm (the finer grid, so the bound keeps the mmWave resolution). Per
//!   step a hop offers one mmWave capacity and the cellular link's r_c Bernoulli trials, each
//!   delivering one packet of b bits with probability p: with the fixed point's per-cellular-slot
//!   success probability p_succ, r_c = 1 and p = p_succ·T/slot_cell when the cellular slot is
//!   the longer (its success rate per second spread evenly over the mmWave slots), else
//!   r_c = T/slot_cell (an integer) and p = p_succ. For independent links the service transform
//!   is the product,
//!
//!   ```text
//!   q̂_k(θ) = q̂_mm,k(θ) · (1 − p + p e^{−θb})^{r_c}
//!   ```
//!
//!   and the bound is the tandem of DESIGN §3 with these factors (the whole flow λ, no split).
//!
//! The paper's printed hybrid bound (an integral over x of a bound in x) is independent of x and
//! mixes cellular time with mmWave bits (errata 10); it is not implemented.

use crate::error::{check, Error, Result};
use crate::network::cellular::CellularV2V;
use crate::network::kernel::{self, stable_theta_limit, DelayModel, TandemKernel};
use crate::network::mmwave::{ChainKernel, HopCombination};
use crate::network::MmWaveChain;

/// How the two links serve the vehicle's traffic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Combine {
    /// Each packet on one link (share φ on mmWave).
    Split,
    /// One queue served by both links in parallel.
    Parallel,
}

/// The parallel combination: a tandem whose hops are served by mmWave and cellular together.
#[derive(Debug, Clone)]
pub struct ParallelChain {
    mmwave: MmWaveChain,
    /// Seconds per common step (the mmWave slot).
    step_s: f64,
    /// Cellular Bernoulli trials per step and their success probability.
    cell_per_step: u32,
    p_trial: f64,
    kernel: TandemKernel,
    theta_max: f64,
    utilisation: f64,
}

/// Ratio `long/short` of two slot lengths as an integer, if it is one (to 1e-6).
fn slot_ratio(long: f64, short: f64) -> Option<u32> {
    let r = long / short;
    let n = r.round();
    ((r - n).abs() <= 1e-6 * n && (1.0..=1e6).contains(&n)).then_some(n as u32)
}

impl ParallelChain {
    /// # Errors
    /// [`Error::InvalidParameter`] when the cellular slot is shorter than the mmWave slot but
    /// does not divide it; [`Error::Unstable`] when a hop's load reaches its mean capacity.
    pub fn new(cellular: &CellularV2V, mmwave: &MmWaveChain) -> Result<Self> {
        let (sc, sm) = (cellular.params().slot_s, mmwave.params().slot_s);
        let step_s = sm;
        let p_success = cellular.slot_success_probability();
        check::in_closed("slot_success_probability", p_success, 0.0, 1.0)?;
        let (cell_per_step, p_trial) = if sc >= sm {
            (1, p_success * sm / sc)
        } else {
            match slot_ratio(sm, sc) {
                Some(r) => (r, p_success),
                None => {
                    return Err(Error::invalid(
                        "slot_s",
                        format!("cellular {sc} s, mmWave {sm} s"),
                        "a cellular slot at least the mmWave slot, or one that divides it \
                         (combine=\"parallel\" runs both on the mmWave slot)",
                    ))
                }
            }
        };
        let kernel = match (mmwave.params().kernel, mmwave.combination()) {
            (ChainKernel::Yang, _) => TandemKernel::WorstHopYang,
            (ChainKernel::Exact, HopCombination::WorstHop) => TandemKernel::WorstHopExact,
            (ChainKernel::Exact, HopCombination::Product) => TandemKernel::Product,
        };
        let mut chain = ParallelChain {
            mmwave: mmwave.clone(),
            step_s,
            cell_per_step,
            p_trial,
            kernel,
            theta_max: f64::NAN,
            utilisation: f64::NAN,
        };
        let b = mmwave.params().packet_bits;
        let lam = chain.arrivals_per_step();
        let mut util: f64 = 0.0;
        for h in mmwave.hops() {
            let cap =
                mmwave.capacity_law(h.relay).mean_bits() + f64::from(cell_per_step) * p_trial * b;
            util = util.max(lam * (1 + h.cross_flows) as f64 * b / cap);
        }
        chain.utilisation = util;
        if util >= 1.0 {
            return Err(Error::unstable(
                util,
                format!("parallel hybrid hop utilisation {util:.4} >= 1"),
            ));
        }
        chain.theta_max = stable_theta_limit(
            |t| chain.factors(t).0.iter().all(|&v| v < 0.0),
            1.0 / b,
            600.0 / b,
        )?;
        Ok(chain)
    }

    /// Tagged packets per common step.
    pub fn arrivals_per_step(&self) -> f64 {
        self.mmwave.params().arrival_rate * self.step_s
    }

    /// Seconds per common step.
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// The cellular service per step: (Bernoulli trials, success probability of each).
    pub fn cellular_trials(&self) -> (u32, f64) {
        (self.cell_per_step, self.p_trial)
    }

    /// The mmWave chain (at the full arrival rate).
    pub fn mmwave(&self) -> &MmWaveChain {
        &self.mmwave
    }

    /// The largest hop utilisation.
    pub fn utilisation(&self) -> f64 {
        self.utilisation
    }

    /// ln of the combined per-step service transform of a relay hop (`relay`) or the tail's hop.
    pub fn ln_qhat(&self, theta: f64, relay: bool) -> f64 {
        let b = self.mmwave.params().packet_bits;
        let cell = (self.p_trial * (-theta * b).exp_m1()).ln_1p();
        self.mmwave.capacity_law(relay).ln_qhat(theta) + f64::from(self.cell_per_step) * cell
    }

    fn factors(&self, theta: f64) -> (Vec<f64>, f64) {
        let b = self.mmwave.params().packet_bits;
        let tr = self.arrivals_per_step() * (theta * b).exp_m1();
        let lq = [self.ln_qhat(theta, true), self.ln_qhat(theta, false)];
        let lx = self
            .mmwave
            .hops()
            .iter()
            .map(|h| tr * (1 + h.cross_flows) as f64 + lq[usize::from(!h.relay)])
            .collect();
        (lx, tr)
    }

    /// ε(w) for a delay of `w` whole steps.
    pub fn violation_probability_steps(&self, w: u64) -> f64 {
        kernel::tandem_violation(self.kernel, |t| self.factors(t), self.theta_max, w)
    }
}

impl DelayModel for ParallelChain {
    fn violation_probability(&self, delay_s: f64) -> Result<f64> {
        kernel::check_delay(delay_s)?;
        let w = (delay_s / self.step_s * (1.0 + 1e-9)).floor().min(1e12);
        Ok(self.violation_probability_steps(w as u64))
    }

    fn delay_scale_s(&self) -> f64 {
        (self.mmwave.hops().len() as f64 / (1.0 - self.utilisation)) * self.step_s
    }

    fn resolution_s(&self) -> Option<f64> {
        Some(self.step_s)
    }

    fn delay_bound(&self, epsilon: f64) -> Result<f64> {
        let w = kernel::tandem_delay_bound_steps(
            self.kernel,
            |t| self.factors(t),
            self.theta_max,
            epsilon,
        )?;
        Ok(w as f64 * self.step_s)
    }
}

/// The split combination: the two links at their shares of the traffic.
#[derive(Debug, Clone)]
pub struct SplitNetwork {
    share: f64,
    /// The cellular link at (1−φ)λ; `None` when φ = 1.
    cellular: Option<CellularV2V>,
    /// The mmWave chain at φλ; `None` when φ = 0.
    mmwave: Option<MmWaveChain>,
    /// (d_f, ε_mm(d_f)): a delay where the mmWave bound is already negligible, and its value.
    mm_floor: (f64, f64),
}

/// Violation probability at which the split precomputes the mmWave floor.
const MM_FLOOR_EPSILON: f64 = 1e-15;

impl SplitNetwork {
    /// The cellular component at its share, if any.
    pub fn cellular(&self) -> Option<&CellularV2V> {
        self.cellular.as_ref()
    }

    /// The mmWave component at its share, if any.
    pub fn mmwave(&self) -> Option<&MmWaveChain> {
        self.mmwave.as_ref()
    }

    /// The mmWave share φ.
    pub fn share(&self) -> f64 {
        self.share
    }
}

impl DelayModel for SplitNetwork {
    /// The mixture. Beyond `floor_s`, ε_mm(d) ≤ ε_mm(floor_s) (the bound is non-increasing),
    /// and that constant replaces the exact value whenever it is below 10⁻⁶ of the cellular
    /// term: the result stays an upper bound, within a relative 10⁻⁶ of the exact mixture, and
    /// the product-series scan over thousands of mmWave slots is skipped at cellular delays.
    fn violation_probability(&self, delay_s: f64) -> Result<f64> {
        kernel::check_delay(delay_s)?;
        let cell = match &self.cellular {
            Some(c) => (1.0 - self.share) * c.violation_probability(delay_s)?,
            None => 0.0,
        };
        let mm = match &self.mmwave {
            Some(m) => {
                let cheap = self.share * self.mm_floor.1;
                if delay_s >= self.mm_floor.0 && cheap <= 1e-6 * cell {
                    cheap
                } else {
                    self.share * m.violation_probability(delay_s)?
                }
            }
            None => 0.0,
        };
        Ok((cell + mm).min(1.0))
    }

    fn delay_scale_s(&self) -> f64 {
        let c = self.cellular.as_ref().map_or(0.0, |c| c.delay_scale_s());
        let m = self.mmwave.as_ref().map_or(0.0, |m| m.delay_scale_s());
        c.max(m)
    }

    /// Where the mmWave term is at its negligible floor (see `violation_probability`), the
    /// mixture is (1−φ)ε_cell(d) + φ ε_mm(d_f), and its inverse is the cellular closed-form
    /// inverse at (ε − φ ε_mm(d_f))/(1−φ). That candidate is returned when it lies in the floor
    /// region and the mixture there is verified ≤ ε; otherwise the generic inversion runs. The
    /// target is lowered by a relative 1e-5 to absorb the cellular inversion's tolerance, so the
    /// delay can exceed the exact inverse by the amount ε changes over 1e-5 of itself.
    fn delay_bound(&self, epsilon: f64) -> Result<f64> {
        check::open_probability("epsilon", epsilon)?;
        // φ = 0 or 1: the one link used, with its own (exact, slotted) inversion.
        match (&self.cellular, &self.mmwave) {
            (Some(c), None) => return c.delay_bound(epsilon),
            (None, Some(m)) => return m.delay_bound(epsilon),
            _ => {}
        }
        if let (Some(c), Some(_)) = (&self.cellular, &self.mmwave) {
            let floor_term = self.share * self.mm_floor.1;
            // The cellular closed-form inverse meets its target to about 1e-6 relative; aim
            // 1e-5 lower so the verification below passes (d moves by far less than a slot).
            let target = (epsilon - floor_term) / (1.0 - self.share) * (1.0 - 1e-5);
            if target > 0.0 && target < 1.0 {
                let d = c.delay_bound(target)?;
                if d >= self.mm_floor.0 {
                    let cell = (1.0 - self.share) * c.violation_probability(d)?;
                    if floor_term <= 1e-6 * cell && cell + floor_term <= epsilon {
                        return Ok(d);
                    }
                }
            }
        }
        crate::numerics::invert_decreasing(
            |d| self.violation_probability(d),
            epsilon,
            self.delay_scale_s(),
        )
    }

    /// Each component's ε is at most 1, so ∫ of the mixture is the mixture of the means.
    fn mean_delay_bound_s(&self) -> Result<f64> {
        let mut s = 0.0;
        if let Some(c) = &self.cellular {
            s += (1.0 - self.share) * c.mean_delay_bound_s()?;
        }
        if let Some(m) = &self.mmwave {
            s += self.share * m.mean_delay_bound_s()?;
        }
        Ok(s)
    }
}

/// The hybrid network's delay model.
#[derive(Debug, Clone)]
pub enum HybridNetwork {
    /// See [`Combine::Split`].
    Split(SplitNetwork),
    /// See [`Combine::Parallel`].
    Parallel(ParallelChain),
}

impl HybridNetwork {
    /// Builds the hybrid from components given at the vehicle's total arrival rate λ.
    /// `mmwave_share` φ ∈ [0, 1] is the mmWave share of `split`; `parallel` sends the whole flow
    /// through the shared queue and ignores it.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when φ is outside [0, 1], or the two components carry
    /// different arrival rates (naming `arrival_rate`) or are built for platoons of different
    /// sizes (naming `n_vehicles`: both links serve the same vehicles); [`Error::Unstable`] when
    /// a used component (at its share) is unstable.
    pub fn new(
        cellular: &CellularV2V,
        mmwave: &MmWaveChain,
        mmwave_share: f64,
        combine: Combine,
    ) -> Result<Self> {
        check::in_closed("mmwave_share", mmwave_share, 0.0, 1.0)?;
        let (lc, lm) = (cellular.params().arrival_rate, mmwave.params().arrival_rate);
        if (lc - lm).abs() > 1e-9 * lc.max(lm) {
            return Err(Error::invalid(
                "arrival_rate",
                format!("cellular {lc}, mmWave {lm}"),
                "the same total arrival rate (packets/s per vehicle) in both components",
            ));
        }
        let (nc, nm) = (cellular.params().n_vehicles, mmwave.params().n_vehicles);
        if nc != nm {
            return Err(Error::invalid(
                "n_vehicles",
                format!("cellular {nc}, mmWave {nm}"),
                "the same platoon size in both components (both links serve the same vehicles)",
            ));
        }
        match combine {
            Combine::Split => {
                let phi = mmwave_share;
                let cell = if phi < 1.0 {
                    // Load-aware contention solves its fixed point again at (1−φ)λ: every
                    // vehicle splits the same way, so the others' busy probability follows.
                    let c = cellular.with_arrival_rate((1.0 - phi) * lc)?;
                    // Fail early, like the mmWave constructor, rather than at the first query.
                    c.theta_max()?;
                    Some(c)
                } else {
                    None
                };
                let (mm, mm_floor) = if phi > 0.0 {
                    let m = mmwave.with_arrival_rate(phi * lm)?;
                    let d = m.delay_bound(MM_FLOOR_EPSILON)?;
                    let e = m.violation_probability(d)?;
                    (Some(m), (d, e))
                } else {
                    (None, (0.0, 0.0))
                };
                Ok(HybridNetwork::Split(SplitNetwork {
                    share: phi,
                    cellular: cell,
                    mmwave: mm,
                    mm_floor,
                }))
            }
            Combine::Parallel => Ok(HybridNetwork::Parallel(ParallelChain::new(
                cellular, mmwave,
            )?)),
        }
    }

    fn inner(&self) -> &dyn DelayModel {
        match self {
            HybridNetwork::Split(s) => s,
            HybridNetwork::Parallel(p) => p,
        }
    }
}

impl DelayModel for HybridNetwork {
    fn violation_probability(&self, delay_s: f64) -> Result<f64> {
        self.inner().violation_probability(delay_s)
    }
    fn delay_scale_s(&self) -> f64 {
        self.inner().delay_scale_s()
    }
    fn resolution_s(&self) -> Option<f64> {
        self.inner().resolution_s()
    }
    fn delay_bound(&self, epsilon: f64) -> Result<f64> {
        self.inner().delay_bound(epsilon)
    }
    fn mean_delay_bound_s(&self) -> Result<f64> {
        self.inner().mean_delay_bound_s()
    }
}
