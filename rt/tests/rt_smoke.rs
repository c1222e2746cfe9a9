//! A real 1 kHz loop on a real-time thread for about 200 ms. Asserts logic
//! and counters only (this machine's timing is noisy): every period is
//! either a cycle or a miss, and the report says what became of each
//! real-time setting.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use teleop_rt::{LoopError, Outcome, Refusal, RtSettings, apply, spawn_periodic};

#[test]
fn a_1khz_loop_accounts_for_every_period_and_reports_its_settings() {
    let settings = RtSettings {
        name: "smoke-1khz".into(),
        cpu: Some(0),
        priority: Some(80),
        lock_memory: true,
        prefault_stack_bytes: 256 * 1024,
        strict: false,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let mut last_index = None;
    let handle = spawn_periodic(settings, Duration::from_millis(1), stop, move |tick| {
        // Indices strictly increase and skip exactly the missed periods.
        if let Some(prev) = last_index {
            assert_eq!(tick.index, prev + 1 + tick.missed);
        }
        last_index = Some(tick.index);
        if tick.index >= 199 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    let report = handle.join().unwrap().unwrap();
    println!("{report}");
    let s = &report.stats;
    // The last tick had index >= 199; every index up to it was a cycle or a
    // miss, so cycles + missed == last index + 1.
    assert!(s.cycles >= 1);
    assert!((200..=400).contains(&(s.cycles + s.missed)), "{s:?}");
    let by_time = report.elapsed_ns / report.period_ns;
    assert!(
        (s.cycles + s.missed) as f64 >= 0.5 * by_time as f64
            && (s.cycles + s.missed) as f64 <= 2.0 * by_time as f64 + 2.0,
        "cycles {} + missed {} vs elapsed/period {by_time}",
        s.cycles,
        s.missed
    );
    assert_eq!(s.lateness.count(), s.cycles);
    assert_eq!(s.compute.count(), s.cycles);
    for o in [report.rt.affinity, report.rt.fifo, report.rt.mlock] {
        assert_ne!(o, Outcome::NotRequested, "every setting was asked for");
    }
    assert_eq!(report.rt.prefaulted_stack_bytes, 256 * 1024);
    assert!(report.steal.is_ok(), "{:?}", report.steal);
}

#[test]
fn the_stop_flag_ends_the_loop() {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let handle = spawn_periodic(
        RtSettings::unprivileged("smoke-stop"),
        Duration::from_millis(1),
        stop,
        move |tick| {
            if tick.index == 20 {
                flag.store(true, Ordering::Relaxed);
            }
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    let report = handle.join().unwrap().unwrap();
    assert_eq!(report.stats.cycles + report.stats.missed, 21);
    assert_eq!(report.rt.fifo, Outcome::NotRequested);
}

#[test]
fn a_strict_refusal_is_an_error_and_a_lax_one_a_report_line() {
    let bad = RtSettings {
        priority: Some(120),
        ..RtSettings::unprivileged("smoke-bad")
    };
    let handle = spawn_periodic(
        RtSettings {
            strict: true,
            ..bad.clone()
        },
        Duration::from_millis(1),
        Arc::new(AtomicBool::new(false)),
        |_| ControlFlow::Break(()),
    )
    .unwrap();
    assert_eq!(
        handle.join().unwrap().unwrap_err(),
        LoopError::Rt(Refusal::FifoPriority { priority: 120 })
    );
    // Lax: reported, and the calling thread is left as it was.
    let report = std::thread::spawn(move || apply(&bad).unwrap())
        .join()
        .unwrap();
    assert_eq!(
        report.fifo,
        Outcome::Refused(Refusal::FifoPriority { priority: 120 })
    );
    assert_eq!(report.refusals().count(), 1);
    assert!(
        report
            .to_string()
            .contains("SCHED_FIFO priority 120 refused")
    );
}

#[test]
fn a_missing_cpu_is_refused_plainly() {
    let report = std::thread::spawn(|| {
        apply(&RtSettings {
            cpu: Some(4096),
            ..RtSettings::unprivileged("smoke-cpu")
        })
        .unwrap()
    })
    .join()
    .unwrap();
    assert_eq!(
        report.affinity,
        Outcome::Refused(Refusal::Affinity { cpu: 4096 })
    );
    assert!(report.to_string().contains("pinning to CPU 4096 refused"));
}

#[test]
fn eperm_explains_the_cgroup_budget() {
    let r = Refusal::Fifo {
        priority: 80,
        errno: libc::EPERM,
    };
    assert_eq!(
        r.to_string(),
        "SCHED_FIFO priority 80 refused: EPERM (no privilege or a cgroup without RT budget: \
         see cpu.rt_runtime_us)"
    );
}
