//! Sessions across process restarts (wire format v2), with `teleop run`
//! as separate OS processes over the emulated link: a master or a slave
//! killed with SIGKILL mid-run and a new one started. Its peer takes the
//! new session from the first packet it receives of it (the restarted
//! process numbers its packets from 1 again), counts the switch, and,
//! for a new master, holds the UAV until the operator re-engages.
//!
//! Plant, slave, first master and recorder share one time origin
//! (`--start-at`), so the scripted operator (who presses re-engage at
//! `[link_cut].reengage_at`, here 7 s, the cut itself placed after the
//! run) and the recorder's trace agree on the clock. The restarted process
//! starts on its own. Nothing here asserts a latency: the checks are on
//! what the processes counted and the recorder traced.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use common::{json, teleop};

/// The scripted operator's re-engage press \[s of the shared origin\].
const REENGAGE_AT: f64 = 7.0;
/// When the test kills the process \[s of the shared origin\].
const KILL_AT: f64 = 3.0;

/// The default scenario with the operator's re-engage press at
/// [`REENGAGE_AT`] for 0.5 s (`[link_cut]`, whose cut starts after the run).
fn config(dir: &Path) -> PathBuf {
    let path = dir.join("run.toml");
    std::fs::write(
        &path,
        format!(
            "[link_cut]\nstart = 1000.0\nend = 1001.0\nreengage_at = {REENGAGE_AT:?}\nreengage_for = 0.5\n"
        ),
    )
    .unwrap();
    path
}

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// `teleop run --role ROLE` for `secs`, its report in `out/ROLE`, from the
/// shared origin `at` (Unix seconds) if given.
fn spawn(role: &str, ns: &str, out: &Path, cfg: &Path, secs: u32, at: Option<f64>) -> Child {
    let mut args = vec![
        "run".to_owned(),
        format!("--role={role}"),
        format!("--namespace={ns}"),
        format!("--duration={secs}s"),
    ];
    if let Some(at) = at {
        args.push(format!("--start-at={at:.3}"));
    }
    Command::new(teleop())
        .args(&args)
        .arg("--config")
        .arg(cfg)
        .arg("--out")
        .arg(out.join(role))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn sleep_until(unix: f64) {
    let ahead = unix - unix_now();
    if ahead > 0.0 {
        std::thread::sleep(Duration::from_secs_f64(ahead));
    }
}

/// The recorder's trace: `(t, link state code, |ṗ| of the virtual point,
/// |v| of the UAV)` per row.
fn trace(path: &Path) -> Vec<(f64, f64, f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let names: Vec<&str> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|h| h.split(' ').next().unwrap())
        .collect();
    let col = |n: &str| names.iter().position(|c| *c == n).unwrap();
    let (t, link) = (col("t"), col("link_state"));
    let pd = [col("pd1"), col("pd2"), col("pd3")];
    let v = [col("v1"), col("v2"), col("v3")];
    lines
        .map(|l| {
            let x: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
            let norm = |i: [usize; 3]| i.iter().map(|&i| x[i] * x[i]).sum::<f64>().sqrt();
            (x[t], x[link], norm(pd), norm(v))
        })
        .collect()
}

/// The peer sessions a loop saw, from its process's `loops.json`.
fn sessions<'a>(loops: &'a serde_json::Value, side: &str) -> &'a serde_json::Value {
    &loops["counts"][side]["sessions"]
}

struct Run {
    dir: PathBuf,
    log: String,
    /// When the victim was killed \[s of the shared origin\].
    killed_at: f64,
}

