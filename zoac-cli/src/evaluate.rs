//! `zoac eval` and `zoac robustness`: episodes of a saved policy, clean or with the paper's
//! observation and parameter noise (Tables 2 and 4).

use crate::config::RunConfig;
use crate::error::{CliError, Result};
use crate::rundir;
use crate::tasks::{Task, check_fit};
use rayon::prelude::*;
use std::path::Path;
use zoac_core::seed::{Stream, derive_seed, rng_for};
use zoac_core::trainer::{EpisodeNoise, run_episode};
use zoac_core::{Env, EnvFactory, Policy};
use zoac_policies::SavedPolicy;

/// Episode cap for tasks without a time limit.
const DEFAULT_MAX_STEPS: usize = 10_000;
/// Episodes per parallel work item.
const CHUNK: usize = 8;

/// A noise condition of the robustness test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Condition {
    /// No noise.
    Clean,
    /// Gaussian noise of this std on the normalized observation at every step.
    ObsNoise(f64),
    /// Gaussian noise of this std on every parameter at the start of each trajectory.
    ParamNoise(f64),
}

/// A loaded run: its config, task and saved policy.
pub struct Loaded {
    /// The resolved config.
    pub cfg: RunConfig,
    /// The task.
    pub task: Task,
    /// The policy record.
    pub saved: SavedPolicy,
    /// The episode cap.
    pub max_steps: usize,
}

impl Loaded {
    /// Loads `dir`'s config and final (or best) policy and makes its task.
    ///
    /// # Errors
    /// A missing or broken run directory, or a policy that does not fit the task.
    pub fn new(dir: &Path, best: bool) -> Result<Self> {
        let cfg = rundir::load_config(dir)?;
        let saved = rundir::load_policy(dir, best)?;
        let task = Task::new(&cfg.env, cfg.env_args_json()?.as_ref())?;
        let probe = task.make()?;
        check_fit(&saved, &*probe)?;
        let max_steps = probe.max_episode_steps().unwrap_or(DEFAULT_MAX_STEPS);
        Ok(Loaded {
            cfg,
            task,
            saved,
            max_steps,
        })
    }

    /// Runs episodes `0..n` under `cond`, in parallel, returning the returns in episode order.
    /// Episode `i` resets with `reset_seed(i)`; the noise of episode `i` comes from
    /// `rng_for(seed, EvalNoise, kind, i, 0)`, so results do not depend on the thread count.
    ///
    /// # Errors
    /// Task or policy failures.
    pub fn episodes(
        &self,
        n: usize,
        cond: Condition,
        reset_seed: &(dyn Fn(u64) -> u64 + Sync),
    ) -> Result<Vec<f64>> {
        if n == 0 || n > zoac_core::config::MAX_EVAL_EPISODES {
            return Err(CliError::invalid("episodes", n, "must be in 1..=2^20"));
        }
        let seed = self.cfg.train.seed;
        let idx: Vec<usize> = (0..n).collect();
        let chunks = idx
            .par_chunks(CHUNK)
            .map(|chunk| -> Result<Vec<f64>> {
                let mut env: Box<dyn Env> = self.task.make()?;
                let mut policy: Box<dyn Policy> = self.saved.to_policy()?;
                let theta = self.saved.params.clone();
                let mut noisy = theta.clone();
                let gauss = rand_distr::StandardNormal;
                let mut out = Vec::with_capacity(chunk.len());
                for &i in chunk {
                    let i = i as u64;
                    let s = reset_seed(i);
                    let ret = match cond {
                        Condition::Clean => run_episode(
                            &mut env,
                            &mut policy,
                            &self.saved.normalizer,
                            s,
                            self.max_steps,
                            EpisodeNoise::default(),
                        )?,
                        Condition::ObsNoise(std) => {
                            let mut rng = rng_for(seed, Stream::EvalNoise, 1, i, 0);
                            run_episode(
                                &mut env,
                                &mut policy,
                                &self.saved.normalizer,
                                s,
                                self.max_steps,
                                EpisodeNoise {
                                    obs_std: std,
                                    rng: Some(&mut rng),
                                },
                            )?
                        }
                        Condition::ParamNoise(std) => {
                            let mut rng = rng_for(seed, Stream::EvalNoise, 2, i, 0);
                            for (x, &t) in noisy.iter_mut().zip(&theta) {
                                let z: f64 = rand::RngExt::sample(&mut rng, gauss);
                                *x = t + std * z;
                            }
                            policy.set_params(&noisy)?;
                            run_episode(
                                &mut env,
                                &mut policy,
                                &self.saved.normalizer,
                                s,
                                self.max_steps,
                                EpisodeNoise::default(),
                            )?
                        }
                    };
                    out.push(ret.0);
                }
                Ok(out)
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(chunks.into_iter().flatten().collect())
    }
}

/// Mean and (population) standard deviation.
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len().max(1) as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, v.sqrt())
}

