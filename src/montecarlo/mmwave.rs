//! Fluid-tandem simulator of the mmWave chain (DESIGN §5), the system [`MmWaveChain`] bounds.
//!
//! Per slot t, hop k draws C_k(t) from its fading law and the cross traffic of hop k (Poisson
//! packets at rate m_k λ') is served first (the worst case for the tagged flow); the tagged flow
//! gets the leftover C'_k(t) = C_k(t) − cross served. With cut-through fluid service,
//!
//! ```text
//! D_0(t+1) = A(t+1),   D_k(t+1) = min(D_k(t) + C'_k(t), D_{k−1}(t+1)),
//! W(t) = min{w ≥ 0 : D_N(t+w) ≥ A(t)}
//! ```
//!
//! where A(t) counts the tagged bits that arrived in slots 0 … t−1. The sample is W(t)·slot_s for
//! every slot boundary t = 1 … `slots` (the time-stationary virtual delay the bound covers).

use rand::Rng as _;
use rand_distr::{Distribution, Poisson, StandardNormal};

use crate::error::{check, Error, Result};
use crate::network::mmwave::FadingCapacity;
use crate::network::MmWaveChain;
use crate::rng::{rng, Rng};

/// Upper limit on simulated slots per call.
pub const MAX_SLOTS: u64 = 1 << 32;

/// `slots` if 1 ≤ `slots` ≤ [`MAX_SLOTS`].
///
/// # Errors
/// [`Error::InvalidParameter`] naming `slots` otherwise.
pub(crate) fn check_slots(slots: u64) -> Result<u64> {
    if (1..=MAX_SLOTS).contains(&slots) {
        Ok(slots)
    } else {
        Err(Error::invalid(
            "slots",
            slots,
            format!("an integer in [1, {MAX_SLOTS}]"),
        ))
    }
}

/// Draws the packets of one slot from a Poisson law (0 for a zero rate).
pub(crate) fn poisson_count(law: &Option<Poisson<f64>>, r: &mut Rng) -> f64 {
    law.as_ref().map_or(0.0, |p| p.sample(r))
}

/// The per-step service law of one hop of a simulated tandem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HopService {
    /// The mmWave capacity law, drawn `fading_draws` times per step (i.i.d. block fading).
    pub law: FadingCapacity,
    /// mmWave slots per step.
    pub fading_draws: u32,
    /// A contention link beside the mmWave one: `(p, trials)` delivers one packet in each of
    /// `trials` sub-slots with probability `p` (the parallel hybrid's cellular service).
    pub bernoulli: Option<(f64, u32)>,
    /// Cross-traffic packets per step (Poisson mean), served before the tagged flow.
    pub cross_per_step: f64,
}

/// A tandem of hops fed by Poisson packets: the system both [`MmWaveChain`] and the parallel
/// hybrid bound.
#[derive(Debug, Clone, PartialEq)]
pub struct TandemSpec {
    /// The hops, in order.
    pub hops: Vec<HopService>,
    /// Tagged packets per step (Poisson mean).
    pub arrivals_per_step: f64,
    /// Bits per packet.
    pub packet_bits: f64,
    /// Seconds per step.
    pub step_s: f64,
    /// Cross traffic that travels down the chain: hop k receives the cross bits hop k−1 sent
    /// plus only the flows injected at its own transmitter (rate `cross_per_step` of hop k minus
    /// that of hop k−1), instead of fresh Poisson traffic at its whole cross rate. This is the
    /// physical chain; the bound is proven for the fresh-Poisson model (`false`).
    pub relayed_cross: bool,
}

impl TandemSpec {
    /// The tandem of an mmWave chain: one step per mmWave slot.
    pub fn of_chain(chain: &MmWaveChain) -> Self {
        let p = chain.params();
        Self::of_chain_steps(chain, p.arrival_rate * p.slot_s, p.slot_s, None)
    }

    /// The tandem of an mmWave chain's hops (one fading draw each, fresh cross traffic) with
    /// `arrivals_per_step` packets arriving per step of `step_s` seconds and, per hop and step,
    /// the `bernoulli` trials besides.
    pub fn of_chain_steps(
        chain: &MmWaveChain,
        arrivals_per_step: f64,
        step_s: f64,
        bernoulli: Option<(f64, u32)>,
    ) -> Self {
        TandemSpec {
            hops: chain
                .hops()
                .iter()
                .map(|h| HopService {
                    law: chain.capacity_law(h.relay),
                    fading_draws: 1,
                    bernoulli,
                    cross_per_step: arrivals_per_step * h.cross_flows as f64,
                })
                .collect(),
            arrivals_per_step,
            packet_bits: chain.params().packet_bits,
            step_s,
            relayed_cross: false,
        }
    }
}

fn poisson_law(rate: f64) -> Result<Option<Poisson<f64>>> {
    if rate > 0.0 {
        Poisson::new(rate)
            .map(Some)
            .map_err(|_| Error::invalid("arrival_rate", rate, "a Poisson rate > 0"))
    } else {
        Ok(None)
    }
}

struct HopState {
    service: HopService,
    cross: Option<Poisson<f64>>,
    cross_backlog: f64,
    backlog: f64,
}

/// The per-step service of the tagged flow over the tandem.
struct Tandem {
    hops: Vec<HopState>,
    bits: f64,
    relayed: bool,
}