/// Recorder, plant, slave and master from one origin; at [`KILL_AT`] the
/// `victim` role is killed with SIGKILL and a new one started (7.5 s).
fn kill_and_restart(name: &str, victim: &str) -> Run {
    let dir = common::scratch("sessions", name);
    let ns = format!("teleop-it-{}-{name}", std::process::id());
    let cfg = config(&dir);
    // Far enough ahead for four processes to start on a busy host.
    let at = unix_now() + 4.0;
    let start = |role: &str, secs| spawn(role, &ns, &dir, &cfg, secs, Some(at));
    let recorder = start("recorder", 13);
    let plant = start("plant", 12);
    let mut first = None;
    let mut others = Vec::new();
    for role in ["slave", "master"] {
        let c = start(role, 12);
        if role == victim {
            first = Some(c);
        } else {
            others.push((c, role));
        }
    }
    sleep_until(at + KILL_AT);
    let mut first = first.unwrap();
    first.kill().unwrap(); // SIGKILL: no destructor, no last packet
    let killed_at = unix_now() - at;
    let _ = first.wait();
    let second = spawn(victim, &ns, &dir.join("second"), &cfg, 7, None);
    let mut log = String::new();
    for (c, what) in [(second, "restarted")].into_iter().chain(others) {
        let (status, text) = common::finish(c, what, 120);
        assert!(matches!(status.code(), Some(0 | 1)), "{text}");
        log.push_str(&text);
    }
    let (status, text) = common::finish(plant, "plant", 120);
    assert!(status.success(), "{text}");
    let (_, text) = common::finish(recorder, "recorder", 120);
    log.push_str(&text);
    Run {
        dir,
        log,
        killed_at,
    }
}

/// The time the virtual point's critically damped filter (4.26) of rate
/// `a` takes to slow from `v0` to `v1` once its input stops: the step
/// response `v(t) = v0 (1 + a t) e^{−a t}`, solved for `v(t) = v1`.
fn settling(a: f64, v0: f64, v1: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 50.0);
    for _ in 0..100 {
        let x: f64 = 0.5 * (lo + hi);
        if v0 * (1.0 + x) * (-x).exp() > v1 {
            lo = x;
        } else {
            hi = x;
        }
    }
    hi / a
}

/// The master killed at 3 s and a new one started: the slave adopts the
/// new master's session from its first packet (no packet of it refused),
/// counts one switch, and the virtual point, stopped at that first packet
/// (the switch is a link loss) or `T_hold` after the old master fell
/// silent, whichever came first, stays stopped (the UAV holding) until the
/// operator's re-engage at 7 s, then follows the new master. Without the
/// session switch the new master's packets, numbered from 1, are refused
/// by the slave's sequence gate: it never re-engages and lands at 8 s;
/// without the switch as a link loss, a new master that comes up within
/// `T_hold` is followed at once.
#[test]
fn a_master_killed_with_sigkill_and_restarted_is_followed_only_after_re_engage() {
    let Run {
        dir,
        log,
        killed_at,
    } = kill_and_restart("master", "master");
    let slave = json(&dir.join("slave/loops.json"));
    let new_master = json(&dir.join("second/master/loops.json"));
    let s = sessions(&slave, "virtual_point");
    assert_eq!(s["peer_sessions_seen"], 2, "{s}\n{log}");
    assert_eq!(s["switches"], 1, "{s}");
    let peers = s["peers"].as_array().unwrap();
    let own = &sessions(&new_master, "master")["own"];
    assert_eq!(peers[1]["id"], own["id"], "the new master's session: {s}");
    assert_ne!(peers[0]["id"], peers[1]["id"]);
    assert_eq!(peers[1]["received_before_first_accept"], 0, "{s}");
    let accepted = peers[1]["accepted"].as_u64().unwrap();
    assert!(accepted > 100, "{s}");
    // The new master's session saw nothing of the old one.
    assert!(own["sent"].as_u64().unwrap() > 500, "{own}");

    let cfg = teleop_runtime::config::RunConfig::load(Some(
        &std::fs::read_to_string(dir.join("run.toml")).unwrap(),
    ))
    .unwrap();
    let sc = &cfg.scenario;
    let rows = trace(&dir.join("recorder/trace.csv"));
    let window = |a: f64, b: f64| rows.iter().filter(move |r| r.0 >= a && r.0 < b);
    let max = |it: &mut dyn Iterator<Item = f64>| it.fold(0.0, f64::max);
    // Before the kill: engaged, the virtual point following the push.
    assert!(window(2.5, killed_at).all(|r| r.1 == 0.0), "{log}");
    let moving = max(&mut window(2.5, killed_at).map(|r| r.2));
    assert!(moving > 0.1, "VP speed before the kill {moving} m/s");
    // The slave leaves the engaged state at the new master's first packet
    // (a session switch) or at T_hold after the old master's last one,
    // whichever comes first: at the latest T_hold after the largest
    // one-way delay, within a virtual-point tick.
    let trip = window(killed_at, REENGAGE_AT).find(|r| r.1 != 0.0).unwrap();
    let latest = killed_at
        + sc.link.master_to_slave.delay.bounds().1
        + sc.watchdog.hold_after
        + sc.loops.virtual_point;
    assert!(
        trip.0 <= latest,
        "left engaged at {} s, not by {latest} s",
        trip.0
    );
    // From then until the re-engage: never engaged; the virtual point
    // slowed within its filter's settling from the speed it had to the
    // link-loss check's 0.02 m/s (and a tick), then held there; the UAV,
    // given a second more to track it (Th. 4.1), held too.
    let stopped =
        trip.0 + settling(sc.virtual_point.filter_a, trip.2, 0.02) + sc.loops.virtual_point;
    assert!(
        window(trip.0, REENGAGE_AT).all(|r| r.1 != 0.0),
        "engaged before the re-engage\n{log}"
    );
    let held = max(&mut window(stopped, REENGAGE_AT).map(|r| r.2));
    assert!(
        held <= 0.02,
        "VP speed while held {held} m/s, from {stopped} s"
    );
    // 0.03 m/s: 2.7x the 0.011 m/s measured (wind-free default scenario).
    let uav = max(&mut window(stopped + 1.0, REENGAGE_AT).map(|r| r.3));
    assert!(uav < 0.03, "UAV speed while held {uav} m/s");
    // The press reaches the slave within a one-way delay and a few lost
    // packets: engaged again, and moving with the new master's push.
    let back = window(REENGAGE_AT, REENGAGE_AT + 1.5).find(|r| r.1 == 0.0);
    let Some(back) = back else {
        panic!("never re-engaged after the press\n{s}\n{log}");
    };
    let after = max(&mut window(back.0 + 0.5, back.0 + 3.0).map(|r| r.2));
    assert!(after > 0.1, "VP speed after the re-engage {after} m/s");
    println!(
        "master restart: killed at {killed_at:.2} s, slave left engaged at {:.2} s (state {}), new session accepted from its first packet ({accepted} accepted); VP {moving:.3} m/s before, {held:.4} m/s held from {stopped:.2} s (UAV {uav:.4}), engaged again at {:.2} s, {after:.3} m/s after",
        trip.0, trip.1, back.0
    );
}

