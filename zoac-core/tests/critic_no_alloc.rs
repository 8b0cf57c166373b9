//! `MlpCritic::values` and `MlpCritic::fit` must not allocate once their scratch has grown to
//! the batch size: checked with a counting global allocator on a 1-thread and a 2-thread pool.
//! It counts on the threads that run the critic (the rayon pools' threads and the test's own),
//! not on the test harness's main thread, which may print or allocate meanwhile.
//!
//! The one allocation left is inside `matrixmultiply` (behind nalgebra's `gemm`): it allocates
//! its packing buffer once per product. The test counts those products exactly, so any
//! allocation by the critic itself still fails it. On a CPU with AVX-512 every `f32` product
//! with no dimension ≤ 5 goes to the critic's own kernel, which copies a row-major operand
//! into scratch of the critic's own (one per part of a pass, sized before the fit) instead:
//! nothing is allocated at all, at any minibatch size. Without AVX-512, and for `f64`, the counts say which products remain.
#![allow(clippy::unwrap_used)]

mod common;

use common::counting::{Counting, allocations, count_here, on_counted_pool};
use rand::{RngExt, SeedableRng};
use zoac_core::seed::ZRng;
use zoac_core::{Critic, MlpCritic, MlpCriticConfig};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn data(rows: usize, d: usize) -> (Vec<f64>, Vec<f64>) {
    let mut r = ZRng::seed_from_u64(7);
    let obs: Vec<f64> = (0..rows * d).map(|_| r.random_range(-1.0..1.0)).collect();
    let targets = obs.chunks(d).map(|s| s[0].sin() + s[d - 1]).collect();
    (obs, targets)
}

/// Runs fits and values after a warm-up and returns the allocations they made.
/// `mm_per_step`: products that go through matrixmultiply (all dims > 5) per minibatch step of
/// 700 / `minibatches` rows and of 100 / `minibatches` rows (34 with 3 minibatches: fitted on
/// one thread, being narrower than 48; 50 with 2: on the pool); `mm_per_chunk`: per
/// `values` chunk (of at most 512 rows); `mm_per_row`: per `values` of one row, which is padded
/// to 6 rows (`SMALL_DIM + 1`), so its products are as wide as a batch's and never split. On
/// several threads a product split into parts is one product per part.
fn check<T: zoac_core::mlp_critic::CriticScalar>(
    obs_dim: usize,
    hidden: Vec<usize>,
    minibatches: usize,
    mm_per_step: (usize, usize),
    mm_per_chunk: usize,
    mm_per_row: usize,
) {
    let (obs, targets) = data(700, obs_dim);
    let cfg = MlpCriticConfig {
        hidden,
        minibatches,
        ..MlpCriticConfig::default()
    };
    let mut c = MlpCritic::<T>::new(obs_dim, &cfg, &mut ZRng::seed_from_u64(1)).unwrap();
    let mut rng = ZRng::seed_from_u64(2);
    let mut out = vec![0.0; 700];
    // Warm-up: the scratch grows to the largest batch.
    c.fit(&obs, &targets, &mut rng).unwrap();
    c.values(&obs, &mut out).unwrap();

    let before = allocations();
    let (mut steps, mut small_steps) = (0, 0);
    for _ in 0..3 {
        steps += c.fit(&obs, &targets, &mut rng).unwrap().steps;
        c.values(&obs, &mut out).unwrap(); // 2 chunks
        // Fewer rows than before: still no allocation (batch 34 or 50 > 5: products still
        // counted).
        small_steps += c
            .fit(&obs[..100 * obs_dim], &targets[..100], &mut rng)
            .unwrap()
            .steps;
        // One row, padded to 6.
        c.values(&obs[..obs_dim], &mut out[..1]).unwrap();
    }
    let per_fit = 3 * minibatches;
    assert_eq!((steps, small_steps), (3 * per_fit, 3 * per_fit));
    let expected =
        steps * mm_per_step.0 + small_steps * mm_per_step.1 + 3 * 2 * mm_per_chunk + 3 * mm_per_row;
    assert_eq!(
        allocations() - before,
        expected,
        "obs_dim {obs_dim}, {:?}, {minibatches} minibatches",
        cfg.hidden
    );
}

