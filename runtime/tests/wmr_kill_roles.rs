//! kill -9 of the WMR master and of the WMR slave of a four-process run
//! (recorder, plant, slave, master of the kinematic '8', Fig. 5.12), and
//! a new process of that role started 2 s later: the robot is stopped
//! while the victim is dead, and stays stopped after the restart, since
//! a restarted side (a new master's session, a slave started without
//! `--start-at`) waits for the operator's re-engage and the WMR's
//! scripted operator has none (the plant's device reports no button: the
//! WMR scenarios have no `[reengage]`, the driver never presses).
//!
//! Every run: the four processes share `--start-at` (the first slave
//! starts engaged), the driver takes the robot along the '8' at 0.25 m/s,
//! the victim is killed at 4 s, a new one started at 6 s, the run ends
//! at 10 s. The robot is the kinematic one without servo lag (3.4): its
//! `(ν, ω)` is the command, so a stopped robot's is exactly 0 (bound:
//! theory, 1e-9 for the trace's printing). Nothing here asserts a latency
//! or a duration of the host.

mod common;

use std::path::PathBuf;

use common::{Csv, count, finish, json, sleep_until, start_role, unix_now};
use teleop_runtime::loops::wmr_plant::COMMAND_TIMEOUT;

/// Seconds of the run, from its scheduled start.
const RUN: f64 = 10.0;
/// When the victim is killed.
const KILL_AT: f64 = 4.0;
/// When its successor is started.
const RESTART_AT: f64 = 6.0;
/// A stopped robot's `|ν|`, `|ω|` (theory: 0).
const STOPPED: f64 = 1e-9;

const SCENARIO: &str = "wmr_fig5_12_kin_heading_short";

struct Run {
    dir: PathBuf,
    log: String,
    trace: Csv,
    cfg: teleop_runtime::config::WmrRunConfig,
}

impl Run {
    fn loops(&self, role: &str) -> serde_json::Value {
        json(&self.dir.join(role).join("loops.json"))
    }

    fn restarted(&self, role: &str) -> serde_json::Value {
        json(&self.dir.join("restarted").join(role).join("loops.json"))
    }

    /// The largest `max(|ν|, |ω|)` of the rows with `from <= t < to`.
    fn speed(&self, from: f64, to: f64) -> f64 {
        let (nu, omega) = (self.trace.col("nu"), self.trace.col("omega"));
        self.trace
            .rows(from, to)
            .map(|i| {
                assert!(nu[i].is_finite(), "robot unseen at row {i}\n{}", self.log);
                nu[i].abs().max(omega[i].abs())
            })
            .fold(0.0, f64::max)
    }

    /// The largest `|(f₁, f₂)|`, the device force, over `from <= t < to`.
    fn force(&self, from: f64, to: f64) -> f64 {
        let (f1, f2) = (self.trace.col("f1"), self.trace.col("f2"));
        self.trace
            .rows(from, to)
            .map(|i| f1[i].hypot(f2[i]))
            .filter(|f| f.is_finite())
            .fold(0.0, f64::max)
    }
}

/// The four-process run with `victim` killed at [`KILL_AT`] and restarted
/// at [`RESTART_AT`] (without `--start-at`: a restart).
fn kill_and_restart(victim: &str) -> Run {
    let _one = common::one_run_at_a_time();
    let dir = common::scratch("wmrkill", victim);
    let ns = format!("teleop-wmrkill-{}-{victim}", std::process::id());
    let config = dir.join("run.toml");
    let text = format!("[rt]\nscenario = \"{SCENARIO}\"\nseed = 1\n\n[run]\nduration = {RUN:?}\n");
    std::fs::write(&config, &text).unwrap();
    let cfg = match teleop_runtime::config::AnyRunConfig::load(Some(&text), None).unwrap() {
        teleop_runtime::config::AnyRunConfig::Wmr(c) => c,
        _ => panic!("{SCENARIO} is not a WMR scenario"),
    };
    let at = unix_now() + 1.5;
    let secs = |s: f64| format!("{s:.2}s");
    let mut procs: Vec<(&str, std::process::Child)> = ["recorder", "plant", "slave", "master"]
        .into_iter()
        .map(|role| {
            let run = if role == "recorder" { RUN + 0.2 } else { RUN };
            (
                role,
                start_role(role, &ns, &dir, &config, &secs(run), Some(at)),
            )
        })
        .collect();
    sleep_until(at + KILL_AT);
    let i = procs.iter().position(|(r, _)| *r == victim).unwrap();
    let (_, mut killed) = procs.remove(i);
    killed.kill().unwrap(); // SIGKILL: no destructor, no safe stop
    let _ = killed.wait();
    sleep_until(at + RESTART_AT);
    let left = at + RUN - unix_now() - 0.3;
    let new = start_role(
        victim,
        &ns,
        &dir.join("restarted"),
        &config,
        &secs(left),
        None,
    );
    procs.push(("restarted", new));
    let mut log = String::new();
    for (role, c) in procs {
        let (status, text) = finish(c, role, 60);
        log.push_str(&text);
        // 1: a recorder whose report has a failing check (the route's).
        let ok = status.success() || (role == "recorder" && status.code() == Some(1));
        assert!(ok, "{role}: {log}");
    }
    Run {
        trace: Csv::read(&dir.join("recorder/trace.csv")),
        dir,
        log,
        cfg,
    }
}