impl Tandem {
    fn new(spec: &TandemSpec) -> Result<Self> {
        let hops = spec
            .hops
            .iter()
            .enumerate()
            .map(|(k, h)| {
                let rate = if spec.relayed_cross {
                    let upstream = if k == 0 {
                        0.0
                    } else {
                        spec.hops[k - 1].cross_per_step
                    };
                    (h.cross_per_step - upstream).max(0.0)
                } else {
                    h.cross_per_step
                };
                Ok(HopState {
                    service: *h,
                    cross: poisson_law(rate)?,
                    cross_backlog: 0.0,
                    backlog: 0.0,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Tandem {
            hops,
            bits: spec.packet_bits,
            relayed: spec.relayed_cross,
        })
    }

    /// Feeds `arrival_bits` into hop 1; returns the tagged bits leaving hop N in this step.
    fn step(&mut self, arrival_bits: f64, r: &mut Rng) -> f64 {
        let mut inflow = arrival_bits;
        let mut cross_carry = 0.0;
        for h in &mut self.hops {
            let mut cap = 0.0;
            for _ in 0..h.service.fading_draws {
                let z: f64 = StandardNormal.sample(r);
                cap += h.service.law.sample(z);
            }
            if let Some((p, trials)) = h.service.bernoulli {
                for _ in 0..trials {
                    if r.random::<f64>() < p {
                        cap += self.bits;
                    }
                }
            }
            // Cross traffic first (the worst case for the tagged flow).
            let mut cross_in = poisson_count(&h.cross, r) * self.bits;
            if self.relayed {
                cross_in += cross_carry;
            }
            let cross_out = (h.cross_backlog + cross_in).min(cap);
            cross_carry = cross_out;
            h.cross_backlog = h.cross_backlog + cross_in - cross_out;
            let left = cap - cross_out;
            let out = (h.backlog + inflow).min(left);
            h.backlog = h.backlog + inflow - out;
            inflow = out;
        }
        inflow
    }

    fn empty(&self) -> bool {
        self.hops.iter().all(|h| h.backlog == 0.0)
    }
}

/// Simulates the chain for `slots` slots from empty and returns the virtual delay (seconds) at
/// every slot boundary t = 1 … `slots` ([`simulate_tandem`]).
///
/// # Errors
/// [`Error::InvalidParameter`] unless 1 ≤ `slots` ≤ 2³²; [`Error::Unstable`] for an overloaded
/// chain.
pub fn simulate(chain: &MmWaveChain, slots: u64, seed: u64) -> Result<Vec<f64>> {
    // An overloaded chain never drains: refuse it like the bound does.
    chain.theta_max()?;
    simulate_tandem(&TandemSpec::of_chain(chain), slots, seed)
}

/// Simulates a tandem for `steps` steps from empty and returns the virtual delay (seconds) at
/// every step boundary t = 1 … `steps`. Steps after `steps` are simulated (with arrivals going
/// on) until every recorded boundary's bits have left, so no delay is cut short.
///
/// # Errors
/// [`Error::InvalidParameter`] unless 1 ≤ `steps` ≤ 2³²; [`Error::Numerical`] if the tandem
/// does not drain within 10⁸ extra steps.
pub fn simulate_tandem(spec: &TandemSpec, steps: u64, seed: u64) -> Result<Vec<f64>> {
    check_slots(steps)?;
    check::positive("slot_s", spec.step_s)?;
    let mut r = rng(seed);
    let arrivals = poisson_law(spec.arrivals_per_step)?;
    let bits = spec.packet_bits;
    let mut tandem = Tandem::new(spec)?;
    // Cumulative tagged arrivals (whole packets, exact in f64) and departures.
    let mut arrived_packets = 0.0f64;
    let mut departed = 0.0f64;
    // Pending boundaries: (t, A(t)) whose bits have not all left.
    let mut pending: std::collections::VecDeque<(u64, f64)> = std::collections::VecDeque::new();
    let mut delays = Vec::with_capacity(steps as usize);
    let tol = 1e-9 * bits;
    let mut t: u64 = 0;
    while t < steps || !pending.is_empty() {
        // Step t: arrivals, then service; the boundary t+1 follows.
        let a = poisson_count(&arrivals, &mut r);
        arrived_packets += a;
        departed += tandem.step(a * bits, &mut r);
        t += 1;
        let target = arrived_packets * bits;
        if tandem.empty() {
            // Nothing in the tandem: departures equal arrivals exactly (removes rounding drift).
            departed = target;
        }
        if t <= steps {
            pending.push_back((t, target));
        }
        while let Some(&(t0, a0)) = pending.front() {
            if departed + tol >= a0 {
                delays.push((t - t0) as f64 * spec.step_s);
                pending.pop_front();
            } else {
                break;
            }
        }
        if t > steps + 100_000_000 {
            return Err(Error::Numerical {
                routine: "montecarlo::mmwave::simulate_tandem",
                detail: "the tandem did not drain within 1e8 extra steps".into(),
            });
        }
    }
    Ok(delays)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::MmWaveParams;

    #[test]
    fn light_load_passes_in_the_arrival_slot_and_samples_are_reproducible() {
        let chain = MmWaveChain::new(MmWaveParams::new(4, 100.0)).unwrap();
        let a = simulate(&chain, 20_000, 3).unwrap();
        let b = simulate(&chain, 20_000, 3).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 20_000);
        // At 100 packets/s the chain is almost always empty: W = 0 at most boundaries.
        let zero = a.iter().filter(|&&d| d == 0.0).count();
        assert!(zero > 19_000, "{zero}");
        assert!(a.iter().all(|&d| d >= 0.0));
        assert!(simulate(&chain, 0, 1).is_err());
    }
}
