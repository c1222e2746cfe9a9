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
//! structural floor is the sampling of three loops on their own grids: up
//! to one master period + one virtual-point period + one flight period.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use teleop_runtime::config::RunConfig;
use teleop_runtime::executor::Histogram;
use teleop_runtime::run::{self, Role, RunOptions};
use teleop_topics::{open_node, streams};

/// A zero-delay, lossless link without duplicates.
const IDEAL_LINK: &str = "[link.master_to_slave]\n\
    delay = { kind = \"constant\", delay = 0.0 }\n\
    loss = { kind = \"bernoulli\", p = 0.0 }\n\
    duplicate_probability = 0.0\n\
    [link.slave_to_master]\n\
    delay = { kind = \"constant\", delay = 0.0 }\n\
    loss = { kind = \"bernoulli\", p = 0.0 }\n\
    duplicate_probability = 0.0\n\
    [rt]\nrecord = false\n";

/// Run the part; returns its Markdown paragraph.
pub fn run(quick: bool) -> String {
    match measure(if quick { 3.0 } else { 10.0 }) {
        Ok(s) => s,
        Err(e) => format!("not measured: {e}"),
    }
}

fn measure(seconds: f64) -> Result<String, String> {
    let mut cfg = RunConfig::load(Some(IDEAL_LINK)).map_err(|e| e.to_string())?;
    cfg.rt.rt.namespace = format!("teleop-bench-e2e-{}", std::process::id());
    let periods = (
        cfg.scenario.loops.master,
        cfg.scenario.loops.virtual_point,
        cfg.scenario.loops.backstepping,
    );
    let ns = cfg.rt.rt.namespace.clone();
    let done = Arc::new(AtomicBool::new(false));
    let d = done.clone();
    let listener = std::thread::spawn(move || -> Result<(Histogram, u64), String> {
        let node = open_node(&ns, "bench-e2e").map_err(|e| e.to_string())?;
        let mut sub = node
            .subscriber(&streams::UAV_ESTIMATE)
            .map_err(|e| e.to_string())?;
        let mut h = Histogram::new();
        let mut n = 0;
        while !d.load(Ordering::Relaxed) {
            while let Ok(Some(s)) = sub.receive() {
                if s.origin_t_ns > 0 && s.header.t_ns >= s.origin_t_ns {
                    h.record(s.header.t_ns - s.origin_t_ns);
                    n += 1;
                }
            }
            // 50 Hz samples, buffer 4: 20 ms sleeps lose none.
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok((h, n))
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
    let (h, n) = listener
        .join()
        .map_err(|_| "the listener panicked".to_string())??;
    let result = result?;
    if n == 0 {
        return Err("no command carried a haptic origin".into());
    }
    let ms = |ns: u64| ns as f64 / 1e6;
    let floor = (periods.0 + periods.1 + periods.2) * 1e3;
    let missed: u64 = result.loops.iter().map(|l| l.report.stats.missed).sum();
    Ok(format!(
        "Haptic sample → UAV command through `teleop run` with a zero-delay lossless link, {seconds:.0} s, \
         {n} commands: p50 {:.1} ms, p99 {:.1} ms, p99.9 {:.1} ms, max {:.1} ms. Sampling floor of the three \
         loops' grids (master {:.0} ms + virtual point {:.0} ms + flight {:.0} ms): up to {floor:.0} ms; \
         missed periods over all loops in the run: {missed}.",
        ms(h.p50()),
        ms(h.p99()),
        ms(h.p99_9()),
        ms(h.max()),
        periods.0 * 1e3,
        periods.1 * 1e3,
        periods.2 * 1e3,
    ))
}
