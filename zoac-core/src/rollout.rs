//! Workers and their rollouts: timestep-wise (ZOAC) and episode-wise (ES / ARS) perturbation
//! share this one code path.
//!
//! A worker owns its task instance, a copy of the policy that it perturbs, and buffers that are
//! cleared (not freed) every iteration, so a rollout allocates nothing after the first
//! iteration. Episodes run on across segment and iteration boundaries; a segment cut short by an
//! episode end counts with its true length, and the next segment starts the next episode.

use crate::env::{Env, EnvSnapshot};
use crate::error::{Error, Result, check_finite};
use crate::noise::NoiseTable;
use crate::normalizer::{ObsNormalizer, RunningStat};
use crate::policy::Policy;
use crate::seed::{Stream, ZRng, derive_seed, rng_for};
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// One perturbation's stretch of steps in a worker's buffer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start of `ε` in the noise table.
    pub noise_index: usize,
    /// `+1` or `−1` (antithetic partner).
    pub sign: f64,
    /// First step (index into the worker's step buffers).
    pub start: usize,
    /// One past the last step.
    pub end: usize,
}

/// How a task's reward becomes a training reward: `(r − shift) · scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RewardMap {
    pub shift: f64,
    pub scale: f64,
}

impl RewardMap {
    /// The shift alone (scale 1: `(r − shift) · 1` is `r − shift` exactly).
    pub fn shift(shift: f64) -> Self {
        RewardMap { shift, scale: 1.0 }
    }

    #[inline]
    pub fn apply(self, r: f64) -> f64 {
        (r - self.shift) * self.scale
    }
}

/// What one iteration's rollouts need to know, the same for every worker.
pub(crate) struct RolloutCtx<'a> {
    pub seed: u64,
    pub iteration: u64,
    pub theta: &'a [f64],
    pub sigma: f64,
    pub noise: &'a NoiseTable,
    pub normalizer: &'a ObsNormalizer,
    /// Steps per segment; `None`: until the episode ends (episode-wise perturbation).
    pub segment_len: Option<usize>,
    pub antithetic: bool,
    /// Training rewards are `rewards.apply(r)`; the episode return stays the task's.
    pub rewards: RewardMap,
    pub action_noise: f64,
    /// Keep normalized observations (and bootstrap observations) for the critic.
    pub store_obs: bool,
    /// Start a new episode at the start of this rollout even if one is running.
    pub restart: bool,
    /// The task's time limit: an episode-wise rollout (`segment_len` `None`) that outlasts it
    /// is an error, not an endless loop.
    pub max_episode_steps: Option<usize>,
}

/// The part of a worker that a checkpoint must keep to continue exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkerState {
    /// Episodes started so far (the next reset seed derives from it).
    pub episode_index: u64,
    /// Return of the running episode so far.
    pub episode_return: f64,
    /// Steps of the running episode so far.
    pub episode_len: u64,
    /// The running episode's current raw observation.
    pub raw_obs: Vec<f64>,
    /// No episode is running: the next rollout starts with a reset.
    pub needs_reset: bool,
    /// The task's state, when it can save it.
    pub env: Option<EnvSnapshot>,
    /// The policy's per-episode state.
    pub policy_state: Vec<f64>,
}

/// A rollout in progress: its random streams and how far it has come.
struct Cursor {
    rng: ZRng,
    act_rng: ZRng,
    act_noise: Option<Normal<f64>>,
    noise_index: usize,
    next: usize,
    total: usize,
}

impl Cursor {
    /// The start of worker `id`'s rollout of `total` segments in `iteration`.
    fn start(
        seed: u64,
        iteration: u64,
        id: usize,
        act_noise: Option<Normal<f64>>,
        total: usize,
    ) -> Self {
        let id = id as u64;
        Cursor {
            rng: rng_for(seed, Stream::Perturbation, iteration, id, 0),
            act_rng: rng_for(seed, Stream::ActionNoise, iteration, id, 0),
            act_noise,
            noise_index: 0,
            next: 0,
            total,
        }
    }
}

