//! `teleop run` as separate OS processes wired through iceoryx2: three
//! roles (plant, slave, master) plus the recorder teleoperate the UAV
//! toward an obstacle; a plant killed with SIGKILL is restarted and
//! reclaims its streams (iceoryx2's dead-node cleanup); SIGTERM stops a
//! run cleanly with its report written.
//!
//! Nothing here asserts a latency or a duration: the processes run for
//! fixed spans of simulated-device time and the checks are on what they
//! recorded.

mod common;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{check, json, start_role as start, teleop};

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch("it", name)
}

fn finish(c: Child, what: &str) -> (std::process::ExitStatus, String) {
    common::finish(c, what, 120)
}

/// The obstacle 1.3 m east of the start, so a short run reaches it.
const NEAR_OBSTACLE: &str =
    "[virtual_point]\nobstacles = [ { center = [0.0, 0.3, -1.0], mu = 0.3, d = 0.8, k = 0.02 } ]\n";

/// One scheduled start for the processes of a run: a slave started with
/// it is engaged at once (any other start holds until the operator's
/// re-engage).
fn scheduled() -> Option<f64> {
    Some(common::unix_now() + 1.5)
}

#[test]
fn three_processes_teleoperate_in_order_passively_and_clear_of_the_obstacle() {
    let _one = common::one_run_at_a_time();
    let dir = scratch("three");
    let ns = format!("teleop-it-{}-three", std::process::id());
    let config = dir.join("run.toml");
    std::fs::write(&config, NEAR_OBSTACLE).unwrap();
    let at = scheduled();
    let recorder = start("recorder", &ns, &dir, &config, "8.5s", at);
    let plant = start("plant", &ns, &dir, &config, "8s", at);
    let slave = start("slave", &ns, &dir, &config, "8s", at);
    let master = start("master", &ns, &dir, &config, "8s", at);
    let mut log = String::new();
    for (c, what) in [(plant, "plant"), (slave, "slave"), (master, "master")] {
        let (status, text) = finish(c, what);
        assert!(status.success(), "{text}");
        log.push_str(&text);
    }
    let (_, text) = finish(recorder, "recorder");
    log.push_str(&text);
    let summary = json(&dir.join("recorder/summary.json"));
    let fig = |n: &str| {
        summary["figures"][n]
            .as_f64()
            .unwrap_or_else(|| panic!("no figure {n}\n{log}"))
    };
    // Samples arrived in order on every stream, and plenty of them.
    assert_eq!(fig("recorder_out_of_order"), 0.0, "{log}");
    assert!(fig("recorder_rows") > 500.0, "{log}");
    // The energy bound (Th. 4.2 i) and the storage inequality (4.39).
    for name in [
        "passivity_margin_J",
        "storage_margin_J",
        "vp_min_clearance_m",
    ] {
        assert_eq!(
            check(&summary, name)["passed"],
            true,
            "{name}: {summary}\n{log}"
        );
    }
    // The UAV went into the obstacle's field (clearance below d − μ = 0.5 m,
    // from 1.0 m at the start) and stayed clear of it.
    let clearance = check(&summary, "uav_min_clearance_m")["value"]
        .as_f64()
        .unwrap();
    assert!(
        clearance > 0.0 && clearance < 0.45,
        "clearance {clearance}\n{log}"
    );
    assert_eq!(
        check(&summary, "uav_tracking_error_m")["passed"],
        true,
        "{log}"
    );
    // Each loop ran in its own process and reported its deadlines.
    for (role, loops) in [
        ("plant", &["plant"][..]),
        ("master", &["master"][..]),
        ("slave", &["virtual_point", "flight"][..]),
    ] {
        let l = json(&dir.join(role).join("loops.json"));
        let names: Vec<&str> = l["loops"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, loops, "{role}");
        assert!(
            l["loops"][0]["cycles"].as_u64().unwrap() > 100,
            "{role}: {l}"
        );
    }
    let m = json(&dir.join("master/loops.json"));
    assert!(
        m["counts"]["master"]["accepted"].as_u64().unwrap() > 50,
        "{m}"
    );
    // The recorder saw every process's loops on `diag/loops`.
    let md = std::fs::read_to_string(dir.join("recorder/deadlines.md")).unwrap();
    for l in ["plant", "master", "virtual_point", "flight"] {
        assert!(
            md.contains(&format!("| {l} |")),
            "{l} missing from diag/loops:\n{md}"
        );
    }
}

