//! The engine: one [`Trainer`] runs ZOAC, ES or ARS over any [`Policy`] and any [`Env`].
//!
//! One ZOAC iteration ([`Trainer::iterate`]) reads top to bottom:
//!
//! 1. **rollouts**: `n` workers (rayon), each with its own task instance, run `H` segments of
//!    `N` steps with `θ + σε_{i,j}` (timestep-wise perturbation), tagging each segment with its
//!    noise index;
//! 2. **critic values** `V_w(s)` of every visited state (one pass over all workers' states), with
//!    the critic *before* its update;
//! 3. **segment advantages** (Eq. 15) and **value targets** (Eq. 13);
//! 4. **critic fit** (Eq. 14, first order, `M` epochs of `L` minibatches); it is deferred to
//!    the next iteration (or to [`Trainer::flush`]), which gives the same result as running it
//!    here, and there, on a pool of several threads, it runs on one thread beside that
//!    iteration's rollouts (on one thread, before them). With `advantages_after_fit` it runs
//!    here, and the actor's advantages are computed again from the fitted critic; with
//!    `recompute_targets` too, the value targets are recomputed before each epoch after the
//!    first;
//! 5. **actor step** along Eq. 16, `(1 / nHσ) Σ Â ε` (zeroth order, Adam);
//! 6. **observation statistics** merged from all workers, frozen for the next iteration;
//! 7. **evaluation** (noise off) every `eval_every` iterations, and the report.
//!
//! ES and ARS use the same rollouts with one perturbation per episode and antithetic pairs.
//!
//! # Determinism
//! Every random stream is a named PRNG seeded from (seed, stream, iteration, worker), and each
//! worker's work is a fixed item, so results are bit-identical whatever the thread count. The
//! actor gradient is summed over segments in a fixed order, in parallel over parameter chunks.
//!
//! # Several processes
//! [`Trainer::distribute`] spreads the workers over the ranks of a [`Comm`] (MPI with the `mpi`
//! feature); every rank replicates the rest and the result stays bit-identical to the one-process
//! run (see [`crate::dist`]).

use crate::config::{Algorithm, Shaping, SiftBy, TrainConfig};
use crate::critic::Critic;
use crate::dist::{Comm, Dec, Enc, SingleProcess, block, fingerprint, parts};
use crate::env::{Env, EnvFactory};
use crate::error::{Error, Result, check_finite, check_len};
use crate::gae::{
    centered_ranks, segment_advantage, sift_top_b, td_residuals, value_targets, z_normalize,
};
use crate::mlp_critic::MlpCritic;
use crate::noise::NoiseTable;
use crate::normalizer::{ObsNormalizer, RunningStat};
use crate::optim::Adam;
use crate::policy::Policy;
use crate::rollout::{RewardMap, RolloutCtx, Worker, WorkerState};
use crate::seed::{Stream, ZRng, derive_seed, rng_for};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A mutex's contents; a panic while another thread held it does not make them unusable here
/// (the queue and the error slot are consistent between statements).
fn locked<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Up to this many workers wait for their next segment in a ring on the stack.
const RING: usize = 64;

/// The workers waiting for their next segment, first in first out: a ring on the stack for up
/// to [`RING`] workers, so the round-robin rollouts allocate nothing per iteration, and a
/// `VecDeque` for more. Every worker is either in the queue or held by the thread running its
/// segment, so the ring never holds more than it was made with.
#[allow(clippy::large_enum_variant)] // the ring is on the stack on purpose: boxing it allocates
enum RoundRobin<'a, W> {
    Ring {
        slots: [Option<&'a mut W>; RING],
        head: usize,
        len: usize,
    },
    Heap(VecDeque<&'a mut W>),
}

impl<'a, W> RoundRobin<'a, W> {
    fn new(workers: &'a mut [W]) -> Self {
        if workers.len() > RING {
            return RoundRobin::Heap(workers.iter_mut().collect());
        }
        let len = workers.len();
        let mut slots: [Option<&'a mut W>; RING] = std::array::from_fn(|_| None);
        for (slot, w) in slots.iter_mut().zip(workers) {
            *slot = Some(w);
        }
        RoundRobin::Ring {
            slots,
            head: 0,
            len,
        }
    }

    fn pop_front(&mut self) -> Option<&'a mut W> {
        match self {
            RoundRobin::Ring { slots, head, len } => {
                if *len == 0 {
                    return None;
                }
                let w = slots.get_mut(*head).and_then(Option::take);
                *head = (*head + 1) % RING;
                *len -= 1;
                w
            }
            RoundRobin::Heap(q) => q.pop_front(),
        }
    }

    fn push_back(&mut self, w: &'a mut W) {
        match self {
            RoundRobin::Ring { slots, head, len } => {
                if let Some(slot) = slots.get_mut((*head + *len) % RING) {
                    *slot = Some(w);
                    *len += 1;
                }
            }
            RoundRobin::Heap(q) => q.push_back(w),
        }
    }
}

/// What one iteration reports to observers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterReport {
    /// Iterations completed (1 after the first).
    pub iteration: u64,
    /// Training env steps so far (evaluation steps are not counted).
    pub env_steps: u64,
    /// Training env steps in this iteration.
    pub iter_steps: u64,
    /// Mean return of the training episodes (perturbed policies) completed in this iteration.
    pub train_return: Option<f64>,
    /// Mean deterministic evaluation return, when evaluated this iteration.
    pub eval_return: Option<f64>,
    /// The critic's bias on this evaluation's episodes (the paper's Fig. 6): the mean over
    /// their states of `V_w(s) − V^π(s)`, with `V^π(s)` the discounted reward-to-go of the
    /// noise-free policy along the episode (of the rewards the critic learns, `(reward −
    /// reward_shift) · reward_scale`) and `V_w` the critic after its fit on this iteration's data. States of
    /// an episode cut off by its time limit count only while the
    /// rewards after the cut would weigh at most [`BIAS_TAIL`] (with γ = 0.99 all but the
    /// last 458); a terminated episode counts every state. ZOAC with a critic only; `None`
    /// without an evaluation or when no state counts.
    #[serde(default)]
    pub value_bias: Option<f64>,
    /// The mean `V^π(s)` over the same states, for scale.
    #[serde(default)]
    pub value_pi: Option<f64>,
    /// Critic loss (last epoch) of the fit on the *previous* iteration's data (ZOAC with a
    /// critic; `None` in the first iteration). That fit overlaps this iteration's rollouts; with
    /// `advantages_after_fit` it ran at the end of the previous iteration, and its loss is still
    /// reported here, so that the column means the same in every mode.
    pub critic_loss: Option<f64>,
    /// Euclidean norm of the actor's update direction (before the optimizer).
    pub grad_norm: f64,
    /// Euclidean norm of the parameters `θ` after this iteration's step.
    #[serde(default)]
    pub theta_norm: f64,
    /// Euclidean norm of the step this iteration applied to `θ` (after the optimizer: with
    /// Adam about `lr·√d` while the direction holds, less when it flips from one iteration to
    /// the next). 0 when no step was applied (the first iteration with `delayed_actor_step`).
    #[serde(default)]
    pub step_norm: f64,
    /// Wall time since the run started (including earlier sessions when resumed), seconds.
    pub wall_time_s: f64,
    /// Wall time of this iteration, seconds.
    pub iter_time_s: f64,
    /// Bytes this rank sent plus received in this iteration's exchanges (0 in one process).
    #[serde(default)]
    pub comm_bytes: u64,
    /// Seconds this rank spent in this iteration's exchanges, waiting for slower ranks
    /// included (0 in one process).
    #[serde(default)]
    pub comm_time_s: f64,
}

/// What an observer asks the loop to do next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop after this iteration.
    Stop,
}

/// Receives every iteration's report (progress bars, CSV writers, early stopping).
pub trait Observer {
    /// Called after each iteration.
    ///
    /// # Errors
    /// Any failure stops the run with that error.
    fn observe(&mut self, report: &IterReport) -> Result<Control>;
}

impl<F: FnMut(&IterReport) -> Result<Control>> Observer for F {
    fn observe(&mut self, report: &IterReport) -> Result<Control> {
        self(report)
    }
}

/// When [`Trainer::run`] stops; the first limit reached wins.
#[derive(Clone, Debug, Default)]
pub struct RunLimits {
    /// Stop once this many training env steps are done. It is also the step budget of the
    /// best evaluation during the run ([`Trainer::set_best_budget`]): the last iteration
    /// overshoots it, and an evaluation past it does not count toward [`Trainer::best`].
    pub max_env_steps: Option<u64>,
    /// Stop after this many iterations (in total, counting resumed ones).
    pub max_iterations: Option<u64>,
    /// Stop once an evaluation reaches this return.
    pub target_return: Option<f64>,
    /// Stop after this much wall time in this call.
    pub time_limit: Option<Duration>,
    /// Write a checkpoint every this many iterations (0: only at the end) to `checkpoint_path`.
    pub checkpoint_every: u64,
    /// Where checkpoints go.
    pub checkpoint_path: Option<std::path::PathBuf>,
    /// Set from outside (Ctrl-C) to stop cleanly after the current iteration.
    pub stop: Option<Arc<AtomicBool>>,
}

/// The loss of a critic fit, when finite (a user's [`Critic`] may report anything).
fn finite_loss(r: crate::critic::FitReport) -> Result<f64> {
    if r.loss.is_finite() {
        Ok(r.loss)
    } else {
        Err(Error::NonFinite {
            what: "critic fit loss",
            index: 0,
            value: r.loss,
        })
    }
}

/// `env` when its sizes are the first task's (`obs_dim`, `act_dim`): a factory whose tasks differ
/// in size would otherwise fail later, inside a policy or the normalizer.
fn check_env_sizes<E: Env>(env: E, obs_dim: usize, act_dim: usize) -> Result<E> {
    for (what, first, this) in [
        ("observation size of a later task", obs_dim, env.obs_dim()),
        ("action size of a later task", act_dim, env.act_dim()),
    ] {
        if first != this {
            return Err(Error::SizeMismatch {
                what,
                policy: first,
                env: this,
            });
        }
    }
    Ok(env)
}

/// When the best evaluation of a run was taken ([`Trainer::best_at`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BestAt {
    /// Iterations done when it was taken.
    pub iteration: u64,
    /// Training env steps done when it was taken.
    pub env_steps: u64,
}

/// An evaluation taken past the best's step budget that beat every evaluation before it
/// ([`Trainer::set_best_budget`]). It does not count toward [`Trainer::best`] under that budget,
/// but a later, larger budget that admits it (a run resumed with more steps) counts it, as one
/// run straight to that budget does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PastBudgetEval {
    /// Mean evaluation return.
    pub eval_return: f64,
    /// θ when it was taken.
    pub theta: Vec<f64>,
    /// The normalizer when it was taken.
    pub normalizer: ObsNormalizer,
    /// When it was taken.
    pub at: BestAt,
}

/// Why [`Trainer::run`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// `max_env_steps` reached.
    StepBudget,
    /// `max_iterations` reached.
    Iterations,
    /// `target_return` reached.
    Target,
    /// `time_limit` reached.
    TimeLimit,
    /// An observer or the stop flag asked for it.
    Requested,
}

