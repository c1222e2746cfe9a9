//! Replay of a `teleop sim --mcap` recording: the scenario re-run through
//! the same code, written to a second recording, and every message of
//! every channel (trace, `/tf`, `/scene`) and the summary compared byte
//! for byte.
//!
//! A recording holds its exogenous inputs (`sim/inputs`: the operator's
//! force, the packets each channel delivered, the motion-capture frames,
//! the sonar ranges, the wind; see [`crate::record::tape`]), and the
//! scenario is re-run with them played in the models' place. A recording
//! without them (made before they were recorded) is re-run from its
//! recorded config and seed, which regenerates them.

use std::collections::BTreeMap;
use std::path::Path;

use crate::record::json::TRACE_TOPIC;
use crate::record::sink::write_outcome;
use crate::record::tape::{self, TAPE_METADATA, TAPE_TOPIC};

/// What a sim replay found.
#[derive(Debug, Clone, PartialEq)]
pub struct SimReplay {
    /// The scenario.
    pub scenario: String,
    /// Messages compared.
    pub messages: u64,
    /// The first message that differs: (channel, index, recorded,
    /// replayed), or a count mismatch as `(channel, n, ..)`.
    pub first_mismatch: Option<(String, u64, String, String)>,
    /// The summary JSON is identical.
    pub summary_identical: bool,
    /// Steps of recorded inputs played (`None`: re-run from the seed).
    pub inputs_played: Option<u64>,
    /// Each core channel replayed through a fresh core.
    pub cores: Vec<super::cores::CoreReplay>,
}

/// Each channel's messages in order: (log time, sequence number, data).
pub(crate) type Messages = BTreeMap<String, Vec<(u64, u32, Vec<u8>)>>;
/// The metadata records by name.
pub(crate) type Metadata = BTreeMap<String, BTreeMap<String, String>>;

/// Every message and metadata record of the MCAP file at `path`.
pub(crate) fn load(path: &Path) -> Result<(Messages, Metadata), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut msgs = Messages::new();
    let mut meta = BTreeMap::new();
    let bad = |e: ::mcap::McapError| format!("{}: not a readable MCAP file: {e}", path.display());
    for r in ::mcap::read::LinearReader::new(&bytes).map_err(bad)? {
        if let ::mcap::records::Record::Metadata(m) = r.map_err(bad)? {
            meta.insert(m.name, m.metadata);
        }
    }
    for m in ::mcap::MessageStream::new(&bytes).map_err(bad)? {
        let m = m.map_err(bad)?;
        msgs.entry(m.channel.topic.clone()).or_default().push((
            m.log_time,
            m.sequence,
            m.data.into_owned(),
        ));
    }
    Ok((msgs, meta))
}

/// Whether `path` is a `teleop sim` recording (it names its scenario and
/// seed, has no `master/inputs` and its cores, if any, are the
/// simulator's).
pub fn is_sim_recording(path: &Path) -> bool {
    load(path).is_ok_and(|(m, meta)| {
        !m.contains_key("master/inputs")
            && meta.get("scenario").is_some_and(|s| s.contains_key("seed"))
            && !super::cores::is_run_recording(&meta)
    })
}

/// Re-run the scenario of the sim recording `path` and compare.
pub fn replay(path: &Path) -> Result<SimReplay, String> {
    let (recorded, meta) = load(path)?;
    let get = |rec: &str, key: &str| {
        meta.get(rec)
            .and_then(|m| m.get(key))
            .cloned()
            .ok_or_else(|| format!("{}: no `{rec}.{key}` metadata", path.display()))
    };
    let name = get("scenario", "name")?;
    let seed: u64 = get("scenario", "seed")?
        .parse()
        .map_err(|_| format!("{}: `scenario.seed` is not a number", path.display()))?;
    let config = get("config", "toml")?;
    let info = teleop_sim::scenario::find(&name).map_err(|e| e.to_string())?;
    let tape = match (recorded.get(TAPE_TOPIC), info.replay) {
        (Some(msgs), Some(replay)) => {
            let msgs: Vec<Vec<u8>> = msgs.iter().map(|(_, _, d)| d.clone()).collect();
            let empty = BTreeMap::new();
            let t = tape::read(meta.get(TAPE_METADATA).unwrap_or(&empty), &msgs)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            Some((t, replay))
        }
        _ => None,
    };
    let outcome = match &tape {
        Some((t, replay)) => replay(Some(&config), seed, t, &mut |_| {}),
        None => info.run(Some(&config), seed, &mut |_| {}),
    }
    .map_err(|e| format!("{}: re-running `{name}`: {e}", path.display()))?;
    let again = std::env::temp_dir().join(format!("teleop-replay-{}.mcap", std::process::id()));
    write_outcome(&again, &name, seed, &config, &outcome).map_err(|e| e.to_string())?;
    let replayed = load(&again);
    let _ = std::fs::remove_file(&again);
    let (replayed, meta2) = replayed?;
    let mut messages = 0;
    let mut first_mismatch = None;
    // The trace first (a difference is named where the run's own record
    // shows it), then the 3-D view. The inputs are what was played, not
    // an output (a replayed outcome records none).
    let outputs = recorded.iter().filter(|(t, _)| *t == TRACE_TOPIC).chain(
        recorded
            .iter()
            .filter(|(t, _)| *t != TRACE_TOPIC && *t != TAPE_TOPIC),
    );
    'all: for (topic, rec) in outputs {
        let rep = replayed.get(topic).map_or(&[][..], |v| v.as_slice());
        if rec.len() != rep.len() {
            first_mismatch = Some((
                topic.clone(),
                rec.len() as u64,
                format!("{} messages", rec.len()),
                format!("{} messages", rep.len()),
            ));
            break;
        }
        for (i, (a, b)) in rec.iter().zip(rep).enumerate() {
            messages += 1;
            if a != b {
                first_mismatch = Some((
                    topic.clone(),
                    i as u64,
                    String::from_utf8_lossy(&a.2).into_owned(),
                    String::from_utf8_lossy(&b.2).into_owned(),
                ));
                break 'all;
            }
        }
    }
    let summary = |m: &Metadata| m.get("summary").and_then(|s| s.get("json")).cloned();
    if messages == 0 && first_mismatch.is_none() {
        return Err(format!("{}: no messages to compare", path.display()));
    }
    let cores = super::cores::replay_cores(
        &config,
        &super::cores::starts(&meta)?,
        recorded
            .iter()
            .map(|(t, m)| (t.as_str(), m.iter().map(|(_, _, d)| d.as_slice()).collect())),
    );
    Ok(SimReplay {
        cores,
        scenario: name,
        messages,
        first_mismatch,
        summary_identical: summary(&meta).is_some() && summary(&meta) == summary(&meta2),
        inputs_played: tape.map(|(t, _)| t.steps.len() as u64),
    })
}
