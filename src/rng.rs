//! The one random-number factory of the crate: every seeded component (the Monte Carlo
//! simulators, the radar noise, the delay pools of a session, trace generation, network
//! initialisation and mini-batches, the surrogate's sampling) draws from [`rng`].
//!
//! The generator is xoshiro256++ (fast, 256-bit state, the same stream on every platform).
//! [`rng`] expands the 64-bit seed through SplitMix64 (`SeedableRng::seed_from_u64`), so seeds
//! that differ in a few bits still give unrelated streams. A component that needs several
//! independent streams from one user seed derives each with [`child_seed`] and a distinct,
//! documented stream label.

use rand::SeedableRng;

/// The random generator of every seeded component: xoshiro256++.
pub type Rng = rand_xoshiro::Xoshiro256PlusPlus;

/// A generator seeded from `seed`.
///
/// # Examples
/// ```
/// use rand::Rng as _;
/// let (mut a, mut b) = (_core::rng::rng(7), _core::rng::rng(7));
/// assert_eq!(a.random::<u64>(), b.random::<u64>());
/// ```
pub fn rng(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// The seed of child stream `stream` of `seed`: `seed ^ stream`.
///
/// Distinct labels give distinct seeds, and [`rng`]'s SplitMix64 expansion decorrelates the
/// streams. Labels in use: the hybrid simulator's cellular half (`0x9e37_79b9_7f4a_7c15`, the
/// golden-ratio constant) and the surrogate's training chunks (`stage << 32 | epochs_done`).
/// Label 0 is the parent stream itself.
pub fn child_seed(seed: u64, stream: u64) -> u64 {
    seed ^ stream
}
