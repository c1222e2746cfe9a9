//! The link relay thread of a run: which relays this process needs (by
//! role and `[transport]`), moved every `relay_period_us` on the normal
//! scheduler, with a line on stderr when the peer falls silent or comes
//! back (the operator is told; the loops' watchdogs act on their own).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use teleop_link::wire::Direction;
use teleop_sim::channel::{ChannelParams, LinkStream};
use teleop_topics::{Node, Topic, WireFrame, open_node, streams};

use super::Role;
use crate::config::{RtPart, RunConfig, TransportKind, WmrRunConfig};
use crate::link::{ChannelTransport, Outbound, Relay, RelayStats, Transport};
use teleop_rt::{MonotonicClock, Periodic};

/// What the relays of a process counted.
#[derive(Debug, Clone, Default)]
pub struct LinkSummary {
    /// The transport.
    pub kind: Option<TransportKind>,
    /// Each relay's name (`master_to_slave`, `slave_to_master`, or the
    /// side for Zenoh: `master`, `slave`) and counts.
    pub relays: Vec<(&'static str, RelayStats)>,
    /// Times the peer fell silent for longer than the watchdog's hold time.
    pub silences: u64,
}

impl LinkSummary {
    /// The counts of the relay named `name`.
    pub fn relay(&self, name: &str) -> Option<&RelayStats> {
        self.relays.iter().find(|(n, _)| *n == name).map(|(_, s)| s)
    }
}

trait Pump {
    fn pump(&mut self, now: f64);
    fn name(&self) -> &'static str;
    fn stats(&self) -> RelayStats;
    fn silence(&self, now: f64, start: f64) -> f64;
    fn receives(&self) -> bool;
    fn set_cut(&mut self, from: f64, until: f64);
}

impl<P: Outbound, T: Transport> Pump for Relay<P, T> {
    fn pump(&mut self, now: f64) {
        Relay::pump(self, now);
    }
    fn name(&self) -> &'static str {
        Relay::name(self)
    }
    fn stats(&self) -> RelayStats {
        Relay::stats(self)
    }
    fn silence(&self, now: f64, start: f64) -> f64 {
        Relay::silence(self, now, start)
    }
    fn receives(&self) -> bool {
        Relay::receives(self)
    }
    fn set_cut(&mut self, from: f64, until: f64) {
        Relay::set_cut(self, from, until);
    }
}

fn e<E: core::fmt::Display>(what: &'static str) -> impl Fn(E) -> String {
    move |err| format!("link relay: {what}: {err}")
}

/// Which packets a run's link carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Packets {
    /// The UAV teleoperation's `q(k)` and `y(k)` (`master/to_slave`,
    /// `slave/to_master`).
    Uav,
    /// The WMR's set-points with their shuffled energy (`wmr/to_slave`,
    /// `wmr/to_master`).
    Wmr,
}

/// What the relays of a run need to know: the rt part (namespace, seed,
/// transport), the scenario's channel model per direction, its drill cut,
/// the watchdog's hold time (for the operator's notice) and the packets.
#[derive(Debug, Clone)]
pub struct LinkPlan {
    /// The rt part.
    pub rt: RtPart,
    /// The channel model of `q(k)` packets.
    pub up: ChannelParams,
    /// The channel model of the feedback packets.
    pub down: ChannelParams,
    /// `[link_cut]`: sent packets dropped in `[start, end)` s of the run.
    pub cut: Option<(f64, f64)>,
    /// A peer silent this long is said on stderr \[s\].
    pub hold: f64,
    /// The packets.
    pub packets: Packets,
}

impl LinkPlan {
    /// The link of a UAV run.
    pub fn uav(cfg: &RunConfig) -> Self {
        Self {
            rt: cfg.rt.clone(),
            up: cfg.scenario.link.master_to_slave.clone(),
            down: cfg.scenario.link.slave_to_master.clone(),
            cut: cfg.scenario.link_cut.map(|c| (c.start, c.end)),
            hold: cfg.scenario.watchdog.hold_after,
            packets: Packets::Uav,
        }
    }

