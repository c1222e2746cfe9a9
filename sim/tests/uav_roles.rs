//! The UAV roles' cores of `teleop_roles` (the ticks both the simulator
//! and the runtime run) against the configuration of `uav_teleop`: the
//! virtual environment's safe states, restarts and sessions, and the
//! flight role's refusals and loss of the motion capture.

use nalgebra::{Rotation3, Vector3};
use teleop_control::uav::UavCommand;
use teleop_control::uav::{DesiredTrajectory, MocapEstimator};
use teleop_control::watchdog::LinkState;
use teleop_roles::Nanos;
use teleop_roles::uav::flight::{Desired, FRAME_TIMEOUT, FlightCounts, MocapEnd, MocapFrame};
use teleop_roles::uav::virtual_environment::{UavEstimate, UpPacket, VeCounts, VeState};
use teleop_roles::uav::{
    Flight, FlightInputs, FlightOutputs, VeInputs, VeSettings, VirtualEnvironment,
};
use teleop_sim::scenario::uav::teleop::{TELEOP, load_config};

/// A trajectory holding at `x`, read at `t`.
fn trajectory(t: Nanos, x: Vector3<f64>, placed: bool) -> Desired {
    Desired {
        t,
        trajectory: DesiredTrajectory::hold(x),
        landed: false,
        placed,
        origin_t: Nanos::ZERO,
    }
}

// ---- virtual environment ----

/// A valid estimate `k` at `t`, the UAV at `position`.
fn estimate_at(t: Nanos, position: [f64; 3]) -> UavEstimate {
    UavEstimate {
        t,
        position: Vector3::from(position),
        valid: true,
        ..Default::default()
    }
}

/// `uav_teleop`'s virtual point, the master pushing 3 cm north, fed a
/// valid estimate every tick; `nan_at` replaces the estimate at that
/// tick by one with a NaN position, and none arrives after it. The
/// speed `|ṗ|` after `ticks` ticks.
fn drive(ticks: u64, nan_at: Option<u64>) -> (f64, VeCounts) {
    let cfg = load_config(TELEOP, None).unwrap();
    let period = cfg.ve_settings().period;
    let mut core = VirtualEnvironment::new(&cfg.ve_settings(), Nanos::ZERO).unwrap();
    let mut speed = 0.0;
    for k in 1..=ticks {
        let t = Nanos(k * period.0);
        let mut e = estimate_at(t, cfg.start);
        let estimate = match nan_at {
            Some(n) if k == n => {
                e.position[0] = f64::NAN;
                Some(e)
            }
            Some(n) if k > n => None,
            _ => Some(e),
        };
        let packet = UpPacket {
            session: 1,
            seq: k,
            origin_t: t,
            sample: Vector3::new(0.03, 0.0, 0.0),
            reengage: false,
        };
        let inputs = VeInputs {
            estimate,
            packets: [packet].into_iter().collect(),
        };
        let out = core.tick(t, &inputs);
        speed = out.state.p_dot.norm();
    }
    (speed, core.counts())
}

/// A NaN estimate is refused and counted, and the virtual point stops
/// following `q(k)` (the slave's safe state): 1 s later it has slowed
/// to a fraction of the speed it keeps with valid estimates.
#[test]
fn a_nan_estimate_stops_the_virtual_point() {
    let (moving, good) = drive(150, None);
    let (stopping, bad) = drive(150, Some(50));
    assert_eq!(good.bad_inputs, 0);
    assert!(bad.bad_inputs >= 1, "{bad:?}");
    assert!(
        moving > 0.01,
        "the pushed virtual point moves: {moving} m/s"
    );
    assert!(
        stopping < 0.2 * moving,
        "stopped {stopping} m/s vs following {moving} m/s"
    );
}

