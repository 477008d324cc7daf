//! The message channel of a cooperative platoon: state beacons and emergency-brake messages
//! from each vehicle to its follower, each delivered after its own delay.
//!
//! Timing is discrete, like the simulation that drives it: a message sent at step time `t` with
//! delay `δ` is seen at the first step whose time is ≥ `t + δ` (so a beacon with `δ = 0` is seen
//! in the same step, and a message is seen at most one step late). An emergency-brake message
//! is the product of a decision taken at `t`, which the other decisions of that step cannot
//! know: it is seen at the first step after `t` at or after its arrival, so a reaction to it
//! takes at least one step. Messages can overtake each other; a
//! follower keeps the delivered beacon with the latest send time.
//!
//! Beacons are for the follower only (a predecessor-following topology): those of vehicle `j`
//! are for vehicle `j + 1`. Emergency-brake messages go where the network takes them
//! ([`EmergencyRouting`]): to the follower, to every vehicle behind in one broadcast (cellular
//! V2V), or hop by hop down the platoon (the mmWave chain), each receiver seeing the message at
//! its own arrival time.
//!
//! A delay of `f64::INFINITY` is a lost message: it is dropped when sent. Memory per link stays bounded: a beacon in flight that is older than the
//! delivered latest can never be used and is dropped at the next delivery, and at most
//! [`MAX_IN_FLIGHT`] messages of each kind wait on a link (a message sent while that many wait
//! is lost, as in a full transmit queue; losing a message never weakens IDC's message-age
//! guard, which assumes nothing about delivery).

/// How an emergency-brake message of vehicle `i` reaches the vehicles behind it, given the
/// step's per-vehicle delays `e` (`emergency_delays_s`: vehicle j's one-hop transmission to
/// j + 1) and `r` (`emergency_receive_delays_s`: vehicle k's reception of a broadcast).
///
/// ```text
/// Follower:   i → i+1 after e[i]
/// Broadcast:  i → k after r[k], every k > i        (lost for all if e[i] = +inf: not sent)
/// Relay:      i → k after e[i] + e[i+1] + … + e[k−1] (a lost hop, +inf, ends the chain)
/// ```
///
/// A relay is the radio's, on arrival, inside the step: it does not wait for the relaying
/// vehicle's next decision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EmergencyRouting {
    /// To the follower only; a braking follower passes it on at its own decision (the
    /// predecessor-following chain of before).
    #[default]
    Follower,
    /// One transmission reaches every vehicle behind, each with its own delay (cellular V2V).
    Broadcast,
    /// Relayed hop by hop, each hop with its one-hop delay (the mmWave chain).
    Relay,
}

