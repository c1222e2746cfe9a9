//! The report of `teleop run`: the simulator's report of the scenario
//! (same checks, figures, `trace.csv`, `summary.json`) from the recorder's
//! trace, the loops' counts folded into its tally, and the per-loop
//! deadline table (`deadlines.md`, `loops.json`) with the real-time
//! settings' fate and the CPU steal.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use teleop_sim::scenario::Outcome;
use teleop_sim::scenario::uav::teleop::{Tally, report};
use teleop_sim::summary::PacketCounts;

use super::link::LinkSummary;
use super::{LoopRow, Role, RunResult, link_report};
use crate::config::RunConfig;
use teleop_rt::Outcome as RtOutcome;

/// The scenario's name in the report of an rt run.
pub const NAME: &str = "uav_teleop_rt";

/// The scenario report of a run that recorded, with the loops' own counts
/// (exact, every tick) replacing what the recorder could only sample.
pub fn outcome(cfg: &RunConfig, r: &RunResult) -> Option<Outcome> {
    let rec = r.recording.as_ref()?;
    let mut tally: Tally = rec.tally.clone();
    if let Some(m) = &r.master {
        tally.pspm_accepted = m.pspm_accepted;
        tally.pspm_modulated = m.pspm_modulated;
        tally.master_energy_final = m.energy;
        tally.master_saturations = m.saturations;
    }
    if let (Some(m), Some(v)) = (&r.master, &r.vp) {
        let lost = |name: &str| {
            r.link
                .as_ref()
                .and_then(|l| l.relay(name))
                .map_or(0, |s| s.transport.lost)
        };
        tally.master_to_slave = PacketCounts {
            sent: m.counts.sent,
            lost: lost("master_to_slave"),
            received: v.counts.core.received,
            accepted: v.counts.core.accepted,
            rejected: v.counts.core.rejected,
            modulated: 0,
        };
        tally.slave_to_master = PacketCounts {
            sent: v.counts.sent,
            lost: lost("slave_to_master"),
            received: m.counts.core.received,
            accepted: m.counts.core.accepted,
            rejected: m.counts.core.rejected,
            modulated: m.counts.core.modulated,
        };
    }
    if let Some(v) = &r.vp {
        tally.slave_watchdog_trips = v.trips;
    }
    if let Some(f) = &r.flight {
        tally.mocap_rejected = f.estimator_rejected + f.counts.core.bad_frames;
    }
    let mut scenario = cfg.scenario.clone();
    scenario.run.duration = r.duration;
    let mut o = report(
        NAME,
        "Fig. 5.18 in real time: pinned SCHED_FIFO loops, iceoryx2 topics, the simulated devices as hardware in the loop, the link emulated on the wall clock",
        cfg.rt.rt.seed,
        &scenario,
        rec.trace.clone(),
        &tally,
    );
    let s = &mut o.summary;
    s.figure("recorder_rows", rec.rows as f64);
    s.figure("recorder_missed_rows", rec.missed_rows as f64);
    super::silence::figures(s, &rec.silences);
    s.figure("recorder_out_of_order", rec.out_of_order as f64);
    s.figure("recorder_stream_restarts", rec.restarts as f64);
    for (k, v) in &rec.gaps {
        s.figure(&format!("recorder_gaps_{}", k.replace('/', "_")), *v as f64);
    }
    if let Some(p) = &r.plant {
        s.figure("plant_bad_forces", p.bad_forces as f64);
        s.figure("plant_stale_force_ticks", p.stale_force_ticks as f64);
        s.figure("plant_bad_commands", p.bad_commands as f64);
        s.figure("plant_dropped_steps", p.dropped_steps as f64);
        s.figure("plant_failsafe_trips", p.failsafe_trips as f64);
        s.figure("plant_failsafe_landings", p.failsafe_landings as f64);
    }
    if let Some(m) = &r.master {
        s.figure("master_bad_readings", m.counts.core.bad_readings as f64);
        s.figure("master_device_releases", m.counts.core.releases as f64);
        link_figures(s, "slave_to_master", &m.link);
        link_report::session_figures(s, "master", &m.sessions);
        link_report::round_trip_figures(s, "master", &m.link.round_trip);
    }
    if let Some(v) = &r.vp {
        s.figure("vp_bad_inputs", v.counts.core.bad_inputs as f64);
        link_figures(s, "master_to_slave", &v.link);
        link_report::session_figures(s, "slave", &v.sessions);
        link_report::round_trip_figures(s, "slave", &v.link.round_trip);
    }
    if let Some(f) = &r.flight {
        s.figure("flight_blind_ticks", f.counts.core.blind_ticks as f64);
        s.figure("flight_bad_desired", f.counts.core.bad_desired as f64);
        s.figure("flight_lost_ticks", f.counts.core.lost_ticks as f64);
    }
    for l in &r.loops {
        let st = &l.report.stats;
        s.figure(&format!("{}_missed", l.name), st.missed as f64);
        s.figure(
            &format!("{}_lateness_p99_us", l.name),
            st.lateness.p99() as f64 / 1e3,
        );
        s.figure(
            &format!("{}_compute_p99_us", l.name),
            st.compute.p99() as f64 / 1e3,
        );
    }
    Some(o)
}

