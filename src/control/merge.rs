//! Cooperative merging where a lane ends (an on-ramp's acceleration lane): the zipper.
//!
//! The caller (the SUMO plugin's `yield_to_merging`) gives, each step, the vehicles on the
//! merge lane (those that must change lanes) and on its target lane, with positions on a
//! common axis (for SUMO: lane positions on the edge that holds both lanes). Both streams are
//! taken in one order by front position. Every merging vehicle r, front first, gets a
//! *yielder* on the target lane and a speed cap of its own:
//!
//! ```text
//! yielder(r) = the first target-lane vehicle m, behind the previous yielder and with its front
//!              not ahead of r's, that can still stop behind r at its deceleration b_m
//!              (v_m ≤ cap_m), or is beside r and not faster (room_m < 0, v_m ≤ v_r), or is
//!              last step's yielder of r and not beside it and faster
//! room_m     = (x_r − L_r) − x_m − g_m − 0.5 m − h_m v_m          (g: minGap, h: headway)
//! cap_m      = max(√((v_r² + 2 b_m room_m)⁺), v_m − b_m dt)
//! P(r)       = the target-lane vehicle whose front is the nearest ahead of r's
//! room_r     = (x_P − L_P) − x_r − g_r − 0.5 m − h_r v_r
//! cap_r      = max(√((v_P² + 2 b_r room_r)⁺), v_r − b_r dt)
//! ```
//!
//! cap_m lets m stop behind r, with its minGap, half a metre and its headway, even if r
//! stops; it is the secure gap SUMO's lane change asks of the new follower (≈ h v + (v_m² −
//! v_r²)/(2b)). A negative room (m beside r) makes m drop back. cap_r keeps r behind the
//! vehicle that passes it. Both are floored one step of deceleration b below the vehicle's
//! speed, so no cap ever asks a vehicle to brake harder than b.
//!
//! No chain of caps comes back to where it started. A target-lane vehicle's cap points to a
//! merging vehicle whose front is not behind its own (a yielder's front is not ahead of its
//! merging vehicle's), and a merging vehicle's cap to the target-lane vehicle P whose front is
//! strictly ahead of its own. Along a chain the front never moves back, and it moves forward at
//! every merging vehicle, which every cycle would have to contain (target-lane vehicles are
//! capped only by merging ones). So the frontmost vehicle of any chain is never capped and can
//! always move on. That is why a vehicle beside r and faster than it is not chosen (it must
//! pass r first), not even when it yielded last step, and why r is capped behind P rather than
//! behind a vehicle beside it.
//!
//! Two earlier policies measured on the bundled `merge` scenario (docs/experiments.md): a
//! yielder for the first vehicle in line only (the merging vehicles waited at the lane's end,
//! and every merge started from standstill), and caps behind vehicles beside a merging one
//! (a cycle of waits: both stopped for good).

use crate::error::{check, Error, Result};

/// Room kept behind the vehicle followed, on top of the minGap and the headway, m.
pub const MERGE_RESERVE_M: f64 = 0.5;

/// One vehicle of a merge stream, as the simulator sees it this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MergeVehicle {
    /// Front-bumper position on the axis both streams share, m (any finite value).
    pub front_m: f64,
    /// Speed, m/s, ≥ 0.
    pub speed_mps: f64,
    /// Length, m, > 0.
    pub length_m: f64,
    /// Standstill gap it keeps (SUMO's minGap), m, ≥ 0.
    pub min_gap_m: f64,
    /// Headway it keeps (SUMO's tau), s, ≥ 0.
    pub headway_s: f64,
    /// Deceleration a cap may ask of it, m/s², > 0 (SUMO's decel).
    pub decel_mps2: f64,
}

impl MergeVehicle {
    fn validate(&self, stream: &str) -> Result<()> {
        let name = |field: &str| format!("{stream}.{field}");
        check::finite(&name("front_m"), self.front_m)?;
        check::non_negative(&name("speed_mps"), self.speed_mps)?;
        check::positive(&name("length_m"), self.length_m)?;
        check::non_negative(&name("min_gap_m"), self.min_gap_m)?;
        check::non_negative(&name("headway_s"), self.headway_s)?;
        check::positive(&name("decel_mps2"), self.decel_mps2)?;
        Ok(())
    }

    /// Room left behind `ahead` once this vehicle keeps its minGap, the reserve and its
    /// headway: (x_a − L_a) − x − g − 0.5 − h v.
    fn room_behind(&self, ahead: &MergeVehicle) -> f64 {
        ahead.front_m
            - ahead.length_m
            - self.front_m
            - self.min_gap_m
            - MERGE_RESERVE_M
            - self.headway_s * self.speed_mps
    }

