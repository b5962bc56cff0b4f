//! # easc-testing — what the workspace's tests share
//!
//! [`CountingAllocator`]: the global allocator of every no-allocation test ("no allocation,
//! lock or I/O per tick on the control path"). It forwards to the system allocator and counts
//! the allocations (and reallocations) made on threads that asked for it, in a counter of
//! that thread ([`count`], for code run on the test's own thread) and in a total over all
//! threads ([`total`], for threads the code under test starts, which switch counting on and
//! off with [`start`] and [`stop`], e.g. from the executor's thread hooks).
//!
//! A test crate installs it once:
//!
//! ```ignore
//! #[global_allocator]
//! static A: easc_testing::CountingAllocator = easc_testing::CountingAllocator;
//! ```
//!
//! and asserts on what [`count`] returns. Without it installed nothing is counted, so every
//! test should first check that the counter counts ([`assert_counts`]): a check that cannot
//! fail proves nothing.
#![warn(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ON_THIS_THREAD: Cell<u64> = const { Cell::new(0) };
}
static TOTAL: AtomicU64 = AtomicU64::new(0);
static BYTES: AtomicU64 = AtomicU64::new(0);

/// The counting global allocator (see the crate documentation).
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

#[inline]
fn counted(bytes: usize) {
    // `try_with`: the allocator also runs while thread-locals are torn down
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        TOTAL.fetch_add(1, Ordering::SeqCst);
        BYTES.fetch_add(bytes as u64, Ordering::SeqCst);
        let _ = ON_THIS_THREAD.try_with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator; counting only touches
// atomics and thread-locals of `Copy` types, which never allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        counted(l.size());
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        counted(l.size());
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        counted(n);
        unsafe { System.realloc(p, l, n) }
    }
}

/// Allocations made so far on counting threads, all threads together.
pub fn total() -> u64 {
    TOTAL.load(Ordering::SeqCst)
}

/// Bytes asked for so far by the allocations [`total`] counts.
pub fn total_bytes() -> u64 {
    BYTES.load(Ordering::SeqCst)
}

/// Count the allocations of this thread from now on (until [`stop`]).
pub fn start() {
    COUNTING.with(|c| c.set(true));
}

/// Stop counting on this thread.
pub fn stop() {
    COUNTING.with(|c| c.set(false));
}

/// Allocations counted on this thread so far (while it counted: [`start`], [`count`]). A
/// thread the code under test starts reads it when it ends, into a counter of its test.
pub fn this_thread() -> u64 {
    ON_THIS_THREAD.with(Cell::get)
}

/// What [`count`] saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Allocations and reallocations.
    pub allocations: u64,
    /// Bytes they asked for.
    pub bytes: u64,
}

/// Run `f` on this thread, counting its allocations (those of this thread only: other tests
/// running in parallel do not disturb the count). Counting nests: an enclosing [`start`]
/// stays in force afterwards.
pub fn count<R>(f: impl FnOnce() -> R) -> (R, Counts) {
    let was = COUNTING.with(Cell::get);
    let a0 = ON_THIS_THREAD.with(Cell::get);
    let b0 = total_bytes();
    start();
    let r = f();
    COUNTING.with(|c| c.set(was));
    let allocations = ON_THIS_THREAD.with(Cell::get) - a0;
    // bytes are summed over all counting threads; on this thread's own count they are exact
    // whenever no other thread counts at the same time
    let bytes = total_bytes() - b0;
    (r, Counts { allocations, bytes })
}

/// Allocations `f` makes on this thread.
pub fn allocations<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let (r, c) = count(f);
    (r, c.allocations)
}

/// Panic unless the counting allocator is installed and counts: one boxed value is one
/// allocation.
pub fn assert_counts() {
    let (b, n) = allocations(|| std::hint::black_box(Box::new(7u64)));
    drop(b);
    assert_eq!(
        n, 1,
        "the counting allocator is not installed as this test crate's #[global_allocator]"
    );
}
