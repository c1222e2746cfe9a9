//! The systemd watchdog supervisor: every real-time loop owns a
//! [`Heartbeat`] that it beats once per cycle, and a plain (non-real-time)
//! supervisor thread checks that every heartbeat advanced since its last
//! check.
//!
//! With the systemd watchdog enabled (`WatchdogSec=`, seen as
//! `WATCHDOG_USEC`), the supervisor checks every `WATCHDOG_USEC / 2` and
//! sends `WATCHDOG=1` only when *every* loop advanced. When one loop has
//! stalled it sends nothing more (systemd then kills and restarts the
//! service), sends a `STATUS=` naming the stalled loop, and records it in
//! its [`SupervisorReport`]. A stall is final: pings never resume, even if
//! the loop moves again, because a loop that missed a whole check interval
//! has already broken its real-time contract. Without a watchdog it still
//! checks (every [`DEFAULT_INTERVAL`]) and records stalls.
//!
//! Every loop must therefore beat at least once per check interval (with
//! `WatchdogSec=2s`, once a second): a slower loop would look stalled.
//!
//! [`notify_ready`] (`READY=1`, sent by `teleop run` once
//! [`wait_first_beats`] saw every loop's first cycle) and
//! [`notify_stopping`] wrap `sd_notify`. Without `NOTIFY_SOCKET` every
//! notification is a silent no-op, not an error. (`sd-notify` 0.5 takes
//! `NOTIFY_SOCKET` as a filesystem path; an abstract `@name` socket is not
//! supported, which is fine for systemd's `/run/systemd/notify`.)

use std::fmt;
use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::clock::{Clock, MonotonicClock};

/// The check interval when systemd's watchdog is off.
pub const DEFAULT_INTERVAL: Duration = Duration::from_millis(500);

/// The shortest check interval, whatever `WATCHDOG_USEC` says.
pub const MIN_INTERVAL: Duration = Duration::from_millis(1);

/// The longest the supervisor sleeps before looking at its stop flag.
const STOP_POLL_NS: u64 = 100_000_000;

/// The counter on its own cache line, so two loops' beats never share one.
#[derive(Debug, Default)]
#[repr(align(64))]
struct Beats(AtomicU64);

/// A loop's heartbeat: a counter the loop increments once per cycle and the
/// supervisor reads. Clones share the counter (an `Arc<AtomicU64>`).
#[derive(Debug, Clone, Default)]
pub struct Heartbeat(Arc<Beats>);

impl Heartbeat {
    /// A heartbeat that has not beaten yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts one cycle. A relaxed atomic add: no allocation, no lock, no
    /// system call, so it may be called from a real-time loop body.
    #[inline]
    pub fn beat(&self) {
        self.0.0.fetch_add(1, Ordering::Relaxed);
    }

    /// The number of beats so far.
    #[inline]
    pub fn count(&self) -> u64 {
        self.0.0.load(Ordering::Relaxed)
    }
}

/// A notification kind, without its payload (for errors and reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Notice {
    /// `READY=1`.
    Ready,
    /// `STOPPING=1`.
    Stopping,
    /// `WATCHDOG=1`.
    Watchdog,
    /// `STATUS=…`.
    Status,
}

impl fmt::Display for Notice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Notice::Ready => "READY=1",
            Notice::Stopping => "STOPPING=1",
            Notice::Watchdog => "WATCHDOG=1",
            Notice::Status => "STATUS",
        })
    }
}

/// A notification to the service manager.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message<'a> {
    /// Start-up is finished: `READY=1`.
    Ready,
    /// The service is stopping: `STOPPING=1`.
    Stopping,
    /// The keep-alive ping: `WATCHDOG=1`.
    Watchdog,
    /// A free-form status line: `STATUS=…`.
    Status(&'a str),
}

impl Message<'_> {
    /// The kind of this message.
    pub fn notice(&self) -> Notice {
        match self {
            Message::Ready => Notice::Ready,
            Message::Stopping => Notice::Stopping,
            Message::Watchdog => Notice::Watchdog,
            Message::Status(_) => Notice::Status,
        }
    }
}

