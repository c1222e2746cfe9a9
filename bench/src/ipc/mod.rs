//! Part 2: one-way latency of the runtime's typed iceoryx2 topics against
//! raw iceoryx2 (same payload size), crossbeam-channel between threads and
//! UDP loopback between processes, each paced at 1 kHz and back to back,
//! with the receiver busy-polling or sleeping on an event.
//!
//! Cross-process cases run the receiver and the sender as two children of
//! the bench (the receiver first: it reports `ready`), pinned to two CPUs;
//! crossbeam runs both ends as two pinned threads of one child. The
//! latency is the receiver's `CLOCK_MONOTONIC` at arrival minus the
//! sender's, carried in the payload. The Zenoh link's row points to its
//! own measurement (`runtime/examples/zenoh_hop.rs`): the bench is built
//! without the `zenoh` feature.

mod ends;
mod transport;

use std::time::Duration;

use serde::{Deserialize, Serialize};
use teleop_topics::open_node;

pub use ends::{RxResult, TxResult};
pub use transport::{Msg, PAYLOAD_BYTES, Rx, Tx};

use crate::child::{self, ChildError, Running};
use crate::config::{BenchConfig, IpcConfig};
use crate::inject::Inject;
use ends::{failed_rx, failed_tx};
use transport::{
    CHANNEL_CAPACITY, ChannelRx, ChannelTx, RawRx, RawTx, TopicEchoRx, TopicEchoTx, TopicRx,
    TopicTx, TransportError, Udp,
};

/// What carries the messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Transport {
    /// The runtime's typed topics (`teleop_topics`), `haptic/state`.
    Topic,
    /// iceoryx2 publish-subscribe used directly, same payload size and
    /// settings.
    RawIceoryx2,
    /// crossbeam-channel between two threads of one process.
    Crossbeam,
    /// A UDP socket on the loopback between two processes.
    Udp,
    /// The Zenoh link between hosts (measured by `runtime/examples/zenoh_hop.rs`).
    Zenoh,
}

impl Transport {
    /// The name in tables.
    pub fn label(self) -> &'static str {
        match self {
            Self::Topic => "typed topic",
            Self::RawIceoryx2 => "raw iceoryx2",
            Self::Crossbeam => "crossbeam (threads)",
            Self::Udp => "UDP loopback",
            Self::Zenoh => "Zenoh link",
        }
    }
}

/// How a receiver learns that a message is there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Waiting {
    /// It spins on a non-blocking receive.
    BusyPoll,
    /// It sleeps in the kernel until woken (iceoryx2 event, futex,
    /// blocking socket).
    Event,
}

/// When the sender sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Pacing {
    /// Every period of the runtime's executor.
    Paced,
    /// As soon as the echo of the last message is back.
    BackToBack,
}

/// One measured combination.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Case {
    /// Transport.
    pub transport: Transport,
    /// Receiver's waiting.
    pub waiting: Waiting,
    /// Sender's pacing.
    pub pacing: Pacing,
    /// Measured messages.
    pub samples: u64,
    /// Unmeasured messages first.
    pub warmup: u64,
    /// 0: the combination's one run. 1 or 2: one of the two halves of the
    /// typed-topic and raw-iceoryx2 runs, measured in the order typed 1,
    /// raw 1, raw 2, typed 2 (ABBA), so a load that drifts over the part
    /// weighs on both alike and their comparison is fair.
    #[serde(default)]
    pub block: u32,
    /// Injected fault (`--inject typed=US`): the receiver busy-waits this
    /// long after each message before it reads the arrival clock \[ns\].
    #[serde(default)]
    pub rx_delay_ns: u64,
}

/// The transports measured in ABBA halves against each other.
pub const PAIRED: [Transport; 2] = [Transport::Topic, Transport::RawIceoryx2];

/// One case's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// What was measured.
    pub case: Case,
    /// The receiver's side.
    pub rx: RxResult,
    /// The sender's side.
    pub tx: TxResult,
    /// Why it has no result.
    pub error: Option<String>,
    /// Paced runs measured again because the sender missed periods
    /// ([`DISTURBED_RETRIES`]): the misses of each discarded attempt.
    #[serde(default)]
    pub discarded_misses: Vec<u64>,
}

