//! Replay of a `teleop run --mcap` recording's master loop.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use teleop_drivers::traits::HapticReading;
use teleop_topics::{Header, MASTER_MAX_PACKETS, MasterState, streams};

use super::json_tokens::{f64_of, tokens};
use crate::config::RunConfig;
use crate::loops::master_core::{Feedback, MasterCore};
use crate::loops::{nanos, v3};
use crate::record::json::JsonMessage;

/// Why a recording cannot be replayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplayFailure {
    /// The file could not be read.
    Open,
    /// Not an MCAP file, or damaged.
    NotMcap,
    /// No `config` metadata, or it does not load.
    BadConfig,
    /// No `master/inputs` messages (a `teleop sim` recording, or one made
    /// before replay existed).
    NoInputs,
    /// A `master/inputs` message does not parse.
    BadInput,
    /// The recorder missed samples (sequence gaps).
    Gaps,
}

impl ReplayFailure {
    fn what(self) -> &'static str {
        match self {
            Self::Open => "cannot read",
            Self::NotMcap => "not an MCAP file (or damaged)",
            Self::BadConfig => "no usable `config` metadata",
            Self::NoInputs => {
                "no `master/inputs` messages (not a `teleop run --mcap` recording, or one made before replay)"
            }
            Self::BadInput => "bad `master/inputs` message",
            Self::Gaps => "the recording has gaps, replay needs every tick",
        }
    }
}

/// A recording that cannot be replayed: the file, what and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReplayError {
    /// The file.
    pub path: PathBuf,
    /// What was wrong.
    pub failure: ReplayFailure,
    /// Details.
    pub cause: String,
}

impl core::fmt::Display for ReplayError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.failure.what())?;
        if !self.cause.is_empty() {
            write!(f, ": {}", self.cause)?;
        }
        Ok(())
    }
}

impl std::error::Error for ReplayError {}

/// The first tick whose state differs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mismatch {
    /// The tick's sequence number (`master/inputs` and `master/state`).
    pub seq: u64,
    /// The recorded `master/state` JSON.
    pub recorded: String,
    /// The replayed one.
    pub replayed: String,
}

/// What a replay found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReplayOutcome {
    /// Ticks replayed (inputs fed).
    pub ticks: u64,
    /// `master/state` messages in the recording.
    pub recorded: u64,
    /// Recorded states compared.
    pub compared: u64,
    /// Of those, byte-identical.
    pub identical: u64,
    /// The first difference, if any (replay stops there).
    pub first_mismatch: Option<Mismatch>,
}

/// One recorded tick's inputs, decoded exactly.
struct Input {
    seq: u64,
    t: f64,
    dt: f64,
    t0: f64,
    force_limit: f64,
    reading: Option<HapticReading>,
    packets: [Feedback; MASTER_MAX_PACKETS],
    n: usize,
}

fn parse_input(text: &str) -> Option<Input> {
    let tk = tokens(text)?;
    let one = |k: &str| -> Option<f64> { f64_of(tk.get(k)?.first()?) };
    let int = |k: &str, i: usize| -> Option<u64> { tk.get(k)?.get(i)?.parse().ok() };
    let three = |k: &str, at: usize| -> Option<[f64; 3]> {
        let v = tk.get(k)?;
        Some([
            f64_of(v.get(at)?)?,
            f64_of(v.get(at + 1)?)?,
            f64_of(v.get(at + 2)?)?,
        ])
    };
    let n = usize::try_from(int("n_packets", 0)?).ok()?;
    if n > MASTER_MAX_PACKETS {
        return None;
    }
    let mut packets = [Feedback::default(); MASTER_MAX_PACKETS];
    for (i, p) in packets.iter_mut().enumerate().take(n) {
        *p = Feedback {
            seq: int("packet_seq", i)?,
            sample: three("packet_sample", 3 * i)?,
        };
    }
    let reading = (int("reading_ok", 0)? != 0)
        .then(|| {
            Some(HapticReading {
                t: one("reading_t")?,
                position: v3(&three("position", 0)?),
                velocity: v3(&three("velocity", 0)?),
                buttons: u32::try_from(int("buttons", 0)?).ok()?,
            })
        })
        .map_or(Some(None), |r| r.map(Some))?;
    Some(Input {
        seq: int("header", 0)?,
        t: one("t")?,
        dt: one("dt")?,
        t0: one("t0")?,
        force_limit: one("force_limit")?,
        reading,
        packets,
        n,
    })
}

