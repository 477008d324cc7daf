//! How busy the other stations of the cellular channel are (DESIGN §15): the contention model of
//! [`CellularV2V`](crate::network::cellular::CellularV2V).
//!
//! `Saturated` is DESIGN §2: every other station always has a packet. `LoadAware` (the default; its
//! delay bound is the busy-station chain of [`busy_chain`](crate::network::busy_chain)) lets
//! each other station be non-empty with a probability ρ_o that closes a joint fixed point with
//! the collision probability, and takes ρ_o *given that the tagged station is backlogged*
//! (the conditioning that makes the decoupled model conservative; docs/model.md, "Load-aware
//! contention"):
//!
//! ```text
//! tagged:  p_c  = 1 − (1 − τ)^(n−1),                p_a = p_a(p_c)
//! other:   p_co = 1 − (1 − p_a)(1 − τ)^(n−2),        τ  = ρ_o · p_a(p_co)
//!          ρ_o  = min(1, λ · E[δ_o](p_co, mix_o))
//! ```
//!
//! with p_a(·) the Kumar et al. attempt probability of DESIGN §2, δ_o the service time of an
//! other station that sees the tagged station attempt with p_a and the n − 2 others with τ, and
//! the "poisson" collision form replacing every (1 − x)^k by e^{−kx}. Every unknown is a function
//! of τ, so the joint point is one root in τ ∈ (0, 1), found by a bracketing method.

use std::fmt;

use crate::error::{Error, Result};
use crate::network::cellular::{
    attempt_probability, service_moments, CellularParams, CollisionModel, SlotMix,
};
use crate::numerics::illinois;
use crate::prec::ROOT_TOL;

/// How busy the n − 1 other stations are assumed to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Contention {
    /// Each other station is backlogged with the probability ρ_o of the load-aware fixed point,
    /// conditioned on the tagged station being backlogged, and the delay bound of the
    /// busy-station chain (DESIGN §15, docs/model.md; the default).
    #[default]
    LoadAware,
    /// Every other station always has a packet (DESIGN §2): the worst case, the paper's model.
    Saturated,
}

crate::named_choices!(Contention, "contention", {
    LoadAware => "load-aware",
    Saturated => "saturated",
});

impl fmt::Display for Contention {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The solved contention of a load-aware model: what the tagged station sees while it is
/// backlogged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadPoint {
    /// p_c: collision probability of the tagged station's attempts.
    pub p_collision: f64,
    /// p_a = p_a(p_c): the tagged station's attempt probability per back-off slot.
    pub p_attempt: f64,
    /// ρ_o: probability that a given other station is backlogged.
    pub others_busy: f64,
    /// τ = ρ_o · p_a(p_co): per-slot attempt probability of one other station.
    pub others_attempt: f64,
}

/// Probability that none of `k` stations attempting with probability `x` each attempts, and
/// that exactly one does: ((1−x)^k, k x (1−x)^(k−1)) or the poisson form (e^{−kx}, k x e^{−kx}).
fn none_and_one(model: CollisionModel, x: f64, k: f64) -> (f64, f64) {
    if k == 0.0 {
        return (1.0, 0.0);
    }
    match model {
        // One station: exact even at x = 1, where (1−x)^0 would be 0·ln 0.
        CollisionModel::Exact if k == 1.0 => (1.0 - x, x),
        CollisionModel::Exact => {
            let ln_q = (-x).ln_1p();
            ((k * ln_q).exp(), k * x * ((k - 1.0) * ln_q).exp())
        }
        CollisionModel::Poisson => {
            let none = (-k * x).exp();
            (none, k * x * none)
        }
    }
}

/// The slot mix of the tagged station's back-off when each of the n − 1 others attempts with
/// probability τ:
///
/// ```text
/// P_I = (1−τ)^(n−1),   P_S = (n−1) τ (1−τ)^(n−2),   P_C = 1 − P_I − P_S
/// ```
pub(crate) fn tagged_mix(params: &CellularParams, tau: f64) -> SlotMix {
    let others = (params.n_vehicles - 1) as f64;
    let (idle, success) = none_and_one(params.collision_model, tau, others);
    SlotMix {
        idle,
        success,
        collision: (1.0 - idle - success).max(0.0),
    }
}

/// The slot mix of an other station's back-off while the tagged station is backlogged (attempts
/// with p_a) and the n − 2 remaining others attempt with τ each.
fn other_mix(params: &CellularParams, p_tagged: f64, tau: f64) -> SlotMix {
    let rest = (params.n_vehicles - 2) as f64;
    let (t_none, t_one) = none_and_one(params.collision_model, p_tagged, 1.0);
    let (r_none, r_one) = none_and_one(params.collision_model, tau, rest);
    let idle = t_none * r_none;
    let success = t_one * r_none + t_none * r_one;
    SlotMix {
        idle,
        success,
        collision: (1.0 - idle - success).max(0.0),
    }
}

