//! The report of a WMR run: the simulator's checks
//! (`teleop_sim::scenario::wmr::teleop::checks`) on the rt books and
//! trace, the packet counts, the rt counts, the figures, the per-loop
//! deadline table.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use teleop_sim::scenario::Outcome;
use teleop_sim::scenario::wmr::teleop::{Books, checks, figures};
use teleop_sim::summary::{PacketCounts, Summary};

use super::recorder::WmrRecording;
use super::run::WmrRunResult;
use crate::config::WmrRunConfig;
use crate::record::mcap::McapError;
use crate::record::sink::write_recording;
use crate::run::link_report;
use crate::run::report::{LoopsHead, deadline_table, diag_table, loops_json, receiver, refusals};

/// The checks and figures of the run, if this process recorded.
pub fn outcome(cfg: &WmrRunConfig, r: &WmrRunResult) -> Option<Outcome> {
    let rec = r.recording.as_ref()?;
    let s = &cfg.scenario;
    let mut summary = Summary {
        scenario: format!("{}_rt", cfg.name),
        description: format!("{} in real time (teleop run)", cfg.name),
        seed: cfg.rt.rt.seed,
        duration: r.duration,
        ..Default::default()
    };
    let w = s.scaling.two_port_weight();
    let m = rec.master.unwrap_or_default();
    let sl = rec.slave.unwrap_or_default();
    let truth = rec.truth.unwrap_or_default();
    let driver = s.random_operator.is_none() && s.driver.is_some();
    let secs = |ns: u64| ns.saturating_sub(rec.origin_ns) as f64 * 1e-9;
    let books = Books {
        margins: rec.books.worst,
        modulated: [m.modulated[0], m.modulated[1], sl.modulated],
        saturations: m.saturations,
        deficit: m.deficit[0] + m.deficit[1] + sl.deficit / w,
        refused_steps: u64::from(truth.refused_steps),
        min_distance: if rec.truth.is_some() {
            truth.min_distance
        } else {
            f64::NAN
        },
        route_finished_at: driver
            .then(|| (truth.route_finished_ns != 0).then(|| secs(truth.route_finished_ns))),
        max_q: truth.max_abs_q,
    };
    checks(&mut summary, s, &books, &rec.trace);
    let relay = |name: &str| {
        r.link
            .as_ref()
            .and_then(|l| l.relay(name))
            .copied()
            .unwrap_or_default()
    };
    if let (Some(ma), Some(sv)) = (&r.master, &r.slave) {
        let up = relay("master_to_slave");
        let down = relay("slave_to_master");
        summary.packets.insert(
            "master_to_slave".into(),
            PacketCounts {
                sent: ma.counts.sent,
                lost: up.transport.lost,
                received: sv.link.decoded,
                accepted: sv.accepted,
                rejected: sv.rejected,
                ..Default::default()
            },
        );
        summary.packets.insert(
            "slave_to_master".into(),
            PacketCounts {
                sent: sv.counts.sent,
                lost: down.transport.lost,
                received: ma.link.decoded,
                accepted: ma.accepted,
                rejected: ma.rejected,
                ..Default::default()
            },
        );
        summary.figure("rt_master_bad_readings", ma.counts.bad_readings as f64);
        summary.figure("rt_master_releases", ma.releases as f64);
        summary.figure("rt_master_oldest_reading_s", ma.oldest_reading_s);
        summary.figure("rt_slave_bad_odometry", sv.counts.bad_readings as f64);
        summary.figure("rt_slave_sonar_readings", sv.counts.sonar_readings as f64);
        summary.figure("rt_slave_sonar_errors", sv.counts.sonar_errors as f64);
    }
    if let Some(p) = &r.plant {
        summary.figure("rt_plant_stale_force_ticks", p.stale_force_ticks as f64);
        summary.figure(
            "rt_plant_command_timeout_steps",
            p.command_timeout_steps as f64,
        );
        summary.figure("rt_plant_dropped_steps", p.dropped_steps as f64);
    }
    crate::run::silence::figures(&mut summary, &rec.silences);
    summary.figure("rt_books_paired", rec.books.paired as f64);
    summary.figure("rt_books_unpaired", rec.books.unpaired as f64);
    Some(Outcome {
        trace: rec.trace.clone(),
        summary,
        figures: figures(&cfg.name, s, s.mode),
        tape: None,
        cores: rec.cores.clone(),
    })
}

