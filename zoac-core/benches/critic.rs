//! Throughput of the default (256, 256) tanh critic in `f32`, and the matrix-product rate it
//! is built on.
//!
//! Run with `cargo bench -p zoac-core --bench critic`. Prints:
//! (a) `fit` samples/s (rows × epochs / time) and achieved GFLOP/s at the paper's shapes for
//! Hopper, HalfCheetah and Ant; (b) `values` samples/s; (c) nalgebra `gemm` GFLOP/s at the
//! critic's shapes (f32 and f64, plain and with a transposed operand), and the cost of tanh.
//! Every figure is the median of several repetitions timed with `Instant` (wall time). On a
//! shared machine a repetition longer than a scheduler slice also counts other processes'
//! time, so the fit and values rows add the best repetition and the median *on-CPU* time of
//! the thread (Linux `/proc/thread-self/schedstat`; `-` where unavailable).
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

/// Nanoseconds this thread has spent on a CPU (Linux schedstat), if available.
fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Per call: median and best wall seconds, and median on-CPU seconds (NaN if unknown).
struct Timing {
    median: f64,
    best: f64,
    cpu: f64,
}

/// Times `f` over `reps` repetitions after a warm-up call. Each repetition runs `f` often
/// enough to last about 0.15 s, so that the on-CPU clock (updated at scheduler ticks) is
/// accurate to a few per cent; the figures are per call.
fn time(reps: usize, mut f: impl FnMut()) -> Timing {
    let t0 = Instant::now();
    f();
    let once = t0.elapsed().as_secs_f64().max(1e-7);
    let inner = ((0.15 / once).ceil() as usize).clamp(1, 100_000);
    let mut wall = Vec::with_capacity(reps);
    let mut cpu = Vec::with_capacity(reps);
    for _ in 0..reps {
        let c0 = cpu_ns();
        let t = Instant::now();
        for _ in 0..inner {
            f();
        }
        wall.push(t.elapsed().as_secs_f64() / inner as f64);
        cpu.push(match (c0, cpu_ns()) {
            (Some(a), Some(b)) => b.saturating_sub(a) as f64 * 1e-9 / inner as f64,
            _ => f64::NAN,
        });
    }
    let best = wall.iter().copied().fold(f64::INFINITY, f64::min);
    Timing {
        median: median(wall),
        best,
        cpu: median(cpu),
    }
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

/// Prints one row and returns the fit's GFLOP/s (wall median, on-CPU median).
fn bench_fit(
    threads: usize,
    name: &str,
    obs_dim: usize,
    rows: usize,
    epochs: usize,
    minibatches: usize,
) -> (f64, f64) {
    let cfg = MlpCriticConfig {
        epochs,
        minibatches,
        ..MlpCriticConfig::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
    let mut c = MlpCritic::<f32>::new(obs_dim, &cfg, &mut ZRng::seed_from_u64(1)).unwrap();
    let (obs, targets) = data(rows, obs_dim, 2);
    let mut rng = ZRng::seed_from_u64(3);
    let reps = if rows > 10_000 { 7 } else { 11 };
    let f = time(reps, || {
        black_box(c.fit(&obs, &targets, &mut rng).unwrap());
    });
    let samples = (rows * epochs) as f64;
    let fl = c.flops_per_sample_fit() * samples / 1e9;
    let mut out = vec![0.0; rows];
    let v = time(reps, || {
        c.values(&obs, &mut out).unwrap();
        black_box(&out);
    });
    let flv = c.flops_per_sample_forward() * rows as f64 / 1e9;
    let r = rows as f64;
    println!(
        "{name:<12} {threads:>3} {obs_dim:>4} {rows:>6} {epochs:>2} {minibatches:>3} {:>5} | {:>7.2} {:>7.2} {:>7.2} {:>8.0} {:>8.0} {:>6.1} {:>6.1} | {:>7.2} {:>7.2} {:>7.2} {:>8.0} {:>8.0} {:>6.1} {:>6.1}",
        rows.div_ceil(minibatches),
        f.median * 1e3,
        f.best * 1e3,
        f.cpu * 1e3,
        samples / f.median,
        samples / f.cpu,
        fl / f.median,
        fl / f.cpu,
        v.median * 1e3,
        v.best * 1e3,
        v.cpu * 1e3,
        r / v.median,
        r / v.cpu,
        flv / v.median,
        flv / v.cpu,
    );
    (fl / f.median, fl / f.cpu)
    })
}

