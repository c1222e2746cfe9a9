//! Every control step is allocation-free: a counting global allocator sees
//! zero allocations across hundreds of iterations of each law, including
//! receptions, modulations, refusals and non-finite inputs.

use teleop_alloc_count::{Counting, counted, installed};

use nalgebra::{Rotation3, Vector1, Vector2, Vector3};
use teleop_control::master::{HapticMaster, HapticParams};
use teleop_control::pspm::{FirstOrderPspm, Pspm, PspmParams};
use teleop_control::uav::{
    Backstepping, BacksteppingParams, EstimatorParams, MocapEstimator, UavState,
};
use teleop_control::virtual_point::{Obstacle, Obstacles, VirtualPoint, VirtualPointParams};
use teleop_control::wmr::{
    WmrMaster, WmrMasterParams, WmrMeasurement, WmrMode, WmrScaling, WmrSlave, WmrSlaveParams,
};

#[global_allocator]
static GLOBAL: Counting = Counting::SYSTEM;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    counted(f).1
}

#[test]
fn the_counter_sees_an_allocation() {
    assert!(installed(), "zero counted would prove nothing");
}

fn wave(i: usize) -> f64 {
    ((i as f64) * 0.37).sin()
}

#[test]
fn pspm_steps_do_not_allocate() {
    let mut p = Pspm::new(
        Vector3::repeat(40.0),
        Vector3::repeat(2.0),
        Vector3::repeat(20.0),
        PspmParams::default(),
        Vector3::zeros(),
    )
    .unwrap();
    let mut f =
        FirstOrderPspm::new(Vector1::new(3.0), PspmParams::default(), Vector1::new(0.0)).unwrap();
    let n = allocations(|| {
        for i in 0..500 {
            let x = Vector3::repeat(0.01 * wave(i));
            p.observe(&x, &Vector3::repeat(0.1 * wave(i + 3)));
            if i % 7 == 0 {
                let _ = p.receive(
                    i as u64 / 7,
                    &x,
                    &Vector3::repeat(0.05 * wave(i + 1)),
                    0.001,
                );
                let _ = p.receive(0, &x, &Vector3::zeros(), 0.0); // stale
                let _ = p.receive(u64::MAX, &x, &Vector3::repeat(f64::NAN), 0.0); // malformed
                let _ = f.receive(
                    i as u64,
                    &Vector1::new(wave(i)),
                    &Vector1::new(wave(i + 5)),
                    0.0,
                );
            }
            let _ = p.take_outgoing_energy();
        }
    });
    assert_eq!(n, 0, "PSPM allocated {n} times");
}

#[test]
fn master_wmr_and_uav_steps_do_not_allocate() {
    let mut haptic = HapticMaster::new(HapticParams::default(), Vector3::zeros()).unwrap();
    let scaling = WmrScaling::default();
    let modes = [
        WmrMode::DynamicHeading,
        WmrMode::DynamicRate,
        WmrMode::KinematicHeading,
        WmrMode::KinematicRate,
    ];
    let mut masters: Vec<WmrMaster> = modes
        .iter()
        .map(|m| {
            WmrMaster::new(*m, WmrMasterParams::default(), &scaling, Vector2::zeros()).unwrap()
        })
        .collect();
    let start = WmrMeasurement {
        nu: 0.0,
        omega: 0.0,
        phi: 0.0,
    };
    let mut slaves: Vec<WmrSlave> = modes
        .iter()
        .map(|m| WmrSlave::new(*m, WmrSlaveParams::default(), &scaling, &start).unwrap())
        .collect();
    let mut bs = Backstepping::new(
        BacksteppingParams::default(),
        BacksteppingParams::default().hover_thrust(),
    )
    .unwrap();
    let mut est = MocapEstimator::new(EstimatorParams::default()).unwrap();
    let obstacles = Obstacles::from_slice(&[Obstacle {
        center: [0.0, 1.5, -1.0],
        mu: 0.3,
        d: 0.8,
        k: 0.02,
    }])
    .unwrap();
    let mut vp = VirtualPoint::new(
        VirtualPointParams {
            obstacles,
            ..Default::default()
        },
        Vector3::new(0.0, 0.0, -1.0),
    )
    .unwrap();
    let n = allocations(|| {
        for i in 0..400 {
            let q3 = Vector3::new(0.02 * wave(i), 0.03, 0.01 * wave(i + 2));
            if i % 9 == 0 {
                let _ = haptic.receive(i as u64, &Vector3::repeat(0.02 * wave(i + 4)), &q3);
            }
            let _ = haptic.step(1e-3, &q3, &Vector3::repeat(0.01 * wave(i + 1)));
            let _ = haptic.step(1e-3, &Vector3::repeat(f64::NAN), &Vector3::zeros());
            let q2 = Vector2::new(0.02 * wave(i), 0.01 * wave(i + 7));
            let state = WmrMeasurement {
                nu: 0.3 * wave(i),
                omega: 0.2 * wave(i + 1),
                phi: 0.1 * wave(i + 2),
            };
            for (m, s) in masters.iter_mut().zip(slaves.iter_mut()) {
                if i % 11 == 0 {
                    let down = s.packet();
                    let up = m.packet();
                    let _ = m.receive(&down, &q2);
                    let _ = s.receive(&up, &state);
                }
                let _ = m.step(1e-3, &q2, &Vector2::repeat(0.01));
                let _ = s.step(2e-3, &state, &Vector2::new(-1.0, 0.1));
            }
            let t = i as f64 * 0.01;
            let out = vp.step(0.01, &q3);
            est.frame(t - 0.2, &out.p, &Rotation3::identity());
            let s = est.estimate(t).unwrap_or(UavState {
                position: out.p,
                velocity: Vector3::zeros(),
                attitude: Rotation3::identity(),
            });
            let cmd = bs.step(0.02, &s, &out.trajectory());
            est.command(t, cmd.thrust, &cmd.body_rates);
            let _ = vp.feedback(&s.velocity);
        }
    });
    assert_eq!(n, 0, "a loop step allocated {n} times");
}