pub(crate) struct Worker<E, P> {
    pub id: usize,
    pub env: E,
    pub policy: P,
    theta_buf: Vec<f64>,
    raw: Vec<f64>,
    norm: Vec<f64>,
    action: Vec<f64>,
    needs_reset: bool,
    episode_index: u64,
    episode_return: f64,
    episode_len: u64,
    /// Raw-observation statistics gathered this iteration.
    pub stat: RunningStat,
    /// Normalized observations, one row per step, then the bootstrap rows.
    pub obs: Vec<f64>,
    /// Training rewards (shifted).
    pub rewards: Vec<f64>,
    /// The step ended its episode by termination.
    pub terminated: Vec<bool>,
    /// The step ended its episode (terminated or truncated).
    pub ends: Vec<bool>,
    /// Steps after which a truncation bootstraps; their rows follow the step rows in `obs`.
    pub boot_steps: Vec<usize>,
    /// Bootstrap rows gathered during the rollout, appended to `obs` at its end.
    boot_rows: Vec<f64>,
    /// The last step does not end an episode: one more bootstrap row (the next state) follows.
    pub tail_boot: bool,
    /// The perturbations of this iteration.
    pub segments: Vec<Segment>,
    /// Undiscounted, unshifted returns of the episodes completed this iteration.
    pub completed: Vec<f64>,
    /// Where this iteration's rollout stands, so it can run in parts (see [`Worker::advance`]).
    cursor: Cursor,
    /// Critic values per row of `obs` (filled by the engine).
    pub values: Vec<f64>,
    /// Scratch: next-state values, residuals, targets per step.
    pub next_values: Vec<f64>,
    pub deltas: Vec<f64>,
    pub targets: Vec<f64>,
    /// The previous iteration's step data (`delayed_actor_step`), swapped in and out with
    /// [`Worker::swap_previous`]: no copy, and the buffers keep their capacity.
    previous: StepData,
}

/// What a worker's segment advantages are computed from, besides the critic's values.
#[derive(Default)]
struct StepData {
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    ends: Vec<bool>,
    boot_steps: Vec<usize>,
    tail_boot: bool,
    segments: Vec<Segment>,
}

impl<E: Env, P: Policy> Worker<E, P> {
    pub fn new(id: usize, env: E, policy: P) -> Self {
        let (od, ad, d) = (env.obs_dim(), env.act_dim(), policy.num_params());
        Worker {
            id,
            env,
            policy,
            theta_buf: vec![0.0; d],
            raw: vec![0.0; od],
            norm: vec![0.0; od],
            action: vec![0.0; ad],
            needs_reset: true,
            episode_index: 0,
            episode_return: 0.0,
            episode_len: 0,
            stat: RunningStat::new(od),
            obs: Vec::new(),
            rewards: Vec::new(),
            terminated: Vec::new(),
            ends: Vec::new(),
            boot_steps: Vec::new(),
            boot_rows: Vec::new(),
            tail_boot: false,
            segments: Vec::new(),
            completed: Vec::new(),
            values: Vec::new(),
            next_values: Vec::new(),
            deltas: Vec::new(),
            targets: Vec::new(),
            cursor: Cursor::start(0, 0, id, None, 0),
            previous: StepData::default(),
        }
    }

    /// Swaps this iteration's rewards, episode ends, bootstrap layout and segments with the
    /// ones kept aside: called at an iteration's end it keeps them for the next iteration (whose
    /// rollout clears the swapped-in buffers), called again it shows them in place of the
    /// current ones, and a third call puts them back.
    pub fn swap_previous(&mut self) {
        let p = &mut self.previous;
        std::mem::swap(&mut self.rewards, &mut p.rewards);
        std::mem::swap(&mut self.terminated, &mut p.terminated);
        std::mem::swap(&mut self.ends, &mut p.ends);
        std::mem::swap(&mut self.boot_steps, &mut p.boot_steps);
        std::mem::swap(&mut self.tail_boot, &mut p.tail_boot);
        std::mem::swap(&mut self.segments, &mut p.segments);
    }

