//! The cores' ticks are allocation-free: a counting global allocator sees
//! none across a run of each WMR core with packets, refusals, a session
//! switch and a bad reading.

use nalgebra::Vector2;
use teleop_alloc_count::{Counting, counted, installed};
use teleop_control::watchdog::WatchdogParams;
use teleop_control::wmr::{
    MasterToSlave, ObstacleForceParams, SlaveToMaster, WmrMasterParams, WmrMeasurement, WmrMode,
    WmrScaling, WmrSlaveParams,
};
use teleop_roles::Nanos;
use teleop_roles::wmr::{
    Incoming, Packets, StickReading, WmrLinkParams, WmrMasterCore, WmrMasterInputs, WmrSlaveCore,
    WmrSlaveInputs,
};

#[global_allocator]
static GLOBAL: Counting = Counting::SYSTEM;

#[test]
fn wmr_ticks_do_not_allocate() {
    assert!(installed(), "zero counted would prove nothing");
    let s = WmrScaling::default();
    let link = WmrLinkParams {
        send_period: Nanos(5_000_000),
        watchdog: WatchdogParams::default(),
        held_at_start: false,
    };
    let start = WmrMeasurement::default();
    for mode in WmrMode::ALL {
        let mut m = WmrMasterCore::new(
            mode,
            WmrMasterParams::default(),
            &s,
            Vector2::zeros(),
            link,
            Nanos::ZERO,
        )
        .unwrap();
        let mut sl = WmrSlaveCore::new(
            mode,
            WmrSlaveParams::default(),
            &s,
            &start,
            ObstacleForceParams::default(),
            link,
            Nanos(250_000_000),
            Nanos::ZERO,
        )
        .unwrap();
        let mut up: Packets<MasterToSlave> = Packets::new();
        let mut down: Packets<SlaveToMaster> = Packets::new();
        let (_, n) = counted(|| {
            for k in 0..2000u64 {
                let now = Nanos(k * 1_000_000);
                let bad = k % 97 == 0;
                let reading = (!bad).then_some(StickReading {
                    q: Vector2::new(0.01 * (k as f64 * 1e-3).sin(), 0.004),
                    q_dot: Vector2::zeros(),
                    reengage: k % 500 == 0,
                    released_at: (k % 700 == 0).then(|| Vector2::new(0.001, 0.0)),
                });
                let out = m.tick(
                    now,
                    &WmrMasterInputs {
                        reading,
                        packets: down,
                    },
                );
                down.clear();
                for p in out.sends.as_slice() {
                    // A replayed duplicate and, later, a new session.
                    let session = if k > 1000 { 2 } else { 1 };
                    up.push(Incoming {
                        session,
                        packet: *p,
                    });
                    up.push(Incoming {
                        session,
                        packet: *p,
                    });
                }
                if k % 2 == 0 {
                    let inputs = WmrSlaveInputs {
                        measurement: (k % 89 != 0).then_some(start),
                        ranges: (k % 50 == 0).then_some([1.0, 2.0, f64::NAN]),
                        packets: up,
                    };
                    let out = sl.tick(now, &inputs);
                    up.clear();
                    for p in out.sends.as_slice() {
                        down.push(Incoming {
                            session: 7,
                            packet: *p,
                        });
                    }
                }
            }
        });
        assert_eq!(n, 0, "{mode:?}");
        assert!(sl.counts().rejected > 0 && sl.peer().sessions().switches() == 1);
    }
}