/// The slave killed at 3 s and a new one started: the master takes the
/// new slave's session from its first feedback packet, counts one switch
/// and one watchdog trip, and its PSPM books run on across the switch
/// (the new session starts with the energy the old one ended with). The
/// new slave adopted the master's session (for it, no switch). Without
/// the switch the new slave's feedback, numbered from 1, is refused by
/// PSPM's gate until its numbers pass the old slave's.
#[test]
fn a_slave_killed_with_sigkill_and_restarted_is_taken_by_the_master_at_once() {
    let Run { dir, log, .. } = kill_and_restart("slave", "slave");
    let master = json(&dir.join("master/loops.json"));
    let new_slave = json(&dir.join("second/slave/loops.json"));
    let s = sessions(&master, "master");
    assert_eq!(s["peer_sessions_seen"], 2, "{s}\n{log}");
    assert_eq!(s["switches"], 1, "{s}");
    let peers = s["peers"].as_array().unwrap();
    let theirs = sessions(&new_slave, "virtual_point");
    assert_eq!(peers[1]["id"], theirs["own"]["id"], "{s}\n{theirs}");
    assert_eq!(peers[1]["received_before_first_accept"], 0, "{s}");
    assert!(peers[1]["accepted"].as_u64().unwrap() > 50, "{s}");
    let (a, b) = (&peers[0]["pspm"], &peers[1]["pspm"]);
    assert_eq!(a["energy_end_J"], b["energy_start_J"], "{s}");
    assert!(
        master["counts"]["master"]["watchdog_trips"]
            .as_u64()
            .unwrap()
            >= 1
    );
    // The new slave adopted the master's one session.
    assert_eq!(theirs["switches"], 0, "{theirs}");
    assert_eq!(theirs["peers"][0]["id"], s["own"]["id"], "{theirs}");
    println!(
        "slave restart: the master took the new session from its first packet ({} accepted); E {} J -> {} J across the switch",
        peers[1]["accepted"], a["energy_end_J"], b["energy_start_J"]
    );
}
