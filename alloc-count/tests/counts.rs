//! The counter sees what it must: each kind of allocation, on this thread
//! only for `counted`, every thread for `process_allocations`.

use teleop_alloc_count::{Counting, counted, installed, process_allocations};

#[global_allocator]
static GLOBAL: Counting = Counting::SYSTEM;

#[test]
fn counts_alloc_zeroed_and_realloc_on_this_thread() {
    assert!(installed());
    let (v, n) = counted(|| {
        let mut v: Vec<u8> = Vec::with_capacity(4); // alloc
        v.extend_from_slice(&[0; 64]); // realloc
        let z = vec![0u64; 16]; // alloc_zeroed
        (v, z)
    });
    assert_eq!(n, 3, "{}", v.0.len());
    let ((), none) = counted(|| {
        let a = std::hint::black_box([1u8; 32]);
        std::hint::black_box(a);
    });
    assert_eq!(none, 0);
}

#[test]
fn another_threads_allocations_count_for_the_process_only() {
    let before = process_allocations();
    let ((), mine) = counted(|| {
        std::thread::scope(|s| {
            s.spawn(|| drop(std::hint::black_box(vec![1u8; 100])));
        });
    });
    // Spawning allocates on this thread too; the vector is the other's.
    let theirs = process_allocations() - before - mine;
    assert!(theirs >= 1, "mine {mine}, theirs {theirs}");
}
