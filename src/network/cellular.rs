//! Cellular V2V: contention-based random access with binary exponential back-off (DESIGN §2).
//!
//! One tagged vehicle's FIFO queue, `n` vehicles all in range of each other. The back-off of every
//! vehicle is described by the Kumar et al. fixed point (p_c, p_a); the service time δ of the
//! tagged vehicle (head of line → end of its successful transmission, or its drop after the last
//! stage) has the MGF φ_δ(θ) of [`CellularV2V::service_mgf`]. With Poisson arrivals the delay
//! bound is the Chernoff form of the M/G/1 Lindley recursion (the union bound over the packets
//! ahead), multiplied by the MGF of the access residual: a packet that finds its station empty
//! first waits for the medium's current slot to end (see `docs/model.md`, "Cellular V2V").
//!
//! Two bounds are offered ([`BoundMethod`]): `Mgf` (the default, [`DelayModel`] of
//! [`CellularV2V`]) and `Hoeffding`, the sound form of the paper's g_t(x)
//! ([`CellularV2V::hoeffding`]).
//!
//! All durations inside the model are in slots; the public API speaks seconds
//! (`slot_s` seconds per slot), except where a name says `_slots` or θ is "per slot".

use std::fmt;

use crate::error::{check, Error, Result};
use crate::network::busy_chain::{BusyChain, CHAIN_THETA_TOL};
pub use crate::network::contention::Contention;
use crate::network::contention::{solve_load_aware, tagged_mix, LoadPoint};
use crate::network::kernel::{
    check_delay, chernoff_delay_bound, chernoff_delay_bound_to, chernoff_violation,
    chernoff_violation_to, stable_theta_limit, DelayModel,
};
use crate::numerics::{bisect, log_sum_exp};
use crate::prec::{MAX_ITER, ROOT_TOL, THETA_EDGE};

/// Valid range of `n_vehicles`.
pub const N_VEHICLES_RANGE: (usize, usize) = (2, 100_000);
/// Valid range of `cw_min` (W).
pub const CW_MIN_RANGE: (usize, usize) = (1, 1 << 16);
/// Valid range of `max_doublings` (m).
pub const MAX_DOUBLINGS_RANGE: (usize, usize) = (0, 16);
/// Valid range of `last_stage` (M).
pub const LAST_STAGE_RANGE: (usize, usize) = (0, 64);
/// Valid range of `buffer` (L, packets a station holds, the one in service included).
pub const BUFFER_RANGE: (usize, usize) = (1, 10_000_000);

/// The integer parameters of [`CellularParams`] and their valid ranges, for callers (the Python
/// binding) that receive signed integers: a negative value gets the same message as any other
/// value out of range.
///
/// # Errors
/// [`Error::InvalidParameter`] naming `name`, `value` and the range; unknown names are rejected
/// too (a programming error in the caller).
pub fn check_count(name: &str, value: i64) -> Result<usize> {
    let (lo, hi) = match name {
        "n_vehicles" => N_VEHICLES_RANGE,
        "cw_min" => CW_MIN_RANGE,
        "max_doublings" => MAX_DOUBLINGS_RANGE,
        "last_stage" => LAST_STAGE_RANGE,
        "buffer" => BUFFER_RANGE,
        _ => {
            return Err(Error::invalid(
                name,
                value,
                "the name of an integer cellular parameter",
            ))
        }
    };
    match usize::try_from(value) {
        Ok(v) => check::int_in(name, v, lo, hi),
        Err(_) => Err(Error::invalid(
            name,
            value,
            format!("an integer in [{lo}, {hi}]"),
        )),
    }
}

/// How the conditional collision probability follows from the attempt probability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum CollisionModel {
    /// p_c = 1 − (1 − p_a)^(n−1): each of the n − 1 others attempts independently (default).
    #[default]
    Exact,
    /// p_c = 1 − exp(−(n−1) p_a): the paper's form, a Poisson number of other attempts.
    Poisson,
}

crate::named_choices!(CollisionModel, "collision_model", { Exact => "exact", Poisson => "poisson" });

/// Which cellular delay bound to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BoundMethod {
    /// The Chernoff (MGF) bound of the M/G/1 queue (default).
    #[default]
    Mgf,
    /// The Hoeffding bound on a sum of bounded service times: the sound form of the paper's
    /// g_t(x), valid for any arrival process that respects the buffer.
    Hoeffding,
}

crate::named_choices!(BoundMethod, "method", { Mgf => "mgf", Hoeffding => "hoeffding" });

/// Parameters of the cellular V2V link (paper's values as defaults, DESIGN §2).
///
/// Durations are in slots of `slot_s` seconds; `arrival_rate` is in packets per second per
/// vehicle. [`CellularParams::validate`] checks every field; [`CellularV2V::new`] calls it.
#[derive(Debug, Clone, PartialEq)]
pub struct CellularParams {
    /// Number of vehicles n sharing the channel (the tagged one included), ≥ 2.
    pub n_vehicles: usize,
    /// Poisson arrival rate λ of every vehicle, packets/s, > 0.
    pub arrival_rate: f64,
    /// Seconds per slot, > 0.
    pub slot_s: f64,
    /// Minimum contention window W ≥ 1: stage-0 counters are uniform on {0, …, W}.
    pub cw_min: usize,
    /// The paper's m: CW_k = min(2^k W, 2^m W); 0 ≤ m ≤ M.
    pub max_doublings: usize,
    /// The paper's M: the last back-off stage; a collision there drops the packet.
    pub last_stage: usize,
    /// Duration σ of an idle back-off slot, in slots, > 0.
    pub idle_slots: f64,
    /// Duration t_s of a successful transmission, in slots, > 0.
    pub success_slots: f64,
    /// Duration t_c of a collision, in slots, > 0.
    pub collision_slots: f64,
    /// Buffer L: packets a station holds, the one in service included; arrivals to a full
    /// buffer are dropped.
    pub buffer: usize,
    /// How p_c follows from p_a.
    pub collision_model: CollisionModel,
    /// How busy the other stations are: load-aware (default) or saturated (DESIGN §2, §15).
    pub contention: Contention,
}

impl Default for CellularParams {
    /// The paper's table: n = 10, λ = 4 packets/s, 1 ms slots, W = 4, m = 3, M = 5, σ = 1,
    /// t_s = 10, t_c = 5 slots, L = 100.
    fn default() -> Self {
        CellularParams {
            n_vehicles: 10,
            arrival_rate: 4.0,
            slot_s: 1e-3,
            cw_min: 4,
            max_doublings: 3,
            last_stage: 5,
            idle_slots: 1.0,
            success_slots: 10.0,
            collision_slots: 5.0,
            buffer: 100,
            collision_model: CollisionModel::Exact,
            contention: Contention::LoadAware,
        }
    }
}

impl CellularParams {
    /// The paper's protocol ([`Default`]) for `n_vehicles` vehicles at `arrival_rate` packets/s
    /// each, under `contention` (not validated here: [`CellularV2V::new`] does).
    pub fn for_vehicles(n_vehicles: usize, arrival_rate: f64, contention: Contention) -> Self {
        CellularParams {
            n_vehicles,
            arrival_rate,
            contention,
            ..CellularParams::default()
        }
    }

