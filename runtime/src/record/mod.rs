//! Recordings of runs as MCAP files that Foxglove opens.
//!
//! - [`mcap`]: the file writer (one JSON channel per topic, JSON Schemas,
//!   metadata records, write errors that name the file).
//! - [`json`]: the JSON form and JSON Schema of each topic's samples.
//! - [`sink`]: the recorder's sink (the recorded topics of `teleop run`,
//!   its trace) and the trace and inputs of `teleop sim`.
//! - [`figures`]: the scenario's figures kept as metadata.
//! - [`foxglove`], [`scene`]: the 3-D view in Foxglove's schemas.
//! - [`read`]: reading a recording back for `teleop plot`.
//! - [`run_trace`]: the trace and 3-D view of a `teleop run` recording.
//! - [`progress`]: the progress of a `teleop run` on stderr.
//! - [`tape`]: a `teleop sim` run's recorded inputs, for replay.
//! - [`fields`]: a recorded JSON message's numbers read back exactly.
//! - [`core_frames`]: the cores' tick frames (`core/ROLE`) a `teleop run`
//!   recorder drains to binary channels, for replay through fresh cores.
//! - [`core_starts`]: the `cores` record, how each recorded core was built
//!   to start.

pub mod core_frames;
pub mod core_starts;
pub mod fields;
pub mod figures;
pub mod foxglove;
pub mod json;
pub mod mcap;
pub mod progress;
pub mod read;
pub mod run_trace;
pub mod scene;
pub mod sink;
pub mod tape;

/// The git revision this binary was built from (`unknown` outside git).
pub const GIT_REVISION: &str = env!("TELEOP_GIT_REVISION");
