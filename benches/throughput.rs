//! End-to-end ZOAC training throughput against the physics-and-math limit.
//!
//! `cargo bench --bench throughput [-- FILTER]` (FILTER: a substring of a case name,
//! `hopper-linear`, `hopper-neural`, `halfcheetah-linear`; `hopper-linear` also matches
//! `hopper-linear-l64`, the former minibatch count, `hopper-linear-aaf`, the default with the
//! actor's advantages after the critic's fit, `hopper-linear-n8N10`, the Hopper variant
//! with n = 8, N = 10, `hopper-linear-n8N10-aaf`, the same with the actor's advantages
//! after the critic's fit, whose fit cannot overlap the next rollouts, `-aaf-m1`, that with one
//! critic epoch instead of three, and `-aafd`, that with the actor's step one iteration late,
//! whose fit overlaps the next rollouts again). For every case and for 1 and 2
//! threads (a rayon pool of that size, everything run inside `install`), measured back to back
//! in the same process:
//!
//! 1. **raw physics**: one `MjData` per thread on the task's compiled model, `mj_step` ×
//!    frame_skip per env step, all threads at once (`broadcast`), steps/s summed over threads.
//!    The ctrl sequences are the training's own: an untimed run of the same training (same
//!    seed, same iterations, tasks wrapped in a recorder) logs every episode's reset state and
//!    actions, and the threads replay random episodes (resets untimed). For reference also
//!    uniform random ctrl (resets when Hopper is unhealthy, or every 1000 steps);
//! 2. **G**: the best f32 matrix-product rate at the critic's shapes and strides (the five
//!    products of a (256, 256) critic's forward and backward pass at its real minibatch size):
//!    per shape the better of nalgebra's `gemm` (matrixmultiply) and, where it applies (`A`
//!    column-major) and the CPU has AVX-512, the critic's own kernel (`zoac_core::simd`), one
//!    product per thread at once (nalgebra's `matrixmultiply` is built without its `threading`
//!    feature, so one `gemm` uses one core); G = the best shape's GFLOP/s summed over threads,
//!    and the flop-weighted rate of the whole mix for reference;
//! 3. **F**: critic flops per env step, `F = f_fwd + M · f_fit` with
//!    `f_fwd = MlpCritic::flops_per_sample_forward` (the value pass over every visited state)
//!    and `f_fit = MlpCritic::flops_per_sample_fit` (forward products + weight gradients
//!    `δAᵀ` + propagated errors `Wᵀδ`, i.e. forward + backward ≈ 3× the forward products,
//!    minus the unneeded input-layer `Wᵀδ`); `2 · f_fwd` for the case with the actor's
//!    advantages after the fit, whose rows are valued a second time;
//! 4. **end-to-end**: `zoac_core::Trainer` (`eval_every = 0`), 3 warm-up iterations, then 3
//!    blocks of 20 iterations; env steps/s of the median block;
//!    every measurement of 1–4 is repeated in 5 interleaved rounds and the best round taken;
//! 5. the limit `1 / (1/raw + F/G)`, the ratio end-to-end / limit, and the 2-thread / 1-thread
//!    ratio;
//! 6. **paired**, iteration by iteration: one trainer per thread count (same seed, so the same
//!    iterations), the two taking turns one iteration at a time; right after each iteration, on
//!    the same threads, raw physics for its env steps and its critic flops at G's product. The
//!    ratios come from times taken within a second of each other, so a host whose speed
//!    changes from minute to minute (the shared VMs here) slows both sides alike; 1–5 take
//!    the best of rounds minutes apart, which such a host can skew either way. Beside them:
//!    the raw physics' slowest thread (what physics alone gives with an iteration's barrier),
//!    the VM's stolen CPU during the iterations (`/proc/stat`), and the ratios over the
//!    iterations with none stolen.
//!
//! Also reported to show where the time goes: the same training without a critic
//! (`use_critic = false`, rollouts + actor step only), the critic's `values` and `fit` on one
//! iteration's rows alone on one thread, everything again per on-CPU second
//! (`/proc/*/schedstat`), and the share of the machine other processes used meanwhile.
//!
//! Run without a filter, the tables replace the section "End-to-end throughput" of
//! `docs/performance.md` (created if absent; other sections are kept).
//!
//! `ZOAC_THROUGHPUT_MINIBATCHES=4,32` adds Hopper linear cases with those critic minibatch
//! counts (`-- hopper-linear` runs them beside the default's 20 and the former default's 64).
//!
//! Four extra modes (environment variables; nothing is written):
//! * `ZOAC_THROUGHPUT_PAIRED=1`: only the paired measurement (6), a few minutes for all cases;
//! * `ZOAC_THROUGHPUT_PROFILE=ITERS` (and `ZOAC_THROUGHPUT_THREADS`, default 1): only the
//!   end-to-end training, for `perf record`;
//! * `ZOAC_THROUGHPUT_FIT_LANES=1`: the critic's fit on one thread and on two at several
//!   minibatch sizes (where the fit starts splitting its products over the pool);
//! * `ZOAC_THROUGHPUT_SCHEDULE=1`: one iteration's work (rollouts, critic fit, values) under
//!   four schedules on 1 and 2 threads, to see what balances the two threads.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{DMatrixView, DMatrixViewMut};
use rand::{RngExt, SeedableRng};
use rayon::ThreadPool;
use rayon::prelude::*;
use std::error::Error;
use std::fmt::Write as _;
use std::hint::black_box;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use zoac::core::seed::ZRng;
use zoac::core::{
    Algorithm, BoxSpace, Critic, Env, EnvFactory, MlpCritic, MlpCriticConfig, Parameterized,
    Policy, Step, TrainConfig, Trainer, ZoacConfig,
};
use zoac::envs::mujoco::{
    Data, HalfCheetah, HalfCheetahConfig, Hopper, HopperConfig, MujocoEnv, MujocoFactory, Task,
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
    /// `L`.
    minibatches: usize,
    /// `M` (3, Table 3's, in every case but one).
    epochs: usize,
    /// New episodes at every iteration (as `configs/zoac-halfcheetah-linear.toml`).
    restart_episodes: bool,
    /// The actor's advantages from the critic after its fit: the fit cannot overlap the next
    /// rollouts, and every row is valued twice.
    advantages_after_fit: bool,
    /// With `advantages_after_fit`: the actor's step one iteration late, so the fit overlaps
    /// the next rollouts again (rows still valued twice).
    delayed_actor_step: bool,
}