    /// Checks every field against its valid range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first invalid field, its value and range.
    pub fn validate(&self) -> Result<()> {
        let int = |name: &str, v: usize, (lo, hi): (usize, usize)| check::int_in(name, v, lo, hi);
        int("n_vehicles", self.n_vehicles, N_VEHICLES_RANGE)?;
        check::positive("arrival_rate", self.arrival_rate)?;
        check::positive("slot_s", self.slot_s)?;
        int("cw_min", self.cw_min, CW_MIN_RANGE)?;
        int("max_doublings", self.max_doublings, MAX_DOUBLINGS_RANGE)?;
        int("last_stage", self.last_stage, LAST_STAGE_RANGE)?;
        if self.last_stage < self.max_doublings {
            return Err(Error::invalid(
                "last_stage",
                self.last_stage,
                format!(
                    "an integer >= max_doublings = {} (and <= {})",
                    self.max_doublings, LAST_STAGE_RANGE.1
                ),
            ));
        }
        check::positive("idle_slots", self.idle_slots)?;
        check::positive("success_slots", self.success_slots)?;
        check::positive("collision_slots", self.collision_slots)?;
        int("buffer", self.buffer, BUFFER_RANGE)?;
        if self.contention == Contention::LoadAware
            && self.collision_model == CollisionModel::Poisson
        {
            // e^{−kx} ≥ (1 − x)^k: the Poisson form undercounts the collisions of k independent
            // stations, and without the saturated model's slack that makes the bound optimistic
            // (measured: n = 8, λ = 9.58 /s, a utilisation of 0.755 by the Poisson form and 1.04
            // by the exact one, which the simulated protocol's queue shows; docs/model.md).
            return Err(Error::invalid(
                "collision_model",
                "poisson",
                "'exact' with contention 'load-aware' (the Poisson form undercounts the \
                 collisions of independent stations; contention 'saturated' keeps the paper's \
                 form)",
            ));
        }
        Ok(())
    }

    /// Contention window of stage k: CW_k = min(2^k, 2^m) · W.
    pub fn contention_window(&self, stage: usize) -> usize {
        self.cw_min << stage.min(self.max_doublings)
    }

    /// The arrival rate per slot, λ' = λ · slot_s.
    pub fn arrival_rate_per_slot(&self) -> f64 {
        self.arrival_rate * self.slot_s
    }

    /// The longest slot of the medium, max(σ, t_s, t_c), in slots.
    pub fn longest_slot(&self) -> f64 {
        self.idle_slots
            .max(self.success_slots)
            .max(self.collision_slots)
    }
}

impl fmt::Display for CellularParams {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "CellularV2V(n_vehicles={}, arrival_rate={:?}, slot_s={:?}, cw_min={}, \
             max_doublings={}, last_stage={}, idle_slots={:?}, success_slots={:?}, \
             collision_slots={:?}, buffer={}, collision_model='{}', contention='{}')",
            self.n_vehicles,
            self.arrival_rate,
            self.slot_s,
            self.cw_min,
            self.max_doublings,
            self.last_stage,
            self.idle_slots,
            self.success_slots,
            self.collision_slots,
            self.buffer,
            self.collision_model.name(),
            self.contention.name(),
        )
    }
}

/// Probabilities of the three kinds of medium slot seen by a station that is counting down:
/// idle (σ), one other station's success (t_s), a collision among others (t_c).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotMix {
    /// P_I: no other station attempts.
    pub idle: f64,
    /// P_S: exactly one other station attempts.
    pub success: f64,
    /// P_C = 1 − P_I − P_S: two or more others attempt.
    pub collision: f64,
}

/// The cellular V2V delay model: validated parameters, the solved fixed point and the moments of
/// the service time. Its [`DelayModel`] implementation is the MGF (Chernoff) bound.
///
/// # Examples
/// ```
/// use _core::network::cellular::{CellularParams, CellularV2V, Contention};
/// use _core::network::DelayModel;
/// let saturated = CellularParams { contention: Contention::Saturated, ..CellularParams::default() };
/// let model = CellularV2V::new(saturated).unwrap();
/// let (p_c, p_a) = model.fixed_point();
/// assert!((p_c - 0.698).abs() < 1e-3 && (p_a - 0.1246).abs() < 1e-4);
/// // Load-aware (the default): the others are busy with probability ρ_o < 1 and collide less.
/// assert_eq!(CellularParams::default().contention, Contention::LoadAware);
/// let load_aware = CellularV2V::new(CellularParams::default()).unwrap();
/// assert!(load_aware.others_busy_probability() < 1.0 && load_aware.fixed_point().0 < p_c);
/// let d = model.delay_bound(1e-3).unwrap();
/// assert!(model.violation_probability(d).unwrap() <= 1e-3 * (1.0 + 1e-6));
/// ```
#[derive(Debug, Clone)]
pub struct CellularV2V {
    params: CellularParams,
    p_collision: f64,
    p_attempt: f64,
    /// ρ_o (1 when saturated) and τ, the per-slot attempt probability of one other station.
    others_busy: f64,
    others_attempt: f64,
    mix: SlotMix,
    /// E[X], mean duration of one back-off decrement, slots.
    mean_decrement: f64,
    mean_service: f64,
    var_service: f64,
    /// Edge of the stable θ interval (per slot), when ρ < 1.
    theta_max: Option<f64>,
    /// The load-aware bound's chain of busy others (`None` when saturated).
    chain: Option<Box<BusyChain>>,
}

impl CellularV2V {
    /// Validates `params`, solves the fixed point of its [`Contention`] model and the service-time
    /// moments.
    ///
    /// A load with utilisation ρ ≥ 1 is accepted here (it can be simulated: the buffer is
    /// finite); the bounds and the P-K mean then return [`Error::Unstable`].
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for any invalid field (see [`CellularParams::validate`]).
    pub fn new(params: CellularParams) -> Result<Self> {
        params.validate()?;
        match params.contention {
            Contention::Saturated => {
                let (p_c, p_a) = solve_fixed_point(&params)?;
                Ok(Self::from_fixed_point(params, p_c, p_a))
            }
            Contention::LoadAware => {
                let point = solve_load_aware(&params)?;
                let mix = tagged_mix(&params, point.others_attempt);
                let mut model = Self::assemble(params, point, mix);
                // θ* starts from the heavy-traffic (Kingman) decay rate of the stationary
                // model, 2(1 − ρ)/(λ' E[δ²]); the bound's stable edge is θ*, not the
                // stationary model's θ_max.
                let lam = model.params.arrival_rate_per_slot();
                let second = model.var_service + model.mean_service * model.mean_service;
                let hint = 2.0 * (1.0 - model.utilisation()) / (lam * second);
                let chain = BusyChain::new(&model.params, (hint > 0.0).then_some(hint))?;
                model.theta_max = chain.theta_star();
                model.chain = Some(Box::new(chain));
                Ok(model)
            }
        }
    }

    /// The plain decoupled load-aware form of DESIGN §15 (ρ_o = min(1, λE[δ]) unconditioned),
    /// measured unsound at heavy load: for the comparison column of
    /// `examples/cellular_tightness.rs` only; `params.contention` is ignored.
    ///
    /// # Errors
    /// As [`CellularV2V::new`].
    #[doc(hidden)]
    pub fn new_decoupled(params: CellularParams) -> Result<Self> {
        params.validate()?;
        let point = crate::network::contention::solve_decoupled(&params)?;
        let mix = tagged_mix(&params, point.others_attempt);
        Ok(Self::from_mix(params, point, mix))
    }

