//! `teleop config`: print the documented default of a run's TOML, or check
//! a file.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use teleop_runtime::config::{AnyRunConfig, default_text_of};

/// Arguments of `teleop config`.
#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// Print the documented default (every key, with its meaning).
    #[arg(long)]
    default: bool,
    /// Check this file (merged over the default) and report the first bad
    /// key with its path.
    #[arg(long)]
    check: Option<PathBuf>,
    /// The scenario (any of `teleop sim --list`; default: the file's
    /// `rt.scenario`, else `uav_teleop`).
    #[arg(long)]
    scenario: Option<String>,
}

/// Run `teleop config`.
pub fn run(args: ConfigArgs) -> ExitCode {
    if let Some(p) = &args.check {
        let text = match std::fs::read_to_string(p) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("teleop config: cannot read {}: {e}", p.display());
                return ExitCode::from(2);
            }
        };
        return match AnyRunConfig::load(Some(&text), args.scenario.as_deref()) {
            Ok(_) => {
                println!("{}: ok", p.display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("teleop config: {}: {e}", p.display());
                ExitCode::from(2)
            }
        };
    }
    if args.default {
        let name = args
            .scenario
            .as_deref()
            .unwrap_or(teleop_runtime::config::DEFAULT_SCENARIO);
        return match default_text_of(name) {
            Ok(t) => {
                print!("{t}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("teleop config: --scenario: {e}");
                ExitCode::from(2)
            }
        };
    }
    eprintln!("teleop config: give --default or --check FILE");
    ExitCode::from(2)
}
