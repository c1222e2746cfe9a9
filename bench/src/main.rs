//! `teleop-bench`: wake-up jitter, IPC latency, step cost and simulator
//! speed, each against a baseline measured in the same run.
//!
//! `teleop-bench [--quick] [--check] [--out DIR] [--config FILE] [--parts jitter,ipc,step,rtf,e2e] [--inject stall=US/N,double,link=MS,typed=US]`

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use teleop_bench::check::{Status, all_passed};
use teleop_bench::config::{BenchConfig, DEFAULT_TOML, IpcConfig, JitterConfig};
use teleop_bench::inject::Inject;
use teleop_bench::runner::{self, Options, Part};
use teleop_bench::{child, ipc, jitter};

#[global_allocator]
static ALLOC: teleop_alloc_count::Counting = teleop_alloc_count::Counting::SYSTEM;

/// Benchmarks of the teleop runtime against same-run baselines.
#[derive(Debug, Parser)]
#[command(name = "teleop-bench", version, about)]
struct Cli {
    /// A few seconds per part (CI).
    #[arg(long)]
    quick: bool,
    /// Exit non-zero when a deadline of the configuration is violated.
    #[arg(long)]
    check: bool,
    /// Output folder (default target/bench/YYYYMMDD-HHMMSS).
    #[arg(long)]
    out: Option<PathBuf>,
    /// A TOML file merged over the defaults (see --print-config).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Parts to run, comma-separated: jitter, ipc, step, rtf, e2e.
    #[arg(long, value_delimiter = ',', default_value = "jitter,ipc,step,rtf,e2e")]
    parts: Vec<String>,
    /// Faults put into what is measured, to show a check failing,
    /// comma-separated: stall=US/N (the executor's loop body busy-waits US
    /// µs every N-th cycle), double (each body starts twice as late as its
    /// wake-up), link=MS (the e2e link delays packets MS ms), typed=US
    /// (the typed topic's receiver is US µs slower).
    #[arg(long, value_delimiter = ',')]
    inject: Vec<String>,
    /// Print the documented default configuration and exit.
    #[arg(long)]
    print_config: bool,
    #[command(subcommand)]
    child: Option<ChildCmd>,
}

/// The measurements that run in a process of their own.
#[derive(Debug, Subcommand)]
enum ChildCmd {
    /// One loop segment of the jitter part.
    #[command(name = "__jitter-segment", hide = true)]
    JitterSegment {
        method: String,
        cycles: u64,
        config: String,
        inject: String,
    },
    /// The receiving end of an IPC case.
    #[command(name = "__ipc-rx", hide = true)]
    IpcRx {
        case: String,
        config: String,
        namespace: String,
    },
    /// The sending end of an IPC case.
    #[command(name = "__ipc-tx", hide = true)]
    IpcTx {
        case: String,
        config: String,
        namespace: String,
        port: u16,
    },
    /// Both ends of a crossbeam case, as two threads.
    #[command(name = "__ipc-threads", hide = true)]
    IpcThreads { case: String, config: String },
}

fn child_main(cmd: ChildCmd) -> ExitCode {
    let bad = |what: &str| {
        eprintln!("teleop-bench child: bad {what} argument");
        ExitCode::from(2)
    };
    match cmd {
        ChildCmd::JitterSegment {
            method,
            cycles,
            config,
            inject,
        } => {
            let Ok(cfg) = serde_json::from_str::<JitterConfig>(&config) else {
                return bad("config");
            };
            let Ok(inject) = serde_json::from_str::<Inject>(&inject) else {
                return bad("inject");
            };
            let method = match method.as_str() {
                "executor" => jitter::Method::Executor,
                "naive" => jitter::Method::NaiveSleep,
                _ => return bad("method"),
            };
            match jitter::run_segment(method, &cfg, cycles, inject) {
                Ok(r) => child::print_result(&r),
                Err(e) => {
                    eprintln!("jitter segment: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        ChildCmd::IpcRx {
            case,
            config,
            namespace,
        } => {
            let (Ok(case), Ok(cfg)) = (
                serde_json::from_str::<ipc::Case>(&case),
                serde_json::from_str::<IpcConfig>(&config),
            ) else {
                return bad("case or config");
            };
            child::print_result(&ipc::child_rx(&case, &cfg, &namespace));
        }
        ChildCmd::IpcTx {
            case,
            config,
            namespace,
            port,
        } => {
            let (Ok(case), Ok(cfg)) = (
                serde_json::from_str::<ipc::Case>(&case),
                serde_json::from_str::<IpcConfig>(&config),
            ) else {
                return bad("case or config");
            };
            child::print_result(&ipc::child_tx(&case, &cfg, &namespace, port));
        }
        ChildCmd::IpcThreads { case, config } => {
            let (Ok(case), Ok(cfg)) = (
                serde_json::from_str::<ipc::Case>(&case),
                serde_json::from_str::<IpcConfig>(&config),
            ) else {
                return bad("case or config");
            };
            child::print_result(&ipc::child_threads(&case, &cfg));
        }
    }
    ExitCode::SUCCESS
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(cmd) = cli.child {
        return child_main(cmd);
    }
    if cli.print_config {
        print!("{DEFAULT_TOML}");
        return ExitCode::SUCCESS;
    }
    let config = match &cli.config {
        None => BenchConfig::default(),
        Some(path) => match std::fs::read_to_string(path) {
            Ok(text) => match BenchConfig::from_toml(&text) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("{}: {e}", path.display());
                    return ExitCode::from(2);
                }
            },
            Err(e) => {
                eprintln!("cannot read {}: {e}", path.display());
                return ExitCode::from(2);
            }
        },
    };
    let mut parts = Vec::new();
    for name in &cli.parts {
        match Part::parse(name) {
            Some(p) => parts.push(p),
            None => {
                eprintln!("unknown part `{name}` (jitter, ipc, step, rtf, e2e)");
                return ExitCode::from(2);
            }
        }
    }
    let inject = match Inject::parse(&cli.inject) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if !inject.is_none() {
        eprintln!("teleop-bench: injected fault: {inject}");
    }
    let out = cli.out.clone().unwrap_or_else(runner::default_out);
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("cannot create {}: {e}", out.display());
        return ExitCode::from(2);
    }
    let opts = Options {
        quick: cli.quick,
        parts,
        out: out.clone(),
        config,
        inject,
    };
    let report = runner::run(&opts);
    match runner::write(&report, &out) {
        Ok(md) => println!("{md}"),
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    }
    println!("report: {}/report.{{json,md}}, lateness.png", out.display());
    if cli.check {
        let failed: Vec<_> = report
            .verdicts
            .iter()
            .filter(|v| v.status == Status::Fail)
            .collect();
        if !all_passed(&report.verdicts) {
            eprintln!("teleop-bench --check: {} violation(s):", failed.len());
            for v in failed {
                eprintln!("  {v}");
            }
            return ExitCode::FAILURE;
        }
        println!("teleop-bench --check: every deadline held");
    }
    ExitCode::SUCCESS
}