    /// Number of steps taken this iteration.
    pub fn steps(&self) -> usize {
        self.rewards.len()
    }

    /// Rows this iteration's critic values cover: every step's state, then the bootstrap
    /// states of episodes cut inside the iteration, then the tail's.
    pub fn value_rows(&self) -> usize {
        self.steps() + self.boot_steps.len() + usize::from(self.tail_boot)
    }

    fn reset_episode(&mut self, seed: u64) -> Result<()> {
        let s = derive_seed(
            seed,
            Stream::TrainReset,
            self.id as u64,
            self.episode_index,
            0,
        );
        self.episode_index += 1;
        // Zeroed first, so that a failing reset is reported at step 0 of its episode.
        self.episode_return = 0.0;
        self.episode_len = 0;
        self.env.reset(Some(s), &mut self.raw)?;
        check_finite("observation", &self.raw)?;
        self.stat.push(&self.raw);
        self.policy.reset();
        self.needs_reset = false;
        Ok(())
    }

    /// Starts a rollout of `segments` perturbations: clears the buffers and seeds the
    /// worker's streams from (seed, iteration, worker). [`Worker::advance`] runs it.
    pub fn begin(&mut self, ctx: &RolloutCtx<'_>, segments: usize) -> Result<()> {
        self.obs.clear();
        self.rewards.clear();
        self.terminated.clear();
        self.ends.clear();
        self.boot_steps.clear();
        self.segments.clear();
        self.completed.clear();
        self.boot_rows.clear();
        self.tail_boot = false;
        let act_noise = if ctx.action_noise > 0.0 {
            Some(Normal::new(0.0, ctx.action_noise).map_err(|_| {
                Error::invalid("action_noise", ctx.action_noise, "must be finite and >= 0")
            })?)
        } else {
            None
        };
        self.cursor = Cursor::start(ctx.seed, ctx.iteration, self.id, act_noise, segments);
        if ctx.restart {
            // The running episode (cut off at the end of the previous rollout, where it
            // bootstrapped) is dropped, not counted as completed.
            self.needs_reset = true;
        }
        Ok(())
    }

    /// Runs up to `max_segments` more perturbations of the rollout [`Worker::begin`] started;
    /// `true` when it is complete (its bootstrap rows then follow the step rows in `obs`).
    /// Running a rollout in parts, on any threads, gives what running it at once gives: the
    /// worker carries its streams and its episode from part to part.
    ///
    /// # Errors
    /// [`Error::Rollout`] naming the worker, iteration, episode and step, around what the
    /// task, the policy or a finiteness check reported.
    pub fn advance(&mut self, ctx: &RolloutCtx<'_>, max_segments: usize) -> Result<bool> {
        self.advance_segments(ctx, max_segments)
            .map_err(|e| Error::Rollout {
                worker: self.id,
                iteration: ctx.iteration,
                // The running episode: the counter moved on at its reset.
                episode: self.episode_index.saturating_sub(1),
                step: self.episode_len,
                source: Box::new(e),
            })
    }

