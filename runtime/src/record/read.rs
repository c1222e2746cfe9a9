//! Reading a recording back: the scenario's name, its figures and its
//! trace, exactly as the run had them (what `teleop plot` draws).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use teleop_sim::scenario::FigureSpec;
use teleop_sim::trace::Trace;

use super::figures;
use super::json::TRACE_TOPIC;

/// What was wrong with a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadFailure {
    /// The file could not be read.
    Open,
    /// The file is not an MCAP file, or is damaged.
    NotMcap,
    /// The recording has no `trace` channel (or no row on it).
    NoTrace,
    /// A trace row is not a flat JSON object of numbers, or lacks a column.
    BadRow,
    /// No `figures` metadata (a recording made before `teleop plot`).
    NoFigures,
    /// The `figures` or `trace` metadata does not parse.
    BadMetadata,
}

impl ReadFailure {
    fn what(self) -> &'static str {
        match self {
            Self::Open => "cannot read",
            Self::NotMcap => "not an MCAP file (or damaged)",
            Self::NoTrace => "no `trace` channel with rows",
            Self::BadRow => "bad trace row",
            Self::NoFigures => "no `figures` metadata (recorded by an older teleop?)",
            Self::BadMetadata => "bad metadata",
        }
    }
}

/// A recording that could not be read: the file, what and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadError {
    /// The file.
    pub path: PathBuf,
    /// What was wrong.
    pub failure: ReadFailure,
    /// Details (the OS's or the mcap crate's words, the row).
    pub cause: String,
}

impl core::fmt::Display for ReadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.failure.what())?;
        if !self.cause.is_empty() {
            write!(f, ": {}", self.cause)?;
        }
        Ok(())
    }
}

impl std::error::Error for ReadError {}

/// What a recording holds for its figures.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The scenario's name (`scenario` metadata; empty if absent).
    pub scenario: String,
    /// The figures the run drew.
    pub figures: Vec<FigureSpec>,
    /// The trace, every column in the run's order and every value exact.
    pub trace: Trace,
}

/// One flat JSON object of numbers (`null` is NaN), every value the very
/// `f64` written (serde_json's `float_roundtrip`). `None` if it is
/// anything else.
pub fn parse_row(text: &str) -> Option<BTreeMap<String, f64>> {
    let m: serde_json::Map<String, serde_json::Value> = serde_json::from_str(text).ok()?;
    m.into_iter()
        .map(|(k, v)| match v {
            serde_json::Value::Null => Some((k, f64::NAN)),
            v => v.as_f64().map(|x| (k, x)),
        })
        .collect()
}

/// `(name, unit)` per column in order, from the `trace` metadata, else
/// from the trace schema (column names sorted, units from the
/// descriptions).
fn columns(
    meta: &BTreeMap<String, BTreeMap<String, String>>,
    schema: &[u8],
) -> Option<Vec<(String, String)>> {
    if let Some(j) = meta.get("trace").and_then(|m| m.get("columns")) {
        let v: Vec<(String, String)> = serde_json::from_str(j).ok()?;
        return Some(v);
    }
    let s: serde_json::Value = serde_json::from_slice(schema).ok()?;
    let props = s.get("properties")?.as_object()?;
    Some(
        props
            .iter()
            .map(|(k, v)| {
                let unit = v
                    .get("description")
                    .and_then(|d| d.as_str())
                    .unwrap_or("")
                    .trim_start_matches('[')
                    .trim_end_matches(']');
                (k.clone(), unit.to_owned())
            })
            .collect(),
    )
}