/// Sequence gaps of `seqs` (expected `1, 2, 3...`), as `a..=b` ranges,
/// at most 5 named.
fn gaps(seqs: impl Iterator<Item = u64>) -> Vec<String> {
    let mut out = Vec::new();
    let mut next = 1;
    for s in seqs {
        if s != next && out.len() < 5 {
            out.push(if s > next {
                format!("{next}..={}", s - 1)
            } else {
                format!("{s} after {}", next - 1)
            });
        }
        next = s + 1;
    }
    out
}

/// Replay `path`'s master loop: every recorded tick through a fresh
/// [`MasterCore`], each produced `master/state` compared byte for byte
/// with the recorded one.
pub fn replay(path: &Path) -> Result<ReplayOutcome, ReplayError> {
    let err = |failure, cause: String| ReplayError {
        path: path.to_owned(),
        failure,
        cause,
    };
    let bytes = std::fs::read(path).map_err(|e| err(ReplayFailure::Open, e.to_string()))?;
    let mut toml = None;
    let records = ::mcap::read::LinearReader::new(&bytes)
        .map_err(|e| err(ReplayFailure::NotMcap, e.to_string()))?;
    for r in records {
        match r {
            Ok(::mcap::records::Record::Metadata(m)) if m.name == "config" => {
                toml = m.metadata.get("toml").cloned();
            }
            Ok(_) => {}
            Err(e) => return Err(err(ReplayFailure::NotMcap, e.to_string())),
        }
    }
    let stream = ::mcap::MessageStream::new(&bytes)
        .map_err(|e| err(ReplayFailure::NotMcap, e.to_string()))?;
    let mut inputs = Vec::new();
    let mut states: BTreeMap<u64, Vec<u8>> = BTreeMap::new();
    let mut state_seqs = Vec::new();
    for m in stream {
        let m = m.map_err(|e| err(ReplayFailure::NotMcap, e.to_string()))?;
        let text = std::str::from_utf8(&m.data).unwrap_or("");
        if m.channel.topic == streams::MASTER_INPUTS.name {
            let i = parse_input(text).ok_or_else(|| {
                let shown: String = text.chars().take(120).collect();
                err(
                    ReplayFailure::BadInput,
                    format!("message {}: `{shown}`", m.sequence),
                )
            })?;
            inputs.push(i);
        } else if m.channel.topic == MasterState::TOPIC {
            let seq = tokens(text)
                .and_then(|t| t.get("header")?.first()?.parse().ok())
                .unwrap_or(0);
            state_seqs.push(seq);
            states.insert(seq, m.data.into_owned());
        }
    }
    if inputs.is_empty() {
        return Err(err(ReplayFailure::NoInputs, String::new()));
    }
    let g_in = gaps(inputs.iter().map(|i| i.seq));
    let g_st = gaps(state_seqs.iter().copied());
    if !g_in.is_empty() || !g_st.is_empty() {
        return Err(err(
            ReplayFailure::Gaps,
            format!(
                "{} missing [{}], {} missing [{}]",
                streams::MASTER_INPUTS.name,
                g_in.join(", "),
                MasterState::TOPIC,
                g_st.join(", ")
            ),
        ));
    }
    let toml = toml.ok_or_else(|| err(ReplayFailure::BadConfig, String::new()))?;
    let cfg =
        RunConfig::load(Some(&toml)).map_err(|e| err(ReplayFailure::BadConfig, e.to_string()))?;
    let s = &cfg.scenario;
    let first = &inputs[0];
    let mut core = MasterCore::new(
        s.master,
        s.watchdog,
        s.link.master_to_slave.send_period,
        first.force_limit,
        first.t0,
    )
    .map_err(|e| err(ReplayFailure::BadConfig, e.to_string()))?;
    let mut out = ReplayOutcome {
        ticks: 0,
        recorded: states.len() as u64,
        compared: 0,
        identical: 0,
        first_mismatch: None,
    };
    for i in &inputs {
        let tick = core.tick(i.t, i.dt, i.reading.as_ref(), &i.packets[..i.n]);
        out.ticks += 1;
        let mut state = tick.state;
        state.header = Header {
            seq: i.seq,
            t_ns: nanos(i.t),
        };
        let Some(rec) = states.get(&i.seq) else {
            continue;
        };
        // As the recorder's sink serialises it.
        let mine = serde_json::to_vec(&state.to_json()).unwrap_or_default();
        out.compared += 1;
        if &mine == rec {
            out.identical += 1;
        } else {
            out.first_mismatch = Some(Mismatch {
                seq: i.seq,
                recorded: String::from_utf8_lossy(rec).into_owned(),
                replayed: String::from_utf8_lossy(&mine).into_owned(),
            });
            break;
        }
    }
    Ok(out)
}
