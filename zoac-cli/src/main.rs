//! `zoac`: train any parameterized controller with Zeroth-Order Actor-Critic (or ES / ARS),
//! evaluate it, test its robustness, plot learning curves and policies.
//!
//! ```text
//! zoac train                                  # ZOAC, linear, Hopper-v5, Table 3, 2e6 steps
//! zoac train --config configs/zoac-hopper-neural.toml --seeds 0,1,2
//! zoac train --env Pendulum-v1 --steps 20000 --out runs/quick
//! zoac train --resume runs/quick
//! zoac eval runs/quick --episodes 20
//! zoac robustness runs/quick
//! zoac plot runs/a runs/b --out curves.svg
//! zoac plot-policy runs/mcc --out map.png
//! zoac inspect --env Hopper-v5 --policy mlp --hidden 64,64
//! zoac list
//! ```
//!
//! Errors print as one line (`error: …`) with a non-zero exit status.
#![deny(missing_docs)]

mod cluster;
mod config;
mod conformance;
mod error;
mod evaluate;
mod info;
mod plot;
mod rundir;
mod tasks;
mod train;

use clap::{Parser, Subcommand};
use error::{CliError, Result};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Train any parameterized controller with Zeroth-Order Actor-Critic.
#[derive(Debug, Parser)]
#[command(name = "zoac", version, about, propagate_version = true)]
struct Cli {
    /// Worker threads (default: one per core; at most 4096). Results do not depend on it.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Train a policy; writes a run directory (defaults: ZOAC, linear, Hopper-v5, Table 3, 2e6 steps).
    Train(TrainArgs),
    /// Evaluate a run's final (or best) policy: K deterministic episodes from fixed seeds.
    Eval {
        /// The run directory.
        run: PathBuf,
        /// Episodes (default: the run's eval_episodes).
        #[arg(long, value_name = "K")]
        episodes: Option<usize>,
        /// Use policy_best.json instead of policy_final.json.
        #[arg(long)]
        best: bool,
    },
    /// The paper's robustness test (Tables 2 and 4): clean, observation noise, parameter noise.
    Robustness {
        /// The run directory.
        run: PathBuf,
        /// Trajectories per condition.
        #[arg(long, default_value_t = 400)]
        trajectories: usize,
        /// Std of the noise added to the normalized observation at every step.
        #[arg(long, default_value_t = 0.1)]
        obs_noise: f64,
        /// Std of the noise added to every parameter at the start of each trajectory.
        #[arg(long, default_value_t = 0.05)]
        param_noise: f64,
        /// Use policy_best.json.
        #[arg(long)]
        best: bool,
    },
    /// Learning curves (evaluation return, or another metric, vs env steps; mean and 95 %
    /// interval over the seeds of each config).
    Plot {
        /// Run directories, or CSV files of evaluation rows (`env_steps` and the metric's
        /// column, as committed under docs/results/; labelled by file name without `-seed<k>`).
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Output file (.png or .svg).
        #[arg(long)]
        out: PathBuf,
        /// Title.
        #[arg(long)]
        title: Option<String>,
        /// The metrics.csv column to draw: eval_return, value_bias (the critic's bias, the
        /// paper's Fig. 6), value_pi, train_return, critic_loss, grad_norm, theta_norm or
        /// step_norm.
        #[arg(long, default_value = "eval_return")]
        metric: String,
        /// The shaded band: ci95 (95 % interval of the mean) or range (lowest to highest run;
        /// readable with 2–3 runs, where the t interval is very wide).
        #[arg(long, default_value = "ci95")]
        band: String,
        /// Label runs by directory name without `-seed<k>` instead of env, policy and
        /// algorithm (for variants of one config, e.g. runs/fig4/N10-seed0). Either way runs
        /// are one curve only when their config.toml agree but for the seed, steps,
        /// checkpoint_every, eval_every and eval_episodes.
        #[arg(long)]
        label_by_dir: bool,
        /// Only rows with at most this many env steps.
        #[arg(long)]
        max_steps: Option<f64>,
    },
    /// The action map of a MountainCarContinuous policy over position × velocity, with trajectories.
    PlotPolicy {
        /// The run directory.
        run: PathBuf,
        /// Output file (.png or .svg).
        #[arg(long)]
        out: PathBuf,
        /// Use policy_best.json.
        #[arg(long)]
        best: bool,
        /// Trajectories drawn (at most 10000).
        #[arg(long, default_value_t = 5)]
        trajectories: usize,
    },
    /// Replays a recorded Gymnasium reference and exits non-zero beyond the tolerances.
    Conformance {
        /// The reference file (zoac-envs/tests/fixtures/*.json).
        #[arg(long)]
        reference: PathBuf,
        /// Replay mode(s).
        #[arg(long, value_enum, default_value = "both")]
        mode: conformance::Modes,
        /// Tolerance on max |Δobs| (the tasks are meant to be bit-exact).
        #[arg(long, default_value_t = 1e-12)]
        obs_tol: f64,
        /// Tolerance on max |Δreward| / max(1, |reward|).
        #[arg(long, default_value_t = 1e-6)]
        reward_tol: f64,
    },
    /// A task's observation and action sizes and a policy's parameter count.
    Inspect {
        /// Task id.
        #[arg(long)]
        env: String,
        /// Policy kind or spec (linear, toeplitz, mlp, quantized-mlp, pid, decision-table).
        #[arg(long)]
        policy: String,
        /// Hidden sizes (mlp, quantized-mlp), e.g. 64,64.
        #[arg(long, value_name = "SIZES")]
        hidden: Option<String>,
        /// LayerNorm on or off (mlp, quantized-mlp).
        #[arg(long, value_name = "BOOL")]
        layer_norm: Option<bool>,
        /// Weight bits (quantized-mlp).
        #[arg(long)]
        bits: Option<u8>,
        /// A bias vector (linear).
        #[arg(long)]
        bias: bool,
    },
    /// Tasks, policy kinds and algorithms.
    List,
}

