//! kill -9 of each role of a four-process run (recorder, plant, slave,
//! master), and a new process of that role started 2 s later: what each
//! survivor does is safe, the recorder sees all of it, and the restarted
//! role resumes.
//!
//! Every run: the four processes share `--start-at` (the run's scheduled
//! start, so the first slave starts engaged), the operator of
//! `uav_teleop` pushes the UAV east from 2 s, the victim is killed at
//! 4 s and a new one started at 6 s (without `--start-at`: a restart),
//! the scripted operator presses re-engage at 9-9.5 s (`[reengage]`),
//! the run ends at 12 s. Nothing here asserts a latency or a duration of
//! the host: the checks are on what the processes recorded and counted.

mod common;

use std::path::{Path, PathBuf};

use common::{Csv, check, count, finish, json, sleep_until, start_role, unix_now};

/// Seconds of the run, from its scheduled start.
const RUN: f64 = 12.0;
/// When the victim is killed.
const KILL_AT: f64 = 4.0;
/// When its successor is started.
const RESTART_AT: f64 = 6.0;
/// When the scripted operator presses re-engage, for 0.5 s.
const PRESS_AT: f64 = 9.0;
/// The settling of a stopping virtual point (4 / `filter_a`) plus a
/// virtual-point period \[s\].
const SETTLE: f64 = 0.41;

const CONFIG: &str = "[reengage]\nat = 9.0\nfor = 0.5\n";

/// A restarted plant's script counts from its own start (6.3 s): its
/// operator presses re-engage 3 s later, at about the run's 9.3 s.
const RESTARTED_PLANT: &str = "[reengage]\nat = 3.0\nfor = 0.5\n";

struct Run {
    dir: PathBuf,
    ns: String,
    log: String,
    trace: Csv,
    summary: serde_json::Value,
}

impl Run {
    fn loops(&self, role: &str) -> serde_json::Value {
        json(&self.dir.join(role).join("loops.json"))
    }

    fn restarted(&self, role: &str) -> serde_json::Value {
        json(&self.dir.join("restarted").join(role).join("loops.json"))
    }

    /// The recorder's report (the restarted one's if the recorder was the
    /// victim).
    fn deadlines(&self, recorder: &Path) -> String {
        std::fs::read_to_string(recorder.join("deadlines.md")).unwrap()
    }
}

/// The four-process run with `victim` killed and restarted, the new one
/// with `config_again` (the run's config if `None`).
fn kill_and_restart(victim: &str, config_again: Option<&str>) -> Run {
    let _one = common::one_run_at_a_time();
    let dir = common::scratch("kill", victim);
    let ns = format!("teleop-kill-{}-{victim}", std::process::id());
    let config = dir.join("run.toml");
    std::fs::write(&config, CONFIG).unwrap();
    let again = dir.join("again.toml");
    std::fs::write(&again, config_again.unwrap_or(CONFIG)).unwrap();
    let at = unix_now() + 1.5;
    let secs = |s: f64| format!("{s:.2}s");
    let mut procs: Vec<(&str, std::process::Child)> = ["recorder", "plant", "slave", "master"]
        .into_iter()
        .map(|role| {
            let child = start_role(role, &ns, &dir, &config, &secs(RUN), Some(at));
            (role, child)
        })
        .collect();
    sleep_until(at + KILL_AT);
    let i = procs.iter().position(|(r, _)| *r == victim).unwrap();
    let (_, mut killed) = procs.remove(i);
    killed.kill().unwrap(); // SIGKILL: no destructor, no safe stop
    let _ = killed.wait();
    sleep_until(at + RESTART_AT);
    let left = at + RUN - unix_now() - 0.3 + if victim == "recorder" { 0.5 } else { 0.0 };
    let new = start_role(
        victim,
        &ns,
        &dir.join("restarted"),
        &again,
        &secs(left),
        None,
    );
    procs.push(("restarted", new));
    let mut log = String::new();
    for (role, c) in procs {
        let (status, text) = finish(c, role, 120);
        log.push_str(&text);
        // 0, or 1 for a recorder whose report has a failing check.
        assert!(matches!(status.code(), Some(0 | 1)), "{role}: {log}");
        if role != "recorder" && !(role == "restarted" && victim == "recorder") {
            assert!(status.success(), "{role}: {log}");
        }
    }
    let rec = if victim == "recorder" {
        dir.join("restarted/recorder")
    } else {
        dir.join("recorder")
    };
    let trace = Csv::read(&rec.join("trace.csv"));
    // Whoever died, the recorder wrote its rows throughout.
    let (gap, after) = largest_row_gap(&trace);
    assert!(
        gap < MAX_ROW_GAP,
        "no row for {gap} s after {after} s\n{log}"
    );
    Run {
        trace,
        summary: json(&rec.join("summary.json")),
        dir,
        ns,
        log,
    }
}

