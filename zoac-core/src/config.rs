//! Algorithm settings: ZOAC, ES and ARS, validated once where they enter.
//!
//! Every config is data (`Clone, Debug, PartialEq, Serialize, Deserialize`) and refuses unknown
//! keys. [`TrainConfig::validate`] is the one place where settings are checked; the engine
//! trusts them afterwards.

use crate::error::{Error, Result};
use crate::mlp_critic::MlpCriticConfig;
use crate::optim::AdamConfig;
use serde::{Deserialize, Serialize};

/// Which segments top-b direction sifting keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SiftBy {
    /// The `b` highest (shaped) advantages: "the directions that have the highest advantage"
    /// (the paper's §4.2).
    #[default]
    Advantage,
    /// The `b` largest |Â|: a strongly negative advantage says as much about `−ε` as a
    /// strongly positive one about `ε`.
    Magnitude,
}

/// How segment advantages (ZOAC) or episode returns (ES) are shaped before the update.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Shaping {
    /// `(x − mean) / std` over the iteration's segments (the paper's advantage normalization).
    ZScore,
    /// Centered ranks in `[-0.5, 0.5]` (Salimans et al. 2017).
    CenteredRank,
    /// Raw values.
    None,
}

/// Observation normalization settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObsNormConfig {
    /// Normalize observations with running mean and std.
    pub enabled: bool,
    /// Clip normalized values to `[-clip, clip]`.
    pub clip: f64,
    /// Floor of every coordinate's standard deviation, in the observation's own units:
    /// the normalizer divides by `max(std, min_std)`. 0 (the default) sets no floor, as in
    /// the paper and ARS. A floor bounds how far a perturbation of a linear policy's gains is
    /// magnified when the visited states collapse onto a point (a Hopper that stands still:
    /// docs/results.md, "A floor under the normalizer's std").
    #[serde(skip_serializing_if = "is_zero")]
    pub min_std: f64,
}

impl Default for ObsNormConfig {
    fn default() -> Self {
        ObsNormConfig {
            enabled: true,
            clip: 10.0,
            min_std: 0.0,
        }
    }
}

