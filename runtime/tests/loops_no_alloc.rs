//! The loop bodies of `teleop run` never reach the system allocator after
//! start-up: the plant, master, virtual-point and flight loops, wired
//! through real iceoryx2 topics and the simulated drivers exactly as
//! `teleop run` wires them, are ticked for 1500 cycles after a warm-up
//! under a counting global allocator wrapped around the runtime's
//! [`PoolAllocator`]. The cycles include link receptions (session gate,
//! PSPM, the echoes and the round trips measured from them), mocap
//! frames, commands and state publications (the link relay, a normal
//! thread in a run, is pumped between the cycles, outside the counts).
//!
//! Their own code allocates nothing; iceoryx2 0.10 allocates one 48-byte
//! `Arc` per loaned sample, which the armed pool serves (counted apart:
//! the test shows the pool is really exercised, and that without it those
//! calls would have reached `malloc`).

use std::sync::Arc;

use teleop_alloc_count::{Counting, thread_allocations};

use teleop_rt::pool::{self, PoolAllocator};
use teleop_runtime::config::RunConfig;
use teleop_runtime::link::session;
use teleop_runtime::run::{Role, link, roles};
use teleop_topics::open_node;

#[global_allocator]
static GLOBAL: Counting<PoolAllocator> = Counting(PoolAllocator);

fn count() -> u64 {
    thread_allocations()
}

#[test]
fn every_loop_body_runs_without_allocating() {
    let ns = format!("teleop-test-{}-noalloc", std::process::id());
    // A link without loss so that receptions happen in the counted cycles.
    let user = "[link.master_to_slave]\nloss = { kind = \"bernoulli\", p = 0.0 }\n\
                [link.slave_to_master]\nloss = { kind = \"bernoulli\", p = 0.0 }\n";
    let cfg = Arc::new(RunConfig::load(Some(user)).unwrap());
    let node = open_node(&ns, "all").unwrap();
    let t0 = 1000.0;
    let mut plant = roles::plant(cfg.clone())(&node, t0).unwrap();
    // Sessions from the seed: this test runs on simulated time.
    let seed = cfg.rt.rt.seed;
    let (up, down) = (
        session::seeded(seed, "master"),
        session::seeded(seed, "slave"),
    );
    let mut master = roles::master(cfg.clone(), up)(&node, t0).unwrap();
    let mut vp = roles::virtual_point(cfg.clone(), false, down)(&node, t0).unwrap();
    let mut flight = roles::flight(cfg.clone())(&node, t0).unwrap();
    // The link relay is not a real-time loop (it runs on its own thread on
    // the normal scheduler); it is pumped here, outside the counts.
    let mut relay = link::RelaySet::new(&node, &cfg, Role::All).unwrap();
    pool::arm(4096).unwrap();
    let (mut in_plant, mut in_master, mut in_vp, mut in_flight) = (0, 0, 0, 0);
    let mut pool_counted = pool::PoolStats::default();
    let cycles = 3000; // 3 s at 1 kHz; the last 1.5 s are counted
    for k in 1..=cycles {
        let t = t0 + k as f64 * 1e-3;
        let counted = k > cycles / 2;
        relay.pump(t);
        let before = pool::stats();
        let a = count();
        plant.tick(t);
        let b = count();
        master.tick(t, 1e-3);
        let c = count();
        if k % 10 == 0 {
            vp.tick(t);
        }
        let d = count();
        if k % 20 == 0 {
            flight.tick(t, 0.02);
        }
        let e = count();
        let after = pool::stats();
        if counted {
            pool_counted.served += after.served - before.served;
            pool_counted.fallbacks += after.fallbacks - before.fallbacks;
            pool_counted.large += after.large - before.large;
            in_plant += b - a;
            in_master += c - b;
            in_vp += d - c;
            in_flight += e - d;
        }
    }
    // A 250-period stall is integrated for at most MAX_CATCH_UP periods in
    // one tick; the rest is dropped and counted.
    let stalled = plant.counts().dropped_steps;
    plant.tick(t0 + (cycles + 250) as f64 * 1e-3);
    assert_eq!(
        plant.counts().dropped_steps - stalled,
        250 - teleop_runtime::loops::plant::MAX_CATCH_UP
    );
    // The counted cycles did real work.
    assert!(master.counts().core.accepted > 10, "{:?}", master.counts());
    assert!(vp.counts().core.accepted > 10, "{:?}", vp.counts());
    // ... sessions and echoes included: both sides measured round trips.
    assert!(master.link().round_trip.count() > 10, "{:?}", master.link());
    assert!(vp.link().round_trip.count() > 10, "{:?}", vp.link());
    assert!(flight.counts().core.frames > 100, "{:?}", flight.counts());
    let all = in_plant + in_master + in_vp + in_flight;
    // iceoryx2's per-sample Arc is real (about one per publication: the
    // plant publishes 2-3 samples per cycle) and the pool served all of it.
    assert!(pool_counted.served > 3000, "{pool_counted:?}");
    assert_eq!(pool_counted.system(), 0, "{pool_counted:?}");
    assert_eq!(
        all,
        pool_counted.served,
        "allocations (plant, master, virtual point, flight) = ({in_plant}, {in_master}, {in_vp}, {in_flight}) over {} cycles: every one must be a pool block",
        cycles / 2
    );
}
