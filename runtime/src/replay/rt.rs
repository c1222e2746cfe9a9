//! Replay of a `teleop run --mcap` recording: each loop whose inputs were
//! recorded (master, virtual point, flight) re-run tick by tick through a
//! fresh core built from the recorded config, every output it produces
//! compared byte for byte with the recorded one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::flight::FlightReplay;
use super::json_tokens::Fields;
use super::master::MasterReplay;
use super::virtual_point::VpReplay;
use teleop_topics::{Header, Stamped};

use crate::config::RunConfig;
use crate::record::json::JsonMessage;
use teleop_roles::Nanos;

/// Why a recording cannot be replayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplayFailure {
    /// The file could not be read.
    Open,
    /// Not an MCAP file, or damaged.
    NotMcap,
    /// No `config` metadata, or it does not load.
    BadConfig,
    /// No loop's inputs (a `teleop sim` recording, or one made before
    /// replay existed).
    NoInputs,
    /// An inputs message does not parse.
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
                "no `master/inputs`, `vp/inputs` or `flight/inputs` messages (not a `teleop run --mcap` recording, or one made before replay)"
            }
            Self::BadInput => "bad inputs message",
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

/// The first tick whose output differs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mismatch {
    /// The tick's sequence number (its inputs' and its output's).
    pub seq: u64,
    /// The recorded output JSON.
    pub recorded: String,
    /// The replayed one.
    pub replayed: String,
}

/// What the replay of one loop found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoopReplay {
    /// The loop (`master`, `virtual point`, `flight`).
    pub name: &'static str,
    /// Its inputs' topic.
    pub inputs: &'static str,
    /// The output topic compared.
    pub output: &'static str,
    /// Ticks replayed (inputs fed).
    pub ticks: u64,
    /// Output messages in the recording.
    pub recorded: u64,
    /// Recorded outputs compared.
    pub compared: u64,
    /// Of those, byte-identical.
    pub identical: u64,
    /// The first difference, if any (this loop's replay stops there).
    pub first_mismatch: Option<Mismatch>,
}

impl LoopReplay {
    /// Every recorded output was reproduced.
    pub fn identical(&self) -> bool {
        self.first_mismatch.is_none() && self.identical == self.recorded
    }
}

/// What a replay found, per loop whose inputs were recorded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReplayOutcome {
    /// The loops replayed, in the order master, virtual point, flight.
    pub loops: Vec<LoopReplay>,
    /// The loops whose inputs the recording does not hold (`[name,
    /// topic]`), e.g. a master-only process's recording.
    pub not_recorded: Vec<[&'static str; 2]>,
}

