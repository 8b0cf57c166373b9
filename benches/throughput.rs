//! End-to-end ZOAC training throughput against the physics-and-math limit.
//!
//! `cargo bench --bench throughput [-- FILTER]` (FILTER: a substring of a case name,
//! `hopper-linear`, `hopper-neural`, `halfcheetah-linear`). For every case and for 1 and 2
//! threads (a rayon pool of that size, everything run inside `install`), measured back to back
//! in the same process:
//!
//! 1. **raw physics**: one `MjData` per thread on the task's compiled model, `mj_step` ×
//!    frame_skip per env step with uniform random ctrl in the control range, all threads at once
//!    (`broadcast`); resets (on the task's termination rule, or every 1000 steps) are not timed;
//!    steps/s summed over threads;
//! 2. **G**: nalgebra's `gemm` in f32 at the critic's shapes and strides (the five products of
//!    a (256, 256) critic's forward and backward pass at its real minibatch size), one product
//!    per thread at once (nalgebra's `matrixmultiply` is built without its `threading` feature,
//!    so one `gemm` uses one core); G = the best shape's GFLOP/s summed over threads, and the
//!    flop-weighted rate of the whole mix for reference;
//! 3. **F**: critic flops per env step, `F = f_fwd + M · f_fit` with
//!    `f_fwd = MlpCritic::flops_per_sample_forward` (the value pass over every visited state)
//!    and `f_fit = MlpCritic::flops_per_sample_fit` (forward products + weight gradients
//!    `δAᵀ` + propagated errors `Wᵀδ`, i.e. forward + backward ≈ 3× the forward products,
//!    minus the unneeded input-layer `Wᵀδ`);
//! 4. **end-to-end**: `zoac_core::Trainer` (`eval_every = 0`), 3 warm-up iterations, then 3
//!    blocks of 20 iterations; env steps/s of the median block;
//! 5. the limit `1 / (1/raw + F/G)`, the ratio end-to-end / limit, and the 2-thread / 1-thread
//!    ratio.
//!
//! Also reported to show where the time goes: the same training without a critic
//! (`use_critic = false`, rollouts + actor step only) and the critic's `values` + `fit` on one
//! iteration's worth of rows, alone on one thread.
//!
//! Run without a filter, the table replaces the section "End-to-end throughput" of
//! `docs/performance.md` (created if absent; other sections are kept).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{DMatrixView, DMatrixViewMut};
use rand::{RngExt, SeedableRng};
use rayon::ThreadPool;
use std::error::Error;
use std::fmt::Write as _;
use std::hint::black_box;
use std::sync::Mutex;
use std::time::Instant;
use zoac::core::seed::ZRng;
use zoac::core::{
    Algorithm, Critic, Env, EnvFactory, MlpCritic, MlpCriticConfig, Policy, TrainConfig, Trainer,
    ZoacConfig,
};
use zoac::envs::mujoco::{
    Data, HalfCheetah, HalfCheetahConfig, Hopper, HopperConfig, MujocoFactory, Task,
};
use zoac::policies::{Linear, LinearConfig, Mlp, MlpConfig};

type BoxResult<T> = Result<T, Box<dyn Error + Send + Sync>>;

const THREADS: [usize; 2] = [1, 2];
const WARMUP_ITERS: usize = 3;
const BLOCK_ITERS: usize = 20;
const BLOCKS: usize = 3;
/// Env steps per thread per repetition of the raw-physics measurement.
const RAW_STEPS: usize = 6000;
const RAW_REPS: usize = 7;
const GEMM_REPS: usize = 15;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs.get(xs.len() / 2).copied().unwrap_or(f64::NAN)
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum PolicyKind {
    Linear,
    Neural,
}

/// One benchmark case: task, policy and the ZOAC sizes.
#[derive(Clone, Debug)]
struct Case {
    name: &'static str,
    policy: PolicyKind,
    /// `n`.
    workers: usize,
    /// `N`.
    rollout_len: usize,
    /// `H`.
    segments: usize,
    /// `L` (`M` stays at the default 3).
    minibatches: usize,
}