/// Prints and returns (wall median, on-CPU median) GFLOP/s of `C (m × n) = A (m × k) · B (k × n)`. `a_t` / `b_t` feed A / B
/// as a transposed (strided) view of a column-major `k × m` / `n × k` matrix, as the critic's
/// `Wᵀ δ` / `δ Aᵀ` do.
fn bench_gemm<T>(label: &str, m: usize, k: usize, n: usize, a_t: bool, b_t: bool) -> (f64, f64)
where
    T: nalgebra::RealField + Copy + From<f32>,
{
    let fill = |r: usize, c: usize| {
        DMatrix::<T>::from_fn(r, c, |i, j| T::from(((i * 7 + j * 3) % 13) as f32 / 13.0))
    };
    let a_store = if a_t { fill(k, m) } else { fill(m, k) };
    let b_store = if b_t { fill(n, k) } else { fill(k, n) };
    let mut c = DMatrix::<T>::zeros(m, n);
    let t = time(9, || {
        let a = if a_t {
            DMatrixView::from_slice_with_strides(a_store.as_slice(), m, k, k, 1)
        } else {
            DMatrixView::from_slice_with_strides(a_store.as_slice(), m, k, 1, m)
        };
        let b = if b_t {
            DMatrixView::from_slice_with_strides(b_store.as_slice(), k, n, n, 1)
        } else {
            DMatrixView::from_slice_with_strides(b_store.as_slice(), k, n, 1, k)
        };
        c.gemm(T::one(), &a, &b, T::zero());
        black_box(&c);
    });
    let gflop = 2.0 * (m * k * n) as f64 / 1e9;
    println!(
        "{label:<26} {m:>5}×{k:>4}×{n:>5} {:>8.1} µs {:>7.1} {:>7.1} {:>7.1}",
        t.median * 1e6,
        gflop / t.median,
        gflop / t.best,
        gflop / t.cpu
    );
    (gflop / t.median, gflop / t.cpu)
}

/// The critic's own AVX-512 product (`zoac_core::simd::gemm_f32`, bit-identical to
/// matrixmultiply) against nalgebra's `gemm` at the same shape, `A` column-major, `B`
/// column-major or (`b_t`) read transposed; wall median µs and GFLOP/s of each.
fn bench_kernel(label: &str, m: usize, k: usize, n: usize, b_t: bool) {
    let a: Vec<f32> = (0..m * k).map(|i| ((i * 7) % 13) as f32 / 13.0).collect();
    let b: Vec<f32> = (0..k * n).map(|i| ((i * 3) % 11) as f32 / 11.0).collect();
    let mut c = vec![0.0f32; m * n];
    let (rsb, csb) = if b_t { (n, 1) } else { (1, k) };
    let own = time(9, || {
        zoac_core::simd::gemm_f32(&mut c, m, n, k, &a, m, &b, rsb, csb);
        black_box(&c);
    });
    let mm = time(9, || {
        let av = DMatrixView::from_slice_with_strides(&a, m, k, 1, m);
        let bv = DMatrixView::from_slice_with_strides(&b, k, n, rsb, csb);
        nalgebra::DMatrixViewMut::from_slice(&mut c, m, n).gemm(1.0, &av, &bv, 0.0);
        black_box(&c);
    });
    let gflop = 2.0 * (m * k * n) as f64 / 1e9;
    println!(
        "{label:<26} {m:>5}×{k:>4}×{n:>5}  kernel {:>7.1} µs {:>6.1} GFLOP/s | gemm {:>7.1} µs {:>6.1} GFLOP/s | {:.2}×",
        own.median * 1e6,
        gflop / own.median,
        mm.median * 1e6,
        gflop / mm.median,
        mm.median / own.median
    );
}

/// (median, best) ns per element of `f` over a 256 × 320 buffer.
fn bench_elementwise<T: Copy + Default>(label: &str, xs: &[T], f: impl Fn(T) -> T) {
    let mut ys = vec![T::default(); xs.len()];
    let t = time(9, || {
        for (y, &x) in ys.iter_mut().zip(xs) {
            *y = f(x);
        }
        black_box(&ys);
    });
    let n = xs.len() as f64;
    println!(
        "{label:<26} {:>8.2} {:>8.2} {:>8.2} ns/element",
        t.median * 1e9 / n,
        t.best * 1e9 / n,
        t.cpu * 1e9 / n
    );
}

