//! `teleop plot`: the PNG figures of a recording (`teleop sim --mcap` or
//! `teleop run --mcap`), the same ones the run drew.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use teleop_runtime::record::read;
use teleop_sim::scenario::output::draw;

/// Arguments of `teleop plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The MCAP recording.
    file: PathBuf,
    /// Output directory (default: the recording's directory).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Run `teleop plot`.
pub fn run(args: PlotArgs) -> ExitCode {
    let rec = match read::read(&args.file) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("teleop plot: {e}");
            return ExitCode::from(2);
        }
    };
    let dir = args.out.unwrap_or_else(|| {
        args.file
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), PathBuf::from)
    });
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("teleop plot: creating {}: {e}", dir.display());
        return ExitCode::from(2);
    }
    for f in &rec.figures {
        match draw(&rec.trace, f, &dir) {
            Ok(p) => println!("{}", p.display()),
            Err(e) => {
                eprintln!("teleop plot: drawing into {}: {e}", dir.display());
                return ExitCode::from(2);
            }
        }
    }
    eprintln!(
        "teleop plot: {} ({} rows, {} figures) from {}",
        if rec.scenario.is_empty() {
            "unnamed scenario"
        } else {
            &rec.scenario
        },
        rec.trace.len(),
        rec.figures.len(),
        args.file.display()
    );
    ExitCode::SUCCESS
}
