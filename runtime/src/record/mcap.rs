//! The MCAP writer: one channel per topic, JSON messages described by a
//! JSON Schema (what Foxglove decodes: message encoding `json`, schema
//! encoding `jsonschema`), metadata records, and errors that name the
//! file. It is used by the recorder thread and `teleop sim`, never inside
//! a loop.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use ::mcap::records::{MessageHeader, Metadata};
use ::mcap::{WriteOptions, Writer};

/// What the writer was doing when it failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum McapOp {
    /// Creating the file and writing its header.
    Create,
    /// Adding a schema or a channel.
    Channel,
    /// Writing a metadata record.
    Metadata,
    /// Writing a message.
    Message,
    /// Writing the summary and footer, flushing to disk.
    Finish,
}

impl McapOp {
    fn what(self) -> &'static str {
        match self {
            Self::Create => "creating",
            Self::Channel => "adding a channel to",
            Self::Metadata => "writing metadata to",
            Self::Message => "writing a message to",
            Self::Finish => "finishing",
        }
    }
}

/// A failed MCAP write: the file, the operation and the cause (a full
/// disk reads `No space left on device`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct McapError {
    /// The file.
    pub path: PathBuf,
    /// What failed.
    pub op: McapOp,
    /// The cause, as the mcap crate or the OS put it.
    pub cause: String,
}

impl core::fmt::Display for McapError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} MCAP file {}: {}",
            self.op.what(),
            self.path.display(),
            self.cause
        )
    }
}

impl std::error::Error for McapError {}

/// The cause of an mcap crate error, with the OS's words for an I/O
/// error (e.g. `No space left on device`).
fn cause(e: &::mcap::McapError) -> String {
    match e {
        ::mcap::McapError::Io(io) => io.to_string(),
        e => e.to_string(),
    }
}

/// A channel of an [`McapFile`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelId(u16);

/// An MCAP file being written. After the first error every call returns
/// that error again, so a caller can stop at its own pace.
pub struct McapFile {
    writer: Option<Writer<BufWriter<File>>>,
    path: PathBuf,
    failed: Option<McapError>,
    messages: u64,
    shared: Arc<AtomicU64>,
}

impl core::fmt::Debug for McapFile {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("McapFile")
            .field("path", &self.path)
            .field("messages", &self.messages)
            .field("failed", &self.failed)
            .finish()
    }
}

