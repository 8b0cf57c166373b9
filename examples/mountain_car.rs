//! Train a linear policy with ZOAC on MountainCarContinuous-v0 (pure Rust, no MuJoCo needed).
//!
//! `cargo run --release --example mountain_car -- [steps] [seed]`
use zoac::core::{Algorithm, RunLimits, TrainConfig, Trainer, ZoacConfig};
use zoac::envs::classic::MountainCarContinuous;
use zoac::policies::{Linear, LinearConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: u64 = args.next().map_or(Ok(100_000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    // The task factory: each worker gets its own instance.
    let factory = || Ok(MountainCarContinuous::default());
    // θ = 0: the linear policy starts by doing nothing.
    let policy = Linear::new(2, 1, &LinearConfig::default())?;
    let config = TrainConfig {
        seed,
        algorithm: Algorithm::Zoac(ZoacConfig { sigma: 0.5, rollout_len: 50, segments: 8, ..ZoacConfig::default() }),
        eval_every: 5,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(config, factory, policy)?;
    let mut print = |r: &zoac::core::IterReport| {
        if let Some(e) = r.eval_return {
            println!("iter {:4}  steps {:7}  eval return {e:8.2}", r.iteration, r.env_steps);
        }
        Ok(zoac::core::Control::Continue)
    };
    let limits = RunLimits { max_env_steps: Some(steps), target_return: Some(93.0), ..RunLimits::default() };
    let why = trainer.run(&limits, &mut [&mut print])?;
    let final_return = trainer.evaluate()?.iter().sum::<f64>() / 10.0;
    println!("stopped ({why:?}) after {} steps; evaluation return {final_return:.2}", trainer.env_steps());
    Ok(())
}
