//! The storage inequality (4.39) in `teleop run` through an injected stall
//! of the master thread (`[faults] stall`): while the master sleeps, the
//! plant's simulated amplifier lets go of the stale force after
//! `HOLD_PERIODS` servo periods and says where the tip was when it did;
//! the master's next tick books the rest of that period as zero force
//! (`HapticMaster::release`), so the books stay exact and the per-sample
//! check with PSPM's pending term passes with the rt tolerance. The
//! counterpart: the same stall with an amplifier that does not say where
//! it let go (`silent_amplifier`, as a real amplifier's watchdog is not
//! observable) leaves the books assuming the force held through the
//! stall, and the same check fails on that leak. Late force writes (a
//! servo preempted inside its tick) are booked from the device's reported
//! actuator work, exactly; without it the same check fails. Nothing here asserts a
//! duration of the host: the stall is a sleep the loop counts as missed
//! periods, and the checks are on what the run booked. The WMR run
//! (`wmr_fig5_6_eight_short`) is held to the same: a stalled master and
//! a stalled plant, booked, and the same stalls with a silent amplifier.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{check, json, output_text, teleop};

/// The stall: the master's thread sleeps 60 ms once, 3 s into the run,
/// while the scripted operator pushes against the coupling spring (from
/// 2 s). 60 periods at 1 kHz: 24 times the amplifier's hold.
const STALL: &str = "[faults]\nstall = [{ loop = \"master\", at = 3.0, ms = 60.0 }]\n";

/// The WMR stalls: the master's thread sleeps 60 ms 3 s into the drive
/// (the operator is pushing the stick forward along the eight), the
/// plant's 80 ms at 4 s (the master's readings go stale after the rt
/// default's 20 ms and are refused: zero force, the law's safe state).
const WMR_STALLS: &str = "[faults]\nstall = [{ loop = \"master\", at = 3.0, ms = 60.0 }, \
                          { loop = \"plant\", at = 4.0, ms = 80.0 }]\n";

/// The energy checks of a WMR run (Th. 3.1 i, 3.x; Algorithm 1).
const WMR_ENERGY_CHECKS: [&str; 4] = [
    "port1_margin_J",
    "port2_margin_J",
    "storage_margin_J",
    "pspm_deficit_J",
];

/// Runs 5 s of the default scenario with `faults`; the report directory,
/// the exit status's code and the log.
fn run(name: &str, faults: &str) -> (PathBuf, Option<i32>, String) {
    run_scenario("uav_teleop", name, faults)
}

/// Runs 5 s of `scenario` with `faults`, as [`run`].
fn run_scenario(scenario: &str, name: &str, faults: &str) -> (PathBuf, Option<i32>, String) {
    let _one = common::one_run_at_a_time();
    let dir = common::scratch("stall", name);
    let cfg = dir.join("run.toml");
    std::fs::write(&cfg, faults).unwrap();
    let out = Command::new(teleop())
        .args(["run", "--scenario", scenario])
        .args(["--duration", "5s", "--namespace"])
        .arg(format!("teleop-stall-{}-{name}", std::process::id()))
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let out_dir = dir.join("out");
    (out_dir, out.status.code(), output_text(&out))
}

fn figure(summary: &serde_json::Value, name: &str) -> f64 {
    summary["figures"][name]
        .as_f64()
        .unwrap_or_else(|| panic!("no figure {name}: {summary}"))
}

/// The stall happened as injected: the master missed its periods, and the
/// plant's amplifier let go of the stale force.
fn stalled(out: &Path, log: &str) -> (u64, u64) {
    let loops = json(&out.join("loops.json"));
    let master = loops["loops"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["name"] == "master")
        .unwrap_or_else(|| panic!("no master loop: {loops}"));
    let missed = master["missed"].as_u64().unwrap();
    let stale = loops["counts"]["plant"]["stale_force_ticks"]
        .as_u64()
        .unwrap();
    // 60 ms asleep: at least 55 periods missed and 55 plant steps without
    // a force (the hold takes 2.5 of them).
    assert!(missed >= 55, "master missed {missed}\n{log}");
    assert!(stale >= 55, "stale force ticks {stale}\n{log}");
    (missed, stale)
}

#[test]
fn a_stalled_master_is_booked_and_the_storage_inequality_holds() {
    let (out, code, log) = run("booked", STALL);
    assert_eq!(code, Some(0), "{log}");
    let (missed, stale) = stalled(&out, &log);
    let summary = json(&out.join("summary.json"));
    common::passed(
        &summary,
        &["passivity_margin_J", "storage_margin_J", "pspm_deficit_J"],
        &log,
    );
    let releases = figure(&summary, "master_device_releases");
    assert!(releases >= 1.0, "no release booked\n{log}");
    let storage = check(&summary, "storage_margin_J")["value"]
        .as_f64()
        .unwrap();
    println!(
        "master stall booked: {missed} periods missed, {stale} plant steps without force, {releases} releases, storage margin {storage:e} J"
    );
}