/// The real-time settings that were refused, one line each.
pub fn refusals(loops: &[LoopRow]) -> Vec<String> {
    loops
        .iter()
        .flat_map(|l| {
            l.report
                .rt
                .refusals()
                .map(|r| format!("{}: {r}", l.name))
                .collect::<Vec<_>>()
        })
        .collect()
}

fn outcome_word(o: RtOutcome) -> &'static str {
    match o {
        RtOutcome::NotRequested => "-",
        RtOutcome::Applied => "yes",
        RtOutcome::Refused(_) => "REFUSED",
    }
}

/// The per-loop deadline table (Markdown).
pub fn deadline_table(loops: &[LoopRow]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| loop | period | FIFO prio | CPU | cycles | missed | lateness p50 / p99 / p99.9 / max (µs) | compute p50 / p99 / max (µs) | compute p99 / period | steal | allocations: pool / system (warm-up, steady) |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|");
    for l in loops {
        let rep = &l.report;
        let st = &rep.stats;
        let us = |ns: u64| ns as f64 / 1e3;
        let fifo = match (rep.rt.fifo, rep.rt.priority) {
            (RtOutcome::Applied, Some(p)) => p.to_string(),
            (o, _) => outcome_word(o).to_owned(),
        };
        let cpu = match (rep.rt.affinity, rep.rt.cpu) {
            (RtOutcome::Applied, Some(c)) => c.to_string(),
            (o, _) => outcome_word(o).to_owned(),
        };
        let steal = rep.steal.as_ref().map_or("unknown".into(), |s| {
            format!("{:.1} %", 100.0 * s.fraction())
        });
        let _ = writeln!(
            t,
            "| {} | {:.1} ms | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} / {:.0} | {:.1} / {:.1} / {:.0} | {:.1} % | {} | {} |",
            l.name,
            rep.period_ns as f64 / 1e6,
            fifo,
            cpu,
            st.cycles,
            st.missed,
            us(st.lateness.p50()),
            us(st.lateness.p99()),
            us(st.lateness.p99_9()),
            us(st.lateness.max()),
            us(st.compute.p50()),
            us(st.compute.p99()),
            us(st.compute.max()),
            100.0 * st.compute.p99() as f64 / rep.period_ns as f64,
            steal,
            if l.allocations.pool_armed {
                format!(
                    "{} / {}, {}",
                    l.allocations.served, l.allocations.system_warm_up, l.allocations.system
                )
            } else {
                "no pool".into()
            },
        );
    }
    t
}

