//! The two ends of an IPC case: the sender (paced by the runtime's
//! executor, or back to back behind the echo of its last message) and the
//! receiver (which stamps each arrival and, back to back, echoes it).

use std::time::Duration;

use serde::{Deserialize, Serialize};
use teleop_rt::{Clock, MonotonicClock, Periodic, RtSettings, apply};

use super::transport::{Msg, Rx, TransportError, Tx};
use super::{Case, Pacing, Waiting};
use crate::config::IpcConfig;
use crate::jitter::RtOutcome;
use crate::stats::Percentiles;

/// How long a receiver waits for the first message, and then for each
/// next one, before it gives up.
const FIRST_WAIT: Duration = Duration::from_secs(30);
const IDLE_WAIT: Duration = Duration::from_secs(2);
/// A back-to-back sender gives up on an echo after this and sends on.
const ECHO_WAIT: Duration = Duration::from_millis(100);
/// The blocking wait of one call, so the loops can check their deadlines.
const SLICE: Duration = Duration::from_millis(50);

/// What the receiver measured.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RxResult {
    /// One-way latency of the measured messages.
    pub latency: Percentiles,
    /// Messages received (warm-up included).
    pub received: u64,
    /// Sequence numbers skipped (dropped on the way).
    pub gaps: u64,
    /// Its real-time settings.
    pub rt: RtOutcome,
    /// Why it stopped early, if it did.
    pub error: Option<String>,
}

/// What the sender did.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TxResult {
    /// Messages sent (warm-up included).
    pub sent: u64,
    /// Sends that failed.
    pub send_failures: u64,
    /// Back to back: echoes not back within 100 ms.
    pub echo_timeouts: u64,
    /// Paced: periods skipped by the executor.
    pub missed: u64,
    /// Its real-time settings.
    pub rt: RtOutcome,
    /// Why it stopped early, if it did.
    pub error: Option<String>,
}

/// The settings of the receiver: pinned, memory locked; `SCHED_FIFO` only
/// when it sleeps on an event (a busy-polling FIFO thread would be stopped
/// by RT throttling).
pub fn rx_settings(case: &Case, cfg: &IpcConfig) -> RtSettings {
    RtSettings {
        name: "bench-ipc-rx".into(),
        cpu: Some(cfg.rx_cpu),
        priority: (case.waiting == Waiting::Event).then_some(cfg.rx_priority),
        lock_memory: true,
        prefault_stack_bytes: 256 * 1024,
        strict: false,
    }
}

/// The settings of the sender: pinned, memory locked; `SCHED_FIFO` unless
/// it busy-polls for its echo.
pub fn tx_settings(case: &Case, cfg: &IpcConfig) -> RtSettings {
    let sleeps = case.pacing == Pacing::Paced || case.waiting == Waiting::Event;
    RtSettings {
        name: "bench-ipc-tx".into(),
        cpu: Some(cfg.tx_cpu),
        priority: sleeps.then_some(cfg.tx_priority),
        lock_memory: true,
        prefault_stack_bytes: 256 * 1024,
        strict: false,
    }
}

fn rt_of(settings: &RtSettings) -> RtOutcome {
    match apply(settings) {
        Ok(r) => RtOutcome {
            applied: r.all_applied(),
            refusals: r.refusals().map(|x| x.to_string()).collect(),
        },
        Err(e) => RtOutcome {
            applied: false,
            refusals: vec![e.to_string()],
        },
    }
}

