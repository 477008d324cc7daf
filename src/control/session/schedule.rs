//! What a session is scheduled from: the leader's speed profile, its urgent brakes, the
//! network conditions over the run and the delay pools drawn from for them.

use rand::Rng as _;

use crate::control::Conditions;
use crate::error::{check, Error, Result};
use crate::rng::{rng, Rng};

/// Tolerance of the time comparisons of the session (event times, condition pieces), s:
/// simulation times are sums of steps and carry rounding of that order.
pub const TIME_TOLERANCE_S: f64 = 1e-9;

/// A speed profile: piecewise linear through `(time_s, speed_mps)` points, held constant
/// before the first and after the last point.
///
/// ```text
/// v(t) = v_0                                              t ≤ t_0
///      = v_{j−1} + (v_j − v_{j−1})·(t − t_{j−1})/(t_j − t_{j−1})   t_{j−1} < t ≤ t_j
///      = v_last                                           t > t_last
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfile {
    points: Vec<(f64, f64)>,
}

impl SpeedProfile {
    /// A profile through `points`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`leader_profile`) for no point, a non-finite time or
    /// speed, a negative speed, or times that are not strictly increasing.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self> {
        check::at_least("leader_profile (number of points)", points.len(), 1)?;
        for (i, &(t, v)) in points.iter().enumerate() {
            check::finite("leader_profile time_s", t)?;
            check::non_negative("leader_profile speed_mps", v)?;
            if i > 0 && t <= points[i - 1].0 {
                return Err(Error::invalid(
                    "leader_profile time_s",
                    t,
                    format!(
                        "a time > {}, the previous point's (strictly increasing)",
                        points[i - 1].0
                    ),
                ));
            }
        }
        Ok(SpeedProfile { points })
    }

    /// A constant speed.
    ///
    /// # Errors
    /// As [`SpeedProfile::new`].
    pub fn constant(speed_mps: f64) -> Result<Self> {
        SpeedProfile::new(vec![(0.0, speed_mps)])
    }

    /// The profile's speed at `time_s`, m/s.
    pub fn speed_at(&self, time_s: f64) -> f64 {
        let pts = &self.points;
        // The first point at or after time_s closes the segment time_s lies in.
        let j = pts.partition_point(|&(t, _)| t < time_s);
        if j == 0 {
            return pts[0].1;
        }
        let Some(&(t1, v1)) = pts.get(j) else {
            return pts[pts.len() - 1].1;
        };
        let (t0, v0) = pts[j - 1];
        v0 + (v1 - v0) * (time_s - t0) / (t1 - t0)
    }
}

/// An urgent brake of the leader: from `time_s` on it brakes at `decel_mps2` to a stop and, if
/// `emergency_message`, broadcasts an emergency-brake message while it brakes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeEvent {
    /// When the brake starts, s (finite).
    pub time_s: f64,
    /// The deceleration, m/s², > 0.
    pub decel_mps2: f64,
    /// Whether the leader broadcasts an emergency-brake message while it brakes.
    pub emergency_message: bool,
}

impl BrakeEvent {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite `time_s` or a `decel_mps2` that is not a
    /// finite number > 0.
    pub fn validate(&self) -> Result<()> {
        check::finite("brake_events time_s", self.time_s)?;
        check::positive("brake_events decel_mps2", self.decel_mps2)?;
        Ok(())
    }
}

/// Network conditions over a run: piecewise constant, piece k in force from `times[k]` until
/// the next piece (the first piece also before its time).
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionSeries {
    times: Vec<f64>,
    conditions: Vec<Conditions>,
}

impl ConditionSeries {
    /// The series with piece k = (`times[k]`, `conditions[k]`).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for no piece, lengths that differ (`condition_times`), a
    /// non-finite or decreasing time, or invalid conditions.
    pub fn new(times: Vec<f64>, conditions: Vec<Conditions>) -> Result<Self> {
        check::at_least("condition_times (number of pieces)", times.len(), 1)?;
        if conditions.len() != times.len() {
            return Err(Error::invalid(
                "conditions",
                format!("{} pieces", conditions.len()),
                format!("{} pieces, one per entry of condition_times", times.len()),
            ));
        }
        for (k, &t) in times.iter().enumerate() {
            check::finite("condition_times", t)?;
            if k > 0 && t < times[k - 1] {
                return Err(Error::invalid(
                    "condition_times",
                    t,
                    format!(
                        "a time >= {}, the previous piece's (non-decreasing)",
                        times[k - 1]
                    ),
                ));
            }
        }
        for c in &conditions {
            c.validate()?;
        }
        Ok(ConditionSeries { times, conditions })
    }