impl Case {
    fn zoac(&self, use_critic: bool) -> ZoacConfig {
        ZoacConfig {
            workers: self.workers,
            rollout_len: self.rollout_len,
            segments: self.segments,
            critic: MlpCriticConfig {
                minibatches: self.minibatches,
                epochs: self.epochs,
                ..MlpCriticConfig::default()
            },
            use_critic,
            restart_episodes: self.restart_episodes,
            advantages_after_fit: use_critic && self.advantages_after_fit,
            delayed_actor_step: use_critic && self.advantages_after_fit && self.delayed_actor_step,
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

// ---------------------------------------------------------------------------------------------
// (1) Raw physics.

/// One recorded training episode: the state after its reset and the actions applied.
#[derive(Clone, Debug, Default)]
struct Episode {
    qpos: Vec<f64>,
    qvel: Vec<f64>,
    /// `steps × nu`, row-major.
    actions: Vec<f64>,
}

/// A task instance that records what training does to it (for the replay); used only in an
/// untimed recording run.
struct Recorder<T: Task> {
    env: MujocoEnv<T>,
    current: Option<Episode>,
    log: Arc<Mutex<Vec<Episode>>>,
}

impl<T: Task> Recorder<T> {
    fn flush(&mut self) {
        if let Some(e) = self.current.take()
            && !e.actions.is_empty()
            && let Ok(mut log) = self.log.lock()
        {
            log.push(e);
        }
    }
}

impl<T: Task> Drop for Recorder<T> {
    fn drop(&mut self) {
        self.flush();
    }
}

impl<T: Task> Env for Recorder<T> {
    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }
    fn act_dim(&self) -> usize {
        self.env.act_dim()
    }
    fn action_space(&self) -> BoxSpace {
        self.env.action_space()
    }
    fn observation_space(&self) -> BoxSpace {
        self.env.observation_space()
    }
    fn max_episode_steps(&self) -> Option<usize> {
        self.env.max_episode_steps()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> zoac::core::Result<()> {
        self.flush();
        self.env.reset(seed, obs)?;
        self.current = Some(Episode {
            qpos: self.env.data().qpos().to_vec(),
            qvel: self.env.data().qvel().to_vec(),
            actions: Vec::new(),
        });
        Ok(())
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> zoac::core::Result<Step> {
        if let Some(e) = self.current.as_mut() {
            e.actions.extend_from_slice(action);
        }
        self.env.step(action, obs)
    }
}

/// Replays random recorded episodes on `data` for `steps` env steps: per episode
/// `mj_resetData`, qpos/qvel, `mj_forward` (untimed), then per step ctrl := action and
/// `mj_step` × frame_skip (timed). Returns (steps done, timed seconds).
fn replay_steps(
    data: &mut Data,
    episodes: &[Episode],
    rng: &mut ZRng,
    steps: usize,
    nu: usize,
    frame_skip: usize,
) -> (usize, f64) {
    let (mut done, mut busy) = (0usize, 0.0);
    while done < steps {
        let Some(e) = episodes.get(rng.random_range(0..episodes.len())) else {
            break;
        };
        data.reset();
        data.qpos_mut().copy_from_slice(&e.qpos);
        data.qvel_mut().copy_from_slice(&e.qvel);
        data.forward();
        let t = Instant::now();
        for a in e.actions.chunks_exact(nu).take(steps - done) {
            data.ctrl_mut().copy_from_slice(a);
            for _ in 0..frame_skip {
                data.step();
            }
            done += 1;
        }
        busy += t.elapsed().as_secs_f64();
    }
    (done, busy)
}

/// Aggregate env steps/s (wall, on-CPU) of `threads` MjData replaying recorded training
/// episodes at once: per episode `mj_resetData`, qpos/qvel, `mj_forward` (untimed), then per
/// step ctrl := action and `mj_step` × frame_skip (timed). Each repetition replays a random
/// sample of the episodes, `RAW_STEPS` steps per thread.
fn raw_replay<T: Task>(
    pool: &ThreadPool,
    factory: &MujocoFactory<T>,
    episodes: &[Episode],
) -> BoxResult<(f64, f64)> {
    let threads = pool.current_num_threads();
    let frame_skip = T::frame_skip(factory.config());
    let model = factory.model();
    let nu = usize::try_from(model.nu())?.max(1);
    if episodes.is_empty() {
        return Err("no episodes recorded".into());
    }
    let mut datas = Vec::with_capacity(threads);
    for _ in 0..threads {
        datas.push(Mutex::new(Data::try_new(model.clone())?));
    }
    let run = |rep: usize| -> Vec<(f64, f64)> {
        pool.broadcast(|ctx| {
            let i = ctx.index();
            let Some(Ok(mut data)) = datas.get(i).map(|d| d.lock()) else {
                return (0.0, 0.0);
            };
            let mut rng = ZRng::seed_from_u64((rep * 1000 + i) as u64);
            // On-CPU time over the whole run, resets included (≈ 1 % of it): the kernel
            // updates it only at ticks, too coarse for single episodes.
            let cpu_start = thread_cpu();
            let (done, busy) =
                replay_steps(&mut data, episodes, &mut rng, RAW_STEPS, nu, frame_skip);
            (done as f64 / busy, done as f64 / (thread_cpu() - cpu_start))
        })
    };
    run(1 << 40); // warm-up
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for r in 0..RAW_REPS {
        let per_thread = run(r);
        wall.push(per_thread.iter().map(|x| x.0).sum());
        cpu.push(per_thread.iter().map(|x| x.1).sum());
    }
    Ok((median(wall), median(cpu)))
}

/// Runs the end-to-end training once, untimed, through [`Recorder`]s: the same seed and
/// iterations as the timed run, so the very episodes it steps.
fn record_episodes<T: Task, P: Policy + Clone>(
    case: &Case,
    factory: &MujocoFactory<T>,
    policy: P,
) -> BoxResult<Vec<Episode>>
where
    MujocoFactory<T>: EnvFactory<Env = MujocoEnv<T>>,
{
    let log = Arc::new(Mutex::new(Vec::new()));
    {
        let (f, l) = (factory.clone(), log.clone());
        let make = move || -> zoac::core::Result<Recorder<T>> {
            Ok(Recorder {
                env: f.make()?,
                current: None,
                log: l.clone(),
            })
        };
        let mut trainer = Trainer::new(train_config(case, true), make, policy)?;
        for _ in 0..WARMUP_ITERS + BLOCKS * BLOCK_ITERS {
            trainer.iterate()?;
        }
    }
    let episodes = std::mem::take(&mut *log.lock().map_err(|_| "recorder log poisoned")?);
    Ok(episodes)
}

/// The run settings of a case.
fn train_config(case: &Case, use_critic: bool) -> TrainConfig {
    TrainConfig {
        seed: 7,
        algorithm: Algorithm::Zoac(case.zoac(use_critic)),
        eval_every: 0,
        ..TrainConfig::default()
    }
}

/// Aggregate env steps/s of `threads` MjData stepping at once (`mj_step` × frame_skip, random
/// ctrl). `unhealthy` says when to reset (as the task would terminate); resets are not timed.
fn raw_physics<T: Task>(
    pool: &ThreadPool,
    factory: &MujocoFactory<T>,
    unhealthy: fn(&Data) -> bool,
) -> BoxResult<(f64, f64)> {
    let threads = pool.current_num_threads();
    let frame_skip = T::frame_skip(factory.config());
    let model = factory.model();
    let ranges: Vec<[f64; 2]> = model.actuator_ctrlrange().to_vec();
    let mut datas = Vec::with_capacity(threads);
    for _ in 0..threads {
        datas.push(Mutex::new(Data::try_new(model.clone())?));
    }
    let run = |rep: usize| -> Vec<(f64, f64)> {
        pool.broadcast(|ctx| {
            let i = ctx.index();
            let Some(slot) = datas.get(i) else {
                return (0.0, 0.0);
            };
            let Ok(mut data) = slot.lock() else {
                return (0.0, 0.0);
            };
            let mut rng = ZRng::seed_from_u64((rep * 1000 + i) as u64);
            let mut busy = 0.0;
            let mut done = 0usize;
            // On-CPU time over the whole run, resets included (≈ 1 % of it): the kernel
            // updates it only at ticks, too coarse for single episodes.
            let cpu_start = thread_cpu();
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
            (done as f64 / busy, done as f64 / (thread_cpu() - cpu_start))
        })
    };
    run(1 << 40); // warm-up
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for r in 0..RAW_REPS {
        let per_thread = run(r);
        wall.push(per_thread.iter().map(|x| x.0).sum());
        cpu.push(per_thread.iter().map(|x| x.1).sum());
    }
    Ok((median(wall), median(cpu)))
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

/// One thread's operands of a product at `shape` (A, B filled with fixed values, C zero).
struct Operands {
    shape: Shape,
    a: Vec<f32>,
    b: Vec<f32>,
    c: Vec<f32>,
}

impl Operands {
    fn new(shape: Shape, seed: usize) -> Operands {
        let fill = |len: usize, s: usize| -> Vec<f32> {
            (0..len)
                .map(|i| ((i * 7 + s + seed) % 13) as f32 / 13.0 - 0.5)
                .collect()
        };
        let Shape { m, k, n, .. } = shape;
        Operands {
            shape,
            a: fill(m * k, 1),
            b: fill(k * n, 2),
            c: vec![0.0f32; m * n],
        }
    }

    /// Whether the critic's own AVX-512 kernel applies (A column-major, the CPU has it).
    fn own_kernel_applies(&self) -> bool {
        !self.shape.a_t && zoac_core::simd::available()
    }

    /// `C = A · B` once, with nalgebra's gemm (matrixmultiply) or the critic's own kernel.
    fn product(&mut self, own: bool) {
        let Shape {
            m, k, n, a_t, b_t, ..
        } = self.shape;
        // A stored m × k column-major, or k × m column-major and read transposed.
        let (ars, acs) = if a_t { (k, 1) } else { (1, m) };
        let (brs, bcs) = if b_t { (n, 1) } else { (1, k) };
        if own {
            zoac_core::simd::gemm_f32(&mut self.c, m, n, k, &self.a, m, &self.b, brs, bcs);
        } else {
            let av = DMatrixView::from_slice_with_strides(&self.a, m, k, ars, acs);
            let bv = DMatrixView::from_slice_with_strides(&self.b, k, n, brs, bcs);
            DMatrixViewMut::from_slice(&mut self.c, m, n).gemm(1.0, &av, &bv, 0.0);
        }
        black_box(&mut self.c);
    }
}

/// Seconds per product (best repetition) of `shape` on each thread of `pool`, all threads at
/// once, and whether the critic's own kernel gave it.
fn gemm_times(pool: &ThreadPool, shape: Shape) -> Vec<(f64, bool)> {
    pool.broadcast(|ctx| {
        let mut ops = Operands::new(shape, ctx.index());
        // Enough products per repetition to last ~2 ms.
        let per = ((2e-3 * 50e9 / shape.flops()) as usize).max(1);
        let mut best = (f64::INFINITY, false);
        // nalgebra's gemm (matrixmultiply), then — where it applies (A column-major) — the
        // critic's own AVX-512 kernel: G is the best rate either reaches.
        let kernel = ops.own_kernel_applies();
        for own in [false, true] {
            if own && !kernel {
                continue;
            }
            for rep in 0..=GEMM_REPS {
                let t = Instant::now();
                for _ in 0..per {
                    ops.product(own);
                }
                let secs = t.elapsed().as_secs_f64() / per as f64;
                if rep > 0 && secs < best.0 {
                    // The best repetition: the product's own speed, without preemption.
                    best = (secs, own);
                }
            }
        }
        best
    })
}

/// (best shape's GFLOP/s, flop-weighted GFLOP/s of the whole mix), summed over threads.
fn gemm_rate(pool: &ThreadPool, shapes: &[Shape]) -> (f64, f64) {
    let threads = pool.current_num_threads();
    let mut best = 0.0f64;
    let (mut flops, mut secs) = (0.0, 0.0);
    for s in shapes {
        let ts: Vec<f64> = gemm_times(pool, *s).iter().map(|t| t.0).collect();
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

/// What an end-to-end measurement gives.
#[derive(Clone, Copy, Debug)]
struct E2e {
    /// Median block env steps/s (wall clock).
    rate: f64,
    /// Median block env steps per on-CPU second of the process, times the threads.
    cpu_rate: f64,
    /// Mean env steps per iteration.
    steps_per_iter: f64,
    /// Σθ at the end.
    theta_sum: f64,
    /// Share of the machine's CPU used by other processes meanwhile.
    others_cpu: f64,
}

fn end_to_end<F: EnvFactory, P: Policy + Clone>(
    pool: &ThreadPool,
    config: TrainConfig,
    factory: F,
    policy: P,
) -> BoxResult<E2e> {
    let mut trainer = Trainer::new(config, factory, policy)?;
    pool.install(|| -> BoxResult<E2e> {
        for _ in 0..WARMUP_ITERS {
            trainer.iterate()?;
        }
        let threads = rayon::current_num_threads() as f64;
        let mut rates = Vec::with_capacity(BLOCKS);
        let mut cpu_rates = Vec::with_capacity(BLOCKS);
        let mut steps_total = 0u64;
        let cpu0 = CpuSample::now();
        for _ in 0..BLOCKS {
            let c = process_cpu();
            let t = Instant::now();
            let mut steps = 0u64;
            for _ in 0..BLOCK_ITERS {
                steps += trainer.iterate()?.iter_steps;
            }
            rates.push(steps as f64 / t.elapsed().as_secs_f64());
            cpu_rates.push(steps as f64 * threads / (process_cpu() - c));
            steps_total += steps;
        }
        let others_cpu = cpu0.others_share();
        Ok(E2e {
            rate: median(rates),
            cpu_rate: median(cpu_rates),
            steps_per_iter: steps_total as f64 / (BLOCKS * BLOCK_ITERS) as f64,
            theta_sum: trainer.theta().iter().sum(),
            others_cpu,
        })
    })
}

// ---------------------------------------------------------------------------------------------
// (6) The paired measurement: every iteration beside its own limit.

/// Iterations of the paired measurement, per thread count.
const PAIRED_ITERS: usize = 60;

/// One iteration of the paired measurement on one pool: wall seconds of the training
/// iteration, then of raw physics for the same env steps (replayed training episodes, resets
/// untimed) and of the same critic flops (F × steps) at G's product, on the same threads.
///
/// `raw_slowest` is the same burst's slowest thread (its timed seconds): what the physics
/// alone takes when the threads must all finish, as an iteration's do, before the next part
/// starts. `steal` and `jiffies` are the VM's stolen and total CPU jiffies (all CPUs,
/// `/proc/stat`) during the training iteration.
#[derive(Clone, Copy, Debug, Default)]
struct PairedIter {
    e2e: f64,
    raw: f64,
    raw_slowest: f64,
    gemm: f64,
    steal: f64,
    jiffies: f64,
    /// Stolen jiffies from the iteration's start to its bursts' end.
    steal_with_bursts: f64,
}

/// The paired measurement of one case on one thread count.
#[derive(Clone, Debug, Default)]
struct Paired {
    case: &'static str,
    threads: usize,
    iters: Vec<PairedIter>,
}

impl Paired {
    /// Σ limit time / Σ end-to-end time over all iterations: e2e / limit for the whole stretch.
    fn ratio_all(&self) -> f64 {
        let lim: f64 = self.iters.iter().map(|i| i.raw + i.gemm).sum();
        lim / self.iters.iter().map(|i| i.e2e).sum::<f64>()
    }
    /// e2e / limit of each iteration.
    fn ratios(&self) -> Vec<f64> {
        self.iters
            .iter()
            .map(|i| (i.raw + i.gemm) / i.e2e)
            .collect()
    }
}

/// "median (q1–q3)" of `xs` (nearest-rank quantiles), formatted by `f`.
fn spread(mut xs: Vec<f64>, f: impl Fn(f64) -> String) -> String {
    xs.sort_by(f64::total_cmp);
    let q = |q: f64| {
        let i = ((xs.len() as f64 - 1.0) * q).round() as usize;
        f(xs.get(i).copied().unwrap_or(f64::NAN))
    };
    format!("{} ({}–{})", q(0.5), q(0.25), q(0.75))
}

/// Wall seconds for `steps` env steps of raw physics split over the pool's threads (all at
/// once, one `MjData` each): `steps / Σ_threads rate`, the same aggregate as `raw_replay`;
/// and the slowest thread's timed seconds for its share.
fn raw_burst(
    pool: &ThreadPool,
    datas: &[Mutex<Data>],
    episodes: &[Episode],
    steps: usize,
    seed: u64,
    nu: usize,
    frame_skip: usize,
) -> (f64, f64) {
    let threads = pool.current_num_threads();
    let runs = pool.broadcast(|ctx| {
        let i = ctx.index();
        let Some(Ok(mut data)) = datas.get(i).map(|d| d.lock()) else {
            return (0.0, 0.0);
        };
        let share = steps / threads + usize::from(i < steps % threads);
        let mut rng = ZRng::seed_from_u64(seed * 1000 + i as u64);
        let (done, busy) = replay_steps(&mut data, episodes, &mut rng, share, nu, frame_skip);
        if done == 0 {
            (0.0, busy)
        } else {
            (done as f64 / busy, busy)
        }
    });
    let slowest = runs.iter().map(|r| r.1).fold(0.0, f64::max);
    (
        steps as f64 / runs.iter().map(|r| r.0).sum::<f64>(),
        slowest,
    )
}

/// The all-CPU jiffy counters of `/proc/stat`: user nice system idle iowait irq softirq steal …
fn proc_stat_cpu() -> Option<Vec<f64>> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    Some(
        stat.lines()
            .next()?
            .split_whitespace()
            .skip(1)
            .filter_map(|x| x.parse().ok())
            .collect(),
    )
}

/// The VM's stolen and total CPU jiffies so far, all CPUs (`/proc/stat`); NaN if unknown.
fn steal_jiffies() -> (f64, f64) {
    proc_stat_cpu()
        .and_then(|v| Some((*v.get(7)?, v.iter().take(8).sum())))
        .unwrap_or((f64::NAN, f64::NAN))
}

/// Wall seconds for `flops` of products split over the pool's threads (all at once, each on
/// its own operands, all of one shape): `flops / Σ_threads rate`, the same aggregate as G.
fn gemm_burst(pool: &ThreadPool, operands: &[Mutex<Operands>], own: bool, flops: f64) -> f64 {
    let threads = pool.current_num_threads();
    let rates = pool.broadcast(|ctx| {
        let Some(Ok(mut ops)) = operands.get(ctx.index()).map(|o| o.lock()) else {
            return 0.0;
        };
        let shape = ops.shape;
        let count = (flops / threads as f64 / shape.flops()).ceil().max(1.0) as usize;
        let t = Instant::now();
        for _ in 0..count {
            ops.product(own);
        }
        count as f64 * shape.flops() / t.elapsed().as_secs_f64()
    });
    flops / rates.iter().sum::<f64>()
}

/// G's product for the paired measurement: the shape and kernel with the best rate on one
/// thread (best repetition, as G).
fn best_product(pool: &ThreadPool, shapes: &[Shape]) -> Option<(Shape, bool)> {
    shapes
        .iter()
        .filter_map(|s| {
            let t = gemm_times(pool, *s);
            let (secs, own) = t.first().copied()?;
            Some((s.flops() / secs, *s, own))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, s, own)| (s, own))
}

/// The paired measurement: one trainer per pool (the same seed and config, so the same
/// iterations on every pool), stepped one iteration at a time, the pools taking turns (which
/// goes first alternates); after each iteration, on the same pool, its limit: raw physics for
/// its env steps and its critic flops at G's product. The host's speed changes over seconds
/// to minutes; an iteration and its limit are timed within a fraction of a second of each
/// other, and the pools' same iterations within a second, so a slow stretch slows both sides
/// of every ratio alike.
fn paired<T: Task, P: Policy + Clone>(
    case: &Case,
    factory: &MujocoFactory<T>,
    policy: &P,
    episodes: &[Episode],
    pools: &[ThreadPool],
    product: (Shape, bool),
    flops_per_step: f64,
) -> BoxResult<Vec<Paired>>
where
    MujocoFactory<T>: EnvFactory<Env = MujocoEnv<T>>,
{
    let frame_skip = T::frame_skip(factory.config());
    let model = factory.model();
    let nu = usize::try_from(model.nu())?.max(1);
    let mut trainers = Vec::with_capacity(pools.len());
    let mut datas = Vec::with_capacity(pools.len());
    let mut operands = Vec::with_capacity(pools.len());
    for pool in pools {
        let mut t = Trainer::new(train_config(case, true), factory.clone(), policy.clone())?;
        pool.install(|| -> BoxResult<()> {
            for _ in 0..WARMUP_ITERS {
                t.iterate()?;
            }
            Ok(())
        })?;
        trainers.push(t);
        let mut d = Vec::with_capacity(pool.current_num_threads());
        for _ in 0..pool.current_num_threads() {
            d.push(Mutex::new(Data::try_new(model.clone())?));
        }
        datas.push(d);
        operands.push(
            (0..pool.current_num_threads())
                .map(|i| Mutex::new(Operands::new(product.0, i)))
                .collect::<Vec<_>>(),
        );
    }
    let mut out: Vec<Paired> = pools
        .iter()
        .map(|p| Paired {
            case: case.name,
            threads: p.current_num_threads(),
            iters: Vec::with_capacity(PAIRED_ITERS),
        })
        .collect();
    for k in 0..PAIRED_ITERS {
        for j in 0..pools.len() {
            let p = if k % 2 == 0 { j } else { pools.len() - 1 - j };
            let (Some(pool), Some(trainer), Some(d), Some(ops), Some(o)) = (
                pools.get(p),
                trainers.get_mut(p),
                datas.get(p),
                operands.get(p),
                out.get_mut(p),
            ) else {
                continue;
            };
            let (steal0, jiffies0) = steal_jiffies();
            let t = Instant::now();
            let steps = pool.install(|| trainer.iterate())?.iter_steps as usize;
            let e2e = t.elapsed().as_secs_f64();
            let (steal1, jiffies1) = steal_jiffies();
            let (raw, raw_slowest) = raw_burst(pool, d, episodes, steps, k as u64, nu, frame_skip);
            let gemm = gemm_burst(pool, ops, product.1, flops_per_step * steps as f64);
            let (steal2, _) = steal_jiffies();
            o.iters.push(PairedIter {
                steal_with_bursts: steal2 - steal0,
                e2e,
                raw,
                raw_slowest,
                gemm,
                steal: steal1 - steal0,
                jiffies: jiffies1 - jiffies0,
            });
        }
    }
    Ok(out)
}

/// On-CPU seconds of the calling thread (`/proc/thread-self/schedstat`, ns resolution).
fn thread_cpu() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// On-CPU seconds of all threads of this process (sum of `/proc/self/task/*/schedstat`).
/// Threads that ended in between are lost, so only differences over a stretch in which the
/// same threads live (one pool) are meaningful.
fn process_cpu() -> f64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return f64::NAN;
    };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| std::fs::read_to_string(e.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

/// Jiffies from `/proc/stat` (all CPUs: busy, total) and `/proc/self/stat` (this process).
#[derive(Clone, Copy, Debug)]
struct CpuSample {
    busy: f64,
    total: f64,
    own: f64,
}

impl CpuSample {
    fn now() -> Option<CpuSample> {
        let v = proc_stat_cpu()?;
        let total: f64 = v.iter().take(8).sum();
        let idle = v.get(3)? + v.get(4)?;
        let me = std::fs::read_to_string("/proc/self/stat").ok()?;
        // After the parenthesised name, utime and stime are the 12th and 13th fields.
        let rest = me.rsplit_once(')')?.1;
        let f: Vec<&str> = rest.split_whitespace().collect();
        let own = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
        Some(CpuSample {
            busy: total - idle,
            total,
            own,
        })
    }
}

trait OthersShare {
    /// Share of all CPUs' time used by other processes since this sample (NaN if unknown).
    fn others_share(&self) -> f64;
}

impl OthersShare for Option<CpuSample> {
    fn others_share(&self) -> f64 {
        match (self, CpuSample::now()) {
            (Some(a), Some(b)) if b.total > a.total => {
                ((b.busy - a.busy) - (b.own - a.own)).max(0.0) / (b.total - a.total)
            }
            _ => f64::NAN,
        }
    }
}

/// The critic alone on one thread, one iteration's worth of rows: on-CPU seconds per
/// iteration, each averaged over a loop of at least 0.3 s (the kernel updates a running
/// thread's CPU time only at ticks, so short intervals are not measurable one by one).
#[derive(Clone, Copy, Debug)]
struct CriticTime {
    /// `values` (per worker, as the trainer calls it: its rows + one bootstrap row).
    values_cpu: f64,
    /// `fit` on all rows.
    fit_cpu: f64,
}

fn critic_time(case: &Case, obs_dim: usize) -> BoxResult<CriticTime> {
    let cfg = case.zoac(true).critic;
    let mut critic = MlpCritic::<f32>::new(obs_dim, &cfg, &mut ZRng::seed_from_u64(1))?;
    let rows = case.rows();
    let per_worker = rows / case.workers + 1;
    let mut r = ZRng::seed_from_u64(2);
    let obs: Vec<f64> = (0..(rows + 1) * obs_dim)
        .map(|_| r.random_range(-2.0..2.0))
        .collect();
    let targets: Vec<f64> = (0..rows).map(|_| r.random_range(-5.0..50.0)).collect();
    let mut values = vec![0.0; per_worker];
    let mut values_pass = |c: &mut MlpCritic<f32>| -> BoxResult<()> {
        for w in 0..case.workers {
            let start = w * (per_worker - 1) * obs_dim;
            let chunk = obs
                .get(start..start + per_worker * obs_dim)
                .ok_or("critic bench data too short")?;
            c.values(chunk, &mut values)?;
        }
        Ok(())
    };
    values_pass(&mut critic)?;
    critic.fit(&obs[..rows * obs_dim], &targets, &mut r)?;
    let per_cpu_second = |f: &mut dyn FnMut() -> BoxResult<()>| -> BoxResult<f64> {
        let c = thread_cpu();
        let mut n = 0usize;
        while thread_cpu() - c < 0.3 || n < 3 {
            f()?;
            n += 1;
        }
        Ok((thread_cpu() - c) / n as f64)
    };
    let values_cpu = per_cpu_second(&mut || values_pass(&mut critic))?;
    let mut critic2 = critic.clone();
    let fit_cpu = per_cpu_second(&mut || {
        critic2.fit(&obs[..rows * obs_dim], &targets, &mut r)?;
        Ok(())
    })?;
    Ok(CriticTime {
        values_cpu,
        fit_cpu,
    })
}

// ---------------------------------------------------------------------------------------------

/// One row of the table: one case on one thread count.
#[derive(Clone, Debug)]
struct Row {
    case: &'static str,
    threads: usize,
    /// Raw physics env steps/s replaying the training episodes: wall clock, and per on-CPU
    /// second.
    raw: f64,
    raw_cpu: f64,
    /// The same with random ctrl (wall, on-CPU).
    raw_random: (f64, f64),
    /// G: best shape, and the flop-weighted mix, GFLOP/s over all threads.
    g_best: f64,
    g_mix: f64,
    /// F: critic flops per env step.
    flops: f64,
    /// With and without the critic.
    e2e: E2e,
    no_critic: E2e,
    /// Critic alone on one thread, one iteration.
    critic_s: CriticTime,
    /// Rows of that critic timing.
    rows: usize,
}

impl Row {
    fn limit(&self) -> f64 {
        1.0 / (1.0 / self.raw + self.flops / (self.g_best * 1e9))
    }
    fn limit_cpu(&self) -> f64 {
        1.0 / (1.0 / self.raw_cpu + self.flops / (self.g_best * 1e9))
    }
}

fn run_case<T: Task>(
    case: &Case,
    factory: MujocoFactory<T>,
    unhealthy: fn(&Data) -> bool,
    paired_only: bool,
) -> BoxResult<(Vec<Row>, Vec<Paired>)>
where
    MujocoFactory<T>: EnvFactory<Env = MujocoEnv<T>>,
{
    let probe = factory.make_env()?;
    let (od, ad) = (probe.obs_dim(), probe.act_dim());
    let bounds = probe.action_space();
    drop(probe);
    match case.policy {
        PolicyKind::Linear => {
            let p = Linear::new(od, ad, &LinearConfig::default())?;
            run_case_with(case, factory, p, unhealthy, paired_only)
        }
        PolicyKind::Neural => {
            let mut rng = ZRng::seed_from_u64(3);
            let p = Mlp::new(od, ad, &bounds, &MlpConfig::default(), &mut rng)?;
            run_case_with(case, factory, p, unhealthy, paired_only)
        }
    }
}

/// Rounds of each measurement per case and thread count (see `run_case_with`).
const ROUNDS: usize = 5;

/// Every round's figures of one case and thread count.
#[derive(Default)]
struct Rounds {
    raw: Vec<(f64, f64)>,
    raw_random: Vec<(f64, f64)>,
    gemm: Vec<(f64, f64)>,
    e2e: Vec<E2e>,
    no_critic: Vec<E2e>,
}

fn run_case_with<T: Task, P: Policy + Clone>(
    case: &Case,
    factory: MujocoFactory<T>,
    policy: P,
    unhealthy: fn(&Data) -> bool,
    paired_only: bool,
) -> BoxResult<(Vec<Row>, Vec<Paired>)>
where
    MujocoFactory<T>: EnvFactory<Env = MujocoEnv<T>>,
{
    let od = policy.obs_dim();
    let critic = MlpCritic::<f32>::new(od, &case.zoac(true).critic, &mut ZRng::seed_from_u64(0))?;
    // With the advantages after the fit every row is valued twice.
    let passes = if case.advantages_after_fit { 2.0 } else { 1.0 };
    let flops = passes * critic.flops_per_sample_forward()
        + case.epochs as f64 * critic.flops_per_sample_fit();
    let shapes = critic_shapes(od, 256, case.batch());
    // On a 1-thread pool: the critic is data-parallel over whatever pool it runs in.
    let critic_s = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()?
        .install(|| critic_time(case, od).map_err(|e| e.to_string()))?;
    let episodes = record_episodes(case, &factory, policy.clone())?;
    let mut pools = Vec::with_capacity(THREADS.len());
    for threads in THREADS {
        pools.push(
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()?,
        );
    }
    let mut rows = Vec::new();
    let rounds_over = if paired_only { 0 } else { THREADS.len() };
    for (&threads, pool) in THREADS.iter().zip(&pools).take(rounds_over) {
        // ROUNDS rounds of every measurement, interleaved, each rate the best over the rounds:
        // on this shared VM the host's other tenants slow everything by up to 20 % for minutes
        // at a time (never speed it up), so the best round is each figure's own speed, and
        // taking it for every figure alike keeps the ratios fair; a single sequence of
        // measurements (or a median of few) turned such a slow minute into a wrong ratio.
        let mut m = Rounds::default();
        for _ in 0..ROUNDS {
            m.raw.push(raw_replay(pool, &factory, &episodes)?);
            m.raw_random.push(raw_physics(pool, &factory, unhealthy)?);
            m.gemm.push(gemm_rate(pool, &shapes));
            m.e2e.push(end_to_end(
                pool,
                train_config(case, true),
                factory.clone(),
                policy.clone(),
            )?);
            m.no_critic.push(end_to_end(
                pool,
                train_config(case, false),
                factory.clone(),
                policy.clone(),
            )?);
        }
        let med = |f: &dyn Fn(usize) -> f64| median((0..ROUNDS).map(f).collect());
        let best = |f: &dyn Fn(usize) -> f64| (0..ROUNDS).map(f).fold(f64::MIN, f64::max);
        let raw = (best(&|i| m.raw[i].0), best(&|i| m.raw[i].1));
        let raw_random = (best(&|i| m.raw_random[i].0), best(&|i| m.raw_random[i].1));
        let (g_best, g_mix) = (best(&|i| m.gemm[i].0), best(&|i| m.gemm[i].1));
        let e2e_of = |v: &[E2e]| E2e {
            rate: best(&|i| v[i].rate),
            cpu_rate: best(&|i| v[i].cpu_rate),
            steps_per_iter: med(&|i| v[i].steps_per_iter),
            theta_sum: v.last().map_or(f64::NAN, |e| e.theta_sum),
            others_cpu: med(&|i| v[i].others_cpu),
        };
        let (e2e, no_critic) = (e2e_of(&m.e2e), e2e_of(&m.no_critic));
        let row = Row {
            case: case.name,
            threads,
            raw: raw.0,
            raw_cpu: raw.1,
            raw_random,
            g_best,
            g_mix,
            flops,
            e2e,
            no_critic,
            critic_s,
            rows: case.rows(),
        };
        eprintln!("{row:?}");
        rows.push(row);
    }
    let product = pools
        .first()
        .and_then(|p| best_product(p, &shapes))
        .ok_or("no product shape")?;
    let measured = paired(case, &factory, &policy, &episodes, &pools, product, flops)?;
    for p in &measured {
        eprintln!(
            "{} {} thr paired: e2e / limit {:.3} over {} iterations",
            p.case,
            p.threads,
            p.ratio_all(),
            p.iters.len()
        );
    }
    Ok((rows, measured))
}

/// The scheduling priority this process runs with: its nice value and that of its autogroup
/// (Linux shares the CPU between autogroups first, so only the latter counts against other
/// sessions' processes).
fn priority() -> String {
    let group = std::fs::read_to_string("/proc/self/autogroup")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "?".into());
    let nice = std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            s.rsplit_once(')')
                .and_then(|r| r.1.split_whitespace().nth(16).map(String::from))
        })
        .unwrap_or_else(|| "?".into());
    format!("nice {nice}, autogroup `{group}`")
}

/// The CPU's model name as `/proc/cpuinfo` gives it (the bench's figures depend on it).
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "CPU model unknown".into())
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn ratio(r: &Row, rows: &[Row], f: impl Fn(&Row) -> f64) -> String {
    rows.iter()
        .find(|o| o.case == r.case && o.threads == 1 && r.threads != 1)
        .map_or(String::new(), |o| format!("{:.2}×", f(r) / f(o)))
}

/// The wall-clock table (what the issue asks for).
fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| case | thr | raw physics steps/s (random ctrl) | G GFLOP/s best (mix) | F kFLOP/step | limit steps/s | end-to-end steps/s | e2e / limit | e2e 2t/1t | raw 2t/1t | no-critic steps/s | others' CPU |"
    );
    let _ = writeln!(
        s,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} ({:.0}) | {:.1} ({:.1}) | {:.0} | {:.0} | {:.0} | {:.0} % | {} | {} | {:.0} | {:.0} % |",
            r.case,
            r.threads,
            r.raw,
            r.raw_random.0,
            r.g_best,
            r.g_mix,
            r.flops / 1e3,
            r.limit(),
            r.e2e.rate,
            100.0 * r.e2e.rate / r.limit(),
            ratio(r, rows, |x| x.e2e.rate),
            ratio(r, rows, |x| x.raw),
            r.no_critic.rate,
            100.0 * r.e2e.others_cpu,
        );
    }
    s
}