#[test]
fn a_plant_killed_with_sigkill_restarts_and_reclaims_its_streams() {
    let _one = common::one_run_at_a_time();
    let dir = scratch("kill");
    let ns = format!("teleop-it-{}-kill", std::process::id());
    let config = dir.join("run.toml");
    std::fs::write(&config, "").unwrap();
    let at = scheduled();
    let master = start("master", &ns, &dir, &config, "8s", at);
    let slave = start("slave", &ns, &dir, &config, "8s", at);
    let mut first = start("plant", &ns, &dir.join("first"), &config, "8s", at);
    std::thread::sleep(Duration::from_millis(2500 + 1500));
    first.kill().unwrap(); // SIGKILL: no destructor runs, the ports stay registered
    let _ = first.wait();
    std::thread::sleep(Duration::from_millis(300));
    let second = start("plant", &ns, &dir.join("second"), &config, "4s", None);
    std::thread::sleep(Duration::from_millis(1500));
    // While the new plant runs, a third one is refused: `haptic/state` has
    // one publisher. This is the refusal the killed plant's port would
    // cause forever without the dead-node cleanup.
    let third = start("plant", &ns, &dir.join("third"), &config, "1s", None);
    let (status, text) = finish(third, "third plant");
    assert!(!status.success(), "{text}");
    assert!(text.contains("haptic/state"), "{text}");
    let (status, text) = finish(second, "restarted plant");
    assert!(status.success(), "{text}");
    let restarted = json(&dir.join("second/plant/loops.json"));
    // The killed plant's node is gone: removed by the new plant's cleanup
    // or by another process's on this host (iceoryx2's is host-wide, and
    // this binary's other tests open nodes meanwhile), so the count of
    // this run's dead nodes is asked, not who removed them.
    assert_eq!(teleop_topics::dead_nodes_of(&ns), 0, "{restarted}\n{text}");
    assert!(
        restarted["loops"][0]["cycles"].as_u64().unwrap() > 1000,
        "{restarted}"
    );
    let (status, mtext) = finish(master, "master");
    assert!(status.success(), "{mtext}");
    let (status, stext) = finish(slave, "slave");
    assert!(status.success(), "{stext}");
    // The master went to its safe state (zero force) while the device was
    // gone, and took the device back when it returned.
    let m = json(&dir.join("master/loops.json"));
    let bad = m["counts"]["master"]["bad_readings"].as_u64().unwrap();
    assert!(bad > 50, "bad readings {bad}: {m}");
    assert!(bad < 7000, "the master never got the device back: {m}");
}

#[test]
fn sigterm_stops_a_run_cleanly_and_writes_its_report() {
    let _one = common::one_run_at_a_time();
    let dir = scratch("term");
    let ns = format!("teleop-it-{}-term", std::process::id());
    let config = dir.join("run.toml");
    std::fs::write(&config, "").unwrap();
    let child = start("all", &ns, &dir, &config, "60s", None);
    std::thread::sleep(Duration::from_secs(3));
    // SAFETY: plain kill(2) on our own child's pid.
    let r = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    assert_eq!(r, 0);
    let (status, text) = finish(child, "teleop run");
    // 0 (checks passed) or 1 (a check needs a longer run): not a crash.
    assert!(matches!(status.code(), Some(0 | 1)), "{text}");
    let md = std::fs::read_to_string(dir.join("all/deadlines.md")).unwrap();
    assert!(md.contains("stopped early by a signal"), "{md}");
    let loops = json(&dir.join("all/loops.json"));
    assert_eq!(loops["interrupted"], true);
    assert!(loops["duration_s"].as_f64().unwrap() < 30.0, "{loops}");
    assert!(dir.join("all/summary.json").exists());
    assert!(dir.join("all/teleop.png").exists());
}

