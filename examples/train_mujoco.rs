//! Train ZOAC with a linear policy on a Gymnasium v5 MuJoCo task with the paper's settings.
//!
//! `cargo run --release --example train_mujoco -- [Env-id] [steps] [seed]` (default Hopper-v5,
//! 2e6 steps). The `zoac train` command does the same with run directories and plots.
use zoac::core::{Control, IterReport, RunLimits, TrainConfig, Trainer};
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
    // The defaults are the paper's Hopper settings (Table 3): n = 4, N = 20, H = 16, σ = 0.04.
    let config = TrainConfig { seed, eval_every: 10, ..TrainConfig::default() };
    let mut trainer = Trainer::new(config, factory, policy)?;
    let mut print = |r: &IterReport| {
        if let Some(e) = r.eval_return {
            let sps = r.env_steps as f64 / r.wall_time_s;
            println!("{:5} {:8} steps  eval {e:9.2}  train {:9.2}  {sps:7.0} steps/s", r.iteration, r.env_steps, r.train_return.unwrap_or(f64::NAN));
        }
        Ok(Control::Continue)
    };
    trainer.run(&RunLimits { max_env_steps: Some(steps), ..RunLimits::default() }, &mut [&mut print])?;
    println!("best evaluation return {:.2}", trainer.best().map_or(f64::NAN, |b| b.0));
    Ok(())
}
