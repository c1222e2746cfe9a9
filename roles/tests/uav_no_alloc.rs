//! The UAV roles' ticks never allocate: the haptic master, the virtual
//! environment and the flight role, fed each other's outputs in a closed
//! loop (the master's `q(k)` to the virtual environment, its `y(k)` back,
//! its trajectory to the flight role, the flight role's estimate to the
//! virtual environment), with receptions, sessions, motion-capture frames
//! and commands in the counted ticks.

use nalgebra::{Rotation3, Vector3};
use teleop_alloc_count::{Counting, counted};
use teleop_control::master::HapticParams;
use teleop_control::uav::{BacksteppingParams, EstimatorParams};
use teleop_control::virtual_point::VirtualPointParams;
use teleop_control::watchdog::WatchdogParams;
use teleop_roles::Nanos;
use teleop_roles::uav::flight::MocapFrame;
use teleop_roles::uav::master::{Feedback, HapticSample};
use teleop_roles::uav::virtual_environment::UpPacket;
use teleop_roles::uav::{
    Flight, FlightInputs, Master, MasterInputs, VeInputs, VeSettings, VirtualEnvironment,
};

#[global_allocator]
static GLOBAL: Counting = Counting::SYSTEM;

const MS: u64 = 1_000_000;

#[test]
fn the_uav_ticks_do_not_allocate() {
    let start = Vector3::new(0.0, 0.0, -1.0);
    let mut master = Master::new(
        HapticParams::default(),
        Vector3::zeros(),
        WatchdogParams::default(),
        Nanos(5 * MS),
        10.0,
        Nanos::ZERO,
    )
    .unwrap();
    let settings = VeSettings {
        virtual_point: VirtualPointParams::default(),
        watchdog: WatchdogParams::default(),
        start,
        period: Nanos(10 * MS),
        send_period: Nanos(5 * MS),
        landing_speed: 0.2,
        ground_z: 0.0,
        start_held: false,
    };
    let mut ve = VirtualEnvironment::new(&settings, Nanos::ZERO).unwrap();
    let mut flight = Flight::new(
        BacksteppingParams::default(),
        EstimatorParams::default(),
        Nanos::ZERO,
    )
    .unwrap();
    let (mut m_in, mut ve_in, mut f_in) = (
        MasterInputs::default(),
        VeInputs::default(),
        FlightInputs::default(),
    );
    let (mut up_seq, mut down_seq) = (0u64, 0u64);
    let mut allocations = 0;
    let mut work = (0, 0, 0);
    for k in 1..=4000u64 {
        let now = Nanos(k * MS);
        let x = 0.01 * (k as f64 * 1e-3).sin();
        m_in.dt = Nanos(MS);
        m_in.reading = Some(HapticSample {
            t: now,
            position: Vector3::new(x, 0.0, 0.0),
            velocity: Vector3::zeros(),
            ..Default::default()
        });
        let (m_out, n) = counted(|| master.tick(now, &m_in));
        m_in.feedback.clear();
        for _ in 0..m_out.sends {
            up_seq += 1;
            ve_in.packets.push(UpPacket {
                session: 1,
                seq: up_seq,
                origin_t: m_out.send.origin_t,
                sample: m_out.send.q,
                reengage: m_out.send.reengage,
            });
        }
        let mut counted_here = n;
        if k.is_multiple_of(10) {
            let (ve_out, n) = counted(|| ve.tick(now, &ve_in));
            counted_here += n;
            ve_in.packets.clear();
            ve_in.estimate = None;
            for _ in 0..ve_out.sends {
                down_seq += 1;
                m_in.feedback.push(Feedback {
                    session: 2,
                    seq: down_seq,
                    sample: ve_out.state.feedback,
                });
            }
            f_in.desired = Some(ve_out.state.desired_at(now));
            f_in.frames.push(MocapFrame {
                t: now,
                position: start,
                attitude: Rotation3::identity(),
            });
        }
        if k.is_multiple_of(20) {
            f_in.dt = Nanos(20 * MS);
            let (f_out, n) = counted(|| flight.tick(now, &f_in));
            counted_here += n;
            f_in.frames.clear();
            ve_in.estimate = Some(f_out.estimate.at(now));
        }
        if k > 2000 {
            allocations += counted_here;
        }
        work = (
            master.counts().accepted,
            ve.counts().accepted,
            flight.counts().frames,
        );
    }
    assert!(
        work.0 > 100 && work.1 > 100 && work.2 > 100,
        "the ticks did real work: {work:?}"
    );
    assert_eq!(allocations, 0);
}