fn on_pool(threads: usize, f: impl FnOnce() + Send) {
    on_counted_pool(threads, f);
}

#[test]
fn fit_and_values_do_not_allocate_after_warm_up() {
    count_here();
    // Whether the critic's AVX-512 kernel runs here.
    let k = zoac_core::simd::available();
    on_pool(1, || {
        // The paper's critic: per step the two forward products, ∂W for both hidden layers
        // and Wᵀδ into the first one; per values chunk, and per padded row, the two forward
        // products. With the kernel, at 234 and 34 rows: ∂W of the second layer by the fused
        // kernel and Wᵀδ reading the critic's `Wᵀ` copy; at 350 rows (no copies: wider than
        // 256) ∂W of the second layer with `Aᵀ` and Wᵀδ with `Wᵀ` copied into the critic's
        // scratch: nothing either way.
        if k {
            check::<f32>(11, vec![256, 256], 3, (0, 0), 0, 0);
            check::<f32>(11, vec![256, 256], 2, (0, 0), 0, 0);
        } else {
            check::<f32>(11, vec![256, 256], 3, (5, 5), 2, 2);
        }
        // `f64` has no kernel: the paper's critic counts its `matrixmultiply` products.
        check::<f64>(11, vec![256, 256], 3, (5, 5), 2, 2);
        // Thin layers (every product through the plain loop): nothing at all. f64 too.
        check::<f64>(3, vec![4, 5], 3, (0, 0), 0, 0);
        check::<f32>(2, vec![], 3, (0, 0), 0, 0);
    });
    on_pool(2, || {
        // Every product split in two: the first forward product by samples, the second and
        // Wᵀδ by rows of W (without the kernel: each part copies only its half of W), ∂W of
        // the second layer by its 256 input columns, ∂W of the first (11 inputs) by its rows.
        // With the kernel (the two-phase step), at 234 rows: ∂W of the second layer by the
        // fused kernel on each part's columns, Wᵀδ on each part's samples from the `Wᵀ` copy,
        // ∂W of the first layer, taken whole by one part, by the kernel (11 columns): nothing;
        // nothing at 34 (one thread, as above) nor at 50 (the pool, as at 234). At 350 rows
        // (no copies) each part copies its operands into its own scratch, as on one thread:
        // nothing. A padded row of 6 samples is not split.
        if k {
            check::<f32>(11, vec![256, 256], 3, (0, 0), 0, 0);
            check::<f32>(11, vec![256, 256], 2, (0, 0), 0, 0);
        } else {
            check::<f32>(11, vec![256, 256], 3, (2 + 2 + 2 + 2 + 2, 5), 4, 2);
        }
        check::<f64>(11, vec![256, 256], 3, (2 + 2 + 2 + 2 + 2, 5), 4, 2);
        check::<f64>(3, vec![4, 5], 3, (0, 0), 0, 0);
        check::<f32>(2, vec![], 3, (0, 0), 0, 0);
    });
    two_phase_fit_with_transposes_does_not_allocate();
}

/// The two-phase step on two threads with the `Wᵀ` copies (minibatches of 56 rows): every
/// product goes to the critic's kernel, so after the warm-up nothing at all is allocated.
/// (Called from the test above: the counter is the process's.)
fn two_phase_fit_with_transposes_does_not_allocate() {
    if !zoac_core::simd::available() {
        return;
    }
    on_pool(2, || {
        let (obs, targets) = data(700, 11);
        let cfg = MlpCriticConfig {
            minibatch_size: Some(56),
            ..MlpCriticConfig::default()
        };
        let mut c = MlpCritic::<f32>::new(11, &cfg, &mut ZRng::seed_from_u64(1)).unwrap();
        let mut rng = ZRng::seed_from_u64(2);
        c.fit(&obs, &targets, &mut rng).unwrap();
        let before = allocations();
        let mut steps = 0;
        for _ in 0..3 {
            steps += c.fit(&obs, &targets, &mut rng).unwrap().steps;
        }
        assert_eq!(steps, 3 * 3 * 13);
        assert_eq!(allocations() - before, 0);
    });
}
