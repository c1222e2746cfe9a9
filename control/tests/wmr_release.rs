//! [`WmrMaster::release`]: the device pushes the laws' force (3.6), (3.8)
//! from `q0` to `x` and nothing from `x` to `q1` (its amplifier let go of
//! a stale force). With the release booked, each axis' books (springs plus
//! the PSPM's pending dissipation) change by exactly minus the work the
//! device did; without it they miss the force they believed held from `x`
//! (the failing counterpart, shown in the same test). As the 3-DOF
//! master's `release_books_the_zero_force_exactly`.

use nalgebra::Vector2;
use teleop_control::master::ReservoirParams;
use teleop_control::wmr::{
    PacketFlags, SlaveToMaster, WmrMaster, WmrMasterParams, WmrMode, WmrScaling,
};

fn books(m: &WmrMaster, q: &Vector2<f64>) -> [f64; 2] {
    let s = m.spring_energy(q);
    let p = m.pspm();
    [
        s[0] + p[0].pending_dissipation(),
        s[1] + p[1].pending_dissipation(),
    ]
}

#[test]
fn release_books_the_zero_force_exactly_on_both_axes_in_every_mode() {
    let params = WmrMasterParams {
        reservoir: [ReservoirParams::full(100.0); 2],
        ..Default::default()
    };
    let s = WmrScaling::default();
    let (q0, x, q1) = (
        Vector2::new(0.01, -0.02),
        Vector2::new(0.013, -0.018),
        Vector2::new(0.02, -0.01),
    );
    let v0 = Vector2::new(0.3, 0.2);
    for mode in WmrMode::ALL {
        for released in [true, false] {
            let mut m = WmrMaster::new(mode, params, &s, Vector2::zeros()).unwrap();
            let y = SlaveToMaster {
                seq: 1,
                signal: [0.004, 0.002],
                energy: 0.0,
                flags: PacketFlags::new(mode, false),
            };
            assert!(m.receive(&y, &q0).is_ok(), "{mode:?}");
            let tau = m.step(1e-3, &q0, &v0).force;
            let before = books(&m, &q0);
            if released {
                m.release(&x);
            }
            m.step(1e-3, &q1, &Vector2::zeros());
            let after = books(&m, &q1);
            for i in 0..2 {
                let work = tau[i] * (x[i] - q0[i]);
                let change = after[i] - before[i];
                if released {
                    assert!(
                        (change + work).abs() < 1e-15,
                        "{mode:?} axis {i}: {change} vs {}",
                        -work
                    );
                } else {
                    let missed = tau[i] * (q1[i] - x[i]);
                    assert!((change + work + missed).abs() < 1e-15, "{mode:?} axis {i}");
                    assert!(missed.abs() > 1e-4, "the fault must show: {missed}");
                }
            }
        }
    }
    // At the last sample (the loop's own safe state): the held stretch is
    // empty, the rest is booked as no force.
    let mut m = WmrMaster::new(WmrMode::DynamicHeading, params, &s, Vector2::zeros()).unwrap();
    m.step(1e-3, &q0, &v0);
    let before = books(&m, &q0);
    m.release(&q0);
    m.release(&q0);
    m.step(1e-3, &q1, &Vector2::zeros());
    let after = books(&m, &q1);
    for i in 0..2 {
        assert!((after[i] - before[i]).abs() < 1e-15, "axis {i}");
    }
}