/// Write the run's report into `dir`: the scenario's files (if recorded),
/// `deadlines.md`, `loops.json`, `config.toml` (the merged config used).
pub fn write(
    dir: &Path,
    cfg: &RunConfig,
    r: &RunResult,
    o: Option<&Outcome>,
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = match o {
        Some(o) => o.write(dir)?,
        None => Vec::new(),
    };
    let mut md = format!(
        "# teleop run, role `{}`: deadlines\n\n{:.1} s{}.\n\n",
        r.role.name(),
        r.duration,
        if r.interrupted {
            " (stopped early by a signal)"
        } else {
            ""
        }
    );
    md.push_str(&deadline_table(&r.loops));
    let refused = refusals(&r.loops);
    if !refused.is_empty() {
        md.push_str("\nReal-time settings refused (the loops ran on without them):\n\n");
        for x in &refused {
            let _ = writeln!(md, "- {x}");
        }
    }
    md.push_str(&link_report::markdown(r));
    if let Some(s) = &r.supervisor {
        let _ = writeln!(
            md,
            "\nSupervisor: {} checks, {} watchdog pings{}.",
            s.checks,
            s.pings,
            s.stall
                .as_ref()
                .map_or(String::new(), |st| format!(", first stall: `{}`", st.name))
        );
    }
    if let Some(rec) = &r.recording {
        let _ = writeln!(
            md,
            "\nRecorder: {} rows (one per trace period, on its own timer; {} periods missed); samples it did not keep per stream (it takes the newest of each 1 kHz stream at 100 Hz, so about 9 in 10 by design; the loops are unaffected): {}.",
            rec.rows,
            rec.missed_rows,
            rec.gaps
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        md.push_str(&super::silence::markdown(&rec.silences));
    }
    if let Some(rec) = &r.recording
        && !rec.diag.is_empty()
    {
        md.push_str(
            "\nLoops seen on `diag/loops` (every process of the run, last sample of each):\n\n",
        );
        md.push_str(&diag_table(&rec.diag));
    }
    let p = dir.join("deadlines.md");
    std::fs::write(&p, md)?;
    written.push(p);
    let p = dir.join("loops.json");
    let head = LoopsHead {
        role: r.role,
        session: r.session,
        duration: r.duration,
        interrupted: r.interrupted,
        cleaned_dead_nodes: r.cleaned_dead_nodes,
        loops: &r.loops,
        link: r.link.as_ref(),
    };
    std::fs::write(&p, loops_json(&head, uav_counts(r)))?;
    written.push(p);
    let p = dir.join("config.toml");
    std::fs::write(&p, &cfg.merged)?;
    written.push(p);
    Ok(written)
}

/// The deadline table from the loops' own `diag/loops` samples (what a
/// recorder process sees of the other processes' loops).
pub fn diag_table(diag: &std::collections::BTreeMap<String, teleop_topics::LoopDiag>) -> String {
    let mut t = String::from(
        "| loop | period | cycles | missed | lateness p50 / p99 / p99.9 / max (µs) | compute p50 / p99 / p99.9 / max (µs) | steal |\n|---|---|---|---|---|---|---|\n",
    );
    for (name, d) in diag {
        let us = |a: [u64; 4]| {
            a.iter()
                .map(|v| format!("{:.0}", *v as f64 / 1e3))
                .collect::<Vec<_>>()
                .join(" / ")
        };
        let steal = if d.steal_fraction >= 0.0 {
            format!("{:.1} %", 100.0 * d.steal_fraction)
        } else {
            "unknown".into()
        };
        let _ = writeln!(
            t,
            "| {name} | {:.1} ms | {} | {} | {} | {} | {steal} |",
            d.period_ns as f64 / 1e6,
            d.cycles,
            d.missed,
            us(d.lateness_ns),
            us(d.compute_ns),
        );
    }
    t
}

/// What `loops.json` says of any run's process (UAV or WMR): its role,
/// session, span, the loops' deadline figures and the link's relays.
pub struct LoopsHead<'a> {
    /// The role this process ran.
    pub role: Role,
    /// This process's session id.
    pub session: u64,
    /// Seconds the loops ran.
    pub duration: f64,
    /// Stopped by SIGINT/SIGTERM.
    pub interrupted: bool,
    /// Dead nodes cleaned when the loops' nodes were created.
    pub cleaned_dead_nodes: u64,
    /// The loops this process ran.
    pub loops: &'a [LoopRow],
    /// The relays' counts, if this process relayed.
    pub link: Option<&'a LinkSummary>,
}