/// Sending a notification to `$NOTIFY_SOCKET` failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotifyError {
    /// Nothing listens at `$NOTIFY_SOCKET` (no such socket, or refused).
    NoListener {
        /// What was being sent.
        notice: Notice,
    },
    /// The socket exists but this process may not write to it.
    Denied {
        /// What was being sent.
        notice: Notice,
    },
    /// Any other failure of the socket call.
    Failed {
        /// What was being sent.
        notice: Notice,
        /// The I/O error's kind.
        kind: io::ErrorKind,
    },
}

impl NotifyError {
    /// Classifies an I/O error from sending `notice`.
    pub fn from_io(notice: Notice, error: &io::Error) -> Self {
        match error.kind() {
            io::ErrorKind::NotFound | io::ErrorKind::ConnectionRefused => {
                NotifyError::NoListener { notice }
            }
            io::ErrorKind::PermissionDenied => NotifyError::Denied { notice },
            kind => NotifyError::Failed { notice, kind },
        }
    }

    /// What was being sent.
    pub fn notice(&self) -> Notice {
        match *self {
            NotifyError::NoListener { notice }
            | NotifyError::Denied { notice }
            | NotifyError::Failed { notice, .. } => notice,
        }
    }
}

impl fmt::Display for NotifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            NotifyError::NoListener { notice } => write!(
                f,
                "sd_notify {notice} failed: nothing listens at $NOTIFY_SOCKET"
            ),
            NotifyError::Denied { notice } => write!(
                f,
                "sd_notify {notice} failed: permission denied on $NOTIFY_SOCKET"
            ),
            NotifyError::Failed { notice, kind } => {
                write!(f, "sd_notify {notice} to $NOTIFY_SOCKET failed: {kind}")
            }
        }
    }
}

impl std::error::Error for NotifyError {}

/// Where notifications go: systemd in production, a recorder in tests.
pub trait Notifier {
    /// Sends one notification.
    fn send(&mut self, message: Message<'_>) -> Result<(), NotifyError>;
}

/// The real notifier: `sd_notify` to `$NOTIFY_SOCKET`, a silent no-op when
/// that variable is unset. Each call opens a socket and allocates: never
/// call it from a real-time loop.
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemdNotifier;

impl Notifier for SystemdNotifier {
    fn send(&mut self, message: Message<'_>) -> Result<(), NotifyError> {
        use sd_notify::NotifyState;
        let state = match message {
            Message::Ready => NotifyState::Ready,
            Message::Stopping => NotifyState::Stopping,
            Message::Watchdog => NotifyState::Watchdog,
            Message::Status(text) => NotifyState::Status(text),
        };
        sd_notify::notify(&[state]).map_err(|e| NotifyError::from_io(message.notice(), &e))
    }
}

/// Tells systemd that start-up is finished (`READY=1`); call it once every
/// loop has run its first cycle ([`wait_first_beats`]). A no-op without
/// `NOTIFY_SOCKET`.
pub fn notify_ready() -> Result<(), NotifyError> {
    SystemdNotifier.send(Message::Ready)
}

/// Tells systemd that the service is stopping (`STOPPING=1`). A no-op
/// without `NOTIFY_SOCKET`.
pub fn notify_stopping() -> Result<(), NotifyError> {
    SystemdNotifier.send(Message::Stopping)
}

/// Sends a free-form `STATUS=` line. A no-op without `NOTIFY_SOCKET`.
pub fn notify_status(text: &str) -> Result<(), NotifyError> {
    SystemdNotifier.send(Message::Status(text))
}

/// The watchdog period systemd asks for (`WATCHDOG_USEC`, honoured only if
/// `WATCHDOG_PID` is unset or this process), `None` when off or zero.
pub fn watchdog_from_env() -> Option<Duration> {
    sd_notify::watchdog_enabled().filter(|d| !d.is_zero())
}

/// [`wait_first_beats`] gave up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FirstBeatError {
    /// This loop (index into the slice given) had not run a cycle when the
    /// time ran out.
    Timeout {
        /// Index of the first loop still without a beat.
        index: usize,
        /// The time waited, in milliseconds.
        waited_ms: u64,
    },
}

impl fmt::Display for FirstBeatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FirstBeatError::Timeout { index, waited_ms } => write!(
                f,
                "loop #{index} ran no cycle within {waited_ms} ms of start-up"
            ),
        }
    }
}

impl std::error::Error for FirstBeatError {}