/// A slave over a vehicle at `at` (away from the start, as one the
/// failsafe flew on; clear of the obstacle's field), the master pushing
/// 3 cm east in every packet, re-engage flagged from tick `press` on:
/// each tick's state.
fn restart(start_held: bool, at: [f64; 3], press: u64) -> Vec<VeState> {
    let cfg = load_config(TELEOP, None).unwrap();
    let s = VeSettings {
        start_held,
        ..cfg.ve_settings()
    };
    let period = s.period;
    let mut core = VirtualEnvironment::new(&s, Nanos::ZERO).unwrap();
    (1..=300u64)
        .map(|k| {
            let t = Nanos(k * period.0);
            // No estimate in the first 20 ticks (the flight loop has
            // no frame yet), then one each tick.
            let estimate = (k > 20).then(|| estimate_at(t, at));
            let packet = UpPacket {
                seq: 1000 + k,
                session: 7,
                origin_t: t,
                sample: Vector3::new(0.0, 0.03, 0.0),
                reengage: k >= press,
            };
            let inputs = VeInputs {
                estimate,
                packets: [packet].into_iter().collect(),
            };
            core.tick(t, &inputs).state
        })
        .collect()
}

/// Started held, the slave publishes no placed trajectory before the
/// first estimate, then holds the vehicle where it is (the virtual
/// point at the estimate, not at the configured start, at rest) while
/// the master pushes, and follows only from the operator's re-engage
/// on; started engaged (the run's scheduled start) the same push moves
/// it at once: the check fails on a slave that engages at once.
#[test]
fn a_slave_started_held_waits_for_the_operators_reengage() {
    let at = [0.0, -3.0, -1.0];
    let held = restart(true, at, 200);
    assert!(held[..20].iter().all(|s| !s.placed), "{:?}", held[0]);
    for s in &held[20..199] {
        assert!(s.placed);
        assert_eq!(s.link_state, LinkState::AwaitingReengage, "{s:?}");
        assert!((s.p - Vector3::from(at)).norm() < 1e-9, "{:?}", s.p);
        assert!(s.p_dot.norm() < 1e-9 && s.desired.v.norm() < 1e-9);
    }
    let after = &held[299];
    assert_eq!(after.link_state, LinkState::Engaged);
    assert!(
        after.p_dot[1] > 0.1,
        "not following after the press: {after:?}"
    );
    let engaged = restart(false, at, u64::MAX);
    assert!(
        engaged[150].p_dot[1] > 0.1,
        "the scheduled start follows at once: {:?}",
        engaged[150]
    );
}

/// Started held with the vehicle on the ground (the failsafe landed
/// it): the motors stay idle (`landed`) until the operator re-engages.
#[test]
fn a_slave_started_held_over_a_landed_vehicle_keeps_its_motors_idle() {
    let ground = [0.0, -3.0, 0.0];
    let held = restart(true, ground, 200);
    assert!(held[25..199].iter().all(|s| s.landed), "{:?}", held[25]);
    assert!(!held[299].landed);
    let airborne = restart(true, [0.0, -3.0, -1.0], 200);
    assert!(airborne[25..199].iter().all(|s| !s.landed));
}

/// `uav_teleop`'s virtual point fed a valid estimate every tick and
/// one `q(k)` packet per tick from `packet(k)` (`None`: none that
/// tick); the `(tick, |ṗ|, link state code)` of every tick, and the
/// core.
fn drive_packets(
    ticks: u64,
    packet: impl Fn(u64) -> Option<UpPacket>,
) -> (Vec<(u64, f64, LinkState)>, VirtualEnvironment) {
    let cfg = load_config(TELEOP, None).unwrap();
    let period = cfg.ve_settings().period;
    let mut core = VirtualEnvironment::new(&cfg.ve_settings(), Nanos::ZERO).unwrap();
    let mut out = Vec::new();
    for k in 1..=ticks {
        let t = Nanos(k * period.0);
        let p = packet(k);
        let inputs = VeInputs {
            estimate: Some(estimate_at(t, cfg.start)),
            packets: p.into_iter().collect(),
        };
        let tick = core.tick(t, &inputs);
        if p.is_none() {
            assert_eq!(tick.echo, None, "an echo only of a packet given");
        }
        out.push((k, tick.state.p_dot.norm(), tick.state.link_state));
    }
    (out, core)
}

const OLD: u64 = 0x0A0A;
const NEW: u64 = 0x0B0B;

