//! Which streams the recorder finds silent: a stream with no new sample
//! for [`silent_after`] is silent, its columns of the trace are NaN, and
//! the span is kept as a [`Silence`] for the report.

/// A stream is silent after this many of its own periods without a new
/// sample...
pub const SILENT_PERIODS: f64 = 5.0;

/// ...and at least this many trace periods (50 ms at 100 Hz): a 1 kHz
/// stream that a host stall of 10-20 ms holds up (seen on this VM) is not
/// silent, a process that died is within five rows.
pub const SILENT_ROWS: f64 = 5.0;

/// The silence threshold of a stream of period `period` in a trace of
/// period `record_period` \[s\].
pub fn silent_after(period: f64, record_period: f64) -> f64 {
    (SILENT_PERIODS * period).max(SILENT_ROWS * record_period)
}

/// A span of the trace in which a stream was silent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Silence {
    /// The stream.
    pub stream: &'static str,
    /// First row it was silent at \[s of the trace\].
    pub from: f64,
    /// First row it was heard again at, or the last row \[s of the trace\].
    pub to: f64,
}

/// One stream as the recorder watches it.
#[derive(Debug, Clone)]
pub struct StreamWatch {
    name: &'static str,
    after_ns: u64,
    last_ns: Option<u64>,
    /// When the first row looked at the stream.
    first_row_ns: Option<u64>,
    since: Option<f64>,
    spans: Vec<Silence>,
}

impl StreamWatch {
    /// Watch `name`, silent after `after` seconds without a sample.
    pub fn new(name: &'static str, after: f64) -> Self {
        Self {
            name,
            after_ns: (after * 1e9).round() as u64,
            last_ns: None,
            first_row_ns: None,
            since: None,
            spans: Vec::new(),
        }
    }

    /// A sample stamped `t_ns` arrived.
    pub fn heard(&mut self, t_ns: u64) {
        self.last_ns = Some(self.last_ns.map_or(t_ns, |l| l.max(t_ns)));
    }

    /// Whether a sample has arrived at all.
    pub fn seen(&self) -> bool {
        self.last_ns.is_some()
    }

    /// Whether the newest sample is recent at `now_ns`.
    pub fn live(&self, now_ns: u64) -> bool {
        self.last_ns
            .is_some_and(|l| now_ns.saturating_sub(l) <= self.after_ns)
    }

    /// The row at trace time `t` (read at `now_ns`): opens or closes a
    /// silence; returns whether the stream is live. A stream not heard yet
    /// is silent only once its threshold has passed since the first row
    /// (a recorder that starts between two samples of a 50 Hz stream has
    /// not missed it).
    pub fn row(&mut self, t: f64, now_ns: u64) -> bool {
        let first = *self.first_row_ns.get_or_insert(now_ns);
        let waiting = !self.seen() && now_ns.saturating_sub(first) <= self.after_ns;
        let live = self.live(now_ns) || waiting;
        match (live, self.since) {
            (false, None) => self.since = Some(t),
            (true, Some(from)) => {
                self.spans.push(Silence {
                    stream: self.name,
                    from,
                    to: t,
                });
                self.since = None;
            }
            _ => {}
        }
        live
    }

    /// The silences up to trace time `end` (the last row kept): one still
    /// open ends there, later ones are dropped.
    pub fn silences(&self, end: f64) -> impl Iterator<Item = Silence> + '_ {
        let open = self.since.map(|from| Silence {
            stream: self.name,
            from,
            to: end,
        });
        self.spans
            .iter()
            .copied()
            .chain(open)
            .filter(move |s| s.from < end)
            .map(move |s| Silence {
                to: s.to.min(end),
                ..s
            })
    }
}

/// Seconds of the trace each stream that fell silent was silent for.
pub fn silent_seconds(silences: &[Silence]) -> std::collections::BTreeMap<&'static str, f64> {
    let mut by = std::collections::BTreeMap::new();
    for x in silences {
        *by.entry(x.stream).or_insert(0.0) += x.to - x.from;
    }
    by
}