/// Waits until every heartbeat has beaten at least once (every loop ran its
/// first cycle), polling every millisecond, for at most `timeout`.
pub fn wait_first_beats(beats: &[Heartbeat], timeout: Duration) -> Result<(), FirstBeatError> {
    let start = Instant::now();
    loop {
        match beats.iter().position(|b| b.count() == 0) {
            None => return Ok(()),
            Some(index) => {
                let waited = start.elapsed();
                if waited >= timeout {
                    return Err(FirstBeatError::Timeout {
                        index,
                        waited_ms: u64::try_from(waited.as_millis()).unwrap_or(u64::MAX),
                    });
                }
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The first stall the supervisor saw.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stall {
    /// The loop's name.
    pub name: String,
    /// The check (1 = first) at which its heartbeat had not moved.
    pub check: u64,
    /// Where its heartbeat was stuck.
    pub beats: u64,
}

/// One watched loop, as reported.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoopWatch {
    /// The loop's name.
    pub name: String,
    /// Its heartbeat at the last check.
    pub beats: u64,
    /// How many checks found it not advanced.
    pub stalled_checks: u64,
}

/// What the supervisor did over its run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SupervisorReport {
    /// systemd's watchdog period, `None` when the watchdog was off.
    pub watchdog: Option<Duration>,
    /// The check interval.
    pub interval: Duration,
    /// Checks done.
    pub checks: u64,
    /// `WATCHDOG=1` pings sent successfully.
    pub pings: u64,
    /// Notifications that failed.
    pub notify_failures: u64,
    /// The last notification failure.
    pub last_notify_error: Option<NotifyError>,
    /// The first stall, if any (pings stopped there).
    pub stall: Option<Stall>,
    /// Every loop, in the order given.
    pub loops: Vec<LoopWatch>,
}

impl fmt::Display for SupervisorReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let secs = |d: Duration| d.as_secs_f64();
        match self.watchdog {
            Some(w) => write!(
                f,
                "supervisor: watchdog {:.3} s, checked every {:.3} s: {} checks, {} WATCHDOG=1 sent",
                secs(w),
                secs(self.interval),
                self.checks,
                self.pings
            )?,
            None => write!(
                f,
                "supervisor: no watchdog (WATCHDOG_USEC unset), checked every {:.3} s: {} checks",
                secs(self.interval),
                self.checks
            )?,
        }
        if let Some(e) = &self.last_notify_error {
            write!(
                f,
                "\n  {} notifications failed, last: {e}",
                self.notify_failures
            )?;
        }
        for l in &self.loops {
            write!(f, "\n  loop '{}': {} beats", l.name, l.beats)?;
            if l.stalled_checks == 0 {
                write!(f, ", never stalled")?;
            } else {
                write!(f, ", not advanced in {} checks", l.stalled_checks)?;
            }
        }
        match &self.stall {
            None => write!(f, "\n  no loop stalled"),
            Some(s) => write!(
                f,
                "\n  STALLED: loop '{}' stuck at {} beats at check {}{}",
                s.name,
                s.beats,
                s.check,
                if self.watchdog.is_some() {
                    ": watchdog pings stopped"
                } else {
                    ""
                }
            ),
        }
    }
}

/// The outcome of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Every loop advanced and no stall was seen before.
    Alive,
    /// This loop (the first one, in the order given) did not advance.
    Stalled {
        /// Index of the loop.
        index: usize,
    },
    /// Every loop advanced this time, but a stall was seen before: pings
    /// stay stopped.
    Latched,
}

#[derive(Debug)]
struct Watched {
    name: String,
    beat: Heartbeat,
    last: u64,
    stalled_checks: u64,
}

/// The supervisor's state and logic, independent of the thread and clock
/// so that tests drive it step by step; [`spawn`] runs it on a thread.
#[derive(Debug)]
pub struct Supervisor {
    loops: Vec<Watched>,
    watchdog: Option<Duration>,
    interval: Duration,
    checks: u64,
    pings: u64,
    notify_failures: u64,
    last_notify_error: Option<NotifyError>,
    stall: Option<Stall>,
}