/// Zeroth-Order Actor-Critic (Algorithm 1 of the paper).
///
/// | name | default | purpose | range |
/// |---|---|---|---|
/// | `workers` | 4 | parallel samplers `n` | ≥ 1 |
/// | `rollout_len` | 20 | steps per perturbation `N` | ≥ 1 |
/// | `segments` | 16 | perturbations per worker per iteration `H` (train frequency) | ≥ 1 (even with `antithetic`) |
/// | `sigma` | 0.04 | parameter-noise std `σ` | > 0 |
/// | `gamma` | 0.99 | discount `γ` | (0, 1] |
/// | `lambda` | 0.95 | GAE `λ` (advantages and targets) | [0, 1] |
/// | `actor` | Adam lr 0.005 | actor optimizer | lr > 0 |
/// | `critic` | (256, 256) tanh, Adam 3e-4, M = 3, L = 4 | the value function | |
/// | `use_critic` | true | `false`: `V ≡ 0` (ablation) | |
/// | `use_gae` | true | `false`: segment advantage is the N-step residual (λ = 1 within a segment) | |
/// | `shaping` | z-score | advantage normalization | |
/// | `top_b` | none | keep only `b` segments, by `top_b_by` (direction sifting, ablation) | 1..=n·H |
/// | `top_b_by` | advantage | which: the highest `Â` (the paper's §4.2) or the largest \|Â\| | |
/// | `action_noise` | 0 | std of extra Gaussian action noise in training rollouts (ablation) | ≥ 0 |
/// | `antithetic` | false | segments in ± pairs sharing one noise index | |
/// | `reward_shift` | 0 | subtracted from every training reward | finite |
/// | `reward_scale` | 1 | training rewards are `(r − reward_shift) · reward_scale` (the critic's units; see the field) | finite, > 0 |
/// | `restart_episodes` | false | every worker starts a new episode at the start of each iteration (the running one is cut off there and bootstraps) | |
/// | `advantages_after_fit` | false | the actor's advantages from the critic after this iteration's fit instead of before it (Algorithm 1) | needs `use_critic`; one process |
/// | `delayed_actor_step` | false | with `advantages_after_fit`, the actor's step applied one iteration late, so the fit overlaps the next rollouts | needs `advantages_after_fit` |
/// | `recompute_targets` | false | with `advantages_after_fit`, the value targets recomputed from the critic before each of its epochs after the first | needs `advantages_after_fit`, not `delayed_actor_step`; a critic with [`Critic::epochs`](crate::Critic::epochs) |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZoacConfig {
    /// Parallel samplers `n`.
    pub workers: usize,
    /// Steps per perturbation `N`.
    pub rollout_len: usize,
    /// Perturbations per worker per iteration `H`.
    pub segments: usize,
    /// Parameter-noise std `σ`.
    pub sigma: f64,
    /// Discount `γ`.
    pub gamma: f64,
    /// GAE `λ`.
    pub lambda: f64,
    /// Actor optimizer (Adam, gradient ascent on Eq. 16).
    pub actor: AdamConfig,
    /// The critic.
    pub critic: MlpCriticConfig,
    /// `false`: `V ≡ 0`.
    pub use_critic: bool,
    /// `false`: no GAE weighting inside a segment.
    pub use_gae: bool,
    /// Advantage shaping.
    pub shaping: Shaping,
    /// Top-b direction sifting.
    pub top_b: Option<usize>,
    /// Which segments top-b sifting keeps.
    pub top_b_by: SiftBy,
    /// Extra Gaussian action noise std.
    pub action_noise: f64,
    /// Antithetic pairs.
    pub antithetic: bool,
    /// Subtracted from every training reward.
    pub reward_shift: f64,
    /// Multiplies every training reward after the shift: the critic learns values of
    /// `(r − reward_shift) · reward_scale`. The actor's advantages are z-scored, so the scale
    /// changes the update only through the critic: how fast its Adam steps (about `lr` per
    /// weight per step) can follow the values. With the paper's critic (lr 3e-4) values of a
    /// few hundred are followed within tens of iterations; values of thousands are not, and the
    /// actor then optimizes `N`-step returns alone. Set it so the discounted returns are at
    /// most a few hundred (the guide's hyperparameter page). Evaluation returns and
    /// `train_return` stay the task's own. Left out of the written config when 1.
    #[serde(skip_serializing_if = "is_one")]
    pub reward_scale: f64,
    /// `true`: each iteration's rollouts start new episodes, so a worker's data are one
    /// trajectory of at most `N·H` steps from the initial-state distribution (the episode that
    /// ran at the end of the previous iteration is cut off and bootstraps from `V_w`).
    /// `false`: episodes run on across iterations until the task ends them.
    pub restart_episodes: bool,
    /// `true`: the critic is fitted on this iteration's data first, and the actor's segment
    /// advantages are computed with the fitted critic (the ZOAC authors' later code does
    /// this, recomputing advantages between critic epochs). `false` (Algorithm 1 of the
    /// paper): the advantages come from the critic before this iteration's fit, which then
    /// runs beside the next iteration's rollouts. The value targets come from the critic
    /// before the fit either way. Slower on several threads (the fit no longer overlaps the
    /// rollouts), and one process only. Left out of the written config when `false`.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub advantages_after_fit: bool,
    /// With `advantages_after_fit`: `true` applies the actor's step for iteration k's data
    /// after iteration k + 1's rollouts instead of before them. The critic's fit on iteration
    /// k's data then runs beside those rollouts, as without `advantages_after_fit`, and the
    /// step is the same one, from the fitted critic's advantages, one iteration late: the
    /// rollouts of iteration k + 1 use θ without it (a one-step stale gradient). Not in the
    /// paper or the authors' code. The last iteration's step is never applied. Left out of the
    /// written config when `false`.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub delayed_actor_step: bool,
    /// With `advantages_after_fit`: `true` recomputes the value targets (Eq. 13) before each
    /// of the critic's epochs after the first, from the critic as it is then (the iteration's
    /// rows valued again), as the ZOAC authors' later code does (`recompute_advs`, which also
    /// recomputes the advantages there). `false`: every epoch fits the targets of the critic
    /// before the fit. The actor's advantages come from the critic after its last epoch either
    /// way. Costs one more pass of the critic over the rows per epoch. Not with
    /// `delayed_actor_step`. Left out of the written config when `false`.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub recompute_targets: bool,
}