    /// The link of a WMR run: the scenario's channel model and watchdog.
    pub fn wmr(cfg: &WmrRunConfig) -> Self {
        Self {
            rt: cfg.rt.clone(),
            up: cfg.scenario.link.master_to_slave.clone(),
            down: cfg.scenario.link.slave_to_master.clone(),
            cut: None,
            hold: cfg.scenario.watchdog.hold_after,
            packets: Packets::Wmr,
        }
    }
}

/// One relay from the sending loop's topic `from` through `transport` to
/// the receiving loop's frames `to` (either side absent: that side does
/// not run here).
fn relay<P: crate::link::Outbound, T: Transport + 'static>(
    node: &Node,
    name: &'static str,
    from: Option<&Topic<P>>,
    transport: T,
    to: Option<&Topic<WireFrame>>,
) -> Result<Box<dyn Pump>, String> {
    let source = from
        .map(|t| node.subscriber(t))
        .transpose()
        .map_err(e(name))?;
    let sink = to.map(|t| node.publisher(t)).transpose().map_err(e(name))?;
    Ok(Box::new(Relay::new(name, source, transport, sink)))
}

/// The emulated relay of one direction, in the receiving process: the
/// far side's sent packets through the scenario's channel model.
fn emulated(node: &Node, plan: &LinkPlan, dir: Direction) -> Result<Box<dyn Pump>, String> {
    let seed = plan.rt.rt.seed;
    let params = match dir {
        Direction::Up => &plan.up,
        Direction::Down => &plan.down,
    };
    let t = ChannelTransport::new(params.clone(), dir.rng(seed)).map_err(e(dir.key()))?;
    let (up, down) = ("master_to_slave", "slave_to_master");
    let (s2m, m2s) = (
        Some(&streams::SLAVE_FROM_MASTER),
        Some(&streams::MASTER_FROM_SLAVE),
    );
    match (plan.packets, dir) {
        (Packets::Uav, Direction::Up) => relay(node, up, Some(&streams::MASTER_TO_SLAVE), t, s2m),
        (Packets::Uav, Direction::Down) => {
            relay(node, down, Some(&streams::SLAVE_TO_MASTER), t, m2s)
        }
        (Packets::Wmr, Direction::Up) => relay(node, up, Some(&streams::WMR_TO_SLAVE), t, s2m),
        (Packets::Wmr, Direction::Down) => relay(node, down, Some(&streams::WMR_TO_MASTER), t, m2s),
    }
}

#[cfg(feature = "zenoh")]
fn zenoh_relay(node: &Node, plan: &LinkPlan, role: Role) -> Result<Box<dyn Pump>, String> {
    use crate::link::zenoh::{ZenohTransport, key};
    let z = &plan.rt.transport.zenoh;
    plan.rt
        .transport
        .validate_zenoh_session()
        .map_err(|err| err.to_string())?;
    let up = key(z, "master_to_slave");
    let down = key(z, "slave_to_master");
    let (out_key, in_key) = if role == Role::Master {
        (&up, &down)
    } else {
        (&down, &up)
    };
    let transport = ZenohTransport::open(z, out_key, in_key).map_err(e("zenoh"))?;
    let timeout = Duration::from_secs_f64(z.peer_timeout_s);
    if !transport.wait_for_peer(timeout) {
        return Err(format!(
            "link relay: zenoh: no peer connected and subscribed to `{out_key}` within {:.1} s (connect {:?}, listen {:?}); is the other side running, reachable, and does its certificate chain to `transport.zenoh.ca`? (a peer with the wrong certificate is refused in the TLS handshake)",
            z.peer_timeout_s, z.connect, z.listen
        ));
    }
    let (s2m, m2s) = (
        Some(&streams::SLAVE_FROM_MASTER),
        Some(&streams::MASTER_FROM_SLAVE),
    );
    match (plan.packets, role) {
        (Packets::Uav, Role::Master) => relay(
            node,
            "master",
            Some(&streams::MASTER_TO_SLAVE),
            transport,
            m2s,
        ),
        (Packets::Uav, _) => relay(
            node,
            "slave",
            Some(&streams::SLAVE_TO_MASTER),
            transport,
            s2m,
        ),
        (Packets::Wmr, Role::Master) => {
            relay(node, "master", Some(&streams::WMR_TO_SLAVE), transport, m2s)
        }
        (Packets::Wmr, _) => relay(node, "slave", Some(&streams::WMR_TO_MASTER), transport, s2m),
    }
}

