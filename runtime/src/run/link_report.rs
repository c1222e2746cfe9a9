//! The link's part of a run's report: the sessions each side saw (and the
//! master's PSPM energy per slave session), the round trips measured from
//! the echoes, and the one-way delays, labelled as valid on one host only.

use serde_json::{Value, json};
use teleop_sim::summary::Summary;

use teleop_roles::session::{PeerSession, SessionEnergy, SessionLedger};
use teleop_rt::Histogram;

use crate::link::DelayStats;

/// How a one-way delay is to be read: relay stamp minus packet stamp.
pub const ONE_WAY_CLOCKS: &str = "one host only: the receiving relay's CLOCK_MONOTONIC minus the sender's; meaningless across hosts (see the round trip)";

/// A session id as the report writes it (hex, as the wire's `u64`).
pub fn session_hex(id: u64) -> String {
    format!("{id:#018x}")
}

/// The round trips as JSON \[s\]: count, exact min and max, and the bucket
/// upper bounds of the median and the 99th percentile (at most one bucket,
/// 0.78 %, above the true value).
pub fn round_trip_json(h: &Histogram) -> Value {
    let s = |ns: u64| ns as f64 * 1e-9;
    json!({
        "n": h.count(), "min": s(h.min()), "p50": s(h.p50()), "p99": s(h.p99()),
        "max": s(h.max()), "mean": h.mean() * 1e-9,
        "clock": "this side's own: t_received - echo_t_ns - echo_age_ns",
    })
}

/// The one-way delays as JSON \[s\], with the clocks they need.
pub fn one_way_json(d: &DelayStats) -> Value {
    json!({
        "n": d.n, "min": d.min, "mean": d.mean(), "max": d.max,
        "valid": ONE_WAY_CLOCKS,
    })
}

fn row_json(r: &PeerSession) -> Value {
    json!({
        "id": session_hex(r.id), "first_t": r.first_t.secs(), "last_t": r.last_t.secs(),
        "received": r.received, "accepted": r.accepted, "rejected": r.rejected,
        "received_before_first_accept": r.before_first_accept,
    })
}

fn energy_json(e: &SessionEnergy) -> Value {
    json!({
        "energy_start_J": e.start.energy, "energy_end_J": e.end.energy,
        "recycled_J": e.end.recycled - e.start.recycled,
        "shuffled_in_J": e.end.energy_in - e.start.energy_in,
        "discarded_J": e.end.energy_out - e.start.energy_out,
        "deficit_J": e.end.deficit - e.start.deficit,
        "jumps_paid_J": e.paid(),
        "pspm_accepted": e.end.accepted - e.start.accepted,
        "pspm_modulated": e.end.modulated - e.start.modulated,
    })
}

/// This process's own session, the packets it sent in it, and the peer's
/// sessions a loop saw (with the master's PSPM energy per session when
/// `energy` is given).
pub fn sessions_json(
    own: u64,
    sent: u64,
    ledger: &SessionLedger,
    energy: Option<&[Option<SessionEnergy>]>,
) -> Value {
    let peers: Vec<Value> = ledger
        .rows()
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut v = row_json(r);
            if let (Some(m), Some(Some(e))) = (v.as_object_mut(), energy.and_then(|e| e.get(i))) {
                m.insert("pspm".into(), energy_json(e));
            }
            v
        })
        .collect();
    let mut v = gate_json(own, sent, ledger.gate());
    if let Some(m) = v.as_object_mut() {
        m.insert("peer_sessions_seen".into(), ledger.sessions().into());
        m.insert("rows_dropped".into(), ledger.dropped_rows().into());
        m.insert("peers".into(), peers.into());
    }
    v
}

/// This process's own session and the packets it sent in it, and what a
/// loop's session gate saw of the peer's: switches, packets of retired
/// sessions refused (the part of [`sessions_json`] a side without a
/// [`SessionLedger`] has, as the WMR's).
pub fn gate_json(own: u64, sent: u64, gate: &teleop_link::SessionGate) -> Value {
    json!({
        "own": { "id": session_hex(own), "sent": sent },
        "switches": gate.switches(),
        "retired_refused": gate.refused(),
    })
}

/// The summary figures of the peer sessions `side` (`master`, `slave`)
/// saw: how many, the switches, the packets of retired sessions refused.
pub fn session_figures(s: &mut Summary, side: &str, ledger: &SessionLedger) {
    s.figure(
        &format!("link_peer_sessions_seen_by_{side}"),
        ledger.sessions() as f64,
    );
    s.figure(
        &format!("link_session_switches_{side}"),
        ledger.gate().switches() as f64,
    );
    s.figure(
        &format!("link_retired_session_refused_{side}"),
        ledger.gate().refused() as f64,
    );
}

/// The summary figures of the round trips `side` measured \[s\].
pub fn round_trip_figures(s: &mut Summary, side: &str, h: &Histogram) {
    let sec = |ns: u64| ns as f64 * 1e-9;
    s.figure(&format!("link_round_trips_{side}"), h.count() as f64);
    s.figure(&format!("link_round_trip_min_s_{side}"), sec(h.min()));
    s.figure(&format!("link_round_trip_p50_s_{side}"), sec(h.p50()));
    s.figure(&format!("link_round_trip_p99_s_{side}"), sec(h.p99()));
    s.figure(&format!("link_round_trip_max_s_{side}"), sec(h.max()));
}

/// The link's paragraph of `deadlines.md`: this process's session, the
/// peer sessions its loops saw, the round trips they measured.
pub fn markdown(r: &super::RunResult) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    if r.master.is_none() && r.vp.is_none() {
        return md;
    }
    let _ = writeln!(
        md,
        "\nLink session of this process: `{}` (drawn at its start).",
        session_hex(r.session)
    );
    let sides = [
        r.master.as_ref().map(|m| ("master", &m.sessions, &m.link)),
        r.vp.as_ref().map(|v| ("slave", &v.sessions, &v.link)),
    ];
    for (side, l, link) in sides.into_iter().flatten() {
        let h = &link.round_trip;
        let s = |ns: u64| ns as f64 * 1e-9;
        let _ = writeln!(
            md,
            "- {side}: {} peer session(s), {} switch(es), {} packet(s) of retired sessions refused; round trips from the peer's echoes: {} (min / p50 / p99 / max {:.3} / {:.3} / {:.3} / {:.3} s)",
            l.sessions(),
            l.gate().switches(),
            l.gate().refused(),
            h.count(),
            s(h.min()),
            s(h.p50()),
            s(h.p99()),
            s(h.max()),
        );
    }
    md
}
