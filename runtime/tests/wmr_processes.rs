//! The wheeled robot's `teleop run` as separate OS processes wired
//! through iceoryx2 (one role each: recorder, plant, slave, master, with
//! one `--start-at`), the link emulated in the slave's process: the
//! packets go both ways and the short run's checks hold.
//!
//! Nothing here asserts a latency or a duration: the processes run for a
//! fixed span and the checks are on what they counted and recorded.
//!
//! Bounds, and why:
//! - energy (port and storage margins, deficit): theory (Th. 3.3 i),
//!   (3.39)-(3.42), Algorithm 1), judged by the scenario's own checks with
//!   the rt slack `rt.storage_tolerance`;
//! - clearance and device travel: the scenario's checks (the robot drives
//!   about 1.5 m in 8 s at 0.25 m/s, clear of the pillars);
//! - accepted packets each way ≥ 40: at 90 % loss, one packet offered per
//!   5 ms, about 6.5 s of the 8 s after the first arrivals (the slave's
//!   first feedback waits for the master's first packet, 0.15 s each
//!   way), the expectation is ≈ 130 accepted per direction (measured: see
//!   the test's output); 40 is a third of it, far beyond the binomial
//!   spread (σ ≈ 11) and still far from 0, what a broken wiring gives;
//! - refused frames 0 and the relays' delivered equal to what the loops
//!   decoded: one host, one session each, nothing between them to refuse.

mod common;

use common::{WMR_SHORT_CHECKS, count, finish, json, passed, scratch, start_role as start};

/// The kinematic heading mode (Fig. 5.12): the cheapest plant to step.
const SCENARIO: &str = "wmr_fig5_12_kin_heading_short";

/// The run's config: the scenario, 8 s of it, seed 1.
fn config(dir: &std::path::Path) -> std::path::PathBuf {
    let p = dir.join("run.toml");
    std::fs::write(
        &p,
        format!("[rt]\nscenario = \"{SCENARIO}\"\nseed = 1\n\n[run]\nduration = 8.0\n"),
    )
    .unwrap();
    p
}

#[test]
fn four_wmr_processes_teleoperate_the_robot_both_ways_and_pass_the_short_checks() {
    let dir = scratch("wmrproc", "four");
    let ns = format!("teleop-it-{}-wmr4", std::process::id());
    let config = config(&dir);
    let at = Some(common::unix_now() + 1.5);
    let recorder = start("recorder", &ns, &dir, &config, "8.5s", at);
    let plant = start("plant", &ns, &dir, &config, "8s", at);
    let slave = start("slave", &ns, &dir, &config, "8s", at);
    let master = start("master", &ns, &dir, &config, "8s", at);
    let mut log = String::new();
    for (c, what) in [(plant, "plant"), (slave, "slave"), (master, "master")] {
        let (status, text) = finish(c, what, 60);
        assert!(status.success(), "{text}");
        log.push_str(&text);
    }
    let (status, text) = finish(recorder, "recorder", 60);
    log.push_str(&text);
    // 1: a check of the whole route failed (judged below, check by check).
    assert!(matches!(status.code(), Some(0 | 1)), "{log}");
    let summary = json(&dir.join("recorder/summary.json"));
    passed(&summary, &WMR_SHORT_CHECKS, &log);
    // Each loop ran in its own process and said so in its loops.json.
    let l = |role: &str| json(&dir.join(role).join("loops.json"));
    let (p, m, s) = (l("plant"), l("master"), l("slave"));
    for (role, v, name) in [
        ("plant", &p, "plant"),
        ("master", &m, "master"),
        ("slave", &s, "slave"),
    ] {
        assert_eq!(v["role"], role, "{v}");
        assert_eq!(v["loops"][0]["name"], name, "{v}");
        assert!(count(v, &["loops", "0", "cycles"]) > 1000, "{role}: {v}");
    }
    let m_acc = count(&m, &["counts", "master", "accepted"]);
    let s_acc = count(&s, &["counts", "slave", "accepted"]);
    println!(
        "accepted: master {m_acc} (of {} received), slave {s_acc} (of {}); sent: master {}, slave {}",
        count(&m, &["counts", "master", "received"]),
        count(&s, &["counts", "slave", "received"]),
        count(&m, &["counts", "master", "sent"]),
        count(&s, &["counts", "slave", "sent"]),
    );
    assert!(m_acc >= 40, "feedback accepted {m_acc}: {m}\n{log}");
    assert!(s_acc >= 40, "q(k) accepted {s_acc}: {s}\n{log}");
    for (side, v) in [("master", &m), ("slave", &s)] {
        let refused = &v["counts"][side]["frames"]["refused"];
        assert_eq!(refused, &serde_json::json!({}), "{side}: {v}");
        assert_eq!(v["counts"][side]["watchdog_trips"], 0, "{side}: {v}");
    }
    // Each direction's emulated relay ran in its receiving process: what
    // it delivered is what that loop took, but for the last few frames in
    // flight when the loop stopped (the relay stops after the loops).
    for (side, v, relay) in [
        ("master", &m, "slave_to_master"),
        ("slave", &s, "master_to_slave"),
    ] {
        let delivered = count(v, &["counts", "link", "relays", relay, "delivered"]);
        let frames = count(v, &["counts", side, "frames", "frames"]);
        println!("{relay}: delivered {delivered}, frames taken by the {side} {frames}");
        assert!(
            frames <= delivered && delivered <= frames + 10,
            "{side}: {v}"
        );
    }
}
