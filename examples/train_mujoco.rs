//! Train ZOAC with a linear policy on a Gymnasium v5 MuJoCo task with the paper's settings.
//!
//! `cargo run --release --example train_mujoco -- [Env-id] [steps] [seed]` (default Hopper-v5,
//! 2e6 steps). The `zoac train` command runs the `configs/` versions, with run directories and
//! plots; they depart from Table 3 where docs/results.md explains why (the critic's minibatches,
//! HalfCheetah's restarted episodes).
use zoac::core::mlp_critic::MlpCriticConfig;
use zoac::core::{Algorithm, Control, IterReport, RunLimits, TrainConfig, Trainer, ZoacConfig};

/// The paper's Table 3 settings for a linear policy (ZoacConfig's defaults are Hopper's).
fn paper_linear(id: &str) -> ZoacConfig {
    let (workers, rollout_len, segments, sigma, minibatches, epochs) = match id {
        "InvertedDoublePendulum-v5" => (4, 10, 16, 0.02, 6, 1),
        "HalfCheetah-v5" => (4, 20, 16, 0.04, 12, 3),
        "Ant-v5" => (8, 20, 256, 0.02, 28, 1),
        _ => (4, 20, 16, 0.04, 4, 3),
    };
    let critic = MlpCriticConfig { minibatches, epochs, ..MlpCriticConfig::default() };
    ZoacConfig { workers, rollout_len, segments, sigma, critic, ..ZoacConfig::default() }
}
use zoac::policies::{Linear, LinearConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let id = args.next().unwrap_or_else(|| "Hopper-v5".into());
    let steps: u64 = args.next().map_or(Ok(2_000_000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    // One compiled model shared by every worker; one MjData per worker.
    let factory = zoac::envs::make(&id)?;
    let probe = factory.make()?;
    let policy = Linear::new(probe.obs_dim(), probe.act_dim(), &LinearConfig::default())?;
    let config =
        TrainConfig { seed, algorithm: Algorithm::Zoac(paper_linear(&id)), eval_every: 10, ..TrainConfig::default() };
    let mut trainer = Trainer::new(config, factory, policy)?;
    let mut print = |r: &IterReport| {
        if let Some(e) = r.eval_return {
            let sps = r.env_steps as f64 / r.wall_time_s;
            println!(
                "{:5} {:8} steps  eval {e:9.2}  train {:9.2}  {sps:7.0} steps/s",
                r.iteration,
                r.env_steps,
                r.train_return.unwrap_or(f64::NAN)
            );
        }
        Ok(Control::Continue)
    };
    trainer.run(&RunLimits { max_env_steps: Some(steps), ..RunLimits::default() }, &mut [&mut print])?;
    println!("best evaluation return {:.2}", trainer.best().map_or(f64::NAN, |b| b.0));
    Ok(())
}