/// `zoac train` flags.
#[derive(Debug, clap::Args)]
struct TrainArgs {
    /// A TOML config (see configs/); flags override it. Without it a run starts from the
    /// repository's config for --env (InvertedDoublePendulum, Hopper, HalfCheetah or Ant -v5),
    /// --algo and, for ZOAC, a linear or network --policy (built in); other tasks from the
    /// default run's settings.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Task id (Gymnasium's, e.g. Hopper-v5).
    #[arg(long, value_name = "ID")]
    env: Option<String>,
    /// Policy: a kind with options (`linear`, `mlp:64,64`, `quantized-mlp:64,64,bits=4`) or JSON.
    #[arg(long, value_name = "SPEC")]
    policy: Option<String>,
    /// Algorithm (its default settings unless the config file sets the same one).
    #[arg(long, value_enum)]
    algo: Option<config::Algo>,
    /// Budget in training env steps.
    #[arg(long)]
    steps: Option<u64>,
    /// Run seed.
    #[arg(long, conflicts_with = "seeds")]
    seed: Option<u64>,
    /// Several seeds, one run directory each (e.g. 0,1,2).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    seeds: Vec<u64>,
    /// Evaluate every this many iterations (0: only at the end).
    #[arg(long, value_name = "N")]
    eval_every: Option<usize>,
    /// Episodes per evaluation.
    #[arg(long, value_name = "K")]
    eval_episodes: Option<usize>,
    /// Iterations between checkpoints.
    #[arg(long, value_name = "N")]
    checkpoint_every: Option<u64>,
    /// The run directory (default runs/<env>-<policy>-<algo>-seed<k>-<time>); with several
    /// seeds, one sub-directory seed<k> each.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Continue the run in DIR from its checkpoint.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// No progress bar and no messages.
    #[arg(long)]
    quiet: bool,
    /// Check the settings (task and policy included), print the resolved config, train nothing.
    #[arg(long)]
    dry_run: bool,
    /// Under mpirun: seconds any one exchange between ranks may take before the run stops
    /// with an error (it must cover the slowest rank's rollouts of one iteration).
    #[arg(long, value_name = "SECS", default_value_t = 600.0)]
    comm_timeout: f64,
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Train(a) => {
            let stop = Arc::new(AtomicBool::new(false));
            let flag = Arc::clone(&stop);
            // First Ctrl-C: finish the iteration, checkpoint, exit cleanly. Second: exit now
            // (the last checkpoint written stays intact).
            if let Err(e) = ctrlc::set_handler(move || {
                if flag.swap(true, Ordering::SeqCst) {
                    std::process::exit(130);
                }
                eprintln!("stopping after this iteration (Ctrl-C again to exit at once)");
            }) {
                eprintln!("warning: cannot catch Ctrl-C ({e}); an interrupt will not checkpoint");
            }
            let req = train::TrainRequest {
                config: a.config,
                overrides: config::Overrides {
                    env: a.env,
                    policy: a.policy,
                    algo: a.algo,
                    steps: a.steps,
                    seed: a.seed,
                    eval_every: a.eval_every,
                    eval_episodes: a.eval_episodes,
                    checkpoint_every: a.checkpoint_every,
                },
                seeds: a.seeds,
                out: a.out,
                resume: a.resume,
                quiet: a.quiet,
                dry_run: a.dry_run,
            };
            let timeout = std::time::Duration::try_from_secs_f64(a.comm_timeout)
                .ok()
                .filter(|t| !t.is_zero())
                .ok_or_else(|| {
                    CliError::invalid(
                        "--comm-timeout",
                        a.comm_timeout,
                        "must be a number of seconds from 1e-9 to about 1.8e19",
                    )
                })?;
            let cluster = cluster::Cluster::start(timeout)?;
            let r = train::train(&req, &stop, &cluster);
            if let Err(e) = &r
                && cluster.size() > 1
            {
                // The other ranks wait in an exchange: end the whole job.
                eprintln!("error: {}{}", cluster.prefix(), e.one_line());
                cluster.abort(1);
            }
            r
        }
        Command::Eval {
            run,
            episodes,
            best,
        } => evaluate::eval(&run, episodes, best),
        Command::Robustness {
            run,
            trajectories,
            obs_noise,
            param_noise,
            best,
        } => evaluate::robustness(&run, trajectories, obs_noise, param_noise, best),
        Command::Plot {
            runs,
            out,
            title,
            metric,
            band,
            label_by_dir,
            max_steps,
        } => plot::Spread::parse(&band).and_then(|spread| {
            let opts = plot::PlotOptions {
                title,
                metric,
                spread,
                label_by_dir,
                max_steps,
            };
            plot::plot(&runs, &out, &opts)
        }),
        Command::PlotPolicy {
            run,
            out,
            best,
            trajectories,
        } => plot::plot_policy(&run, &out, best, trajectories),
        Command::Conformance {
            reference,
            mode,
            obs_tol,
            reward_tol,
        } => conformance::conformance(&reference, mode, obs_tol, reward_tol),
        Command::Inspect {
            env,
            policy,
            hidden,
            layer_norm,
            bits,
            bias,
        } => info::inspect(
            &env,
            &policy,
            &info::PolicyFlags {
                hidden,
                layer_norm,
                bits,
                bias,
            },
        ),
        Command::List => {
            info::list();
            Ok(())
        }
    }
}

