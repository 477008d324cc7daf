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

use rand_distr::{Distribution, Poisson, StandardNormal};

use crate::error::{check, Error, Result};
use crate::montecarlo::{rng, Rng};
use crate::network::mmwave::FadingCapacity;
use crate::network::MmWaveChain;

/// Upper limit on simulated slots per call.
pub const MAX_SLOTS: u64 = 1 << 32;

/// Draws the packets of one slot from a Poisson law (0 for a zero rate).
pub(crate) fn poisson_count(law: &Option<Poisson<f64>>, r: &mut Rng) -> f64 {
    law.as_ref().map_or(0.0, |p| p.sample(r))
}

/// One hop's state: the capacity law, the cross-traffic law and both backlogs (bits).
struct HopState {
    law: FadingCapacity,
    cross: Option<Poisson<f64>>,
    cross_backlog: f64,
    backlog: f64,
}

/// The per-slot service of the tagged flow over the chain: feeds `arrival_bits` into hop 1 and
/// returns the tagged bits leaving hop N in this slot.
struct Tandem {
    hops: Vec<HopState>,
    bits: f64,
}

impl Tandem {
    fn new(chain: &MmWaveChain) -> Result<Self> {
        let lam = chain.params().arrival_rate * chain.params().slot_s;
        let hops = chain
            .hops()
            .iter()
            .map(|h| {
                let rate = lam * h.cross_flows as f64;
                let cross =
                    if rate > 0.0 {
                        Some(Poisson::new(rate).map_err(|_| {
                            Error::invalid("arrival_rate", rate, "a Poisson rate > 0")
                        })?)
                    } else {
                        None
                    };
                Ok(HopState {
                    law: chain.capacity_law(h.relay),
                    cross,
                    cross_backlog: 0.0,
                    backlog: 0.0,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Tandem {
            hops,
            bits: chain.params().packet_bits,
        })
    }

    fn step(&mut self, arrival_bits: f64, r: &mut Rng) -> f64 {
        let mut inflow = arrival_bits;
        for h in &mut self.hops {
            let z: f64 = StandardNormal.sample(r);
            let cap = h.law.sample(z);
            // Cross traffic first.
            let cross_in = poisson_count(&h.cross, r) * self.bits;
            let cross_out = (h.cross_backlog + cross_in).min(cap);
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
/// every slot boundary t = 1 … `slots`. Slots after `slots` are simulated (with arrivals going
/// on) until every recorded boundary's bits have left, so no delay is cut short.
///
/// # Errors
/// [`Error::InvalidParameter`] unless 1 ≤ `slots` ≤ 2³².
pub fn simulate(chain: &MmWaveChain, slots: u64, seed: u64) -> Result<Vec<f64>> {
    if !(1..=MAX_SLOTS).contains(&slots) {
        return Err(Error::invalid(
            "slots",
            slots,
            format!("an integer in [1, {MAX_SLOTS}]"),
        ));
    }
    check::positive("slot_s", chain.params().slot_s)?;
    let mut r = rng(seed);
    let lam = chain.params().arrival_rate * chain.params().slot_s;
    let arrivals = Some(
        Poisson::new(lam).map_err(|_| Error::invalid("arrival_rate", lam, "a Poisson rate > 0"))?,
    );
    let bits = chain.params().packet_bits;
    let mut tandem = Tandem::new(chain)?;
    // Cumulative tagged arrivals (whole packets, exact in f64) and departures.
    let mut arrived_packets = 0.0f64;
    let mut departed = 0.0f64;
    // Pending boundaries: (t, A(t)) whose bits have not all left.
    let mut pending: std::collections::VecDeque<(u64, f64)> = std::collections::VecDeque::new();
    let mut delays = Vec::with_capacity(slots as usize);
    let tol = 1e-9 * bits;
    let mut t: u64 = 0;
    while t < slots || !pending.is_empty() {
        // Slot t: arrivals, then service; the boundary t+1 follows.
        let a = poisson_count(&arrivals, &mut r);
        arrived_packets += a;
        departed += tandem.step(a * bits, &mut r);
        t += 1;
        let target = arrived_packets * bits;
        if tandem.empty() {
            // Nothing in the chain: departures equal arrivals exactly (removes rounding drift).
            departed = target;
        }
        if t <= slots {
            pending.push_back((t, target));
        }
        while let Some(&(t0, a0)) = pending.front() {
            if departed + tol >= a0 {
                delays.push((t - t0) as f64 * chain.params().slot_s);
                pending.pop_front();
            } else {
                break;
            }
        }
        if t > slots + 100_000_000 {
            return Err(Error::Numerical {
                routine: "montecarlo::mmwave::simulate",
                detail: "the chain did not drain within 1e8 extra slots".into(),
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
