//! The systemd notify protocol end to end: a fake `NOTIFY_SOCKET` (a Unix
//! datagram socket bound in a temp directory, as systemd's
//! `/run/systemd/notify`) and a child process started with
//! `NOTIFY_SOCKET`, `WATCHDOG_USEC` and `WATCHDOG_PID` in its environment,
//! as systemd starts a `Type=notify` service with `WatchdogSec=`.
//!
//! Checked: `READY=1` comes first; `WATCHDOG=1` comes repeatedly while every
//! heartbeat advances; no `WATCHDOG=1` comes after the `STATUS=` that names
//! a stalled loop; `STOPPING=1` comes on SIGTERM; a `WATCHDOG_PID` of
//! another process turns the pings off (`sd-notify` 0.5 checks it, and
//! accepts it unset); no `NOTIFY_SOCKET` is a silent no-op.
//!
//! The child is the real-time crate's test binary `teleop-notify-child`
//! (`rt/src/bin/teleop-notify-child.rs`), which `cargo test` builds
//! with this test and names in `CARGO_BIN_EXE_teleop-notify-child`; its
//! doc comment says why it is a binary. [`ChildSpec`] is the one place to
//! point this at `teleop run` instead.
//!
//! Timing: the watchdog is 400 ms (a check every 200 ms); every wait has a
//! generous deadline and nothing asserts a latency. The windows in which
//! "no more `WATCHDOG=1`" is checked only give the child the chance to
//! misbehave: a slower machine makes them weaker, never flaky.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read};
use std::os::unix::net::UnixDatagram;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// `WATCHDOG_USEC` given to the child: checks and pings every 200 ms.
const WATCHDOG_USEC: u64 = 400_000;
/// Ten check intervals: how long the tests watch for a ping that must not
/// come.
const QUIET_WINDOW: Duration = Duration::from_millis(2_000);
/// The deadline of every wait (start-up, a message, an exit).
const TIMEOUT: Duration = Duration::from_secs(60);
/// `beta`'s beats before it stalls: 1.5 s at 5 ms, several checks.
const STALL_AFTER: u64 = 300;

/// The process under test and what its output says.
///
/// To test `teleop run` instead, build these from
/// `env!("CARGO_BIN_EXE_teleop")` with `run --role all --config …` (and a
/// way to stall one loop), and set the texts its report prints.
struct ChildSpec {
    program: PathBuf,
    args: Vec<String>,
    /// The loop the stalling form stalls.
    stalled_loop: &'static str,
    /// Printed on stdout once `READY=1` was sent.
    ready_line: &'static str,
    /// In the final report of a run without a stall.
    healthy_report: &'static str,
    /// In the final report when the watchdog was off.
    no_watchdog_report: &'static str,
    /// Exit code after SIGTERM when a loop had stalled.
    stalled_exit_code: i32,
}

fn child(stall: bool) -> ChildSpec {
    let mut args = vec!["--period-ms".to_string(), "5".to_string()];
    if stall {
        args.extend(["--stall-after".to_string(), STALL_AFTER.to_string()]);
    }
    ChildSpec {
        program: PathBuf::from(env!("CARGO_BIN_EXE_teleop-notify-child")),
        args,
        stalled_loop: "beta",
        ready_line: "ready: ",
        healthy_report: "no loop stalled",
        no_watchdog_report: "no watchdog",
        stalled_exit_code: 2,
    }
}

/// systemd's side of the protocol: a datagram socket at a temp path.
struct FakeSystemd {
    socket: UnixDatagram,
    path: PathBuf,
    /// Lines received but not yet taken (one datagram may hold several).
    pending: VecDeque<String>,
}