    /// The tagged station's service while exactly `busy_others` of the other stations are
    /// backlogged, each attempting with the saturated fixed point of `busy_others + 1`
    /// stations (no other station attempts when `busy_others = 0`). `params.n_vehicles` is
    /// ignored except as the upper limit of `busy_others` (a state of the Markov-modulated
    /// load-aware bound, [`BusyChain`]). The model has no bound of its own (no θ_max).
    ///
    /// # Errors
    /// A failed fixed point (never expected for valid params).
    pub fn busy_state(params: &CellularParams, busy_others: usize) -> Result<Self> {
        let p = CellularParams {
            n_vehicles: busy_others + 1,
            contention: Contention::Saturated,
            ..params.clone()
        };
        let (p_c, p_a) = if busy_others == 0 {
            (0.0, attempt_probability(&p, 0.0))
        } else {
            solve_fixed_point(&p)?
        };
        let (point, mix) = saturated_point(&p, p_c, p_a);
        Ok(Self::assemble(p, point, mix))
    }

    /// The saturated model (DESIGN §2): every other station attempts with p_a.
    fn from_fixed_point(params: CellularParams, p_c: f64, p_a: f64) -> Self {
        let (point, mix) = saturated_point(&params, p_c, p_a);
        Self::from_mix(params, point, mix)
    }

    fn from_mix(params: CellularParams, point: LoadPoint, mix: SlotMix) -> Self {
        let mut model = Self::assemble(params, point, mix);
        if model.utilisation() < 1.0 {
            let lam = model.params.arrival_rate_per_slot();
            // ln g(θ) = ln φ_δ(θ) + ln λ' − ln(λ'+θ) is convex and 0 at θ = 0 with slope
            // E[δ] − 1/λ' < 0: the set where g < 1 is an interval (0, θ_max).
            let stable = |t: f64| model.ln_service_mgf(t) + lam.ln() - (lam + t).ln() < 0.0;
            let start = 1.0 / model.mean_service.max(model.params.longest_slot());
            // φ_δ is finite for every θ (δ is bounded), so θ_max is finite; the cap only stops
            // a runaway search.
            model.theta_max = stable_theta_limit(stable, start, 1e6).ok();
        }
        model
    }

    /// The model's moments for a contention point and slot mix, without the stable θ interval.
    fn assemble(params: CellularParams, point: LoadPoint, mix: SlotMix) -> Self {
        let (p_c, p_a) = (point.p_collision, point.p_attempt);
        let (s, t_s, t_c) = (
            params.idle_slots,
            params.success_slots,
            params.collision_slots,
        );
        let mean_decrement = mix.idle * s + mix.success * t_s + mix.collision * t_c;
        let (mean_service, var_service) = service_moments(&params, p_c, &mix);
        CellularV2V {
            params,
            p_collision: p_c,
            p_attempt: p_a,
            others_busy: point.others_busy,
            others_attempt: point.others_attempt,
            mix,
            mean_decrement,
            mean_service,
            var_service,
            theta_max: None,
            chain: None,
        }
    }

    /// The same vehicles and protocol at another arrival rate (packets/s per vehicle). The
    /// saturated fixed point does not depend on λ and is reused; the load-aware one is solved
    /// again (ρ_o follows λ).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `arrival_rate` is finite and > 0.
    pub fn with_arrival_rate(&self, arrival_rate: f64) -> Result<Self> {
        check::positive("arrival_rate", arrival_rate)?;
        let params = CellularParams {
            arrival_rate,
            ..self.params.clone()
        };
        match params.contention {
            Contention::Saturated => Ok(Self::from_fixed_point(
                params,
                self.p_collision,
                self.p_attempt,
            )),
            Contention::LoadAware => Self::new(params),
        }
    }

