//! `teleop run`: the teleoperation on real-time threads, with the
//! simulated devices as hardware in the loop by default.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use clap::Args;

use teleop_runtime::config::{AnyRunConfig, WmrRunConfig};
use teleop_runtime::live;
use teleop_runtime::run::wmr::run::{WmrRunOptions, run as run_wmr};
use teleop_runtime::run::{self, Role, RunOptions, report};
use teleop_sim::summary::Summary;

/// Arguments of `teleop run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The run's TOML (merged over `teleop config --default`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The scenario to run (any of `teleop sim --list`; overrides the
    /// file's `rt.scenario`, default `uav_teleop`): `wmr_*` ones run the
    /// WMR roles (plant, 1 kHz master on two device axes, 500 Hz slave).
    #[arg(long)]
    scenario: Option<String>,
    /// Which part runs in this process: `all` as threads of one process,
    /// or one role per process (start `plant`, `master`, `slave` and
    /// optionally `recorder` with the same config).
    #[arg(long, value_enum, default_value = "all")]
    role: Role,
    /// How long the loops run: `20s`, `1.5m`, `500ms`, or seconds
    /// (default: the scenario's `run.duration`).
    #[arg(long, value_parser = parse_duration)]
    duration: Option<f64>,
    /// Where the report goes.
    #[arg(long, default_value = "out/run")]
    out: PathBuf,
    /// The iceoryx2 namespace (overrides `rt.namespace`).
    #[arg(long)]
    namespace: Option<String>,
    /// How the link's packets travel (overrides `transport.kind`):
    /// `emulated` on this host, or `zenoh` to the other host.
    #[arg(long, value_enum)]
    link: Option<teleop_runtime::config::TransportKind>,
    /// Start the loops at this wall-clock time (Unix seconds, e.g.
    /// `$(date +%s.%N)` + 5) so separate processes share the scenario's
    /// time origin; default: 0.3 s from now.
    #[arg(long)]
    start_at: Option<f64>,
    /// Zenoh endpoint to connect to, e.g. `tls/192.0.2.10:7447`
    /// (repeatable; overrides `transport.zenoh.connect`).
    #[arg(long)]
    connect: Vec<String>,
    /// Zenoh endpoint to listen on, e.g. `tls/0.0.0.0:7447` (repeatable;
    /// overrides `transport.zenoh.listen`).
    #[arg(long)]
    listen: Vec<String>,
    /// Also record every sample the recorder sees to this MCAP file
    /// (opens in Foxglove).
    #[arg(long)]
    mcap: Option<PathBuf>,
    /// Serve the run live to Foxglove (Open connection, Foxglove
    /// WebSocket, ws://127.0.0.1:8765): the channels of --mcap, from the
    /// recorder, never a loop.
    #[arg(long)]
    live: bool,
    /// Where the live view listens (IP:port; implies --live). Loopback
    /// unless another address is given here.
    #[arg(long, value_name = "IP:PORT")]
    live_addr: Option<SocketAddr>,
}

