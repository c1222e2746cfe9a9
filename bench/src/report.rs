//! The run's report: everything measured (JSON) and the tables (Markdown),
//! with the verdicts of `--check`.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::check::{Status, Verdict};
use crate::e2e::E2eReport;
use crate::inject::Inject;
use crate::ipc::{IpcReport, Pacing, Transport, Waiting};
use crate::jitter::{JitterReport, Side};
use crate::rtf::RtfReport;
use crate::stats::Percentiles;
use crate::step::StepReport;

/// Where and how the run happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// `uname -r`-like kernel release.
    pub kernel: String,
    /// CPUs online.
    pub cpus: usize,
    /// The kernel's preemption model as `/sys/kernel/debug/sched/preempt`
    /// or the version string tells it.
    pub preempt: String,
    /// `/proc/sys/kernel/sched_rt_runtime_us`.
    pub rt_runtime_us: String,
}

impl Machine {
    /// Reads the facts it can.
    pub fn probe() -> Self {
        let read = |p: &str| {
            std::fs::read_to_string(p)
                .map(|s| s.trim().to_string())
                .unwrap_or_else(|_| "unknown".into())
        };
        let version = read("/proc/version");
        let preempt = ["PREEMPT_RT", "PREEMPT_DYNAMIC", "PREEMPT"]
            .iter()
            .find(|p| version.contains(*p))
            .map_or("none".to_string(), |p| p.to_string());
        Self {
            kernel: read("/proc/sys/kernel/osrelease"),
            cpus: std::thread::available_parallelism().map_or(0, |n| n.get()),
            preempt,
            rt_runtime_us: read("/proc/sys/kernel/sched_rt_runtime_us"),
        }
    }
}

/// The whole run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// UTC start, `YYYY-MM-DD HH:MM:SS`.
    pub started: String,
    /// `--quick`.
    pub quick: bool,
    /// The machine.
    pub machine: Machine,
    /// Part 1.
    pub jitter: Option<JitterReport>,
    /// Part 2.
    pub ipc: Option<IpcReport>,
    /// Part 3.
    pub step: Option<StepReport>,
    /// Part 4.
    pub rtf: Option<RtfReport>,
    /// Part 5.
    pub e2e: Option<E2eReport>,
    /// The faults injected (`--inject`; none in a real measurement).
    #[serde(default)]
    pub inject: Inject,
    /// `--check` (always computed; only `--check` makes them fail the run).
    pub verdicts: Vec<Verdict>,
}

