//! A global allocator for real-time threads: small blocks from a per-thread
//! pool that is allocated, touched (and so locked by `mlockall`) at
//! start-up; everything else from the system allocator.
//!
//! Why: iceoryx2 0.10 allocates one small `Arc` (48 bytes) per loaned
//! sample (`ChunkMutSharedState`), so every publish would call `malloc`
//! from the loop. With [`PoolAllocator`] as the process's global allocator
//! and [`arm`] called by each loop thread after its set-up, those blocks
//! come from a free list instead: O(1), no lock, no syscall, no page
//! fault. Allocations larger than [`BLOCK`] bytes, or from threads that
//! never armed a pool, go to the system allocator, and so does anything
//! once a pool is exhausted ([`PoolStats::fallbacks`] counts that, and the
//! tests assert it stays zero).
//!
//! A block freed by another thread than its owner goes back to the
//! owner's lock-free "remote" stack, which the owner drains when its
//! local list is empty. Pools are never returned to the system (a block
//! may outlive its thread); each costs `blocks × 64` bytes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr;
use std::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering};

/// Size (and alignment) of a pool block in bytes.
pub const BLOCK: usize = 64;
/// At most this many pools (threads) per process.
pub const MAX_POOLS: usize = 32;

struct Node {
    next: *mut Node,
}

/// One thread's pool.
struct Pool {
    base: usize,
    end: usize,
    /// Owner-only free list.
    free: Cell<*mut Node>,
    /// Blocks freed by other threads (Treiber stack; the owner takes it
    /// whole with one swap, so there is no ABA).
    remote: AtomicPtr<Node>,
    served: AtomicU64,
    fallbacks: AtomicU64,
    large: AtomicU64,
}

// SAFETY: `free` is touched only by the owning thread (through `MINE`);
// every other field is atomic or immutable after creation.
unsafe impl Sync for Pool {}

static POOLS: [AtomicPtr<Pool>; MAX_POOLS] = [const { AtomicPtr::new(ptr::null_mut()) }; MAX_POOLS];
static POOL_COUNT: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static MINE: Cell<*const Pool> = const { Cell::new(ptr::null()) };
}

/// The process's global allocator when real-time threads should not call
/// `malloc` (install with `#[global_allocator]`).
#[derive(Debug, Default, Clone, Copy)]
pub struct PoolAllocator;

fn fits(layout: &Layout) -> bool {
    layout.size() <= BLOCK && layout.align() <= BLOCK
}

impl Pool {
    fn contains(&self, addr: usize) -> bool {
        addr >= self.base && addr < self.end
    }

    /// Owner only.
    fn pop(&self) -> *mut u8 {
        let mut head = self.free.get();
        if head.is_null() {
            head = self.remote.swap(ptr::null_mut(), Ordering::Acquire);
        }
        if head.is_null() {
            return ptr::null_mut();
        }
        // SAFETY: `head` is a block of this pool on one of its free lists,
        // which only hold such blocks; its first word is the link.
        self.free.set(unsafe { (*head).next });
        head.cast()
    }

    /// Owner only.
    fn push_local(&self, p: *mut u8) {
        let n = p.cast::<Node>();
        // SAFETY: `p` is a block of this pool being freed: no one else
        // uses it, and it is aligned and large enough for a `Node`.
        unsafe { (*n).next = self.free.get() };
        self.free.set(n);
    }

    /// Any thread.
    fn push_remote(&self, p: *mut u8) {
        let n = p.cast::<Node>();
        let mut head = self.remote.load(Ordering::Relaxed);
        loop {
            // SAFETY: as in `push_local`; the block is ours until the CAS
            // publishes it.
            unsafe { (*n).next = head };
            match self
                .remote
                .compare_exchange_weak(head, n, Ordering::Release, Ordering::Relaxed)
            {
                Ok(_) => return,
                Err(h) => head = h,
            }
        }
    }
}

