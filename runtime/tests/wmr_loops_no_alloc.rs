//! The WMR loop bodies of `teleop run` never reach the system allocator
//! after start-up: the plant, the WMR master and the WMR slave, wired
//! through real iceoryx2 topics and the HIL drivers exactly as `teleop run
//! --scenario wmr_*` wires them, ticked for 1500 cycles after a warm-up
//! under a counting allocator around the runtime's [`PoolAllocator`], with
//! link receptions (a loss-free link) and sonar readings in the counted
//! cycles. As the UAV's `loops_no_alloc`: iceoryx2's per-sample `Arc` is
//! served by the armed pool, nothing else allocates.

use std::sync::Arc;

use teleop_alloc_count::{Counting, thread_allocations};

use teleop_rt::pool::{self, PoolAllocator};
use teleop_runtime::config::{AnyRunConfig, WmrRunConfig};
use teleop_runtime::link::session;
use teleop_runtime::run::link::{LinkPlan, RelaySet};
use teleop_runtime::run::wmr::roles;
use teleop_runtime::run::{Role, thread::RtLoop};
use teleop_topics::open_node;

#[global_allocator]
static GLOBAL: Counting<PoolAllocator> = Counting(PoolAllocator);

#[test]
fn every_wmr_loop_body_runs_without_allocating() {
    let ns = format!("teleop-test-{}-wmr-noalloc", std::process::id());
    let user = "[link.master_to_slave]\nloss = { kind = \"bernoulli\", p = 0.0 }\n\
                [link.slave_to_master]\nloss = { kind = \"bernoulli\", p = 0.0 }\n";
    let AnyRunConfig::Wmr(cfg) =
        AnyRunConfig::load(Some(user), Some("wmr_fig5_6_eight_short")).unwrap()
    else {
        panic!("not a WMR run")
    };
    let cfg: Arc<WmrRunConfig> = Arc::new(cfg);
    let node = open_node(&ns, "all").unwrap();
    let t0 = 1000.0;
    let seed = cfg.rt.rt.seed;
    let (up, down) = (
        session::seeded(seed, "master"),
        session::seeded(seed, "slave"),
    );
    let mut plant = roles::plant(cfg.clone(), 0.0)(&node, t0).unwrap();
    let mut master = roles::master(cfg.clone(), up)(&node, t0).unwrap();
    let mut slave = roles::slave(cfg.clone(), false, down)(&node, t0).unwrap();
    let mut relay = RelaySet::of_plan(&node, &LinkPlan::wmr(&cfg), Role::All).unwrap();
    pool::arm(4096).unwrap();
    let (mut in_plant, mut in_master, mut in_slave) = (0, 0, 0);
    let mut pool_counted = pool::PoolStats::default();
    let cycles = 3000; // 3 s at 1 kHz; the last 1.5 s are counted
    for k in 1..=cycles {
        let t = t0 + k as f64 * 1e-3;
        let counted = k > cycles / 2;
        relay.pump(t);
        let before = pool::stats();
        let a = thread_allocations();
        RtLoop::tick(&mut plant, t, 1e-3);
        let b = thread_allocations();
        RtLoop::tick(&mut master, t, 1e-3);
        let c = thread_allocations();
        if k % 2 == 0 {
            RtLoop::tick(&mut slave, t, 2e-3);
        }
        let d = thread_allocations();
        let after = pool::stats();
        if counted {
            pool_counted.served += after.served - before.served;
            pool_counted.fallbacks += after.fallbacks - before.fallbacks;
            pool_counted.large += after.large - before.large;
            in_plant += b - a;
            in_master += c - b;
            in_slave += d - c;
        }
    }
    // The counted cycles did real work: receptions both ways, sonar readings.
    let (m, s) = (master.summary(), slave.summary());
    assert!(m.accepted > 10, "{m:?}");
    assert!(s.accepted > 10, "{s:?}");
    assert!(s.counts.sonar_readings > 30, "{s:?}");
    let all = in_plant + in_master + in_slave;
    assert!(pool_counted.served > 3000, "{pool_counted:?}");
    assert_eq!(pool_counted.system(), 0, "{pool_counted:?}");
    assert_eq!(
        all,
        pool_counted.served,
        "allocations (plant, master, slave) = ({in_plant}, {in_master}, {in_slave}) over {} cycles: every one must be a pool block",
        cycles / 2
    );
}
