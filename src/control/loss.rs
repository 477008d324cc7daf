//! Message losses on top of the drawn delays: a two-state Gilbert–Elliott channel per vehicle
//! and timed outages. A lost message gets the delay `f64::INFINITY` (never delivered, see
//! [`super::comm`]); the controllers need nothing else to know about losses.
//!
//! Gilbert–Elliott: each vehicle's radio is in a good (G) or bad (B) state, a two-state Markov
//! chain advanced once per step; in a state a message is lost independently with that state's
//! loss probability.
//!
//! ```text
//! P(G→B) = p_gb,  P(B→G) = p_bg,   P(lost | G) = l_G,  P(lost | B) = l_B
//! π_B = p_gb / (p_gb + p_bg)        (stationary share of bad steps; 0 if p_gb = p_bg = 0)
//! long-run loss rate = (1 − π_B)·l_G + π_B·l_B
//! mean burst (stay in B) = 1/p_bg steps
//! ```
//!
//! A vehicle's state applies to the messages it transmits (its beacon, its emergency message
//! to its follower, each relay hop it sends) and, for a broadcast, to its own reception of it.
//! The first step's states are drawn from the stationary distribution, so the loss rate is the
//! long-run rate from the first step on.
//!
//! An [`Outage`] silences the transmitters of the vehicles it names from `start_s` for
//! `duration_s`: every message they send in the window is lost.

use rand::Rng as _;

use crate::error::{check, Error, Result};
use crate::rng::{rng, Rng};

use super::session::TIME_TOLERANCE_S;

/// The parameters of a two-state Gilbert–Elliott loss channel (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GilbertElliott {
    /// Probability per step of going from the good to the bad state, in [0, 1].
    pub p_good_to_bad: f64,
    /// Probability per step of going from the bad to the good state, in [0, 1].
    pub p_bad_to_good: f64,
    /// Loss probability of a message sent in the good state, in [0, 1].
    pub loss_good: f64,
    /// Loss probability of a message sent in the bad state, in [0, 1].
    pub loss_bad: f64,
}

impl GilbertElliott {
    /// A checked channel.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field (`loss p_good_to_bad`, …) for a value that
    /// is not a probability in [0, 1].
    ///
    /// # Examples
    /// ```
    /// use _core::control::GilbertElliott;
    /// let ge = GilbertElliott::new(0.01, 0.1, 0.0, 0.5)?;
    /// // π_B = 0.01/0.11; loss = π_B · 0.5
    /// assert!((ge.stationary_loss() - 0.5 / 11.0).abs() < 1e-12);
    /// # Ok::<(), _core::Error>(())
    /// ```
    pub fn new(
        p_good_to_bad: f64,
        p_bad_to_good: f64,
        loss_good: f64,
        loss_bad: f64,
    ) -> Result<Self> {
        let ge = GilbertElliott {
            p_good_to_bad,
            p_bad_to_good,
            loss_good,
            loss_bad,
        };
        ge.validate()?;
        Ok(ge)
    }

    /// Checks every field (see [`GilbertElliott::new`]).
    ///
    /// # Errors
    /// As [`GilbertElliott::new`].
    pub fn validate(&self) -> Result<()> {
        check::in_closed("loss p_good_to_bad", self.p_good_to_bad, 0.0, 1.0)?;
        check::in_closed("loss p_bad_to_good", self.p_bad_to_good, 0.0, 1.0)?;
        check::in_closed("loss loss_good", self.loss_good, 0.0, 1.0)?;
        check::in_closed("loss loss_bad", self.loss_bad, 0.0, 1.0)?;
        Ok(())
    }

    /// The stationary probability π_B of the bad state (0 when neither transition can happen:
    /// the chain stays in the good state it starts in).
    pub fn stationary_bad(&self) -> f64 {
        let s = self.p_good_to_bad + self.p_bad_to_good;
        if s == 0.0 {
            0.0
        } else {
            self.p_good_to_bad / s
        }
    }

    /// The long-run share of lost messages, (1 − π_B)·l_G + π_B·l_B.
    pub fn stationary_loss(&self) -> f64 {
        let pb = self.stationary_bad();
        (1.0 - pb) * self.loss_good + pb * self.loss_bad
    }
}

/// Gilbert–Elliott states of every vehicle of a platoon and the seeded generator that moves
/// them and draws the losses (module docs).
#[derive(Debug, Clone)]
pub struct LossChannel {
    model: GilbertElliott,
    bad: Vec<bool>,
    rng: Rng,
}

impl LossChannel {
    /// A channel of `model`, drawing from a generator seeded with `seed`. It holds no vehicle
    /// until the first [`advance`](LossChannel::advance).
    pub fn new(model: GilbertElliott, seed: u64) -> Self {
        LossChannel {
            model,
            bad: Vec::new(),
            rng: rng(seed),
        }
    }

