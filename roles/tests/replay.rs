//! Record and replay of the WMR cores: a recorded run replays byte for
//! byte through fresh cores, and an altered input differs at its tick.

use nalgebra::Vector2;
use teleop_control::watchdog::WatchdogParams;
use teleop_control::wmr::{
    MasterToSlave, ObstacleForceParams, SlaveToMaster, WmrMasterParams, WmrMeasurement, WmrMode,
    WmrScaling, WmrSlaveParams,
};
use teleop_roles::Nanos;
use teleop_roles::record::{Reader, Record, Writer};
use teleop_roles::tape::{CoreTape, ReplayMismatch, replay};
use teleop_roles::wmr::{
    Incoming, Packets, StickReading, WmrLinkParams, WmrMasterCore, WmrMasterInputs, WmrSlaveCore,
    WmrSlaveInputs,
};

const MODE: WmrMode = WmrMode::DynamicHeading;

fn link() -> WmrLinkParams {
    WmrLinkParams {
        send_period: Nanos(5_000_000),
        watchdog: WatchdogParams::default(),
        held_at_start: false,
    }
}

fn master() -> WmrMasterCore {
    let s = WmrScaling::default();
    WmrMasterCore::new(
        MODE,
        WmrMasterParams::default(),
        &s,
        Vector2::zeros(),
        link(),
        Nanos::ZERO,
    )
    .unwrap()
}

fn slave() -> WmrSlaveCore {
    let s = WmrScaling::default();
    WmrSlaveCore::new(
        MODE,
        WmrSlaveParams::default(),
        &s,
        &WmrMeasurement::default(),
        ObstacleForceParams::default(),
        link(),
        Nanos(250_000_000),
        Nanos::ZERO,
    )
    .unwrap()
}

/// Two seconds of both cores on a link of 20 ms, a robot that turns as
/// commanded (crudely), recorded.
fn recorded() -> (CoreTape, CoreTape) {
    let (mut m, mut s) = (master(), slave());
    let (mut mt, mut st) = (
        CoreTape::of::<WmrMasterCore>(),
        CoreTape::of::<WmrSlaveCore>(),
    );
    let mut up: Vec<(u64, MasterToSlave)> = Vec::new();
    let mut down: Vec<(u64, SlaveToMaster)> = Vec::new();
    let mut robot = WmrMeasurement::default();
    for k in 0..2000u64 {
        let now = Nanos(k * 1_000_000);
        let packets: Packets<SlaveToMaster> = due(&mut down, k)
            .into_iter()
            .map(|packet| Incoming { session: 9, packet })
            .collect();
        let t = k as f64 * 1e-3;
        let inputs = WmrMasterInputs {
            reading: Some(StickReading {
                q: Vector2::new(0.02 * t.sin(), 0.01 * (2.0 * t).cos()),
                q_dot: Vector2::new(0.02 * t.cos(), -0.02 * (2.0 * t).sin()),
                reengage: false,
                released_at: None,
            }),
            packets,
        };
        let out = m.tick(now, &inputs);
        mt.record::<WmrMasterCore>(now, &inputs, &out);
        up.extend(out.sends.as_slice().iter().map(|p| (k + 20, *p)));
        if k % 2 == 0 {
            let packets: Packets<MasterToSlave> = due(&mut up, k)
                .into_iter()
                .map(|packet| Incoming { session: 4, packet })
                .collect();
            let inputs = WmrSlaveInputs {
                measurement: Some(robot),
                ranges: (k % 50 == 0).then_some([0.8, 1.5, 2.5]),
                packets,
            };
            let out = s.tick(now, &inputs);
            st.record::<WmrSlaveCore>(now, &inputs, &out);
            let u = out.command.value();
            robot.nu += 0.002 * u[0];
            robot.omega += 0.002 * u[1];
            robot.phi += 0.002 * robot.omega;
            down.extend(out.sends.as_slice().iter().map(|p| (k + 20, *p)));
        }
    }
    (mt, st)
}

/// The packets of `v` due by tick `k`, taken out.
fn due<P>(v: &mut Vec<(u64, P)>, k: u64) -> Vec<P> {
    let (now, rest): (Vec<_>, Vec<_>) = v.drain(..).partition(|(at, _)| *at <= k);
    *v = rest;
    now.into_iter().map(|(_, p)| p).collect()
}

fn frames(t: &CoreTape) -> impl Iterator<Item = &[u8]> {
    t.frames.iter().map(Vec::as_slice)
}

#[test]
fn a_recorded_run_replays_byte_for_byte() {
    let (mt, st) = recorded();
    assert_eq!(replay(&mut master(), frames(&mt)), Ok(2000));
    assert_eq!(replay(&mut slave(), frames(&st)), Ok(1000));
    assert_eq!((mt.role, st.role), ("wmr_master", "wmr_slave"));
}

/// The device position of tick 1234 moved by 1 µm: the replay differs at
/// that very tick (the force, the state), not before.
#[test]
fn an_altered_input_differs_at_its_tick() {
    let (mut mt, _) = recorded();
    let frame = &mut mt.frames[1234];
    let mut r = Reader::new(frame);
    let now = Nanos::take(&mut r).unwrap();
    let mut inputs = WmrMasterInputs::take(&mut r).unwrap();
    let outputs = teleop_roles::wmr::WmrMasterOutputs::take(&mut r).unwrap();
    inputs.reading.as_mut().unwrap().q.x += 1e-6;
    let mut buf = [0u8; 4096];
    let mut w = Writer::new(&mut buf);
    now.put(&mut w).unwrap();
    inputs.put(&mut w).unwrap();
    outputs.put(&mut w).unwrap();
    let n = w.len();
    *frame = buf[..n].to_vec();
    match replay(&mut master(), frames(&mt)) {
        Err(ReplayMismatch::Differs { tick, .. }) => assert_eq!(tick, 1234),
        other => panic!("expected a mismatch at tick 1234, got {other:?}"),
    }
    // A truncated frame is named, not replayed.
    mt.frames[10].pop();
    assert!(matches!(
        replay(&mut master(), frames(&mt)),
        Err(ReplayMismatch::Bad { tick: 10, .. })
    ));
}