#[cfg(not(feature = "zenoh"))]
fn zenoh_relay(_: &Node, _: &LinkPlan, _: Role) -> Result<Box<dyn Pump>, String> {
    Err("`transport.kind = \"zenoh\"` (--link zenoh): this teleop was built without the `zenoh` feature (cargo build --release --features zenoh)".into())
}

/// The relays of one process, moved together.
pub struct RelaySet(Vec<Box<dyn Pump>>);

impl core::fmt::Debug for RelaySet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_list()
            .entries(self.0.iter().map(|r| r.name()))
            .finish()
    }
}

impl RelaySet {
    /// The relays `role` needs under `cfg`'s transport, on `node` (the
    /// relay thread builds its own; tests drive one on simulated time).
    pub fn new(node: &Node, cfg: &RunConfig, role: Role) -> Result<Self, String> {
        Self::of_plan(node, &LinkPlan::uav(cfg), role)
    }

    /// The relays `role` needs for any run's `plan`.
    pub fn of_plan(node: &Node, plan: &LinkPlan, role: Role) -> Result<Self, String> {
        relays(node, plan, role).map(Self)
    }

    /// Move everything due at `now` (seconds of `CLOCK_MONOTONIC`, or of
    /// a simulated clock).
    pub fn pump(&mut self, now: f64) {
        for r in &mut self.0 {
            r.pump(now);
        }
    }

    /// Each relay's name and counts.
    pub fn stats(&self) -> Vec<(&'static str, RelayStats)> {
        self.0.iter().map(|r| (r.name(), r.stats())).collect()
    }
}

/// The relays `role` needs under `cfg`'s transport.
fn relays(node: &Node, cfg: &LinkPlan, role: Role) -> Result<Vec<Box<dyn Pump>>, String> {
    let slave = matches!(role, Role::All | Role::Slave);
    let master = matches!(role, Role::All | Role::Master);
    match cfg.rt.transport.kind {
        TransportKind::Emulated => {
            let mut v = Vec::new();
            if slave {
                v.push(emulated(node, cfg, Direction::Up)?);
            }
            if master {
                v.push(emulated(node, cfg, Direction::Down)?);
            }
            Ok(v)
        }
        TransportKind::Zenoh if role == Role::All => Err(
            "`--link zenoh` joins two processes: run `--role master` on the operator's host and `--role slave` on the robot's (the plant and recorder roles need no link)".into(),
        ),
        TransportKind::Zenoh if master || slave => Ok(vec![zenoh_relay(node, cfg, role)?]),
        TransportKind::Zenoh => Ok(Vec::new()),
    }
}

fn cfg_timeout(cfg: &LinkPlan) -> f64 {
    cfg.rt.transport.zenoh.peer_timeout_s
}

/// Whether `role` runs a relay at all.
pub fn needs_relay(role: Role) -> bool {
    matches!(role, Role::All | Role::Master | Role::Slave)
}

/// The relay thread, set up and waiting for the run's start.
#[derive(Debug)]
pub struct LinkThread {
    handle: JoinHandle<LinkSummary>,
    start: mpsc::Sender<u64>,
}

impl LinkThread {
    /// Start relaying; `start_ns` (`CLOCK_MONOTONIC`) is the loops' first
    /// deadline, the origin of `transport.cut_at` and of the silence
    /// notices.
    pub fn start(&self, start_ns: u64) {
        let _ = self.start.send(start_ns);
    }

