//! # teleop-alloc-count
//!
//! A global allocator that forwards every call to another one and counts
//! the allocations (`alloc`, `alloc_zeroed`, `realloc`): per thread, so a
//! test measures its own call while a fake peer or a relay works on
//! another thread, and over the whole process, for the benchmark. It is
//! how the workspace shows a real-time path allocation-free (the control
//! laws' steps, the loop bodies, the executor, the drivers' `read` and
//! `write`).
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: teleop_alloc_count::Counting = teleop_alloc_count::Counting::SYSTEM;
//!
//! let (_, n) = teleop_alloc_count::counted(|| law.step(dt, &q, &v));
//! assert_eq!(n, 0);
//! ```
//!
//! Counting never allocates: the per-thread counter is a const-initialised
//! `Cell` (no destructor, so it is readable even while the thread exits)
//! and the process counter a relaxed atomic.

#![deny(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

thread_local! {
    /// Allocations made by this thread.
    static THREAD: Cell<u64> = const { Cell::new(0) };
}

/// Allocations made by every thread of the process.
static PROCESS: AtomicU64 = AtomicU64::new(0);

/// Forwards to `A` and counts each allocation.
#[derive(Debug, Clone, Copy, Default)]
pub struct Counting<A = System>(pub A);

impl Counting<System> {
    /// The system allocator, counted.
    pub const SYSTEM: Self = Counting(System);
}

impl<A> Counting<A> {
    fn count(&self) {
        THREAD.with(|c| c.set(c.get() + 1));
        PROCESS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded unchanged to `A`; counting touches a
// thread-local `Cell` and a relaxed atomic only, and never allocates.
unsafe impl<A: GlobalAlloc> GlobalAlloc for Counting<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        self.count();
        // SAFETY: the caller upholds `alloc`'s contract, passed on as is.
        unsafe { self.0.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        self.count();
        // SAFETY: as for `alloc`.
        unsafe { self.0.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from this allocator, i.e. from `A`.
        unsafe { self.0.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        self.count();
        // SAFETY: as for `dealloc`; the caller upholds `realloc`'s contract.
        unsafe { self.0.realloc(ptr, layout, new_size) }
    }
}

/// Allocations made so far by this thread (0 forever when [`Counting`] is
/// not the global allocator).
pub fn thread_allocations() -> u64 {
    THREAD.with(Cell::get)
}

/// Allocations made so far by every thread of the process.
pub fn process_allocations() -> u64 {
    PROCESS.load(Ordering::Relaxed)
}

/// `f`'s result and the allocations it made on this thread.
pub fn counted<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = thread_allocations();
    let r = f();
    (r, thread_allocations() - before)
}

/// True when [`Counting`] is this process's global allocator (a boxed
/// value moves the counter): a no-allocation test asserts it first, so
/// that it cannot pass because nothing was counted.
pub fn installed() -> bool {
    let (b, n) = counted(|| std::hint::black_box(Box::new(std::hint::black_box(7u64))));
    drop(b);
    n > 0
}