/// The report's figures of `silences`: how many spans, and each stream's
/// silent seconds (`recorder_silent_s_STREAM`).
pub fn figures(s: &mut teleop_sim::summary::Summary, silences: &[Silence]) {
    s.figure("recorder_silences", silences.len() as f64);
    for (stream, secs) in silent_seconds(silences) {
        s.figure(
            &format!("recorder_silent_s_{}", stream.replace('/', "_")),
            secs,
        );
    }
}

/// The paragraph of `deadlines.md` that names the silent spans.
pub fn markdown(silences: &[Silence]) -> String {
    use std::fmt::Write as _;
    if silences.is_empty() {
        return "\nNo stream fell silent.\n".to_owned();
    }
    let mut md = format!(
        "\nSilent streams (no new sample for {SILENT_PERIODS} of their periods and {SILENT_ROWS} trace periods; their columns are NaN there, and the checks name the spans they could not see):\n\n"
    );
    for x in silences {
        let _ = writeln!(md, "- `{}`: {:.2}-{:.2} s", x.stream, x.from, x.to);
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    /// A 1 kHz stream in a 100 Hz trace: a 40 ms pause is not a silence,
    /// a 200 ms one is, from the first row past 50 ms to the row of the
    /// next sample; one still open at the end ends at the last row kept.
    #[test]
    fn a_stream_is_silent_only_past_its_threshold() {
        assert_eq!(silent_after(0.001, 0.01), 0.05);
        assert_eq!(silent_after(0.02, 0.01), 0.1);
        let mut w = StreamWatch::new("haptic/state", silent_after(0.001, 0.01));
        let mut live = Vec::new();
        for k in 0..90u64 {
            let ms = k * 10;
            // A sample each row except in 100-140 ms and 300-500 ms, and
            // none from 700 ms on.
            let pause = (100..140).contains(&ms) || (300..500).contains(&ms) || ms >= 700;
            if !pause {
                w.heard(ms * MS);
            }
            live.push(w.row(k as f64 * 0.01, ms * MS));
        }
        let silent: Vec<usize> = (0..90).filter(|&k| !live[k]).collect();
        let expect: Vec<usize> = (35..50).chain(75..90).collect();
        assert_eq!(silent, expect);
        let spans: Vec<Silence> = w.silences(0.88).collect();
        assert_eq!(spans.len(), 2, "{spans:?}");
        assert!((spans[0].from - 0.35).abs() < 1e-12 && (spans[0].to - 0.5).abs() < 1e-12);
        assert!((spans[1].from - 0.75).abs() < 1e-12 && (spans[1].to - 0.88).abs() < 1e-12);
        let early: Vec<Silence> = w.silences(0.4).collect();
        assert_eq!(early.len(), 1);
        assert!((early[0].to - 0.4).abs() < 1e-12);
        assert!(!StreamWatch::new("x", 0.05).live(0));
    }

    /// A 50 Hz stream first heard 15 ms after the first row is no
    /// silence; one never heard is silent from the first row past its
    /// threshold.
    #[test]
    fn a_stream_not_heard_yet_is_silent_only_past_its_threshold() {
        let after = silent_after(0.02, 0.01);
        let mut late = StreamWatch::new("uav/estimate", after);
        let mut never = StreamWatch::new("uav/estimate", after);
        let t0 = 1000 * MS;
        for k in 0..30u64 {
            let now = t0 + k * 10 * MS;
            if k >= 2 {
                late.heard(now - 5 * MS);
            }
            assert!(late.row(k as f64 * 0.01, now), "row {k}");
            never.row(k as f64 * 0.01, now);
        }
        assert_eq!(late.silences(0.29).count(), 0);
        let spans: Vec<Silence> = never.silences(0.29).collect();
        assert_eq!(spans.len(), 1, "{spans:?}");
        assert!((spans[0].from - 0.11).abs() < 1e-12, "{spans:?}");
    }
}
