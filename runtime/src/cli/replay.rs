//! `teleop replay`: the determinism contract on a recording (see
//! `teleop_runtime::replay`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use teleop_runtime::replay::rt;

/// Arguments of `teleop replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The MCAP recording (`teleop run --mcap`).
    file: PathBuf,
}

/// Run `teleop replay`: exit 0 if every state is identical, 1 at the
/// first difference, 2 if the file cannot be replayed.
pub fn run(args: ReplayArgs) -> ExitCode {
    let out = match rt::replay(&args.file) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("teleop replay: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(m) = &out.first_mismatch {
        println!(
            "replay: tick {} differs (after {} identical master/state messages)\n  recorded: {}\n  replayed: {}",
            m.seq, out.identical, m.recorded, m.replayed
        );
        return ExitCode::from(1);
    }
    println!(
        "replay: {} ticks, {}/{} master/state messages identical",
        out.ticks, out.identical, out.recorded
    );
    if out.identical != out.recorded {
        println!(
            "replay: {} recorded states had no recorded inputs",
            out.recorded - out.identical
        );
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}