fn us(ns: u64) -> String {
    let v = ns as f64 / 1e3;
    if v >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

fn steal(f: f64) -> String {
    if f < 0.0 {
        "?".into()
    } else {
        format!("{:.0} %", 100.0 * f)
    }
}

fn row(p: &Percentiles) -> String {
    if p.count == 0 {
        return "0 | - | - | - | - | -".into();
    }
    format!(
        "{} | {} | {} | {} | {} | {}",
        p.count,
        us(p.p50),
        us(p.p99),
        us(p.p99_9),
        us(p.p99_99),
        us(p.max)
    )
}

fn ratio(a: u64, b: u64) -> String {
    if b == 0 {
        "-".into()
    } else {
        format!("{:.2}", a as f64 / b as f64)
    }
}

fn side_steal(s: &Side) -> String {
    let known: Vec<f64> = s
        .segments
        .iter()
        .map(|x| x.steal)
        .filter(|&x| x >= 0.0)
        .collect();
    if known.is_empty() {
        return "?".into();
    }
    let max = known.iter().copied().fold(0.0, f64::max);
    let mean = known.iter().sum::<f64>() / known.len() as f64;
    format!("mean {}, max {}", steal(mean), steal(max))
}

fn jitter_md(md: &mut String, j: &JitterReport) {
    let _ = writeln!(
        md,
        "## 1. Wake-up lateness at {} Hz (SCHED_FIFO {}, CPU {})\n",
        1_000_000 / j.period_us.max(1),
        j.priority,
        j.cpu
    );
    match &j.cyclictest {
        Ok(v) => {
            let _ = writeln!(
                md,
                "Baseline: cyclictest {v}, same period, priority and CPU, interleaved.\n"
            );
        }
        Err(e) => {
            let _ = writeln!(md, "**Baseline missing: {e}**\n");
        }
    }
    let _ = writeln!(
        md,
        "| condition | loop | samples | p50 µs | p99 µs | p99.9 µs | p99.99 µs | max µs | missed (overruns) | steal over segments |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for c in &j.conditions {
        if let Some(e) = &c.error {
            let _ = writeln!(md, "| {} | not measured: {e} | | | | | | | | |", c.name);
            continue;
        }
        for (name, s) in [
            ("runtime executor", &c.runtime),
            ("cyclictest", &c.cyclictest),
        ] {
            let extra = s
                .error
                .as_ref()
                .map_or(String::new(), |e| format!(" ({e})"));
            let _ = writeln!(
                md,
                "| {} | {name}{extra} | {} | {} ({}) | {} |",
                c.name,
                row(&s.pooled),
                s.missed,
                s.skips,
                side_steal(s)
            );
        }
        if let Some(n) = &c.naive {
            let _ = writeln!(
                md,
                "| {} | naive sleep (overshoot per sleep) | {} | {:.1} ms behind the grid | {} |",
                c.name,
                row(&n.overshoot),
                n.drift_ns as f64 / 1e6,
                steal(n.steal)
            );
        }
    }
    let _ = writeln!(
        md,
        "\nRatio runtime / cyclictest (pooled segments, same run):\n"
    );
    let _ = writeln!(md, "| condition | p50 | p99 | p99.9 | p99.99 | max |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for c in &j.conditions {
        let (a, b) = (&c.runtime.pooled, &c.cyclictest.pooled);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            c.name,
            ratio(a.p50, b.p50),
            ratio(a.p99, b.p99),
            ratio(a.p99_9, b.p99_9),
            ratio(a.p99_99, b.p99_99),
            ratio(a.max, b.max)
        );
    }
    for c in &j.conditions {
        if !c.rt.applied {
            let _ = writeln!(
                md,
                "\n**{}: real-time settings refused: {}**",
                c.name,
                c.rt.refusals.join("; ")
            );
        }
    }
    for n in &j.notes {
        let _ = writeln!(md, "\nNote: {n}");
    }
    md.push('\n');
}

fn ipc_md(md: &mut String, r: &IpcReport) {
    let _ = writeln!(
        md,
        "## 2. One-way IPC latency ({} B payload, CLOCK_MONOTONIC in the payload)\n",
        r.payload_bytes
    );
    let _ = writeln!(
        md,
        "| pacing | receiver | transport | samples | p50 µs | p99 µs | p99.9 µs | p99.99 µs | max µs | gaps | note |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for c in &r.cases {
        let pacing = match c.case.pacing {
            Pacing::Paced => "1 kHz",
            Pacing::BackToBack => "back to back",
        };
        let waiting = match c.case.waiting {
            Waiting::BusyPoll => "busy poll",
            Waiting::Event => "event",
        };
        let mut note = c.error.clone().unwrap_or_default();
        if !c.rx.rt.applied && c.error.is_none() && c.case.transport != Transport::Zenoh {
            note = format!("rx: {}", c.rx.rt.refusals.join("; "));
        }
        if c.tx.missed > 0 {
            note.push_str(&format!(" sender missed {} periods", c.tx.missed));
        }
        if !c.discarded_misses.is_empty() {
            note.push_str(&format!(
                " measured again: {} attempt(s) discarded, the sender missed {:?} periods",
                c.discarded_misses.len(),
                c.discarded_misses
            ));
        }
        if c.tx.echo_timeouts > 0 {
            note.push_str(&format!(" {} echo timeouts", c.tx.echo_timeouts));
        }
        let half = match c.case.block {
            0 => String::new(),
            k => format!(" (ABBA half {k})"),
        };
        let _ = writeln!(
            md,
            "| {pacing} | {waiting} | {}{half} | {} | {} | {} |",
            c.case.transport.label(),
            row(&c.rx.latency),
            c.rx.gaps,
            note.trim()
        );
    }
    let _ = writeln!(
        md,
        "\nRatios at p50 (same run; typed and raw: the mean of their ABBA halves):\n"
    );
    let _ = writeln!(
        md,
        "| pacing | receiver | typed / raw iceoryx2 | UDP / raw iceoryx2 | crossbeam / raw iceoryx2 |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for pacing in [Pacing::Paced, Pacing::BackToBack] {
        for waiting in [Waiting::BusyPoll, Waiting::Event] {
            let p50 = |t| r.p50(t, waiting, pacing).map_or(0, |p| p.round() as u64);
            let raw = p50(Transport::RawIceoryx2);
            let _ = writeln!(
                md,
                "| {pacing:?} | {waiting:?} | {} | {} | {} |",
                ratio(p50(Transport::Topic), raw),
                ratio(p50(Transport::Udp), raw),
                ratio(p50(Transport::Crossbeam), raw)
            );
        }
    }
    md.push('\n');
}

