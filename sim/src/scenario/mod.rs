//! The thesis's chapter-5 experiments as scenarios.
//!
//! Each scenario is a function of its configuration (a documented default
//! TOML in `scenarios/NAME.toml`, with the user's file merged over it) and a
//! seed, and returns an [`Outcome`]: the time series, the properties it
//! checked with their figures, and the figures to draw. Same config and
//! seed, same bytes.

pub mod common;
pub mod config;
pub mod output;
pub mod sweep;
pub mod uav;
pub mod wmr;

use std::fmt;

pub use output::{FigureSpec, Outcome};

/// Why a scenario could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioError {
    /// No scenario of that name.
    Unknown(String),
    /// The TOML did not parse or did not match the schema (the message
    /// names the key).
    Config(String),
    /// Recorded inputs cannot be played (`teleop replay`).
    Tape(crate::tape::TapeError),
    /// A parameter failed validation.
    Invalid {
        /// TOML path of the bad value, e.g. `uav.backstepping.epsilon`.
        path: String,
        /// Why.
        reason: &'static str,
    },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Unknown(n) => {
                write!(f, "unknown scenario `{n}` (see `teleop sim --list`)")
            }
            ScenarioError::Config(m) => write!(f, "bad configuration: {m}"),
            ScenarioError::Tape(e) => write!(f, "{e}"),
            ScenarioError::Invalid { path, reason } => {
                write!(f, "bad configuration value `{path}`: {reason}")
            }
        }
    }
}

impl std::error::Error for ScenarioError {}

impl From<crate::tape::TapeError> for ScenarioError {
    fn from(e: crate::tape::TapeError) -> Self {
        Self::Tape(e)
    }
}

/// A scenario run from recorded inputs: the config overrides, the seed
/// (for what the tape does not hold) and the [`Tape`](crate::tape::Tape).
pub type ReplayFn = fn(
    config: Option<&str>,
    seed: u64,
    tape: &crate::tape::Tape,
    progress: Progress<'_>,
) -> Result<Outcome, ScenarioError>;

/// A progress callback: called with the fraction of simulated time done.
pub type Progress<'a> = &'a mut dyn FnMut(f64);

/// One registered scenario.
#[derive(Debug, Clone, Copy)]
pub struct ScenarioInfo {
    /// Command-line name.
    pub name: &'static str,
    /// The thesis figure(s) it reproduces, e.g. `Fig. 5.18`.
    pub figure: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// The documented default configuration (TOML).
    pub default_config: &'static str,
    /// The runner.
    pub run: fn(
        config: Option<&str>,
        seed: u64,
        progress: Progress<'_>,
    ) -> Result<Outcome, ScenarioError>,
    /// The runner from recorded inputs, if the scenario records them
    /// ([`Outcome::tape`]).
    pub replay: Option<ReplayFn>,
}

impl ScenarioInfo {
    /// Run with the default config (plus `overrides`, a TOML text) and `seed`.
    pub fn run(
        &self,
        overrides: Option<&str>,
        seed: u64,
        progress: Progress<'_>,
    ) -> Result<Outcome, ScenarioError> {
        (self.run)(overrides, seed, progress)
    }
}

/// Every scenario, in the order of the thesis.
pub fn all() -> Vec<&'static ScenarioInfo> {
    wmr::SCENARIOS.iter().chain(uav::SCENARIOS.iter()).collect()
}

/// The scenario called `name`.
pub fn find(name: &str) -> Result<&'static ScenarioInfo, ScenarioError> {
    all()
        .into_iter()
        .find(|s| s.name == name)
        .ok_or_else(|| ScenarioError::Unknown(name.into()))
}
