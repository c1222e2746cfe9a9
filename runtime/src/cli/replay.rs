//! `teleop replay`: the determinism contract on a recording (see
//! `teleop_runtime::replay`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

fn sim(path: &std::path::Path) -> ExitCode {
    match teleop_runtime::replay::sim::replay(path) {
        Err(e) => {
            eprintln!("teleop replay: {e}");
            ExitCode::from(2)
        }
        Ok(r) if !cores(&r.cores) => ExitCode::from(1),
        Ok(r) => match &r.first_mismatch {
            Some((topic, i, rec, rep)) => {
                println!(
                    "replay: `{}` (sim) differs at {topic} #{i}\n  recorded: {rec}\n  replayed: {rep}",
                    r.scenario
                );
                ExitCode::from(1)
            }
            None if !r.summary_identical => {
                println!(
                    "replay: `{}` (sim): {} messages identical, the summary differs",
                    r.scenario, r.messages
                );
                ExitCode::from(1)
            }
            None => {
                let how = r.inputs_played.map_or_else(
                    || "re-run from its config and seed".to_owned(),
                    |n| format!("re-run from its {n} steps of recorded inputs"),
                );
                println!(
                    "replay: `{}` (sim, {how}): {} messages and the summary identical",
                    r.scenario, r.messages
                );
                ExitCode::SUCCESS
            }
        },
    }
}

/// Print each core channel's replay; true if all were identical.
fn cores(replays: &[teleop_runtime::replay::cores::CoreReplay]) -> bool {
    let mut ok = true;
    for c in replays {
        match &c.result {
            Ok(n) => println!(
                "replay: core `{}`: {n} ticks identical through a fresh core",
                c.role
            ),
            Err(e) => {
                println!("replay: core `{}` differs: {e}", c.role);
                ok = false;
            }
        }
    }
    ok
}

/// Arguments of `teleop replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The MCAP recording (`teleop run --mcap` or `teleop sim --mcap`).
    file: PathBuf,
}

/// Run `teleop replay`: exit 0 if every recorded output of every core
/// replayed is identical, 1 at a difference, 2 if the file cannot be
/// replayed.
pub fn run(args: ReplayArgs) -> ExitCode {
    if teleop_runtime::replay::sim::is_sim_recording(&args.file) {
        return sim(&args.file);
    }
    match teleop_runtime::replay::cores::replay_run(&args.file) {
        Err(e) => {
            eprintln!("teleop replay: {e}");
            ExitCode::from(2)
        }
        Ok(r) if cores(&r) => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
    }
}
