//! Toeplitz vs dense matrix vs MLP: three parameterizations of the same task trained by ZOAC,
//! as in the paper's Appendix A.6: the two matrices with Table 3's settings for linear
//! policies, the MLP with its settings for networks (the repository's
//! `configs/zoac-<task>-{linear,neural}.toml`), printed as a table. A short budget gives a first
//! look, not Fig. 7 (that is `scripts/fig7.sh`, docs/results.md).
//!
//! `cargo run --release --example policy_shapes -- [Env-id] [steps] [seed]` (default Hopper-v5;
//! InvertedDoublePendulum-v5, HalfCheetah-v5 and Ant-v5 have the paper's settings too, other
//! tasks train all three with the default settings)
use serde::Deserialize;
use zoac::core::seed::{Stream, rng_for};
use zoac::core::{Algorithm, Env, EnvFactory, Parameterized, Policy, RunLimits, TrainConfig, Trainer};
use zoac::policies::{Linear, LinearConfig, Mlp, MlpConfig, Toeplitz, ToeplitzConfig};

/// The `[train]` table of the repository's config for `id` and a linear policy or a network
/// (Table 3 of the paper), or the default settings for a task the paper did not run.
fn settings(id: &str, network: bool) -> Result<TrainConfig, Box<dyn std::error::Error>> {
    #[derive(Deserialize)]
    struct File {
        train: TrainConfig, // the file's other tables (task, budget, policy) are not needed here
    }
    let task = match id {
        "InvertedDoublePendulum-v5" => "idp",
        "Hopper-v5" => "hopper",
        "HalfCheetah-v5" => "halfcheetah",
        "Ant-v5" => "ant",
        _ => return Ok(TrainConfig::default()),
    };
    let class = if network { "neural" } else { "linear" };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/zoac-{task}-{class}.toml"));
    let file: File =
        toml::from_str(&std::fs::read_to_string(&path)?).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(file.train)
}

/// `config` evaluated about ten times within `steps` (and at least once: the network settings
/// take at most 2560 steps per iteration on Hopper, the linear ones 1280; fewer when episodes
/// end within a segment, so this errs towards more evaluations).
fn about_ten_evaluations(config: TrainConfig, steps: u64) -> TrainConfig {
    let per_iteration = match &config.algorithm {
        Algorithm::Zoac(z) => z.workers * z.rollout_len * z.segments,
        _ => 1000,
    };
    let iterations = usize::try_from(steps).unwrap_or(usize::MAX) / per_iteration.max(1);
    TrainConfig { eval_every: (iterations / 10).max(1), ..config }
}

/// Trains `policy` on a fresh factory of `id` with `config`; returns the best evaluation and
/// the wall time.
fn train<P: Policy + Clone>(
    id: &str,
    policy: P,
    config: TrainConfig,
    steps: u64,
) -> Result<(f64, f64), zoac::core::Error> {
    let factory = zoac::envs::make(id).map_err(zoac::core::Error::env)?;
    let mut trainer = Trainer::new(config, factory, policy)?;
    trainer.run(&RunLimits { max_env_steps: Some(steps), ..RunLimits::default() }, &mut [])?;
    Ok((trainer.best().map_or(f64::NAN, |b| b.0), trainer.wall_time_s()))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let id = args.next().unwrap_or_else(|| "Hopper-v5".into());
    let steps: u64 = args.next().map_or(Ok(300_000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let probe = zoac::envs::make(&id)?.make()?;
    let (obs, act, bounds) = (probe.obs_dim(), probe.act_dim(), probe.action_space());
    // ANCHOR: shapes
    let toeplitz = Toeplitz::new(obs, act, &ToeplitzConfig::default())?; // act + obs − 1 parameters
    let matrix = Linear::new(obs, act, &LinearConfig::default())?; // act · obs
    let mut rng = rng_for(seed, Stream::PolicyInit, 0, 0, 0);
    let mlp = Mlp::new(obs, act, &bounds, &MlpConfig::default(), &mut rng)?; // (64, 64) tanh
    // ANCHOR_END: shapes
    let linear = TrainConfig { seed, ..settings(&id, false)? };
    let network = TrainConfig { seed, ..settings(&id, true)? };
    let (linear, network) = (about_ten_evaluations(linear, steps), about_ten_evaluations(network, steps));
    println!("{id}, ZOAC, {steps} steps, seed {seed}: best evaluation return");
    println!("{:<10} {:>8} {:>12} {:>8}", "policy", "params", "best return", "time s");
    let rows = [
        ("toeplitz", toeplitz.num_params(), train(&id, toeplitz, linear.clone(), steps)?),
        ("matrix", matrix.num_params(), train(&id, matrix, linear, steps)?),
        ("mlp", mlp.num_params(), train(&id, mlp, network, steps)?),
    ];
    for (name, d, (best, secs)) in rows {
        println!("{name:<10} {d:>8} {best:>12.1} {secs:>8.1}");
    }
    Ok(())
}
