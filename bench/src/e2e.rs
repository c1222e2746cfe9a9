//! Part 5: the end-to-end path from a haptic sample to the UAV command it
//! causes, through the runtime itself: the whole `teleop run` wiring
//! (plant, master, link, virtual point, flight loop on their real-time
//! threads) with a zero-delay, lossless link, so every millisecond
//! measured is the runtime's (loop phases, iceoryx2 hops), not the
//! network's.
//!
//! Each sample carries the time of the device reading it came from
//! (`master/to_slave` → `vp/state` → `uav/estimate`); a subscriber in this
//! process takes `uav/estimate.t − origin` for every flight tick. The
//! structural bound is the sampling of the loops on the path, each on its
//! own grid: a sample waits at most one period at each of the master, the
//! link relay, the virtual point and the flight loop (1 + 1 + 10 + 20 =
//! 32 ms by default) while each loop meets its deadlines; `--check` holds
//! the p99 of the commands to it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use teleop_runtime::config::RunConfig;
use teleop_runtime::run::{self, Role, RunOptions};
use teleop_topics::{open_node, streams};

use crate::inject::Inject;
use crate::stats::Percentiles;

/// A lossless link without duplicates, `delay_s` each way master to slave
/// (0 unless `--inject link=MS`).
fn link_config(delay_s: f64) -> String {
    format!(
        "[link.master_to_slave]\n\
         delay = {{ kind = \"constant\", delay = {delay_s:?} }}\n\
         loss = {{ kind = \"bernoulli\", p = 0.0 }}\n\
         duplicate_probability = 0.0\n\
         [link.slave_to_master]\n\
         delay = {{ kind = \"constant\", delay = 0.0 }}\n\
         loss = {{ kind = \"bernoulli\", p = 0.0 }}\n\
         duplicate_probability = 0.0\n\
         [rt]\nrecord = false\n"
    )
}

/// One loop on the path from a haptic sample to a UAV command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathLoop {
    /// Its name.
    pub name: String,
    /// Its period \[ns\].
    pub period_ns: u64,
}

/// What the part measured.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct E2eReport {
    /// Seconds the wiring ran.
    pub seconds: f64,
    /// Haptic sample → UAV command latency, exact nearest rank \[ns\].
    pub latency: Percentiles,
    /// The loops on the path, in order.
    pub path: Vec<PathLoop>,
    /// One period of each loop on the path \[ns\]: the structural bound.
    pub bound_ns: u64,
    /// Missed periods over all the run's loops.
    pub missed: u64,
    /// Missed periods per loop of the run (a loop that misses a period
    /// holds a sample one period more than the structural bound allows).
    #[serde(default)]
    pub missed_by_loop: Vec<(String, u64)>,
    /// The link's injected delay master to slave \[ms\] (0: none).
    pub link_delay_ms: u64,
    /// Why nothing was measured.
    pub error: Option<String>,
}

/// Runs the part.
pub fn run(quick: bool, inject: Inject) -> E2eReport {
    let seconds = if quick { 3.0 } else { 10.0 };
    measure(seconds, inject).unwrap_or_else(|e| E2eReport {
        seconds,
        link_delay_ms: inject.link_delay_ms,
        error: Some(e),
        ..E2eReport::default()
    })
}

fn measure(seconds: f64, inject: Inject) -> Result<E2eReport, String> {
    let text = link_config(inject.link_delay_ms as f64 / 1e3);
    let mut cfg = RunConfig::load(Some(&text)).map_err(|e| e.to_string())?;
    cfg.rt.rt.namespace = format!("teleop-bench-e2e-{}", std::process::id());
    let ns_of = |s: f64| (s * 1e9).round() as u64;
    let path = vec![
        PathLoop {
            name: "master".into(),
            period_ns: ns_of(cfg.scenario.loops.master),
        },
        PathLoop {
            name: "link relay".into(),
            period_ns: cfg.rt.transport.relay_period_us * 1000,
        },
        PathLoop {
            name: "virtual point".into(),
            period_ns: ns_of(cfg.scenario.loops.virtual_point),
        },
        PathLoop {
            name: "flight".into(),
            period_ns: ns_of(cfg.scenario.loops.backstepping),
        },
    ];
    let ns = cfg.rt.rt.namespace.clone();
    let done = Arc::new(AtomicBool::new(false));
    let d = done.clone();
    let listener = std::thread::spawn(move || -> Result<Vec<u64>, String> {
        let node = open_node(&ns, "bench-e2e").map_err(|e| e.to_string())?;
        let mut sub = node
            .subscriber(&streams::UAV_ESTIMATE)
            .map_err(|e| e.to_string())?;
        let mut v = Vec::new();
        while !d.load(Ordering::Relaxed) {
            while let Ok(Some(s)) = sub.receive() {
                if s.origin_t_ns > 0 && s.header.t_ns >= s.origin_t_ns {
                    v.push(s.header.t_ns - s.origin_t_ns);
                }
            }
            // 50 Hz samples, buffer 4: 20 ms sleeps lose none.
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(v)
    });
    let opts = RunOptions {
        cfg: Arc::new(cfg),
        role: Role::All,
        duration: seconds,
        mcap: None,
        live: None,
        start_at: None,
    };
    let result = run::run(&opts).map_err(|e| e.to_string());
    done.store(true, Ordering::Relaxed);
    let mut samples = listener
        .join()
        .map_err(|_| "the listener panicked".to_string())??;
    let result = result?;
    if samples.is_empty() {
        return Err("no command carried a haptic origin".into());
    }
    Ok(E2eReport {
        seconds,
        latency: Percentiles::of(&mut samples),
        bound_ns: path.iter().map(|l| l.period_ns).sum(),
        path,
        missed: result.loops.iter().map(|l| l.report.stats.missed).sum(),
        missed_by_loop: result
            .loops
            .iter()
            .map(|l| (l.name.clone(), l.report.stats.missed))
            .collect(),
        link_delay_ms: inject.link_delay_ms,
        error: None,
    })
}

impl E2eReport {
    /// The part's Markdown paragraph.
    pub fn markdown(&self) -> String {
        if let Some(e) = &self.error {
            return format!("not measured: {e}");
        }
        let ms = |ns: u64| ns as f64 / 1e6;
        let path: Vec<String> = self
            .path
            .iter()
            .map(|l| format!("{} {:.0} ms", l.name, ms(l.period_ns)))
            .collect();
        let delay = if self.link_delay_ms > 0 {
            format!(" (injected: {} ms link delay)", self.link_delay_ms)
        } else {
            String::new()
        };
        let p = &self.latency;
        format!(
            "Haptic sample → UAV command through `teleop run` with a zero-delay lossless link{delay}, \
             {:.0} s, {} commands: p50 {:.1} ms, p99 {:.1} ms, p99.9 {:.1} ms, max {:.1} ms. \
             Structural bound, one period of each loop on the path ({}): {:.0} ms; \
             missed periods in the run: {} ({}).",
            self.seconds,
            p.count,
            ms(p.p50),
            ms(p.p99),
            ms(p.p99_9),
            ms(p.max),
            path.join(" + "),
            ms(self.bound_ns),
            self.missed,
            self.missed_by_loop
                .iter()
                .map(|(n, m)| format!("{n} {m}"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}
