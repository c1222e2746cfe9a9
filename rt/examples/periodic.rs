//! A 1 kHz loop for 2 s pinned to CPU 1 at SCHED_FIFO 80 with memory
//! locked; prints the real-time report and the lateness/compute table.
//!
//! `cargo run --release -p teleop-rt --example periodic [-- SECONDS [CPU]]`

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use teleop_rt::{RtSettings, spawn_periodic};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().map_or(Ok(2.0), |s| s.parse())?;
    let cpu: usize = args.next().map_or(Ok(1), |s| s.parse())?;
    let cycles = (seconds * 1000.0).round() as u64;
    let settings = RtSettings {
        name: "periodic-1khz".into(),
        cpu: Some(cpu),
        priority: Some(80),
        lock_memory: true,
        prefault_stack_bytes: 256 * 1024,
        strict: false,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let handle = spawn_periodic(settings, Duration::from_millis(1), stop, move |tick| {
        // A little work, as a loop body would do.
        let mut x = tick.index as f64;
        for _ in 0..200 {
            x = std::hint::black_box(x.mul_add(1.000_001, 0.5));
        }
        if tick.index + 1 >= cycles {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    let report = handle.join().map_err(|_| "the loop thread panicked")??;
    println!("{report}");
    let s = &report.stats;
    println!(
        "periods {} = cycles {} + missed {}; lateness p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us",
        s.cycles + s.missed,
        s.cycles,
        s.missed,
        s.lateness.p50() as f64 / 1e3,
        s.lateness.p99() as f64 / 1e3,
        s.lateness.p99_9() as f64 / 1e3,
        s.lateness.max() as f64 / 1e3
    );
    Ok(())
}