impl FakeSystemd {
    fn bind(test: &str) -> Self {
        let path =
            std::env::temp_dir().join(format!("teleop-notify-{}-{test}.sock", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let socket =
            UnixDatagram::bind(&path).unwrap_or_else(|e| panic!("binding {}: {e}", path.display()));
        Self {
            socket,
            path,
            pending: VecDeque::new(),
        }
    }

    /// The next line, or `None` once `deadline` has passed.
    fn recv_line(&mut self, deadline: Instant) -> Option<String> {
        let mut buf = [0u8; 4096];
        while self.pending.is_empty() {
            let left = deadline.checked_duration_since(Instant::now())?;
            self.socket
                .set_read_timeout(Some(left.max(Duration::from_millis(1))))
                .expect("set_read_timeout");
            match self.socket.recv(&mut buf) {
                Ok(n) => {
                    let text = String::from_utf8_lossy(&buf[..n]);
                    self.pending
                        .extend(text.lines().filter(|l| !l.is_empty()).map(String::from));
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(e) => panic!("recv on the fake NOTIFY_SOCKET: {e}"),
            }
        }
        self.pending.pop_front()
    }

    /// Every line up to and including the first that satisfies `until`;
    /// panics after [`TIMEOUT`] with what came.
    fn collect_until(&mut self, what: &str, mut until: impl FnMut(&str) -> bool) -> Vec<String> {
        let deadline = Instant::now() + TIMEOUT;
        let mut got = Vec::new();
        loop {
            match self.recv_line(deadline) {
                Some(line) => {
                    let done = until(&line);
                    got.push(line);
                    if done {
                        return got;
                    }
                }
                None => panic!("no {what} within {TIMEOUT:?}; received {got:?}"),
            }
        }
    }

    /// Every line received within `window`.
    fn collect_for(&mut self, window: Duration) -> Vec<String> {
        let deadline = Instant::now() + window;
        std::iter::from_fn(|| self.recv_line(deadline)).collect()
    }
}

impl Drop for FakeSystemd {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The `WATCHDOG_PID` the child gets.
enum WatchdogPid {
    /// Its own PID, as systemd sets it (a shell exports `$$` and execs).
    Own,
    /// Another process's.
    Other(u32),
}

/// The notify environment of the child.
enum NotifyEnv<'a> {
    /// `NOTIFY_SOCKET` at this path, `WATCHDOG_USEC`, `WATCHDOG_PID`.
    Watchdog(&'a Path, WatchdogPid),
    /// `WATCHDOG_USEC` only (systemd would never do this; the child must
    /// not mind).
    NoSocket,
}

/// A running child; killed on drop if still running.
struct Running {
    child: Child,
    stdout: mpsc::Receiver<String>,
    seen_stdout: Vec<String>,
    stderr: Option<JoinHandle<String>>,
}

impl Running {
    fn start(spec: &ChildSpec, env: NotifyEnv<'_>) -> Self {
        let mut cmd = match env {
            NotifyEnv::Watchdog(_, WatchdogPid::Own) => {
                let mut c = Command::new("/bin/sh");
                c.arg("-c")
                    .arg(r#"WATCHDOG_PID=$$; export WATCHDOG_PID; exec "$0" "$@""#)
                    .arg(&spec.program);
                c
            }
            _ => Command::new(&spec.program),
        };
        cmd.args(&spec.args)
            .env_remove("NOTIFY_SOCKET")
            .env_remove("WATCHDOG_PID")
            .env("WATCHDOG_USEC", WATCHDOG_USEC.to_string())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if let NotifyEnv::Watchdog(socket, pid) = &env {
            cmd.env("NOTIFY_SOCKET", socket);
            if let WatchdogPid::Other(pid) = pid {
                cmd.env("WATCHDOG_PID", pid.to_string());
            }
        }
        let mut child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("starting {}: {e}", spec.program.display()));
        let (tx, stdout) = mpsc::channel();
        let out = child.stdout.take().expect("piped stdout");
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut err = child.stderr.take().expect("piped stderr");
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err.read_to_string(&mut s);
            s
        });
        Self {
            child,
            stdout,
            seen_stdout: Vec::new(),
            stderr: Some(stderr),
        }
    }

    /// Waits for a stdout line containing `text`.
    fn wait_stdout(&mut self, text: &str) {
        let deadline = Instant::now() + TIMEOUT;
        while !self.seen_stdout.iter().any(|l| l.contains(text)) {
            let left = deadline
                .checked_duration_since(Instant::now())
                .unwrap_or_else(|| panic!("no '{text}' on stdout: {:?}", self.seen_stdout));
            match self.stdout.recv_timeout(left) {
                Ok(line) => self.seen_stdout.push(line),
                Err(_) => panic!("no '{text}' on stdout: {:?}", self.seen_stdout),
            }
        }
    }

    /// Sends SIGTERM, as `systemctl stop` does with `KillSignal=SIGTERM`.
    fn terminate(&self) {
        let pid = libc::pid_t::try_from(self.child.id()).expect("pid fits pid_t");
        // SAFETY: kill(2) with a valid signal number; `pid` is our child,
        // not yet reaped, so it cannot have been reused.
        let r = unsafe { libc::kill(pid, libc::SIGTERM) };
        assert_eq!(r, 0, "kill(SIGTERM): {}", std::io::Error::last_os_error());
    }

    /// Waits for the exit; returns the status, all of stdout and stderr.
    fn finish(mut self) -> (ExitStatus, String, String) {
        let deadline = Instant::now() + TIMEOUT;
        let status = loop {
            if let Some(s) = self.child.try_wait().expect("try_wait") {
                break s;
            }
            assert!(
                Instant::now() < deadline,
                "the child did not exit within {TIMEOUT:?}"
            );
            std::thread::sleep(Duration::from_millis(10));
        };
        self.seen_stdout.extend(self.stdout.try_iter());
        // The reader thread ends at EOF; take what it still has.
        while let Ok(line) = self.stdout.recv_timeout(Duration::from_secs(5)) {
            self.seen_stdout.push(line);
        }
        let stderr = self
            .stderr
            .take()
            .map(|h| h.join().unwrap_or_default())
            .unwrap_or_default();
        (status, self.seen_stdout.join("\n"), stderr)
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn count(lines: &[String], what: &str) -> usize {
    lines.iter().filter(|l| *l == what).count()
}

#[test]
fn ready_then_watchdog_pings_while_every_loop_beats_then_stopping() {
    let spec = child(false);
    let mut systemd = FakeSystemd::bind("healthy");
    let child = Running::start(&spec, NotifyEnv::Watchdog(&systemd.path, WatchdogPid::Own));

    let first = systemd.collect_until("READY=1", |_| true);
    assert_eq!(first, ["READY=1"], "READY=1 must come first");
    let pings = 5;
    let mut seen = 0;
    let running = systemd.collect_until("5 WATCHDOG=1", |l| {
        seen += usize::from(l == "WATCHDOG=1");
        seen >= pings
    });
    assert_eq!(
        count(&running, "WATCHDOG=1"),
        running.len(),
        "only pings while the loops run: {running:?}"
    );

    child.terminate();
    let stopping = systemd.collect_until("STOPPING=1", |l| l == "STOPPING=1");
    let others: Vec<_> = stopping
        .iter()
        .filter(|l| *l != "WATCHDOG=1" && *l != "STOPPING=1")
        .collect();
    assert!(others.is_empty(), "unexpected notifications: {others:?}");
    let (status, stdout, stderr) = child.finish();
    assert!(
        status.success(),
        "{status}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    assert!(stdout.contains(spec.healthy_report), "{stdout}");
    assert!(!stdout.contains(spec.no_watchdog_report), "{stdout}");
}

#[test]
fn watchdog_pings_stop_once_a_loop_stalls() {
    let spec = child(true);
    let mut systemd = FakeSystemd::bind("stall");
    let child = Running::start(&spec, NotifyEnv::Watchdog(&systemd.path, WatchdogPid::Own));

    assert_eq!(systemd.collect_until("READY=1", |_| true), ["READY=1"]);
    let stalled = format!("'{}'", spec.stalled_loop);
    let before = systemd.collect_until("a STATUS= naming the stalled loop", |l| {
        l.starts_with("STATUS=") && l.contains(&stalled)
    });
    assert!(
        count(&before, "WATCHDOG=1") >= 1,
        "pings while {stalled} still beat ({STALL_AFTER} beats): {before:?}"
    );
    assert_eq!(
        count(&before, "WATCHDOG=1"),
        before.len() - 1,
        "only pings before the STATUS=: {before:?}"
    );

    let after = systemd.collect_for(QUIET_WINDOW);
    assert_eq!(
        count(&after, "WATCHDOG=1"),
        0,
        "pings after the stall: {after:?}"
    );
    child.terminate();
    let stopping = systemd.collect_until("STOPPING=1", |l| l == "STOPPING=1");
    assert_eq!(
        stopping,
        ["STOPPING=1"],
        "nothing but STOPPING=1 after the stall and SIGTERM"
    );

    let (status, stdout, stderr) = child.finish();
    assert_eq!(
        status.code(),
        Some(spec.stalled_exit_code),
        "{status} (signal {:?})\nstdout:\n{stdout}\nstderr:\n{stderr}",
        status.signal()
    );
    assert!(
        stdout.contains(&format!("STALLED: loop {stalled}")),
        "{stdout}"
    );
}

#[test]
fn a_watchdog_pid_of_another_process_turns_the_pings_off() {
    let spec = child(false);
    let mut systemd = FakeSystemd::bind("otherpid");
    let child = Running::start(
        &spec,
        NotifyEnv::Watchdog(&systemd.path, WatchdogPid::Other(1)),
    );

    assert_eq!(systemd.collect_until("READY=1", |_| true), ["READY=1"]);
    let quiet = systemd.collect_for(QUIET_WINDOW);
    child.terminate();
    let mut rest = systemd.collect_until("STOPPING=1", |l| l == "STOPPING=1");
    rest.splice(0..0, quiet);
    assert_eq!(rest, ["STOPPING=1"], "no pings for another PID's watchdog");
    let (status, stdout, stderr) = child.finish();
    assert!(
        status.success(),
        "{status}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    assert!(stdout.contains(spec.no_watchdog_report), "{stdout}");
}

#[test]
fn without_notify_socket_notifications_are_silent_no_ops() {
    let spec = child(false);
    let mut child = Running::start(&spec, NotifyEnv::NoSocket);
    child.wait_stdout(spec.ready_line);
    // Let the supervisor run a few checks (their pings go nowhere).
    std::thread::sleep(Duration::from_millis(3 * WATCHDOG_USEC / 2 / 1000));
    child.terminate();
    let (status, stdout, stderr) = child.finish();
    assert!(
        status.success(),
        "{status}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    assert!(!stdout.contains("failed"), "{stdout}");
    assert!(stdout.contains(spec.healthy_report), "{stdout}");
}

#[test]
fn a_notify_socket_nobody_listens_at_is_an_error_naming_it() {
    let spec = child(false);
    let missing =
        std::env::temp_dir().join(format!("teleop-notify-{}-nobody.sock", std::process::id()));
    let _ = std::fs::remove_file(&missing);
    let child = Running::start(&spec, NotifyEnv::Watchdog(&missing, WatchdogPid::Own));
    let (status, stdout, stderr) = child.finish();
    assert_eq!(
        status.code(),
        Some(1),
        "{status}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    assert!(
        stderr.contains("sd_notify READY=1 failed: nothing listens at $NOTIFY_SOCKET"),
        "{stderr}"
    );
}