/// Write the report into `dir`: the scenario's files (if recorded),
/// `deadlines.md`, `loops.json` (as the UAV run's, with the WMR roles'
/// counts), `config.toml`.
pub fn write(
    dir: &Path,
    cfg: &WmrRunConfig,
    r: &WmrRunResult,
    o: Option<&Outcome>,
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = match o {
        Some(o) => o.write(dir)?,
        None => Vec::new(),
    };
    let mut md = format!(
        "# teleop run `{}`, role `{}`: deadlines\n\n{:.1} s{}.\n\n",
        cfg.name,
        r.role.name(),
        r.duration,
        if r.interrupted {
            " (stopped early by a signal)"
        } else {
            ""
        }
    );
    md.push_str(&deadline_table(&r.loops));
    for x in refusals(&r.loops) {
        let _ = writeln!(md, "- refused, ran on without it: {x}");
    }
    if let Some(l) = &r.link {
        md.push_str("\nLink relays:\n\n");
        for (name, s) in &l.relays {
            let _ = writeln!(
                md,
                "- `{name}`: taken {}, sent {}, lost by the model {}, delivered {}, longest gap {:.3} s",
                s.taken, s.sent, s.transport.lost, s.delivered, s.longest_gap
            );
        }
    }
    if let Some(rec) = &r.recording {
        let _ = writeln!(
            md,
            "\nRecorder: {} rows ({} periods missed); master books paired with their device step: {} (unpaired {}); samples not kept per stream: {}.",
            rec.rows,
            rec.missed_rows,
            rec.books.paired,
            rec.books.unpaired,
            rec.gaps
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        md.push_str(&crate::run::silence::markdown(&rec.silences));
        if !rec.diag.is_empty() {
            md.push_str("\nLoops seen on `diag/loops`:\n\n");
            md.push_str(&diag_table(&rec.diag));
        }
    }
    let p = dir.join("deadlines.md");
    std::fs::write(&p, md)?;
    written.push(p);
    let head = LoopsHead {
        role: r.role,
        session: r.session,
        duration: r.duration,
        interrupted: r.interrupted,
        cleaned_dead_nodes: r.cleaned_dead_nodes,
        loops: &r.loops,
        link: r.link.as_ref(),
    };
    let p = dir.join("loops.json");
    std::fs::write(&p, loops_json(&head, counts(r)))?;
    written.push(p);
    let p = dir.join("config.toml");
    std::fs::write(&p, &cfg.merged)?;
    written.push(p);
    Ok(written)
}

/// The WMR roles' counts of `loops.json`, under the UAV's keys where the
/// concept is the same (`received`, `accepted`, `frames`, `sessions`,
/// `watchdog_trips`, `start_held`, ...).
fn counts(r: &WmrRunResult) -> serde_json::Map<String, serde_json::Value> {
    let mut counts = serde_json::Map::new();
    if let Some(p) = &r.plant {
        counts.insert(
            "plant".into(),
            serde_json::json!({
                "bad_forces": p.bad_forces, "stale_force_ticks": p.stale_force_ticks,
                "bad_commands": p.bad_commands, "command_timeout_steps": p.command_timeout_steps,
                "sonar_readings": p.sonar_readings, "failed_steps": p.failed_steps,
                "dropped_steps": p.dropped_steps,
            }),
        );
    }
    if let Some(m) = &r.master {
        let c = &m.counts;
        counts.insert(
            "master".into(),
            serde_json::json!({
                "bad_readings": c.bad_readings, "write_errors": c.write_errors,
                "malformed": c.malformed,
                "received": m.received, "accepted": m.accepted, "modulated": m.modulated,
                "rejected": m.rejected, "sent": c.sent, "releases": m.releases,
                "late_writes": c.late_writes, "oldest_reading_s": m.oldest_reading_s,
                "frames": receiver(&m.link), "frames_lost": m.frames_lost,
                "watchdog_trips": m.trips,
                "sessions": link_report::gate_json(m.session, c.sent, &m.sessions),
            }),
        );
    }
    if let Some(v) = &r.slave {
        let c = &v.counts;
        counts.insert(
            "slave".into(),
            serde_json::json!({
                "bad_readings": c.bad_readings, "write_errors": c.write_errors,
                "malformed": c.malformed,
                "sonar_readings": c.sonar_readings, "sonar_errors": c.sonar_errors,
                "received": v.received, "accepted": v.accepted, "modulated": v.modulated,
                "rejected": v.rejected, "sent": c.sent,
                "frames": receiver(&v.link), "frames_lost": v.frames_lost,
                "watchdog_trips": v.trips, "start_held": v.start_held,
                "sessions": link_report::gate_json(v.session, c.sent, &v.sessions),
            }),
        );
    }
    counts
}

/// Write the run's recording to `path` (`--mcap`): the trace with the
/// WMR's 3-D scene, the summary and figures, the config, and each core's
/// frames with how the loops built their cores (the `cores` record, from
/// the frames), for `teleop replay`.
pub fn write_mcap(
    path: &Path,
    cfg: &WmrRunConfig,
    rec: &WmrRecording,
    o: &Outcome,
) -> Result<u64, McapError> {
    write_recording(path, &cfg.name, cfg.rt.rt.seed, &cfg.merged, o, &rec.starts)
}