#[test]
fn teleop_run_speaks_the_systemd_notify_protocol() {
    let _one = common::one_run_at_a_time();
    use std::os::unix::net::UnixDatagram;
    let dir = scratch("notify");
    let ns = format!("teleop-it-{}-notify", std::process::id());
    let path = dir.join("notify.sock");
    let socket = UnixDatagram::bind(&path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let child = Command::new(teleop())
        .args(["run", "--namespace", &ns, "--duration", "4s", "--out"])
        .arg(dir.join("out"))
        .env("NOTIFY_SOCKET", &path)
        .env("WATCHDOG_USEC", "400000")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut child = Some(child);
    let mut messages = Vec::new();
    let mut buf = [0u8; 512];
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if let Ok(n) = socket.recv(&mut buf) {
            messages.push(String::from_utf8_lossy(&buf[..n]).trim().to_string());
        }
        if let Some(c) = child.as_mut()
            && c.try_wait().unwrap().is_some()
        {
            let (status, text) = finish(child.take().unwrap(), "teleop run");
            assert!(matches!(status.code(), Some(0 | 1)), "{text}");
            // Drain what is left in the socket.
            while let Ok(n) = socket.recv(&mut buf) {
                messages.push(String::from_utf8_lossy(&buf[..n]).trim().to_string());
            }
            break;
        }
        assert!(Instant::now() < deadline, "teleop run did not end");
    }
    let ready = messages.iter().position(|m| m.contains("READY=1"));
    let stopping = messages.iter().position(|m| m.contains("STOPPING=1"));
    let pings: Vec<usize> = (0..messages.len())
        .filter(|&i| messages[i] == "WATCHDOG=1")
        .collect();
    let (Some(ready), Some(stopping)) = (ready, stopping) else {
        panic!("{messages:?}");
    };
    assert!(ready < stopping, "{messages:?}");
    assert!(
        pings.len() >= 3,
        "watchdog pings while the loops ran: {messages:?}"
    );
    assert!(
        pings.iter().all(|&i| i > ready && i < stopping),
        "{messages:?}"
    );
}

