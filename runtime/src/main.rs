//! `teleop`: the command-line entry point.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// Real-time loop threads take their small blocks (iceoryx2 allocates one
/// per published sample) from a pool made at start-up; see
/// `teleop_rt::pool`.
#[global_allocator]
static ALLOCATOR: teleop_rt::pool::PoolAllocator = teleop_rt::pool::PoolAllocator;

/// Haptic teleoperation of a WMR or a quadrotor over the Internet, made
/// passive by PSPM.
#[derive(Debug, Parser)]
#[command(name = "teleop", version, about)]
struct Cli {
    /// Log levels (`tracing` filter: `debug`, `info,zenoh=debug`, ...);
    /// default `RUST_LOG`, else teleop's info and the libraries' warnings.
    #[arg(long, global = true, value_name = "FILTER")]
    log: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a thesis experiment in the lockstep simulator (faster than real
    /// time, deterministic): writes trace.csv, PNG figures and summary.json.
    Sim(cli::sim::SimArgs),
    /// Run the teleoperation on real-time threads (SCHED_FIFO, pinned,
    /// iceoryx2 topics), with the simulated devices as hardware in the
    /// loop by default: writes the same report as `sim` plus the per-loop
    /// deadline table.
    Run(cli::run::RunArgs),
    /// Print the documented default run configuration, or check a file.
    Config(cli::config::ConfigArgs),
    /// Draw the PNG figures of an MCAP recording (`sim --mcap` or `run
    /// --mcap`): the same figures the run drew.
    Plot(cli::plot::PlotArgs),
    /// Replay a `run --mcap` recording's master loop from its recorded
    /// inputs and check every state it published, byte for byte (exit 0
    /// identical, 1 different, 2 not replayable).
    Replay(cli::replay::ReplayArgs),
    /// Run the benchmarks (the `teleop-bench` binary built next to this one).
    Bench(cli::bench::BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = teleop_runtime::logging::init(cli.log.as_deref()) {
        eprintln!("teleop: {e}");
        return ExitCode::from(2);
    }
    match cli.command {
        Command::Sim(args) => cli::sim::run(args),
        Command::Run(args) => cli::run::run(args),
        Command::Config(args) => cli::config::run(args),
        Command::Plot(args) => cli::plot::run(args),
        Command::Replay(args) => cli::replay::run(args),
        Command::Bench(args) => cli::bench::run(args),
    }
}