impl Case {
    fn zoac(&self, use_critic: bool) -> ZoacConfig {
        ZoacConfig {
            workers: self.workers,
            rollout_len: self.rollout_len,
            segments: self.segments,
            critic: MlpCriticConfig {
                minibatches: self.minibatches,
                ..MlpCriticConfig::default()
            },
            use_critic,
            ..ZoacConfig::default()
        }
    }
    fn rows(&self) -> usize {
        self.workers * self.rollout_len * self.segments
    }
    fn batch(&self) -> usize {
        self.rows().div_ceil(self.minibatches)
    }
}

/// One row of the table.
#[derive(Clone, Debug)]
struct Row {
    case: &'static str,
    threads: usize,
    raw: f64,
    g_best: f64,
    g_mix: f64,
    flops: f64,
    limit: f64,
    e2e: f64,
    no_critic: f64,
    critic_ms: f64,
    steps_per_iter: f64,
    theta_sum: f64,
}

// ---------------------------------------------------------------------------------------------
// (1) Raw physics.

/// Aggregate env steps/s of `threads` MjData stepping at once (`mj_step` × frame_skip, random
/// ctrl). `unhealthy` says when to reset (as the task would terminate); resets are not timed.
fn raw_physics<T: Task>(
    pool: &ThreadPool,
    factory: &MujocoFactory<T>,
    unhealthy: fn(&Data) -> bool,
) -> BoxResult<f64> {
    let threads = pool.current_num_threads();
    let frame_skip = T::frame_skip(factory.config());
    let model = factory.model();
    let ranges: Vec<[f64; 2]> = model.actuator_ctrlrange().to_vec();
    let mut datas = Vec::with_capacity(threads);
    for _ in 0..threads {
        datas.push(Mutex::new(Data::try_new(model.clone())?));
    }
    let run = |rep: usize| -> Vec<f64> {
        pool.broadcast(|ctx| {
            let i = ctx.index();
            let Some(slot) = datas.get(i) else {
                return 0.0;
            };
            let Ok(mut data) = slot.lock() else {
                return 0.0;
            };
            let mut rng = ZRng::seed_from_u64((rep * 1000 + i) as u64);
            let mut busy = 0.0;
            let mut done = 0usize;
            while done < RAW_STEPS {
                // Reset (untimed): qpos0 plus a little noise, as the tasks do.
                data.reset();
                for q in data.qpos_mut().iter_mut() {
                    *q += rng.random_range(-5e-3..5e-3);
                }
                data.forward();
                let t = Instant::now();
                let mut k = 0usize;
                while k < 1000 && done < RAW_STEPS {
                    for (c, r) in data.ctrl_mut().iter_mut().zip(&ranges) {
                        *c = rng.random_range(r[0]..r[1]);
                    }
                    for _ in 0..frame_skip {
                        data.step();
                    }
                    k += 1;
                    done += 1;
                    if unhealthy(&data) {
                        break;
                    }
                }
                busy += t.elapsed().as_secs_f64();
            }
            done as f64 / busy
        })
    };
    run(usize::MAX / 2000); // warm-up
    let reps: Vec<f64> = (0..RAW_REPS).map(|r| run(r).iter().sum()).collect();
    Ok(median(reps))
}

fn hopper_unhealthy(d: &Data) -> bool {
    let q = d.qpos();
    let z = q.get(1).copied().unwrap_or(0.0);
    let a = q.get(2).copied().unwrap_or(0.0);
    let state_ok = q.iter().skip(2).chain(d.qvel()).all(|v| v.abs() < 100.0);
    !(state_ok && z > 0.7 && a.abs() < 0.2)
}

fn never(_: &Data) -> bool {
    false
}

// ---------------------------------------------------------------------------------------------
// (2) G: gemm at the critic's shapes.

/// One of the critic's products: `C (m × n) = A (m × k) · B (k × n)`, with A and/or B read as
/// transposed (strided) views as the critic reads them.
#[derive(Clone, Copy, Debug)]
struct Shape {
    label: &'static str,
    m: usize,
    k: usize,
    n: usize,
    a_t: bool,
    b_t: bool,
}