    /// The channel's parameters.
    pub fn model(&self) -> &GilbertElliott {
        &self.model
    }

    /// One step for `vehicles` vehicles: every existing state makes one transition, and
    /// vehicles not seen before (the first step, a platoon that grew) start in a state drawn
    /// from the stationary distribution. A platoon that shrank keeps the states of its first
    /// `vehicles`.
    pub fn advance(&mut self, vehicles: usize) {
        let m = self.model;
        for bad in &mut self.bad {
            let flip = if *bad {
                m.p_bad_to_good
            } else {
                m.p_good_to_bad
            };
            if self.rng.random::<f64>() < flip {
                *bad = !*bad;
            }
        }
        self.bad.truncate(vehicles);
        let pb = m.stationary_bad();
        while self.bad.len() < vehicles {
            let b = self.rng.random::<f64>() < pb;
            self.bad.push(b);
        }
    }

    /// Whether vehicle `i` is in the bad state (false for a vehicle not yet seen).
    pub fn is_bad(&self, i: usize) -> bool {
        self.bad.get(i).copied().unwrap_or(false)
    }

    /// Loses each message `delays_s[i]` (sets it to `f64::INFINITY`) with the loss probability
    /// of vehicle i's state; one independent draw per entry.
    pub fn drop_lost(&mut self, delays_s: &mut [f64]) {
        for (i, d) in delays_s.iter_mut().enumerate() {
            let p = if self.is_bad(i) {
                self.model.loss_bad
            } else {
                self.model.loss_good
            };
            // p = 0 draws nothing: a lossless channel leaves the generator where it was.
            if p > 0.0 && self.rng.random::<f64>() < p {
                *d = f64::INFINITY;
            }
        }
    }
}

/// An outage: the transmitters of `vehicles` (platoon indices, leader 0; `None`: every
/// vehicle) are silent from `start_s` for `duration_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Outage {
    /// Start, s (finite).
    pub start_s: f64,
    /// Length, s, > 0.
    pub duration_s: f64,
    /// The silenced vehicles; `None`: all.
    pub vehicles: Option<Vec<usize>>,
}

impl Outage {
    /// Checks the fields for a platoon of `n` vehicles.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite `start_s` (`outage start_s`), a `duration_s`
    /// that is not a finite number > 0, or a vehicle index ≥ `n` (`outage vehicles`).
    pub fn validate(&self, n: usize) -> Result<()> {
        check::finite("outage start_s", self.start_s)?;
        check::positive("outage duration_s", self.duration_s)?;
        for &v in self.vehicles.iter().flatten() {
            if v >= n {
                return Err(Error::invalid(
                    "outage vehicles",
                    v,
                    format!("a platoon index in [0, {n})"),
                ));
            }
        }
        Ok(())
    }

    /// Whether the outage is in force at `time_s`: start − 10⁻⁹ s ≤ t < start + duration − 10⁻⁹ s
    /// (the tolerance of the session's event times).
    pub fn active_at(&self, time_s: f64) -> bool {
        time_s >= self.start_s - TIME_TOLERANCE_S
            && time_s < self.start_s + self.duration_s - TIME_TOLERANCE_S
    }