impl McapFile {
    /// Create (or truncate) `path`, and its directory if missing, and
    /// write the MCAP header.
    pub fn create(path: &Path) -> Result<Self, McapError> {
        let err = |cause: String| McapError {
            path: path.to_owned(),
            op: McapOp::Create,
            cause,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
        }
        let file = File::create(path).map_err(|e| err(e.to_string()))?;
        let writer = WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("teleop ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| err(cause(&e)))?;
        Ok(Self {
            writer: Some(writer),
            path: path.to_owned(),
            failed: None,
            messages: 0,
            shared: Arc::new(AtomicU64::new(0)),
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// The number of messages written so far, readable from another
    /// thread (a progress line) while this one writes.
    pub fn messages_counter(&self) -> Arc<AtomicU64> {
        self.shared.clone()
    }

    fn with<T>(
        &mut self,
        op: McapOp,
        f: impl FnOnce(&mut Writer<BufWriter<File>>) -> ::mcap::McapResult<T>,
    ) -> Result<T, McapError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        let Some(w) = self.writer.as_mut() else {
            return Err(McapError {
                path: self.path.clone(),
                op,
                cause: "the file was already finished".into(),
            });
        };
        f(w).map_err(|e| {
            let e = McapError {
                path: self.path.clone(),
                op,
                cause: cause(&e),
            };
            self.failed = Some(e.clone());
            e
        })
    }

    /// A channel `topic` whose messages are JSON objects described by the
    /// JSON Schema `schema` (named `schema_name`).
    pub fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &serde_json::Value,
    ) -> Result<ChannelId, McapError> {
        let data = schema.to_string();
        self.with(McapOp::Channel, |w| {
            let sid = w.add_schema(schema_name, "jsonschema", data.as_bytes())?;
            w.add_channel(sid, topic, "json", &BTreeMap::new())
        })
        .map(ChannelId)
    }

    /// A channel `topic` of schema-less binary messages in `encoding` (a
    /// core's tick frames, [`teleop_roles::tape`]).
    pub fn add_binary_channel(
        &mut self,
        topic: &str,
        encoding: &str,
    ) -> Result<ChannelId, McapError> {
        self.with(McapOp::Channel, |w| {
            w.add_channel(0, topic, encoding, &BTreeMap::new())
        })
        .map(ChannelId)
    }

    /// One message on `channel`: `json` (a JSON object's text) logged and
    /// published at `t_ns`, numbered `sequence`.
    pub fn write(
        &mut self,
        channel: ChannelId,
        sequence: u32,
        t_ns: u64,
        json: &[u8],
    ) -> Result<(), McapError> {
        let header = MessageHeader {
            channel_id: channel.0,
            sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.with(McapOp::Message, |w| w.write_to_known_channel(&header, json))?;
        self.messages += 1;
        self.shared.store(self.messages, Ordering::Relaxed);
        Ok(())
    }

    /// A metadata record `name` with `entries`.
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), McapError> {
        let m = Metadata {
            name: name.to_owned(),
            metadata: entries,
        };
        self.with(McapOp::Metadata, |w| w.write_metadata(&m))
    }

    /// Write the summary and footer and flush the file to disk.
    pub fn finish(mut self) -> Result<u64, McapError> {
        self.with(McapOp::Finish, |w| w.finish().map(|_| ()))?;
        let path = self.path.clone();
        let messages = self.messages;
        let Some(w) = self.writer.take() else {
            return Ok(messages);
        };
        let file = w.into_inner().into_inner().map_err(|e| McapError {
            path: path.clone(),
            op: McapOp::Finish,
            cause: e.error().to_string(),
        })?;
        file.sync_all().map_err(|e| McapError {
            path,
            op: McapOp::Finish,
            cause: e.to_string(),
        })?;
        Ok(messages)
    }
}

/// `{"git": {"revision": …}}` and `{"config": {"toml": …}}` metadata, the
/// records every recording carries.
pub fn write_provenance(file: &mut McapFile, config_toml: &str) -> Result<(), McapError> {
    file.metadata(
        "git",
        BTreeMap::from([("revision".to_owned(), super::GIT_REVISION.to_owned())]),
    )?;
    file.metadata(
        "config",
        BTreeMap::from([("toml".to_owned(), config_toml.to_owned())]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("teleop-mcap-{}-{name}", std::process::id()))
    }

    #[test]
    fn written_file_reads_back_with_the_mcap_crate() {
        let path = tmp("unit.mcap");
        let mut f = McapFile::create(&path).unwrap();
        let schema = serde_json::json!({"type": "object", "properties": {"x": {"type": "number"}}});
        let a = f.add_json_channel("a", "A", &schema).unwrap();
        let b = f.add_json_channel("b", "B", &schema).unwrap();
        write_provenance(&mut f, "[run]\nduration = 1.0\n").unwrap();
        for i in 0..10u32 {
            let t = 1_000 + u64::from(i) * 10;
            f.write(a, i, t, format!("{{\"x\":{i}}}").as_bytes())
                .unwrap();
            f.write(b, i, t + 5, b"{\"x\":0.5}").unwrap();
        }
        assert_eq!(f.finish().unwrap(), 20);

        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        let mut last: BTreeMap<String, u64> = BTreeMap::new();
        let mut n = 0;
        for m in ::mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            assert_eq!(m.channel.message_encoding, "json");
            let s = m.channel.schema.as_ref().unwrap();
            assert_eq!(s.encoding, "jsonschema");
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            assert!(v["x"].is_number());
            assert_eq!(m.log_time, m.publish_time);
            let prev = last.insert(m.channel.topic.clone(), m.log_time);
            assert!(prev.is_none_or(|p| p < m.log_time));
            n += 1;
        }
        assert_eq!(n, 20);
        let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.channels.len(), 2);
        assert_eq!(summary.metadata_indexes.len(), 2);
        let names: Vec<&str> = summary
            .metadata_indexes
            .iter()
            .map(|i| i.name.as_str())
            .collect();
        assert_eq!(names, ["git", "config"]);
    }

    /// Linux's `/dev/full` fails every write with ENOSPC. Missing (a
    /// minimal container's `/dev`), the test fails saying so rather than
    /// pass without writing anything.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_full_disk_is_an_error_naming_the_file() {
        let path = Path::new("/dev/full");
        assert!(
            path.exists(),
            "this test writes to /dev/full, which is missing: create it with \
             `mknod -m 666 /dev/full c 1 7`"
        );
        let mut f = match McapFile::create(path) {
            Ok(f) => f,
            Err(e) => {
                assert!(e.to_string().contains("/dev/full"), "{e}");
                return;
            }
        };
        let schema = serde_json::json!({"type": "object"});
        let mut err = None;
        if let Ok(c) = f.add_json_channel("a", "A", &schema) {
            let blob = vec![b' '; 64 * 1024];
            for i in 0..1000 {
                if let Err(e) = f.write(c, i, u64::from(i), &blob) {
                    err = Some(e);
                    break;
                }
            }
        }
        let e = match err {
            Some(e) => e,
            None => f.finish().unwrap_err(),
        };
        let text = e.to_string();
        assert!(text.contains("/dev/full"), "{text}");
        assert!(text.to_lowercase().contains("space"), "{text}");
    }
}