/// The five `gemm`s of one minibatch of a `(h, h)` critic over `d` inputs, batch `b`
/// (the scalar output layer is done with dot products, not `gemm`).
fn critic_shapes(d: usize, h: usize, b: usize) -> Vec<Shape> {
    vec![
        Shape {
            label: "fwd W1·X",
            m: h,
            k: d,
            n: b,
            a_t: false,
            b_t: false,
        },
        Shape {
            label: "fwd W2·A1",
            m: h,
            k: h,
            n: b,
            a_t: false,
            b_t: false,
        },
        Shape {
            label: "bwd δ2·A1ᵀ",
            m: h,
            k: b,
            n: h,
            a_t: false,
            b_t: true,
        },
        Shape {
            label: "bwd W2ᵀ·δ2",
            m: h,
            k: h,
            n: b,
            a_t: true,
            b_t: false,
        },
        Shape {
            label: "bwd δ1·Xᵀ",
            m: h,
            k: b,
            n: d,
            a_t: false,
            b_t: true,
        },
    ]
}

impl Shape {
    fn flops(&self) -> f64 {
        2.0 * (self.m * self.k * self.n) as f64
    }
}

/// Seconds per product (median) of `shape` on each thread of `pool`, all threads at once.
fn gemm_times(pool: &ThreadPool, shape: Shape) -> Vec<f64> {
    let Shape {
        m, k, n, a_t, b_t, ..
    } = shape;
    pool.broadcast(|ctx| {
        let fill = |len: usize, s: usize| -> Vec<f32> {
            (0..len)
                .map(|i| ((i * 7 + s + ctx.index()) % 13) as f32 / 13.0 - 0.5)
                .collect()
        };
        let a = fill(m * k, 1);
        let b = fill(k * n, 2);
        let mut c = vec![0.0f32; m * n];
        // A stored m × k column-major, or k × m column-major and read transposed.
        let (ars, acs) = if a_t { (k, 1) } else { (1, m) };
        let (brs, bcs) = if b_t { (n, 1) } else { (1, k) };
        // Enough products per repetition to last ~2 ms.
        let per = ((2e-3 * 50e9 / shape.flops()) as usize).max(1);
        let mut ts = Vec::with_capacity(GEMM_REPS);
        for rep in 0..=GEMM_REPS {
            let t = Instant::now();
            for _ in 0..per {
                let av = DMatrixView::from_slice_with_strides(&a, m, k, ars, acs);
                let bv = DMatrixView::from_slice_with_strides(&b, k, n, brs, bcs);
                DMatrixViewMut::from_slice(&mut c, m, n).gemm(1.0, &av, &bv, 0.0);
                black_box(&mut c);
            }
            if rep > 0 {
                ts.push(t.elapsed().as_secs_f64() / per as f64);
            }
        }
        median(ts)
    })
}

/// (best shape's GFLOP/s, flop-weighted GFLOP/s of the whole mix), summed over threads.
fn gemm_rate(pool: &ThreadPool, shapes: &[Shape]) -> (f64, f64) {
    let threads = pool.current_num_threads();
    let mut best = 0.0f64;
    let (mut flops, mut secs) = (0.0, 0.0);
    for s in shapes {
        let ts = gemm_times(pool, *s);
        let rate: f64 = ts.iter().map(|t| s.flops() / t).sum();
        eprintln!(
            "  gemm {:<12} {:>4}×{:>4}×{:>4} {threads} thr: {:6.1} GFLOP/s",
            s.label,
            s.m,
            s.k,
            s.n,
            rate / 1e9
        );
        best = best.max(rate);
        flops += s.flops();
        secs += median(ts);
    }
    (best / 1e9, threads as f64 * flops / secs / 1e9)
}

// ---------------------------------------------------------------------------------------------
// (4) End-to-end.

/// (median block env steps/s, mean steps per iteration, Σθ at the end).
fn end_to_end<F: EnvFactory, P: Policy + Clone>(
    pool: &ThreadPool,
    config: TrainConfig,
    factory: F,
    policy: P,
) -> BoxResult<(f64, f64, f64)> {
    let mut trainer = Trainer::new(config, factory, policy)?;
    pool.install(|| -> BoxResult<(f64, f64, f64)> {
        for _ in 0..WARMUP_ITERS {
            trainer.iterate()?;
        }
        let mut rates = Vec::with_capacity(BLOCKS);
        let mut steps_total = 0u64;
        for _ in 0..BLOCKS {
            let t = Instant::now();
            let mut steps = 0u64;
            for _ in 0..BLOCK_ITERS {
                steps += trainer.iterate()?.iter_steps;
            }
            rates.push(steps as f64 / t.elapsed().as_secs_f64());
            steps_total += steps;
        }
        let per_iter = steps_total as f64 / (BLOCKS * BLOCK_ITERS) as f64;
        Ok((median(rates), per_iter, trainer.theta().iter().sum()))
    })
}