/// A paced run whose sender missed periods was measured while the host
/// took the sender's CPU away, not the transport's latency: a quick CI
/// run on 2026-12-22 had one typed-topic half (sender missed 2 periods)
/// at a 159 µs median against its other half's 71 µs and raw iceoryx2's
/// 48-59 µs, right after the test build wrote its 10 GB, and failed the
/// typed-vs-raw check; three quiet reruns measured 0.96-1.01. Such a run
/// is measured again, up to this many times, and the report lists the
/// discarded attempts. A transport that is itself slow (`--inject
/// typed=US`) misses no sender period and still fails the check.
pub const DISTURBED_RETRIES: usize = 2;

/// The whole part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IpcReport {
    /// Payload size of every transport \[bytes\].
    pub payload_bytes: usize,
    /// Every case, in run order.
    pub cases: Vec<CaseResult>,
}

impl IpcReport {
    /// The runs of one combination (two ABBA halves for [`PAIRED`], else
    /// one), in run order.
    pub fn runs(&self, t: Transport, w: Waiting, p: Pacing) -> impl Iterator<Item = &CaseResult> {
        self.cases
            .iter()
            .filter(move |c| c.case.transport == t && c.case.waiting == w && c.case.pacing == p)
    }

    /// The combination's median latency \[ns\]: the mean of its runs'
    /// medians. `None` if it was not measured or a run has no samples.
    pub fn p50(&self, t: Transport, w: Waiting, p: Pacing) -> Option<f64> {
        let mut n = 0u32;
        let mut sum = 0.0;
        for c in self.runs(t, w, p) {
            if c.rx.latency.count == 0 {
                return None;
            }
            n += 1;
            sum += c.rx.latency.p50 as f64;
        }
        (n > 0).then(|| sum / f64::from(n))
    }
}

/// iceoryx2 warns on every node that it found no config file (the defaults
/// are what the runtime uses): errors only, unless `IOX2_LOG_LEVEL` says
/// otherwise.
fn quiet_iceoryx2() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}

fn namespace(tag: &str) -> String {
    format!("teleop-bench-{}-{tag}", std::process::id())
}

/// The receiver child: opens its end, prints `ready PORT` (0 if no port),
/// receives, prints its [`RxResult`].
pub fn child_rx(case: &Case, cfg: &IpcConfig, ns: &str) -> RxResult {
    quiet_iceoryx2();
    let b2b = case.pacing == Pacing::BackToBack;
    let ready = |port: u16| {
        println!("ready {port}");
    };
    let run = || -> Result<RxResult, TransportError> {
        match case.transport {
            Transport::Topic | Transport::RawIceoryx2 => {
                let node =
                    open_node(ns, "rx").map_err(|_| TransportError::Open("iceoryx2 node"))?;
                if case.transport == Transport::Topic {
                    let mut rx = TopicRx::open(&node, case.waiting)?;
                    let mut echo = if b2b {
                        Some(TopicEchoTx::open(&node, case.waiting)?)
                    } else {
                        None
                    };
                    ready(0);
                    Ok(ends::receive(&mut rx, echo.as_mut(), case, cfg))
                } else {
                    let mut rx = RawRx::open(&node, "forward", case.waiting)?;
                    let mut echo = if b2b {
                        Some(RawTx::open(&node, "echo", case.waiting)?)
                    } else {
                        None
                    };
                    ready(0);
                    Ok(ends::receive(&mut rx, echo.as_mut(), case, cfg))
                }
            }
            Transport::Udp => {
                let mut rx = Udp::bind(case.waiting)?;
                let mut echo = if b2b { Some(rx.try_clone()?) } else { None };
                ready(rx.port()?);
                Ok(ends::receive(&mut rx, echo.as_mut(), case, cfg))
            }
            Transport::Crossbeam | Transport::Zenoh => Err(TransportError::Open(
                "a cross-process end of this transport",
            )),
        }
    };
    run().unwrap_or_else(|e| {
        println!("ready 0");
        failed_rx(e)
    })
}