crate::named_choices!(EmergencyRouting, "emergency_routing", {
    Follower => "follower",
    Broadcast => "broadcast",
    Relay => "relay",
});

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
        self.emergency_to(sender + 1, now_s, delay_s);
    }

    /// Vehicle `sender` sends an emergency-brake message at `now_s`, routed by `routing` with
    /// the step's delays `hop_delays_s` (e) and `receive_delays_s` (r), one per vehicle or empty
    /// for all zero ([`EmergencyRouting`]). Each receiver sees it at the first step after
    /// `now_s` at or after its arrival.
    pub fn send_emergency_routed(
        &mut self,
        sender: usize,
        now_s: f64,
        routing: EmergencyRouting,
        hop_delays_s: &[f64],
        receive_delays_s: &[f64],
    ) {
        let e = |j: usize| hop_delays_s.get(j).copied().unwrap_or(0.0);
        let n = self.vehicles();
        match routing {
            EmergencyRouting::Follower => self.send_emergency(sender, now_s, e(sender)),
            EmergencyRouting::Broadcast => {
                if e(sender).is_finite() {
                    for k in sender + 1..n {
                        let r = receive_delays_s.get(k).copied().unwrap_or(0.0);
                        self.emergency_to(k, now_s, r);
                    }
                }
            }
            EmergencyRouting::Relay => {
                let mut arrival = 0.0;
                for k in sender + 1..n {
                    arrival += e(k - 1);
                    if !arrival.is_finite() {
                        break;
                    }
                    self.emergency_to(k, now_s, arrival);
                }
            }
        }
    }

    /// An emergency message for `receiver` sent at `now_s`, arriving after `delay_s`.
    fn emergency_to(&mut self, receiver: usize, now_s: f64, delay_s: f64) {
        let at = now_s + delay_s;
        let Some(link) = receiver.checked_sub(1).and_then(|j| self.links.get_mut(j)) else {
            return;
        };
        if at.is_finite() && link.emergencies_in_flight.len() < MAX_IN_FLIGHT {
            link.emergencies_in_flight.push((at, now_s));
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
            if take_due_emergencies(&mut link.emergencies_in_flight, now_s, due) {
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
        if take_due_emergencies(&mut link.emergencies_in_flight, now_s, due) {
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

/// Removes the emergency messages seen at step `now_s` (arrived by `due`, sent at an earlier
/// step); true if there was one.
fn take_due_emergencies(in_flight: &mut Vec<(f64, f64)>, now_s: f64, due: f64) -> bool {
    let before = in_flight.len();
    in_flight.retain(|&(at, sent)| at > due || sent >= now_s);
    in_flight.len() < before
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
    fn broadcast_reaches_each_receiver_after_its_own_delay() {
        let mut ch = Channel::new(4);
        let e = [0.0, 9.0, 9.0, 9.0];
        let r = [9.0, 0.05, 0.25, 0.12];
        ch.send_emergency_routed(0, 1.0, EmergencyRouting::Broadcast, &e, &r);
        let seen = |ch: &Channel| {
            (1..4)
                .map(|k| ch.last_emergency_seen(k))
                .collect::<Vec<_>>()
        };
        ch.deliver(1.1);
        assert_eq!(seen(&ch), vec![Some(1.1), None, None]);
        ch.deliver(1.2);
        assert_eq!(seen(&ch), vec![Some(1.1), None, Some(1.2)]);
        ch.deliver(1.3);
        assert_eq!(seen(&ch), vec![Some(1.1), Some(1.3), Some(1.2)]);
        // A sender whose transmission is lost reaches nobody; a lost reception only its receiver.
        let mut ch = Channel::new(3);
        ch.send_emergency_routed(0, 0.0, EmergencyRouting::Broadcast, &[f64::INFINITY], &[]);
        ch.deliver(100.0);
        assert_eq!(seen(&ch)[..2], [None, None]);
        ch.send_emergency_routed(
            0,
            0.0,
            EmergencyRouting::Broadcast,
            &[],
            &[0.0, f64::INFINITY, 0.0],
        );
        ch.deliver(100.1);
        assert_eq!(seen(&ch)[..2], [None, Some(100.1)]);
    }

    #[test]
    fn relay_arrives_after_the_sum_of_the_hops_and_stops_at_a_lost_hop() {
        let mut ch = Channel::new(5);
        let e = [0.002, 0.003, 0.004, 0.005, 0.0];
        ch.send_emergency_routed(0, 1.0, EmergencyRouting::Relay, &e, &[]);
        let link = |ch: &Channel, k: usize| ch.links[k - 1].emergencies_in_flight.clone();
        // Arrivals 1.002, 1.005, 1.009, 1.014: the partial sums of the hops.
        for (k, sum) in [(1, 0.002), (2, 0.005), (3, 0.009), (4, 0.014)] {
            let got = link(&ch, k);
            assert_eq!(got.len(), 1);
            assert!((got[0].0 - (1.0 + sum)).abs() < 1e-12, "{k}: {got:?}");
        }
        ch.deliver(1.01);
        assert_eq!(ch.last_emergency_seen(3), Some(1.01));
        assert_eq!(ch.last_emergency_seen(4), None);
        let mut ch = Channel::new(4);
        ch.send_emergency_routed(
            0,
            0.0,
            EmergencyRouting::Relay,
            &[0.0, f64::INFINITY, 0.0],
            &[],
        );
        ch.deliver(1e6);
        assert_eq!(ch.last_emergency_seen(1), Some(1e6));
        assert_eq!(
            (ch.last_emergency_seen(2), ch.last_emergency_seen(3)),
            (None, None)
        );
        // Zero hops: the whole platoon behind the sender sees it at the next step.
        let mut ch = Channel::new(4);
        ch.send_emergency_routed(1, 2.0, EmergencyRouting::Relay, &[], &[]);
        ch.deliver(2.0);
        assert_eq!(ch.last_emergency_seen(3), None);
        ch.deliver(2.1);
        assert_eq!(ch.last_emergency_seen(1), None);
        assert_eq!(ch.last_emergency_seen(3), Some(2.1));
        assert_eq!(
            "relay".parse::<EmergencyRouting>().unwrap(),
            EmergencyRouting::Relay
        );
        assert!("bus".parse::<EmergencyRouting>().is_err());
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
        // A zero delay is seen at the next step, never in the step of the decision that sent it.
        ch.send_emergency(0, 1.3, 0.0);
        ch.deliver(1.3);
        assert_eq!(ch.last_emergency_seen(1), None);
        ch.deliver(1.4);
        assert_eq!(ch.last_emergency_seen(1), Some(1.4));
    }
}