impl Default for ZoacConfig {
    fn default() -> Self {
        ZoacConfig {
            workers: 4,
            rollout_len: 20,
            segments: 16,
            sigma: 0.04,
            gamma: 0.99,
            lambda: 0.95,
            actor: AdamConfig::with_lr(0.005),
            critic: MlpCriticConfig::default(),
            use_critic: true,
            use_gae: true,
            shaping: Shaping::ZScore,
            top_b: None,
            top_b_by: SiftBy::Advantage,
            action_noise: 0.0,
            antithetic: false,
            reward_shift: 0.0,
            reward_scale: 1.0,
            restart_episodes: false,
            advantages_after_fit: false,
            delayed_actor_step: false,
            recompute_targets: false,
        }
    }
}

/// Evolution Strategies (Salimans et al. 2017): episode-wise perturbation, antithetic pairs,
/// centered ranks, Adam, optional L2 weight decay.
///
/// | name | default | purpose | range |
/// |---|---|---|---|
/// | `workers` | 4 | parallel samplers | ≥ 1 |
/// | `directions` | 8 | antithetic pairs per iteration (spread round-robin over workers) | ≥ 1 |
/// | `sigma` | 0.02 | parameter-noise std | > 0 |
/// | `optimizer` | Adam lr 0.01 | | |
/// | `l2` | 0.005 | weight decay coefficient | ≥ 0 |
/// | `shaping` | centered-rank | fitness shaping | |
/// | `reward_shift` | 0 | subtracted from every training reward | finite |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EsConfig {
    /// Parallel samplers.
    pub workers: usize,
    /// Antithetic pairs per iteration.
    pub directions: usize,
    /// Parameter-noise std.
    pub sigma: f64,
    /// Optimizer.
    pub optimizer: AdamConfig,
    /// L2 weight decay.
    pub l2: f64,
    /// Fitness shaping.
    pub shaping: Shaping,
    /// Subtracted from every training reward.
    pub reward_shift: f64,
}

impl Default for EsConfig {
    fn default() -> Self {
        EsConfig {
            workers: 4,
            directions: 8,
            sigma: 0.02,
            optimizer: AdamConfig::with_lr(0.01),
            l2: 0.005,
            shaping: Shaping::CenteredRank,
            reward_shift: 0.0,
        }
    }
}

/// Augmented Random Search (Mania et al. 2018). V1 / V2 by `obs_norm.enabled` of the
/// [`TrainConfig`]; the "-t" variants by `top_b < directions`.
///
/// | name | default | purpose | range |
/// |---|---|---|---|
/// | `workers` | 4 | parallel samplers | ≥ 1 |
/// | `directions` | 8 | directions `N` (antithetic pairs) per iteration | ≥ 1 |
/// | `top_b` | 4 | best directions `b` used in the update | 1..=directions |
/// | `sigma` | 0.025 | exploration noise `ν` | > 0 |
/// | `step_size` | 0.01 | `α` | > 0 |
/// | `reward_shift` | 1.0 | subtracted from every training reward (survival bonus) | finite |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArsConfig {
    /// Parallel samplers.
    pub workers: usize,
    /// Directions per iteration.
    pub directions: usize,
    /// Best directions used.
    pub top_b: usize,
    /// Exploration noise std.
    pub sigma: f64,
    /// Step size `α`.
    pub step_size: f64,
    /// Subtracted from every training reward.
    pub reward_shift: f64,
}

impl Default for ArsConfig {
    fn default() -> Self {
        ArsConfig {
            workers: 4,
            directions: 8,
            top_b: 4,
            sigma: 0.025,
            step_size: 0.01,
            reward_shift: 1.0,
        }
    }
}

/// Which algorithm, with its settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "kebab-case")]
pub enum Algorithm {
    /// Zeroth-Order Actor-Critic.
    Zoac(ZoacConfig),
    /// Evolution Strategies.
    Es(EsConfig),
    /// Augmented Random Search.
    Ars(ArsConfig),
}