    /// max(√((v_a² + 2 b room)⁺), v − b dt): the fastest speed from which this vehicle can
    /// still stop `room` behind where `ahead` would stop, never more than one step of b
    /// below its speed.
    fn cap_behind(&self, ahead: &MergeVehicle, room: f64, dt_s: f64) -> f64 {
        let v2 = ahead.speed_mps * ahead.speed_mps + 2.0 * self.decel_mps2 * room;
        v2.max(0.0)
            .sqrt()
            .max(self.speed_mps - self.decel_mps2 * dt_s)
    }
}

/// The zipper's decision for one step (indices into the inputs, in their given order).
#[derive(Debug, Clone, PartialEq)]
pub struct ZipperCaps {
    /// Speed cap of each merging vehicle, m/s (+∞: none).
    pub merging_caps: Vec<f64>,
    /// Speed cap of each target-lane vehicle, m/s (+∞: none; the lowest when it yields to
    /// several, which the order prevents).
    pub target_caps: Vec<f64>,
    /// The target-lane vehicle that yields to each merging vehicle.
    pub yielder: Vec<Option<usize>>,
}

/// The zipper's caps for one step (module docs). `merging` and `target` in any order;
/// `kept[i]`: last step's yielder of merging vehicle i (an index into `target`), kept while it
/// is still behind i's front; empty means none. `dt_s`: the step length.
///
/// # Errors
/// [`Error::InvalidParameter`] for a non-finite position, a negative speed, minGap or
/// headway, a non-positive length or deceleration, `dt_s` ≤ 0, `kept` neither empty nor one
/// entry per merging vehicle, or a kept index outside `target`.
pub fn zipper_caps(
    merging: &[MergeVehicle],
    target: &[MergeVehicle],
    kept: &[Option<usize>],
    dt_s: f64,
) -> Result<ZipperCaps> {
    check::positive("dt_s", dt_s)?;
    for v in merging {
        v.validate("merging")?;
    }
    for v in target {
        v.validate("target")?;
    }
    if !kept.is_empty() && kept.len() != merging.len() {
        return Err(Error::invalid(
            "kept",
            kept.len() as f64,
            format!("empty or one entry per merging vehicle ({})", merging.len()),
        ));
    }
    if let Some(&k) = kept.iter().flatten().find(|&&k| k >= target.len()) {
        return Err(Error::invalid(
            "kept",
            k as f64,
            format!(
                "an index into target (0 … {})",
                target.len().saturating_sub(1)
            ),
        ));
    }
    // Front first; ties by index, so that the order is total and the same on every call.
    let front_first = |vs: &[MergeVehicle]| {
        let mut order: Vec<usize> = (0..vs.len()).collect();
        order.sort_by(|&a, &b| vs[b].front_m.total_cmp(&vs[a].front_m).then(a.cmp(&b)));
        order
    };
    let ramp = front_first(merging);
    let main = front_first(target);
    let mut out = ZipperCaps {
        merging_caps: vec![f64::INFINITY; merging.len()],
        target_caps: vec![f64::INFINITY; target.len()],
        yielder: vec![None; merging.len()],
    };
    // Target-lane vehicles whose front is ahead of the current merging vehicle's: a prefix of
    // `main`, growing as the merging vehicles go back.
    let mut ahead = 0;
    // Yielders go back with the merging vehicles: the next is behind the previous one.
    let mut next_yielder = 0;
    for &i in &ramp {
        let r = &merging[i];
        while ahead < main.len() && target[main[ahead]].front_m > r.front_m {
            ahead += 1;
        }
        if ahead > 0 {
            let p = &target[main[ahead - 1]];
            out.merging_caps[i] = r.cap_behind(p, r.room_behind(p), dt_s);
        }
        let last = kept.get(i).copied().flatten();
        for (k, &j) in main.iter().enumerate().skip(ahead.max(next_yielder)) {
            let m = &target[j];
            let room = m.room_behind(r);
            let cap = m.cap_behind(r, room, dt_s);
            let beside = room < 0.0;
            let faster = m.speed_mps > r.speed_mps;
            let kept = last == Some(j) && !(beside && faster);
            if kept || m.speed_mps <= cap || (beside && !faster) {
                out.yielder[i] = Some(j);
                out.target_caps[j] = out.target_caps[j].min(cap);
                next_yielder = k + 1;
                break;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(front_m: f64, speed_mps: f64) -> MergeVehicle {
        MergeVehicle {
            front_m,
            speed_mps,
            length_m: 5.0,
            min_gap_m: 2.0,
            headway_s: 0.3,
            decel_mps2: 4.5,
        }
    }

    const DT: f64 = 0.1;

    #[test]
    fn the_first_vehicle_behind_that_can_stop_yields_with_the_stopping_cap() {
        // r at 100 m, 25 m/s; m1's front is 8 m behind r's rear at 33 m/s (it cannot stop
        // behind r: it passes), m2's 45 m behind at 30 m/s (it can).
        let r = car(100.0, 25.0);
        let m1 = car(87.0, 33.0);
        let m2 = car(50.0, 30.0);
        let z = zipper_caps(&[r], &[m1, m2], &[], DT).unwrap();
        assert_eq!(z.yielder, vec![Some(1)]);
        let room = (100.0 - 5.0) - 50.0 - 2.0 - MERGE_RESERVE_M - 0.3 * 30.0;
        let cap = (25.0f64 * 25.0 + 2.0 * 4.5 * room).sqrt();
        assert!((z.target_caps[1] - cap).abs() < 1e-12);
        assert!(
            z.target_caps[1] >= 30.0,
            "chosen because it can stop behind r"
        );
        assert_eq!(z.target_caps[0], f64::INFINITY);
        // m1 has its front behind r's: r is not capped behind it (it passes r).
        assert_eq!(z.merging_caps[0], f64::INFINITY);
        // The cap is the stopping condition: from the returned cap, m stops `room` behind
        // where r stops.
        let stop = |v: f64| v * v / (2.0 * 4.5);
        assert!((stop(z.target_caps[1]) - stop(25.0) - room).abs() < 1e-9);
        // 3 m further forward m2 could no longer stop behind r: nobody yields this step.
        let z = zipper_caps(&[r], &[m1, car(53.0, 30.0)], &[], DT).unwrap();
        assert_eq!(z.yielder, vec![None]);
    }

    #[test]
    fn a_vehicle_beside_and_not_faster_drops_back_and_one_beside_and_faster_passes() {
        let r = car(100.0, 20.0);
        // Beside r (front 2 m behind r's), slower: it yields, and its cap drops it back by at
        // most one step of its deceleration.
        let slower = car(98.0, 19.0);
        let z = zipper_caps(&[r], &[slower], &[], DT).unwrap();
        assert_eq!(z.yielder, vec![Some(0)]);
        assert!((z.target_caps[0] - (19.0 - 4.5 * DT)).abs() < 1e-12);
        // Beside and faster: it is not chosen; the next one behind that can stop is.
        let faster = car(98.0, 24.0);
        let behind = car(40.0, 22.0);
        let z = zipper_caps(&[r], &[faster, behind], &[], DT).unwrap();
        assert_eq!(z.yielder, vec![Some(1)]);
        assert_eq!(z.target_caps[0], f64::INFINITY);
    }

    #[test]
    fn the_merging_vehicle_keeps_behind_the_vehicle_just_ahead_of_its_front() {
        let r = car(100.0, 20.0);
        // P's front 21 m ahead of r's; a slower vehicle further ahead is not the one r follows.
        let p = car(121.0, 18.0);
        let far = car(160.0, 5.0);
        let z = zipper_caps(&[r], &[far, p], &[], DT).unwrap();
        let room = (121.0 - 5.0) - 100.0 - 2.0 - MERGE_RESERVE_M - 0.3 * 20.0;
        let behind_p = (18.0f64 * 18.0 + 2.0 * 4.5 * room).sqrt();
        let room_far = (160.0 - 5.0) - 100.0 - 2.0 - MERGE_RESERVE_M - 0.3 * 20.0;
        let behind_far = (5.0f64 * 5.0 + 2.0 * 4.5 * room_far).sqrt();
        // Both above the one-step floor and apart from each other: the cap is P's.
        let floor = 20.0 - 4.5 * DT;
        assert!(behind_p > floor && behind_p < 20.0 && (behind_far - behind_p).abs() > 1.0);
        assert!((z.merging_caps[0] - behind_p).abs() < 1e-12);
        // Beside P (its front 3 m ahead of r's, overlapping): r drops back at most one step
        // of its deceleration.
        let z = zipper_caps(&[r], &[car(103.0, 18.0)], &[], DT).unwrap();
        assert!((z.merging_caps[0] - floor).abs() < 1e-12);
    }

    #[test]
    fn every_cap_points_forward_and_yielders_go_back_in_order() {
        // A dense interleaving of both streams at varied speeds.
        let mut merging = Vec::new();
        let mut target = Vec::new();
        for k in 0..12 {
            let x = 300.0 - 17.0 * f64::from(k);
            merging.push(car(x, 15.0 + f64::from(k % 4) * 3.0));
            target.push(car(x - 6.0, 18.0 + f64::from(k % 3) * 4.0));
            target.push(car(x - 11.0, 21.0 - f64::from(k % 5)));
        }
        let z = zipper_caps(&merging, &target, &[], DT).unwrap();
        let mut last_front = f64::INFINITY;
        let mut ramp: Vec<usize> = (0..merging.len()).collect();
        ramp.sort_by(|&a, &b| merging[b].front_m.total_cmp(&merging[a].front_m));
        let mut yielders = 0;
        for &i in &ramp {
            if let Some(j) = z.yielder[i] {
                yielders += 1;
                // Behind its merging vehicle's front and behind the previous yielder.
                assert!(target[j].front_m < merging[i].front_m);
                assert!(target[j].front_m < last_front);
                last_front = target[j].front_m;
            }
        }
        assert!(yielders >= 6, "{yielders}");
        // Each merging vehicle's cap is the one behind the target-lane vehicle whose front is
        // the nearest strictly ahead of its own (none: no cap).
        for (i, r) in merging.iter().enumerate() {
            let p = target
                .iter()
                .filter(|t| t.front_m > r.front_m)
                .min_by(|a, b| a.front_m.total_cmp(&b.front_m));
            match p {
                Some(p) => {
                    let expected = r.cap_behind(p, r.room_behind(p), DT);
                    assert!((z.merging_caps[i] - expected).abs() < 1e-12, "{i}");
                }
                None => assert_eq!(z.merging_caps[i], f64::INFINITY),
            }
        }
        // No vehicle is asked to brake harder than its deceleration in one step.
        for (v, c) in merging
            .iter()
            .zip(&z.merging_caps)
            .chain(target.iter().zip(&z.target_caps))
        {
            assert!(*c >= v.speed_mps - v.decel_mps2 * DT - 1e-12);
        }
        // Each target vehicle yields to one merging vehicle at most.
        let mut chosen: Vec<usize> = z.yielder.iter().flatten().copied().collect();
        chosen.sort_unstable();
        chosen.dedup();
        assert_eq!(chosen.len(), yielders);
    }

    #[test]
    fn last_steps_yielder_is_kept_while_it_is_behind() {
        let r = car(100.0, 20.0);
        // Too fast to stop behind r now, but it was yielding: it goes on (braking to its cap).
        let m = car(80.0, 30.0);
        let behind = car(40.0, 20.0);
        let fresh = zipper_caps(&[r], &[m, behind], &[], DT).unwrap();
        assert_eq!(fresh.yielder, vec![Some(1)]);
        let kept = zipper_caps(&[r], &[m, behind], &[Some(0)], DT).unwrap();
        assert_eq!(kept.yielder, vec![Some(0)]);
        assert!((kept.target_caps[0] - (30.0 - 4.5 * DT)).abs() < 1e-12);
        // Beside r and faster, it is not kept either: it passes r.
        let beside_faster = car(97.0, 25.0);
        let z = zipper_caps(&[r], &[beside_faster, behind], &[Some(0)], DT).unwrap();
        assert_eq!(z.yielder, vec![Some(1)]);
        assert_eq!(z.target_caps[0], f64::INFINITY);
        // Once its front is ahead of r's it is no longer kept (it passed).
        let passed = car(101.0, 30.0);
        let z = zipper_caps(&[r], &[passed, behind], &[Some(0)], DT).unwrap();
        assert_eq!(z.yielder, vec![Some(1)]);
    }

    #[test]
    fn empty_streams_and_bad_input() {
        let z = zipper_caps(&[], &[car(0.0, 10.0)], &[], DT).unwrap();
        assert_eq!(z.target_caps, vec![f64::INFINITY]);
        let z = zipper_caps(&[car(0.0, 10.0)], &[], &[], DT).unwrap();
        assert_eq!(z.yielder, vec![None]);
        assert_eq!(z.merging_caps, vec![f64::INFINITY]);
        let bad = MergeVehicle {
            decel_mps2: 0.0,
            ..car(0.0, 1.0)
        };
        let e = zipper_caps(&[bad], &[], &[], DT).unwrap_err();
        assert!(e.to_string().contains("merging.decel_mps2"), "{e}");
        let e = zipper_caps(
            &[],
            &[MergeVehicle {
                front_m: f64::NAN,
                ..car(0.0, 1.0)
            }],
            &[],
            DT,
        )
        .unwrap_err();
        assert!(e.to_string().contains("target.front_m"), "{e}");
        assert!(zipper_caps(&[car(0.0, 1.0)], &[], &[], 0.0).is_err());
        let e = zipper_caps(&[car(0.0, 1.0)], &[], &[None, None], DT).unwrap_err();
        assert!(e.to_string().contains("kept"), "{e}");
        let e = zipper_caps(&[car(0.0, 1.0)], &[car(-9.0, 1.0)], &[Some(1)], DT).unwrap_err();
        assert!(e.to_string().contains("kept"), "{e}");
    }
}
