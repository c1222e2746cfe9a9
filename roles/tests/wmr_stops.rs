//! The WMR cores' safe states, each shown by a run that would fail if the
//! core did not stop the robot: a master and a slave core joined by an
//! ideal link (each packet delivered at the peer's next tick, no loss),
//! the master's device held at a push, the slave in the kinematic rate
//! mode, whose command is the velocity `η q(k)` itself (3.44), so "the
//! robot moves" is `command ≠ 0` and "stopped" is `command = 0` exactly.

use nalgebra::Vector2;
use teleop_control::watchdog::{LinkState, WatchdogParams};
use teleop_control::wmr::{
    MasterToSlave, ObstacleForceParams, SlaveToMaster, WmrMasterParams, WmrMeasurement, WmrMode,
    WmrScaling, WmrSlaveParams,
};
use teleop_roles::Nanos;
use teleop_roles::wmr::{
    Incoming, Packets, StickReading, WmrLinkParams, WmrMasterCore, WmrMasterInputs, WmrSlaveCore,
    WmrSlaveInputs,
};

const MS: u64 = 1_000_000;
const PUSH: [f64; 2] = [0.01, 0.005];

/// What the harness does to the run at each master tick (1 ms).
#[derive(Clone, Copy)]
struct Script {
    /// Master packets dropped over each `[from, to)` ms.
    cuts: [(u64, u64); 2],
    /// The operator holds re-engage over `[from, to)` ms.
    press: (u64, u64),
    /// The master process is replaced at this ms (new session, numbers
    /// from 1 again), if any.
    restart_at: Option<u64>,
    /// Sonar samples stop at this ms (dynamic modes), if any.
    sonar_stops_at: Option<u64>,
}

struct Run {
    /// The slave's command value per slave tick (2 ms), with its time (ms).
    commands: Vec<(u64, Vector2<f64>, LinkState)>,
    slave: WmrSlaveCore,
}

fn link() -> WmrLinkParams {
    WmrLinkParams {
        send_period: Nanos(5 * MS),
        watchdog: WatchdogParams {
            hold_after: 0.2,
            land_after: 0.2,
        },
        held_at_start: false,
    }
}

fn master(mode: WmrMode) -> WmrMasterCore {
    let s = WmrScaling::default();
    WmrMasterCore::new(
        mode,
        WmrMasterParams::default(),
        &s,
        Vector2::zeros(),
        link(),
        Nanos::ZERO,
    )
    .unwrap()
}

fn run(mode: WmrMode, ms: u64, script: Script) -> Run {
    let s = WmrScaling::default();
    let start = WmrMeasurement::default();
    let mut m = master(mode);
    let mut slave = WmrSlaveCore::new(
        mode,
        WmrSlaveParams::default(),
        &s,
        &start,
        ObstacleForceParams::default(),
        link(),
        Nanos(250 * MS),
        Nanos::ZERO,
    )
    .unwrap();
    let mut session = 0xA;
    let mut up: Vec<MasterToSlave> = Vec::new();
    let mut down: Vec<SlaveToMaster> = Vec::new();
    let mut commands = Vec::new();
    for k in 0..ms {
        let now = Nanos(k * MS);
        if script.restart_at == Some(k) {
            m = master(mode);
            session = 0xB;
        }
        let packets: Packets<SlaveToMaster> = down
            .drain(..)
            .map(|packet| Incoming {
                session: 0x5,
                packet,
            })
            .collect();
        let reading = StickReading {
            q: Vector2::from(PUSH),
            q_dot: Vector2::zeros(),
            reengage: (script.press.0..script.press.1).contains(&k),
            released_at: None,
        };
        let out = m.tick(
            now,
            &WmrMasterInputs {
                reading: Some(reading),
                packets,
            },
        );
        if !script.cuts.iter().any(|c| (c.0..c.1).contains(&k)) {
            up.extend_from_slice(out.sends.as_slice());
        }
        if k % 2 == 0 {
            let packets: Packets<MasterToSlave> = up
                .drain(..)
                .map(|packet| Incoming { session, packet })
                .collect();
            let sonar_on = script.sonar_stops_at.is_none_or(|t| k < t);
            let inputs = WmrSlaveInputs {
                measurement: Some(start),
                ranges: (sonar_on && k % 50 == 0).then_some([3.0; 3]),
                packets,
            };
            let out = slave.tick(now, &inputs);
            down.extend_from_slice(out.sends.as_slice());
            commands.push((k, out.command.value(), out.state.link));
        }
    }
    Run { commands, slave }
}