fn step_md(md: &mut String, r: &StepReport) {
    let _ = writeln!(
        md,
        "## 3. Step cost (batches of {}, normal scheduler, {})\n",
        r.batch,
        match &r.pinned {
            Ok(c) => format!("pinned to CPU {c}"),
            Err(e) => format!("not pinned: {e}"),
        }
    );
    let _ = writeln!(
        md,
        "| law | loop (period) | p50 ns | p99 ns | max ns | p50 / period | p99 / period | allocations |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for l in &r.laws {
        let _ = writeln!(
            md,
            "| {} | {} ({} µs) | {} | {} | {} | {:.3} % | {:.3} % | {} |",
            l.name,
            l.loop_name,
            l.period_us,
            l.cost.p50,
            l.cost.p99,
            l.cost.max,
            100.0 * l.fraction_p50,
            100.0 * l.fraction_p99,
            l.allocations.map_or("not counted".into(), |n| format!(
                "{n} in {} steps",
                l.steps
            ))
        );
    }
    md.push('\n');
}

fn rtf_md(md: &mut String, r: &RtfReport) {
    let _ = writeln!(
        md,
        "## 4. Simulator real-time factor (one thread, full scenario durations)\n"
    );
    let _ = writeln!(
        md,
        "| scenario | simulated s | best wall s | best factor | median factor | runs |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for s in &r.scenarios {
        match &s.error {
            Some(e) => {
                let _ = writeln!(
                    md,
                    "| {} | - | - | error: {e} | - | {} |",
                    s.scenario, s.runs
                );
            }
            None => {
                let _ = writeln!(
                    md,
                    "| {} | {:.1} | {:.3} | {:.0}x | {:.0}x | {} |",
                    s.scenario, s.simulated_s, s.wall_s, s.factor, s.median_factor, s.runs
                );
            }
        }
    }
    md.push('\n');
}

impl Report {
    /// The Markdown tables.
    pub fn markdown(&self) -> String {
        let mut md = String::new();
        let _ = writeln!(
            md,
            "# teleop-bench{} — {} UTC\n\nMachine: kernel {} ({}), {} CPUs, sched_rt_runtime_us {}.\n",
            if self.quick { " --quick" } else { "" },
            self.started,
            self.machine.kernel,
            self.machine.preempt,
            self.machine.cpus,
            self.machine.rt_runtime_us
        );
        if !self.inject.is_none() {
            let _ = writeln!(
                md,
                "**Injected fault: {}. These figures are not the runtime's.**\n",
                self.inject
            );
        }
        if let Some(j) = &self.jitter {
            jitter_md(&mut md, j);
        }
        if let Some(i) = &self.ipc {
            ipc_md(&mut md, i);
        }
        if let Some(s) = &self.step {
            step_md(&mut md, s);
        }
        if let Some(r) = &self.rtf {
            rtf_md(&mut md, r);
        }
        if let Some(e) = &self.e2e {
            let _ = writeln!(md, "## 5. End to end\n\n{}\n", e.markdown());
        }
        let _ = writeln!(md, "## Checks\n");
        for v in &self.verdicts {
            let mark = match v.status {
                Status::Pass => "ok",
                Status::Fail => "**FAIL**",
                Status::NotChecked(_) => "skip",
            };
            let _ = writeln!(md, "- {mark} {}", v.to_string().get(6..).unwrap_or(""));
        }
        md
    }
}

/// `YYYY-MM-DD HH:MM:SS` (UTC) of a Unix time in seconds.
pub fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil from days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00:00");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00");
        assert_eq!(utc(1_700_000_000), "2023-11-14 22:13:20");
    }
}
