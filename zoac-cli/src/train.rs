//! `zoac train`: resolve the config, make the run directory, train with a progress bar,
//! checkpoint, and write the policies and the summary. Also `--resume`.
//!
//! Under `mpirun` (feature `mpi`) the same command runs one run over all ranks: rank 0 reads
//! the config and checkpoint and shares them, every rank trains its share of the workers, and
//! rank 0 alone writes the run directory.

use crate::cluster::Cluster;
use crate::config::{Overrides, RunConfig};
use crate::error::{CliError, Result};
use crate::rundir::{self, MetricsWriter, Summary, Versions};
use crate::tasks::Setup;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use zoac_core::{Checkpoint, Control, IterReport, MlpCritic, RunLimits, StopReason, Trainer};
use zoac_policies::{PolicyOrigin, SavedPolicy};

/// What `zoac train` was asked.
#[derive(Clone, Debug, Default)]
pub struct TrainRequest {
    /// `--config FILE`.
    pub config: Option<PathBuf>,
    /// Flag overrides.
    pub overrides: Overrides,
    /// `--seeds`: one run per seed.
    pub seeds: Vec<u64>,
    /// `--out DIR`.
    pub out: Option<PathBuf>,
    /// `--resume DIR`.
    pub resume: Option<PathBuf>,
    /// `--quiet`.
    pub quiet: bool,
    /// `--dry-run`: validate and print the resolved config, train nothing.
    pub dry_run: bool,
}

/// Reads the config (rank 0) and gives it to every rank.
fn shared_config(cluster: &Cluster, read: impl FnOnce() -> Result<RunConfig>) -> Result<RunConfig> {
    let text = cluster.share("config", || Ok(read()?.to_toml()?.into_bytes()))?;
    RunConfig::from_toml(&String::from_utf8_lossy(&text), "config (from rank 0)")
}

