//! What goes into a recording: the recorder's sink for `teleop run` (one
//! channel per recorded topic, to an MCAP file and/or the live view) and
//! the trace of a `teleop sim` scenario.

use std::collections::BTreeMap;
use std::path::Path;

use teleop_sim::scenario::{FigureSpec, Outcome};
use teleop_sim::trace::Trace;
use teleop_topics::{
    FlightInputs, HapticState, LoopDiag, MasterInputs, MasterState, UavEstimateSample, UavTruth,
    VpInputs, VpState,
};

use super::core_starts::{CORES_METADATA, CoreSource, CoreStart, CoreStarts};
use super::figures;
use super::foxglove::{
    FRAME_TRANSFORMS, SCENE_UPDATE, frame_transforms_schema, scene_update_schema,
};
use super::json::{JsonMessage, TRACE_TOPIC, trace_columns, trace_rows, trace_schema};
use super::mcap::{ChannelId, McapError, McapFile, write_provenance};
use super::scene::{Frame, SCENE_TOPIC, TF_TOPIC, View};
use super::tape;

/// The metadata records `teleop plot` reads: `scenario` (name, and seed
/// if known), `trace` (the columns in order) and `figures`.
pub fn plot_metadata(
    scenario: &str,
    seed: Option<u64>,
    trace: &Trace,
    figs: &[FigureSpec],
) -> [(&'static str, BTreeMap<String, String>); 3] {
    let mut s = BTreeMap::from([("name".to_owned(), scenario.to_owned())]);
    if let Some(seed) = seed {
        s.insert("seed".to_owned(), seed.to_string());
    }
    [
        ("scenario", s),
        (
            "trace",
            BTreeMap::from([("columns".to_owned(), trace_columns(trace))]),
        ),
        (
            "figures",
            BTreeMap::from([("json".to_owned(), figures::to_json(figs).to_string())]),
        ),
    ]
}

use crate::live::{LiveChannel, LiveServer};

/// The recorder's sink: every sample the recorder drains (a UAV run's
/// `haptic/state`, `master/state`, `uav/truth`, `vp/state`,
/// `uav/estimate`, the three loops' `*/inputs` and `diag/loops`; a WMR
/// run's `wmr/truth`, `wmr/master`, `wmr/slave`), to an MCAP file, the
/// live view (`teleop run --live`), or both: every channel added with
/// [`add_json_channel`](Self::add_json_channel) goes to each.
#[derive(Debug)]
pub struct TopicSink {
    file: Option<McapFile>,
    live: Option<LiveServer>,
    channels: Vec<(&'static str, SinkChannel)>,
    buf: Vec<u8>,
}

/// A channel of a [`TopicSink`], in each of its outputs.
#[derive(Debug, Clone, Copy)]
pub struct SinkChannel {
    file: Option<ChannelId>,
    live: Option<LiveChannel>,
}

impl TopicSink {
    /// Create `path` with the channels and the run's metadata: the
    /// merged config (TOML), the git revision and `run` (`entries`, e.g.
    /// role and namespace).
    pub fn create(
        path: &Path,
        config_toml: &str,
        run: BTreeMap<String, String>,
    ) -> Result<Self, McapError> {
        Self::open(Some(path), None, config_toml, run)
    }

    /// The UAV run's channels (`haptic/state`, `master/state`, ...) to an
    /// MCAP file at `path` (with the metadata of [`create`](Self::create))
    /// if given, and to `live` if given.
    pub fn open(
        path: Option<&Path>,
        live: Option<LiveServer>,
        config_toml: &str,
        run: BTreeMap<String, String>,
    ) -> Result<Self, McapError> {
        let mut sink = Self::empty(path, live, config_toml, run)?;
        sink.add_topic::<HapticState>()?;
        sink.add_topic::<MasterState>()?;
        sink.add_topic::<MasterInputs>()?;
        sink.add_topic::<UavTruth>()?;
        sink.add_topic::<VpState>()?;
        sink.add_topic::<VpInputs>()?;
        sink.add_topic::<UavEstimateSample>()?;
        sink.add_topic::<FlightInputs>()?;
        sink.add_topic::<LoopDiag>()?;
        Ok(sink)
    }

    /// A sink to `path` and/or `live` with no topic channel yet (add them
    /// with [`add_topic`](Self::add_topic)).
    pub fn empty(
        path: Option<&Path>,
        live: Option<LiveServer>,
        config_toml: &str,
        run: BTreeMap<String, String>,
    ) -> Result<Self, McapError> {
        let mut sink = Self {
            file: path.map(McapFile::create).transpose()?,
            live,
            channels: Vec::with_capacity(12),
            buf: Vec::with_capacity(1024),
        };
        if let Some(f) = &mut sink.file {
            write_provenance(f, config_toml)?;
            f.metadata("run", run)?;
        }
        Ok(sink)
    }

    /// The channel of topic `T`, which [`write`](Self::write) then takes.
    pub fn add_topic<T: JsonMessage>(&mut self) -> Result<(), McapError> {
        let ch = self.add_json_channel(T::TOPIC, T::SCHEMA_NAME, &T::schema())?;
        self.channels.push((T::TOPIC, ch));
        Ok(())
    }

    /// A channel `topic` of JSON messages described by the JSON Schema
    /// `schema` (named `schema_name`), in the file and the live view.
    pub fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &serde_json::Value,
    ) -> Result<SinkChannel, McapError> {
        let file = match &mut self.file {
            Some(f) => Some(f.add_json_channel(topic, schema_name, schema)?),
            None => None,
        };
        let live = self
            .live
            .as_mut()
            .map(|l| l.add_json_channel(topic, schema_name, schema));
        Ok(SinkChannel { file, live })
    }

    /// One message on `channel` to each output: `json` logged (and
    /// published) at `t_ns`, numbered `sequence`. A file error ends the
    /// file (returned once; later writes go to the live view only); the
    /// live view never fails nor waits.
    pub fn write_json(
        &mut self,
        channel: SinkChannel,
        sequence: u32,
        t_ns: u64,
        json: &[u8],
    ) -> Result<(), McapError> {
        if let (Some(l), Some(ch)) = (&self.live, channel.live) {
            l.write(ch, t_ns, json);
        }
        if let (Some(f), Some(ch)) = (&mut self.file, channel.file)
            && let Err(e) = f.write(ch, sequence, t_ns, json)
        {
            self.file = None;
            return Err(e);
        }
        Ok(())
    }

    /// The channel `core/ROLE` of a core's tick frames ([`CORE_ENCODING`]),
    /// in the file only (the live view shows JSON).
    pub fn add_core_channel(&mut self, role: &str) -> Result<SinkChannel, McapError> {
        let file = match &mut self.file {
            Some(f) => Some(f.add_binary_channel(&core_topic(role), CORE_ENCODING)?),
            None => None,
        };
        Ok(SinkChannel { file, live: None })
    }

    /// One core frame on `channel` (see [`add_core_channel`](Self::add_core_channel)),
    /// logged at `t_ns`; an error ends the file, as in
    /// [`write_json`](Self::write_json).
    pub fn write_frame(
        &mut self,
        channel: SinkChannel,
        sequence: u32,
        t_ns: u64,
        frame: &[u8],
    ) -> Result<(), McapError> {
        if let (Some(f), Some(ch)) = (&mut self.file, channel.file)
            && let Err(e) = f.write(ch, sequence, t_ns, frame)
        {
            self.file = None;
            return Err(e);
        }
        Ok(())
    }

    /// Write one sample, logged and published at its own `t_ns`.
    pub fn write<T: JsonMessage>(&mut self, sample: &T) -> Result<(), McapError> {
        let Some(&(_, ch)) = self.channels.iter().find(|(t, _)| *t == T::TOPIC) else {
            return Err(McapError {
                path: self.path().map(Path::to_owned).unwrap_or_default(),
                op: super::mcap::McapOp::Channel,
                cause: format!("no channel for topic `{}`", T::TOPIC),
            });
        };
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        // Writing a Value into a Vec cannot fail.
        let _ = serde_json::to_writer(&mut buf, &sample.to_json());
        let r = self.write_json(ch, sample.seq() as u32, sample.t_ns(), &buf);
        self.buf = buf;
        r
    }

    /// The file's path, while the file is being written.
    pub fn path(&self) -> Option<&Path> {
        self.file.as_ref().map(McapFile::path)
    }

    /// The live view, if there is one.
    pub fn live(&self) -> Option<&LiveServer> {
        self.live.as_ref()
    }

    /// The file's message count, readable from another thread (see
    /// [`McapFile::messages_counter`]), if there is a file.
    pub fn messages_counter(&self) -> Option<std::sync::Arc<std::sync::atomic::AtomicU64>> {
        self.file.as_ref().map(McapFile::messages_counter)
    }

    /// A metadata record in the file (if there is one still being
    /// written; the live view has no metadata).
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), McapError> {
        let Some(f) = &mut self.file else {
            return Ok(());
        };
        let r = f.metadata(name, entries);
        if r.is_err() {
            self.file = None;
        }
        r
    }

    /// Finish the file and stop the live view; the number of messages
    /// written to the file (0 without one).
    pub fn finish(self) -> Result<u64, McapError> {
        if let Some(l) = self.live {
            l.stop();
        }
        self.file.map_or(Ok(0), McapFile::finish)
    }
}