/// The same on an on-CPU basis (per second of CPU actually given to the threads), and the
/// critic alone.
fn table_cpu(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| case | thr | raw physics (random ctrl) | limit | end-to-end | e2e / limit | e2e 2t/1t | no-critic | critic alone, 1 thr, ms/iter on-CPU: values + fit (GFLOP/s) |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} ({:.0}) | {:.0} | {:.0} | {:.0} % | {} | {:.0} | {:.1} + {:.1} ({:.0}) |",
            r.case,
            r.threads,
            r.raw_cpu,
            r.raw_random.1,
            r.limit_cpu(),
            r.e2e.cpu_rate,
            100.0 * r.e2e.cpu_rate / r.limit_cpu(),
            ratio(r, rows, |x| x.e2e.cpu_rate),
            r.no_critic.cpu_rate,
            r.critic_s.values_cpu * 1e3,
            r.critic_s.fit_cpu * 1e3,
            r.flops * r.rows as f64 / ((r.critic_s.values_cpu + r.critic_s.fit_cpu) * 1e9),
        );
    }
    s
}

/// The paired measurement: e2e / limit over all its iterations and per iteration, and the
/// 2-thread / 1-thread ratios of the same iterations.
fn table_paired(rows: &[Paired]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| case | thr | iterations | e2e / limit, all | per iteration: median (quartiles) | e2e 2t/1t, all | per iteration: median (quartiles) | raw physics 2t/1t, all | raw 2t/1t, slowest thread | stolen CPU during iterations | iterations with none stolen: count, e2e / limit, e2e 2t/1t |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let pct = |x: f64| format!("{:.0} %", 100.0 * x);
    let times = |x: f64| format!("{x:.2}×");
    let sum = |p: &Paired, f: fn(&PairedIter) -> f64| p.iters.iter().map(f).sum::<f64>();
    for r in rows {
        let one = rows
            .iter()
            .find(|o| o.case == r.case && o.threads == 1 && r.threads != 1);
        // The iterations (of both thread counts, for 2t/1t) during which, and during whose
        // limit bursts, the host stole no CPU jiffy.
        let calm = |i: &PairedIter| i.steal_with_bursts == 0.0;
        let calm_cell = match one {
            Some(o) => {
                let both: Vec<(&PairedIter, &PairedIter)> = o
                    .iters
                    .iter()
                    .zip(&r.iters)
                    .filter(|(a, b)| calm(a) && calm(b))
                    .collect();
                let lim: f64 = both.iter().map(|(_, b)| b.raw + b.gemm).sum();
                let e2e: f64 = both.iter().map(|(_, b)| b.e2e).sum();
                let one_e2e: f64 = both.iter().map(|(a, _)| a.e2e).sum();
                format!(
                    "{}, {}, {}",
                    both.len(),
                    pct(lim / e2e),
                    times(one_e2e / e2e)
                )
            }
            None => {
                let it: Vec<&PairedIter> = r.iters.iter().filter(|i| calm(i)).collect();
                let lim: f64 = it.iter().map(|i| i.raw + i.gemm).sum();
                let e2e: f64 = it.iter().map(|i| i.e2e).sum();
                format!("{}, {}", it.len(), pct(lim / e2e))
            }
        };
        let (all, per, raw, slowest) = match one {
            Some(o) => {
                let per: Vec<f64> = o
                    .iters
                    .iter()
                    .zip(&r.iters)
                    .map(|(a, b)| a.e2e / b.e2e)
                    .collect();
                (
                    times(sum(o, |i| i.e2e) / sum(r, |i| i.e2e)),
                    spread(per, times),
                    times(sum(o, |i| i.raw) / sum(r, |i| i.raw)),
                    times(sum(o, |i| i.raw_slowest) / sum(r, |i| i.raw_slowest)),
                )
            }
            None => Default::default(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {all} | {per} | {raw} | {slowest} | {} | {calm_cell} |",
            r.case,
            r.threads,
            r.iters.len(),
            pct(r.ratio_all()),
            spread(r.ratios(), pct),
            pct(sum(r, |i| i.steal) / sum(r, |i| i.jiffies)),
        );
    }
    s
}

fn notes(cases: &[Case], rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Cases (ZOAC defaults otherwise: σ = 0.04, critic (256, 256) tanh f32):"
    );
    for c in cases {
        let spi = rows
            .iter()
            .find(|r| r.case == c.name)
            .map_or(f64::NAN, |r| r.e2e.steps_per_iter);
        let _ = writeln!(
            s,
            "- `{}`: n = {}, N = {}, H = {}, L = {}, M = {} → at most {} rows per iteration ({:.0} on \
             average: segments are cut by episode ends), minibatch {}{}{}.",
            c.name,
            c.workers,
            c.rollout_len,
            c.segments,
            c.minibatches,
            c.epochs,
            c.rows(),
            spi,
            c.batch(),
            if c.restart_episodes {
                ", new episodes at every iteration"
            } else {
                ""
            },
            match (c.advantages_after_fit, c.delayed_actor_step) {
                (true, false) => {
                    ", the actor's advantages after the critic's fit (no overlap; two value passes)"
                }
                (true, true) => {
                    ", the actor's advantages after the critic's fit and its step one iteration \
                     late (the fit overlaps the next rollouts; two value passes)"
                }
                _ => "",
            }
        );
    }
    let _ = writeln!(s);
    for t in THREADS {
        let sums: Vec<String> = rows
            .iter()
            .filter(|r| r.threads == t)
            .map(|r| format!("{:.9e}", r.e2e.theta_sum))
            .collect();
        let _ = writeln!(
            s,
            "Σθ after the timed iterations, {t} thread(s): {} (equal across thread counts: \
             the run is deterministic).",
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

/// One worker of the schedule experiment: a task instance and a linear policy.
struct SchedWorker<T: Task> {
    env: MujocoEnv<T>,
    policy: Linear,
    obs: Vec<f64>,
    action: Vec<f64>,
}

impl<T: Task> SchedWorker<T> {
    fn rollout(&mut self, steps: usize) -> BoxResult<()> {
        for _ in 0..steps {
            self.policy.act(&self.obs, &mut self.action)?;
            if self.env.step(&self.action, &mut self.obs)?.done() {
                self.env.reset(None, &mut self.obs)?;
            }
        }
        Ok(())
    }
}

/// `ZOAC_THROUGHPUT_SCHEDULE=1`: how one iteration's work (n workers × N·H env steps with a
/// linear policy, the critic `fit` on n·N·H rows, then the `values` pass) runs on 1 and 2
/// threads when scheduled (a) one after the other, (b) fit and rollouts side by side with
/// `rayon::join`, (c) the fit on its own OS thread while the rollouts use the whole pool.
/// Prints ms per iteration (median of 3 blocks of 10).
fn schedule_experiment<T: Task>(case: &Case, factory: &MujocoFactory<T>) -> BoxResult<()>
where
    MujocoFactory<T>: EnvFactory<Env = MujocoEnv<T>>,
{
    let per_worker = case.rollout_len * case.segments;
    let mut rng = ZRng::seed_from_u64(11);
    let mut workers = Vec::new();
    for i in 0..case.workers {
        let mut env = factory.make_env()?;
        let (od, ad) = (env.obs_dim(), env.act_dim());
        let mut policy = Linear::new(od, ad, &LinearConfig::default())?;
        let theta: Vec<f64> = (0..od * ad)
            .map(|_| rng.random_range(-0.05..0.05))
            .collect();
        policy.set_params(&theta)?;
        let mut obs = vec![0.0; od];
        env.reset(Some(i as u64), &mut obs)?;
        workers.push(SchedWorker {
            env,
            policy,
            obs,
            action: vec![0.0; ad],
        });
    }
    let od = workers.first().map_or(1, |w| w.obs.len());
    let rows = case.rows();
    let obs: Vec<f64> = (0..rows * od)
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let targets: Vec<f64> = (0..rows).map(|_| rng.random_range(-5.0..50.0)).collect();
    let mut critic = MlpCritic::<f32>::new(od, &case.zoac(true).critic, &mut rng)?;
    let mut values = vec![0.0; rows];
    // Stand-ins for a 2-way data-parallel critic: each half fits half the rows with half-size
    // minibatches (the same products, split by columns; the gradient reduction, ~70 k adds
    // per step, is not modelled).
    let half = rows / 2;
    let mut halves = [critic.clone(), critic.clone()];
    let (obs_a, obs_b) = obs.split_at(half * od);
    let (tg_a, tg_b) = targets.split_at(half);
    let (mut val_a, mut val_b) = (vec![0.0; half], vec![0.0; rows - half]);
    for threads in THREADS {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        for mode in ["sequential", "rayon::join", "OS thread", "parallel fit"] {
            if (mode == "OS thread" || mode == "parallel fit") && threads == 1 {
                continue; // would use a second core
            }
            let mut iteration = |fit_rng: &mut ZRng| -> BoxResult<()> {
                let rollouts = |ws: &mut Vec<SchedWorker<T>>| -> BoxResult<()> {
                    pool.install(|| ws.par_iter_mut().try_for_each(|w| w.rollout(per_worker)))
                };
                match mode {
                    "sequential" => {
                        rollouts(&mut workers)?;
                        critic.fit(&obs, &targets, fit_rng)?;
                    }
                    "rayon::join" => {
                        let (a, b) = pool.install(|| {
                            rayon::join(
                                || critic.fit(&obs, &targets, fit_rng).map(|_| ()),
                                || {
                                    workers
                                        .par_iter_mut()
                                        .try_for_each(|w| w.rollout(per_worker))
                                },
                            )
                        });
                        a?;
                        b?;
                    }
                    "parallel fit" => {
                        rollouts(&mut workers)?;
                        let [ca, cb] = &mut halves;
                        let (a, b) = pool.install(|| {
                            rayon::join(
                                || -> BoxResult<()> {
                                    ca.fit(obs_a, tg_a, &mut ZRng::seed_from_u64(1))?;
                                    ca.values(obs_a, &mut val_a)?;
                                    Ok(())
                                },
                                || -> BoxResult<()> {
                                    cb.fit(obs_b, tg_b, &mut ZRng::seed_from_u64(2))?;
                                    cb.values(obs_b, &mut val_b)?;
                                    Ok(())
                                },
                            )
                        });
                        a?;
                        b?;
                        return Ok(());
                    }
                    _ => {
                        let fit = std::thread::scope(|sc| -> BoxResult<()> {
                            let h = sc.spawn(|| critic.fit(&obs, &targets, fit_rng).map(|_| ()));
                            rollouts(&mut workers)?;
                            h.join().map_err(|_| "fit thread panicked")??;
                            Ok(())
                        });
                        fit?;
                    }
                }
                critic.values(&obs, &mut values)?;
                Ok(())
            };
            let mut fit_rng = ZRng::seed_from_u64(5);
            for _ in 0..2 {
                iteration(&mut fit_rng)?;
            }
            let mut blocks = Vec::new();
            for _ in 0..3 {
                let t = Instant::now();
                for _ in 0..10 {
                    iteration(&mut fit_rng)?;
                }
                blocks.push(t.elapsed().as_secs_f64() / 10.0);
            }
            let ms = median(blocks) * 1e3;
            println!(
                "{} {threads} thr {mode:<12} {ms:7.1} ms/iteration  {:7.0} steps/s",
                case.name,
                rows as f64 / ms * 1e3
            );
        }
    }
    Ok(())
}

/// `ZOAC_THROUGHPUT_FIT_LANES=1`: one fit of Hopper's critic on 1280 rows (M = 3 epochs) at
/// several minibatch sizes, on one thread (`fit_on_this_thread`) and as `fit` chooses on a
/// pool of two (split over both threads from `MIN_PARALLEL_BATCH` rows up, in
/// `zoac-core/src/mlp_critic.rs`): wall ms, median of 15 after one untimed, the two taken
/// in turns.
fn fit_lanes_experiment() -> BoxResult<()> {
    let (od, rows) = (11usize, 1280usize);
    let mut r = ZRng::seed_from_u64(2);
    let obs: Vec<f64> = (0..rows * od).map(|_| r.random_range(-2.0..2.0)).collect();
    let targets: Vec<f64> = (0..rows).map(|_| r.random_range(-5.0..50.0)).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build()?;
    println!("| minibatch rows | 1 thread, ms | `fit` on 2 threads, ms | speed-up |");
    println!("|---:|---:|---:|---:|");
    for batch in [16usize, 20, 24, 32, 40, 48, 56, 64, 96, 128] {
        let cfg = MlpCriticConfig {
            minibatch_size: Some(batch),
            ..MlpCriticConfig::default()
        };
        let critic = MlpCritic::<f32>::new(od, &cfg, &mut ZRng::seed_from_u64(1))?;
        // The two taken in turns, so a host whose speed drifts slows both alike.
        let (mut c1, mut c2) = (critic.clone(), critic.clone());
        let (mut t1, mut t2) = (Vec::new(), Vec::new());
        for i in 0..16 {
            for two in [false, true] {
                let (c, ts) = if two {
                    (&mut c2, &mut t2)
                } else {
                    (&mut c1, &mut t1)
                };
                let mut rng = ZRng::seed_from_u64(3);
                let t = Instant::now();
                pool.install(|| {
                    if two {
                        c.fit(&obs, &targets, &mut rng)
                    } else {
                        c.fit_on_this_thread(&obs, &targets, &mut rng)
                    }
                })?;
                if i > 0 {
                    ts.push(t.elapsed().as_secs_f64() * 1e3);
                }
            }
        }
        let (one, two) = (median(t1), median(t2));
        println!("| {batch} | {one:.2} | {two:.2} | {:.2}× |", one / two);
    }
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
    // The zoac command's default (configs/zoac-hopper-linear.toml): 20 critic minibatches
    // since the eleventh session.
    let hopper = Case {
        name: "hopper-linear",
        policy: PolicyKind::Linear,
        workers: 4,
        rollout_len: 20,
        segments: 16,
        minibatches: 20,
        epochs: 3,
        restart_episodes: false,
        advantages_after_fit: false,
        delayed_actor_step: false,
    };
    // Hopper linear with n = 8, N = 10 (docs/results/variants/zoac-hopper-linear-n8N10H16.toml).
    let n8n10 = Case {
        name: "hopper-linear-n8N10",
        workers: 8,
        rollout_len: 10,
        ..hopper.clone()
    };
    let cases = [
        hopper.clone(),
        // Table 3's values with the advantages after the fit
        // (docs/results/variants/zoac-hopper-linear-advantages-after-fit.toml): the fit runs
        // between the rollouts, as in the n = 8, N = 10 case below.
        Case {
            name: "hopper-linear-aaf",
            advantages_after_fit: true,
            ..hopper.clone()
        },
        n8n10.clone(),
        // The same with the advantages after the fit
        // (docs/results/variants/zoac-hopper-linear-n8N10H16-aaf.toml).
        Case {
            name: "hopper-linear-n8N10-aaf",
            advantages_after_fit: true,
            ..n8n10.clone()
        },
        // The same with one critic epoch (M = 1) instead of Table 3's three: a third of the
        // fit that the rollouts wait for.
        Case {
            name: "hopper-linear-n8N10-aaf-m1",
            advantages_after_fit: true,
            epochs: 1,
            ..n8n10.clone()
        },
        // The advantages after the fit with the actor's step one iteration late
        // (docs/results/variants/zoac-hopper-linear-n8N10H16-aaf-delayed.toml): the fit
        // overlaps the next rollouts again.
        Case {
            name: "hopper-linear-n8N10-aafd",
            advantages_after_fit: true,
            delayed_actor_step: true,
            ..n8n10
        },
        // The default of the third to the tenth session (64 critic minibatches), for comparison.
        Case {
            name: "hopper-linear-l64",
            policy: PolicyKind::Linear,
            workers: 4,
            rollout_len: 20,
            segments: 16,
            minibatches: 64,
            epochs: 3,
            restart_episodes: false,
            advantages_after_fit: false,
            delayed_actor_step: false,
        },
        Case {
            name: "hopper-neural",
            policy: PolicyKind::Neural,
            workers: 8,
            rollout_len: 10,
            segments: 32,
            minibatches: 12,
            epochs: 3,
            restart_episodes: false,
            advantages_after_fit: false,
            delayed_actor_step: false,
        },
        Case {
            name: "halfcheetah-linear",
            policy: PolicyKind::Linear,
            workers: 4,
            rollout_len: 20,
            segments: 16,
            minibatches: 12,
            epochs: 3,
            restart_episodes: true,
            advantages_after_fit: false,
            delayed_actor_step: false,
        },
    ];
    // `ZOAC_THROUGHPUT_MINIBATCHES=4,32`: Hopper linear with these critic minibatch counts
    // as well (`hopper-linear-l4`, …), to weigh a count's speed against its returns.
    let extra: Vec<Case> = std::env::var("ZOAC_THROUGHPUT_MINIBATCHES")
        .unwrap_or_default()
        .split(',')
        .filter_map(|l| l.trim().parse::<usize>().ok())
        .map(|l| Case {
            name: Box::leak(format!("hopper-linear-l{l}").into_boxed_str()),
            minibatches: l,
            ..cases[0].clone()
        })
        .collect();
    let chosen: Vec<Case> = cases
        .iter()
        .chain(&extra)
        .filter(|c| filter.as_deref().is_none_or(|f| c.name.contains(f)))
        .cloned()
        .collect();
    if std::env::var_os("ZOAC_THROUGHPUT_SCHEDULE").is_some() {
        for case in &chosen {
            if case.name.starts_with("hopper") {
                schedule_experiment(case, &Hopper::factory(HopperConfig::default())?)?;
            } else {
                schedule_experiment(case, &HalfCheetah::factory(HalfCheetahConfig::default())?)?;
            }
        }
        return Ok(());
    }
    if std::env::var_os("ZOAC_THROUGHPUT_FIT_LANES").is_some() {
        return fit_lanes_experiment();
    }
    if let Some(iters) = std::env::var("ZOAC_THROUGHPUT_PROFILE")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        return profile_only(&chosen, iters);
    }
    let load_before = loadavg();
    let started = Instant::now();
    // `ZOAC_THROUGHPUT_PAIRED=1`: the paired measurement alone (a few minutes; nothing is
    // written).
    let paired_only = std::env::var_os("ZOAC_THROUGHPUT_PAIRED").is_some();
    let (mut rows, mut pairs) = (Vec::new(), Vec::new());
    for case in &chosen {
        let (r, p) = if case.name.starts_with("hopper") {
            run_case(
                case,
                Hopper::factory(HopperConfig::default())?,
                hopper_unhealthy,
                paired_only,
            )?
        } else {
            run_case(
                case,
                HalfCheetah::factory(HalfCheetahConfig::default())?,
                never,
                paired_only,
            )?
        };
        rows.extend(r);
        pairs.extend(p);
    }
    let tp = table_paired(&pairs);
    if paired_only {
        println!("\nPaired, iteration by iteration:\n\n{tp}");
        println!(
            "load average before / after: {load_before} / {}; {}; {:.0} s",
            loadavg(),
            priority(),
            started.elapsed().as_secs_f64()
        );
        return Ok(());
    }
    let t = table(&rows);
    let tc = table_cpu(&rows);
    let n = notes(&chosen, &rows);
    println!(
        "\n{t}\nOn-CPU basis (env steps per CPU-second given to the threads):\n\n{tc}\n\
         Paired, iteration by iteration:\n\n{tp}\n{n}"
    );
    let load_after = loadavg();
    let prio = priority();
    println!(
        "load average before / after: {load_before} / {load_after}; {prio}; {:.0} s",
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
        let cpu = cpu_model();
        let simd = if zoac::core::simd::available() {
            "the critic's AVX-512 kernels in use"
        } else {
            "the critic's AVX-512 kernels not in use (no AVX-512 F, or `ZOAC_SIMD=0`), so its \
             products run in `matrixmultiply` and its element-wise passes in the portable code"
        };
        let body = format!(
            "Command: `cargo bench --bench throughput` (source: `benches/throughput.rs`, which \
             documents each measurement; `-- hopper` etc. runs a subset without writing here). \
             Measured {date} at commit {commit}, on the 2-core development machine ({cpu}; \
             {simd}) shared with \
             other builds and training runs (load average before / after: {load_before} / \
             {load_after}). Run with {prio}: on this machine every session is its own \
             autogroup and the CPU is shared between autogroups first, so without raising the \
             bench's autogroup (`echo -20 > /proc/self/autogroup` in its shell, as root; `0` \
             to undo) it got about a third of the CPU and its wall-clock figures were half \
             of these.\n\n\
             - raw physics: `mj_step` × frame_skip alone (mujoco-rs `MjData::step`), one `MjData` \
             per thread on the task's model, all threads at once, steps/s summed over threads. \
             The ctrl sequences are the training's own: an untimed run of the same training \
             (same seed and iterations) records every episode's reset state and actions, and \
             the threads replay random episodes of it (resets untimed), so the physics is \
             bit-for-bit the trained trajectories. In brackets: uniform random ctrl instead, \
             resets when Hopper is unhealthy or every 1000 steps.\n\
             - G: the better of nalgebra `gemm` (f32) and the critic's own AVX-512 kernel (where `A` is column-major) at the critic's five product shapes and strides at its \
             minibatch size (`W1·X`, `W2·A1`, `δ2·A1ᵀ`, `W2ᵀ·δ2`, `δ1·Xᵀ`), one product per \
             thread at once, best repetition: nalgebra's `matrixmultiply` is built without its \
             `threading` feature, so one `gemm` uses one core and G on 2 threads is two \
             concurrent products. G = the best shape; in brackets the flop-weighted mix.\n\
             - F = f_fwd + M · f_fit per env step: f_fwd = \
             `MlpCritic::flops_per_sample_forward` (the value pass over every visited state: \
             2·Σ fan_in·fan_out + biases), f_fit = `MlpCritic::flops_per_sample_fit` (forward \
             products + `δAᵀ` + `Wᵀδ` ≈ forward + 2 × forward, minus the unneeded input-layer \
             `Wᵀδ`), M the case's epochs; with the advantages after the fit (the `-aaf` cases) 2 · f_fwd, \
             the rows being valued again after the fit.\n\
             - limit = 1 / (1/raw + F/G); end-to-end: `Trainer::iterate` (`eval_every = 0`), \
             median of {BLOCKS} blocks of {BLOCK_ITERS} iterations after {WARMUP_ITERS} warm-up \
             iterations; steps/s = env steps the iterations report / wall time.\n\
             - every figure (raw, G, end-to-end, no-critic) is the best of {ROUNDS} rounds \
             measured in turn (raw, random raw, G, end-to-end, no-critic, then again): the \
             shared host's other tenants slow this VM by up to 20 % for minutes at a time and \
             never speed it up, so each figure's best round is its own speed, taken alike for \
             all of them (until the sixth session: the median of 3 rounds).\n\
             - no-critic: the same training with `use_critic = false` (rollouts + actor step).\n\
             - others' CPU: share of the machine's CPU time (`/proc/stat`) used by other \
             processes during the end-to-end blocks. Where it is high, the wall-clock figures \
             understate this code, and the 2-thread ones most.\n\
             - on-CPU basis: the same rates per second of CPU the threads actually got \
             (`/proc/*/schedstat`): raw per thread, end-to-end as steps × threads / CPU time of \
             the process. Idle rayon threads sleep and are not counted, but during the critic's fit \
             and values pass the other threads spin for work and are. Raw on-CPU includes the untimed resets \
             (≈ 1 %). Critic alone: `values` per worker (its rows + 1) and `fit` on n·N·H rows, \
             one thread (a 1-thread pool), each averaged over ≥ 0.3 s of CPU.\n\
             - paired (the third table): one trainer per thread count (the same seed and \
             config, so the same iterations), the two taking turns, one iteration at a time \
             ({PAIRED_ITERS} each after {WARMUP_ITERS} warm-up iterations; which goes first \
             alternates). Right after each iteration, on the same threads: raw physics for \
             the iteration's env steps (replayed training episodes, resets untimed) and its \
             critic flops (F × steps) at G's product (the shape and kernel G came from), each \
             split over the threads. Per iteration, limit time = raw time + product time, \
             and e2e / limit = limit time / the iteration's time; \"all\" is Σ limit time / \
             Σ iteration time. 2t/1t compares the two trainers' same iterations. Every \
             ratio is taken between times measured within about a second of each other, so \
             it holds on a host whose speed drifts over minutes, where the best-of-rounds \
             figures above, taken minutes apart, can be skewed either way (three such hosts: \
             the host paragraphs above). The bursts are timed whole, preemptions included, \
             as the iterations are. Raw physics 2t/1t is of the aggregate rate (Σ over \
             threads of each one's rate); \"slowest thread\" is of the burst's slowest \
             thread instead, which is what physics alone gives when the threads must all \
             finish before the next part starts, as a training iteration's rollouts must: a \
             thread the host stops for a while slows the aggregate by its share, the slowest \
             thread by all of it. Stolen CPU: the VM's steal time (`/proc/stat`, all CPUs) \
             as a share of all CPUs' time during the training iterations; the last column \
             takes only the iterations during which, and during whose limit bursts, no CPU \
             jiffy was stolen (for 2t/1t, the pairs in which neither had any). Steal is \
             counted in 10 ms jiffies at the kernel's ticks, so a short stolen stretch can be \
             counted in the next part and a short part has less chance to show any: the \
             selection leans toward short iterations, and is a reading of the host, not a \
             result of this code.\n\n\
             {t}\n\
             On-CPU basis (env steps per CPU-second given to the threads):\n\n{tc}\n\
             Paired, iteration by iteration:\n\n{tp}\n{n}"
        );
        write_doc(&body)?;
    }
    Ok(())
}
