//! Learning test: ZOAC with a linear policy solves MountainCarContinuous-v0.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use zoac::core::{Algorithm, RunLimits, TrainConfig, Trainer, ZoacConfig};
use zoac::envs::classic::MountainCarContinuous;
use zoac::policies::{Linear, LinearConfig};

/// The budget: 300k env steps (a few seconds in release; the run stops at the target).
const BUDGET: u64 = 300_000;

fn solve(seed: u64) -> (f64, u64) {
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
    let policy = Linear::new(2, 1, &LinearConfig::default()).unwrap();
    let mut t = Trainer::new(config, || Ok(MountainCarContinuous::default()), policy).unwrap();
    let before = t.evaluate().unwrap().iter().sum::<f64>() / 10.0;
    assert!(
        before.abs() < 1.0,
        "the zero policy neither moves nor scores: {before}"
    );
    let limits = RunLimits {
        max_env_steps: Some(BUDGET),
        target_return: Some(93.0),
        ..RunLimits::default()
    };
    t.run(&limits, &mut []).unwrap();
    // A fresh, deterministic evaluation of the final policy (10 episodes, evaluation seeds).
    let after = t.evaluate().unwrap().iter().sum::<f64>() / 10.0;
    (after, t.env_steps())
}

#[test]
fn zoac_linear_solves_mountain_car_continuous() {
    for seed in [0, 1] {
        let (ret, steps) = solve(seed);
        println!("seed {seed}: evaluation return {ret:.2} after {steps} steps");
        assert!(
            ret >= 90.0,
            "seed {seed}: evaluation return {ret} < 90 after {steps} steps"
        );
    }
}