/// Median seconds of the critic's `values` (over rows + a few bootstrap rows) and `fit` on one
/// iteration's rows, on the calling thread.
fn critic_time(case: &Case, obs_dim: usize) -> BoxResult<f64> {
    let cfg = case.zoac(true).critic;
    let mut critic = MlpCritic::<f32>::new(obs_dim, &cfg, &mut ZRng::seed_from_u64(1))?;
    let rows = case.rows();
    let mut r = ZRng::seed_from_u64(2);
    let obs: Vec<f64> = (0..(rows + case.workers) * obs_dim)
        .map(|_| r.random_range(-2.0..2.0))
        .collect();
    let targets: Vec<f64> = (0..rows).map(|_| r.random_range(-5.0..50.0)).collect();
    let mut values = vec![0.0; rows + case.workers];
    let mut ts = Vec::new();
    for rep in 0..8 {
        let t = Instant::now();
        critic.values(&obs, &mut values)?;
        critic.fit(&obs[..rows * obs_dim], &targets, &mut r)?;
        if rep > 0 {
            ts.push(t.elapsed().as_secs_f64());
        }
    }
    Ok(median(ts))
}

// ---------------------------------------------------------------------------------------------

fn run_case<T: Task>(
    case: &Case,
    factory: MujocoFactory<T>,
    unhealthy: fn(&Data) -> bool,
) -> BoxResult<Vec<Row>>
where
    MujocoFactory<T>: EnvFactory,
{
    let probe = factory.make()?;
    let (od, ad) = (probe.obs_dim(), probe.act_dim());
    let bounds = probe.action_space();
    drop(probe);
    let critic = MlpCritic::<f32>::new(od, &case.zoac(true).critic, &mut ZRng::seed_from_u64(0))?;
    let flops = critic.flops_per_sample_forward() + 3.0 * critic.flops_per_sample_fit();
    let shapes = critic_shapes(od, 256, case.batch());
    let critic_s = critic_time(case, od)?;
    let mut rows = Vec::new();
    for threads in THREADS {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let raw = raw_physics(&pool, &factory, unhealthy)?;
        let (g_best, g_mix) = gemm_rate(&pool, &shapes);
        let limit = 1.0 / (1.0 / raw + flops / (g_best * 1e9));
        let run = |use_critic: bool| -> BoxResult<(f64, f64, f64)> {
            let config = TrainConfig {
                seed: 7,
                algorithm: Algorithm::Zoac(case.zoac(use_critic)),
                eval_every: 0,
                ..TrainConfig::default()
            };
            match case.policy {
                PolicyKind::Linear => {
                    let p = Linear::new(od, ad, &LinearConfig::default())?;
                    end_to_end(&pool, config, factory.clone(), p)
                }
                PolicyKind::Neural => {
                    let mut rng = ZRng::seed_from_u64(3);
                    let p = Mlp::new(od, ad, &bounds, &MlpConfig::default(), &mut rng)?;
                    end_to_end(&pool, config, factory.clone(), p)
                }
            }
        };
        let (e2e, steps_per_iter, theta_sum) = run(true)?;
        let (no_critic, _, _) = run(false)?;
        let row = Row {
            case: case.name,
            threads,
            raw,
            g_best,
            g_mix,
            flops,
            limit,
            e2e,
            no_critic,
            critic_ms: critic_s * 1e3,
            steps_per_iter,
            theta_sum,
        };
        eprintln!("{row:?}");
        rows.push(row);
    }
    Ok(rows)
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| case | thr | raw physics steps/s | G GFLOP/s (best; mix) | F kFLOP/step | limit steps/s | end-to-end steps/s | e2e / limit | e2e 2t/1t | raw 2t/1t | no-critic steps/s | critic ms/iter (1 thr) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let one = rows
            .iter()
            .find(|o| o.case == r.case && o.threads == 1 && r.threads != 1);
        let (e2e_sc, raw_sc) = match one {
            Some(o) => (
                format!("{:.2}×", r.e2e / o.e2e),
                format!("{:.2}×", r.raw / o.raw),
            ),
            None => ("".into(), "".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {:.1}; {:.1} | {:.0} | {:.0} | {:.0} | {:.0} % | {} | {} | {:.0} | {:.1} |",
            r.case,
            r.threads,
            r.raw,
            r.g_best,
            r.g_mix,
            r.flops / 1e3,
            r.limit,
            r.e2e,
            100.0 * r.e2e / r.limit,
            e2e_sc,
            raw_sc,
            r.no_critic,
            r.critic_ms,
        );
    }
    s
}

