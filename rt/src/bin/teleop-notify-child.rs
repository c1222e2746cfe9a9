//! A stand-in for `teleop run` under systemd's notify protocol: two fake
//! loops (`alpha`, `beta`) with heartbeats on periodic threads, `READY=1`
//! once both ran a cycle, the watchdog supervisor, and `STOPPING=1` on
//! SIGTERM or SIGINT. Prints the supervisor's report and exits 0, or 2 if a
//! loop stalled.
//!
//! `cargo run -p teleop-rt --bin teleop-notify-child -- [--period-ms P] [--stall-after N]`
//!
//! `--stall-after N`: `beta` stops beating after N beats (its thread keeps
//! cycling, as a loop stuck in its body would look to the supervisor).
//! Used by `rt/tests/notify_protocol.rs`.
//!
//! Why a `[[bin]]` of the real-time crate and not an example: `cargo test`
//! builds every binary of the package before its integration tests and
//! gives them its path (`CARGO_BIN_EXE_teleop-notify-child`), with the
//! test's own profile and features; an example is not built by `cargo test
//! --test notify_protocol`, and the test had to run `cargo build` itself,
//! which on a fresh clone recompiled zenoh and the runtime under another
//! feature unification while the tests waited. Why not the test binary
//! re-executing itself in a child mode: this is a plain program with its
//! own `main`, so its stdout, exit code and signal handling are its own,
//! not libtest's (which prints its own lines, runs the test on a thread of
//! its own and would count the do-nothing child-mode test as one passed).
//! The cost: `cargo install teleop-rt` installs it (nothing else does);
//! it only needs a notify socket and touches nothing else.

use std::ops::ControlFlow;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use teleop_rt::supervisor::{self, Heartbeat};
use teleop_rt::{RtSettings, spawn_periodic};

/// Set by SIGTERM or SIGINT.
static TERMINATE: AtomicBool = AtomicBool::new(false);

extern "C" fn on_terminate(_signal: libc::c_int) {
    // An atomic store is async-signal-safe.
    TERMINATE.store(true, Ordering::Relaxed);
}

fn install_handlers() -> Result<(), String> {
    for signal in [libc::SIGTERM, libc::SIGINT] {
        let handler = on_terminate as extern "C" fn(libc::c_int);
        // SAFETY: the handler only stores to an atomic, which is
        // async-signal-safe; the handler has the signature `signal` expects.
        let previous = unsafe { libc::signal(signal, handler as libc::sighandler_t) };
        if previous == libc::SIG_ERR {
            return Err(format!("installing the handler of signal {signal} failed"));
        }
    }
    Ok(())
}

struct Args {
    period: Duration,
    stall_after: Option<u64>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        period: Duration::from_millis(5),
        stall_after: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| -> Result<u64, String> {
            let v = it.next().ok_or(format!("{name} needs a value"))?;
            v.parse().map_err(|e| format!("{name} {v}: {e}"))
        };
        match a.as_str() {
            "--period-ms" => args.period = Duration::from_millis(value("--period-ms")?.max(1)),
            "--stall-after" => args.stall_after = Some(value("--stall-after")?),
            other => return Err(format!("unknown argument '{other}'")),
        }
    }
    Ok(args)
}

fn run() -> Result<bool, String> {
    let args = parse_args()?;
    install_handlers()?;
    let stop = Arc::new(AtomicBool::new(false));
    let names = ["alpha", "beta"];
    let beats = [Heartbeat::new(), Heartbeat::new()];
    let mut loops = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let beat = beats[i].clone();
        let limit = if i == 1 { args.stall_after } else { None };
        let handle = spawn_periodic(
            RtSettings::unprivileged(*name),
            args.period,
            stop.clone(),
            move |_tick| {
                if limit.is_none_or(|n| beat.count() < n) {
                    beat.beat();
                }
                ControlFlow::Continue(())
            },
        )
        .map_err(|e| format!("spawning loop {name}: {e}"))?;
        loops.push(handle);
    }

    supervisor::wait_first_beats(&beats, Duration::from_secs(30)).map_err(|e| e.to_string())?;
    supervisor::notify_ready().map_err(|e| e.to_string())?;
    println!("ready: {} loops", names.len());
    let watched = names
        .iter()
        .zip(&beats)
        .map(|(n, b)| (n.to_string(), b.clone()))
        .collect();
    let supervisor_stop = Arc::new(AtomicBool::new(false));
    let sup = supervisor::spawn(watched, supervisor_stop.clone())
        .map_err(|e| format!("spawning the supervisor: {e}"))?;

    while !TERMINATE.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(10));
    }
    supervisor::notify_stopping().map_err(|e| e.to_string())?;
    // The supervisor first, so the loops' ends are not counted as stalls.
    supervisor_stop.store(true, Ordering::Relaxed);
    let report = sup.join().map_err(|_| "the supervisor panicked")?;
    stop.store(true, Ordering::Relaxed);
    for (name, handle) in names.iter().zip(loops) {
        match handle.join() {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => return Err(format!("loop {name}: {e}")),
            Err(_) => return Err(format!("loop {name} panicked")),
        }
    }
    println!("{report}");
    Ok(report.stall.is_none())
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(2),
        Err(e) => {
            eprintln!("teleop-notify-child: {e}");
            ExitCode::FAILURE
        }
    }
}