/// Read `path`: its metadata, figures and trace.
pub fn read(path: &Path) -> Result<Recorded, ReadError> {
    let err = |failure, cause: String| ReadError {
        path: path.to_owned(),
        failure,
        cause,
    };
    let bytes = std::fs::read(path).map_err(|e| err(ReadFailure::Open, e.to_string()))?;
    let mut meta: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let records = ::mcap::read::LinearReader::new(&bytes)
        .map_err(|e| err(ReadFailure::NotMcap, e.to_string()))?;
    for r in records {
        match r {
            Ok(::mcap::records::Record::Metadata(m)) => {
                meta.insert(m.name, m.metadata);
            }
            Ok(_) => {}
            Err(e) => return Err(err(ReadFailure::NotMcap, e.to_string())),
        }
    }
    let stream =
        ::mcap::MessageStream::new(&bytes).map_err(|e| err(ReadFailure::NotMcap, e.to_string()))?;
    let mut trace: Option<Trace> = None;
    let mut names: Vec<String> = Vec::new();
    let mut row = Vec::new();
    for m in stream {
        let m = m.map_err(|e| err(ReadFailure::NotMcap, e.to_string()))?;
        if m.channel.topic != TRACE_TOPIC {
            continue;
        }
        if trace.is_none() {
            let schema = m.channel.schema.as_ref().map_or(&[][..], |s| &s.data[..]);
            let cols = columns(&meta, schema)
                .ok_or_else(|| err(ReadFailure::BadMetadata, "trace columns".into()))?;
            let pairs: Vec<(&str, &str)> =
                cols.iter().map(|(n, u)| (n.as_str(), u.as_str())).collect();
            trace = Some(Trace::new(&pairs));
            names = cols.into_iter().map(|(n, _)| n).collect();
        }
        let text = std::str::from_utf8(&m.data).unwrap_or("");
        let bad = || {
            let shown: String = text.chars().take(80).collect();
            err(
                ReadFailure::BadRow,
                format!("message {}: `{shown}`", m.sequence),
            )
        };
        let values = parse_row(text).ok_or_else(bad)?;
        row.clear();
        for n in &names {
            row.push(*values.get(n.as_str()).ok_or_else(bad)?);
        }
        if let Some(t) = trace.as_mut() {
            t.push(&row);
        }
    }
    let trace = trace.ok_or_else(|| err(ReadFailure::NoTrace, String::new()))?;
    let figs = meta
        .get("figures")
        .and_then(|m| m.get("json"))
        .ok_or_else(|| err(ReadFailure::NoFigures, String::new()))?;
    let figs: serde_json::Value = serde_json::from_str(figs)
        .map_err(|e| err(ReadFailure::BadMetadata, format!("figures: {e}")))?;
    let figures =
        figures::from_json(&figs).map_err(|e| err(ReadFailure::BadMetadata, e.to_string()))?;
    let scenario = meta
        .get("scenario")
        .and_then(|m| m.get("name"))
        .cloned()
        .unwrap_or_default();
    Ok(Recorded {
        scenario,
        figures,
        trace,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_parse_exactly() {
        let xs = [
            0.1,
            1.0 / 3.0,
            -2.5e-300,
            123456.789,
            f64::MIN_POSITIVE,
            0.0,
            // One ulp off without serde_json's float_roundtrip.
            1.0715660391465826e-75,
        ];
        for x in xs {
            let text = serde_json::json!({"t": x, "y": f64::NAN}).to_string();
            let r = parse_row(&text).unwrap();
            assert_eq!(r["t"].to_bits(), x.to_bits(), "{text}");
            assert!(r["y"].is_nan());
        }
        assert!(parse_row("{\"a\":1,}").is_none());
        assert!(parse_row("{\"a\":\"x\"}").is_none());
        assert!(parse_row("[1]").is_none());
        assert_eq!(parse_row("{}").unwrap().len(), 0);
    }

    #[test]
    fn a_file_that_is_no_mcap_is_named() {
        let p = std::env::temp_dir().join(format!("teleop-read-{}.mcap", std::process::id()));
        std::fs::write(&p, b"hello, not an mcap").unwrap();
        let e = read(&p).unwrap_err();
        let _ = std::fs::remove_file(&p);
        assert_eq!(e.failure, ReadFailure::NotMcap);
        assert!(e.to_string().contains(&p.display().to_string()), "{e}");
        let e = read(Path::new("/nonexistent/x.mcap")).unwrap_err();
        assert_eq!(e.failure, ReadFailure::Open);
    }
}
