//! Discrete-event simulator of the cellular V2V random-access channel (DESIGN §5), the system
//! [`CellularV2V`](crate::network::cellular::CellularV2V) bounds.
//!
//! The medium advances in *medium slots*: an idle slot (σ), a successful transmission (t_s) or a
//! collision (t_c). At the start of each medium slot every backlogged station whose back-off
//! counter is 0 transmits: none → idle slot, one → success, two or more → collision. Every other
//! backlogged station decrements its counter by one at the end of the slot (a busy slot counts as
//! one decrement, as in the model's X). A transmitter that collides moves to the next stage and
//! draws a counter uniform on {0..CW_k}; after a collision at the last stage M the packet is
//! dropped. After a success or a drop the next packet in the FIFO buffer (if any) starts at
//! stage 0 with a fresh counter. Packets arrive as independent Poisson processes of rate λ per
//! station; an arrival to a full buffer (L packets, the one in service included) is dropped; a
//! packet arriving at an empty station starts its back-off at the end of the medium slot in
//! progress (the access residual).
//!
//! Runs of idle slots are skipped in one step: when no backlogged counter is 0, the medium stays
//! idle for min(counters) slots or until the next arrival joins, whichever is first.

use std::collections::VecDeque;

use rand::Rng as _;
use rand_distr::Exp1;

use crate::error::{check, Result};
use crate::network::cellular::{contention_windows, CellularParams};
use crate::rng::rng;

/// Largest number of delivered packets one call may ask for (memory guard: 8 bytes each).
pub const MAX_PACKETS: usize = 500_000_000;

/// What one simulation run produced.
///
/// Which stations are recorded: with `saturated = false` all stations are statistically
/// identical, so the delays of every station's delivered packets are recorded (n times more
/// samples per simulated second); with `saturated = true` only the tagged station 0 has a real
/// queue, and only its packets are recorded.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CellularSample {
    /// Sojourn times (arrival → end of the successful transmission), seconds, of the recorded
    /// stations' delivered packets after the warm-up, in order of delivery.
    pub delays_s: Vec<f64>,
    /// Service times (head of line → end of success, or drop after the last stage), seconds, of
    /// the recorded stations' packets after the warm-up.
    pub service_s: Vec<f64>,
    /// Packets that arrived at the recorded stations after the warm-up.
    pub arrivals: u64,
    /// Of those, dropped because the buffer was full.
    pub buffer_drops: u64,
    /// Packets of the recorded stations dropped after colliding at the last stage (after the
    /// warm-up).
    pub retry_drops: u64,
    /// Number of medium slots (idle, success, collision) simulated, warm-up included.
    pub medium_slots: u64,
    /// Simulated time in slots of `slot_s`, warm-up included.
    pub simulated_slots: f64,
}

/// Simulates the cellular channel until `packets` delivered packets of the recorded stations have
/// been collected after a warm-up of `packets / 10` delivered packets (discarded). Seeded and
/// reproducible.
///
/// `saturated = true` keeps stations 1..n−1 always backlogged (the worst case, which the fixed
/// point of `Contention::Saturated` assumes); the tagged station 0 receives Poisson arrivals at `params.arrival_rate`.
///
/// # Errors
/// [`Error::InvalidParameter`](crate::Error::InvalidParameter) for invalid `params` or `packets`
/// outside [1, [`MAX_PACKETS`]].
pub fn simulate(
    params: &CellularParams,
    packets: usize,
    seed: u64,
    saturated: bool,
) -> Result<CellularSample> {
    params.validate()?;
    check::int_in("packets", packets, 1, MAX_PACKETS)?;
    Ok(Simulator::new(params, seed, saturated).run(packets))
}

/// Counter value of a station with nothing to send.
const IDLE: u32 = u32::MAX;

struct Simulator {
    n: usize,
    saturated: bool,
    windows: Vec<u32>,
    last_stage: usize,
    buffer: usize,
    sigma: f64,
    t_s: f64,
    t_c: f64,
    slot_s: f64,
    /// Aggregate arrival rate per slot of the stations that receive arrivals.
    arrival_rate: f64,
    rng: crate::rng::Rng,
    counter: Vec<u32>,
    stage: Vec<usize>,
    hol_start: Vec<f64>,
    queue: Vec<VecDeque<f64>>,
    transmitters: Vec<usize>,
    t: f64,
    next_arrival: f64,
}

impl Simulator {
    fn new(p: &CellularParams, seed: u64, saturated: bool) -> Self {
        let n = p.n_vehicles;
        let sources = if saturated { 1 } else { n };
        let mut sim = Simulator {
            n,
            saturated,
            windows: contention_windows(p).iter().map(|&w| w as u32).collect(),
            last_stage: p.last_stage,
            buffer: p.buffer,
            sigma: p.idle_slots,
            t_s: p.success_slots,
            t_c: p.collision_slots,
            slot_s: p.slot_s,
            arrival_rate: sources as f64 * p.arrival_rate_per_slot(),
            rng: rng(seed),
            counter: vec![IDLE; n],
            stage: vec![0; n],
            hol_start: vec![0.0; n],
            queue: (0..n)
                .map(|_| VecDeque::with_capacity(p.buffer.min(1024)))
                .collect(),
            transmitters: Vec::with_capacity(n),
            t: 0.0,
            next_arrival: 0.0,
        };
        sim.next_arrival = sim.draw_interarrival();
        if saturated {
            for i in 1..n {
                sim.start_packet(i);
            }
        }
        sim
    }

    fn draw_interarrival(&mut self) -> f64 {
        let e: f64 = self.rng.sample(Exp1);
        e / self.arrival_rate
    }