    /// The same model at the arrival rate that gives the tagged station the utilisation
    /// `utilisation` = λ·E\[δ\](λ) (E\[δ\] depends on λ under load-aware contention; ρ(λ) is
    /// increasing and found by bisection on ln λ).
    ///
    /// ```text
    /// λ such that λ · E[δ](λ) = ρ
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless 0 < `utilisation` < 1.
    pub fn with_utilisation(&self, utilisation: f64) -> Result<Self> {
        check::open_probability("utilisation", utilisation)?;
        let at = |lam: f64| self.with_arrival_rate(lam);
        // a ≤ δ ≤ b (slots) almost surely, so ρ(λ) ∈ [λ a slot_s, λ b slot_s]: a bracket in λ.
        let slot = self.params.slot_s;
        let (a, b) = self.service_range_slots();
        let mut lo = (utilisation / (b * slot)).ln();
        let mut hi = (utilisation / (a * slot)).ln();
        for _ in 0..MAX_ITER {
            let mid = 0.5 * (lo + hi);
            if at(mid.exp())?.utilisation() < utilisation {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= ROOT_TOL {
                break;
            }
        }
        at(lo.exp())
    }

    /// The validated parameters.
    pub fn params(&self) -> &CellularParams {
        &self.params
    }

    /// The fixed point `(p_c, p_a)`: conditional collision probability of the tagged station's
    /// attempts and its attempt probability per back-off slot. Saturated (DESIGN §2):
    ///
    /// ```text
    /// p_a = Σ_{k=0}^{M} p_c^k / Σ_{k=0}^{M} μ_k p_c^k,   μ_k = 1 + CW_k/2
    /// p_c = 1 − (1 − p_a)^(n−1)        (exact)
    /// p_c = 1 − exp(−(n−1) p_a)        (poisson)
    /// ```
    ///
    /// Load-aware: p_c is the joint fixed point with ρ_o
    /// ([`others_busy_probability`](Self::others_busy_probability)), each other station
    /// attempting with τ = ρ_o p_a(p_co) ([`crate::network::contention`]):
    ///
    /// ```text
    /// p_c = 1 − (1 − τ)^(n−1),   p_a = p_a(p_c)
    /// ```
    pub fn fixed_point(&self) -> (f64, f64) {
        (self.p_collision, self.p_attempt)
    }

    /// ρ_o, the probability that a given other station is backlogged while the tagged one is:
    /// 1 under saturated contention, the joint fixed point under load-aware contention:
    ///
    /// ```text
    /// ρ_o = min(1, λ E[δ_o]),   δ_o: service of an other station that sees the tagged one
    ///                           attempt with p_a and n − 2 others with τ = ρ_o p_a(p_co)
    /// ```
    pub fn others_busy_probability(&self) -> f64 {
        self.others_busy
    }

    /// τ, the per-slot attempt probability of one other station (p_a when saturated, ρ_o·p_a(p_co)
    /// when load-aware).
    pub fn others_attempt_probability(&self) -> f64 {
        self.others_attempt
    }

    /// Probabilities of an idle / other-success / other-collision slot during the back-off, with
    /// τ the attempt probability of one other station (τ = p_a when saturated):
    ///
    /// ```text
    /// exact:   P_I = (1−τ)^(n−1),   P_S = (n−1) τ (1−τ)^(n−2)
    /// poisson: P_I = e^{−(n−1)τ},   P_S = (n−1) τ e^{−(n−1)τ}
    /// P_C = 1 − P_I − P_S
    /// ```
    pub fn slot_mix(&self) -> SlotMix {
        self.mix
    }

    /// Probability that a packet is dropped after colliding at the last stage: p_c^(M+1).
    pub fn loss_probability(&self) -> f64 {
        self.p_collision.powi(self.params.last_stage as i32 + 1)
    }

    /// Mean service time E\[δ\] in seconds (head of line → success or drop).
    pub fn service_time_mean_s(&self) -> f64 {
        self.mean_service * self.params.slot_s
    }

    /// Variance of the service time, s².
    pub fn service_time_var_s2(&self) -> f64 {
        self.var_service * self.params.slot_s * self.params.slot_s
    }

    /// Variance of the service time, slots².
    pub fn service_time_var_slots2(&self) -> f64 {
        self.var_service
    }

    /// Mean service time in slots.
    pub fn service_time_mean_slots(&self) -> f64 {
        self.mean_service
    }

    /// Utilisation ρ = λ E\[δ\] of the tagged station's queue.
    pub fn utilisation(&self) -> f64 {
        self.params.arrival_rate * self.service_time_mean_s()
    }

    /// Expected successful transmissions of the tagged station per slot when it is backlogged
    /// (the others as its [`Contention`] model says), from the fixed point (renewal reward):
    ///
    /// ```text
    /// p_succ = (1 − p_c^(M+1)) / E[δ]   (E[δ] in slots)
    ///        = p_a (1 − p_c) / E[slot],  E[slot] = p_a E[attempt] + (1 − p_a) E[X]
    /// ```
    ///
    /// A probability whenever t_s ≥ 1 slot. The slot-level cellular service of the hybrid
    /// network delivers a packet of b bits in a slot with this probability.
    pub fn slot_success_probability(&self) -> f64 {
        (1.0 - self.loss_probability()) / self.mean_service
    }

    /// Mean sojourn time (Pollaczek–Khinchin for M/G/1), seconds:
    ///
    /// ```text
    /// W = E[δ] + λ E[δ²] / (2 (1 − ρ)),   ρ = λ E[δ] < 1
    /// ```
    ///
    /// It leaves out the access residual of a packet that finds its station empty (at most one
    /// slot of the medium, see `docs/model.md`).
    ///
    /// # Errors
    /// [`Error::Unstable`] when ρ ≥ 1.
    pub fn mean_delay_s(&self) -> Result<f64> {
        self.check_stable()?;
        let rho = self.utilisation();
        let es = self.service_time_mean_s();
        let es2 = self.service_time_var_s2() + es * es;
        Ok(es + self.params.arrival_rate * es2 / (2.0 * (1.0 - rho)))
    }

    /// Natural log of the MGF of one back-off decrement X (θ per slot):
    ///
    /// ```text
    /// φ_X(θ) = P_I e^{θσ} + P_S e^{θ t_s} + P_C e^{θ t_c}
    /// ```
    ///
    /// Computed as ln(1 + (φ_X − 1)) with expm1 terms, accurate for small θ.
    pub fn ln_decrement_mgf(&self, theta: f64) -> f64 {
        self.decrement_mgf_minus_one(theta).ln_1p()
    }

    fn decrement_mgf_minus_one(&self, theta: f64) -> f64 {
        self.decrement_mgf_minus_one_at(&SlotExps::new(&self.params, theta))
    }

    fn decrement_mgf_minus_one_at(&self, e: &SlotExps) -> f64 {
        self.mix.idle * e.idle_m1
            + self.mix.success * e.success_m1
            + self.mix.collision * e.collision_m1
    }

    /// The service-time MGF φ_δ(θ) = E[e^{θδ}], θ per slot (δ in slots), for any finite θ:
    ///
    /// ```text
    /// U_k(θ) = (1/(CW_k+1)) Σ_{c=0}^{CW_k} φ_X(θ)^c
    /// φ_δ(θ) = Σ_{j=0}^{M} [Π_{k≤j} U_k(θ)] (p_c e^{θ t_c})^j (1−p_c) e^{θ t_s}
    ///        + [Π_{k≤M} U_k(θ)] (p_c e^{θ t_c})^(M+1)
    /// ```
    pub fn service_mgf(&self, theta: f64) -> f64 {
        self.ln_service_mgf(theta).exp()
    }

    /// ln φ_δ(θ). Evaluated in the linear domain (one exp_m1 per distinct window), falling back to
    /// a log-domain sum when that overflows (φ_δ can exceed f64 beyond θ_max of heavy loads).
    pub fn ln_service_mgf(&self, theta: f64) -> f64 {
        self.ln_service_mgf_at(&SlotExps::new(&self.params, theta))
    }

    /// ln φ_δ(θ) from the slot exponentials at θ, which every model of the same slot durations
    /// shares (the busy states of the load-aware bound compute them once per θ).
    pub(crate) fn ln_service_mgf_at(&self, e: &SlotExps) -> f64 {
        self.ln_service_mgf_with(e, self.decrement_mgf_minus_one_at(e))
    }

    /// φ_δ(θ) itself in the linear domain at the slot exponentials `e` (+∞ or NaN where it
    /// overflows; [`Self::ln_service_mgf_at`] is the form that does not).
    pub(crate) fn service_mgf_at(&self, e: &SlotExps) -> f64 {
        self.service_mgf_linear(e, self.decrement_mgf_minus_one_at(e))
    }

    /// ln φ_δ(θ) given x1 = φ_X(θ) − 1 (shared with the residual in the bound kernel).
    fn ln_service_mgf_with(&self, e: &SlotExps, x1: f64) -> f64 {
        let ln = self.service_mgf_linear(e, x1).ln();
        if ln.is_finite() {
            ln
        } else {
            let (s, d) = self.ln_service_mgf_parts(e.theta);
            log_sum_exp(&[s, d])
        }
    }

    /// φ_δ(θ) in the linear domain given x1 = φ_X(θ) − 1 (may overflow).
    fn service_mgf_linear(&self, e: &SlotExps, x1: f64) -> f64 {
        let p = &self.params;
        let u = x1.ln_1p();
        let success = (1.0 - self.p_collision) * e.success;
        let collide = self.p_collision * e.collision;
        // Σ_j [Π_{k≤j} U_k] collide^j success + [Π_{k≤M} U_k] collide^(M+1); windows repeat
        // from stage m on, so U_k is computed once per distinct window.
        let (mut prefix, mut total) = (1.0f64, 0.0f64);
        let mut windows = WindowMgfs::new(u, x1);
        let mut uk = 1.0;
        for j in 0..=p.last_stage {
            let cw = p.contention_window(j);
            if cw != windows.window {
                uk = windows.at(cw);
            }
            prefix *= uk;
            total += prefix * success;
            prefix *= collide;
        }
        total + prefix
    }

    /// The two parts of ln φ_δ(θ): ln E[e^{θδ}; success] and ln E[e^{θδ}; drop].
    fn ln_service_mgf_parts(&self, theta: f64) -> (f64, f64) {
        let p = &self.params;
        let u = self.ln_decrement_mgf(theta);
        let ln_pc = self.p_collision.ln();
        let ln_ok = (-self.p_collision).ln_1p() + theta * p.success_slots;
        let ln_coll = ln_pc + theta * p.collision_slots;
        // Running log of Π_{k≤j} U_k · (p_c e^{θ t_c})^j; terms are summed by log-sum-exp.
        let mut ln_prefix = 0.0;
        let mut terms = [0.0f64; LAST_STAGE_RANGE.1 + 1];
        for (j, term) in terms.iter_mut().enumerate().take(p.last_stage + 1) {
            ln_prefix += ln_uniform_geometric(u, p.contention_window(j));
            *term = ln_prefix + ln_ok;
            ln_prefix += ln_coll;
        }
        (log_sum_exp(&terms[..=p.last_stage]), ln_prefix)
    }

    /// ln E[e^{θR}] of the access residual R: the rest of the medium slot in progress when a
    /// packet arrives at an empty station (Poisson arrivals see a length-biased slot, uniform
    /// position inside it):
    ///
    /// ```text
    /// E[e^{θR}] = (φ_X(θ) − 1) / (θ E[X])
    /// ```
    pub fn ln_residual_mgf(&self, theta: f64) -> f64 {
        if theta <= 0.0 {
            return 0.0;
        }
        (self.decrement_mgf_minus_one(theta) / (theta * self.mean_decrement)).ln()
    }

    /// The θ-dependent factor of the MGF bound, ln k(θ), with ε(d) = inf_θ e^{−θ d} k(θ)
    /// (d in slots):
    ///
    /// ```text
    /// k(θ) = E[e^{θR}] φ_δ(θ) / (1 − φ_δ(θ) λ'/(λ'+θ)),   λ' = λ slot_s
    /// ```
    ///
    /// +∞ outside the stable interval.
    pub fn ln_bound_kernel(&self, theta: f64) -> f64 {
        let lam = self.params.arrival_rate_per_slot();
        let e = SlotExps::new(&self.params, theta);
        let x1 = self.decrement_mgf_minus_one_at(&e);
        let ln_phi = self.ln_service_mgf_with(&e, x1);
        let ln_g = ln_phi + (lam / (lam + theta)).ln();
        // NaN (never expected) is treated as unstable too.
        if ln_g.is_nan() || ln_g >= 0.0 {
            return f64::INFINITY;
        }
        let ln_residual = (x1 / (theta * self.mean_decrement)).ln();
        ln_residual + ln_phi - (-ln_g.exp()).ln_1p()
    }

    /// The edge θ_max (per slot) of the stable interval of the bound's θ: saturated, where
    /// φ_δ(θ) λ'/(λ'+θ) = 1; load-aware, θ* of the busy-station chain (η(θ*) = 0).
    ///
    /// # Errors
    /// [`Error::Unstable`] when ρ ≥ 1.
    pub fn theta_max(&self) -> Result<f64> {
        self.check_stable()?;
        self.theta_max.ok_or_else(|| {
            Error::unstable(
                self.utilisation(),
                "no Chernoff parameter θ > 0 gives a finite bound",
            )
        })
    }

    fn check_stable(&self) -> Result<()> {
        let rho = self.utilisation();
        if rho < 1.0 {
            Ok(())
        } else {
            Err(Error::unstable(
                rho,
                format!(
                    "cellular utilisation ρ = λ·E[δ] = {:.4} * {:.6} s = {rho:.4} >= 1",
                    self.params.arrival_rate,
                    self.service_time_mean_s()
                ),
            ))
        }
    }

    /// The bound of `method` at delay `delay_s` (seconds).
    ///
    /// # Errors
    /// As [`DelayModel::violation_probability`].
    pub fn violation_probability_with(&self, method: BoundMethod, delay_s: f64) -> Result<f64> {
        match method {
            BoundMethod::Mgf => self.violation_probability(delay_s),
            BoundMethod::Hoeffding => self.hoeffding().violation_probability(delay_s),
        }
    }

    /// The delay bound of `method` at violation probability `epsilon`, seconds.
    ///
    /// # Errors
    /// As [`DelayModel::delay_bound`].
    pub fn delay_bound_with(&self, method: BoundMethod, epsilon: f64) -> Result<f64> {
        match method {
            BoundMethod::Mgf => self.delay_bound(epsilon),
            BoundMethod::Hoeffding => self.hoeffding().delay_bound(epsilon),
        }
    }

    /// The mean-delay bound ∫ min(1, ε(d)) dd of `method`, seconds.
    ///
    /// # Errors
    /// As [`DelayModel::mean_delay_bound_s`].
    pub fn mean_delay_bound_with(&self, method: BoundMethod) -> Result<f64> {
        match method {
            BoundMethod::Mgf => self.mean_delay_bound_s(),
            BoundMethod::Hoeffding => self.hoeffding().mean_delay_bound_s(),
        }
    }

    /// The Hoeffding view of this model (a [`DelayModel`] of its own).
    pub fn hoeffding(&self) -> CellularHoeffding<'_> {
        CellularHoeffding { model: self }
    }