impl Supervisor {
    /// A supervisor of `loops` (name and heartbeat) for a watchdog period
    /// (`None`: no watchdog). The first check compares with the heartbeats
    /// as they are now, so build it once the loops run
    /// ([`wait_first_beats`]).
    pub fn new(loops: Vec<(String, Heartbeat)>, watchdog: Option<Duration>) -> Self {
        let watchdog = watchdog.filter(|d| !d.is_zero());
        let interval = watchdog.map_or(DEFAULT_INTERVAL, |w| (w / 2).max(MIN_INTERVAL));
        Self {
            loops: loops
                .into_iter()
                .map(|(name, beat)| Watched {
                    last: beat.count(),
                    name,
                    beat,
                    stalled_checks: 0,
                })
                .collect(),
            watchdog,
            interval,
            checks: 0,
            pings: 0,
            notify_failures: 0,
            last_notify_error: None,
            stall: None,
        }
    }

    /// A supervisor for the watchdog systemd asked for
    /// ([`watchdog_from_env`]).
    pub fn from_env(loops: Vec<(String, Heartbeat)>) -> Self {
        Self::new(loops, watchdog_from_env())
    }

    /// The time between checks: half the watchdog period, or
    /// [`DEFAULT_INTERVAL`].
    pub fn interval(&self) -> Duration {
        self.interval
    }

    /// The watchdog period, if the watchdog is on.
    pub fn watchdog(&self) -> Option<Duration> {
        self.watchdog
    }

    fn send(&mut self, notifier: &mut impl Notifier, message: Message<'_>) -> bool {
        match notifier.send(message) {
            Ok(()) => true,
            Err(e) => {
                self.notify_failures += 1;
                self.last_notify_error = Some(e);
                false
            }
        }
    }

    /// One check: reads every heartbeat, pings the watchdog if every loop
    /// advanced and none ever stalled, otherwise records the stall (and
    /// reports the first one with a `STATUS=`).
    pub fn check(&mut self, notifier: &mut impl Notifier) -> Verdict {
        self.checks += 1;
        let mut first_stalled = None;
        for (i, l) in self.loops.iter_mut().enumerate() {
            let now = l.beat.count();
            if now == l.last {
                l.stalled_checks += 1;
                first_stalled.get_or_insert(i);
            }
            l.last = now;
        }
        match first_stalled {
            Some(index) => {
                if self.stall.is_none() {
                    let l = &self.loops[index];
                    let stall = Stall {
                        name: l.name.clone(),
                        check: self.checks,
                        beats: l.last,
                    };
                    let status = if self.watchdog.is_some() {
                        format!(
                            "loop '{}' stalled at {} beats: watchdog pings stopped",
                            stall.name, stall.beats
                        )
                    } else {
                        format!("loop '{}' stalled at {} beats", stall.name, stall.beats)
                    };
                    self.stall = Some(stall);
                    self.send(notifier, Message::Status(&status));
                }
                Verdict::Stalled { index }
            }
            None if self.stall.is_some() => Verdict::Latched,
            None => {
                if self.watchdog.is_some() && self.send(notifier, Message::Watchdog) {
                    self.pings += 1;
                }
                Verdict::Alive
            }
        }
    }

    /// Checks every [`interval`](Self::interval) on `clock` until `stop` is
    /// set (looked at least every 100 ms). A late wake-up re-anchors the
    /// schedule instead of running the missed checks back to back (which
    /// would see loops "stalled" over a too-short span).
    pub fn run<C: Clock, N: Notifier>(
        mut self,
        clock: &C,
        notifier: &mut N,
        stop: &AtomicBool,
    ) -> SupervisorReport {
        let interval = u64::try_from(self.interval.as_nanos()).unwrap_or(u64::MAX);
        let mut next = clock.now().saturating_add(interval);
        while !stop.load(Ordering::Relaxed) {
            let now = clock.now();
            if now < next {
                clock.sleep_until(next.min(now.saturating_add(STOP_POLL_NS)));
                continue;
            }
            self.check(notifier);
            next = next.saturating_add(interval);
            let now = clock.now();
            if next <= now {
                next = now.saturating_add(interval);
            }
        }
        self.report()
    }

    /// What the supervisor has seen so far.
    pub fn report(&self) -> SupervisorReport {
        SupervisorReport {
            watchdog: self.watchdog,
            interval: self.interval,
            checks: self.checks,
            pings: self.pings,
            notify_failures: self.notify_failures,
            last_notify_error: self.last_notify_error,
            stall: self.stall.clone(),
            loops: self
                .loops
                .iter()
                .map(|l| LoopWatch {
                    name: l.name.clone(),
                    beats: l.last,
                    stalled_checks: l.stalled_checks,
                })
                .collect(),
        }
    }
}