/// A loop that can be replayed: its topics, how one recorded inputs
/// message reads back, and its core, built from the run's config and the
/// first tick's inputs, stepped by one tick's inputs to the output
/// message as the recorder serialises it.
pub trait Replayed: Sized {
    /// The loop's name.
    const NAME: &'static str;
    /// Its inputs' topic.
    const INPUTS: &'static str;
    /// The output topic replay compares.
    const OUTPUT: &'static str;
    /// One tick's inputs.
    type Input;
    /// A recorded inputs message, exactly (`None`: malformed).
    fn parse(f: &Fields<'_>) -> Option<Self::Input>;
    /// The core, as the loop built it.
    fn build(cfg: &RunConfig, first: &Self::Input) -> Result<Self, String>;
    /// One tick: its output message (JSON bytes) numbered `seq`.
    fn step(&mut self, seq: u64, input: &Self::Input) -> Vec<u8>;
}

/// `sample` stamped as the loop's publisher stamps it at tick `seq`,
/// time `t` (seconds), and serialised as the recorder's sink writes it.
pub fn as_recorded<T: JsonMessage + Stamped>(mut sample: T, seq: u64, t: f64) -> Vec<u8> {
    *sample.header_mut() = Header {
        seq,
        t_ns: Nanos::from_secs(t).0,
    };
    serde_json::to_vec(&sample.to_json()).unwrap_or_default()
}

/// Each channel's messages in order.
type Messages = BTreeMap<String, Vec<Vec<u8>>>;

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

fn seq_of(data: &[u8]) -> u64 {
    std::str::from_utf8(data)
        .ok()
        .and_then(Fields::parse)
        .and_then(|f| f.seq())
        .unwrap_or(0)
}

/// Replay loop `R` from `msgs`, or `None` if its inputs were not recorded.
fn replay_loop<R: Replayed>(
    msgs: &Messages,
    cfg: &RunConfig,
    err: &dyn Fn(ReplayFailure, String) -> ReplayError,
) -> Result<Option<LoopReplay>, ReplayError> {
    let Some(raw) = msgs.get(R::INPUTS) else {
        return Ok(None);
    };
    let mut inputs = Vec::with_capacity(raw.len());
    for (i, data) in raw.iter().enumerate() {
        let text = std::str::from_utf8(data).unwrap_or("");
        let parsed = Fields::parse(text).and_then(|f| Some((f.seq()?, R::parse(&f)?)));
        let Some(p) = parsed else {
            let shown: String = text.chars().take(120).collect();
            return Err(err(
                ReplayFailure::BadInput,
                format!("{} #{i}: `{shown}`", R::INPUTS),
            ));
        };
        inputs.push(p);
    }
    let empty = Vec::new();
    let outputs = msgs.get(R::OUTPUT).unwrap_or(&empty);
    let recorded: BTreeMap<u64, &Vec<u8>> = outputs.iter().map(|d| (seq_of(d), d)).collect();
    let g_in = gaps(inputs.iter().map(|(s, _)| *s));
    let g_out = gaps(outputs.iter().map(|d| seq_of(d)));
    if !g_in.is_empty() || !g_out.is_empty() {
        return Err(err(
            ReplayFailure::Gaps,
            format!(
                "{} missing [{}], {} missing [{}]",
                R::INPUTS,
                g_in.join(", "),
                R::OUTPUT,
                g_out.join(", ")
            ),
        ));
    }
    let mut out = LoopReplay {
        name: R::NAME,
        inputs: R::INPUTS,
        output: R::OUTPUT,
        ticks: 0,
        recorded: recorded.len() as u64,
        compared: 0,
        identical: 0,
        first_mismatch: None,
    };
    let Some((_, first)) = inputs.first() else {
        return Ok(Some(out));
    };
    let mut core = R::build(cfg, first)
        .map_err(|e| err(ReplayFailure::BadConfig, format!("{}: {e}", R::NAME)))?;
    for (seq, i) in &inputs {
        let mine = core.step(*seq, i);
        out.ticks += 1;
        let Some(rec) = recorded.get(seq) else {
            continue;
        };
        out.compared += 1;
        if &&mine == rec {
            out.identical += 1;
        } else {
            out.first_mismatch = Some(Mismatch {
                seq: *seq,
                recorded: String::from_utf8_lossy(rec).into_owned(),
                replayed: String::from_utf8_lossy(&mine).into_owned(),
            });
            break;
        }
    }
    Ok(Some(out))
}

/// [`replay_loop`] into `out`: the loop's result, or its name among
/// those not recorded.
fn add<R: Replayed>(
    out: &mut ReplayOutcome,
    msgs: &Messages,
    cfg: &RunConfig,
    err: &dyn Fn(ReplayFailure, String) -> ReplayError,
) -> Result<(), ReplayError> {
    match replay_loop::<R>(msgs, cfg, err)? {
        Some(l) => out.loops.push(l),
        None => out.not_recorded.push([R::NAME, R::INPUTS]),
    }
    Ok(())
}

/// Replay `path`: every loop whose inputs it holds through a fresh core
/// (see [`Replayed`]), each produced output compared byte for byte with
/// the recorded one.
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
    let mut msgs = Messages::new();
    for m in stream {
        let m = m.map_err(|e| err(ReplayFailure::NotMcap, e.to_string()))?;
        msgs.entry(m.channel.topic.clone())
            .or_default()
            .push(m.data.into_owned());
    }
    let any = [MasterReplay::INPUTS, VpReplay::INPUTS, FlightReplay::INPUTS]
        .iter()
        .any(|t| msgs.contains_key(*t));
    if !any {
        return Err(err(ReplayFailure::NoInputs, String::new()));
    }
    let toml = toml.ok_or_else(|| err(ReplayFailure::BadConfig, String::new()))?;
    let cfg =
        RunConfig::load(Some(&toml)).map_err(|e| err(ReplayFailure::BadConfig, e.to_string()))?;
    let mut out = ReplayOutcome {
        loops: Vec::new(),
        not_recorded: Vec::new(),
    };
    add::<MasterReplay>(&mut out, &msgs, &cfg, &err)?;
    add::<VpReplay>(&mut out, &msgs, &cfg, &err)?;
    add::<FlightReplay>(&mut out, &msgs, &cfg, &err)?;
    Ok(out)
}
