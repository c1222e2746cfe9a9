//! The wheeled robot in real time: each of the four tele-driving modes of
//! ch. 3 runs in `teleop run` (plant, 1 kHz master, 500 Hz slave, relay
//! and recorder as threads, the emulated link) for a few seconds, and its
//! check figures are compared with the simulator's at the same seed and
//! configuration.
//!
//! Thresholds, and why:
//! - both pass the energy checks (port and storage margins ≥ −0.3 mJ,
//!   `rt.storage_tolerance`; the deficit ≤ 1e-12 J): the books are the
//!   same sums, the rt ones paired across threads;
//! - the worst port and storage margins agree within 1 mJ: in 6 s they are
//!   set by the start (`E(0)` = 50 mJ per axis) and the receptions, which
//!   the same seed makes the same packets; rt differs by its timing (a
//!   packet arrives a tick later, the hand acts on a state a step older);
//! - the closest approach to an obstacle within 5 cm: the robot drives
//!   about 1 m in 6 s at 0.25 m/s, a 20 ms difference in the script is
//!   5 mm and the rt jitter of the packets' arrival a few more;
//! - the device travel used within 0.1 (of the half travel): the hand's
//!   excursion depends on the feedback's timing, not its shape;
//! - the accepted `q(k)` packets within 25 % (as the UAV's sim-vs-rt test:
//!   same fates for the k-th packet, but the rt master may send a packet
//!   more or less in 6 s and a late arrival is refused as stale).

mod common;

use common::{check, finish, json, scratch, teleop};
use std::process::{Command, Stdio};

/// One scenario per mode (dynamic heading, dynamic rate, kinematic
/// heading, kinematic rate): the '8' of §5.1 with 0.25-0.35 s RTT.
const MODES: [&str; 4] = [
    "wmr_fig5_6_eight_short",
    "wmr_fig5_9_rate_short",
    "wmr_fig5_12_kin_heading_short",
    "wmr_fig5_14_kin_rate_short",
];

/// The run's length \[s\].
const SECONDS: f64 = 6.0;

fn value(s: &serde_json::Value, name: &str) -> f64 {
    check(s, name)["value"].as_f64().unwrap_or(f64::NAN)
}

#[test]
fn each_wmr_mode_runs_in_real_time_and_agrees_with_the_simulator() {
    let overrides = format!("[run]\nduration = {SECONDS}\n");
    let mut lines = Vec::new();
    for name in MODES {
        let info = teleop_sim::scenario::find(name).unwrap();
        let sim = (info.run)(Some(&overrides), 1, &mut |_| {})
            .unwrap()
            .summary;
        let sim: serde_json::Value = serde_json::from_str(&sim.to_json()).unwrap();
        let dir = scratch("wmr", name);
        let config = dir.join("run.toml");
        std::fs::write(&config, format!("{overrides}[rt]\nseed = 1\n")).unwrap();
        let ns = format!("teleop-it-{}-{name}", std::process::id());
        let child = Command::new(teleop())
            .args(["run", "--scenario", name, "--namespace", &ns, "--config"])
            .arg(&config)
            .arg("--out")
            .arg(dir.join("out"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (status, text) = finish(child, name, 60);
        // 1: a check failed (the route of a 130 s scenario is not finished
        // in 6 s); judged below, check by check.
        assert!(matches!(status.code(), Some(0 | 1)), "{text}");
        let rt = json(&dir.join("out/summary.json"));
        for s in [&sim, &rt] {
            for c in common::WMR_SHORT_CHECKS {
                assert_eq!(check(s, c)["passed"], true, "{name} {c}: {s}\n{text}");
            }
        }
        for (c, bound) in [
            ("port1_margin_J", 1e-3),
            ("port2_margin_J", 1e-3),
            ("storage_margin_J", 1e-3),
            ("min_distance_to_obstacles_m", 0.05),
            ("device_travel_used", 0.1),
        ] {
            let (a, b) = (value(&sim, c), value(&rt, c));
            assert!(
                (a - b).abs() <= bound,
                "{name} {c}: sim {a} rt {b} (bound {bound})\n{text}"
            );
            lines.push(format!("{name} {c}: sim {a:.6} rt {b:.6}"));
        }
        let acc = |s: &serde_json::Value| {
            s["packets"]["master_to_slave"]["accepted"]
                .as_f64()
                .unwrap()
        };
        let (a, b) = (acc(&sim), acc(&rt));
        assert!(
            (b / a - 1.0).abs() < 0.25,
            "{name} accepted q(k): sim {a} rt {b}\n{text}"
        );
        lines.push(format!("{name} accepted q(k): sim {a} rt {b}"));
    }
    println!("{}", lines.join("\n"));
}