// SAFETY: every pointer handed out is either from `System` (and returned
// to it) or a distinct, 64-byte-aligned, 64-byte block of a pool that is
// never freed, handed out at most once until it is deallocated.
unsafe impl GlobalAlloc for PoolAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let mine = MINE.with(Cell::get);
        if !mine.is_null() {
            // SAFETY: pools are never freed.
            let pool = unsafe { &*mine };
            if fits(&layout) {
                let p = pool.pop();
                if !p.is_null() {
                    pool.served.fetch_add(1, Ordering::Relaxed);
                    return p;
                }
                pool.fallbacks.fetch_add(1, Ordering::Relaxed);
            } else {
                pool.large.fetch_add(1, Ordering::Relaxed);
            }
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        if fits(&layout) && POOL_COUNT.load(Ordering::Acquire) > 0 {
            let addr = p as usize;
            let mine = MINE.with(Cell::get);
            // SAFETY: pools are never freed.
            if !mine.is_null() && unsafe { &*mine }.contains(addr) {
                unsafe { &*mine }.push_local(p);
                return;
            }
            for slot in &POOLS {
                let q = slot.load(Ordering::Acquire);
                // SAFETY: a registered pool is never freed.
                if !q.is_null() && unsafe { &*q }.contains(addr) {
                    unsafe { &*q }.push_remote(p);
                    return;
                }
            }
        }
        // SAFETY: not a pool block, so it came from `System`.
        unsafe { System.dealloc(p, layout) }
    }
}

/// Why [`arm`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmError {
    /// This thread already has a pool.
    AlreadyArmed,
    /// [`MAX_POOLS`] pools exist.
    TooManyPools,
    /// The system refused the pool's memory.
    OutOfMemory,
}

impl core::fmt::Display for ArmError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::AlreadyArmed => f.write_str("this thread already has an allocation pool"),
            Self::TooManyPools => write!(f, "at most {MAX_POOLS} allocation pools per process"),
            Self::OutOfMemory => f.write_str("no memory for the allocation pool"),
        }
    }
}

impl std::error::Error for ArmError {}

/// Give the calling thread a pool of `blocks` blocks, touched now. Only
/// effective when [`PoolAllocator`] is the global allocator; harmless
/// otherwise.
pub fn arm(blocks: usize) -> Result<(), ArmError> {
    if !MINE.with(Cell::get).is_null() {
        return Err(ArmError::AlreadyArmed);
    }
    let blocks = blocks.max(1);
    let layout =
        Layout::from_size_align(blocks * BLOCK, BLOCK).map_err(|_| ArmError::OutOfMemory)?;
    // SAFETY: non-zero size.
    let base = unsafe { System.alloc_zeroed(layout) };
    if base.is_null() {
        return Err(ArmError::OutOfMemory);
    }
    let pool = Box::into_raw(Box::new(Pool {
        base: base as usize,
        end: base as usize + blocks * BLOCK,
        free: Cell::new(ptr::null_mut()),
        remote: AtomicPtr::new(ptr::null_mut()),
        served: AtomicU64::new(0),
        fallbacks: AtomicU64::new(0),
        large: AtomicU64::new(0),
    }));
    // SAFETY: just created, not shared yet.
    let p = unsafe { &*pool };
    for i in (0..blocks).rev() {
        // SAFETY: within the allocation; zeroing touched every page.
        p.push_local(unsafe { base.add(i * BLOCK) });
    }
    let slot = POOLS.iter().find(|s| {
        s.compare_exchange(ptr::null_mut(), pool, Ordering::AcqRel, Ordering::Relaxed)
            .is_ok()
    });
    if slot.is_none() {
        return Err(ArmError::TooManyPools);
    }
    POOL_COUNT.fetch_add(1, Ordering::Release);
    MINE.with(|m| m.set(pool));
    Ok(())
}

/// What the calling thread's pool has done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PoolStats {
    /// Small allocations served from the pool.
    pub served: u64,
    /// Small allocations that found the pool empty and went to the system
    /// allocator.
    pub fallbacks: u64,
    /// Allocations too large for a block, served by the system allocator.
    pub large: u64,
}

impl PoolStats {
    /// Calls that reached the system allocator.
    pub fn system(&self) -> u64 {
        self.fallbacks + self.large
    }
}

/// The calling thread's pool statistics (zero if it has none).
pub fn stats() -> PoolStats {
    let mine = MINE.with(Cell::get);
    if mine.is_null() {
        return PoolStats::default();
    }
    // SAFETY: pools are never freed.
    let p = unsafe { &*mine };
    PoolStats {
        served: p.served.load(Ordering::Relaxed),
        fallbacks: p.fallbacks.load(Ordering::Relaxed),
        large: p.large.load(Ordering::Relaxed),
    }
}