impl Algorithm {
    /// Number of workers.
    pub fn workers(&self) -> usize {
        match self {
            Algorithm::Zoac(c) => c.workers,
            Algorithm::Es(c) => c.workers,
            Algorithm::Ars(c) => c.workers,
        }
    }
    /// Perturbations drawn per iteration: `n · H` for ZOAC, the directions for ES and ARS.
    pub fn perturbations(&self) -> usize {
        match self {
            Algorithm::Zoac(z) => z.workers.saturating_mul(z.segments),
            Algorithm::Es(e) => e.directions,
            Algorithm::Ars(a) => a.directions,
        }
    }
    /// Short name: `zoac`, `es`, `ars`.
    pub fn name(&self) -> &'static str {
        match self {
            Algorithm::Zoac(_) => "zoac",
            Algorithm::Es(_) => "es",
            Algorithm::Ars(_) => "ars",
        }
    }
}

/// Everything the engine needs besides the task and the policy.
///
/// | name | default | purpose |
/// |---|---|---|
/// | `seed` | 0 | the one seed every stream derives from |
/// | `algorithm` | ZOAC defaults | |
/// | `obs_norm` | on, clip 10 | observation normalization |
/// | `noise_table_size` | 25 000 000 | f32 entries in the shared noise table |
/// | `eval_episodes` | 10 | `K`, deterministic evaluation episodes |
/// | `eval_every` | 10 | evaluate every this many iterations (0: never during training) |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Run seed.
    pub seed: u64,
    /// Algorithm and its settings.
    pub algorithm: Algorithm,
    /// Observation normalization.
    pub obs_norm: ObsNormConfig,
    /// Entries in the noise table.
    pub noise_table_size: usize,
    /// Evaluation episodes `K`.
    pub eval_episodes: usize,
    /// Evaluate every this many iterations.
    pub eval_every: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            seed: 0,
            algorithm: Algorithm::Zoac(ZoacConfig::default()),
            obs_norm: ObsNormConfig::default(),
            noise_table_size: 25_000_000,
            eval_episodes: 10,
            eval_every: 10,
        }
    }
}

fn positive(field: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, v, "must be finite and > 0"))
    }
}

fn non_negative(field: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, v, "must be finite and >= 0"))
    }
}

fn at_least_one(field: &'static str, v: usize) -> Result<()> {
    if v >= 1 {
        Ok(())
    } else {
        Err(Error::invalid(field, v, "must be >= 1"))
    }
}

/// The most workers or directions one process or run takes (each worker holds a task).
pub const MAX_WORKERS: usize = 1 << 16;
/// The most evaluation episodes.
pub const MAX_EVAL_EPISODES: usize = 1 << 20;
/// The largest noise table, in f32 entries (8 GiB).
pub const MAX_NOISE_TABLE: usize = 1 << 31;

fn count_in(field: &'static str, v: usize, max: usize, reason: &'static str) -> Result<()> {
    at_least_one(field, v)?;
    if v > max {
        return Err(Error::invalid(field, v, reason));
    }
    Ok(())
}

/// The most env steps one ZOAC iteration may take (`workers × segments × rollout_len`): the
/// iteration's buffers hold every step, so a larger product is refused before it is allocated.
pub const MAX_ITERATION_STEPS: usize = 1 << 26;

