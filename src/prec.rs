//! Numerical tolerances, in one place.
//!
//! Relative tolerances apply to quantities whose scale varies over decades (delays, MGFs);
//! absolute ones to probabilities and logs.

/// Relative tolerance of a continuous delay-bound inversion: the returned `d` satisfies
/// `ε(d) <= ε` and `ε(d·(1 − DELAY_REL_TOL)) > ε` (to within the θ optimiser).
pub const DELAY_REL_TOL: f64 = 1e-6;

/// Absolute tolerance on θ relative to the width of its stable interval in the golden-section
/// search of the Chernoff bound.
pub const THETA_REL_TOL: f64 = 1e-7;

/// Fraction of the stable θ interval kept clear of its upper edge, where the bound diverges.
pub const THETA_EDGE: f64 = 1e-9;

/// Relative tolerance of fixed-point root finding (collision probability).
pub const ROOT_TOL: f64 = 1e-13;

/// Maximum iterations of any bracketing loop (bisection, exponential search, golden section).
pub const MAX_ITER: usize = 400;

/// Tolerance on a linearised string-stability gain ‖Γ‖∞: a gain of 1 + 1e-9 is numerically 1
/// (every spacing controller has |Γ(0)| = 1 exactly).
pub const STRING_GAIN_TOL: f64 = 1e-9;