/// Parses the command line; clap's usage errors are folded onto one line.
fn parse() -> std::result::Result<Cli, ExitCode> {
    match Cli::try_parse() {
        Ok(c) => Ok(c),
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return Err(
                    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                        ExitCode::from(2)
                    } else {
                        ExitCode::SUCCESS
                    },
                );
            }
            let text = e.render().to_string();
            let line = text
                .lines()
                .map(str::trim)
                .filter(|l| {
                    !l.is_empty()
                        && !l.starts_with("Usage:")
                        && !l.starts_with("For more information")
                })
                .collect::<Vec<_>>()
                .join(" ");
            let line = line.strip_prefix("error: ").unwrap_or(&line);
            eprintln!("error: {}", CliError::Usage(line.to_string()));
            Err(ExitCode::from(2))
        }
    }
}

/// The most worker threads `--threads` starts.
const MAX_THREADS: usize = 4096;

fn main() -> ExitCode {
    let cli = match parse() {
        Ok(c) => c,
        Err(code) => return code,
    };
    // Under MPI the ranks on one host share its cores.
    let threads = cli.threads.or_else(|| {
        let local = cluster::local_ranks();
        (local > 1).then(|| {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            (cores / local).max(1)
        })
    });
    let result = match threads {
        Some(0) => Err(CliError::invalid("--threads", 0, "must be >= 1")),
        // Every thread is started at once; beyond a few per core they only cost memory.
        Some(n) if n > MAX_THREADS => {
            Err(CliError::invalid("--threads", n, "must be at most 4096"))
        }
        Some(n) => match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
            Ok(pool) => pool.install(|| run(cli)),
            Err(e) => Err(CliError::invalid("--threads", n, e.to_string())),
        },
        None => run(cli),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ CliError::Interrupted(_)) => {
            eprintln!("{}", e.one_line());
            ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("error: {}", e.one_line());
            ExitCode::FAILURE
        }
    }
}
