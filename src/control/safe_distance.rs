//! The safe inter-vehicle distance of the paper's eq. (safetyDistance), with a standstill margin
//! (DESIGN §8).

use crate::error::{check, Result};

/// The safe distance S between a follower and its predecessor.
///
/// ```text
/// S = max(s0,  v_f²/(2 b_f) + D·v_f − v_p²/(2 b_p) + s0)
/// ```
///
/// v_f, v_p: follower and predecessor speeds (m/s); b_f, b_p: their maximum braking
/// decelerations (m/s², positive); D: the reaction delay (s), normally the delay bound at the
/// road's violation probability; s0: the standstill margin (m).
///
/// If the predecessor starts braking at b_p and the follower keeps its speed for D and then
/// brakes at b_f, the follower stops at least s0 behind the predecessor's stopping point. With
/// b_f ≤ b_p the closing speed never falls while both move, so the smallest gap is the final
/// one and S also keeps every intermediate gap ≥ s0; with b_f > b_p it does not (the gap can
/// close before both stop), which is why IDC additionally checks the whole braking manoeuvre.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for a negative or non-finite speed or delay, a
/// non-positive deceleration, or a negative standstill margin.
///
/// # Examples
/// ```
/// use _core::control::safe_distance;
/// // Equal speeds and decelerations: S = D·v + s0.
/// let s = safe_distance(20.0, 20.0, 0.1, 6.0, 6.0, 2.0).unwrap();
/// assert!((s - 4.0).abs() < 1e-12);
/// ```
pub fn safe_distance(
    v_follower: f64,
    v_predecessor: f64,
    delay_s: f64,
    b_follower: f64,
    b_predecessor: f64,
    standstill_m: f64,
) -> Result<f64> {
    Ok(BrakingPair {
        v_follower: check::non_negative("v_follower", v_follower)?,
        v_predecessor: check::non_negative("v_predecessor", v_predecessor)?,
        delay_s: check::non_negative("delay_s", delay_s)?,
        b_follower: check::positive("b_follower", b_follower)?,
        b_predecessor: check::positive("b_predecessor", b_predecessor)?,
        standstill_m: check::non_negative("standstill_m", standstill_m)?,
    }
    .safe_distance_unchecked())
}

/// A follower and its predecessor as [`safe_distance`] sees them: its arguments, for callers
/// that validated them once and evaluate often.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakingPair {
    /// Follower speed v_f, m/s, finite ≥ 0.
    pub v_follower: f64,
    /// Predecessor speed v_p, m/s, finite ≥ 0.
    pub v_predecessor: f64,
    /// Reaction delay D, s, finite ≥ 0.
    pub delay_s: f64,
    /// Follower's maximum braking deceleration b_f, m/s², > 0.
    pub b_follower: f64,
    /// Predecessor's maximum braking deceleration b_p, m/s², > 0.
    pub b_predecessor: f64,
    /// Standstill margin s0, m, finite ≥ 0.
    pub standstill_m: f64,
}

impl BrakingPair {
    /// S of [`safe_distance`] without its argument checks (the fields must be in the ranges
    /// their documentation gives): max(s0, v_f²/(2 b_f) + D·v_f − v_p²/(2 b_p) + s0).
    pub fn safe_distance_unchecked(&self) -> f64 {
        let (v_f, v_p, s0) = (self.v_follower, self.v_predecessor, self.standstill_m);
        let s = v_f * v_f / (2.0 * self.b_follower) + self.delay_s * v_f
            - v_p * v_p / (2.0 * self.b_predecessor)
            + s0;
        s.max(s0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_cases() {
        // 20²/12 + 0.5·20 − 10²/16 + 2 = 33.333… + 10 − 6.25 + 2
        let s = safe_distance(20.0, 10.0, 0.5, 6.0, 8.0, 2.0).unwrap();
        assert!((s - (400.0 / 12.0 + 10.0 - 6.25 + 2.0)).abs() < 1e-12);
        // A much faster predecessor: the formula goes negative, S is held at s0.
        assert_eq!(safe_distance(5.0, 30.0, 0.1, 6.0, 6.0, 2.0).unwrap(), 2.0);
        // Standstill: S = s0.
        assert_eq!(safe_distance(0.0, 0.0, 1.0, 6.0, 6.0, 3.0).unwrap(), 3.0);
        // The paper's stability case: 7.5 m/s each, S = 11.5 m needs D·7.5 = 9.5 m with s0 = 2.
        let s = safe_distance(7.5, 7.5, 9.5 / 7.5, 6.0, 6.0, 2.0).unwrap();
        assert!((s - 11.5).abs() < 1e-12);
    }

    #[test]
    fn invalid_arguments_are_named() {
        let e = safe_distance(-1.0, 1.0, 0.1, 6.0, 6.0, 2.0).unwrap_err();
        assert!(e.to_string().starts_with("v_follower = -1"));
        assert!(safe_distance(1.0, 1.0, 0.1, 0.0, 6.0, 2.0).is_err());
        assert!(safe_distance(1.0, 1.0, 0.1, 6.0, -6.0, 2.0).is_err());
        assert!(safe_distance(1.0, 1.0, f64::NAN, 6.0, 6.0, 2.0).is_err());
        assert!(safe_distance(1.0, 1.0, 0.1, 6.0, 6.0, -0.1).is_err());
    }
}