fn main() {
    println!("(a, b) MlpCritic<f32>, hidden (256, 256): fit (M epochs × L minibatches) and values");
    println!("  fit/values: wall median, best, on-CPU median (ms); samples/s and GFLOP/s on the");
    println!("  wall median and on the on-CPU median");
    println!(
        "{:<12} {:>3} {:>4} {:>6} {:>2} {:>3} {:>5} | {:>7} {:>7} {:>7} {:>8} {:>8} {:>6} {:>6} | {:>7} {:>7} {:>7} {:>8} {:>8} {:>6} {:>6}",
        "task",
        "thr",
        "obs",
        "rows",
        "M",
        "L",
        "batch",
        "fit",
        "best",
        "cpu",
        "smp/s",
        "cpu",
        "GFLOP",
        "cpu",
        "values",
        "best",
        "cpu",
        "smp/s",
        "cpu",
        "GFLOP",
        "cpu"
    );
    // (name, observation size, rows per iteration, epochs, minibatches); "Hopper" is the
    // zoac command's default (20 minibatches), "Hopper nn" the Hopper MLP config's critic
    // (8 workers × 10 × 32 rows, minibatches of 214).
    let cases = [
        ("Hopper L4", 11, 1280, 3, 4),
        ("Hopper", 11, 1280, 3, 20),
        ("Hopper L64", 11, 1280, 3, 64),
        ("Hopper nn", 11, 2560, 3, 12),
        ("HalfCheetah", 17, 1280, 3, 12),
        ("Ant", 105, 40960, 1, 28),
    ];
    let fits: Vec<(&str, (f64, f64))> = cases
        .iter()
        .map(|&(n, obs, rows, epochs, mb)| (n, bench_fit(1, n, obs, rows, epochs, mb)))
        .collect();
    // The same on a 2-thread pool: fit and values are data-parallel inside the critic
    // (bit-identical results); the on-CPU column is the calling thread's only.
    for &(n, obs, rows, epochs, mb) in &cases {
        bench_fit(2, n, obs, rows, epochs, mb);
    }
    let fit = |name: &str| {
        fits.iter()
            .find(|f| f.0 == name)
            .map_or((0.0, 0.0), |f| f.1)
    };
    let (hopper, cheetah, ant) = (fit("Hopper"), fit("HalfCheetah"), fit("Ant"));
    println!();
    println!(
        "(c) nalgebra gemm (matrixmultiply) at the critic's shapes: median time; GFLOP/s on the median, best and on-CPU median"
    );
    let g = bench_gemm::<f32>("f32 W·A", 256, 256, 320, false, false);
    bench_gemm::<f32>("f32 δ·Aᵀ (strided B)", 256, 320, 256, false, true);
    bench_gemm::<f32>("f32 Wᵀ·δ (strided A)", 256, 256, 320, true, false);
    bench_gemm::<f32>("f32 W·X (first, Hopper)", 256, 11, 320, false, false);
    bench_gemm::<f32>("f32 δ·Xᵀ (first, Hopper)", 256, 320, 11, false, true);
    bench_gemm::<f32>("f32 W·X (first, Ant)", 256, 105, 1463, false, false);
    bench_gemm::<f32>("f32 W·A batch 1463", 256, 256, 1463, false, false);
    bench_gemm::<f64>("f64 W·A", 256, 256, 320, false, false);
    bench_gemm::<f64>("f64 δ·Aᵀ (strided B)", 256, 320, 256, false, true);
    bench_gemm::<f64>("f64 Wᵀ·δ (strided A)", 256, 256, 320, true, false);
    println!();
    if zoac_core::simd::available() {
        println!(
            "(d) the critic's AVX-512 kernel (A read in place, no packing) vs nalgebra gemm, f32, wall medians"
        );
        for batch in [20, 107, 320] {
            bench_kernel(&format!("W·A batch {batch}"), 256, 256, batch, false);
            bench_kernel(&format!("δ·Aᵀ batch {batch}"), 256, batch, 256, true);
            bench_kernel(
                &format!("W·X (Hopper) batch {batch}"),
                256,
                11,
                batch,
                false,
            );
            bench_kernel(
                &format!("δ·Xᵀ (Hopper) batch {batch}"),
                256,
                batch,
                11,
                true,
            );
        }
        bench_kernel("W·A values chunk", 256, 256, 512, false);
    } else {
        println!("(d) no AVX-512 on this CPU: the critic uses nalgebra's gemm only");
    }
    println!();
    println!(
        "critic fit GFLOP/s / G (f32 256×256×320), wall medians and on-CPU medians: Hopper (20 minibatches) {:.0} % / {:.0} %, HalfCheetah {:.0} % / {:.0} %, Ant {:.0} % / {:.0} %",
        100.0 * hopper.0 / g.0,
        100.0 * hopper.1 / g.1,
        100.0 * cheetah.0 / g.0,
        100.0 * cheetah.1 / g.1,
        100.0 * ant.0 / g.0,
        100.0 * ant.1 / g.1,
    );
    println!();
    println!("element-wise costs: wall median, best, on-CPU median");
    let xs: Vec<f32> = (0..256 * 320)
        .map(|i| ((i % 997) as f32 / 997.0 - 0.5) * 6.0)
        .collect();
    bench_elementwise("f32 libm tanh", &xs, f32::tanh);
    bench_elementwise(
        "f32 fast_tanh_f32 (critic)",
        &xs,
        zoac_core::mlp_critic::fast_tanh_f32,
    );
    // The forward pass's `tanh(z + b)` over 320 columns of 256: the portable loop (as the
    // critic runs it without AVX-512) and the AVX-512 kernel (bit-identical, tested).
    let bias: Vec<f32> = (0..256).map(|i| (i as f32 / 256.0 - 0.5) * 0.2).collect();
    for kernel in [false, true] {
        if kernel && !zoac_core::simd::available() {
            continue;
        }
        let mut z = xs.clone();
        let t = time(9, || {
            z.copy_from_slice(&xs);
            if !kernel || !zoac_core::simd::bias_tanh_f32(&mut z, &bias) {
                for col in z.chunks_exact_mut(256) {
                    for (x, &b) in col.iter_mut().zip(&bias) {
                        *x = zoac_core::mlp_critic::fast_tanh_f32(*x + b);
                    }
                }
            }
            black_box(&z);
        });
        let n = xs.len() as f64;
        println!(
            "{:<26} {:>8.2} {:>8.2} {:>8.2} ns/element (copy included)",
            if kernel {
                "bias + tanh, AVX-512"
            } else {
                "bias + tanh, portable loop"
            },
            t.median * 1e9 / n,
            t.best * 1e9 / n,
            t.cpu * 1e9 / n
        );
    }
    let xd: Vec<f64> = xs.iter().map(|&x| f64::from(x)).collect();
    bench_elementwise("f64 libm tanh (critic f64)", &xd, f64::tanh);
    // One Adam step over the critic's weights (11 → 256 → 256 → 1).
    let c = MlpCritic::<f32>::new(11, &MlpCriticConfig::default(), &mut ZRng::seed_from_u64(1))
        .unwrap();
    let dim = c.num_weights();
    let mut adam = zoac_core::Adam::<f32>::new(dim, zoac_core::AdamConfig::with_lr(3e-4)).unwrap();
    let mut params = c.params().to_vec();
    let grad: Vec<f32> = (0..dim).map(|i| ((i % 13) as f32 - 6.0) * 1e-3).collect();
    let t = time(9, || {
        adam.step(&mut params, &grad).unwrap();
        black_box(&params);
    });
    println!(
        "Adam step, {dim} f32 weights   {:>8.1} {:>8.1} {:>8.1} µs",
        t.median * 1e6,
        t.best * 1e6,
        t.cpu * 1e6
    );
    // What an exact Adam step cannot go below: its square root, `+ ε` and division per weight
    // (IEEE-exact, so no reciprocal estimates), nothing else, vectorized by the compiler. Over
    // the same weights (L2-resident, as in the fit) and over 4096 of them (L1-resident).
    let v: Vec<f32> = grad.iter().map(|g| g * g + 1e-6).collect();
    for (label, len) in [("all", dim), ("4096 (L1)", 4096)] {
        let (m, v) = (&grad[..len], &v[..len]);
        let mut q = vec![0.0f32; len];
        let t = time(9, || {
            for ((q, &m), &v) in q.iter_mut().zip(m).zip(v) {
                *q = m / (v.sqrt() + 1e-8);
            }
            black_box(&q);
        });
        println!(
            "sqrt + ε + div alone, {label:<9} {:>8.3} {:>8.3} {:>8.3} ns/weight ({:.1} µs for {dim})",
            t.median * 1e9 / len as f64,
            t.best * 1e9 / len as f64,
            t.cpu * 1e9 / len as f64,
            t.best * 1e6 * dim as f64 / len as f64
        );
    }
}