#[test]
fn with_a_silent_amplifier_the_same_stall_fails_the_storage_check() {
    let faults = format!("{STALL}silent_amplifier = true\n");
    let (out, code, log) = run("silent", &faults);
    stalled(&out, &log);
    let summary = json(&out.join("summary.json"));
    let storage = check(&summary, "storage_margin_J");
    assert_eq!(storage["passed"], false, "{storage}\n{log}");
    assert_eq!(code, Some(1), "a failing check exits 1\n{log}");
    assert_eq!(figure(&summary, "master_device_releases"), 0.0);
    println!(
        "master stall, silent amplifier: storage margin {} J (bound {})",
        storage["value"], storage["bound"]
    );
}

/// Late force writes (`[faults] late_write`): from 1 s on, every 20 ms,
/// one master tick writes its force 3 ms after its device read (a servo
/// preempted inside its tick, as a loaded host does). The plant meanwhile
/// holds the previous force, lets go of it past its hold, and mostly takes
/// the late one before the master's next reading, so the release is
/// seldom reported (once in some runs, never in others): only the
/// device's reported actuator work (`HapticMaster::measured_work`) books
/// what it applied. The encoder is
/// exact here (`resolution = 0`), so the books must be exact: the storage
/// bound is round-off (1e-9 J; measured 0 J), not the rt tolerance that
/// covers encoder quantisation.
const LATE_WRITES: &str = "[phantom]\nresolution = 0.0\n[rt]\nstorage_tolerance = 1e-9\n\
                           [faults]\nlate_write = { at = 1.0, every = 0.02, ms = 3.0 }\n";

/// The late writes happened as injected: 200 in the 4 s from 1 s to the
/// end (one tick of 200 at the run's end may be cut), and the amplifier
/// let go of a stale force in many of them. Returns the releases the
/// master heard of.
fn written_late(out: &Path, log: &str) -> u64 {
    let loops = json(&out.join("loops.json"));
    let late = loops["counts"]["master"]["late_writes"].as_u64().unwrap();
    let stale = loops["counts"]["plant"]["stale_force_ticks"]
        .as_u64()
        .unwrap();
    let releases = loops["counts"]["master"]["releases"].as_u64().unwrap();
    assert!((199..=200).contains(&late), "late writes {late}\n{log}");
    assert!(stale >= 100, "stale force ticks {stale}\n{log}");
    releases
}

#[test]
fn late_force_writes_are_booked_from_the_actuators_work() {
    let (out, code, log) = run("late", LATE_WRITES);
    assert_eq!(code, Some(0), "{log}");
    let releases = written_late(&out, &log);
    let summary = json(&out.join("summary.json"));
    common::passed(
        &summary,
        &["passivity_margin_J", "storage_margin_J", "pspm_deficit_J"],
        &log,
    );
    println!(
        "late writes booked: {releases} releases heard of, storage margin {} J",
        check(&summary, "storage_margin_J")["value"]
    );
}

/// The counterpart: an amplifier that reports neither its work nor where
/// it let go leaves the books assuming each force held from its reading,
/// and the same check fails (measured: −4.0e-4 J against −1e-9 J; on a
/// loaded host this leak is what failed CI's storage check with the
/// encoder on, −3.1e-4 J against −3e-4 J).
#[test]
fn late_force_writes_without_the_actuators_work_fail_the_storage_check() {
    let faults = format!("{LATE_WRITES}silent_amplifier = true\n");
    let (out, code, log) = run("late-silent", &faults);
    written_late(&out, &log);
    let summary = json(&out.join("summary.json"));
    let storage = check(&summary, "storage_margin_J");
    assert_eq!(storage["passed"], false, "{storage}\n{log}");
    assert!(
        storage["value"].as_f64().unwrap() < -1e-4,
        "the leak must be well above round-off: {storage}\n{log}"
    );
    assert_eq!(code, Some(1), "a failing check exits 1\n{log}");
}

/// The WMR stalls happened as injected: the master missed its periods,
/// the plant's amplifier let go of the stale force, and the master
/// refused the plant's stale readings. Returns the report's summary.
fn wmr_stalled(out: &Path, log: &str) -> serde_json::Value {
    let summary = json(&out.join("summary.json"));
    // 60 ms without a master tick: 55 plant steps without force at least
    // (the hold takes 2.5 of them; the plant catches its missed steps up,
    // so this counts simulated time).
    let stale = figure(&summary, "rt_plant_stale_force_ticks");
    assert!(stale >= 55.0, "stale force ticks {stale}\n{log}");
    // 80 ms without a plant sample: the readings older than the driver's
    // 20 ms timeout are refused. How many is the master's ticks in those
    // 60 ms (60 on a quiet host; 52 on a loaded CI host whose master
    // skipped periods), so the count only shows that it happened. What the
    // law was given is bounded by the timeout itself (theory: nothing
    // older than 20 ms; 1 µs for the seconds' rounding), and the stall
    // shows in it: a running plant's samples are a period or two old, the
    // stalled plant's reach the timeout before they are refused (above
    // 10 ms unless the master skipped all ten periods before). A driver
    // that took the stale samples gives the law one of up to 80 ms.
    let refused = figure(&summary, "rt_master_bad_readings");
    let oldest = figure(&summary, "rt_master_oldest_reading_s");
    assert!(refused >= 1.0, "refused readings {refused}\n{log}");
    assert!(
        (0.010..=0.020_001).contains(&oldest),
        "oldest reading given to the law {oldest} s (the timeout 0.020 s)\n{log}"
    );
    summary
}

