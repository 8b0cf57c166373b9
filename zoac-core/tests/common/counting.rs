//! A global allocator that counts allocations on the threads that opt in, for the
//! no-allocation tests. A test binary installs it with
//! `#[global_allocator] static GLOBAL: common::counting::Counting = common::counting::Counting;`
//! and marks the threads to count with [`count_here`] (a pool's start handler, the test's own
//! thread); the harness's main thread, which may print or allocate meanwhile, is not counted.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The counting allocator (forwards to the system allocator).
pub struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations count.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Counts this thread's allocations from now on.
pub fn count_here() {
    COUNTED.with(|c| c.set(true));
}

/// Stops counting this thread's allocations.
pub fn stop_counting_here() {
    COUNTED.with(|c| c.set(false));
}

/// Runs `f` on a new rayon pool of `threads` threads whose allocations count. rayon's deques
/// register a thread with crossbeam's epoch collector on its first steal, which allocates
/// once and may come late (a thread that has not stolen in fifty iterations did so in the
/// fifty-first), and a thread of a dropped pool allocates as it retires in the background.
/// Neither is the code under test, so each thread registers before it starts counting, and
/// every thread stops counting before the pool is dropped.
pub fn on_counted_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .start_handler(|_| {
            drop(crossbeam_epoch::pin());
            count_here();
        })
        .build()
        .expect("a thread pool");
    let out = pool.install(f);
    pool.broadcast(|_| stop_counting_here());
    out
}

/// Allocations counted so far, on every counted thread.
pub fn allocations() -> usize {
    ALLOCS.load(Ordering::SeqCst)
}

fn count() {
    if COUNTED.with(|c| c.get()) {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
    }
}

// SAFETY: forwards every call to the system allocator; only counts on the side.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
