//! `teleop replay` on a `teleop run --mcap` recording: the master loop
//! re-run from its recorded inputs reproduces every recorded
//! `master/state` byte for byte; one altered input makes it differ at
//! that tick; a recording without inputs, or with a gap, is refused. On a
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
/// drops it); channels, schemas and metadata kept.
fn rewrite(src: &Path, dst: &Path, mut edit: impl FnMut(&str, usize, &str) -> Option<String>) {
    let bytes = std::fs::read(src).unwrap();
    let mut out = McapFile::create(dst).unwrap();
    for r in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Ok(mcap::records::Record::Metadata(m)) = r {
            out.metadata(&m.name, m.metadata).unwrap();
        }
    }
    let mut channels = BTreeMap::new();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        let ch = *channels.entry(topic.clone()).or_insert_with(|| {
            let s = m.channel.schema.as_ref().unwrap();
            let schema: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
            out.add_json_channel(&topic, &s.name, &schema).unwrap()
        });
        let n = counts.entry(topic.clone()).or_default();
        let i = *n;
        *n += 1;
        let json = std::str::from_utf8(&m.data).unwrap();
        if let Some(j) = edit(&topic, i, json) {
            out.write(ch, m.sequence, m.log_time, j.as_bytes()).unwrap();
        }
    }
    out.finish().unwrap();
}

/// `json` with the first number of `"position":[` replaced by `value`.
fn set_position_x(json: &str, value: &str) -> String {
    let key = "\"position\":[";
    let at = json.find(key).unwrap() + key.len();
    let end = at + json[at..].find(',').unwrap();
    format!("{}{value}{}", &json[..at], &json[end..])
}

fn seq_of(json: &str) -> u64 {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    v["header"]["seq"].as_u64().unwrap()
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

    // The whole recording: identical.
    let r = replay(&file);
    let said = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let n: u64 = said
        .strip_prefix("replay: ")
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{said}"));
    assert!(n > 1000, "{said}");
    assert!(
        said.contains(&format!("{n}/{n} master/state messages identical")),
        "{said}"
    );
    eprintln!("{said}");

    // One reading altered mid-run: differs at that tick, not before.
    let altered = dir.join("altered.mcap");
    let mut at = 0;
    rewrite(&file, &altered, |topic, i, json| {
        if topic == "master/inputs" && i == 700 {
            at = seq_of(json);
            let v: serde_json::Value = serde_json::from_str(json).unwrap();
            let x = v["position"][0].as_f64().unwrap();
            return Some(set_position_x(json, &format!("{}", x + 1e-3)));
        }
        Some(json.to_owned())
    });
    let r = replay(&altered);
    let said = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(r.status.code(), Some(1), "{}", text(&r));
    assert!(
        said.contains(&format!("replay: tick {at} differs")),
        "{said}"
    );
    assert!(
        said.contains("recorded: {") && said.contains("replayed: {"),
        "{said}"
    );

    // Without the inputs (an old recording): exit 2, saying so.
    let old = dir.join("old.mcap");
    rewrite(&file, &old, |topic, _, json| {
        (topic != "master/inputs").then(|| json.to_owned())
    });
    let r = replay(&old);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("no `master/inputs`"),
        "{}",
        text(&r)
    );

    // A state the recorder missed: exit 2 naming the gap.
    let gap = dir.join("gap.mcap");
    let mut missing = 0;
    rewrite(&file, &gap, |topic, i, json| {
        if topic == "master/state" && i == 300 {
            missing = seq_of(json);
            return None;
        }
        Some(json.to_owned())
    });
    let r = replay(&gap);
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(
        err.contains(&format!("master/state missing [{missing}..={missing}]")),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sim_recording_replays_identically_and_an_altered_row_is_found() {
    let dir = scratch("replay-sim");
    let file = dir.join("sim.mcap");
    let cfg = dir.join("short.toml");
    std::fs::write(&cfg, "[run]\nduration = 3.0\n").unwrap();
    let out = Command::new(teleop())
        .args(["sim", "uav_teleop", "--seed", "3"])
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--mcap")
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let ok = replay(&file);
    let log = text(&ok);
    assert!(ok.status.success(), "{log}");
    assert!(log.contains("messages and the summary identical"), "{log}");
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