/// Starts the supervisor of `loops` on a plain thread named `supervisor`,
/// with the watchdog systemd asked for and the real clock and notifier;
/// it runs until `stop` is set and returns its report.
///
/// Call it once every loop has beaten ([`wait_first_beats`]), right after
/// [`notify_ready`] (systemd arms the watchdog at `READY=1`). Set `stop`
/// before the loops end, or their last checks count as stalls.
pub fn spawn(
    loops: Vec<(String, Heartbeat)>,
    stop: Arc<AtomicBool>,
) -> io::Result<JoinHandle<SupervisorReport>> {
    let supervisor = Supervisor::from_env(loops);
    std::thread::Builder::new()
        .name("supervisor".into())
        .spawn(move || supervisor.run(&MonotonicClock::new(), &mut SystemdNotifier, &stop))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimulatedClock;

    /// Records what would have been sent, as the wire text.
    #[derive(Debug, Default)]
    struct Recorder {
        sent: Vec<String>,
        fail: Option<NotifyError>,
    }

    impl Notifier for Recorder {
        fn send(&mut self, message: Message<'_>) -> Result<(), NotifyError> {
            if let Some(e) = self.fail {
                return Err(e);
            }
            self.sent.push(match message {
                Message::Status(s) => format!("STATUS={s}"),
                m => m.notice().to_string(),
            });
            Ok(())
        }
    }

    fn named(beats: &[Heartbeat]) -> Vec<(String, Heartbeat)> {
        ["alpha", "beta", "gamma"]
            .iter()
            .zip(beats)
            .map(|(n, b)| (n.to_string(), b.clone()))
            .collect()
    }

    #[test]
    fn heartbeat_clones_share_one_counter() {
        let a = Heartbeat::new();
        let b = a.clone();
        assert_eq!(a.count(), 0);
        a.beat();
        b.beat();
        assert_eq!(a.count(), 2);
        assert_eq!(b.count(), 2);
        assert_eq!(Heartbeat::new().count(), 0, "a new heartbeat is its own");
    }

    #[test]
    fn interval_is_half_the_watchdog_or_the_default() {
        let s = Supervisor::new(vec![], Some(Duration::from_secs(2)));
        assert_eq!(s.interval(), Duration::from_secs(1));
        assert_eq!(s.watchdog(), Some(Duration::from_secs(2)));
        let s = Supervisor::new(vec![], None);
        assert_eq!(s.interval(), DEFAULT_INTERVAL);
        let s = Supervisor::new(vec![], Some(Duration::ZERO));
        assert_eq!(s.watchdog(), None, "WATCHDOG_USEC=0 means off");
        let s = Supervisor::new(vec![], Some(Duration::from_micros(1)));
        assert_eq!(s.interval(), MIN_INTERVAL);
    }

    #[test]
    fn pings_only_while_every_loop_advances_and_never_after_a_stall() {
        let beats = [Heartbeat::new(), Heartbeat::new()];
        let mut s = Supervisor::new(named(&beats), Some(Duration::from_secs(2)));
        let mut n = Recorder::default();
        for _ in 0..3 {
            beats[0].beat();
            beats[1].beat();
            assert_eq!(s.check(&mut n), Verdict::Alive);
        }
        assert_eq!(n.sent, ["WATCHDOG=1"; 3]);
        beats[0].beat(); // beta stalls
        assert_eq!(s.check(&mut n), Verdict::Stalled { index: 1 });
        assert_eq!(
            n.sent[3..],
            ["STATUS=loop 'beta' stalled at 3 beats: watchdog pings stopped"]
        );
        // beta moves again: still no ping, no second STATUS.
        for _ in 0..3 {
            beats[0].beat();
            beats[1].beat();
            assert_eq!(s.check(&mut n), Verdict::Latched);
        }
        assert_eq!(s.check(&mut n), Verdict::Stalled { index: 0 });
        assert_eq!(
            n.sent.len(),
            4,
            "nothing sent after the stall: {:?}",
            n.sent
        );
        let r = s.report();
        assert_eq!((r.checks, r.pings), (8, 3));
        assert_eq!(
            r.stall,
            Some(Stall {
                name: "beta".into(),
                check: 4,
                beats: 3
            })
        );
        assert_eq!(r.loops[0].stalled_checks, 1);
        assert_eq!(r.loops[1].stalled_checks, 2);
        assert_eq!(r.loops[1].beats, 6);
        let text = r.to_string();
        assert!(
            text.contains(
                "STALLED: loop 'beta' stuck at 3 beats at check 4: watchdog pings stopped"
            ),
            "{text}"
        );
    }

    #[test]
    fn the_baseline_is_taken_at_construction() {
        let beat = Heartbeat::new();
        beat.beat();
        let mut s = Supervisor::new(
            named(std::slice::from_ref(&beat)),
            Some(Duration::from_secs(2)),
        );
        let mut n = Recorder::default();
        assert_eq!(
            s.check(&mut n),
            Verdict::Stalled { index: 0 },
            "no beat since start"
        );
        assert_eq!(s.report().stall.map(|s| s.beats), Some(1));
    }

    #[test]
    fn without_watchdog_it_records_stalls_but_never_pings() {
        let beats = [Heartbeat::new(), Heartbeat::new()];
        let mut s = Supervisor::new(named(&beats), None);
        let mut n = Recorder::default();
        beats[0].beat();
        beats[1].beat();
        assert_eq!(s.check(&mut n), Verdict::Alive);
        beats[1].beat();
        assert_eq!(s.check(&mut n), Verdict::Stalled { index: 0 });
        assert_eq!(n.sent, ["STATUS=loop 'alpha' stalled at 1 beats"]);
        let r = s.report();
        assert_eq!(r.pings, 0);
        assert!(r.to_string().contains("no watchdog"), "{r}");
        assert!(r.to_string().contains("STALLED: loop 'alpha'"), "{r}");
    }

    #[test]
    fn notify_failures_are_counted_and_checking_goes_on() {
        let beat = Heartbeat::new();
        let mut s = Supervisor::new(
            named(std::slice::from_ref(&beat)),
            Some(Duration::from_secs(1)),
        );
        let err = NotifyError::NoListener {
            notice: Notice::Watchdog,
        };
        let mut n = Recorder {
            fail: Some(err),
            ..Recorder::default()
        };
        for _ in 0..2 {
            beat.beat();
            assert_eq!(s.check(&mut n), Verdict::Alive);
        }
        let r = s.report();
        assert_eq!((r.checks, r.pings, r.notify_failures), (2, 0, 2));
        assert_eq!(r.last_notify_error, Some(err));
        assert!(
            r.to_string().contains("nothing listens at $NOTIFY_SOCKET"),
            "{r}"
        );
    }

    #[test]
    fn io_errors_map_to_notify_errors() {
        let e = |k| io::Error::from(k);
        assert_eq!(
            NotifyError::from_io(Notice::Ready, &e(io::ErrorKind::NotFound)),
            NotifyError::NoListener {
                notice: Notice::Ready
            }
        );
        assert_eq!(
            NotifyError::from_io(Notice::Ready, &e(io::ErrorKind::ConnectionRefused)).notice(),
            Notice::Ready
        );
        assert_eq!(
            NotifyError::from_io(Notice::Stopping, &e(io::ErrorKind::PermissionDenied)),
            NotifyError::Denied {
                notice: Notice::Stopping
            }
        );
        let other = NotifyError::from_io(Notice::Watchdog, &e(io::ErrorKind::WriteZero));
        assert_eq!(
            other,
            NotifyError::Failed {
                notice: Notice::Watchdog,
                kind: io::ErrorKind::WriteZero
            }
        );
        assert!(other.to_string().contains("WATCHDOG=1"), "{other}");
    }

    /// A simulated clock on which the loops beat every `period` while the
    /// supervisor sleeps, until their own end times; it sets `stop` at
    /// `stop_at`.
    struct LoopsClock {
        clock: SimulatedClock,
        period: u64,
        loops: Vec<(Heartbeat, u64)>,
        stop_at: u64,
        stop: Arc<AtomicBool>,
        sleeps: std::cell::Cell<u64>,
    }

    impl Clock for LoopsClock {
        fn now(&self) -> u64 {
            self.clock.now()
        }

        fn sleep_until(&self, deadline: u64) {
            self.sleeps.set(self.sleeps.get() + 1);
            let from = self.clock.now();
            self.clock.sleep_until(deadline);
            let to = self.clock.now();
            // Beats on the grid k·period that fall in (from, to].
            for (beat, until) in &self.loops {
                let end = to.min(*until);
                if end > from {
                    for _ in (from / self.period)..(end / self.period) {
                        beat.beat();
                    }
                }
            }
            if to >= self.stop_at {
                self.stop.store(true, Ordering::Relaxed);
            }
        }
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn run_checks_every_interval_and_stops_pinging_once_a_loop_stalls() {
        let beats = [Heartbeat::new(), Heartbeat::new()];
        let stop = Arc::new(AtomicBool::new(false));
        let clock = LoopsClock {
            clock: SimulatedClock::new(0),
            period: MS,
            // alpha beats all along; beta stops at 3.5 s.
            loops: vec![(beats[0].clone(), u64::MAX), (beats[1].clone(), 3_500 * MS)],
            stop_at: 10_000 * MS,
            stop: stop.clone(),
            sleeps: Default::default(),
        };
        let s = Supervisor::new(named(&beats), Some(Duration::from_secs(2)));
        let mut n = Recorder::default();
        let r = s.run(&clock, &mut n, &stop);
        // Checks at 1 s … 9 s (the stop is seen before the one at 10 s);
        // beta advanced in (2, 3] and (3, 4] but not in (4, 5].
        assert_eq!(r.checks, 9);
        assert_eq!(r.pings, 4);
        let stall = r
            .stall
            .as_ref()
            .map(|s| (s.name.as_str(), s.check, s.beats));
        assert_eq!(stall, Some(("beta", 5, 3_500)));
        assert_eq!(n.sent.len(), 5, "{:?}", n.sent);
        assert!(
            n.sent[..4].iter().all(|m| m == "WATCHDOG=1"),
            "{:?}",
            n.sent
        );
        assert!(
            n.sent[4].starts_with("STATUS=loop 'beta' stalled"),
            "{:?}",
            n.sent
        );
        assert_eq!(r.loops[0].stalled_checks, 0);
        assert_eq!(r.loops[1].stalled_checks, 5);
        // 100 ms slices: the stop flag is looked at at least 10 times a second.
        assert!(clock.sleeps.get() >= 90, "{} sleeps", clock.sleeps.get());
    }

    #[test]
    fn a_late_wake_up_re_anchors_instead_of_bursting() {
        let beat = Heartbeat::new();
        let stop = Arc::new(AtomicBool::new(false));
        let clock = LoopsClock {
            clock: SimulatedClock::new(0),
            period: MS,
            loops: vec![(beat.clone(), u64::MAX)],
            stop_at: 6_050 * MS,
            stop: stop.clone(),
            sleeps: Default::default(),
        };
        // The first sleep (to 100 ms) oversleeps to 3.1 s: the check due at
        // 1 s runs at 3.1 s, and the next ones at 4.1, 5.1, 6.1 s (the stop
        // is seen first), not at 2 s and 3 s back to back.
        clock.clock.inject_oversleep(3_000 * MS);
        let s = Supervisor::new(
            named(std::slice::from_ref(&beat)),
            Some(Duration::from_secs(2)),
        );
        let mut n = Recorder::default();
        let r = s.run(&clock, &mut n, &stop);
        assert_eq!(r.checks, 3);
        assert_eq!(r.pings, 3);
        assert_eq!(r.stall, None);
    }

    #[test]
    fn run_returns_at_once_when_stopped_before_the_first_check() {
        let stop = AtomicBool::new(true);
        let s = Supervisor::new(named(&[Heartbeat::new()]), Some(Duration::from_secs(2)));
        let mut n = Recorder::default();
        let r = s.run(&SimulatedClock::new(0), &mut n, &stop);
        assert_eq!(r.checks, 0);
        assert!(n.sent.is_empty());
    }

    #[test]
    fn wait_first_beats_sees_every_loop_or_names_the_missing_one() {
        let beats = [Heartbeat::new(), Heartbeat::new()];
        beats[0].beat();
        match wait_first_beats(&beats, Duration::ZERO) {
            Err(e @ FirstBeatError::Timeout { index, .. }) => {
                assert_eq!(index, 1);
                assert!(e.to_string().starts_with("loop #1 ran no cycle"), "{e}");
            }
            Ok(()) => panic!("loop #1 has not beaten yet"),
        }
        let late = beats[1].clone();
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            late.beat();
        });
        assert_eq!(wait_first_beats(&beats, Duration::from_secs(60)), Ok(()));
        t.join().expect("the beating thread panicked");
        assert_eq!(wait_first_beats(&[], Duration::ZERO), Ok(()));
    }
}
