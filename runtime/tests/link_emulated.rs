//! The link emulator in `teleop run` (one process, every role): the
//! thesis's short (0.25-0.35 s) and long (1-2 s) round trips with about
//! 90 % loss, measured on the packets the loops decoded (one-way delays,
//! valid here as both sides share one clock) and by the master from the
//! slave's echoes (the round trip, on the master's clock alone, inside the
//! bounds the channel model allows); and the link cut
//! of `uav_link_loss` with every step of the watchdog checked on the rt
//! trace (hold, land, no automatic re-engagement, the operator's
//! re-engage), passivity and the storage inequality (4.39) held
//! throughout (a stall of the host is booked: `energy_stall.rs`).

mod common;

use std::path::Path;
use std::process::Command;

use common::{LINK_CUT_CHECKS, json, passed, teleop};
use teleop_runtime::config::RunConfig;

/// What the one-way checks below allow a relay for its period and the
/// scheduling of its thread on a noisy 2-core host \[s\]: a late relay
/// delivers late, never early.
const RELAY_SLACK: f64 = 0.1;

/// The round trips the master measured from the slave's echoes
/// (`counts.master.frames.round_trip_s` of `loops.json`), inside what the
/// channel model of `config` allows: at least the sum of the two smallest
/// one-way delays, at most the sum of the two largest plus, per side, one
/// relay period and [`RELAY_SLACK`]. Every round trip is the one-way delay
/// of one of the master's packets plus that of the slave's packet that
/// first echoed it (the slave's holding time is taken out by the echo's
/// age). `(n, min, p50, p99, max)`.
fn round_trip_within_the_model(
    loops: &serde_json::Value,
    config: &str,
    log: &str,
) -> (u64, f64, f64, f64, f64) {
    let cfg = RunConfig::load(Some(config)).unwrap();
    let (up, down) = (
        cfg.scenario.link.master_to_slave.delay.bounds(),
        cfg.scenario.link.slave_to_master.delay.bounds(),
    );
    let relay = cfg.rt.transport.relay_period_us as f64 * 1e-6;
    let (lo, hi) = (up.0 + down.0, up.1 + down.1 + 2.0 * (relay + RELAY_SLACK));
    let r = &loops["counts"]["master"]["frames"]["round_trip_s"];
    let f = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k}: {r}\n{log}"));
    let n = r["n"].as_u64().unwrap();
    assert!(n > 20, "round trips measured: {r}\n{log}");
    // 1 µs: the stamps are integer nanoseconds.
    assert!(
        f("min") >= lo - 1e-6,
        "min below the model's {lo} s: {r}\n{log}"
    );
    assert!(f("max") <= hi, "max above the model's {hi} s: {r}\n{log}");
    (n, f("min"), f("p50"), f("p99"), f("max"))
}

/// Run, assert it passed, and return the log.
fn run(dir: &Path, config: &Path, duration: &str) -> String {
    let _one = common::one_run_at_a_time();
    let out = Command::new(teleop())
        .args(["run", "--duration", duration])
        .arg("--namespace")
        .arg(format!(
            "teleop-emu-{}-{}",
            std::process::id(),
            dir.file_name().unwrap().to_string_lossy()
        ))
        .arg("--config")
        .arg(config)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let log = format!(
        "{}\n--- stdout\n{}\n--- stderr\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{log}");
    log
}

#[test]
fn the_emulator_gives_the_thesis_long_round_trip_and_loss() {
    let dir = common::scratch("emu", "long");
    let cfg = dir.join("long.toml");
    // Thesis §5.1, the long-delay runs: 1-2 s round trip, ~90 % loss.
    let link = "send_period = 0.005\ndelay = { kind = \"uniform\", min = 0.5, max = 1.0 }\nloss = { kind = \"bernoulli\", p = 0.9 }\nduplicate_probability = 0.01\n";
    let text = format!("[link.master_to_slave]\n{link}\n[link.slave_to_master]\n{link}");
    std::fs::write(&cfg, &text).unwrap();
    let log = run(&dir, &cfg, "10s");
    let loops = json(&dir.join("out/loops.json"));
    let mut round_trip = (0.0, 0.0);
    for (side, sent_by) in [("virtual_point", "master"), ("master", "virtual_point")] {
        let f = &loops["counts"][side]["frames"];
        let d = &f["one_way_delay_s"];
        let (min, max) = (d["min"].as_f64().unwrap(), d["max"].as_f64().unwrap());
        // The model's bounds, plus the relay's period and scheduling on a
        // noisy 2-core host (a late relay delivers late, never early).
        assert!(min >= 0.5 && max <= 1.0 + 0.1, "{side}: {d}\n{log}");
        round_trip.0 += min;
        round_trip.1 += max;
        let sent = loops["counts"][sent_by]["sent"].as_f64().unwrap();
        let decoded = f["decoded"].as_f64().unwrap();
        let delivered = decoded / sent;
        // 10 % survive, 1 % of those twice: 0.101 expected; a few thousand
        // packets put the fraction within ±0.02.
        assert!(
            (0.08..0.125).contains(&delivered),
            "{side}: {decoded}/{sent}\n{log}"
        );
        assert_eq!(f["refused"].as_object().unwrap().len(), 0, "{log}");
    }
    assert!(
        round_trip.0 >= 1.0 && round_trip.1 <= 2.2,
        "{round_trip:?}\n{log}"
    );
    let rtt = round_trip_within_the_model(&loops, &text, &log);
    println!("long link: master round trips (n, min, p50, p99, max) = {rtt:?} s");
    let summary = json(&dir.join("out/summary.json"));
    passed(
        &summary,
        &["passivity_margin_J", "storage_margin_J", "pspm_deficit_J"],
        &log,
    );
}

#[test]
fn a_link_cut_holds_then_lands_and_waits_for_the_operator() {
    let dir = common::scratch("emu", "cut");
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/uav_link_loss.toml");
    let log = run(&dir, &cfg, "24s");
    let summary = json(&dir.join("out/summary.json"));
    passed(&summary, &LINK_CUT_CHECKS, &log);
    let loops = json(&dir.join("out/loops.json"));
    let relays = &loops["counts"]["link"]["relays"];
    for dir in ["master_to_slave", "slave_to_master"] {
        // 8 s of packets every 5 ms were dropped at the cut.
        let cut = relays[dir]["cut"].as_f64().unwrap();
        assert!((1500.0..=1610.0).contains(&cut), "{dir}: cut {cut}\n{log}");
    }
    // The operator was told, on both sides, and told when packets came back.
    assert!(log.contains("no feedback from the slave"), "{log}");
    assert!(log.contains("no packet from the master"), "{log}");
    assert!(log.contains("packets arrive again"), "{log}");
    // The thesis's short link: 0.25-0.35 s round trips.
    let text = std::fs::read_to_string(&cfg).unwrap();
    let rtt = round_trip_within_the_model(&loops, &text, &log);
    println!("short link: master round trips (n, min, p50, p99, max) = {rtt:?} s");
    // Short delays (0.125-0.175 s one way) measured on what arrived.
    for side in ["virtual_point", "master"] {
        let d = &loops["counts"][side]["frames"]["one_way_delay_s"];
        assert!(
            d["min"].as_f64().unwrap() >= 0.125 && d["max"].as_f64().unwrap() <= 0.175 + 0.1,
            "{side}: {d}\n{log}"
        );
    }
}