    /// Wait for the thread (after setting its stop flag).
    pub fn join(self) -> Option<LinkSummary> {
        drop(self.start);
        self.handle.join().ok()
    }
}

/// Start the relay thread; returns once its relays are set up (the Zenoh
/// session open), so the loops start with their link in place.
pub fn spawn(cfg: LinkPlan, role: Role, stop: Arc<AtomicBool>) -> Result<LinkThread, String> {
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
    let (start_tx, start_rx) = mpsc::channel::<u64>();
    let cfg_for_wait = cfg.clone();
    let h = std::thread::Builder::new()
        .name("tp-link".into())
        .spawn(move || {
            let node = match open_node(&cfg.rt.rt.namespace, "link") {
                Ok(n) => n,
                Err(err) => {
                    let _ = ready_tx.send(Err(format!("link relay: {err}")));
                    return LinkSummary::default();
                }
            };
            let mut relays = match relays(&node, &cfg, role) {
                Ok(r) => r,
                Err(err) => {
                    let _ = ready_tx.send(Err(err));
                    return LinkSummary::default();
                }
            };
            let _ = ready_tx.send(Ok(()));
            let Ok(start_ns) = start_rx.recv() else {
                return LinkSummary::default();
            };
            relay_loop(&cfg, &mut relays, &stop, start_ns)
        })
        .map_err(|err| format!("link relay: cannot spawn its thread: {err}"))?;
    let wait = cfg_timeout(&cfg_for_wait) + 10.0;
    match ready_rx.recv_timeout(Duration::from_secs_f64(wait)) {
        Ok(Ok(())) => Ok(LinkThread {
            handle: h,
            start: start_tx,
        }),
        Ok(Err(err)) => {
            let _ = h.join();
            Err(err)
        }
        Err(_) => Err(format!("link relay: not ready within {wait:.0} s")),
    }
}

fn relay_loop(
    cfg: &LinkPlan,
    relays: &mut [Box<dyn Pump>],
    stop: &AtomicBool,
    start_ns: u64,
) -> LinkSummary {
    let clock = MonotonicClock::new();
    let t = &cfg.rt.transport;
    let period = t.relay_period_us * 1000;
    let Ok(mut exec) = Periodic::new(clock, period) else {
        return LinkSummary::default();
    };
    let start = start_ns as f64 * 1e-9;
    if let Some((from, until)) = cfg.cut {
        for r in relays.iter_mut() {
            r.set_cut(start + from, start + until);
        }
    }
    let hold = cfg.hold;
    let mut silent = vec![false; relays.len()];
    let mut silences = 0;
    while !stop.load(Ordering::Relaxed) {
        let tick = exec.wait_next();
        let now = tick.woke as f64 * 1e-9;
        for (r, quiet) in relays.iter_mut().zip(silent.iter_mut()) {
            let before = r.stats().delivered;
            r.pump(now);
            if !r.receives() || now < start {
                continue;
            }
            let gap = r.silence(now, start);
            if !*quiet && gap > hold {
                *quiet = true;
                silences += 1;
                tracing::warn!("{}", silence_notice(r.name(), gap));
            } else if *quiet && r.stats().delivered > before {
                *quiet = false;
                tracing::info!(
                    "teleop link ({}): packets arrive again; the link re-engages only on the operator's deliberate action (the device button)",
                    r.name()
                );
            }
        }
        let _ = exec.finish_cycle();
    }
    LinkSummary {
        kind: Some(t.kind),
        relays: relays.iter().map(|r| (r.name(), r.stats())).collect(),
        silences,
    }
}

fn silence_notice(name: &str, gap: f64) -> String {
    let side = match name {
        "slave_to_master" | "master" => {
            "no feedback from the slave: the device's set-position holds (PSPM keeps it passive)"
        }
        _ => {
            "no packet from the master: the virtual point stops and the UAV holds position, then lands"
        }
    };
    format!("teleop link ({name}): {side} (silent {gap:.2} s)")
}
