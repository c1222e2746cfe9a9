//! `teleop sim`: run scenarios in the lockstep simulator.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use std::io::Write as _;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use teleop_runtime::record::sink::write_outcome;
use teleop_sim::scenario::{self, ScenarioInfo};

/// Arguments of `teleop sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// Scenario name, or `all`.
    #[arg(required_unless_present = "list")]
    scenario: Option<String>,
    /// List the scenarios and exit.
    #[arg(long)]
    list: bool,
    /// TOML file merged over the scenario's default configuration.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the scenario's default configuration and exit.
    #[arg(long)]
    print_config: bool,
    /// Seed of every random model (channel, operator, sensors).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory; each scenario writes into `OUT/NAME/`.
    #[arg(long, default_value = "out/sim")]
    out: PathBuf,
    /// Also write the scenario's trace and summary to this MCAP file
    /// (opens in Foxglove; one scenario only).
    #[arg(long)]
    mcap: Option<PathBuf>,
}

/// `println!` that ignores a closed stdout (e.g. piped into `head`).
macro_rules! out {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// Run `teleop sim`.
pub fn run(args: SimArgs) -> ExitCode {
    if args.list {
        for s in scenario::all() {
            out!("{:<28} {:<16} {}", s.name, s.figure, s.description);
        }
        return ExitCode::SUCCESS;
    }
    let name = args.scenario.as_deref().unwrap_or_default();
    let chosen: Vec<&'static ScenarioInfo> = if name == "all" {
        scenario::all()
    } else {
        match scenario::find(name) {
            Ok(s) => vec![s],
            Err(e) => {
                eprintln!("teleop sim: {e}");
                return ExitCode::from(2);
            }
        }
    };
    if args.print_config {
        for s in &chosen {
            let _ = write!(std::io::stdout().lock(), "{}", s.default_config);
        }
        return ExitCode::SUCCESS;
    }
    let overrides = match &args.config {
        Some(p) => match std::fs::read_to_string(p) {
            Ok(t) => Some(t),
            Err(e) => {
                eprintln!("teleop sim: cannot read config {}: {e}", p.display());
                return ExitCode::from(2);
            }
        },
        None => None,
    };
    if args.mcap.is_some() && chosen.len() != 1 {
        eprintln!("teleop sim: --mcap records one scenario, not `{name}`");
        return ExitCode::from(2);
    }
    let mut failed = 0;
    for s in chosen {
        let mcap = args.mcap.as_deref();
        match run_one(s, overrides.as_deref(), args.seed, &args.out, mcap) {
            Ok(true) => {}
            Ok(false) => failed += 1,
            Err(e) => {
                eprintln!("teleop sim {}: {e}", s.name);
                return ExitCode::from(2);
            }
        }
    }
    if failed > 0 {
        eprintln!("teleop sim: {failed} scenario(s) had failing checks (see their summary.json)");
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

/// Run one scenario with a progress bar that appears after one second.
fn run_one(
    s: &ScenarioInfo,
    overrides: Option<&str>,
    seed: u64,
    out: &std::path::Path,
    mcap: Option<&std::path::Path>,
) -> Result<bool, String> {
    // A recording holds each core's ticks too (`[run] record_cores`), so
    // `teleop replay` can feed them through fresh cores.
    let recording = mcap.map(|_| with_core_recording(overrides));
    let overrides = recording.as_deref().or(overrides);
    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{prefix:>28} [{bar:40}] {percent:>3}% {elapsed}")
            .map_err(|e| e.to_string())?
            .progress_chars("=> "),
    );
    bar.set_prefix(s.name);
    let start = Instant::now();
    let mut shown = false;
    let mut progress = |f: f64| {
        if !shown && start.elapsed() > Duration::from_secs(1) {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            shown = true;
        }
        bar.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
    };
    let outcome = s
        .run(overrides, seed, &mut progress)
        .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let dir = out.join(s.name);
    outcome
        .write(&dir)
        .map_err(|e| format!("writing {}: {e}", dir.display()))?;
    if let Some(path) = mcap {
        let config = merged_config(s.default_config, overrides);
        write_outcome(path, s.name, seed, &config, &outcome).map_err(|e| e.to_string())?;
        out!("{}: recording -> {}", s.name, path.display());
    }
    let sum = &outcome.summary;
    let factor = if wall > 0.0 {
        sum.duration / wall
    } else {
        f64::INFINITY
    };
    out!(
        "{} ({}): {:.1} s simulated in {:.2} s ({:.0}x real time) -> {}",
        s.name,
        s.figure,
        sum.duration,
        wall,
        factor,
        dir.display()
    );
    for c in &sum.checks {
        out!(
            "  [{}] {:<40} {:>12.6} {} {:<12.6} {}",
            if c.passed { " ok " } else { "FAIL" },
            c.name,
            c.value,
            c.relation,
            c.bound,
            c.claim
        );
    }
    Ok(sum.all_passed())
}

/// `overrides` (TOML) with `[run] record_cores = true`; as they are if
/// they do not parse (the run reports that).
fn with_core_recording(overrides: Option<&str>) -> String {
    let Ok(mut table) = overrides.unwrap_or("").parse::<toml::Table>() else {
        return overrides.unwrap_or("").to_owned();
    };
    let run = table
        .entry("run")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let Some(run) = run.as_table_mut() {
        run.insert("record_cores".into(), toml::Value::Boolean(true));
    }
    toml::to_string(&table).unwrap_or_default()
}

/// The scenario's default config with `overrides` merged over it (TOML),
/// as recorded in an MCAP file; the two texts joined if either does not
/// parse (the run itself reports that).
fn merged_config(default: &str, overrides: Option<&str>) -> String {
    let Some(o) = overrides else {
        return default.to_owned();
    };
    let merged = default.parse::<toml::Table>().ok().and_then(|mut base| {
        let over = o.parse::<toml::Table>().ok()?;
        scenario::config::merge(&mut base, over);
        toml::to_string(&base).ok()
    });
    merged.unwrap_or_else(|| format!("{default}\n# overrides\n{o}"))
}