/// The master killed: the device's force goes to zero (the plant's
/// amplifier drops a stale force); the slave hears nothing, its watchdog
/// trips at `T_hold` after the last packet accepted and stops the robot
/// (`ν = ω = 0`, the slave's hold); the new master's packets (a new
/// session, adopted as a switch) do not move it: after a silence past
/// `T_hold` the watchdog waits for the operator's re-engage (no automatic
/// re-engagement), so the robot stays stopped to the end of the run.
/// Fails on a slave that follows the last `q(k)` it had (no hold on
/// silence: shown, the robot ran on at 0.47 m/s). The switch being a link
/// loss of its own is not what this run tests: the restart comes 2 s
/// after the kill, past `T_hold` = 1 s (with the switch not a link loss
/// this test still passes).
#[test]
fn a_killed_wmr_master_stops_the_robot_and_a_new_one_is_not_followed_without_reengage() {
    let r = kill_and_restart("master");
    let log = &r.log;
    let sc = &r.cfg.scenario;
    let moving = r.speed(2.0, KILL_AT);
    assert!(moving > 0.1, "the robot never drove: {moving}\n{log}");
    // Held at T_hold after the old master's last packet at the latest
    // (its one-way delay, a slave period, a trace row): theory.
    let latest = KILL_AT
        + sc.link.master_to_slave.delay.bounds().1
        + sc.watchdog.hold_after
        + sc.loops.slave
        + sc.run.record_period;
    let held = r.speed(latest, RUN - 0.1);
    assert!(held < STOPPED, "robot at {held} after {latest} s\n{log}");
    // The device's amplifier let go of the dead master's last force: zero
    // force from its hold on, until the new master's first force after
    // 6 s (2000 device periods; 1900 leaves the amplifier's hold).
    let p = r.loops("plant");
    let stale = count(&p, &["counts", "plant", "stale_force_ticks"]);
    assert!(stale > 1900, "stale force ticks {stale}: {p}");
    let v = r.loops("slave");
    assert!(
        count(&v, &["counts", "slave", "watchdog_trips"]) >= 1,
        "{v}"
    );
    // The new master got through (its session adopted as a switch) and
    // reads its device and the slave's feedback.
    assert_eq!(
        v["counts"]["slave"]["sessions"]["switches"], 1,
        "{v}\n{log}"
    );
    let m = r.restarted("master");
    assert!(count(&m, &["counts", "master", "accepted"]) > 10, "{m}");
    assert!(
        count(&m, &["counts", "master", "bad_readings"]) < 100,
        "{m}"
    );
    println!(
        "WMR master killed: robot at up to {moving:.3} before, {held:e} from {latest:.3} s to the end; stale force ticks {stale}; slave trips {}, new master accepted {}",
        count(&v, &["counts", "slave", "watchdog_trips"]),
        count(&m, &["counts", "master", "accepted"]),
    );
}

/// The slave killed: the robot's own watchdog stops it
/// ([`COMMAND_TIMEOUT`] after the last command, as a Pioneer's firmware);
/// the new slave starts held (`start_held`, no `--start-at`), commands
/// the stop and waits for the operator's re-engage: the robot stays
/// stopped to the end. The master takes the new slave's session (one
/// switch). Fails on a robot that keeps the last command of a dead
/// client (shown: it drove on at 0.22 m/s), and on a restarted slave that
/// starts engaged (shown: it followed the master at 0.79 m/s). The device
/// force while no slave runs is not zero: the master's law keeps its
/// centring spring and the coupling to the last `ȳ` (passive, measured
/// and printed, not asserted).
#[test]
fn a_killed_wmr_slave_leaves_the_robot_stopped_and_a_new_one_starts_held() {
    let r = kill_and_restart("slave");
    let log = &r.log;
    let sc = &r.cfg.scenario;
    let moving = r.speed(2.0, KILL_AT);
    assert!(moving > 0.1, "the robot never drove: {moving}\n{log}");
    // Stopped a command timeout after the last command at the latest
    // (a robot step, a trace row): theory.
    let latest = KILL_AT + COMMAND_TIMEOUT + sc.loops.slave + sc.run.record_period;
    let held = r.speed(latest, RUN - 0.1);
    assert!(held < STOPPED, "robot at {held} after {latest} s\n{log}");
    let p = r.loops("plant");
    // Dead from 4 s to the new slave's first command after 6 s: at least
    // (2 s - COMMAND_TIMEOUT) of 2 ms robot steps stopped by the robot.
    let timeout = count(&p, &["counts", "plant", "command_timeout_steps"]);
    let least = ((RESTART_AT - KILL_AT - COMMAND_TIMEOUT) / sc.loops.slave) as u64;
    assert!(timeout >= least, "{timeout} < {least}: {p}\n{log}");
    let s = r.restarted("slave");
    assert_eq!(s["counts"]["slave"]["start_held"], true, "{s}");
    assert!(count(&s, &["counts", "slave", "accepted"]) > 10, "{s}");
    assert_eq!(s["counts"]["slave"]["sessions"]["switches"], 0, "{s}");
    let m = r.loops("master");
    assert_eq!(
        m["counts"]["master"]["sessions"]["switches"], 1,
        "{m}\n{log}"
    );
    // The device force while no slave runs: the master's own law (the
    // centring spring and the coupling to the last ȳ), measured, not zero.
    let force = r.force(KILL_AT + 0.5, RESTART_AT);
    println!(
        "WMR slave killed: robot at up to {moving:.3} before, {held:e} from {latest:.3} s to the end; robot watchdog steps {timeout} (>= {least}); new slave accepted {}; device force up to {force:.3} N while no slave ran",
        count(&s, &["counts", "slave", "accepted"]),
    );
}
