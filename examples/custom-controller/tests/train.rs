//! The bang-bang controller learns MountainCarContinuous-v0 with ZOAC: from 0 (θ = 0 does
//! nothing) to the target return of 90 (reaching the flag is worth 100, minus 0.1 per step of
//! full throttle) within 300k env steps; the README's seeds 0 and 1 get there at 51 805 and
//! 213 819 steps.
#![allow(clippy::unwrap_used)]

use custom_controller::{BangBang, BangBangConfig};
use zoac::core::{Algorithm, Env, RunLimits, StopReason, TrainConfig, Trainer, ZoacConfig};
use zoac::envs::classic::MountainCarContinuous;

#[test]
fn bang_bang_learns_mountain_car() {
    for seed in [0, 1] {
        let probe = MountainCarContinuous::default();
        let policy = BangBang::new(
            probe.obs_dim(),
            &probe.action_space(),
            &BangBangConfig::default(),
        )
        .unwrap();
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
        let mut t = Trainer::new(config, || Ok(MountainCarContinuous::default()), policy).unwrap();
        let mean = |r: Vec<f64>| r.iter().sum::<f64>() / r.len() as f64;
        let before = mean(t.evaluate().unwrap());
        assert!(before.abs() < 1e-9, "θ = 0 does nothing: {before}");
        let limits = RunLimits {
            max_env_steps: Some(300_000),
            target_return: Some(90.0),
            ..RunLimits::default()
        };
        let reason = t.run(&limits, &mut []).unwrap();
        let after = mean(t.evaluate().unwrap());
        assert!(
            reason == StopReason::Target && after >= 90.0,
            "seed {seed}: {before} -> {after} after {} steps ({reason:?})",
            t.env_steps()
        );
    }
}