/// Receives until the stop message (or silence), on the calling thread
/// after applying [`rx_settings`]; echoes each message on `echo` when
/// given. Measures the messages numbered above `case.warmup`.
pub fn receive<R: Rx, E: Tx>(
    rx: &mut R,
    mut echo: Option<&mut E>,
    case: &Case,
    cfg: &IpcConfig,
) -> RxResult {
    let rt = rt_of(&rx_settings(case, cfg));
    let clock = MonotonicClock::new();
    let n = usize::try_from(case.samples).unwrap_or(usize::MAX);
    let mut lat: Vec<u64> = Vec::with_capacity(n);
    let mut received = 0u64;
    let mut gaps = 0u64;
    let mut last_seq = 0u64;
    let mut last_arrival = clock.now();
    let mut error = None;
    loop {
        match rx.next(case.waiting, SLICE) {
            Ok(Some(m)) => {
                if case.rx_delay_ns > 0 {
                    // Injected fault only (`--inject typed=US`).
                    let until = clock.now() + case.rx_delay_ns;
                    while clock.now() < until {
                        std::hint::spin_loop();
                    }
                }
                let now = clock.now();
                if m.stop {
                    break;
                }
                received += 1;
                if m.seq > last_seq + 1 && last_seq > 0 {
                    gaps += m.seq - last_seq - 1;
                }
                last_seq = last_seq.max(m.seq);
                if m.seq > case.warmup && lat.len() < n {
                    lat.push(now.saturating_sub(m.t_ns));
                }
                last_arrival = now;
                if let Some(e) = echo.as_deref_mut()
                    && let Err(x) = e.send(m)
                {
                    error = Some(x.to_string());
                    break;
                }
            }
            Ok(None) => {
                let limit = if received == 0 { FIRST_WAIT } else { IDLE_WAIT };
                if clock.now().saturating_sub(last_arrival) > limit.as_nanos() as u64 {
                    error = Some(format!(
                        "no message for {} s after {received} received",
                        limit.as_secs()
                    ));
                    break;
                }
            }
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        }
    }
    RxResult {
        latency: Percentiles::of(&mut lat),
        received,
        gaps,
        rt,
        error,
    }
}

fn stop_messages<T: Tx>(tx: &mut T, clock: &MonotonicClock, seq: u64) {
    for i in 0..5 {
        let _ = tx.send(Msg {
            seq: seq + 1 + i,
            t_ns: clock.now(),
            stop: true,
        });
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Sends `warmup + samples` messages on the calling thread after applying
/// [`tx_settings`]: paced on the runtime's [`Periodic`] grid, or back to
/// back behind each echo (read from `echo`); then the stop messages.
pub fn send<T: Tx, E: Rx>(
    tx: &mut T,
    echo: Option<&mut E>,
    case: &Case,
    cfg: &IpcConfig,
) -> TxResult {
    let rt = rt_of(&tx_settings(case, cfg));
    let clock = MonotonicClock::new();
    let total = case.warmup + case.samples;
    let mut r = TxResult {
        rt,
        ..Default::default()
    };
    match case.pacing {
        Pacing::Paced => {
            let mut periodic = match Periodic::new(clock, cfg.period_us * 1000) {
                Ok(p) => p,
                Err(e) => {
                    r.error = Some(e.to_string());
                    return r;
                }
            };
            for seq in 1..=total {
                periodic.wait_next();
                let m = Msg {
                    seq,
                    t_ns: clock.now(),
                    stop: false,
                };
                match tx.send(m) {
                    Ok(()) => r.sent += 1,
                    Err(_) => r.send_failures += 1,
                }
                periodic.finish_cycle();
            }
            r.missed = periodic.stats().missed;
        }
        Pacing::BackToBack => {
            let Some(echo) = echo else {
                r.error = Some("back to back needs an echo".into());
                return r;
            };
            'outer: for seq in 1..=total {
                let m = Msg {
                    seq,
                    t_ns: clock.now(),
                    stop: false,
                };
                match tx.send(m) {
                    Ok(()) => r.sent += 1,
                    Err(_) => {
                        r.send_failures += 1;
                        continue;
                    }
                }
                let sent_at = clock.now();
                loop {
                    match echo.next(case.waiting, SLICE) {
                        Ok(Some(e)) if e.seq == seq => break,
                        Ok(_) => {
                            if clock.now().saturating_sub(sent_at) > ECHO_WAIT.as_nanos() as u64 {
                                r.echo_timeouts += 1;
                                break;
                            }
                        }
                        Err(e) => {
                            r.error = Some(e.to_string());
                            break 'outer;
                        }
                    }
                }
            }
        }
    }
    stop_messages(tx, &clock, total);
    r
}

/// Maps a transport error at set-up to the result of the end that failed.
pub fn failed_rx(e: TransportError) -> RxResult {
    RxResult {
        error: Some(e.to_string()),
        ..Default::default()
    }
}

/// See [`failed_rx`].
pub fn failed_tx(e: TransportError) -> TxResult {
    TxResult {
        error: Some(e.to_string()),
        ..Default::default()
    }
}
