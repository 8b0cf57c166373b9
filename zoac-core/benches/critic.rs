//! Throughput of the default (256, 256) tanh critic in `f32`, and the matrix-product rate it
//! is built on.
//!
//! Run with `cargo bench -p zoac-core --bench critic`. Prints:
//! (a) `fit` samples/s (rows × epochs / time) and achieved GFLOP/s at the paper's shapes for
//! Hopper, HalfCheetah and Ant; (b) `values` samples/s; (c) nalgebra `gemm` GFLOP/s at the
//! critic's shapes (f32 and f64, plain and with a transposed operand), and the cost of tanh.
//! Every figure is the median of several repetitions timed with `Instant`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{DMatrix, DMatrixView};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;
use std::time::Instant;
use zoac_core::seed::ZRng;
use zoac_core::{Critic, MlpCritic, MlpCriticConfig};

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Median seconds of `f` over `reps` repetitions, after one warm-up call.
fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    let ts = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    median(ts)
}

fn data(rows: usize, d: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut r = ZRng::seed_from_u64(seed);
    let obs: Vec<f64> = (0..rows * d).map(|_| r.random_range(-2.0..2.0)).collect();
    let targets = obs
        .chunks(d)
        .map(|s| 10.0 * s[0].sin() + s[d - 1])
        .collect();
    (obs, targets)
}

fn bench_fit(name: &str, obs_dim: usize, rows: usize, epochs: usize, minibatches: usize) {
    let cfg = MlpCriticConfig {
        epochs,
        minibatches,
        ..MlpCriticConfig::default()
    };
    let mut c = MlpCritic::<f32>::new(obs_dim, &cfg, &mut ZRng::seed_from_u64(1)).unwrap();
    let (obs, targets) = data(rows, obs_dim, 2);
    let mut rng = ZRng::seed_from_u64(3);
    let reps = if rows > 10_000 { 5 } else { 11 };
    let t = time(reps, || {
        black_box(c.fit(&obs, &targets, &mut rng).unwrap());
    });
    let samples = (rows * epochs) as f64;
    let gflops = c.flops_per_sample_fit() * samples / t / 1e9;
    let mut out = vec![0.0; rows];
    let tv = time(reps, || {
        c.values(&obs, &mut out).unwrap();
        black_box(&out);
    });
    let gflops_v = c.flops_per_sample_forward() * rows as f64 / tv / 1e9;
    println!(
        "{name:<12} {obs_dim:>4} {rows:>6} {epochs:>2} {minibatches:>3} {:>6} | {:>8.2} ms {:>10.0} {:>6.1} | {:>7.2} ms {:>10.0} {:>6.1}",
        rows.div_ceil(minibatches),
        t * 1e3,
        samples / t,
        gflops,
        tv * 1e3,
        rows as f64 / tv,
        gflops_v,
    );
}

/// Best-of-median GFLOP/s of `C (m × n) = A (m × k) · B (k × n)`; `b_transposed` feeds B as a
/// transposed view of an `n × k` column-major matrix, as the critic's `δ Aᵀ` does.
fn bench_gemm<T>(label: &str, m: usize, k: usize, n: usize, b_transposed: bool)
where
    T: nalgebra::RealField + Copy + From<f32>,
{
    let a = DMatrix::<T>::from_fn(m, k, |i, j| T::from(((i * 7 + j * 3) % 13) as f32 / 13.0));
    let b_store = if b_transposed {
        DMatrix::<T>::from_fn(n, k, |i, j| T::from(((i * 5 + j) % 11) as f32 / 11.0))
    } else {
        DMatrix::<T>::from_fn(k, n, |i, j| T::from(((i * 5 + j) % 11) as f32 / 11.0))
    };
    let mut c = DMatrix::<T>::zeros(m, n);
    let reps = 21;
    let t = time(reps, || {
        if b_transposed {
            let bt = DMatrixView::from_slice_with_strides(b_store.as_slice(), k, n, n, 1);
            c.gemm(T::one(), &a, &bt, T::zero());
        } else {
            c.gemm(T::one(), &a, &b_store, T::zero());
        }
        black_box(&c);
    });
    let flops = 2.0 * (m * k * n) as f64;
    println!(
        "{label:<26} {m:>5}×{k:>4}×{n:>5} {:>8.1} µs {:>7.1} GFLOP/s",
        t * 1e6,
        flops / t / 1e9
    );
}

fn bench_tanh() {
    let n = 256 * 320;
    let xs: Vec<f32> = (0..n)
        .map(|i| ((i % 997) as f32 / 997.0 - 0.5) * 6.0)
        .collect();
    let mut ys = vec![0.0f32; n];
    let t = time(21, || {
        for (y, &x) in ys.iter_mut().zip(&xs) {
            *y = x.tanh();
        }
        black_box(&ys);
    });
    println!(
        "f32 tanh                   {:>8.2} ns/element",
        t * 1e9 / n as f64
    );
    let xs: Vec<f64> = xs.iter().map(|&x| f64::from(x)).collect();
    let mut ys = vec![0.0f64; n];
    let t = time(21, || {
        for (y, &x) in ys.iter_mut().zip(&xs) {
            *y = x.tanh();
        }
        black_box(&ys);
    });
    println!(
        "f64 tanh                   {:>8.2} ns/element",
        t * 1e9 / n as f64
    );
    let xs: Vec<f32> = xs.iter().map(|&x| x as f32).collect();
    let mut ys = vec![0.0f32; n];
    let t = time(21, || {
        for (y, &x) in ys.iter_mut().zip(&xs) {
            *y = zoac_core::mlp_critic::fast_tanh_f32(x);
        }
        black_box(&ys);
    });
    println!(
        "f32 fast_tanh_f32 (critic) {:>8.2} ns/element",
        t * 1e9 / n as f64
    );
}

fn main() {
    println!("(a, b) MlpCritic<f32>, hidden (256, 256): fit (M epochs × L minibatches) and values");
    println!(
        "{:<12} {:>4} {:>6} {:>2} {:>3} {:>6} | {:>11} {:>10} {:>6} | {:>10} {:>10} {:>6}",
        "task",
        "obs",
        "rows",
        "M",
        "L",
        "batch",
        "fit",
        "samples/s",
        "GFLOP",
        "values",
        "samples/s",
        "GFLOP"
    );
    bench_fit("Hopper", 11, 1280, 3, 4);
    bench_fit("HalfCheetah", 17, 1280, 3, 12);
    bench_fit("Ant", 105, 40960, 1, 28);
    println!();
    println!("(c) nalgebra gemm (matrixmultiply) at the critic's shapes");
    bench_gemm::<f32>("f32 W·A", 256, 256, 320, false);
    bench_gemm::<f32>("f32 δ·Aᵀ (strided B)", 256, 320, 256, true);
    bench_gemm::<f32>("f32 W·X (first, Hopper)", 256, 11, 320, false);
    bench_gemm::<f32>("f32 δ·Xᵀ (first, Hopper)", 256, 320, 11, true);
    bench_gemm::<f32>("f32 W·X (first, Ant)", 256, 105, 1463, false);
    bench_gemm::<f32>("f32 W·A batch 1463", 256, 256, 1463, false);
    bench_gemm::<f64>("f64 W·A", 256, 256, 320, false);
    bench_gemm::<f64>("f64 δ·Aᵀ (strided B)", 256, 320, 256, true);
    println!();
    bench_tanh();
}
