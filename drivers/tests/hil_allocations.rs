//! What the topic-backed simulated devices allocate per cycle, counted by
//! a global allocator (a thread-local count, so the fake plant's work and
//! other test threads do not count).
//!
//! - `read` allocates nothing, over hundreds of cycles with new samples,
//!   repeated samples, refused samples and empty drains.
//! - A refused `write` allocates nothing.
//! - Each published sample allocates exactly once: iceoryx2 0.10's
//!   `Publisher::loan_uninit` creates a small reference-counted state for
//!   every sample it loans (`ChunkMutSharedState::new`, 48 bytes), and its
//!   public API has no loan without it. The count is pinned so that any
//!   further allocation fails the test.
//! - The first cycle after a peer appears is excluded: iceoryx2 builds its
//!   connection to the new peer (tens of allocations, once per peer start).
#![cfg(feature = "hil")]

use nalgebra::Vector3;
use teleop_drivers::hil::{
    HapticOverTopics, HilHapticConfig, HilMocapConfig, HilUavConfig, MocapOverTopics,
    UavOverTopics, t_ns,
};
use teleop_drivers::{HapticDevice, Lifecycle, MotionCapture, Uav, UavCommand};
use teleop_topics::{HapticState, MocapSample, UavTruth, open_node, streams};

use teleop_alloc_count::{Counting, counted};

#[global_allocator]
static GLOBAL: Counting = Counting::SYSTEM;

fn namespace(name: &str) -> String {
    format!("teleop-test-{}-{name}", std::process::id())
}

/// What a run of cycles allocated.
#[derive(Debug, Default)]
struct Tally {
    read_allocations: u64,
    write_allocations: u64,
    published: u64,
    refused_reads: u64,
    refused_writes: u64,
}

#[test]
fn haptic_reads_allocate_nothing_and_writes_one_per_sample() {
    let ns = namespace("alloc-haptic");
    let node = open_node(&ns, "master").unwrap();
    let plant = open_node(&ns, "plant").unwrap();
    let mut dev = HapticOverTopics::new(&node, &HilHapticConfig::default()).unwrap();
    let mut state = plant.publisher(&streams::HAPTIC_STATE).unwrap();
    let mut force = plant.subscriber(&streams::HAPTIC_FORCE).unwrap();
    dev.configure().unwrap();
    dev.activate().unwrap();
    let mut tally = Tally::default();
    for k in 0..400u32 {
        let t = 100.0 + f64::from(k) * 1e-3;
        if k % 3 != 2 {
            let x = if k % 50 == 7 {
                f64::NAN
            } else {
                0.01 * (f64::from(k) * 0.1).sin()
            };
            let s = HapticState {
                position: [x, 0.0, 0.0],
                ..HapticState::default()
            };
            state.publish(t_ns(t), s).unwrap();
        }
        let fx = if k % 40 == 5 { f64::INFINITY } else { 0.5 };
        let (r, nr) = counted(|| dev.read(t, 1e-3));
        let (w, nw) = counted(|| dev.write(t, 1e-3, &Vector3::new(fx, 0.0, 0.0)));
        while force.receive().unwrap().is_some() {}
        if k == 0 {
            continue; // connection set-up
        }
        tally.read_allocations += nr;
        tally.write_allocations += nw;
        tally.published += u64::from(w.is_ok());
        tally.refused_reads += u64::from(r.is_err());
        tally.refused_writes += u64::from(w.is_err());
    }
    assert_eq!(tally.read_allocations, 0, "{tally:?}");
    assert_eq!(tally.write_allocations, tally.published, "{tally:?}");
    assert!(
        tally.refused_reads >= 8 && tally.refused_writes >= 9,
        "{tally:?}"
    );
}