    /// The almost-sure range `[a, b]` of the service time, slots:
    ///
    /// ```text
    /// a = min(t_s, (M+1) t_c)
    /// b = Σ_{k=0}^{M} CW_k · max(σ, t_s, t_c) + max(M t_c + t_s, (M+1) t_c)
    /// ```
    pub fn service_range_slots(&self) -> (f64, f64) {
        let p = &self.params;
        let stages = p.last_stage as f64;
        let a = p.success_slots.min((stages + 1.0) * p.collision_slots);
        let windows: f64 = (0..=p.last_stage)
            .map(|k| p.contention_window(k) as f64)
            .sum();
        let b = windows * p.longest_slot()
            + (stages * p.collision_slots + p.success_slots)
                .max((stages + 1.0) * p.collision_slots);
        (a, b)
    }
}

impl DelayModel for CellularV2V {
    /// The MGF bound, d in seconds. Saturated: the union (Chernoff) bound of DESIGN §2;
    /// load-aware: the Markov-modulated martingale bound of its busy-station chain
    /// ([`BusyChain::ln_kernel`], θ* its stable edge):
    ///
    /// ```text
    /// saturated:   ε(d) = min(1, inf_{0<θ<θ_max} e^{−θ d/slot_s} k(θ))     (k: ln_bound_kernel)
    /// load-aware:  ε(d) = min(1, inf_{0<θ≤θ*} e^{−θ d/slot_s} k_B(θ))      (k_B: BusyChain)
    /// ```
    fn violation_probability(&self, delay_s: f64) -> Result<f64> {
        check_delay(delay_s)?;
        let d = delay_s / self.params.slot_s;
        if let Some(chain) = &self.chain {
            return Ok(chernoff_violation_to(
                |t| -t * d + chain.ln_kernel(t),
                chain_theta_edge(chain, self.utilisation())?,
                CHAIN_THETA_TOL,
            ));
        }
        let theta_max = self.theta_max()?;
        Ok(chernoff_violation(
            |t| -t * d + self.ln_bound_kernel(t),
            theta_max,
        ))
    }