/// The master pushes 3 cm north; at tick 100 a new master (session
/// `NEW`) takes over with no silence, its numbers from 1; the
/// operator presses re-engage from tick 250. At tick 150 a packet of
/// the old session is replayed with a number far above the new ones.
fn restart_scenario(k: u64) -> Option<UpPacket> {
    let push = Vector3::new(0.03, 0.0, 0.0);
    Some(match k {
        1..=99 => UpPacket {
            session: OLD,
            seq: 1000 + k,
            sample: push,
            ..Default::default()
        },
        150 => UpPacket {
            session: OLD,
            seq: 5000,
            sample: Vector3::new(-0.03, 0.0, 0.0),
            reengage: true,
            ..Default::default()
        },
        _ => UpPacket {
            session: NEW,
            seq: k - 99,
            sample: push,
            reengage: k >= 250,
            ..Default::default()
        },
    })
}

/// A new master session with no silence before it is a link loss: the
/// virtual point stops and waits for re-engage (code 3), from the new
/// master's first packet on; the replayed packet of the old session is
/// refused and counted; after the re-engage the virtual point follows
/// the new master. Fails if the switch does not reset the sequence gate
/// (the new master is refused until its numbers pass 1099: it never
/// re-engages), is not treated as a link loss (the virtual point keeps
/// moving), or does not retire the old session (the replay is taken,
/// switching back).
#[test]
fn a_new_master_session_stops_the_virtual_point_until_re_engaged() {
    let (ticks, core) = drive_packets(400, restart_scenario);
    let speed = |k: u64| ticks[k as usize - 1].1;
    let state = |k: u64| ticks[k as usize - 1].2;
    assert!(speed(99) > 0.1, "following the old master: {}", speed(99));
    assert!(
        (100..250).all(|k| state(k) == LinkState::AwaitingReengage),
        "awaiting re-engage"
    );
    // Stopped within the filter's settling (4 / a = 0.4 s) of the
    // switch, and holding still until the re-engage.
    let held = (150..250).map(speed).fold(0.0, f64::max);
    assert!(held < 0.02, "held at {held} m/s");
    assert!(
        (252..400).all(|k| state(k) == LinkState::Engaged),
        "re-engaged"
    );
    assert!(speed(399) > 0.1, "following the new master: {}", speed(399));
    let l = core.sessions();
    assert_eq!((l.gate().switches(), l.gate().refused()), (1, 1));
    assert_eq!(l.sessions(), 2);
    let new = l.rows()[1];
    assert_eq!(new.id, NEW);
    assert_eq!(new.before_first_accept, 0, "accepted from its first packet");
    assert_eq!((new.received, new.accepted), (300, 300));
    assert_eq!(core.watchdog().trips(), 1);
    assert_eq!(core.counts().rejected, 1);
}

/// The packet that opens a new session cannot re-engage by itself: a
/// new master whose operator holds the button from its first packet
/// re-engages on its second.
#[test]
fn the_first_packet_of_a_session_does_not_re_engage() {
    let (ticks, _) = drive_packets(120, |k| {
        Some(UpPacket {
            session: if k < 100 { OLD } else { NEW },
            seq: k,
            sample: Vector3::new(0.03, 0.0, 0.0),
            reengage: k >= 100,
            ..Default::default()
        })
    });
    assert_eq!(
        ticks[99].2,
        LinkState::AwaitingReengage,
        "the switch: awaiting re-engage"
    );
    assert_eq!(
        ticks[100].2,
        LinkState::Engaged,
        "the next packet's button re-engages"
    );
}

// ---- flight ----

/// `uav_teleop`'s flight stack, the vehicle at the start seen by a
/// frame each tick up to tick `frames_until` (then at `start + jump`
/// from tick `jump_from`); at tick 20 `desired` is the trajectory read
/// (or nothing). The ticks' outputs and the counts.
fn fly_with(
    desired: Option<Desired>,
    frames_until: u64,
    jump_from: u64,
    jump: Vector3<f64>,
) -> (Vec<FlightOutputs>, FlightCounts) {
    let cfg = load_config(TELEOP, None).unwrap();
    let start = Vector3::from(cfg.start);
    let mut core = Flight::new(cfg.backstepping, cfg.estimator, Nanos::ZERO).unwrap();
    let dt = Nanos::from_secs(cfg.loops.backstepping);
    let mut ticks = Vec::new();
    for k in 1..=80u64 {
        let t = Nanos(k * dt.0);
        let position = if k >= jump_from { start + jump } else { start };
        let frame = MocapFrame {
            t,
            position,
            attitude: Rotation3::identity(),
        };
        let seen = k <= frames_until || k >= jump_from;
        let inputs = FlightInputs {
            dt,
            frames: seen.then_some(frame).into_iter().collect(),
            end: MocapEnd::Drained,
            desired: (k == 20).then_some(desired).flatten(),
        };
        ticks.push(core.tick(t, &inputs));
    }
    (ticks, core.counts())
}