fn notes(cases: &[Case], rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Cases (ZOAC defaults otherwise: σ = 0.04, critic (256, 256) tanh f32, M = 3 epochs):"
    );
    for c in cases {
        let spi = rows
            .iter()
            .find(|r| r.case == c.name)
            .map_or(f64::NAN, |r| r.steps_per_iter);
        let _ = writeln!(
            s,
            "- `{}`: n = {}, N = {}, H = {}, L = {} → {} rows/iteration at most ({:.0} on average: \
             segments are cut by episode ends), minibatch {}.",
            c.name,
            c.workers,
            c.rollout_len,
            c.segments,
            c.minibatches,
            c.rows(),
            spi,
            c.batch()
        );
    }
    for t in THREADS {
        let sums: Vec<String> = rows
            .iter()
            .filter(|r| r.threads == t)
            .map(|r| format!("{:.6e}", r.theta_sum))
            .collect();
        let _ = writeln!(
            s,
            "\nΣθ after the timed iterations, {t} thread(s): {}.",
            sums.join(", ")
        );
    }
    s
}

/// Replaces (or appends) the section `## End-to-end throughput` of `docs/performance.md`.
fn write_doc(body: &str) -> BoxResult<()> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("performance.md");
    let old = std::fs::read_to_string(&path).unwrap_or_else(|_| "# Performance\n".into());
    const HEAD: &str = "## End-to-end throughput";
    let section = format!("{HEAD}\n\n{body}");
    let new = match old.find(HEAD) {
        Some(start) => {
            let after = start + HEAD.len();
            let end = old[after..]
                .find("\n## ")
                .map_or(old.len(), |e| after + e + 1);
            format!("{}{}{}", &old[..start], section, &old[end..])
        }
        None => format!(
            "{}\n{}",
            old.trim_end_matches('\n').to_string() + "\n",
            section
        ),
    };
    std::fs::write(&path, new)?;
    println!("wrote {}", path.display());
    Ok(())
}

/// `ZOAC_THROUGHPUT_PROFILE=ITERS`: only the end-to-end training of the chosen cases, for
/// `ITERS` iterations on `ZOAC_THROUGHPUT_THREADS` (default 1) threads — a steady workload to
/// run under `perf record`.
fn profile_only(cases: &[Case], iters: usize) -> BoxResult<()> {
    let threads: usize = std::env::var("ZOAC_THROUGHPUT_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    for case in cases {
        let config = TrainConfig {
            seed: 7,
            algorithm: Algorithm::Zoac(case.zoac(true)),
            eval_every: 0,
            ..TrainConfig::default()
        };
        let t = Instant::now();
        let steps = if case.name.starts_with("hopper") {
            profile_run(
                &pool,
                case,
                config,
                Hopper::factory(HopperConfig::default())?,
                iters,
            )?
        } else {
            let f = HalfCheetah::factory(HalfCheetahConfig::default())?;
            profile_run(&pool, case, config, f, iters)?
        };
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{} {threads} thr: {iters} iterations, {steps} steps, {:.0} steps/s",
            case.name,
            steps as f64 / secs
        );
    }
    Ok(())
}