    fn advance_segments(&mut self, ctx: &RolloutCtx<'_>, max_segments: usize) -> Result<bool> {
        let d = self.theta_buf.len();
        let stop = self
            .cursor
            .total
            .min(self.cursor.next.saturating_add(max_segments));
        while self.cursor.next < stop {
            let j = self.cursor.next;
            self.cursor.next += 1;
            if self.needs_reset {
                self.reset_episode(ctx.seed)?;
            }
            let sign = if ctx.antithetic && j % 2 == 1 {
                -1.0
            } else {
                self.cursor.noise_index = ctx.noise.sample_index(d, &mut self.cursor.rng);
                1.0
            };
            let noise_index = self.cursor.noise_index;
            let eps = ctx.noise.slice(noise_index, d)?;
            let s = sign * ctx.sigma;
            for ((t, &th), &e) in self.theta_buf.iter_mut().zip(ctx.theta).zip(eps) {
                *t = th + s * f64::from(e);
            }
            self.policy.set_params(&self.theta_buf)?;
            let start = self.rewards.len();
            let mut k = 0usize;
            loop {
                if ctx.segment_len.is_some_and(|n| k >= n) {
                    break;
                }
                ctx.normalizer.normalize(&self.raw, &mut self.norm)?;
                if ctx.store_obs {
                    self.obs.extend_from_slice(&self.norm);
                }
                self.policy.act(&self.norm, &mut self.action)?;
                check_finite("action", &self.action)?;
                if let Some(dist) = &self.cursor.act_noise {
                    for a in self.action.iter_mut() {
                        *a += dist.sample(&mut self.cursor.act_rng);
                    }
                }
                let st = self.env.step(&self.action, &mut self.raw)?;
                check_finite("observation", &self.raw)?;
                if !st.reward.is_finite() {
                    return Err(Error::NonFinite {
                        what: "reward",
                        index: 0,
                        value: st.reward,
                    });
                }
                self.stat.push(&self.raw);
                self.rewards.push(ctx.rewards.apply(st.reward));
                self.terminated.push(st.terminated);
                self.ends.push(st.done());
                self.episode_return += st.reward;
                self.episode_len += 1;
                k += 1;
                if !st.done()
                    && ctx.segment_len.is_none()
                    && let Some(limit) = ctx.max_episode_steps
                    && self.episode_len >= limit as u64
                {
                    return Err(Error::invalid(
                        "max_episode_steps",
                        limit,
                        "the task's episode ran past its time limit without being truncated",
                    ));
                }
                if st.done() {
                    // A truncation bootstraps from the final observation; a termination does not.
                    if st.truncated && !st.terminated && ctx.store_obs {
                        self.boot_steps.push(self.rewards.len() - 1);
                        ctx.normalizer.normalize(&self.raw, &mut self.norm)?;
                        self.boot_rows.extend_from_slice(&self.norm);
                    }
                    self.completed.push(self.episode_return);
                    self.needs_reset = true;
                    break;
                }
            }
            self.segments.push(Segment {
                noise_index,
                sign,
                start,
                end: self.rewards.len(),
            });
        }
        if self.cursor.next < self.cursor.total {
            return Ok(false);
        }
        if ctx.store_obs {
            if !self.needs_reset {
                ctx.normalizer.normalize(&self.raw, &mut self.norm)?;
                self.boot_rows.extend_from_slice(&self.norm);
                self.tail_boot = true;
            }
            self.obs.extend_from_slice(&self.boot_rows);
        }
        Ok(true)
    }

    pub fn state(&self) -> WorkerState {
        WorkerState {
            episode_index: self.episode_index,
            episode_return: self.episode_return,
            episode_len: self.episode_len,
            raw_obs: self.raw.clone(),
            needs_reset: self.needs_reset,
            env: if self.needs_reset {
                None
            } else {
                self.env.snapshot()
            },
            policy_state: if self.needs_reset {
                Vec::new()
            } else {
                self.policy.episode_state()
            },
        }
    }

    /// Restores a checkpointed state. A running episode whose task cannot restore a snapshot
    /// is dropped: the worker starts its next episode (same reset-seed sequence).
    pub fn restore(&mut self, s: &WorkerState) -> Result<()> {
        crate::error::check_len("worker raw observation", self.raw.len(), s.raw_obs.len())?;
        self.episode_index = s.episode_index;
        self.needs_reset = s.needs_reset;
        self.episode_return = s.episode_return;
        self.episode_len = s.episode_len;
        self.raw.copy_from_slice(&s.raw_obs);
        if !s.needs_reset {
            match &s.env {
                Some(snap) => {
                    self.env.restore(snap)?;
                    self.policy.set_episode_state(&s.policy_state)?;
                }
                None => self.needs_reset = true,
            }
        }
        Ok(())
    }
}