fn fly(desired: Option<Desired>) -> (Vec<Option<UavCommand>>, FlightCounts) {
    let (ticks, counts) = fly_with(desired, u64::MAX, u64::MAX, Vector3::zeros());
    (ticks.iter().map(|t| t.command).collect(), counts)
}

/// A non-finite trajectory is refused and counted, and the UAV flies
/// on exactly as if none had come (it holds where it is).
#[test]
fn a_nan_trajectory_is_refused_and_the_uav_holds() {
    let (none, ok) = fly(None);
    let mut nan = trajectory(Nanos::ZERO, Vector3::new(f64::NAN, 0.0, -1.0), true);
    nan.trajectory.v = Vector3::zeros();
    let (refused, counts) = fly(Some(nan));
    // Without any trajectory the ticks past DESIRED_TIMEOUT count as
    // stale (and hold) in both runs; the NaN one adds exactly one.
    assert_eq!(counts.bad_desired, ok.bad_desired + 1, "{counts:?}");
    assert_eq!(refused, none);
    assert!(
        refused
            .iter()
            .all(|c| c.is_some_and(|c| c.thrust.is_finite()))
    );
}

/// A trajectory 5 m away from a virtual point that is not placed (a
/// slave just started, before its first estimate) is not followed: the
/// commands are those of no trajectory at all; placed, the same
/// trajectory moves the vehicle (the check fails on a flight loop that
/// ignores `placed`).
#[test]
fn the_trajectory_of_an_unplaced_virtual_point_is_not_followed() {
    let (none, _) = fly(None);
    let away = |placed| {
        trajectory(
            Nanos::from_secs(20.0 * 0.02),
            Vector3::new(0.0, 4.0, -1.0),
            placed,
        )
    };
    let (unplaced, _) = fly(Some(away(false)));
    assert_eq!(unplaced, none);
    let (placed, _) = fly(Some(away(true)));
    assert_ne!(placed, none);
}

/// Frames stop at tick 10: after FRAME_TIMEOUT the estimate is dropped
/// and no command is written (the vehicle's own failsafe flies); frames
/// come back at tick 50 from 2 m further east (a new vehicle): the
/// estimator starts over there, at rest, without the velocity an α-β
/// update across the jump gives (shown on an estimator that does not
/// start over).
#[test]
fn a_silent_motion_capture_stops_the_commands_and_the_estimator_starts_over() {
    let jump = Vector3::new(0.0, 2.0, 0.0);
    let (ticks, counts) = fly_with(None, 10, 50, jump);
    // The last frame at tick 10 (0.2 s), lost 0.5 s later: tick 35
    // or 36 depending on round-off; those two are not asserted.
    let lost_at = 10 + (FRAME_TIMEOUT.secs() / 0.02).round() as usize;
    for (k, t) in ticks.iter().enumerate().map(|(i, t)| (i + 1, t)) {
        if k == lost_at || k == lost_at + 1 {
            continue;
        }
        let silent = k > lost_at && k < 50;
        assert_eq!(t.command.is_none(), silent, "tick {k}: {:?}", t.command);
        assert_eq!(!t.estimate.valid, silent, "tick {k}");
    }
    assert!(counts.lost_ticks >= 10, "{counts:?}");
    let after = ticks[49].estimate;
    assert!(
        (after.position - Vector3::from(load_config(TELEOP, None).unwrap().start) - jump).norm()
            < 1e-9,
        "{after:?}"
    );
    assert!(after.velocity.norm() < 1e-9, "{after:?}");
    let cfg = load_config(TELEOP, None).unwrap();
    let mut kept = MocapEstimator::new(cfg.estimator).unwrap();
    let start = Vector3::from(cfg.start);
    kept.frame(0.2, &start, &Rotation3::identity());
    kept.frame(1.0, &(start + jump), &Rotation3::identity());
    let spike = kept.estimate(1.0).unwrap().velocity.norm();
    assert!(
        spike > 0.05,
        "an estimator kept across the jump: {spike} m/s"
    );
}
