//! The link emulator in `teleop run` (one process, every role): the
//! thesis's short (0.25-0.35 s) and long (1-2 s) round trips with about
//! 90 % loss, measured on the packets the loops decoded; and the link cut
//! of `uav_link_loss` with every step of the watchdog checked on the rt
//! trace (hold, land, no automatic re-engagement, the operator's
//! re-engage), passivity and the storage inequality (4.39) held
//! throughout (a stall of the host is booked: `energy_stall.rs`).

mod common;

use std::path::Path;
use std::process::Command;

use common::{LINK_CUT_CHECKS, json, passed, teleop};

/// Run, assert it passed, and return the log.
fn run(dir: &Path, config: &Path, duration: &str) -> String {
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
    std::fs::write(
        &cfg,
        format!("[link.master_to_slave]\n{link}\n[link.slave_to_master]\n{link}"),
    )
    .unwrap();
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
    // Short delays (0.125-0.175 s one way) measured on what arrived.
    for side in ["virtual_point", "master"] {
        let d = &loops["counts"][side]["frames"]["one_way_delay_s"];
        assert!(
            d["min"].as_f64().unwrap() >= 0.125 && d["max"].as_f64().unwrap() <= 0.175 + 0.1,
            "{side}: {d}\n{log}"
        );
    }
}