/// `20s`, `1.5m`, `500ms`, `20` → seconds.
fn parse_duration(s: &str) -> Result<f64, String> {
    let s = s.trim();
    let (num, scale) = if let Some(n) = s.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = s.strip_suffix('s') {
        (n, 1.0)
    } else if let Some(n) = s.strip_suffix('m') {
        (n, 60.0)
    } else {
        (s, 1.0)
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a duration (e.g. 20s, 1.5m, 500ms)"))?;
    let v = v * scale;
    if v.is_finite() && v > 0.0 && v <= 86_400.0 {
        Ok(v)
    } else {
        Err(format!("`{s}`: a duration must be > 0 and at most a day"))
    }
}

/// The live view's address: `--live-addr` if given (saying so when it is
/// not loopback), else [`live::DEFAULT_ADDR`] with `--live`.
fn live_addr(live: bool, addr: Option<SocketAddr>) -> Option<SocketAddr> {
    match addr {
        Some(a) if !live::is_local(a) => {
            tracing::warn!(
                "teleop run: --live-addr {a} is not a loopback address: whoever reaches this host on port {} sees the run",
                a.port()
            );
            Some(a)
        }
        Some(a) => Some(a),
        None => live.then_some(live::DEFAULT_ADDR),
    }
}

/// Run `teleop run`.
pub fn run(args: RunArgs) -> ExitCode {
    let user = match &args.config {
        Some(p) => match std::fs::read_to_string(p) {
            Ok(t) => Some(t),
            Err(e) => {
                tracing::error!("teleop run: cannot read config {}: {e}", p.display());
                return ExitCode::from(2);
            }
        },
        None => None,
    };
    let mut cfg = match AnyRunConfig::load(user.as_deref(), args.scenario.as_deref()) {
        Ok(c) => c,
        Err(e) => {
            tracing::error!("teleop run: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(ns) = args.namespace.clone() {
        cfg.rt_mut().rt.namespace = ns;
        if let Err(e) = cfg.validate() {
            tracing::error!("teleop run: --namespace: {e}");
            return ExitCode::from(2);
        }
    }
    if args.link.is_some() || !args.connect.is_empty() || !args.listen.is_empty() {
        let t = &mut cfg.rt_mut().transport;
        if let Some(k) = args.link {
            t.kind = k;
        }
        if !args.connect.is_empty() {
            t.zenoh.connect = args.connect.clone();
        }
        if !args.listen.is_empty() {
            t.zenoh.listen = args.listen.clone();
        }
        if let Err(e) = cfg.validate() {
            tracing::error!("teleop run: --link/--connect/--listen: {e}");
            return ExitCode::from(2);
        }
    }
    let duration = args.duration.unwrap_or(cfg.duration());
    let cfg = match cfg {
        AnyRunConfig::Uav(c) => c,
        AnyRunConfig::Wmr(c) => return wmr(args, c, duration),
    };
    let cfg = Arc::new(cfg);
    tracing::info!(
        "teleop run: role {}, {duration:.1} s, namespace `{}`",
        args.role.name(),
        cfg.rt.rt.namespace
    );
    let opts = RunOptions {
        cfg: cfg.clone(),
        role: args.role,
        duration,
        mcap: args.mcap.clone(),
        live: live_addr(args.live, args.live_addr),
        start_at: args.start_at,
    };
    let result = match run::run(&opts) {
        Ok(r) => r,
        Err(e) => {
            tracing::error!("teleop run: {e}");
            return ExitCode::from(2);
        }
    };
    for r in report::refusals(&result.loops) {
        tracing::warn!("teleop run: real-time setting refused, running on without it: {r}");
    }
    let outcome = report::outcome(&cfg, &result);
    let dir = args.out;
    if let Err(e) = report::write(&dir, &cfg, &result, outcome.as_ref()) {
        tracing::error!("teleop run: writing {}: {e}", dir.display());
        return ExitCode::from(2);
    }
    println!(
        "teleop run ({}): {:.1} s{} -> {}",
        args.role.name(),
        result.duration,
        if result.interrupted {
            ", stopped by a signal"
        } else {
            ""
        },
        dir.display()
    );
    let mcap_error = result.recording.as_ref().and_then(|r| r.mcap_error.clone());
    if let Some(p) = &args.mcap {
        match &mcap_error {
            None => println!("recording -> {}", p.display()),
            Some(e) => println!("recording -> {} (ended early: {e})", p.display()),
        }
    }
    print!("{}", report::deadline_table(&result.loops));
    if let Some(e) = mcap_error {
        // The report above is complete; the recording is not.
        tracing::error!("teleop run: {e}");
        return ExitCode::from(2);
    }
    let Some(o) = outcome else {
        return ExitCode::SUCCESS;
    };
    print_checks(&o.summary)
}

/// Print the checks; exit 1 if one failed.
fn print_checks(summary: &Summary) -> ExitCode {
    let o = summary;
    for c in &o.checks {
        println!(
            "  [{}] {:<40} {:>12.6} {} {:<12.6} {}",
            if c.passed { " ok " } else { "FAIL" },
            c.name,
            c.value,
            c.relation,
            c.bound,
            c.claim
        );
    }
    if o.all_passed() {
        ExitCode::SUCCESS
    } else {
        tracing::error!("teleop run: failing checks (see summary.json)");
        ExitCode::from(1)
    }
}

/// `teleop run` of a WMR scenario.
fn wmr(args: RunArgs, cfg: WmrRunConfig, duration: f64) -> ExitCode {
    let cfg = Arc::new(cfg);
    tracing::info!(
        "teleop run: `{}` ({:?}), role {}, {duration:.1} s, namespace `{}`",
        cfg.name,
        cfg.scenario.mode,
        args.role.name(),
        cfg.rt.rt.namespace
    );
    let opts = WmrRunOptions {
        cfg: cfg.clone(),
        role: args.role,
        duration,
        start_at: args.start_at,
        keep_cores: args.mcap.is_some(),
        live: live_addr(args.live, args.live_addr),
    };
    let result = match run_wmr(&opts) {
        Ok(r) => r,
        Err(e) => {
            tracing::error!("teleop run: {e}");
            return ExitCode::from(2);
        }
    };
    for r in report::refusals(&result.loops) {
        tracing::warn!("teleop run: real-time setting refused, running on without it: {r}");
    }
    let wr = teleop_runtime::run::wmr::report::outcome(&cfg, &result);
    let dir = args.out;
    if let Err(e) = teleop_runtime::run::wmr::report::write(&dir, &cfg, &result, wr.as_ref()) {
        tracing::error!("teleop run: writing {}: {e}", dir.display());
        return ExitCode::from(2);
    }
    println!(
        "teleop run `{}` ({}): {:.1} s{} -> {}",
        cfg.name,
        args.role.name(),
        result.duration,
        if result.interrupted {
            ", stopped by a signal"
        } else {
            ""
        },
        dir.display()
    );
    print!("{}", report::deadline_table(&result.loops));
    let mut mcap_failed = false;
    if let (Some(p), None) = (&args.mcap, &wr) {
        tracing::error!(
            "teleop run: --mcap {}: role {} records nothing (the recorder runs with `--role all` or `recorder`)",
            p.display(),
            args.role.name()
        );
        mcap_failed = true;
    }
    if let (Some(p), Some(o), Some(rec)) = (&args.mcap, &wr, &result.recording) {
        match teleop_runtime::run::wmr::report::write_mcap(p, &cfg, rec, o) {
            Ok(n) => println!("recording -> {} ({n} messages)", p.display()),
            Err(e) => {
                tracing::error!("teleop run: --mcap {}: {e}", p.display());
                mcap_failed = true;
            }
        }
    }
    match wr {
        _ if mcap_failed => ExitCode::from(2),
        Some(o) => print_checks(&o.summary),
        None => ExitCode::SUCCESS,
    }
}

#[cfg(test)]
mod tests {
    use super::parse_duration;

    #[test]
    fn durations_parse_with_units() {
        assert_eq!(parse_duration("20s"), Ok(20.0));
        assert_eq!(parse_duration("1.5m"), Ok(90.0));
        assert_eq!(parse_duration("500ms"), Ok(0.5));
        assert_eq!(parse_duration("3"), Ok(3.0));
        assert!(parse_duration("-1s").is_err());
        assert!(parse_duration("ten").unwrap_err().contains("ten"));
    }
}