    /// max(E\[δ\], slot_s/θ_edge), θ_edge = θ_max (saturated) or θ* (load-aware): the bound decays
    /// like e^{−θd} with θ below that edge, so its inverse is the bound's decay length; it exceeds
    /// E\[δ\] by orders of magnitude when rare late stages have huge windows, and the tail
    /// integration must step on that scale.
    fn delay_scale_s(&self) -> f64 {
        // theta_max is θ* of the busy-station chain for the load-aware model.
        let decay = self.theta_max.map_or(0.0, |t| self.params.slot_s / t);
        self.service_time_mean_s().max(decay)
    }

    /// Closed-form inversion per θ: d(ε) = inf_θ (ln k(θ) − ln ε)/θ, one Brent search.
    fn delay_bound(&self, epsilon: f64) -> Result<f64> {
        check::open_probability("epsilon", epsilon)?;
        let d = match &self.chain {
            Some(chain) => chernoff_delay_bound_to(
                |t| chain.ln_kernel(t),
                chain_theta_edge(chain, self.utilisation())?,
                epsilon,
                CHAIN_THETA_TOL,
            ),
            None => chernoff_delay_bound(|t| self.ln_bound_kernel(t), self.theta_max()?, epsilon),
        };
        Ok(d * self.params.slot_s)
    }
}

/// The edge passed to the shared Chernoff searches for the chain's bound: θ*/(1 − THETA_EDGE),
/// so that their interval ends at θ* itself (the kernel is finite there, η(θ*) = 0).
///
/// # Errors
/// The chain's [`Error::Unstable`], carrying the model's utilisation λE\[δ\] (the chain has
/// none of its own to report).
fn chain_theta_edge(chain: &BusyChain, utilisation: f64) -> Result<f64> {
    match chain.stable_theta() {
        Ok(theta) => Ok(theta / (1.0 - THETA_EDGE)),
        Err(Error::Unstable { detail, .. }) => Err(Error::unstable(
            utilisation,
            format!("{detail} (utilisation λE[δ] = {utilisation:.4})"),
        )),
        Err(other) => Err(other),
    }
}

/// The Hoeffding bound of a [`CellularV2V`] model (a view; built by
/// [`CellularV2V::hoeffding`]).
///
/// A packet accepted into a buffer of L finds at most L − 1 packets ahead: one in service (at
/// most b slots left) and at most L − 2 waiting. Its delay is therefore at most
/// r_max + b + Σ_{i=1}^{L−1} δ_i (the waiting ones and its own, i.i.d. in [a, b]), with r_max
/// the longest medium slot (access residual). Hoeffding's inequality for N = L − 1 terms
/// (N = 1 when L = 1, which only adds slack):
///
/// ```text
/// q = (E[δ] − a)/(b − a),   y = (x − r_max − b − N a)/(N (b − a))
/// P(D > x) ≤ 1                                   y ≤ q
///          ≤ {(q/y)^y ((1−q)/(1−y))^(1−y)}^N     q < y < 1
///          = 0                                   y ≥ 1
/// ```
#[derive(Debug, Clone, Copy)]
pub struct CellularHoeffding<'a> {
    model: &'a CellularV2V,
}

impl CellularHoeffding<'_> {
    fn terms(&self) -> f64 {
        self.model.params.buffer.saturating_sub(1).max(1) as f64
    }
}

impl DelayModel for CellularHoeffding<'_> {
    fn violation_probability(&self, delay_s: f64) -> Result<f64> {
        check_delay(delay_s)?;
        // Hoeffding needs no stability, but a bound for an unstable queue would mislead users
        // who compare methods; both refuse the same loads.
        self.model.check_stable()?;
        let (a, b) = self.model.service_range_slots();
        let n = self.terms();
        let x = delay_s / self.model.params.slot_s;
        let q = ((self.model.mean_service - a) / (b - a)).clamp(0.0, 1.0);
        let y = (x - self.model.params.longest_slot() - b - n * a) / (n * (b - a));
        if y <= q {
            return Ok(1.0);
        }
        if y >= 1.0 {
            return Ok(0.0);
        }
        // n · KL(y ‖ q), with 0·ln 0 = 0 when q = 0.
        let kl = y * (y / q).ln() + (1.0 - y) * ((1.0 - y) / (1.0 - q)).ln();
        Ok((-n * kl).exp().min(1.0))
    }

    fn delay_scale_s(&self) -> f64 {
        let (_, b) = self.model.service_range_slots();
        b * self.terms() * self.model.params.slot_s
    }
}

/// (1/(C+1)) Σ_{c=0}^{C} e^{c u} given u and x1 = e^u − 1 (computed without cancellation).
/// The exponentials of the slot durations at θ (per slot) that a service MGF needs: e^{θx} − 1
/// for σ, t_s, t_c, and e^{θ t_s}, e^{θ t_c}.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SlotExps {
    theta: f64,
    idle_m1: f64,
    success_m1: f64,
    collision_m1: f64,
    success: f64,
    collision: f64,
}

impl SlotExps {
    pub(crate) fn new(p: &CellularParams, theta: f64) -> Self {
        let success_m1 = (theta * p.success_slots).exp_m1();
        let collision_m1 = (theta * p.collision_slots).exp_m1();
        SlotExps {
            theta,
            idle_m1: (theta * p.idle_slots).exp_m1(),
            success_m1,
            collision_m1,
            success: 1.0 + success_m1,
            collision: 1.0 + collision_m1,
        }
    }
}

/// U(C) = (1/(C+1)) Σ_{c=0}^{C} e^{c u} for the contention windows of one service, in the order
/// of the stages (e^u = 1 + x1). A doubled window C' = 2C has C' + 1 = 2(C+1) − 1, so its
/// E' = e^{(C'+1)u} − 1 follows from the previous window's E without a new exponential:
///
/// ```text
/// E' = ((1 + E)² e^{−u}) − 1 = (E² + 2E − x1) / (1 + x1),   U = E / ((C+1) x1)
/// ```
///
/// (no cancellation: for small u, E ≈ (C+1)u and the numerator ≈ (2C+1)u). Other windows are
/// computed directly, E = expm1((C+1)u); near |(C+1)u| < 1e-3, where E/((C+1)x1) would lose
/// digits, U comes from the cumulant series of [`ln_uniform_geometric`].
struct WindowMgfs {
    u: f64,
    x1: f64,
    /// The last window asked for, and its E when it came from the exponential branch.
    window: usize,
    e: Option<f64>,
}

impl WindowMgfs {
    fn new(u: f64, x1: f64) -> Self {
        WindowMgfs {
            u,
            x1,
            window: usize::MAX,
            e: None,
        }
    }

    fn at(&mut self, cw: usize) -> f64 {
        let (u, x1) = (self.u, self.x1);
        let c1 = (cw + 1) as f64;
        let doubled = self.window != usize::MAX && cw == 2 * self.window;
        self.window = cw;
        if cw == 0 || u == 0.0 {
            self.e = None;
            return 1.0;
        }
        if (u * c1).abs() < 1e-3 {
            self.e = None;
            return ln_uniform_geometric(u, cw).exp();
        }
        let e = match self.e {
            Some(e) if doubled => (e * e + 2.0 * e - x1) / (1.0 + x1),
            _ => (c1 * u).exp_m1(),
        };
        self.e = Some(e);
        e / (c1 * x1)
    }
}