/// Runs `zoac train`. `stop` is set by Ctrl-C.
///
/// # Errors
/// Any invalid setting (before anything is written), task or training failures.
pub fn train(req: &TrainRequest, stop: &Arc<AtomicBool>, cluster: &Cluster) -> Result<()> {
    if let Some(dir) = &req.resume {
        if let Some((flag, value)) = req.overrides.first_set() {
            return Err(CliError::invalid(
                flag,
                value,
                "cannot be changed on --resume (only --steps, --checkpoint-every, --threads and --quiet can)",
            ));
        }
        if req.config.is_some() || !req.seeds.is_empty() || req.out.is_some() {
            return Err(CliError::invalid(
                "--resume",
                dir.display(),
                "cannot be combined with --config, --seeds or --out",
            ));
        }
        let mut cfg = shared_config(cluster, || rundir::load_config(dir))?;
        if cluster.is_root() {
            rundir::check_resume_config(dir, &cfg)?;
        }
        let changed = req.overrides.steps.is_some_and(|s| s != cfg.steps)
            || req
                .overrides
                .checkpoint_every
                .is_some_and(|c| c != cfg.checkpoint_every);
        if let Some(s) = req.overrides.steps {
            cfg.steps = s;
        }
        if let Some(c) = req.overrides.checkpoint_every {
            cfg.checkpoint_every = c;
        }
        cfg.validate()?;
        let setup = Setup::new(&cfg)?;
        if req.dry_run {
            if cluster.is_root() {
                print!("{}", cfg.to_toml()?);
            }
            return Ok(());
        }
        let start = Start::Resume {
            config_changed: changed,
        };
        return run_one(&cfg, setup, dir, start, req.quiet, stop, cluster);
    }
    let mut base = shared_config(cluster, || match &req.config {
        Some(p) => RunConfig::load(p),
        None => req.overrides.base(),
    })?;
    req.overrides.apply(&mut base)?;
    let seeds = if req.seeds.is_empty() {
        vec![base.train.seed]
    } else {
        req.seeds.clone()
    };
    // One directory per seed: a repeated seed would train, then find its directory taken.
    for (i, &seed) in seeds.iter().enumerate() {
        if let Some(j) = seeds[..i].iter().position(|&s| s == seed) {
            let given = seeds
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(",");
            return Err(CliError::invalid(
                "--seeds",
                given,
                format!("lists seed {seed} twice (entries {} and {})", j + 1, i + 1),
            ));
        }
    }
    // Validate every run (build its task and policy, check the trainer's settings for them and
    // its directory) before writing anything.
    let several = seeds.len() > 1;
    let out_dir = |seed: u64| {
        req.out.as_ref().map(|out| {
            if several {
                out.join(format!("seed{seed}"))
            } else {
                out.clone()
            }
        })
    };
    let mut runs = Vec::with_capacity(seeds.len());
    for &seed in &seeds {
        let mut cfg = base.clone();
        cfg.train.seed = seed;
        cfg.validate()?;
        let setup = Setup::new(&cfg)?;
        // The checks the trainer makes with the policy and the task (noise table against the
        // parameter count, time limits), without building the noise table twice.
        cfg.train
            .validate_for(setup.policy.num_params(), setup.max_episode_steps)?;
        if let Some(dir) = out_dir(seed)
            && cluster.is_root()
        {
            check_new_dir(&dir)?;
        }
        runs.push((cfg, setup));
    }
    if req.dry_run {
        for (cfg, _) in runs.iter().filter(|_| cluster.is_root()) {
            print!("{}", cfg.to_toml()?);
        }
        return Ok(());
    }
    // Rank 0's time stamp names the directory (only rank 0 writes it).
    let stamp = String::from_utf8_lossy(
        &cluster.share("run name", || Ok(rundir::timestamp().into_bytes()))?,
    )
    .into_owned();
    for (i, (cfg, setup)) in runs.into_iter().enumerate() {
        if stop.load(Ordering::SeqCst) {
            return Err(CliError::Interrupted(format!(
                "seeds not started: {}",
                seeds[i..]
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        let dir = out_dir(cfg.train.seed).unwrap_or_else(|| {
            Path::new("runs").join(format!("{}-seed{}-{stamp}", cfg.run_name(), cfg.train.seed))
        });
        if cluster.is_root() {
            prepare_new_dir(&dir)?;
        }
        run_one(&cfg, setup, &dir, Start::New, req.quiet, stop, cluster)?;
    }
    Ok(())
}

/// Refuses a directory that already holds a run.
fn check_new_dir(dir: &Path) -> Result<()> {
    if dir.join(rundir::CHECKPOINT).exists() || dir.join(rundir::CONFIG).exists() {
        return Err(CliError::run_dir(
            dir,
            "already holds a run; use --resume to continue it or choose another --out",
        ));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::run_dir(dir, "exists and is not a directory"));
    }
    Ok(())
}

/// Creates a fresh run directory; refuses one that already holds a run.
fn prepare_new_dir(dir: &Path) -> Result<()> {
    check_new_dir(dir)?;
    std::fs::create_dir_all(dir).map_err(CliError::io(dir))
}

fn progress_bar(cfg: &RunConfig, quiet: bool, start: u64) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(cfg.steps);
    let style = ProgressStyle::with_template(
        "{prefix} [{bar:30}] {human_pos}/{human_len} steps · ETA {eta} · {msg}",
    )
    .map(|s| s.progress_chars("=> "));
    if let Ok(s) = style {
        pb.set_style(s);
    }
    pb.set_prefix(format!("seed {}", cfg.train.seed));
    pb.set_position(start.min(cfg.steps));
    pb.reset_eta();
    pb.set_message("— steps/s · eval —");
    pb
}

/// A failure to inject, for testing fault handling: `ZOAC_FAULT=RANK:ITERATION:die|hang`
/// makes rank RANK crash (abort) or hang after it completes iteration ITERATION.
fn injected_fault() -> Option<(usize, u64, bool)> {
    let v = std::env::var("ZOAC_FAULT").ok()?;
    let mut it = v.split(':');
    let rank = it.next()?.parse().ok()?;
    let iteration = it.next()?.parse().ok()?;
    let hang = match it.next()? {
        "hang" => true,
        "die" => false,
        _ => return None,
    };
    Some((rank, iteration, hang))
}

#[allow(clippy::too_many_arguments)]
/// How [`run_one`] starts.
#[derive(Clone, Copy, Debug)]
enum Start {
    /// A new run in a new directory.
    New,
    /// From the directory's checkpoint; `config_changed`: `--steps` or `--checkpoint-every`
    /// changed the run's config, which is written once the checkpoint has been checked.
    Resume { config_changed: bool },
}

fn run_one(
    cfg: &RunConfig,
    setup: Setup,
    dir: &Path,
    start: Start,
    quiet: bool,
    stop: &Arc<AtomicBool>,
    cluster: &Cluster,
) -> Result<()> {
    let root = cluster.is_root();
    let ckpt_path = dir.join(rundir::CHECKPOINT);
    let metrics_path = dir.join(rundir::METRICS);
    let Setup {
        task,
        policy,
        action_space,
        ..
    } = setup;
    let mut trainer: Trainer<_, _, MlpCritic> = if let Start::Resume { config_changed } = start {
        let bytes = cluster.share("checkpoint", || {
            if !ckpt_path.is_file() {
                return Err(CliError::run_dir(
                    dir,
                    format!("no {} to resume from", rundir::CHECKPOINT),
                ));
            }
            std::fs::read(&ckpt_path).map_err(CliError::io(&ckpt_path))
        })?;
        let ckpt = Checkpoint::<MlpCritic>::from_json(&bytes, &ckpt_path.display().to_string())?;
        if ckpt.config != cfg.train {
            let diff = match (
                serde_json::to_value(&ckpt.config),
                serde_json::to_value(&cfg.train),
            ) {
                (Ok(a), Ok(b)) => rundir::first_difference(&a, &b, "train")
                    .map(|(k, was, is)| format!(": `{k}` is {is} there, {was} in the checkpoint")),
                _ => None,
            };
            return Err(zoac_core::Error::CheckpointMismatch(format!(
                "the [train] settings of {} differ from those in {}{}",
                rundir::CONFIG,
                ckpt_path.display(),
                diff.unwrap_or_default()
            ))
            .into());
        }
        let t = Trainer::resume(ckpt, task, policy.clone())?;
        // A budget below the steps done would leave the run's files past their own budget.
        if config_changed && cfg.steps < t.env_steps() {
            return Err(CliError::invalid(
                "--steps",
                cfg.steps,
                format!(
                    "is below the {} env steps the run in {} has done (on --resume the budget can \
                     only stay or grow)",
                    t.env_steps(),
                    dir.display()
                ),
            ));
        }
        if root {
            // The new budget is the run's from now on: a later `--resume DIR` keeps it.
            if config_changed {
                rundir::write_config(dir, cfg)?;
            }
            rundir::truncate_metrics(&metrics_path, t.iteration())?;
        }
        t
    } else {
        let t = Trainer::new(cfg.train.clone(), task, policy.clone())?;
        if root {
            rundir::write_config(dir, cfg)?;
            rundir::write_atomic(
                &metrics_path,
                format!("{}\n", rundir::METRICS_HEADER).as_bytes(),
            )?;
        }
        t
    };
    if cluster.size() > 1 {
        trainer = trainer.distribute(cluster.comm())?;
    }
    let mut metrics = if root {
        Some(MetricsWriter::append(&metrics_path)?)
    } else {
        None
    };
    let fault = injected_fault().filter(|f| f.0 == trainer.rank().0);
    let (mut comm_bytes, mut comm_s, mut comm_iters) = (0u64, 0.0f64, 0u64);
    let pb = progress_bar(cfg, quiet || !root, trainer.env_steps());
    let log_lines = !quiet && root && pb.is_hidden();
    let (seed, steps) = (cfg.train.seed, cfg.steps);
    let (mut sps, mut last_eval) = (None::<f64>, None::<f64>);
    let mut observer = |r: &IterReport| -> zoac_core::Result<Control> {
        if let Some(m) = metrics.as_mut() {
            m.write(r)?;
        }
        comm_bytes += r.comm_bytes;
        comm_s += r.comm_time_s;
        comm_iters += 1;
        if let Some((rank, it, hang)) = fault
            && r.iteration == it
        {
            eprintln!(
                "rank {rank}: injected fault after iteration {it}: {}",
                if hang { "hanging" } else { "dying" }
            );
            if !hang {
                std::process::abort();
            }
            loop {
                std::thread::sleep(std::time::Duration::from_secs(3600));
            }
        }
        pb.set_position(r.env_steps.min(steps));
        if r.iter_time_s > 0.0 {
            // Smoothed steps per second over the last iterations.
            let now = r.iter_steps as f64 / r.iter_time_s;
            sps = Some(sps.map_or(now, |s| 0.8 * s + 0.2 * now));
        }
        last_eval = r.eval_return.or(last_eval);
        pb.set_message(format!(
            "{} steps/s · eval {}",
            sps.map_or("—".to_string(), |s| format!("{s:.0}")),
            last_eval.map_or("—".to_string(), |e| format!("{e:.1}"))
        ));
        if let Some(e) = r.eval_return
            && log_lines
        {
            eprintln!(
                "seed {seed}: iteration {}, {} steps, eval return {e:.2}",
                r.iteration, r.env_steps
            );
        }
        Ok(Control::Continue)
    };
    let limits = RunLimits {
        max_env_steps: Some(cfg.steps),
        checkpoint_every: cfg.checkpoint_every,
        checkpoint_path: Some(ckpt_path.clone()),
        stop: Some(Arc::clone(stop)),
        ..RunLimits::default()
    };
    let reason = trainer.run(&limits, &mut [&mut observer]);
    pb.finish_and_clear();
    let reason = reason?;
    // Final evaluation (all ranks take part), then rank 0 writes policies and summary.
    let rets = trainer.evaluate()?;
    if !root {
        return Ok(());
    }
    let final_eval = rets.iter().sum::<f64>() / rets.len().max(1) as f64;
    let spec = cfg.policy.clone();
    let final_policy = trainer.policy()?;
    let final_origin = PolicyOrigin {
        iteration: trainer.iteration(),
        env_steps: trainer.env_steps(),
        eval_return: final_eval,
    };
    let saved_final = SavedPolicy::from_policy(
        spec.clone(),
        &*final_policy,
        action_space.clone(),
        trainer.normalizer().clone(),
    )?
    .with_origin(Some(final_origin));
    saved_final.save(dir.join(rundir::POLICY_FINAL))?;
    // The best within the step budget (the paper's "max return within T steps"): the trainer
    // counts only its evaluations within `--steps`, and the final evaluation competes only
    // when the run ended within them (stopped early); the last iteration usually overshoots.
    let final_counts = trainer.env_steps() <= cfg.steps;
    let (saved_best, best_eval, best_at) = match trainer.best() {
        Some((best, theta, norm)) if !(final_counts && final_eval > best) => {
            let mut p = policy.clone();
            p.set_params(theta)?;
            let origin = trainer.best_at().map(|at| PolicyOrigin {
                iteration: at.iteration,
                env_steps: at.env_steps,
                eval_return: best,
            });
            let saved = SavedPolicy::from_policy(spec, &*p, action_space, norm.clone())?
                .with_origin(origin);
            (saved, best, origin)
        }
        _ => (saved_final.clone(), final_eval, Some(final_origin)),
    };
    saved_best.save(dir.join(rundir::POLICY_BEST))?;
    let wall = trainer.wall_time_s();
    let interrupted = reason == StopReason::Requested;
    let summary = Summary {
        env: cfg.env.clone(),
        policy: cfg.policy.kind().to_string(),
        algorithm: cfg.train.algorithm.name().to_string(),
        seed,
        completed: !interrupted,
        stop_reason: format!("{reason:?}"),
        iterations: trainer.iteration(),
        env_steps: trainer.env_steps(),
        wall_time_s: wall,
        steps_per_s: if wall > 0.0 {
            trainer.env_steps() as f64 / wall
        } else {
            0.0
        },
        best_eval_return: Some(best_eval),
        best_iteration: best_at.map(|o| o.iteration),
        best_env_steps: best_at.map(|o| o.env_steps),
        final_eval_return: final_eval,
        eval_episodes: rets.len(),
        ranks: cluster.size(),
        comm_bytes_per_iteration: comm_bytes as f64 / comm_iters.max(1) as f64,
        comm_s_per_iteration: comm_s / comm_iters.max(1) as f64,
        versions: Versions::current(),
    };
    let json = serde_json::to_vec_pretty(&summary)
        .map_err(|e| CliError::run_dir(dir, format!("cannot write summary: {e}")))?;
    rundir::write_atomic(&dir.join(rundir::SUMMARY), &json)?;
    if interrupted {
        eprintln!(
            "interrupted: checkpoint written; continue with `zoac train --resume {}`",
            dir.display()
        );
    }
    let interrupted_err = || {
        CliError::Interrupted(format!(
            "{} stopped at {} steps; continue with `zoac train --resume {}`",
            dir.display(),
            summary.env_steps,
            dir.display()
        ))
    };
    if !quiet {
        let best = match best_at {
            // The final evaluation stood in: none was within the budget.
            Some(o) if o.env_steps > cfg.steps => format!(
                "no evaluation within {} steps (policy_best.json is the final policy; a smaller --eval-every evaluates more often)",
                cfg.steps
            ),
            Some(o) => format!(
                "best within {} steps {best_eval:.2} (iteration {}, at {} steps)",
                cfg.steps, o.iteration, o.env_steps
            ),
            None => format!("best within {} steps {best_eval:.2}", cfg.steps),
        };
        println!(
            "{}: {} iterations, {} steps in {:.1} s ({:.0} steps/s); final eval return {:.2}, {best}",
            dir.display(),
            summary.iterations,
            summary.env_steps,
            summary.wall_time_s,
            summary.steps_per_s,
            final_eval,
        );
    }
    if interrupted {
        return Err(interrupted_err());
    }
    Ok(())
}