/// Everything of the conditioned load-aware model as a function of τ; `gap` is
/// ρ_o(τ)·p_a(p_co(τ)) − τ, whose root is the fixed point.
fn conditioned_at(params: &CellularParams, tau: f64) -> (LoadPoint, f64) {
    let tagged = tagged_mix(params, tau);
    let p_c = 1.0 - tagged.idle;
    let p_a = attempt_probability(params, p_c);
    let other = other_mix(params, p_a, tau);
    let p_co = 1.0 - other.idle;
    let (mean_o, _) = service_moments(params, p_co, &other);
    let rho = (params.arrival_rate_per_slot() * mean_o).min(1.0);
    let gap = rho * attempt_probability(params, p_co) - tau;
    (
        LoadPoint {
            p_collision: p_c,
            p_attempt: p_a,
            others_busy: rho,
            others_attempt: tau,
        },
        gap,
    )
}

/// The plain decoupled form of DESIGN §15 (no conditioning on the tagged station's backlog):
/// the others see n − 1 stations at τ, as the tagged one does.
fn decoupled_at(params: &CellularParams, tau: f64) -> (LoadPoint, f64) {
    let mix = tagged_mix(params, tau);
    let p_c = 1.0 - mix.idle;
    let p_a = attempt_probability(params, p_c);
    let (mean, _) = service_moments(params, p_c, &mix);
    let rho = (params.arrival_rate_per_slot() * mean).min(1.0);
    (
        LoadPoint {
            p_collision: p_c,
            p_attempt: p_a,
            others_busy: rho,
            others_attempt: tau,
        },
        rho * p_a - tau,
    )
}

/// The load-aware fixed point (conditioned on the tagged station's backlog): the root in τ of
///
/// ```text
/// g(τ) = min(1, λ E[δ_o](τ)) · p_a(p_co(τ)) − τ
/// ```
///
/// g(0) > 0 and g(1) < 0 (p_a < 1), so a root exists; the root is unique on every point checked
/// (docs/model.md gives the argument; `tests/cellular_load_aware.rs` checks a fine grid).
///
/// # Errors
/// [`Error::Numerical`] if the solution is not a probability (never expected for valid params).
pub fn solve_load_aware(params: &CellularParams) -> Result<LoadPoint> {
    solve(params, conditioned_at)
}

/// The plain decoupled load-aware fixed point of DESIGN §15 (τ = ρ_o p_a, ρ_o = min(1, λE\[δ\]),
/// no conditioning). Measured unsound at heavy load (DESIGN §15's table); kept for comparison
/// (`examples/cellular_tightness.rs`), not used by any bound.
///
/// # Errors
/// As [`solve_load_aware`].
pub fn solve_decoupled(params: &CellularParams) -> Result<LoadPoint> {
    solve(params, decoupled_at)
}

/// The gap g(τ) of the conditioned fixed point (for the uniqueness check on a grid).
pub fn load_aware_gap(params: &CellularParams, tau: f64) -> f64 {
    conditioned_at(params, tau).1
}

/// [`illinois`] on τ ∈ (0, 1): bracketing, superlinear, the bracket always holds the sign change
/// of `gap`.
fn solve(
    params: &CellularParams,
    at: impl Fn(&CellularParams, f64) -> (LoadPoint, f64),
) -> Result<LoadPoint> {
    let f = |t: f64| at(params, t).1;
    let (a, b) = (0.0f64, 1.0f64);
    let (fa, fb) = (f(a), f(b));
    if !(fa > 0.0 && fb < 0.0) {
        return Err(Error::Numerical {
            routine: "load-aware fixed point",
            detail: format!("no sign change on (0, 1): g(0) = {fa}, g(1) = {fb}"),
        });
    }
    let (a, b) = illinois(f, (a, fa), (b, fb), |a, b| b - a <= ROOT_TOL * b);
    let tau = 0.5 * (a + b);
    let (point, _) = at(params, tau);
    let ok = |x: f64| x > 0.0 && x < 1.0;
    if !(ok(point.p_collision)
        && ok(point.p_attempt)
        && point.others_busy > 0.0
        && point.others_busy <= 1.0)
    {
        return Err(Error::Numerical {
            routine: "load-aware fixed point",
            detail: format!("{point:?} outside (0, 1)"),
        });
    }
    Ok(point)
}
