//! Delay models of the vehicle-to-vehicle links and the stochastic-network-calculus machinery
//! they share.
//!
//! Every model implements [`DelayModel`]: an upper bound ε(d) ≥ P(D > d) on the delay D of a
//! tagged vehicle's packets, its inverse (the delay bound at a violation probability) and the
//! mean-delay bound ∫ min(1, ε(d)) dd. The numerical routines (θ optimisation, stable θ interval,
//! inversion, tail integration) live once, in [`kernel`].

pub mod busy_chain;
pub mod cellular;
pub mod contention;
pub mod hybrid;
pub mod kernel;
pub mod mmwave;
pub mod profile;

pub use kernel::DelayModel;
pub use mmwave::{MmWaveChain, MmWaveParams};
pub use profile::{Conditions, NetworkModel, NetworkProfile};
