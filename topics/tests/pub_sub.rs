//! The typed streams over real iceoryx2 shared memory: stamping, newest-
//! only reads, gap accounting under safe overflow, restarts, wake-ups.

use std::time::Duration;

use teleop_topics::{HapticState, Settings, Stamped, Topic, UpSample, open_node, streams};

fn namespace(test: &str) -> String {
    format!("teleop-test-{}-{test}", std::process::id())
}

#[test]
fn samples_are_numbered_and_latest_takes_the_newest() {
    let ns = namespace("latest");
    let node = open_node(&ns, "t").unwrap();
    let mut p = node.publisher(&streams::HAPTIC_STATE).unwrap();
    let mut s = node.subscriber(&streams::HAPTIC_STATE).unwrap();
    assert_eq!(s.latest().unwrap(), None);
    for i in 0..3 {
        let v = HapticState {
            position: [f64::from(i), 0.0, 0.0],
            ..Default::default()
        };
        assert_eq!(p.publish(100 + i as u64, v).unwrap(), i as u64 + 1);
    }
    let newest = s.latest().unwrap().unwrap();
    assert_eq!(newest.header().seq, 3);
    assert_eq!(newest.header().t_ns, 102);
    assert_eq!(newest.position[0], 2.0);
    assert_eq!(s.latest().unwrap(), None, "nothing new after the drain");
    assert_eq!(s.stats().received, 3);
    assert_eq!(s.stats().gaps, 0);
}

#[test]
fn overflow_drops_the_oldest_and_the_gap_is_counted() {
    let ns = namespace("overflow");
    let node = open_node(&ns, "t").unwrap();
    let mut p = node.publisher(&streams::MASTER_TO_SLAVE).unwrap();
    let mut s = node.subscriber(&streams::MASTER_TO_SLAVE).unwrap();
    let buffer = streams::MASTER_TO_SLAVE.settings.buffer as u64;
    for _ in 0..buffer + 10 {
        p.publish(1, UpSample::default()).unwrap();
    }
    let mut seqs = Vec::new();
    while let Some(v) = s.receive().unwrap() {
        seqs.push(v.header.seq);
    }
    assert_eq!(
        seqs.len() as u64,
        buffer,
        "the buffer holds `buffer` samples"
    );
    assert_eq!(*seqs.last().unwrap(), buffer + 10, "the newest survives");
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "in order");
    // The first sample seen starts the count; later jumps are gaps.
    p.publish(1, UpSample::default()).unwrap();
    p.publish(1, UpSample::default()).unwrap();
    s.receive().unwrap();
    assert_eq!(s.stats().gaps, 0);
}

#[test]
fn a_restarted_publisher_is_seen_as_a_restart_not_as_stale() {
    let ns = namespace("restart");
    let node = open_node(&ns, "t").unwrap();
    let mut s = node.subscriber(&streams::UAV_CMD).unwrap();
    {
        let mut p = node.publisher(&streams::UAV_CMD).unwrap();
        for _ in 0..5 {
            p.publish(1, Default::default()).unwrap();
        }
        s.latest().unwrap();
    }
    let mut p = node.publisher(&streams::UAV_CMD).unwrap();
    p.publish(2, Default::default()).unwrap();
    assert_eq!(s.latest().unwrap().unwrap().header.seq, 1);
    assert_eq!(s.stats().restarts, 1);
    assert_eq!(s.stats().out_of_order, 0);
    // A third publisher whose first samples this subscriber missed (its
    // buffer of 4 overflowed: it sees 3-6 of 6, after 8 of the second
    // publisher): still a restart, not 4 samples out of order.
    for _ in 0..7 {
        p.publish(2, Default::default()).unwrap();
    }
    assert_eq!(s.latest().unwrap().unwrap().header.seq, 8);
    drop(p);
    let mut p = node.publisher(&streams::UAV_CMD).unwrap();
    for _ in 0..6 {
        p.publish(3, Default::default()).unwrap();
    }
    assert_eq!(s.receive().unwrap().unwrap().header.seq, 3);
    assert_eq!(s.latest().unwrap().unwrap().header.seq, 6);
    assert_eq!(s.stats().restarts, 2);
    assert_eq!(s.stats().out_of_order, 0);
}

#[test]
fn a_single_publisher_stream_refuses_a_second_publisher_by_name() {
    let ns = namespace("second");
    let node = open_node(&ns, "t").unwrap();
    let _p = node.publisher(&streams::HAPTIC_FORCE).unwrap();
    let e = node.publisher(&streams::HAPTIC_FORCE).unwrap_err();
    assert!(e.to_string().contains("haptic/force"), "{e}");
}

#[test]
fn incompatible_settings_are_an_error_naming_the_topic() {
    let ns = namespace("settings");
    let node = open_node(&ns, "t").unwrap();
    let _p = node.publisher(&streams::VP_STATE).unwrap();
    let wrong: Topic<teleop_topics::VpState> = Topic::new(
        "vp/state",
        Settings {
            max_publishers: 4,
            ..streams::VP_STATE.settings
        },
    );
    let e = node.subscriber(&wrong).unwrap_err();
    assert!(e.to_string().contains("vp/state"), "{e}");
}

#[test]
fn a_listener_sleeps_until_woken() {
    let ns = namespace("wake");
    let node = open_node(&ns, "t").unwrap();
    let listener = node.wake_listener("vp/state").unwrap();
    let wake = node.wake("vp/state").unwrap();
    assert_eq!(listener.wait(Duration::from_millis(1)).unwrap(), 0);
    wake.notify().unwrap();
    assert!(listener.wait(Duration::from_secs(5)).unwrap() >= 1);
}