#[test]
fn uav_reads_allocate_nothing_and_commands_one_per_sample() {
    let ns = namespace("alloc-uav");
    let node = open_node(&ns, "slave").unwrap();
    let plant = open_node(&ns, "plant").unwrap();
    let mut uav = UavOverTopics::new(&node, &HilUavConfig::default()).unwrap();
    let mut truth = plant.publisher(&streams::UAV_TRUTH).unwrap();
    let mut cmd = plant.subscriber(&streams::UAV_CMD).unwrap();
    uav.configure().unwrap();
    uav.activate().unwrap();
    let mut tally = Tally::default();
    for k in 0..300u32 {
        let t = 200.0 + f64::from(k) * 0.02;
        // Twenty 1 kHz truth samples per 50 Hz cycle, the last one NaN now and then.
        for j in 0..20u32 {
            let z = if k % 60 == 9 && j == 19 {
                f64::NAN
            } else {
                -1.0
            };
            let s = UavTruth {
                position: [0.0, 0.0, z],
                quaternion: [1.0, 0.0, 0.0, 0.0],
                ..UavTruth::default()
            };
            truth
                .publish(t_ns(t - 0.019 + f64::from(j) * 1e-3), s)
                .unwrap();
        }
        let command = UavCommand {
            thrust: if k % 45 == 3 { -1.0 } else { 6.9 },
            body_rates: Vector3::new(0.1, 0.0, -0.1),
            ..UavCommand::default()
        };
        let (r, nr) = counted(|| uav.read(t, 0.02));
        let (w, nw) = counted(|| uav.write(t, 0.02, &command));
        while cmd.receive().unwrap().is_some() {}
        if k == 0 {
            continue; // connection set-up
        }
        tally.read_allocations += nr;
        tally.write_allocations += nw;
        tally.published += u64::from(w.is_ok());
        tally.refused_reads += u64::from(r.is_err());
        tally.refused_writes += u64::from(w.is_err());
    }
    let (stop, n) = counted(|| uav.emergency_stop());
    stop.unwrap();
    tally.write_allocations += n;
    tally.published += 1;
    assert_eq!(tally.read_allocations, 0, "{tally:?}");
    assert_eq!(tally.write_allocations, tally.published, "{tally:?}");
    assert!(
        tally.refused_reads >= 4 && tally.refused_writes >= 6,
        "{tally:?}"
    );
}

#[test]
fn mocap_drains_allocate_nothing() {
    let ns = namespace("alloc-mocap");
    let node = open_node(&ns, "slave").unwrap();
    let plant = open_node(&ns, "plant").unwrap();
    let mut m = MocapOverTopics::new(&node, &HilMocapConfig::default()).unwrap();
    let mut frames = plant.publisher(&streams::UAV_MOCAP).unwrap();
    m.configure().unwrap();
    m.activate().unwrap();
    let (mut allocations, mut seen, mut refused) = (0, 0, 0);
    let mut frame = 0u64;
    for k in 0..300u32 {
        let t = 300.0 + f64::from(k) * 0.02;
        // Two 100 Hz frames per 50 Hz tick; every 25th tick one repeats
        // its predecessor's counter.
        for j in 0..2u32 {
            frame += 1;
            let delivered = t - 0.01 + f64::from(j) * 0.01;
            let counter = if k % 25 == 4 && j == 1 {
                frame - 1
            } else {
                frame
            };
            let s = MocapSample {
                frame: counter,
                t_capture_ns: t_ns(delivered - 0.2),
                position: [0.0, 0.0, -1.0],
                quaternion: [1.0, 0.0, 0.0, 0.0],
                ..MocapSample::default()
            };
            frames.publish(t_ns(delivered), s).unwrap();
        }
        let ((), n) = counted(|| {
            loop {
                match m.read(t, 0.02) {
                    Ok(Some(_)) => seen += 1,
                    Ok(None) => break,
                    Err(_) => refused += 1,
                }
            }
        });
        if k > 0 {
            allocations += n; // tick 0: connection set-up
        }
    }
    assert_eq!(allocations, 0, "mocap reads allocated {allocations} times");
    assert_eq!(
        (seen, refused),
        (588, 12),
        "every frame, duplicates refused"
    );
}
