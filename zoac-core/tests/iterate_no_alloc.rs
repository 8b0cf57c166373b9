//! `Trainer::iterate` must not allocate once its buffers have grown (ZOAC with a critic, on a
//! 1-thread and a 2-thread pool): checked with a counting global allocator that counts on the
//! pools' threads only, as `critic_no_alloc.rs` does. The task and the policy are the engine
//! tests' `Reach` and `Lin`, which allocate nothing per step. Without AVX-512 the critic's
//! products go to `matrixmultiply`, which allocates per product, so the test checks only
//! where the critic's own kernels run.
#![allow(clippy::unwrap_used)]

mod common;

use common::counting::{Counting, allocations, on_counted_pool};
use common::{Reach, lin, zoac_config};
use zoac_core::{Algorithm, Trainer};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations in each of `iters` iterations after `warm` warm-up iterations on a pool of
/// `threads`.
fn per_iteration(threads: usize, workers: usize, warm: usize, iters: usize) -> Vec<usize> {
    let mut config = zoac_config(3);
    config.eval_every = 0;
    if let Algorithm::Zoac(z) = &mut config.algorithm {
        z.workers = workers;
        // Minibatches of at most 64 rows. Where AVX-512 is present every product goes to the
        // critic's own kernel, which allocates nothing at any size (without it,
        // `matrixmultiply` allocates a packing buffer per product; see `critic_no_alloc.rs`).
        z.critic.minibatches = workers * 2;
    }
    on_counted_pool(threads, || {
        let mut t = Trainer::new(config, || Ok(Reach::new(40)), lin()).unwrap();
        for _ in 0..warm {
            t.iterate().unwrap();
        }
        (0..iters)
            .map(|_| {
                let before = allocations();
                t.iterate().unwrap();
                allocations() - before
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
            let counts = per_iteration(threads, workers, 50, 30);
            assert!(
                counts.iter().all(|&a| a == 0),
                "{threads} threads, {workers} workers: {counts:?}"
            );
        }
    }
}
