//! The message channel of a cooperative platoon: state beacons and emergency-brake messages
//! from each vehicle to its follower, each delivered after its own delay.
//!
//! Timing is discrete, like the simulation that drives it: a message sent at step time `t` with
//! delay `δ` is seen at the first step whose time is ≥ `t + δ` (so `δ = 0` is seen in the same
//! step, and a message is seen at most one step late). Messages can overtake each other; a
//! follower keeps the delivered beacon with the latest send time.
//!
//! Only the follower of a vehicle listens to it (a predecessor-following topology): beacons and
//! emergency messages of vehicle `j` are for vehicle `j + 1`.
//!
//! A delay of `f64::INFINITY` is a lost message: it is dropped when sent. Memory per link stays bounded: a beacon in flight that is older than the
//! delivered latest can never be used and is dropped at the next delivery, and at most
//! [`MAX_IN_FLIGHT`] messages of each kind wait on a link (a message sent while that many wait
//! is lost, as in a full transmit queue; losing a message never weakens IDC's message-age
//! guard, which assumes nothing about delivery).

/// A vehicle's broadcast state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beacon {
    /// Step time at which the state was sampled and sent, s.
    pub sent_s: f64,
    /// Front-bumper position, m.
    pub position: f64,
    /// Speed, m/s.
    pub speed: f64,
    /// Acceleration, m/s².
    pub acceleration: f64,
}

#[derive(Debug, Clone, Default)]
struct Link {
    beacons_in_flight: Vec<(f64, Beacon)>,
    latest_beacon: Option<Beacon>,
    /// (delivery time, send time) of emergency messages in flight.
    emergencies_in_flight: Vec<(f64, f64)>,
    /// Step time at which the latest emergency message was seen.
    last_emergency_seen_s: Option<f64>,
}

/// Messages in flight and delivered, for a platoon of `n` vehicles.
#[derive(Debug, Clone, Default)]
pub struct Channel {
    links: Vec<Link>,
}

/// Most messages of one kind (beacons, emergency messages) in flight on one link: 4096 steps,
/// 41 s of beacons at 0.01 s steps, 410 s at 0.1 s.
pub const MAX_IN_FLIGHT: usize = 4096;

/// Slack on delivery times so that `t + δ` computed in floating point is not missed by one step.
const TIME_SLACK_S: f64 = 1e-9;

impl Channel {
    /// An empty channel for `n` vehicles (n − 1 links).
    pub fn new(n: usize) -> Self {
        Channel {
            links: vec![Link::default(); n.saturating_sub(1)],
        }
    }

    /// Number of vehicles the channel was built for.
    pub fn vehicles(&self) -> usize {
        self.links.len() + 1
    }

    /// Vehicle `sender` broadcasts `beacon` (sent at `beacon.sent_s`), delivered after `delay_s`
    /// (`f64::INFINITY`: lost, never delivered). The last vehicle's beacons have no listener and
    /// are dropped, and so is a beacon older than the delivered latest or one sent while
    /// [`MAX_IN_FLIGHT`] wait.
    pub fn send_beacon(&mut self, sender: usize, beacon: Beacon, delay_s: f64) {
        let at = beacon.sent_s + delay_s;
        let Some(link) = self.links.get_mut(sender) else {
            return;
        };
        let stale = link.latest_beacon.is_some_and(|l| beacon.sent_s < l.sent_s);
        if at.is_finite() && !stale && link.beacons_in_flight.len() < MAX_IN_FLIGHT {
            link.beacons_in_flight.push((at, beacon));
        }
    }

    /// Vehicle `sender` broadcasts an emergency-brake message at `now_s`, delivered after
    /// `delay_s` (`f64::INFINITY`: lost). Dropped, like a beacon, while [`MAX_IN_FLIGHT`] wait.
    pub fn send_emergency(&mut self, sender: usize, now_s: f64, delay_s: f64) {
        let at = now_s + delay_s;
        if let Some(link) = self.links.get_mut(sender) {
            if at.is_finite() && link.emergencies_in_flight.len() < MAX_IN_FLIGHT {
                link.emergencies_in_flight.push((at, now_s));
            }
        }
    }

    /// Delivers every message due by `now_s`, and drops the beacons in flight that are older
    /// than the latest delivered one (they could never be used).
    pub fn deliver(&mut self, now_s: f64) {
        let due = now_s + TIME_SLACK_S * now_s.abs().max(1.0);
        for link in &mut self.links {
            let mut latest = link.latest_beacon;
            for (at, b) in &link.beacons_in_flight {
                if *at <= due && latest.is_none_or(|l| b.sent_s >= l.sent_s) {
                    latest = Some(*b);
                }
            }
            link.latest_beacon = latest;
            let newest_sent = latest.map_or(f64::NEG_INFINITY, |l| l.sent_s);
            link.beacons_in_flight
                .retain(|(at, b)| *at > due && b.sent_s >= newest_sent);
            let before = link.emergencies_in_flight.len();
            link.emergencies_in_flight.retain(|(at, _)| *at > due);
            if link.emergencies_in_flight.len() < before {
                link.last_emergency_seen_s = Some(now_s);
            }
        }
    }