/// ln( (1/(C+1)) Σ_{c=0}^{C} e^{c u} ), stable for u near 0 and for large u.
fn ln_uniform_geometric(u: f64, cw: usize) -> f64 {
    let c1 = (cw + 1) as f64;
    if u == 0.0 || cw == 0 {
        return 0.0;
    }
    if (u * c1).abs() < 1e-3 {
        // Cumulant series of the uniform law on {0..C}: κ1 = C/2, κ2 = C(C+2)/12, κ3 = 0,
        // κ4 = −((C+1)⁴ − 1)/120; the next term is O((C+1)⁶u⁶), below 1e-16 relative here.
        let c = cw as f64;
        let u2 = u * u;
        return u * c / 2.0 + u2 * c * (c + 2.0) / 24.0 - u2 * u2 * (c1.powi(4) - 1.0) / 2880.0;
    }
    if u * c1 > 30.0 {
        // Σ e^{cu} = e^{C u} (1 − e^{−(C+1)u})/(1 − e^{−u})
        return cw as f64 * u + (-(-c1 * u).exp()).ln_1p() - (-(-u).exp()).ln_1p() - c1.ln();
    }
    ((c1 * u).exp_m1() / u.exp_m1()).ln() - c1.ln()
}

/// p_a as a function of p_c (Kumar et al.): Σ p_c^k / Σ μ_k p_c^k.
pub(crate) fn attempt_probability(params: &CellularParams, p_c: f64) -> f64 {
    let (mut num, mut den, mut pk) = (0.0, 0.0, 1.0);
    for k in 0..=params.last_stage {
        num += pk;
        den += (1.0 + params.contention_window(k) as f64 / 2.0) * pk;
        pk *= p_c;
    }
    num / den
}

fn collision_probability(params: &CellularParams, p_a: f64) -> f64 {
    let others = (params.n_vehicles - 1) as f64;
    match params.collision_model {
        CollisionModel::Exact => -((others * (-p_a).ln_1p()).exp_m1()),
        CollisionModel::Poisson => -((-others * p_a).exp_m1()),
    }
}

/// Solves p_c = F(p_a(p_c)) by bisection on (0, 1): the map is strictly decreasing in p_c
/// (p_a falls as collisions push stations to larger windows), positive at 0 and negative at 1,
/// so the root is unique.
fn solve_fixed_point(params: &CellularParams) -> Result<(f64, f64)> {
    let f = |p_c: f64| collision_probability(params, attempt_probability(params, p_c)) - p_c;
    let (lo, hi) = bisect(
        |p_c| f(p_c) > 0.0,
        0.0,
        1.0,
        |lo, hi| hi - lo <= ROOT_TOL * hi,
    );
    let p_c = 0.5 * (lo + hi);
    let p_a = attempt_probability(params, p_c);
    if !(p_c > 0.0 && p_c < 1.0 && p_a > 0.0 && p_a < 1.0) {
        return Err(Error::Numerical {
            routine: "cellular fixed point",
            detail: format!("p_c = {p_c}, p_a = {p_a} outside (0, 1)"),
        });
    }
    Ok((p_c, p_a))
}

/// The saturated contention point and slot mix at (p_c, p_a): every other station backlogged,
/// attempting with p_a (with `n_vehicles = 1`, no other station: an idle channel).
fn saturated_point(params: &CellularParams, p_c: f64, p_a: f64) -> (LoadPoint, SlotMix) {
    let point = LoadPoint {
        p_collision: p_c,
        p_attempt: p_a,
        others_busy: 1.0,
        others_attempt: p_a,
    };
    (point, slot_mix(params, p_a))
}

fn slot_mix(params: &CellularParams, p_a: f64) -> SlotMix {
    let others = (params.n_vehicles - 1) as f64;
    let (idle, success) = match params.collision_model {
        CollisionModel::Exact => {
            let q = 1.0 - p_a;
            (q.powf(others), others * p_a * q.powf(others - 1.0))
        }
        CollisionModel::Poisson => {
            let e = (-others * p_a).exp();
            (e, others * p_a * e)
        }
    };
    SlotMix {
        idle,
        success,
        collision: (1.0 - idle - success).max(0.0),
    }
}

/// Mean and variance of δ (slots) by conditioning on the final outcome: success at stage j
/// (probability p_c^j (1−p_c)) or drop (p_c^(M+1)). Given the outcome, δ is a sum of independent
/// stage back-offs B_k = Σ_{i=1}^{C_k} X_i, C_k ~ U{0..CW_k}, plus fixed transmission times:
///
/// ```text
/// E[B_k] = (CW_k/2) E[X],   Var B_k = (CW_k/2) Var X + CW_k(CW_k+2)/12 · E[X]²
/// ```
pub(crate) fn service_moments(params: &CellularParams, p_c: f64, mix: &SlotMix) -> (f64, f64) {
    let (s, t_s, t_c) = (
        params.idle_slots,
        params.success_slots,
        params.collision_slots,
    );
    let ex = mix.idle * s + mix.success * t_s + mix.collision * t_c;
    let ex2 = mix.idle * s * s + mix.success * t_s * t_s + mix.collision * t_c * t_c;
    let vx = (ex2 - ex * ex).max(0.0);
    let (mut mean_b, mut var_b) = (0.0, 0.0); // of Σ_{k≤j} B_k
    let (mut e1, mut e2) = (0.0, 0.0);
    let mut prob = 1.0; // p_c^j
    for j in 0..=params.last_stage {
        let cw = params.contention_window(j) as f64;
        mean_b += cw / 2.0 * ex;
        var_b += cw / 2.0 * vx + cw * (cw + 2.0) / 12.0 * ex * ex;
        let fixed = j as f64 * t_c + t_s;
        let w = prob * (1.0 - p_c);
        let m = mean_b + fixed;
        e1 += w * m;
        e2 += w * (var_b + m * m);
        prob *= p_c;
    }
    let m = mean_b + (params.last_stage as f64 + 1.0) * t_c;
    e1 += prob * m;
    e2 += prob * (var_b + m * m);
    (e1, (e2 - e1 * e1).max(0.0))
}

