//! ZOAC, ES and ARS side by side on MountainCarContinuous-v0, same budget, same linear policy.
//!
//! `cargo run --release --example compare_algorithms -- [steps] [seeds]`
use zoac::core::{Algorithm, ArsConfig, EsConfig, RunLimits, TrainConfig, Trainer, ZoacConfig};
use zoac::envs::classic::MountainCarContinuous;
use zoac::policies::{Linear, LinearConfig};

fn train(algorithm: Algorithm, seed: u64, steps: u64) -> Result<f64, zoac::core::Error> {
    let config = TrainConfig { seed, algorithm, eval_every: 5, ..TrainConfig::default() };
    let policy = Linear::new(2, 1, &LinearConfig::default()).map_err(zoac::core::Error::policy)?;
    let mut t = Trainer::new(config, || Ok(MountainCarContinuous::default()), policy)?;
    t.run(&RunLimits { max_env_steps: Some(steps), ..RunLimits::default() }, &mut [])?;
    // Report the best evaluation within the budget, as the paper's Table 1 does.
    Ok(t.best().map_or(f64::NAN, |b| b.0))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: u64 = args.next().map_or(Ok(300_000), |s| s.parse())?;
    let seeds: u64 = args.next().map_or(Ok(3), |s| s.parse())?;
    // The same exploration scale for all three; ZOAC with N = 50, H = 8 and ARS without the
    // survival-bonus shift (this task has none); the rest at each method's defaults.
    let algorithms = [
        Algorithm::Zoac(ZoacConfig { sigma: 0.5, rollout_len: 50, segments: 8, ..ZoacConfig::default() }),
        Algorithm::Es(EsConfig { sigma: 0.5, ..EsConfig::default() }),
        Algorithm::Ars(ArsConfig { sigma: 0.5, reward_shift: 0.0, ..ArsConfig::default() }),
    ];
    println!("MountainCarContinuous-v0, linear policy, {steps} steps, best evaluation return");
    println!("{:<6} {}", "algo", (0..seeds).map(|s| format!("seed {s:<4}")).collect::<Vec<_>>().join(" "));
    for a in algorithms {
        let name = a.name();
        let rets = (0..seeds).map(|s| train(a.clone(), s, steps)).collect::<Result<Vec<_>, _>>()?;
        println!("{name:<6} {}", rets.iter().map(|r| format!("{r:<9.2}")).collect::<Vec<_>>().join(" "));
    }
    Ok(())
}