/// The same through the WMR master (its law (3.6)-(3.9), one PSPM per
/// axis): its books take the amplifier's release (`WmrMaster::release`),
/// so the per-interval storage check (the inequality of Th. 3.1 i, the rt
/// tolerance) holds through both stalls (measured: no shortfall at all).
/// The 130 s route is not driven in 5 s, so the run exits 1 on its route
/// checks; only the energy checks are read.
#[test]
fn a_stalled_wmr_master_and_plant_are_booked_and_the_storage_inequality_holds() {
    let (out, code, log) = run_scenario("wmr_fig5_6_eight_short", "wmr-booked", WMR_STALLS);
    assert!(matches!(code, Some(0 | 1)), "{log}");
    let summary = wmr_stalled(&out, &log);
    common::passed(&summary, &WMR_ENERGY_CHECKS, &log);
    let releases = figure(&summary, "rt_master_releases");
    assert!(releases >= 1.0, "no release booked\n{log}");
    println!(
        "wmr stalls booked: {releases} releases, storage margin {} J; {} readings refused, the oldest given {} s",
        check(&summary, "storage_margin_J")["value"],
        figure(&summary, "rt_master_bad_readings"),
        figure(&summary, "rt_master_oldest_reading_s")
    );
}

/// The counterpart: the amplifier does not say where it let go, the WMR
/// master's books keep the last force through the stalls, and the same
/// check fails (measured: -1.9 mJ against -3e-4 J).
#[test]
fn with_a_silent_amplifier_the_same_wmr_stalls_fail_the_storage_check() {
    let faults = format!("{WMR_STALLS}silent_amplifier = true\n");
    let (out, code, log) = run_scenario("wmr_fig5_6_eight_short", "wmr-silent", &faults);
    assert_eq!(code, Some(1), "a failing check exits 1\n{log}");
    let summary = wmr_stalled(&out, &log);
    let storage = check(&summary, "storage_margin_J");
    assert_eq!(storage["passed"], false, "{storage}\n{log}");
    assert_eq!(figure(&summary, "rt_master_releases"), 0.0);
    println!(
        "wmr stalls, silent amplifier: storage margin {} J (bound {})",
        storage["value"], storage["bound"]
    );
}

/// The WMR slave's thread sleeps 300 ms once, 3 s into the drive.
const WMR_SLAVE_STALL: &str = "[faults]\nstall = [{ loop = \"slave\", at = 3.0, ms = 300.0 }]\n";

/// A stalled WMR slave: the robot stops by its own watchdog (no command
/// for 0.1 s, `COMMAND_TIMEOUT`, then ν = ω = 0 until commands come
/// again: 100 robot steps of 2 ms predicted), the recorder names the
/// `wmr/slave` silence (silent after 0.1 s, `silent_after` of a 2 ms
/// stream in a 20 ms trace: 0.2 s predicted, within two trace rows), and
/// the storage inequalities hold through it.
#[test]
fn a_stalled_wmr_slave_stops_the_robot_and_its_silence_is_named() {
    let (out, code, log) = run_scenario(
        "wmr_fig5_12_kin_heading_short",
        "wmr-slave",
        WMR_SLAVE_STALL,
    );
    assert!(matches!(code, Some(0 | 1)), "{log}");
    let summary = json(&out.join("summary.json"));
    common::passed(&summary, &WMR_ENERGY_CHECKS, &log);
    let stopped = figure(&summary, "rt_plant_command_timeout_steps");
    assert!(
        (90.0..=110.0).contains(&stopped),
        "robot steps stopped by its watchdog: {stopped} (100 predicted)\n{log}"
    );
    assert_eq!(figure(&summary, "recorder_silences"), 1.0, "{log}");
    let silent = figure(&summary, "recorder_silent_s_wmr_slave");
    assert!(
        (0.16..=0.24).contains(&silent),
        "wmr/slave silent {silent} s (0.2 s predicted)\n{log}"
    );
    let md = std::fs::read_to_string(out.join("deadlines.md")).unwrap();
    assert!(md.contains("- `wmr/slave`: 3."), "{md}");
    println!("wmr slave stall: robot stopped {stopped} steps, wmr/slave silent {silent} s");
}
