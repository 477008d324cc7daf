//! Simulators of the hybrid network (DESIGN §5): the splitter over the two component simulators,
//! or the shared queue of the parallel combination.

use crate::error::Result;
use crate::montecarlo::cellular;
use crate::montecarlo::mmwave::{self, TandemSpec};
use crate::network::hybrid::{HybridNetwork, ParallelChain, SplitNetwork};

/// Simulates the hybrid for `slots` mmWave slots of time (the split) or common steps (the
/// parallel queue) and returns delays in seconds.
///
/// * split: the cellular channel (all vehicles at (1−φ)λ, every station's delivered packets
///   recorded) and the mmWave chain at φλ are simulated over the same duration, then their
///   samples are mixed in the proportions (1−φ) : φ (the largest mixture both samples can fill,
///   taken from the start of each sample), matching ε = (1−φ)ε_cell + φε_mm. The mmWave part is
///   the virtual delay at each slot boundary, the cellular part each packet's sojourn.
/// * parallel: [`mmwave::simulate_tandem`] of the shared-queue tandem.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] unless 1 ≤ `slots` ≤ 2³²; errors of the component simulators.
pub fn simulate(model: &HybridNetwork, slots: u64, seed: u64) -> Result<Vec<f64>> {
    mmwave::check_slots(slots)?;
    match model {
        HybridNetwork::Split(s) => simulate_split(s, slots, seed),
        HybridNetwork::Parallel(p) => mmwave::simulate_tandem(&parallel_spec(p), slots, seed),
    }
}

/// The tandem the parallel bound describes: per mmWave slot, one mmWave draw plus the cellular
/// link's Bernoulli trials, each delivering a packet.
pub fn parallel_spec(p: &ParallelChain) -> TandemSpec {
    let (trials, p_trial) = p.cellular_trials();
    TandemSpec::of_chain_steps(
        p.mmwave(),
        p.arrivals_per_step(),
        p.step_s(),
        Some((p_trial, trials)),
    )
}

fn simulate_split(s: &SplitNetwork, slots: u64, seed: u64) -> Result<Vec<f64>> {
    let phi = s.share();
    let mm = match s.mmwave() {
        Some(m) => mmwave::simulate(m, slots, seed)?,
        None => Vec::new(),
    };
    let cell = match s.cellular() {
        Some(c) => {
            let duration_s =
                slots as f64 * s.mmwave().map_or(c.params().slot_s, |m| m.params().slot_s);
            let p = c.params();
            let expected = p.arrival_rate * p.n_vehicles as f64 * duration_s;
            let packets = (expected.round() as usize).clamp(1, cellular::MAX_PACKETS);
            cellular::simulate(
                p,
                packets,
                crate::rng::child_seed(seed, 0x9e37_79b9_7f4a_7c15),
                false,
            )?
            .delays_s
        }
        None => Vec::new(),
    };
    if s.mmwave().is_none() {
        return Ok(cell);
    }
    if s.cellular().is_none() {
        return Ok(mm);
    }
    let total = (cell.len() as f64 / (1.0 - phi)).min(mm.len() as f64 / phi);
    let n_cell = ((1.0 - phi) * total).floor() as usize;
    let n_mm = (phi * total).floor() as usize;
    let mut out = Vec::with_capacity(n_cell + n_mm);
    out.extend_from_slice(&cell[..n_cell.min(cell.len())]);
    out.extend_from_slice(&mm[..n_mm.min(mm.len())]);
    Ok(out)
}
