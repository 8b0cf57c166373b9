//! The critic's bias during training (the paper's Fig. 6): V_w(s) − V^π(s) on the evaluation
//! episodes, with V^π the discounted reward-to-go of the noise-free policy. The engine measures
//! it at every evaluation of a ZOAC run with a critic (`IterReport::value_bias`, and the
//! `value_bias` column of a `zoac train` run's metrics.csv); this example prints it.
//!
//! `cargo run --release --example critic_bias -- [Env-id] [steps] [evaluate every k iterations]`
//!
//! For the figure at the paper's settings use the CLI runs of `scripts/table1.sh` and
//! `zoac plot RUN... --metric value_bias` (docs/results.md).
use zoac::core::{Env, TrainConfig, Trainer};
use zoac::policies::{Linear, LinearConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let id = args.next().unwrap_or_else(|| "Hopper-v5".into());
    let steps: u64 = args.next().map_or(Ok(300_000), |s| s.parse())?;
    let every: usize = args.next().map_or(Ok(10), |s| s.parse())?;
    let factory = zoac::envs::make(&id)?;
    let env = factory.make()?;
    let policy = Linear::new(env.obs_dim(), env.act_dim(), &LinearConfig::default())?;
    let config = TrainConfig { eval_every: every, ..TrainConfig::default() };
    let mut t = Trainer::new(config, factory, policy)?;
    println!("iteration,env_steps,eval_return,value_bias,value_pi");
    while t.env_steps() < steps {
        let r = t.iterate()?;
        let Some(ret) = r.eval_return else { continue };
        let show = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
        println!("{},{},{ret:.1},{},{}", r.iteration, r.env_steps, show(r.value_bias), show(r.value_pi));
    }
    Ok(())
}