fn profile_run<T: Task>(
    pool: &ThreadPool,
    case: &Case,
    config: TrainConfig,
    factory: MujocoFactory<T>,
    iters: usize,
) -> BoxResult<u64>
where
    MujocoFactory<T>: EnvFactory,
{
    let probe = factory.make()?;
    let (od, ad, bounds) = (probe.obs_dim(), probe.act_dim(), probe.action_space());
    drop(probe);
    fn go<F: EnvFactory, P: Policy + Clone>(
        pool: &ThreadPool,
        config: TrainConfig,
        factory: F,
        policy: P,
        iters: usize,
    ) -> BoxResult<u64> {
        let mut trainer = Trainer::new(config, factory, policy)?;
        pool.install(|| -> BoxResult<u64> {
            let mut steps = 0;
            for _ in 0..iters {
                steps += trainer.iterate()?.iter_steps;
            }
            Ok(steps)
        })
    }
    match case.policy {
        PolicyKind::Linear => go(
            pool,
            config,
            factory,
            Linear::new(od, ad, &LinearConfig::default())?,
            iters,
        ),
        PolicyKind::Neural => {
            let p = Mlp::new(
                od,
                ad,
                &bounds,
                &MlpConfig::default(),
                &mut ZRng::seed_from_u64(3),
            )?;
            go(pool, config, factory, p, iters)
        }
    }
}

fn main() -> BoxResult<()> {
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with("--"));
    let cases = vec![
        Case {
            name: "hopper-linear",
            policy: PolicyKind::Linear,
            workers: 4,
            rollout_len: 20,
            segments: 16,
            minibatches: 4,
        },
        Case {
            name: "hopper-neural",
            policy: PolicyKind::Neural,
            workers: 8,
            rollout_len: 10,
            segments: 32,
            minibatches: 12,
        },
        Case {
            name: "halfcheetah-linear",
            policy: PolicyKind::Linear,
            workers: 4,
            rollout_len: 20,
            segments: 16,
            minibatches: 12,
        },
    ];
    let chosen: Vec<Case> = cases
        .iter()
        .filter(|c| filter.as_deref().is_none_or(|f| c.name.contains(f)))
        .cloned()
        .collect();
    if let Some(iters) = std::env::var("ZOAC_THROUGHPUT_PROFILE")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        return profile_only(&chosen, iters);
    }
    let load_before = loadavg();
    let started = Instant::now();
    let mut rows = Vec::new();
    for case in &chosen {
        if case.name.starts_with("hopper") {
            rows.extend(run_case(
                case,
                Hopper::factory(HopperConfig::default())?,
                hopper_unhealthy,
            )?);
        } else {
            rows.extend(run_case(
                case,
                HalfCheetah::factory(HalfCheetahConfig::default())?,
                never,
            )?);
        }
    }
    let t = table(&rows);
    let n = notes(&chosen, &rows);
    println!("\n{t}\n{n}");
    let load_after = loadavg();
    println!(
        "load average before / after: {load_before} / {load_after}; {:.0} s",
        started.elapsed().as_secs_f64()
    );
    if filter.is_none() {
        let date = std::process::Command::new("date")
            .args(["-u", "+%Y-%m-%d %H:%M UTC"])
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default();
        let commit = std::process::Command::new("git")
            .args(["rev-parse", "--short", "HEAD"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default();
        let body = format!(
            "Command: `cargo bench --bench throughput` (source: `benches/throughput.rs`, which \
             documents each measurement). Measured {date} at commit {commit} (working tree may \
             differ), on a 2-core machine shared with other builds (load average before / after: \
             {load_before} / {load_after}).\n\n\
             - raw physics: `mj_step` × frame_skip alone, one `MjData` per thread, random ctrl, \
             resets untimed; steps/s summed over threads.\n\
             - G: nalgebra `gemm` (f32) at the critic's five product shapes and strides at its \
             minibatch size, one product per thread at once (`matrixmultiply` is single-threaded \
             here); best shape, and the flop-weighted mix.\n\
             - F = f_fwd + M · f_fit per env step, f_fwd = `MlpCritic::flops_per_sample_forward`, \
             f_fit = `MlpCritic::flops_per_sample_fit` (forward + backward products).\n\
             - limit = 1 / (1/raw + F/G_best); end-to-end: `Trainer::iterate` with \
             `eval_every = 0`, median of {BLOCKS} blocks of {BLOCK_ITERS} iterations after \
             {WARMUP_ITERS} warm-up.\n\
             - no-critic: the same training with `use_critic = false`; critic ms/iter: \
             `values` + `fit` on one iteration's rows, alone on one thread.\n\n{t}\n{n}"
        );
        write_doc(&body)?;
    }
    Ok(())
}