/// The same scenario in the lockstep simulator and in real time gives the
/// same qualitative result. Stated thresholds: both pass the passivity,
/// storage, clearance and tracking checks; the virtual point's and the
/// UAV's closest approach to the obstacle agree within 5 cm; the accepted
/// `q(k)` packets within 25 %.
#[test]
fn sim_and_rt_agree_on_the_same_scenario() {
    let _one = common::one_run_at_a_time();
    let overrides = format!("{NEAR_OBSTACLE}[run]\nduration = 8.0\nrecord_period = 0.01\n");
    let sim = teleop_sim::scenario::uav::teleop::run_teleop(Some(&overrides), 1, &mut |_| {})
        .unwrap()
        .summary;
    let sim: serde_json::Value = serde_json::from_str(&sim.to_json()).unwrap();
    let dir = scratch("simrt");
    let ns = format!("teleop-it-{}-simrt", std::process::id());
    let config = dir.join("run.toml");
    std::fs::write(&config, &overrides).unwrap();
    let (status, text) = finish(start("all", &ns, &dir, &config, "8s", None), "teleop run");
    assert!(matches!(status.code(), Some(0 | 1)), "{text}");
    let rt = json(&dir.join("all/summary.json"));
    for s in [&sim, &rt] {
        for name in [
            "passivity_margin_J",
            "storage_margin_J",
            "vp_min_clearance_m",
            "uav_min_clearance_m",
            "uav_tracking_error_m",
        ] {
            assert_eq!(check(s, name)["passed"], true, "{name}: {s}\n{text}");
        }
    }
    let c = |s: &serde_json::Value, n: &str| check(s, n)["value"].as_f64().unwrap();
    let (u_sim, u_rt) = (
        c(&sim, "uav_min_clearance_m"),
        c(&rt, "uav_min_clearance_m"),
    );
    assert!(
        (u_sim - u_rt).abs() < 0.05,
        "UAV clearance sim {u_sim} rt {u_rt}"
    );
    let (v_sim, v_rt) = (c(&sim, "vp_min_clearance_m"), c(&rt, "vp_min_clearance_m"));
    assert!(
        (v_sim - v_rt).abs() < 0.05,
        "VP clearance sim {v_sim} rt {v_rt}"
    );
    let acc = |s: &serde_json::Value| {
        s["packets"]["master_to_slave"]["accepted"]
            .as_f64()
            .unwrap()
    };
    let (a_sim, a_rt) = (acc(&sim), acc(&rt));
    assert!(
        (a_rt / a_sim - 1.0).abs() < 0.25,
        "accepted q(k) packets sim {a_sim} rt {a_rt}"
    );
    println!(
        "sim vs rt: UAV clearance {u_sim:.4} / {u_rt:.4} m, VP clearance {v_sim:.4} / {v_rt:.4} m, accepted {a_sim} / {a_rt}"
    );
}

/// The slave (virtual point and flight loop) killed with SIGKILL mid-run:
/// the UAV commands stop, and the simulated vehicle's own failsafe
/// (`quadrotor.failsafe`, 0.5 s) levels it and lands it instead of flying
/// the last command on; the master, which hears no slave, stops too. With
/// the failsafe's timeout beyond the run (`timeout` = 1000 s) the same run
/// never lands: the check fails on a vehicle that does nothing on silence.
#[test]
fn a_slave_killed_with_sigkill_leaves_the_vehicle_to_its_failsafe() {
    let _one = common::one_run_at_a_time();
    let run = |name: &str, timeout: f64| {
        let dir = scratch(name);
        let ns = format!("teleop-it-{}-{name}", std::process::id());
        let config = dir.join("run.toml");
        std::fs::write(
            &config,
            format!("[quadrotor.failsafe]\ntimeout = {timeout:?}\n"),
        )
        .unwrap();
        let at = scheduled();
        let plant = start("plant", &ns, &dir, &config, "9s", at);
        let master = start("master", &ns, &dir, &config, "9s", at);
        let mut slave = start("slave", &ns, &dir, &config, "9s", at);
        std::thread::sleep(Duration::from_millis(3000 + 1500));
        slave.kill().unwrap(); // SIGKILL: the flight loop stops mid-command
        let _ = slave.wait();
        let (status, ptext) = finish(plant, "plant");
        assert!(status.success(), "{ptext}");
        let (status, mtext) = finish(master, "master");
        assert!(matches!(status.code(), Some(0 | 1)), "{mtext}");
        let p = json(&dir.join("plant/loops.json"));
        let counts = &p["counts"]["plant"];
        let n = |k: &str| {
            counts[k]
                .as_u64()
                .unwrap_or_else(|| panic!("{k}: {p}\n{ptext}"))
        };
        (
            n("failsafe_trips"),
            n("failsafe_landings"),
            n("failsafe_ticks"),
            p,
        )
    };
    let (trips, landings, ticks, p) = run("failsafe", 0.5);
    assert_eq!(trips, 1, "{p}");
    assert_eq!(landings, 1, "the failsafe did not land the vehicle: {p}");
    assert!(ticks > 1000, "{p}");
    let (trips, landings, _, p) = run("nofailsafe", 1000.0);
    assert_eq!((trips, landings), (0, 0), "{p}");
}