/// `loops.json`: the header of `head`, `counts` (each role's, by its
/// key) with the link's added under `link`, the per-loop figures.
pub fn loops_json(
    head: &LoopsHead<'_>,
    mut counts: serde_json::Map<String, serde_json::Value>,
) -> String {
    if let Some(l) = head.link {
        counts.insert("link".into(), link_json(l));
    }
    serde_json::to_string_pretty(&serde_json::json!({
        "counts": counts,
        "role": head.role.name(),
        "session": link_report::session_hex(head.session),
        "duration_s": head.duration,
        "interrupted": head.interrupted,
        "cleaned_dead_nodes": head.cleaned_dead_nodes,
        "loops": loop_rows_json(head.loops),
    }))
    .unwrap_or_default()
}

/// Each loop's deadline figures, allocations and refused rt settings.
fn loop_rows_json(loops: &[LoopRow]) -> Vec<serde_json::Value> {
    loops
        .iter()
        .map(|l| {
            let st = &l.report.stats;
            let h = |h: &teleop_rt::Histogram| {
                serde_json::json!({
                    "p50_ns": h.p50(), "p99_ns": h.p99(), "p99_9_ns": h.p99_9(),
                    "p99_99_ns": h.p99_99(), "max_ns": h.max(), "mean_ns": h.mean(),
                })
            };
            serde_json::json!({
                "name": l.name,
                "period_ns": l.report.period_ns,
                "cycles": st.cycles,
                "missed": st.missed,
                "lateness": h(&st.lateness),
                "compute": h(&st.compute),
                "steal_fraction": l.report.steal.as_ref().map(|s| s.fraction()).ok(),
                "refused": l.report.rt.refusals().map(|x| x.to_string()).collect::<Vec<_>>(),
                "pool_allocations": l.allocations.served,
                "system_allocations_warm_up": l.allocations.system_warm_up,
                "system_allocations": l.allocations.system,
            })
        })
        .collect()
}

/// The relays' counts: transport, silences, each relay's fates.
fn link_json(l: &LinkSummary) -> serde_json::Value {
    let relays: serde_json::Map<String, serde_json::Value> = l
        .relays
        .iter()
        .map(|(n, s)| {
            (
                (*n).to_owned(),
                serde_json::json!({
                    "taken": s.taken, "encode_refused": s.encode_refused, "sent": s.sent,
                    "send_failed": s.send_failed, "source_overrun": s.source_overrun,
                    "received": s.received, "cut": s.cut, "delivered": s.delivered,
                    "publish_failed": s.publish_failed, "lost": s.transport.lost,
                    "duplicated": s.transport.duplicated, "oversize": s.transport.oversize,
                    "longest_gap_s": s.longest_gap,
                }),
            )
        })
        .collect();
    serde_json::json!({
        "transport": l.kind.map(|k| k.name()),
        "silences": l.silences,
        "relays": relays,
    })
}

