//! The real-time pool allocator: small blocks come from the armed thread's
//! pool, are reused after a free, return to their owner when freed by
//! another thread, and an exhausted pool falls back to the system (and
//! says so).

use teleop_rt::pool::{self, ArmError, BLOCK, PoolAllocator};

#[global_allocator]
static GLOBAL: PoolAllocator = PoolAllocator;

#[test]
fn small_blocks_come_from_the_pool_and_are_reused() {
    std::thread::spawn(|| {
        pool::arm(8).unwrap();
        assert_eq!(pool::arm(8), Err(ArmError::AlreadyArmed));
        let a = Box::new([7u8; 48]);
        let pa = &*a as *const _ as usize;
        assert_eq!(pool::stats().served, 1);
        assert_eq!(pa % BLOCK, 0, "blocks are 64-byte aligned");
        drop(a);
        let b = Box::new([1u8; 40]);
        assert_eq!(
            &*b as *const _ as usize, pa,
            "the freed block is reused first"
        );
        let big = vec![0u8; 4096];
        assert_eq!(pool::stats().large, 1, "a large block goes to the system");
        drop(big);
        assert_eq!(pool::stats().fallbacks, 0);
    })
    .join()
    .unwrap();
}

#[test]
fn an_exhausted_pool_falls_back_and_counts_it() {
    std::thread::spawn(|| {
        pool::arm(4).unwrap();
        let held: [Box<u64>; 4] = std::array::from_fn(|i| std::hint::black_box(Box::new(i as u64)));
        assert_eq!(pool::stats().fallbacks, 0);
        let extra = std::hint::black_box(Box::new(5u64));
        assert_eq!(pool::stats().fallbacks, 1, "{:?}", pool::stats());
        assert_eq!(*extra + *held[3], 8);
    })
    .join()
    .unwrap();
}

#[test]
fn a_block_freed_elsewhere_goes_back_to_its_owner() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::{Arc, Barrier};
    // Barriers (futex) rather than channels: a channel may allocate on
    // the armed thread and take the very block this test follows.
    static SLOT: AtomicUsize = AtomicUsize::new(0);
    let handed = Arc::new(Barrier::new(2));
    let freed = Arc::new(Barrier::new(2));
    let (h, f) = (handed.clone(), freed.clone());
    let owner = std::thread::spawn(move || {
        pool::arm(2).unwrap();
        let a = std::hint::black_box(Box::new([3u8; 32]));
        let b = std::hint::black_box(Box::new([4u8; 32]));
        let addr = Box::into_raw(a) as usize;
        SLOT.store(addr, Ordering::SeqCst);
        h.wait();
        f.wait(); // the other thread has freed `a`
        // The local list is empty; the remote stack gives `a` back.
        let c = std::hint::black_box(Box::new([5u8; 32]));
        assert_eq!(&*c as *const _ as usize, addr);
        assert_eq!(pool::stats().fallbacks, 0);
        drop((b, c));
    });
    handed.wait();
    // SAFETY: the owner handed this box over and no longer touches it.
    let a = unsafe { Box::from_raw(SLOT.load(Ordering::SeqCst) as *mut [u8; 32]) };
    assert_eq!(a[0], 3);
    drop(a);
    freed.wait();
    owner.join().unwrap();
}

/// Allocate here, free there, under load: four armed threads (on two
/// cores) each allocate small boxes of every size up to a block, stamp
/// them with their owner and number, hand most to another thread over a
/// channel (whose own nodes come from the pools too) and free the rest
/// themselves; every box received is checked before it is freed. A block
/// handed out twice, freed into the wrong pool or reused while alive
/// shows as a stamp that is not the one written (counted), or as a crash.
/// With a pool that drops its remote stack's head (`pop` taking
/// `(*head).next` without keeping `head` itself) this fails on the first
/// round with overwritten stamps; see the issue 14 note.
#[test]
fn blocks_allocated_here_and_freed_there_keep_their_contents() {
    use std::sync::mpsc;
    const THREADS: usize = 4;
    const ROUNDS: u64 = 200_000;
    const POOL: usize = 4096;
    /// A box of `N` words, all the same stamp.
    fn stamp(owner: usize, n: u64) -> u64 {
        ((owner as u64) << 56) | n
    }
    let (txs, rxs): (Vec<_>, Vec<_>) = (0..THREADS)
        .map(|_| mpsc::channel::<(u64, Box<[u64]>)>())
        .unzip();
    let workers: Vec<_> = rxs
        .into_iter()
        .enumerate()
        .map(|(me, rx)| {
            let txs = txs.clone();
            std::thread::spawn(move || {
                // Smaller than the boxes in flight at times: the pool is
                // emptied, refilled from its remote stack, and falls back
                // to the system, so blocks of both kinds are freed on
                // other threads.
                pool::arm(POOL).unwrap();
                let mut rng = 0x9E37_79B9_7F4A_7C15u64 ^ me as u64;
                let mut bad = 0u64;
                let mut check =
                    |s: u64, b: &[u64]| bad += b.iter().filter(|&&w| w != s).count() as u64;
                let mut kept: Vec<(u64, Box<[u64]>)> = Vec::with_capacity(64);
                for n in 0..ROUNDS {
                    rng ^= rng << 13;
                    rng ^= rng >> 7;
                    rng ^= rng << 17;
                    let words = 1 + (rng % 8) as usize; // 8..=64 bytes
                    let s = stamp(me, n);
                    let b: Box<[u64]> = vec![s; words].into_boxed_slice();
                    let to = (rng >> 8) as usize % THREADS;
                    if to == me {
                        kept.push((s, b));
                        if kept.len() == 64 {
                            for (s, b) in kept.drain(..) {
                                check(s, &b);
                            }
                        }
                    } else {
                        let _ = txs[to].send((s, b));
                    }
                    while let Ok((s, b)) = rx.try_recv() {
                        check(s, &b);
                    }
                }
                for (s, b) in kept.drain(..) {
                    check(s, &b);
                }
                drop(txs);
                (rx, bad, pool::stats())
            })
        })
        .collect();
    drop(txs);
    let mut total_bad = 0;
    let mut rxs = Vec::new();
    for w in workers {
        let (rx, bad, stats) = w.join().unwrap();
        assert!(stats.served > POOL as u64, "the pool served {stats:?}");
        total_bad += bad;
        rxs.push(rx);
    }
    // What was still in flight when its receiver finished.
    for rx in rxs {
        for (s, b) in rx.try_iter() {
            total_bad += b.iter().filter(|&&w| w != s).count() as u64;
        }
    }
    assert_eq!(total_bad, 0, "words overwritten in live pool blocks");
}