    /// Delivers the messages due by `now_s` to `receiver` only (for a relay sent with zero delay
    /// within a step).
    pub fn deliver_to(&mut self, receiver: usize, now_s: f64) {
        let due = now_s + TIME_SLACK_S * now_s.abs().max(1.0);
        let Some(link) = receiver.checked_sub(1).and_then(|j| self.links.get_mut(j)) else {
            return;
        };
        let before = link.emergencies_in_flight.len();
        link.emergencies_in_flight.retain(|(at, _)| *at > due);
        if link.emergencies_in_flight.len() < before {
            link.last_emergency_seen_s = Some(now_s);
        }
    }

    /// The delivered beacon with the latest send time from the predecessor of `receiver ≥ 1`.
    pub fn latest_beacon(&self, receiver: usize) -> Option<Beacon> {
        self.links.get(receiver.checked_sub(1)?)?.latest_beacon
    }

    /// The step time at which `receiver ≥ 1` last saw an emergency message from its predecessor.
    pub fn last_emergency_seen(&self, receiver: usize) -> Option<f64> {
        self.links
            .get(receiver.checked_sub(1)?)?
            .last_emergency_seen_s
    }

    /// Forgets every message.
    pub fn reset(&mut self) {
        for link in &mut self.links {
            *link = Link::default();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beacon(t: f64, x: f64) -> Beacon {
        Beacon {
            sent_s: t,
            position: x,
            speed: 1.0,
            acceleration: 0.0,
        }
    }

    #[test]
    fn delivery_waits_for_the_delay_and_keeps_the_newest() {
        let mut ch = Channel::new(2);
        ch.send_beacon(0, beacon(0.0, 10.0), 0.25);
        ch.send_beacon(0, beacon(0.1, 11.0), 0.05);
        ch.deliver(0.1);
        assert_eq!(ch.latest_beacon(1), None);
        ch.deliver(0.2);
        assert_eq!(ch.latest_beacon(1).unwrap().position, 11.0);
        // The older beacon arrives later; it does not replace the newer one.
        ch.deliver(0.3);
        assert_eq!(ch.latest_beacon(1).unwrap().position, 11.0);
        // The last vehicle's beacons have no listener.
        ch.send_beacon(1, beacon(0.3, 0.0), 0.0);
        assert_eq!(ch.latest_beacon(2), None);
    }

    #[test]
    fn lost_messages_are_never_delivered_and_do_not_pile_up() {
        let mut ch = Channel::new(2);
        for k in 0..10_000 {
            let t = k as f64 * 0.01;
            ch.send_beacon(0, beacon(t, t), f64::INFINITY);
            ch.send_emergency(0, t, f64::INFINITY);
            ch.deliver(t);
        }
        assert_eq!(ch.latest_beacon(1), None);
        assert_eq!(ch.last_emergency_seen(1), None);
        assert!(ch.links[0].beacons_in_flight.is_empty());
        assert!(ch.links[0].emergencies_in_flight.is_empty());
    }

    #[test]
    fn beacons_overtaken_by_a_newer_delivery_are_dropped_and_the_queue_is_bounded() {
        let mut ch = Channel::new(2);
        // Sent at 0 with 10 s of delay, overtaken by the beacon sent at 0.1 with none.
        ch.send_beacon(0, beacon(0.0, 1.0), 10.0);
        ch.send_beacon(0, beacon(0.1, 2.0), 0.0);
        ch.deliver(0.1);
        assert_eq!(ch.latest_beacon(1).unwrap().position, 2.0);
        assert!(ch.links[0].beacons_in_flight.is_empty());
        ch.deliver(10.0);
        assert_eq!(ch.latest_beacon(1).unwrap().position, 2.0);
        // Every beacon a day late: the queue stops at MAX_IN_FLIGHT, and what waits arrives.
        for k in 0..2 * MAX_IN_FLIGHT {
            let t = 1.0 + k as f64 * 0.01;
            ch.send_beacon(0, beacon(t, t), 86_400.0);
            ch.deliver(t);
        }
        assert_eq!(ch.links[0].beacons_in_flight.len(), MAX_IN_FLIGHT);
        ch.deliver(1.0 + 86_400.0);
        assert_eq!(ch.latest_beacon(1).unwrap().sent_s, 1.0);
        assert_eq!(ch.links[0].beacons_in_flight.len(), MAX_IN_FLIGHT - 1);
        // So does an emergency message's queue.
        for k in 0..2 * MAX_IN_FLIGHT {
            ch.send_emergency(0, k as f64, 1e6);
        }
        assert_eq!(ch.links[0].emergencies_in_flight.len(), MAX_IN_FLIGHT);
    }

    #[test]
    fn emergency_is_seen_once_its_delay_has_passed() {
        let mut ch = Channel::new(3);
        ch.send_emergency(1, 1.0, 0.15);
        ch.deliver(1.1);
        assert_eq!(ch.last_emergency_seen(2), None);
        ch.deliver(1.2);
        assert_eq!(ch.last_emergency_seen(2), Some(1.2));
        assert_eq!(ch.last_emergency_seen(1), None);
        // A zero delay is seen in the step it is sent.
        ch.send_emergency(0, 1.3, 0.0);
        ch.deliver(1.3);
        assert_eq!(ch.last_emergency_seen(1), Some(1.3));
    }
}
