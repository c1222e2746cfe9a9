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
    let _one = common::one_run_at_a_time();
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
    // Every tick each loop ran was recorded and replays.
    for (role, name) in [("wmr_master", "master"), ("wmr_slave", "slave")] {
        let n = core_ticks_identical(&said, role);
        assert_eq!(n, loop_ticks(&dir.join("out"), name), "{role}: {said}");
    }
    // Master tick 1500: the device position q₁ (byte 6 of its bits, after
    // `now` and the reading's tag); slave tick 700: the odometry's ν (the
    // same place in its frame).
    for (role, tick) in [("wmr_master", 1500), ("wmr_slave", 700)] {
        only_this_core_differs(&file, &dir.join("altered.mcap"), role, tick, 8 + 1);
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

/// Flips byte 6 of the float at `at` in `core/ROLE` frame `tick` of
/// `file` (a change of a few per cent), writes the result to `altered`
/// and asserts that its replay exits 1 naming that core at that tick, and
/// no other core.
fn only_this_core_differs(file: &Path, altered: &Path, role: &str, tick: usize, at: usize) {
    let topic = format!("core/{role}");
    rewrite_bytes(file, altered, |t, i, data| {
        let mut d = data.to_vec();
        if t == topic && i == tick {
            d[at + 6] ^= 0x10;
        }
        Some(d)
    });
    let r = replay(altered);
    let said = text(&r);
    assert_eq!(r.status.code(), Some(1), "{role}: {said}");
    assert!(
        said.contains(&format!("core `{role}` differs: tick #{tick} ")),
        "{role} #{tick}: {said}"
    );
    assert_eq!(said.matches("differs").count(), 1, "only {role}: {said}");
}

/// The `N` of `core `ROLE`: N ticks identical through a fresh core`.
/// The ticks the loop `name` of the run reported in `out` ran: its cycles
/// less the last wake-up, which finds the run's end and ends the loop
/// without a tick (`runtime/src/run/thread.rs`).
fn loop_ticks(out: &Path, name: &str) -> u64 {
    let text = std::fs::read_to_string(out.join("loops.json")).unwrap();
    let loops: serde_json::Value = serde_json::from_str(&text).unwrap();
    let l = loops["loops"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["name"] == name)
        .unwrap_or_else(|| panic!("no loop {name} in {loops}"));
    l["cycles"].as_u64().unwrap() - 1
}

fn core_ticks_identical(said: &str, role: &str) -> u64 {
    said.lines()
        .find_map(|l| l.strip_prefix(&format!("replay: core `{role}`: ")))
        .and_then(|l| l.strip_suffix(" ticks identical through a fresh core"))
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no identical `{role}` line: {said}"))
}

/// Which frame to alter.
type FramePick = dyn Fn(&[u8]) -> bool;

/// The frame index, from `from` on, of the first `topic` frame for which
/// `pick(frame)` holds, in the recording at `file`.
fn first_frame(file: &Path, topic: &str, from: usize, pick: impl Fn(&[u8]) -> bool) -> usize {
    let bytes = std::fs::read(file).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == topic)
        .enumerate()
        .skip(from)
        .find(|(_, m)| pick(&m.data))
        .map(|(i, _)| i)
        .unwrap_or_else(|| panic!("no {topic} frame to alter from #{from}"))
}

/// A UAV run of `teleop run --mcap` (4.5 s; the three cores' ticks on
/// `core/ROLE`, published by the loops, drained by the recorder with the
/// `cores` record: start times, the master's force limit) replays through
/// fresh cores; one input of each core altered mid-run (a device
/// position, an estimate velocity, a motion-capture position) makes that
/// core, and only it, differ at that tick; a frame the recorder missed,
/// and a recording without the `cores` record, are refused.
#[test]
fn a_run_replays_identically_and_an_altered_input_differs_at_its_tick() {
    let _one = common::one_run_at_a_time();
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
    // 1: a check of the run's own failed, which its report judges (on a
    // host that stole 19.5 % of both CPUs after a long build, CI here saw
    // `uav_tracking_error_m` at 0.0106 m against 0.010 m); this test
    // judges the recording.
    assert!(matches!(out.status.code(), Some(0 | 1)), "{}", text(&out));

    // The whole recording: every core identical, and every tick each loop
    // ran (however many periods a loaded host made it skip) recorded.
    let r = replay(&file);
    let said = text(&r);
    assert_eq!(r.status.code(), Some(0), "{said}");
    eprintln!("{said}");
    for (role, name) in [
        ("haptic_master", "master"),
        ("virtual_environment", "virtual_point"),
        ("flight", "flight"),
    ] {
        let n = core_ticks_identical(&said, role);
        assert_eq!(n, loop_ticks(&dir.join("out"), name), "{role}: {said}");
    }

    // Frame layouts (`teleop_roles::record`, little-endian): `now` (8),
    // then the inputs. Master: `dt` (8), the reading's tag (1), its `t`
    // (8), `q.x` at 25. Virtual environment: the estimate's tag at 8, its
    // `t` (8), `p.x` at 17. Flight: `dt` (8), the frames' count (8) at
    // 16, the first frame's `t` (8), `p.x` at 32. Byte 6 of the float is
    // flipped (a change of a few per cent).
    let cases: [(&str, usize, &FramePick, usize); 3] = [
        ("haptic_master", 700, &|d| d[16] == 1, 25),
        ("virtual_environment", 100, &|d| d[8] == 1, 41),
        ("flight", 50, &|d| d[16] > 0, 32),
    ];
    for (role, from, pick, at) in cases {
        let topic = format!("core/{role}");
        let tick = first_frame(&file, &topic, from, pick);
        only_this_core_differs(&file, &dir.join("altered.mcap"), role, tick, at);
    }

    // A frame the recorder missed: exit 2 naming the gap.
    let gap = dir.join("gap.mcap");
    rewrite_bytes(&file, &gap, |t, i, d| {
        (t != "core/virtual_environment" || i != 30).then(|| d.to_vec())
    });
    let r = replay(&gap);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(
        text(&r).contains("`core/virtual_environment` has a gap after frame #30 (next #32)"),
        "{}",
        text(&r)
    );

    // Without the `cores` record (a recording made before it): exit 2,
    // saying so.
    let old = dir.join("old.mcap");
    rewrite_with_metadata(
        &file,
        &old,
        |name, m| {
            if name == "cores" {
                m.clear();
            }
        },
        |_, _, d| Some(d.to_vec()),
    );
    let r = replay(&old);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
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