fn workers(field: &'static str, v: usize) -> Result<()> {
    count_in(field, v, MAX_WORKERS, "must be at most 65536")
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_one(v: &f64) -> bool {
    *v == 1.0
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn finite(field: &'static str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(field, v, "must be finite"))
    }
}

impl ZoacConfig {
    /// The decay of the TD residuals summed into a segment's advantage (Eq. 15): `γλ` with
    /// `use_gae`, `γ` without (the plain N-step return).
    pub fn advantage_decay(&self) -> f64 {
        if self.use_gae {
            self.gamma * self.lambda
        } else {
            self.gamma
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// The first invalid field, by name and value.
    pub fn validate(&self) -> Result<()> {
        workers("workers", self.workers)?;
        at_least_one("rollout_len", self.rollout_len)?;
        at_least_one("segments", self.segments)?;
        positive("sigma", self.sigma)?;
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(Error::invalid("gamma", self.gamma, "must be in (0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.lambda) {
            return Err(Error::invalid("lambda", self.lambda, "must be in [0, 1]"));
        }
        self.actor.validate("actor")?;
        if self.use_critic {
            self.critic.validate()?;
        } else if self.advantages_after_fit {
            return Err(Error::invalid(
                "advantages_after_fit",
                "true",
                "needs use_critic = true (there is no critic to fit)",
            ));
        }
        if self.delayed_actor_step && !self.advantages_after_fit {
            return Err(Error::invalid(
                "delayed_actor_step",
                "true",
                "needs advantages_after_fit = true (without it the step is not delayed by the fit)",
            ));
        }
        if self.recompute_targets && !self.advantages_after_fit {
            return Err(Error::invalid(
                "recompute_targets",
                "true",
                "needs advantages_after_fit = true (the fit then runs before the actor's step)",
            ));
        }
        if self.recompute_targets && self.delayed_actor_step {
            return Err(Error::invalid(
                "recompute_targets",
                "true",
                "does not go with delayed_actor_step = true",
            ));
        }
        let steps = self
            .workers
            .checked_mul(self.segments)
            .and_then(|x| x.checked_mul(self.rollout_len));
        if steps.is_none_or(|x| x > MAX_ITERATION_STEPS) {
            return Err(Error::invalid(
                "workers × segments × rollout_len",
                format!(
                    "{} × {} × {}",
                    self.workers, self.segments, self.rollout_len
                ),
                "env steps per iteration must be at most 2^26",
            ));
        }
        if let Some(b) = self.top_b
            && (b == 0 || b > self.workers * self.segments)
        {
            return Err(Error::invalid(
                "top_b",
                b,
                "must be in 1..=workers*segments",
            ));
        }
        non_negative("action_noise", self.action_noise)?;
        if self.antithetic && !self.segments.is_multiple_of(2) {
            return Err(Error::invalid(
                "segments",
                self.segments,
                "must be even with antithetic pairs",
            ));
        }
        positive("reward_scale", self.reward_scale)?;
        finite("reward_shift", self.reward_shift)
    }
}

impl EsConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// The first invalid field, by name and value.
    pub fn validate(&self) -> Result<()> {
        workers("workers", self.workers)?;
        workers("directions", self.directions)?;
        positive("sigma", self.sigma)?;
        self.optimizer.validate("optimizer")?;
        non_negative("l2", self.l2)?;
        finite("reward_shift", self.reward_shift)
    }
}

impl ArsConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// The first invalid field, by name and value.
    pub fn validate(&self) -> Result<()> {
        workers("workers", self.workers)?;
        workers("directions", self.directions)?;
        if self.top_b == 0 || self.top_b > self.directions {
            return Err(Error::invalid(
                "top_b",
                self.top_b,
                "must be in 1..=directions",
            ));
        }
        positive("sigma", self.sigma)?;
        positive("step_size", self.step_size)?;
        finite("reward_shift", self.reward_shift)
    }
}

impl TrainConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// The first invalid field, by name and value.
    pub fn validate(&self) -> Result<()> {
        match &self.algorithm {
            Algorithm::Zoac(c) => c.validate()?,
            Algorithm::Es(c) => c.validate()?,
            Algorithm::Ars(c) => c.validate()?,
        }
        positive("obs_norm.clip", self.obs_norm.clip)?;
        non_negative("obs_norm.min_std", self.obs_norm.min_std)?;
        count_in(
            "noise_table_size",
            self.noise_table_size,
            MAX_NOISE_TABLE,
            "must be at most 2^31",
        )?;
        count_in(
            "eval_episodes",
            self.eval_episodes,
            MAX_EVAL_EPISODES,
            "must be at most 2^20",
        )
    }

    /// The checks that need the policy and the task: a noise table at least `num_params`
    /// long, and a time limit where the algorithm or the evaluation needs one. Run by
    /// [`Trainer::new`](crate::Trainer::new); callers that validate before building (the
    /// `zoac` command) run it too.
    ///
    /// # Errors
    /// The first setting that does not fit, by name and value.
    pub fn validate_for(&self, num_params: usize, time_limit: Option<usize>) -> Result<()> {
        if num_params == 0 || num_params > self.noise_table_size {
            return Err(Error::invalid(
                "noise_table_size",
                self.noise_table_size,
                "must be at least the number of policy parameters (and the policy must have some)",
            ));
        }
        // Each perturbation is the slice of `num_params` numbers at a random offset: a table
        // with fewer offsets than one iteration's perturbations repeats some of them every
        // iteration (one offset, when it is as long as θ).
        let offsets = self.noise_table_size - num_params + 1;
        let drawn = self.algorithm.perturbations();
        if offsets < drawn {
            return Err(Error::invalid(
                "noise_table_size",
                format!(
                    "{} ({offsets} distinct perturbations of {num_params} parameters, {drawn} \
                     drawn per iteration)",
                    self.noise_table_size
                ),
                "must leave at least as many distinct perturbations as one iteration draws: \
                 at least the parameter count − 1 + the perturbations per iteration",
            ));
        }
        if time_limit == Some(0) {
            return Err(Error::invalid(
                "max_episode_steps",
                0,
                "a task's time limit must be at least one step",
            ));
        }
        if time_limit.is_none() {
            if !matches!(self.algorithm, Algorithm::Zoac(_)) {
                return Err(Error::invalid(
                    "algorithm",
                    self.algorithm.name(),
                    "episode-wise perturbation (ES/ARS) needs a task with a time limit",
                ));
            }
            if self.eval_every > 0 {
                return Err(Error::invalid(
                    "eval_every",
                    self.eval_every,
                    "evaluation runs whole episodes and needs a task with a time limit: \
                     give the task a max_episode_steps, or set eval_every = 0",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_are_named() {
        let bad = |f: &dyn Fn(&mut ZoacConfig), name: &str| {
            let mut c = ZoacConfig::default();
            f(&mut c);
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains(name), "{e} should name {name}");
        };
        bad(&|c| c.sigma = -0.1, "`sigma` = -0.1");
        bad(&|c| c.sigma = 0.0, "`sigma` = 0");
        bad(&|c| c.rollout_len = 0, "`rollout_len` = 0");
        bad(&|c| c.workers = 0, "`workers` = 0");
        bad(&|c| c.actor.lr = 0.0, "actor");
        bad(&|c| c.gamma = 1.5, "`gamma` = 1.5");
        bad(&|c| c.top_b = Some(10_000), "`top_b` = 10000");
        bad(&|c| c.critic.epochs = 0, "epochs");
        // Sizes whose product overflows, or would allocate without bound, are refused.
        bad(
            &|c| c.segments = usize::MAX,
            "workers × segments × rollout_len",
        );
        bad(&|c| c.segments = 1 << 20, "env steps per iteration");
        bad(
            &|c| c.critic.hidden = vec![65536, 65536],
            "at most 2^28 weights",
        );
        ZoacConfig::default().validate().unwrap();
        EsConfig::default().validate().unwrap();
        ArsConfig::default().validate().unwrap();
        let t = TrainConfig {
            noise_table_size: 0,
            ..TrainConfig::default()
        };
        assert!(
            t.validate()
                .unwrap_err()
                .to_string()
                .contains("noise_table_size")
        );
        for v in [-0.01, f64::NAN, f64::INFINITY] {
            let mut t = TrainConfig::default();
            t.obs_norm.min_std = v;
            let e = t.validate().unwrap_err().to_string();
            assert!(e.contains("`obs_norm.min_std`"), "{e}");
        }
    }

    /// `obs_norm.min_std` is optional and left out when 0, so the configs, checkpoints and
    /// run records written before it existed read and write as before.
    #[test]
    fn min_std_defaults_to_no_floor_and_is_written_only_when_set() {
        let c: ObsNormConfig = serde_json::from_str(r#"{"enabled": true, "clip": 5.0}"#).unwrap();
        assert_eq!(c.min_std, 0.0);
        assert_eq!(
            serde_json::to_string(&c).unwrap(),
            r#"{"enabled":true,"clip":5.0}"#
        );
        let c = ObsNormConfig { min_std: 0.05, ..c };
        let s = serde_json::to_string(&c).unwrap();
        assert_eq!(s, r#"{"enabled":true,"clip":5.0,"min_std":0.05}"#);
        assert_eq!(serde_json::from_str::<ObsNormConfig>(&s).unwrap(), c);
    }

    #[test]
    fn unknown_keys_are_refused() {
        let e = serde_json::from_str::<ZoacConfig>(r#"{"sigmaa": 0.1}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sigmaa"), "{e}");
    }
}