/// Write a scenario's outcome to `path`: the trace as channel `trace` (one
/// JSON object per row, logged at the row's time `t`), the 3-D view
/// (`/tf`, `/scene`, for a UAV or WMR scenario), the summary, the
/// figures, the config and the git revision as metadata, and the run's
/// recorded inputs (`sim/inputs`, see [`tape`]) if the scenario records
/// them, and its cores' frames (`core/ROLE`) with their `cores` record,
/// each core started at time zero.
pub fn write_outcome(
    path: &Path,
    scenario: &str,
    seed: u64,
    config_toml: &str,
    outcome: &Outcome,
) -> Result<u64, McapError> {
    let starts = CoreStarts {
        source: CoreSource::Sim,
        roles: outcome
            .cores
            .iter()
            .map(|t| (t.role.to_owned(), CoreStart::default()))
            .collect(),
    };
    write_recording(path, scenario, seed, config_toml, outcome, &starts)
}

/// [`write_outcome`] with the cores' `starts` given (a `teleop run` of a
/// WMR scenario: its report's outcome, its loops' core frames).
pub fn write_recording(
    path: &Path,
    scenario: &str,
    seed: u64,
    config_toml: &str,
    outcome: &Outcome,
    starts: &CoreStarts,
) -> Result<u64, McapError> {
    let trace = &outcome.trace;
    let mut file = McapFile::create(path)?;
    let ch = file.add_json_channel(TRACE_TOPIC, "teleop.TraceRow", &trace_schema(trace))?;
    write_provenance(&mut file, config_toml)?;
    for (name, m) in plot_metadata(scenario, Some(seed), trace, &outcome.figures) {
        file.metadata(name, m)?;
    }
    let names: Vec<&str> = trace.columns().iter().map(|c| c.name.as_str()).collect();
    let mut view = match View::for_scenario(config_toml, &names) {
        Some(v) => Some((
            v,
            file.add_json_channel(TF_TOPIC, FRAME_TRANSFORMS, &frame_transforms_schema())?,
            file.add_json_channel(SCENE_TOPIC, SCENE_UPDATE, &scene_update_schema())?,
        )),
        None => None,
    };
    let (mut n_tf, mut n_scene) = (0u32, 0u32);
    file.metadata(
        "summary",
        BTreeMap::from([("json".to_owned(), outcome.summary.to_json())]),
    )?;
    let mut buf = Vec::with_capacity(1024);
    let mut last = 0u64;
    for (i, row) in trace_rows(trace).into_iter().enumerate() {
        let t = row.get("t").and_then(|v| v.as_f64()).unwrap_or(0.0);
        // Rows are in time order; clamp so rounding never steps back.
        let t_ns = ((t.max(0.0) * 1e9).round() as u64).max(last);
        last = t_ns;
        buf.clear();
        let _ = serde_json::to_writer(&mut buf, &row);
        file.write(ch, i as u32, t_ns, &buf)?;
        if let Some((v, tf, sc)) = view.as_mut()
            && let Some(Frame { tf: a, scene }) =
                v.trace_row(t_ns, |n| row.get(n).and_then(|x| x.as_f64()))
        {
            buf.clear();
            let _ = serde_json::to_writer(&mut buf, &a);
            file.write(*tf, n_tf, t_ns, &buf)?;
            n_tf += 1;
            if let Some(b) = scene {
                buf.clear();
                let _ = serde_json::to_writer(&mut buf, &b);
                file.write(*sc, n_scene, t_ns, &buf)?;
                n_scene += 1;
            }
        }
    }
    if let Some(t) = &outcome.tape {
        let ch = file.add_json_channel(tape::TAPE_TOPIC, tape::TAPE_SCHEMA, &tape::schema())?;
        file.metadata(tape::TAPE_METADATA, tape::metadata(t))?;
        for (k, s) in t.steps.iter().enumerate() {
            buf.clear();
            let _ = serde_json::to_writer(&mut buf, &tape::step_json(k as u64, s));
            let t_ns = (k as f64 * t.dt * 1e9).round() as u64;
            file.write(ch, k as u32, t_ns, &buf)?;
        }
    }
    if !outcome.cores.is_empty() {
        file.metadata(CORES_METADATA, starts.to_metadata())?;
    }
    for tape in &outcome.cores {
        let ch = file.add_binary_channel(&core_topic(tape.role), CORE_ENCODING)?;
        for (k, frame) in tape.frames.iter().enumerate() {
            // Every frame starts with its tick's `now` (u64 LE).
            let t_ns = frame
                .get(..8)
                .map_or(0, |b| u64::from_le_bytes(b.try_into().expect("8 bytes")));
            // Numbered from 1, as a loop's publisher numbers its frames.
            file.write(ch, k as u32 + 1, t_ns, frame)?;
        }
    }
    file.finish()
}

/// The channel of a core's tick frames: `core/ROLE`.
pub fn core_topic(role: &str) -> String {
    format!("{CORE_PREFIX}{role}")
}

/// The topic prefix of the core channels.
pub const CORE_PREFIX: &str = "core/";

/// The message encoding of a core channel: the frames of
/// [`teleop_roles::tape`] (`now`, inputs, outputs in their `Record` byte
/// form).
pub const CORE_ENCODING: &str = "teleop.core-frame.v1";