/// All state of a run, for exact resumption.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint<C> {
    /// Format version of this record.
    pub format_version: u32,
    /// The resolved configuration.
    pub config: TrainConfig,
    /// Iterations completed.
    pub iteration: u64,
    /// Training env steps so far.
    pub env_steps: u64,
    /// Actor parameters θ.
    pub theta: Vec<f64>,
    /// Actor optimizer (ZOAC, ES).
    pub actor_opt: Option<Adam<f64>>,
    /// The critic (ZOAC with a critic).
    pub critic: Option<C>,
    /// Running observation statistics.
    pub obs_stat: RunningStat,
    /// The frozen normalizer for the next iteration.
    pub normalizer: ObsNormalizer,
    /// Per-worker state (running episodes).
    pub workers: Vec<WorkerState>,
    /// Best evaluation return so far.
    pub best_eval: Option<f64>,
    /// θ at the best evaluation.
    pub best_theta: Option<Vec<f64>>,
    /// Normalizer at the best evaluation.
    pub best_normalizer: Option<ObsNormalizer>,
    /// Iteration and training env steps of the best evaluation (absent in checkpoints written
    /// before they were recorded).
    #[serde(default)]
    pub best_at: Option<BestAt>,
    /// Evaluations past the best's step budget that a larger budget would count
    /// ([`PastBudgetEval`]), in the order taken (absent in checkpoints written before).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub best_past_budget: Vec<PastBudgetEval>,
    /// Wall time used so far, seconds.
    pub wall_time_s: f64,
    /// Loss of the critic fit applied when the checkpoint was taken; the next iteration
    /// reports it (as it would have, had the fit overlapped that iteration).
    #[serde(default)]
    pub flushed_loss: Option<f64>,
    /// The task's [`Env::fingerprint`] when the run started (absent for tasks without one and
    /// in checkpoints written before it was recorded). A resume refuses a task that gives
    /// another.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task_fingerprint: Option<String>,
    /// `delayed_actor_step`: the actor's step computed from the last iteration's data, which
    /// the next iteration applies after its rollouts (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pending_actor_step: Option<PendingStep>,
}

/// An actor step computed but not yet applied (`delayed_actor_step`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PendingStep {
    /// The direction given to the actor's optimizer (the negated gradient).
    pub direction: Vec<f64>,
    /// The gradient's norm, reported by the iteration that applies the step.
    pub grad_norm: f64,
}

/// Current checkpoint format.
pub const CHECKPOINT_FORMAT: u32 = 1;

