//! The recorder's side of the cores' records: every `core/ROLE` frame
//! drained to the sink's `core/ROLE` channel, its sequence gaps counted
//! (replay needs every tick), and each core's start (from its frames) for
//! the recording's `cores` record.

use std::collections::BTreeMap;

use teleop_topics::{CoreFrame, Node, OpenError, Subscriber, Topic};

use super::core_starts::{CoreSource, CoreStart, CoreStarts};
use super::mcap::McapError;
use super::sink::{SinkChannel, TopicSink};

/// The `core/ROLE` streams a recorder drains.
pub struct CoreChannels {
    streams: Vec<(Subscriber<CoreFrame>, Option<SinkChannel>, &'static str)>,
    starts: CoreStarts,
}

impl CoreChannels {
    /// Subscribe to `topics` (each `core/ROLE`) and add their channels to
    /// `sink`, if there is one.
    pub fn open(
        node: &Node,
        topics: &[&Topic<CoreFrame>],
        sink: Option<&mut TopicSink>,
    ) -> Result<Self, String> {
        let mut sink = sink;
        let mut streams = Vec::with_capacity(topics.len());
        for t in topics {
            let sub = node
                .subscriber(t)
                .map_err(|e: OpenError| format!("recorder: {e}"))?;
            let role = t.name.trim_start_matches(super::sink::CORE_PREFIX);
            let ch = match sink.as_deref_mut() {
                Some(s) => Some(
                    s.add_core_channel(role)
                        .map_err(|e| format!("recorder: {e}"))?,
                ),
                None => None,
            };
            streams.push((sub, ch, t.name));
        }
        Ok(Self {
            streams,
            starts: CoreStarts {
                source: CoreSource::Run,
                roles: BTreeMap::new(),
            },
        })
    }

    /// Write every frame waiting to `sink`; the first error ends the file
    /// (see [`TopicSink::write_frame`]).
    pub fn drain(&mut self, sink: Option<&mut TopicSink>) -> Result<(), McapError> {
        let mut sink = sink;
        let mut result = Ok(());
        for (sub, ch, name) in &mut self.streams {
            let role = name.trim_start_matches(super::sink::CORE_PREFIX);
            while let Ok(Some(f)) = sub.receive() {
                let start = CoreStart::of_frame(&f);
                match self.starts.roles.get_mut(role) {
                    Some(s) => *s = start,
                    None => {
                        self.starts.roles.insert(role.to_owned(), start);
                    }
                }
                if let (Some(s), Some(ch)) = (sink.as_deref_mut(), *ch)
                    && result.is_ok()
                {
                    result = s.write_frame(ch, f.header.seq as u32, f.header.t_ns, f.frame());
                }
            }
        }
        result
    }

    /// How each core heard from was built (from its newest frame): the
    /// recording's `cores` record.
    pub fn starts(&self) -> &CoreStarts {
        &self.starts
    }

    /// Each stream's sequence gaps (frames the recorder missed).
    pub fn gaps(&self) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        self.streams.iter().map(|(s, _, n)| (*n, s.stats().gaps))
    }
}