fn moving(r: &Run, from: u64, to: u64) -> bool {
    r.commands
        .iter()
        .filter(|(k, ..)| (from..to).contains(k))
        .all(|(_, c, _)| *c != Vector2::zeros())
}

fn stopped(r: &Run, from: u64, to: u64) -> bool {
    r.commands
        .iter()
        .filter(|(k, ..)| (from..to).contains(k))
        .all(|(_, c, _)| *c == Vector2::zeros())
}

const NONE: Script = Script {
    cuts: [(0, 0); 2],
    press: (0, 0),
    restart_at: None,
    sonar_stops_at: None,
};

/// The master not heard for its first 100 ms: the robot is held, and that
/// is no link loss. Then silent for 1 s: the robot stops within `T_hold` (+ one
/// send period and the slave's tick), stays stopped when the packets come
/// back, and moves again only from the operator's re-engage.
#[test]
fn the_robot_stops_on_a_silent_master_and_moves_only_after_reengage() {
    let script = Script {
        cuts: [(0, 100), (1000, 2000)],
        press: (2500, 2600),
        ..NONE
    };
    let r = run(WmrMode::KinematicRate, 3000, script);
    assert!(stopped(&r, 0, 100), "held before the first packet");
    assert!(moving(&r, 102, 1000), "follows the push");
    assert!(moving(&r, 1000, 1195), "T_hold not yet passed");
    assert!(
        stopped(&r, 1210, 2500),
        "held through the silence and after it"
    );
    assert!(
        r.commands
            .iter()
            .any(|(k, _, l)| (2000..2500).contains(k) && *l == LinkState::AwaitingReengage),
        "the packets are back, awaiting re-engage"
    );
    assert!(moving(&r, 2510, 3000), "re-engaged");
    assert_eq!(r.slave.peer().trips(), 1);
}

/// A restarted master (a new session numbering from 1): its packets are
/// taken at once (the gates reset), the robot waits for the re-engage, and
/// the old session is refused from then on.
#[test]
fn a_restarted_master_is_heard_at_once_and_the_robot_waits_for_reengage() {
    let script = Script {
        restart_at: Some(1500),
        press: (2000, 2100),
        ..NONE
    };
    let r = run(WmrMode::KinematicRate, 2500, script);
    let accepted_before = r.slave.counts().accepted;
    assert!(moving(&r, 20, 1500));
    assert!(stopped(&r, 1510, 2000), "held after the switch");
    assert!(moving(&r, 2010, 2500), "re-engaged");
    assert_eq!(r.slave.peer().sessions().switches(), 1);
    // Every packet of the new master was accepted: 500 ms at 5 ms.
    assert!(accepted_before >= 299 + 199, "{accepted_before}");
    assert_eq!(r.slave.counts().rejected, 0);
}

/// The dynamic robot stops once its sonars have been silent for the
/// timeout (250 ms here), and not before.
#[test]
fn the_dynamic_robot_stops_when_its_sonars_fall_silent() {
    let script = Script {
        sonar_stops_at: Some(1000),
        ..NONE
    };
    let r = run(WmrMode::DynamicRate, 2000, script);
    // The last sample was at 950 ms: the command is the law's until 1200 ms.
    assert!(moving(&r, 20, 1200));
    // Stopped: the brake `−b v` of a robot at rest is exactly zero.
    assert!(stopped(&r, 1202, 2000));
}
