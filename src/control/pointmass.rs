//! A ballistic point-mass platoon: the test bed of the controllers (SUMO stays the environment
//! of every experiment).
//!
//! Each vehicle is a point with a length. A step of `dt` with commanded speed v' moves a vehicle
//! at the constant acceleration (v' − v)/dt:
//!
//! ```text
//! x ← x + (v + v')/2 · dt,   v ← v',   a ← (v' − v)/dt
//! ```
//!
//! which is exact for the piecewise-constant accelerations the controllers command (v' ≥ 0, so
//! no vehicle reverses within a step). This is SUMO's ballistic update.

use super::{Conditions, Controller, Decision, EmergencyRouting, StepInput};
use crate::error::{check, Error, Result};

/// A platoon of point masses, leader first.
#[derive(Debug, Clone, PartialEq)]
pub struct PointMassPlatoon {
    /// Front-bumper positions, m.
    pub positions: Vec<f64>,
    /// Speeds, m/s.
    pub speeds: Vec<f64>,
    /// Accelerations over the last step, m/s².
    pub accelerations: Vec<f64>,
    /// Lengths, m.
    pub lengths: Vec<f64>,
    /// Simulation time, s.
    pub time_s: f64,
}

impl PointMassPlatoon {
    /// `n` vehicles of length `length_m` at speed `speed`, separated by bumper-to-bumper `gaps`
    /// (one per follower), the leader's front bumper at 0.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for n = 0, a gap count other than n − 1, a negative gap or
    /// speed, or a non-positive length.
    pub fn new(n: usize, speed: f64, gaps: &[f64], length_m: f64) -> Result<Self> {
        check::at_least("n_vehicles", n, 1)?;
        check::non_negative("speed", speed)?;
        check::positive("length_m", length_m)?;
        if gaps.len() != n - 1 {
            return Err(Error::invalid(
                "gaps",
                format!("{} gaps", gaps.len()),
                format!("{} gaps (one per follower)", n - 1),
            ));
        }
        let mut positions = vec![0.0; n];
        for (i, &g) in gaps.iter().enumerate() {
            check::non_negative("gaps", g)?;
            positions[i + 1] = positions[i] - length_m - g;
        }
        Ok(PointMassPlatoon {
            positions,
            speeds: vec![speed; n],
            accelerations: vec![0.0; n],
            lengths: vec![length_m; n],
            time_s: 0.0,
        })
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True for an empty platoon (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Bumper-to-bumper gaps of the followers, m (negative: the vehicles overlap, a collision).
    pub fn gaps(&self) -> Vec<f64> {
        (1..self.len())
            .map(|i| self.positions[i - 1] - self.lengths[i - 1] - self.positions[i])
            .collect()
    }

    /// Moves every vehicle one step of `dt_s` at its commanded speed (see the module formula).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a wrong number of speeds, a negative or non-finite speed,
    /// or a non-positive step.
    pub fn advance(&mut self, speeds: &[f64], dt_s: f64) -> Result<()> {
        check::positive("dt_s", dt_s)?;
        if speeds.len() != self.len() {
            return Err(Error::invalid(
                "speeds",
                format!("{} speeds", speeds.len()),
                format!("{} speeds (one per vehicle)", self.len()),
            ));
        }
        for &v in speeds {
            check::non_negative("speeds", v)?;
        }
        for (i, &v_new) in speeds.iter().enumerate() {
            let v = self.speeds[i];
            self.positions[i] += 0.5 * (v + v_new) * dt_s;
            self.accelerations[i] = (v_new - v) / dt_s;
            self.speeds[i] = v_new;
        }
        self.time_s += dt_s;
        Ok(())
    }

    /// One closed-loop step: the controller decides from the current state, the leader takes
    /// `leader_speed` (its profile), every follower its commanded speed.
    ///
    /// Empty delay or flag slices mean zeros / no emergency (as in [`StepInput`]).
    ///
    /// # Errors
    /// The controller's errors; [`Error::InvalidParameter`] for a negative `leader_speed`.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        controller: &mut dyn Controller,
        dt_s: f64,
        conditions: Conditions,
        leader_speed: f64,
        beacon_delays_s: &[f64],
        emergency: &[bool],
        emergency_delays_s: &[f64],
    ) -> Result<Decision> {
        check::non_negative("leader_speed", leader_speed)?;
        let input = StepInput {
            positions: &self.positions,
            speeds: &self.speeds,
            accelerations: &self.accelerations,
            lengths: &self.lengths,
            time_s: self.time_s,
            dt_s,
            conditions,
            beacon_delays_s,
            emergency,
            emergency_delays_s,
            emergency_routing: EmergencyRouting::Follower,
            emergency_receive_delays_s: &[],
        };
        let decision = controller.step(&input)?;
        let mut speeds = decision.speed.clone();
        speeds[0] = leader_speed;
        self.advance(&speeds, dt_s)?;
        Ok(decision)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ballistic_update_and_gaps() {
        let mut p = PointMassPlatoon::new(3, 10.0, &[5.0, 6.0], 4.0).unwrap();
        assert_eq!(p.gaps(), vec![5.0, 6.0]);
        p.advance(&[10.0, 8.0, 10.0], 1.0).unwrap();
        // Follower 1 slows from 10 to 8 m/s in 1 s: it moves 9 m, so its gap grows by 1 m.
        assert_eq!(p.gaps(), vec![6.0, 5.0]);
        assert_eq!(p.accelerations, vec![0.0, -2.0, 0.0]);
        assert!(PointMassPlatoon::new(3, 10.0, &[5.0], 4.0).is_err());
        assert!(p.advance(&[1.0, -1.0, 1.0], 0.1).is_err());
    }
}
