//! Tasks and policies for a run: the registry's factory behind an [`EnvFactory`] adapter, and
//! the policy built for the task's sizes.

use crate::config::RunConfig;
use crate::error::{CliError, Result};
use zoac_core::seed::{Stream, rng_for};
use zoac_core::{BoxSpace, Env, EnvFactory, Error, Policy};
use zoac_envs::DynEnvFactory;
use zoac_policies::{PolicySpec, SavedPolicy};

/// The registry's boxed factory as an [`EnvFactory`] the trainer takes (a boxed
/// `dyn EnvFactory` is not itself one).
pub struct Task {
    factory: DynEnvFactory,
}

impl EnvFactory for Task {
    type Env = Box<dyn Env>;
    fn make(&self) -> zoac_core::Result<Box<dyn Env>> {
        self.factory.make()
    }
}

impl Task {
    /// The task `id` with optional constructor arguments (JSON object).
    ///
    /// # Errors
    /// An unknown id (the known ones are listed), bad arguments, or a task that cannot be made.
    pub fn new(id: &str, args: Option<&serde_json::Value>) -> Result<Self> {
        let factory = zoac_envs::make_with(id, args)?;
        Ok(Task { factory })
    }
}

/// What a run needs besides its config: the task, the policy template and the task's facts.
pub struct Setup {
    /// The task factory.
    pub task: Task,
    /// The policy, initialised from the run seed.
    pub policy: Box<dyn Policy>,
    /// Action bounds.
    pub action_space: BoxSpace,
    /// The task's time limit (`None`: none).
    pub max_episode_steps: Option<usize>,
}

impl Setup {
    /// Makes the task and builds the policy for it (initialised from
    /// `rng_for(seed, PolicyInit, 0, 0, 0)`). This is where a policy that does not fit the task
    /// is refused.
    ///
    /// # Errors
    /// Task or policy construction failures.
    pub fn new(cfg: &RunConfig) -> Result<Self> {
        let args = cfg.env_args_json()?;
        let task = Task::new(&cfg.env, args.as_ref())?;
        let probe = task.make()?;
        let action_space = probe.action_space();
        let max_episode_steps = probe.max_episode_steps();
        // The trainer's checks that need only the parameter count (the noise table must be as
        // long), before a policy of absurd size (a typo in its layer sizes) is built: an
        // orthogonal initialisation grows with the cube of the width.
        if let Ok(n) = cfg.policy.num_params(probe.obs_dim(), probe.act_dim()) {
            cfg.train.validate_for(n, max_episode_steps)?;
        }
        let policy = build_policy(&cfg.policy, &*probe, cfg.train.seed)?;
        Ok(Setup {
            task,
            policy,
            action_space,
            max_episode_steps,
        })
    }
}

/// Builds `spec` for `env`'s sizes, refusing a spec that does not fit the task, or a setting
/// that is wrong on any task, with a message naming both.
///
/// # Errors
/// [`CliError::Invalid`] naming the policy and the task.
pub fn build_policy(spec: &PolicySpec, env: &dyn Env, seed: u64) -> Result<Box<dyn Policy>> {
    let mut rng = rng_for(seed, Stream::PolicyInit, 0, 0, 0);
    spec.build(env.obs_dim(), env.act_dim(), &env.action_space(), &mut rng)
        .map_err(|e| {
            CliError::invalid(
                "policy",
                spec.kind(),
                format!(
                    "cannot be built for the task ({}, {}): {e}",
                    count(env.obs_dim(), "observation"),
                    count(env.act_dim(), "action")
                ),
            )
        })
}

/// `n thing` or `n things`.
fn count(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// Checks that a saved policy fits a task's sizes.
///
/// # Errors
/// [`Error::SizeMismatch`] naming the size that differs.
pub fn check_fit(saved: &SavedPolicy, env: &dyn Env) -> Result<()> {
    if saved.obs_dim != env.obs_dim() {
        return Err(Error::SizeMismatch {
            what: "observation size",
            policy: saved.obs_dim,
            env: env.obs_dim(),
        }
        .into());
    }
    if saved.act_dim != env.act_dim() {
        return Err(Error::SizeMismatch {
            what: "action size",
            policy: saved.act_dim,
            env: env.act_dim(),
        }
        .into());
    }
    Ok(())
}