    fn draw_counter(&mut self, stage: usize) -> u32 {
        self.rng.random_range(0..=self.windows[stage])
    }

    /// Station `i` puts a new packet at the head of the line at the current time.
    fn start_packet(&mut self, i: usize) {
        self.stage[i] = 0;
        self.counter[i] = self.draw_counter(0);
        self.hol_start[i] = self.t;
    }

    fn is_recorded(&self, i: usize) -> bool {
        !self.saturated || i == 0
    }

    /// Adds every arrival before the current time `t` (they join at `t`, a medium-slot boundary).
    fn admit_arrivals(&mut self, out: &mut CellularSample, recording: bool) {
        while self.next_arrival < self.t {
            let i = if self.saturated {
                0
            } else {
                self.rng.random_range(0..self.n)
            };
            let at = self.next_arrival;
            self.next_arrival += self.draw_interarrival();
            if recording {
                out.arrivals += 1;
            }
            if self.queue[i].len() >= self.buffer {
                if recording {
                    out.buffer_drops += 1;
                }
                continue;
            }
            self.queue[i].push_back(at);
            if self.queue[i].len() == 1 {
                self.start_packet(i);
            }
        }
    }

    fn run(mut self, packets: usize) -> CellularSample {
        let warmup = packets / 10;
        let mut delivered = 0usize; // warm-up included
        let mut out = CellularSample {
            delays_s: Vec::with_capacity(packets),
            ..CellularSample::default()
        };
        while out.delays_s.len() < packets {
            let recording = delivered >= warmup;
            // The smallest counter among backlogged stations (IDLE when none is backlogged).
            let c_min = self.counter.iter().copied().min().unwrap_or(IDLE);
            if c_min > 0 {
                // Idle run: c_min idle slots, or fewer if an arrival joins first (it joins at the
                // end of the idle slot it arrives in).
                let until_arrival = ((self.next_arrival - self.t) / self.sigma).floor() + 1.0;
                let k = if c_min == IDLE {
                    until_arrival
                } else {
                    until_arrival.min(f64::from(c_min))
                };
                let k_int = k as u32;
                if c_min != IDLE {
                    for c in self.counter.iter_mut().filter(|c| **c != IDLE) {
                        *c -= k_int;
                    }
                }
                self.t += k * self.sigma;
                out.medium_slots += u64::from(k_int);
                self.admit_arrivals(&mut out, recording);
                continue;
            }
            // A transmission slot.
            self.transmitters.clear();
            for (i, c) in self.counter.iter_mut().enumerate() {
                if *c == 0 {
                    self.transmitters.push(i);
                } else if *c != IDLE {
                    *c -= 1;
                }
            }
            let success = self.transmitters.len() == 1;
            self.t += if success { self.t_s } else { self.t_c };
            out.medium_slots += 1;
            for k in 0..self.transmitters.len() {
                let i = self.transmitters[k];
                let done = if success {
                    if self.is_recorded(i) {
                        if recording {
                            let at = self.queue[i][0];
                            out.delays_s.push((self.t - at) * self.slot_s);
                            out.service_s
                                .push((self.t - self.hol_start[i]) * self.slot_s);
                        }
                        delivered += 1;
                    }
                    true
                } else if self.stage[i] == self.last_stage {
                    if self.is_recorded(i) && recording {
                        out.retry_drops += 1;
                        out.service_s
                            .push((self.t - self.hol_start[i]) * self.slot_s);
                    }
                    true
                } else {
                    self.stage[i] += 1;
                    self.counter[i] = self.draw_counter(self.stage[i]);
                    false
                };
                if done {
                    if self.saturated && i != 0 {
                        self.start_packet(i);
                    } else {
                        self.queue[i].pop_front();
                        if self.queue[i].is_empty() {
                            self.counter[i] = IDLE;
                        } else {
                            self.start_packet(i);
                        }
                    }
                }
            }
            self.admit_arrivals(&mut out, recording);
        }
        out.simulated_slots = self.t;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_sample_and_counts_add_up() {
        let p = CellularParams {
            n_vehicles: 5,
            arrival_rate: 5.0,
            ..CellularParams::default()
        };
        let a = simulate(&p, 2_000, 3, false).unwrap();
        let b = simulate(&p, 2_000, 3, false).unwrap();
        assert_eq!(a, b);
        let c = simulate(&p, 2_000, 4, false).unwrap();
        assert_ne!(a.delays_s, c.delays_s);
        assert_eq!(a.delays_s.len(), 2_000);
        assert!(a.delays_s.iter().all(|d| d.is_finite() && *d > 0.0));
        // Every delay is at least one successful transmission.
        let t_s = p.success_slots * p.slot_s;
        assert!(a.delays_s.iter().all(|&d| d >= t_s * (1.0 - 1e-12)));
        // Service times: one per delivered or retry-dropped packet.
        assert_eq!(a.service_s.len() as u64, 2_000 + a.retry_drops);
    }

    #[test]
    fn tiny_buffer_drops_arrivals() {
        let p = CellularParams {
            n_vehicles: 4,
            arrival_rate: 60.0,
            buffer: 1,
            ..CellularParams::default()
        };
        let s = simulate(&p, 1_000, 1, true).unwrap();
        assert!(s.buffer_drops > 0);
        // With L = 1 no packet ever waits behind another: delay = residual + own service.
        let longest = p.longest_slot() * p.slot_s;
        let max_service = s.service_s.iter().copied().fold(0.0, f64::max);
        assert!(s
            .delays_s
            .iter()
            .all(|&d| d <= max_service + longest + 1e-12));
    }

    #[test]
    fn bad_packet_count_is_rejected() {
        let p = CellularParams::default();
        assert!(simulate(&p, 0, 1, false).is_err());
    }
}
