//! `teleop replay` on a `teleop run --mcap` recording: the master,
//! virtual-point and flight loops re-run from their recorded inputs
//! reproduce every recorded `master/state`, `vp/state` and `uav/estimate`
//! byte for byte; one altered input of a loop (a device reading, an
//! estimate read by the virtual point, a motion-capture frame) makes that
//! loop differ at that tick; a recording without inputs, or with a gap,
//! is refused. On a
//! `teleop sim --mcap` recording: the scenario re-run from its recorded
//! config and seed reproduces every message; one altered trace row is
//! found.
//!
//! No wall-clock assertion: the run lasts a fixed span and the checks are
//! on what it recorded.

mod common;

use common::{output_text as text, teleop};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use teleop_runtime::record::mcap::McapFile;

fn scratch(name: &str) -> PathBuf {
    common::scratch("it", name)
}

fn replay(file: &Path) -> Output {
    Command::new(teleop())
        .arg("replay")
        .arg(file)
        .output()
        .unwrap()
}

/// Copy `src` to `dst` through the project's MCAP writer, each message
/// passed through `edit(topic, index on its channel, json)` (`None`
/// drops it); channels, schemas and metadata kept. Binary channels (the
/// cores' frames) are copied as they are.
fn rewrite(src: &Path, dst: &Path, mut edit: impl FnMut(&str, usize, &str) -> Option<String>) {
    rewrite_bytes(src, dst, |topic, i, data| match std::str::from_utf8(data) {
        Ok(json) if !topic.starts_with("core/") => edit(topic, i, json).map(String::into_bytes),
        _ => Some(data.to_vec()),
    });
}

/// [`rewrite`] on the raw bytes of every message.
fn rewrite_bytes(src: &Path, dst: &Path, edit: impl FnMut(&str, usize, &[u8]) -> Option<Vec<u8>>) {
    rewrite_with_metadata(src, dst, |_, _| {}, edit);
}

/// [`rewrite_bytes`], each metadata record passed through
/// `edit_meta(name, entries)` first.
fn rewrite_with_metadata(
    src: &Path,
    dst: &Path,
    mut edit_meta: impl FnMut(&str, &mut BTreeMap<String, String>),
    mut edit: impl FnMut(&str, usize, &[u8]) -> Option<Vec<u8>>,
) {
    let bytes = std::fs::read(src).unwrap();
    let mut out = McapFile::create(dst).unwrap();
    for r in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Ok(mcap::records::Record::Metadata(mut m)) = r {
            edit_meta(&m.name, &mut m.metadata);
            out.metadata(&m.name, m.metadata).unwrap();
        }
    }
    let mut channels = BTreeMap::new();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        let ch =
            *channels
                .entry(topic.clone())
                .or_insert_with(|| match m.channel.schema.as_ref() {
                    Some(s) => {
                        let schema: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
                        out.add_json_channel(&topic, &s.name, &schema).unwrap()
                    }
                    None => out
                        .add_binary_channel(&topic, &m.channel.message_encoding)
                        .unwrap(),
                });
        let n = counts.entry(topic.clone()).or_default();
        let i = *n;
        *n += 1;
        if let Some(d) = edit(&topic, i, &m.data) {
            out.write(ch, m.sequence, m.log_time, &d).unwrap();
        }
    }
    out.finish().unwrap();
}

/// `json` with the `n`-th number of field `field` (an array, maybe
/// nested, read flat) replaced by `value`.
fn set_nth(json: &str, field: &str, n: usize, value: &str) -> String {
    let key = format!("\"{field}\":[");
    let mut at = json.find(&key).unwrap() + key.len();
    for k in 0.. {
        while json[at..].starts_with(['[', ']', ',']) {
            at += 1;
        }
        let end = at + json[at..].find([',', ']']).unwrap();
        if k == n {
            return format!("{}{value}{}", &json[..at], &json[end..]);
        }
        at = end;
    }
    unreachable!()
}