fn which(best: bool) -> &'static str {
    if best { "best" } else { "final" }
}

/// Where the policy comes from in its run, as `" of iteration …"`, or nothing when the record
/// does not say (policies saved before it was recorded).
fn origin(saved: &SavedPolicy) -> String {
    saved.origin.map(|o| format!(" of {o}")).unwrap_or_default()
}

/// `zoac eval RUN`: `episodes` (default: the run's `eval_episodes`) deterministic episodes from
/// the engine's evaluation seeds, so the mean equals the run's `final_eval_return` for the final
/// policy with the default count.
///
/// # Errors
/// As [`Loaded::new`], a zero episode count, or episode failures.
pub fn eval(dir: &Path, episodes: Option<usize>, best: bool) -> Result<()> {
    let run = Loaded::new(dir, best)?;
    let k = episodes.unwrap_or(run.cfg.train.eval_episodes);
    if k == 0 {
        return Err(CliError::invalid("--episodes", 0, "must be >= 1"));
    }
    let seed = run.cfg.train.seed;
    let rets = run.episodes(k, Condition::Clean, &|i| {
        derive_seed(seed, Stream::EvalReset, i, 0, 0)
    })?;
    let (m, s) = mean_std(&rets);
    let min = rets.iter().copied().fold(f64::INFINITY, f64::min);
    let max = rets.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    println!(
        "{} ({} policy{}, {}): {k} episodes, mean return {m:.4}, std {s:.4}, min {min:.4}, max {max:.4}",
        dir.display(),
        which(best),
        origin(&run.saved),
        run.cfg.env
    );
    Ok(())
}

/// `zoac robustness RUN`: `trajectories` episodes clean, with observation noise σ = `obs_std`
/// on the normalized observation at every step, and with parameter noise σ = `param_std` drawn
/// at the start of each trajectory; prints the paper's table with the relative drops.
///
/// # Errors
/// As [`Loaded::new`], bad noise levels, or episode failures.
pub fn robustness(
    dir: &Path,
    trajectories: usize,
    obs_std: f64,
    param_std: f64,
    best: bool,
) -> Result<()> {
    if trajectories == 0 {
        return Err(CliError::invalid("--trajectories", 0, "must be >= 1"));
    }
    for (flag, v) in [("--obs-noise", obs_std), ("--param-noise", param_std)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(CliError::invalid(flag, v, "must be finite and >= 0"));
        }
    }
    let run = Loaded::new(dir, best)?;
    let seed = run.cfg.train.seed;
    // Reset seeds apart from the training and evaluation ones, shared by the three conditions.
    let reset = |i: u64| derive_seed(seed, Stream::EvalNoise, 0, i, 0);
    let conds = [
        ("clean".to_string(), Condition::Clean),
        (
            format!("observation noise σ={obs_std}"),
            Condition::ObsNoise(obs_std),
        ),
        (
            format!("parameter noise σ={param_std}"),
            Condition::ParamNoise(param_std),
        ),
    ];
    let mut rows = Vec::new();
    for (name, c) in conds {
        let rets = run.episodes(trajectories, c, &reset)?;
        rows.push((name, mean_std(&rets)));
    }
    let clean = rows.first().map_or(0.0, |r| (r.1).0);
    println!(
        "robustness of {} ({} policy{}, {} {} on {}), {trajectories} trajectories per condition",
        dir.display(),
        which(best),
        origin(&run.saved),
        run.cfg.policy.kind(),
        run.cfg.train.algorithm.name(),
        run.cfg.env
    );
    println!(
        "{:<28} {:>14} {:>12} {:>14}",
        "condition", "mean return", "std", "relative drop"
    );
    for (i, (name, (m, s))) in rows.iter().enumerate() {
        let drop = if i == 0 {
            "—".to_string()
        } else if clean != 0.0 {
            format!("{:.2} %", 100.0 * (clean - m) / clean.abs())
        } else {
            "n/a".to_string()
        };
        println!("{name:<28} {m:>14.2} {s:>12.2} {drop:>14}");
    }
    Ok(())
}