/// The sender child: opens its end (the receiver's UDP port is `port`),
/// sends, prints its [`TxResult`].
pub fn child_tx(case: &Case, cfg: &IpcConfig, ns: &str, port: u16) -> TxResult {
    quiet_iceoryx2();
    let b2b = case.pacing == Pacing::BackToBack;
    let run = || -> Result<TxResult, TransportError> {
        match case.transport {
            Transport::Topic | Transport::RawIceoryx2 => {
                let node =
                    open_node(ns, "tx").map_err(|_| TransportError::Open("iceoryx2 node"))?;
                if case.transport == Transport::Topic {
                    let mut tx = TopicTx::open(&node, case.waiting)?;
                    let mut echo = if b2b {
                        Some(TopicEchoRx::open(&node, case.waiting)?)
                    } else {
                        None
                    };
                    Ok(ends::send(&mut tx, echo.as_mut(), case, cfg))
                } else {
                    let mut tx = RawTx::open(&node, "forward", case.waiting)?;
                    let mut echo = if b2b {
                        Some(RawRx::open(&node, "echo", case.waiting)?)
                    } else {
                        None
                    };
                    Ok(ends::send(&mut tx, echo.as_mut(), case, cfg))
                }
            }
            Transport::Udp => {
                let mut tx = Udp::bind(case.waiting)?;
                tx.connect_to(port);
                let mut echo = if b2b { Some(tx.try_clone()?) } else { None };
                Ok(ends::send(&mut tx, echo.as_mut(), case, cfg))
            }
            Transport::Crossbeam | Transport::Zenoh => Err(TransportError::Open(
                "a cross-process end of this transport",
            )),
        }
    };
    run().unwrap_or_else(failed_tx)
}

/// The crossbeam child: both ends as two pinned threads of this process.
pub fn child_threads(case: &Case, cfg: &IpcConfig) -> (RxResult, TxResult) {
    let (fs, fr) = crossbeam_channel::bounded(CHANNEL_CAPACITY);
    let (es, er) = crossbeam_channel::bounded(CHANNEL_CAPACITY);
    let b2b = case.pacing == Pacing::BackToBack;
    let (c1, k1) = (*case, cfg.clone());
    let rx = std::thread::Builder::new()
        .name("bench-ipc-rx".into())
        .stack_size(4 << 20)
        .spawn(move || {
            let mut rx = ChannelRx(fr);
            let mut echo = b2b.then(|| ChannelTx(es));
            ends::receive(&mut rx, echo.as_mut(), &c1, &k1)
        });
    let (c2, k2) = (*case, cfg.clone());
    let tx = std::thread::Builder::new()
        .name("bench-ipc-tx".into())
        .stack_size(4 << 20)
        .spawn(move || {
            // The receiver thread first reaches its wait.
            std::thread::sleep(Duration::from_millis(100));
            let mut tx = ChannelTx(fs);
            let mut echo = b2b.then(|| ChannelRx(er));
            ends::send(&mut tx, echo.as_mut(), &c2, &k2)
        });
    let join_rx = |h: std::io::Result<std::thread::JoinHandle<RxResult>>| match h {
        Ok(h) => h
            .join()
            .unwrap_or_else(|_| failed_rx(TransportError::Receive("panicked thread"))),
        Err(e) => failed_rx(TransportError::Socket(e.kind())),
    };
    let join_tx = |h: std::io::Result<std::thread::JoinHandle<TxResult>>| match h {
        Ok(h) => h
            .join()
            .unwrap_or_else(|_| failed_tx(TransportError::Send("panicked thread"))),
        Err(e) => failed_tx(TransportError::Socket(e.kind())),
    };
    let t = join_tx(tx);
    (join_rx(rx), t)
}