fn seq_of(json: &str) -> u64 {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    // A `sim/inputs` message is numbered by its step.
    v["header"]["seq"].as_u64().or(v["step"].as_u64()).unwrap()
}

/// The count `N` in `"{loop}: N ticks of ..., N/N {output} messages
/// identical"`, after checking the line says all were identical.
fn identical_ticks(said: &str, name: &str, output: &str) -> u64 {
    let line = said
        .lines()
        .find(|l| l.starts_with(&format!("replay: {name}: ")))
        .unwrap_or_else(|| panic!("no `{name}` line in: {said}"));
    let n: u64 = line
        .strip_prefix(&format!("replay: {name}: "))
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(
        line.contains(&format!("{n}/{n} {output} messages identical")),
        "{line}"
    );
    n
}

/// `file` copied to `dst` with the `n`-th number of `field` (read flat)
/// in the first message of `topic` from the `from`-th on for which `pick`
/// holds nudged by 1e-3; the sequence number of that message.
fn nudge(
    file: &Path,
    dst: &Path,
    topic: &str,
    from: usize,
    pick: impl Fn(&serde_json::Value) -> bool,
    (field, n): (&str, usize),
) -> u64 {
    let mut at = None;
    rewrite(file, dst, |t, i, json| {
        if t == topic && i >= from && at.is_none() {
            let v: serde_json::Value = serde_json::from_str(json).unwrap();
            if pick(&v) {
                at = Some(seq_of(json));
                fn flat(v: &serde_json::Value, out: &mut Vec<f64>) {
                    match v.as_array() {
                        Some(a) => a.iter().for_each(|x| flat(x, out)),
                        None => out.extend(v.as_f64()),
                    }
                }
                let mut xs = Vec::new();
                flat(&v[field], &mut xs);
                let x = xs[n] + 1e-3;
                return Some(set_nth(json, field, n, &format!("{x}")));
            }
        }
        Some(json.to_owned())
    });
    at.unwrap_or_else(|| panic!("no {topic} message to alter"))
}