/// The UAV roles' counts of `loops.json`.
fn uav_counts(r: &RunResult) -> serde_json::Map<String, serde_json::Value> {
    let mut counts = serde_json::Map::new();
    if let Some(p) = &r.plant {
        counts.insert(
            "plant".into(),
            serde_json::json!({
                "bad_forces": p.bad_forces, "stale_force_ticks": p.stale_force_ticks,
                "bad_commands": p.bad_commands, "frames": p.frames, "failed_steps": p.failed_steps,
                "dropped_steps": p.dropped_steps, "failsafe_trips": p.failsafe_trips,
                "failsafe_ticks": p.failsafe_ticks, "failsafe_landings": p.failsafe_landings,
            }),
        );
    }
    if let Some(m) = &r.master {
        let c = &m.counts;
        counts.insert(
            "master".into(),
            serde_json::json!({
                "bad_readings": c.core.bad_readings, "write_errors": c.write_errors,
                "read_errors": error_counts(&c.read_errors),
                "received": c.core.received, "accepted": c.core.accepted, "modulated": c.core.modulated,
                "rejected": c.core.rejected, "sent": c.sent, "releases": c.core.releases,
                "late_writes": c.late_writes,
                "frames": receiver(&m.link),
                "energy_J": m.energy, "watchdog_trips": m.trips,
                "sessions": link_report::sessions_json(
                    m.session, c.sent, &m.sessions, Some(&m.session_energy),
                ),
            }),
        );
    }
    if let Some(v) = &r.vp {
        let c = &v.counts;
        counts.insert(
            "virtual_point".into(),
            serde_json::json!({
                "received": c.core.received, "accepted": c.core.accepted, "rejected": c.core.rejected,
                "bad_inputs": c.core.bad_inputs, "sent": c.sent, "watchdog_trips": v.trips,
                "start_held": v.start_held,
                "frames": receiver(&v.link),
                "sessions": link_report::sessions_json(v.session, c.sent, &v.sessions, None),
            }),
        );
    }
    if let Some(f) = &r.flight {
        let c = &f.counts;
        counts.insert(
            "flight".into(),
            serde_json::json!({
                "frames": c.core.frames, "bad_frames": c.core.bad_frames, "blind_ticks": c.core.blind_ticks,
                "bad_desired": c.core.bad_desired, "lost_ticks": c.core.lost_ticks,
                "saturated": c.core.saturated,
                "write_errors": c.write_errors, "estimator_rejected": f.estimator_rejected,
            }),
        );
    }
    counts
}

/// A loop's received frames as JSON: decoded, refused by reason, overrun.
pub(crate) fn receiver(c: &crate::link::ReceiverCounts) -> serde_json::Value {
    let refused: serde_json::Map<String, serde_json::Value> = c
        .rejected
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(k, n)| (k.to_owned(), n.into()))
        .collect();
    serde_json::json!({
        "frames": c.frames, "decoded": c.decoded, "refused": refused,
        "overrun": c.overrun, "errors": c.errors,
        "one_way_delay_s": link_report::one_way_json(&c.delay),
        "round_trip_s": link_report::round_trip_json(&c.round_trip),
    })
}

/// The figures of one direction's received frames: overrun, refused,
/// one-way delay (min, mean, max; one host only, see
/// [`link_report::ONE_WAY_CLOCKS`]).
fn link_figures(s: &mut teleop_sim::summary::Summary, side: &str, c: &crate::link::ReceiverCounts) {
    s.figure(&format!("link_overrun_{side}"), c.overrun as f64);
    s.figure(
        &format!("link_refused_frames_{side}"),
        c.rejected.total() as f64,
    );
    s.figure(&format!("link_delay_min_s_{side}"), c.delay.min);
    s.figure(&format!("link_delay_mean_s_{side}"), c.delay.mean());
    s.figure(&format!("link_delay_max_s_{side}"), c.delay.max);
}

/// A loop's device errors by kind, as `loops.json` says them (`{"timeout":
/// 3, ...}`, kinds with none left out).
pub(crate) fn error_counts(c: &teleop_drivers::ErrorCounts) -> serde_json::Value {
    c.iter()
        .filter(|&(_, n)| n > 0)
        .map(|(k, n)| (k.key().to_owned(), serde_json::Value::from(n)))
        .collect::<serde_json::Map<_, _>>()
        .into()
}