impl<C: Serialize + DeserializeOwned> Checkpoint<C> {
    /// Writes the checkpoint as JSON, atomically (temporary file, then rename).
    ///
    /// # Errors
    /// [`Error::Io`] on a file-system failure, [`Error::Corrupt`] (nothing written) when the
    /// JSON would not load back, e.g. for a non-finite number in it.
    pub fn save(&self, path: &Path) -> Result<()> {
        let io = |source| Error::Io {
            path: path.display().to_string(),
            source,
        };
        let json = serde_json::to_vec(self).map_err(|e| Error::Corrupt {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        // JSON has no NaN or ±inf (serde_json writes them as `null`): a checkpoint holding one
        // (a policy's episode state, an optimizer moment) is refused now, not at the resume.
        if let Err(e) = serde_json::from_slice::<Self>(&json) {
            return Err(Error::Corrupt {
                path: path.display().to_string(),
                reason: format!("it would not load back, not written (a NaN or ±inf?): {e}"),
            });
        }
        write_atomic(path, &json).map_err(io)
    }

    /// Reads a checkpoint written by [`Checkpoint::save`].
    ///
    /// # Errors
    /// [`Error::Io`] when unreadable, [`Error::Corrupt`] when it does not decode or has another
    /// format version.
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_json(&bytes, &path.display().to_string())
    }

    /// Decodes a checkpoint from the bytes of a checkpoint file; `origin` names them in errors.
    ///
    /// # Errors
    /// [`Error::Corrupt`] when they do not decode or have another format version.
    pub fn from_json(bytes: &[u8], origin: &str) -> Result<Self> {
        let c: Self = serde_json::from_slice(bytes).map_err(|e| Error::Corrupt {
            path: origin.to_string(),
            reason: e.to_string(),
        })?;
        if c.format_version != CHECKPOINT_FORMAT {
            return Err(Error::Corrupt {
                path: origin.to_string(),
                reason: format!(
                    "format version {} (this build reads {CHECKPOINT_FORMAT})",
                    c.format_version
                ),
            });
        }
        Ok(c)
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder (named after the
/// process, so concurrent writers do not collide), synced, then renamed over `path`; a failed
/// rename removes the temporary file. A crash never leaves a half-written `path`.
///
/// # Errors
/// Any I/O failure.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".tmp{}", std::process::id()));
    let tmp = path.with_file_name(name);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

struct EvalSlot<E, P> {
    env: E,
    policy: P,
    /// The last episode, when recorded for the critic's bias: normalized observations (one row
    /// per step), rewards, whether it terminated, and the critic's values of its states.
    record: EpisodeRecord,
    values: Vec<f64>,
}

/// One recorded evaluation episode (reused between evaluations).
#[derive(Debug, Default)]
struct EpisodeRecord {
    obs: Vec<f64>,
    rewards: Vec<f64>,
    terminated: bool,
}

/// The critic's bias on the evaluation episodes (the paper's Fig. 6), see
/// [`IterReport::value_bias`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct ValueBias {
    mean_diff: f64,
    mean_value_pi: f64,
}

/// The part of the discounted future that an episode cut off by its time limit may leave out:
/// a state of such an episode counts towards the critic's bias only if the rewards after the
/// cut weigh at most this (γ^k ≤ `BIAS_TAIL`, k the steps it saw before the cut).
pub const BIAS_TAIL: f64 = 0.01;

/// The fewest steps before a time-limit cut for which γ^k ≤ [`BIAS_TAIL`] (`usize::MAX` when
/// γ is too close to 1 for that within a million steps).
fn bias_horizon(gamma: f64) -> usize {
    let mut w = 1.0;
    for k in 0..1_000_000usize {
        if w <= BIAS_TAIL {
            return k;
        }
        w *= gamma;
    }
    usize::MAX
}

/// Evaluation slots (task instance and policy each) for `episodes` evaluation episodes of
/// this rank: enough to keep every thread busy with a few episodes each, and no more, so the
/// memory does not grow with `eval_episodes`.
fn eval_slot_count(episodes: usize) -> usize {
    episodes.min(rayon::current_num_threads().saturating_mul(4).max(16))
}

/// ZOAC's training rewards: `(r − reward_shift) · reward_scale`.
fn zoac_rewards(z: &crate::config::ZoacConfig) -> RewardMap {
    RewardMap {
        shift: z.reward_shift,
        scale: z.reward_scale,
    }
}

/// One recorded evaluation episode's `[Σ V_w − V^π, Σ V^π, counted states]`: `V^π` the
/// discounted reward-to-go (of the training rewards, `rewards.apply(r)`), over the states whose
/// reward-to-go the episode determines (all of a terminated one, else those at least
/// `horizon` steps before its end).
fn episode_bias_sums<E, P, C: Critic>(
    slot: &mut EvalSlot<E, P>,
    critic: &mut C,
    gamma: f64,
    rewards: RewardMap,
    horizon: usize,
) -> Result<[f64; 3]> {
    let rec = &slot.record;
    let n = rec.rewards.len();
    slot.values.clear();
    slot.values.resize(n, 0.0);
    critic.values(&rec.obs, &mut slot.values)?;
    let counted = if rec.terminated {
        n
    } else {
        (n + 1).saturating_sub(horizon)
    };
    let (mut g, mut diff, mut vpi) = (0.0, 0.0, 0.0);
    for t in (0..n).rev() {
        g = rewards.apply(rec.rewards[t]) + gamma * g;
        if t < counted {
            diff += slot.values[t] - g;
            vpi += g;
        }
    }
    Ok([diff, vpi, counted as f64])
}

/// Options for [`run_episode`]: noise for robustness tests.
#[derive(Debug, Default)]
pub struct EpisodeNoise<'a> {
    /// Std of Gaussian noise added to the *normalized* observation at every step.
    pub obs_std: f64,
    /// The RNG drawing it (required when `obs_std > 0`).
    pub rng: Option<&'a mut ZRng>,
}

/// Runs one deterministic episode of `policy` (its current parameters) with a frozen
/// normalizer, from `reset(Some(seed))` to termination or truncation. Returns (return, length).
///
/// # Errors
/// Task or policy failures, non-finite numbers, or a task without a time limit that runs
/// longer than `max_steps`.
pub fn run_episode<E: Env + ?Sized, P: Policy + ?Sized>(
    env: &mut E,
    policy: &mut P,
    normalizer: &ObsNormalizer,
    seed: u64,
    max_steps: usize,
    noise: EpisodeNoise<'_>,
) -> Result<(f64, usize)> {
    run_episode_recorded(env, policy, normalizer, seed, max_steps, noise, None)
}

/// [`run_episode`], optionally keeping the episode's normalized observations (before any
/// observation noise) and rewards.
fn run_episode_recorded<E: Env + ?Sized, P: Policy + ?Sized>(
    env: &mut E,
    policy: &mut P,
    normalizer: &ObsNormalizer,
    seed: u64,
    max_steps: usize,
    mut noise: EpisodeNoise<'_>,
    mut record: Option<&mut EpisodeRecord>,
) -> Result<(f64, usize)> {
    let (od, ad) = (env.obs_dim(), env.act_dim());
    check_len("normalizer", od, normalizer.dim())?;
    // A public entry point: a std of 0 or a NaN mean would make every observation NaN.
    normalizer.validate()?;
    if !(noise.obs_std.is_finite() && noise.obs_std >= 0.0) {
        return Err(Error::invalid(
            "obs_std",
            noise.obs_std,
            "observation noise must be finite and >= 0",
        ));
    }
    if noise.obs_std > 0.0 && noise.rng.is_none() {
        return Err(Error::invalid(
            "obs_std",
            noise.obs_std,
            "observation noise needs an RNG (EpisodeNoise::rng)",
        ));
    }
    let (mut raw, mut norm, mut action) = (vec![0.0; od], vec![0.0; od], vec![0.0; ad]);
    env.reset(Some(seed), &mut raw)?;
    policy.reset();
    if let Some(r) = record.as_deref_mut() {
        r.obs.clear();
        r.rewards.clear();
        r.terminated = false;
    }
    let gauss = rand_distr::StandardNormal;
    let mut ret = 0.0;
    for t in 0..max_steps {
        check_finite("observation", &raw)?;
        normalizer.normalize(&raw, &mut norm)?;
        if let Some(r) = record.as_deref_mut() {
            r.obs.extend_from_slice(&norm);
        }
        if noise.obs_std > 0.0
            && let Some(rng) = noise.rng.as_deref_mut()
        {
            for x in norm.iter_mut() {
                let z: f64 = rand::RngExt::sample(rng, gauss);
                *x += noise.obs_std * z;
            }
        }
        policy.act(&norm, &mut action)?;
        check_finite("action", &action)?;
        let st = env.step(&action, &mut raw)?;
        if !st.reward.is_finite() {
            return Err(Error::NonFinite {
                what: "reward",
                index: 0,
                value: st.reward,
            });
        }
        ret += st.reward;
        if let Some(r) = record.as_deref_mut() {
            r.rewards.push(st.reward);
            r.terminated = st.terminated;
        }
        if st.done() {
            return Ok((ret, t + 1));
        }
    }
    if env.max_episode_steps().is_none() {
        return Err(Error::invalid(
            "max_steps",
            max_steps,
            "the episode of a task without a time limit ran this long without ending",
        ));
    }
    Ok((ret, max_steps))
}

/// Trains a policy `P` on tasks from factory `F` with ZOAC, ES or ARS; `C` is the critic.
pub struct Trainer<F: EnvFactory, P: Policy + Clone, C: Critic = MlpCritic> {
    config: TrainConfig,
    /// `config.algorithm`, shared with each iteration without a copy.
    algorithm: Arc<Algorithm>,
    factory: F,
    template: P,
    theta: Vec<f64>,
    workers: Vec<Worker<F::Env, P>>,
    eval_slots: Vec<EvalSlot<F::Env, P>>,
    noise: NoiseTable,
    critic: Option<C>,
    actor_opt: Option<Adam<f64>>,
    obs_stat: RunningStat,
    normalizer: ObsNormalizer,
    iteration: u64,
    env_steps: u64,
    best_eval: Option<f64>,
    best_theta: Option<Vec<f64>>,
    best_normalizer: Option<ObsNormalizer>,
    best_at: Option<BestAt>,
    /// Evaluations after more training env steps than this do not count toward the best.
    best_budget: Option<u64>,
    /// Evaluations past `best_budget` that beat every one before them, in the order taken.
    past_budget: Vec<PastBudgetEval>,
    wall_before: f64,
    started: Instant,
    /// The evaluation episodes' horizon: the task's time limit (`None`: the task has none, and
    /// evaluation is refused).
    max_episode_steps: Option<usize>,
    // Per-iteration scratch, reused.
    seg_index: Vec<usize>,
    seg_sign: Vec<f64>,
    seg_weight: Vec<f64>,
    order: Vec<usize>,
    ranks: Vec<f64>,
    grad: Vec<f64>,
    step_dir: Vec<f64>,
    /// `θ` at the start of the iteration (for [`IterReport::step_norm`]).
    theta_before: Vec<f64>,
    fit_obs: Vec<f64>,
    fit_targets: Vec<f64>,
    /// Scratch: every worker's stored observations, and their critic values, in worker order
    /// (one `values` call per iteration, so the critic splits one big pass over the pool).
    value_obs: Vec<f64>,
    value_out: Vec<f64>,
    /// `fit_obs` / `fit_targets` hold data of iteration `pending_fit` that the critic has not
    /// been fitted to yet (the fit runs in the next iteration, beside its rollouts on several
    /// threads, or at `flush`).
    pending_fit: Option<u64>,
    /// Loss of a fit applied early by [`Trainer::flush`], reported by the next iteration as if
    /// the fit had overlapped it.
    flushed_loss: Option<f64>,
    /// `delayed_actor_step`: `step_dir` holds a step not applied yet, from a gradient of this
    /// norm.
    pending_step_norm: Option<f64>,
    /// The task's [`Env::fingerprint`], taken once when the trainer is built.
    fingerprint: Option<String>,
    /// The ranks of this run, and this rank's workers (ids `local`).
    comm: Arc<dyn Comm>,
    local: Range<usize>,
    /// Per worker (all ranks'), this iteration's statistics.
    summaries: Vec<WorkerSummary>,
    xbuf: Vec<u8>,
    xout: Vec<u8>,
    xlens: Vec<usize>,
    comm_bytes: u64,
    comm_time_s: f64,
}

/// What the engine keeps of one worker's iteration besides its segments.
#[derive(Clone, Debug)]
struct WorkerSummary {
    stat: RunningStat,
    steps: u64,
    completed: u64,
    ret_sum: f64,
}

impl<F: EnvFactory, P: Policy + Clone> Trainer<F, P, MlpCritic> {
    /// A new run: validates `config`, checks that `policy` fits the task, builds the noise table,
    /// the workers and (for ZOAC) the default MLP critic. θ starts at the policy's parameters.
    ///
    /// # Errors
    /// An invalid setting (named), a size mismatch, or a task that cannot be made.
    pub fn new(config: TrainConfig, factory: F, policy: P) -> Result<Self> {
        config.validate()?;
        let probe = factory.make()?;
        let critic = match &config.algorithm {
            Algorithm::Zoac(z) if z.use_critic => {
                let mut rng = rng_for(config.seed, Stream::CriticInit, 0, 0, 0);
                Some(MlpCritic::new(probe.obs_dim(), &z.critic, &mut rng)?)
            }
            _ => None,
        };
        Self::build(config, factory, policy, critic, probe)
    }
}

impl<F: EnvFactory, P: Policy + Clone, C: Critic + Clone + Serialize + DeserializeOwned>
    Trainer<F, P, C>
{
    /// A new run with a critic of your own (ignored unless the algorithm is ZOAC with a critic).
    ///
    /// # Errors
    /// As [`Trainer::new`], and a critic whose observation size does not fit the task.
    pub fn with_critic(config: TrainConfig, factory: F, policy: P, critic: C) -> Result<Self> {
        config.validate()?;
        let probe = factory.make()?;
        let critic = match &config.algorithm {
            Algorithm::Zoac(z) if z.use_critic => Some(critic),
            _ => None,
        };
        Self::build(config, factory, policy, critic, probe)
    }

    fn build(
        config: TrainConfig,
        factory: F,
        policy: P,
        critic: Option<C>,
        probe: F::Env,
    ) -> Result<Self> {
        if policy.obs_dim() != probe.obs_dim() {
            return Err(Error::SizeMismatch {
                what: "observation size",
                policy: policy.obs_dim(),
                env: probe.obs_dim(),
            });
        }
        if policy.act_dim() != probe.act_dim() {
            return Err(Error::SizeMismatch {
                what: "action size",
                policy: policy.act_dim(),
                env: probe.act_dim(),
            });
        }
        if let Some(c) = &critic
            && c.obs_dim() != probe.obs_dim()
        {
            return Err(Error::SizeMismatch {
                what: "critic observation size",
                policy: c.obs_dim(),
                env: probe.obs_dim(),
            });
        }
        let d = policy.num_params();
        let mut theta = vec![0.0; d];
        policy.params_into(&mut theta)?;
        check_finite("initial parameters", &theta)?;
        let max_episode_steps = probe.max_episode_steps();
        let fingerprint = probe.fingerprint();
        config.validate_for(d, max_episode_steps)?; // includes the noise table's length
        if let (Algorithm::Zoac(z), Some(c)) = (&config.algorithm, &critic)
            && z.recompute_targets
            && c.epochs().is_none_or(|e| e == 0)
        {
            return Err(Error::invalid(
                "recompute_targets",
                "true",
                "needs a critic that fits one epoch at a time (Critic::epochs is None or 0)",
            ));
        }
        let noise = NoiseTable::new(config.noise_table_size, config.seed)?;
        let actor_opt = match &config.algorithm {
            Algorithm::Zoac(z) => Some(Adam::new(d, z.actor)?),
            Algorithm::Es(e) => Some(Adam::new(d, e.optimizer)?),
            Algorithm::Ars(_) => None,
        };
        let od = probe.obs_dim();
        let mut workers = Vec::with_capacity(config.algorithm.workers());
        let mut probe = Some(probe);
        for id in 0..config.algorithm.workers() {
            let env = match probe.take() {
                Some(e) => e,
                None => check_env_sizes(factory.make()?, od, policy.act_dim())?,
            };
            workers.push(Worker::new(id, env, policy.clone()));
        }
        let normalizer = ObsNormalizer::identity(od, config.obs_norm.enabled, config.obs_norm.clip);
        let n = workers.len();
        let summary = WorkerSummary {
            stat: RunningStat::new(od),
            steps: 0,
            completed: 0,
            ret_sum: 0.0,
        };
        Ok(Trainer {
            comm: Arc::new(SingleProcess),
            local: 0..n,
            summaries: vec![summary; n],
            xbuf: Vec::new(),
            xout: Vec::new(),
            xlens: Vec::new(),
            comm_bytes: 0,
            comm_time_s: 0.0,
            obs_stat: RunningStat::new(od),
            normalizer,
            theta,
            workers,
            eval_slots: Vec::new(),
            noise,
            critic,
            actor_opt,
            iteration: 0,
            env_steps: 0,
            best_eval: None,
            best_theta: None,
            best_normalizer: None,
            best_at: None,
            best_budget: None,
            past_budget: Vec::new(),
            wall_before: 0.0,
            started: Instant::now(),
            max_episode_steps,
            seg_index: Vec::new(),
            seg_sign: Vec::new(),
            seg_weight: Vec::new(),
            order: Vec::new(),
            ranks: Vec::new(),
            grad: vec![0.0; d],
            step_dir: vec![0.0; d],
            theta_before: vec![0.0; d],
            fit_obs: Vec::new(),
            fit_targets: Vec::new(),
            value_obs: Vec::new(),
            value_out: Vec::new(),
            pending_fit: None,
            flushed_loss: None,
            pending_step_norm: None,
            fingerprint,
            algorithm: Arc::new(config.algorithm.clone()),
            config,
            factory,
            template: policy,
        })
    }

    /// Resumes from a checkpoint. The factory and policy template must be the ones of the
    /// original run (same task, same policy kind and sizes).
    ///
    /// Running episodes continue exactly when the task supports [`Env::snapshot`]; otherwise
    /// they are dropped and each worker starts its next episode.
    ///
    /// # Errors
    /// A checkpoint that does not fit the task or policy.
    pub fn resume(ckpt: Checkpoint<C>, factory: F, policy: P) -> Result<Self> {
        // A checkpoint is a file: its config enters here as a new one would.
        ckpt.config.validate()?;
        let wants_critic = matches!(&ckpt.config.algorithm, Algorithm::Zoac(z) if z.use_critic);
        if wants_critic != ckpt.critic.is_some() {
            return Err(Error::CheckpointMismatch(format!(
                "the config {} a critic but the checkpoint {} one",
                if wants_critic { "uses" } else { "has no" },
                if ckpt.critic.is_some() {
                    "holds"
                } else {
                    "does not hold"
                }
            )));
        }
        let critic = ckpt.critic.clone();
        let probe = factory.make()?;
        let mut t = Self::build(ckpt.config.clone(), factory, policy, critic, probe)?;
        match (&ckpt.task_fingerprint, &t.fingerprint) {
            (None, _) => {}
            (Some(then), Some(now)) if then == now => {}
            (Some(then), now) => {
                return Err(Error::CheckpointMismatch(format!(
                    "the task is not the one the run started on: its fingerprint is {}, the \
                     checkpoint's {then} (another model file or task data?)",
                    now.as_deref().unwrap_or("absent")
                )));
            }
        }
        check_len("checkpoint theta", t.theta.len(), ckpt.theta.len())?;
        check_len("checkpoint workers", t.workers.len(), ckpt.workers.len())?;
        check_len(
            "checkpoint normalizer",
            t.normalizer.dim(),
            ckpt.normalizer.dim(),
        )?;
        ckpt.normalizer.validate()?;
        check_finite("checkpoint theta", &ckpt.theta)?;
        t.theta = ckpt.theta;
        if ckpt.actor_opt.is_some() != t.actor_opt.is_some() {
            return Err(Error::CheckpointMismatch(
                "actor optimizer state does not fit the algorithm".into(),
            ));
        }
        if let Some(opt) = &ckpt.actor_opt {
            check_len("checkpoint actor optimizer", t.theta.len(), opt.dim())?;
            let want = match &ckpt.config.algorithm {
                Algorithm::Zoac(z) => Some(z.actor),
                Algorithm::Es(e) => Some(e.optimizer),
                Algorithm::Ars(_) => None,
            };
            if want.is_some_and(|w| w != *opt.config()) {
                return Err(Error::CheckpointMismatch(format!(
                    "the actor optimizer's settings {:?} are not the config's {want:?}",
                    opt.config()
                )));
            }
        }
        let od = t.normalizer.dim();
        ckpt.obs_stat.validate(od)?;
        if ckpt.normalizer.enabled != t.normalizer.enabled {
            return Err(Error::CheckpointMismatch(
                "the normalizer's on/off does not fit the config's obs_norm.enabled".into(),
            ));
        }
        match (&ckpt.best_theta, &ckpt.best_normalizer) {
            (None, None) => {}
            (Some(b), Some(n)) => {
                check_len("checkpoint best theta", t.theta.len(), b.len())?;
                check_finite("checkpoint best theta", b)?;
                check_len("checkpoint best normalizer", od, n.dim())?;
                n.validate()?;
            }
            _ => {
                return Err(Error::CheckpointMismatch(
                    "the best policy's parameters and normalizer must be saved together".into(),
                ));
            }
        }
        if let Some(at) = ckpt.best_at {
            if ckpt.best_eval.is_none() {
                return Err(Error::CheckpointMismatch(
                    "the best evaluation's iteration is saved without its return".into(),
                ));
            }
            if at.iteration > ckpt.iteration || at.env_steps > ckpt.env_steps {
                return Err(Error::CheckpointMismatch(format!(
                    "the best evaluation (iteration {}, {} env steps) is later than the \
                     checkpoint (iteration {}, {} env steps)",
                    at.iteration, at.env_steps, ckpt.iteration, ckpt.env_steps
                )));
            }
        }
        let mut last_steps = 0u64;
        for (k, c) in ckpt.best_past_budget.iter().enumerate() {
            check_len("checkpoint past-budget theta", t.theta.len(), c.theta.len())?;
            check_finite("checkpoint past-budget theta", &c.theta)?;
            check_len("checkpoint past-budget normalizer", od, c.normalizer.dim())?;
            c.normalizer.validate()?;
            if !c.eval_return.is_finite() {
                return Err(Error::NonFinite {
                    what: "checkpoint past-budget evaluation return",
                    index: k,
                    value: c.eval_return,
                });
            }
            if c.at.iteration > ckpt.iteration
                || c.at.env_steps > ckpt.env_steps
                || c.at.env_steps < last_steps
            {
                return Err(Error::CheckpointMismatch(format!(
                    "past-budget evaluation {k} (iteration {}, {} env steps) is out of order \
                     or later than the checkpoint (iteration {}, {} env steps)",
                    c.at.iteration, c.at.env_steps, ckpt.iteration, ckpt.env_steps
                )));
            }
            last_steps = c.at.env_steps;
        }
        if let Some(b) = ckpt.best_eval
            && !b.is_finite()
        {
            return Err(Error::NonFinite {
                what: "checkpoint best evaluation return",
                index: 0,
                value: b,
            });
        }
        t.actor_opt = ckpt.actor_opt;
        t.obs_stat = ckpt.obs_stat;
        t.normalizer = ckpt.normalizer;
        for (w, s) in t.workers.iter_mut().zip(&ckpt.workers) {
            w.restore(s)?;
        }
        t.iteration = ckpt.iteration;
        t.env_steps = ckpt.env_steps;
        t.best_eval = ckpt.best_eval;
        t.best_theta = ckpt.best_theta;
        t.best_normalizer = ckpt.best_normalizer;
        t.best_at = ckpt.best_at;
        t.past_budget = ckpt.best_past_budget;
        t.wall_before = ckpt.wall_time_s;
        t.flushed_loss = ckpt.flushed_loss;
        let delayed = matches!(&t.config.algorithm, Algorithm::Zoac(z) if z.delayed_actor_step);
        match (ckpt.pending_actor_step, delayed) {
            (None, _) => {}
            (Some(p), true) => {
                check_len(
                    "checkpoint pending actor step",
                    t.theta.len(),
                    p.direction.len(),
                )?;
                check_finite("checkpoint pending actor step", &p.direction)?;
                check_finite("checkpoint pending actor step's norm", &[p.grad_norm])?;
                t.step_dir = p.direction;
                t.pending_step_norm = Some(p.grad_norm);
            }
            (Some(_), false) => {
                return Err(Error::CheckpointMismatch(
                    "the checkpoint holds a pending actor step but the config has no \
                     delayed_actor_step"
                        .into(),
                ));
            }
        }
        Ok(t)
    }

    /// Applies a pending critic fit now (see [`Trainer::iterate`]); a no-op when none is pending.
    /// The result is the same whether the fit runs here or overlapped with the next rollouts.
    ///
    /// # Errors
    /// A failing fit (non-finite loss or weights).
    pub fn flush(&mut self) -> Result<Option<f64>> {
        let algorithm = Arc::clone(&self.algorithm);
        let recompute = match algorithm.as_ref() {
            Algorithm::Zoac(z) if z.recompute_targets => Some(z),
            _ => None,
        };
        match (self.pending_fit.take(), self.critic.as_mut()) {
            (Some(it), Some(critic)) => {
                let mut rng = rng_for(self.config.seed, Stream::Critic, it, 0, 0);
                let report = match recompute {
                    Some(z) => self.fit_recomputing_targets(z, &mut rng)?,
                    None => critic.fit(&self.fit_obs, &self.fit_targets, &mut rng)?,
                };
                let loss = finite_loss(report)?;
                self.flushed_loss = Some(loss);
                self.delayed_step()?;
                Ok(Some(loss))
            }
            _ => Ok(None),
        }
    }

    /// A checkpoint of the current state (between iterations). Applies a pending critic fit
    /// first, so the checkpoint holds no training data.
    ///
    /// # Errors
    /// A failing critic fit.
    pub fn checkpoint(&mut self) -> Result<Checkpoint<C>> {
        self.flush()?;
        Ok(Checkpoint {
            format_version: CHECKPOINT_FORMAT,
            config: self.config.clone(),
            iteration: self.iteration,
            env_steps: self.env_steps,
            theta: self.theta.clone(),
            actor_opt: self.actor_opt.clone(),
            critic: self.critic.clone(),
            obs_stat: self.obs_stat.clone(),
            normalizer: self.normalizer.clone(),
            workers: self.gather_worker_states()?,
            best_eval: self.best_eval,
            best_theta: self.best_theta.clone(),
            best_normalizer: self.best_normalizer.clone(),
            best_at: self.best_at,
            best_past_budget: self.past_budget.clone(),
            wall_time_s: self.wall_time_s(),
            flushed_loss: self.flushed_loss,
            task_fingerprint: self.fingerprint.clone(),
            pending_actor_step: self.pending_step_norm.map(|grad_norm| PendingStep {
                direction: self.step_dir.clone(),
                grad_norm,
            }),
        })
    }

    /// The normalizer, moved out (an empty one left in its place, which allocates nothing)
    /// while a rollout borrows it; the caller puts it back.
    fn take_normalizer(&mut self) -> ObsNormalizer {
        let (enabled, clip) = (self.normalizer.enabled, self.normalizer.clip);
        std::mem::replace(
            &mut self.normalizer,
            ObsNormalizer::identity(0, enabled, clip),
        )
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }
    /// Current θ.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }
    /// The normalizer the current θ acts with.
    pub fn normalizer(&self) -> &ObsNormalizer {
        &self.normalizer
    }
    /// The critic, if any, as of its last completed fit (call [`Trainer::flush`] first to
    /// include the fit on the latest iteration's data).
    pub fn critic(&self) -> Option<&C> {
        self.critic.as_ref()
    }
    /// Iterations done.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }
    /// Training env steps done.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }
    /// Best evaluation so far: (return, θ, normalizer). Only evaluations within the best's
    /// step budget count ([`Trainer::set_best_budget`]; [`Trainer::run`] sets it to its
    /// `max_env_steps`).
    pub fn best(&self) -> Option<(f64, &[f64], &ObsNormalizer)> {
        match (self.best_eval, &self.best_theta, &self.best_normalizer) {
            (Some(r), Some(t), Some(n)) => Some((r, t.as_slice(), n)),
            _ => None,
        }
    }
    /// When the best evaluation was taken: its iteration and training env steps (`None`
    /// before any, or for a run resumed from a checkpoint that did not record it).
    pub fn best_at(&self) -> Option<BestAt> {
        self.best_at
    }
    /// Evaluations taken after more than `budget` training env steps no longer count toward
    /// [`Trainer::best`] (`None`: all count, the default). A run's last iteration overshoots
    /// its step budget, so without this its final evaluation could be a "best" past the
    /// budget, which the paper's "max return within T steps" excludes. [`Trainer::run`] with
    /// `max_env_steps` uses that as the budget while it runs (and restores this setting when
    /// it returns).
    ///
    /// An evaluation past the budget that beats every one before it is kept aside
    /// ([`Trainer::past_budget_evals`], saved in checkpoints). It counts once a larger budget
    /// admits it: at the start of a [`Trainer::run`] with more `max_env_steps`, or at the next
    /// evaluation under a larger budget set here. So a run resumed with more steps keeps the
    /// same best as one run straight to them.
    ///
    /// The setting itself is not saved in checkpoints: [`Trainer::run`] sets it from
    /// `max_env_steps` on every call, but a caller driving [`Trainer::iterate`] directly sets
    /// it again after [`Trainer::resume`].
    pub fn set_best_budget(&mut self, budget: Option<u64>) {
        self.best_budget = budget;
    }
    /// The step budget of [`Trainer::best`] ([`Trainer::set_best_budget`]).
    pub fn best_budget(&self) -> Option<u64> {
        self.best_budget
    }

    /// Evaluations kept because they were past the best's budget when taken and a larger
    /// budget would count them ([`PastBudgetEval`]).
    pub fn past_budget_evals(&self) -> &[PastBudgetEval] {
        &self.past_budget
    }

    /// Counts the kept past-budget evaluations that `budget` admits toward the best, in the
    /// order they were taken (as they would have counted in one run straight to `budget`).
    fn admit_past_budget(&mut self, budget: Option<u64>) {
        let k = self
            .past_budget
            .iter()
            .take_while(|c| budget.is_none_or(|b| c.at.env_steps <= b))
            .count();
        for c in self.past_budget.drain(..k) {
            if self.best_eval.is_none_or(|b| c.eval_return > b) {
                self.best_eval = Some(c.eval_return);
                self.best_theta = Some(c.theta);
                self.best_normalizer = Some(c.normalizer);
                self.best_at = Some(c.at);
            }
        }
    }
    /// A copy of the policy template with the current θ.
    ///
    /// # Errors
    /// Whatever the policy's `set_params` reports.
    pub fn policy(&self) -> Result<P> {
        let mut p = self.template.clone();
        p.set_params(&self.theta)?;
        Ok(p)
    }
    /// Wall time of the run so far, seconds.
    pub fn wall_time_s(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    /// Deterministic evaluation: `K = eval_episodes` episodes of the noise-free policy with the
    /// current normalizer, from fixed evaluation seeds apart from the training seeds. Returns
    /// the episode returns in seed order.
    ///
    /// # Errors
    /// Task or policy failures.
    pub fn evaluate(&mut self) -> Result<Vec<f64>> {
        Ok(self.evaluate_episodes(None)?.0)
    }

    /// [`Trainer::evaluate`]; with `bias = Some((gamma, rewards))` also the critic's bias
    /// on these episodes ([`Trainer::value_bias`]'s per-episode sums, computed while each
    /// episode's record is still in its slot).
    ///
    /// The episodes run in chunks of at most [`eval_slot_count`] slots (one task instance and
    /// policy each, kept between evaluations), so a large `eval_episodes` costs time, not a
    /// task instance per episode. Each episode depends only on its seed, so the chunking does
    /// not change any number.
    fn evaluate_episodes(
        &mut self,
        bias: Option<(f64, RewardMap)>,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let all = self.config.eval_episodes;
        let mine = block(all, self.comm.size(), self.comm.rank());
        let k = mine.len();
        let Some(max_steps) = self.max_episode_steps else {
            return Err(Error::invalid(
                "max_episode_steps",
                "none",
                "evaluation runs whole episodes and needs a task with a time limit",
            ));
        };
        let chunk = eval_slot_count(k);
        while self.eval_slots.len() < chunk {
            let env = check_env_sizes(
                self.factory.make()?,
                self.normalizer.dim(),
                self.template.act_dim(),
            )?;
            self.eval_slots.push(EvalSlot {
                env,
                policy: self.template.clone(),
                record: EpisodeRecord::default(),
                values: Vec::new(),
            });
        }
        let horizon = bias.map_or(0, |(gamma, _)| bias_horizon(gamma));
        let (seed, theta, normalizer) = (self.config.seed, &self.theta, &self.normalizer);
        let mut rets = Vec::with_capacity(k);
        let mut sums = Vec::with_capacity(if bias.is_some() { 3 * k } else { 0 });
        let mut first = 0;
        while first < k {
            let n = chunk.min(k - first);
            let chunk_rets = self.eval_slots[..n]
                .par_iter_mut()
                .enumerate()
                .map(|(j, slot)| {
                    slot.policy.set_params(theta)?;
                    let episode = (mine.start + first + j) as u64;
                    let s = derive_seed(seed, Stream::EvalReset, episode, 0, 0);
                    run_episode_recorded(
                        &mut slot.env,
                        &mut slot.policy,
                        normalizer,
                        s,
                        max_steps,
                        EpisodeNoise::default(),
                        bias.is_some().then_some(&mut slot.record),
                    )
                    .map(|r| r.0)
                })
                // Every episode's result, in order, so that the error reported is the first
                // failing episode's whatever the schedule (a `Result` collect stops at
                // whichever failure a thread meets first).
                .collect::<Vec<Result<f64>>>();
            for r in chunk_rets {
                rets.push(r?);
            }
            if let (Some((gamma, map)), Some(critic)) = (bias, self.critic.as_mut()) {
                for slot in &mut self.eval_slots[..n] {
                    sums.extend(episode_bias_sums(slot, critic, gamma, map, horizon)?);
                }
            }
            first += n;
        }
        let rets = self.gather_returns(rets, all)?;
        Ok((rets, sums))
    }

    /// Spreads this trainer's workers over the ranks of `comm` (call it on every rank, right
    /// after [`Trainer::new`] or [`Trainer::resume`], with the same arguments everywhere).
    /// Worker `w` runs on the rank whose [`block`] of the `n` workers holds it; everything else
    /// is replicated, so the run's result is that of the one-process run, bit for bit.
    ///
    /// Collective: every rank must make the same calls in the same order ([`Trainer::iterate`],
    /// [`Trainer::evaluate`], [`Trainer::checkpoint`], [`Trainer::run`]). Only rank 0 writes
    /// checkpoints in [`Trainer::run`].
    ///
    /// # Errors
    /// Fewer workers than ranks, ranks that were started with different configurations or
    /// states, or a failed exchange.
    pub fn distribute(mut self, comm: Arc<dyn Comm>) -> Result<Self> {
        let (k, r, n) = (comm.size(), comm.rank(), self.config.algorithm.workers());
        if k == 0 || r >= k {
            return Err(Error::Distributed(format!("rank {r} of {k} ranks")));
        }
        if n < k {
            return Err(Error::Distributed(format!(
                "{n} workers cannot be spread over {k} ranks: give every rank at least one worker"
            )));
        }
        self.flush()?;
        let config = serde_json::to_vec(&self.config)
            .map_err(|e| Error::Distributed(format!("cannot encode the config: {e}")))?;
        let fp = fingerprint(
            config
                .into_iter()
                .chain(self.iteration.to_le_bytes())
                .chain(self.theta.iter().flat_map(|x| x.to_bits().to_le_bytes())),
        );
        self.comm = comm;
        self.xbuf.clear();
        self.xbuf.extend_from_slice(&fp.to_le_bytes());
        self.exchange("start")?;
        for (q, part) in parts(&self.xout, &self.xlens)?.into_iter().enumerate() {
            if part != fp.to_le_bytes() {
                return Err(Error::Distributed(format!(
                    "rank {q} started from a different config, checkpoint or θ than rank {r}"
                )));
            }
        }
        self.local = block(n, k, r);
        let local = self.local.clone();
        self.workers.retain(|w| local.contains(&w.id));
        self.eval_slots.clear();
        Ok(self)
    }

    /// This process's rank and the number of ranks (`(0, 1)` unless distributed).
    pub fn rank(&self) -> (usize, usize) {
        (self.comm.rank(), self.comm.size())
    }

    /// All-gathers `xbuf` from every rank into `xout` / `xlens`, counting the traffic.
    fn exchange(&mut self, what: &'static str) -> Result<()> {
        let t0 = Instant::now();
        self.comm
            .all_gather(what, &self.xbuf, &mut self.xout, &mut self.xlens)?;
        crate::dist::check_parts(what, self.comm.size(), self.xout.len(), &self.xlens)?;
        self.comm_bytes += (self.xbuf.len() + self.xout.len()) as u64;
        self.comm_time_s += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// The critic's bias from `evaluate_episodes`' per-episode sums (`Σ V_w − V^π`, `Σ V^π`,
    /// counted states) of this rank: gathered over the ranks in seed order (one exchange), then
    /// the state-weighted means. `None` without a critic or counted state.
    fn value_bias(&mut self, sums: Vec<f64>) -> Result<Option<ValueBias>> {
        if self.critic.is_none() {
            return Ok(None);
        }
        let all = self.config.eval_episodes;
        let sums = self.gather_returns(sums, 3 * all)?;
        let (mut diff, mut vpi, mut total) = (0.0, 0.0, 0.0);
        for e in sums.chunks_exact(3) {
            diff += e[0];
            vpi += e[1];
            total += e[2];
        }
        if total <= 0.0 {
            return Ok(None);
        }
        let bias = ValueBias {
            mean_diff: diff / total,
            mean_value_pi: vpi / total,
        };
        check_finite("critic bias", &[bias.mean_diff, bias.mean_value_pi])?;
        Ok(Some(bias))
    }

    fn gather_returns(&mut self, local: Vec<f64>, all: usize) -> Result<Vec<f64>> {
        if self.comm.size() == 1 {
            return Ok(local);
        }
        Enc::new(&mut self.xbuf).f64s(&local);
        self.exchange("evaluation")?;
        let mut rets = Vec::with_capacity(all);
        for (q, part) in parts(&self.xout, &self.xlens)?.into_iter().enumerate() {
            let mut d = Dec::new(part, "evaluation", q);
            d.f64s_into(&mut rets)?;
            d.finish()?;
        }
        check_len("evaluation returns", all, rets.len())?;
        Ok(rets)
    }

    fn gather_worker_states(&mut self) -> Result<Vec<WorkerState>> {
        let local: Vec<WorkerState> = self.workers.iter().map(|w| w.state()).collect();
        if self.comm.size() == 1 {
            return Ok(local);
        }
        self.xbuf = serde_json::to_vec(&local)
            .map_err(|e| Error::Distributed(format!("cannot encode worker states: {e}")))?;
        self.exchange("checkpoint")?;
        let mut all = Vec::with_capacity(self.summaries.len());
        for (q, part) in parts(&self.xout, &self.xlens)?.into_iter().enumerate() {
            let states: Vec<WorkerState> = serde_json::from_slice(part).map_err(|e| {
                Error::Distributed(format!("malformed worker states from rank {q}: {e}"))
            })?;
            check_len(
                "worker states of a rank",
                block(self.summaries.len(), self.comm.size(), q).len(),
                states.len(),
            )?;
            all.extend(states);
        }
        Ok(all)
    }

    /// Records this rank's workers' statistics and, when distributed, exchanges every rank's
    /// segments, statistics and critic data, so that the rest of the iteration sees all
    /// workers' results in worker order, as one process would.
    fn gather(&mut self, critic_loss: Option<f64>) -> Result<()> {
        for w in &mut self.workers {
            let s = &mut self.summaries[w.id];
            s.stat.count = w.stat.count;
            s.stat.mean.copy_from_slice(&w.stat.mean);
            s.stat.m2.copy_from_slice(&w.stat.m2);
            w.stat.clear();
            s.steps = w.steps() as u64;
            s.completed = w.completed.len() as u64;
            s.ret_sum = w.completed.iter().sum::<f64>();
        }
        let (k, me) = (self.comm.size(), self.comm.rank());
        if k == 1 {
            return Ok(());
        }
        // The replicas' fingerprint: θ, the statistics behind the normalizer, the critic loss.
        let fp = fingerprint(
            self.theta
                .iter()
                .chain(&self.obs_stat.mean)
                .chain(&self.obs_stat.m2)
                .chain(critic_loss.as_ref())
                .flat_map(|x| x.to_bits().to_le_bytes()),
        );
        let mut xbuf = std::mem::take(&mut self.xbuf);
        let mut e = Enc::new(&mut xbuf);
        e.u64(self.iteration);
        e.u64(fp);
        for s in &self.summaries[self.local.clone()] {
            e.u64(s.steps);
            e.u64(s.completed);
            e.f64(s.ret_sum);
            e.u64(s.stat.count);
            e.f64s(&s.stat.mean);
            e.f64s(&s.stat.m2);
        }
        e.usizes(&self.seg_index);
        e.f64s(&self.seg_sign);
        e.f64s(&self.seg_weight);
        e.f64s(&self.fit_obs);
        e.f64s(&self.fit_targets);
        self.xbuf = xbuf;
        self.exchange("rollouts")?;
        let (out, lens) = (
            std::mem::take(&mut self.xout),
            std::mem::take(&mut self.xlens),
        );
        self.seg_index.clear();
        self.seg_sign.clear();
        self.seg_weight.clear();
        self.fit_obs.clear();
        self.fit_targets.clear();
        let n = self.summaries.len();
        for (q, part) in parts(&out, &lens)?.into_iter().enumerate() {
            let mut d = Dec::new(part, "rollouts", q);
            let it = d.u64()?;
            if it != self.iteration {
                return Err(Error::Distributed(format!(
                    "rank {q} sent iteration {it} while rank {me} is at {}",
                    self.iteration
                )));
            }
            if d.u64()? != fp {
                return Err(Error::Distributed(format!(
                    "rank {q} disagrees with rank {me} at iteration {it}: their θ, observation \
                     statistics or critic differ (ranks must run the same binary on CPUs that \
                     compute alike)"
                )));
            }
            for s in &mut self.summaries[block(n, k, q)] {
                s.steps = d.u64()?;
                s.completed = d.u64()?;
                s.ret_sum = d.f64()?;
                s.stat.count = d.u64()?;
                d.f64s_exact(&mut s.stat.mean)?;
                d.f64s_exact(&mut s.stat.m2)?;
            }
            d.usizes_into(&mut self.seg_index)?;
            d.f64s_into(&mut self.seg_sign)?;
            d.f64s_into(&mut self.seg_weight)?;
            d.f64s_into(&mut self.fit_obs)?;
            d.f64s_into(&mut self.fit_targets)?;
            d.finish()?;
        }
        self.xout = out;
        self.xlens = lens;
        Ok(())
    }

    /// One iteration of the configured algorithm (see the module docs for the data flow).
    ///
    /// # Errors
    /// Task, policy or critic failures, and non-finite numbers anywhere.
    pub fn iterate(&mut self) -> Result<IterReport> {
        let t0 = Instant::now();
        self.comm_bytes = 0;
        self.comm_time_s = 0.0;
        // The settings, shared rather than copied (the critic's layer list would allocate).
        let algorithm = Arc::clone(&self.algorithm);
        // No allocation after the first iteration: `theta_before` keeps θ's length.
        self.theta_before.clear();
        self.theta_before.extend_from_slice(&self.theta);
        let (grad_norm, critic_loss) = match &*algorithm {
            Algorithm::Zoac(z) => self.iterate_zoac(z)?,
            Algorithm::Es(e) => (self.iterate_es(e)?, None),
            Algorithm::Ars(a) => (self.iterate_ars(a)?, None),
        };
        check_finite("parameters", &self.theta)?;
        let theta_norm = self.theta.iter().map(|x| x * x).sum::<f64>().sqrt();
        let step_norm = self
            .theta
            .iter()
            .zip(&self.theta_before)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        // Observation statistics: merged in worker order, frozen for the next iteration.
        let mut iter_steps = 0u64;
        let mut completed = 0usize;
        let mut ret_sum = 0.0;
        for s in &self.summaries {
            self.obs_stat.merge(&s.stat)?;
            iter_steps += s.steps;
            completed += s.completed as usize;
            ret_sum += s.ret_sum;
        }
        // In place (no allocation); `enabled` and `clip` are the config's since the trainer
        // was built or resumed.
        self.normalizer
            .set_from_stat_floored(&self.obs_stat, self.config.obs_norm.min_std);
        // Counters far beyond any run (a hand-edited checkpoint) stop the run, not wrap around.
        self.env_steps = self
            .env_steps
            .checked_add(iter_steps)
            .ok_or_else(|| Error::invalid("env_steps", self.env_steps, "would overflow"))?;
        self.iteration = self
            .iteration
            .checked_add(1)
            .ok_or_else(|| Error::invalid("iteration", self.iteration, "would overflow"))?;
        let mut bias = None;
        let eval_return = if self.config.eval_every > 0
            && self.iteration.is_multiple_of(self.config.eval_every as u64)
        {
            // The critic's bias needs the critic fitted on this iteration's data: the pending
            // fit runs now instead of beside the next rollouts (the same result either way).
            let gamma = match &self.config.algorithm {
                Algorithm::Zoac(z) if self.critic.is_some() => Some((z.gamma, zoac_rewards(z))),
                _ => None,
            };
            if gamma.is_some() {
                self.flush()?;
            }
            let (rets, sums) = self.evaluate_episodes(gamma)?;
            if gamma.is_some() {
                bias = self.value_bias(sums)?;
            }
            let mean = rets.iter().sum::<f64>() / rets.len().max(1) as f64;
            self.admit_past_budget(self.best_budget);
            let at = BestAt {
                iteration: self.iteration,
                env_steps: self.env_steps,
            };
            if self.best_budget.is_none_or(|s| self.env_steps <= s) {
                if self.best_eval.is_none_or(|b| mean > b) {
                    self.best_eval = Some(mean);
                    self.best_theta = Some(self.theta.clone());
                    self.best_normalizer = Some(self.normalizer.clone());
                    self.best_at = Some(at);
                }
            } else {
                // Past the budget: kept only if a larger budget could make it the best.
                let top = self
                    .past_budget
                    .last()
                    .map(|c| c.eval_return)
                    .into_iter()
                    .chain(self.best_eval)
                    .fold(f64::NEG_INFINITY, f64::max);
                if mean > top {
                    self.past_budget.push(PastBudgetEval {
                        eval_return: mean,
                        theta: self.theta.clone(),
                        normalizer: self.normalizer.clone(),
                        at,
                    });
                }
            }
            Some(mean)
        } else {
            None
        };
        Ok(IterReport {
            iteration: self.iteration,
            env_steps: self.env_steps,
            iter_steps,
            train_return: (completed > 0).then(|| ret_sum / completed as f64),
            eval_return,
            value_bias: bias.map(|b| b.mean_diff),
            value_pi: bias.map(|b| b.mean_value_pi),
            critic_loss,
            grad_norm,
            theta_norm,
            step_norm,
            wall_time_s: self.wall_time_s(),
            iter_time_s: t0.elapsed().as_secs_f64(),
            comm_bytes: self.comm_bytes,
            comm_time_s: self.comm_time_s,
        })
    }

    /// All workers' rollouts, `per_worker(id)` segments each, on the current rayon pool.
    ///
    /// On several threads the rollouts run one segment at a time, round robin: a worker waits
    /// in a queue, a thread takes the first, runs its next segment and puts it back at the
    /// end. So every worker's rollout advances at about the same pace, and a thread that joins
    /// late (the one fitting the critic beside the rollouts) shares what is left of all of
    /// them instead of taking whole workers: with 4 Hopper workers and a fit about a worker's
    /// rollout long, taking whole workers left one thread with three of them while the other
    /// fitted and ran one. A worker carries its own streams and episode from segment to
    /// segment, so which thread runs which segment does not change the result.
    fn rollouts(
        workers: &mut [Worker<F::Env, P>],
        ctx: &RolloutCtx<'_>,
        per_worker: &(dyn Fn(usize) -> usize + Sync),
    ) -> Result<()> {
        for w in workers.iter_mut() {
            w.begin(ctx, per_worker(w.id))?;
        }
        let lanes = rayon::current_num_threads().min(workers.len());
        if lanes <= 1 {
            return workers
                .iter_mut()
                .try_for_each(|w| w.advance(ctx, usize::MAX).map(|_| ()));
        }
        let queue = std::sync::Mutex::new(RoundRobin::new(workers));
        let take = || locked(&queue).pop_front();
        // The error reported is the lowest failing worker's, as on one thread (workers in
        // order, stopping at the first failure), whatever the schedule: once worker k fails,
        // the workers above k are dropped from the queue and those below it run on, since one
        // of them may fail too. A worker's failure depends only on its own streams and episode.
        let lowest_failed = AtomicUsize::new(usize::MAX);
        let first_error = std::sync::Mutex::new(None::<(usize, Error)>);
        (0..lanes).into_par_iter().for_each(|_| {
            while let Some(w) = take() {
                if w.id > lowest_failed.load(Ordering::Relaxed) {
                    continue;
                }
                match w.advance(ctx, 1) {
                    Ok(true) => {}
                    Ok(false) => locked(&queue).push_back(w),
                    Err(e) => {
                        lowest_failed.fetch_min(w.id, Ordering::Relaxed);
                        let mut first = locked(&first_error);
                        if first.as_ref().is_none_or(|(id, _)| w.id < *id) {
                            *first = Some((w.id, e));
                        }
                    }
                }
            }
        });
        match first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
            Some((_, e)) => Err(e),
            None => Ok(()),
        }
    }

    fn iterate_zoac(&mut self, z: &crate::config::ZoacConfig) -> Result<(f64, Option<f64>)> {
        // Validated: `delayed_actor_step` implies `advantages_after_fit`.
        let delayed = z.delayed_actor_step;
        if delayed {
            self.check_one_process("delayed_actor_step")?;
        }
        // 1. Rollouts with timestep-wise perturbation.
        let store_obs = z.use_critic;
        let theta = std::mem::take(&mut self.theta);
        // Moved out for the rollouts (no copy per iteration), moved back right after them.
        let normalizer = self.take_normalizer();
        let ctx = RolloutCtx {
            seed: self.config.seed,
            iteration: self.iteration,
            theta: &theta,
            sigma: z.sigma,
            noise: &self.noise,
            normalizer: &normalizer,
            segment_len: Some(z.rollout_len),
            antithetic: z.antithetic,
            rewards: zoac_rewards(z),
            action_noise: z.action_noise,
            store_obs,
            restart: z.restart_episodes,
            max_episode_steps: self.max_episode_steps,
        };
        let segments = z.segments;
        // The critic fit on the previous iteration's data (deferred so a checkpoint can hold
        // it, see `pending_fit`) and this iteration's rollouts do not depend on each other, so
        // on a pool of several threads they run side by side (`rayon::join`): this thread fits
        // on its own, the others run the workers' segments round robin, and this one joins
        // them when the fit is done (`rollouts`).
        // Measured against fitting first (data-parallel over the pool) and then rolling out,
        // on 2 threads: HalfCheetah linear and Hopper neural ran 10-30 % faster, Hopper with
        // minibatches of 20 30 % faster, Hopper with minibatches of 320 3-6 % slower
        // (docs/performance.md). Neither result depends on the schedule. A failed fit does
        // not stop the rollouts beside it; its error is reported after theirs.
        let pending = self.pending_fit.take();
        let overlap = rayon::current_num_threads() > 1 && pending.is_some();
        let (critic, fit_obs, fit_targets) = (&mut self.critic, &self.fit_obs, &self.fit_targets);
        let seed = self.config.seed;
        let mut fit = move || match (pending, critic.as_mut()) {
            (Some(it), Some(c)) => {
                let mut rng = rng_for(seed, Stream::Critic, it, 0, 0);
                let report = if overlap {
                    c.fit_on_this_thread(fit_obs, fit_targets, &mut rng)
                } else {
                    c.fit(fit_obs, fit_targets, &mut rng)
                };
                report.and_then(finite_loss).map(Some)
            }
            _ => Ok(None),
        };
        let workers = &mut self.workers;
        let (fit, res) = if overlap {
            rayon::join(fit, || Self::rollouts(workers, &ctx, &|_| segments))
        } else {
            let fit = fit();
            let res = match fit {
                Ok(_) => Self::rollouts(workers, &ctx, &|_| segments),
                Err(_) => Ok(()),
            };
            (fit, res)
        };
        self.theta = theta;
        self.normalizer = normalizer;
        res?;
        let fitted_here = fit?;
        let critic_loss = fitted_here.or(self.flushed_loss.take());
        // `delayed_actor_step`: a fit on the previous iteration's data ran now, so that
        // iteration's step can be computed (when the fit ran at `flush`, it was computed there),
        // and it is applied.
        let mut grad_norm = 0.0;
        if delayed {
            if fitted_here.is_some() {
                self.delayed_step()?;
            }
            if let Some(norm) = self.pending_step_norm.take() {
                if let Some(opt) = self.actor_opt.as_mut() {
                    opt.step(&mut self.theta, &self.step_dir)?;
                }
                grad_norm = norm;
            }
        }

        // 2–3. Critic values (before the update), segment advantages (Eq. 15), targets (Eq. 13).
        let od = self.normalizer.dim();
        let gl_adv = z.advantage_decay();
        let gl_target = z.gamma * z.lambda;
        self.seg_index.clear();
        self.seg_sign.clear();
        self.seg_weight.clear();
        self.fit_obs.clear();
        self.fit_targets.clear();
        if let Some(critic) = self.critic.as_mut() {
            self.value_obs.clear();
            for w in &self.workers {
                self.value_obs
                    .extend_from_slice(&w.obs[..w.value_rows() * od]);
            }
            self.value_out.clear();
            self.value_out.resize(self.value_obs.len() / od.max(1), 0.0);
            critic.values(&self.value_obs, &mut self.value_out)?;
            // A user's critic may return anything: named here, not as an advantage later.
            check_finite("critic values", &self.value_out)?;
        }
        let mut first_row = 0usize;
        let has_critic = self.critic.is_some();
        for w in &mut self.workers {
            let steps = w.steps();
            let rows = w.value_rows();
            let values = if has_critic {
                first_row += rows;
                Some(Self::rows_of_values(
                    &self.value_out,
                    first_row - rows,
                    rows,
                )?)
            } else {
                None
            };
            Self::td_of_worker(w, values, rows, z.gamma)?;
            for s in &w.segments {
                self.seg_index.push(s.noise_index);
                self.seg_sign.push(s.sign);
                self.seg_weight
                    .push(segment_advantage(&w.deltas[s.start..s.end], gl_adv));
            }
            if self.critic.is_some() {
                Self::targets_of_worker(w, gl_target)?;
                self.fit_obs.extend_from_slice(&w.obs[..steps * od]);
                self.fit_targets.extend_from_slice(&w.targets);
            }
        }
        self.gather(critic_loss)?;
        check_finite("segment advantage", &self.seg_weight)?;

        // 4. Critic fit (first order) on this data: it runs during the next iteration's
        //    rollouts (or at `flush`), with the stream of this iteration. With
        //    `advantages_after_fit` it runs now, and the actor's advantages are computed again
        //    with the fitted critic.
        if self.critic.is_some() {
            self.pending_fit = Some(self.iteration);
            if delayed {
                // Kept for the step, computed after the fit on them (next iteration or `flush`).
                for w in &mut self.workers {
                    w.swap_previous();
                }
                return Ok((grad_norm, critic_loss));
            }
            if z.advantages_after_fit {
                self.advantages_after_fit(z)?;
            }
        }

        // 5. Actor step along Eq. 16 (zeroth order).
        let grad_norm = self.actor_direction(z)?;
        if let Some(opt) = self.actor_opt.as_mut() {
            opt.step(&mut self.theta, &self.step_dir)?;
        }
        Ok((grad_norm, critic_loss))
    }

    /// `values[first..first + rows]`, or an error if the critic returned fewer values.
    fn rows_of_values(values: &[f64], first: usize, rows: usize) -> Result<&[f64]> {
        values
            .get(first..first + rows)
            .ok_or_else(|| Error::invalid("critic values", values.len(), "fewer values than rows"))
    }

    /// Worker `w`'s values (its `rows` critic values, or `None` for `V ≡ 0`), next-state
    /// values and TD residuals of this iteration.
    fn td_of_worker(
        w: &mut Worker<F::Env, P>,
        values: Option<&[f64]>,
        rows: usize,
        gamma: f64,
    ) -> Result<()> {
        let steps = w.steps();
        w.values.clear();
        match values {
            Some(v) => w.values.extend_from_slice(v),
            None => w.values.resize(rows, 0.0),
        }
        check_len("critic values of a worker", rows, w.values.len())?;
        w.next_values.clear();
        w.next_values.resize(steps, 0.0);
        let mut boot = 0usize;
        // With V ≡ 0 every next-state value is 0 (and no bootstrap rows were stored).
        for t in (0..steps).filter(|_| values.is_some()) {
            w.next_values[t] = if w.terminated[t] {
                0.0
            } else if w.ends[t] {
                boot += 1;
                w.values[steps + boot - 1]
            } else if t + 1 == steps {
                w.values[rows - 1]
            } else {
                w.values[t + 1]
            };
        }
        w.deltas.clear();
        w.deltas.resize(steps, 0.0);
        td_residuals(
            &w.rewards,
            &w.values[..steps],
            &w.next_values,
            gamma,
            &mut w.deltas,
        )
    }

    /// Worker `w`'s value targets (Eq. 13) into `w.targets`, from its values and TD residuals
    /// ([`td_of_worker`](Self::td_of_worker)) with decay `γλ` = `gl_target`.
    fn targets_of_worker(w: &mut Worker<F::Env, P>, gl_target: f64) -> Result<()> {
        let steps = w.steps();
        w.targets.clear();
        w.targets.resize(steps, 0.0);
        value_targets(
            &w.deltas,
            &w.values[..steps],
            &w.ends,
            gl_target,
            &mut w.targets,
        )
    }

    /// `delayed_actor_step`, right after the critic's fit on the previous iteration's data
    /// (the workers' kept step data, `seg_index`, `seg_sign` and `value_obs`): values their rows
    /// again, computes their segment advantages and the actor's step into `step_dir`, applied
    /// by the next iteration after its rollouts. A no-op without `delayed_actor_step`.
    fn delayed_step(&mut self) -> Result<()> {
        let algorithm = Arc::clone(&self.algorithm);
        let Algorithm::Zoac(z) = algorithm.as_ref() else {
            return Ok(());
        };
        if !z.delayed_actor_step {
            return Ok(());
        }
        self.revalue_advantages(z, true)?;
        self.pending_step_norm = Some(self.actor_direction(z)?);
        Ok(())
    }

    /// Refuses `setting` on several processes: each rank values only its own workers' rows.
    fn check_one_process(&self, setting: &'static str) -> Result<()> {
        if self.comm.size() > 1 {
            return Err(Error::invalid(
                setting,
                "true",
                "runs in one process only (each rank values only its own workers' rows)",
            ));
        }
        Ok(())
    }

    /// `recompute_targets`: the critic's fit epoch by epoch, with the value targets (Eq. 13)
    /// recomputed before each epoch after the first from the critic as it is then. Reports the
    /// last epoch's loss and the steps of all.
    fn fit_recomputing_targets(
        &mut self,
        z: &crate::config::ZoacConfig,
        rng: &mut ZRng,
    ) -> Result<crate::critic::FitReport> {
        let epochs = self.critic.as_ref().and_then(|c| c.epochs());
        let Some(epochs) = epochs.filter(|&e| e > 0) else {
            return Err(Error::invalid(
                "critic epochs",
                format!("{epochs:?}"),
                "recompute_targets needs a critic of at least one epoch",
            ));
        };
        let mut report = crate::critic::FitReport::default();
        let mut steps = 0usize;
        for epoch in 0..epochs {
            if epoch > 0 {
                self.recompute_targets(z)?;
            }
            let Some(critic) = self.critic.as_mut() else {
                break;
            };
            report = critic.fit_epoch(&self.fit_obs, &self.fit_targets, rng, epoch)?;
            steps += report.steps;
        }
        Ok(crate::critic::FitReport {
            loss: report.loss,
            steps,
        })
    }

    /// Values `value_obs` (this iteration's rows) with the critic as it is now and writes
    /// their value targets (Eq. 13) into `fit_targets`, in the order of `fit_obs`.
    fn recompute_targets(&mut self, z: &crate::config::ZoacConfig) -> Result<()> {
        let gl_target = z.gamma * z.lambda;
        let mut targets = std::mem::take(&mut self.fit_targets);
        let res = self.revalue_workers(z.gamma, false, &mut targets, |w, out| {
            Self::targets_of_worker(w, gl_target)?;
            out.extend_from_slice(&w.targets);
            Ok(())
        });
        self.fit_targets = targets;
        res?;
        check_len(
            "critic targets",
            self.fit_obs.len(),
            self.fit_targets.len() * self.normalizer.dim(),
        )?;
        check_finite("critic target", &self.fit_targets)
    }

    /// Values `value_obs` with the critic as it is now, gives every worker its values and TD
    /// residuals again ([`td_of_worker`](Self::td_of_worker)) and calls `each` on it, which
    /// appends what it derives from them to `out` (cleared first): of this iteration's data,
    /// or with `previous` of the data each worker keeps aside ([`Worker::swap_previous`]). A
    /// no-op without a critic.
    fn revalue_workers(
        &mut self,
        gamma: f64,
        previous: bool,
        out: &mut Vec<f64>,
        mut each: impl FnMut(&mut Worker<F::Env, P>, &mut Vec<f64>) -> Result<()>,
    ) -> Result<()> {
        let Some(critic) = self.critic.as_mut() else {
            return Ok(());
        };
        critic.values(&self.value_obs, &mut self.value_out)?;
        check_finite("critic values", &self.value_out)?;
        out.clear();
        let mut first_row = 0usize;
        for w in &mut self.workers {
            // The kept data are shown in place of the current ones, and put back after.
            if previous {
                w.swap_previous();
            }
            let rows = w.value_rows();
            let res = Self::rows_of_values(&self.value_out, first_row, rows)
                .and_then(|values| Self::td_of_worker(w, Some(values), rows, gamma))
                .and_then(|()| each(w, out));
            if previous {
                w.swap_previous();
            }
            res?;
            first_row += rows;
        }
        check_len(
            "value rows",
            self.value_obs.len(),
            first_row * self.normalizer.dim(),
        )
    }

    /// `advantages_after_fit`: fits the critic on this iteration's data now, values the same
    /// rows again with it and recomputes every segment's advantage (in the same order).
    fn advantages_after_fit(&mut self, z: &crate::config::ZoacConfig) -> Result<()> {
        self.check_one_process("advantages_after_fit")?;
        self.flush()?;
        self.revalue_advantages(z, false)
    }

    /// Values `value_obs` again with the critic as it is now and recomputes every segment's
    /// advantage into `seg_weight`, in the order of `seg_index`: of this iteration's data, or
    /// with `previous` of the data each worker keeps aside ([`Worker::swap_previous`]).
    fn revalue_advantages(&mut self, z: &crate::config::ZoacConfig, previous: bool) -> Result<()> {
        let gl_adv = z.advantage_decay();
        let mut weights = std::mem::take(&mut self.seg_weight);
        let res = self.revalue_workers(z.gamma, previous, &mut weights, |w, out| {
            for s in &w.segments {
                out.push(segment_advantage(&w.deltas[s.start..s.end], gl_adv));
            }
            Ok(())
        });
        self.seg_weight = weights;
        res?;
        check_len(
            "segment advantages",
            self.seg_index.len(),
            self.seg_weight.len(),
        )?;
        check_finite("segment advantage", &self.seg_weight)
    }

    /// The actor's step along Eq. 16 (zeroth order) into `step_dir`, from `seg_weight`
    /// shaped as the config says. Returns the gradient's norm.
    fn actor_direction(&mut self, z: &crate::config::ZoacConfig) -> Result<f64> {
        let count = self.shape_weights(z.shaping, z.top_b.map(|b| (b, z.top_b_by)))?;
        let scale = 1.0 / (count as f64 * z.sigma);
        let grad_norm = self.accumulate_gradient(scale)?;
        for (s, g) in self.step_dir.iter_mut().zip(&self.grad) {
            *s = -g; // Adam descends; Eq. 16 ascends.
        }
        Ok(grad_norm)
    }

    /// Shapes `seg_weight` in place; zeroes all but the top b (by weight or by |weight|).
    /// Returns the divisor.
    fn shape_weights(&mut self, shaping: Shaping, top_b: Option<(usize, SiftBy)>) -> Result<usize> {
        match shaping {
            Shaping::ZScore => z_normalize(&mut self.seg_weight),
            Shaping::CenteredRank => {
                self.ranks.clear();
                self.ranks.resize(self.seg_weight.len(), 0.0);
                centered_ranks(&self.seg_weight, &mut self.order, &mut self.ranks)?;
                self.seg_weight.copy_from_slice(&self.ranks);
            }
            Shaping::None => {}
        }
        Ok(match top_b {
            Some((b, by)) => sift_top_b(&mut self.seg_weight, b, by, &mut self.order),
            None => self.seg_weight.len(),
        })
    }

    /// `grad = scale · Σ_j weight_j · sign_j · ε_j` (Eq. 16). Returns its norm.
    fn accumulate_gradient(&mut self, scale: f64) -> Result<f64> {
        self.noise.weighted_sum(
            &self.seg_index,
            &self.seg_sign,
            &self.seg_weight,
            scale,
            &mut self.grad,
        )?;
        check_finite("actor gradient", &self.grad)?;
        Ok(self.grad.iter().map(|x| x * x).sum::<f64>().sqrt())
    }

    /// Directions of worker `w` in ES/ARS: `k` with `k % n == w`.
    fn directions_of(directions: usize, workers: usize, w: usize) -> usize {
        (directions + workers - 1 - w) / workers
    }

    fn episodic_rollouts(
        &mut self,
        sigma: f64,
        reward_shift: f64,
        directions: usize,
    ) -> Result<()> {
        let theta = std::mem::take(&mut self.theta);
        // Moved out for the rollouts (no copy per iteration), moved back right after them.
        let normalizer = self.take_normalizer();
        let ctx = RolloutCtx {
            seed: self.config.seed,
            iteration: self.iteration,
            theta: &theta,
            sigma,
            noise: &self.noise,
            normalizer: &normalizer,
            segment_len: None,
            antithetic: true,
            rewards: RewardMap::shift(reward_shift),
            action_noise: 0.0,
            store_obs: false,
            restart: false,
            max_episode_steps: self.max_episode_steps,
        };
        let n = self.config.algorithm.workers();
        let res = Self::rollouts(&mut self.workers, &ctx, &|w| {
            2 * Self::directions_of(directions, n, w)
        });
        self.theta = theta;
        self.normalizer = normalizer;
        res?;
        self.seg_index.clear();
        self.seg_sign.clear();
        self.seg_weight.clear();
        for w in &self.workers {
            for s in &w.segments {
                self.seg_index.push(s.noise_index);
                self.seg_sign.push(s.sign);
                // With γλ = 1 and V ≡ 0 this is the ZOAC segment advantage, summed the same way.
                self.seg_weight
                    .push(segment_advantage(&w.rewards[s.start..s.end], 1.0));
            }
        }
        self.gather(None)
    }

    fn iterate_es(&mut self, e: &crate::config::EsConfig) -> Result<f64> {
        self.episodic_rollouts(e.sigma, e.reward_shift, e.directions)?;
        let count = self.shape_weights(e.shaping, None)?;
        let grad_norm = self.accumulate_gradient(1.0 / (count as f64 * e.sigma))?;
        for ((s, g), th) in self.step_dir.iter_mut().zip(&self.grad).zip(&self.theta) {
            *s = -g + e.l2 * th;
        }
        if let Some(opt) = self.actor_opt.as_mut() {
            opt.step(&mut self.theta, &self.step_dir)?;
        }
        Ok(grad_norm)
    }

    fn iterate_ars(&mut self, a: &crate::config::ArsConfig) -> Result<f64> {
        self.episodic_rollouts(a.sigma, a.reward_shift, a.directions)?;
        // Segments come in (+, −) pairs per direction. Keep the top b by max(r+, r−).
        let pairs = self.seg_weight.len() / 2;
        self.order.clear();
        self.order.extend(0..pairs);
        let w = &self.seg_weight;
        self.order.sort_by(|&i, &j| {
            let (mi, mj) = (w[2 * i].max(w[2 * i + 1]), w[2 * j].max(w[2 * j + 1]));
            mj.total_cmp(&mi).then(i.cmp(&j))
        });
        let b = a.top_b.min(pairs);
        let (mut sum, mut sq) = (0.0, 0.0);
        for &p in &self.order[..b] {
            for r in [self.seg_weight[2 * p], self.seg_weight[2 * p + 1]] {
                sum += r;
                sq += r * r;
            }
        }
        let m = (2 * b) as f64;
        let var = (sq / m - (sum / m) * (sum / m)).max(0.0);
        let sd = if var.sqrt() > 1e-12 { var.sqrt() } else { 1.0 };
        for &p in &self.order[b..] {
            self.seg_weight[2 * p] = 0.0;
            self.seg_weight[2 * p + 1] = 0.0;
        }
        let grad_norm = self.accumulate_gradient(a.step_size / (b as f64 * sd))?;
        for (th, g) in self.theta.iter_mut().zip(&self.grad) {
            *th += g;
        }
        Ok(grad_norm)
    }

    /// Iterates until a limit is reached, reporting to `observers` after each iteration and
    /// writing checkpoints as `limits` asks (always one at the end when a path is given).
    ///
    /// # Errors
    /// The first error of an iteration, an observer, or a checkpoint write. The last
    /// checkpoint written stays intact.
    pub fn run(
        &mut self,
        limits: &RunLimits,
        observers: &mut [&mut dyn Observer],
    ) -> Result<StopReason> {
        if let Some(t) = limits.target_return
            && t.is_nan()
        {
            return Err(Error::invalid("target_return", t, "must be a number"));
        }
        let start = Instant::now();
        // The step budget is the best's budget while this call runs (restored after it).
        let outer_budget = self.best_budget;
        if limits.max_env_steps.is_some() {
            self.best_budget = limits.max_env_steps;
            self.admit_past_budget(self.best_budget);
        }
        let reason = self.run_loop(limits, observers, start);
        self.best_budget = outer_budget;
        reason
    }

    /// [`Trainer::run`]'s loop, with the best's budget already set.
    fn run_loop(
        &mut self,
        limits: &RunLimits,
        observers: &mut [&mut dyn Observer],
        start: Instant,
    ) -> Result<StopReason> {
        let mut observer_stop = false;
        let reason = loop {
            if let Some(s) = limits.max_env_steps
                && self.env_steps >= s
            {
                break StopReason::StepBudget;
            }
            if let Some(i) = limits.max_iterations
                && self.iteration >= i
            {
                break StopReason::Iterations;
            }
            // The clock, the stop flag and observers are per process: ranks agree on them.
            let local = if limits.time_limit.is_some_and(|t| start.elapsed() >= t) {
                Some(StopReason::TimeLimit)
            } else if observer_stop
                || limits
                    .stop
                    .as_ref()
                    .is_some_and(|s| s.load(Ordering::SeqCst))
            {
                Some(StopReason::Requested)
            } else {
                None
            };
            if let Some(r) = self.agree_stop(local)? {
                break r;
            }
            let report = self.iterate()?;
            let mut stop = false;
            for o in observers.iter_mut() {
                stop |= o.observe(&report)? == Control::Stop;
            }
            if let Some(p) = &limits.checkpoint_path
                && limits.checkpoint_every > 0
                && self.iteration.is_multiple_of(limits.checkpoint_every)
            {
                self.save_checkpoint(p)?;
            }
            if let (Some(t), Some(r)) = (limits.target_return, report.eval_return)
                && r >= t
            {
                break StopReason::Target;
            }
            if stop && self.comm.size() == 1 {
                break StopReason::Requested;
            }
            observer_stop |= stop;
        };
        self.flush()?;
        if let Some(p) = &limits.checkpoint_path {
            self.save_checkpoint(p)?;
        }
        Ok(reason)
    }

    /// Whether to stop before the next iteration: this rank's wish, or any rank's when
    /// distributed (a Ctrl-C, a clock or an observer on one rank stops all at the same point).
    fn agree_stop(&mut self, local: Option<StopReason>) -> Result<Option<StopReason>> {
        if self.comm.size() == 1 {
            return Ok(local);
        }
        self.xbuf.clear();
        self.xbuf.push(match local {
            None => 0,
            Some(StopReason::TimeLimit) => 1,
            Some(_) => 2,
        });
        self.exchange("stop")?;
        Ok(match self.xout.iter().copied().max().unwrap_or(0) {
            0 => None,
            1 => Some(StopReason::TimeLimit),
            _ => Some(StopReason::Requested),
        })
    }

    /// [`Trainer::checkpoint`] (collective), written by rank 0 only.
    ///
    /// # Errors
    /// A failing critic fit, exchange or write.
    pub fn save_checkpoint(&mut self, path: &Path) -> Result<()> {
        let ckpt = self.checkpoint()?;
        if self.comm.rank() == 0 {
            ckpt.save(path)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::RoundRobin;

    /// First in, first out, on the stack ring (up to `RING` workers, wrapping around) and on
    /// the heap queue beyond it.
    #[test]
    fn round_robin_is_first_in_first_out() {
        for n in [1usize, 5, super::RING, super::RING + 3] {
            let mut workers: Vec<usize> = (0..n).collect();
            let mut q = RoundRobin::new(&mut workers);
            let mut order = Vec::new();
            // Three rounds: each worker taken and put back, then all drained.
            for _ in 0..3 * n {
                let w = q.pop_front().unwrap();
                order.push(*w);
                q.push_back(w);
            }
            while let Some(w) = q.pop_front() {
                order.push(*w);
            }
            let expected: Vec<usize> = (0..4 * n).map(|i| i % n).collect();
            assert_eq!(order, expected, "{n} workers");
        }
    }
}