    /// Loses the messages `delays_s[i]` of every silenced vehicle i if the outage is in force at
    /// `time_s`.
    pub fn apply(&self, time_s: f64, delays_s: &mut [f64]) {
        if !self.active_at(time_s) {
            return;
        }
        match &self.vehicles {
            None => delays_s.fill(f64::INFINITY),
            Some(vs) => {
                for &v in vs {
                    if let Some(d) = delays_s.get_mut(v) {
                        *d = f64::INFINITY;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_probabilities_are_named() {
        for (args, name) in [
            ((-0.1, 0.5, 0.0, 1.0), "loss p_good_to_bad"),
            ((0.1, 1.5, 0.0, 1.0), "loss p_bad_to_good"),
            ((0.1, 0.5, f64::NAN, 1.0), "loss loss_good"),
            ((0.1, 0.5, 0.0, 2.0), "loss loss_bad"),
        ] {
            match GilbertElliott::new(args.0, args.1, args.2, args.3) {
                Err(Error::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{args:?}: expected {name}, got {other:?}"),
            }
        }
    }

    /// The long-run loss rate matches the stationary rate. Losses are correlated through the
    /// state, so the tolerance comes from the chain's variance: the share of bad steps over T
    /// steps has variance ≈ π_B(1 − π_B)(1 + ρ)/((1 − ρ)T), ρ = 1 − p_gb − p_bg (its lag-one
    /// correlation); the loss share adds the Bernoulli variance l(1 − l)/T. Five standard
    /// deviations.
    #[test]
    fn long_run_loss_rate_is_the_stationary_rate() {
        let ge = GilbertElliott::new(0.02, 0.2, 0.01, 0.6).unwrap();
        let (links, steps) = (4usize, 200_000usize);
        let mut ch = LossChannel::new(ge, 11);
        let mut lost = vec![0usize; links];
        let mut bad = vec![0usize; links];
        let mut d = vec![0.0; links];
        for _ in 0..steps {
            ch.advance(links);
            d.fill(0.0);
            ch.drop_lost(&mut d);
            for i in 0..links {
                lost[i] += usize::from(d[i].is_infinite());
                bad[i] += usize::from(ch.is_bad(i));
            }
        }
        let pb = ge.stationary_bad();
        let rho = 1.0 - ge.p_good_to_bad - ge.p_bad_to_good;
        let t = steps as f64;
        let var_pb = pb * (1.0 - pb) * (1.0 + rho) / ((1.0 - rho) * t);
        let l = ge.stationary_loss();
        let dl = ge.loss_bad - ge.loss_good;
        let var_loss = dl * dl * var_pb + l * (1.0 - l) / t;
        for i in 0..links {
            let share_bad = bad[i] as f64 / t;
            let share_lost = lost[i] as f64 / t;
            assert!(
                (share_bad - pb).abs() < 5.0 * var_pb.sqrt(),
                "link {i}: bad share {share_bad} vs {pb}"
            );
            assert!(
                (share_lost - l).abs() < 5.0 * var_loss.sqrt(),
                "link {i}: loss share {share_lost} vs {l}"
            );
        }
    }

    #[test]
    fn losses_come_in_bursts_of_the_bad_state() {
        // Lossless when good, always lost when bad: runs of losses are stays in the bad state,
        // geometric with mean 1/p_bg.
        let ge = GilbertElliott::new(0.01, 0.25, 0.0, 1.0).unwrap();
        let mut ch = LossChannel::new(ge, 3);
        let (mut runs, mut lost, mut prev) = (0usize, 0usize, false);
        for _ in 0..400_000 {
            ch.advance(1);
            let mut d = [0.0];
            ch.drop_lost(&mut d);
            let now = d[0].is_infinite();
            assert_eq!(now, ch.is_bad(0));
            lost += usize::from(now);
            runs += usize::from(now && !prev);
            prev = now;
        }
        let mean_burst = lost as f64 / runs as f64;
        // ≈ 3000 bursts, each geometric(0.25): sd of the mean ≈ sqrt(12)/sqrt(3000) ≈ 0.063.
        assert!((mean_burst - 4.0).abs() < 5.0 * 0.063, "{mean_burst}");
    }

    #[test]
    fn seeds_repeat_and_a_lossless_channel_loses_nothing() {
        let ge = GilbertElliott::new(0.3, 0.3, 0.2, 0.9).unwrap();
        let run = |seed| {
            let mut ch = LossChannel::new(ge, seed);
            (0..100)
                .map(|_| {
                    ch.advance(3);
                    let mut d = [0.1; 3];
                    ch.drop_lost(&mut d);
                    d
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(1), run(1));
        assert_ne!(run(1), run(2));
        let mut ch = LossChannel::new(GilbertElliott::new(0.5, 0.5, 0.0, 0.0).unwrap(), 0);
        for _ in 0..1000 {
            ch.advance(2);
            let mut d = [0.2, 0.3];
            ch.drop_lost(&mut d);
            assert_eq!(d, [0.2, 0.3]);
        }
    }

    #[test]
    fn an_outage_silences_exactly_its_vehicles_in_its_window() {
        let o = Outage {
            start_s: 2.0,
            duration_s: 1.0,
            vehicles: Some(vec![1, 3]),
        };
        o.validate(4).unwrap();
        assert!(o.validate(3).is_err());
        for (t, expect) in [
            (1.9, [0.1, 0.1, 0.1, 0.1]),
            (2.0 - 1e-10, [0.1, f64::INFINITY, 0.1, f64::INFINITY]),
            (2.99, [0.1, f64::INFINITY, 0.1, f64::INFINITY]),
            (3.0, [0.1, 0.1, 0.1, 0.1]),
        ] {
            let mut d = [0.1; 4];
            o.apply(t, &mut d);
            assert_eq!(d, expect, "t = {t}");
        }
        let all = Outage {
            vehicles: None,
            ..o
        };
        let mut d = [0.1; 4];
        all.apply(2.5, &mut d);
        assert!(d.iter().all(|x| x.is_infinite()));
        assert!(Outage {
            duration_s: 0.0,
            ..all.clone()
        }
        .validate(4)
        .is_err());
    }
}
