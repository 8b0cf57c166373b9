//! Toeplitz vs dense matrix vs MLP: three parameterizations of the same task trained with the
//! same ZOAC settings (the paper's Appendix A.6), printed as a table.
//!
//! `cargo run --release --example policy_shapes -- [Env-id] [steps] [seed]` (default Hopper-v5)
use zoac::core::seed::{Stream, rng_for};
use zoac::core::{Env, EnvFactory, Parameterized, Policy, RunLimits, TrainConfig, Trainer};
use zoac::policies::{Linear, LinearConfig, Mlp, MlpConfig, Toeplitz, ToeplitzConfig};

/// Trains `policy` on a fresh factory of `id`; returns the best evaluation and the wall time.
fn train<P: Policy + Clone>(id: &str, policy: P, steps: u64, seed: u64) -> Result<(f64, f64), zoac::core::Error> {
    let factory = zoac::envs::make(id).map_err(zoac::core::Error::env)?;
    let config = TrainConfig { seed, eval_every: 5, ..TrainConfig::default() }; // ZOAC, Table 3 linear Hopper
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
    println!("{id}, ZOAC, {steps} steps, seed {seed}: best evaluation return");
    println!("{:<10} {:>8} {:>12} {:>8}", "policy", "params", "best return", "time s");
    let rows = [
        ("toeplitz", toeplitz.num_params(), train(&id, toeplitz, steps, seed)?),
        ("matrix", matrix.num_params(), train(&id, matrix, steps, seed)?),
        ("mlp", mlp.num_params(), train(&id, mlp, steps, seed)?),
    ];
    for (name, d, (best, secs)) in rows {
        println!("{name:<10} {d:>8} {best:>12.1} {secs:>8.1}");
    }
    Ok(())
}