/// A WMR run of `teleop run --mcap` (both cores' ticks on `core/ROLE`,
/// published by the loops, drained by the recorder) replays through
/// fresh cores built from its recorded config and `cores` record; an
/// altered device reading makes the master differ at that tick, an
/// altered odometry reading the slave at its; a slave recorded as not
/// held but replayed as held differs (the record is what builds the core).
#[test]
fn a_wmr_run_replays_through_fresh_cores_and_an_altered_tick_differs() {
    let dir = scratch("replay-wmr-rt");
    let file = dir.join("run.mcap");
    let ns = format!("replaywmr{}", std::process::id());
    let out = Command::new(teleop())
        .args(["run", "--scenario", "wmr_fig5_6_eight_short"])
        .args(["--duration", "3", "--namespace", &ns, "--out"])
        .arg(dir.join("out"))
        .arg("--mcap")
        .arg(&file)
        .output()
        .unwrap();
    // 1: the route of a 130 s scenario is not driven in 3 s.
    assert!(matches!(out.status.code(), Some(0 | 1)), "{}", text(&out));
    let r = replay(&file);
    let said = text(&r);
    assert_eq!(r.status.code(), Some(0), "{said}");
    // The tick counts are the loops' own (a loaded host skips periods):
    // require a good part of 3 s at 1 kHz and 500 Hz.
    for (role, at_least) in [("wmr_master", 2000), ("wmr_slave", 1000)] {
        let n = core_ticks_identical(&said, role);
        assert!(n >= at_least, "{role}: {n} ticks: {said}");
    }
    // Master tick 1500: the device position q₁ (byte 6 of its bits, after
    // `now` and the reading's tag); slave tick 700: the odometry's ν (the
    // same place in its frame).
    for (role, tick) in [("wmr_master", 1500), ("wmr_slave", 700)] {
        let altered = dir.join(format!("altered-{role}.mcap"));
        let topic = format!("core/{role}");
        rewrite_bytes(&file, &altered, |t, i, data| {
            let mut d = data.to_vec();
            if t == topic && i == tick {
                d[8 + 1 + 6] ^= 0x10;
            }
            Some(d)
        });
        let bad = replay(&altered);
        let log = text(&bad);
        assert_eq!(bad.status.code(), Some(1), "{log}");
        assert!(
            log.contains(&format!("core `{role}` differs: tick #{tick} ")),
            "{log}"
        );
        assert_eq!(log.matches("differs").count(), 1, "only {role}: {log}");
    }
    let held = dir.join("held.mcap");
    rewrite_with_metadata(
        &file,
        &held,
        |name, m| {
            if name == "cores" {
                m.insert("wmr_slave.held_at_start".into(), "true".into());
            }
        },
        |_, _, d| Some(d.to_vec()),
    );
    let bad = replay(&held);
    let log = text(&bad);
    assert_eq!(bad.status.code(), Some(1), "{log}");
    assert!(log.contains("core `wmr_slave` differs"), "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The `N` of `core `ROLE`: N ticks identical through a fresh core`.
fn core_ticks_identical(said: &str, role: &str) -> u64 {
    said.lines()
        .find_map(|l| l.strip_prefix(&format!("replay: core `{role}`: ")))
        .and_then(|l| l.strip_suffix(" ticks identical through a fresh core"))
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no identical `{role}` line: {said}"))
}

#[test]
fn a_run_replays_identically_and_an_altered_input_differs_at_its_tick() {
    let dir = scratch("replay-rt");
    let file = dir.join("run.mcap");
    let ns = format!("replay{}", std::process::id());
    let out = Command::new(teleop())
        .args(["run", "--duration", "4.5", "--namespace", &ns, "--out"])
        .arg(dir.join("out"))
        .arg("--mcap")
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));

    // The whole recording: every loop identical. The tick counts are the
    // loops' own (a loaded host skips periods), so only require that each
    // loop ran a good part of its 4.5 s.
    let r = replay(&file);
    let said = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    eprintln!("{said}");
    assert!(
        identical_ticks(&said, "master", "master/state") > 1000,
        "{said}"
    );
    assert!(
        identical_ticks(&said, "virtual point", "vp/state") > 100,
        "{said}"
    );
    assert!(
        identical_ticks(&said, "flight", "uav/estimate") > 50,
        "{said}"
    );

    // One input of each loop altered mid-run: that loop differs at that
    // tick, not before; the others stay identical.
    let cases = [
        (
            "master",
            "master/inputs",
            "position",
            700,
            &(|_: &serde_json::Value| true) as &dyn Fn(&serde_json::Value) -> bool,
        ),
        (
            "virtual point",
            "vp/inputs",
            "estimate_velocity",
            100,
            &|v: &serde_json::Value| v["estimate_read"] == 1 && v["estimate_valid"] == 1,
        ),
        (
            "flight",
            "flight/inputs",
            "frame_position",
            50,
            &|v: &serde_json::Value| v["n_frames"].as_u64().unwrap_or(0) > 0,
        ),
    ];
    for (name, topic, field, from, pick) in cases {
        let altered = dir.join("altered.mcap");
        let at = nudge(&file, &altered, topic, from, pick, (field, 0));
        let r = replay(&altered);
        let said = String::from_utf8_lossy(&r.stdout).into_owned();
        assert_eq!(r.status.code(), Some(1), "{topic}: {}", text(&r));
        assert!(
            said.contains(&format!("replay: {name}: tick {at} differs")),
            "{topic} #{at}: {said}"
        );
        assert!(
            said.contains("recorded: {") && said.contains("replayed: {"),
            "{said}"
        );
        assert_eq!(
            said.matches("differs").count(),
            1,
            "only {name} differs: {said}"
        );
    }

    // A master-only recording (no virtual-point and flight inputs): the
    // master replayed, the others named as not recorded.
    let master_only = dir.join("master-only.mcap");
    rewrite(&file, &master_only, |topic, _, json| {
        (topic != "vp/inputs" && topic != "flight/inputs").then(|| json.to_owned())
    });
    let r = replay(&master_only);
    let said = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    identical_ticks(&said, "master", "master/state");
    assert!(
        said.contains("virtual point: not replayed, the recording has no `vp/inputs`"),
        "{said}"
    );

    // Without any inputs (an old recording): exit 2, saying so.
    let old = dir.join("old.mcap");
    rewrite(&file, &old, |topic, _, json| {
        (!topic.ends_with("/inputs")).then(|| json.to_owned())
    });
    let r = replay(&old);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("no `master/inputs`"),
        "{}",
        text(&r)
    );

    // An output the recorder missed: exit 2 naming the gap.
    for (topic, index) in [("master/state", 300), ("vp/state", 30)] {
        let gap = dir.join("gap.mcap");
        let mut missing = 0;
        rewrite(&file, &gap, |t, i, json| {
            if t == topic && i == index {
                missing = seq_of(json);
                return None;
            }
            Some(json.to_owned())
        });
        let r = replay(&gap);
        let err = String::from_utf8_lossy(&r.stderr).into_owned();
        assert_eq!(r.status.code(), Some(2), "{}", text(&r));
        assert!(
            err.contains(&format!("{topic} missing [{missing}..={missing}]")),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sim_recording_replays_identically_and_an_altered_row_is_found() {
    let dir = scratch("replay-sim");
    let file = dir.join("sim.mcap");
    let out = common::sim_recording(&dir, "uav_teleop", 3, 3.0, &file);
    assert!(out.status.success(), "{}", text(&out));
    let ok = replay(&file);
    let log = text(&ok);
    assert!(ok.status.success(), "{log}");
    assert!(
        log.contains("re-run from its 3000 steps of recorded inputs"),
        "{log}"
    );
    assert!(log.contains("messages and the summary identical"), "{log}");
    // The three UAV roles' cores, recorded tick by tick (1 kHz, 100 Hz,
    // 50 Hz), replay through fresh cores.
    for (role, ticks) in [
        ("haptic_master", 3000),
        ("virtual_environment", 300),
        ("flight", 150),
    ] {
        let said = format!("core `{role}`: {ticks} ticks identical through a fresh core");
        assert!(log.contains(&said), "{said}: {log}");
    }
    eprintln!("{log}");

    // The inputs are read back, not regenerated: the operator's force at
    // step 503 nudged by 1 mN changes the run from there on, and only
    // from there (the first differing trace row is the first at or after
    // 0.503 s).
    let nudged = dir.join("nudged.mcap");
    let at = nudge(
        &file,
        &nudged,
        "sim/inputs",
        503,
        |_: &serde_json::Value| true,
        ("human", 0),
    );
    assert_eq!(at, 503);
    let bad = replay(&nudged);
    let log = text(&bad);
    assert_eq!(bad.status.code(), Some(1), "{log}");
    let rec = log
        .lines()
        .find_map(|l| l.trim().strip_prefix("recorded: "))
        .unwrap_or_else(|| panic!("{log}"));
    let t = serde_json::from_str::<serde_json::Value>(rec).unwrap()["t"]
        .as_f64()
        .unwrap();
    assert!(
        (0.503..0.503 + 0.011).contains(&t),
        "first difference at t = {t}: {log}"
    );

    // Inputs cut short: refused, naming the step.
    let short = dir.join("short.mcap");
    rewrite(&file, &short, |topic, i, json| {
        (topic != "sim/inputs" || i < 2000).then(|| json.to_owned())
    });
    let bad = replay(&short);
    let log = text(&bad);
    assert_eq!(bad.status.code(), Some(2), "{log}");
    assert!(
        log.contains("the recorded inputs end before step 2000"),
        "{log}"
    );

    // One trace row's time nudged by one digit: replay names that row.
    let altered = dir.join("altered.mcap");
    rewrite(&file, &altered, |topic, i, json| {
        Some(if topic == "trace" && i == 100 {
            json.replacen("\"t\":", "\"t\":1", 1)
        } else {
            json.to_owned()
        })
    });
    let bad = replay(&altered);
    let log = text(&bad);
    assert_eq!(bad.status.code(), Some(1), "{log}");
    assert!(log.contains("differs at trace #100"), "{log}");
}

/// Record `seconds` of `scenario` (seed `seed`): it replays from its
/// recorded inputs, and the `n`-th number of `field` in the first
/// `sim/inputs` message from step 1000 on that has it nudged by 1e-3
/// makes it differ.
fn replays_from_inputs_and_a_nudge_differs(
    scenario: &str,
    seed: u64,
    seconds: f64,
    (field, n): (&str, usize),
) {
    let dir = scratch(&format!("replay-{scenario}"));
    let file = dir.join("rec.mcap");
    let out = common::sim_recording(&dir, scenario, seed, seconds, &file);
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", text(&out));
    let ok = replay(&file);
    let log = text(&ok);
    assert!(ok.status.success(), "{log}");
    let steps = (seconds * 1000.0).round();
    assert!(
        log.contains(&format!("re-run from its {steps} steps of recorded inputs")),
        "{log}"
    );
    if scenario.starts_with("wmr_") {
        // Each core's ticks, recorded, replayed through a fresh core (the
        // slave ticks at 500 Hz).
        for (role, ticks) in [("wmr_master", steps), ("wmr_slave", steps / 2.0)] {
            let said = format!("core `{role}`: {ticks} ticks identical through a fresh core");
            assert!(log.contains(&said), "{said}: {log}");
        }
        // The device position `q₁` in master tick 1500's recorded inputs
        // moved (byte 6 of its bits, after `now` and the reading's tag):
        // the fresh core differs at that tick.
        let altered = dir.join("altered-core.mcap");
        rewrite_bytes(&file, &altered, |topic, i, data| {
            let mut d = data.to_vec();
            if topic == "core/wmr_master" && i == 1500 {
                d[8 + 1 + 6] ^= 0x10;
            }
            Some(d)
        });
        let bad = replay(&altered);
        let log = text(&bad);
        assert_eq!(bad.status.code(), Some(1), "{log}");
        assert!(
            log.contains("core `wmr_master` differs: tick #1500 "),
            "{log}"
        );
    }
    let nudged = dir.join("nudged.mcap");
    let has = |v: &serde_json::Value| v[field].as_array().is_some_and(|a| a.len() > n);
    nudge(&file, &nudged, "sim/inputs", 1000, has, (field, n));
    let bad = replay(&nudged);
    assert_eq!(bad.status.code(), Some(1), "{}", text(&bad));
    let _ = std::fs::remove_dir_all(&dir);
}

/// An autonomous flight (`uav_robust`: wind, 5 % mass error) records its
/// wind and motion-capture frames and replays from them; the wind at one
/// step nudged by 1 mN makes it differ.
#[test]
fn an_autonomous_flight_replays_from_its_wind_and_frames() {
    replays_from_inputs_and_a_nudge_differs("uav_robust", 5, 2.0, ("wind", 0));
}

/// A WMR drive (`wmr_fig5_11_corner`: the sonar steers it clear of a
/// corner) records its operator force, packet fates and sonar ranges and
/// replays from them, and its two cores' recorded ticks replay through
/// fresh cores; the side sonar's range (0.6 m from the wall, inside
/// the field's 1 m) nudged by 1 mm makes it differ.
#[test]
fn a_wmr_drive_replays_from_its_hand_packets_and_sonar() {
    replays_from_inputs_and_a_nudge_differs("wmr_fig5_11_corner", 4, 3.0, ("ranges", 2));
}