/// No two consecutive rows further apart than this: the recorder wrote
/// its rows through the death (10 ms trace, a late wake-up of the
/// normal-priority thread allowed) \[s\].
const MAX_ROW_GAP: f64 = 0.1;

fn largest_row_gap(trace: &Csv) -> (f64, f64) {
    let t = trace.col("t");
    t.windows(2)
        .map(|w| (w[1] - w[0], w[0]))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

fn fig(s: &serde_json::Value, n: &str) -> f64 {
    s["figures"][n]
        .as_f64()
        .unwrap_or_else(|| panic!("no figure {n}: {s}"))
}

/// The slave killed: the UAV commands stop and the vehicle's own failsafe
/// takes over; the recorder keeps writing rows and the UAV's truth columns
/// throughout, with `vp/state` silent only while no slave runs, and the
/// UAV clearance check sees the whole run. The new slave starts in its
/// hold state: from its start until the operator's press its virtual
/// point stands still (`|ṗ| < 2 cm/s`) and the link state is not
/// engaged; after the press it is engaged and the virtual point follows
/// the operator's push again (`|ṗ| > 0.1 m/s`, the push asks 0.3 m/s).
/// Fails on a restarted slave that engages at once, and on a recorder
/// that writes rows only on the virtual point's wake-up (no rows while
/// the slave is dead).
#[test]
fn a_killed_slave_leaves_the_vehicle_to_its_failsafe_and_a_new_one_waits_for_reengage() {
    let r = kill_and_restart("slave", None);
    let (log, tr) = (&r.log, &r.trace);
    let (gap, _) = largest_row_gap(tr);
    let x2 = tr.col("x2");
    let blind_truth: Vec<usize> = tr
        .rows(0.1, RUN - 0.1)
        .filter(|&i| x2[i].is_nan())
        .collect();
    assert!(
        blind_truth.is_empty(),
        "UAV truth unseen at rows {blind_truth:?}"
    );
    // vp/state silent from the kill until the new slave's first tick.
    let silent = fig(&r.summary, "recorder_silent_s_vp_state");
    assert!(
        (1.8..3.5).contains(&silent),
        "vp/state silent {silent} s\n{log}"
    );
    let c = check(&r.summary, "uav_min_clearance_m");
    assert!(!c["claim"].as_str().unwrap().contains("not seen"), "{c}");
    let c = check(&r.summary, "vp_min_clearance_m");
    assert!(c["claim"].as_str().unwrap().contains("not seen"), "{c}");
    let p = r.loops("plant");
    assert!(
        count(&p, &["counts", "plant", "failsafe_trips"]) >= 1,
        "{p}"
    );
    let s = r.restarted("slave");
    assert_eq!(s["counts"]["virtual_point"]["start_held"], true, "{s}");
    // The master takes the new slave's session from its first feedback
    // packet (numbered from 1 again: without the switch PSPM's gate
    // refuses them until they pass the old slave's count), and its PSPM
    // books run on across the switch.
    let m = r.loops("master");
    let ms = &m["counts"]["master"]["sessions"];
    assert_eq!(ms["peer_sessions_seen"], 2, "{ms}\n{log}");
    assert_eq!(ms["switches"], 1, "{ms}");
    let peers = ms["peers"].as_array().unwrap();
    let theirs = &s["counts"]["virtual_point"]["sessions"];
    assert_eq!(peers[1]["id"], theirs["own"]["id"], "{ms}\n{theirs}");
    assert_eq!(peers[1]["received_before_first_accept"], 0, "{ms}");
    assert!(count(&peers[1], &["accepted"]) > 50, "{ms}");
    let (a, b) = (&peers[0]["pspm"], &peers[1]["pspm"]);
    assert_eq!(a["energy_end_J"], b["energy_start_J"], "{ms}");
    // The new slave adopted the master's one session (for it, no switch).
    assert_eq!(theirs["switches"], 0, "{theirs}");
    assert_eq!(theirs["peers"][0]["id"], ms["own"]["id"], "{theirs}");
    // The new slave from its first state on.
    let link = tr.col("link_state");
    let back = tr
        .rows(RESTART_AT, RUN)
        .find(|&i| link[i].is_finite())
        .unwrap_or_else(|| panic!("the new slave never published\n{log}"));
    let t = tr.col("t");
    let mut held_speed: f64 = 0.0;
    for i in tr.rows(t[back] + SETTLE, PRESS_AT) {
        assert_ne!(
            link[i], 0.0,
            "engaged at {} s before the press\n{log}",
            t[i]
        );
        held_speed = held_speed.max(tr.norm3("pd", i));
    }
    assert!(
        held_speed < 0.02,
        "held VP moved at {held_speed} m/s\n{log}"
    );
    let engaged = tr
        .rows(PRESS_AT, RUN)
        .find(|&i| link[i] == 0.0)
        .unwrap_or_else(|| panic!("never re-engaged after the press\n{log}"));
    let moved = tr.max_norm3("pd", t[engaged], RUN);
    assert!(
        moved > 0.1,
        "re-engaged VP moved at most {moved} m/s\n{log}"
    );
    println!(
        "slave killed: largest row gap {gap:.3} s, vp/state silent {silent:.2} s, held |pd| max {held_speed:.4} m/s, engaged at {:.2} s, then |pd| up to {moved:.3} m/s",
        t[engaged]
    );
}

/// The master killed: the plant's amplifier zeroes the stale force; the
/// slave hears nothing and holds (virtual point stopped). The new master
/// opens a new session (wire v2) and numbers its packets from 1: the slave
/// adopts the session from its first packet (none refused, one switch
/// counted) and treats the switch as a link loss, so it waits for the
/// operator's re-engage (link state 3) with the virtual point still, and
/// follows the new master only after the press at 9 s. Fails without the
/// session switch (the sequence gate refuses the new master's packets
/// until they pass the old count: no re-engage at 9 s), on a switch that
/// is not a link loss (followed at once), and on a slave that follows the
/// last `q(k)` it had. The new master itself resumes: it reads the device,
/// accepts the slave's feedback, and `master/state` is heard again.
#[test]
fn a_killed_master_leaves_zero_force_and_a_held_slave_that_follows_the_new_master_after_reengage() {
    let r = kill_and_restart("master", None);
    let (log, tr) = (&r.log, &r.trace);
    let p = r.loops("plant");
    let stale = count(&p, &["counts", "plant", "stale_force_ticks"]);
    // Dead from 4 s to the new master's first force after 6 s: 2000 plant
    // periods at the least.
    assert!(stale > 1900, "stale force ticks {stale}: {p}");
    let v = r.loops("slave");
    let trips = count(&v, &["counts", "virtual_point", "watchdog_trips"]);
    assert!(trips >= 1, "{v}");
    let s = &v["counts"]["virtual_point"]["sessions"];
    assert_eq!(s["peer_sessions_seen"], 2, "{s}\n{log}");
    assert_eq!(s["switches"], 1, "{s}");
    let m = r.restarted("master");
    let peers = s["peers"].as_array().unwrap();
    let own = &m["counts"]["master"]["sessions"]["own"];
    assert_eq!(
        peers[1]["id"], own["id"],
        "the new master's session: {s}\n{own}"
    );
    assert_ne!(peers[0]["id"], peers[1]["id"]);
    assert_eq!(peers[1]["received_before_first_accept"], 0, "{s}");
    // About 100 arrive from a new master of 5 s at 5 ms with 90 % loss:
    // half of that, five standard deviations below.
    let accepted = count(&peers[1], &["accepted"]);
    assert!(accepted > 50, "{s}");
    let (t, link) = (tr.col("t"), tr.col("link_state"));
    let tripped = tr
        .rows(KILL_AT, RUN)
        .find(|&i| link[i] != 0.0)
        .unwrap_or_else(|| panic!("the slave never held\n{log}"));
    let mut speed: f64 = 0.0;
    for i in tr.rows(t[tripped], PRESS_AT) {
        assert_ne!(
            link[i], 0.0,
            "engaged at {} s before the press\n{log}",
            t[i]
        );
        // The trip's row is up to a row after the stop began; the sim's
        // link-loss check sees 0.012 m/s at SETTLE, these rows near 0.02:
        // judged from half a settling later.
        if t[i] > t[tripped] + 1.5 * SETTLE {
            speed = speed.max(tr.norm3("pd", i));
        }
    }
    assert!(speed < 0.02, "held VP moved at {speed} m/s\n{log}");
    // Held at T_hold after the old master's last packet at the latest
    // (plus its one-way delay and a virtual-point tick).
    let cfg = teleop_runtime::config::RunConfig::load(Some(CONFIG)).unwrap();
    let sc = &cfg.scenario;
    let latest = KILL_AT
        + sc.link.master_to_slave.delay.bounds().1
        + sc.watchdog.hold_after
        + sc.loops.virtual_point;
    assert!(
        t[tripped] <= latest,
        "held at {} s, not by {latest} s",
        t[tripped]
    );
    // The UAV, given a second more to track the stopped point (Th. 4.1),
    // holds too: 0.03 m/s is 2.7x the 0.011 m/s measured.
    let uav = tr.max_norm3("v", t[tripped] + 1.5 * SETTLE + 1.0, PRESS_AT);
    assert!(uav < 0.03, "UAV speed while held {uav} m/s\n{log}");
    let heard = tr
        .rows(RESTART_AT, PRESS_AT)
        .find(|&i| link[i] == 3.0)
        .unwrap_or_else(|| panic!("the new master never got through\n{log}"));
    // The press reaches the slave within a one-way delay and a few lost
    // packets: engaged again, and moving with the operator's push.
    let engaged = tr
        .rows(PRESS_AT, PRESS_AT + 1.5)
        .find(|&i| link[i] == 0.0)
        .unwrap_or_else(|| panic!("never re-engaged after the press\n{s}\n{log}"));
    let moved = tr.max_norm3("pd", t[engaged], RUN);
    assert!(
        moved > 0.1,
        "re-engaged VP moved at most {moved} m/s\n{log}"
    );
    assert!(count(&m, &["loops", "0", "cycles"]) > 4000, "{m}");
    let bad = count(&m, &["counts", "master", "bad_readings"]);
    assert!(bad < 100, "the new master lacked its device: {m}");
    assert!(count(&m, &["counts", "master", "accepted"]) > 10, "{m}");
    // The new master's books (its own reservoir) are checked from their
    // own start: the recorder's energy checks pass across the restart.
    assert_eq!(fig(&r.summary, "energy_books"), 2.0, "{log}");
    common::passed(
        &r.summary,
        &["passivity_margin_J", "storage_margin_J", "pspm_deficit_J"],
        log,
    );
    let silent = fig(&r.summary, "recorder_silent_s_master_state");
    assert!(
        (1.8..3.5).contains(&silent),
        "master/state silent {silent} s\n{log}"
    );
    println!(
        "master killed: stale force ticks {stale}, slave held from {:.2} s, the new session heard (not followed) from {:.2} s ({accepted} accepted, none refused before the first), |pd| max {speed:.4} m/s (UAV {uav:.4}), engaged at {:.2} s, then |pd| up to {moved:.3} m/s; new master's bad readings {bad}",
        t[tripped], t[heard], t[engaged]
    );
}

/// The plant killed (devices and vehicle gone): the master's readings
/// fail (counted, zero force) and it stops sending `q(k)`, so the slave
/// holds on the link's silence; the flight loop's motion capture falls
/// silent: after `FRAME_TIMEOUT` it writes no command (a real vehicle's
/// failsafe would fly) and its estimate is dropped, so the virtual point
/// stops. The new plant (vehicle back at the start) is read again by the
/// master and, its frame counter taken as new, by the flight loop, which
/// holds it where it is; the slave hears the master again but waits for
/// the operator's re-engage (pressed 3 s into the new plant's script),
/// then follows the push. The recorder marks the plant's streams silent
/// meanwhile.
#[test]
fn a_killed_plant_leaves_the_loops_in_their_safe_states_and_a_new_one_is_flown_again() {
    let r = kill_and_restart("plant", Some(RESTARTED_PLANT));
    let (log, tr) = (&r.log, &r.trace);
    let m = r.loops("master");
    let bad = count(&m, &["counts", "master", "bad_readings"]);
    assert!((1500..4000).contains(&bad), "bad readings {bad}: {m}");
    let s = r.loops("slave");
    let lost = count(&s, &["counts", "flight", "lost_ticks"]);
    assert!(lost > 50, "lost ticks {lost}: {s}");
    // 100 Hz frames: the old plant's 4 s give about 400, the new one's
    // about 550 more (932-933 measured). A new plant whose frames were
    // refused stays near 400; one slow to start on a loaded host (777
    // and 826 measured in full-suite runs) does not.
    let frames = count(&s, &["counts", "flight", "frames"]);
    assert!(
        frames > 600,
        "frames {frames}: the new plant's were refused? {s}"
    );
    // The killed plant's node is gone (removed by the new plant or by any
    // other process opening a node on this host: iceoryx2's cleanup is
    // host-wide), so the new plant could take its single-publisher streams.
    let p = r.restarted("plant");
    assert_eq!(teleop_topics::dead_nodes_of(&r.ns), 0, "{p}");
    // The new device (its own port integral) starts new books.
    assert_eq!(fig(&r.summary, "energy_books"), 2.0, "{log}");
    common::passed(
        &r.summary,
        &["passivity_margin_J", "storage_margin_J", "pspm_deficit_J"],
        log,
    );
    let silent = fig(&r.summary, "recorder_silent_s_uav_truth");
    assert!(
        (1.8..3.5).contains(&silent),
        "uav/truth silent {silent} s\n{log}"
    );
    // The virtual point stops while the vehicle is lost...
    let (t, x2, link) = (tr.col("t"), tr.col("x2"), tr.col("link_state"));
    let gone = tr
        .rows(KILL_AT, RUN)
        .find(|&i| x2[i].is_nan())
        .unwrap_or_else(|| panic!("truth never silent\n{log}"));
    let seen_again = tr
        .rows(t[gone], RUN)
        .find(|&i| x2[i].is_finite())
        .unwrap_or_else(|| panic!("truth never back\n{log}"));
    // Lost FRAME_TIMEOUT after the last frame, then the stop settles.
    let stop_from = t[gone] + 0.5 + 2.0 * SETTLE;
    let stopped = tr.max_norm3("pd", stop_from, t[seen_again]);
    assert!(
        stopped < 0.02,
        "VP moved at {stopped} m/s with the vehicle lost\n{log}"
    );
    // ...waits for the new operator's re-engage, which its script presses
    // 3 s after the new plant's own start (the run's end less the plant's
    // duration, given to 0.1 s), not after the recorder first sees its
    // truth: on a loaded host that came up to 0.5 s later, and an
    // engagement after the real press looked early ("engaged at 9.43 s").
    let plant_start = RUN - r.restarted("plant")["duration_s"].as_f64().unwrap();
    let press = plant_start + 3.0 - 0.05;
    for i in tr.rows(t[seen_again], press) {
        assert_ne!(
            link[i], 0.0,
            "engaged at {} s before the press\n{log}",
            t[i]
        );
    }
    // ...and then follows the operator again on the new vehicle.
    let moved = tr.max_norm3("pd", press, RUN);
    assert!(
        moved > 0.1,
        "VP on the new vehicle moved at most {moved} m/s\n{log}"
    );
    println!(
        "plant killed: master bad readings {bad}, flight lost ticks {lost}, frames {frames}, VP |pd| max {stopped:.4} m/s while lost, {moved:.3} m/s after the press"
    );
}

/// The recorder killed: the loops do not depend on it (iceoryx2's safe
/// overflow never blocks a publisher): each runs to the end of the run,
/// every period executed or counted missed, under 5 % missed besides the
/// share of its CPU the hypervisor stole (`steal_fraction`: 16-17 % in
/// two runs on this host right after long builds, with 8-9 % of the
/// plant's periods missed) and no wake-up later than 250 ms (a loop
/// blocked by a publisher waiting on the dead subscriber would miss every
/// period from the kill on, two thirds of the run), and ends cleanly. The new recorder records from its start, hears every stream
/// and sees every loop on `diag/loops`.
#[test]
fn a_killed_recorder_leaves_the_loops_on_time_and_a_new_one_records() {
    let r = kill_and_restart("recorder", None);
    let log = &r.log;
    let mut seen = Vec::new();
    for (role, loops) in [
        ("plant", &[("plant", 0.001)][..]),
        ("master", &[("master", 0.001)][..]),
        ("slave", &[("virtual_point", 0.01), ("flight", 0.02)][..]),
    ] {
        let l = r.loops(role);
        for (k, (name, period)) in loops.iter().enumerate() {
            assert_eq!(l["loops"][k]["name"], *name, "{l}");
            // The share of the loop's CPU the hypervisor took (its vCPU
            // did not run): no loop runs a period in it.
            let stolen = l["loops"][k]["steal_fraction"].as_f64().unwrap_or(0.0);
            let k = k.to_string();
            let cycles = count(&l, &["loops", &k, "cycles"]) as f64;
            let missed = count(&l, &["loops", &k, "missed"]) as f64;
            let late = count(&l, &["loops", &k, "lateness", "max_ns"]) as f64 * 1e-9;
            let periods = RUN / period;
            assert!(
                cycles + missed > 0.99 * periods,
                "{name}: {cycles} cycles + {missed} missed of {periods}\n{log}"
            );
            assert!(
                missed < (0.05 + stolen) * periods,
                "{name}: {missed} missed, {:.1} % of its CPU stolen\n{log}",
                100.0 * stolen
            );
            assert!(late < 0.25, "{name}: woke {late} s late\n{log}");
            seen.push(format!(
                "{name} {missed} missed ({:.1} % stolen), {:.1} ms latest",
                100.0 * stolen,
                late * 1e3
            ));
        }
    }
    let rows = fig(&r.summary, "recorder_rows");
    assert!(rows > 400.0, "rows {rows}\n{log}");
    let md = r.deadlines(&r.dir.join("restarted/recorder"));
    for l in ["plant", "master", "virtual_point", "flight"] {
        assert!(md.contains(&format!("| {l} |")), "{l} missing:\n{md}");
    }
    assert!(md.contains("No stream fell silent."), "{md}");
    // Its energy books begin at its first paired sample, mid-run.
    common::passed(
        &r.summary,
        &["passivity_margin_J", "storage_margin_J", "pspm_deficit_J"],
        log,
    );
    println!(
        "recorder killed: {}; the new recorder wrote {rows} rows",
        seen.join(", ")
    );
}
