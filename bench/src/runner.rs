//! Runs the parts asked for, applies the checks and writes the report.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::check::{self, Verdict};
use crate::config::BenchConfig;
use crate::inject::Inject;
use crate::report::{Machine, Report, utc};
use crate::{ipc, jitter, plot, rtf, step};

/// A part of the bench.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Wake-up lateness vs cyclictest.
    Jitter,
    /// IPC latency.
    Ipc,
    /// Step cost.
    Step,
    /// Simulator real-time factor.
    Rtf,
    /// End to end (a slot).
    E2e,
}

impl Part {
    /// Every part, in run order.
    pub const ALL: [Part; 5] = [Part::Jitter, Part::Ipc, Part::Step, Part::Rtf, Part::E2e];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Part::Jitter => "jitter",
            Part::Ipc => "ipc",
            Part::Step => "step",
            Part::Rtf => "rtf",
            Part::E2e => "e2e",
        }
    }

    /// The part called `name`.
    pub fn parse(name: &str) -> Option<Part> {
        Part::ALL.into_iter().find(|p| p.name() == name.trim())
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Few samples (CI).
    pub quick: bool,
    /// The parts.
    pub parts: Vec<Part>,
    /// Output folder.
    pub out: PathBuf,
    /// Configuration.
    pub config: BenchConfig,
    /// Faults put into what is measured (`--inject`).
    pub inject: Inject,
}

/// The report could not be written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WriteError {
    /// Creating the output folder.
    Folder(std::io::ErrorKind),
    /// Writing `report.json`.
    Json(std::io::ErrorKind),
    /// Writing `report.md`.
    Markdown(std::io::ErrorKind),
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Folder(k) => write!(f, "cannot create the output folder: {k}"),
            Self::Json(k) => write!(f, "cannot write report.json: {k}"),
            Self::Markdown(k) => write!(f, "cannot write report.md: {k}"),
        }
    }
}

impl std::error::Error for WriteError {}

/// Seconds since the Unix epoch.
pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The default output folder: `target/bench/YYYYMMDD-HHMMSS`.
pub fn default_out() -> PathBuf {
    let stamp: String = utc(unix_now())
        .chars()
        .filter(|c| c.is_ascii_digit() || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect();
    Path::new("target").join("bench").join(stamp)
}

/// Runs the parts (the output folder must exist: the jitter part keeps
/// cyclictest's JSON there).
pub fn run(opts: &Options) -> Report {
    let has = |p| opts.parts.contains(&p);
    let cfg = &opts.config;
    let started = utc(unix_now());
    let jitter = has(Part::Jitter).then(|| jitter::run(cfg, opts.quick, &opts.out, opts.inject));
    let ipc = has(Part::Ipc).then(|| ipc::run(cfg, opts.quick, opts.inject));
    let step = has(Part::Step).then(|| {
        eprintln!("step: the control laws");
        step::run(&cfg.step, opts.quick)
    });
    let rtf = has(Part::Rtf).then(|| {
        eprintln!("rtf: every scenario");
        rtf::run(&cfg.rtf, opts.quick)
    });
    let mut verdicts: Vec<Verdict> = Vec::new();
    let c = &cfg.check;
    if let Some(j) = &jitter {
        verdicts.extend(check::check_jitter(j, c));
    }
    if let Some(i) = &ipc {
        verdicts.extend(check::check_ipc(i, c));
    }
    if let Some(s) = &step {
        verdicts.extend(check::check_steps(s, c));
    }
    if let Some(r) = &rtf {
        verdicts.extend(check::check_rtf(r, c));
    }
    let e2e = has(Part::E2e).then(|| {
        eprintln!("e2e: haptic sample to UAV command through `teleop run`");
        crate::e2e::run(opts.quick, opts.inject)
    });
    if let Some(e) = &e2e {
        verdicts.extend(check::check_e2e(e, c));
    }
    Report {
        started,
        quick: opts.quick,
        machine: Machine::probe(),
        jitter,
        ipc,
        step,
        rtf,
        inject: opts.inject,
        e2e,
        verdicts,
    }
}

/// Writes `report.json`, `report.md` and (with a jitter part)
/// `lateness.png` into `out`; returns the Markdown. A figure that cannot be
/// drawn is reported on standard error, not an error.
pub fn write(report: &Report, out: &Path) -> Result<String, WriteError> {
    std::fs::create_dir_all(out).map_err(|e| WriteError::Folder(e.kind()))?;
    let json = serde_json::to_string_pretty(report)
        .map_err(|_| WriteError::Json(std::io::ErrorKind::InvalidData))?;
    std::fs::write(out.join("report.json"), json).map_err(|e| WriteError::Json(e.kind()))?;
    let md = report.markdown();
    std::fs::write(out.join("report.md"), &md).map_err(|e| WriteError::Markdown(e.kind()))?;
    if let Some(j) = &report.jitter
        && let Err(e) = plot::lateness_png(&out.join("lateness.png"), j)
    {
        eprintln!("lateness.png not drawn: {e}");
    }
    Ok(md)
}