fn run_case(case: &Case, cfg: &BenchConfig, tag: &str) -> Result<(RxResult, TxResult), ChildError> {
    let ipc_json = serde_json::to_string(&cfg.ipc).map_err(|_| ChildError::Output)?;
    let case_json = serde_json::to_string(case).map_err(|_| ChildError::Output)?;
    // Every message could wait its full echo timeout, plus start-up.
    let budget = Duration::from_micros(cfg.ipc.period_us * (case.samples + case.warmup))
        + Duration::from_millis(case.samples / 10)
        + Duration::from_secs(60);
    if case.transport == Transport::Crossbeam {
        let mut cmd = child::self_command("__ipc-threads")?;
        cmd.args([&case_json, &ipc_json]);
        return child::run_json(&mut cmd, budget);
    }
    let ns = namespace(tag);
    let mut rx_cmd = child::self_command("__ipc-rx")?;
    rx_cmd.args([&case_json, &ipc_json, &ns]);
    let (mut rx, port) = Running::start_ready(&mut rx_cmd, Duration::from_secs(30))?;
    let mut tx_cmd = child::self_command("__ipc-tx")?;
    tx_cmd.args([&case_json, &ipc_json, &ns, &port]);
    let tx: TxResult = child::run_json(&mut tx_cmd, budget)?;
    let rx: RxResult = rx.finish(Duration::from_secs(60))?;
    Ok((rx, tx))
}

/// The cases of a run, in order.
pub fn cases(cfg: &IpcConfig, quick: bool) -> Vec<Case> {
    let n = cfg.samples.pick(quick);
    let mut v = Vec::new();
    for pacing in [Pacing::Paced, Pacing::BackToBack] {
        for waiting in [Waiting::BusyPoll, Waiting::Event] {
            let samples = match pacing {
                Pacing::Paced => n.paced,
                Pacing::BackToBack => n.back_to_back,
            };
            let case = |transport, block, samples| Case {
                transport,
                waiting,
                pacing,
                samples,
                warmup: cfg.warmup,
                block,
                rx_delay_ns: 0,
            };
            let half = samples.div_ceil(2);
            let [typed, raw] = PAIRED;
            for (t, block) in [(typed, 1), (raw, 1), (raw, 2), (typed, 2)] {
                v.push(case(t, block, half));
            }
            for t in [Transport::Crossbeam, Transport::Udp, Transport::Zenoh] {
                v.push(case(t, 0, samples));
            }
        }
    }
    v
}

/// Runs the part; `inject.typed_us` slows the typed topic's receiver.
pub fn run(cfg: &BenchConfig, quick: bool, inject: Inject) -> IpcReport {
    let mut out = Vec::new();
    let mut all = cases(&cfg.ipc, quick);
    for c in all.iter_mut().filter(|c| c.transport == Transport::Topic) {
        c.rx_delay_ns = inject.typed_us * 1000;
    }
    // The part's first child starts cold (page cache, iceoryx2's shared
    // memory, an idle CPU's clock): the first ABBA half measured 70 µs
    // against its second half's 37 µs. One short run first, not measured.
    if let Some(first) = all.first() {
        let warm = Case {
            samples: cfg.ipc.warmup,
            ..*first
        };
        let _ = run_case(&warm, cfg, "warm");
    }
    for (i, case) in all.into_iter().enumerate() {
        if case.transport == Transport::Zenoh {
            out.push(CaseResult {
                case,
                rx: RxResult::default(),
                tx: TxResult::default(),
                error: Some(
                    "measured apart: cargo run --release -p teleop-runtime --features zenoh --example zenoh_hop"
                        .into(),
                ),
                discarded_misses: Vec::new(),
            });
            continue;
        }
        eprintln!(
            "ipc: {} {:?} {:?} x {}",
            case.transport.label(),
            case.pacing,
            case.waiting,
            case.samples
        );
        let mut discarded_misses = Vec::new();
        let (rx, tx, error) = loop {
            let attempt = match run_case(&case, cfg, &i.to_string()) {
                Ok((rx, tx)) => {
                    let e = rx.error.clone().or(tx.error.clone());
                    (rx, tx, e)
                }
                Err(e) => (
                    RxResult::default(),
                    TxResult::default(),
                    Some(e.to_string()),
                ),
            };
            let disturbed = case.pacing == Pacing::Paced && attempt.1.missed > 0;
            if !disturbed || discarded_misses.len() == DISTURBED_RETRIES {
                break attempt;
            }
            eprintln!(
                "ipc: the sender missed {} periods: measured again",
                attempt.1.missed
            );
            discarded_misses.push(attempt.1.missed);
        };
        out.push(CaseResult {
            case,
            rx,
            tx,
            error,
            discarded_misses,
        });
    }
    IpcReport {
        payload_bytes: PAYLOAD_BYTES,
        cases: out,
    }
}