/// Shared with the simulator: the contention windows CW_0..CW_M.
pub fn contention_windows(params: &CellularParams) -> Vec<usize> {
    (0..=params.last_stage)
        .map(|k| params.contention_window(k))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn model(n: usize, lambda: f64) -> CellularV2V {
        CellularV2V::new(CellularParams {
            n_vehicles: n,
            arrival_rate: lambda,
            contention: Contention::Saturated,
            ..CellularParams::default()
        })
        .unwrap()
    }

    #[test]
    fn reference_fixed_point() {
        let (p_c, p_a) = model(10, 4.0).fixed_point();
        assert!((p_c - 0.698).abs() < 5e-4, "p_c = {p_c}");
        assert!((p_a - 0.1246).abs() < 5e-5, "p_a = {p_a}");
    }

    #[test]
    fn linear_and_log_domain_mgf_agree() {
        for &n in &[2usize, 4, 10, 20, 50] {
            let m = model(n, 1.0);
            let theta_max = m.theta_max().unwrap();
            for i in 0..=120 {
                // Up to 1.2 θ_max and a few tiny θ.
                let t = if i == 0 {
                    1e-9
                } else {
                    theta_max * i as f64 / 100.0
                };
                let (s, d) = m.ln_service_mgf_parts(t);
                assert_relative_eq!(
                    m.ln_service_mgf(t),
                    log_sum_exp(&[s, d]),
                    max_relative = 1e-9,
                    epsilon = 1e-15
                );
            }
        }
    }

    #[test]
    fn moments_match_derivatives_of_the_mgf() {
        let m = model(10, 4.0);
        let h = 1e-5;
        let l = |t: f64| m.ln_service_mgf(t);
        // ln φ: first derivative = mean, second = variance (cumulants).
        let mean = (l(h) - l(-h)) / (2.0 * h);
        let var = (l(h) - 2.0 * l(0.0) + l(-h)) / (h * h);
        assert_relative_eq!(mean, m.service_time_mean_slots(), max_relative = 1e-6);
        assert_relative_eq!(var, m.service_time_var_s2() / 1e-6, max_relative = 1e-3);
        assert_relative_eq!(l(0.0), 0.0, epsilon = 1e-14);
    }

    #[test]
    fn geometric_average_is_stable() {
        // At u = 1e-12 the exact value is 4u (+ O(u²)); the direct sum cannot resolve it.
        assert_relative_eq!(ln_uniform_geometric(1e-12, 8), 4e-12, max_relative = 1e-12);
        for &u in &[-0.3, -1e-4, 1e-6, 1.1e-4, 0.1, 5.0, 50.0] {
            let direct: f64 = (0..=8).map(|c| (c as f64 * u).exp()).sum::<f64>() / 9.0;
            assert_relative_eq!(ln_uniform_geometric(u, 8), direct.ln(), max_relative = 1e-9);
        }
    }

    #[test]
    fn doubled_windows_equal_their_direct_average() {
        // The windows of a service (here 4, 8, 16, 32, 32, then 5, 10, 20) through the doubling
        // recursion, against the direct average (1/(C+1)) Σ_{c≤C} e^{cu} (a sum of positive
        // terms, accurate to a few ulps).
        for &u in &[-0.7, -2e-4, 3e-4, 1e-3, 0.02, 0.4, 3.0, 9.0] {
            let x1 = f64::exp_m1(u);
            let mut w = WindowMgfs::new(u, x1);
            for cw in [4usize, 8, 16, 32, 32, 5, 10, 20] {
                if cw == w.window {
                    continue;
                }
                let direct = (0..=cw).map(|c| (c as f64 * u).exp()).sum::<f64>() / (cw + 1) as f64;
                assert_relative_eq!(w.at(cw), direct, max_relative = 1e-13);
            }
        }
    }

    #[test]
    fn bound_inversion_is_consistent() {
        let m = model(10, 4.0);
        for &eps in &[1e-1, 1e-3, 1e-6] {
            let d = m.delay_bound(eps).unwrap();
            let v = m.violation_probability(d).unwrap();
            assert_relative_eq!(v, eps, max_relative = 1e-4);
            assert!(m.violation_probability(d * 0.99).unwrap() > eps);
        }
    }

    #[test]
    fn unstable_loads_are_errors_not_nan() {
        let m = model(10, 100.0);
        assert!(m.utilisation() > 1.0);
        assert!(matches!(m.delay_bound(1e-3), Err(Error::Unstable { .. })));
        assert!(matches!(
            m.violation_probability(0.1),
            Err(Error::Unstable { .. })
        ));
        assert!(matches!(m.mean_delay_s(), Err(Error::Unstable { .. })));
        assert!(m.hoeffding().delay_bound(1e-3).is_err());
    }

    #[test]
    fn huge_late_windows_give_a_finite_mean_bound() {
        // W = 1024, m = 16, M = 64: rare late stages with 67M-slot windows make the bound decay
        // on a scale ~10⁵ times E[δ]; the tail integration must still converge. Both models.
        for contention in [Contention::LoadAware, Contention::Saturated] {
            let m = CellularV2V::new(CellularParams {
                n_vehicles: 30,
                arrival_rate: 0.1,
                cw_min: 1024,
                max_doublings: 16,
                last_stage: 64,
                contention,
                ..CellularParams::default()
            })
            .unwrap();
            let mean = m.mean_delay_bound_s().unwrap();
            assert!(
                mean.is_finite() && mean >= m.mean_delay_s().unwrap(),
                "{contention}"
            );
        }
    }

    #[test]
    fn invalid_parameters_are_named() {
        let bad = |p: CellularParams, name: &str| match CellularV2V::new(p) {
            Err(Error::InvalidParameter { name: got, .. }) => assert_eq!(got, name),
            other => panic!("expected an error naming {name}, got {other:?}"),
        };
        let d = CellularParams::default;
        bad(
            CellularParams {
                n_vehicles: 1,
                ..d()
            },
            "n_vehicles",
        );
        bad(
            CellularParams {
                arrival_rate: f64::NAN,
                ..d()
            },
            "arrival_rate",
        );
        bad(
            CellularParams {
                arrival_rate: -1.0,
                ..d()
            },
            "arrival_rate",
        );
        bad(CellularParams { cw_min: 0, ..d() }, "cw_min");
        bad(
            CellularParams {
                max_doublings: 6,
                ..d()
            },
            "last_stage",
        );
        bad(
            CellularParams {
                collision_slots: 0.0,
                ..d()
            },
            "collision_slots",
        );
        bad(CellularParams { buffer: 0, ..d() }, "buffer");
        assert!(check_count("n_vehicles", -3).is_err());
        assert_eq!(check_count("buffer", 7), Ok(7));
        assert!("bogus".parse::<BoundMethod>().is_err());
        assert_eq!(
            "poisson".parse::<CollisionModel>(),
            Ok(CollisionModel::Poisson)
        );
    }

    /// docs/model.md, deviation 5: the bound (for every packet) covers the delivered ones
    /// because a delivered packet's service is smaller in the MGF order than a dropped one's.
    #[test]
    fn delivered_packets_have_the_smaller_service_mgf() {
        for &n in &[2usize, 4, 6, 10, 20, 50] {
            let m = model(n, 1.0);
            let loss = m.loss_probability();
            let theta_max = m.theta_max().unwrap();
            for i in 1..100 {
                let t = theta_max * i as f64 / 100.0;
                let (s, d) = m.ln_service_mgf_parts(t);
                assert!(
                    s - (-loss).ln_1p() <= d - loss.ln(),
                    "n={n} θ={t}: E[e^θδ | success] > E[e^θδ | drop]"
                );
            }
        }
    }

    #[test]
    fn slot_success_probability_agrees_with_the_slot_view() {
        let m = model(10, 4.0);
        let (p_c, p_a) = m.fixed_point();
        let p = m.params();
        let mix = m.slot_mix();
        let ex = mix.idle * p.idle_slots
            + mix.success * p.success_slots
            + mix.collision * p.collision_slots;
        let attempt = p_c * p.collision_slots + (1.0 - p_c) * p.success_slots;
        let slot = p_a * attempt + (1.0 - p_a) * ex;
        assert_relative_eq!(
            m.slot_success_probability(),
            p_a * (1.0 - p_c) / slot,
            max_relative = 1e-9
        );
    }
}