    /// Conditions that never change.
    ///
    /// # Errors
    /// As [`ConditionSeries::new`].
    pub fn constant(conditions: Conditions) -> Result<Self> {
        ConditionSeries::new(vec![0.0], vec![conditions])
    }

    /// Number of pieces.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Never true (a series has at least one piece).
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The piece in force at `time_s`: the last whose time is ≤ `time_s` + 10⁻⁹ s, or the first
    /// when none is.
    pub fn piece_at(&self, time_s: f64) -> usize {
        let x = time_s + TIME_TOLERANCE_S;
        self.times.partition_point(|&t| t <= x).saturating_sub(1)
    }

    /// The conditions of piece `k` (panics for `k` ≥ [`len`](ConditionSeries::len)).
    pub fn conditions(&self, k: usize) -> Conditions {
        self.conditions[k]
    }
}

/// Pools of simulated message delays, one per distinct network condition, and the seeded
/// generator that draws from them.
#[derive(Debug, Clone)]
pub struct DelayPools {
    pub(super) pools: Vec<Vec<f64>>,
    pub(super) piece_pool: Vec<Option<usize>>,
    rng: Rng,
}

impl DelayPools {
    /// `pools[p]` holds the delays (s) of one condition; `piece_pool[k]` names the pool of the
    /// series' piece k (`None`: a piece no step of the run falls in). Draws use a generator
    /// seeded with `seed`.
    ///
    /// A pool may be empty here (e.g. no simulated delay of a condition stayed within the bound);
    /// a session whose condition piece uses an empty pool is refused by
    /// [`PlatoonSession::new`](super::PlatoonSession::new), naming the condition.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a delay that is not a finite number ≥ 0 (`delay_pools`),
    /// or a pool index out of range (`piece_pools`).
    pub fn new(pools: Vec<Vec<f64>>, piece_pool: Vec<Option<usize>>, seed: u64) -> Result<Self> {
        for pool in &pools {
            for &d in pool {
                check::non_negative("delay_pools", d)?;
            }
        }
        for p in piece_pool.iter().flatten() {
            if *p >= pools.len() {
                return Err(Error::invalid(
                    "piece_pools",
                    p,
                    format!("a pool index in [0, {}) or None", pools.len()),
                ));
            }
        }
        Ok(DelayPools {
            pools,
            piece_pool,
            rng: rng(seed),
        })
    }

    /// Fills `out` with delays drawn uniformly (with replacement) from the pool of `piece`.
    pub(super) fn draw(&mut self, piece: usize, time_s: f64, out: &mut [f64]) -> Result<()> {
        let Some(Some(p)) = self.piece_pool.get(piece).copied() else {
            return Err(Error::invalid(
                "time_s",
                time_s,
                format!("a time in a condition piece with a delay pool (piece {piece} has none)"),
            ));
        };
        let pool = &self.pools[p];
        if pool.is_empty() {
            return Err(Error::invalid(
                "delay_pools",
                format!("an empty pool for piece {piece}"),
                "at least one delay in the pool of every condition piece a step falls in",
            ));
        }
        for d in out {
            *d = pool[self.rng.random_range(0..pool.len())];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_profile_interpolates_and_holds_its_ends() {
        let p = SpeedProfile::new(vec![(8.0, 7.5), (14.0, 10.0), (20.0, 4.0)]).unwrap();
        assert_eq!(p.speed_at(0.0), 7.5);
        assert_eq!(p.speed_at(8.0), 7.5);
        assert_eq!(p.speed_at(11.0), 7.5 + 2.5 * 3.0 / 6.0);
        assert_eq!(p.speed_at(14.0), 10.0);
        assert_eq!(p.speed_at(17.0), 7.0);
        assert_eq!(p.speed_at(100.0), 4.0);
    }
}
