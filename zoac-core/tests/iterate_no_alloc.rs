//! `Trainer::iterate` must not allocate once its buffers have grown (ZOAC with a critic, on a
//! 1-thread and a 2-thread pool): checked with a counting global allocator that counts on the
//! pools' threads only, as `critic_no_alloc.rs` does. The task and the policy are the engine
//! tests' `Reach` and `Lin`, which allocate nothing per step. Without AVX-512 the critic's
//! products go to `matrixmultiply`, which allocates per product, so the test checks only
//! where the critic's own kernels run.
#![allow(unsafe_code, clippy::unwrap_used)]

mod common;

use common::{Reach, lin, zoac_config};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use zoac_core::{Algorithm, Trainer};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations count (set on the pool's threads).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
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

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations in each of `iters` iterations after `warm` warm-up iterations on a pool of
/// `threads`.
fn allocations(threads: usize, workers: usize, warm: usize, iters: usize) -> Vec<usize> {
    let mut config = zoac_config(3);
    config.eval_every = 0;
    if let Algorithm::Zoac(z) = &mut config.algorithm {
        z.workers = workers;
        // Minibatches of at most 64 rows, so the critic keeps its `Wᵀ` copies and every
        // product goes to its own kernel where AVX-512 is present (wider ones may take
        // `matrixmultiply`, which allocates a packing buffer per product; see
        // `critic_no_alloc.rs`).
        z.critic.minibatches = workers * 2;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .start_handler(|_| COUNTED.with(|c| c.set(true)))
        .build()
        .unwrap();
    pool.install(|| {
        let mut t = Trainer::new(config, || Ok(Reach::new(40)), lin()).unwrap();
        for _ in 0..warm {
            t.iterate().unwrap();
        }
        (0..iters)
            .map(|_| {
                let before = ALLOCS.load(Ordering::SeqCst);
                t.iterate().unwrap();
                ALLOCS.load(Ordering::SeqCst) - before
            })
            .collect()
    })
}

#[test]
fn zoac_iterations_do_not_allocate_after_warm_up() {
    if !zoac_core::simd::available() {
        return;
    }
    for threads in [1, 2] {
        for workers in [3, 8] {
            // The buffers grow to the largest iteration seen (here within the first 41: the
            // run is deterministic), then nothing is allocated.
            let per_iteration = allocations(threads, workers, 50, 30);
            assert!(
                per_iteration.iter().all(|&a| a == 0),
                "{threads} threads, {workers} workers: {per_iteration:?}"
            );
        }
    }
}
