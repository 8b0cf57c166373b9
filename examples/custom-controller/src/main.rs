//! Train the bang-bang controller with ZOAC on MountainCarContinuous-v0.
//!
//! `cargo run --release -- [max env steps] [seed]`
use custom_controller::{BangBang, BangBangConfig};
use zoac::core::{
    Algorithm, Control, Env, IterReport, Parameterized, RunLimits, TrainConfig, Trainer, ZoacConfig,
};
use zoac::envs::classic::MountainCarContinuous;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: u64 = args.next().map_or(Ok(300_000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;

    // ANCHOR: custom_main
    // The task factory (one instance per worker) and our own controller, θ = 0.
    let factory = || Ok(MountainCarContinuous::default());
    let probe = MountainCarContinuous::default();
    let policy = BangBang::new(
        probe.obs_dim(),
        &probe.action_space(),
        &BangBangConfig::default(),
    )?;

    // ZOAC, with the settings zoac's own MountainCar example uses.
    let config = TrainConfig {
        seed,
        algorithm: Algorithm::Zoac(ZoacConfig {
            sigma: 0.5,
            rollout_len: 50,
            segments: 8,
            ..ZoacConfig::default()
        }),
        eval_every: 5,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(config, factory, policy)?;
    // ANCHOR_END: custom_main
    let mean = |r: Vec<f64>| r.iter().sum::<f64>() / r.len() as f64;
    let before = mean(trainer.evaluate()?);

    let mut print = |r: &IterReport| {
        if let Some(e) = r.eval_return {
            println!(
                "iteration {:4}  env steps {:7}  evaluation return {e:8.2}",
                r.iteration, r.env_steps
            );
        }
        Ok(Control::Continue)
    };
    let limits = RunLimits {
        max_env_steps: Some(steps),
        target_return: Some(90.0),
        ..RunLimits::default()
    };
    let why = trainer.run(&limits, &mut [&mut print])?;

    let after = mean(trainer.evaluate()?);
    let learned = trainer.policy()?;
    println!("stopped ({why:?}) after {} env steps", trainer.env_steps());
    println!("evaluation return: {before:.2} at θ = 0, {after:.2} trained");
    println!(
        "switching surface on normalized [position, velocity] (w, b): {:.3?}",
        learned.params()
    );
    Ok(())
}
